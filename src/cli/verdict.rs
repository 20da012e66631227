//! What an evaluation of an automaton tells its user (`fsac eval`, the end
//! of `fsac evolve`): the headline (the share of trials ending in an exit
//! that counts as success), the mean reward or cost with its interval, each
//! metric with its interval; and the warnings of a likely reward hack or
//! dead end (mostly timeouts, an exit or a state never reached, a re-test
//! far from the search's estimate), each with the `fsac eval --states`
//! line that shows it.

use crate::evolve::{Evaluation, MetricSummary};
use serde::Serialize;

/// More than this share of trials ending in `timeout` is a warning.
const TIMEOUT_SHARE: f64 = 0.5;
/// A re-test this far (relative to the larger of the two) from the search's
/// estimate, and outside the re-test's interval, is a warning.
const ESTIMATE_GAP: f64 = 0.1;

/// The headline, the reward and the metrics, one line each.
pub(super) fn summary(stats: &Evaluation) -> Vec<String> {
    let mut lines = vec![headline(stats), reward_line(stats)];
    lines.extend(stats.metrics.iter().map(|m| metric_line(m, stats.trials)));
    lines
}

fn headline(stats: &Evaluation) -> String {
    let which = match &stats.success_exits[..] {
        [] => "  (no exit counts as success: name them with `success NAME` in the automaton, or `success: NAME` in the `evolve` item)".to_string(),
        [one] if one == "success" => String::new(),
        exits => format!("  (exit {})", exits.join(" | ")),
    };
    format!(
        "success rate  {:.2}%  (95% interval {:.2}% to {:.2}%){which}",
        100.0 * stats.success_rate,
        100.0 * stats.success_ci95[0],
        100.0 * stats.success_ci95[1]
    )
}

fn reward_line(stats: &Evaluation) -> String {
    format!(
        "mean {}   {:.4}  (95% interval {:.4} to {:.4})",
        if stats.cost { "cost  " } else { "reward" },
        stats.mean_reward,
        stats.reward_ci95[0],
        stats.reward_ci95[1]
    )
}

fn metric_line(m: &MetricSummary, trials: u64) -> String {
    let value = |v: f64| match m.rate {
        true => format!("{:.2}%", 100.0 * v),
        false => format!("{v:.4}"),
    };
    let over = match m.not_counted {
        0 => String::new(),
        n => format!(
            ", over {} of {trials} trials ({n} not counted: faulted)",
            m.trials
        ),
    };
    format!(
        "metric {}  {}  (95% interval {} to {}){over}",
        m.name,
        value(m.mean),
        value(m.ci95[0]),
        value(m.ci95[1])
    )
}

/// A monitored property's violation rate, one line (`fsac eval`, the end of
/// `fsac evolve`).
pub(super) fn monitored_line(m: &crate::sim::Violations) -> String {
    format!(
        "property {} violated on {:.2}% of {} trials ({} of them; 95% CI {:.2}%..{:.2}%; monitored, faults not counted)",
        m.property,
        100.0 * m.rate,
        m.trials,
        m.violations,
        100.0 * m.ci95[0],
        100.0 * m.ci95[1]
    )
}

/// A sign that the answer may not do what the reward meant.
#[derive(Clone, Debug, Serialize)]
pub(super) struct Warning {
    /// `timeouts`, `unreached_exit`, `unvisited_state` or `estimate`.
    pub kind: &'static str,
    pub message: String,
    /// The command that shows it.
    pub look: String,
}

/// What the warnings are drawn from.
pub(super) struct Evidence<'a> {
    pub stats: &'a Evaluation,
    /// States no trial visited, by name, and of how many trials (`None`:
    /// not counted).
    pub unvisited: Option<(Vec<String>, u64)>,
    /// The search's estimate of the reward (or cost) and the re-test's.
    pub estimate: Option<(f64, f64)>,
}

