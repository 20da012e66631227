//! The `fsac` binary as users run it: exit codes, diagnostics, formatting in
//! place, evolution output that is ordinary source, determinism across thread
//! counts, checkpoints, and inputs that must never crash it.

use crate::support::{code, examples_copy, fsac_bin as fsac, root, stderr, stdout};
use std::path::Path;
use std::process::{Command, Output};

#[test]
fn check_exit_codes() {
    let out = fsac(
        &["check", "examples/explore.fsa", "examples/figure2.fsa"],
        &root(),
    );
    assert_eq!(code(&out), 0, "{}", stderr(&out));

    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("bad.fsa"), "fn f(x: real) -> real { y }\n").expect("write");
    let out = fsac(&["check", "bad.fsa"], dir.path());
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("E0101"), "{}", stderr(&out));

    let out = fsac(&["check", "--format", "json", "bad.fsa"], dir.path());
    assert_eq!(code(&out), 1);
    let line = stdout(&out);
    let json: serde_json::Value =
        serde_json::from_str(line.lines().next().expect("a line")).expect("json");
    assert_eq!(json["code"], "E0101");
    assert_eq!(json["line"], 1);
    assert_eq!(json["file"], "bad.fsa");

    let out = fsac(&["check", "missing.fsa"], dir.path());
    assert_eq!(code(&out), 2);
    let out = fsac(&["check", "--no-such-flag"], dir.path());
    assert_eq!(code(&out), 2);
}

#[test]
fn table_and_explain() {
    let out = fsac(&["check", "--table", "examples/explore.fsa"], &root());
    assert_eq!(code(&out), 0);
    let text = stdout(&out);
    assert!(
        text.contains("NeuralNetwork") && text.contains("21"),
        "{text}"
    );
    let out = fsac(
        &[
            "check",
            "--table",
            "--format",
            "json",
            "examples/explore.fsa",
        ],
        &root(),
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("json table");
    assert_eq!(json["skills"][0]["genes"], 21);

    let out = fsac(&["explain", "E0101"], &root());
    assert_eq!(code(&out), 0);
    assert!(stdout(&out).contains("```fsa"), "{}", stdout(&out));
    let out = fsac(&["explain", "E9999"], &root());
    assert_eq!(code(&out), 2);
}

#[test]
fn garbage_never_crashes_the_binary() {
    let dir = tempfile::tempdir().expect("temp dir");
    let example = std::fs::read_to_string(root().join("examples/pr2/skills.fsa")).expect("example");
    let mut names = Vec::new();
    // Every 7th prefix of a real file, cut at a char boundary.
    for (i, cut) in (0..example.len())
        .step_by(7)
        .filter(|c| example.is_char_boundary(*c))
        .enumerate()
    {
        let name = format!("cut{i}.fsa");
        std::fs::write(dir.path().join(&name), &example[..cut]).expect("write");
        names.push(name);
    }
    let mut x: u64 = 0x2545_F491_4F6C_DD1D;
    for i in 0..50 {
        let bytes: Vec<u8> = (0..200)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 24) as u8
            })
            .collect();
        let name = format!("random{i}.fsa");
        std::fs::write(dir.path().join(&name), bytes).expect("write");
        names.push(name);
    }
    std::fs::write(
        dir.path().join("deep.fsa"),
        format!(
            "const X: real = {}1{}\n",
            "(".repeat(10_000),
            ")".repeat(10_000)
        ),
    )
    .expect("write");
    names.push("deep.fsa".into());
    let args: Vec<&str> = std::iter::once("check")
        .chain(names.iter().map(String::as_str))
        .collect();
    let out = fsac(&args, dir.path());
    // 1 (problems found) or 2 (a file that is not UTF-8), never 101 (a panic).
    assert!(
        matches!(code(&out), 1 | 2),
        "exit {}: {}",
        code(&out),
        stderr(&out)
    );
    assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
    let out = fsac(&["check", "deep.fsa"], dir.path());
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("E0002"), "{}", stderr(&out));
    let out = fsac(&["fmt", "--check", "deep.fsa", "cut10.fsa"], dir.path());
    assert!(matches!(code(&out), 1), "{}", stderr(&out));
}

