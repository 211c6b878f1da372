//! Re-sorting the samples of a topic by stamp within a bounded window.
//!
//! Drivers publish from several threads and recorders write in arrival order, so header stamps
//! can be a little out of order. [`Reorder`] holds at most `window` samples, sorted, and passes
//! on the earliest whenever it holds more; a sample earlier than one already passed on is more
//! than `window` messages out of place and is refused ([`Late`]). The samples are kept in a ring
//! buffer in key order, so a sample in order (nearly all of them) costs O(1): it goes to the
//! back, and only one out of place is moved in from there.
//!
//! Invariants: memory is bounded by the window whatever the bag's length; the samples come out
//! with non-decreasing keys, equal keys in arrival order (the message number breaks ties).

use std::collections::VecDeque;

/// Samples held back to sort stamps a little out of order: a few hundred messages, a fraction
/// of a second at IMU rates, a few tens of kB.
pub const WINDOW: usize = 512;

struct Entry<T> {
    key: i64,
    seq: u64,
    item: T,
}

/// A sample that arrived after a later one had already been passed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Late {
    pub seq: u64,
    pub key: i64,
    pub prev_seq: u64,
    pub prev_key: i64,
}

pub struct Reorder<T> {
    window: usize,
    /// Sorted by key; equal keys in arrival order.
    held: VecDeque<Entry<T>>,
    /// Key and sequence number of the last sample passed on.
    last: Option<(i64, u64)>,
}

impl<T> Reorder<T> {
    pub fn new(window: usize) -> Self {
        Self {
            window,
            held: VecDeque::with_capacity(window.saturating_add(1).min(1 << 16)),
            last: None,
        }
    }

    /// Take sample `seq` (increasing) with sort key `key`; pass on to `out` what can no longer
    /// be preceded.
    pub fn push(
        &mut self,
        key: i64,
        seq: u64,
        item: T,
        out: &mut impl FnMut(i64, u64, T),
    ) -> Result<(), Late> {
        if let Some((prev_key, prev_seq)) = self.last {
            if key < prev_key {
                return Err(Late {
                    seq,
                    key,
                    prev_seq,
                    prev_key,
                });
            }
        }
        // After every held key not greater: ties keep arrival order.
        let at = self.held.len() - self.held.iter().rev().take_while(|e| e.key > key).count();
        self.held.insert(at, Entry { key, seq, item });
        if self.held.len() > self.window {
            self.pop(out);
        }
        Ok(())
    }

    fn pop(&mut self, out: &mut impl FnMut(i64, u64, T)) {
        if let Some(e) = self.held.pop_front() {
            self.last = Some((e.key, e.seq));
            out(e.key, e.seq, e.item);
        }
    }

    /// Pass on everything still held, in order.
    pub fn finish(&mut self, out: &mut impl FnMut(i64, u64, T)) {
        while !self.held.is_empty() {
            self.pop(out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn run(window: usize, keys: &[i64]) -> Result<Vec<(i64, u64)>, Late> {
        let mut r = Reorder::new(window);
        let mut got = Vec::new();
        let mut out = |k, s, ()| got.push((k, s));
        for (i, &k) in keys.iter().enumerate() {
            r.push(k, i as u64 + 1, (), &mut out)?;
        }
        r.finish(&mut out);
        Ok(got)
    }

    #[test]
    fn swaps_within_the_window_are_sorted_and_ties_keep_arrival_order() {
        let got = run(2, &[10, 30, 20, 20, 40]).unwrap();
        assert_eq!(got, vec![(10, 1), (20, 3), (20, 4), (30, 2), (40, 5)]);
    }

    #[test]
    fn a_sample_later_than_the_window_names_both_messages() {
        // 5 arrives after 10, 20, 30: with a window of 2, 10 has been passed on.
        let e = run(2, &[10, 20, 30, 5]).unwrap_err();
        assert_eq!(
            e,
            Late {
                seq: 4,
                key: 5,
                prev_seq: 1,
                prev_key: 10
            }
        );
    }

    #[test]
    fn memory_stays_within_the_window() {
        let mut r = Reorder::new(8);
        let mut n = 0;
        for i in 0..10_000 {
            r.push(i, i as u64, (), &mut |_, _, ()| n += 1).unwrap();
            assert!(r.held.len() <= 8);
        }
        assert_eq!(n, 10_000 - 8);
    }

    proptest! {
        /// Any displacement smaller than the window comes out sorted; the output is always
        /// non-decreasing when no error is raised.
        #[test]
        fn output_is_sorted(keys in proptest::collection::vec(0i64..1000, 0..300), w in 1usize..40) {
            if let Ok(got) = run(w, &keys) {
                prop_assert_eq!(got.len(), keys.len());
                prop_assert!(got.windows(2).all(|p| p[0] <= p[1]));
            }
        }

        #[test]
        fn local_jitter_is_always_sorted(n in 1usize..500, seed in any::<u64>()) {
            // Swap neighbours pseudo-randomly: every sample at most one place off.
            let mut keys: Vec<i64> = (0..n as i64).collect();
            let mut s = seed;
            let mut i = 0;
            while i + 1 < n {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if s >> 63 == 1 { keys.swap(i, i + 1); i += 2; } else { i += 1; }
            }
            let got = run(2, &keys).unwrap();
            prop_assert!(got.windows(2).all(|p| p[0].0 < p[1].0));
        }
    }
}
