//! The automaton model: states (a skill and its genes), transitions per wired outcome, exits.
//!
//! This is what evolution produces, the executor runs and the exporters draw.
//! It refers to skills by `SkillId`, an index into the program's skill table,
//! and never to syntax.

use serde::{Deserialize, Serialize};

/// Index of a skill in the skill table (and in the program's skills): the
/// one meaning of a `SkillId` everywhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct SkillId(pub u32);

/// A skill as automata see it: what states of it hold (genes per parameter)
/// and where they can lead (outcomes). The search, the emitter and the
/// drawings all use this one description.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SkillSig {
    /// Its row in the skill table.
    pub id: SkillId,
    pub name: String,
    /// Parameter names and their gene counts, in declaration order.
    pub params: Vec<(String, usize)>,
    /// Outcomes that lead to another state, in declaration order (`State::next[k]`).
    pub wired: Vec<String>,
    /// Outcomes that end the automaton with the exit of the same name.
    pub exits: Vec<String>,
}

impl SkillSig {
    /// Genes of a state of this skill (each in [0, 1]).
    pub fn n_genes(&self) -> usize {
        self.params.iter().map(|(_, n)| n).sum()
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

/// One state: a skill instance with its parameter genes and one target per wired outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// The stable number printed in the state's name (`RobotMove_88`); it stays
    /// the same for the state's whole life under evolution.
    pub number: u32,
    pub skill: SkillId,
    /// Genes in [0, 1], as many as the skill's gene count; mapped onto the
    /// declared parameter ranges when the skill runs.
    pub genes: Vec<f64>,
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