#[test]
fn fmt_in_place_check_and_stdin() {
    let dir = tempfile::tempdir().expect("temp dir");
    let messy = "// keep me\ntype   P{x:real,y:real}   // and me\nfn f(p:P)->real{p.x+p.y}\n";
    let path = dir.path().join("messy.fsa");
    std::fs::write(&path, messy).expect("write");

    let out = fsac(&["fmt", "--check", "messy.fsa"], dir.path());
    assert_eq!(code(&out), 1);
    assert!(stdout(&out).contains("messy.fsa"));
    assert_eq!(
        std::fs::read_to_string(&path).expect("read"),
        messy,
        "--check must not write"
    );

    let out = fsac(&["fmt", "messy.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let formatted = std::fs::read_to_string(&path).expect("read");
    assert_ne!(formatted, messy);
    assert!(formatted.contains("// keep me") && formatted.contains("// and me"));
    let out = fsac(&["fmt", "--check", "messy.fsa"], dir.path());
    assert_eq!(code(&out), 0);
    // No temporary file is left behind.
    let left: Vec<_> = std::fs::read_dir(dir.path()).expect("dir").collect();
    assert_eq!(left.len(), 1);

    let mut child = Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args(["fmt", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    use std::io::Write;
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(messy.as_bytes())
        .expect("write stdin");
    let out = child.wait_with_output().expect("wait");
    assert_eq!(stdout(&out), formatted);

    // A file that does not parse is left alone, with a diagnostic.
    std::fs::write(&path, "fn (").expect("write");
    let out = fsac(&["fmt", "messy.fsa"], dir.path());
    assert_eq!(code(&out), 1);
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "fn (");
}

/// The settings are listed without a spec, as text or as the docs page.
#[test]
fn settings_are_listed() {
    let out = fsac(&["evolve", "--list-settings"], &root());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.starts_with("key "), "{text}");
    assert!(
        text.lines()
            .any(|l| l.starts_with("mutation_rate ") && l.contains("0.1")),
        "{text}"
    );
    let out = fsac(
        &["evolve", "--list-settings", "--format", "markdown"],
        &root(),
    );
    assert_eq!(stdout(&out), fsac::settings::markdown());
    let out = fsac(&["explain", "settings"], &root());
    assert_eq!(code(&out), 0);
    assert_eq!(stdout(&out), fsac::settings::markdown());
    // Without --list-settings the spec is required.
    let out = fsac(&["evolve"], &root());
    assert_eq!(code(&out), 2);
}

#[test]
fn a_misspelt_set_key_gets_a_suggestion() {
    let out = fsac(
        &[
            "evolve",
            "examples/explore.fsa",
            "--set",
            "mutaton_rate=0.1",
        ],
        &root(),
    );
    assert_eq!(code(&out), 2);
    let err = stderr(&out);
    assert!(err.contains("unknown setting `mutaton_rate`"), "{err}");
    assert!(err.contains("did you mean `mutation_rate`?"), "{err}");
    let out = fsac(
        &["evolve", "examples/explore.fsa", "--set", "population=1"],
        &root(),
    );
    assert_eq!(code(&out), 2);
    assert!(!stderr(&out).contains("did you mean"), "{}", stderr(&out));
}

/// A small search, as one run with no target nor archive (the spec's
/// portfolio, target and archive are for users, not for tests that need a quick answer).
pub const TINY: [&str; 12] = [
    "--set",
    "runs=1",
    "--set",
    "target=0",
    "--set",
    "map_elites=0",
    "--set",
    "population=16",
    "--set",
    "trials=20",
    "--set",
    "initial_states=12",
];

fn evolve_tiny(dir: &Path, out_name: &str, threads: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "evolve",
        "explore.fsa",
        "-o",
        out_name,
        "-q",
        "--threads",
        threads,
        "--generations",
        "3",
    ];
    args.extend(TINY);
    args.extend(extra);
    fsac(&args, dir)
}

#[test]
fn evolve_writes_source_that_checks_formats_and_is_thread_independent() {
    let dir = examples_copy();
    let one = evolve_tiny(dir.path(), "one.fsa", "1", &[]);
    assert_eq!(code(&one), 0, "{}", stderr(&one));
    let two = evolve_tiny(dir.path(), "two.fsa", "2", &[]);
    assert_eq!(code(&two), 0, "{}", stderr(&two));
    let a = std::fs::read_to_string(dir.path().join("one.fsa")).expect("output");
    let b = std::fs::read_to_string(dir.path().join("two.fsa")).expect("output");
    assert_eq!(
        a, b,
        "the same seed must give the same bytes with 1 and 2 threads"
    );
    assert!(a.starts_with("// Evolved by fsac from explore.fsa"), "{a}");
    assert!(a.contains("seed 1, generation 3 of 3"), "{a}");
    assert!(dir.path().join("one.stats.csv").exists());

    let out = fsac(&["check", "one.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let out = fsac(&["fmt", "--check", "one.fsa"], dir.path());
    assert_eq!(
        code(&out),
        0,
        "emitted source must already be formatted: {}",
        stdout(&out)
    );

    let e1 = fsac(
        &["eval", "one.fsa", "--trials", "300", "--threads", "1"],
        dir.path(),
    );
    let e2 = fsac(
        &["eval", "one.fsa", "--trials", "300", "--threads", "2"],
        dir.path(),
    );
    assert_eq!(code(&e1), 0, "{}", stderr(&e1));
    assert_eq!(stdout(&e1), stdout(&e2));
    assert!(stdout(&e1).contains("success rate"));

    let out = fsac(&["run", "one.fsa", "--trace"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(stdout(&out).contains("ended:"));
}

#[test]
fn a_resumed_run_ends_as_an_uninterrupted_one() {
    let dir = examples_copy();
    let straight = evolve_tiny(dir.path(), "straight.fsa", "2", &[]);
    assert_eq!(code(&straight), 0, "{}", stderr(&straight));
    // Interrupt after one generation (the checkpoint is written after every one), then resume.
    let mut args = vec![
        "evolve",
        "explore.fsa",
        "-o",
        "resumed.fsa",
        "-q",
        "--generations",
        "1",
        "--checkpoint",
        "ck",
    ];
    args.extend(TINY);
    args.extend(["--checkpoint-every", "1"]);
    let first = fsac(&args, dir.path());
    assert_eq!(code(&first), 0, "{}", stderr(&first));
    assert!(dir.path().join("ck/checkpoint.json").exists());
    let resumed = fsac(
        &[
            "evolve",
            "explore.fsa",
            "-o",
            "resumed.fsa",
            "-q",
            "--resume",
            "ck",
            "--generations",
            "3",
        ],
        dir.path(),
    );
    assert_eq!(code(&resumed), 0, "{}", stderr(&resumed));
    let a = std::fs::read_to_string(dir.path().join("straight.fsa")).expect("output");
    let b = std::fs::read_to_string(dir.path().join("resumed.fsa")).expect("output");
    assert_eq!(a, b);
}

#[test]
fn dot_output_is_a_graph() {
    let out = fsac(&["dot", "examples/figure2.fsa"], &root());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = stdout(&out);
    insta::assert_snapshot!("figure2_dot", text);
    if Command::new("dot").arg("-V").output().is_ok() {
        let out = fsac(&["dot", "--svg", "examples/figure2.fsa"], &root());
        assert_eq!(code(&out), 0, "{}", stderr(&out));
        assert!(stdout(&out).contains("<svg"));
    }
}

#[test]
fn the_shipped_reachability_data_is_what_the_generator_writes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = fsac(&["data", "reachability", "-o", "again.csv"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let again = std::fs::read(dir.path().join("again.csv")).expect("written");
    let shipped = std::fs::read(root().join("examples/data/reachability.csv")).expect("shipped");
    assert!(
        again == shipped,
        "regenerate with `fsac data reachability -o examples/data/reachability.csv`"
    );
}
