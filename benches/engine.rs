//! Engine benchmark (issue 3): the interpreted exploration world against the
//! native Rust one, one generation at 1 and 2 threads, and peak memory.
//!
//! `cargo bench --bench engine`. It first shows that `examples/explore.fsa`,
//! interpreted, gives exactly the native world's trials for the same streams;
//! then it times both on the same automata, interleaving samples so that the
//! shared machine's noise hits both alike, and reports medians and the ratio;
//! and the compiled closures against the same IR walked as a tree.

// Benchmarks read their inputs, the environment, and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

#[path = "native/explore.rs"]
mod native;

#[path = "support/shared.rs"]
#[allow(dead_code)]
mod shared;

use fsac::evolve::search::Search;
use fsac::evolve::Problem;
use fsac::fsa::Fsa;
use fsac::settings::Settings;
use fsac::sim::{Engine, Simulation};
use fsac::source::Loader;
use shared::{explore, median_of, paired, Examples};
use std::time::Instant;

/// `explore.fsa`'s search problem with the default engine (machine code
/// where the host allows it).
fn interpreted() -> Simulation {
    explore(Engine::current())
}

/// A problem that shares no trial starts between automata (each trial
/// draws its own world, as before issue 12), run trial by trial (the scalar
/// path, whatever the problem does with a batch) or in its own batches.
struct Plain<'a, P> {
    problem: &'a P,
    lockstep: bool,
}

/// The scalar path: trial by trial, every world drawn per automaton.
fn trial_by_trial<P>(problem: &P) -> Plain<'_, P> {
    Plain {
        problem,
        lockstep: false,
    }
}

/// The problem's own batches, every world drawn per automaton.
fn unshared<P>(problem: &P) -> Plain<'_, P> {
    Plain {
        problem,
        lockstep: true,
    }
}

impl<P: Problem> Problem for Plain<'_, P> {
    type Prepared = P::Prepared;
    type Start = ();
    fn skills(&self) -> &[fsac::fsa::SkillSig] {
        self.problem.skills()
    }
    fn exits(&self) -> &[String] {
        self.problem.exits()
    }
    fn endings<'a>(&'a self, prepared: &'a Self::Prepared) -> &'a [String] {
        self.problem.endings(prepared)
    }
    fn prepare(&self, fsa: &Fsa) -> Self::Prepared {
        self.problem.prepare(fsa)
    }
    fn trial(
        &self,
        prepared: &Self::Prepared,
        rng: &mut fsac::rng::Rng,
    ) -> fsac::evolve::TrialOutcome {
        self.problem.trial(prepared, rng)
    }
    fn trials(
        &self,
        prepared: &Self::Prepared,
        streams: &mut [fsac::rng::Rng],
        out: &mut Vec<fsac::evolve::TrialOutcome>,
    ) {
        out.clear();
        if self.lockstep {
            self.problem.trials(prepared, streams, out);
        } else {
            out.extend(streams.iter_mut().map(|r| self.problem.trial(prepared, r)));
        }
    }
    fn start(&self, _rng: &mut fsac::rng::Rng) {}
    fn trials_from(
        &self,
        prepared: &Self::Prepared,
        _starts: &[()],
        streams: &mut [fsac::rng::Rng],
        out: &mut Vec<fsac::evolve::TrialOutcome>,
    ) {
        self.trials(prepared, streams, out);
    }
}

/// Trials per second of `fsas` (`trials` each) as the search runs them
/// (`run_trials`: `Problem::trials` in batches).
fn trials_per_second<P: Problem>(problem: &P, fsas: &[Fsa], trials: usize, sample: u64) -> f64 {
    let prepared: Vec<_> = fsas.iter().map(|f| problem.prepare(f)).collect();
    let t0 = Instant::now();
    let mut sink = 0.0;
    for (k, p) in prepared.iter().enumerate() {
        let ev = fsac::evolve::run_trials(problem, p, trials as u64, |t| {
            fsac::rng::stream(sample, &[k as u64, t])
        });
        sink += ev.mean_reward;
    }
    std::hint::black_box(sink);
    (fsas.len() * trials) as f64 / t0.elapsed().as_secs_f64()
}

