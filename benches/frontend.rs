//! Front-end speed: `check` and `fmt` on a generated 20,000-line spec
//! (an automaton of 2,000 states over the exploration skills).
//!
//! Run: `cargo bench --bench frontend`. Prints medians of repeated runs; the
//! machines are shared and noisy, so medians, not means.

// Benchmarks read their inputs, the environment, and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

use fsac::source::{Loader, SourceId};
use std::time::{Duration, Instant};

/// Serves the stdlib-free example modules from memory.
struct MapLoader(Vec<(String, String)>);

impl Loader for MapLoader {
    fn load(&self, _relative_to: &str, path: &str) -> Result<(String, String), String> {
        self.0
            .iter()
            .find(|(n, _)| n == path)
            .map(|(n, t)| (n.clone(), t.clone()))
            .ok_or_else(|| format!("no {path}"))
    }
}

fn spec(n_states: usize) -> String {
    let mut out = String::from("// Generated for the front-end benchmark.\nuse pr2.skills.{NeuralNetwork, RobotMove, ExitSuccess}\n\n");
    out.push_str("fsa Big -> success {\n    start NeuralNetwork_0\n    limit 30\n\n");
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x % 10_000) as f64 / 10_000.0
    };
    for i in 0..n_states {
        let target = |k: usize| (i * 7 + k * 13 + 1) % n_states;
        let name = |j: usize| match j % 3 {
            0 => format!("NeuralNetwork_{j}"),
            1 => format!("RobotMove_{j}"),
            _ => format!("ExitSuccess_{j}"),
        };
        match i % 3 {
            0 => {
                let genes: Vec<String> = (0..21).map(|_| format!("{:.4}", next())).collect();
                out.push_str(&format!(
                    "    state {} = NeuralNetwork(\n        brain: [\n            {},\n            {},\n            {},\n        ],\n    ) {{\n        success -> {}\n    }}\n\n",
                    name(i),
                    genes[..10].join(", "),
                    genes[10..20].join(", "),
                    genes[20],
                    name(target(0))
                ));
            }
            1 => out.push_str(&format!(
                "    // moves where the last network points\n    state {} = RobotMove {{\n        success -> {}\n        failure -> {}\n    }}\n\n",
                name(i),
                name(target(0)),
                name(target(1))
            )),
            _ => out.push_str(&format!("    state {} = ExitSuccess {{\n        failure -> {}\n    }}\n\n", name(i), name(target(0)))),
        }
    }
    out.truncate(out.trim_end().len());
    out.push_str("\n}\n");
    out
}

fn median(mut samples: Vec<Duration>) -> Duration {
    samples.sort();
    samples[samples.len() / 2]
}

fn time(runs: usize, mut f: impl FnMut()) -> Duration {
    f();
    median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed()
            })
            .collect(),
    )
}

fn main() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let read = |p: &str| {
        std::fs::read_to_string(examples.join(p)).expect("examples are in the repository")
    };
    let loader = MapLoader(vec![
        ("pr2/skills.fsa".into(), read("pr2/skills.fsa")),
        ("pr2/world.fsa".into(), read("pr2/world.fsa")),
        ("world.fsa".into(), read("pr2/world.fsa")),
    ]);
    let text = spec(3_000);
    let lines = text.lines().count();
    let mb = text.len() as f64 / 1e6;

    let checked = fsac::check::check("big.fsa", &text, &loader);
    let errors: Vec<_> = checked
        .diagnostics
        .iter()
        .filter(|d| d.is_error())
        .collect();
    assert!(
        errors.is_empty(),
        "the generated spec must check cleanly: {:?}",
        errors.first()
    );

    let parse = time(11, || {
        std::hint::black_box(fsac::syntax::parse(SourceId(0), &text));
    });
    let check = time(11, || {
        std::hint::black_box(fsac::check::check("big.fsa", &text, &loader));
    });
    let fmt = time(11, || {
        std::hint::black_box(fsac::syntax::format_source(SourceId(0), &text).expect("formats"));
    });
    println!("spec: {lines} lines, {:.2} MB, 3000 states", mb);
    println!("parse  median {:>8.1} ms", parse.as_secs_f64() * 1e3);
    println!(
        "check  median {:>8.1} ms   (target < 200 ms; includes parsing every file)",
        check.as_secs_f64() * 1e3
    );
    println!(
        "fmt    median {:>8.1} ms   {:.1} MB/s (target >= 5 MB/s; includes parsing)",
        fmt.as_secs_f64() * 1e3,
        mb / fmt.as_secs_f64()
    );
}
