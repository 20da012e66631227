//! `fsac diff`: the semantic diff of two automata (matching, report, exit
//! codes, JSON, `--eval`), bad input (E0700–E0702, files that do not check),
//! and git: a real `git diff` with `fsac diff` as the external driver on two
//! evolved files of the explorer spec, and the textconv view.

use crate::support::{code, examples_copy, fsac_bin, root, stderr, stdout};
use fsac::diff::{diff, Automaton};

use std::path::Path;

/// The shipped explorer and, committed beside the tests, the explorer
/// evolved from the same spec with seed 2.
const SEED2: &str = "tests/data/diff/explorer2.fsa";

fn automaton(dir: &Path, name: &str, text: &str) -> Automaton {
    let loader = crate::support::DirLoader {
        root: dir.to_path_buf(),
    };
    let checked = fsac::check(name, text, &loader);
    assert!(
        !checked.has_errors(),
        "{}",
        crate::support::rendered(&checked)
    );
    let idx = fsac::diff::model::pick(&checked, None).expect("one automaton");
    Automaton::from_checked(&checked, idx)
}

fn explorer_text() -> String {
    std::fs::read_to_string(root().join("examples/explorer.fsa")).expect("read")
}

#[test]
fn same_file_is_empty_and_exit_0() {
    let out = fsac_bin(
        &["diff", "examples/explorer.fsa", "examples/explorer.fsa"],
        &root(),
    );
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert_eq!(stdout(&out), "");
    let a = automaton(&root().join("examples"), "explorer.fsa", &explorer_text());
    assert!(diff(&a, &a).is_empty());
}

