//! The uninstrumented fuzzing loop (issue 13): mutates the seed corpus with a
//! seeded RNG and checks the four properties of `fsac_fuzz` on every input,
//! at release speed (libFuzzer's instrumented targets reach only 60-200
//! inputs/s on realistic specs). Also the structured generators (`gen`) and
//! a replay of saved inputs (`repro`). See docs/fuzzing.md.
//!
//! `run` supervises `worker` child processes: a child that aborts (stack
//! overflow, allocation failure), exceeds the hard time-out or the memory
//! cap is restarted with the next seed, and the input it was on is saved.

// A command-line tool: it prints, reads and writes files, reads its arguments and exits.
#![allow(clippy::disallowed_methods, clippy::print_stdout, clippy::print_stderr)]

use fsac_fuzz::{all_properties, seed_files};
use rand::{Rng as _, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

mod bytes;
mod gen;
mod mutate;

/// Exit codes of a worker that stopped itself (the supervisor reads them).
const EXIT_HARD_TIMEOUT: i32 = 3;
const EXIT_MEMORY: i32 = 4;

#[derive(Clone, Debug)]
struct Opts {
    seed: u64,
    execs: u64,
    secs: u64,
    timeout_ms: u64,
    hard_timeout_s: u64,
    max_rss_mb: u64,
    findings: PathBuf,
    corpus: Vec<PathBuf>,
    budget_s: u64,
    family: Option<String>,
    /// A byte-level target (`fsac_fuzz::targets`) instead of the `.fsa` properties.
    target: Option<String>,
    rest: Vec<String>,
}

fn parse_opts(args: &[String]) -> Result<Opts, String> {
    let mut o = Opts {
        seed: 1,
        execs: u64::MAX,
        secs: u64::MAX,
        timeout_ms: 2000,
        hard_timeout_s: 30,
        max_rss_mb: 2048,
        findings: fsac_fuzz::repo_root().join("fuzz/findings"),
        corpus: Vec::new(),
        budget_s: 10,
        family: None,
        target: None,
        rest: Vec::new(),
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut val = || it.next().cloned().ok_or(format!("{a} needs a value"));
        let num = |v: String| v.parse::<u64>().map_err(|e| format!("{a} {v}: {e}"));
        match a.as_str() {
            "--seed" => o.seed = num(val()?)?,
            "--execs" => o.execs = num(val()?)?,
            "--secs" => o.secs = num(val()?)?,
            "--timeout-ms" => o.timeout_ms = num(val()?)?,
            "--hard-timeout-s" => o.hard_timeout_s = num(val()?)?,
            "--max-rss-mb" => o.max_rss_mb = num(val()?)?,
            "--findings" => o.findings = PathBuf::from(val()?),
            "--corpus" => o.corpus.push(PathBuf::from(val()?)),
            "--budget-s" => o.budget_s = num(val()?)?,
            "--family" => o.family = Some(val()?),
            "--target" => o.target = Some(val()?),
            _ => o.rest.push(a.clone()),
        }
    }
    Ok(o)
}

const USAGE: &str = "usage:
  fuzzloop run [--seed S] [--execs N] [--secs T] [--timeout-ms 2000] [--hard-timeout-s 30]
               [--max-rss-mb 2048] [--findings DIR] [--corpus DIR]... [--target NAME]
               (--target: a byte-level target of fsac_fuzz::targets instead of the .fsa properties)
  fuzzloop gen [--budget-s 10] [--family NAME]      structured blow-ups, one child per size
  fuzzloop repro [--target NAME] FILE...             the properties on saved inputs";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(cmd) = args.first() else {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    };
    // `--help` must never start a run (`run` is unbounded by default), and
    // a mistyped flag must not be taken for a file or silently ignored.
    if cmd == "help" || args.iter().any(|a| a == "--help" || a == "-h") {
        // `fuzzloop run --help | head -1` closes the pipe: not a panic.
        let _ = writeln!(std::io::stdout(), "{USAGE}");
        return ExitCode::SUCCESS;
    }
    let opts = match parse_opts(&args[1..]) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("{e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    if let Some(t) = &opts.target {
        if fsac_fuzz::targets::target(t).is_none() {
            eprintln!(
                "unknown target {t}; the targets: {}",
                fsac_fuzz::targets::names().join(", ")
            );
            return ExitCode::from(2);
        }
    }
    let takes_operands = matches!(cmd.as_str(), "repro" | "gen-one");
    if let Some(bad) = opts
        .rest
        .iter()
        .find(|a| a.starts_with('-') || !takes_operands)
    {
        eprintln!("fuzzloop {cmd}: unknown option or argument `{bad}`\n{USAGE}");
        return ExitCode::from(2);
    }
    match cmd.as_str() {
        "run" => supervise(&opts),
        "worker" => worker(&opts),
        "gen" => gen::table(&opts),
        "gen-one" => gen::one(&opts),
        "repro" => repro(&opts),
        _ => {
            eprintln!("{USAGE}");
            ExitCode::from(2)
        }
    }
}

