//! The in-memory episode store: bounded by a number of transitions, evicting whole episodes
//! oldest first, sampling transitions uniformly.
use std::collections::VecDeque;

use rand::Rng as _;

use crate::error::{Error, Result};
use crate::rng::Rng;

use super::{Episode, ReplaySpec};

/// Episodes of one replay shape, oldest first, holding at most `capacity` transitions.
#[derive(Clone, Debug)]
pub struct ReplayStore {
    spec: ReplaySpec,
    capacity: usize,
    episodes: VecDeque<Episode>,
    // `ends[i]` = transitions pushed before episode i, plus its own, counted since the store
    // was made; `evicted` is the count of the evicted prefix. Counting from creation keeps the
    // offsets valid across evictions without rewriting them.
    ends: VecDeque<usize>,
    evicted: usize,
    transitions: usize,
}

impl ReplayStore {
    /// An empty store for episodes shaped `spec`, holding at most `capacity` transitions.
    pub fn new(spec: ReplaySpec, capacity: usize) -> Result<Self> {
        if capacity == 0 {
            return Err(Error::input("replay capacity must be at least one transition"));
        }
        Ok(ReplayStore {
            spec,
            capacity,
            episodes: VecDeque::new(),
            ends: VecDeque::new(),
            evicted: 0,
            transitions: 0,
        })
    }

    /// A store filled with `episodes` in order (the newest that fit are kept).
    pub fn from_episodes(
        spec: ReplaySpec,
        capacity: usize,
        episodes: impl IntoIterator<Item = Episode>,
    ) -> Result<Self> {
        let mut store = ReplayStore::new(spec, capacity)?;
        for e in episodes {
            store.push(e)?;
        }
        Ok(store)
    }

    /// The shape every episode has.
    pub fn spec(&self) -> &ReplaySpec {
        &self.spec
    }

    /// Maximum number of transitions held.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of transitions held.
    pub fn len(&self) -> usize {
        self.transitions
    }

    /// Whether the store holds no transition.
    pub fn is_empty(&self) -> bool {
        self.transitions == 0
    }

    /// Number of episodes held.
    pub fn num_episodes(&self) -> usize {
        self.episodes.len()
    }

    /// Episode `i`, counting from the oldest held.
    pub fn episode(&self, i: usize) -> &Episode {
        &self.episodes[i]
    }

    /// The episodes held, oldest first.
    pub fn episodes(&self) -> impl ExactSizeIterator<Item = &Episode> + '_ {
        self.episodes.iter()
    }

    /// Add `episode` (validated against the store's shape), then evict the oldest whole
    /// episodes until the store is within capacity. Returns the number of episodes evicted.
    ///
    /// An episode longer than the capacity is refused with [`Error::Input`].
    pub fn push(&mut self, episode: Episode) -> Result<usize> {
        episode.validate(&self.spec)?;
        let len = episode.len();
        if len > self.capacity {
            return Err(Error::input(format!(
                "episode {} has {len} transitions, more than the replay capacity {}",
                episode.id, self.capacity
            )));
        }
        let end = self.ends.back().copied().unwrap_or(self.evicted) + len;
        self.episodes.push_back(episode);
        self.ends.push_back(end);
        self.transitions += len;
        let mut dropped = 0;
        while self.transitions > self.capacity {
            let old = self.episodes.pop_front().expect("over capacity implies an episode");
            self.evicted = self.ends.pop_front().expect("one end per episode");
            self.transitions -= old.len();
            dropped += 1;
        }
        Ok(dropped)
    }

    /// The `(episode, t)` of transition `index` in `0..len()`, counting transitions from the
    /// oldest episode's first.
    pub fn locate(&self, index: usize) -> (usize, usize) {
        assert!(index < self.transitions, "transition {index} out of 0..{}", self.transitions);
        let global = self.evicted + index;
        let i = self.ends.partition_point(|&end| end <= global);
        let start = if i == 0 { self.evicted } else { self.ends[i - 1] };
        (i, global - start)
    }

    /// A transition `(episode, t)` drawn uniformly over all transitions held.
    ///
    /// Panics on an empty store.
    pub fn sample_index(&self, rng: &mut Rng) -> (usize, usize) {
        assert!(!self.is_empty(), "cannot sample from an empty replay");
        self.locate(rng.random_range(0..self.transitions))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::testutil::{coded_episode, line_spec};
    use crate::rng::rng;

    #[test]
    fn eviction_drops_oldest_whole_episodes() {
        let spec = line_spec();
        let mut s = ReplayStore::new(spec.clone(), 10).unwrap();
        assert_eq!(s.push(coded_episode(0, 4, &spec)).unwrap(), 0);
        assert_eq!(s.push(coded_episode(1, 3, &spec)).unwrap(), 0);
        assert_eq!(s.push(coded_episode(2, 3, &spec)).unwrap(), 0);
        assert_eq!(s.len(), 10);
        // 10 + 2 > 10: episode 0 (4 transitions) goes, whole.
        assert_eq!(s.push(coded_episode(3, 2, &spec)).unwrap(), 1);
        assert_eq!(s.episodes().map(|e| e.id).collect::<Vec<_>>(), vec![1, 2, 3]);
        assert_eq!(s.len(), 8);
        // 8 + 9 > 10: episodes 1, 2 and 3 all go.
        assert_eq!(s.push(coded_episode(4, 9, &spec)).unwrap(), 3);
        assert_eq!(s.episodes().map(|e| e.id).collect::<Vec<_>>(), vec![4]);
        assert_eq!(s.len(), 9);
        assert!(s.push(coded_episode(5, 11, &spec)).is_err());
        assert_eq!(s.len(), 9);
    }

    #[test]
    fn locate_walks_every_transition_in_order_after_evictions() {
        let spec = line_spec();
        let mut s = ReplayStore::new(spec.clone(), 12).unwrap();
        for (id, len) in [(0, 5), (1, 1), (2, 4), (3, 6), (4, 2)] {
            s.push(coded_episode(id, len, &spec)).unwrap();
        }
        let expected: Vec<(usize, usize)> =
            (0..s.num_episodes()).flat_map(|i| (0..s.episode(i).len()).map(move |t| (i, t))).collect();
        let found: Vec<_> = (0..s.len()).map(|k| s.locate(k)).collect();
        assert_eq!(found, expected);
    }

    #[test]
    fn sampling_is_uniform_over_transitions() {
        let spec = line_spec();
        let mut s = ReplayStore::new(spec.clone(), 100).unwrap();
        s.push(coded_episode(0, 1, &spec)).unwrap();
        s.push(coded_episode(1, 9, &spec)).unwrap();
        let mut r = rng(3, 0);
        let n = 20_000;
        let first = (0..n).filter(|_| s.sample_index(&mut r).0 == 0).count();
        // Episode 0 holds 1 of 10 transitions: expect 10 %, not the 50 % of per-episode sampling.
        let frac = first as f64 / n as f64;
        assert!((frac - 0.1).abs() < 0.01, "{frac}");
    }

    #[test]
    fn rejects_zero_capacity_and_mismatched_episodes() {
        let spec = line_spec();
        assert!(ReplayStore::new(spec.clone(), 0).is_err());
        let mut s = ReplayStore::new(spec.clone(), 10).unwrap();
        let mut other = spec.clone();
        other.goal_dim = 2;
        assert!(matches!(s.push(coded_episode(0, 3, &other)), Err(Error::Input(_))));
        assert!(s.is_empty());
    }
}
