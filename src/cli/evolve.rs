//! `fsac evolve`: search for an automaton, show progress, write it back as source,
//! with per-generation statistics and resumable checkpoints.
//!
//! The run itself is the library's loop (`evolve::run`); this file reads the
//! arguments, checks before the search what it can, draws the loop's events
//! (the progress bar, re-test lines) and writes the files they call for.

use super::fs::{guard_writes, probe_write, write_atomic, FsLoader};
use super::load::checked_reading;
use super::Status;
use crate::check::suggest::did_you_mean;
use crate::evolve::islands::Exchange;
use crate::evolve::run::{Answer, Control, End, Event, Retest, Run, RunConfig, Target};
use crate::evolve::search::{load_checkpoint, save_checkpoint, Search};
use crate::evolve::{GenerationStats, IslandStats, RunResult, RunState};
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
    /// How the end of the run is reported on stdout: `text` (nothing: the report
    /// is on stderr) or `json` (the report as one JSON document; not with `-o -`).
    /// With --list-settings: an aligned table (`text`) or the page docs/settings.md (`markdown`).
    #[arg(long, value_enum, default_value_t = OutFormat::Text)]
    format: OutFormat,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Which code runs skill bodies: machine code (`jit`, where the host
    /// allows it) or `closures`. Results do not depend on it. The
    /// environment variable sets it for every run that does not give it.
    #[arg(long, value_enum, env = "FSAC_ENGINE", default_value_t = super::load::EngineArg::Jit)]
    engine: super::load::EngineArg,
    /// Save the whole run state to DIR/checkpoint.json every --checkpoint-every generations.
    #[arg(long, value_name = "DIR")]
    checkpoint: Option<PathBuf>,
    /// Generations between checkpoints.
    #[arg(long, default_value_t = 10)]
    checkpoint_every: u64,
    /// Continue the run saved in DIR/checkpoint.json (same spec); it ends exactly as an uninterrupted run.
    #[arg(long, value_name = "DIR", conflicts_with = "from")]
    resume: Option<PathBuf>,
    /// Start from these automata (hand-written or evolved, using the item's skills): they
    /// are the first individuals of generation 0 and candidates of the answer, which
    /// never re-tests worse than the best of them.
    #[arg(long, value_name = "FILE", num_args = 1..)]
    from: Vec<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// One island per MPI rank: `mpirun -n K fsac evolve SPEC --islands` (an fsac
    /// built with `--features mpi`; docs/scale.md). Sets `islands` to K; rank 0 writes every file.
    /// With `runs` > 1 (a portfolio), K must divide runs × islands, and each rank scores
    /// its share of the runs' islands.
    #[arg(long)]
    islands: bool,
    /// Stop as soon as the best automaton (the one the run would write)
    /// succeeds on at least RATE of --retest-trials held-out worlds: `93%` or `0.93`
    /// (overrides the `target` setting). Exits with 1 if the run ends short of it.
    #[arg(long, value_name = "RATE", value_parser = parse_rate, allow_hyphen_values = true)]
    target: Option<f64>,
    /// Generations between re-tests with --target (also the last generation).
    #[arg(long, value_name = "N", default_value_t = 5, requires = "target",
          value_parser = clap::value_parser!(u64).range(1..))]
    retest_every: u64,
    /// Held-out worlds of each re-test with --target (seed 1, worlds `fsac eval` does not
    /// test on, so its figure for the answer is a fresh one).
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

