//! Binding an automaton to a program: [`PreparedFsa`], everything about an
//! `Fsa` that does not change from trial to trial (gene → parameter values
//! in units, network matrices, outcome dispatch, which exits are broken),
//! computed once. It binds and never runs: `trial` steps a bound automaton.
//!
//! A wired outcome k of a state follows `next[k]`; `Target::Exit(i)` ends
//! with exit `fsa.exits[i]`; an exit outcome of the skill ends with the exit
//! of the same name, or, when the automaton has no exit of that name, is a
//! broken exit (a fault).

use super::ctrnn::Ctrnn;
use super::runtime::{Fault, StateParams};
use crate::check::ir::{OutcomeId, Program};
use crate::diag::Code;
use crate::evolve::Ending;
use crate::fsa::ParamKind;
use crate::fsa::{Fsa, Target};
use crate::source::Span;

/// Automata run by automata, at most this deep (the checker rejects cycles and deeper nesting).
pub use crate::check::limits::MAX_NESTING;

/// How a trial is run, independent of the automaton.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// Transition limit L: at most L skill executions per trial.
    pub limit: u32,
    /// Index into `Program::rewards`. `None`: 1.0 when the trial ends with
    /// the exit named `success`, else 0.0.
    pub reward: Option<usize>,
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
    #[inline]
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
    /// Indices into `exits` of those that count as success.
    success_exits: Vec<u32>,
    timeout_id: OutcomeId,
    fault_id: OutcomeId,
    broken: Vec<Fault>,
    /// Set when the automaton does not fit the program: every trial faults.
    pub(super) invalid: Option<Fault>,
    name: String,
}

impl PreparedFsa {
    /// Binds `fsa` to the program: `SkillId(k)` is `program.skills[k]` and the
    /// endings are `fsa.exits` (`Executable::prepare`).
    pub(super) fn bind(program: &Program, fsa: &Fsa, options: RunOptions) -> PreparedFsa {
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
            success_exits: exits
                .iter()
                .position(|e| e == "success")
                .map(|i| i as u32)
                .into_iter()
                .collect(),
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

    /// State `i`'s name (`?` when there is none).
    pub fn state_name(&self, i: usize) -> &str {
        self.names.get(i).map_or("?", String::as_str)
    }

    /// Whether `ending` is an exit that counts as success, which scores 1.0
    /// when there is no reward.
    #[inline]
    pub(super) fn is_success(&self, ending: Ending) -> bool {
        matches!(ending, Ending::Exit(i) if self.success_exits.contains(&i))
    }

    /// Makes the exits named `names` those that count as success (none
    /// given: the exit named `success`, as bound).
    pub(super) fn with_success(mut self, names: &[String]) -> PreparedFsa {
        if !names.is_empty() {
            self.success_exits = (0..self.exits.len() as u32)
                .filter(|&i| names.contains(&self.exits[i as usize]))
                .collect();
        }
        self
    }

    /// State `i` as `fsac serve --pure` runs its skill (`src/bridge/pure.rs`):
    /// its name, its skill, and its parameters.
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

    /// Where outcome `o` of state `i` leads; `None` when the state does not
    /// exist or does not dispatch `o`.
    #[inline]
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
    #[inline]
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

    #[inline]
    pub fn options(&self) -> RunOptions {
        self.options
    }

    /// Why the automaton cannot run on the program, if it cannot.
    #[inline]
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

    /// Where outcome `r` of state `cur` leads: the next state, or how this
    /// run of the automaton ends.
    #[inline]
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
    #[inline]
    pub(super) fn exit_outcome(&self, e: u32) -> OutcomeId {
        self.exit_ids
            .get(e as usize)
            .copied()
            .unwrap_or(OutcomeId(u32::MAX))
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
