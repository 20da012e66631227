//! The runtime bridge (`fsac serve`): sessions against scripted robots in
//! memory (every way a robot can break the protocol ends the trial as
//! `fault` and stops, with a message), and the binary on real pipes with
//! its step log shown by `fsac run --replay`.

use crate::support::{code, examples_loader, fsac_bin, root, stderr, stdout};
use fsac::bridge::protocol::Record;
use fsac::bridge::{Options, Recv, Session, Summary, Transport};
use fsac::fsa::SkillId;
use fsac::Simulation;
use serde_json::{json, Value};
use std::collections::{BTreeMap, VecDeque};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// A robot in memory: for each request fsac sends, `answer` gives the lines
/// to receive (`None`: nothing, so the wait times out; `Some(None)`: the pipe closes).
struct Scripted<F: FnMut(&Value) -> Vec<Option<String>>> {
    answer: F,
    queue: VecDeque<Recv>,
    sent: Vec<Value>,
}

impl<F: FnMut(&Value) -> Vec<Option<String>>> Transport for &mut Scripted<F> {
    fn send(&mut self, line: &str) -> Result<(), String> {
        let msg: Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
        if msg.get("id").is_some() {
            for l in (self.answer)(&msg) {
                self.queue.push_back(match l {
                    Some(l) => Recv::Line(l),
                    None => Recv::Closed("test".into()),
                });
            }
        }
        self.sent.push(msg);
        Ok(())
    }

    fn recv(&mut self, _timeout: Duration) -> Recv {
        self.queue.pop_front().unwrap_or(Recv::Timeout)
    }
}

fn reply(msg: &Value, result: Value) -> Option<String> {
    Some(json!({"jsonrpc": "2.0", "id": msg["id"], "result": result}).to_string())
}

/// Answers the control messages; `skill` answers `skill/run`.
fn robot(
    mut skill: impl FnMut(&Value) -> Vec<Option<String>>,
) -> impl FnMut(&Value) -> Vec<Option<String>> {
    move |msg| match msg["method"].as_str() {
        Some("initialize") => vec![reply(msg, json!({"protocol": 1}))],
        Some("skill/run") => skill(msg),
        _ => vec![reply(msg, json!({}))],
    }
}

fn options(trials: u64) -> Options {
    Options {
        trials,
        seed: 1,
        timeout: Duration::from_millis(30),
        skill_timeouts: BTreeMap::new(),
        control_timeout: Duration::from_millis(30),
    }
}

/// Checks `text` (the entry file, beside the examples) and runs its
/// automaton `name` for `trials` trials against `answer`.
fn session<F: FnMut(&Value) -> Vec<Option<String>>>(
    text: &str,
    name: &str,
    trials: u64,
    answer: F,
) -> (Summary, Vec<Record>, Vec<Value>) {
    let checked = fsac::check("entry.fsa", text, &examples_loader());
    assert!(
        !checked.has_errors(),
        "{}",
        crate::support::rendered(&checked)
    );
    let item = checked
        .fsas
        .iter()
        .find(|f| f.fsa.name == name)
        .expect("the automaton");
    let all: Vec<SkillId> = (0..checked.table.skills.len())
        .map(|i| SkillId(i as u32))
        .collect();
    let sim = Simulation::new(
        checked.program.clone().expect("lowers"),
        &all,
        item.reward,
        item.limit.unwrap_or(30),
    )
    .expect("simulation");
    let mut scripted = Scripted {
        answer,
        queue: VecDeque::new(),
        sent: Vec::new(),
    };
    let mut records = Vec::new();
    let mut log = |r: &Record| records.push(r.clone());
    let cancel = AtomicBool::new(false);
    let summary = Session::new(
        &sim,
        &checked.table,
        &mut scripted,
        options(trials),
        &cancel,
        &mut log,
    )
    .run(&item.fsa);
    (summary, records, scripted.sent)
}

const EXPLORER: &str = "use explorer.Explorer\n";