/// A re-test's figure: `92.10% on 5,000 held-out worlds`.
fn figure(r: &Retest) -> String {
    format!(
        "{:.2}% on {} held-out worlds",
        100.0 * r.eval.success_rate,
        grouped(r.eval.trials)
    )
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum OutFormat {
    Text,
    /// Only with --list-settings.
    Markdown,
    /// Not with --list-settings.
    Json,
}

pub fn run(args: EvolveArgs, color: bool) -> Status {
    if args.list_settings {
        let listed = match args.format {
            OutFormat::Text => settings::text(),
            OutFormat::Markdown => settings::markdown(),
            OutFormat::Json => {
                return fail("--list-settings prints `text` or `markdown`, not `json`")
            }
        };
        out!("{listed}");
        return Status::Ok;
    }
    if args.format == OutFormat::Markdown {
        return fail(
            "`--format markdown` is for --list-settings; a run reports as `text` or `json`",
        );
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

/// Runs the search of the spec and writes what it found: the checks before
/// any work, the library's run loop (`evolve::run`) drawn as it goes, then
/// the evolved file and the report.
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
    let item = chosen_item(&checked, args.name.as_deref(), &spec)?;
    let mut settings = settings_of(&args, item)?;
    refuse_too_large(&checked, item, &settings)?;
    // The output must not replace an automaton it starts from.
    let from = args
        .from
        .iter()
        .filter_map(|p| std::fs::canonicalize(p).ok());
    let inputs: Vec<PathBuf> = inputs.into_iter().chain(from).collect();
    one_island_per_rank(exchange, &mut settings)?;
    let mut files = Files::plan(&args, &spec, item, &inputs)?;
    let place = Place {
        root: super::fs::project_root(&files.out_dir.join("x.fsa")),
        dir: files.out_dir.clone(),
        spec_root,
        locate: &locate,
    };
    evolved::use_lines(&checked, item, &place, None).map_err(fail)?;

    super::load::set_threads(args.threads)?;
    super::load::set_engine(args.engine);

    let problem = simulation(&checked, item, &settings, color)?;
    files.metrics = crate::evolve::Problem::metrics(&problem)
        .iter()
        .map(|m| m.name.clone())
        .collect();
    let seeds = match args.from.is_empty() {
        true => Vec::new(),
        false => super::seeds::read(&args.from, &problem, color)?,
    };
    let mut search = start_search(&args, &problem, settings)?;
    if !seeds.is_empty() {
        search = search.with_seeds(seeds).map_err(fail)?;
    }
    if let Some(ex) = exchange {
        search = search.with_exchange(ex).map_err(fail)?;
    }
    let settings = search.settings().clone();
    let stop = stop_on_ctrl_c();
    let job = Job {
        checked: &checked,
        item,
        problem: &problem,
        settings: &settings,
        place: &place,
        output: &files.output,
        spec: &spec,
        inputs: &inputs,
        color,
    };
    job.check()?;

    let config = RunConfig {
        target: target_of(&args, &settings).map(|rate| Target {
            rate,
            every: args.retest_every.max(1),
            trials: args.retest_trials,
            seed: super::eval::DEFAULT_TEST_SEED,
        }),
        checkpoint_every: args
            .checkpoint
            .as_ref()
            .map(|_| args.checkpoint_every.max(1)),
    };
    let mut run = Run::new(search, config);
    let mut shown = Shown::new(&args, lead, &settings, &files, run.search().state(), begun)?;
    let end = run.run(&stop, |event| shown.event(event))?;
    shown.bar.finish_and_clear();
    if let End::AllFaulted(stats) = &end {
        return Err(job.all_faulted_at(run.search(), stats));
    }
    if !lead {
        return Ok(Status::Ok);
    }
    let answer = run
        .answer(|event| shown.event(event))?
        .ok_or_else(|| fail("the search produced no automaton"))?;
    let fsa = crate::evolve::automaton(&problem, &answer.result.best, &item.name);
    let (text, broken) = job.write(&fsa, &answer.result, run.search().state(), &files)?;
    let report = Report {
        args: &args,
        files: &files,
        place: &place,
        state: run.search().state(),
        settings: &settings,
        begun,
        cost: crate::evolve::Problem::cost(&problem),
    };
    report.print(&fsa, &answer, &end, &text);
    let held_out = report.held_out(&problem, &fsa, &answer, &checked.table.signatures(), item);
    let reached = answer.retest.as_ref().is_some_and(|r| r.reached);
    let status = if broken {
        Status::Failed
    } else if args.target.is_some() && !reached {
        // Like a failed check: the run worked, but the automaton is not good enough.
        Status::Problems
    } else {
        Status::Ok
    };
    if args.format == OutFormat::Json {
        let json = report.json(&fsa, &answer, &end, &held_out, status);
        outln!("{json}");
    }
    Ok(status)
}

/// `--islands` with one run: one island per rank (a portfolio's ranks share
/// its runs' islands instead, `Search::with_exchange`).
fn one_island_per_rank(
    exchange: Option<&dyn Exchange>,
    settings: &mut settings::Settings,
) -> Result<(), Status> {
    let Some(ex) = exchange.filter(|_| settings.runs <= 1) else {
        return Ok(());
    };
    if settings.islands != 1 && settings.islands != ex.size() {
        return Err(fail(format!(
            "`--islands` runs one island per rank: {} ranks, but the settings ask for islands = {}",
            ex.size(),
            settings.islands
        )));
    }
    settings.islands = ex.size();
    Ok(())
}

/// The item's simulation (its success exits, its properties), refused when
/// no automaton of the first generation satisfies the properties.
fn simulation(
    checked: &crate::check::Checked,
    item: &crate::check::CheckedEvolve,
    settings: &settings::Settings,
    color: bool,
) -> Result<Simulation, Status> {
    let program = checked.program.clone().ok_or(Status::Problems)?;
    let problem = Simulation::new(program, &item.skills, item.reward, settings.max_transitions)
        .map_err(|d| fail(d.message))?;
    super::load::engine_note(problem.executable());
    let problem = problem
        .with_success(&item.success)
        .with_properties(&item.properties);
    if let Err(d) = problem.check_first_generation(settings, item) {
        let shown = crate::diag::render::render(&d, &checked.sources, super::render_options(color));
        eprintln!("{shown}");
        return Err(fail(
            "no automaton of the first generation satisfies the spec's properties",
        ));
    }
    Ok(problem)
}

/// The success rate to stop at: `--target`, else the `target` setting (0: none).
fn target_of(args: &EvolveArgs, settings: &settings::Settings) -> Option<f64> {
    args.target
        .or((settings.target > 0.0).then_some(settings.target))
}

/// The `evolve` item to run: `--name`, or the only one.
fn chosen_item<'c>(
    checked: &'c crate::check::Checked,
    name: Option<&str>,
    spec: &Path,
) -> Result<&'c crate::check::CheckedEvolve, Status> {
    match (name, checked.evolve.len()) {
        (None, 1) => Ok(&checked.evolve[0]),
        (None, 0) => Err(fail(format!(
            "`{}` has no `evolve` item; add one naming the world, skills and reward",
            spec.display()
        ))),
        (None, _) => Err(fail(
            "the spec has several `evolve` items; choose one with --name",
        )),
        (Some(n), _) => checked
            .evolve
            .iter()
            .find(|e| e.name == n)
            .ok_or_else(|| fail(format!("no `evolve {n}` in the spec"))),
    }
}

