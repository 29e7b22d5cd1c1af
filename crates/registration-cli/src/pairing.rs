//! Pairing two radars' plots by time, as a stream.
//!
//! Both inputs are sorted by strictly increasing time. Each plot is used at most once. A plot `a`
//! of radar 1 and a plot `b` of radar 2 are paired when `|t_a − t_b| ≤ tolerance` and neither has
//! a closer partner among the *next* plot of the other radar: if radar 1's next plot is closer to
//! `b` than `a` is, `a` stays unpaired and `b` is offered to that next plot (and symmetrically).
//! This is the nearest-neighbour matching for near-synchronous radars, and it only needs one plot
//! of look-ahead per radar: memory does not grow with the input.

use crate::error::InputError;

/// Something with a time.
pub trait Timed {
    /// Time, seconds.
    fn time_s(&self) -> f64;
}

impl Timed for crate::csvio::Plot {
    fn time_s(&self) -> f64 {
        self.time_s
    }
}

impl Timed for f64 {
    fn time_s(&self) -> f64 {
        *self
    }
}

/// A stream of timed items in strictly increasing time.
pub trait Source {
    /// The items.
    type Item: Timed + Copy + std::fmt::Debug;
    /// The next item, `None` at the end.
    fn pull(&mut self) -> Result<Option<Self::Item>, InputError>;
}

/// What the pairer found next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Paired<A, B> {
    /// A pair within the tolerance.
    Both(A, B),
    /// A plot of radar 1 without partner.
    OnlyFirst(A),
    /// A plot of radar 2 without partner.
    OnlySecond(B),
}

#[derive(Debug)]
struct Lookahead<S: Source> {
    source: S,
    cur: Option<S::Item>,
    next: Option<S::Item>,
}

impl<S: Source> Lookahead<S> {
    fn new(mut source: S) -> Result<Self, InputError> {
        let cur = source.pull()?;
        let next = if cur.is_some() { source.pull()? } else { None };
        Ok(Self { source, cur, next })
    }
    fn advance(&mut self) -> Result<(), InputError> {
        self.cur = self.next.take();
        if self.cur.is_some() {
            self.next = self.source.pull()?;
        }
        Ok(())
    }
}

/// Pairs two streams (see the module docs).
#[derive(Debug)]
pub struct Pairer<A: Source, B: Source> {
    a: Lookahead<A>,
    b: Lookahead<B>,
    tolerance_s: f64,
}

impl<A: Source, B: Source> Pairer<A, B> {
    /// A pairer with tolerance `tolerance_s ≥ 0`.
    pub fn new(a: A, b: B, tolerance_s: f64) -> Result<Self, InputError> {
        Ok(Self {
            a: Lookahead::new(a)?,
            b: Lookahead::new(b)?,
            tolerance_s,
        })
    }

    /// The sources (for their statistics).
    pub fn sources(&self) -> (&A, &B) {
        (&self.a.source, &self.b.source)
    }

