//! The runtime bridge: fsac as the executive of an automaton whose robot
//! skills run on a robot (`fsac serve`, `docs/bridge.md`).
//!
//! fsac runs the automaton state by state: the bridge is a driver of the
//! trial machine (`sim::Trial`), which alone steps the automaton (limits,
//! nesting, endings, the reward, the fault rule). A robot skill's state is one
//! `skill/run` request to the robot (parameter values in units, the slots
//! the skill reads); the reply is the outcome, the slot writes and any world
//! fields the robot reports. Pure skills run here on fsac's own executor,
//! exactly as in evaluation. fsac keeps a mirror of the world: drawn from
//! the spec at the start of each trial (as `fsac eval` draws it), then
//! overwritten by whatever fields the robot reports; pure skills and the
//! reward read the mirror.
//!
//! Nothing here touches a process or a file: the robot is a [`Transport`]
//! (lines in, lines out, a receive with a time-out; `wire::Pipe` is one over
//! any reader and writer, in process) and the step log a callback;
//! `src/cli/serve.rs` connects them to stdio and a file. Lines are read
//! through `wire::LineReader`, in bounded memory. A reply
//! that breaks the protocol, a time-out, a closed pipe or a cancellation
//! ends the trial as `fault` and stops the session with a message; it never
//! panics and never waits longer than the time-out.

pub mod protocol;
pub mod pure;
pub mod wire;

use crate::check::ir::{OutcomeId, Program, SkillImpl, SlotId};
use crate::check::{Origin, SkillTable};
use crate::diag::Code;
use crate::fsa::param::Value as ParamValue;
use crate::fsa::Fsa;
use crate::fsa::View;
use crate::sim::{
    world_values, At, Fault, Observer, PreparedFsa, Request, Scratch, Simulation, Steps, Trial,
};
use crate::source::Span;
use protocol::{Incoming, Record, PROTOCOL};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What the robot side of the bridge is to fsac.
pub trait Transport {
    /// Sends one line (no line break in it).
    fn send(&mut self, line: &str) -> Result<(), String>;
    /// The next line, waiting at most `timeout`.
    fn recv(&mut self, timeout: Duration) -> Recv;
}

#[derive(Debug, PartialEq)]
pub enum Recv {
    Line(String),
    Timeout,
    /// The robot closed its end (or crashed): why, as far as known.
    Closed(String),
    /// A line that is no message at the transport's level (too long, not
    /// UTF-8): why. A protocol error.
    Malformed(String),
}

/// How a session runs.
#[derive(Clone, Debug)]
pub struct Options {
    pub trials: u64,
    /// Trial `t` draws fsac's world mirror from `Simulation::test_stream(seed, t)`.
    pub seed: u64,
    /// The longest wait for a reply to a `skill/run`, unless the skill has its own.
    pub timeout: Duration,
    /// Per-skill time-outs, by skill name.
    pub skill_timeouts: BTreeMap<String, Duration>,
    /// The wait for `initialize`, `trial/start` and `shutdown` replies.
    pub control_timeout: Duration,
}

/// What a session did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summary {
    pub trials_run: u64,
    pub successes: u64,
    /// Why the session stopped early (a protocol error, a time-out, a cancel).
    pub stopped: Option<String>,
    /// Round trips to the robot (`skill/run` requests answered).
    pub round_trips: u64,
    /// Steps run (robot and pure).
    pub steps: u64,
    /// Time spent waiting for the robot, and in all.
    pub waiting: Duration,
    pub total: Duration,
}

/// A parameter's value as the robot is sent it: reals as numbers (a vector
/// or a network as an array), ints as integers, bools, choices by name.
pub fn param_json(value: &ParamValue) -> Value {
    let num = |x: f64| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
    match value.clone() {
        ParamValue::Real(x) => num(x),
        ParamValue::Reals(xs) => Value::Array(xs.into_iter().map(num).collect()),
        ParamValue::Int(i) => Value::from(i),
        ParamValue::Bool(b) => Value::Bool(b),
        ParamValue::Choice(name) => Value::String(name),
    }
}

/// Ends the session: the message (the trial that met it ends as `fault`).
struct Stop(String);

/// One session over one transport.
pub struct Session<'a, T: Transport> {
    sim: &'a Simulation,
    link: Link<'a, T>,
    log: &'a mut dyn FnMut(&Record),
}

/// The robot end of a session: requests, replies, time-outs.
struct Link<'a, T: Transport> {
    program: &'a Program,
    table: &'a SkillTable,
    transport: T,
    options: Options,
    cancel: &'a AtomicBool,
    next_id: u64,
    summary: Summary,
}

