//! Temporal properties (issue 27): proving the pre-grasp properties on the
//! evolved answer (`fsac check` of `examples/pregrasp-evolved.fsa`; target
//! < 10 ms), translating them, and what screening a bred candidate costs
//! the search beside one generation of it (target < 5%).
//!
//! Run: `cargo bench --bench props`. Medians of repeated runs.

// Benchmarks read their inputs, the environment, and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

#[path = "support/shared.rs"]
#[allow(dead_code)]
mod shared;

use fsac::evolve::Problem as _;
use fsac::source::Loader;
use fsac::{Search, Simulation};
use shared::Examples;
use shared::{median, time};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// A problem whose `admissible` is timed: the screening's share of a search.
struct Timed<'a> {
    inner: &'a Simulation,
    /// `admissible` as the search calls it (remembered verdicts), else a proof each time.
    memo: bool,
    nanos: AtomicU64,
    calls: AtomicU64,
}

impl fsac::evolve::Problem for Timed<'_> {
    type Prepared = <Simulation as fsac::evolve::Problem>::Prepared;
    type Start = <Simulation as fsac::evolve::Problem>::Start;
    fn skills(&self) -> &[fsac::fsa::SkillSig] {
        self.inner.skills()
    }
    fn exits(&self) -> &[String] {
        self.inner.exits()
    }
    fn endings<'a>(&'a self, prepared: &'a Self::Prepared) -> &'a [String] {
        self.inner.endings(prepared)
    }
    fn metrics(&self) -> &[fsac::evolve::MetricInfo] {
        self.inner.metrics()
    }
    fn success(&self) -> &[String] {
        self.inner.success()
    }
    fn cost(&self) -> bool {
        self.inner.cost()
    }
    fn prepare(&self, fsa: &fsac::Fsa) -> Self::Prepared {
        self.inner.prepare(fsa)
    }
    fn screens(&self) -> bool {
        self.inner.screens()
    }
    fn admissible(&self, fsa: &fsac::Fsa) -> bool {
        let t = Instant::now();
        let ok = match self.memo {
            true => self.inner.admissible(fsa),
            false => self.inner.violation(fsa).is_none(),
        };
        self.nanos
            .fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
        self.calls.fetch_add(1, Ordering::Relaxed);
        ok
    }
    fn trial(
        &self,
        prepared: &Self::Prepared,
        rng: &mut fsac::rng::Rng,
    ) -> fsac::evolve::TrialOutcome {
        self.inner.trial(prepared, rng)
    }
    fn trials(
        &self,
        prepared: &Self::Prepared,
        streams: &mut [fsac::rng::Rng],
        out: &mut Vec<fsac::evolve::TrialOutcome>,
    ) {
        self.inner.trials(prepared, streams, out)
    }
    fn start(&self, rng: &mut fsac::rng::Rng) -> Self::Start {
        self.inner.start(rng)
    }
    fn trials_from(
        &self,
        prepared: &Self::Prepared,
        starts: &[Self::Start],
        streams: &mut [fsac::rng::Rng],
        out: &mut Vec<fsac::evolve::TrialOutcome>,
    ) {
        self.inner.trials_from(prepared, starts, streams, out)
    }
}

fn main() {
    // The proof on the evolved answer, property by property.
    let (_, text) = Examples.load("", "pregrasp-evolved.fsa").expect("example");
    let checked = fsac::check::check("pregrasp-evolved.fsa", &text, &Examples);
    assert!(!checked.has_errors(), "the evolved answer checks");
    assert_eq!(checked.proofs.len(), 2, "it claims two properties");
    let mut total = std::time::Duration::ZERO;
    for line in &checked.proofs {
        assert_eq!(line.verdict, "holds");
        let t = time(101, || {
            std::hint::black_box(fsac::check::reprove(&checked, line));
        });
        let p = &line.resolved.property;
        let tr = time(101, || {
            std::hint::black_box(fsac::props::dfa::translate(&p.formula, p.atoms.len()).unwrap());
        });
        total += t + tr;
        println!(
            "prove {:<12} on {}: {:>9.3} ms ({} product nodes, DFA {} states over {} atoms); translate {:.3} ms",
            line.property,
            line.automaton,
            t.as_secs_f64() * 1e3,
            line.nodes,
            line.dfa_states,
            p.atoms.len(),
            tr.as_secs_f64() * 1e3
        );
    }
    println!(
        "proving both pre-grasp properties (translation included): {:.3} ms (target < 10 ms)",
        total.as_secs_f64() * 1e3
    );

    let (_, spec) = Examples.load("", "pregrasp.fsa").expect("example");
    screening("pregrasp.fsa", &spec);
    // The explorer's search with the two properties of docs/results.md
    // (one run: the portfolio is not what is measured).
    let (_, explore) = Examples.load("", "explore.fsa").expect("example");
    let explore = explore
        .replace(
            "evolve Explorer {",
            "property moved_first = RobotMove before ExitSuccess\nproperty ends = eventually (exit success or timeout)\n\nevolve Explorer {\n    satisfies: moved_first, ends",
        )
        .replace("    runs: 8\n", "")
        .replace("    target: 0.94\n", "");
    screening("explore.fsa", &explore);
}

