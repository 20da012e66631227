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
use shared::{median, time};
use std::path::Path;
use std::time::Instant;

struct Examples;

impl Loader for Examples {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let dir = Path::new(relative_to).parent().unwrap_or(Path::new(""));
        let name = dir.join(path).to_string_lossy().replace('\\', "/");
        let full = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("examples")
            .join(&name);
        std::fs::read_to_string(full)
            .map(|t| (name, t))
            .map_err(|e| e.to_string())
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

    // Screening bred candidates against one generation of the spec's search.
    let (_, spec) = Examples.load("", "pregrasp.fsa").expect("example");
    let checked = fsac::check::check("pregrasp.fsa", &spec, &Examples);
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
                    std::hint::black_box(sim.admissible(a));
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