impl<'a, T: Transport> Session<'a, T> {
    pub fn new(
        sim: &'a Simulation,
        table: &'a SkillTable,
        transport: T,
        options: Options,
        cancel: &'a AtomicBool,
        log: &'a mut dyn FnMut(&Record),
    ) -> Session<'a, T> {
        Session {
            sim,
            link: Link {
                program: sim.program(),
                table,
                transport,
                options,
                cancel,
                next_id: 0,
                summary: Summary::default(),
            },
            log,
        }
    }

    /// Runs `options.trials` trials of `fsa` and ends the session.
    pub fn run(mut self, fsa: &Fsa) -> Summary {
        let started = Instant::now();
        // Through the simulation, so that its success exits hold here too.
        let prepared = crate::evolve::Problem::prepare(self.sim, fsa);
        let program = self.sim.program();
        let link = &mut self.link;
        (self.log)(&Record::Start {
            protocol: PROTOCOL,
            automaton: fsa.name.clone(),
            trials: link.options.trials,
            seed: link.options.seed,
            world_types: program
                .world
                .layout
                .iter()
                .map(|f| (f.name.clone(), f.ty.clone()))
                .collect(),
        });
        let stop = link.initialize(fsa).err();
        link.summary.stopped = stop.map(|s| s.0);
        let mut scratch = Scratch::new();
        let mut trial = 0;
        while self.link.summary.stopped.is_none() && trial < self.link.options.trials {
            if let Err(Stop(why)) = self.trial(fsa, &prepared, trial, &mut scratch) {
                self.link.summary.stopped = Some(why);
            }
            trial += 1;
        }
        let link = &mut self.link;
        if link.summary.stopped.is_none() {
            let _ = link.call("shutdown", Value::Null, link.options.control_timeout);
        } else {
            // A robot that is still there hears why; a closed pipe is no news.
            let why = link.summary.stopped.clone().unwrap_or_default();
            let _ = link
                .transport
                .send(&protocol::notification("exit", json!({"reason": why})));
        }
        link.summary.total = started.elapsed();
        (self.log)(&Record::Stop {
            reason: link.summary.stopped.clone(),
            trials_run: link.summary.trials_run,
            successes: link.summary.successes,
        });
        self.link.summary
    }

    /// One trial: the trial machine steps the automaton; robot skills go to
    /// the robot, pure skills run on fsac's engine; the step log observes.
    fn trial(
        &mut self,
        fsa: &Fsa,
        prepared: &PreparedFsa,
        trial: u64,
        scratch: &mut Scratch,
    ) -> Result<(), Stop> {
        let exe = self.sim.executable();
        let program = self.sim.program();
        let Session { link, log, .. } = self;
        let mut rng = Simulation::test_stream(link.options.seed, trial);
        let mut machine = Trial::new(exe, prepared);
        let views = Views::new(program, link.table, fsa);
        let mut stop = None;
        let result = match machine.begin(scratch, &mut rng, None, &mut ()) {
            Some(done) => done,
            None => {
                // The world fsac drew, for robots that simulate (a real
                // robot ignores it and reports what it sees instead).
                let drawn = protocol::world_json(program, &scratch.world);
                let reply = link.call(
                    "trial/start",
                    json!({"trial": trial, "world": drawn}),
                    link.options.control_timeout,
                );
                let applied = reply
                    .and_then(|r| link.apply_world_to(&r, scratch, "the reply to `trial/start`"));
                match applied {
                    Err(Stop(why)) => {
                        stop = Some(why.clone());
                        machine.abort(robot_fault(why), scratch, &mut rng, &mut ())
                    }
                    Ok(()) => {
                        log(&Record::Trial {
                            trial,
                            world: protocol::typed_world(
                                program,
                                &world_values(program, &scratch.world),
                            ),
                        });
                        let mut observer = StepLog {
                            program,
                            table: link.table,
                            trial,
                            log: &mut **log,
                            steps: Steps::default(),
                            began: Vec::new(),
                            sent: Value::Null,
                            count: 0,
                        };
                        let mut request = machine.proceed(scratch, &mut rng, &mut observer);
                        let done = loop {
                            let (at, params) = match request {
                                Request::Done(done) => break *done,
                                Request::Run { at, params } => (at, params),
                            };
                            let answer = if link.cancel.load(Ordering::Relaxed) {
                                stop = Some("cancelled".to_string());
                                Err(robot_fault("cancelled".into()))
                            } else if link.is_robot(at.skill) {
                                let sent = params_json(&views, &at);
                                observer.sent = sent.clone();
                                link.run_robot(trial, &at, sent, scratch)
                                    .map_err(|Stop(why)| {
                                        stop = Some(why.clone());
                                        robot_fault(why)
                                    })
                            } else {
                                exe.interp(scratch, &mut rng)
                                    .with_params(params)
                                    .run_skill(at.skill)
                            };
                            request = machine.resume(answer, scratch, &mut rng, &mut observer);
                        };
                        link.summary.steps += observer.count;
                        done
                    }
                }
            }
        };
        let ending = prepared.ending_name(result.outcome.ending).to_string();
        let (reward, transitions) = (result.outcome.reward, result.outcome.transitions);
        link.summary.trials_run += 1;
        let counts = match crate::evolve::Problem::success(self.sim) {
            [] => ending == "success",
            names => names.contains(&ending),
        };
        if counts {
            link.summary.successes += 1;
        }
        log(&Record::End {
            trial,
            ending: ending.clone(),
            reward,
            transitions,
            fault: result.fault.map(|f| f.message),
        });
        if stop.is_none() {
            let _ = link.transport.send(&protocol::notification(
                "trial/end",
                json!({"trial": trial, "ending": ending, "reward": reward, "transitions": transitions}),
            ));
        }
        match stop {
            Some(why) => Err(Stop(why)),
            None => Ok(()),
        }
    }
}

