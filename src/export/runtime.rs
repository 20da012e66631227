//! What the robot-runtime exporters (`smach`, `bt`, `scxml`, `yasmin`) see
//! of a program: its automata and, per skill, whether the robot runs it,
//! fsac does (a pure skill) or it is an automaton; plus each state's
//! parameter values in units. The CLI builds it from the skill table, in
//! `fsa`-level types, so `export` still depends on `fsa` only.

use crate::fsa::model::state_name;
use crate::fsa::param::Value;
use crate::fsa::view::View;
use crate::fsa::{Fsa, SkillSig, Target};
use std::fmt::Write;

/// The most states an export that writes nested automata inline (SCXML,
/// YASMIN) writes.
pub const MAX_INLINED: u64 = 100_000;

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
    /// The automaton by names: `view.states[state].params` are its
    /// parameters in units and in their declared types (an `int` stays
    /// whole, a `bool` a truth value, an enum a name).
    pub view: View,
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

    /// How many states automaton `a` has once every nested automaton is
    /// written out inline, one copy per state that runs it (SCXML, YASMIN):
    /// each nesting level multiplies, so this saturates rather than overflows.
    pub fn inlined_states(&self, a: usize) -> u64 {
        let mut memo = vec![None; self.automata.len()];
        self.inlined(a, &mut memo, 0)
    }

    fn inlined(&self, a: usize, memo: &mut Vec<Option<u64>>, depth: u32) -> u64 {
        if let Some(n) = memo[a] {
            return n;
        }
        // The checker refuses recursion; a cycle here would be a bug, not a hang.
        if depth as usize > self.automata.len() {
            return u64::MAX;
        }
        let mut n: u64 = 0;
        for st in &self.automata[a].fsa.states {
            let inner = match self.skills[st.skill.0 as usize].kind {
                Kind::Automaton(k) => self.inlined(k, memo, depth + 1),
                _ => 0,
            };
            n = n.saturating_add(1).saturating_add(inner);
        }
        memo[a] = Some(n);
        n
    }

    /// E0800 when the top automaton, written out inline, would exceed
    /// [`MAX_INLINED`] states (a few nested automata run from many states
    /// would otherwise make a file of billions of states).
    pub fn check_inlined(&self, target: &str) -> Result<(), Unexpressible> {
        let n = self.inlined_states(self.top);
        if n <= MAX_INLINED {
            return Ok(());
        }
        let fsa = self.automata[self.top].fsa;
        Err(Unexpressible {
            automaton: fsa.name.clone(),
            state: self.state_name(fsa, fsa.start as usize),
            construct: format!(
                "{} states once its nested automata are written out inline, more than the {MAX_INLINED} a {target} file holds",
                if n == u64::MAX { "too many".to_string() } else { n.to_string() }
            ),
            help: "run fewer copies of the nested automata, or export to smach or bt, which define each automaton once".into(),
        })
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

/// The XML declaration and the comment naming the automaton and its source
/// that every XML export opens with.
pub fn xml_prologue(ex: &Export<'_>) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!-- Automaton {} of {}, exported by fsac (docs/export.md). -->\n",
        xml_comment(&ex.automata[ex.top].fsa.name),
        xml_comment(&ex.source)
    )
}

/// Whether XML 1.0 can carry `c` at all (its `Char` production): not even a
/// character reference may name a control character but tab and newlines.
fn xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..)
}

/// Escapes text for an XML attribute or element text. A character XML
/// cannot carry (a control character in a file name) is written `\u{1b}`.
pub fn xml(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // Attribute values normalise raw whitespace to spaces: keep it.
            '\t' | '\n' | '\r' => {
                let _ = write!(out, "&#{};", c as u32);
            }
            c if !xml_char(c) => {
                let _ = write!(out, "\\u{{{:x}}}", c as u32);
            }
            c => out.push(c),
        }
    }
    out
}

/// Text for inside an XML comment, where nothing is escaped: no `--`, no
/// final `-`, no character XML cannot carry (each such `-` or character is
/// written `\u{2d}`, `\u{1b}`).
pub fn xml_comment(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let chars: Vec<char> = s.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        let dash = c == '-' && (out.ends_with('-') || i + 1 == chars.len());
        if dash || !xml_char(c) || c == '\r' {
            let _ = write!(out, "\\u{{{:x}}}", c as u32);
        } else {
            out.push(c);
        }
    }
    out
}

/// A Python string literal whose value is `s` (also a JSON string): quotes
/// and backslashes escaped, and every character an editor or a terminal
/// might not show as itself (C0 and C1 controls, DEL, U+2028/2029, U+FEFF)
/// as `\uXXXX`. A Rust string holds no lone surrogate.
pub fn py(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c < ' '
                || ('\u{7f}'..='\u{9f}').contains(&c)
                || matches!(c, '\u{2028}' | '\u{2029}' | '\u{feff}') =>
            {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Numbers as Python/JSON literals.
pub fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:?}")
    } else {
        "None".into()
    }
}

/// A parameter value as a Python literal of its declared type: `2`,
/// `True`, `"left"`, `[0.5, 1.0]`.
pub fn py_value(v: &Value) -> String {
    match v {
        Value::Real(x) => num(*x),
        Value::Reals(xs) => format!(
            "[{}]",
            xs.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
        ),
        Value::Int(i) => i.to_string(),
        Value::Bool(b) => if *b { "True" } else { "False" }.into(),
        Value::Choice(name) => py(name),
    }
}
