//! `fsac serve --pure`: fsac as a server of an automaton's pure skills, for
//! runtimes that are the executive themselves (the SMACH export,
//! `docs/export.md`). The runtime sends requests, fsac answers:
//! `trial/start {trial}` resets the random stream (and the world mirror)
//! as `fsac eval` does for trial t; `pure/run {state, slots, world}` runs
//! the pure skill of that state (a path for nested automata:
//! `Explorer_1/NeuralNetwork_49`) on the slots and world fields given, and
//! answers `{outcome, slots}` with every slot the skill writes.

use super::protocol::{self, Incoming};
use crate::check::ir::{Program, SkillImpl};
use crate::check::{Origin, SkillTable};
use crate::fsa::Fsa;
use crate::rng::Rng;
use crate::sim::{PreparedFsa, Scratch, Simulation};
use serde_json::{json, Map, Value};

/// The pure skills of one automaton, answering one request a line.
pub struct PureServer<'a> {
    sim: &'a Simulation,
    table: &'a SkillTable,
    top: PreparedFsa,
    seed: u64,
    rng: Rng,
    scratch: Scratch,
}

impl<'a> PureServer<'a> {
    pub fn new(sim: &'a Simulation, table: &'a SkillTable, fsa: &Fsa, seed: u64) -> PureServer<'a> {
        let mut scratch = Scratch::new();
        scratch.reset(sim.program());
        PureServer {
            sim,
            table,
            top: crate::evolve::Problem::prepare(sim, fsa),
            seed,
            rng: Simulation::test_stream(seed, 0),
            scratch,
        }
    }

    /// The reply to one line (`None` for a notification or a blank line);
    /// `Err` when the session must end (`shutdown`).
    pub fn handle(&mut self, line: &str) -> Result<Option<String>, Option<String>> {
        if line.trim().is_empty() {
            return Ok(None);
        }
        let (id, method, params) = match serde_json::from_str::<Value>(line) {
            Ok(v) => match (v.get("id").cloned(), protocol::parse(line)) {
                (Some(id), Ok(Incoming::Call { method, params })) => (id, method, params),
                (None, Ok(Incoming::Call { .. })) => return Ok(None),
                (_, Err(e)) => return Ok(Some(error(Value::Null, &e))),
                (id, Ok(Incoming::Reply { .. })) => {
                    return Ok(Some(error(
                        id.unwrap_or(Value::Null),
                        "fsac sent no request",
                    )))
                }
            },
            Err(e) => return Ok(Some(error(Value::Null, &format!("not JSON: {e}")))),
        };
        let result = match method.as_str() {
            "initialize" => Ok(json!({"protocol": protocol::PROTOCOL})),
            "trial/start" => self.trial_start(&params),
            "pure/run" => self.run(&params),
            "shutdown" => {
                let ok = json!({"jsonrpc": "2.0", "id": id, "result": null}).to_string();
                return Err(Some(ok));
            }
            m => Err(format!("unknown method `{m}`")),
        };
        Ok(Some(match result {
            Ok(r) => json!({"jsonrpc": "2.0", "id": id, "result": r}).to_string(),
            Err(e) => error(id, &e),
        }))
    }

    fn program(&self) -> &'a Program {
        self.sim.program()
    }

    fn trial_start(&mut self, params: &Value) -> Result<Value, String> {
        let trial = params
            .get("trial")
            .and_then(Value::as_u64)
            .ok_or("`trial` is not a whole number")?;
        self.rng = Simulation::test_stream(self.seed, trial);
        self.scratch.reset(self.program());
        let exe = self.sim.executable();
        exe.interp(&mut self.scratch, &mut self.rng)
            .draw_world()
            .map_err(|f| f.message)?;
        // The world drawn, for executives that simulate (as `fsac serve` sends it).
        let world = protocol::world_json(self.program(), &self.scratch.world);
        Ok(json!({"world": world}))
    }

    fn run(&mut self, params: &Value) -> Result<Value, String> {
        let program = self.program();
        let exe = self.sim.executable();
        let path = params
            .get("state")
            .and_then(Value::as_str)
            .ok_or("`state` is not a string")?;
        let mut prepared = &self.top;
        let mut parts = path.split('/').peekable();
        let (skill_index, state) = loop {
            let name = parts.next().ok_or("an empty state path")?;
            let found = (0..usize::MAX)
                .map_while(|i| prepared.state(i).map(|s| (i, s)))
                .find(|(_, (n, _, _))| *n == name);
            let Some((i, (_, skill, _))) = found else {
                return Err(format!(
                    "no state `{name}` in automaton `{}`",
                    prepared.name()
                ));
            };
            if parts.peek().is_none() {
                break (skill, i);
            }
            match program.skills.get(skill).map(|s| &s.body) {
                Some(SkillImpl::Automaton(k)) => {
                    prepared = exe
                        .automaton(*k)
                        .ok_or("internal error: no such automaton")?;
                }
                _ => return Err(format!("state `{name}` does not run an automaton")),
            }
        };
        if self
            .table
            .skills
            .get(skill_index)
            .is_none_or(|r| r.origin != Origin::Body)
        {
            return Err(format!("state `{path}` does not run a pure skill"));
        }
        let skill = &program.skills[skill_index];
        let empty = Map::new();
        let slots = params
            .get("slots")
            .and_then(Value::as_object)
            .unwrap_or(&empty);
        for id in &skill.reads {
            let s = &program.slots[id.0 as usize];
            match slots.get(&s.name) {
                None | Some(Value::Null) => self.scratch.slots.clear(*id),
                Some(v) => {
                    let xs = protocol::decode(&s.shape, v).map_err(|e| {
                        format!(
                            "slot `{}` is `{}`: {e}, found {}",
                            s.name,
                            s.ty,
                            protocol::shown(v)
                        )
                    })?;
                    self.scratch.slots.put(*id, &xs);
                }
            }
        }
        let world = params
            .get("world")
            .and_then(Value::as_object)
            .unwrap_or(&empty);
        for (name, v) in world {
            let f = program
                .world
                .layout
                .iter()
                .find(|f| f.name == *name)
                .ok_or_else(|| format!("`{name}` is not a world field"))?;
            let xs = protocol::decode(&f.shape, v).map_err(|e| {
                format!(
                    "world field `{name}` is `{}`: {e}, found {}",
                    f.ty,
                    protocol::shown(v)
                )
            })?;
            let o = f.offset as usize;
            self.scratch.world[o..o + xs.len()].copy_from_slice(&xs);
        }
        let (_, _, sp) = prepared
            .state(state)
            .ok_or("internal error: no such state")?;
        let outcome = exe
            .interp(&mut self.scratch, &mut self.rng)
            .with_params(sp)
            .run_skill(skill_index)
            .map_err(|f| f.message)?;
        let mut written = Map::new();
        for id in &skill.writes {
            let s = &program.slots[id.0 as usize];
            let v = self
                .scratch
                .slots
                .get(*id)
                .map_or(Value::Null, |xs| protocol::encode(&s.shape, xs));
            written.insert(s.name.clone(), v);
        }
        let name = program
            .outcomes
            .get(outcome.0 as usize)
            .cloned()
            .unwrap_or_default();
        Ok(json!({"outcome": name, "slots": written}))
    }
}

/// The reply to a line that is no request (too long, not UTF-8): an error without an id.
pub fn error_reply(message: &str) -> String {
    error(Value::Null, message)
}

fn error(id: Value, message: &str) -> String {
    json!({"jsonrpc": "2.0", "id": id, "error": {"code": -32000, "message": message}}).to_string()
}