/// The item's settings (defaults applied by the checker), then the command line.
fn settings_of(
    args: &EvolveArgs,
    item: &crate::check::CheckedEvolve,
) -> Result<settings::Settings, Status> {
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
    Ok(settings)
}

/// The checker refused an item whose own sizes are too large; `--set` may
/// make them so, and the first generation would abort the run.
fn refuse_too_large(
    checked: &crate::check::Checked,
    item: &crate::check::CheckedEvolve,
    settings: &settings::Settings,
) -> Result<(), Status> {
    let genes = item
        .skills
        .iter()
        .filter_map(|id| checked.table.skills.get(id.0 as usize))
        .map(|row| row.genes)
        .max()
        .unwrap_or(0);
    match crate::check::limits::generation_too_large(
        settings.population,
        settings.initial_states,
        genes,
    ) {
        Some(why) => Err(fail(format!(
            "{why}\nhelp: set a smaller `population` or `initial_states`"
        ))),
        None => Ok(()),
    }
}

/// Every file the run writes, and the folder of the evolved file.
struct Files {
    /// The evolved automaton; `-` for stdout.
    output: PathBuf,
    to_stdout: bool,
    stats: PathBuf,
    islands: PathBuf,
    /// `DIR/checkpoint.json` of `--checkpoint DIR`.
    checkpoint: Option<PathBuf>,
    /// The problem's metrics by name: the stats CSV's last columns.
    metrics: Vec<String>,
    /// The output's folder, absolute.
    out_dir: PathBuf,
}

