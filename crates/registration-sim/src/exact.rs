//! Exact sums of `f64` values, whose rounded result does not depend on the order of the
//! additions nor on how they are grouped (so a study split into shards sums to the same bits).

/// Partials kept without a heap allocation.
const INLINE_PARTIALS: usize = 6;

/// The exact sum of any number of finite `f64` values, kept as a non-overlapping expansion
/// (Shewchuk, "Adaptive precision floating-point arithmetic and fast robust geometric
/// predicates", 1997): nonzero partials of strictly increasing magnitude whose exact
/// (unrounded) sum is the exact sum of every value added. [`ExactSum::value`] rounds it to the
/// nearest `f64` (ties to even), so it is the same whatever the order of the additions.
///
/// Non-finite values (and a sum beyond `f64`'s range) are summed apart in `f64`: then the
/// value is `±∞` or NaN, as a plain sum would give.
#[derive(Debug, Clone, Default)]
pub struct ExactSum {
    /// The partials, smallest first, while there are at most [`INLINE_PARTIALS`] (`len` of
    /// them): a study's sums need 2–4 (6 at most seen), so adding a block's sums follows no
    /// pointers.
    inline: [f64; INLINE_PARTIALS],
    /// How many of `inline` are partials; unused once `spilled`.
    len: usize,
    /// Every partial, smallest first, once more than [`INLINE_PARTIALS`] were needed.
    // (Boxed: one pointer, not a vector's three words, in each of a study's many sums.)
    #[allow(clippy::box_collection)]
    spilled: Option<Box<Vec<f64>>>,
    /// 0, or the `f64` sum of the non-finite values added (and of any overflow).
    special: f64,
}

/// `a + b` as the rounded sum and its exact error, for `|a| ≥ |b|` (Dekker's fast two-sum).
fn fast_two_sum(a: f64, b: f64) -> (f64, f64) {
    let hi = a + b;
    (hi, b - (hi - a))
}

/// `a + b` as the rounded sum and its exact error, any order (Knuth's two-sum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let hi = a + b;
    let b_virtual = hi - a;
    let a_virtual = hi - b_virtual;
    (hi, (a - a_virtual) + (b - b_virtual))
}

/// Adds `x` to the partials `p` in place (Shewchuk's grow-expansion with zero elimination):
/// returns how many partials are kept at the front of `p` and the new largest one (the carry;
/// ±∞ once a sum passed `f64`'s range, every later sum being that ∞).
#[inline(always)]
fn grow(p: &mut [f64], x: f64) -> (usize, f64) {
    // Add x to every partial from the smallest up, keeping the nonzero rounding errors as the
    // new partials; what is carried up is the new largest one. Knuth's two-sum needs no
    // ordering of its operands (no branch) and gives the same sum and error as Dekker's.
    let mut carry = x;
    let mut kept = 0;
    for j in 0..p.len() {
        let (hi, lo) = two_sum(carry, p[j]);
        p[kept] = lo;
        kept += usize::from(lo != 0.0);
        carry = hi;
    }
    (kept, carry)
}

impl ExactSum {
    /// The empty sum (zero).
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `x` exactly.
    #[inline]
    pub fn add(&mut self, x: f64) {
        if !x.is_finite() {
            self.special += x;
            return;
        }
        if let Some(p) = &mut self.spilled {
            let (kept, carry) = grow(p, x);
            p.truncate(kept);
            if self.keep_finite(carry) && carry != 0.0 {
                self.spilled.as_mut().expect("spilled").push(carry);
            }
            return;
        }
        let (kept, carry) = grow(&mut self.inline[..self.len], x);
        self.len = kept;
        if !self.keep_finite(carry) || carry == 0.0 {
            return;
        }
        if kept < INLINE_PARTIALS {
            self.inline[kept] = carry;
            self.len += 1;
        } else {
            let mut p = self.inline.to_vec();
            p.push(carry);
            self.spilled = Some(Box::new(p));
        }
    }

    /// Whether the carry of an addition is finite; else (a sum beyond `f64`'s range) the sum
    /// is ±∞ whatever comes later: kept in `special`, and the partials no longer matter.
    #[inline(always)]
    fn keep_finite(&mut self, carry: f64) -> bool {
        if carry.is_finite() {
            return true;
        }
        self.len = 0;
        self.spilled = None;
        self.special += carry;
        false
    }

