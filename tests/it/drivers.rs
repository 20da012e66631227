//! Every driver of the trial machine gives the same trial, bit for bit.
//!
//! The scalar driver (`Simulation::trial_result`), the traced one
//! (`Simulation::trace`, what `fsac run --trace` shows), lockstep
//! (`Simulation::trial_results`, what `eval` and `evolve` run, also from
//! worlds drawn beforehand) and the bridge (`bridge::Session`, what `fsac
//! serve` runs) run the same trials: the shipped examples, random automata
//! from the search's operators, nested automata, and the faulting programs
//! under `tests/data/`. They must agree on the ending, the fault (code, span
//! and message; the bridge's log carries the message), the reward's bits,
//! the transitions and the stream's position after the trial; the bridge's
//! step log must be the traced driver's steps. The bridge runs in process
//! on a scripted robot that answers each `skill/run` with what the scalar
//! trace says the skill did (outcome, slot writes, world changes), so no
//! Python is needed.

use crate::support::{examples_loader, fsac_bin, root, DirLoader};
use fsac::bridge::protocol::{self, Record};
use fsac::bridge::{Options, Recv, Session, Transport};
use fsac::check::{Checked, Origin};
use fsac::evolve::operators::random_genome;
use fsac::evolve::{Ending, Problem, Shape};
use fsac::fsa::{Fsa, SkillId};
use fsac::settings::Settings;
use fsac::sim::{PreparedFsa, Trace, TrialResult};
use fsac::source::Loader;
use fsac::Simulation;
use rand::Rng as _;
use serde_json::{json, Map, Value};
use std::collections::{BTreeMap, VecDeque};
use std::io::Write;
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

const SEED: u64 = 3;

/// A robot in memory that answers each request at once: control requests
/// with an empty result, `skill/run` with the step the scalar trace of that
/// trial recorded.
struct Replay<'t> {
    /// By trial: the scalar driver's trace.
    traces: &'t [Trace],
    checked: &'t Checked,
    queue: VecDeque<Recv>,
}

impl Transport for &mut Replay<'_> {
    fn send(&mut self, line: &str) -> Result<(), String> {
        let msg: Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
        let Some(id) = msg.get("id") else {
            return Ok(());
        };
        let result = match msg["method"].as_str() {
            Some("initialize") => json!({"protocol": protocol::PROTOCOL}),
            Some("skill/run") => self.skill(&msg["params"]),
            _ => json!({}),
        };
        let line = json!({"jsonrpc": "2.0", "id": id, "result": result}).to_string();
        self.queue.push_back(Recv::Line(line));
        Ok(())
    }

    fn recv(&mut self, _timeout: Duration) -> Recv {
        self.queue.pop_front().unwrap_or(Recv::Timeout)
    }
}

impl Replay<'_> {
    /// What the scalar trace says step `params.step` of `params.trial` did.
    fn skill(&self, params: &Value) -> Value {
        let trial = params["trial"].as_u64().unwrap_or(u64::MAX) as usize;
        let step = params["step"].as_u64().unwrap_or(0) as u32;
        let program = self.checked.program.as_ref().expect("lowers");
        let Some(s) = self
            .traces
            .get(trial)
            .and_then(|t| t.steps.iter().find(|s| s.step == step))
        else {
            return json!({"outcome": "?"});
        };
        let skill = program
            .skills
            .iter()
            .find(|k| k.name == s.skill)
            .expect("the skill");
        let mut slots = Map::new();
        for id in &skill.writes {
            let slot = &program.slots[id.0 as usize];
            let now = s.slots.iter().find(|v| v.name == slot.name);
            let v = now
                .and_then(|v| v.value.as_ref())
                .map_or(Value::Null, |xs| protocol::encode(&slot.shape, xs));
            slots.insert(slot.name.clone(), v);
        }
        let mut world = Map::new();
        for c in &s.changed {
            let f = program
                .world
                .layout
                .iter()
                .find(|f| f.name == c.name)
                .expect("the field");
            world.insert(c.name.clone(), protocol::encode(&f.shape, &c.after));
        }
        json!({"outcome": s.outcome, "slots": slots, "world": world})
    }
}

/// One case: a checked spec, a simulation over all its skills, an automaton.
struct Case {
    what: String,
    checked: Checked,
    sim: Simulation,
    fsa: Fsa,
}

fn checked(file: &str, text: &str, loader: &dyn Loader) -> Checked {
    let checked = fsac::check::check(file, text, loader);
    assert!(
        !checked.has_errors(),
        "{file}: {}",
        crate::support::rendered(&checked)
    );
    checked
}

