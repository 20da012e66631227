//! Paths and streams the binary meets (issue 23, items 2, 3 and four of
//! 22): one guard for every writer (an output that would replace an input,
//! through links; an output that cannot be written, found before the
//! search), the folders a `project` line may name and data contents never
//! quoted, provenance hashes that do not depend on how the spec is named,
//! `fmt` and read-only files, closed or full stderr and stdout, and resumed
//! checkpoints held to the checker's bounds.

use crate::support::{code, examples_copy, stderr, TINY_EVOLVE as TINY};
use std::os::unix::fs::{symlink, PermissionsExt};
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    crate::support::fsac_command()
}

fn fsac(args: &[&str], dir: &Path) -> Output {
    bin()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("the fsac binary runs")
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every file under `dir` with its bytes, sorted, links as their targets' text.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut res = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).expect("read dir") {
            let path = entry.expect("entry").path();
            let meta = std::fs::symlink_metadata(&path).expect("meta");
            let name = path.strip_prefix(dir).expect("below").display().to_string();
            if meta.file_type().is_symlink() {
                let to = std::fs::read_link(&path).expect("link");
                res.push((name, to.display().to_string().into_bytes()));
            } else if meta.is_dir() {
                stack.push(path);
            } else {
                res.push((name, read(&path)));
            }
        }
    }
    res.sort();
    res
}

fn refused(out: &Output, what: &str) -> String {
    let err = stderr(out);
    assert_eq!(code(out), 2, "{what}: {err}");
    assert!(err.starts_with("error: "), "{what}: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    err
}

// Item 2: one guard for every writer.

#[test]
fn no_writer_replaces_a_file_it_reads() {
    let dir = examples_copy();
    let p = dir.path();
    symlink("explore.fsa", p.join("spec-link.fsa")).expect("symlink");
    symlink("explorer.fsa", p.join("explorer-link.fsa")).expect("symlink");
    symlink("pr2", p.join("pr2-link")).expect("symlink");
    let mut evolve_ck = vec![
        "evolve",
        "explore.fsa",
        "-o",
        "x.fsa",
        "--checkpoint",
        "ck",
        "--checkpoint-every",
        "1",
    ];
    evolve_ck.extend(TINY);
    let out = fsac(&evolve_ck, p);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    std::fs::create_dir(p.join("ck-link")).expect("mkdir");
    symlink("../pr2/skills.fsa", p.join("ck-link/checkpoint.json")).expect("symlink");
    let before_ck = snapshot(p);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "export",
                "--to",
                "smach",
                "explorer.fsa",
                "-o",
                "explorer.fsa",
            ],
            "explorer.fsa",
        ),
        (
            vec![
                "export",
                "--to",
                "bt",
                "explorer.fsa",
                "-o",
                "pr2/skills.fsa",
            ],
            "skills.fsa",
        ),
        (
            vec![
                "export",
                "--to",
                "scxml",
                "explorer.fsa",
                "-o",
                "pr2-link/world.fsa",
            ],
            "world.fsa",
        ),
        (
            vec!["dot", "explorer.fsa", "-o", "explorer.fsa"],
            "explorer.fsa",
        ),
        (
            vec!["dot", "explorer-link.fsa", "-o", "explorer.fsa"],
            "explorer.fsa",
        ),
        (
            vec!["dot", "figure2.fsa", "-o", "./pr2/../figure2.fsa"],
            "figure2.fsa",
        ),
        // Model data a module reads (pr2/grasp.fsa reads data/reachability.csv).
        (
            vec!["dot", "pregrasp-evolved.fsa", "-o", "data/reachability.csv"],
            "reachability.csv",
        ),
        (
            vec!["plot", "explorer.stats.csv", "-o", "explorer.stats.csv"],
            "explorer.stats.csv",
        ),
        (
            vec!["serve", "explorer.fsa", "--log", "spec-link.fsa"],
            "explore.fsa",
        ),
        (
            vec!["serve", "explorer.fsa", "--log", "explorer.fsa"],
            "explorer.fsa",
        ),
    ];
    for (args, named) in &cases {
        let out = fsac(args, p);
        let err = refused(&out, &format!("{args:?}"));
        assert!(err.contains("would replace"), "{args:?}: {err}");
        assert!(err.contains(named), "{args:?}: {err}");
        assert_eq!(snapshot(p), before_ck, "{args:?} changed the tree");
    }
    // evolve: a statistics file, the checkpoint and the output must not be
    // an input (the resumed checkpoint included) or each other.
    let evolve_cases: [&[&str]; 4] = [
        // The resumed checkpoint is an input; a checkpoint into a module,
        // or onto the output, is refused too.
        &["-o", "ck/checkpoint.json", "--resume", "ck"],
        &["-o", "y.fsa", "--checkpoint", "ck-link"],
        &["-o", "ck/checkpoint.json", "--checkpoint", "ck"],
        &["-o", "explore.fsa"],
    ];
    for extra in evolve_cases {
        let mut args = vec!["evolve", "explore.fsa"];
        args.extend(extra);
        args.extend(TINY);
        let out = fsac(&args, p);
        let err = refused(&out, &format!("{args:?}"));
        assert!(
            err.contains("would replace") || err.contains("same file"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("finished generation"), "{args:?}: {err}");
        assert_eq!(snapshot(p), before_ck, "{args:?} changed the tree");
    }
}

