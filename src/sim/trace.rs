//! Traces: the record of every step of one trial (`fsac run --trace`, the
//! bridge's step log), made by observers of the trial machine.
//!
//! [`Steps`] turns the machine's `entered`/`left` events into
//! [`TraceStep`]s (the world before each state, for the fields it changed;
//! the path of nested states, `Parent_3/Child_7`); [`Tracer`] collects them
//! with the world and the ending into a [`Trace`].

use super::bind::PreparedFsa;
use super::engine::Executable;
use super::runtime::{Fault, Scratch};
use super::trial::{self, At, Observer, TrialResult};
use crate::check::ir::{OutcomeId, Program, SlotId};
use crate::rng::Rng;
use serde::{Deserialize, Serialize};

/// A record of every step of one trial (`fsac run --trace`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Trace {
    /// The world as drawn, one entry per `World::layout` field.
    pub world: Vec<FieldValue>,
    pub steps: Vec<TraceStep>,
    /// The ending as a name: an exit, `timeout` or `fault`.
    pub ending: String,
    pub reward: f64,
    pub transitions: u32,
    pub fault: Option<Fault>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldValue {
    pub name: String,
    pub value: Vec<f64>,
}

/// One skill execution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceStep {
    /// 1-based: the number of skills run so far, this one included. Steps
    /// are listed as they finish, so the steps of a nested automaton come
    /// before the step of the state that ran it.
    pub step: u32,
    /// The automaton the state belongs to.
    pub automaton: String,
    /// Index into `Fsa::states`.
    pub state: u32,
    pub state_name: String,
    pub skill: String,
    /// The outcome the skill returned, or `fault`.
    pub outcome: String,
    /// Every slot after the step; `None` while empty.
    pub slots: Vec<SlotValue>,
    /// World fields whose value the step changed.
    pub changed: Vec<FieldChange>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlotValue {
    pub name: String,
    pub value: Option<Vec<f64>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldChange {
    pub name: String,
    pub before: Vec<f64>,
    pub after: Vec<f64>,
}

/// The world's fields as they are in `world`.
pub fn world_values(program: &Program, world: &[f64]) -> Vec<FieldValue> {
    program
        .world
        .layout
        .iter()
        .map(|f| FieldValue {
            name: f.name.clone(),
            value: field(world, f.offset, f.width),
        })
        .collect()
}

/// Turns a trial's state events into step records, one per finished state.
#[derive(Debug, Default)]
pub struct Steps {
    /// By depth: the world when the state at that depth began.
    before: Vec<Vec<f64>>,
    /// By depth: the name of the state running there.
    names: Vec<String>,
}

impl Steps {
    /// Notes that state `at` began on `scratch`'s world.
    pub fn entered(&mut self, at: &At<'_>, scratch: &Scratch) {
        let d = at.depth;
        if self.before.len() <= d {
            self.before.resize_with(d + 1, Vec::new);
            self.names.resize_with(d + 1, String::new);
        }
        self.before[d].clear();
        self.before[d].extend_from_slice(&scratch.world);
        self.names[d].clear();
        self.names[d].push_str(at.fsa.state_name(at.state));
    }

    /// The record of state `at`, which finished with `outcome` on `scratch`.
    pub fn left(
        &self,
        program: &Program,
        at: &At<'_>,
        outcome: Option<OutcomeId>,
        scratch: &Scratch,
    ) -> TraceStep {
        let d = at.depth;
        let before = self.before.get(d).map_or(&[][..], Vec::as_slice);
        let mut state_name = String::new();
        for name in self.names.iter().take(d) {
            state_name.push_str(name);
            state_name.push('/');
        }
        state_name.push_str(at.fsa.state_name(at.state));
        TraceStep {
            step: at.step,
            automaton: at.fsa.name().to_string(),
            state: at.state as u32,
            state_name,
            skill: program
                .skills
                .get(at.skill)
                .map_or_else(String::new, |s| s.name.clone()),
            outcome: outcome_name(program, outcome),
            slots: slot_values(program, scratch),
            changed: changes(program, before, &scratch.world),
        }
    }
}

/// The observer behind `fsac run --trace`: every step, the world as drawn,
/// the ending.
#[derive(Debug)]
pub struct Tracer<'p> {
    program: &'p Program,
    steps: Steps,
    pub trace: Trace,
}

impl<'p> Tracer<'p> {
    pub fn new(program: &'p Program) -> Tracer<'p> {
        Tracer {
            program,
            steps: Steps::default(),
            trace: Trace::default(),
        }
    }
}

impl Observer for Tracer<'_> {
    fn drawn(&mut self, _exe: &Executable, scratch: &Scratch) {
        self.trace.world = world_values(self.program, &scratch.world);
    }

    fn entered(&mut self, at: &At<'_>, scratch: &Scratch) {
        self.steps.entered(at, scratch);
    }

    fn left(&mut self, at: &At<'_>, outcome: Option<OutcomeId>, scratch: &Scratch) {
        let step = self.steps.left(self.program, at, outcome, scratch);
        self.trace.steps.push(step);
    }

    fn ended(&mut self, top: &PreparedFsa, result: &TrialResult) {
        let t = &mut self.trace;
        t.ending = top.ending_name(result.outcome.ending).to_string();
        t.reward = result.outcome.reward;
        t.transitions = result.outcome.transitions;
        t.fault = result.fault.clone();
    }
}

impl PreparedFsa {
    /// One trial on the scalar driver with the caller's stream and scratch,
    /// recorded step by step into `trace` when given (the traced driver).
    pub fn run_trial(
        &self,
        exe: &Executable,
        rng: &mut Rng,
        scratch: &mut Scratch,
        trace: Option<&mut Trace>,
    ) -> TrialResult {
        match trace {
            None => trial::run(exe, self, rng, scratch, None, &mut ()),
            Some(trace) => {
                let mut tracer = Tracer::new(exe.program());
                let result = trial::run(exe, self, rng, scratch, None, &mut tracer);
                *trace = tracer.trace;
                result
            }
        }
    }
}

/// An outcome's name, or `fault`.
fn outcome_name(program: &Program, o: Option<OutcomeId>) -> String {
    match o {
        None => "fault".to_string(),
        Some(o) => program
            .outcomes
            .get(o.0 as usize)
            .cloned()
            .unwrap_or_else(|| format!("#{}", o.0)),
    }
}

fn slot_values(program: &Program, scratch: &Scratch) -> Vec<SlotValue> {
    program
        .slots
        .iter()
        .enumerate()
        .map(|(i, s)| SlotValue {
            name: s.name.clone(),
            value: scratch.slots.get(SlotId(i as u32)).map(<[f64]>::to_vec),
        })
        .collect()
}

/// The fields whose value differs between `before` and `after`.
fn changes(program: &Program, before: &[f64], after: &[f64]) -> Vec<FieldChange> {
    program
        .world
        .layout
        .iter()
        .filter_map(|f| {
            let (b, a) = (
                field(before, f.offset, f.width),
                field(after, f.offset, f.width),
            );
            // Bitwise comparison: a field set to the value it had did not change.
            let same =
                b.len() == a.len() && b.iter().zip(&a).all(|(x, y)| x.to_bits() == y.to_bits());
            (!same).then(|| FieldChange {
                name: f.name.clone(),
                before: b,
                after: a,
            })
        })
        .collect()
}

fn field(buf: &[f64], offset: u32, width: u32) -> Vec<f64> {
    let (o, w) = (offset as usize, width as usize);
    buf.get(o..o + w).map_or_else(Vec::new, <[f64]>::to_vec)
}