/// Per-property counts of one worker, summed by the supervisor.
#[derive(Clone, Copy, Debug, Default)]
struct Stats {
    execs: u64,
    parsed: u64,
    fmt_compared: u64,
    checked_clean: u64,
    trials: u64,
    programs_run: u64,
    too_wide: u64,
    findings: u64,
    slow: u64,
}

impl Stats {
    fn line(&self) -> String {
        format!(
            "STATS execs={} parsed={} fmt_compared={} checked_clean={} programs_run={} trials={} too_wide={} findings={} slow={}",
            self.execs, self.parsed, self.fmt_compared, self.checked_clean, self.programs_run,
            self.trials, self.too_wide, self.findings, self.slow
        )
    }

    fn from_line(line: &str) -> Option<Stats> {
        let rest = line.strip_prefix("STATS ")?;
        let mut s = Stats::default();
        for kv in rest.split(' ') {
            let (k, v) = kv.split_once('=')?;
            let v: u64 = v.parse().ok()?;
            match k {
                "execs" => s.execs = v,
                "parsed" => s.parsed = v,
                "fmt_compared" => s.fmt_compared = v,
                "checked_clean" => s.checked_clean = v,
                "programs_run" => s.programs_run = v,
                "trials" => s.trials = v,
                "too_wide" => s.too_wide = v,
                "findings" => s.findings = v,
                "slow" => s.slow = v,
                _ => {}
            }
        }
        Some(s)
    }

    fn add(&mut self, o: &Stats) {
        self.execs += o.execs;
        self.parsed += o.parsed;
        self.fmt_compared += o.fmt_compared;
        self.checked_clean += o.checked_clean;
        self.trials += o.trials;
        self.programs_run += o.programs_run;
        self.too_wide += o.too_wide;
        self.findings += o.findings;
        self.slow += o.slow;
    }
}

/// A short stable name for a finding's text (FNV-1a, hex).
fn hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Saves `input` as `DIR/KIND-HASH.fsa` with `why` beside it (`.txt`).
fn save_finding(dir: &Path, kind: &str, input: &str, why: &str) -> PathBuf {
    let _ = fs::create_dir_all(dir);
    let path = dir.join(format!("{kind}-{}.fsa", hash(input)));
    let _ = fs::write(&path, input);
    let _ = fs::write(path.with_extension("txt"), why);
    path
}

