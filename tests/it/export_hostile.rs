//! Issue 23, items 1 and 13-16: exports of hostile specs read by the real
//! libraries (`tests/python/hostile_exports.py`: standalone-smach,
//! behaviortreepy, Qt SCXML, ElementTree, and YASMIN's own loader where a
//! checkout is named by `FSAC_YASMIN_EDITOR`), plus the structural checks
//! that need no Python: typed parameter values, YASMIN's key directions,
//! the reserved endings (E0450) and enum fields in `run --trace`.

use crate::robot_py::python_command;
use crate::support::{code, fsac_bin, root, stderr, stdout};

fn python() -> (String, bool) {
    match std::env::var("FSAC_PYTHON") {
        Ok(p) if !p.is_empty() => (p, true),
        _ => ("python3".into(), false),
    }
}

/// Runs the script for `target` with `python`, skipping as `python_command` says.
fn hostile(python: &str, venv: bool, modules: &[&str], target: &str, extra: Option<&str>) {
    let Some(mut cmd) = python_command(python, venv, modules) else {
        return;
    };
    let dir = tempfile::tempdir().expect("temp dir");
    cmd.arg("tests/python/hostile_exports.py")
        .arg(env!("CARGO_BIN_EXE_fsac"))
        .arg(dir.path())
        .arg(target)
        .env("QT_QPA_PLATFORM", "offscreen");
    if let Some(e) = extra {
        cmd.arg(e);
    }
    let out = cmd.output().expect("python runs");
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "stdout:\n{o}\nstderr:\n{e}");
    eprintln!("{o}");
}

#[test]
fn hostile_smach_exports_import_without_running_anything() {
    let (python, venv) = python();
    hostile(&python, venv, &["fsac_bridge", "smach"], "smach", None);
}

#[test]
fn hostile_bt_exports_load_in_behaviortree_cpp_and_keep_last_step_exits() {
    let (python, venv) = python();
    hostile(&python, venv, &["behaviortreepy"], "bt", None);
}

#[test]
fn hostile_scxml_exports_load_in_qt_and_keep_the_limit() {
    let python = std::env::var("FSAC_SYSTEM_PYTHON").unwrap_or_else(|_| "/usr/bin/python3".into());
    hostile(&python, true, &["PySide2.QtScxml"], "scxml", None);
}

/// YASMIN's own loader and validator, where `FSAC_YASMIN_EDITOR` names a
/// `yasmin_editor` checkout (CI cannot fetch it); the structural part runs anyway.
#[test]
fn yasmin_exports_load_in_yasmins_own_loader() {
    let (python, venv) = python();
    let editor = std::env::var("FSAC_YASMIN_EDITOR")
        .ok()
        .filter(|p| !p.is_empty());
    if editor.is_none() {
        eprintln!(
            "YASMIN's loader skipped: FSAC_YASMIN_EDITOR names no yasmin_editor checkout (structural checks only)"
        );
    }
    hostile(
        &python,
        venv,
        &["xml.etree.ElementTree"],
        "yasmin",
        editor.as_deref(),
    );
}

fn export(to: &str, spec: &str, name: Option<&str>) -> String {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let mut args = vec![
        "export",
        "--to",
        to,
        spec,
        "-o",
        out.to_str().expect("utf-8"),
    ];
    if let Some(n) = name {
        args.extend(["--name", n]);
    }
    let run = fsac_bin(&args, &root());
    assert_eq!(code(&run), 0, "{to} {spec}: {}", stderr(&run));
    std::fs::read_to_string(&out).expect("written")
}

/// Item 15: values in the spec's types (an `int` whole, a `bool` a truth
/// value, an enum its variant's name), in SMACH and YASMIN alike.
#[test]
fn exported_parameters_keep_their_types() {
    let spec = "tests/data/export/hostile.fsa";
    let smach = export("smach", spec, Some("Top"));
    assert!(
        smach.contains(
            r#"params={"what": "lambda", "tries": 2, "careful": True, "at": [0.25, 0.75]}"#
        ),
        "{smach}"
    );
    let yasmin = export("yasmin", spec, Some("Top"));
    for p in [
        r#"<Param name="what" default_type="str" default_value="lambda"/>"#,
        r#"<Param name="tries" default_type="int" default_value="2"/>"#,
        r#"<Param name="careful" default_type="bool" default_value="true"/>"#,
        r#"<Param name="at" default_type="list[float]" default_value="[0.25, 0.75]"/>"#,
        r#"<Param name="fsac_state" default_type="str" default_value="sub/print"/>"#,
    ] {
        assert!(yasmin.contains(p), "{p} in\n{yasmin}");
    }
}