#[test]
fn rewired_transition_gene_and_limit() {
    let dir = examples_copy();
    let changed = explorer_text()
        .replacen(
            "failure -> NeuralNetwork_51",
            "failure -> ExitSuccess_33",
            1,
        )
        .replace("2.763530578006482", "0.0")
        .replace("limit 30", "limit 40");
    std::fs::write(dir.path().join("changed.fsa"), &changed).expect("write");
    let out = fsac_bin(&["diff", "explorer.fsa", "changed.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("RobotMove_23: failure → ExitSuccess_33 (was NeuralNetwork_51)"),
        "{text}"
    );
    assert!(text.contains("limit: 30 → 40"), "{text}");
    // Values are in units: the first weight 2.7635 set to 0.
    assert!(
        text.contains("NeuralNetwork_18: brain 1 of 21 values moved, largest 2.764"),
        "{text}"
    );

    let out = fsac_bin(
        &["diff", "explorer.fsa", "changed.fsa", "--format", "json"],
        dir.path(),
    );
    assert_eq!(code(&out), 1);
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(json["equal"], false);
    assert_eq!(json["limit"]["old"], 30);
    assert_eq!(json["limit"]["new"], 40);
    let p = &json["params"][0];
    assert_eq!(p["state"], "NeuralNetwork_18");
    assert_eq!(p["moved"], 1);
    assert_eq!(p["of"], 21);
    let largest = p["largest"].as_f64().expect("a number");
    assert!(largest > 0.0, "{p}");
    assert!(json["rewired"]
        .as_array()
        .is_some_and(|r| r.iter().any(|w| w["state"] == "RobotMove_23"
            && w["outcome"] == "failure"
            && w["old"] == "NeuralNetwork_51"
            && w["new"] == "ExitSuccess_33")));
}

/// A state renumbered (its name changes everywhere) is found by structure:
/// one rename, nothing rewired, the same shape.
#[test]
fn renumbered_state_is_a_rename() {
    let text = explorer_text();
    let renamed = text.replace("RobotMove_23", "RobotMove_999");
    let dir = root().join("examples");
    let (a, b) = (
        automaton(&dir, "explorer.fsa", &text),
        automaton(&dir, "explorer.fsa", &renamed),
    );
    let r = diff(&a, &b);
    assert_eq!(r.renamed.len(), 1, "{r:?}");
    assert_eq!(r.renamed[0].old, "RobotMove_23");
    assert_eq!(r.renamed[0].new, "RobotMove_999");
    assert!(
        r.rewired.is_empty() && r.added.is_empty() && r.removed.is_empty(),
        "{r:?}"
    );
    assert!(r.same_shape);
}

/// Every state renumbered: names match nothing, and structure (refinement,
/// or VF2 on the whole shape) pairs every state.
#[test]
fn all_states_renumbered_same_shape() {
    let text = explorer_text();
    let mut renamed = text.clone();
    for skill in ["NeuralNetwork", "RobotMove", "ExitSuccess"] {
        renamed = renamed.replace(&format!("{skill}_"), &format!("{skill}_10"));
    }
    let dir = root().join("examples");
    let (a, b) = (
        automaton(&dir, "explorer.fsa", &text),
        automaton(&dir, "explorer.fsa", &renamed),
    );
    let r = diff(&a, &b);
    assert!(r.same_shape, "{r:?}");
    assert_eq!(r.renamed.len(), a.states.len(), "{r:?}");
    assert!(
        r.rewired.is_empty() && r.params.is_empty() && r.start.is_none(),
        "{r:?}"
    );
}

/// A copy of `examples/` with the seed-2 explorer beside the shipped one.
fn with_seed2() -> tempfile::TempDir {
    let dir = examples_copy();
    std::fs::copy(root().join(SEED2), dir.path().join("explorer2.fsa")).expect("copy");
    dir
}

#[test]
fn another_seed_fits_one_screen() {
    let dir = with_seed2();
    let out = fsac_bin(&["diff", "explorer.fsa", "explorer2.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let text = stdout(&out);
    println!("{text}");
    assert!(text.lines().count() <= 40, "more than a screen:\n{text}");
    assert!(text.lines().all(|l| l.chars().count() <= 100), "{text}");
}

#[test]
fn eval_runs_both_on_the_same_worlds() {
    let dir = examples_copy();
    let slower = explorer_text().replacen(
        "failure -> NeuralNetwork_51",
        "failure -> ExitSuccess_33",
        1,
    );
    std::fs::write(dir.path().join("changed.fsa"), slower).expect("write");
    let args = [
        "diff",
        "explorer.fsa",
        "changed.fsa",
        "--eval",
        "200",
        "--format",
        "json",
    ];
    let out = fsac_bin(&args, dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    let b = &json["behaviour"];
    assert_eq!(b["trials"], 200);
    let (lo, hi) = (
        b["difference_ci95"][0].as_f64().unwrap(),
        b["difference_ci95"][1].as_f64().unwrap(),
    );
    let d = b["difference"].as_f64().unwrap();
    assert!(lo <= d && d <= hi);
    let diff_rate =
        b["new_success_rate"].as_f64().unwrap() - b["old_success_rate"].as_f64().unwrap();
    assert!((d - diff_rate).abs() < 1e-12);
    // Each listed world really ends as reported: replay it with `fsac run`.
    let first = &b["first"][0];
    let trial = first["trial"].as_u64().expect("a disagreement").to_string();
    for (file, ending) in [
        ("explorer.fsa", &first["old"]),
        ("changed.fsa", &first["new"]),
    ] {
        let run = fsac_bin(&["run", file, "--seed", "1", "--trial", &trial], dir.path());
        let last = stdout(&run);
        assert!(
            last.contains(&format!("ended: {}", ending.as_str().unwrap())),
            "{file} trial {trial}: {last}"
        );
    }
    // The same automaton against itself agrees on every world.
    let same = fsac_bin(
        &["diff", "explorer.fsa", "explorer.fsa", "--eval", "50"],
        dir.path(),
    );
    assert_eq!(code(&same), 0);
}

#[test]
fn bad_input_is_a_diagnostic_and_exit_2() {
    let d = "tests/data/diff/";
    let cases: &[(&[&str], &str)] = &[
        (&["examples/explore.fsa", "examples/explorer.fsa"], "E0700"),
        (
            &[&format!("{d}room.fsa"), &format!("{d}table.fsa")],
            "E0701",
        ),
        (
            &[
                "--name",
                "A",
                &format!("{d}room.fsa"),
                &format!("{d}table.fsa"),
            ],
            "E0702",
        ),
        (
            &[&format!("{d}broken.fsa"), "examples/explorer.fsa"],
            "E0001",
        ),
        (
            &[
                "--name",
                "Z",
                &format!("{d}room.fsa"),
                &format!("{d}room.fsa"),
            ],
            "E0700",
        ),
        (
            &["examples/explorer.fsa", "no/such/file.fsa"],
            "cannot read",
        ),
    ];
    for (args, wanted) in cases {
        let mut all = vec!["diff"];
        all.extend(args.iter());
        let out = fsac_bin(&all, &root());
        assert_eq!(code(&out), 2, "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(wanted), "{args:?}: {}", stderr(&out));
        assert_eq!(stdout(&out), "", "{args:?}");
    }
    let ok = fsac_bin(
        &[
            "diff",
            "--name",
            "A",
            &format!("{d}room.fsa"),
            &format!("{d}room.fsa"),
        ],
        &root(),
    );
    assert_eq!(code(&ok), 0, "{}", stderr(&ok));
}

fn git(dir: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new("git")
        .args([
            "-c",
            "user.name=t",
            "-c",
            "user.email=t@t",
            "-c",
            "commit.gpgsign=false",
        ])
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .env_remove("GIT_EXTERNAL_DIFF")
        .output()
        .expect("git runs")
}

/// A real `git diff` between two commits of `explorer.fsa` (the shipped
/// one, then the one evolved with seed 2): git hands the driver two
/// temporary blobs, and both are checked against the work tree's spec.
#[test]
fn git_external_driver_and_textconv() {
    let Some(()) = crate::support::external_tool("git", || {
        git(Path::new("."), &["--version"])
            .status
            .success()
            .then_some(())
    }) else {
        return;
    };
    let dir = with_seed2();
    let p = dir.path();
    let direct = fsac_bin(&["diff", "explorer.fsa", "explorer2.fsa"], p);
    std::fs::write(p.join(".gitattributes"), "*.fsa diff=fsa\n").expect("write");
    assert!(git(p, &["init", "-q"]).status.success());
    assert!(git(p, &["add", "-A"]).status.success());
    assert!(git(p, &["commit", "-qm", "one"]).status.success());
    std::fs::copy(p.join("explorer2.fsa"), p.join("explorer.fsa")).expect("copy");
    assert!(git(p, &["commit", "-qam", "two"]).status.success());

    let fsac = env!("CARGO_BIN_EXE_fsac");
    let command = format!("diff.fsa.command={fsac} diff");
    let out = git(
        p,
        &[
            "-c",
            &command,
            "diff",
            "HEAD~1",
            "HEAD",
            "--",
            "explorer.fsa",
        ],
    );
    let text = stdout(&out);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        text.starts_with("diff --fsac a/explorer.fsa b/explorer.fsa\n"),
        "{text}"
    );
    // The same report as `fsac diff` of the two files, after git's header and the report's title.
    let body = stdout(&direct);
    let skip = |t: &str, n: usize| t.lines().skip(n).collect::<Vec<_>>().join("\n");
    assert_eq!(
        skip(&text, 2),
        skip(&body, 1),
        "git:\n{text}\ndirect:\n{body}"
    );
    assert!(
        text.contains("added (11)") && text.contains("removed (19)"),
        "{text}"
    );
    // An edit in the work tree (unstaged): a rewired transition, in git's own terms.
    let edited = std::fs::read_to_string(p.join("explorer.fsa"))
        .expect("read")
        .replacen("failure -> ExitSuccess_14", "failure -> ExitSuccess_81", 1);
    std::fs::write(p.join("explorer.fsa"), edited).expect("write");
    let out = git(p, &["-c", &command, "diff", "--", "explorer.fsa"]);
    let text = stdout(&out);
    assert!(
        text.contains(": failure → ExitSuccess_81 (was ExitSuccess_14)"),
        "{text}"
    );

    // The textconv view of the same edit: no imports needed, state names in hunk headers.
    let textconv = format!("diff.fsa.textconv={fsac} diff --textconv");
    let xfuncname = r"diff.fsa.xfuncname=^[ \t]*((state|fsa|skill|world|evolve|fn|type)[ \t]+[A-Za-z_][A-Za-z0-9_]*.*)$";
    let out = git(
        p,
        &[
            "-c",
            &textconv,
            "-c",
            xfuncname,
            "diff",
            "--",
            "explorer.fsa",
        ],
    );
    let text = stdout(&out);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        text.lines()
            .any(|l| l.starts_with("@@ ") && l.contains(" state ") && l.contains(" = ")),
        "no state in a hunk header:\n{text}"
    );
    assert!(text.contains("+    failure -> ExitSuccess_81"), "{text}");
}

#[test]
fn textconv_needs_no_imports() {
    let dir = tempfile::tempdir().expect("temp dir");
    // Alone in a folder: its `use` lines name files that are not there.
    std::fs::copy(
        root().join("examples/explorer.fsa"),
        dir.path().join("x.fsa"),
    )
    .expect("copy");
    let out = fsac_bin(&["diff", "--textconv", "x.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("state RobotMove_23 = RobotMove\n    success -> NeuralNetwork_20\n    failure -> NeuralNetwork_51\n"), "{text}");
    assert!(text.contains("    brain: 2.764 -2.884 "), "{text}");
}

/// One skill `S` with outcomes `a`, `b` everywhere; `wire[i]` gives state
/// `i`'s two targets (`None`: exit `done`). State `i` is stored at place
/// `order[i]` and named `{prefix}_{i}`, so the two sides share no name and
/// no numbering.
fn symmetric(prefix: &str, wire: &[[Option<usize>; 2]], order: &[usize]) -> Automaton {
    use fsac::fsa::view::{Param, StateView, To};
    use fsac::fsa::ParamKind;
    let size = ParamKind::Real {
        len: 1,
        lo: 0.0,
        hi: 1.0,
    };
    let mut states: Vec<Option<StateView>> = vec![None; wire.len()];
    for (i, targets) in wire.iter().enumerate() {
        let next = ["a", "b"]
            .iter()
            .zip(targets)
            .map(|(o, t)| {
                let d = t.map_or_else(|| To::Exit("done".into()), |t| To::State(order[t]));
                (o.to_string(), d)
            })
            .collect();
        states[order[i]] = Some(StateView {
            name: format!("{prefix}_{i}"),
            skill: "S".into(),
            edges: next,
            ends: Vec::new(),
            params: vec![Param::new("size", &size, vec![0.5])],
        });
    }
    Automaton {
        name: "Sym".into(),
        exits: vec!["done".into()],
        start: order[0],
        states: states
            .into_iter()
            .map(|s| s.expect("every place"))
            .collect(),
        limit: Some(30),
        reward: None,
    }
}

/// 21 states of one skill that refinement cannot tell apart: the start,
/// twelve interchangeable states that lead back to it, and eight in rings
/// (`rings` of them, of equal length) that also lead back to it. Only the
/// rings differ between two such automata.
fn start_twins_rings(rings: usize) -> Vec<[Option<usize>; 2]> {
    let mut w = vec![[None, None]];
    w.extend((0..12).map(|_| [Some(0), None]));
    let len = 8 / rings;
    for r in 0..8 {
        let ring = r / len;
        w.push([Some(13 + ring * len + (r + 1) % len), Some(0)]);
    }
    w
}

/// Old state `i` at place `i`; new state `i` at a shuffled place.
fn shuffled(n: usize) -> Vec<usize> {
    (0..n).map(|i| (i * 8 + 5) % n).collect()
}

#[test]
fn symmetric_shapes_of_one_skill_finish_quickly() {
    let n = 21;
    let ident: Vec<usize> = (0..n).collect();
    let old = symmetric("S", &start_twins_rings(2), &ident);
    // The same rings, renamed and reordered: one isomorphism pairs every state.
    let same = symmetric("T", &start_twins_rings(2), &shuffled(n));
    // One ring of eight instead of two of four: no isomorphism exists.
    let other = symmetric("T", &start_twins_rings(1), &shuffled(n));
    let t = std::time::Instant::now();
    let r = diff(&old, &same);
    let iso = t.elapsed();
    assert!(r.same_shape, "{r:?}");
    assert_eq!(r.renamed.len(), n, "{r:?}");
    assert!(r.rewired.is_empty() && r.added.is_empty(), "{r:?}");
    let t = std::time::Instant::now();
    let r = diff(&old, &other);
    let non_iso = t.elapsed();
    println!("isomorphic: {iso:?}, not isomorphic: {non_iso:?}");
    assert!(!r.same_shape, "{r:?}");
    assert!(
        iso.as_secs_f64() < 2.0 && non_iso.as_secs_f64() < 2.0,
        "{iso:?} {non_iso:?}"
    );
}

/// When the shape search runs out of steps, the partial matching of names
/// and refinement stands, and the report says so (in text too).
#[test]
fn shape_search_budget_falls_back_to_refinement() {
    use fsac::diff::{equivalence, matching, report};
    let n = 21;
    let old = symmetric("S", &start_twins_rings(2), &(0..n).collect::<Vec<_>>());
    let new = symmetric("T", &start_twins_rings(2), &shuffled(n));
    let full = matching::match_states(&old, &new);
    assert!(full.isomorphic && !full.gave_up, "{full:?}");
    let m = matching::match_states_within(&old, &new, 3);
    assert!(m.gave_up && !m.isomorphic, "{m:?}");
    // Refinement pairs the start (the one state marked so) all the same.
    assert_eq!(m.old[0], Some(new.start), "{m:?}");
    let r = report::report(&old, &new, &m, equivalence::equivalence(&old, &new));
    assert!(r.shape_search_gave_up && !r.same_shape, "{r:?}");
    let text = report::text(&r, "a", "b", false);
    assert!(
        text.contains("the search for the same shape ran out of its budget"),
        "{text}"
    );
}

/// The diff of an automaton with itself, and with a renumbered and reordered
/// copy, reports no change but the names, on shapes refinement leaves open.
#[test]
fn renumbered_symmetric_copy_is_only_renamed() {
    for rings in [1, 2, 4] {
        let n = 21;
        let old = symmetric("S", &start_twins_rings(rings), &(0..n).collect::<Vec<_>>());
        assert!(diff(&old, &old).is_empty());
        let mut new = symmetric("S", &start_twins_rings(rings), &shuffled(n));
        assert!(diff(&new, &new).is_empty());
        for s in &mut new.states {
            s.name = s.name.replace("S_", "T_");
        }
        let r = diff(&old, &new);
        assert!(r.same_shape && r.equivalent, "{r:?}");
        assert_eq!(r.renamed.len(), n);
        assert!(r.rewired.is_empty() && r.params.is_empty(), "{r:?}");
        // Each state its own value: the pairing keeps the values (an
        // automorphism of the shape would show them moved).
        let mut old = old;
        for a in [&mut old, &mut new] {
            for s in &mut a.states {
                let i: f64 = s.name[2..].parse().expect("a number");
                let p = &s.params[0];
                s.params[0] = fsac::fsa::view::Param::new(&p.name, &p.kind, vec![i / 100.0]);
            }
        }
        let r = diff(&old, &new);
        assert!(r.same_shape && r.equivalent, "{r:?}");
        assert!(r.rewired.is_empty() && r.params.is_empty(), "{r:?}");
        for c in &r.renamed {
            assert_eq!(c.old[2..], c.new[2..], "{r:?}");
        }
    }
}

/// Two automata that do the same with different layouts: `Twins` has two
/// `Step` states where `One` has one (each doing what the other does) and
/// `Loop3` three. They are reported equivalent, with which state does what; a
/// changed value is not.
#[test]
fn same_behaviour_other_layout_is_equivalent() {
    let d = "tests/data/diff/";
    let (twins, one, loop3) = (
        format!("{d}equiv_twins.fsa"),
        format!("{d}equiv_one.fsa"),
        format!("{d}equiv_loop3.fsa"),
    );
    let out = fsac_bin(&["diff", &twins, &one], &root());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let text = stdout(&out);
    assert!(!text.contains("no state corresponds"), "{text}");
    assert!(text.contains("equivalent: from the start"), "{text}");
    assert!(text.contains("    Step_1, Step_2 ↔ Step_9\n"), "{text}");
    let out = fsac_bin(&["diff", &twins, &loop3, "--format", "json"], &root());
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(json["equivalent"], true, "{json}");
    assert_eq!(
        json["correspondence"][0]["new"],
        serde_json::json!(["Step_4", "Step_7", "Step_8"]),
        "{json}"
    );
    assert_eq!(
        json["correspondence"][1]["old"],
        serde_json::json!(["Look_3"]),
        "{json}"
    );
    // And they do behave the same on every world.
    let out = fsac_bin(
        &["diff", &twins, &loop3, "--eval", "300", "--format", "json"],
        &root(),
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(json["behaviour"]["disagreements"], 0, "{json}");
    // One value changed: not equivalent, and no correspondence claimed.
    let text = std::fs::read_to_string(root().join(&loop3)).expect("read");
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::copy(root().join(&twins), dir.path().join("twins.fsa")).expect("copy");
    std::fs::write(
        dir.path().join("moved.fsa"),
        text.replacen("size: 0.5", "size: 0.75", 1),
    )
    .expect("write");
    let out = fsac_bin(
        &["diff", "twins.fsa", "moved.fsa", "--format", "json"],
        dir.path(),
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(json["equivalent"], false, "{json}");
    assert!(json.get("correspondence").is_none(), "{json}");
}

/// A repository of two automata, one tracked under a name that looks like
/// a flag, committed, then both edited (a value moved) in the work tree.
fn flag_named_repo() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = dir.path();
    let d = root().join("tests/data/diff");
    std::fs::copy(d.join("equiv_twins.fsa"), p.join("--name=x.fsa")).expect("copy");
    std::fs::copy(d.join("equiv_one.fsa"), p.join("later.fsa")).expect("copy");
    std::fs::write(p.join(".gitattributes"), "*.fsa diff=fsa\n").expect("write");
    assert!(git(p, &["init", "-q"]).status.success());
    assert!(git(p, &["add", "-A"]).status.success());
    assert!(git(p, &["commit", "-qm", "one"]).status.success());
    for f in ["--name=x.fsa", "later.fsa"] {
        let text = std::fs::read_to_string(p.join(f)).expect("read");
        std::fs::write(p.join(f), text.replace("size: 0.25", "size: 0.3")).expect("write");
    }
    dir
}

fn have_git() -> bool {
    crate::support::external_tool("git", || {
        git(Path::new("."), &["--version"])
            .status
            .success()
            .then_some(())
    })
    .is_some()
}

/// git hands the driver and the textconv the tracked path as an argument:
/// `--name=x.fsa` is a path, not a flag, with the documented `--` and with
/// the old configuration without it; git goes on to the files after it.
#[test]
fn git_driver_takes_flag_like_names_as_paths() {
    if !have_git() {
        return;
    }
    let dir = flag_named_repo();
    let p = dir.path();
    let fsac = env!("CARGO_BIN_EXE_fsac");
    for command in [format!("{fsac} diff --"), format!("{fsac} diff")] {
        let config = format!("diff.fsa.command={command}");
        let out = git(p, &["-c", &config, "diff"]);
        let text = stdout(&out);
        assert!(out.status.success(), "{command}: {}\n{text}", stderr(&out));
        for f in ["--name=x.fsa", "later.fsa"] {
            assert!(
                text.contains(&format!("diff --fsac a/{f} b/{f}\n")),
                "{command}: {text}"
            );
        }
        assert!(text.contains("Look_3: size moved by 0.05"), "{text}");
        assert!(text.contains("Look_9: size moved by 0.05"), "{text}");
    }
    for textconv in [
        format!("{fsac} diff --textconv --"),
        format!("{fsac} diff --textconv"),
    ] {
        let config = format!("diff.fsa.textconv={textconv}");
        let out = git(p, &["-c", &config, "diff"]);
        let text = stdout(&out);
        assert!(out.status.success(), "{textconv}: {}\n{text}", stderr(&out));
        assert_eq!(
            text.matches("+    size: 0.3\n").count(),
            2,
            "{textconv}: {text}"
        );
    }
}

/// As a driver `fsac diff` exits 0 whatever it is given, so git never stops
/// the review: a version that does not parse, files it cannot read.
#[test]
fn git_driver_exits_0_on_broken_input() {
    if !have_git() {
        return;
    }
    let dir = flag_named_repo();
    let p = dir.path();
    std::fs::write(p.join("--name=x.fsa"), "fsa {\n").expect("write");
    let fsac = env!("CARGO_BIN_EXE_fsac");
    let config = format!("diff.fsa.command={fsac} diff --");
    let out = git(p, &["-c", &config, "diff"]);
    let text = stdout(&out);
    assert!(out.status.success(), "{}\n{text}", stderr(&out));
    assert!(
        text.contains("fsac could not compare the two versions"),
        "{text}"
    );
    assert!(text.contains("Look_9: size moved by 0.05"), "{text}");
    // git's seven arguments naming files that are not there.
    let args = [
        "diff",
        "x.fsa",
        "/no/such/old.fsa",
        "0123abcd",
        "100644",
        "/no/such/new.fsa",
        "4567ef01",
        "100644",
    ];
    let out = fsac_bin(&args, p);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(
        stdout(&out).contains("fsac could not compare"),
        "{}",
        stdout(&out)
    );
    assert!(stderr(&out).contains("cannot read"), "{}", stderr(&out));
    // A textconv that cannot read its file: a line saying so, and status 0.
    let out = fsac_bin(&["diff", "--textconv", "/no/such/file.fsa"], p);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(stdout(&out).contains("could not read"), "{}", stdout(&out));
}

/// The value docs/vcs.md gives `git config --local KEY '...'`, with `fsac`
/// the binary under test.
fn documented(key: &str) -> String {
    let doc = std::fs::read_to_string(root().join("docs/vcs.md")).expect("read docs/vcs.md");
    let head = format!("git config --local {key} '");
    let line = doc
        .lines()
        .find(|l| l.starts_with(&head))
        .unwrap_or_else(|| panic!("docs/vcs.md sets no {key}"));
    let value = line[head.len()..]
        .split('\'')
        .next()
        .expect("a quoted value");
    let fsac = env!("CARGO_BIN_EXE_fsac");
    format!("{key}={}", value.replacen("fsac", fsac, 1))
}

/// What docs/vcs.md says git does, with the repository's own
/// `.gitattributes` and the documented configuration: `git log -p` and `git
/// show` need `--ext-diff`; `git show REV:PATH` needs `--textconv`; a bare
/// clone converts only with `attr.tree=HEAD`.
#[test]
fn git_commands_of_vcs_md() {
    if !have_git() {
        return;
    }
    let dir = with_seed2();
    let p = dir.path();
    std::fs::copy(root().join(".gitattributes"), p.join(".gitattributes")).expect("copy");
    assert!(git(p, &["init", "-q"]).status.success());
    assert!(git(p, &["add", "-A"]).status.success());
    assert!(git(p, &["commit", "-qm", "one"]).status.success());
    std::fs::copy(p.join("explorer2.fsa"), p.join("explorer.fsa")).expect("copy");
    assert!(git(p, &["commit", "-qam", "two"]).status.success());
    let command = documented("diff.fsa.command");
    let textconv = documented("diff.fsa.textconv");
    let semantic = "diff --fsac a/explorer.fsa b/explorer.fsa\n";
    let run = |dir: &Path, config: &[&str], args: &[&str]| {
        let mut all: Vec<&str> = config.iter().flat_map(|c| ["-c", c]).collect();
        all.extend(args);
        let out = git(dir, &all);
        assert!(out.status.success(), "git {all:?}: {}", stderr(&out));
        stdout(&out)
    };
    assert!(run(p, &[&command], &["diff", "HEAD~1"]).starts_with(semantic));
    for args in [&["log", "-p", "-1"][..], &["show"]] {
        let plain = run(p, &[&command], args);
        assert!(!plain.contains(semantic), "{args:?}: {plain}");
        let mut with = args.to_vec();
        with.insert(1, "--ext-diff");
        let text = run(p, &[&command], &with);
        assert!(text.contains(semantic), "{with:?}: {text}");
        assert!(text.contains("removed (19)"), "{with:?}: {text}");
    }
    // The textconv view: `state NAME = SKILL` at the start of a line.
    let converted = |t: &str| t.lines().any(|l| l.starts_with("+state "));
    assert!(converted(&run(p, &[&textconv], &["log", "-p", "-1"])));
    let blob = run(p, &[&textconv], &["show", "HEAD:explorer.fsa"]);
    assert!(blob.starts_with("// Evolved by fsac"), "{blob}");
    let blob = run(
        p,
        &[&textconv],
        &["show", "--textconv", "HEAD:explorer.fsa"],
    );
    assert!(
        blob.contains("\nstate ExitSuccess_14 = ExitSuccess\n"),
        "{blob}"
    );
    let bare = tempfile::tempdir().expect("temp dir");
    let to = bare.path().join("b.git");
    run(
        p,
        &[],
        &["clone", "-q", "--bare", ".", to.to_str().expect("a path")],
    );
    assert!(!converted(&run(&to, &[&textconv], &["log", "-p", "-1"])));
    let text = run(&to, &[&textconv, "attr.tree=HEAD"], &["log", "-p", "-1"]);
    assert!(converted(&text), "{text}");
}

/// `--eval` keeps running sums, not every trial's pair: the printed report
/// is the one the list of pairs gave (recorded before the change in
/// tests/data/diff/eval200.txt; the reward line since gained its paired
/// interval), and memory does not grow with the trials.
#[test]
fn eval_keeps_running_sums() {
    let dir = examples_copy();
    let slower =
        explorer_text().replace("failure -> NeuralNetwork_51", "failure -> ExitSuccess_33");
    std::fs::write(dir.path().join("changed.fsa"), slower).expect("write");
    let out = fsac_bin(
        &["diff", "explorer.fsa", "changed.fsa", "--eval", "200"],
        dir.path(),
    );
    let recorded =
        std::fs::read_to_string(root().join("tests/data/diff/eval200.txt")).expect("read");
    assert_eq!(stdout(&out), recorded);
    // 200,000 trials of one-state automata: the pairs alone were 11 MB, on
    // top of about 17 MB the process needs (two worker threads).
    let room = root().join("tests/data/diff/room.fsa");
    let room = room.to_str().expect("a path");
    let script = format!(
        "ulimit -d 22000 && exec '{}' diff --name A '{room}' '{room}' --eval 200000",
        env!("CARGO_BIN_EXE_fsac")
    );
    let out = std::process::Command::new("sh")
        .args(["-c", &script])
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .expect("sh runs");
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(
        stdout(&out).contains("behaviour on 200000 fresh worlds"),
        "{}",
        stdout(&out)
    );
}

/// Found by the `diff` fuzz target: two states that only their values tell
/// apart, in a renumbered copy, were paired the wrong way round by
/// structure (a matching of the same shape, so nothing searched further)
/// and reported as moved values.
#[test]
fn twins_with_their_own_values_keep_them() {
    // The start; two twins that lead to it, each with its own value.
    let wire = [[None, None], [Some(0), None], [Some(0), None]];
    let mut old = symmetric("S", &wire, &[0, 1, 2]);
    let mut new = symmetric("T", &wire, &[0, 2, 1]);
    for a in [&mut old, &mut new] {
        for s in &mut a.states {
            let i: f64 = s.name[2..].parse().expect("a number");
            let p = &s.params[0];
            s.params[0] = fsac::fsa::view::Param::new(&p.name, &p.kind, vec![i / 10.0]);
        }
    }
    let r = diff(&old, &new);
    assert!(r.same_shape && r.params.is_empty(), "{r:?}");
    for c in &r.renamed {
        assert_eq!(c.old[2..], c.new[2..], "{r:?}");
    }
}
