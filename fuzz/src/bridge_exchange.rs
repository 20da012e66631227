//! Fuzz target `bridge_exchange` (issue 23): a whole `fsac serve` session
//! in this process, the robot's replies being the fuzz input (through
//! `fsac::bridge::wire::Pipe`). The first byte picks the spec (the
//! explorer of `examples/`, or a small spec with typed slots and world
//! fields) and the trials (1-3); the rest is what the robot sends. The
//! session must end, with every trial run or a reason (a protocol error, the
//! robot's end), in bounded time: it reads each byte once, so an input
//! can only make it as long as its replies; its log starts with `start`,
//! ends with `stop` and has one `end` per trial run; every message fsac
//! sent is a JSON-RPC 2.0 object on one line.

use fsac::bridge::protocol::Record;
use fsac::bridge::wire::Pipe;
use fsac::bridge::{Options, Recv, Session, Transport};
use fsac::check::Checked;
use fsac::fsa::SkillId;
use fsac::Simulation;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// A spec whose robot skills write and read an `int[3]`, a `bool[2]`, an
/// enum and a record, and whose world has an `int` and an enum array.
pub const TYPED: &str = r#"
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
    let q = p else { return done }
    if v[2] == 3 && q.on && n == 3 { stop } else { done }
}
fsa M -> stop {
    start P
    limit 10
    state P = Put { done -> E }
    state E = Echo { done -> L }
    state L = Look { done -> P }
}
"#;

/// A checked spec and the simulation of one of its automata.
pub struct Served {
    pub checked: Checked,
    pub sim: Simulation,
    pub index: usize,
}

fn served(text: &str, name: &str) -> Served {
    let checked = crate::check_text(text);
    assert!(!checked.has_errors(), "the bridge fuzz spec does not check");
    let index = checked
        .fsas
        .iter()
        .position(|f| f.fsa.name == name)
        .expect("the automaton");
    let item = &checked.fsas[index];
    let all: Vec<SkillId> = (0..checked.table.skills.len())
        .map(|i| SkillId(i as u32))
        .collect();
    let program = checked.program.clone().expect("lowers");
    let sim = Simulation::new(program, &all, item.reward, item.limit.unwrap_or(30))
        .expect("a simulation");
    Served {
        checked,
        sim,
        index,
    }
}

/// The two specs, checked once per process.
pub fn specs() -> &'static [Served; 2] {
    static S: OnceLock<[Served; 2]> = OnceLock::new();
    S.get_or_init(|| {
        [
            served("use explorer.Explorer\n", "Explorer"),
            served(TYPED, "M"),
        ]
    })
}

fn options(trials: u64) -> Options {
    Options {
        trials,
        seed: 1,
        timeout: Duration::from_secs(1),
        skill_timeouts: BTreeMap::new(),
        control_timeout: Duration::from_secs(1),
    }
}

/// Runs one session of `spec` on `transport`; its summary and log.
fn run<T: Transport>(
    spec: &Served,
    trials: u64,
    transport: T,
) -> (fsac::bridge::Summary, Vec<Record>) {
    let mut records = Vec::new();
    let mut log = |r: &Record| records.push(r.clone());
    let cancel = AtomicBool::new(false);
    let fsa = &spec.checked.fsas[spec.index].fsa;
    let summary = Session::new(
        &spec.sim,
        &spec.checked.table,
        transport,
        options(trials),
        &cancel,
        &mut log,
    )
    .run(fsa);
    (summary, records)
}