/// A spec whose robot skill writes a slot and whose pure skill reads it.
const WRITER: &str = r#"
slot s: real[2]
slot flag: bool
world W { x: real = 0 }
robot skill Put writes s, flag -> done | exit stop { s = [0.5, 0.5]  flag = true  done }
skill Look reads s, flag -> done | exit stop {
    let v = s else { return done }
    if v[0] > 0.9 { stop } else { done }
}
fsa M -> stop {
    start P
    limit 10
    state P = Put { done -> L }
    state L = Look { done -> P }
}
"#;

fn ending(records: &[Record], trial: u64) -> (String, Option<String>) {
    records
        .iter()
        .find_map(|r| match r {
            Record::End {
                trial: t,
                ending,
                fault,
                ..
            } if *t == trial => Some((ending.clone(), fault.clone())),
            _ => None,
        })
        .expect("the trial ended")
}

#[test]
fn a_robot_that_always_fails_times_every_trial_out() {
    let (summary, records, sent) = session(
        EXPLORER,
        "Explorer",
        3,
        robot(|m| vec![reply(m, json!({"outcome": "failure"}))]),
    );
    assert_eq!(summary.stopped, None);
    assert_eq!(summary.trials_run, 3);
    assert_eq!(summary.successes, 0);
    for t in 0..3 {
        assert_eq!(ending(&records, t).0, "timeout");
    }
    // Pure steps ran here, robot steps went out; params and slots in units.
    let runs: Vec<&Value> = sent.iter().filter(|m| m["method"] == "skill/run").collect();
    assert!(
        runs.iter().any(|m| m["params"]["skill"] == "RobotMove"),
        "{runs:?}"
    );
    let mv = runs
        .iter()
        .find(|m| m["params"]["skill"] == "RobotMove")
        .expect("a move");
    assert_eq!(
        mv["params"]["slots"]["net"].as_array().map(Vec::len),
        Some(3)
    );
    assert!(records
        .iter()
        .any(|r| matches!(r, Record::Step { robot: false, .. })));
    assert_eq!(
        sent.last().map(|m| m["method"].clone()),
        Some(json!("shutdown"))
    );
    let init = &sent[0];
    assert_eq!(init["method"], "initialize");
    let skills: Vec<&str> = init["params"]["skills"]
        .as_array()
        .expect("skills")
        .iter()
        .filter_map(|s| s["name"].as_str())
        .collect();
    assert_eq!(skills, ["RobotMove", "ExitSuccess"]);
}

#[test]
fn a_robot_slot_write_reaches_the_pure_skill() {
    // The robot writes s = [1, 0]: Look reads it and stops.
    let (summary, records, _) = session(
        WRITER,
        "M",
        1,
        robot(|m| {
            vec![reply(
                m,
                json!({"outcome": "done", "slots": {"s": [1.0, 0.0], "flag": true}}),
            )]
        }),
    );
    assert_eq!(summary.stopped, None, "{records:?}");
    assert_eq!(ending(&records, 0).0, "stop");
}

fn stops_with(
    text: &str,
    name: &str,
    answer: impl FnMut(&Value) -> Vec<Option<String>>,
    want: &str,
) -> Vec<Value> {
    let (summary, records, sent) = session(text, name, 5, answer);
    let why = summary.stopped.clone().unwrap_or_default();
    assert!(why.contains(want), "stopped: {why:?}, wanted {want:?}");
    assert_eq!(summary.trials_run, 1, "the session stops after the trial");
    let (end, fault) = ending(&records, 0);
    assert_eq!(end, "fault");
    assert!(fault.unwrap_or_default().contains(want));
    sent
}

#[test]
fn an_unknown_outcome_stops() {
    stops_with(
        EXPLORER,
        "Explorer",
        robot(|m| vec![reply(m, json!({"outcome": "maybe"}))]),
        "unknown outcome `maybe`",
    );
}