#[test]
fn evolve_finds_an_output_it_cannot_write_before_the_search() {
    let dir = examples_copy();
    let p = dir.path();
    std::fs::create_dir(p.join("a-dir")).expect("mkdir");
    symlink("nowhere/at/all.fsa", p.join("dangling.fsa")).expect("symlink");
    symlink("a-dir", p.join("dir-link.fsa")).expect("symlink");
    for target in ["a-dir", "dangling.fsa", "dir-link.fsa"] {
        // A search long enough that running it first would show.
        let args = [
            "evolve",
            "explore.fsa",
            "-o",
            target,
            "--generations",
            "3",
            "--set",
            "population=10",
            "--set",
            "elitism=1",
            "--set",
            "trials=5",
            "-q",
        ];
        let out = fsac(&args, p);
        let err = refused(&out, target);
        assert!(err.contains(target), "{target}: {err}");
        assert!(!err.contains("finished generation"), "{target}: {err}");
        assert!(
            !p.join("a-dir.stats.csv").exists() && !p.join("dangling.stats.csv").exists(),
            "{target}: the search ran"
        );
    }
}

#[test]
fn other_writers_refuse_a_directory_before_writing() {
    let dir = examples_copy();
    let p = dir.path();
    std::fs::create_dir(p.join("a-dir")).expect("mkdir");
    for args in [
        vec!["export", "--to", "yasmin", "explorer.fsa", "-o", "a-dir"],
        vec!["dot", "explorer.fsa", "-o", "a-dir"],
        vec!["plot", "explorer.stats.csv", "-o", "a-dir"],
        vec!["data", "reachability", "-o", "a-dir"],
    ] {
        let out = fsac(&args, p);
        let err = refused(&out, &format!("{args:?}"));
        assert!(err.contains("a-dir"), "{args:?}: {err}");
    }
}

// Item 3: the folder a `project` line may name; data never quoted.

const SECRET: &str = "TOPSECRET-TOKEN-123";

fn model_spec(data: &str) -> String {
    format!(
        "model m = rbf_classifier(data: \"{data}\", inputs: 2, classes: 3, centers: 2, seed: 0)\n\n\
         world W {{\n    x: real = uniform(0, 1)\n    c: real = 0\n}}\n\n\
         skill C -> done {{\n    c = m.classify([x, x])\n    done\n}}\n"
    )
}

const FORMATS: [&str; 4] = ["text", "json", "github", "sarif"];

fn check_all_formats(spec: &str, cwd: &Path) -> Vec<(String, Output)> {
    FORMATS
        .iter()
        .map(|f| {
            let out = fsac(&["check", "--format", f, spec], cwd);
            (f.to_string(), out)
        })
        .collect()
}