/// Every automaton of `file` (below `dir`) as a case, the simulation over
/// every skill of the table, with the automaton's reward and limit.
fn cases_of(dir: &str, file: &str) -> Vec<Case> {
    let folder = root().join(dir);
    let text = std::fs::read_to_string(folder.join(file)).expect("reads");
    cases_in(dir, file, &text, &DirLoader { root: folder })
}

/// Every automaton of `text` as a case (see [`cases_of`]).
fn cases_in(dir: &str, file: &str, text: &str, loader: &dyn Loader) -> Vec<Case> {
    let probe = checked(file, text, loader);
    (0..probe.fsas.len())
        .map(|i| {
            let checked = checked(file, text, loader);
            let item = &checked.fsas[i];
            let all: Vec<SkillId> = (0..checked.table.skills.len() as u32)
                .map(SkillId)
                .collect();
            let program = checked.program.clone().expect("lowers");
            let sim = Simulation::new(program, &all, item.reward, item.limit.unwrap_or(30))
                .expect("simulation");
            let fsa = item.fsa.clone();
            Case {
                what: format!("{dir}/{file}: {}", fsa.name),
                checked,
                sim,
                fsa,
            }
        })
        .collect()
}

/// `count` random automata from the search's operators over the skills of
/// the `evolve` item of `file`.
fn random_cases(dir: &str, file: &str, count: usize, seed: u64) -> Vec<Case> {
    let folder = root().join(dir);
    let text = std::fs::read_to_string(folder.join(file)).expect("reads");
    let loader = DirLoader { root: folder };
    let mut rng = fsac::rng::stream(seed, &[]);
    (0..count)
        .map(|k| {
            let checked = checked(file, &text, &loader);
            let program = checked.program.clone().expect("lowers");
            let sim = Simulation::from_evolve(program, &checked.evolve[0]).expect("simulation");
            let shape = Shape::from_skills(sim.skills());
            let genome = random_genome(&shape, 1 + k % 9, &Settings::default(), &mut rng);
            let fsa = genome.to_fsa("Candidate", &shape, sim.exits());
            Case {
                what: format!("{dir}/{file}: random automaton {k}"),
                checked,
                sim,
                fsa,
            }
        })
        .collect()
}

/// What the drivers found, for the caller's assertions that the case tested something.
#[derive(Default, Debug)]
struct Seen {
    trials: u64,
    faults: u64,
    timeouts: u64,
    exits: u64,
    bridged: u64,
}

