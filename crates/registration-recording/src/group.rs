//! Grouping the plots of N radars into epochs by time and track, as a stream.
//!
//! Each radar's plots come in non-decreasing time (strictly increasing per track). Plots of one
//! track seen by several radars at nearly the same time form an epoch; plots of different tracks
//! never do. Each plot is used at most once. The rule, applied to the earliest plot `e` not yet
//! used (radar `i`, track `T`):
//!
//! 1. the candidates are, for every other radar, its first unused plot of track `T` if it is
//!    within `tolerance` of `e`; with none, `e` is unpaired;
//! 2. a member whose *next* plot of track `T` is closer to another member than its current one
//!    gives way: its current plot is unpaired (members checked in radar order);
//! 3. otherwise `e` and the candidates form an epoch.
//!
//! For two radars this is nearest-neighbour matching for near-synchronous radars. Memory does
//! not grow with the input: each radar is read ahead only about two tolerances past `e`.

use std::collections::VecDeque;

/// Plots of several radars are taken as simultaneous when their times differ, typically, by at
/// most this share of the pairing tolerance (a quarter of the scan period as `init` and
/// `simulate` set it: 2.5% of the period). Radars that scan at their own times do not pass, and
/// are better served by every plot at its own time.
pub const SIMULTANEOUS_SHARE: f64 = 0.1;

/// Something with a time and a track.
pub trait Timed {
    /// Time, seconds.
    fn time_s(&self) -> f64;
    /// Track id (0 when the recording has one target).
    fn track(&self) -> u32 {
        0
    }
}

impl Timed for f64 {
    fn time_s(&self) -> f64 {
        *self
    }
}

impl Timed for (f64, u32) {
    fn time_s(&self) -> f64 {
        self.0
    }
    fn track(&self) -> u32 {
        self.1
    }
}

/// A stream of timed items in non-decreasing time.
pub trait Source {
    /// The items.
    type Item: Timed + Copy + std::fmt::Debug;
    /// The source's errors.
    type Error;
    /// The next item, `None` at the end.
    fn pull(&mut self) -> Result<Option<Self::Item>, Self::Error>;
}

/// What the grouper found next.
#[derive(Debug, Clone, PartialEq)]
pub enum Grouped<T> {
    /// Plots of two or more radars of one track: `(radar index, plot)`, in radar order.
    Epoch(Vec<(usize, T)>),
    /// A plot left without partner: `(radar index, plot)`.
    Unpaired(usize, T),
}

#[derive(Debug)]
struct Lane<S: Source> {
    source: S,
    buffer: VecDeque<S::Item>,
    done: bool,
}

impl<S: Source> Lane<S> {
    fn fill_one(&mut self) -> Result<(), S::Error> {
        if self.buffer.is_empty() && !self.done {
            self.pull()?;
        }
        Ok(())
    }
    fn pull(&mut self) -> Result<(), S::Error> {
        match self.source.pull()? {
            Some(x) => self.buffer.push_back(x),
            None => self.done = true,
        }
        Ok(())
    }
    /// Reads ahead until the last buffered time is beyond `t` or the source ends.
    fn fill_to(&mut self, t: f64) -> Result<(), S::Error> {
        while !self.done && self.buffer.back().is_none_or(|b| b.time_s() <= t) {
            self.pull()?;
        }
        Ok(())
    }
    /// Positions of the first two buffered plots of `track`.
    fn of_track(&self, track: u32) -> (Option<usize>, Option<usize>) {
        let mut it = self
            .buffer
            .iter()
            .enumerate()
            .filter(|(_, x)| x.track() == track)
            .map(|(i, _)| i);
        (it.next(), it.next())
    }
}

/// Groups N streams (see the module docs).
#[derive(Debug)]
pub struct Grouper<S: Source> {
    lanes: Vec<Lane<S>>,
    tolerance_s: f64,
}

impl<S: Source> Grouper<S> {
    /// A grouper of `sources` (one per radar, in radar order) with tolerance `tolerance_s ≥ 0`.
    pub fn new(sources: Vec<S>, tolerance_s: f64) -> Self {
        Self {
            lanes: sources
                .into_iter()
                .map(|source| Lane {
                    source,
                    buffer: VecDeque::new(),
                    done: false,
                })
                .collect(),
            tolerance_s,
        }
    }

    /// The sources (for their statistics).
    pub fn sources(&self) -> impl Iterator<Item = &S> {
        self.lanes.iter().map(|l| &l.source)
    }

