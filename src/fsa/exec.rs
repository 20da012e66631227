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
//! `Program::automata[i]`, prepared once into a shared library: from its own
//! start state on every entry, on the same world and slots, until it reaches
//! one of its exits, which is the state's outcome. Only skills with bodies
//! count as transitions, at any depth, against the trial's one counter; a
//! nested automaton's own `limit` also bounds the executions within one
//! entry. Running out of either ends the whole trial with `timeout`, and a
//! fault at any depth ends it with `fault` (see `docs/reuse.md`).

use crate::check::ir::{OutcomeId, ParamKind, Program, SkillImpl};
use crate::diag::Code;
use crate::fsa::model::{Fsa, Target};
use crate::fsa::stats::{EvalStats, StatsBuilder};
use crate::sim::api::{Ending, TrialOutcome};
use crate::sim::ctrnn::Ctrnn;
use crate::sim::interp::{Fault, Interp, Scratch, StateParams};
use crate::sim::rng::Rng;
use crate::source::Span;
use serde::Serialize;
use std::sync::Arc;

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

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldValue {
    pub name: String,
    pub value: Vec<f64>,
}

/// One skill execution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TraceStep {
    /// 1-based: the number of skills run so far, this one included.
    pub step: u32,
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

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SlotValue {
    pub name: String,
    pub value: Option<Vec<f64>>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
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
struct PreparedState {
    /// Index into `Program::skills`.
    skill: usize,
    values: Vec<f64>,
    nets: Vec<Option<Ctrnn>>,
    /// (outcome id, where it leads) for every wired and exit outcome; a
    /// linear scan over one to three entries beats any map.
    dispatch: Vec<(u32, Step)>,
    /// When the skill is an automaton: its index in the library.
    automaton: Option<u32>,
}

/// How a run of states (the trial's automaton or a nested one) ended.
enum End {
    /// Index into the running automaton's `exits`.
    Exit(u32),
    Timeout,
    Fault(Option<Fault>),
}

/// What one trial's runs at every depth share: the transition counter and the trace.
struct Run<'t> {
    transitions: u32,
    limit: u32,
    trace: Option<&'t mut Trace>,
    /// The world before the step being traced.
    before: Vec<f64>,
}

/// An automaton bound to a program: ready to run trials.
#[derive(Clone, Debug)]
pub struct PreparedFsa {
    states: Vec<PreparedState>,
    names: Vec<String>,
    start: usize,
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
    invalid: Option<Fault>,
    /// Skill executions allowed within one entry (a nested automaton's
    /// `limit`; `u32::MAX` for the trial's automaton, bound by `options.limit`).
    entry_limit: u32,
    /// Every automaton of the program, prepared once (`SkillImpl::Automaton(i)`
    /// is `library[i]`); nested entries of the library itself have none of their own.
    library: Arc<[PreparedFsa]>,
}

impl PreparedFsa {
    /// Binds `fsa` to `program`: `SkillId(k)` is `program.skills[k]` and the
    /// endings are `fsa.exits`.
    pub fn new(program: &Program, fsa: &Fsa, options: RunOptions) -> PreparedFsa {
        let library = PreparedFsa::library(program);
        PreparedFsa::build(program, fsa, None, &fsa.exits, options, library)
    }

    /// Prepares every automaton of `program` that can be used as a skill,
    /// once; pass the result to [`PreparedFsa::with_library`] to share it.
    pub fn library(program: &Program) -> Arc<[PreparedFsa]> {
        let empty: Arc<[PreparedFsa]> = Arc::from(Vec::new());
        program
            .automata
            .iter()
            .map(|a| {
                let options = RunOptions {
                    limit: u32::MAX,
                    reward: None,
                };
                let mut p =
                    PreparedFsa::build(program, &a.fsa, None, &a.fsa.exits, options, empty.clone());
                p.entry_limit = a.limit.unwrap_or(u32::MAX);
                p
            })
            .collect::<Vec<_>>()
            .into()
    }

    /// As [`PreparedFsa::with_skill_map`], with the nested automata already
    /// prepared (the search prepares them once, not once per genome).
    pub fn with_library(
        program: &Program,
        fsa: &Fsa,
        skill_map: &[usize],
        exits: &[String],
        options: RunOptions,
        library: Arc<[PreparedFsa]>,
    ) -> PreparedFsa {
        PreparedFsa::build(program, fsa, Some(skill_map), exits, options, library)
    }

    /// Binds `fsa` to `program` through a skill subset: `SkillId(k)` is
    /// `program.skills[skill_map[k]]`, and `Ending::Exit(i)` names `exits[i]`
    /// (every exit the automaton can reach must be in `exits`, or reaching it
    /// is a fault).
    pub fn with_skill_map(
        program: &Program,
        fsa: &Fsa,
        skill_map: &[usize],
        exits: &[String],
        options: RunOptions,
    ) -> PreparedFsa {
        let library = PreparedFsa::library(program);
        PreparedFsa::build(program, fsa, Some(skill_map), exits, options, library)
    }