#[test]
fn a_malformed_reply_stops() {
    stops_with(
        EXPLORER,
        "Explorer",
        robot(|_| vec![Some("{not json".into())]),
        "malformed message",
    );
    stops_with(
        EXPLORER,
        "Explorer",
        robot(|m| vec![Some(json!({"id": m["id"], "result": {}}).to_string())]),
        "`jsonrpc`",
    );
    stops_with(
        EXPLORER,
        "Explorer",
        robot(|m| vec![reply(m, json!({"outcome": 3}))]),
        "no string `outcome`",
    );
}

#[test]
fn a_slot_of_the_wrong_type_stops() {
    stops_with(
        WRITER,
        "M",
        robot(|m| vec![reply(m, json!({"outcome": "done", "slots": {"s": [1.0]}}))]),
        "slot `s` is `real[2]`",
    );
    stops_with(
        WRITER,
        "M",
        robot(|m| vec![reply(m, json!({"outcome": "done", "slots": {"flag": 1}}))]),
        "expected true or false",
    );
    stops_with(
        WRITER,
        "M",
        robot(|m| vec![reply(m, json!({"outcome": "done", "slots": {"t": 1}}))]),
        "slot `t` is not one `Put` writes",
    );
    stops_with(
        WRITER,
        "M",
        robot(|m| vec![reply(m, json!({"outcome": "done", "world": {"y": 1}}))]),
        "`y` is not a world field",
    );
}

#[test]
fn a_crashed_robot_stops() {
    stops_with(
        EXPLORER,
        "Explorer",
        robot(|_| vec![None]),
        "the robot process ended",
    );
}

#[test]
fn a_robot_error_stops() {
    let err = |m: &Value| {
        vec![Some(json!({"jsonrpc": "2.0", "id": m["id"], "error": {"code": -32000, "message": "arm stuck"}}).to_string())]
    };
    stops_with(EXPLORER, "Explorer", robot(err), "arm stuck");
}

#[test]
fn a_time_out_cancels_the_request_and_stops() {
    let sent = stops_with(
        EXPLORER,
        "Explorer",
        robot(|_| vec![]),
        "did not answer `skill/run`",
    );
    assert!(
        sent.iter().any(|m| m["method"] == "$/cancelRequest"),
        "{sent:?}"
    );
}

#[test]
fn the_robot_can_ask_to_stop() {
    let ask = |_: &Value| {
        vec![Some(
            json!({"jsonrpc": "2.0", "method": "stop"}).to_string(),
        )]
    };
    stops_with(EXPLORER, "Explorer", robot(ask), "the robot asked to stop");
}

#[test]
fn a_stale_reply_is_skipped() {
    let mut first = true;
    let (summary, _, _) = session(
        EXPLORER,
        "Explorer",
        1,
        robot(move |m| {
            let stale =
                json!({"jsonrpc": "2.0", "id": 1, "result": {"outcome": "nonsense"}}).to_string();
            let mut v = if first { vec![Some(stale)] } else { vec![] };
            first = false;
            v.push(reply(m, json!({"outcome": "failure"})));
            v
        }),
    );
    assert_eq!(summary.stopped, None);
}

#[test]
fn a_protocol_mismatch_stops_before_any_trial() {
    let answer = |m: &Value| vec![reply(m, json!({"protocol": 2}))];
    let (summary, _, _) = session(EXPLORER, "Explorer", 2, answer);
    assert!(summary.stopped.unwrap_or_default().contains("protocol 2"));
    assert_eq!(summary.trials_run, 0);
}

