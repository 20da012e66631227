//! Issue 23 item 15: every value `fsac run --trace` and `fsac run --replay`
//! show (text and JSON) is written in its declared type: enum by variant
//! name, int whole, bool true/false, arrays and records element by element;
//! world fields and slots alike.

use crate::support::{code, fsac_bin, root, stderr, stdout};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Command, Stdio};

const SPEC: &str = "tests/data/runs/typed_slots.fsa";

/// `marks` after `Look`: two `Mark`s (side, count, ok, at), leaf by leaf.
const MARKS_TEXT: &str = "[right, 7, true, 0.5, straight, 2, false, 0.25]";

fn marks_json() -> Value {
    json!(["right", 7, true, 0.5, "straight", 2, false, 0.25])
}

#[test]
fn run_trace_text_shows_slots_and_fields_in_their_types() {
    let run = fsac_bin(&["run", SPEC, "--trace"], &root());
    assert_eq!(code(&run), 0, "{}", stderr(&run));
    let out = stdout(&run);
    for want in [
        "    lane = straight\n",
        "    tries = 2\n",
        "    open = false\n",
        "    x = 0.25\n",
        "       slot side = left\n",
        "       slot count = 3\n",
        "       slot seen = true\n",
        &format!("       slot marks = {MARKS_TEXT}\n"),
        "       param to = right\n",
        "       lane: straight -> right\n",
        "       tries: 2 -> 5\n",
        "       open: false -> true\n",
    ] {
        assert!(out.contains(want), "missing {want:?} in\n{out}");
    }
}

/// The JSON trace: one JSON value per field or slot, in its type (a scalar
/// as itself, not a list of one number).
#[test]
fn run_trace_json_writes_values_in_their_types() {
    let run = fsac_bin(&["run", SPEC, "--trace", "--format", "json"], &root());
    assert_eq!(code(&run), 0, "{}", stderr(&run));
    let v: Value = serde_json::from_str(&stdout(&run)).expect("json");
    let world: Vec<(String, Value)> = v["world"]
        .as_array()
        .expect("world")
        .iter()
        .map(|f| {
            (
                f["name"].as_str().unwrap_or("").to_string(),
                f["value"].clone(),
            )
        })
        .collect();
    assert_eq!(
        world,
        vec![
            ("lane".into(), json!("straight")),
            ("tries".into(), json!(2)),
            ("open".into(), json!(false)),
            ("x".into(), json!(0.25)),
        ]
    );
    let look = &v["steps"][0];
    let slot = |name: &str| {
        look["slots"]
            .as_array()
            .and_then(|s| s.iter().find(|s| s["name"] == name))
            .map(|s| s["value"].clone())
    };
    assert_eq!(slot("side"), Some(json!("left")));
    assert_eq!(slot("count"), Some(json!(3)));
    assert!(look["slots"][1]["value"].is_u64(), "{look}");
    assert_eq!(slot("seen"), Some(json!(true)));
    assert_eq!(slot("marks"), Some(marks_json()));
    let changed = &v["steps"][1]["changed"];
    assert_eq!(
        changed,
        &json!([
            {"name": "lane", "before": "straight", "after": "right"},
            {"name": "tries", "before": 2, "after": 5},
            {"name": "open", "before": false, "after": true},
        ])
    );
}