impl Files {
    /// The paths, held to the one guard for every file the run writes and
    /// reads before any work (no output replaces an input, the resumed
    /// checkpoint too, or another output), with the output's folder made
    /// and each file tried for writing: not after an hour of search.
    fn plan(
        args: &EvolveArgs,
        spec: &Path,
        item: &crate::check::CheckedEvolve,
        inputs: &[PathBuf],
    ) -> Result<Files, Status> {
        let default = spec.with_file_name(format!("{}.evolved.fsa", item.name.to_lowercase()));
        let output = args.output.clone().unwrap_or_else(|| default.clone());
        // `-o -`: the automaton goes to stdout, the statistics beside the default output.
        let to_stdout = output.as_os_str() == "-";
        if to_stdout && args.format == OutFormat::Json {
            return Err(fail(
                "`-o -` writes the automaton to stdout, where `--format json` writes the report: give the automaton a file",
            ));
        }
        let stats = if to_stdout { &default } else { &output }.with_extension("stats.csv");
        let islands = stats.with_extension("").with_extension("islands.csv");
        let checkpoint = args.checkpoint.as_ref().map(|d| d.join("checkpoint.json"));
        let resume_path = args.resume.as_ref().map(|d| d.join("checkpoint.json"));
        let mut written: Vec<&Path> = vec![&stats, &islands];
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
        guard_writes(&written, &[inputs, &resumed].concat()).map_err(hint)?;
        let mut all = written.clone();
        all.extend(checkpoint.as_deref());
        guard_writes(&all, inputs).map_err(hint)?;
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
        Ok(Files {
            output,
            to_stdout,
            stats,
            islands,
            checkpoint,
            out_dir,
            metrics: Vec::new(),
        })
    }

    fn write_checkpoint(&self, state: &RunState) -> Result<(), Status> {
        let Some(path) = &self.checkpoint else {
            return Ok(());
        };
        let text = save_checkpoint(state).map_err(fail)?;
        write_atomic(path, text.as_bytes())
            .map_err(|e| fail(format!("cannot write checkpoint: {e}")))
    }

    fn write_statistics(&self, state: &RunState) -> Result<(), Status> {
        // A portfolio's statistics are per run (the `run` column).
        let rows = match state.run_history.is_empty() {
            true => &state.history,
            false => &state.run_history,
        };
        write_stats(&self.stats, &self.metrics, rows).map_err(fail)?;
        write_islands(&self.islands, &state.island_history).map_err(fail)
    }
}

/// A source file of the check by its name, as [`Place::locate`] wants it.
fn locate(file: &str) -> Result<PathBuf, String> {
    std::fs::canonicalize(file).map_err(|e| format!("cannot find `{file}`: {e}"))
}

/// A new search, or the one saved in `--resume DIR`.
fn start_search<'p>(
    args: &EvolveArgs,
    problem: &'p Simulation,
    settings: settings::Settings,
) -> Result<Search<'p, Simulation>, Status> {
    let Some(dir) = &args.resume else {
        settings.check_bounds().map_err(fail)?;
        return Search::new(problem, settings).map_err(fail);
    };
    let path = dir.join("checkpoint.json");
    let text = std::fs::read_to_string(&path)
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
    Search::resume(problem, state).map_err(cannot)
}

/// The stop flag, set by the first Ctrl-C.
fn stop_on_ctrl_c() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // The first Ctrl-C stops after the current generation and writes the
    // best so far; a second one quits at once (the output file is only
    // ever replaced by a rename, so it is never left half-written). If a
    // handler cannot be installed, Ctrl-C simply kills the run as usual.
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nstopping after this generation (Ctrl-C again to quit now)");
    });
    stop
}

/// What the checks before the search and the writing after it share.
struct Job<'a> {
    checked: &'a crate::check::Checked,
    item: &'a crate::check::CheckedEvolve,
    problem: &'a Simulation,
    settings: &'a settings::Settings,
    place: &'a Place<'a>,
    output: &'a Path,
    spec: &'a Path,
    /// What the spec's check read (canonical), and what `--from` starts from.
    inputs: &'a [PathBuf],
    color: bool,
}