fn all_text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn a_project_line_cannot_leave_the_repository_and_data_is_never_quoted() {
    let dir = tempfile::tempdir().expect("temp dir");
    let top = dir.path();
    // A secret outside the repository, and the repository (`.git`) with a spec deep inside.
    std::fs::write(top.join("secret.csv"), format!("x,y,c\n{SECRET},1,0\n")).expect("w");
    let repo = top.join("repo");
    let deep = repo.join("a/b");
    std::fs::create_dir_all(&deep).expect("mkdir");
    std::fs::create_dir(repo.join(".git")).expect("mkdir");
    let up = "../".repeat(deep.components().count() + 2);
    let secret = top.join("secret.csv");
    let from_root = format!(
        "{up}{}",
        secret.display().to_string().trim_start_matches('/')
    );
    let escapes = [
        format!("project \"{up}\"\n{}", model_spec(&from_root)),
        format!(
            "project \"../../..\"\n{}",
            model_spec("../../../secret.csv")
        ),
    ];
    for spec in &escapes {
        std::fs::write(deep.join("s.fsa"), spec).expect("w");
        for (format, out) in check_all_formats("s.fsa", &deep) {
            let text = all_text(&out);
            assert_eq!(code(&out), 1, "{format}: {text}");
            assert!(
                !text.contains(SECRET),
                "{format}: the data was quoted: {text}"
            );
            assert!(text.contains("E0120"), "{format}: {text}");
        }
    }
    // A link inside the repository that leads out of it is no way round.
    symlink(top, repo.join("out")).expect("symlink");
    std::fs::write(
        deep.join("s.fsa"),
        format!(
            "project \"../../out\"\n{}",
            model_spec("../../out/secret.csv")
        ),
    )
    .expect("w");
    let out = fsac(&["check", "s.fsa"], &deep);
    assert_eq!(code(&out), 1, "{}", all_text(&out));
    assert!(!all_text(&out).contains(SECRET), "{}", all_text(&out));
    assert!(all_text(&out).contains("E0120"), "{}", all_text(&out));

    // Inside the repository a `project` line may name any folder (its own
    // data then reads from there), and a bad row is located, not quoted.
    std::fs::create_dir_all(repo.join("data")).expect("mkdir");
    std::fs::write(
        repo.join("data/bad.csv"),
        format!("x,y,c\n0.5,0.5,1\n0.1,{SECRET},2\n"),
    )
    .expect("w");
    std::fs::write(
        deep.join("s.fsa"),
        format!("project \"../..\"\n{}", model_spec("../../data/bad.csv")),
    )
    .expect("w");
    for (format, out) in check_all_formats("s.fsa", &deep) {
        let text = all_text(&out);
        assert_eq!(code(&out), 1, "{format}: {text}");
        assert!(
            !text.contains(SECRET),
            "{format}: the data was quoted: {text}"
        );
        assert!(text.contains("line 3, column 2"), "{format}: {text}");
        assert!(text.contains("not a finite number"), "{format}: {text}");
    }
    // Data reached through a link inside the project that leads out of it.
    symlink(top.join("secret.csv"), repo.join("data/link.csv")).expect("symlink");
    std::fs::write(
        deep.join("s.fsa"),
        format!("project \"../..\"\n{}", model_spec("../../data/link.csv")),
    )
    .expect("w");
    for (format, out) in check_all_formats("s.fsa", &deep) {
        let text = all_text(&out);
        assert_eq!(code(&out), 1, "{format}: {text}");
        assert!(
            !text.contains(SECRET),
            "{format}: the data was quoted: {text}"
        );
        assert!(text.contains("cannot read model data"), "{format}: {text}");
        if format == "text" {
            assert!(text.contains("outside the project folder"), "{text}");
        }
    }
    // A class field too.
    std::fs::write(
        repo.join("data/bad.csv"),
        format!("x,y,c\n0.5,0.5,{SECRET}\n"),
    )
    .expect("w");
    for (format, out) in check_all_formats("s.fsa", &deep) {
        let text = all_text(&out);
        assert_eq!(code(&out), 1, "{format}: {text}");
        assert!(
            !text.contains(SECRET),
            "{format}: the data was quoted: {text}"
        );
    }
}

