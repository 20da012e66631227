//! The machine-code backend (issue 28) measured: trials of the exploration
//! task with skill bodies as machine code against the same program's
//! closures and against the hand-written native world
//! (`benches/native/explore.rs`), one thread, the search's way
//! (`run_trials`, lockstep) and trial by trial; `examples/targets.fsa`'s
//! evolved tour the same way; and the time to build the machine code of
//! every shipped spec.
//!
//! `cargo bench --bench jit`. Samples of the two sides are taken back to
//! back, alternating which goes first, and only same-run ratios (medians)
//! are reported: the machine is shared and noisy. Before timing, it checks
//! the two engines give the same trials.

// Benchmarks read their inputs, the environment, and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

#[path = "native/explore.rs"]
mod native;

#[path = "support/shared.rs"]
#[allow(dead_code)]
mod shared;

use fsac::check::Checked;
use fsac::evolve::Problem;
use fsac::fsa::{Fsa, SkillId};
use fsac::sim::{Engine, Executable, Simulation};
use fsac::source::Loader;
use shared::{explore, median_of, paired, Examples};
use std::path::Path;
use std::time::Instant;

fn checked(file: &str) -> Checked {
    let (_, text) = Examples.load(file, file).expect("an example");
    let c = fsac::check::check(file, &text, &Examples);
    assert!(!c.has_errors(), "examples/{file} must check");
    c
}

/// The automaton `name` of `file` on all its skills, with `engine`.
fn automaton(file: &str, name: &str, engine: Engine) -> (Simulation, Fsa) {
    let c = checked(file);
    let item = c
        .fsas
        .iter()
        .find(|f| f.fsa.name == name)
        .expect("the automaton");
    let all: Vec<_> = (0..c.table.skills.len() as u32).map(SkillId).collect();
    let exe = Executable::with_engine(c.program.clone().expect("program"), engine);
    let sim = Simulation::on(exe, &all, item.reward, item.limit.unwrap_or(30)).expect("simulation");
    (sim, item.fsa.clone())
}

/// Trials per second of `fsas` (`trials` each), lockstep (`run_trials`) or
/// trial by trial.
fn rate<P: Problem>(problem: &P, fsas: &[Fsa], trials: usize, sample: u64, lockstep: bool) -> f64 {
    let prepared: Vec<_> = fsas.iter().map(|f| problem.prepare(f)).collect();
    let t0 = Instant::now();
    let mut sink = 0.0;
    for (k, p) in prepared.iter().enumerate() {
        if lockstep {
            let ev = fsac::evolve::run_trials(problem, p, trials as u64, |t| {
                fsac::rng::stream(sample, &[k as u64, t])
            });
            sink += ev.mean_reward;
        } else {
            for t in 0..trials as u64 {
                let o = problem.trial(p, &mut fsac::rng::stream(sample, &[k as u64, t]));
                sink += o.reward;
            }
        }
    }
    std::hint::black_box(sink);
    (fsas.len() * trials) as f64 / t0.elapsed().as_secs_f64()
}

fn main() {
    // Single-threaded throughout: the lockstep path runs on the calling
    // thread's pool, which is made one thread wide.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    pool.install(run);
}

