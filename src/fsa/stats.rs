//! Evaluation statistics over many trials (`fsac eval`): endings, success
//! rate with a 95% Wilson interval, mean reward and transitions, first fault.

use crate::sim::api::{Ending, TrialOutcome};
use crate::sim::interp::Fault;
use serde::Serialize;

/// z for a two-sided 95% interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The summary of an evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalStats {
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
    pub mean_reward: f64,
    pub mean_transitions: f64,
    /// The first fault seen, to show the user where it happened.
    pub first_fault: Option<Fault>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExitCount {
    pub name: String,
    pub count: u64,
}

/// Accumulates trial outcomes; `finish` gives the summary.
#[derive(Clone, Debug)]
pub struct StatsBuilder {
    exits: Vec<ExitCount>,
    success: Option<usize>,
    trials: u64,
    timeouts: u64,
    faults: u64,
    reward_sum: f64,
    transitions_sum: f64,
    first_fault: Option<Fault>,
}

impl StatsBuilder {
    /// `exits`: the names `Ending::Exit(i)` refers to.
    pub fn new(exits: &[String]) -> StatsBuilder {
        StatsBuilder {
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
            first_fault: None,
        }
    }

    /// Adds one trial; `fault` is its fault when the executor reported one.
    pub fn add(&mut self, outcome: &TrialOutcome, fault: Option<&Fault>) {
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
            Ending::Fault => self.faults += 1,
        }
        if self.first_fault.is_none() {
            self.first_fault = fault.cloned();
        }
    }

    pub fn finish(&self) -> EvalStats {
        let successes = self.success.map_or(0, |i| self.exits[i].count);
        // Every exit but `success` is a failure (an exit index outside the
        // list too, so the four counts always add up to the trials).
        let exited = self.trials - self.timeouts - self.faults;
        let n = self.trials;
        let mean = |sum: f64| if n == 0 { 0.0 } else { sum / n as f64 };
        let (lo, hi) = wilson(successes, n, Z95);
        EvalStats {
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
            first_fault: self.first_fault.clone(),
        }
    }
}

impl EvalStats {
    /// Summarises outcomes (with their faults, if known).
    pub fn from_outcomes<'a>(
        exits: &[String],
        outcomes: impl IntoIterator<Item = (&'a TrialOutcome, Option<&'a Fault>)>,
    ) -> EvalStats {
        let mut b = StatsBuilder::new(exits);
        for (o, f) in outcomes {
            b.add(o, f);
        }
        b.finish()
    }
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
