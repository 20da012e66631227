//! `fsac evolve`: search for an automaton, show progress, write it back as source,
//! with per-generation statistics and resumable checkpoints.

use super::fs::{guard_writes, probe_write, write_atomic, FsLoader};
use super::load::checked_reading;
use super::Status;
use crate::check::suggest::did_you_mean;
use crate::evolve::islands::Exchange;
use crate::evolve::search::{load_checkpoint, save_checkpoint, Search};
use crate::evolve::{Evaluation, GenerationStats, Genome, IslandStats, RunResult};
use crate::evolved::{self, Found, Place};
use crate::settings::{self, setting_info, SETTINGS};
use crate::sim::Simulation;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, Args)]
pub struct EvolveArgs {
    /// The spec: a .fsa file with an `evolve` item.
    #[arg(required_unless_present = "list_settings")]
    spec: Option<PathBuf>,
    /// Where to write the best automaton (default: the spec's directory, `<evolve name, lower case>.evolved.fsa`).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Which `evolve` item to run, when the spec has several.
    #[arg(long)]
    name: Option<String>,
    /// Run seed (overrides the item's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Generations to run (overrides the item's `generations`).
    #[arg(long)]
    generations: Option<u64>,
    /// Any other setting, as KEY=VALUE (e.g. `--set population=100`); repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print every setting (key, values, default, meaning) and exit; no spec needed.
    #[arg(long)]
    list_settings: bool,
    /// How --list-settings prints: an aligned table, or the page docs/settings.md.
    #[arg(long, value_enum, default_value_t = ListFormat::Text, requires = "list_settings")]
    format: ListFormat,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Save the whole run state to DIR/checkpoint.json every --checkpoint-every generations.
    #[arg(long, value_name = "DIR")]
    checkpoint: Option<PathBuf>,
    /// Generations between checkpoints.
    #[arg(long, default_value_t = 10)]
    checkpoint_every: u64,
    /// Continue the run saved in DIR/checkpoint.json (same spec); it ends exactly as an uninterrupted run.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// One island per MPI rank: `mpirun -n K fsac evolve SPEC --islands` (an fsac
    /// built with `--features mpi`; docs/scale.md). Sets `islands` to K; rank 0 writes every file.
    #[arg(long)]
    islands: bool,
    /// Stop as soon as the best automaton (the one the run would write)
    /// succeeds on at least RATE of --retest-trials held-out worlds: `93%` or `0.93`.
    #[arg(long, value_name = "RATE", value_parser = parse_rate, allow_hyphen_values = true)]
    target: Option<f64>,
    /// Generations between re-tests with --target (also the last generation).
    #[arg(long, value_name = "N", default_value_t = 5, requires = "target",
          value_parser = clap::value_parser!(u64).range(1..))]
    retest_every: u64,
    /// Held-out worlds of each re-test with --target (`fsac eval`'s worlds: seed 1).
    #[arg(long, value_name = "T", default_value_t = 5000, requires = "target",
          value_parser = clap::value_parser!(u32).range(1..))]
    retest_trials: u32,
}

/// A success rate as `93%` or `0.93`, above 0 and at most 1; a bare number
/// above 1 is refused rather than guessed to be a percentage.
fn parse_rate(text: &str) -> Result<f64, String> {
    let text = text.trim();
    let (number, scale) = match text.strip_suffix('%') {
        Some(n) => (n.trim(), 100.0),
        None => (text, 1.0),
    };
    let value = number
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| {
            format!("`{text}` is not a rate: write a percentage like 93% or a fraction like 0.93")
        })?;
    let rate = value / scale;
    if scale == 1.0 && value > 1.0 && value <= 100.0 {
        return Err(format!(
            "`{text}` is above 1: write {value}% for a percentage, or a fraction like 0.93"
        ));
    }
    if !(rate > 0.0 && rate <= 1.0) {
        return Err(format!(
            "`{text}` is not a rate between 0 (excluded) and 100% (or 1)"
        ));
    }
    Ok(rate)
}

/// A rate as a percentage without trailing zeros: `93%`, `92.5%`.
fn percent(rate: f64) -> String {
    let text = format!("{:.2}", 100.0 * rate);
    let text = text.trim_end_matches('0').trim_end_matches('.');
    format!("{text}%")
}

