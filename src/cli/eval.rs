//! `fsac eval` (many fresh trials of an automaton, with statistics) and
//! `fsac run` (one trial, step by step).

use super::load::{checked_fsa_reading, set_threads};
use super::trace::{self, Shown};
use super::{verdict, Format, Status};
use crate::check::Checked;
use crate::evolve::{Evaluation, Problem};
use crate::fsa::{SkillId, View};
use crate::settings::Settings;
use crate::sim::{Fault, Monitors, Simulation, Trace};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;

/// The limit when neither the command line nor the automaton gives one
/// (the search's default, which is the paper's).
const DEFAULT_LIMIT: u32 = Settings::DEFAULT.max_transitions;

/// Seed of the test worlds when `--seed` is not given (`evolve --target`
/// re-tests on the same worlds, so `fsac eval` repeats its figure).
pub(super) const DEFAULT_TEST_SEED: u64 = 1;

/// Trials whose state visits `eval` counts for its warnings without
/// `--states` (a second, traced pass: a bound on what it adds).
const USAGE_TRIALS: u64 = 1000;

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A .fsa file declaring an automaton (hand-written or evolved).
    fsa: PathBuf,
    /// Fresh trials (random worlds) to run.
    #[arg(long, default_value_t = 5000)]
    trials: u32,
    /// Seed of the test worlds; test streams never coincide with the ones evolution trains on.
    #[arg(long, default_value_t = DEFAULT_TEST_SEED)]
    seed: u64,
    /// Transition limit (default: the automaton's `limit`, else 30).
    #[arg(long)]
    limit: Option<u32>,
    /// Which automaton, when the file declares several.
    #[arg(long)]
    name: Option<String>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Which code runs skill bodies: machine code (`jit`, where the host
    /// allows it) or `closures`. Results do not depend on it. The
    /// environment variable sets it for every run that does not give it.
    #[arg(long, value_enum, env = "FSAC_ENGINE", default_value_t = super::load::EngineArg::Jit)]
    engine: super::load::EngineArg,
    /// Also count how the trials use the automaton: visits per state, and
    /// the states and edges no trial reached.
    #[arg(long)]
    states: bool,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

pub fn eval(args: EvalArgs, color: bool) -> Status {
    let (checked, idx, sim) = match simulation(&args.fsa, args.name.as_deref(), args.limit, color) {
        Ok(c) => c,
        Err(s) => return s,
    };
    let item = &checked.fsas[idx];
    let stale = super::sources::warn_stale(&args.fsa, &checked);
    let limit = sim.options().limit;
    super::load::set_engine(args.engine);
    if let Err(s) = set_threads(args.threads) {
        return s;
    }
    let stats = sim.evaluate(&item.fsa, u64::from(args.trials), args.seed);
    let first_fault = sim.first_fault(&item.fsa, &stats, args.seed);
    // Always counted, for the warnings (states no trial visited): on the
    // first `USAGE_TRIALS` trials unless `--states` asks for all.
    let counted = match args.states {
        true => u64::from(args.trials),
        false => u64::from(args.trials).min(USAGE_TRIALS),
    };
    let usage = sim.usage(&item.fsa, counted, args.seed);
    let usage = StatesReport::new(&item.fsa, &checked, &usage);
    let warnings = eval_warnings(&args, &checked, &stats, &usage);
    let monitored = monitored(&checked, idx, &sim, u64::from(args.trials), args.seed);
    let usage = args.states.then_some(usage);
    match args.format {
        Format::Json => outln!(
            "{}",
            serde_json::to_string_pretty(&Report {
                stats: &stats,
                first_fault: first_fault.as_ref(),
                states: usage.as_ref(),
                monitored: &monitored,
                stale_sources: &stale,
                warnings: &warnings,
            })
            .unwrap_or_default()
        ),
        Format::Text => {
            let pct = |n: u64| 100.0 * n as f64 / stats.trials.max(1) as f64;
            outln!(
                "{} on {} fresh worlds (seed {}, limit {limit})",
                item.fsa.name,
                stats.trials,
                args.seed
            );
            for line in verdict::summary(&stats) {
                outln!("{line}");
            }
            outln!("mean transitions {:.2}", stats.mean_transitions);
            // Every exit by its own name, then the two endings that are not exits.
            let endings: Vec<String> = stats
                .exits
                .iter()
                .map(|e| (e.name.as_str(), e.count))
                .chain([("timeout", stats.timeouts), ("fault", stats.faults)])
                .map(|(name, n)| format!("{name} {n} ({:.2}%)", pct(n)))
                .collect();
            outln!("endings       {}", endings.join(", "));
            for m in &monitored {
                outln!("{}", verdict::monitored_line(m));
            }
            if let Some(u) = &usage {
                u.print(stats.trials);
            }
            if let Some(f) = &first_fault {
                let d = f.to_diagnostic();
                eprintln!(
                    "first fault:\n{}",
                    crate::diag::render::render(&d, &checked.sources, super::render_options(color))
                );
            }
            verdict::print_warnings(&warnings);
        }
    }
    Status::Ok
}

/// The violation rates of the monitored properties (a `world(...)` atom)
/// the automaton claims (`satisfies`; an evolved file claims its evolve
/// item's), over the same trials; empty when it claims none.
fn monitored(
    checked: &Checked,
    idx: usize,
    sim: &Simulation,
    trials: u64,
    seed: u64,
) -> Vec<crate::sim::Violations> {
    let item = &checked.fsas[idx];
    let claimed: Vec<crate::check::CheckedProperty> = checked
        .proofs
        .iter()
        .filter(|l| l.skill == item.skill && l.resolved.property.is_monitored())
        .map(|l| l.resolved.clone())
        .collect();
    let monitors = Monitors::new(sim.program(), &claimed);
    if monitors.is_empty() {
        return Vec::new();
    }
    sim.monitor(&item.fsa, &monitors, trials, seed)
        .finish(&monitors)
}

/// `eval`'s warnings: mostly timeouts, exits and states never reached, and
/// a result far from the search's estimate in an evolved file's header.
fn eval_warnings(
    args: &EvalArgs,
    checked: &Checked,
    stats: &Evaluation,
    usage: &StatesReport,
) -> Vec<verdict::Warning> {
    let unvisited = usage.states.iter().filter(|s| s.visits == 0);
    let unvisited = unvisited.map(|s| s.name.clone()).collect();
    let entry = checked.sources.iter().next().map(|(_, s)| s.text.as_str());
    let evidence = verdict::Evidence {
        stats,
        unvisited: Some((unvisited, usage.trials)),
        estimate: entry
            .and_then(verdict::header_estimate)
            .map(|e| (e, stats.mean_reward)),
    };
    let name = args
        .name
        .as_ref()
        .map_or(String::new(), |n| format!(" --name {n}"));
    let look = format!(
        "fsac eval {}{name} --trials {} --seed {} --states",
        args.fsa.display(),
        args.trials,
        args.seed
    );
    verdict::warnings(&evidence, &look)
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// A .fsa file declaring an automaton.
    #[arg(required_unless_present = "replay")]
    fsa: Option<PathBuf>,
    /// Show a trial of `fsac serve --log` as a trace instead (with --trial).
    #[arg(long, value_name = "LOG", conflicts_with = "fsa")]
    replay: Option<PathBuf>,
    /// Seed of the world.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Which trial of that seed (the same numbering as `fsac eval`).
    #[arg(long, default_value_t = 0)]
    trial: u64,
    /// Transition limit (default: the automaton's `limit`, else 30).
    #[arg(long)]
    limit: Option<u32>,
    /// Which automaton, when the file declares several.
    #[arg(long)]
    name: Option<String>,
    /// Show slot values and every changed world field after each step.
    #[arg(long)]
    trace: bool,
    /// Dictate the outcomes of the first steps, as a property's counterexample
    /// lists them: `success,failure,-,success` (`-`: what the skill returns, as
    /// for a state that starts a nested automaton). Each body still runs.
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        conflicts_with = "replay"
    )]
    outcomes: Vec<String>,
    /// Which code runs skill bodies: machine code (`jit`, where the host
    /// allows it) or `closures`. Results do not depend on it. The
    /// environment variable sets it for every run that does not give it.
    #[arg(long, value_enum, env = "FSAC_ENGINE", default_value_t = super::load::EngineArg::Jit)]
    engine: super::load::EngineArg,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