/// The binary on pipes, with a robot in this test that answers every
/// `skill/run` with the first outcome it is told of; the log replays.
#[test]
fn serve_on_stdio_and_replay_the_log() {
    let dir = tempfile::tempdir().expect("temp dir");
    let log = dir.path().join("steps.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args(["serve", "examples/explorer.fsa", "--trials", "2", "--log"])
        .arg(&log)
        .current_dir(root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fsac runs");
    let mut to = child.stdin.take().expect("stdin");
    let from = BufReader::new(child.stdout.take().expect("stdout"));
    let mut methods = Vec::new();
    for line in from.lines() {
        let msg: Value = serde_json::from_str(&line.expect("a line")).expect("json");
        let method = msg["method"].as_str().unwrap_or("").to_string();
        methods.push(method.clone());
        if msg.get("id").is_none() {
            continue;
        }
        let result = match method.as_str() {
            "initialize" => json!({"protocol": 1}),
            "skill/run" if msg["params"]["skill"] == "ExitSuccess" => json!({"outcome": "success"}),
            "skill/run" => json!({"outcome": "success"}),
            _ => json!(null),
        };
        writeln!(
            to,
            "{}",
            json!({"jsonrpc": "2.0", "id": msg["id"], "result": result})
        )
        .expect("write");
        if method == "shutdown" {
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
    assert!(methods.contains(&"trial/end".to_string()), "{methods:?}");
    let replay = fsac_bin(
        &[
            "run",
            "--replay",
            log.to_str().expect("utf-8"),
            "--trial",
            "1",
        ],
        &root(),
    );
    assert_eq!(code(&replay), 0, "{}", stderr(&replay));
    let shown = stdout(&replay);
    assert!(
        shown.contains("ExitSuccess") && shown.contains("ended: success"),
        "{shown}"
    );
    let missing = fsac_bin(
        &[
            "run",
            "--replay",
            log.to_str().expect("utf-8"),
            "--trial",
            "7",
        ],
        &root(),
    );
    assert_eq!(code(&missing), 2);
}

/// A robot process that dies: fsac reports it and exits 1, never hangs.
#[test]
fn serve_reports_a_robot_that_dies() {
    let out = Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args(["serve", "examples/explorer.fsa", "--timeout", "5"])
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .expect("fsac runs");
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("the robot process ended"));
}

/// A spec with typed slots and world fields (issue 23 item 12): `Put` writes
/// them, `Echo` is sent them, and `Look` (pure) stops when every value
/// arrived as meant, the world's `n` and `o` included.
const TYPED: &str = r#"
enum Mode { idle, busy }
type Pair { n: int, on: bool }
slot k: int[3]
slot b: bool[2]
slot m: Mode
slot p: Pair
world W {
    n: int = 0
    o: Mode[1] = [Mode.idle]
    x: real = 0.5
}
robot skill Put writes k, b, m, p -> done | exit stop {
    k = [1, 2, 3]
    b = [true, false]
    m = Mode.busy
    p = Pair(2, true)
    done
}
robot skill Echo reads k, b, m, p -> done | exit stop { done }
skill Look reads k, b, m, p -> done | exit stop {
    let v = k else { return done }
    let w = b else { return done }
    let mm = m else { return done }
    let q = p else { return done }
    if v[2] == 3 && w[0] && !w[1] && mm == Mode.busy && q.n == 2 && q.on && n == 3 && o[0] == Mode.busy { stop } else { done }
}
fsa M -> stop {
    start P
    limit 10
    state P = Put { done -> E }
    state E = Echo { done -> L }
    state L = Look { done -> P }
}
"#;

/// A robot for `TYPED`: `trial/start` reports `world`, `Put` writes `slots`.
fn typed_robot(world: Value, slots: Value) -> impl FnMut(&Value) -> Vec<Option<String>> {
    move |msg| match msg["method"].as_str() {
        Some("initialize") => vec![reply(msg, json!({"protocol": 1}))],
        Some("trial/start") => vec![reply(msg, json!({"world": world}))],
        Some("skill/run") if msg["params"]["skill"] == "Put" => {
            vec![reply(msg, json!({"outcome": "done", "slots": slots}))]
        }
        Some("skill/run") => vec![reply(msg, json!({"outcome": "done"}))],
        _ => vec![reply(msg, json!({}))],
    }
}

fn good_slots() -> Value {
    json!({"k": [1, 2, 3], "b": [true, false], "m": "busy", "p": [2, true]})
}

fn good_world() -> Value {
    json!({"n": 3, "o": ["busy"]})
}

#[test]
fn typed_values_are_decoded_and_sent_in_their_types() {
    let (summary, records, sent) = session(TYPED, "M", 1, typed_robot(good_world(), good_slots()));
    assert_eq!(summary.stopped, None, "{records:?}");
    assert_eq!(ending(&records, 0).0, "stop", "{records:?}");
    // The world fsac drew goes out typed: ints whole, enums by name.
    let start = sent
        .iter()
        .find(|m| m["method"] == "trial/start")
        .expect("a trial/start");
    let world = &start["params"]["world"];
    assert!(world["n"].is_i64(), "{world}");
    assert_eq!(world["n"], json!(0), "{world}");
    assert_eq!(world["o"], json!(["idle"]), "{world}");
    assert_eq!(world["x"], json!(0.5), "{world}");
    // The slots `Put` wrote reach `Echo` in their types.
    let echo = sent
        .iter()
        .find(|m| m["params"]["skill"] == "Echo")
        .expect("an Echo run");
    let slots = &echo["params"]["slots"];
    assert_eq!(*slots, good_slots(), "{slots}");
    assert!(slots["k"][0].is_i64() && slots["p"][0].is_i64(), "{slots}");
    // The initialize message names every type as the spec writes it.
    let init = &sent[0]["params"];
    assert!(init["world"]
        .as_array()
        .expect("world")
        .iter()
        .any(|f| f["name"] == "o" && f["type"] == "Mode[1]"));
}

/// Each badly typed value stops the session with a message naming the
/// slot or field, its type and the value.
#[test]
fn typed_values_of_the_wrong_element_type_stop() {
    let with = |k: &str, v: Value| {
        let mut s = good_slots();
        s[k] = v;
        s
    };
    let cases = [
        (with("k", json!([0.5, 1, 2])), "slot `k` is `int[3]`", "0.5"),
        (with("k", json!([1, 2])), "slot `k` is `int[3]`", "[1,2]"),
        (with("b", json!([7, -3])), "slot `b` is `bool[2]`", "[7,-3]"),
        (with("m", json!("bogus")), "slot `m` is `Mode`", "bogus"),
        (with("m", json!(1)), "slot `m` is `Mode`", "1"),
        (with("p", json!([2.5, true])), "slot `p` is `Pair`", "2.5"),
        (with("p", json!([2, 1])), "slot `p` is `Pair`", "[2,1]"),
    ];
    for (slots, want, value) in cases {
        let (summary, records, _) = session(TYPED, "M", 2, typed_robot(good_world(), slots));
        let why = summary.stopped.clone().unwrap_or_default();
        assert!(
            why.contains(want) && why.contains(value),
            "stopped: {why:?}, wanted {want:?} and {value:?}"
        );
        assert_eq!(ending(&records, 0).0, "fault");
    }
    let worlds = [
        (json!({"n": 0.5}), "world field `n` is `int`", "0.5"),
        (json!({"o": [0]}), "world field `o` is `Mode[1]`", "[0]"),
        (
            json!({"o": ["nope"]}),
            "world field `o` is `Mode[1]`",
            "nope",
        ),
    ];
    for (world, want, value) in worlds {
        let (summary, _, _) = session(TYPED, "M", 2, typed_robot(world, good_slots()));
        let why = summary.stopped.clone().unwrap_or_default();
        assert!(
            why.contains(want) && why.contains(value),
            "stopped: {why:?}, wanted {want:?} and {value:?}"
        );
    }
}

/// Issue 23 item 22: a time-out too long for a `Duration` past now waits
/// (there is no deadline) rather than panicking.
#[test]
fn a_huge_time_out_does_not_panic() {
    let out = Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args(["serve", "examples/explorer.fsa", "--timeout", "1e19"])
        .args(["--skill-timeout", "RobotMove=1e19"])
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .expect("fsac runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("the robot process ended"), "{err}");
}

/// `fsac serve` on pipes, for the tests that feed it raw bytes: the child,
/// its stdin, and its stdout as lines.
fn serve_child(
    args: &[&str],
) -> (
    std::process::Child,
    std::process::ChildStdin,
    BufReader<std::process::ChildStdout>,
) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fsac"))
        .arg("serve")
        .args(args)
        .current_dir(root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fsac runs");
    let to = child.stdin.take().expect("stdin");
    let from = BufReader::new(child.stdout.take().expect("stdout"));
    (child, to, from)
}

fn finish(child: std::process::Child) -> (Option<i32>, String) {
    let out = child.wait_with_output().expect("fsac ends");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Issue 23 item 22: a reply that is not UTF-8 is a malformed message, not
/// the end of the robot process.
#[test]
fn a_reply_that_is_not_utf8_is_a_protocol_error() {
    let (child, mut to, mut from) = serve_child(&["examples/explorer.fsa", "--timeout", "20"]);
    let mut line = String::new();
    from.read_line(&mut line).expect("initialize");
    to.write_all(b"{\"jsonrpc\": \"2.0\", \"id\": 1, \"result\": \"\xff\xfe\"}\n")
        .expect("write");
    to.flush().expect("flush");
    let (code, err) = finish(child);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("malformed message from the robot") && err.contains("UTF-8"),
        "{err}"
    );
    assert!(!err.contains("process ended"), "{err}");
}

/// Issue 23 item 6: a line without an end is cut at the limit: a protocol
/// error naming it, at once, while the robot is still sending.
#[test]
fn an_endless_line_is_a_protocol_error_naming_the_limit() {
    let (child, mut to, mut from) = serve_child(&["examples/explorer.fsa", "--timeout", "20"]);
    let mut line = String::new();
    from.read_line(&mut line).expect("initialize");
    // 64 MiB without a line break, written until fsac stops reading.
    let chunk = vec![b' '; 1 << 20];
    let writer = std::thread::spawn(move || {
        for _ in 0..64 {
            if to.write_all(&chunk).is_err() {
                return false;
            }
        }
        true
    });
    let (code, err) = finish(child);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("malformed message from the robot") && err.contains("longer than"),
        "{err}"
    );
    assert!(!writer.join().expect("writer"), "fsac read all 64 MiB");
}

/// Peak resident memory of a running process, in KiB (Linux).
fn peak_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Issue 23 item 6: a flood of `log` notifications is read only as fast as
/// fsac handles it (a bounded queue), so its memory stays small.
#[test]
fn a_flood_of_notifications_is_queued_in_bounded_memory() {
    let (child, mut to, mut from) = serve_child(&["examples/explorer.fsa", "--timeout", "60"]);
    let mut line = String::new();
    from.read_line(&mut line).expect("initialize");
    let note = format!(
        "{}\n",
        json!({"jsonrpc": "2.0", "method": "log", "params": {"text": "x".repeat(450)}})
    );
    // 200,000 notifications: about 100 MB.
    let mut batch = String::new();
    for _ in 0..1000 {
        batch.push_str(&note);
    }
    for _ in 0..200 {
        to.write_all(batch.as_bytes()).expect("write");
    }
    to.flush().expect("flush");
    let peak = peak_kib(child.id());
    drop(to);
    let (code, err) = finish(child);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("the robot process ended"), "{err}");
    if let Some(peak) = peak {
        assert!(peak < 48 * 1024, "fsac peaked at {peak} KiB");
    }
}

/// Answers one message of `fsac serve` on explorer: every skill `success`.
fn answer_explorer(msg: &Value) -> Option<String> {
    msg.get("id")?;
    let result = match msg["method"].as_str() {
        Some("initialize") => json!({"protocol": 1}),
        Some("skill/run") => json!({"outcome": "success"}),
        _ => json!(null),
    };
    Some(json!({"jsonrpc": "2.0", "id": msg["id"], "result": result}).to_string())
}

fn log_records(path: &std::path::Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON record"))
        .collect()
}

/// Issue 23 item 5: the step log is on disk while trials run (each trial's
/// records flushed when it ends), and SIGTERM and SIGHUP stop the session
/// as Ctrl-C does: the log ends with its `stop` record and replays.
#[test]
fn the_step_log_is_written_as_trials_run_and_kept_on_sigterm_and_sighup() {
    for signal in ["TERM", "HUP"] {
        let dir = tempfile::tempdir().expect("temp dir");
        let log = dir.path().join("steps.jsonl");
        let log_arg = log.to_str().expect("utf-8");
        let (child, mut to, mut from) = serve_child(&[
            "examples/explorer.fsa",
            "--trials",
            "1000000",
            "--log",
            log_arg,
        ]);
        let mut seen_ends = 0;
        let mut signalled = false;
        let mut line = String::new();
        while from.read_line(&mut line).unwrap_or(0) > 0 {
            let msg: Value = serde_json::from_str(&line).expect("json");
            line.clear();
            if msg["method"] == "trial/end" {
                seen_ends += 1;
                if seen_ends == 20 && !signalled {
                    // Written while the run goes on: every finished trial is there.
                    let ends = log_records(&log)
                        .iter()
                        .filter(|r| r["type"] == "end")
                        .count();
                    assert!(ends >= 20, "{signal}: {ends} trials in the log after 20");
                    let kill = Command::new("kill")
                        .args([format!("-{signal}"), child.id().to_string()])
                        .status()
                        .expect("kill runs");
                    assert!(kill.success());
                    signalled = true;
                }
            }
            if let Some(answer) = answer_explorer(&msg) {
                if writeln!(to, "{answer}").is_err() {
                    break;
                }
            }
        }
        drop(to);
        let (status, err) = finish(child);
        assert!(signalled, "{signal}: {err}");
        assert_eq!(status, Some(1), "{signal}: {err}");
        assert!(err.contains("cancelled"), "{signal}: {err}");
        let records = log_records(&log);
        let last = records.last().expect("records");
        assert_eq!(last["type"], "stop", "{signal}: {last}");
        assert!(
            last["reason"].as_str().unwrap_or("").contains("cancelled"),
            "{last}"
        );
        let replay = fsac_bin(&["run", "--replay", log_arg, "--trial", "5"], &root());
        assert_eq!(code(&replay), 0, "{}", stderr(&replay));
    }
}

/// The line decoder: an endless line is cut at the limit (the read
/// returns, holding no more than the limit), and after a bad line the next
/// one reads as usual.
#[test]
fn the_line_reader_cuts_lines_and_reads_on() {
    use fsac::bridge::wire::{LineReader, ReadLine};
    let mut endless = LineReader::with_limit(BufReader::new(std::io::repeat(b'x')), 1000);
    assert_eq!(
        endless.next_line(),
        ReadLine::Bad("a line longer than 1000 bytes".into())
    );
    let mut input = b"ok\n\xff\n".to_vec();
    input.extend_from_slice(&[b'x'; 2000]);
    input.extend_from_slice(b"\nlast");
    let mut lines = LineReader::with_limit(BufReader::with_capacity(7, &input[..]), 1000);
    let mut got = Vec::new();
    loop {
        let l = lines.next_line();
        let end = l == ReadLine::End;
        got.push(l);
        if end {
            break;
        }
    }
    assert_eq!(
        got,
        [
            ReadLine::Line("ok".into()),
            ReadLine::Bad("a line that is not UTF-8 (invalid byte at 0)".into()),
            ReadLine::Bad("a line longer than 1000 bytes".into()),
            ReadLine::Line("last".into()),
            ReadLine::End,
        ]
    );
}

/// A session over the in-process transport: the robot's replies are bytes
/// in memory, fsac's messages go to a buffer.
#[test]
fn a_session_runs_over_an_in_process_pipe() {
    use fsac::bridge::wire::{Pipe, MAX_LINE};
    let checked = fsac::check("entry.fsa", EXPLORER, &examples_loader());
    let item = &checked.fsas[0];
    let all: Vec<SkillId> = (0..checked.table.skills.len())
        .map(|i| SkillId(i as u32))
        .collect();
    let program = checked.program.clone().expect("lowers");
    let sim = Simulation::new(program, &all, item.reward, 30).expect("simulation");
    let mut replies = String::new();
    replies.push_str(&json!({"jsonrpc": "2.0", "id": 1, "result": {"protocol": 1}}).to_string());
    replies.push('\n');
    replies.push_str(&json!({"jsonrpc": "2.0", "id": 2, "result": {}}).to_string());
    replies.push('\n');
    let mut bytes = replies.into_bytes();
    bytes.resize(bytes.len() + MAX_LINE + 1, b' ');
    let mut sent = Vec::new();
    let mut log = |_: &Record| {};
    let cancel = AtomicBool::new(false);
    let summary = Session::new(
        &sim,
        &checked.table,
        Pipe::new(&bytes[..], &mut sent),
        options(1),
        &cancel,
        &mut log,
    )
    .run(&item.fsa);
    let why = summary.stopped.unwrap_or_default();
    assert!(
        why.contains("malformed message from the robot: a line longer than 8388608 bytes"),
        "{why}"
    );
    let sent = String::from_utf8(sent).expect("utf-8");
    let methods: Vec<Value> = sent
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).expect("json")["method"].clone())
        .collect();
    assert_eq!(
        methods[..3],
        [
            json!("initialize"),
            json!("trial/start"),
            json!("skill/run")
        ]
    );
}

