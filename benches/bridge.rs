//! The runtime bridge's overhead: steps per second of `fsac serve` on the
//! explorer with a Python stub robot (tests/python/stub_robot.py: one
//! round trip per robot skill, answered at once), the share of the wall
//! time spent in fsac (the rest is waiting for the robot: the pipe and
//! Python), and, as the baseline in the same run, `fsac eval`'s steps per
//! second on the same automaton with everything simulated in fsac.
//!
//! Run: `cargo bench --bench bridge` (needs `python3`). Prints medians of
//! repeated runs; the machines are shared and noisy.

// Benchmarks run programs, read their output and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

use std::process::Command;
use std::time::Instant;

const TRIALS: &str = "200";
const RUNS: usize = 7;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `served N trials ...: K successes, S steps (R on the robot), X steps/s, Y% of the time in fsac`
fn parse(line: &str) -> Option<(f64, f64, f64)> {
    let num = |before: &str| -> Option<f64> {
        let i = line.find(before)?;
        line[..i]
            .split_whitespace()
            .last()?
            .trim_end_matches('%')
            .parse()
            .ok()
    };
    Some((
        num(" steps/s")?,
        num(" of the time in fsac")?,
        num(" steps (")?,
    ))
}

fn main() {
    let fsac = env!("CARGO_BIN_EXE_fsac");
    let root = env!("CARGO_MANIFEST_DIR");
    let python = std::env::var("FSAC_PYTHON").unwrap_or_else(|_| "python3".into());
    let (mut rate, mut share, mut steps) = (Vec::new(), Vec::new(), 0.0);
    for _ in 0..RUNS {
        let out = Command::new(&python)
            .args([&format!("{root}/tests/python/stub_robot.py"), fsac, TRIALS])
            .output()
            .expect("python runs");
        let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
        let Some((r, s, n)) = parse(&line) else {
            eprintln!(
                "bridge bench: no summary from the stub robot: {line} {}",
                String::from_utf8_lossy(&out.stderr)
            );
            return;
        };
        rate.push(r);
        share.push(s);
        steps = n;
    }
    // Baseline: the same trials evaluated in fsac alone (one thread).
    let mut eval_rate = Vec::new();
    for _ in 0..RUNS {
        let t = Instant::now();
        let out = Command::new(fsac)
            .args([
                "eval",
                &format!("{root}/examples/explorer.fsa"),
                "--trials",
                "20000",
                "--threads",
                "1",
                "--format",
                "json",
            ])
            .output()
            .expect("fsac runs");
        let secs = t.elapsed().as_secs_f64();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let transitions = v["mean_transitions"].as_f64().unwrap_or(0.0) * 20000.0;
        eval_rate.push(transitions / secs);
    }
    let (r, s, e) = (median(rate), median(share), median(eval_rate));
    println!(
        "bridge: {TRIALS} explorer trials, {steps} steps, Python stub robot, {RUNS} runs (medians)"
    );
    println!("  through the bridge   {r:>12.0} steps/s   ({s:.1}% of the wall time in fsac)");
    println!("  fsac eval (1 thread) {e:>12.0} steps/s");
    println!(
        "  ratio                {:>12.1}x slower through the bridge",
        e / r.max(1e-9)
    );
}