/// Screening bred candidates against the generations of the spec's search.
fn screening(name: &str, spec: &str) {
    println!("{name}:");
    let checked = fsac::check::check(name, spec, &Examples);
    assert!(!checked.has_errors(), "the spec checks");
    let item = &checked.evolve[0];
    let program = checked.program.clone().expect("program");
    let sim = Simulation::from_evolve(program, item).expect("simulation");
    assert!(sim.screens());
    let settings = item.settings.clone();
    let genomes = fsac::evolve::search::initial_genomes(&sim, &settings, settings.seed);
    let automata: Vec<fsac::Fsa> = genomes
        .iter()
        .map(|g| fsac::evolve::automaton(&sim, g, "candidate"))
        .collect();
    let per = median(
        (0..5)
            .map(|_| {
                let t = Instant::now();
                for a in &automata {
                    std::hint::black_box(sim.violation(a).is_none());
                }
                t.elapsed() / automata.len() as u32
            })
            .collect(),
    );
    let mut search = Search::new(&sim, settings.clone()).expect("search");
    let t = Instant::now();
    search.step();
    let first = t.elapsed();
    let t = Instant::now();
    search.step();
    let generation = t.elapsed();
    let screening = per * settings.population as u32;
    // What screening costs inside real generations: the same search with
    // every `admissible` call timed (on whichever thread breeds), its CPU
    // time beside the generations' CPU time (their wall time × threads).
    // Without the memo of verdicts by structure (every child proved) as the
    // baseline, in the same run: the two searches must breed the same.
    let threads = rayon::current_num_threads() as f64;
    let mut populations = Vec::new();
    for memo in [false, true] {
        let timed = Timed {
            inner: &sim,
            memo,
            nanos: AtomicU64::new(0),
            calls: AtomicU64::new(0),
        };
        let mut search = Search::new(&timed, settings.clone()).expect("search");
        search.step();
        let (mut wall, gens) = (std::time::Duration::ZERO, 5);
        timed.nanos.store(0, Ordering::Relaxed);
        timed.calls.store(0, Ordering::Relaxed);
        for _ in 0..gens {
            let t = Instant::now();
            search.step();
            wall += t.elapsed();
        }
        let screened = timed.nanos.load(Ordering::Relaxed) as f64 * 1e-9;
        println!(
            "in generations 1-{gens} of the search ({}): {} screenings took {:.1} ms of CPU, {:.2}% of the generations' {:.0} ms × {threads} threads",
            if memo { "verdicts remembered by structure" } else { "every child proved" },
            timed.calls.load(Ordering::Relaxed),
            screened * 1e3,
            100.0 * screened / (wall.as_secs_f64() * threads),
            wall.as_secs_f64() * 1e3
        );
        populations.push(search.state().population.clone());
    }
    assert_eq!(
        populations[0], populations[1],
        "the memo changes no verdict"
    );
    println!(
        "screening one candidate ({} states at the start): {:.3} ms; a generation of {} candidates: {:.1} ms of screening beside {:.0} ms of trials ({:.2}%; first generation {:.0} ms)",
        settings.initial_states,
        per.as_secs_f64() * 1e3,
        settings.population,
        screening.as_secs_f64() * 1e3,
        generation.as_secs_f64() * 1e3,
        100.0 * screening.as_secs_f64() / generation.as_secs_f64(),
        first.as_secs_f64() * 1e3
    );
}