/// `5000` as `5,000`.
fn grouped(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The answer the run would write at some generation, and how it did on
/// the held-out worlds of `fsac eval` (its default seed).
struct Retest {
    generation: u64,
    result: RunResult,
    eval: Evaluation,
    /// At or above the target.
    reached: bool,
}

/// What a re-test computed, for the next one.
#[derive(Default)]
struct Memo {
    validated: Vec<(Genome, f64)>,
    held_out: Option<(Genome, Evaluation)>,
}

impl Retest {
    /// `memo`: the scores of the last re-test, which the next one reuses for
    /// the genomes it meets again (the same trials give the same scores).
    fn of(
        search: &Search<'_, Simulation>,
        problem: &Simulation,
        name: &str,
        (target, trials): (f64, u32),
        memo: &mut Memo,
    ) -> Option<Retest> {
        let result = search.finish_with(&mut memo.validated)?;
        let eval = match &memo.held_out {
            Some((genome, eval)) if *genome == result.best => eval.clone(),
            _ => {
                let fsa = crate::evolve::automaton(problem, &result.best, name);
                let seed = super::eval::DEFAULT_TEST_SEED;
                problem.evaluate(&fsa, u64::from(trials), seed)
            }
        };
        memo.held_out = Some((result.best.clone(), eval.clone()));
        // Counted in trials, so that 93% of 5,000 is 4,650 exactly.
        let reached = eval.successes as f64 >= target * eval.trials as f64 - 1e-9;
        Some(Retest {
            generation: search.state().generation,
            result,
            eval,
            reached,
        })
    }

    fn figure(&self) -> String {
        format!(
            "{:.2}% on {} held-out worlds",
            100.0 * self.eval.success_rate,
            grouped(self.eval.trials)
        )
    }
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum ListFormat {
    Text,
    Markdown,
}

pub fn run(args: EvolveArgs, color: bool) -> Status {
    if args.list_settings {
        out!(
            "{}",
            match args.format {
                ListFormat::Text => settings::text(),
                ListFormat::Markdown => settings::markdown(),
            }
        );
        return Status::Ok;
    }
    let world = match args.islands {
        true => match super::mpi::join() {
            Ok(world) => Some(world),
            Err(e) => return fail(e),
        },
        false => None,
    };
    let exchange = world.as_ref().map(|w| w as &dyn Exchange);
    let status = match evolve(args, color, exchange) {
        Ok(status) => status,
        Err(status) => status,
    };
    if let Some(world) = &world {
        if status != Status::Ok && world.size() > 1 {
            // The other ranks may be waiting at a barrier: end them all.
            world.abort(status as i32);
        }
    }
    status
}

fn fail(message: impl std::fmt::Display) -> Status {
    eprintln!("error: {message}");
    Status::Failed
}

fn evolve(
    args: EvolveArgs,
    color: bool,
    exchange: Option<&dyn Exchange>,
) -> Result<Status, Status> {
    let begun = Instant::now();
    // In a distributed run only rank 0 writes files and shows progress.
    let lead = exchange.is_none_or(|ex| ex.rank() == 0);
    // clap requires a spec unless --list-settings, which `run` handled.
    let spec = args.spec.clone().ok_or(Status::Failed)?;
    let (checked, inputs, spec_root) = checked_reading(&spec, color)?;
    let item = match (&args.name, checked.evolve.len()) {
        (None, 1) => &checked.evolve[0],
        (None, 0) => {
            return Err(fail(format!(
                "`{}` has no `evolve` item; add one naming the world, skills and reward",
                spec.display()
            )))
        }
        (None, _) => {
            return Err(fail(
                "the spec has several `evolve` items; choose one with --name",
            ))
        }
        (Some(n), _) => checked
            .evolve
            .iter()
            .find(|e| &e.name == n)
            .ok_or_else(|| fail(format!("no `evolve {n}` in the spec")))?,
    };

    // The item's settings (defaults applied by the checker), then the command line.
    let mut settings = item.settings.clone();
    if let Some(seed) = args.seed {
        settings.seed = seed;
    }
    if let Some(g) = args.generations {
        settings.generations = g;
    }
    for set in &args.sets {
        let (key, value) = set
            .split_once('=')
            .ok_or_else(|| fail(format!("`--set {set}`: expected KEY=VALUE")))?;
        let key = key.trim();
        settings.set_text(key, value.trim()).map_err(|e| {
            let help = match setting_info(key) {
                Some(_) => String::new(),
                None => {
                    let hint = did_you_mean(key, SETTINGS.iter().map(|s| s.key));
                    let hint = hint.unwrap_or("`fsac evolve --list-settings` lists them".into());
                    format!("\nhelp: {hint}")
                }
            };
            fail(format!("`--set {set}`: {e}{help}"))
        })?;
    }

    // The checker refused an item whose own sizes are too large; `--set` may
    // make them so, and the first generation would abort the run.
    let genes = item
        .skills
        .iter()
        .filter_map(|id| checked.table.skills.get(id.0 as usize))
        .map(|row| row.genes)
        .max()
        .unwrap_or(0);
    if let Some(why) = crate::check::limits::generation_too_large(
        settings.population,
        settings.initial_states,
        genes,
    ) {
        return Err(fail(format!(
            "{why}\nhelp: set a smaller `population` or `initial_states`"
        )));
    }

    if let Some(ex) = exchange {
        if settings.islands != 1 && settings.islands != ex.size() {
            return Err(fail(format!(
                "`--islands` runs one island per rank: {} ranks, but the settings ask for islands = {}",
                ex.size(),
                settings.islands
            )));
        }
        settings.islands = ex.size();
    }

    let default = spec.with_file_name(format!("{}.evolved.fsa", item.name.to_lowercase()));
    let output = args.output.clone().unwrap_or_else(|| default.clone());
    // `-o -`: the automaton goes to stdout, the statistics beside the default output.
    let to_stdout = output.as_os_str() == "-";
    let stats_path = if to_stdout { &default } else { &output }.with_extension("stats.csv");
    let islands_path = stats_path.with_extension("").with_extension("islands.csv");
    // One guard for every file the run writes and reads, before any work: no
    // output replaces an input (the resumed checkpoint too) or another output.
    let checkpoint_path = args.checkpoint.as_ref().map(|d| d.join("checkpoint.json"));
    let resume_path = args.resume.as_ref().map(|d| d.join("checkpoint.json"));
    let mut written: Vec<&Path> = vec![&stats_path, &islands_path];
    if !to_stdout {
        written.insert(0, &output);
    }
    let hint = |e: String| match e.contains("would replace") {
        true => fail(format!("{e} (the default is `{}`)", default.display())),
        false => fail(e),
    };
    let resumed: Vec<PathBuf> = resume_path
        .iter()
        .filter_map(|p| std::fs::canonicalize(p).ok())
        .collect();
    // The checkpoint may replace the one it resumes from: that is how a run goes on.
    guard_writes(&written, &[inputs.as_slice(), &resumed].concat()).map_err(hint)?;
    let mut all = written.clone();
    all.extend(checkpoint_path.as_deref());
    guard_writes(&all, &inputs).map_err(hint)?;
    // Check now that the automaton can be written where asked, not after an hour of search.
    let out_parent = output
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !to_stdout && !out_parent.exists() {
        std::fs::create_dir_all(out_parent).map_err(|e| {
            fail(format!(
                "cannot create the output folder `{}`: {e}",
                out_parent.display()
            ))
        })?;
    }
    for path in &written {
        probe_write(path).map_err(fail)?;
    }
    let out_dir = absolute(out_parent).map_err(fail)?;
    let locate =
        |file: &str| std::fs::canonicalize(file).map_err(|e| format!("cannot find `{file}`: {e}"));
    let place = Place {
        root: super::fs::project_root(&out_dir.join("x.fsa")),
        dir: out_dir,
        spec_root,
        locate: &locate,
    };
    evolved::use_lines(&checked, item, &place, None).map_err(fail)?;

    super::load::set_threads(args.threads)?;

    let program = checked.program.clone().ok_or(Status::Problems)?;
    let problem = Simulation::new(program, &item.skills, item.reward, settings.max_transitions)
        .map_err(|d| fail(d.message))?;

    let mut search = match &resume_path {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| fail(format!("cannot read `{}`: {e}", path.display())))?;
            let cannot = |e: String| fail(format!("cannot resume from `{}`: {e}", path.display()));
            let mut state = load_checkpoint(&text).map_err(cannot)?;
            // A resumed run may be extended; everything else must stay as it was.
            state.settings.generations = args.generations.unwrap_or(state.settings.generations);
            // A checkpoint is a file anyone may have edited: its settings and
            // counters are held to the bounds the checker holds a spec to.
            state
                .settings
                .check_bounds()
                .map_err(|e| cannot(format!("its settings: {e}")))?;
            let most = match setting_info("generations").map(|s| s.kind) {
                Some(settings::SettingKind::Int { max, .. }) => max as u64,
                _ => u64::MAX,
            };
            if state.generation > most {
                return Err(cannot(format!(
                    "its `generation` {} is outside 0..{most} (the bounds of `generations`)",
                    state.generation
                )));
            }
            Search::resume(&problem, state).map_err(cannot)?
        }
        None => {
            settings.check_bounds().map_err(fail)?;
            Search::new(&problem, settings.clone()).map_err(fail)?
        }
    };
    if let Some(ex) = exchange {
        search = search.with_exchange(ex).map_err(fail)?;
    }
    let settings = search.settings().clone();

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // The first Ctrl-C stops after the current generation and writes the
        // best so far; a second one quits at once (the output file is only
        // ever replaced by a rename, so it is never left half-written). If a
        // handler cannot be installed, Ctrl-C simply kills the run as usual.
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\nstopping after this generation (Ctrl-C again to quit now)");
        });
    }

    // A world that cannot be drawn, or a reward that is never finite, makes
    // every trial fault whatever the automaton: say so now, not after the run.
    if let Some(f) = problem.world_and_reward_fault(20, settings.seed) {
        return Err(all_faulted(
            &checked,
            &f,
            color,
            "before the search, 20 of 20 worlds",
        ));
    }
    // The file the run will write must check where it goes: try it now with
    // an automaton of every skill, not after the search.
    if let Some((fsa, run)) = probe(&problem, &item.name) {
        let found = Found {
            fsa: &fsa,
            run: &run,
            settings: &settings,
            spec: &spec,
        };
        let name = output.to_string_lossy().into_owned();
        let written = evolved::assemble(
            &checked,
            item,
            &found,
            &place,
            &name,
            &FsLoader::in_project(&output, &place.spec_root),
        )
        .map_err(fail)?;
        if written.recheck.has_errors() {
            // Only the errors: the trial automaton's own warnings (states it
            // cannot reach) say nothing about the spec.
            let errors: Vec<_> = written
                .recheck
                .diagnostics
                .iter()
                .filter(|d| d.is_error())
                .cloned()
                .collect();
            eprintln!(
                "{}",
                crate::diag::render::render_all(
                    &errors,
                    &written.recheck.sources,
                    super::render_options(color)
                )
            );
            return Err(fail(format!(
                "the evolved automaton would not check as `{name}` (a trial file shows why above); change the output, the `evolve` item's name or the spec, then run again"
            )));
        }
    }

    let bar = if args.quiet || !lead {
        ProgressBar::hidden()
    } else {
        // Generations as the spec counts them: 0 (the random start) to `generations`.
        let bar = ProgressBar::new(settings.generations);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} gen {pos}/{len} [{bar:30}] {msg} | {elapsed} elapsed, {prefix} left",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar
    };
    bar.set_position(search.state().generation.min(settings.generations));
    let started = Instant::now();
    let evals_at_start = search.state().evaluations;
    if let Some(dir) = args.checkpoint.as_ref().filter(|_| lead) {
        std::fs::create_dir_all(dir)
            .map_err(|e| fail(format!("cannot create `{}`: {e}", dir.display())))?;
    }
    // With --target, the answer is re-tested at every generation that is a
    // multiple of --retest-every (whatever generation the run started from,
    // so a resumed run stops where the uninterrupted one did) and at the last.
    let every = args.retest_every.max(1);
    let mut retested: Option<Retest> = None;
    let mut memo = Memo::default();
    let mut retest = |search: &Search<'_, Simulation>, bar: &ProgressBar| -> Option<Retest> {
        let goal = (args.target?, args.retest_trials);
        let r = Retest::of(search, &problem, &item.name, goal, &mut memo)?;
        let line = format!(
            "re-test at generation {}: {} ({:.1} s)",
            r.generation,
            r.figure(),
            begun.elapsed().as_secs_f64()
        );
        // Above the bar on a terminal; a line each in a log. Under MPI
        // every rank re-tests (each holds the whole run, so all decide
        // alike, with no message); rank 0 reports.
        match (args.quiet || !lead, bar.is_hidden()) {
            (true, _) => {}
            (false, true) => eprintln!("{line}"),
            (false, false) => bar.println(line),
        }
        Some(r)
    };
    let generation = search.state().generation;
    if !search.state().population.is_empty() && generation > 0 && generation.is_multiple_of(every) {
        // Resumed at a re-test generation: the uninterrupted run re-tested here too.
        retested = retest(&search, &bar);
    }
    let reached = |r: &Option<Retest>| r.as_ref().is_some_and(|r| r.reached);
    // Every rank stops at the same generation when any of them is asked to.
    let mut halted = false;
    while !search.is_done() && !reached(&retested) {
        if search.any_rank(stop.load(Ordering::SeqCst)) {
            halted = true;
            break;
        }
        let stats = search.step();
        let rate =
            (stats.evaluations - evals_at_start) as f64 / started.elapsed().as_secs_f64().max(1e-9);
        bar.set_position(stats.generation);
        let faults = if stats.faults > 0 {
            format!(
                " | {:.1}% of trials faulted",
                100.0 * stats.faults as f64 / stats.trials.max(1) as f64
            )
        } else {
            String::new()
        };
        if (stats.generation > 0 && stats.generation.is_multiple_of(every)) || search.is_done() {
            retested = retest(&search, &bar).or(retested);
        }
        let shown = match &retested {
            Some(r) => format!(
                " | re-test {:.2}% (gen {})",
                100.0 * r.eval.success_rate,
                r.generation
            ),
            None => String::new(),
        };
        bar.set_message(format!(
            "best {:.4} mean {:.4} | {} states | {:.0} trials/s{faults}{shown}",
            stats.best, stats.mean, stats.best_states, rate
        ));
        bar.set_prefix(time_left(&search.state().history, settings.generations));
        if lead {
            write_stats(&stats_path, &search.state().history).map_err(fail)?;
            write_islands(&islands_path, &search.state().island_history).map_err(fail)?;
        }
        if stats.trials > 0 && stats.faults == stats.trials {
            bar.finish_and_clear();
            let best = search
                .best()
                .map(|b| crate::evolve::automaton(&problem, &b.genome, &item.name));
            let fault = best.and_then(|fsa| {
                let ev = problem.evaluate(&fsa, 20, settings.seed);
                problem.first_fault(&fsa, &ev, settings.seed)
            });
            let what = format!(
                "in generation {}, {} of {} trials",
                stats.generation, stats.faults, stats.trials
            );
            return Err(match fault {
                Some(f) => all_faulted(&checked, &f, color, &what),
                None => fail(format!(
                    "{what} ended in a fault; the search cannot learn from them"
                )),
            });
        }
        if let Some(dir) = args.checkpoint.as_ref().filter(|_| lead) {
            if stats.generation % args.checkpoint_every.max(1) == 0
                || search.is_done()
                || reached(&retested)
            {
                let text = save_checkpoint(search.state()).map_err(fail)?;
                write_atomic(&dir.join("checkpoint.json"), text.as_bytes())
                    .map_err(|e| fail(format!("cannot write checkpoint: {e}")))?;
            }
        }
    }
    bar.finish_and_clear();
    let stopped = halted || stop.load(Ordering::SeqCst);
    if search.state().population.is_empty() {
        // Stopped before generation 0 was scored: score it so there is an answer.
        search.step();
    }
    if !lead {
        return Ok(Status::Ok);
    }
    if stopped {
        if let Some(dir) = &args.checkpoint {
            let text = save_checkpoint(search.state()).map_err(fail)?;
            write_atomic(&dir.join("checkpoint.json"), text.as_bytes())
                .map_err(|e| fail(format!("cannot write checkpoint: {e}")))?;
        }
    }
    // With --target the answer is re-tested once more if the last re-test
    // was not of this generation (a Ctrl-C, a resumed run at its end).
    if args.target.is_some()
        && retested.as_ref().map(|r| r.generation) != Some(search.state().generation)
    {
        retested = retest(&search, &bar).or(retested);
    }
    let result = match &retested {
        Some(r) => Some(r.result.clone()),
        None => search.finish(),
    }
    .ok_or_else(|| fail("the search produced no automaton"))?;
    let fsa = crate::evolve::automaton(&problem, &result.best, &item.name);
    let name = output.to_string_lossy().into_owned();
    // The header names the spec as the output's folder sees it, whatever the working directory.
    let shown = std::fs::canonicalize(&spec)
        .map(|s| PathBuf::from(evolved::relative(&place.dir, &s)))
        .unwrap_or_else(|_| spec.clone());
    let found = Found {
        fsa: &fsa,
        run: &result,
        settings: &settings,
        spec: &shown,
    };
    let loader = FsLoader::in_project(&output, &place.spec_root);
    let written =
        evolved::assemble(&checked, item, &found, &place, &name, &loader).map_err(fail)?;
    // What we write must be ordinary source: it was checked as a user would.
    let broken = written.recheck.has_errors();
    if broken {
        eprintln!("internal error: the emitted automaton does not check; writing it anyway for a bug report");
    }
    let text = written.text;
    write_atomic(&output, text.as_bytes())
        .map_err(|e| fail(format!("cannot write `{}`: {e}", output.display())))?;
    write_stats(&stats_path, &search.state().history).map_err(fail)?;
    write_islands(&islands_path, &search.state().island_history).map_err(fail)?;

    let last = search.state().history.last();
    eprintln!(
        "{} generation {}: best fitness {:.4} ({} states){}",
        if stopped || reached(&retested) {
            "stopped at"
        } else {
            "finished"
        },
        result.generation,
        result.fitness,
        fsa.states.len(),
        result.validation.map_or(String::new(), |v| format!(
            ", {v:.4} on {} re-test trials",
            settings.final_trials
        )),
    );
    if let Some(last) = last {
        eprintln!("{} trials in {:.1} s", last.evaluations, last.elapsed);
    }
    if to_stdout {
        eprintln!("wrote the automaton to stdout and {}", stats_path.display());
    } else {
        eprintln!("wrote {} and {}", output.display(), stats_path.display());
        if !search.state().island_history.is_empty() {
            eprintln!("per-island statistics: {}", islands_path.display());
        }
        // A `project` line back to a folder outside the output's repository
        // is refused when the file is checked alone: say how to name it.
        let boundary = super::fs::project_boundary(&place.dir);
        let has_line = text.lines().any(|l| l.starts_with("project \""));
        let flag = match has_line && !place.spec_root.starts_with(&boundary) {
            true => format!(" --project {}", place.spec_root.display()),
            false => String::new(),
        };
        if !flag.is_empty() {
            eprintln!(
                "note: `{}` is outside the spec's project and its repository: give the project on the command line when you check or run it ({})",
                output.display(),
                flag.trim()
            );
        }
        eprintln!(
            "re-test it: fsac eval{flag} {} --trials 5000",
            output.display()
        );
    }
    if let (Some(target), Some(r)) = (args.target, &retested) {
        let secs = begun.elapsed().as_secs_f64();
        if r.reached {
            eprintln!(
                "target {} reached at generation {}: {} after {secs:.1} s",
                percent(target),
                r.generation,
                r.figure()
            );
        } else {
            eprintln!(
                "target {} not reached by generation {}: the best re-tests at {} after {secs:.1} s",
                percent(target),
                r.generation,
                r.figure()
            );
        }
    }
    Ok(if broken {
        Status::Failed
    } else if args.target.is_some() && !reached(&retested) {
        // Like a failed check: the run worked, but the automaton is not good enough.
        Status::Problems
    } else {
        Status::Ok
    })
}

