//! The automaton executor: runs an `Fsa` over a lowered `Program` for one trial.
//!
//! A trial draws a world, empties the slots, and starts at `Fsa::start`.
//! Each step runs the current state's skill once (one transition). A wired
//! outcome k follows `next[k]`; `Target::Exit(i)` ends with exit
//! `fsa.exits[i]`; an exit outcome of the skill ends with the exit of the same
//! name. At most `limit` skills run: the one after that would end the trial
//! with `timeout`. A fault (in the world draw, a body or the reward) ends the
//! trial with `fault`. Then the reward, if any, is evaluated on the final world.
//!
//! Everything that depends only on the automaton (gene → parameter values,
//! network matrices, outcome dispatch) is computed once in [`PreparedFsa`];
//! a trial then only touches the caller's [`Scratch`].
//!
//! A state whose skill is an automaton (`SkillImpl::Automaton(i)`) runs
//! automaton `i` (`Program::automata[i]`, prepared once by
//! [`Executable::new`]) from its start state, on the same world and
//! slots, until one of its exits, which is the state's outcome. The trial's
//! one counter counts every skill execution at any depth, the automaton's
//! own entry included; a nested automaton's `limit` bounds the executions
//! of its own states within one entry. Running out of either, or a fault at
//! any depth, ends the whole trial (see `docs/reuse.md`).

use super::compile::{compile, Code as Compiled};
use super::ctrnn::Ctrnn;
use super::runtime::{Engine, Fault, Interp, Scratch, StateParams};
use crate::check::ir::{OutcomeId, Program, SkillImpl};
use crate::diag::Code;
use crate::evolve::{Ending, TrialOutcome};
use crate::fsa::ParamKind;
use crate::fsa::{Fsa, Target};
use crate::rng::Rng;
use crate::source::Span;
use serde::{Deserialize, Serialize};

/// Automata run by automata, at most this deep (the checker rejects cycles and deeper nesting).
pub use crate::check::limits::MAX_NESTING;

/// A checked program made ready to run: small calls inlined, compiled to
/// closures once, and the automata it uses as skills prepared once. Every
/// run of an automaton over the program goes through one of these.
pub struct Executable {
    pub(super) program: Program,
    pub(super) engine: EngineCode,
    /// `SkillImpl::Automaton(i)` runs `automata[i]`.
    pub(super) automata: Vec<PreparedFsa>,
}

pub(super) enum EngineCode {
    Compiled(Compiled),
    #[cfg(feature = "reference")]
    Walk,
}

impl std::fmt::Debug for Executable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executable")
            .field("skills", &self.program.skills.len())
            .field("automata", &self.automata.len())
            .finish_non_exhaustive()
    }
}

impl Executable {
    /// Inlines small calls (`sim::inline`), compiles the program
    /// (`sim::compile`) and prepares its nested automata; none of it changes
    /// any result.
    pub fn new(mut program: Program) -> Executable {
        super::inline::inline_calls(&mut program);
        let code = compile(&program);
        Executable::with_engine(program, EngineCode::Compiled(code))
    }

    /// The same program run by the reference tree walk, exactly as given (not
    /// inlined): the oracle the tests and the engine bench compare with.
    #[cfg(feature = "reference")]
    pub fn walking_the_tree(program: Program) -> Executable {
        Executable::with_engine(program, EngineCode::Walk)
    }

    fn with_engine(program: Program, engine: EngineCode) -> Executable {
        let automata = program
            .automata
            .iter()
            .map(|a| {
                let options = RunOptions {
                    limit: a.limit.unwrap_or(u32::MAX),
                    reward: None,
                };
                PreparedFsa::bind(&program, &a.fsa, options)
            })
            .collect();
        Executable {
            program,
            engine,
            automata,
        }
    }

    pub fn program(&self) -> &Program {
        &self.program
    }

    /// The prepared automaton `SkillImpl::Automaton(i)` runs.
    pub fn automaton(&self, i: u32) -> Option<&PreparedFsa> {
        self.automata.get(i as usize)
    }

    /// An evaluation context on this program's executor (tests and tools:
    /// draw a world, run one skill).
    pub fn interp<'a>(&'a self, scratch: &'a mut Scratch, rng: &'a mut Rng) -> Interp<'a> {
        let engine = match &self.engine {
            EngineCode::Compiled(c) => Engine::Compiled(c),
            #[cfg(feature = "reference")]
            EngineCode::Walk => Engine::Walk,
        };
        Interp::new(&self.program, engine, scratch, rng)
    }
}