    fn build(
        program: &Program,
        fsa: &Fsa,
        skill_map: Option<&[usize]>,
        exits: &[String],
        options: RunOptions,
        library: Arc<[PreparedFsa]>,
    ) -> PreparedFsa {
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
            entry_limit: u32::MAX,
            library,
        };
        if let Err(message) = p.bind_states(program, fsa, skill_map) {
            p.invalid = Some(Fault::new(Code::AutomatonMismatch, Span::DETACHED, message));
        }
        p
    }

    fn bind_states(
        &mut self,
        program: &Program,
        fsa: &Fsa,
        skill_map: Option<&[usize]>,
    ) -> Result<(), String> {
        if self.start >= fsa.states.len() {
            return Err(format!(
                "automaton `{}`: start state {} does not exist",
                fsa.name, self.start
            ));
        }
        for (si, st) in fsa.states.iter().enumerate() {
            let k = st.skill.0 as usize;
            let index = match skill_map {
                Some(map) => map.get(k).copied(),
                None => Some(k),
            };
            let Some(skill) = index.and_then(|i| program.skills.get(i).map(|s| (i, s))) else {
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
            let n_genes: usize = skill.params.iter().map(|p| p.kind.n_genes()).sum();
            if st.genes.len() != n_genes {
                return Err(format!(
                    "state `{name}`: skill `{}` takes {n_genes} genes, the state has {}",
                    skill.name,
                    st.genes.len()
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
            // Genes → values: one run of genes per parameter, in order.
            let width = skill
                .params
                .iter()
                .map(|p| match p.kind {
                    ParamKind::Real { len, .. } => (p.offset + len) as usize,
                    ParamKind::Ctrnn { .. } => 0,
                })
                .max()
                .unwrap_or(0);
            let mut values = vec![0.0; width];
            let mut nets = Vec::with_capacity(skill.params.len());
            let mut g = 0usize;
            for param in &skill.params {
                let n = param.kind.n_genes();
                let genes = &st.genes[g..g + n];
                g += n;
                match param.kind {
                    ParamKind::Real { lo, hi, .. } => {
                        let o = param.offset as usize;
                        for (v, gene) in values[o..o + n].iter_mut().zip(genes) {
                            *v = lo + gene * (hi - lo);
                        }
                        nets.push(None);
                    }
                    ParamKind::Ctrnn {
                        inputs,
                        outputs,
                        hidden,
                        lo,
                        hi,
                    } => {
                        let net = Ctrnn::from_genes(
                            inputs as usize,
                            outputs as usize,
                            hidden as usize,
                            lo,
                            hi,
                            genes,
                        );
                        nets.push(net);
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
            let automaton = match skill.body {
                SkillImpl::Automaton(i) if (i as usize) < program.automata.len() => Some(i),
                SkillImpl::Automaton(i) => {
                    return Err(format!(
                        "state `{name}`: skill `{}` is automaton {i}, which does not exist",
                        skill.name
                    ))
                }
                SkillImpl::Body(_) => None,
            };
            self.states.push(PreparedState {
                skill: index,
                values,
                nets,
                dispatch,
                automaton,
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
        program: &Program,
        rng: &mut Rng,
        scratch: &mut Scratch,
        mut trace: Option<&mut Trace>,
    ) -> TrialResult {
        scratch.reset(program);
        if let Some(t) = trace.as_deref_mut() {
            *t = Trace::default();
        }
        if let Some(f) = &self.invalid {
            return self.finish(Ending::Fault, 0, 0.0, Some(f.clone()), trace);
        }
        if let Err(f) = Interp::new(program, scratch, rng).draw_world() {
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
        let mut run = Run {
            transitions: 0,
            limit: self.options.limit,
            trace,
            before: Vec::new(),
        };
        let (ending, fault) =
            match self.run_states(program, &self.library, rng, scratch, &mut run, "", 0) {
                End::Exit(i) => (Ending::Exit(i), None),
                End::Timeout => (Ending::Timeout, None),
                End::Fault(f) => (Ending::Fault, f),
            };
        let Run {
            transitions, trace, ..
        } = run;
        let ending_id = match ending {
            Ending::Exit(i) => self
                .exit_ids
                .get(i as usize)
                .copied()
                .unwrap_or(OutcomeId(u32::MAX)),
            Ending::Timeout => self.timeout_id,
            Ending::Fault => self.fault_id,
        };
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
            Some(r) => match program.rewards.get(r) {
                None => (
                    Ending::Fault,
                    0.0,
                    fault.or_else(|| Some(internal("reward index out of range"))),
                ),
                Some(rw) => {
                    match Interp::new(program, scratch, rng).reward(rw, ending_id, transitions) {
                        Ok(v) => (ending, v, fault),
                        // The first fault is the one to report.
                        Err(f) => (Ending::Fault, 0.0, fault.or(Some(f))),
                    }
                }
            },
        };
        self.finish(ending, transitions, reward, fault, trace)
    }

    /// Runs this automaton from its start state until it ends; nested
    /// automata run through `lib` at `depth + 1`. `prefix` names the states
    /// of the enclosing automata in the trace (`Explorer_3/`).
    #[allow(clippy::too_many_arguments)]
    fn run_states(
        &self,
        program: &Program,
        lib: &[PreparedFsa],
        rng: &mut Rng,
        scratch: &mut Scratch,
        run: &mut Run<'_>,
        prefix: &str,
        depth: usize,
    ) -> End {
        let entered = run.transitions;
        let mut cur = self.start;
        loop {
            if run.transitions >= run.limit || run.transitions - entered >= self.entry_limit {
                return End::Timeout;
            }
            let Some(st) = self.states.get(cur) else {
                return End::Fault(Some(internal("state index out of range")));
            };
            let Some(skill) = program.skills.get(st.skill) else {
                return End::Fault(Some(internal("skill index out of range")));
            };
            let outcome = match st.automaton {
                Some(i) => {
                    // Acyclic nesting is never deeper than the number of automata.
                    let Some(inner) = lib.get(i as usize).filter(|_| depth < lib.len()) else {
                        return End::Fault(Some(internal("automata nest in a cycle")));
                    };
                    if let Some(f) = &inner.invalid {
                        return End::Fault(Some(f.clone()));
                    }
                    let inner_prefix = if run.trace.is_some() {
                        format!(
                            "{prefix}{}/",
                            self.names.get(cur).map_or("?", |s| s.as_str())
                        )
                    } else {
                        String::new()
                    };
                    match inner.run_states(
                        program,
                        lib,
                        rng,
                        scratch,
                        run,
                        &inner_prefix,
                        depth + 1,
                    ) {
                        End::Exit(k) => match inner.exit_ids.get(k as usize) {
                            Some(o) => *o,
                            None => return End::Fault(Some(internal("exit index out of range"))),
                        },
                        other => return other,
                    }
                }
                None => {
                    if run.trace.is_some() {
                        run.before.clear();
                        run.before.extend_from_slice(&scratch.world);
                    }
                    let params = StateParams {
                        values: &st.values,
                        nets: &st.nets,
                    };
                    let r = Interp::new(program, scratch, rng)
                        .with_params(params)
                        .run_skill(skill);
                    run.transitions += 1;
                    if let Some(t) = run.trace.as_deref_mut() {
                        // The outcome's name is built only when tracing.
                        let outcome = self.outcome_name(program, r.as_ref().ok().copied());
                        let mut step = self.trace_step(
                            program,
                            scratch,
                            &run.before,
                            cur,
                            run.transitions,
                            &skill.name,
                            outcome,
                        );
                        if !prefix.is_empty() {
                            step.state_name = format!("{prefix}{}", step.state_name);
                        }
                        t.steps.push(step);
                    }
                    match r {
                        Ok(o) => o,
                        Err(f) => return End::Fault(Some(f)),
                    }
                }
            };
            match st.dispatch.iter().find(|(id, _)| *id == outcome.0) {
                Some((_, Step::Goto(i))) => cur = *i as usize,
                Some((_, Step::Exit(i))) => return End::Exit(*i),
                Some((_, Step::Broken(k))) => {
                    return End::Fault(self.broken.get(*k as usize).cloned())
                }
                None => {
                    return End::Fault(Some(Fault::new(
                        Code::MalformedIr,
                        skill.span,
                        format!(
                            "internal error: skill `{}` returned `{}`, which it does not declare",
                            skill.name,
                            self.outcome_name(program, Some(outcome))
                        ),
                    )))
                }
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

    #[allow(clippy::too_many_arguments)]
    fn trace_step(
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

/// Prepares and runs one trial with fresh buffers (`fsac run`; the search
/// reuses a `PreparedFsa` and a per-thread `Scratch` instead).
pub fn run_trial(
    program: &Program,
    fsa: &Fsa,
    options: RunOptions,
    rng: &mut Rng,
    trace: Option<&mut Trace>,
) -> TrialResult {
    let prepared = PreparedFsa::new(program, fsa, options);
    prepared.run_trial(program, rng, &mut Scratch::new(), trace)
}

/// Runs `trials` trials in parallel, trial `t` on the stream
/// `rng::stream(seed, &[tag::TEST, t])` (the held-out tests of `fsac eval`),
/// and summarises them in trial order: the same result for any thread count.
pub fn evaluate(program: &Program, prepared: &PreparedFsa, trials: u32, seed: u64) -> EvalStats {
    use rayon::prelude::*;
    let results: Vec<TrialResult> = (0..trials)
        .into_par_iter()
        .map_init(Scratch::new, |scratch, t| {
            let mut rng = crate::rng::stream(seed, &[crate::evolve::tag::TEST, u64::from(t)]);
            prepared.run_trial(program, &mut rng, scratch, None)
        })
        .collect();
    let mut stats = StatsBuilder::new(prepared.exits());
    for r in &results {
        stats.add(&r.outcome, r.fault.as_ref());
    }
    stats.finish()
}

fn field(buf: &[f64], offset: u32, width: u32) -> Vec<f64> {
    let (o, w) = (offset as usize, width as usize);
    buf.get(o..o + w).map_or_else(Vec::new, <[f64]>::to_vec)
}

fn internal(what: &str) -> Fault {
    Fault::new(
        Code::MalformedIr,
        Span::DETACHED,
        format!("internal error: {what}"),
    )
}
