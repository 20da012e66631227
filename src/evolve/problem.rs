//! The interface between the search and whatever simulates a trial: skill signatures and trials.
//!
//! The search knows skills only by their signature (`fsa::SkillSig`: wired
//! outcomes, genes); a [`Problem`] turns an automaton into something runnable once per
//! evaluation ([`Problem::prepare`]) and then plays trials on it, drawing
//! every random number from the stream it is given.

use crate::fsa::{Fsa, SkillSig};
use crate::rng::Rng;
use serde::{Deserialize, Serialize};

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
    /// The values of the problem's metrics ([`Problem::metrics`]) at the end.
    #[serde(default)]
    pub metrics: Metrics,
}

/// At most this many metrics per problem (the checker's `ir::MAX_METRICS`
/// is the same number): they are held inline, so a trial allocates nothing.
pub const MAX_METRICS: usize = 8;

/// A trial's metric values: `values[i]` counts only when bit `i` of
/// `counted` is set (a faulted trial, or a metric that faulted, counts none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub values: [f64; MAX_METRICS],
    pub counted: u8,
}

impl Metrics {
    /// Metric `i`'s value, if it counts in this trial.
    pub fn get(&self, i: usize) -> Option<f64> {
        let v = *self.values.get(i)?;
        (self.counted >> i & 1 == 1).then_some(v)
    }

    /// Sets metric `i` (ignored past [`MAX_METRICS`]).
    pub fn set(&mut self, i: usize, v: f64) {
        if let Some(x) = self.values.get_mut(i) {
            *x = v;
            self.counted |= 1 << i;
        }
    }
}

/// A measure reported beside the reward: a rate (a `bool` metric) or a mean.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MetricInfo {
    pub name: String,
    /// A `bool` metric, reported as a rate with a Wilson interval.
    pub rate: bool,
}

/// A search problem: the skills evolution may use, and a simulator of one trial.
///
/// `trial` must draw all its randomness from `rng` (world first, then skills),
/// so that the same stream gives the same trial; the search gives every
/// individual of a generation the same streams (common random numbers).
pub trait Problem: Sync {
    /// Whatever `prepare` builds from an automaton (for example weight matrices).
    type Prepared: Send + Sync;
    /// What a trial draws from its stream before any automaton acts (the
    /// simulation's world); `()` for a problem that shares nothing. With
    /// common random numbers every automaton of a generation plays the same
    /// streams, so the search draws these once per generation
    /// ([`Problem::start`]) and plays every automaton from them
    /// ([`Problem::trials_from`]).
    type Start: Send + Sync;
    /// The skills the search may use, in the order the genome numbers them
    /// ([`crate::evolve::genome::Pick`]); each carries its `SkillId`, which is
    /// what the automata handed to `prepare` use.
    fn skills(&self) -> &[SkillSig];
    /// The exit outcomes of the automata the search builds.
    fn exits(&self) -> &[String];
    /// The names `Ending::Exit(i)` of a prepared automaton's trials refer to
    /// (those of [`Problem::exits`] unless it was prepared with others).
    fn endings<'a>(&'a self, _prepared: &'a Self::Prepared) -> &'a [String] {
        self.exits()
    }
    /// The metrics each trial's outcome carries, in `Metrics` order.
    fn metrics(&self) -> &[MetricInfo] {
        &[]
    }
    /// The exits that count as success; empty: the exit named `success`.
    fn success(&self) -> &[String] {
        &[]
    }
    /// Whether the reward is a cost: the search minimises it (its fitness
    /// is minus the mean).
    fn cost(&self) -> bool {
        false
    }
    /// Called once per evaluation of an automaton, before its trials.
    fn prepare(&self, fsa: &Fsa) -> Self::Prepared;
    /// Whether the problem has rules a bred automaton must keep (the spec's
    /// properties); when `false` the search never asks [`Problem::admissible`].
    fn screens(&self) -> bool {
        false
    }
    /// Whether the search may keep `fsa`: one that breaks the rules is
    /// bred again before it costs a trial (`search::REDRAWS`).
    fn admissible(&self, _fsa: &Fsa) -> bool {
        true
    }
    /// Plays one trial.
    fn trial(&self, prepared: &Self::Prepared, rng: &mut Rng) -> TrialOutcome;
    /// Plays one trial on each stream, in order, into `out` (cleared first):
    /// the outcomes `trial` gives on the same streams, leaving each stream
    /// where `trial` would. A problem may run them together (the
    /// simulation's lockstep path does); this default plays them one by one.
    fn trials(&self, prepared: &Self::Prepared, streams: &mut [Rng], out: &mut Vec<TrialOutcome>) {
        out.clear();
        out.extend(streams.iter_mut().map(|rng| self.trial(prepared, rng)));
    }
    /// Draws the start of a trial from `rng`, leaving `rng` where the
    /// trial's automaton begins.
    fn start(&self, rng: &mut Rng) -> Self::Start;
    /// The same as [`Problem::trials`] for streams already past their
    /// starts: `streams[i]` is where [`Problem::start`] left it when it gave
    /// `starts[i]`. The outcomes are those `trials` gives on the streams
    /// before their starts were drawn.
    fn trials_from(
        &self,
        prepared: &Self::Prepared,
        starts: &[Self::Start],
        streams: &mut [Rng],
        out: &mut Vec<TrialOutcome>,
    );
}
