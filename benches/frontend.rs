//! Front-end speed: `check` and `fmt` on a generated 20,000-line spec
//! (an automaton of 2,000 states over the exploration skills).
//!
//! Run: `cargo bench --bench frontend`. Prints medians of repeated runs; the
//! machines are shared and noisy, so medians, not means.

// Benchmarks read their inputs, the environment, and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

#[path = "support/shared.rs"]
#[allow(dead_code)]
mod shared;

use fsac::source::SourceId;
use shared::{spec, time, MapLoader};

fn main() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let read = |p: &str| {
        std::fs::read_to_string(examples.join(p)).expect("examples are in the repository")
    };
    let loader = MapLoader::examples(read);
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