/// The warnings `evidence` gives; `look` is the `fsac eval ... --states`
/// command line to show with each.
pub(super) fn warnings(evidence: &Evidence<'_>, look: &str) -> Vec<Warning> {
    let stats = evidence.stats;
    let mut out = Vec::new();
    let mut warn = |kind, message: String| {
        out.push(Warning {
            kind,
            message,
            look: look.to_string(),
        })
    };
    let n = stats.trials;
    if n > 0 && stats.timeouts as f64 > TIMEOUT_SHARE * n as f64 {
        let share = 100.0 * stats.timeouts as f64 / n as f64;
        // Whether the timeouts are where the score comes from.
        let scored = stats.timeout_reward.abs() > 0.5 * stats.mean_reward.abs();
        let what = if stats.cost { "cost" } else { "reward" };
        let why = match scored {
            true => format!(
                "they make {:.4} of the mean {what} {:.4}: the score is taken where the automaton stands at its transition limit, not where it finishes (a reward hack?)",
                stats.timeout_reward, stats.mean_reward
            ),
            false => "most trials never finish (a dead end?)".to_string(),
        };
        warn(
            "timeouts",
            format!("{share:.2}% of the trials end in `timeout`; {why}"),
        );
    }
    for e in stats.exits.iter().filter(|e| n > 0 && e.count == 0) {
        warn(
            "unreached_exit",
            format!("exit `{}` ends none of the {n} trials", e.name),
        );
    }
    if let Some((states, of)) = evidence.unvisited.as_ref().filter(|s| !s.0.is_empty()) {
        warn(
            "unvisited_state",
            format!(
                "{} never visited in {of} trials: {}",
                if states.len() == 1 {
                    "a state is"
                } else {
                    "states are"
                },
                states.join(", ")
            ),
        );
    }
    if let Some((search, retest)) = evidence.estimate {
        let gap = (search - retest).abs();
        let inside = retest_interval_holds(stats, search, retest);
        if gap > ESTIMATE_GAP * search.abs().max(retest.abs()) && gap > 0.01 && !inside {
            let what = if stats.cost { "cost" } else { "reward" };
            warn(
                "estimate",
                format!(
                    "the re-test's mean {what} {retest:.4} is far from the search's estimate {search:.4}: the search may have fitted its own worlds"
                ),
            );
        }
    }
    out
}

/// Whether `search` lies inside the 95% interval of the re-test, when the
/// re-test is `stats` itself (`fsac eval`); `false` otherwise.
fn retest_interval_holds(stats: &Evaluation, search: f64, retest: f64) -> bool {
    stats.mean_reward == retest && (stats.reward_ci95[0]..=stats.reward_ci95[1]).contains(&search)
}

/// The warnings on stderr, each with the line that shows it.
pub(super) fn print_warnings(warnings: &[Warning]) {
    for w in warnings {
        eprintln!("warning: {}", w.message);
        eprintln!("  look: {}", w.look);
    }
}

/// The search's estimate in an evolved file's header (`// Fitness 0.4873
/// over 200 trials.`, or `// Cost 0.25 over ...` for a cost).
pub(super) fn header_estimate(text: &str) -> Option<f64> {
    let line = text
        .lines()
        .take_while(|l| l.starts_with("//"))
        .map(|l| l.trim_start_matches('/').trim())
        .find_map(|l| {
            l.strip_prefix("Fitness ")
                .or_else(|| l.strip_prefix("Cost "))
        })?;
    let value: f64 = line.split_whitespace().next()?.parse().ok()?;
    value.is_finite().then_some(value)
}

/// Held-out worlds `evolve` plays its answer on to look for the warnings
/// (`fsac eval`'s worlds, seed 1): enough to see most timeouts and dead
/// states, few enough to add little to a run.
pub(super) const EVOLVE_CHECK_TRIALS: u64 = 1000;

/// The end of `fsac evolve`: plays the answer on `fsac eval`'s held-out
/// worlds (of `seed`); the evaluation (the headline, reward and metrics
/// the report shows) and the warnings, with the `fsac eval --states` line
/// for the written file (`shown`: how the user names it).
pub(super) fn after_evolve(
    problem: &crate::sim::Simulation,
    fsa: &crate::fsa::Fsa,
    result: &crate::evolve::RunResult,
    sigs: &[crate::fsa::SkillSig],
    (shown, seed): (&std::path::Path, u64),
) -> (Evaluation, Vec<Warning>) {
    let stats = problem.evaluate(fsa, EVOLVE_CHECK_TRIALS, seed);
    let usage = problem.usage(fsa, EVOLVE_CHECK_TRIALS, seed);
    let unvisited = (0..fsa.states.len())
        .filter(|&i| usage.visits.get(i) == Some(&0))
        .map(|i| crate::fsa::model::state_name(fsa, i, sigs))
        .collect();
    // The search's fitness is minus a cost: compare costs with costs.
    let sign = if stats.cost { -1.0 } else { 1.0 };
    let evidence = Evidence {
        stats: &stats,
        unvisited: Some((unvisited, usage.trials)),
        estimate: result.validation.map(|v| (sign * result.fitness, sign * v)),
    };
    let look = format!(
        "fsac eval {} --trials {EVOLVE_CHECK_TRIALS} --states",
        shown.display()
    );
    let warned = warnings(&evidence, &look);
    (stats, warned)
}