#[test]
fn without_a_marker_a_project_line_stays_in_its_folder_unless_the_command_line_says() {
    let dir = tempfile::tempdir().expect("temp dir");
    let top = dir.path();
    std::fs::write(top.join("secret.csv"), format!("x,y,c\n{SECRET},1,0\n")).expect("w");
    std::fs::create_dir(top.join("spec")).expect("mkdir");
    std::fs::write(
        top.join("spec/s.fsa"),
        format!("project \"..\"\n{}", model_spec("../secret.csv")),
    )
    .expect("w");
    let out = fsac(&["check", "--format", "github", "s.fsa"], &top.join("spec"));
    assert_eq!(code(&out), 1, "{}", all_text(&out));
    assert!(!all_text(&out).contains(SECRET), "{}", all_text(&out));
    assert!(all_text(&out).contains("--project"), "{}", all_text(&out));
    // Named on the command line, the same folder is the user's choice: the
    // line agrees with it, and the (bad) row is reported without its text.
    let out = fsac(
        &["check", "--project", "..", "--format", "github", "s.fsa"],
        &top.join("spec"),
    );
    let text = all_text(&out);
    assert_eq!(code(&out), 1, "{text}");
    assert!(!text.contains(SECRET), "{text}");
    assert!(text.contains("not a finite number"), "{text}");
    assert!(!text.contains("E0120"), "{text}");
}

// Item 22: provenance, read-only files, broken streams, checkpoints.

fn header_hash(text: &str) -> String {
    let at = text.find("sources sha256 ").expect("a hash") + "sources sha256 ".len();
    text[at..at + 16].to_string()
}

#[test]
fn the_sources_hash_does_not_depend_on_how_the_spec_is_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let ex = examples_copy();
    crate::support::copy_dir(ex.path(), &dir.path().join("ex"));
    let mut hashes = Vec::new();
    let inside = dir.path().join("ex");
    for (cwd, spec, out) in [
        (dir.path(), "ex/explore.fsa", "ex/a.fsa"),
        (dir.path(), "./ex/explore.fsa", "ex/b.fsa"),
        (dir.path(), "ex/../ex/explore.fsa", "ex/c.fsa"),
        (inside.as_path(), "./explore.fsa", "d.fsa"),
        (inside.as_path(), "explore.fsa", "e.fsa"),
    ] {
        let mut args = vec!["evolve", spec, "-o", out];
        args.extend(TINY);
        let run = fsac(&args, cwd);
        assert_eq!(code(&run), 0, "{spec}: {}", stderr(&run));
        let text = std::fs::read_to_string(cwd.join(out)).expect("written");
        hashes.push(header_hash(&text));
    }
    assert!(hashes.iter().all(|h| *h == hashes[0]), "{hashes:?}");
}

#[test]
fn fmt_leaves_a_read_only_file_alone() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("ro.fsa");
    let messy = "fn   f(x:real)->real{x}\n";
    std::fs::write(&path, messy).expect("w");
    std::fs::write(dir.path().join("rw.fsa"), messy).expect("w");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).expect("chmod");
    let out = fsac(&["fmt", "ro.fsa", "rw.fsa"], dir.path());
    let err = stderr(&out);
    assert_eq!(code(&out), 2, "{err}");
    assert!(err.contains("ro.fsa") && err.contains("read-only"), "{err}");
    assert_eq!(std::fs::read_to_string(&path).expect("r"), messy);
    let mode = std::fs::metadata(&path).expect("meta").permissions().mode() & 0o777;
    assert_eq!(mode, 0o444);
    // The writable one is still formatted.
    assert_ne!(
        std::fs::read_to_string(dir.path().join("rw.fsa")).expect("r"),
        messy
    );
}