/// `--outcomes` as outcome ids (`None` for `-`); an unknown name is an error
/// naming the program's outcomes.
fn dictated(
    names: &[String],
    program: &crate::check::ir::Program,
) -> Result<Vec<Option<crate::check::ir::OutcomeId>>, Status> {
    names
        .iter()
        .map(|n| {
            let n = n.trim();
            if n == "-" {
                return Ok(None);
            }
            match program.outcomes.iter().position(|o| o == n) {
                Some(i) => Ok(Some(crate::check::ir::OutcomeId(i as u32))),
                None => {
                    let hint = crate::check::suggest::did_you_mean(
                        n,
                        program.outcomes.iter().map(String::as_str),
                    )
                    .map(|h| format!("\nhelp: {h}"))
                    .unwrap_or_default();
                    eprintln!(
                        "error: `--outcomes`: no skill of the program has an outcome `{n}`{hint}"
                    );
                    Err(Status::Failed)
                }
            }
        })
        .collect()
}

pub fn run(args: RunArgs, color: bool) -> Status {
    if let Some(log) = &args.replay {
        return super::replay::replay(log, args.trial, args.trace, args.format == Format::Json);
    }
    let Some(path) = args.fsa.as_deref() else {
        return Status::Failed;
    };
    // A replay of a counterexample runs the automaton that refutes it.
    let tolerated = match args.outcomes.is_empty() {
        true => &[][..],
        false => &[crate::diag::Code::PropertyRefuted][..],
    };
    super::load::set_engine(args.engine);
    let reading = simulation_reading(path, args.name.as_deref(), args.limit, color, tolerated);
    let (checked, idx, sim) = match reading {
        Ok((c, i, s, _)) => (c, i, s),
        Err(s) => return s,
    };
    let item = &checked.fsas[idx];
    let stale = super::sources::warn_stale(path, &checked);
    let mut trace = Trace::default();
    let mut stream = Simulation::test_stream(args.seed, args.trial);
    let prepared = sim.prepare(&item.fsa);
    let result = if args.outcomes.is_empty() {
        sim.trace(&prepared, &mut stream, &mut trace)
    } else {
        let forced = match dictated(&args.outcomes, sim.program()) {
            Ok(f) => f,
            Err(s) => return s,
        };
        match sim.trace_forced(&prepared, &mut stream, &mut trace, &forced) {
            Ok(r) => r,
            Err(e) => {
                eprintln!(
                    "error: `--outcomes`: step {} runs `{}`, which has no outcome `{}` (it has {})",
                    e.step,
                    e.skill,
                    e.outcome,
                    e.declared.join(", ")
                );
                return Status::Failed;
            }
        }
    };
    let shown = Shown::new(&trace, sim.program());
    if args.format == Format::Json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&RunReport {
                shown: &shown,
                stale_sources: &stale,
            })
            .unwrap_or_default()
        );
        return Status::Ok;
    }
    let sigs = checked.table.signatures();
    // The state's parameters, in units, as its file writes them.
    let views: Vec<View> = checked
        .fsas
        .iter()
        .map(|f| View::new(&f.fsa, &sigs))
        .collect();
    let params = |automaton: &str, state: u32| -> Vec<(String, String)> {
        views
            .iter()
            .find(|v| v.name == automaton)
            .and_then(|v| v.states.get(state as usize))
            .map(|state| {
                state
                    .params
                    .iter()
                    .map(|p| (p.name.clone(), p.value.to_string()))
                    .collect()
            })
            .unwrap_or_default()
    };
    trace::print(&shown, args.trace.then_some(&params));
    if let Some(f) = &result.fault {
        eprintln!(
            "{}",
            crate::diag::render::render(
                &f.to_diagnostic(),
                &checked.sources,
                super::render_options(color)
            )
        );
    }
    Status::Ok
}

