//! The automaton model: states (a skill and its parameter values in units), transitions per wired outcome, exits.
//!
//! This is what evolution produces, the executor runs and the exporters draw.
//! It refers to skills by `SkillId`, an index into the program's skill table,
//! and never to syntax.

use super::param::ParamKind;
use serde::{Deserialize, Serialize};

/// Index of a skill in the skill table (and in the program's skills): the
/// one meaning of a `SkillId` everywhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct SkillId(pub u32);

/// A skill as automata see it: what states of it hold (values per parameter)
/// and where they can lead (outcomes). The search, the emitter and the
/// drawings all use this one description.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkillSig {
    /// Its row in the skill table.
    pub id: SkillId,
    pub name: String,
    /// Parameter names and their kinds, in declaration order.
    pub params: Vec<(String, ParamKind)>,
    /// Outcomes that lead to another state, in declaration order (`State::next[k]`).
    pub wired: Vec<String>,
    /// Outcomes that end the automaton with the exit of the same name.
    pub exits: Vec<String>,
}

impl SkillSig {
    /// Genes (and values) of a state of this skill.
    pub fn n_genes(&self) -> usize {
        self.params.iter().map(|(_, k)| k.n_genes()).sum()
    }

    /// Genes → values for a whole state (each parameter's run mapped by its kind).
    pub fn decode(&self, genes: &[f64]) -> Vec<f64> {
        self.map_runs(genes, ParamKind::decode)
    }

    /// Values → genes for a whole state (see [`ParamKind::encode`]).
    pub fn encode(&self, values: &[f64]) -> Vec<f64> {
        self.map_runs(values, ParamKind::encode)
    }

    fn map_runs(&self, xs: &[f64], f: fn(&ParamKind, &[f64]) -> Vec<f64>) -> Vec<f64> {
        let mut out = Vec::with_capacity(xs.len());
        let mut at = 0;
        for (_, kind) in &self.params {
            let n = kind.n_genes();
            out.extend(f(kind, &xs[at.min(xs.len())..(at + n).min(xs.len())]));
            at += n;
        }
        out
    }
}

/// Where a wired outcome leads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Target {
    /// Index into `Fsa::states`.
    State(u32),
    /// Index into `Fsa::exits`: the automaton ends with that outcome.
    Exit(u32),
}

/// One state: a skill instance with its parameter values and one target per wired outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// The stable number printed in the state's name (`RobotMove_88`); it stays
    /// the same for the state's whole life under evolution.
    pub number: u32,
    pub skill: SkillId,
    /// Parameter values in declared units, one per gene of the skill, in
    /// parameter order (an int its integer, a bool 0 or 1, a choice its
    /// variant's index); read them through [`super::view::View`]. The
    /// search maps genes to these once ([`SkillSig::decode`]); the simulation
    /// runs them as they are.
    pub values: Vec<f64>,
    /// `next[k]` is the target of the skill's k-th wired outcome (table order).
    pub next: Vec<Target>,
    /// The state's name when it came from a hand-written automaton whose names
    /// do not follow `Skill_N`; `None` prints as `{skill}_{number}`.
    pub name: Option<String>,
}

/// An automaton ready to run: states, start, and its exit outcomes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fsa {
    pub name: String,
    /// The automaton's exit outcomes, by name; `Target::Exit(i)` names `exits[i]`.
    /// An exit outcome of a skill ends the automaton with the exit of the same name.
    pub exits: Vec<String>,
    /// Index into `states`.
    pub start: u32,
    pub states: Vec<State>,
}

/// The name a state is written with.
pub fn state_name(fsa: &Fsa, state_idx: usize, skills: &[SkillSig]) -> String {
    let state = &fsa.states[state_idx];
    match &state.name {
        Some(name) => name.clone(),
        None => format!("{}_{}", skills[state.skill.0 as usize].name, state.number),
    }
}