    /// The next epoch or unpaired plot, in time order; `None` when every stream is done.
    pub fn next_event(&mut self) -> Result<Option<Grouped<S::Item>>, S::Error> {
        let tol = self.tolerance_s;
        for lane in &mut self.lanes {
            lane.fill_one()?;
        }
        // The earliest unused plot (lowest radar on ties).
        let mut first: Option<(usize, f64)> = None;
        for (r, lane) in self.lanes.iter().enumerate() {
            if let Some(x) = lane.buffer.front()
                && first.is_none_or(|(_, t)| x.time_s() < t)
            {
                first = Some((r, x.time_s()));
            }
        }
        let Some((i, te)) = first else {
            return Ok(None);
        };
        // Every plot that could be a member or a closer next one is within 2·tol of `e`.
        for lane in &mut self.lanes {
            lane.fill_to(te + 2.0 * tol)?;
        }
        let track = self.lanes[i].buffer[0].track();
        let slots: Vec<(Option<usize>, Option<usize>)> =
            self.lanes.iter().map(|l| l.of_track(track)).collect();
        let time = |r: usize, k: usize| self.lanes[r].buffer[k].time_s();
        let mut members = vec![i];
        for (r, (cur, _)) in slots.iter().enumerate() {
            if r != i
                && let Some(c) = cur
                && (time(r, *c) - te).abs() <= tol
            {
                members.push(r);
            }
        }
        if members.len() == 1 {
            let x = self.lanes[i].buffer.pop_front().expect("front");
            return Ok(Some(Grouped::Unpaired(i, x)));
        }
        members.sort_unstable();
        for &s in &members {
            let (Some(cur), Some(next)) = slots[s] else {
                continue;
            };
            let (tc, tn) = (time(s, cur), time(s, next));
            let gives_way = members.iter().any(|&m| {
                m != s && {
                    let tm = time(m, slots[m].0.expect("member"));
                    (tn - tm).abs() < (tc - tm).abs()
                }
            });
            if gives_way {
                let x = self.lanes[s].buffer.remove(cur).expect("member");
                return Ok(Some(Grouped::Unpaired(s, x)));
            }
        }
        let epoch = members
            .iter()
            .map(|&r| {
                let k = slots[r].0.expect("member");
                (r, self.lanes[r].buffer.remove(k).expect("member"))
            })
            .collect();
        Ok(Some(Grouped::Epoch(epoch)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Items<'a, T: Copy>(std::iter::Copied<std::slice::Iter<'a, T>>);
    impl<T: Timed + Copy + std::fmt::Debug> Source for Items<'_, T> {
        type Item = T;
        type Error = ();
        fn pull(&mut self) -> Result<Option<T>, ()> {
            Ok(self.0.next())
        }
    }

    type Groups<T> = (Vec<Vec<(usize, T)>>, Vec<(usize, T)>);

    fn group<T: Timed + Copy + std::fmt::Debug>(streams: &[&[T]], tol: f64) -> Groups<T> {
        let mut g = Grouper::new(
            streams.iter().map(|s| Items(s.iter().copied())).collect(),
            tol,
        );
        let (mut epochs, mut unpaired) = (vec![], vec![]);
        while let Some(e) = g.next_event().unwrap() {
            match e {
                Grouped::Epoch(v) => epochs.push(v),
                Grouped::Unpaired(r, x) => unpaired.push((r, x)),
            }
        }
        let used: usize = epochs.iter().map(Vec::len).sum::<usize>() + unpaired.len();
        assert_eq!(used, streams.iter().map(|s| s.len()).sum::<usize>());
        (epochs, unpaired)
    }

    fn pair(a: &[f64], b: &[f64], tol: f64) -> (Vec<(f64, f64)>, Vec<f64>, Vec<f64>) {
        let (epochs, unpaired) = group(&[a, b], tol);
        let both = epochs.iter().map(|e| (e[0].1, e[1].1)).collect();
        let only = |r| unpaired.iter().filter(|u| u.0 == r).map(|u| u.1).collect();
        (both, only(0), only(1))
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

    #[test]
    fn three_radars_with_a_missed_detection() {
        let a = [0.0, 5.0, 10.0];
        let b = [0.2, 5.2, 10.2];
        let c = [0.1, 10.1]; // missed the target at 5 s
        let (epochs, unpaired) = group(&[&a[..], &b[..], &c[..]], 0.5);
        let radars: Vec<Vec<usize>> = epochs
            .iter()
            .map(|e| e.iter().map(|x| x.0).collect())
            .collect();
        assert_eq!(radars, vec![vec![0, 1, 2], vec![0, 1], vec![0, 1, 2]]);
        assert!(unpaired.is_empty());
    }

    #[test]
    fn tracks_are_never_mixed() {
        // Two targets seen in the same scans; radar 2 reports track 1 only once.
        let a = [(0.0, 0), (0.0, 1), (5.0, 0), (5.0, 1)];
        let b = [(0.1, 0), (5.1, 0), (5.1, 1)];
        let (epochs, unpaired) = group(&[&a[..], &b[..]], 0.5);
        for e in &epochs {
            assert!(e.iter().all(|x| x.1.1 == e[0].1.1), "{e:?}");
        }
        assert_eq!(epochs.len(), 3);
        assert_eq!(unpaired, vec![(0, (0.0, 1))]);
    }
}