/// A world drawn from a trial's stream, kept to start that trial again
/// under other automata (`Problem::start`): the world's values, or the
/// fault its draw ended in.
#[derive(Clone, Debug)]
pub struct DrawnWorld(Result<(Box<[f64]>, u64), Fault>);

impl DrawnWorld {
    /// Draws a world from `rng` on `scratch` (reset first), leaving `rng`
    /// where a trial's first state begins.
    pub fn draw(exe: &Executable, scratch: &mut Scratch, rng: &mut Rng) -> DrawnWorld {
        scratch.reset(&exe.program);
        let drawn = exe.interp(scratch, rng).draw_world();
        // The draw's steps count toward the trial's budget, as in a trial
        // that draws its own world.
        DrawnWorld(drawn.map(|()| (scratch.world.as_slice().into(), scratch.steps)))
    }

    /// Puts the world into a freshly reset `scratch`, as a draw would have
    /// left it; the draw's fault, if it ended in one.
    pub(super) fn load(&self, scratch: &mut Scratch) -> Result<(), Fault> {
        match &self.0 {
            Ok((world, steps)) => {
                scratch.world.clear();
                scratch.world.extend_from_slice(world);
                scratch.steps = *steps;
                Ok(())
            }
            Err(f) => Err(f.clone()),
        }
    }
}

/// How a trial is run, independent of the automaton.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// Transition limit L: at most L skill executions per trial.
    pub limit: u32,
    /// Index into `Program::rewards`. `None`: 1.0 when the trial ends with
    /// the exit named `success`, else 0.0.
    pub reward: Option<usize>,
}

/// One trial's result: the search's outcome plus the fault, if it ended in one.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    pub outcome: TrialOutcome,
    pub fault: Option<Fault>,
}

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

/// Where an outcome of a state leads.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Step {
    Goto(u32),
    /// Index into `PreparedFsa::exits`.
    Exit(u32),
    /// An exit that is not in the ending list: a fault, by index into `broken`.
    Broken(u32),
}

#[derive(Clone, Debug)]
pub(super) struct PreparedState {
    /// Index into `Program::skills`.
    pub(super) skill: usize,
    values: Vec<f64>,
    nets: Vec<Option<Ctrnn>>,
    /// (outcome id, where it leads) for every wired and exit outcome; a
    /// linear scan over one to three entries beats any map.
    dispatch: Vec<(u32, Step)>,
}

impl PreparedState {
    pub(super) fn params(&self) -> StateParams<'_> {
        StateParams {
            values: &self.values,
            nets: &self.nets,
        }
    }
}

/// An automaton bound to a program: ready to run trials.
#[derive(Clone, Debug)]
pub struct PreparedFsa {
    pub(super) states: Vec<PreparedState>,
    names: Vec<String>,
    pub(super) start: usize,
    options: RunOptions,
    /// The names `Ending::Exit(i)` refers to.
    exits: Vec<String>,
    /// Outcome id of each exit for the reward's `exit` (u32::MAX when the
    /// program has no outcome of that name).
    exit_ids: Vec<OutcomeId>,
    success_exit: Option<u32>,
    timeout_id: OutcomeId,
    fault_id: OutcomeId,
    broken: Vec<Fault>,
    /// Set when the automaton does not fit the program: every trial faults.
    pub(super) invalid: Option<Fault>,
    name: String,
}

impl PreparedFsa {
    /// Binds `fsa` to the program: `SkillId(k)` is `program.skills[k]` and the
    /// endings are `fsa.exits`.
    pub fn new(exe: &Executable, fsa: &Fsa, options: RunOptions) -> PreparedFsa {
        PreparedFsa::bind(&exe.program, fsa, options)
    }