/// `fsac eval --format json`: the evaluation and the first fault, if any.
#[derive(Serialize)]
struct Report<'a> {
    #[serde(flatten)]
    stats: &'a Evaluation,
    first_fault: Option<&'a Fault>,
    #[serde(skip_serializing_if = "Option::is_none")]
    states: Option<&'a StatesReport>,
    /// Each monitored property's violation rate (`sim::monitor`).
    monitored: &'a [crate::sim::Violations],
    /// The sources that changed since the file was evolved (`fsa::format`).
    stale_sources: &'a [crate::evolved::Stale],
    /// Signs of a reward hack or a dead end (`verdict::warnings`).
    warnings: &'a [verdict::Warning],
}

/// `fsac run --format json`: the trace, and the sources that changed since
/// the file was evolved.
#[derive(Serialize)]
struct RunReport<'a> {
    #[serde(flatten)]
    shown: &'a Shown,
    stale_sources: &'a [crate::evolved::Stale],
}

/// `--states`: each state's visits, and the edges no trial took.
#[derive(Serialize)]
struct StatesReport {
    #[serde(skip)]
    trials: u64,
    states: Vec<StateVisits>,
    unused_edges: Vec<String>,
}

#[derive(Serialize)]
struct StateVisits {
    name: String,
    visits: u64,
}

