//! TEMP until evolve branch lands: local copies of the search engineer's
//! `crate::rng` and `Problem` contract, so `sim` builds on its own.
//!
//! The lead replaces this file at merge; the rest of `sim` and `fsa` reaches
//! these items only through the re-exports in `sim/mod.rs` (`sim::rng`,
//! `sim::api`), so switching to the real ones is a change of two lines there.

// TEMP until evolve branch lands
pub mod rng {
    //! The random stream type and the one uniform draw every caller shares.
    use rand::Rng as _;

    pub type Rng = rand_xoshiro::Xoshiro256PlusPlus;

    /// `lo + (hi - lo) * u` with `u` one `f64` draw in [0, 1).
    pub fn uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * rng.random::<f64>()
    }
}

// TEMP until evolve branch lands
pub mod api {
    //! What the search sees of a problem: skill signatures and a trial runner.
    use super::rng::Rng;
    use crate::fsa::Fsa;

    /// A skill as the search sees it.
    #[derive(Clone, Debug, PartialEq)]
    pub struct SkillSig {
        pub name: String,
        pub wired: Vec<String>,
        pub exits: Vec<String>,
        pub n_genes: usize,
    }

    /// How a trial ended.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Ending {
        /// Index into `Problem::exits()`.
        Exit(u32),
        Timeout,
        Fault,
    }

    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct TrialOutcome {
        pub reward: f64,
        pub ending: Ending,
        pub transitions: u32,
    }

    pub trait Problem: Sync {
        type Prepared: Send + Sync;
        fn skills(&self) -> &[SkillSig];
        fn exits(&self) -> &[String];
        /// Once per evaluation (map genes to values / weight matrices).
        fn prepare(&self, fsa: &Fsa) -> Self::Prepared;
        fn trial(&self, prepared: &Self::Prepared, rng: &mut Rng) -> TrialOutcome;
    }
}