impl Job<'_> {
    /// Refuses a spec whose every trial must fault, or whose evolved file
    /// would not check where it goes: now, not after the search.
    fn check(&self) -> Result<(), Status> {
        // A world that cannot be drawn, or a reward that is never finite, makes
        // every trial fault whatever the automaton.
        if let Some(f) = self.problem.world_and_reward_fault(20, self.settings.seed) {
            return Err(all_faulted(
                self.checked,
                &f,
                self.color,
                "before the search, 20 of 20 worlds",
            ));
        }
        // The file the run will write must check where it goes: try it with
        // an automaton of every skill.
        let Some((fsa, run)) = probe(self.problem, &self.item.name) else {
            return Ok(());
        };
        let found = Found {
            fsa: &fsa,
            run: &run,
            settings: self.settings,
            spec: self.spec,
        };
        let name = self.output.to_string_lossy().into_owned();
        let loader = FsLoader::in_project(self.output, &self.place.spec_root);
        let written =
            evolved::assemble(self.checked, self.item, &found, self.place, &name, &loader)
                .map_err(fail)?;
        // A module beside the output with the name of one the spec uses
        // would be read in its place: the file would name other skills
        // than the search ran, even where it checks.
        if let Some(other) = shadowing(&loader.files_read(), self.inputs).first() {
            return Err(fail(format!(
                "the evolved automaton would read `{}` in place of the spec's module of that name: a file beside the output (`{name}`) shadows it; write the automaton into another folder (such as the spec's project `{}`), or move that file",
                other.display(),
                self.place.spec_root.display()
            )));
        }
        if !written.recheck.has_errors() {
            return Ok(());
        }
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
                super::render_options(self.color)
            )
        );
        Err(fail(format!(
            "the evolved automaton would not check as `{name}` (a trial file shows why above); change the output, the `evolve` item's name or the spec, then run again"
        )))
    }

    /// The run stopped because every trial of a generation faulted: the
    /// best automaton's first fault, and why.
    fn all_faulted_at(&self, search: &Search<'_, Simulation>, stats: &GenerationStats) -> Status {
        let seed = self.settings.seed;
        let best = search
            .best()
            .map(|b| crate::evolve::automaton(self.problem, &b.genome, &self.item.name));
        let fault = best.and_then(|fsa| {
            let ev = self.problem.evaluate(&fsa, 20, seed);
            self.problem.first_fault(&fsa, &ev, seed)
        });
        let what = format!(
            "in generation {}, {} of {} trials",
            stats.generation, stats.faults, stats.trials
        );
        match fault {
            Some(f) => all_faulted(self.checked, &f, self.color, &what),
            None => fail(format!(
                "{what} ended in a fault; the search cannot learn from them"
            )),
        }
    }

    /// Writes the evolved file and the statistics; the text written, and
    /// whether it was written though it does not check (a bug).
    fn write(
        &self,
        fsa: &crate::fsa::Fsa,
        result: &RunResult,
        state: &RunState,
        files: &Files,
    ) -> Result<(String, bool), Status> {
        let name = self.output.to_string_lossy().into_owned();
        // The header names the spec as the output's folder sees it, whatever the working directory.
        let shown = std::fs::canonicalize(self.spec)
            .map(|s| PathBuf::from(evolved::relative(&self.place.dir, &s)))
            .unwrap_or_else(|_| self.spec.to_path_buf());
        let found = Found {
            fsa,
            run: result,
            settings: self.settings,
            spec: &shown,
        };
        let loader = FsLoader::in_project(self.output, &self.place.spec_root);
        let written =
            evolved::assemble(self.checked, self.item, &found, self.place, &name, &loader)
                .map_err(fail)?;
        // What we write must be ordinary source: it was checked as a user would.
        let broken = written.recheck.has_errors();
        if broken {
            eprintln!("internal error: the emitted automaton does not check; writing it anyway for a bug report");
        }
        let text = written.text;
        write_atomic(self.output, text.as_bytes())
            .map_err(|e| fail(format!("cannot write `{}`: {e}", self.output.display())))?;
        files.write_statistics(state)?;
        Ok((text, broken))
    }
}

/// The run drawn as it goes: the progress bar, the re-test lines, the
/// statistics and the checkpoints written after each generation (by rank 0).
struct Shown<'a> {
    bar: ProgressBar,
    /// Rank 0 (or a single process): writes and reports.
    lead: bool,
    quiet: bool,
    files: &'a Files,
    generations: u64,
    begun: Instant,
    started: Instant,
    evaluations_at_start: u64,
}