pub fn fuzz_bridge_exchange(data: &[u8]) -> Result<(), String> {
    let Some((&pick, replies)) = data.split_first() else {
        return Ok(());
    };
    let spec = &specs()[usize::from(pick & 1)];
    let trials = u64::from((pick >> 1) % 3 + 1);
    let started = Instant::now();
    let mut sent = Vec::new();
    let (summary, records) = run(spec, trials, Pipe::new(replies, &mut sent));
    // Time: no waiting (the pipe never times out), steps bounded by the limits.
    if started.elapsed() > Duration::from_secs(10) {
        return Err(format!("a session took {:?}", started.elapsed()));
    }
    if summary.trials_run > trials {
        return Err(format!("{} trials run of {trials}", summary.trials_run));
    }
    match &summary.stopped {
        None if summary.trials_run != trials => {
            return Err(format!(
                "no reason, yet {} trials of {trials}",
                summary.trials_run
            ))
        }
        Some(why) if why.is_empty() => return Err("an empty reason".into()),
        _ => {}
    }
    if !matches!(records.first(), Some(Record::Start { .. })) {
        return Err(format!("the log starts with {:?}", records.first()));
    }
    match records.last() {
        Some(Record::Stop {
            reason, trials_run, ..
        }) if *reason == summary.stopped && *trials_run == summary.trials_run => {}
        other => {
            return Err(format!(
                "the log ends with {other:?}, the summary is {summary:?}"
            ))
        }
    }
    let ends = records
        .iter()
        .filter(|r| matches!(r, Record::End { .. }))
        .count() as u64;
    if ends != summary.trials_run {
        return Err(format!(
            "{ends} `end` records for {} trials",
            summary.trials_run
        ));
    }
    for r in &records {
        serde_json::to_string(r).map_err(|e| format!("a record does not serialise: {e}"))?;
    }
    let sent =
        String::from_utf8(sent).map_err(|_| "fsac sent bytes that are not UTF-8".to_string())?;
    for line in sent.lines() {
        let msg: Value =
            serde_json::from_str(line).map_err(|e| format!("fsac sent {line:?}: {e}"))?;
        if msg.get("jsonrpc") != Some(&json!("2.0")) {
            return Err(format!("fsac sent {line}"));
        }
    }
    Ok(())
}

/// A robot in memory that answers every request at once (every skill with
/// `outcome`, `Put` with typed slots, `trial/start` with typed world
/// fields) and keeps what it sent: a realistic input for the target.
struct Recorder<'a> {
    outcome: &'a str,
    queue: std::collections::VecDeque<String>,
    said: Vec<u8>,
    /// Extra lines before each reply but the first (notifications, stale replies).
    noise: &'a [String],
    /// Whether the spec is `TYPED` (whose world the robot reports).
    typed: bool,
}

impl Transport for &mut Recorder<'_> {
    fn send(&mut self, line: &str) -> Result<(), String> {
        let msg: Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
        if msg.get("id").is_none() {
            return Ok(());
        }
        let result = match msg["method"].as_str() {
            Some("initialize") => json!({"protocol": 1}),
            Some("trial/start") if self.typed => json!({"world": {"n": 3, "o": ["busy"]}}),
            Some("trial/start") => json!({}),
            Some("skill/run") if msg["params"]["skill"] == "Put" => json!({
                "outcome": "done",
                "slots": {"k": [1, 2, 3], "b": [true, false], "m": "busy", "p": [2, true]},
            }),
            Some("skill/run")
                if msg["params"]["skill"] != "RobotMove"
                    && msg["params"]["skill"] != "ExitSuccess" =>
            {
                json!({"outcome": "done"})
            }
            Some("skill/run") => json!({"outcome": self.outcome}),
            _ => Value::Null,
        };
        if msg["method"] != "initialize" {
            for n in self.noise {
                self.queue.push_back(n.clone());
            }
        }
        self.queue
            .push_back(json!({"jsonrpc": "2.0", "id": msg["id"], "result": result}).to_string());
        Ok(())
    }

    fn recv(&mut self, _timeout: Duration) -> Recv {
        match self.queue.pop_front() {
            Some(l) => {
                self.said.extend_from_slice(l.as_bytes());
                self.said.push(b'\n');
                Recv::Line(l)
            }
            None => Recv::Closed("no more".into()),
        }
    }
}

/// Whole exchanges that a robot answering at once would send: on both
/// specs, 1-3 trials, successes and failures, with and without `log`
/// notifications and stale replies between the answers.
pub fn seeds_bridge_exchange() -> Vec<Vec<u8>> {
    let log =
        json!({"jsonrpc": "2.0", "method": "log", "params": {"text": "at the door"}}).to_string();
    let stale = json!({"jsonrpc": "2.0", "id": 1, "result": {"outcome": "success"}}).to_string();
    let noises = [vec![], vec![log], vec![stale]];
    let mut out = Vec::new();
    for pick in [0u8, 1, 2, 3, 4, 5] {
        for (k, outcome) in ["success", "failure"].iter().enumerate() {
            let noise = &noises[(usize::from(pick) + k) % noises.len()];
            let mut robot = Recorder {
                outcome,
                queue: Default::default(),
                said: Vec::new(),
                noise,
                typed: pick & 1 == 1,
            };
            let spec = &specs()[usize::from(pick & 1)];
            let _ = run(spec, u64::from((pick >> 1) % 3 + 1), &mut robot);
            let mut v = vec![pick];
            v.extend_from_slice(&robot.said);
            out.push(v);
        }
    }
    out
}
