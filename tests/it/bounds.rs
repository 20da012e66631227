//! Issue 23's bounds slice: each diagnostic of `fsac check` once when one
//! checked file imports another (item 18), the texts of item 19, `fsac data
//! reachability` streamed (item 22), and the language's per-trial bounds
//! (item 10): the step budget, the call chain's frames, a generation's size.

use crate::support::{code, fsac_bin, root, stderr, stdout};
use std::path::Path;

const LIB: &str = "fn helper(a: int, b: int) -> real {\n    a / b\n}\n";
const MAIN: &str = "use lib.helper\nfn g(y: int) -> real { helper(y, 2) }\n";

fn lib_and_main() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("lib.fsa"), LIB).expect("write");
    std::fs::write(dir.path().join("main.fsa"), MAIN).expect("write");
    dir
}

fn check(dir: &Path, format: &str) -> std::process::Output {
    fsac_bin(&["check", "--format", format, "lib.fsa", "main.fsa"], dir)
}

#[test]
fn an_imported_files_diagnostic_is_reported_once_in_json() {
    let dir = lib_and_main();
    let out = check(dir.path(), "json");
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert_eq!(lines[0]["code"], "W0201");
    assert_eq!(lines[0]["file"], "lib.fsa");
}

#[test]
fn an_imported_files_diagnostic_is_reported_once_in_github() {
    let dir = lib_and_main();
    let out = check(dir.path(), "github");
    let text = stdout(&out);
    assert_eq!(text.matches("::warning ").count(), 1, "{text}");
    assert!(text.contains("file=lib.fsa,"), "{text}");
}

#[test]
fn an_imported_files_diagnostic_is_reported_once_in_sarif() {
    let dir = lib_and_main();
    let out = check(dir.path(), "sarif");
    let log: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("one log");
    let results = log["runs"][0]["results"].as_array().expect("results");
    assert_eq!(results.len(), 1, "{results:?}");
    assert_eq!(results[0]["ruleId"], "W0201");
}

#[test]
fn an_imported_files_diagnostic_is_reported_once_in_text_credited_to_its_file() {
    let dir = lib_and_main();
    let out = check(dir.path(), "text");
    let text = stderr(&out);
    assert_eq!(text.matches("W0201").count(), 1, "{text}");
    assert!(text.contains("lib.fsa: ok, 1 warning"), "{text}");
    assert!(!text.contains("main.fsa: ok"), "{text}");
    // Checked alone, main still shows lib's warning, credited to lib.
    let out = fsac_bin(&["check", "main.fsa"], dir.path());
    let text = stderr(&out);
    assert_eq!(text.matches("W0201").count(), 1, "{text}");
    assert!(text.contains("lib.fsa: ok, 1 warning"), "{text}");
}

#[test]
fn a_file_named_with_and_without_dot_slash_is_one_file() {
    let dir = lib_and_main();
    let out = fsac_bin(
        &["check", "--format", "json", "./lib.fsa", "main.fsa"],
        dir.path(),
    );
    assert_eq!(stdout(&out).lines().count(), 1, "{}", stdout(&out));
}
