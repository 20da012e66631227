//! Speed benchmark: trials per second of the native exploration world (one thread, median of samples).
//!
//! `cargo bench --bench explore [-- SAMPLES TRIALS]`. Runs a Figure-2-shaped
//! explorer with random genes (most trials use all 30 transitions, so this is
//! close to the worst case per trial) and, if `FSAC_BENCH_GENOME` names a
//! genome JSON file written by the research binary, that automaton too.

// Benchmarks read their inputs, the environment, and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

#[path = "native/explore.rs"]
mod explore;

use fsac::evolve::Problem;
use fsac::fsa::Fsa;
use std::time::Instant;

fn measure(
    problem: &explore::Explore,
    fsa: &Fsa,
    samples: usize,
    trials: usize,
) -> (f64, f64, f64) {
    let prepared = problem.prepare(fsa);
    let mut rates = Vec::with_capacity(samples);
    let mut reward = 0.0;
    let mut transitions = 0u64;
    for s in 0..samples {
        let t0 = Instant::now();
        for t in 0..trials {
            let mut rng = fsac::rng::stream(99, &[s as u64, t as u64]);
            let o = problem.trial(&prepared, &mut rng);
            reward += o.reward;
            transitions += u64::from(o.transitions);
        }
        rates.push(trials as f64 / t0.elapsed().as_secs_f64());
    }
    rates.sort_by(f64::total_cmp);
    let n = (samples * trials) as f64;
    (rates[samples / 2], reward / n, transitions as f64 / n)
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let samples = args.first().copied().unwrap_or(9).max(1);
    let trials = args.get(1).copied().unwrap_or(20_000).max(1);
    let problem = explore::Explore::new(30);
    let fig2 = explore::figure2(&mut fsac::rng::stream(1, &[0]));
    let (rate, success, tr) = measure(&problem, &fig2, samples, trials);
    println!(
        "native explore, Figure-2 shape, random genes: {rate:.0} trials/s (median of {samples} x {trials}), success {success:.3}, {tr:.1} transitions/trial"
    );
    if let Ok(path) = std::env::var("FSAC_BENCH_GENOME") {
        let genome = explore::read_genome(&path, &problem);
        let fsa = fsac::evolve::automaton(&problem, &genome, "Evolved");
        let (rate, success, tr) = measure(&problem, &fsa, samples, trials);
        println!(
            "native explore, {path}: {rate:.0} trials/s, success {success:.3}, {tr:.1} transitions/trial"
        );
    }
}