fn absolute(path: &Path) -> Result<PathBuf, String> {
    std::fs::canonicalize(path).map_err(|e| {
        format!(
            "cannot use `{}` as the output directory: {e}",
            path.display()
        )
    })
}

/// An automaton with one state of each skill the search may use (every
/// outcome back to the first state) and a run result for it: what `evolve`
/// will write at most, made before the search to see that it checks.
fn probe(problem: &Simulation, name: &str) -> Option<(crate::fsa::Fsa, crate::evolve::RunResult)> {
    use crate::evolve::Problem;
    use crate::fsa::{Fsa, State, Target};
    let states = problem
        .skills()
        .iter()
        .zip(1..)
        .map(|(sig, number)| State {
            number,
            skill: sig.id,
            values: sig.decode(&vec![0.5; sig.n_genes()]),
            next: vec![Target::State(0); sig.wired.len()],
            name: None,
        })
        .collect();
    let fsa = Fsa {
        name: name.to_string(),
        exits: problem.exits().to_vec(),
        start: 0,
        states,
    };
    let shape = crate::evolve::Shape::from_skills(problem.skills());
    let best = crate::evolve::Genome::from_fsa(&fsa, &shape).ok()?;
    let run = crate::evolve::RunResult {
        best,
        fitness: 0.0,
        validation: None,
        candidates: 1,
        generation: 0,
        stopped: false,
    };
    Some((fsa, run))
}

