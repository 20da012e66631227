//! Running an automaton over many trials and summarising them: the one
//! [`Evaluation`] the search, `fsac eval`, `fsac run` and the benchmarks use.
//!
//! Trials may run in parallel, but their outcomes are always added in trial
//! order, so the summary (and every float sum in it) is the same for any
//! thread count.

use crate::evolve::problem::{Ending, Problem, TrialOutcome};
use crate::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// z for a two-sided 95% interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// How an automaton did over a set of trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub trials: u64,
    /// Trials that ended with the exit named `success`.
    pub successes: u64,
    /// Trials that ended with any other exit.
    pub failures: u64,
    pub timeouts: u64,
    pub faults: u64,
    /// Count per exit, in exit order.
    pub exits: Vec<ExitCount>,
    /// successes / trials (0 when there are no trials).
    pub success_rate: f64,
    /// 95% Wilson score interval of the success rate, `[low, high]`.
    pub success_ci95: [f64; 2],
    /// Mean reward, summed in trial order.
    pub mean_reward: f64,
    pub mean_transitions: f64,
    /// The first trial (in trial order) that ended in a fault, to show the
    /// user where: running that trial again reproduces it.
    #[serde(skip)]
    pub first_fault_trial: Option<u64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExitCount {
    pub name: String,
    pub count: u64,
}

/// Adds trial outcomes in order; [`Tally::finish`] gives the summary.
#[derive(Clone, Debug)]
pub struct Tally {
    exits: Vec<ExitCount>,
    success: Option<usize>,
    trials: u64,
    timeouts: u64,
    faults: u64,
    reward_sum: f64,
    transitions_sum: f64,
    first_fault_trial: Option<u64>,
}

impl Tally {
    /// `exits`: the names `Ending::Exit(i)` refers to.
    pub fn new(exits: &[String]) -> Tally {
        Tally {
            exits: exits
                .iter()
                .map(|n| ExitCount {
                    name: n.clone(),
                    count: 0,
                })
                .collect(),
            success: exits.iter().position(|e| e == "success"),
            trials: 0,
            timeouts: 0,
            faults: 0,
            reward_sum: 0.0,
            transitions_sum: 0.0,
            first_fault_trial: None,
        }
    }

    /// Adds the next trial.
    pub fn add(&mut self, outcome: &TrialOutcome) {
        let trial = self.trials;
        self.trials += 1;
        self.reward_sum += outcome.reward;
        self.transitions_sum += f64::from(outcome.transitions);
        match outcome.ending {
            Ending::Exit(i) => {
                if let Some(e) = self.exits.get_mut(i as usize) {
                    e.count += 1;
                }
            }
            Ending::Timeout => self.timeouts += 1,
            Ending::Fault => {
                self.faults += 1;
                self.first_fault_trial.get_or_insert(trial);
            }
        }
    }

    pub fn finish(&self) -> Evaluation {
        let successes = self.success.map_or(0, |i| self.exits[i].count);
        // Every exit but `success` is a failure (an exit index outside the
        // list too, so the four counts always add up to the trials).
        let exited = self.trials - self.timeouts - self.faults;
        let n = self.trials;
        let mean = |sum: f64| if n == 0 { 0.0 } else { sum / n as f64 };
        let (lo, hi) = wilson(successes, n, Z95);
        Evaluation {
            trials: n,
            successes,
            failures: exited - successes,
            timeouts: self.timeouts,
            faults: self.faults,
            exits: self.exits.clone(),
            success_rate: if n == 0 {
                0.0
            } else {
                successes as f64 / n as f64
            },
            success_ci95: [lo, hi],
            mean_reward: mean(self.reward_sum),
            mean_transitions: mean(self.transitions_sum),
            first_fault_trial: self.first_fault_trial,
        }
    }
}

/// Trials handed to [`Problem::trials`] at a time by [`run_trials`]: all of
/// an individual's usually (so the lockstep lanes stay full to the end),
/// and a bound on the streams held at once.
pub const BATCH: u64 = 1024;

/// Trials per parallel task of [`evaluate`]: enough for the lanes, small
/// enough to spread over the threads.
const TASK: u64 = 256;

/// Runs trials `0..trials` of a prepared automaton, trial `t` on the stream
/// `stream(t)`, on this thread, [`BATCH`] at a time (the search's way: it
/// runs many automata in parallel instead).
pub fn run_trials<P: Problem>(
    problem: &P,
    prepared: &P::Prepared,
    trials: u64,
    stream: impl Fn(u64) -> Rng,
) -> Evaluation {
    let mut tally = Tally::new(problem.endings(prepared));
    let mut streams = Vec::with_capacity(BATCH.min(trials) as usize);
    let mut outcomes = Vec::with_capacity(streams.capacity());
    let mut start = 0;
    while start < trials {
        let end = trials.min(start + BATCH);
        streams.clear();
        streams.extend((start..end).map(&stream));
        problem.trials(prepared, &mut streams, &mut outcomes);
        for o in &outcomes {
            tally.add(o);
        }
        start = end;
    }
    tally.finish()
}

/// The same as [`run_trials`] for trials whose starts were drawn
/// beforehand: trial `t` from `starts[t]`, on a copy of `streams[t]` (where
/// [`Problem::start`] left it). The search draws them once per generation
/// and plays every automaton from them.
pub fn run_trials_from<P: Problem>(
    problem: &P,
    prepared: &P::Prepared,
    starts: &[P::Start],
    streams: &[Rng],
) -> Evaluation {
    let mut tally = Tally::new(problem.endings(prepared));
    let batch = BATCH as usize;
    let mut copies = Vec::with_capacity(batch.min(streams.len()));
    let mut outcomes = Vec::with_capacity(copies.capacity());
    for (starts, streams) in starts.chunks(batch).zip(streams.chunks(batch)) {
        copies.clear();
        copies.extend_from_slice(streams);
        problem.trials_from(prepared, starts, &mut copies, &mut outcomes);
        for o in &outcomes {
            tally.add(o);
        }
    }
    tally.finish()
}

/// Trials run in parallel at a time by [`evaluate`]: enough for every
/// thread, few enough that memory stays small for any number of trials.
const CHUNK: u64 = 1 << 14;

/// The same as [`run_trials`], with the batches spread over the thread pool
/// (chunk by chunk, each added in trial order).
pub fn evaluate<P: Problem>(
    problem: &P,
    prepared: &P::Prepared,
    trials: u64,
    stream: impl Fn(u64) -> Rng + Sync,
) -> Evaluation {
    let mut tally = Tally::new(problem.endings(prepared));
    let mut start = 0;
    while start < trials {
        let end = trials.min(start + CHUNK);
        let batches: Vec<Vec<TrialOutcome>> = (start..end)
            .step_by(TASK as usize)
            .collect::<Vec<u64>>()
            .into_par_iter()
            .map(|b| {
                let mut streams: Vec<Rng> = (b..end.min(b + TASK)).map(&stream).collect();
                let mut outcomes = Vec::with_capacity(streams.len());
                problem.trials(prepared, &mut streams, &mut outcomes);
                outcomes
            })
            .collect();
        for o in batches.iter().flatten() {
            tally.add(o);
        }
        start = end;
    }
    tally.finish()
}

/// Wilson score interval for `successes` out of `n` at normal quantile `z`;
/// `(0, 1)` when `n` is 0.
pub fn wilson(successes: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n = n as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}