/// The evolved explorer users evaluate (`fsac eval examples/explorer.fsa`).
fn explorer() -> (Simulation, Fsa) {
    let (_, text) = Examples
        .load("explorer.fsa", "explorer.fsa")
        .expect("examples/explorer.fsa");
    let checked = fsac::check::check("explorer.fsa", &text, &Examples);
    assert!(!checked.has_errors(), "examples/explorer.fsa must check");
    let item = checked
        .fsas
        .iter()
        .find(|f| f.fsa.name == "Explorer")
        .expect("Explorer");
    let all: Vec<_> = (0..checked.table.skills.len() as u32)
        .map(fsac::fsa::SkillId)
        .collect();
    let program = checked.program.clone().expect("program");
    let sim =
        Simulation::new(program, &all, item.reward, item.limit.unwrap_or(30)).expect("simulation");
    (sim, item.fsa.clone())
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
}

/// One bred generation in `pool`; the pools live across samples, so that
/// thread start-up and fresh allocator arenas are not timed.
fn generation_seconds<P: Problem>(problem: &P, pool: &rayon::ThreadPool) -> f64 {
    pool.install(|| {
        let settings = Settings {
            population: 200,
            trials: 300,
            generations: 1,
            ..Settings::default()
        };
        let mut search = Search::new(problem, settings).expect("search");
        search.step(); // generation 0: random automata, scored
        let t0 = Instant::now();
        search.step(); // one bred generation: the steady state of a run
        t0.elapsed().as_secs_f64()
    })
}

fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() {
    let sim = interpreted();
    let nat = native::Explore::new(30);
    let fsas: Vec<Fsa> = (0..8)
        .map(|k| native::figure2(&mut fsac::rng::stream(k, &[0])))
        .collect();

    // 0. `fsac eval examples/explorer.fsa` on one thread: the scalar path
    // (trial by trial) against the lockstep path (what eval runs).
    let (ex_sim, ex_fsa) = explorer();
    let ex = std::slice::from_ref(&ex_fsa);
    let (scalar, lock, gain) = paired(
        21,
        |s| trials_per_second(&trial_by_trial(&ex_sim), ex, 2000, s),
        |s| trials_per_second(&ex_sim, ex, 2000, s),
    );
    println!(
        "eval examples/explorer.fsa, one thread: scalar {scalar:.0} trials/s, lockstep {lock:.0} trials/s, lockstep / scalar: median ratio {gain:.2} (target >= 3; 21 pairs x 2000 trials)"
    );

    // 1. Same streams, same trials: scalar against scalar, and each
    // problem's lockstep path against its scalar one.
    let mut compared = 0;
    for (k, fsa) in fsas.iter().enumerate() {
        let (ps, pn) = (sim.prepare(fsa), nat.prepare(fsa));
        let stream = |t: u64| fsac::rng::stream(7, &[k as u64, t]);
        for t in 0..500u64 {
            let a = sim.trial(&ps, &mut stream(t));
            let b = nat.trial(&pn, &mut stream(t));
            assert_eq!(
                a, b,
                "interpreted and native differ on automaton {k}, trial {t}"
            );
            compared += 1;
        }
        let (mut rs, mut rn): (Vec<_>, Vec<_>) = (
            (0..500).map(stream).collect(),
            (0..500).map(stream).collect(),
        );
        let (mut os, mut on) = (Vec::new(), Vec::new());
        sim.trials(&ps, &mut rs, &mut os);
        nat.trials(&pn, &mut rn, &mut on);
        let scalar: Vec<_> = (0..500).map(|t| nat.trial(&pn, &mut stream(t))).collect();
        assert_eq!(os, scalar, "interpreted lockstep differs on automaton {k}");
        assert_eq!(on, scalar, "native lockstep differs on automaton {k}");
    }
    println!("identical: {compared} trials of 8 Figure-2-shaped automata, interpreted == native, scalar and lockstep alike");

    // 2. Trials per second, one thread, the search's way (`run_trials`),
    // interpreted against native, both in lockstep and both scalar.
    let (samples, trials) = (41, 250);
    let (n, i, ratio) = paired(
        samples,
        |s| trials_per_second(&nat, &fsas, trials, s),
        |s| trials_per_second(&sim, &fsas, trials, s),
    );
    println!(
        "one thread, Figure-2 shape, random genes, lockstep: native {n:.0} trials/s, interpreted {i:.0} trials/s (medians of {samples} x {} trials)",
        trials * fsas.len()
    );
    println!("interpreted / native, both lockstep: median ratio {ratio:.3} (target >= 0.8)");
    let (n, i, ratio) = paired(
        21,
        |s| trials_per_second(&trial_by_trial(&nat), &fsas, trials, s),
        |s| trials_per_second(&trial_by_trial(&sim), &fsas, trials, s),
    );
    println!(
        "the same, both scalar: native {n:.0} trials/s, interpreted {i:.0} trials/s, median ratio {ratio:.3} (21 pairs)"
    );

    // The same IR walked as a tree (the reference executor, on the program
    // as checked, not inlined), against the compiled closures.
    let ids: Vec<_> = sim.skills().iter().map(|s| s.id).collect();
    let options = sim.options();
    let tree = Simulation::on(
        fsac::sim::Executable::walking_the_tree(sim.program().clone()),
        &ids,
        options.reward,
        options.limit,
    )
    .expect("simulation");
    let mut gains = Vec::new();
    // Both scalar: the tree walk has no cut bodies, so lockstep would only
    // batch the compiled side.
    for s in 0..15 {
        let t = trials_per_second(&trial_by_trial(&tree), &fsas, trials, s);
        let c = trials_per_second(&trial_by_trial(&sim), &fsas, trials, s);
        gains.push(c / t);
    }
    println!(
        "compiled closures / tree walk, both scalar: median ratio {:.3} (15 pairs)",
        median_of(gains)
    );

    // 3. One generation of population 200 x 300 trials: scalar against
    // lockstep on one thread, then lockstep on two threads against one.
    let (pool1, pool2) = (pool(1), pool(2));
    let (scalar, lock, gain) = paired(
        9,
        |_| 1.0 / generation_seconds(&trial_by_trial(&sim), &pool1),
        |_| 1.0 / generation_seconds(&sim, &pool1),
    );
    println!(
        "one generation (population 200, 300 trials), 1 thread: scalar {:.3} s, lockstep {:.3} s, lockstep / scalar: median ratio {gain:.2} (target >= 2.5; 9 pairs)",
        1.0 / scalar,
        1.0 / lock
    );
    // What drawing each generation's worlds once (common random numbers)
    // adds to lockstep alone.
    let (own, shared, gain) = paired(
        9,
        |_| 1.0 / generation_seconds(&unshared(&sim), &pool1),
        |_| 1.0 / generation_seconds(&sim, &pool1),
    );
    println!(
        "one generation, lockstep, 1 thread: worlds drawn per automaton {:.3} s, once per generation {:.3} s, ratio {gain:.2} (9 pairs)",
        1.0 / own,
        1.0 / shared
    );
    let (one, two, speedup) = paired(
        9,
        |_| 1.0 / generation_seconds(&sim, &pool1),
        |_| 1.0 / generation_seconds(&sim, &pool2),
    );
    println!(
        "one generation, lockstep: 1 thread {:.3} s, 2 threads {:.3} s, speed-up {speedup:.2} (target >= 1.8; medians of 9 pairs)",
        1.0 / one,
        1.0 / two
    );

    // One generation with the skill bodies as machine code (the default)
    // against closures, and against the native world (issue 28).
    let clo = explore(Engine::Closures);
    let (c, j, gain) = paired(
        9,
        |_| 1.0 / generation_seconds(&clo, &pool1),
        |_| 1.0 / generation_seconds(&sim, &pool1),
    );
    println!(
        "one generation, lockstep, 1 thread: closures {:.3} s, machine code {:.3} s, machine code / closures: median ratio {gain:.2} (9 pairs)",
        1.0 / c,
        1.0 / j
    );
    let (n, j, ratio) = paired(
        9,
        |_| 1.0 / generation_seconds(&nat, &pool1),
        |_| 1.0 / generation_seconds(&sim, &pool1),
    );
    println!(
        "one generation, lockstep, 1 thread: native {:.3} s, machine code {:.3} s, machine code / native: median ratio {ratio:.3} (target >= 0.8; 9 pairs)",
        1.0 / n,
        1.0 / j
    );

    // 4. Peak memory of this process, which has run whole generations of the search.
    if let Some(mb) = peak_rss_mb() {
        println!("peak resident memory of the benchmark process: {mb:.1} MB (target < 200 MB)");
    }
}
