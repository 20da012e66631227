//! Running an automaton over many trials and summarising them: the one
//! [`Evaluation`] the search, `fsac eval`, `fsac run` and the benchmarks use.
//!
//! Trials may run in parallel, but their outcomes are always added in trial
//! order, so the summary (and every float sum in it) is the same for any
//! thread count.

use crate::evolve::problem::{Ending, MetricInfo, Problem, TrialOutcome};
use crate::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// z for a two-sided 95% interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// How an automaton did over a set of trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub trials: u64,
    /// Trials that ended with an exit that counts as success (those the
    /// automaton or search declares, else the exit named `success`).
    pub successes: u64,
    /// The exits that count as success, by name.
    #[serde(default)]
    pub success_exits: Vec<String>,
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
    /// Its 95% interval (normal, from the sample variance), `[low, high]`.
    #[serde(default)]
    pub reward_ci95: [f64; 2],
    /// The part of the mean reward that trials ending in `timeout` earned
    /// (their rewards summed in trial order, over all trials).
    #[serde(default)]
    pub timeout_reward: f64,
    /// Whether the reward is a cost (the search minimised it).
    #[serde(default)]
    pub cost: bool,
    /// The problem's metrics, over the trials that did not fault.
    #[serde(default)]
    pub metrics: Vec<MetricSummary>,
    pub mean_transitions: f64,
    /// The first trial (in trial order) that ended in a fault, to show the
    /// user where: running that trial again reproduces it.
    #[serde(skip)]
    pub first_fault_trial: Option<u64>,
}

/// One metric over a set of trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    pub name: String,
    /// A `bool` metric: `mean` is the rate, `ci95` its Wilson interval.
    pub rate: bool,
    /// Trials it counted in: those that did not fault and whose metric did
    /// not fault.
    pub trials: u64,
    /// Trials that did not count (a faulted trial, a metric that faulted).
    pub not_counted: u64,
    pub mean: f64,
    /// 95% interval of the mean (Wilson for a rate, normal otherwise).
    pub ci95: [f64; 2],
}

/// A running mean and sum of squared deviations (Welford), added in order.
#[derive(Clone, Copy, Debug, Default)]
pub struct Welford {
    pub n: u64,
    /// The plain sum, in order: the mean reported is `sum / n`, as for
    /// the mean reward (Welford's running mean only feeds `m2`).
    pub sum: f64,
    pub mean: f64,
    pub m2: f64,
}

impl Welford {
    pub fn add(&mut self, x: f64) {
        self.n += 1;
        self.sum += x;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// The sample variance (0 below two values).
    pub fn variance(&self) -> f64 {
        if self.n < 2 {
            0.0
        } else {
            self.m2 / (self.n - 1) as f64
        }
    }
}

/// The 95% normal interval of a mean `mean` whose values have sample
/// variance `var`, over `n` values (`[mean, mean]` below two).
pub fn mean_ci(mean: f64, var: f64, n: u64) -> [f64; 2] {
    if n < 2 {
        return [mean, mean];
    }
    let half = Z95 * (var / n as f64).sqrt();
    [mean - half, mean + half]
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
    /// Indices into `exits` of those that count as success.
    success: Vec<usize>,
    cost: bool,
    metrics: Vec<(MetricInfo, Welford)>,
    reward: Welford,
    timeout_reward_sum: f64,
    trials: u64,
    timeouts: u64,
    faults: u64,
    reward_sum: f64,
    transitions_sum: f64,
    first_fault_trial: Option<u64>,
}

impl Tally {
    /// `exits`: the names `Ending::Exit(i)` refers to; success is the exit
    /// named `success`, and there are no metrics.
    pub fn new(exits: &[String]) -> Tally {
        Tally::with(exits, &[], &[], false)
    }

    /// The tally of a problem's trials of `prepared`: its exits, success
    /// exits, metrics and whether its reward is a cost.
    pub fn of<P: Problem>(problem: &P, prepared: &P::Prepared) -> Tally {
        let exits = problem.endings(prepared);
        Tally::with(exits, problem.success(), problem.metrics(), problem.cost())
    }

    /// `success`: the names of the exits that count as success (empty: the
    /// exit named `success`); `metrics`: what `TrialOutcome::metrics` holds.
    pub fn with(exits: &[String], success: &[String], metrics: &[MetricInfo], cost: bool) -> Tally {
        let success = if success.is_empty() {
            exits
                .iter()
                .position(|e| e == "success")
                .into_iter()
                .collect()
        } else {
            (0..exits.len())
                .filter(|&i| success.contains(&exits[i]))
                .collect()
        };
        Tally {
            success,
            cost,
            metrics: metrics
                .iter()
                .map(|m| (m.clone(), Welford::default()))
                .collect(),
            reward: Welford::default(),
            timeout_reward_sum: 0.0,
            exits: exits
                .iter()
                .map(|n| ExitCount {
                    name: n.clone(),
                    count: 0,
                })
                .collect(),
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
        self.reward.add(outcome.reward);
        for (i, (_, w)) in self.metrics.iter_mut().enumerate() {
            if let Some(v) = outcome.metrics.get(i) {
                w.add(v);
            }
        }
        self.transitions_sum += f64::from(outcome.transitions);
        match outcome.ending {
            Ending::Exit(i) => {
                if let Some(e) = self.exits.get_mut(i as usize) {
                    e.count += 1;
                }
            }
            Ending::Timeout => {
                self.timeouts += 1;
                self.timeout_reward_sum += outcome.reward;
            }
            Ending::Fault => {
                self.faults += 1;
                self.first_fault_trial.get_or_insert(trial);
            }
        }
    }

    pub fn finish(&self) -> Evaluation {
        let successes: u64 = self.success.iter().map(|&i| self.exits[i].count).sum();
        // Every exit that is not a success is a failure (an exit index outside the
        // list too, so the four counts always add up to the trials).
        let exited = self.trials - self.timeouts - self.faults;
        let n = self.trials;
        let mean = |sum: f64| if n == 0 { 0.0 } else { sum / n as f64 };
        let (lo, hi) = wilson(successes, n, Z95);
        let mean_reward = mean(self.reward_sum);
        let metrics = self
            .metrics
            .iter()
            .map(|(m, w)| {
                let avg = if w.n == 0 { 0.0 } else { w.sum / w.n as f64 };
                let ci95 = if m.rate {
                    // The values are 1.0 and 0.0, so the sum is exact.
                    let (lo, hi) = wilson(w.sum as u64, w.n, Z95);
                    [lo, hi]
                } else {
                    mean_ci(avg, w.variance(), w.n)
                };
                MetricSummary {
                    name: m.name.clone(),
                    rate: m.rate,
                    trials: w.n,
                    not_counted: n - w.n,
                    mean: avg,
                    ci95,
                }
            })
            .collect();
        Evaluation {
            trials: n,
            successes,
            success_exits: self
                .success
                .iter()
                .map(|&i| self.exits[i].name.clone())
                .collect(),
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
            mean_reward,
            reward_ci95: mean_ci(mean_reward, self.reward.variance(), n),
            timeout_reward: mean(self.timeout_reward_sum),
            cost: self.cost,
            metrics,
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
    let mut tally = Tally::of(problem, prepared);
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
    let mut tally = Tally::of(problem, prepared);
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
    let mut tally = Tally::of(problem, prepared);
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
