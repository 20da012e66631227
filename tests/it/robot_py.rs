//! The Python side of issue 11: scripts under `tests/python/` run against
//! the built `fsac`. `.ci/run` makes a venv with the client installed
//! (`bindings/python`) and sets `FSAC_PYTHON` to it and `CI_STRICT=1`; a
//! local run without it uses `python3` with the client on `PYTHONPATH`, and
//! a missing interpreter or module skips with the reason printed (but fails
//! under `CI_STRICT`).

use crate::support::root;
use std::process::Command;

/// The interpreter and whether it is CI's venv (which has the client installed).
fn python() -> (String, bool) {
    match std::env::var("FSAC_PYTHON") {
        Ok(p) if !p.is_empty() => (p, true),
        _ => ("python3".into(), false),
    }
}

fn strict() -> bool {
    std::env::var("CI_STRICT").is_ok_and(|v| v == "1")
}

/// A command for `python` running `args`, or `None` (after printing why)
/// when `python` or one of `modules` is missing and this is not CI.
pub fn python_command(python: &str, venv: bool, modules: &[&str]) -> Option<Command> {
    let path = root().join("bindings/python");
    let mut probe = Command::new(python);
    let imports = modules
        .iter()
        .map(|m| format!("import {m}"))
        .collect::<Vec<_>>()
        .join("; ");
    probe.args(["-c", &imports]);
    if !venv {
        probe.env("PYTHONPATH", &path);
    }
    let ok = probe.output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        let why = format!("skipped: `{python}` cannot import {}", modules.join(", "));
        assert!(!strict(), "CI_STRICT=1 and {why}");
        eprintln!("{why} (.ci/run installs them)");
        return None;
    }
    let mut cmd = Command::new(python);
    if !venv {
        cmd.env("PYTHONPATH", &path);
    }
    cmd.current_dir(root());
    Some(cmd)
}

/// Item 3: the explorer from Python through `fsac serve`, 500 trials: on
/// fsac's worlds exactly `fsac eval`'s successes; on the client's own world
/// code a rate that does not differ from eval's (two-proportion z-test, 95%).
#[test]
fn explorer_through_the_bridge_from_python() {
    let (python, venv) = python();
    run_script(&python, venv, &["fsac_bridge"], "explorer_bridge.py", "500");
}

/// Runs `tests/python/SCRIPT FSAC ARG` with `python` (skipping as
/// `python_command` says), asserts success and prints its result line.
fn run_script(python: &str, venv: bool, modules: &[&str], script: &str, arg: &str) {
    let Some(mut cmd) = python_command(python, venv, modules) else {
        return;
    };
    let out = cmd
        .arg(format!("tests/python/{script}"))
        .arg(env!("CARGO_BIN_EXE_fsac"))
        .arg(arg)
        .env("QT_QPA_PLATFORM", "offscreen")
        .output()
        .expect("python runs");
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "stdout:\n{o}\nstderr:\n{e}");
    eprintln!("{o}");
}

/// `run_script` with a temporary output folder as its argument.
fn export_script(python: &str, venv: bool, modules: &[&str], script: &str) {
    let dir = tempfile::tempdir().expect("temp dir");
    run_script(python, venv, modules, script, &dir.path().to_string_lossy());
}

/// Item 4, SMACH: the explorer exported runs 500 trials in standalone-smach
/// (exactly eval's trials on fsac's worlds; eval's rate on the robot's own),
/// `check_consistency()` passes, and the pre-grasp automaton runs.
#[test]
fn smach_export_runs_in_smach() {
    let (python, venv) = python();
    export_script(&python, venv, &["fsac_bridge", "smach"], "smach_export.py");
}

/// Item 4, BehaviorTree.CPP: loaded and ticked by behaviortreepy with stub
/// skills on scripted outcomes; the path, the limit and the nested explorer.
#[test]
fn bt_export_ticks_in_behaviortree_cpp() {
    let (python, venv) = python();
    export_script(&python, venv, &["behaviortreepy"], "bt_export.py");
}

/// Item 4, SCXML: Qt's interpreter (Debian's system python3 with
/// python3-pyside2.qtscxml) on scripted events: path and final states.
#[test]
fn scxml_export_runs_in_qt() {
    let python = std::env::var("FSAC_SYSTEM_PYTHON").unwrap_or_else(|_| "/usr/bin/python3".into());
    export_script(&python, true, &["PySide2.QtScxml"], "scxml_export.py");
}

/// Item 4, YASMIN: structural checks of the XML (YASMIN is not installable here).
#[test]
fn yasmin_export_is_well_formed() {
    let (python, venv) = python();
    export_script(
        &python,
        venv,
        &["xml.etree.ElementTree"],
        "yasmin_export.py",
    );
}

/// Issue 23 item 21: the client against the real `fsac`: a skill that
/// answers after fsac's time-out still gets the summary, and 400 warnings
/// on fsac's stderr (over a pipe's 64 KiB) deadlock neither `Robot.run`
/// nor `PureSkills`.
#[test]
fn the_python_client_survives_late_answers_and_long_stderr() {
    let (python, venv) = python();
    export_script(&python, venv, &["fsac_bridge"], "bridge_client.py");
}