impl<'a> Shown<'a> {
    fn new(
        args: &EvolveArgs,
        lead: bool,
        settings: &settings::Settings,
        files: &'a Files,
        state: &RunState,
        begun: Instant,
    ) -> Result<Shown<'a>, Status> {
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
        bar.set_position(state.generation.min(settings.generations));
        if let Some(dir) = args.checkpoint.as_ref().filter(|_| lead) {
            std::fs::create_dir_all(dir)
                .map_err(|e| fail(format!("cannot create `{}`: {e}", dir.display())))?;
        }
        Ok(Shown {
            bar,
            lead,
            quiet: args.quiet,
            files,
            generations: settings.generations,
            begun,
            started: Instant::now(),
            evaluations_at_start: state.evaluations,
        })
    }

    fn event(&mut self, event: Event<'_, '_, Simulation>) -> Result<Control, Status> {
        match event {
            Event::Retest(r) => self.retest(r),
            Event::Generation(g) => self.generation(g.stats, g.retest, g.search().state())?,
            // Under MPI every rank holds the same state; rank 0 writes it.
            Event::Checkpoint(state) if self.lead => self.files.write_checkpoint(state)?,
            Event::Checkpoint(_) => {}
        }
        Ok(Control::Continue)
    }

    fn retest(&self, r: &Retest) {
        // Above the bar on a terminal; a line each in a log. Under MPI
        // every rank re-tests (each holds the whole run, so all decide
        // alike, with no message); rank 0 reports.
        if self.quiet || !self.lead {
            return;
        }
        let line = format!(
            "re-test at generation {}: {} ({:.1} s)",
            r.generation,
            figure(r),
            self.begun.elapsed().as_secs_f64()
        );
        match self.bar.is_hidden() {
            true => eprintln!("{line}"),
            false => self.bar.println(line),
        }
    }

    fn generation(
        &self,
        stats: &GenerationStats,
        retest: Option<&Retest>,
        state: &RunState,
    ) -> Result<(), Status> {
        let elapsed = self.started.elapsed().as_secs_f64().max(1e-9);
        let rate = (stats.evaluations - self.evaluations_at_start) as f64 / elapsed;
        self.bar.set_position(stats.generation);
        let faults = if stats.faults > 0 {
            format!(
                " | {:.1}% of trials faulted",
                100.0 * stats.faults as f64 / stats.trials.max(1) as f64
            )
        } else {
            String::new()
        };
        let shown = match retest {
            Some(r) => format!(
                " | re-test {:.2}% (gen {})",
                100.0 * r.eval.success_rate,
                r.generation
            ),
            None => String::new(),
        };
        self.bar.set_message(format!(
            "best {:.4} mean {:.4}{} | {} states | {:.0} trials/s{faults}{shown}",
            stats.best,
            stats.mean,
            runs_best(state),
            stats.best_states,
            rate
        ));
        self.bar
            .set_prefix(time_left(&state.history, self.generations));
        if self.lead {
            self.files.write_statistics(state)?;
        }
        Ok(())
    }
}

/// Each portfolio run's best of the latest generation (` | runs 0.91 0.94 - 0.88`,
/// `-` for a dropped run); nothing with one run.
fn runs_best(state: &RunState) -> String {
    let runs = state.settings.runs;
    if runs <= 1 {
        return String::new();
    }
    let mut best = vec!["-".to_string(); runs];
    let now = state.run_history.iter().rev();
    for line in now.take_while(|l| l.generation == state.generation) {
        if let Some(b) = best.get_mut(line.run) {
            *b = format!("{:.3}", line.best);
        }
    }
    format!(" | runs {}", best.join(" "))
}

/// What `fsac evolve` says at the end of a run.
struct Report<'a> {
    args: &'a EvolveArgs,
    files: &'a Files,
    place: &'a Place<'a>,
    state: &'a RunState,
    settings: &'a settings::Settings,
    begun: Instant,
    /// The reward is a cost: the fitness is minus it.
    cost: bool,
}