    fn bind(program: &Program, fsa: &Fsa, options: RunOptions) -> PreparedFsa {
        let exits = &fsa.exits;
        let outcome_id = |name: &str| {
            program
                .outcomes
                .iter()
                .position(|o| o == name)
                .map_or(OutcomeId(u32::MAX), |i| OutcomeId(i as u32))
        };
        let mut p = PreparedFsa {
            states: Vec::with_capacity(fsa.states.len()),
            names: Vec::with_capacity(fsa.states.len()),
            start: fsa.start as usize,
            options,
            exits: exits.to_vec(),
            exit_ids: exits.iter().map(|e| outcome_id(e)).collect(),
            success_exit: exits.iter().position(|e| e == "success").map(|i| i as u32),
            timeout_id: outcome_id("timeout"),
            fault_id: outcome_id("fault"),
            broken: Vec::new(),
            invalid: None,
            name: fsa.name.clone(),
        };
        if let Err(message) = p.bind_states(program, fsa) {
            p.invalid = Some(Fault::new(Code::AutomatonMismatch, Span::DETACHED, message));
        }
        p
    }

    fn bind_states(&mut self, program: &Program, fsa: &Fsa) -> Result<(), String> {
        if self.start >= fsa.states.len() {
            return Err(format!(
                "automaton `{}`: start state {} does not exist",
                fsa.name, self.start
            ));
        }
        for (si, st) in fsa.states.iter().enumerate() {
            let k = st.skill.0 as usize;
            let Some(skill) = program.skills.get(k).map(|s| (k, s)) else {
                return Err(format!(
                    "automaton `{}`: state {si} uses skill {k}, which does not exist",
                    fsa.name
                ));
            };
            let (index, skill) = skill;
            let name = st
                .name
                .clone()
                .unwrap_or_else(|| format!("{}_{}", skill.name, st.number));
            let n_values: usize = skill.params.iter().map(|p| p.kind.n_genes()).sum();
            if st.values.len() != n_values {
                return Err(format!(
                    "state `{name}`: skill `{}` takes {n_values} values, the state has {}",
                    skill.name,
                    st.values.len()
                ));
            }
            if st.next.len() != skill.wired.len() {
                return Err(format!(
                    "state `{name}`: skill `{}` has {} wired outcomes, the state has {} transitions",
                    skill.name,
                    skill.wired.len(),
                    st.next.len()
                ));
            }
            // The state holds values in units: one run per parameter, in
            // order; networks are built once here, the rest copied.
            let width = skill
                .params
                .iter()
                .map(|p| match p.kind {
                    ParamKind::Ctrnn { .. } => 0,
                    _ => p.offset as usize + p.kind.n_genes(),
                })
                .max()
                .unwrap_or(0);
            let mut values = vec![0.0; width];
            let mut nets = Vec::with_capacity(skill.params.len());
            let mut g = 0usize;
            for param in &skill.params {
                let n = param.kind.n_genes();
                let run = &st.values[g..g + n];
                g += n;
                match param.kind {
                    ParamKind::Ctrnn {
                        inputs,
                        outputs,
                        hidden,
                        ..
                    } => {
                        let net = Ctrnn::from_weights(
                            inputs as usize,
                            outputs as usize,
                            hidden as usize,
                            run,
                        );
                        nets.push(net);
                    }
                    _ => {
                        let o = param.offset as usize;
                        values[o..o + n].copy_from_slice(run);
                        nets.push(None);
                    }
                }
            }
            let mut dispatch = Vec::with_capacity(skill.wired.len() + skill.exits.len());
            for (o, target) in skill.wired.iter().zip(&st.next) {
                let step = match *target {
                    Target::State(i) if (i as usize) < fsa.states.len() => Step::Goto(i),
                    Target::State(i) => {
                        return Err(format!(
                            "state `{name}`: transition to state {i}, which does not exist"
                        ))
                    }
                    Target::Exit(i) => match fsa.exits.get(i as usize) {
                        Some(exit) => self.exit_step(exit, &fsa.name),
                        None => {
                            return Err(format!(
                                "state `{name}`: transition to exit {i}, which does not exist"
                            ))
                        }
                    },
                };
                dispatch.push((o.0, step));
            }
            for o in &skill.exits {
                let exit = program
                    .outcomes
                    .get(o.0 as usize)
                    .map_or("?", |s| s.as_str());
                let step = self.exit_step(exit, &fsa.name);
                dispatch.push((o.0, step));
            }
            self.states.push(PreparedState {
                skill: index,
                values,
                nets,
                dispatch,
            });
            self.names.push(name);
        }
        Ok(())
    }