    /// Adds another exact sum exactly.
    pub fn add_sum(&mut self, other: &ExactSum) {
        for &p in other.partials() {
            self.add(p);
        }
        if other.special != 0.0 || other.special.is_nan() {
            self.special += other.special;
        }
    }

    /// The exact sum rounded to the nearest `f64`, ties to even (`0.0` for the empty sum).
    pub fn value(&self) -> f64 {
        if self.special != 0.0 || self.special.is_nan() {
            return self.special;
        }
        let p = self.partials();
        let Some(mut n) = p.len().checked_sub(1) else {
            return 0.0;
        };
        // From the largest partial down, while the running sum stays exact.
        let mut hi = p[n];
        let mut lo = 0.0;
        while n > 0 {
            n -= 1;
            let (h, l) = fast_two_sum(hi, p[n]);
            hi = h;
            lo = l;
            if lo != 0.0 {
                break;
            }
        }
        // `hi + lo` was rounded to `hi` with `lo` exactly half an ulp away only if `lo`'s
        // partial below pulls the exact sum past that halfway point: then round the other way.
        if n > 0 && ((lo < 0.0 && p[n - 1] < 0.0) || (lo > 0.0 && p[n - 1] > 0.0)) {
            let twice = lo * 2.0;
            let up = hi + twice;
            if up - hi == twice {
                hi = up;
            }
        }
        hi
    }

    /// The partials (finite, nonzero, strictly increasing in magnitude): with
    /// [`ExactSum::special`], everything needed to rebuild the sum ([`ExactSum::from_parts`]).
    pub fn partials(&self) -> &[f64] {
        match &self.spilled {
            Some(p) => p,
            None => &self.inline[..self.len],
        }
    }

    /// `0.0`, or the non-finite part (`±∞` or NaN) that decides [`ExactSum::value`].
    pub fn special(&self) -> f64 {
        self.special
    }

