//! `fsac diff --eval N`: both automata on the same N fresh worlds.
//!
//! Trial `t` of each runs on the same test stream (`Simulation::test_stream`),
//! so both meet the same world; the paired difference of their successes
//! has a much narrower interval than two separate evaluations would. The
//! same holds for the reward and for each metric both declare (by name):
//! their paired differences carry a 95% interval.

use crate::evolve::{mean_ci, Ending, Problem, TrialOutcome, Welford, Z95};
use crate::fsa::Fsa;
use crate::sim::Simulation;
use rayon::prelude::*;
use serde::Serialize;

/// How many disagreeing worlds the report lists.
const FIRST: usize = 5;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Disagreement {
    /// Replay with `fsac run FILE --seed SEED --trial TRIAL`.
    pub trial: u64,
    pub old: String,
    pub new: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Behaviour {
    pub trials: u64,
    pub seed: u64,
    pub old_success_rate: f64,
    pub new_success_rate: f64,
    /// new - old, per world, averaged.
    pub difference: f64,
    /// 95% interval of the paired difference (normal approximation).
    pub difference_ci95: [f64; 2],
    pub old_mean_reward: f64,
    pub new_mean_reward: f64,
    /// 95% interval of the paired difference of the rewards, new - old.
    pub reward_difference_ci95: [f64; 2],
    /// The rewards are costs (both sides).
    pub cost: bool,
    /// Each metric both automata report, paired on the worlds where both count.
    pub metrics: Vec<PairedMetric>,
    /// Worlds on which the two end differently (another exit, a timeout, a fault).
    pub disagreements: u64,
    pub first: Vec<Disagreement>,
}

/// A metric of both automata on the same worlds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairedMetric {
    pub name: String,
    /// A `bool` metric: `old`, `new` and `difference` are rates.
    pub rate: bool,
    /// Worlds where it counted on both sides (neither trial faulted).
    pub trials: u64,
    pub old: f64,
    pub new: f64,
    /// new - old, per world, averaged.
    pub difference: f64,
    pub difference_ci95: [f64; 2],
}

/// The metrics both simulations report: (name, rate, index in old, index in new).
fn shared_metrics(old: &Simulation, new: &Simulation) -> Vec<(String, bool, usize, usize)> {
    old.metrics()
        .iter()
        .enumerate()
        .filter_map(|(i, m)| {
            let j = new.metrics().iter().position(|n| n.name == m.name)?;
            Some((m.name.clone(), m.rate, i, j))
        })
        .collect()
}

/// Whether an ending by this name counts as success in `sim`.
fn counts(sim: &Simulation, name: &str) -> bool {
    match sim.success() {
        [] => name == "success",
        names => names.iter().any(|n| n == name),
    }
}

fn ending(
    sim: &Simulation,
    prepared: &<Simulation as Problem>::Prepared,
    o: &TrialOutcome,
) -> String {
    match o.ending {
        Ending::Exit(i) => sim
            .endings(prepared)
            .get(i as usize)
            .cloned()
            .unwrap_or_else(|| format!("exit #{i}")),
        Ending::Timeout => "timeout".to_string(),
        Ending::Fault => "fault".to_string(),
    }
}

/// Trials per parallel task.
const BATCH: u64 = 256;

/// Trials held at once: batches run in parallel within a window, then are
/// summed in trial order, so memory does not grow with the trials.
const WINDOW: u64 = 64 * BATCH;

