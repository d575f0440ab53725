//! Finished-episode records of a `BatchEnv`, kept apart from the stepping.
//!
//! A long job that never reads them (a gymnasium user, the trainer's cached
//! rollout env) must not grow without bound, so the buffer is bounded by
//! default: it keeps the newest `capacity` records and counts the ones it
//! dropped (gymnasium's `RecordEpisodeStatistics` keeps a bounded deque the
//! same way). A caller that drains every record itself may lift the bound.

use std::collections::VecDeque;

use crate::episode::EpisodeRecord;

/// Records a batch keeps by default (raised to `num_envs` when smaller, so the
/// episodes of one step, or of one autoreset-free round, all fit). About 64
/// bytes each: a full default buffer holds 256 KiB.
pub const DEFAULT_RECORD_CAPACITY: usize = 4096;

/// A FIFO of episode records, bounded unless `capacity` is `None`.
#[derive(Debug, Clone)]
pub struct EpisodeRecords {
    buf: VecDeque<EpisodeRecord>,
    capacity: Option<usize>,
    dropped: u64,
}

impl EpisodeRecords {
    /// `capacity` None = unbounded (the caller drains it).
    pub fn new(capacity: Option<usize>) -> EpisodeRecords {
        EpisodeRecords {
            buf: VecDeque::new(),
            capacity,
            dropped: 0,
        }
    }

    /// The default bound for a batch of `num_envs`.
    pub fn default_for(num_envs: usize) -> EpisodeRecords {
        EpisodeRecords::new(Some(DEFAULT_RECORD_CAPACITY.max(num_envs)))
    }

    /// Append `record`, dropping the oldest one when full.
    pub fn push(&mut self, record: EpisodeRecord) {
        match self.capacity {
            Some(0) => self.dropped += 1,
            Some(cap) => {
                if self.buf.len() >= cap {
                    self.buf.pop_front();
                    self.dropped += 1;
                }
                self.buf.push_back(record);
            }
            None => self.buf.push_back(record),
        }
    }

    /// Every kept record, oldest first; the buffer is left empty (its
    /// allocation is freed too, so a drained buffer holds nothing).
    pub fn take(&mut self) -> Vec<EpisodeRecord> {
        Vec::from(std::mem::take(&mut self.buf))
    }

    /// Change the bound; when lowered, the oldest records beyond it are dropped.
    pub fn set_capacity(&mut self, capacity: Option<usize>) {
        self.capacity = capacity;
        if let Some(cap) = capacity {
            while self.buf.len() > cap {
                self.buf.pop_front();
                self.dropped += 1;
            }
            self.buf.shrink_to(cap);
        }
    }

    pub fn capacity(&self) -> Option<usize> {
        self.capacity
    }

    /// Records discarded because the buffer was full, since the batch was made.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    pub fn len(&self) -> usize {
        self.buf.len()
    }

    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// Oldest first.
    pub fn iter(&self) -> std::collections::vec_deque::Iter<'_, EpisodeRecord> {
        self.buf.iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reward::Event;

    fn rec(seed: u64) -> EpisodeRecord {
        EpisodeRecord {
            env_index: 0,
            seed,
            event: Event::Timeout,
            time: 1.0,
            path_length: 0.0,
            min_separation: f64::INFINITY,
            discomfort_steps: 0,
            steps: 4,
            discounted_return: 0.0,
        }
    }

    #[test]
    fn bounded_buffer_keeps_the_newest_and_counts_the_rest() {
        let mut r = EpisodeRecords::new(Some(3));
        (0..10).for_each(|s| r.push(rec(s)));
        assert_eq!(r.len(), 3);
        assert_eq!(r.dropped(), 7);
        let seeds: Vec<u64> = r.take().iter().map(|x| x.seed).collect();
        assert_eq!(seeds, vec![7, 8, 9]);
        assert!(r.is_empty());
    }

    #[test]
    fn zero_capacity_keeps_nothing() {
        let mut r = EpisodeRecords::new(Some(0));
        r.push(rec(1));
        assert!(r.is_empty());
        assert_eq!(r.dropped(), 1);
    }

    #[test]
    fn unbounded_keeps_everything() {
        let mut r = EpisodeRecords::new(None);
        (0..10_000).for_each(|s| r.push(rec(s)));
        assert_eq!(r.len(), 10_000);
        assert_eq!(r.dropped(), 0);
    }

    #[test]
    fn lowering_the_capacity_drops_the_oldest() {
        let mut r = EpisodeRecords::new(None);
        (0..5).for_each(|s| r.push(rec(s)));
        r.set_capacity(Some(2));
        assert_eq!(r.iter().map(|x| x.seed).collect::<Vec<_>>(), vec![3, 4]);
        assert_eq!(r.dropped(), 3);
    }
}