    /// The next pair or unpaired plot, in time order; `None` when both streams are done.
    #[allow(clippy::type_complexity)]
    pub fn next_event(&mut self) -> Result<Option<Paired<A::Item, B::Item>>, InputError> {
        let tol = self.tolerance_s;
        let event = match (self.a.cur, self.b.cur) {
            (None, None) => return Ok(None),
            (Some(a), None) => {
                self.a.advance()?;
                Paired::OnlyFirst(a)
            }
            (None, Some(b)) => {
                self.b.advance()?;
                Paired::OnlySecond(b)
            }
            (Some(a), Some(b)) => {
                let (ta, tb) = (a.time_s(), b.time_s());
                let d = (ta - tb).abs();
                let a_next_closer = self.a.next.is_some_and(|n| (n.time_s() - tb).abs() < d);
                let b_next_closer = self.b.next.is_some_and(|n| (n.time_s() - ta).abs() < d);
                if ta < tb - tol || (d <= tol && a_next_closer) {
                    self.a.advance()?;
                    Paired::OnlyFirst(a)
                } else if tb < ta - tol || (d <= tol && b_next_closer) {
                    self.b.advance()?;
                    Paired::OnlySecond(b)
                } else {
                    self.a.advance()?;
                    self.b.advance()?;
                    Paired::Both(a, b)
                }
            }
        };
        Ok(Some(event))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Times<'a>(std::iter::Copied<std::slice::Iter<'a, f64>>);
    impl Source for Times<'_> {
        type Item = f64;
        fn pull(&mut self) -> Result<Option<f64>, InputError> {
            Ok(self.0.next())
        }
    }

    fn pair(a: &[f64], b: &[f64], tol: f64) -> (Vec<(f64, f64)>, Vec<f64>, Vec<f64>) {
        let mut p = Pairer::new(Times(a.iter().copied()), Times(b.iter().copied()), tol).unwrap();
        let (mut both, mut only_a, mut only_b) = (vec![], vec![], vec![]);
        while let Some(e) = p.next_event().unwrap() {
            match e {
                Paired::Both(x, y) => both.push((x, y)),
                Paired::OnlyFirst(x) => only_a.push(x),
                Paired::OnlySecond(y) => only_b.push(y),
            }
        }
        assert_eq!(both.len() + only_a.len(), a.len());
        assert_eq!(both.len() + only_b.len(), b.len());
        (both, only_a, only_b)
    }

    #[test]
    fn synchronous_and_offset_streams() {
        let a: Vec<f64> = (0..10).map(|k| k as f64 * 5.0).collect();
        let (both, oa, ob) = pair(&a, &a, 0.0);
        assert_eq!((both.len(), oa.len(), ob.len()), (10, 0, 0));
        let b: Vec<f64> = a.iter().map(|t| t + 0.3).collect();
        let (both, _, _) = pair(&a, &b, 0.5);
        assert!(both.iter().all(|(x, y)| (y - x - 0.3).abs() < 1e-12));
        assert_eq!(both.len(), 10);
        let (both, oa, ob) = pair(&a, &b, 0.2);
        assert_eq!((both.len(), oa.len(), ob.len()), (0, 10, 10));
    }

    #[test]
    fn nearest_wins_and_each_is_used_once() {
        // Radar 2 at twice the rate: each radar-1 plot takes the nearest radar-2 plot.
        let a = [0.0, 1.0, 2.0];
        let b = [-0.4, 0.1, 0.6, 1.05, 1.6, 2.2];
        let (both, oa, ob) = pair(&a, &b, 0.5);
        assert_eq!(both, vec![(0.0, 0.1), (1.0, 1.05), (2.0, 2.2)]);
        assert!(oa.is_empty());
        assert_eq!(ob, vec![-0.4, 0.6, 1.6]);
        // Two radar-1 plots near one radar-2 plot: the closer one gets it.
        let (both, oa, ob) = pair(&[0.0, 0.3], &[0.25], 0.5);
        assert_eq!((both, oa, ob), (vec![(0.3, 0.25)], vec![0.0], vec![]));
        let (both, oa, ob) = pair(&[0.25], &[0.0, 0.3], 0.5);
        assert_eq!((both, oa, ob), (vec![(0.25, 0.3)], vec![], vec![0.0]));
    }

    #[test]
    fn gaps_and_ends() {
        let (both, oa, ob) = pair(&[0.0, 1.0, 2.0, 3.0], &[2.0, 3.0, 4.0], 0.1);
        assert_eq!(both, vec![(2.0, 2.0), (3.0, 3.0)]);
        assert_eq!((oa, ob), (vec![0.0, 1.0], vec![4.0]));
        let (both, oa, ob) = pair(&[], &[1.0], 0.1);
        assert_eq!((both.len(), oa.len(), ob), (0, 0, vec![1.0]));
        // The tolerance is inclusive.
        let (both, _, _) = pair(&[0.0], &[0.5], 0.5);
        assert_eq!(both.len(), 1);
    }
}
