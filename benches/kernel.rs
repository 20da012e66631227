//! Network settles alone: one at a time (`Ctrnn::settle`) against
//! `LaneSettle` batches, on the explorer's shape (6 neurons, 3 inputs, 30
//! steps) and the pre-grasp's (13 neurons, 6 inputs). Then fsac's own
//! `atan2` and `hypot` (`detmath`) against the platform's, per call.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

use fsac::sim::ctrnn::{Ctrnn, LaneSettle, SettleScratch, LANES};
use rand::Rng as _;
use std::time::Instant;

fn nets(i: usize, o: usize, h: usize, count: usize) -> Vec<Ctrnn> {
    let mut rng = fsac::rng::stream(1, &[]);
    (0..count)
        .map(|_| {
            let v: Vec<f64> = (0..Ctrnn::n_genes(i, o, h))
                .map(|_| rng.random::<f64>() * 6.0 - 3.0)
                .collect();
            Ctrnn::from_weights(i, o, h, &v).expect("net")
        })
        .collect()
}

fn main() {
    for (i, o, h) in [(3, 3, 0), (6, 4, 3)] {
        let nets = nets(i, o, h, LANES);
        let u = vec![0.5; i];
        let reps = 20_000;
        let mut best_s = f64::MAX;
        let mut best_l = f64::MAX;
        for _ in 0..9 {
            let mut rng = fsac::rng::stream(2, &[]);
            let mut sc = SettleScratch::default();
            let t0 = Instant::now();
            let mut sink = 0.0;
            for _ in 0..reps {
                for n in &nets {
                    n.settle(&u, 30, &mut rng, &mut sc).unwrap();
                    sink += n.output(&sc)[0];
                }
            }
            best_s = best_s.min(t0.elapsed().as_secs_f64() / (reps * LANES) as f64);
            let mut ls = LaneSettle::default();
            let mut rngs: Vec<_> = (0..LANES)
                .map(|k| fsac::rng::stream(3, &[k as u64]))
                .collect();
            let t0 = Instant::now();
            for _ in 0..reps {
                ls.begin(i + o + h, i, o);
                for (l, n) in nets.iter().enumerate() {
                    ls.load(l, n, &u, &mut rngs[l]);
                }
                ls.run(30);
                for l in 0..LANES {
                    sink += ls.output(l).next().unwrap();
                }
            }
            best_l = best_l.min(t0.elapsed().as_secs_f64() / (reps * LANES) as f64);
            std::hint::black_box(sink);
        }
        println!(
            "shape {i}/{o}/{h}: scalar {:.0} ns per settle, lanes {:.0} ns per settle, ratio {:.2}",
            best_s * 1e9,
            best_l * 1e9,
            best_s / best_l
        );
    }
    geometry();
}

/// ns per call of `f` over `points`, medians of 9 passes.
fn per_call(points: &[(f64, f64)], f: impl Fn(f64, f64) -> f64) -> f64 {
    let mut times: Vec<f64> = (0..9)
        .map(|_| {
            let t0 = Instant::now();
            let mut sink = 0.0;
            for &(a, b) in points {
                sink += f(std::hint::black_box(a), b);
            }
            std::hint::black_box(sink);
            t0.elapsed().as_secs_f64() * 1e9 / points.len() as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[4]
}

/// The view test's functions on points of a room (within ±5 m).
fn geometry() {
    let mut rng = fsac::rng::stream(4, &[]);
    let points: Vec<(f64, f64)> = (0..1_000_000)
        .map(|_| {
            (
                rng.random::<f64>() * 10.0 - 5.0,
                rng.random::<f64>() * 10.0 - 5.0,
            )
        })
        .collect();
    for (name, ours, libm) in [
        (
            "atan2",
            per_call(&points, fsac::detmath::atan2),
            per_call(&points, f64::atan2),
        ),
        (
            "hypot",
            per_call(&points, fsac::detmath::hypot),
            per_call(&points, f64::hypot),
        ),
    ] {
        println!(
            "{name}: fsac {ours:.1} ns per call, the platform's {libm:.1} ns, ratio {:.2}",
            libm / ours
        );
    }
}