/// `fsac serve SPEC --log LOG` with a robot that has nothing to do (the
/// spec's skills are all pure): answers every request.
fn serve_log(dir: &Path) -> std::path::PathBuf {
    let log = dir.join("steps.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args(["serve", SPEC, "--trials", "1", "--log"])
        .arg(&log)
        .current_dir(root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fsac runs");
    let mut to = child.stdin.take().expect("stdin");
    let from = BufReader::new(child.stdout.take().expect("stdout"));
    for line in from.lines() {
        let msg: Value = serde_json::from_str(&line.expect("a line")).expect("json");
        let Some(id) = msg.get("id") else { continue };
        let result = match msg["method"].as_str() {
            Some("initialize") => json!({"protocol": 1}),
            Some("trial/start") => json!({}),
            _ => Value::Null,
        };
        let reply = json!({"jsonrpc": "2.0", "id": id, "result": result});
        writeln!(to, "{reply}").expect("write");
        if msg["method"] == "shutdown" {
            break;
        }
    }
    drop(to);
    let out = child.wait_with_output().expect("fsac ends");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    log
}

fn replay(log: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["run", "--replay", log.to_str().expect("utf-8")];
    args.extend(extra);
    fsac_bin(&args, &root())
}

/// The step log `fsac serve` writes today holds numbers and the world's type
/// names: the replay shows what those say (`bool`, `int`) in its type, and
/// says that it cannot type the rest.
#[test]
fn replay_of_a_serve_log_types_what_the_log_says_and_says_what_it_cannot() {
    let dir = tempfile::tempdir().expect("temp dir");
    let log = serve_log(dir.path());
    let text = std::fs::read_to_string(&log).expect("log");
    let numbers = text
        .lines()
        .any(|l| l.contains(r#""type":"trial""#) && l.contains(r#""name":"lane","value":[2.0]"#));
    let shown = replay(&log, &["--trace"]);
    assert_eq!(code(&shown), 0, "{}", stderr(&shown));
    let out = stdout(&shown);
    assert!(
        out.contains("    tries = 2\n") && out.contains("    open = false\n"),
        "{out}"
    );
    assert!(out.contains("       open: false -> true\n"), "{out}");
    if numbers {
        assert!(
            stderr(&shown).contains("gives values as numbers"),
            "{}",
            stderr(&shown)
        );
    }
    let json = replay(&log, &["--trace", "--format", "json"]);
    assert_eq!(code(&json), 0, "{}", stderr(&json));
    let v: Value = serde_json::from_str(&stdout(&json)).expect("json");
    assert_eq!(v["world"][1], json!({"name": "tries", "value": 2}), "{v}");
    assert_eq!(
        v["world"][2],
        json!({"name": "open", "value": false}),
        "{v}"
    );
    assert_eq!(
        v["steps"][1]["changed"][2],
        json!({"name": "open", "before": false, "after": true}),
        "{v}"
    );
}

/// A log whose values are already in their types (as `trial/start` sends
/// the world) replays as it is: typed values are accepted, not refused.
#[test]
fn replay_accepts_a_log_with_typed_values() {
    let dir = tempfile::tempdir().expect("temp dir");
    let log = dir.path().join("typed.jsonl");
    let lines = [
        json!({"type": "start", "protocol": 1, "automaton": "Typed", "trials": 1, "seed": 1,
               "world_types": [["lane", "Side"], ["tries", "int"]]}),
        json!({"type": "trial", "trial": 0,
               "world": [{"name": "lane", "value": "straight"}, {"name": "tries", "value": 2}]}),
        json!({"type": "step", "trial": 0, "robot": false, "params": {}, "ms": 0.1, "step": 1,
               "automaton": "Typed", "state": 0, "state_name": "Look_1", "skill": "Look",
               "outcome": "looked",
               "slots": [{"name": "side", "value": "left"}, {"name": "marks", "value": marks_json()}],
               "changed": [{"name": "lane", "before": "straight", "after": "left"}]}),
        json!({"type": "end", "trial": 0, "ending": "done", "reward": 0.0, "transitions": 1,
               "fault": null}),
    ];
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(&log, text).expect("write");
    let shown = replay(&log, &["--trace"]);
    assert_eq!(code(&shown), 0, "{}", stderr(&shown));
    let out = stdout(&shown);
    for want in [
        "    lane = straight\n",
        "       slot side = left\n",
        &format!("       slot marks = {MARKS_TEXT}\n"),
        "       lane: straight -> left\n",
    ] {
        assert!(out.contains(want), "missing {want:?} in\n{out}");
    }
    assert!(!stderr(&shown).contains("numbers"), "{}", stderr(&shown));
}