/// Item 13, structurally (what YASMIN reads): a key once per state, with a
/// direction; the example that reads and writes `net` has it as `in/out`.
#[test]
fn yasmin_keys_are_directions_once_per_state() {
    let text = export("yasmin", "examples/explorer.fsa", None);
    assert!(!text.contains(" value=\""), "{text}");
    assert!(!text.contains("type=\"real"), "{text}");
    let nn = text
        .split("class=\"NeuralNetwork\">")
        .nth(1)
        .and_then(|s| s.split("</State>").next())
        .expect("a network state");
    assert_eq!(nn.matches("<Key ").count(), 1, "{nn}");
    assert!(nn.contains(r#"<Key name="net" type="in/out"/>"#), "{nn}");
}

/// Item 14: the nested automaton's SubTree carries its state's name, so the
/// nodes inside have the state path `fsac serve --pure` takes.
#[test]
fn bt_subtrees_are_named_after_their_state() {
    let text = export("bt", "examples/pregrasp-evolved.fsa", None);
    assert!(
        text.contains(r#"<SubTree ID="Explorer" name="Explorer_13" _autoremap="true"/>"#),
        "{text}"
    );
}

/// Item 16: SCXML keeps the transition limit.
#[test]
fn scxml_carries_the_transition_limit() {
    let text = export("scxml", "tests/data/export/limit2.fsa", None);
    assert!(
        text.contains(r#"<data id="fsac_steps" expr="0"/>"#),
        "{text}"
    );
    assert!(text.contains("fsac_steps &gt; 2"), "{text}");
}

/// Item 16: `timeout` and `fault` are fsac's own endings: E0450 as an
/// automaton's exit, a skill's exit and a skill's wired outcome.
#[test]
fn timeout_and_fault_are_reserved_outcome_names() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (i, text) in [
        "robot skill Go -> next | exit done {\n    next\n}\n\nfsa M -> timeout {\n    start A\n    state A = Go {\n        next -> A\n    }\n}\n",
        "robot skill Go -> next | exit fault {\n    next\n}\n\nfsa M -> fault {\n    start A\n    state A = Go {\n        next -> A\n    }\n}\n",
        "robot skill Go -> timeout | exit done {\n    done\n}\n\nfsa M -> done {\n    start A\n    state A = Go {\n        timeout -> A\n    }\n}\n",
    ]
    .into_iter()
    .enumerate()
    {
        let name = format!("r{i}.fsa");
        std::fs::write(dir.path().join(&name), text).expect("write");
        let run = fsac_bin(&["check", &name], dir.path());
        let err = stderr(&run);
        assert_eq!(code(&run), 1, "{text}\n{err}");
        assert!(err.contains("E0450") && err.contains("is reserved"), "{err}");
    }
}

/// Item 15: `run --trace` shows an enum world field by its variant's name.
#[test]
fn run_trace_shows_enum_world_fields_by_name() {
    let run = fsac_bin(
        &["run", "tests/data/arrays/enum_choice.fsa", "--trace"],
        &root(),
    );
    assert_eq!(code(&run), 0, "{}", stderr(&run));
    let out = stdout(&run);
    assert!(out.contains("    lane = straight\n"), "{out}");
    assert!(out.contains("    seen = [left, right]\n"), "{out}");
    assert!(out.contains("lane: straight -> left"), "{out}");
}

/// Nested automata written out inline (SCXML, YASMIN) multiply: 12 levels
/// of 4 states each running the next were 16 million states and a hang;
/// now E0800 at once, and the exports that define each automaton once
/// (SMACH, BT) still write it.
#[test]
fn inline_exports_of_deeply_nested_automata_are_e0800_not_a_hang() {
    let mut text = String::from("robot skill Go -> next | exit done {\n    next\n}\n\n");
    text.push_str(
        "fsa A12 -> done {\n    start S0\n    state S0 = Go {\n        next -> S0\n    }\n}\n",
    );
    for i in (0..12).rev() {
        text.push_str(&format!("\nfsa A{i} -> done {{\n    start S0\n"));
        for j in 0..4 {
            let next = if j < 3 { j + 1 } else { 0 };
            text.push_str(&format!(
                "    state S{j} = A{} {{\n        done -> S{next}\n    }}\n",
                i + 1
            ));
        }
        text.push_str("}\n");
    }
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("deep.fsa"), &text).expect("write");
    for (to, want) in [("scxml", 1), ("yasmin", 1), ("smach", 0), ("bt", 0)] {
        let start = std::time::Instant::now();
        let run = fsac_bin(
            &[
                "export", "--to", to, "deep.fsa", "--name", "A0", "-o", "out",
            ],
            dir.path(),
        );
        let err = stderr(&run);
        assert_eq!(code(&run), want, "{to}: {err}");
        if want == 1 {
            assert!(
                err.contains("E0800") && err.contains("written out inline"),
                "{err}"
            );
        }
        assert!(
            start.elapsed().as_secs() < 20,
            "{to} took {:?}",
            start.elapsed()
        );
    }
}