/// Runs trials `0..n` of `case` on every driver and compares them.
fn compare(case: &Case, n: u64) -> Seen {
    let Case {
        what,
        checked,
        sim,
        fsa,
    } = case;
    let prepared: PreparedFsa = sim.prepare(fsa);
    let stream = |t: u64| Simulation::test_stream(SEED, t);
    let mut seen = Seen::default();

    let mut lock: Vec<_> = (0..n).map(stream).collect();
    let batched = sim.trial_results(&prepared, &mut lock);
    let mut from: Vec<_> = (0..n).map(stream).collect();
    let starts: Vec<_> = from.iter_mut().map(|r| sim.start(r)).collect();
    let shared = sim.trial_results_from(&prepared, &starts, &mut from);

    let mut traces = Vec::new();
    let mut scalars: Vec<TrialResult> = Vec::new();
    for t in 0..n {
        let mut rng = stream(t);
        let scalar = sim.trial_result(&prepared, &mut rng);
        let mut traced_rng = stream(t);
        let mut trace = Trace::default();
        let traced = sim.trace(&prepared, &mut traced_rng, &mut trace);
        let i = t as usize;
        for (driver, other, other_rng) in [
            ("traced", &traced, &traced_rng),
            ("lockstep", &batched[i], &lock[i]),
            ("lockstep from a drawn world", &shared[i], &from[i]),
        ] {
            assert_eq!(&scalar, other, "{what}: trial {t}: scalar and {driver}");
            assert_eq!(
                scalar.outcome.reward.to_bits(),
                other.outcome.reward.to_bits(),
                "{what}: trial {t}: reward bits, scalar and {driver}"
            );
            assert_eq!(
                &rng, other_rng,
                "{what}: trial {t}: the stream after the trial, scalar and {driver}"
            );
        }
        // The next draw too, so that a stream cannot hide in equality.
        let next = rng.clone().random::<u64>();
        assert_eq!(next, lock[i].clone().random::<u64>(), "{what}: trial {t}");
        assert_eq!(trace.reward.to_bits(), scalar.outcome.reward.to_bits());
        assert_eq!(trace.transitions, scalar.outcome.transitions);
        assert_eq!(
            trace.fault, scalar.fault,
            "{what}: trial {t}: the trace's fault"
        );
        seen.trials += 1;
        match scalar.outcome.ending {
            Ending::Fault => seen.faults += 1,
            Ending::Timeout => seen.timeouts += 1,
            Ending::Exit(_) => seen.exits += 1,
        }
        traces.push(trace);
        scalars.push(scalar);
    }

    // The bridge: a robot skill's step is what the robot answers, so only a
    // trial whose robot skills ended with an outcome (not a fault inside the
    // simulated body) can be replayed.
    let robot_skills: Vec<String> = checked
        .table
        .skills
        .iter()
        .filter(|s| s.origin == Origin::Robot)
        .map(|s| s.name.clone())
        .collect();
    let replayable = |trace: &Trace| {
        !trace
            .steps
            .iter()
            .any(|s| s.outcome == "fault" && robot_skills.contains(&s.skill))
    };
    let trials = traces.iter().take_while(|t| replayable(t)).count() as u64;
    let mut replay = Replay {
        traces: &traces,
        checked,
        queue: VecDeque::new(),
    };
    let mut records = Vec::new();
    let mut log = |r: &Record| records.push(r.clone());
    let cancel = AtomicBool::new(false);
    let options = Options {
        trials,
        seed: SEED,
        timeout: Duration::from_secs(5),
        skill_timeouts: BTreeMap::new(),
        control_timeout: Duration::from_secs(5),
    };
    let summary =
        Session::new(sim, &checked.table, &mut replay, options, &cancel, &mut log).run(fsa);
    assert_eq!(summary.stopped, None, "{what}: the bridge stopped");
    assert_eq!(summary.trials_run, trials, "{what}");
    let mut steps: Vec<Vec<protocol::Step>> = vec![Vec::new(); trials as usize];
    for r in &records {
        match r {
            Record::Step { trial, step, .. } => steps[*trial as usize].push(step.clone()),
            Record::End {
                trial,
                ending,
                reward,
                transitions,
                fault,
            } => {
                let t = *trial as usize;
                let (scalar, trace) = (&scalars[t], &traces[t]);
                assert_eq!(ending, &trace.ending, "{what}: trial {t}: bridge ending");
                assert_eq!(
                    reward.to_bits(),
                    scalar.outcome.reward.to_bits(),
                    "{what}: trial {t}: bridge reward bits"
                );
                assert_eq!(
                    *transitions, scalar.outcome.transitions,
                    "{what}: trial {t}"
                );
                assert_eq!(
                    fault.as_deref(),
                    scalar.fault.as_ref().map(|f| f.message.as_str()),
                    "{what}: trial {t}: bridge fault"
                );
                seen.bridged += 1;
            }
            _ => {}
        }
    }
    let program = checked.program.as_ref().expect("lowers");
    for (t, s) in steps.iter().enumerate() {
        let traced: Vec<_> = traces[t]
            .steps
            .iter()
            .map(|s| protocol::typed_step(program, s))
            .collect();
        assert_eq!(s, &traced, "{what}: trial {t}: the bridge's step log");
    }
    seen
}

#[test]
fn the_shipped_examples_run_the_same_in_every_driver() {
    let mut seen = Seen::default();
    for (file, n) in [
        ("explorer.fsa", 120),
        ("pregrasp-evolved.fsa", 60),
        ("figure2.fsa", 60),
        ("targets-evolved.fsa", 40),
        ("hop-evolved.fsa", 40),
        // Metrics, evaluated by the trial machine in every driver.
        ("tidy.fsa", 40),
    ] {
        for case in cases_of("examples", file) {
            let s = compare(&case, n);
            assert_eq!(
                s.bridged, s.trials,
                "{}: every trial through the bridge",
                case.what
            );
            seen.exits += s.exits;
            seen.timeouts += s.timeouts;
        }
    }
    assert!(seen.exits > 0 && seen.timeouts > 0, "{seen:?}");
}

#[test]
fn random_automata_run_the_same_in_every_driver() {
    let (mut timeouts, mut faults, mut exits) = (0, 0, 0);
    for case in random_cases("examples", "explore.fsa", 12, 5)
        .into_iter()
        .chain(random_cases("tests/data/lockstep", "mixed.fsa", 16, 6))
    {
        let s = compare(&case, 30);
        timeouts += s.timeouts;
        faults += s.faults;
        exits += s.exits;
    }
    assert!(
        timeouts > 0 && faults > 0 && exits > 0,
        "{timeouts} {faults} {exits}"
    );
}

