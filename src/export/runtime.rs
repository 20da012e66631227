//! What the robot-runtime exporters (`smach`, `bt`, `scxml`, `yasmin`) see
//! of a program: its automata and, per skill, whether the robot runs it,
//! fsac does (a pure skill) or it is an automaton; plus each state's
//! parameter values in units. The CLI builds it from the skill table, in
//! `fsa`-level types, so `export` still depends on `fsa` only.

use crate::fsa::emit::state_name;
use crate::fsa::{Fsa, SkillSig, Target};

/// Who runs a skill.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Robot,
    Pure,
    /// An automaton: index into `Export::automata`.
    Automaton(usize),
}

/// One skill, by `SkillId`.
#[derive(Clone, Debug)]
pub struct Skill {
    pub sig: SkillSig,
    pub kind: Kind,
    /// Slots it reads and writes (an automaton: those of its states), with types.
    pub reads: Vec<(String, String)>,
    pub writes: Vec<(String, String)>,
}

/// One automaton with its transition limit and, per state, its parameters in units.
#[derive(Clone, Debug)]
pub struct Automaton<'a> {
    pub fsa: &'a Fsa,
    pub limit: Option<u32>,
    /// `params[state]`: (parameter, values in units).
    pub params: Vec<Vec<(String, Vec<f64>)>>,
}

/// A program to export: `automata[top]` is the one exported, the others
/// are those it runs as skills.
#[derive(Clone, Debug)]
pub struct Export<'a> {
    pub skills: Vec<Skill>,
    pub automata: Vec<Automaton<'a>>,
    pub top: usize,
    /// The spec file, for the header and for `fsac serve --pure`.
    pub source: String,
    /// Every slot, with its type, for the data model.
    pub slots: Vec<(String, String)>,
}

/// A construct a target cannot express: the CLI reports it (E0800).
#[derive(Clone, Debug, PartialEq)]
pub struct Unexpressible {
    pub automaton: String,
    pub state: String,
    pub construct: String,
    pub help: String,
}

impl Export<'_> {
    pub fn skill(&self, fsa: &Fsa, state: usize) -> &Skill {
        &self.skills[fsa.states[state].skill.0 as usize]
    }

    pub fn sigs(&self) -> Vec<SkillSig> {
        self.skills.iter().map(|s| s.sig.clone()).collect()
    }

    pub fn state_name(&self, fsa: &Fsa, state: usize) -> String {
        state_name(fsa, state, &self.sigs())
    }

    /// The automata reachable from the top one, the top one first, each once.
    pub fn order(&self) -> Vec<usize> {
        let mut out = vec![self.top];
        let mut i = 0;
        while i < out.len() {
            let a = self.automata[out[i]].fsa;
            for st in &a.states {
                if let Kind::Automaton(k) = self.skills[st.skill.0 as usize].kind {
                    if !out.contains(&k) {
                        out.push(k);
                    }
                }
            }
            i += 1;
        }
        out
    }

    /// Every (outcome, target) of a state: wired outcomes to states or
    /// exits, then the skill's exit outcomes; a target is `Ok(state)` or
    /// `Err(exit name)`.
    pub fn edges(&self, fsa: &Fsa, state: usize) -> Vec<(String, Result<usize, String>)> {
        let st = &fsa.states[state];
        let sig = &self.skill(fsa, state).sig;
        let mut out = Vec::new();
        for (o, t) in sig.wired.iter().zip(&st.next) {
            let to = match *t {
                Target::State(i) => Ok(i as usize),
                Target::Exit(e) => Err(fsa.exits.get(e as usize).cloned().unwrap_or_default()),
            };
            out.push((o.clone(), to));
        }
        for e in &sig.exits {
            out.push((e.clone(), Err(e.clone())));
        }
        out
    }
}

/// Escapes text for an XML attribute.
/// The XML declaration and the comment naming the automaton and its source
/// that every XML export opens with.
pub fn xml_prologue(ex: &Export<'_>) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!-- Automaton {} of {}, exported by fsac (docs/export.md). -->\n",
        xml(&ex.automata[ex.top].fsa.name),
        xml(&ex.source)
    )
}

pub fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A Python string literal (JSON's escaping is valid Python).
pub fn py(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

/// Numbers as Python/JSON literals.
pub fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:?}")
    } else {
        "None".into()
    }
}