/// Runs `old` on `old_sim` and `new` on `new_sim`, trial `t` of both on the
/// test stream `t` of `seed`, for `t` in `0..trials`.
pub fn compare(
    old_sim: &Simulation,
    old: &Fsa,
    new_sim: &Simulation,
    new: &Fsa,
    trials: u64,
    seed: u64,
) -> Behaviour {
    let (po, pn) = (old_sim.prepare(old), new_sim.prepare(new));
    // Batches of trials through each simulation's lockstep path (the same
    // outcomes as one by one), spread over the threads, kept in trial order.
    let run = |sim: &Simulation, prepared: &crate::sim::PreparedFsa, from: u64| {
        let mut streams: Vec<_> = (from..trials.min(from + BATCH))
            .map(|t| Simulation::test_stream(seed, t))
            .collect();
        let mut out = Vec::with_capacity(streams.len());
        sim.trials(prepared, &mut streams, &mut out);
        out
    };
    // Running sums in trial order (the rewards' floating-point sums are the
    // same as over a list of every trial); the paired differences are -1, 0
    // or +1, so their counts give the mean and variance exactly.
    let (mut so, mut sn, mut ro, mut rn) = (0.0, 0.0, 0.0, 0.0);
    let shared = shared_metrics(old_sim, new_sim);
    let mut rewards = Welford::default();
    // Per shared metric: old values, new values, differences.
    let mut paired = vec![[Welford::default(); 3]; shared.len()];
    let (mut up, mut down) = (0u64, 0u64);
    let mut disagreements = 0;
    let mut first = Vec::new();
    let mut t = 0u64;
    for window in (0..trials).step_by(WINDOW as usize) {
        let pairs: Vec<(TrialOutcome, TrialOutcome)> = (window..trials.min(window + WINDOW))
            .step_by(BATCH as usize)
            .collect::<Vec<u64>>()
            .into_par_iter()
            .flat_map_iter(|from| {
                run(old_sim, &po, from)
                    .into_iter()
                    .zip(run(new_sim, &pn, from))
            })
            .collect();
        for (a, b) in &pairs {
            let (ea, eb) = (ending(old_sim, &po, a), ending(new_sim, &pn, b));
            let (xa, xb) = (counts(old_sim, &ea), counts(new_sim, &eb));
            so += f64::from(u8::from(xa));
            sn += f64::from(u8::from(xb));
            ro += a.reward;
            rn += b.reward;
            rewards.add(b.reward - a.reward);
            for ((_, _, i, j), w) in shared.iter().zip(paired.iter_mut()) {
                if let (Some(x), Some(y)) = (a.metrics.get(*i), b.metrics.get(*j)) {
                    w[0].add(x);
                    w[1].add(y);
                    w[2].add(y - x);
                }
            }
            up += u64::from(xb && !xa);
            down += u64::from(xa && !xb);
            if ea != eb {
                disagreements += 1;
                if first.len() < FIRST {
                    first.push(Disagreement {
                        trial: t,
                        old: ea,
                        new: eb,
                    });
                }
            }
            t += 1;
        }
    }
    let n = trials.max(1) as f64;
    let mean = (up as f64 - down as f64) / n;
    // The sum of squared deviations from the mean, n·Σd² − (Σd)² over n, in
    // integers (exact) and one division.
    let var = if trials > 1 {
        let (nn, s, s2) = (
            i128::from(trials),
            i128::from(up) - i128::from(down),
            i128::from(up + down),
        );
        (nn * s2 - s * s) as f64 / (nn * (nn - 1)) as f64
    } else {
        0.0
    };
    let half = Z95 * (var / n).sqrt();
    let avg = |w: &Welford| if w.n == 0 { 0.0 } else { w.sum / w.n as f64 };
    let metrics = shared
        .into_iter()
        .zip(&paired)
        .map(|((name, rate, _, _), [o, m, d])| PairedMetric {
            name,
            rate,
            trials: d.n,
            old: avg(o),
            new: avg(m),
            difference: avg(d),
            difference_ci95: mean_ci(avg(d), d.variance(), d.n),
        })
        .collect();
    let reward_mean = (rn - ro) / n;
    Behaviour {
        trials,
        seed,
        old_success_rate: so / n,
        new_success_rate: sn / n,
        difference: mean,
        difference_ci95: [mean - half, mean + half],
        old_mean_reward: ro / n,
        new_mean_reward: rn / n,
        reward_difference_ci95: mean_ci(reward_mean, rewards.variance(), trials),
        cost: old_sim.cost() && new_sim.cost(),
        metrics,
        disagreements,
        first,
    }
}

/// The behavioural report as text.
pub fn text(b: &Behaviour) -> String {
    let pct = |x: f64| format!("{:.1}%", 100.0 * x);
    let pts = |x: f64| format!("{:+.1}", 100.0 * x);
    let mut out = format!(
        "behaviour on {} fresh worlds (seed {}, the same worlds for both):\n",
        b.trials, b.seed
    );
    out.push_str(&format!(
        "    success {} → {}: {} points (95% interval {} to {})\n",
        pct(b.old_success_rate),
        pct(b.new_success_rate),
        pts(b.difference),
        pts(b.difference_ci95[0]),
        pts(b.difference_ci95[1])
    ));
    let d = b.new_mean_reward - b.old_mean_reward;
    out.push_str(&format!(
        "    mean {} {:.4} → {:.4}: {d:+.4} (95% interval {:+.4} to {:+.4})\n",
        if b.cost { "cost" } else { "reward" },
        b.old_mean_reward,
        b.new_mean_reward,
        b.reward_difference_ci95[0],
        b.reward_difference_ci95[1]
    ));
    for m in &b.metrics {
        let (show, diff): (&dyn Fn(f64) -> String, &dyn Fn(f64) -> String) = match m.rate {
            true => (&pct, &pts),
            false => (&|x| format!("{x:.4}"), &|x| format!("{x:+.4}")),
        };
        out.push_str(&format!(
            "    metric {} {} → {}: {}{} (95% interval {} to {})\n",
            m.name,
            show(m.old),
            show(m.new),
            diff(m.difference),
            if m.rate { " points" } else { "" },
            diff(m.difference_ci95[0]),
            diff(m.difference_ci95[1]),
        ));
    }
    if b.disagreements == 0 {
        out.push_str("    they end the same way on every world\n");
        return out;
    }
    out.push_str(&format!(
        "    they end differently on {} worlds; the first (replay: `fsac run FILE --seed {} --trial T`):\n",
        b.disagreements, b.seed
    ));
    for d in &b.first {
        out.push_str(&format!(
            "        trial {}: {} → {}\n",
            d.trial, d.old, d.new
        ));
    }
    out
}
