//! The interface between the search and whatever simulates a trial: skill signatures and trials.
//!
//! The search knows skills only by their signature (wired outcomes, gene
//! count); a [`Problem`] turns an automaton into something runnable once per
//! evaluation ([`Problem::prepare`]) and then plays trials on it, drawing
//! every random number from the stream it is given.

use crate::fsa::Fsa;
use crate::rng::Rng;
use serde::{Deserialize, Serialize};

/// What evolution needs to know of a skill.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SkillSig {
    pub name: String,
    /// Outcomes that lead to another state; a state has one transition per wired outcome.
    pub wired: Vec<String>,
    /// Outcomes that end the automaton with the exit of the same name.
    pub exits: Vec<String>,
    /// Parameter genes of a state of this skill (each in [0, 1]).
    pub n_genes: usize,
}

/// How a trial ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Ending {
    /// An exit outcome: index into [`Problem::exits`].
    Exit(u32),
    /// The transition limit was reached.
    Timeout,
    /// A skill failed at run time (for example a network input out of range).
    Fault,
}

/// The result of one trial.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialOutcome {
    pub reward: f64,
    pub ending: Ending,
    /// Skill executions in this trial.
    pub transitions: u32,
}

/// A search problem: the skills evolution may use, and a simulator of one trial.
///
/// `trial` must draw all its randomness from `rng` (world first, then skills),
/// so that the same stream gives the same trial; the search gives every
/// individual of a generation the same streams (common random numbers).
pub trait Problem: Sync {
    /// Whatever `prepare` builds from an automaton (for example weight matrices).
    type Prepared: Send + Sync;
    /// The skill table; `SkillId(i)` is `skills()[i]`.
    fn skills(&self) -> &[SkillSig];
    /// The automaton's exit outcomes.
    fn exits(&self) -> &[String];
    /// Called once per evaluation of an automaton, before its trials.
    fn prepare(&self, fsa: &Fsa) -> Self::Prepared;
    /// Plays one trial.
    fn trial(&self, prepared: &Self::Prepared, rng: &mut Rng) -> TrialOutcome;
}