/// Two signals in a row: the first asks the session to stop after the
/// running skill, the second quits at once (exit 130), after flushing the
/// step log, so what the run did is not lost. The session sees the first
/// signal within 100 ms, so on a loaded machine the second may come too
/// late and the run stops gracefully (exit 1, its log ending in `stop`);
/// the test tries a few gaps and needs one quit at once.
#[cfg(unix)]
#[test]
fn a_second_signal_quits_at_once_with_the_log_flushed() {
    let mut quits = 0;
    for gap_ms in [10, 2, 30, 5, 1] {
        let (code, kinds) = serve_and_signal_twice(gap_ms);
        match code {
            Some(130) => {
                // Flushed: the records before the wait are there.
                assert_eq!(kinds[..2], ["start", "trial"], "{kinds:?}");
                quits += 1;
                break;
            }
            Some(1) => assert_eq!(kinds.last().map(String::as_str), Some("stop"), "{kinds:?}"),
            other => panic!("exit {other:?}: {kinds:?}"),
        }
    }
    assert_eq!(quits, 1, "no second signal came while the session waited");
}

/// `fsac serve` on a robot that never answers `skill/run`, two SIGINTs
/// `gap_ms` apart once it waits there: the exit code and the log's record types.
#[cfg(unix)]
fn serve_and_signal_twice(gap_ms: u64) -> (Option<i32>, Vec<String>) {
    let dir = tempfile::tempdir().expect("temp dir");
    let log = dir.path().join("steps.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args(["serve", "examples/explorer.fsa", "--timeout", "60", "--log"])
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
        let result = match msg["method"].as_str() {
            Some("initialize") => json!({"protocol": 1}),
            Some("trial/start") => json!({}),
            Some("skill/run") => break,
            _ => continue,
        };
        writeln!(
            to,
            "{}",
            json!({"jsonrpc": "2.0", "id": msg["id"], "result": result})
        )
        .expect("write");
    }
    // Two signals sent together would merge into one pending signal.
    let pid = child.id().to_string();
    for _ in 0..2 {
        let killed = Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .expect("kill runs");
        assert!(killed.success());
        std::thread::sleep(Duration::from_millis(gap_ms));
    }
    let out = child.wait_with_output().expect("fsac ends");
    drop(to);
    let text = std::fs::read_to_string(&log).expect("the log");
    let kinds = text
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).expect("whole JSON lines");
            v["type"].as_str().unwrap_or("").to_string()
        })
        .collect();
    (out.status.code(), kinds)
}