/// Every trial faulted: the fault as a diagnostic, and why the run stops.
fn all_faulted(
    checked: &crate::check::Checked,
    fault: &crate::sim::Fault,
    color: bool,
    what: &str,
) -> Status {
    eprintln!(
        "{}",
        crate::diag::render::render(
            &fault.to_diagnostic(),
            &checked.sources,
            super::render_options(color)
        )
    );
    fail(format!(
        "{what} ended in a fault (the first is shown above); a faulted trial scores nothing, so the search cannot learn: fix it and run again"
    ))
}

/// Time left from the last generations' pace (automata shrink as a run
/// goes on, so the first generations are slower than the rest).
fn time_left(history: &[GenerationStats], generations: u64) -> String {
    const RECENT: usize = 10;
    let (Some(last), true) = (history.last(), history.len() >= 2) else {
        return "?".into();
    };
    let from = &history[history.len().saturating_sub(RECENT + 1)];
    let steps = (last.generation - from.generation).max(1) as f64;
    let per = (last.elapsed - from.elapsed) / steps;
    let left = per * generations.saturating_sub(last.generation) as f64;
    let secs = left.round() as u64;
    if secs >= 3600 {
        format!("{}h{:02}m", secs / 3600, secs % 3600 / 60)
    } else if secs >= 60 {
        format!("{}m{:02}s", secs / 60, secs % 60)
    } else {
        format!("{secs}s")
    }
}

