//! `fsac evolve --islands`: joining the MPI job the process was started in
//! (one island per rank, docs/scale.md). Built only with the cargo feature
//! `mpi`; without it, or outside an MPI launcher, `--islands` is refused.

use crate::evolve::islands::Exchange;

/// Environment variables an MPI launcher sets in each rank (Open MPI, PMIx, MPICH/Hydra).
const LAUNCHER_VARS: [&str; 4] = ["OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"];

/// Why `--islands` cannot run here, if it cannot.
pub fn unavailable() -> Option<String> {
    if !cfg!(feature = "mpi") {
        return Some(
            "`--islands` needs an fsac built with MPI: `cargo build --release --features mpi` \
             (docs/scale.md); this one was built without it"
                .into(),
        );
    }
    if !LAUNCHER_VARS.iter().any(|v| std::env::var_os(v).is_some()) {
        return Some(
            "`--islands` runs one island per MPI rank, but no MPI launcher started this \
             process: run `mpirun -n K fsac evolve SPEC --islands` (docs/scale.md)"
                .into(),
        );
    }
    None
}

#[cfg(feature = "mpi")]
pub use with_mpi::join;

#[cfg(not(feature = "mpi"))]
pub use without_mpi::join;

#[cfg(feature = "mpi")]
mod with_mpi {
    use super::Exchange;
    use mpi::datatype::PartitionMut;
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;

    /// This process's place in the MPI job; MPI is finalised when it drops.
    pub struct World {
        world: SimpleCommunicator,
        _universe: mpi::environment::Universe,
    }

    /// Initialises MPI (once per process).
    pub fn join() -> Result<World, String> {
        if let Some(why) = super::unavailable() {
            return Err(why);
        }
        let universe = mpi::initialize().ok_or("MPI was already initialised")?;
        Ok(World {
            world: universe.world(),
            _universe: universe,
        })
    }

    impl World {
        /// Ends every rank of the job with `code` (an error on one rank
        /// must not leave the others waiting at the next barrier).
        pub fn abort(&self, code: i32) -> ! {
            self.world.abort(code)
        }
    }

    impl Exchange for World {
        fn rank(&self) -> usize {
            self.world.rank() as usize
        }

        fn size(&self) -> usize {
            self.world.size() as usize
        }

        fn all_gather(&self, mine: &[u64]) -> Vec<Vec<u64>> {
            let n = self.size();
            let mut counts = vec![0i32; n];
            self.world
                .all_gather_into(&(mine.len() as i32), &mut counts[..]);
            let displs: Vec<i32> = counts
                .iter()
                .scan(0, |at, &c| {
                    let d = *at;
                    *at += c;
                    Some(d)
                })
                .collect();
            let mut all = vec![0u64; counts.iter().map(|&c| c as usize).sum()];
            {
                let mut parts = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
                self.world.all_gather_varcount_into(mine, &mut parts);
            }
            counts
                .iter()
                .zip(&displs)
                .map(|(&c, &d)| all[d as usize..(d + c) as usize].to_vec())
                .collect()
        }
    }
}

#[cfg(not(feature = "mpi"))]
mod without_mpi {
    use super::Exchange;

    /// Never made: without the feature [`join`] always fails.
    pub enum World {}

    pub fn join() -> Result<World, String> {
        Err(super::unavailable().unwrap_or_default())
    }

    impl World {
        pub fn abort(&self, _code: i32) -> ! {
            match *self {}
        }
    }

    impl Exchange for World {
        fn rank(&self) -> usize {
            match *self {}
        }

        fn size(&self) -> usize {
            match *self {}
        }

        fn all_gather(&self, _mine: &[u64]) -> Vec<Vec<u64>> {
            match *self {}
        }
    }
}