/// The bridge's step log as an observer of the trial: one `step` record
/// per finished state, written as it finishes.
struct StepLog<'l> {
    program: &'l Program,
    table: &'l SkillTable,
    trial: u64,
    log: &'l mut dyn FnMut(&Record),
    steps: Steps,
    /// By depth: when the state running there began.
    began: Vec<Instant>,
    /// The parameters sent for the robot skill running now.
    sent: Value,
    /// Steps finished.
    count: u64,
}

impl Observer for StepLog<'_> {
    fn entered(&mut self, at: &At<'_>, scratch: &Scratch) {
        self.steps.entered(at, scratch);
        self.began.truncate(at.depth);
        self.began.push(Instant::now());
    }

    fn left(&mut self, at: &At<'_>, outcome: Option<OutcomeId>, scratch: &Scratch) {
        let ms = self
            .began
            .get(at.depth)
            .map_or(0.0, |t| t.elapsed().as_secs_f64() * 1e3);
        let robot = is_robot(self.table, at.skill)
            && matches!(
                self.program.skills.get(at.skill).map(|s| &s.body),
                Some(SkillImpl::Body(_))
            );
        let params = if robot {
            std::mem::take(&mut self.sent)
        } else {
            Value::Null
        };
        let step = self.steps.left(self.program, at, outcome, scratch);
        let step = protocol::typed_step(self.program, &step);
        self.count += 1;
        (self.log)(&Record::Step {
            trial: self.trial,
            robot,
            params,
            ms,
            step,
        });
    }
}

/// A trial the robot side ended (a protocol error, a time-out, a closed
/// pipe, a cancel): the fault it ends in.
fn robot_fault(why: String) -> Fault {
    Fault::new(Code::RobotStopped, Span::DETACHED, why)
}

fn is_robot(table: &SkillTable, skill: usize) -> bool {
    table
        .skills
        .get(skill)
        .is_some_and(|r| r.origin == Origin::Robot)
}

/// The automata a session runs, by names and units (`fsa::View`): its own,
/// and each one the program runs as a skill.
struct Views {
    top: View,
    nested: Vec<View>,
}

impl Views {
    fn new(program: &Program, table: &SkillTable, top: &Fsa) -> Views {
        let sigs = table.signatures();
        Views {
            top: View::new(top, &sigs),
            nested: program
                .automata
                .iter()
                .map(|a| View::new(&a.fsa, &sigs))
                .collect(),
        }
    }
}

/// The parameters of the state `at` names, by name, in their types.
fn params_json(views: &Views, at: &At<'_>) -> Value {
    let view = match at.automaton {
        None => Some(&views.top),
        Some(i) => views.nested.get(i as usize),
    };
    let params = view.and_then(|v| v.states.get(at.state)).map(|s| &s.params);
    let out: Map<String, Value> = params
        .into_iter()
        .flatten()
        .map(|p| (p.name.clone(), param_json(&p.value)))
        .collect();
    Value::Object(out)
}