impl Report<'_> {
    fn print(&self, fsa: &crate::fsa::Fsa, answer: &Answer, end: &End, text: &str) {
        let result = &answer.result;
        let stopped = matches!(end, End::Stopped | End::Reached);
        let (what, sign) = if self.cost {
            ("cost", -1.0)
        } else {
            ("fitness", 1.0)
        };
        eprintln!(
            "{} generation {}: best {what} {:.4} ({} states){}",
            if stopped { "stopped at" } else { "finished" },
            result.generation,
            sign * result.fitness,
            fsa.states.len(),
            result.validation.map_or(String::new(), |v| format!(
                ", {:.4} on {} re-test trials",
                sign * v,
                self.settings.final_trials
            )),
        );
        if let Some(last) = self.state.history.last() {
            eprintln!("{} trials in {:.1} s", last.evaluations, last.elapsed);
        }
        if self.settings.runs > 1 {
            eprintln!("{}", portfolio_line(self.state, result));
        }
        let (output, stats) = (&self.files.output, &self.files.stats);
        if self.files.to_stdout {
            eprintln!("wrote the automaton to stdout and {}", stats.display());
        } else {
            eprintln!("wrote {} and {}", output.display(), stats.display());
            if !self.state.island_history.is_empty() {
                eprintln!("per-island statistics: {}", self.files.islands.display());
            }
            // A `project` line back to a folder outside the output's repository
            // is refused when the file is checked alone: say how to name it.
            let boundary = super::fs::project_boundary(&self.place.dir);
            let has_line = text.lines().any(|l| l.starts_with("project \""));
            let flag = match has_line && !self.place.spec_root.starts_with(&boundary) {
                true => format!(" --project {}", self.place.spec_root.display()),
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
        if let (Some(target), Some(r)) = (target_of(self.args, self.settings), &answer.retest) {
            let secs = self.begun.elapsed().as_secs_f64();
            if r.reached {
                eprintln!(
                    "target {} reached at generation {}: {} after {secs:.1} s",
                    percent(target),
                    r.generation,
                    figure(r)
                );
            } else {
                eprintln!(
                    "target {} not reached by generation {}: the best re-tests at {} after {secs:.1} s",
                    percent(target),
                    r.generation,
                    figure(r)
                );
            }
        }
    }
}

/// The answer played on `fsac eval`'s held-out worlds at the end of `evolve`.
struct HeldOut {
    stats: crate::evolve::Evaluation,
    warnings: Vec<super::verdict::Warning>,
    /// The violation rates of the item's monitored properties.
    monitored: Vec<crate::sim::Violations>,
}

/// `fsac evolve --format json`: what the text report says, for a script.
#[derive(serde::Serialize)]
struct JsonReport<'a> {
    /// `done`, `stopped`, `reached` (the target).
    end: &'static str,
    /// The exit status the run ends with (0 ok, 1 target missed or problems, 2 failed).
    status: i32,
    /// The evolved file (`null`: none, see `-o`), the statistics.
    output: Option<String>,
    stats: String,
    generation: u64,
    states: usize,
    /// `reward` or `cost`: what `search_estimate` and `validation` measure.
    measure: &'static str,
    /// The answer's score on its generation's trials.
    search_estimate: f64,
    /// Its score on the final re-test's common worlds, if any.
    validation: Option<f64>,
    evaluations: u64,
    elapsed_s: f64,
    runs: usize,
    /// The run that gave the answer, and its own seed (`--seed` replays it alone).
    run: usize,
    run_seed: u64,
    /// (run, generation) of each run successive halving dropped.
    dropped: &'a [(usize, u64)],
    #[serde(skip_serializing_if = "Option::is_none")]
    target: Option<JsonTarget<'a>>,
    /// The answer on `fsac eval`'s held-out worlds: headline, reward, metrics.
    held_out: &'a crate::evolve::Evaluation,
    held_out_seed: u64,
    /// The violation rate of each monitored property of the item, on the same worlds.
    monitored: &'a [crate::sim::Violations],
    /// Signs of a reward hack or a dead end, as in the text's last lines.
    warnings: &'a [super::verdict::Warning],
}

#[derive(serde::Serialize)]
struct JsonTarget<'a> {
    rate: f64,
    reached: bool,
    generation: u64,
    retest: &'a crate::evolve::Evaluation,
}