fn write_stats(path: &Path, history: &[GenerationStats]) -> Result<(), String> {
    write_csv(
        path,
        GenerationStats::CSV_HEADER,
        history.iter().map(|s| s.csv_row()),
    )
}

/// The per-island statistics, `*.islands.csv`, with more than one island.
fn write_islands(path: &Path, history: &[IslandStats]) -> Result<(), String> {
    if history.is_empty() {
        return Ok(());
    }
    write_csv(
        path,
        IslandStats::CSV_HEADER,
        history.iter().map(|s| s.csv_row()),
    )
}

fn write_csv(path: &Path, header: &str, rows: impl Iterator<Item = String>) -> Result<(), String> {
    let mut out = format!("{header}\n");
    for row in rows {
        out.push_str(&row);
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())
        .map_err(|e| format!("cannot write `{}`: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gen(generation: u64, elapsed: f64) -> GenerationStats {
        GenerationStats {
            generation,
            best: 0.0,
            mean: 0.0,
            worst: 0.0,
            best_states: 1,
            mean_states: 1.0,
            evaluations: 0,
            trials: 0,
            faults: 0,
            elapsed,
        }
    }

    #[test]
    fn time_left_follows_the_recent_pace() {
        // Early generations took 10 s each, the last ten 1 s each: 90 left at 1 s.
        let mut history: Vec<GenerationStats> = (0..=5).map(|g| gen(g, 10.0 * g as f64)).collect();
        for g in 6..=15 {
            history.push(gen(g, 50.0 + (g - 5) as f64));
        }
        assert_eq!(time_left(&history, 105), "1m30s");
        assert_eq!(time_left(&history[..1], 105), "?");
    }

    #[test]
    fn rates_read_as_percentages_or_fractions() {
        assert_eq!(parse_rate("93%"), Ok(0.93));
        assert_eq!(parse_rate("0.93"), Ok(0.93));
        assert_eq!(parse_rate("100%"), Ok(1.0));
        assert_eq!(parse_rate("12.5 %"), Ok(0.125));
        for bad in ["93", "0", "0%", "101%", "-1", "inf", "", "%"] {
            assert!(parse_rate(bad).is_err(), "{bad}");
        }
        assert_eq!(percent(0.93), "93%");
        assert_eq!(percent(0.925), "92.5%");
        assert_eq!(grouped(5000), "5,000");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(1_234_567), "1,234,567");
    }
}