impl<'a, T: Transport> Link<'a, T> {
    fn is_robot(&self, skill: usize) -> bool {
        is_robot(self.table, skill)
    }

    fn initialize(&mut self, fsa: &Fsa) -> Result<(), Stop> {
        let program = self.program;
        let slot = |id: &SlotId| {
            let s = &program.slots[id.0 as usize];
            json!({"name": s.name, "type": s.ty})
        };
        let skills: Vec<Value> = program
            .skills
            .iter()
            .enumerate()
            .filter(|(i, _)| self.is_robot(*i))
            .map(|(i, s)| {
                let row = &self.table.skills[i];
                let params: Vec<Value> = row
                    .params
                    .iter()
                    .map(|p| json!({"name": p.name, "type": p.ty}))
                    .collect();
                json!({
                    "name": s.name,
                    "wired": row.wired,
                    "exits": row.exits,
                    "params": params,
                    "reads": s.reads.iter().map(slot).collect::<Vec<_>>(),
                    "writes": s.writes.iter().map(slot).collect::<Vec<_>>(),
                })
            })
            .collect();
        let world: Vec<Value> = program
            .world
            .layout
            .iter()
            .map(|f| json!({"name": f.name, "type": f.ty}))
            .collect();
        let params = json!({
            "protocol": PROTOCOL,
            "fsac": env!("CARGO_PKG_VERSION"),
            "automaton": fsa.name,
            "trials": self.options.trials,
            "skills": skills,
            "world": world,
        });
        let result = self.call("initialize", params, self.options.control_timeout)?;
        match result.get("protocol").and_then(Value::as_u64) {
            Some(PROTOCOL) => Ok(()),
            Some(v) => Err(Stop(format!(
                "the robot speaks protocol {v}; this fsac speaks {PROTOCOL}"
            ))),
            None => Err(Stop(
                "the reply to `initialize` has no numeric `protocol`".into(),
            )),
        }
    }

    fn run_robot(
        &mut self,
        trial: u64,
        at: &At<'_>,
        params: Value,
        scratch: &mut Scratch,
    ) -> Result<OutcomeId, Stop> {
        let program = self.program;
        let Some(skill) = program.skills.get(at.skill) else {
            return Err(Stop("internal error: no such skill".into()));
        };
        let state = at.fsa.state_name(at.state);
        let mut slots = Map::new();
        for id in &skill.reads {
            let s = &program.slots[id.0 as usize];
            let v = scratch
                .slots
                .get(*id)
                .map_or(Value::Null, |xs| protocol::encode(&s.shape, xs));
            slots.insert(s.name.clone(), v);
        }
        let timeout = self
            .options
            .skill_timeouts
            .get(&skill.name)
            .copied()
            .unwrap_or(self.options.timeout);
        let reply = self.call(
            "skill/run",
            json!({
                "trial": trial,
                "step": at.step,
                "automaton": at.fsa.name(),
                "state": state,
                "skill": skill.name,
                "params": params,
                "slots": slots,
            }),
            timeout,
        )?;
        self.summary.round_trips += 1;
        let what = format!(
            "the reply to `skill/run` of state `{state}` (skill `{}`)",
            skill.name
        );
        let outcome = reply
            .get("outcome")
            .and_then(Value::as_str)
            .ok_or_else(|| Stop(format!("{what} has no string `outcome`")))?;
        let declared = skill
            .wired
            .iter()
            .chain(&skill.exits)
            .find(|o| program.outcomes.get(o.0 as usize).map(String::as_str) == Some(outcome));
        let Some(&id) = declared else {
            let names: Vec<&str> = skill
                .wired
                .iter()
                .chain(&skill.exits)
                .filter_map(|o| program.outcomes.get(o.0 as usize).map(String::as_str))
                .collect();
            return Err(Stop(format!(
                "{what}: unknown outcome `{outcome}`; `{}` has {}",
                skill.name,
                names.join(", ")
            )));
        };
        match reply.get("slots") {
            None | Some(Value::Null) => {}
            Some(Value::Object(written)) => {
                for (name, v) in written {
                    let found = skill
                        .writes
                        .iter()
                        .find(|id| program.slots[id.0 as usize].name == *name);
                    let Some(&sid) = found else {
                        return Err(Stop(format!(
                            "{what}: slot `{name}` is not one `{}` writes",
                            skill.name
                        )));
                    };
                    let s = &program.slots[sid.0 as usize];
                    if v.is_null() {
                        scratch.slots.clear(sid);
                        continue;
                    }
                    let xs = protocol::decode(&s.shape, v).map_err(|e| {
                        Stop(format!(
                            "{what}: slot `{name}` is `{}`: {e}, found {}",
                            s.ty,
                            protocol::shown(v)
                        ))
                    })?;
                    scratch.slots.put(sid, &xs);
                }
            }
            Some(other) => return Err(Stop(format!("{what}: `slots` is not an object: {other}"))),
        }
        self.apply_world_to(&reply, scratch, &what)?;
        Ok(id)
    }