    fn exit_step(&mut self, exit: &str, fsa: &str) -> Step {
        match self.exits.iter().position(|e| e == exit) {
            Some(i) => Step::Exit(i as u32),
            None => {
                self.broken.push(Fault::new(
                    Code::AutomatonMismatch,
                    Span::DETACHED,
                    format!(
                        "automaton `{fsa}` reached exit `{exit}`, which is not one of its exits"
                    ),
                ));
                Step::Broken(self.broken.len() as u32 - 1)
            }
        }
    }

    /// The automaton's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The start state (index into `Fsa::states`).
    pub fn start_state(&self) -> usize {
        self.start
    }

    /// State `i` as a driver outside this module runs it (the bridge,
    /// `src/bridge`): its name, its skill, and its parameters.
    pub fn state(&self, i: usize) -> Option<(&str, usize, StateParams<'_>)> {
        let st = self.states.get(i)?;
        let params = StateParams {
            values: &st.values,
            nets: &st.nets,
        };
        Some((
            self.names.get(i).map_or("?", String::as_str),
            st.skill,
            params,
        ))
    }

    /// Where outcome `o` of state `i` leads, as `run_steps` follows it.
    pub fn follow(&self, i: usize, o: OutcomeId) -> Result<usize, (Ending, Option<Fault>)> {
        self.dispatch(i, o).unwrap_or_else(|| {
            Err((
                Ending::Fault,
                Some(internal("an outcome the state does not dispatch")),
            ))
        })
    }

    /// Where outcome `o` of state `i` leads; `None` when the state does not
    /// exist or does not dispatch `o`.
    fn dispatch(&self, i: usize, o: OutcomeId) -> Option<Result<usize, (Ending, Option<Fault>)>> {
        let st = self.states.get(i)?;
        let (_, step) = st.dispatch.iter().find(|(id, _)| *id == o.0)?;
        Some(match *step {
            Step::Goto(i) => Ok(i as usize),
            Step::Exit(i) => Err((Ending::Exit(i), None)),
            Step::Broken(k) => Err((Ending::Fault, self.broken.get(k as usize).cloned())),
        })
    }

    /// The outcome id of an ending, as the reward's `exit` sees it.
    pub fn ending_id(&self, ending: Ending) -> OutcomeId {
        match ending {
            Ending::Exit(i) => self
                .exit_ids
                .get(i as usize)
                .copied()
                .unwrap_or(OutcomeId(u32::MAX)),
            Ending::Timeout => self.timeout_id,
            Ending::Fault => self.fault_id,
        }
    }

    /// The names `Ending::Exit(i)` refers to.
    pub fn exits(&self) -> &[String] {
        &self.exits
    }

    pub fn options(&self) -> RunOptions {
        self.options
    }

    /// Why the automaton cannot run on the program, if it cannot.
    pub fn invalid(&self) -> Option<&Fault> {
        self.invalid.as_ref()
    }

    /// The ending as a name: an exit, `timeout` or `fault`.
    pub fn ending_name(&self, ending: Ending) -> &str {
        match ending {
            Ending::Exit(i) => self.exits.get(i as usize).map_or("?", |s| s.as_str()),
            Ending::Timeout => "timeout",
            Ending::Fault => "fault",
        }
    }

    /// Runs one trial with the caller's stream and scratch; records every
    /// step into `trace` when given.
    pub fn run_trial(
        &self,
        exe: &Executable,
        rng: &mut Rng,
        scratch: &mut Scratch,
        mut trace: Option<&mut Trace>,
    ) -> TrialResult {
        let program = &exe.program;
        scratch.reset(program);
        if let Some(t) = trace.as_deref_mut() {
            *t = Trace::default();
        }
        if let Some(f) = &self.invalid {
            return self.finish(Ending::Fault, 0, 0.0, Some(f.clone()), trace);
        }
        if let Err(f) = exe.interp(scratch, rng).draw_world() {
            return self.finish(Ending::Fault, 0, 0.0, Some(f), trace);
        }
        if let Some(t) = trace.as_deref_mut() {
            t.world = program
                .world
                .layout
                .iter()
                .map(|f| FieldValue {
                    name: f.name.clone(),
                    value: field(&scratch.world, f.offset, f.width),
                })
                .collect();
        }
        let mut transitions = 0u32;
        // Borrowed, not cloned: a reference count touched by every trial on
        // every thread would bounce one cache line between the cores.
        let (ending, fault) = self.run_steps(
            exe,
            rng,
            scratch,
            &mut trace,
            &mut transitions,
            self.options.limit,
            0,
            "",
        );
        self.conclude(exe, rng, scratch, ending, fault, transitions, trace)
    }

