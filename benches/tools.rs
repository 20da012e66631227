//! The tools' speed: `fsac lsp` diagnostics for the 20,007-line bench spec
//! after a one-character edit (target < 100 ms), and `fsac diff` of two
//! 3,000-state automata (target < 1 s), checking both files included.
//!
//! Run: `cargo bench --bench tools`. Medians of repeated runs (shared, noisy
//! machines); each beside the front end's `check` of the same text in the
//! same run, the floor both stand on.

// Benchmarks read their inputs, the environment, and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

#[path = "support/shared.rs"]
#[allow(dead_code)]
mod shared;

use fsac::diff::{self, Automaton};
use fsac::lsp::{Disk, Server};
use fsac::source::Loader;
use serde_json::json;
use shared::{cpu_per_call, spec, time, MapLoader};

struct MemDisk(std::sync::Arc<MapLoader>);

struct Shared(std::sync::Arc<MapLoader>);

impl Loader for Shared {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        self.0.load(relative_to, path)
    }
}

impl Disk for MemDisk {
    fn loader(&self, _entry: &str) -> Box<dyn Loader + '_> {
        Box::new(Shared(self.0.clone()))
    }
}

fn automaton(text: &str, loader: &MapLoader) -> Automaton {
    let checked = fsac::check::check("big.fsa", text, loader);
    assert!(!checked.has_errors(), "the bench spec must check");
    let idx = diff::model::pick(&checked, None).expect("one automaton");
    Automaton::from_checked(&checked, idx)
}

fn main() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let read = |p: &str| {
        std::fs::read_to_string(examples.join(p)).expect("examples are in the repository")
    };
    let loader = std::sync::Arc::new(MapLoader::examples(read));
    let text = spec(3_000);
    let lines = text.lines().count();

    let check = time(11, || {
        std::hint::black_box(fsac::check::check("big.fsa", &text, &*loader));
    });

    // The server: open the spec, then one-character edits (a space typed into
    // the first comment, then deleted), each answered with its diagnostics.
    let mut server = Server::new(Box::new(MemDisk(loader.clone())), None, &[]);
    let uri = "file:///bench/big.fsa";
    server.notification(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "fsa", "version": 1, "text": text}}),
    );
    // Changes are checked on `flush`, as the transport calls it once no message waits.
    let opened = server.flush();
    assert_eq!(opened.len(), 1);
    let mut version = 1;
    let mut typed = false;
    let mut one_edit = || {
        version += 1;
        let (range, new) = if typed {
            (
                json!({"start": {"line": 0, "character": 3}, "end": {"line": 0, "character": 4}}),
                "",
            )
        } else {
            (
                json!({"start": {"line": 0, "character": 3}, "end": {"line": 0, "character": 3}}),
                " ",
            )
        };
        typed = !typed;
        server.notification(
            "textDocument/didChange",
            json!({"textDocument": {"uri": uri, "version": version}, "contentChanges": [{"range": range, "text": new}]}),
        );
        let out = server.flush();
        assert_eq!(out.len(), 1, "one publishDiagnostics");
        std::hint::black_box(out);
    };
    let edit = time(21, &mut one_edit);
    // CPU time too: on a shared machine wall time measures the others' load.
    let edit_cpu = cpu_per_call(40, &mut one_edit);
    let check_cpu = cpu_per_call(40, || {
        std::hint::black_box(fsac::check::check("big.fsa", &text, &*loader));
    });

    // Two 3,000-state automata: 200 genes moved, 30 transitions rewired, one state renumbered.
    let mut other = text.replacen("0.5", "0.6", 200);
    other = other.replacen(
        "failure -> NeuralNetwork_",
        "failure -> ExitSuccess_2 // was NeuralNetwork_",
        30,
    );
    other = other
        .replace("RobotMove_1 ", "RobotMove_9001 ")
        .replace("RobotMove_1\n", "RobotMove_9001\n");
    let (a, b) = (automaton(&text, &loader), automaton(&other, &loader));
    let r = diff::diff(&a, &b);
    assert_eq!(r.renamed.len(), 1, "the renumbered state is found");
    assert!(
        r.rewired.len() >= 30 && !r.params.is_empty(),
        "{} rewired, {} params, {} added, {} removed",
        r.rewired.len(),
        r.params.len(),
        r.added.len(),
        r.removed.len()
    );
    let matching = time(11, || {
        std::hint::black_box(diff::diff(&a, &b));
    });
    let whole = time(5, || {
        let (a, b) = (automaton(&text, &loader), automaton(&other, &loader));
        let r = diff::diff(&a, &b);
        std::hint::black_box(diff::report::text(&r, "a", "b", false));
    });

    println!("spec: {lines} lines, 3000 states");
    println!(
        "check                      median {:>8.1} ms   (the floor)",
        check.as_secs_f64() * 1e3
    );
    println!(
        "lsp: one-character edit    median {:>8.1} ms   (target < 100 ms; check + diagnostics; {:.2}x check)",
        edit.as_secs_f64() * 1e3,
        edit.as_secs_f64() / check.as_secs_f64()
    );
    if let (Some(e), Some(c)) = (edit_cpu, check_cpu) {
        println!(
            "lsp: one-character edit    CPU  {:>8.1} ms   (mean of 40; check alone {:.1} ms CPU)",
            e.as_secs_f64() * 1e3,
            c.as_secs_f64() * 1e3
        );
    }
    println!(
        "diff: matching + report    median {:>8.1} ms   ({} rewired, {} parameter changes, {} renamed)",
        matching.as_secs_f64() * 1e3,
        r.rewired.len(),
        r.params.len(),
        r.renamed.len()
    );
    println!(
        "diff: whole (2 checks + diff + text) median {:>8.1} ms   (target < 1000 ms; {:.2}x one check)",
        whole.as_secs_f64() * 1e3,
        whole.as_secs_f64() / check.as_secs_f64()
    );
}