fn run() {
    let (jit, clo) = (explore(Engine::Jit), explore(Engine::Closures));
    let report = jit.executable().jit_report();
    let names: Vec<_> = jit
        .program()
        .skills
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    println!("explore.fsa bodies as machine code: {names:?} {report:?}");
    let nat = native::Explore::new(30);
    let fsas: Vec<Fsa> = (0..8)
        .map(|k| native::figure2(&mut fsac::rng::stream(k, &[0])))
        .collect();

    // The same trials first.
    for (k, fsa) in fsas.iter().enumerate() {
        let (pj, pc, pn) = (jit.prepare(fsa), clo.prepare(fsa), nat.prepare(fsa));
        for t in 0..300u64 {
            let s = || fsac::rng::stream(3, &[k as u64, t]);
            let a = jit.trial(&pj, &mut s());
            assert_eq!(
                a,
                clo.trial(&pc, &mut s()),
                "machine code and closures differ"
            );
            assert_eq!(
                a,
                nat.trial(&pn, &mut s()),
                "machine code and native differ"
            );
        }
    }
    println!(
        "identical: 2400 trials of 8 Figure-2-shaped automata, machine code == closures == native"
    );
    // `FSAC_PROFILE=jit|closures|native`: only that side's lockstep
    // trials, for `FSAC_PROFILE_SECS` (20) seconds, under a profiler
    // (`perf record`), or `perf stat` for the cycles of a trial.
    if let Ok(side) = std::env::var("FSAC_PROFILE") {
        let t0 = Instant::now();
        let mut n = 0u64;
        let secs: u64 = std::env::var("FSAC_PROFILE_SECS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(20);
        while t0.elapsed().as_secs() < secs {
            match side.as_str() {
                "native" => rate(&nat, &fsas, 250, n, true),
                "closures" => rate(&clo, &fsas, 250, n, true),
                _ => rate(&jit, &fsas, 250, n, true),
            };
            n += 1;
        }
        let trials = n * 250 * fsas.len() as u64;
        println!(
            "{side}: {trials} lockstep trials in {:.1} s, {:.0} trials/s",
            t0.elapsed().as_secs_f64(),
            trials as f64 / t0.elapsed().as_secs_f64()
        );
        return;
    }

    let (samples, trials) = (31u64, 250);
    for lockstep in [true, false] {
        let how = if lockstep { "lockstep" } else { "scalar" };
        let (c, j, r) = paired(
            samples,
            |s| rate(&clo, &fsas, trials, s, lockstep),
            |s| rate(&jit, &fsas, trials, s, lockstep),
        );
        println!(
            "explore, Figure-2 shape, one thread, {how}: closures {c:.0} trials/s, machine code {j:.0} trials/s, machine code / closures: median ratio {r:.3} ({samples} pairs x {} trials)",
            trials * fsas.len()
        );
        let (n, j, r) = paired(
            samples,
            |s| rate(&nat, &fsas, trials, s, lockstep),
            |s| rate(&jit, &fsas, trials, s, lockstep),
        );
        println!(
            "explore, Figure-2 shape, one thread, {how}: native {n:.0} trials/s, machine code {j:.0} trials/s, machine code / native: median ratio {r:.3} (target >= 0.8 lockstep)"
        );
    }

    // The committed explorer and the evolved tour of targets.fsa.
    for (file, name, trials) in [
        ("explorer.fsa", "Explorer", 1000usize),
        ("targets-evolved.fsa", "Tour", 300),
    ] {
        let (sj, f) = automaton(file, name, Engine::Jit);
        let (sc, _) = automaton(file, name, Engine::Closures);
        let one = std::slice::from_ref(&f);
        for lockstep in [true, false] {
            let how = if lockstep { "lockstep" } else { "scalar" };
            let (c, j, r) = paired(
                21,
                |s| rate(&sc, one, trials, s, lockstep),
                |s| rate(&sj, one, trials, s, lockstep),
            );
            println!(
                "{file} {name}, one thread, {how}: closures {c:.0} trials/s, machine code {j:.0} trials/s, machine code / closures: median ratio {r:.3} (21 pairs x {trials} trials)"
            );
        }
    }

    // Build time per spec: the executable with machine code against
    // closures alone (inlining and closures are common to both).
    let mut files: Vec<String> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples"))
            .expect("examples/")
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".fsa"))
            .collect();
    files.sort();
    for file in files {
        let (_, text) = Examples.load(&file, &file).expect("an example");
        let c = fsac::check::check(&file, &text, &Examples);
        let Some(program) = c.program.clone() else {
            continue;
        };
        let nodes = program.node_count();
        let (mut with, mut without) = (Vec::new(), Vec::new());
        for _ in 0..15 {
            let t0 = Instant::now();
            std::hint::black_box(Executable::with_engine(program.clone(), Engine::Jit));
            with.push(t0.elapsed().as_secs_f64());
            let t0 = Instant::now();
            std::hint::black_box(Executable::with_engine(program.clone(), Engine::Closures));
            without.push(t0.elapsed().as_secs_f64());
        }
        let compiled = Executable::with_engine(program, Engine::Jit)
            .jit_report()
            .iter()
            .filter(|r| matches!(r, Ok(true)))
            .count();
        let (w, wo) = (median_of(with), median_of(without));
        println!(
            "build {file} ({nodes} IR nodes, {compiled} bodies as machine code): with machine code {:.2} ms, closures only {:.2} ms, machine code adds {:.2} ms (medians of 15)",
            w * 1e3,
            wo * 1e3,
            (w - wo) * 1e3
        );
    }
}
