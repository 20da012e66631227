//! One view of an automaton for everything that shows or compares it (the
//! emitter, drawings, exports, `eval --states`, the diff, hover): states by
//! name with their skill's name, edges by outcome name, parameters by name
//! with their kind, their value in its type and their numbers in units.
//! The one reading of `State::values`.

use super::model::state_name;
use super::model::{Fsa, SkillSig, Target};
use super::param::{ParamKind, Value};

/// An automaton by names, in the model's state order.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    pub name: String,
    pub exits: Vec<String>,
    /// Index into `states`.
    pub start: usize,
    pub states: Vec<StateView>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct StateView {
    /// As its file writes it (`RobotMove_88`, or its hand-written name).
    pub name: String,
    pub skill: String,
    /// One (outcome, where it leads) per wired outcome, in the skill's
    /// order (`State::next[k]`).
    pub edges: Vec<(String, To)>,
    /// The skill's exit outcomes that end this automaton (with the exit of
    /// the same name), in the skill's order.
    pub ends: Vec<String>,
    /// In declaration order.
    pub params: Vec<Param>,
}

/// Where a wired outcome leads.
#[derive(Clone, Debug, PartialEq)]
pub enum To {
    /// Index into [`View::states`].
    State(usize),
    /// The automaton ends with this exit.
    Exit(String),
}

/// One parameter of a state.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    pub kind: ParamKind,
    /// In its declared type (an `int` whole, a choice by name).
    pub value: Value,
    /// Its run of `State::values`: the numbers in units (a choice its
    /// variant's index), for comparing bit for bit.
    pub units: Vec<f64>,
}

impl View {
    /// `fsa` by names; `skills` is the skill table's signatures, by `SkillId`.
    /// A skill or an outcome the table lacks reads as `?`.
    pub fn new(fsa: &Fsa, skills: &[SkillSig]) -> View {
        let states = fsa
            .states
            .iter()
            .enumerate()
            .map(|(i, st)| {
                let sig = skills.get(st.skill.0 as usize);
                let edges = st
                    .next
                    .iter()
                    .enumerate()
                    .map(|(k, t)| {
                        let outcome = sig
                            .and_then(|s| s.wired.get(k))
                            .map_or_else(|| "?".to_string(), Clone::clone);
                        let to = match *t {
                            Target::State(s) => To::State(s as usize),
                            Target::Exit(e) => To::Exit(
                                fsa.exits
                                    .get(e as usize)
                                    .map_or_else(|| "?".to_string(), Clone::clone),
                            ),
                        };
                        (outcome, to)
                    })
                    .collect();
                StateView {
                    name: match (&st.name, sig) {
                        (None, None) => format!("?_{}", st.number),
                        _ => state_name(fsa, i, skills),
                    },
                    skill: sig.map_or_else(|| "?".to_string(), |s| s.name.clone()),
                    edges,
                    ends: sig
                        .map(|s| {
                            s.exits
                                .iter()
                                .filter(|e| fsa.exits.contains(e))
                                .cloned()
                                .collect()
                        })
                        .unwrap_or_default(),
                    params: sig.map(|s| params(s, &st.values)).unwrap_or_default(),
                }
            })
            .collect();
        View {
            name: fsa.name.clone(),
            exits: fsa.exits.clone(),
            start: fsa.start as usize,
            states,
        }
    }

    /// Where `to` leads, as a transition prints it: a state's name, or `exit NAME`.
    pub fn to_name(&self, to: &To) -> String {
        to_name(&self.states, to)
    }
}

/// Where `to` leads among `states`: a state's name, or `exit NAME`.
pub fn to_name(states: &[StateView], to: &To) -> String {
    match to {
        To::State(s) => states
            .get(*s)
            .map_or_else(|| "?".to_string(), |s| s.name.clone()),
        To::Exit(e) => format!("exit {e}"),
    }
}

/// A state's parameters from its values: each kind takes its run in
/// declaration order.
fn params(sig: &SkillSig, values: &[f64]) -> Vec<Param> {
    let mut at = 0;
    sig.params
        .iter()
        .map(|(name, kind)| {
            let n = kind.n_genes();
            let units = values[at.min(values.len())..(at + n).min(values.len())].to_vec();
            at += n;
            Param::new(name, kind, units)
        })
        .collect()
}

impl Param {
    /// A parameter of kind `kind` whose run of values is `units`.
    pub fn new(name: &str, kind: &ParamKind, units: Vec<f64>) -> Param {
        Param {
            name: name.to_string(),
            kind: kind.clone(),
            value: kind.value(&units),
            units,
        }
    }
}