impl Report<'_> {
    /// Plays the answer on `fsac eval`'s held-out worlds and says what they
    /// show (its headline, reward and metrics, then the warnings): the last
    /// lines, where a user looks.
    fn held_out(
        &self,
        problem: &Simulation,
        fsa: &crate::fsa::Fsa,
        answer: &Answer,
        sigs: &[crate::fsa::SkillSig],
        item: &crate::check::CheckedEvolve,
    ) -> HeldOut {
        // Written to stdout, the file has no name yet: the user gives it one.
        let named = match self.files.to_stdout {
            true => Path::new("OUT.fsa"),
            false => self.files.output.as_path(),
        };
        let look = (named, super::eval::DEFAULT_TEST_SEED);
        let (stats, warnings) =
            super::verdict::after_evolve(problem, fsa, &answer.result, sigs, look);
        eprintln!(
            "on {} of `fsac eval`'s held-out worlds:",
            grouped(super::verdict::EVOLVE_CHECK_TRIALS)
        );
        for line in super::verdict::summary(&stats) {
            eprintln!("  {line}");
        }
        // The properties the search could not enforce (W0476), on the same worlds.
        let claimed: Vec<_> = item
            .properties
            .iter()
            .filter(|p| p.property.is_monitored())
            .cloned()
            .collect();
        let monitors = crate::sim::Monitors::new(problem.program(), &claimed);
        let monitored = match monitors.is_empty() {
            true => Vec::new(),
            false => problem
                .monitor(
                    fsa,
                    &monitors,
                    super::verdict::EVOLVE_CHECK_TRIALS,
                    super::eval::DEFAULT_TEST_SEED,
                )
                .finish(&monitors),
        };
        for m in &monitored {
            eprintln!("  {}", super::verdict::monitored_line(m));
        }
        super::verdict::print_warnings(&warnings);
        HeldOut {
            stats,
            warnings,
            monitored,
        }
    }

    fn json(
        &self,
        fsa: &crate::fsa::Fsa,
        answer: &Answer,
        end: &End,
        held_out: &HeldOut,
        status: Status,
    ) -> String {
        let result = &answer.result;
        let sign = if self.cost { -1.0 } else { 1.0 };
        let s = self.settings;
        let target = target_of(self.args, s).and_then(|rate| {
            let r = answer.retest.as_ref()?;
            Some(JsonTarget {
                rate,
                reached: r.reached,
                generation: r.generation,
                retest: &r.eval,
            })
        });
        let report = JsonReport {
            end: match end {
                End::Reached => "reached",
                End::Stopped => "stopped",
                _ => "done",
            },
            status: status as i32,
            output: (!self.files.to_stdout).then(|| self.files.output.display().to_string()),
            stats: self.files.stats.display().to_string(),
            generation: result.generation,
            states: fsa.states.len(),
            measure: if self.cost { "cost" } else { "reward" },
            search_estimate: sign * result.fitness,
            validation: result.validation.map(|v| sign * v),
            evaluations: self.state.evaluations,
            elapsed_s: self.begun.elapsed().as_secs_f64(),
            runs: s.runs.max(1),
            run: result.run,
            run_seed: crate::evolve::search::run_seed(s.seed, result.run),
            dropped: &self.state.dropped,
            target,
            held_out: &held_out.stats,
            held_out_seed: super::eval::DEFAULT_TEST_SEED,
            monitored: &held_out.monitored,
            warnings: &held_out.warnings,
        };
        serde_json::to_string_pretty(&report).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

/// Which run of a portfolio gave the answer, and which runs were dropped.
fn portfolio_line(state: &RunState, result: &RunResult) -> String {
    let s = &state.settings;
    let mut line = format!(
        "the answer is run {} of {} (that run alone: --seed {})",
        result.run,
        s.runs,
        crate::evolve::search::run_seed(s.seed, result.run)
    );
    if !state.dropped.is_empty() {
        let dropped: Vec<String> = state
            .dropped
            .iter()
            .map(|(k, g)| format!("{k} at {g}"))
            .collect();
        line.push_str(&format!("; halving dropped runs {}", dropped.join(", ")));
    }
    line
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
/// The files a re-check of the evolved file read that the spec's own
/// check did not (`inputs`): modules beside the output that shadow the
/// spec's modules of the same names.
fn shadowing(read: &[PathBuf], inputs: &[PathBuf]) -> Vec<PathBuf> {
    read.iter()
        .filter(|p| !inputs.contains(p))
        .cloned()
        .collect()
}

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
        run: 0,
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

fn write_stats(path: &Path, metrics: &[String], history: &[GenerationStats]) -> Result<(), String> {
    write_csv(
        path,
        &GenerationStats::csv_header(metrics),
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
            run: 0,
            best: 0.0,
            mean: 0.0,
            worst: 0.0,
            best_states: 1,
            mean_states: 1.0,
            evaluations: 0,
            trials: 0,
            faults: 0,
            elapsed,
            metrics: Vec::new(),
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
