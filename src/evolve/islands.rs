//! Islands across processes: the [`Exchange`] a distributed search talks
//! through at generation barriers, and an in-process implementation
//! ([`LocalGroup`], K ranks as K threads, for tests). The per-island
//! statistics are in [`crate::evolve::stats`].
//!
//! A distributed run computes exactly what one process computes with
//! `islands = K`: every rank holds the whole run state and breeds every island
//! (cheap, and the same streams everywhere), but scores only the individuals
//! of its own island; the scores (as bits) and fault counts are gathered
//! from all ranks in rank order before anything reads them. Migration, the
//! statistics and the checkpoint then follow from identical state on every
//! rank, so the bytes cannot depend on the rank count's timing or threads,
//! and an MPI run of K ranks equals the single-process run with `islands = K`.

use std::sync::{Barrier, Mutex};

/// The ranks of one run. Every method is collective: all ranks call it at
/// the same point of the run, in the same order.
pub trait Exchange {
    /// This rank, `0..size`; rank 0 writes the outputs.
    fn rank(&self) -> usize;
    fn size(&self) -> usize;
    /// Every rank's words, in rank order (the caller's own included).
    fn all_gather(&self, mine: &[u64]) -> Vec<Vec<u64>>;
}

/// Shared by the threads of an in-process group (see [`LocalGroup::ranks`]).
pub struct LocalGroup {
    size: usize,
    words: Mutex<Vec<Vec<u64>>>,
    barrier: Barrier,
}

/// One rank of a [`LocalGroup`].
pub struct LocalRank<'g> {
    group: &'g LocalGroup,
    rank: usize,
}

impl LocalGroup {
    pub fn new(size: usize) -> LocalGroup {
        LocalGroup {
            size: size.max(1),
            words: Mutex::new(vec![Vec::new(); size.max(1)]),
            barrier: Barrier::new(size.max(1)),
        }
    }

    /// One handle per rank; give each to its own thread.
    pub fn ranks(&self) -> Vec<LocalRank<'_>> {
        (0..self.size)
            .map(|rank| LocalRank { group: self, rank })
            .collect()
    }
}

impl Exchange for LocalRank<'_> {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.group.size
    }

    fn all_gather(&self, mine: &[u64]) -> Vec<Vec<u64>> {
        // A poisoned lock means another rank panicked; its data is still whole.
        self.group.words.lock().unwrap_or_else(|e| e.into_inner())[self.rank] = mine.to_vec();
        self.group.barrier.wait();
        let all = self
            .group
            .words
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        // Nobody writes the next round before everyone has read this one.
        self.group.barrier.wait();
        all
    }
}