/// Runs fsac with its stdout and stderr as given.
fn with_streams(args: &[&str], dir: &Path, out: Stdio, err: Stdio) -> i32 {
    let status = bin()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .status()
        .expect("runs");
    status.code().unwrap_or(-1)
}

fn dev_full() -> Stdio {
    Stdio::from(
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full"),
    )
}

/// A pipe whose reading end is already closed (writes get EPIPE).
fn closed_pipe(args: &[&str], dir: &Path, which: &str) -> i32 {
    let mut cmd = bin();
    cmd.args(args).current_dir(dir).stdin(Stdio::null());
    if which == "stderr" {
        cmd.stderr(Stdio::piped()).stdout(Stdio::null());
    } else {
        cmd.stdout(Stdio::piped()).stderr(Stdio::null());
    }
    let mut child = cmd.spawn().expect("spawn");
    drop(child.stderr.take());
    drop(child.stdout.take());
    child.wait().expect("wait").code().unwrap_or(-1)
}

#[test]
fn a_closed_or_full_stderr_or_stdout_is_not_a_panic() {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = dir.path();
    // Many diagnostics, so that a pipe's buffer cannot hide a failed write.
    let mut bad = String::new();
    for i in 0..300 {
        bad.push_str(&format!("fn f{i}(x: real) -> real {{ y{i} }}\n"));
    }
    std::fs::write(p.join("bad.fsa"), bad).expect("w");
    // Errors in the spec: status 1 however stderr fares.
    assert_eq!(
        with_streams(&["check", "bad.fsa"], p, Stdio::null(), dev_full()),
        1
    );
    assert_eq!(closed_pipe(&["check", "bad.fsa"], p, "stderr"), 1);
    assert_eq!(closed_pipe(&["check", "missing.fsa"], p, "stderr"), 2);
    // stdout full: could not do its job (2); closed by its reader: 0.
    for format in ["json", "sarif", "github"] {
        let args = ["check", "--format", format, "bad.fsa"];
        assert_eq!(
            with_streams(&args, p, dev_full(), Stdio::null()),
            2,
            "{format}"
        );
        assert_eq!(
            with_streams(&args, p, dev_full(), dev_full()),
            2,
            "{format}"
        );
        assert_eq!(closed_pipe(&args, p, "stdout"), 0, "{format}");
    }
}

#[test]
fn a_resumed_checkpoint_is_held_to_the_checkers_bounds() {
    let dir = examples_copy();
    let p = dir.path();
    let mut args = vec!["evolve", "explore.fsa", "-o", "x.fsa", "--checkpoint", "ck"];
    args.extend(["--checkpoint-every", "1"]);
    args.extend(TINY);
    let out = fsac(&args, p);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let good: serde_json::Value =
        serde_json::from_slice(&read(&p.join("ck/checkpoint.json"))).expect("json");
    let cases: [(&str, serde_json::Value, &str); 5] = [
        ("/settings/tournament_size", 0.into(), "tournament_size"),
        ("/settings/mutation_rate", 2.0.into(), "mutation_rate"),
        (
            "/settings/migration_interval",
            0.into(),
            "migration_interval",
        ),
        ("/generation", 4_294_967_295u64.into(), "generation"),
        (
            "/settings/generations",
            4_000_000_000u64.into(),
            "generations",
        ),
    ];
    for (pointer, value, named) in cases {
        let mut bad = good.clone();
        *bad.pointer_mut(pointer).expect(pointer) = value.clone();
        std::fs::create_dir_all(p.join("bad")).expect("mkdir");
        std::fs::write(p.join("bad/checkpoint.json"), bad.to_string()).expect("w");
        let out = fsac(
            &[
                "evolve",
                "explore.fsa",
                "-o",
                "y.fsa",
                "-q",
                "--resume",
                "bad",
            ],
            p,
        );
        let err = refused(&out, &format!("{pointer} = {value}"));
        assert!(err.contains("cannot resume"), "{pointer}: {err}");
        assert!(err.contains(named), "{pointer}: {err}");
        assert!(!p.join("y.fsa").exists(), "{pointer}: wrote an output");
    }
}