#[test]
fn nested_automata_run_the_same_in_every_driver() {
    let mut nested = 0;
    for file in ["main.fsa", "deep.fsa", "two.fsa", "l2.fsa"] {
        for case in cases_of("tests/data/reuse/nest", file) {
            let s = compare(&case, 40);
            nested += s.trials;
        }
    }
    assert!(nested > 0);
}

#[test]
fn faulting_programs_fault_the_same_in_every_driver() {
    let mut faults = 0;
    let written = [
        ("tests/data/arrays", "faults.fsa"),
        ("tests/data/runs", "named_exits.fsa"),
    ];
    for (dir, file) in written {
        for case in cases_of(dir, file) {
            faults += compare(&case, 20).faults;
        }
    }
    // Specs that only evolve: random automata over their skills.
    for (k, file) in ["all_faults.fsa", "nan_reward.fsa"].into_iter().enumerate() {
        for case in random_cases("tests/data/runs", file, 6, 20 + k as u64) {
            faults += compare(&case, 10).faults;
        }
    }
    assert!(faults > 0, "no program faulted");
}

/// The spec of issue 24: a body that faults on every trial, and a reward
/// that would score 0.5 if it were evaluated.
const FAULT_SPEC: &str = r#"world W {
    x: real = uniform(0, 1)
    k: int = 5
}
skill Boom -> success | exit failure {
    let v = [1.0, 2.0]
    let i = k
    if v[i] > 0.0 { success } else { failure }
}
skill Done -> exit success {
    success
}
reward r = 0.5
fsa A -> success | failure {
    start Boom_1
    limit 30
    reward r
    state Boom_1 = Boom {
        success -> Done_2
    }
    state Done_2 = Done {}
}
"#;

/// `fsac eval`, `fsac run` and `fsac serve` on the spec above: every trial
/// ends in a fault, and every driver scores it 0.0 (the fault rule).
#[test]
fn a_faulted_trial_scores_the_same_in_every_driver() {
    let dir = tempfile::tempdir().expect("temp dir");
    let spec = dir.path().join("fault.fsa");
    std::fs::write(&spec, FAULT_SPEC).expect("write");
    let trials = 10;

    let out = fsac_bin(
        &["eval", "fault.fsa", "--trials", "10", "--format", "json"],
        dir.path(),
    );
    let eval: Value = serde_json::from_slice(&out.stdout).expect("eval json");
    assert_eq!(eval["faults"], json!(trials), "{eval}");
    assert_eq!(eval["mean_reward"], json!(0.0), "{eval}");

    for t in 0..trials {
        let out = fsac_bin(
            &[
                "run",
                "fault.fsa",
                "--trial",
                &t.to_string(),
                "--format",
                "json",
            ],
            dir.path(),
        );
        let run: Value = serde_json::from_slice(&out.stdout).expect("run json");
        assert_eq!(run["ending"], json!("fault"), "trial {t}: {run}");
        assert_eq!(run["reward"], json!(0.0), "trial {t}: {run}");
    }

    // `serve` with a robot that answers only control requests (every skill
    // is pure): initialize, one `trial/start` per trial, shutdown, with ids
    // 1, 2, ... in that order.
    let log = dir.path().join("log.jsonl");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args(["serve", "fault.fsa", "--trials", "10", "--log"])
        .arg(&log)
        .current_dir(dir.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fsac runs");
    let mut stdin = child.stdin.take().expect("stdin");
    writeln!(
        stdin,
        "{}",
        json!({"jsonrpc": "2.0", "id": 1, "result": {"protocol": protocol::PROTOCOL}})
    )
    .expect("write");
    for id in 2..=trials + 2 {
        writeln!(
            stdin,
            "{}",
            json!({"jsonrpc": "2.0", "id": id, "result": {}})
        )
        .expect("write");
    }
    drop(stdin);
    let out = child.wait_with_output().expect("fsac ends");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&log).expect("the log");
    let ends: Vec<Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|v| v["type"] == "end")
        .collect();
    assert_eq!(ends.len() as u64, trials, "{text}");
    for end in &ends {
        assert_eq!(end["ending"], json!("fault"), "{end}");
        assert_eq!(end["reward"], json!(0.0), "{end}");
    }

    // And in process, every driver, trial by trial.
    let cases = cases_in("tmp", "fault.fsa", FAULT_SPEC, &examples_loader());
    let seen = compare(&cases[0], trials);
    assert_eq!(seen.faults, trials);
    assert_eq!(seen.bridged, trials);
}