    /// The sum of `partials` (any finite values, in any order) and `special`, exactly.
    pub fn from_parts(partials: &[f64], special: f64) -> Self {
        let mut s = Self::new();
        for &p in partials {
            s.add(p);
        }
        if special != 0.0 || special.is_nan() {
            s.special += special;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;
    use rand_pcg::Pcg64;

    /// The exact sum of values `m × 2^e` (|m| < 2^30, −30 ≤ e ≤ 30) in fixed point with 2^−60
    /// as unit, correctly rounded: an independent reference.
    fn reference(values: &[f64]) -> f64 {
        let mut total: i128 = 0;
        for &v in values {
            let scaled = v * 2f64.powi(60);
            assert_eq!(scaled.fract(), 0.0, "{v} is not a multiple of 2^-60");
            total += scaled as i128;
        }
        // i128 → f64 rounds to nearest, ties to even; the scaling by a power of two is exact.
        (total as f64) * 2f64.powi(-60)
    }

    fn sample(rng: &mut Pcg64) -> f64 {
        let m: i64 = rng.random_range(-(1 << 30)..(1 << 30));
        let e: i32 = rng.random_range(-30..=30);
        m as f64 * 2f64.powi(e)
    }

    #[test]
    fn sums_are_exact_and_correctly_rounded() {
        let mut rng = Pcg64::new(7, 0);
        for len in [0, 1, 2, 3, 10, 100, 1000] {
            for _ in 0..50 {
                let v: Vec<f64> = (0..len).map(|_| sample(&mut rng)).collect();
                let mut s = ExactSum::new();
                v.iter().for_each(|x| s.add(*x));
                assert_eq!(s.value().to_bits(), reference(&v).to_bits(), "{v:?}");
            }
        }
    }

    #[test]
    fn order_and_grouping_do_not_change_the_bits() {
        let mut rng = Pcg64::new(8, 0);
        for _ in 0..200 {
            // Squared errors of very different sizes, as the studies sum.
            let v: Vec<f64> = (0..64)
                .map(|_| {
                    let x: f64 = rng.random::<f64>() * 10f64.powi(rng.random_range(-12..12));
                    x * x
                })
                .collect();
            let mut forward = ExactSum::new();
            v.iter().for_each(|x| forward.add(*x));
            let mut backward = ExactSum::new();
            v.iter().rev().for_each(|x| backward.add(*x));
            // Split at a random place, summed apart, then merged.
            let cut = rng.random_range(0..=v.len());
            let (mut a, mut b) = (ExactSum::new(), ExactSum::new());
            v[..cut].iter().for_each(|x| a.add(*x));
            v[cut..].iter().for_each(|x| b.add(*x));
            b.add_sum(&a);
            let bits = forward.value().to_bits();
            assert_eq!(backward.value().to_bits(), bits);
            assert_eq!(b.value().to_bits(), bits);
            let rebuilt = ExactSum::from_parts(forward.partials(), forward.special());
            assert_eq!(rebuilt.value().to_bits(), bits);
        }
    }

    #[test]
    fn a_plain_sum_loses_what_the_exact_one_keeps() {
        let mut s = ExactSum::new();
        for x in [1e16, 1.0, -1e16] {
            s.add(x);
        }
        assert_eq!(s.value(), 1.0);
        assert_eq!(1e16 + 1.0 - 1e16, 0.0);
        // Ties to even across partials: 1e16 + 1 + 1e-16 is nearer 1e16 + 2 than 1e16.
        let mut s = ExactSum::new();
        for x in [1e-16, 1.0, 1e16] {
            s.add(x);
        }
        assert_eq!(s.value(), 1e16 + 2.0);
        let mut t = ExactSum::new();
        for x in [1.0, 1e16] {
            t.add(x);
        }
        assert_eq!(t.value(), 1e16);
        // Partials are nonzero and strictly increasing in magnitude.
        let p = s.partials();
        assert!(p.iter().all(|x| *x != 0.0));
        assert!(p.windows(2).all(|w| w[0].abs() < w[1].abs()), "{p:?}");
    }

    #[test]
    fn many_partials_move_to_the_heap_and_stay_exact() {
        // Powers of two 2^(60k) do not overlap: one partial each, more than fit inline.
        let powers: Vec<f64> = (-8..=8).map(|k| 2f64.powi(60 * k)).collect();
        let mut s = ExactSum::new();
        for p in &powers {
            s.add(*p);
        }
        assert_eq!(s.partials().len(), powers.len());
        assert!(s.partials().len() > INLINE_PARTIALS);
        assert_eq!(s.value(), 2f64.powi(480));
        // Half an ulp of 2^480 and a little more rounds up (ties to even needs the rest).
        let half_ulp = 2f64.powi(480 - 53);
        let mut up = s.clone();
        up.add(half_ulp);
        assert_eq!(up.value(), 2f64.powi(480) + 2.0 * half_ulp);
        // Removed in another order, the sum is exactly what is left.
        for p in powers.iter().rev().skip(1) {
            s.add(-*p);
        }
        assert_eq!(s.value(), 2f64.powi(480));
        s.add(-2f64.powi(480));
        s.add(0.75);
        assert_eq!(s.value(), 0.75);
        assert_eq!(s.partials(), &[0.75]);
        let mut merged = ExactSum::new();
        merged.add_sum(&up);
        merged.add(-2f64.powi(480));
        // 2^480 + (2^-480 + … + 2^420) + half an ulp − 2^480, correctly rounded.
        let mut rest = ExactSum::new();
        for p in powers.iter().take(powers.len() - 1) {
            rest.add(*p);
        }
        rest.add(half_ulp);
        assert_eq!(merged.value().to_bits(), rest.value().to_bits());
        assert_eq!(rest.value(), 2f64.powi(420) + half_ulp);
        // Overflow past f64's range is ±∞ whatever comes later.
        let mut big = s.clone();
        big.add(f64::MAX);
        big.add(f64::MAX);
        assert_eq!(big.value(), f64::INFINITY);
        assert!(big.partials().is_empty());
    }

    #[test]
    fn empty_zero_and_non_finite_sums() {
        assert_eq!(ExactSum::new().value().to_bits(), 0.0f64.to_bits());
        let mut s = ExactSum::new();
        s.add(0.0);
        s.add(-0.0);
        assert!(s.partials().is_empty());
        assert_eq!(s.value(), 0.0);
        s.add(f64::INFINITY);
        s.add(1.0);
        assert_eq!(s.value(), f64::INFINITY);
        s.add(f64::NEG_INFINITY);
        assert!(s.value().is_nan());
        let mut big = ExactSum::new();
        big.add(f64::MAX);
        big.add(f64::MAX);
        assert_eq!(big.value(), f64::INFINITY);
        // Subnormals are exact too.
        let tiny = f64::from_bits(1);
        let mut t = ExactSum::new();
        t.add(tiny);
        t.add(1.0);
        t.add(-1.0);
        assert_eq!(t.value(), tiny);
    }
}
