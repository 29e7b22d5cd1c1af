//! A producer on its own thread feeding a [`Source`] through a small bounded channel, so that two
//! files can be parsed on two cores while the main thread pairs and estimates. At most
//! [`CHUNKS_IN_FLIGHT`] chunks of [`CHUNK`] items are buffered: memory does not grow with the
//! input.

use crate::group::{Source, Timed};
use std::sync::mpsc::{Receiver, sync_channel};
use std::thread::Scope;

/// Items per chunk sent between threads.
pub const CHUNK: usize = 4096;
/// Chunks buffered per producer.
pub const CHUNKS_IN_FLIGHT: usize = 4;

/// The consumer's end of a producer thread.
#[derive(Debug)]
pub struct Threaded<T, E> {
    rx: Receiver<Result<Vec<T>, E>>,
    chunk: std::vec::IntoIter<T>,
    done: bool,
}

/// Runs `produce` on a thread of `scope` until it returns `Ok(None)` or an error, and returns its
/// output as a [`Source`]. Dropping the consumer stops the producer at its next chunk.
pub fn spawn<'scope, T, E, F>(scope: &'scope Scope<'scope, '_>, mut produce: F) -> Threaded<T, E>
where
    T: Send + 'scope,
    E: Send + 'scope,
    F: FnMut() -> Result<Option<T>, E> + Send + 'scope,
{
    let (tx, rx) = sync_channel(CHUNKS_IN_FLIGHT);
    scope.spawn(move || {
        loop {
            let mut chunk = Vec::with_capacity(CHUNK);
            let mut end = false;
            while chunk.len() < CHUNK {
                match produce() {
                    Ok(Some(x)) => chunk.push(x),
                    Ok(None) => {
                        end = true;
                        break;
                    }
                    Err(e) => {
                        if !chunk.is_empty() {
                            let _ = tx.send(Ok(chunk));
                        }
                        let _ = tx.send(Err(e));
                        return;
                    }
                }
            }
            if !chunk.is_empty() && tx.send(Ok(chunk)).is_err() {
                return;
            }
            if end {
                return;
            }
        }
    });
    Threaded {
        rx,
        chunk: Vec::new().into_iter(),
        done: false,
    }
}

impl<T: Timed + Copy + std::fmt::Debug, E> Source for Threaded<T, E> {
    type Item = T;
    type Error = E;
    fn pull(&mut self) -> Result<Option<T>, E> {
        loop {
            if let Some(x) = self.chunk.next() {
                return Ok(Some(x));
            }
            if self.done {
                return Ok(None);
            }
            match self.rx.recv() {
                Ok(Ok(chunk)) => self.chunk = chunk.into_iter(),
                Ok(Err(e)) => {
                    self.done = true;
                    return Err(e);
                }
                Err(_) => {
                    self.done = true;
                    return Ok(None);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::InputError;

    #[test]
    fn delivers_everything_in_order_then_the_error() {
        std::thread::scope(|s| {
            let mut k = 0u64;
            let mut src = spawn(s, move || {
                k += 1;
                match k {
                    k if k <= 10_000 => Ok(Some(k as f64)),
                    _ => Err(InputError::file("f", "boom")),
                }
            });
            for k in 1..=10_000u64 {
                assert_eq!(src.pull().unwrap(), Some(k as f64));
            }
            assert!(src.pull().is_err());
            assert_eq!(src.pull().unwrap(), None);
        });
    }

    #[test]
    fn dropping_the_consumer_stops_the_producer() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let produced = AtomicUsize::new(0);
        std::thread::scope(|s| {
            // An endless producer: only the consumer's drop can stop it (else the scope never
            // ends and the test hangs).
            let mut src = spawn(s, || {
                produced.fetch_add(1, Ordering::Relaxed);
                Ok::<_, InputError>(Some(1.0f64))
            });
            assert_eq!(src.pull().unwrap(), Some(1.0));
            drop(src);
        });
        // At most the chunks in flight, the one being filled and the one that failed to send.
        let n = produced.load(Ordering::Relaxed);
        assert!(n <= (CHUNKS_IN_FLIGHT + 3) * CHUNK, "{n} items produced");
        assert!(n >= 1);
    }
}
