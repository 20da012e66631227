//! A property as the prover sees it: atoms by index, the formula over them,
//! and the direct finite-trace semantics (the oracle the DFA is tested against).

use crate::fsa::SkillId;

/// A comparison of the step number with a constant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cmp {
    Lt,
    Le,
    Eq,
    Ne,
    Ge,
    Gt,
}

impl Cmp {
    pub fn holds(self, a: u32, b: u32) -> bool {
        match self {
            Cmp::Lt => a < b,
            Cmp::Le => a <= b,
            Cmp::Eq => a == b,
            Cmp::Ne => a != b,
            Cmp::Ge => a >= b,
            Cmp::Gt => a > b,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Cmp::Lt => "<",
            Cmp::Le => "<=",
            Cmp::Eq => "==",
            Cmp::Ne => "!=",
            Cmp::Ge => ">=",
            Cmp::Gt => ">",
        }
    }
}

/// What one position of a trace (one skill execution, at any depth) can say.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Atom {
    /// The skill runs at this step (an automaton used as a skill: the step
    /// that enters it).
    Runs(SkillId),
    /// The skill returned this outcome at this step (an automaton used as a
    /// skill: it exited with it, at the step of its last state).
    Outcome(SkillId, String),
    /// The state entered at this step: `automaton` `None` is the automaton
    /// the property is proved on, `Some(a)` the automaton of skill `a` when
    /// it runs nested (at any depth).
    State {
        automaton: Option<SkillId>,
        state: u32,
    },
    /// The trace ends after this step with the top automaton's exit of this name.
    Exit(String),
    /// The trace ends after this step at a transition limit.
    Timeout,
    /// The step's number (1-based) compared with a constant.
    Step(Cmp, u32),
    /// A `bool` expression over the world after the step's skill ran: the
    /// program's monitor expression of this index (`check::ir::Program::
    /// rewards`). The abstraction cannot decide it: a property with one is
    /// monitored on trials (`sim::monitor`), never proved.
    World(u32),
}

impl Property {
    /// Whether a world atom makes this property one to monitor, not prove.
    pub fn is_monitored(&self) -> bool {
        self.atoms.iter().any(|a| matches!(a, Atom::World(_)))
    }
}

/// An LTLf formula; `Atom(i)` is `Property::atoms[i]`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Ltl {
    True,
    False,
    Atom(usize),
    Not(Box<Ltl>),
    And(Box<Ltl>, Box<Ltl>),
    Or(Box<Ltl>, Box<Ltl>),
    Implies(Box<Ltl>, Box<Ltl>),
    /// Strong next: there is a next step, and it satisfies the operand.
    Next(Box<Ltl>),
    /// Weak next: there is no next step, or it satisfies the operand.
    WeakNext(Box<Ltl>),
    Always(Box<Ltl>),
    Eventually(Box<Ltl>),
    /// `a until b`: b holds at some step from here, a at every step before it.
    Until(Box<Ltl>, Box<Ltl>),
    /// `a before b`: b does not hold before the first step where a holds
    /// (`!b W a`; b may never hold at all).
    Before(Box<Ltl>, Box<Ltl>),
    /// `within N a`: a holds at one of the N steps from here (that exist).
    Within(u32, Box<Ltl>),
}

impl Ltl {
    /// The formula's size: its operators and atoms.
    pub fn size(&self) -> usize {
        match self {
            Ltl::True | Ltl::False | Ltl::Atom(_) => 1,
            Ltl::Not(a)
            | Ltl::Next(a)
            | Ltl::WeakNext(a)
            | Ltl::Always(a)
            | Ltl::Eventually(a)
            | Ltl::Within(_, a) => 1 + a.size(),
            Ltl::And(a, b)
            | Ltl::Or(a, b)
            | Ltl::Implies(a, b)
            | Ltl::Until(a, b)
            | Ltl::Before(a, b) => 1 + a.size() + b.size(),
        }
    }

    /// Whether the trace `trace` (one bit set of atoms per step, `trace[i]
    /// >> k & 1` for atom k) satisfies the formula from step `i`: the
    /// textbook semantics, written directly (exponential in nesting; for
    /// tests). `i` must be below `trace.len()`.
    pub fn holds(&self, trace: &[u32], i: usize) -> bool {
        let n = trace.len();
        match self {
            Ltl::True => true,
            Ltl::False => false,
            Ltl::Atom(k) => trace[i] >> k & 1 == 1,
            Ltl::Not(a) => !a.holds(trace, i),
            Ltl::And(a, b) => a.holds(trace, i) && b.holds(trace, i),
            Ltl::Or(a, b) => a.holds(trace, i) || b.holds(trace, i),
            Ltl::Implies(a, b) => !a.holds(trace, i) || b.holds(trace, i),
            Ltl::Next(a) => i + 1 < n && a.holds(trace, i + 1),
            Ltl::WeakNext(a) => i + 1 >= n || a.holds(trace, i + 1),
            Ltl::Always(a) => (i..n).all(|j| a.holds(trace, j)),
            Ltl::Eventually(a) => (i..n).any(|j| a.holds(trace, j)),
            Ltl::Until(a, b) => {
                (i..n).any(|j| b.holds(trace, j) && (i..j).all(|m| a.holds(trace, m)))
            }
            Ltl::Before(a, b) => {
                // No b at a step before the first a (b at that step itself is allowed).
                let first = (i..n).find(|&j| a.holds(trace, j)).unwrap_or(n);
                (i..first).all(|j| !b.holds(trace, j))
            }
            Ltl::Within(k, a) => (i..n.min(i + *k as usize)).any(|j| a.holds(trace, j)),
        }
    }
}

/// A resolved property: its atoms and its formula over them.
#[derive(Clone, Debug, PartialEq)]
pub struct Property {
    pub name: String,
    pub atoms: Vec<Atom>,
    pub formula: Ltl,
}