/// The supervisor: runs workers until the budget is spent, restarting after a crash.
fn supervise(o: &Opts) -> ExitCode {
    let Ok(exe) = std::env::current_exe() else {
        eprintln!("cannot find my own executable");
        return ExitCode::from(2);
    };
    let start = Instant::now();
    let mut total = Stats::default();
    let mut seed = o.seed;
    let mut crashes = 0u64;
    let _ = fs::create_dir_all(&o.findings);
    loop {
        let spent = start.elapsed().as_secs();
        if total.execs >= o.execs || spent >= o.secs {
            break;
        }
        let mut cmd = Command::new(&exe);
        cmd.arg("worker")
            .args(["--seed", &seed.to_string()])
            .args(["--execs", &(o.execs - total.execs).to_string()])
            .args(["--secs", &(o.secs.saturating_sub(spent)).to_string()])
            .args(["--timeout-ms", &o.timeout_ms.to_string()])
            .args(["--hard-timeout-s", &o.hard_timeout_s.to_string()])
            .args(["--max-rss-mb", &o.max_rss_mb.to_string()])
            .arg("--findings")
            .arg(&o.findings);
        for c in &o.corpus {
            cmd.arg("--corpus").arg(c);
        }
        if let Some(t) = &o.target {
            cmd.args(["--target", t]);
        }
        let out = match cmd.stderr(Stdio::inherit()).stdout(Stdio::piped()).spawn() {
            Ok(child) => child.wait_with_output(),
            Err(e) => {
                eprintln!("cannot start a worker: {e}");
                return ExitCode::from(2);
            }
        };
        let Ok(out) = out else {
            return ExitCode::from(2);
        };
        let text = String::from_utf8_lossy(&out.stdout);
        let mut last = Stats::default();
        for line in text.lines() {
            if let Some(s) = Stats::from_line(line) {
                last = s;
            } else {
                println!("{line}");
            }
        }
        total.add(&last);
        if !out.status.success() {
            crashes += 1;
            let current = o.findings.join(format!(".current-{seed}"));
            let kind = match out.status.code() {
                Some(EXIT_HARD_TIMEOUT) => "timeout",
                Some(EXIT_MEMORY) => "memory",
                _ => "crash",
            };
            let why = format!("worker seed {seed} ended with {}", out.status);
            let path = match &o.target {
                Some(t) => bytes::save(
                    &o.findings,
                    t,
                    kind,
                    &fs::read(&current).unwrap_or_default(),
                    &why,
                ),
                None => save_finding(
                    &o.findings,
                    kind,
                    &fs::read_to_string(&current).unwrap_or_default(),
                    &why,
                ),
            };
            eprintln!("worker seed {seed}: {} -> {}", out.status, path.display());
            total.findings += 1;
        }
        let _ = fs::remove_file(o.findings.join(format!(".current-{seed}")));
        seed += 1;
        if crashes > 50 {
            eprintln!("more than 50 crashes, stopping");
            break;
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "TOTAL {} in {:.0} s ({:.0} execs/s), {} worker restarts",
        total.line(),
        secs,
        total.execs as f64 / secs.max(1e-9),
        crashes
    );
    ExitCode::SUCCESS
}

/// Shared between the worker thread and its watchdog.
struct Progress {
    /// Input number being run (0: none yet).
    index: AtomicU64,
    /// When it started, in ms since the worker started.
    started_ms: AtomicU64,
}

fn vm_kb(field: &str) -> u64 {
    let status = fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix(field))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

/// One worker: the mutation loop on a thread with a main thread's stack
/// (8 MiB, as under libFuzzer), watched for time and memory.
fn worker(o: &Opts) -> ExitCode {
    let progress = Arc::new(Progress {
        index: AtomicU64::new(0),
        started_ms: AtomicU64::new(0),
    });
    let epoch = Instant::now();
    let current = o.findings.join(format!(".current-{}", o.seed));
    let _ = fs::create_dir_all(&o.findings);
    let thread = {
        let (o, progress, current) = (o.clone(), progress.clone(), current.clone());
        std::thread::Builder::new()
            .name("fuzz".into())
            .stack_size(8 << 20)
            .spawn(
                move || match o.target.as_deref().and_then(fsac_fuzz::targets::target) {
                    Some(t) => bytes::bytes_loop(&o, t, &progress, epoch, &current),
                    None => mutation_loop(&o, &progress, epoch, &current),
                },
            )
    };
    let Ok(thread) = thread else {
        return ExitCode::from(2);
    };
    // The watchdog: a hard time-out or too much memory ends the process;
    // the supervisor saves the input from `current`.
    let hard = o.hard_timeout_s * 1000;
    while !thread.is_finished() {
        std::thread::sleep(Duration::from_millis(50));
        let idx = progress.index.load(Ordering::Relaxed);
        let now = epoch.elapsed().as_millis() as u64;
        let since = now.saturating_sub(progress.started_ms.load(Ordering::Relaxed));
        if idx > 0 && since > hard {
            eprintln!("input {idx} runs for more than {} s", o.hard_timeout_s);
            std::process::exit(EXIT_HARD_TIMEOUT);
        }
        let rss_mb = vm_kb("VmRSS:") / 1024;
        if rss_mb > o.max_rss_mb {
            eprintln!("input {idx}: resident memory {rss_mb} MB");
            std::process::exit(EXIT_MEMORY);
        }
    }
    match thread.join() {
        Ok(stats) => {
            println!("{}", stats.line());
            ExitCode::SUCCESS
        }
        Err(_) => ExitCode::from(1),
    }
}

/// Panics are findings: a hook that keeps the last one's message (for the
/// finding's `.txt`) and prints nothing.
fn keep_panic_messages() -> Arc<std::sync::Mutex<String>> {
    let last_panic: Arc<std::sync::Mutex<String>> = Arc::default();
    let last = last_panic.clone();
    std::panic::set_hook(Box::new(move |info| {
        if let Ok(mut l) = last.lock() {
            *l = format!("{info}");
        }
    }));
    last_panic
}

/// Counts a finding and saves a few examples of each kind (`save`),
/// announcing the first.
fn record_finding(
    stats: &mut Stats,
    found: &mut BTreeMap<String, u32>,
    kind: &str,
    why: &str,
    save: impl FnOnce() -> PathBuf,
) {
    stats.findings += 1;
    let n = found.entry(finding_key(kind, why)).or_insert(0);
    *n += 1;
    if *n <= 3 {
        let path = save();
        if *n == 1 {
            eprintln!(
                "finding {kind}: {} -> {}",
                why.lines().next().unwrap_or(""),
                path.display()
            );
        }
    }
}

/// One finding's de-duplication key: its kind and first line without digits.
fn finding_key(kind: &str, why: &str) -> String {
    let first = why.lines().next().unwrap_or("");
    let shape: String = first
        .chars()
        .filter(|c| !c.is_ascii_digit())
        .take(120)
        .collect();
    format!("{kind}:{shape}")
}

fn mutation_loop(o: &Opts, progress: &Progress, epoch: Instant, current: &Path) -> Stats {
    let mut seeds: Vec<String> = seed_files()
        .iter()
        .filter_map(|p| fs::read_to_string(p).ok())
        .collect();
    for dir in &o.corpus {
        for p in fsac_fuzz::files_below(dir, &["fsa", ""]) {
            if let Ok(t) = fs::read_to_string(p) {
                seeds.push(t);
            }
        }
    }
    let dict = mutate::Dict::new(&seeds);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(o.seed);
    let mut pool: Vec<String> = Vec::new();
    let mut seen: BTreeSet<String> = BTreeSet::new();
    let mut found: BTreeMap<String, u32> = BTreeMap::new();
    let mut stats = Stats::default();
    let mut cur = fs::File::create(current).ok();
    let last_panic = keep_panic_messages();
    let deadline = epoch + Duration::from_secs(o.secs.min(u64::MAX / 4));
    let mut last_report = Instant::now();
    let mut report_execs = 0u64;
    let timeout = Duration::from_millis(o.timeout_ms);
    let mut i = 0u64;
    while stats.execs < o.execs && Instant::now() < deadline {
        i += 1;
        // Seeds three times in four; otherwise an input that showed a new
        // combination of diagnostics (a crude stand-in for coverage).
        let from = if pool.is_empty() || rng.random_bool(0.75) {
            &seeds
        } else {
            &pool
        };
        // The shorter of two picks: a big example costs 100-300 ms to check
        // (its model is trained each time), a small file well under 1 ms.
        let (a, b) = (
            &from[rng.random_range(0..from.len())],
            &from[rng.random_range(0..from.len())],
        );
        let base = if a.len() <= b.len() { a } else { b };
        let input = mutate::mutate(base, &seeds, &dict, &mut rng);
        if let Some(f) = cur.as_mut() {
            let _ = f.seek(SeekFrom::Start(0));
            let _ = f.set_len(0);
            let _ = f.write_all(input.as_bytes());
        }
        progress
            .started_ms
            .store(epoch.elapsed().as_millis() as u64, Ordering::Relaxed);
        progress.index.store(i, Ordering::Relaxed);
        let t = Instant::now();
        let result = std::panic::catch_unwind(|| all_properties(&input));
        let took = t.elapsed();
        stats.execs += 1;
        let mut finding: Option<(&str, String)> = None;
        match result {
            Ok(Ok(c)) => {
                stats.parsed += u64::from(c.parsed);
                stats.fmt_compared += u64::from(c.fmt_compared);
                stats.checked_clean += u64::from(!c.errors);
                stats.too_wide += u64::from(c.too_wide);
                if let Some(n) = c.ran {
                    stats.programs_run += 1;
                    stats.trials += n as u64 * 2;
                }
                let sig = format!("{}{}{:?}{:?}", c.parsed, c.errors, c.ran, c.codes);
                if seen.insert(sig) && input.len() < 32_000 {
                    if pool.len() < 4000 {
                        pool.push(input.clone());
                    } else {
                        let k = rng.random_range(0..pool.len());
                        pool[k] = input.clone();
                    }
                }
            }
            Ok(Err(why)) => finding = Some(("violation", why)),
            Err(_) => {
                let msg = last_panic.lock().map(|m| m.clone()).unwrap_or_default();
                finding = Some(("panic", msg));
            }
        }
        if took > timeout {
            stats.slow += 1;
            finding.get_or_insert(("slow", format!("took {took:?} (budget {timeout:?})")));
        }
        if let Some((kind, why)) = finding {
            record_finding(&mut stats, &mut found, kind, &why, || {
                save_finding(&o.findings, kind, &input, &why)
            });
        }
        if last_report.elapsed() > Duration::from_secs(30) {
            let rate = (stats.execs - report_execs) as f64 / last_report.elapsed().as_secs_f64();
            eprintln!(
                "seed {} {:>9} execs {rate:>6.0}/s  parsed {} clean {} run {} wide {} findings {} pool {}",
                o.seed, stats.execs, stats.parsed, stats.checked_clean, stats.programs_run,
                stats.too_wide, stats.findings, pool.len()
            );
            // The supervisor sums the last line a crashed worker printed.
            println!("{}", stats.line());
            last_report = Instant::now();
            report_execs = stats.execs;
        }
    }
    stats
}

/// The properties on saved inputs, one line each; exit 1 if any fails.
fn repro(o: &Opts) -> ExitCode {
    if let Some(t) = o.target.as_deref().and_then(fsac_fuzz::targets::target) {
        // `repro --target NAME`: the target's property on the saved bytes.
        return repro_each(&o.rest, &|p| {
            let data = fs::read(p).ok()?;
            Some((t.property)(&data).map(|()| String::new()))
        });
    }
    repro_each(&o.rest, &|p| {
        let text = fs::read_to_string(p).ok()?;
        Some(all_properties(&text).map(|c| {
            format!(
                " (parsed {}, errors {}, ran {:?}, too wide {})",
                c.parsed, c.errors, c.ran, c.too_wide
            )
        }))
    })
}

/// `one` on each file: `None` if unreadable, else what the properties said
/// (details, or the violation); a panic fails too. Exit 1 if any fails.
fn repro_each(files: &[String], one: &dyn Fn(&str) -> Option<Result<String, String>>) -> ExitCode {
    let mut bad = false;
    for p in files {
        let t = Instant::now();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| one(p)));
        let took = t.elapsed();
        match r {
            Ok(None) => {
                bad = true;
                eprintln!("{p}: unreadable");
            }
            Ok(Some(Ok(details))) => println!("{p}: ok in {took:?}{details}"),
            Ok(Some(Err(why))) => {
                bad = true;
                println!("{p}: VIOLATION in {took:?}: {why}");
            }
            Err(_) => {
                bad = true;
                println!("{p}: PANIC in {took:?}");
            }
        }
    }
    if bad {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
