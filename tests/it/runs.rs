//! What `fsac evolve` and `fsac eval` say about the trials they run: a search
//! whose every trial faults stops with the fault, endings are reported by
//! name, and `--states` shows which states and edges trials use.

use crate::support::fsac_bin;
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `fsac evolve -q` on a copy of `spec` (the output goes beside it): the
/// run's output and the output file's path.
fn evolve(spec: &str) -> (std::process::Output, PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(data().join(spec), dir.path().join(spec)).unwrap();
    let o = fsac_bin(&["evolve", spec, "-q", "-o", "out.fsa"], dir.path());
    (o, dir.path().join("out.fsa"), dir)
}

#[test]
fn a_search_whose_every_trial_faults_stops_at_once_with_the_fault() {
    let (o, out, _dir) = evolve("all_faults.fsa");
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("E0602"), "{err}");
    assert!(
        err.contains("in generation 0, 12 of 12 trials ended in a fault"),
        "{err}"
    );
    assert!(
        !out.exists(),
        "nothing is written for a search that cannot learn"
    );
}

#[test]
fn a_reward_that_is_never_finite_is_refused_before_the_search() {
    let (o, out, _dir) = evolve("nan_reward.fsa");
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("E0603") && err.contains("reward `r` is NaN"),
        "{err}"
    );
    assert!(err.contains("before the search, 20 of 20 worlds"), "{err}");
    assert!(!out.exists());
}

/// `fsac eval named_exits.fsa --name NAME` with `extra` flags: its stdout,
/// after asserting it succeeded.
fn eval(name: &str, extra: &[&str]) -> String {
    let mut args = vec!["eval", "named_exits.fsa", "--name", name];
    args.extend(extra);
    let o = fsac_bin(&args, &data());
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    text(&o.stdout)
}

#[test]
fn eval_names_every_exit() {
    let out = eval("Toss", &["--trials", "400"]);
    let endings = out.lines().find(|l| l.starts_with("endings")).unwrap();
    assert!(
        endings.contains("success ") && endings.contains("flat "),
        "{endings}"
    );
    assert!(!endings.contains("failure"), "{endings}");
}

#[test]
fn eval_states_shows_unvisited_states_and_untaken_edges() {
    let out = eval("Walk", &["--trials", "50", "--states"]);
    assert!(out.contains("2 of 3 visited"), "{out}");
    assert!(out.contains("Done_3  0.000  (never visited)"), "{out}");
    assert!(out.contains("Step_1: stay -> Done_3"), "{out}");
    let json = eval("Walk", &["--trials", "50", "--states", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["states"]["states"][0]["visits"], 50);
    assert_eq!(v["states"]["unused_edges"][0], "Step_1: stay -> Done_3");
}

/// An output that could not check (here the `evolve` item is named like a
/// skill it imports) is refused before generation 0, with the reason.
#[test]
fn an_output_that_would_not_check_is_refused_before_the_search() {
    let dir = crate::support::examples_copy();
    let spec = std::fs::read_to_string(dir.path().join("explore.fsa"))
        .unwrap()
        .replace("evolve Explorer {", "evolve RobotMove {");
    std::fs::write(dir.path().join("clash.fsa"), spec).unwrap();
    let o = fsac_bin(&["evolve", "clash.fsa", "-q", "-o", "out.fsa"], dir.path());
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("E0102") && err.contains("would not check"),
        "{err}"
    );
    assert!(!err.contains("W0401"), "only the errors are shown: {err}");
    assert!(!dir.path().join("out.fsa").exists());
    assert!(
        !dir.path().join("out.stats.csv").exists(),
        "no generation ran"
    );
}