    /// Ends a trial that ended with `ending` (and `fault`) after
    /// `transitions` skills: scores the reward on the final world.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn conclude(
        &self,
        exe: &Executable,
        rng: &mut Rng,
        scratch: &mut Scratch,
        ending: Ending,
        fault: Option<Fault>,
        transitions: u32,
        trace: Option<&mut Trace>,
    ) -> TrialResult {
        let ending_id = self.ending_id(ending);
        let (ending, reward, fault) = match self.options.reward {
            None => (
                ending,
                if ending == Ending::Exit(self.success_exit.unwrap_or(u32::MAX)) {
                    1.0
                } else {
                    0.0
                },
                fault,
            ),
            Some(r) => match exe.interp(scratch, rng).reward(r, ending_id, transitions) {
                Ok(v) => (ending, v, fault),
                // The first fault is the one to report.
                Err(f) => (Ending::Fault, 0.0, fault.or(Some(f))),
            },
        };
        self.finish(ending, transitions, reward, fault, trace)
    }

    /// A trial that ended before its first state ran.
    pub(crate) fn ended_early(&self, fault: Fault) -> TrialResult {
        self.finish(Ending::Fault, 0, 0.0, Some(fault), None)
    }

    /// Where outcome `r` of state `cur` leads: the next state, or how this
    /// run of the automaton ends.
    pub(super) fn next_of(
        &self,
        program: &Program,
        cur: usize,
        r: Result<OutcomeId, Fault>,
    ) -> Result<usize, (Ending, Option<Fault>)> {
        let o = r.map_err(|f| (Ending::Fault, Some(f)))?;
        let Some(st) = self.states.get(cur) else {
            return Err((Ending::Fault, Some(internal("state index out of range"))));
        };
        self.dispatch(cur, o).unwrap_or_else(|| {
            let skill = program.skills.get(st.skill);
            Err((
                Ending::Fault,
                Some(Fault::new(
                    Code::MalformedIr,
                    skill.map_or(Span::DETACHED, |s| s.span),
                    format!(
                        "internal error: skill `{}` returned `{}`, which it does not declare",
                        skill.map_or("?", |s| s.name.as_str()),
                        self.outcome_name(program, Some(o))
                    ),
                )),
            ))
        })
    }

    /// The outcome a nested run's exit `e` is for the state that ran it.
    pub(super) fn exit_outcome(&self, e: u32) -> OutcomeId {
        self.exit_ids
            .get(e as usize)
            .copied()
            .unwrap_or(OutcomeId(u32::MAX))
    }

    /// Runs states from the start until an exit, the limit or a fault.
    /// `count` is the trial's transition counter, shared with any nested
    /// automaton (each skill execution counts, the one of an automaton used
    /// as a skill included); `top_limit` is the trial's limit, and this
    /// automaton's own `limit` also bounds the executions of this run.
    #[allow(clippy::too_many_arguments)]
    fn run_steps(
        &self,
        exe: &Executable,
        rng: &mut Rng,
        scratch: &mut Scratch,
        trace: &mut Option<&mut Trace>,
        count: &mut u32,
        top_limit: u32,
        depth: u32,
        prefix: &str,
    ) -> (Ending, Option<Fault>) {
        if let Some(f) = &self.invalid {
            return (Ending::Fault, Some(f.clone()));
        }
        let program = &exe.program;
        let mut before = Vec::new();
        let mut cur = self.start;
        let mut own = 0u32;
        loop {
            if *count >= top_limit || own >= self.options.limit {
                return (Ending::Timeout, None);
            }
            let Some(st) = self.states.get(cur) else {
                return (Ending::Fault, Some(internal("state index out of range")));
            };
            let Some(skill) = program.skills.get(st.skill) else {
                return (Ending::Fault, Some(internal("skill index out of range")));
            };
            if trace.is_some() {
                before.clear();
                before.extend_from_slice(&scratch.world);
            }
            *count += 1;
            own += 1;
            let step = *count;
            let r = match &skill.body {
                SkillImpl::Automaton(i) => match exe.automata.get(*i as usize) {
                    Some(_) if depth >= MAX_NESTING => Err(too_deep(skill)),
                    Some(inner) => {
                        // Trace names of nested steps: `Parent_3/Child_7`.
                        let path = match trace {
                            Some(_) => format!(
                                "{prefix}{}/",
                                self.names.get(cur).map_or("?", String::as_str)
                            ),
                            None => String::new(),
                        };
                        match inner.run_steps(
                            exe,
                            rng,
                            scratch,
                            trace,
                            count,
                            top_limit,
                            depth + 1,
                            &path,
                        ) {
                            (Ending::Exit(e), _) => Ok(inner.exit_outcome(e)),
                            // The whole trial ends as the nested run did.
                            (end, f) => return (end, f),
                        }
                    }
                    None => Err(missing_automaton(skill)),
                },
                SkillImpl::Body(_) => exe
                    .interp(scratch, rng)
                    .with_params(st.params())
                    .run_skill(st.skill),
            };
            let outcome = r.as_ref().ok().copied();
            let next = self.next_of(program, cur, r);
            if let Some(t) = trace.as_deref_mut() {
                // The outcome's name is built only when tracing.
                let outcome = self.outcome_name(program, outcome);
                let mut traced =
                    self.trace_step(program, scratch, &before, cur, step, &skill.name, outcome);
                if !prefix.is_empty() {
                    traced.state_name.insert_str(0, prefix);
                }
                t.steps.push(traced);
            }
            match next {
                Ok(i) => cur = i,
                Err(end) => return end,
            }
        }
    }

    fn outcome_name(&self, program: &Program, o: Option<OutcomeId>) -> String {
        match o {
            None => "fault".to_string(),
            Some(o) => program
                .outcomes
                .get(o.0 as usize)
                .cloned()
                .unwrap_or_else(|| format!("#{}", o.0)),
        }
    }

    /// The trace record of one finished step (also the bridge's step log).
    #[allow(clippy::too_many_arguments)]
    pub fn trace_step(
        &self,
        program: &Program,
        scratch: &Scratch,
        before: &[f64],
        state: usize,
        step: u32,
        skill: &str,
        outcome: String,
    ) -> TraceStep {
        let slots = program
            .slots
            .iter()
            .enumerate()
            .map(|(i, s)| SlotValue {
                name: s.name.clone(),
                value: scratch
                    .slots
                    .get(crate::check::ir::SlotId(i as u32))
                    .map(<[f64]>::to_vec),
            })
            .collect();
        let changed = program
            .world
            .layout
            .iter()
            .filter_map(|f| {
                let (b, a) = (
                    field(before, f.offset, f.width),
                    field(&scratch.world, f.offset, f.width),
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
            .collect();
        TraceStep {
            step,
            automaton: self.name.clone(),
            state: state as u32,
            state_name: self.names.get(state).cloned().unwrap_or_default(),
            skill: skill.to_string(),
            outcome,
            slots,
            changed,
        }
    }

    fn finish(
        &self,
        ending: Ending,
        transitions: u32,
        reward: f64,
        fault: Option<Fault>,
        trace: Option<&mut Trace>,
    ) -> TrialResult {
        if let Some(t) = trace {
            t.ending = self.ending_name(ending).to_string();
            t.reward = reward;
            t.transitions = transitions;
            t.fault = fault.clone();
        }
        TrialResult {
            outcome: TrialOutcome {
                reward,
                ending,
                transitions,
            },
            fault,
        }
    }
}

fn field(buf: &[f64], offset: u32, width: u32) -> Vec<f64> {
    let (o, w) = (offset as usize, width as usize);
    buf.get(o..o + w).map_or_else(Vec::new, <[f64]>::to_vec)
}

/// A state whose skill is an automaton nested too deep.
pub(super) fn too_deep(skill: &crate::check::ir::Skill) -> Fault {
    Fault::new(
        Code::NotRunnable,
        skill.span,
        format!("automata nested more than {MAX_NESTING} deep"),
    )
}

/// A state whose skill is an automaton the program lacks.
pub(super) fn missing_automaton(skill: &crate::check::ir::Skill) -> Fault {
    Fault::new(
        Code::NotRunnable,
        skill.span,
        format!(
            "skill `{}` is an automaton the program does not hold",
            skill.name
        ),
    )
}

pub(super) fn internal(what: &str) -> Fault {
    Fault::new(
        Code::MalformedIr,
        Span::DETACHED,
        format!("internal error: {what}"),
    )
}