    /// Writes the world fields a reply reports into fsac's mirror.
    fn apply_world_to(&self, reply: &Value, scratch: &mut Scratch, what: &str) -> Result<(), Stop> {
        let program = self.program;
        match reply.get("world") {
            None | Some(Value::Null) => Ok(()),
            Some(Value::Object(fields)) => {
                for (name, v) in fields {
                    let Some(f) = program.world.layout.iter().find(|f| f.name == *name) else {
                        return Err(Stop(format!("{what}: `{name}` is not a world field")));
                    };
                    let xs = protocol::decode(&f.shape, v).map_err(|e| {
                        Stop(format!(
                            "{what}: world field `{name}` is `{}`: {e}, found {}",
                            f.ty,
                            protocol::shown(v)
                        ))
                    })?;
                    let o = f.offset as usize;
                    scratch.world[o..o + xs.len()].copy_from_slice(&xs);
                }
                Ok(())
            }
            Some(other) => Err(Stop(format!("{what}: `world` is not an object: {other}"))),
        }
    }

    /// Sends a request and waits for its reply; stale replies (to requests
    /// given up on) are skipped. A time-out sends `$/cancelRequest`.
    fn call(&mut self, method: &str, params: Value, timeout: Duration) -> Result<Value, Stop> {
        self.next_id += 1;
        let id = self.next_id;
        self.transport
            .send(&protocol::request(id, method, params))
            .map_err(|e| Stop(format!("cannot write to the robot: {e}")))?;
        let waited = Instant::now();
        // A time-out past what an `Instant` can hold is no deadline at all.
        let deadline = waited.checked_add(timeout);
        let result = loop {
            if self.cancel.load(Ordering::Relaxed) {
                self.cancel_request(id);
                break Err(Stop(format!("cancelled while waiting for `{method}`")));
            }
            let now = Instant::now();
            if deadline.is_some_and(|d| now >= d) {
                self.cancel_request(id);
                break Err(Stop(format!(
                    "the robot did not answer `{method}` within {:.3} s",
                    timeout.as_secs_f64()
                )));
            }
            // Short waits, so that a cancel is seen promptly.
            let slice = deadline.map_or(Duration::MAX, |d| d - now);
            let slice = slice.min(Duration::from_millis(100));
            match self.transport.recv(slice) {
                Recv::Timeout => continue,
                Recv::Closed(why) => break Err(Stop(format!("the robot process ended ({why})"))),
                Recv::Malformed(why) => {
                    break Err(Stop(format!("malformed message from the robot: {why}")))
                }
                Recv::Line(line) if line.trim().is_empty() => continue,
                Recv::Line(line) => match protocol::parse(&line) {
                    Err(e) => {
                        break Err(Stop(format!(
                            "malformed message from the robot: {e}: {}",
                            clip(&line)
                        )))
                    }
                    Ok(Incoming::Reply { id: got, .. }) if got < id => continue,
                    Ok(Incoming::Reply { id: got, result }) if got == id => {
                        break result.map_err(|e| {
                            Stop(format!("the robot reported an error in `{method}`: {e}"))
                        });
                    }
                    Ok(Incoming::Reply { id: got, .. }) => {
                        break Err(Stop(format!(
                            "a reply to request {got}, which fsac never sent"
                        )))
                    }
                    Ok(Incoming::Call { method: m, .. }) if m == "stop" => {
                        self.cancel_request(id);
                        break Err(Stop("the robot asked to stop".into()));
                    }
                    Ok(Incoming::Call { .. }) => continue,
                },
            }
        };
        self.summary.waiting += waited.elapsed();
        result
    }

    fn cancel_request(&mut self, id: u64) {
        let _ = self.transport.send(&protocol::notification(
            "$/cancelRequest",
            json!({"id": id}),
        ));
    }
}

fn clip(line: &str) -> String {
    let s: String = line.chars().take(120).collect();
    if s.len() < line.len() {
        format!("{s}…")
    } else {
        s
    }
}