impl StatesReport {
    fn new(fsa: &crate::fsa::Fsa, checked: &Checked, usage: &crate::sim::Usage) -> StatesReport {
        let view = View::new(fsa, &checked.table.signatures());
        let mut unused_edges = Vec::new();
        for (i, st) in view.states.iter().enumerate() {
            for (k, (outcome, to)) in st.edges.iter().enumerate() {
                if usage.edges[i][k] == 0 {
                    unused_edges.push(format!("{}: {outcome} -> {}", st.name, view.to_name(to)));
                }
            }
        }
        StatesReport {
            trials: usage.trials,
            states: view
                .states
                .iter()
                .zip(&usage.visits)
                .map(|(s, &visits)| StateVisits {
                    name: s.name.clone(),
                    visits,
                })
                .collect(),
            unused_edges,
        }
    }

    fn print(&self, trials: u64) {
        let used = self.states.iter().filter(|s| s.visits > 0).count();
        outln!(
            "states        {used} of {} visited (visits per trial):",
            self.states.len()
        );
        let width = self.states.iter().map(|s| s.name.len()).max().unwrap_or(0);
        for s in &self.states {
            outln!(
                "    {:<width$}  {:.3}{}",
                s.name,
                s.visits as f64 / trials.max(1) as f64,
                if s.visits == 0 {
                    "  (never visited)"
                } else {
                    ""
                }
            );
        }
        if self.unused_edges.is_empty() {
            outln!("edges         every edge was taken");
        } else {
            outln!("edges never taken:");
            for e in &self.unused_edges {
                outln!("    {e}");
            }
        }
    }
}

/// Checks `path` and builds the simulation `eval` and `run` use: every
/// skill of the table, the automaton's reward, and the limit (`limit`, else
/// the automaton's, else the default). Also the index of the automaton in
/// `Checked::fsas`.
pub(super) fn simulation(
    path: &std::path::Path,
    name: Option<&str>,
    limit: Option<u32>,
    color: bool,
) -> Result<(Checked, usize, Simulation), Status> {
    simulation_reading(path, name, limit, color, &[]).map(|(c, i, s, _)| (c, i, s))
}

/// [`simulation`] and the canonical paths of every file the check read
/// (for the guard of a command that writes).
pub(super) fn simulation_reading(
    path: &std::path::Path,
    name: Option<&str>,
    limit: Option<u32>,
    color: bool,
    tolerated: &[crate::diag::Code],
) -> Result<(Checked, usize, Simulation, Vec<std::path::PathBuf>), Status> {
    let (checked, idx, inputs) = checked_fsa_reading(path, name, color, tolerated)?;
    let item = &checked.fsas[idx];
    let program = checked.program.clone().ok_or(Status::Problems)?;
    let limit = limit.or(item.limit).unwrap_or(DEFAULT_LIMIT);
    let all: Vec<SkillId> = (0..checked.table.skills.len())
        .map(|i| SkillId(i as u32))
        .collect();
    let sim = Simulation::new(program, &all, item.reward, limit).map_err(|d| {
        eprintln!("error: {}", d.message);
        Status::Failed
    })?;
    super::load::engine_note(sim.executable());
    let sim = sim.with_success(&item.success);
    Ok((checked, idx, sim, inputs))
}
