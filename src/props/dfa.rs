//! LTLf to a minimal DFA over the atoms' valuations, by progression.
//!
//! The formula is put in negation normal form and its nodes interned. A DFA
//! state is what the rest of the trace must satisfy: a disjunction of
//! clauses, each a conjunction of obligations "the next step exists and
//! satisfies f" (strong) or "there is no next step, or it satisfies f"
//! (weak). Reading a letter progresses every obligation by one step
//! (`until`, `always` and `within` unroll once); a state accepts the end of
//! the trace when one of its clauses has only weak obligations. Clauses are
//! sorted sets and a disjunction drops clauses another one implies, so equal
//! states compare equal and the construction ends. Moore's refinement then
//! merges equivalent states.
//!
//! Cost: states × 2^atoms progressions, each linear in the formula's size;
//! both are bounded ([`MAX_PROPERTY_ATOMS`], [`MAX_DFA_STATES`]; the
//! checker's `check/limits.rs` lists them with the other limits).

use super::formula::Ltl;
use std::collections::HashMap;

/// The most distinct atoms one property may use: the DFA reads 2^atoms letters.
pub const MAX_PROPERTY_ATOMS: usize = 10;

/// The most states the translation may build before minimising.
pub const MAX_DFA_STATES: usize = 4096;

/// A deterministic automaton over letters `0..1 << atoms` (bit k: atom k holds).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dfa {
    pub atoms: usize,
    /// `next[s << atoms | letter]`.
    pub next: Vec<u32>,
    pub accepting: Vec<bool>,
    /// State 0 is the start (it reads the first step; the empty trace is
    /// never accepted, as LTLf traces are not empty).
    pub start: u32,
}

/// Why a formula was not translated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TranslateError {
    TooManyAtoms(usize),
    TooManyStates,
}

impl Dfa {
    pub fn states(&self) -> usize {
        self.accepting.len()
    }

    #[inline]
    pub fn step(&self, s: u32, letter: u32) -> u32 {
        self.next[((s as usize) << self.atoms) | letter as usize]
    }

    /// Whether the DFA accepts the (non-empty) trace of letters.
    pub fn accepts(&self, trace: &[u32]) -> bool {
        let mut s = self.start;
        for &l in trace {
            s = self.step(s, l);
        }
        !trace.is_empty() && self.accepting[s as usize]
    }

    /// For each state: whether every continuation from it is accepted
    /// (`true`: nothing after it can violate the property) and whether
    /// none is (`false`: it is already violated).
    pub fn settled(&self) -> Vec<Option<bool>> {
        let n = self.states();
        let letters = 1usize << self.atoms;
        // Reachable sets by fixpoint: can reach a rejecting / accepting state.
        let reach = |target: bool| {
            let mut r: Vec<bool> = self.accepting.iter().map(|&a| a == target).collect();
            loop {
                let mut changed = false;
                for s in 0..n {
                    if !r[s] && (0..letters).any(|l| r[self.next[(s << self.atoms) | l] as usize]) {
                        r[s] = true;
                        changed = true;
                    }
                }
                if !changed {
                    return r;
                }
            }
        };
        let can_reject = reach(false);
        let can_accept = reach(true);
        (0..n)
            .map(|s| match (can_accept[s], can_reject[s]) {
                (true, false) => Some(true),
                (false, _) => Some(false),
                _ => None,
            })
            .collect()
    }
}

/// A DFA read one step at a time while a trace is still being made (a
/// monitored property on a running trial): a step's letter is known only
/// once the next step begins or the trace ends (whether the trace ends
/// after it is part of the letter), so the last letter waits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Monitor {
    state: u32,
    pending: Option<u32>,
}

impl Monitor {
    pub fn new(dfa: &Dfa) -> Monitor {
        Monitor {
            state: dfa.start,
            pending: None,
        }
    }

    /// A step's letter (its end bits clear): the previous step, if any, is read.
    #[inline]
    pub fn step(&mut self, dfa: &Dfa, letter: u32) {
        if let Some(l) = self.pending.replace(letter) {
            self.state = dfa.step(self.state, l);
        }
    }

    /// Adds `bits` to the waiting letter (a world atom evaluated later in its step).
    #[inline]
    pub fn or_bits(&mut self, bits: u32) {
        if let Some(l) = &mut self.pending {
            *l |= bits;
        }
    }

    /// Clears `bits` from the waiting letter (re-evaluated atoms).
    #[inline]
    pub fn clear_bits(&mut self, bits: u32) {
        if let Some(l) = &mut self.pending {
            *l &= !bits;
        }
    }

    /// The trace ended: the last letter is read with `end` (the end atoms
    /// that hold) added. Whether the trace satisfies the property; `None`
    /// for an empty trace (no step: LTLf traces are not empty).
    pub fn end(mut self, dfa: &Dfa, end: u32) -> Option<bool> {
        let l = self.pending.take()?;
        self.state = dfa.step(self.state, l | end);
        Some(dfa.accepting[self.state as usize])
    }
}

/// A node of the formula in negation normal form.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Node {
    True,
    False,
    Lit(usize, bool),
    And(u32, u32),
    Or(u32, u32),
    Next(u32),
    WeakNext(u32),
    Until(u32, u32),
    Release(u32, u32),
    /// Within(n, a): a at one of the next n steps that exist (n >= 1).
    Within(u32, u32),
    /// Hold(n, a): a at each of the next n steps that exist (n >= 1).
    Hold(u32, u32),
}

/// An obligation: (node, strong).
type Obl = (u32, bool);
/// A conjunction of obligations, sorted by node, one entry per node.
type Clause = Vec<Obl>;
/// A disjunction of clauses, sorted, none implied by another.
type Dnf = Vec<Clause>;

#[derive(Default)]
struct Nodes {
    nodes: Vec<Node>,
    ids: HashMap<Node, u32>,
}

impl Nodes {
    fn intern(&mut self, n: Node) -> u32 {
        if let Some(&id) = self.ids.get(&n) {
            return id;
        }
        let id = self.nodes.len() as u32;
        self.nodes.push(n.clone());
        self.ids.insert(n, id);
        id
    }

    /// The node of `f` (negated when `!pos`), in negation normal form.
    fn nnf(&mut self, f: &Ltl, pos: bool) -> u32 {
        let n = match f {
            Ltl::True if pos => Node::True,
            Ltl::True => Node::False,
            Ltl::False if pos => Node::False,
            Ltl::False => Node::True,
            Ltl::Atom(k) => Node::Lit(*k, pos),
            Ltl::Not(a) => return self.nnf(a, !pos),
            Ltl::And(a, b) | Ltl::Or(a, b) => {
                let (x, y) = (self.nnf(a, pos), self.nnf(b, pos));
                if matches!(f, Ltl::And(..)) == pos {
                    Node::And(x, y)
                } else {
                    Node::Or(x, y)
                }
            }
            Ltl::Implies(a, b) => {
                // a -> b is !a | b; negated, a & !b.
                let (x, y) = (self.nnf(a, !pos), self.nnf(b, pos));
                if pos {
                    Node::Or(x, y)
                } else {
                    Node::And(self.nnf(a, true), y)
                }
            }
            Ltl::Next(a) if pos => Node::Next(self.nnf(a, true)),
            Ltl::Next(a) => Node::WeakNext(self.nnf(a, false)),
            Ltl::WeakNext(a) if pos => Node::WeakNext(self.nnf(a, true)),
            Ltl::WeakNext(a) => Node::Next(self.nnf(a, false)),
            Ltl::Always(a) => {
                let x = self.nnf(a, pos);
                if pos {
                    Node::Release(self.intern(Node::False), x)
                } else {
                    Node::Until(self.intern(Node::True), x)
                }
            }
            Ltl::Eventually(a) => {
                let x = self.nnf(a, pos);
                if pos {
                    Node::Until(self.intern(Node::True), x)
                } else {
                    Node::Release(self.intern(Node::False), x)
                }
            }
            Ltl::Until(a, b) => {
                let (x, y) = (self.nnf(a, pos), self.nnf(b, pos));
                if pos {
                    Node::Until(x, y)
                } else {
                    // !(a U b) = !a R !b
                    Node::Release(x, y)
                }
            }
            Ltl::Before(a, b) => {
                // a before b = !b W a = a R (a | !b); negated, !a U (!a & b).
                let a_pos = self.nnf(a, pos);
                let nb = self.nnf(b, !pos);
                if pos {
                    let rhs = self.intern(Node::Or(a_pos, nb));
                    Node::Release(a_pos, rhs)
                } else {
                    let rhs = self.intern(Node::And(a_pos, nb));
                    Node::Until(a_pos, rhs)
                }
            }
            Ltl::Within(k, a) => {
                let x = self.nnf(a, pos);
                let k = (*k).max(1);
                if pos {
                    Node::Within(k, x)
                } else {
                    Node::Hold(k, x)
                }
            }
        };
        self.intern(n)
    }
}

fn and(a: &Dnf, b: &Dnf) -> Dnf {
    let mut out = Vec::with_capacity(a.len() * b.len());
    for x in a {
        for y in b {
            out.push(merge(x, y));
        }
    }
    simplify(out)
}

fn or(mut a: Dnf, b: Dnf) -> Dnf {
    a.extend(b);
    simplify(a)
}

/// The conjunction of two clauses: their obligations, strong where either is.
fn merge(x: &Clause, y: &Clause) -> Clause {
    let mut out = Vec::with_capacity(x.len() + y.len());
    let (mut i, mut j) = (0, 0);
    while i < x.len() || j < y.len() {
        match (x.get(i), y.get(j)) {
            (Some(a), Some(b)) if a.0 == b.0 => {
                out.push((a.0, a.1 || b.1));
                i += 1;
                j += 1;
            }
            (Some(a), Some(b)) if a.0 < b.0 => {
                out.push(*a);
                i += 1;
            }
            (Some(_), Some(b)) => {
                out.push(*b);
                j += 1;
            }
            (Some(a), None) => {
                out.push(*a);
                i += 1;
            }
            (None, Some(b)) => {
                out.push(*b);
                j += 1;
            }
            (None, None) => break,
        }
    }
    out
}

/// Whether clause `big` implies clause `small` (each obligation of `small`
/// is in `big`, at least as strong).
fn implies(big: &Clause, small: &Clause) -> bool {
    small
        .iter()
        .all(|(n, s)| big.iter().any(|(m, t)| m == n && (*t || !*s)))
}

fn simplify(mut d: Dnf) -> Dnf {
    d.sort();
    d.dedup();
    let mut keep: Vec<Clause> = Vec::with_capacity(d.len());
    // Shorter clauses first: a clause is dropped when a kept one is implied by it.
    d.sort_by_key(|c| c.len());
    for c in d {
        if !keep.iter().any(|k| implies(&c, k)) {
            keep.push(c);
        }
    }
    keep.sort();
    keep
}

fn truth() -> Dnf {
    vec![Vec::new()]
}

fn obligation(n: u32, strong: bool) -> Dnf {
    vec![vec![(n, strong)]]
}

struct Translator {
    nodes: Nodes,
    /// Progressions already computed: (node, letter).
    memo: HashMap<(u32, u32), Dnf>,
}

impl Translator {
    /// What the rest of the trace must satisfy for `n` to hold at a step reading `letter`.
    fn prog(&mut self, n: u32, letter: u32) -> Dnf {
        if let Some(d) = self.memo.get(&(n, letter)) {
            return d.clone();
        }
        let d = match self.nodes.nodes[n as usize].clone() {
            Node::True => truth(),
            Node::False => Vec::new(),
            Node::Lit(k, pos) => {
                if (letter >> k & 1 == 1) == pos {
                    truth()
                } else {
                    Vec::new()
                }
            }
            Node::And(a, b) => {
                let x = self.prog(a, letter);
                let y = self.prog(b, letter);
                and(&x, &y)
            }
            Node::Or(a, b) => {
                let x = self.prog(a, letter);
                let y = self.prog(b, letter);
                or(x, y)
            }
            Node::Next(a) => obligation(a, true),
            Node::WeakNext(a) => obligation(a, false),
            Node::Until(a, b) => {
                let y = self.prog(b, letter);
                let x = self.prog(a, letter);
                or(y, and(&x, &obligation(n, true)))
            }
            Node::Release(a, b) => {
                let y = self.prog(b, letter);
                let x = self.prog(a, letter);
                and(&y, &or(x, obligation(n, false)))
            }
            Node::Within(k, a) => {
                let x = self.prog(a, letter);
                if k <= 1 {
                    x
                } else {
                    let rest = self.nodes.intern(Node::Within(k - 1, a));
                    or(x, obligation(rest, true))
                }
            }
            Node::Hold(k, a) => {
                let x = self.prog(a, letter);
                if k <= 1 {
                    x
                } else {
                    let rest = self.nodes.intern(Node::Hold(k - 1, a));
                    and(&x, &obligation(rest, false))
                }
            }
        };
        self.memo.insert((n, letter), d.clone());
        d
    }

    /// The state after reading `letter` in `state`.
    fn step(&mut self, state: &Dnf, letter: u32) -> Dnf {
        let mut out = Vec::new();
        for clause in state {
            let mut c = truth();
            for &(n, _) in clause {
                let p = self.prog(n, letter);
                c = and(&c, &p);
                if c.is_empty() {
                    break;
                }
            }
            out.extend(c);
        }
        simplify(out)
    }
}

/// Translates `f` over `atoms` atoms to a minimal DFA.
pub fn translate(f: &Ltl, atoms: usize) -> Result<Dfa, TranslateError> {
    if atoms > MAX_PROPERTY_ATOMS {
        return Err(TranslateError::TooManyAtoms(atoms));
    }
    let mut t = Translator {
        nodes: Nodes::default(),
        memo: HashMap::new(),
    };
    let root = t.nodes.nnf(f, true);
    let letters = 1u32 << atoms;
    let start: Dnf = obligation(root, true);
    let mut states: Vec<Dnf> = vec![start.clone()];
    let mut ids: HashMap<Dnf, u32> = HashMap::from([(start, 0)]);
    let mut next: Vec<u32> = Vec::new();
    let mut at = 0;
    while at < states.len() {
        let s = states[at].clone();
        for l in 0..letters {
            let d = t.step(&s, l);
            let id = match ids.get(&d) {
                Some(&id) => id,
                None => {
                    if states.len() >= MAX_DFA_STATES {
                        return Err(TranslateError::TooManyStates);
                    }
                    let id = states.len() as u32;
                    states.push(d.clone());
                    ids.insert(d, id);
                    id
                }
            };
            next.push(id);
        }
        at += 1;
    }
    let accepting = states
        .iter()
        .map(|d| d.iter().any(|c| c.iter().all(|&(_, strong)| !strong)))
        .collect();
    Ok(minimise(&Dfa {
        atoms,
        next,
        accepting,
        start: 0,
    }))
}

/// Moore's partition refinement; the classes renumbered in order of first
/// reach from the start, so equal languages give equal DFAs.
fn minimise(d: &Dfa) -> Dfa {
    let n = d.states();
    let letters = 1usize << d.atoms;
    let mut class: Vec<u32> = d.accepting.iter().map(|&a| u32::from(a)).collect();
    loop {
        let mut sig_ids: HashMap<(u32, Vec<u32>), u32> = HashMap::new();
        let mut new = Vec::with_capacity(n);
        for s in 0..n {
            let sig: Vec<u32> = (0..letters)
                .map(|l| class[d.next[(s << d.atoms) | l] as usize])
                .collect();
            let k = sig_ids.len() as u32;
            new.push(*sig_ids.entry((class[s], sig)).or_insert(k));
        }
        let before = class.iter().copied().max().map_or(0, |m| m + 1);
        let after = sig_ids.len() as u32;
        class = new;
        if after == before {
            break;
        }
    }
    // Renumber by a breadth-first walk from the start.
    let mut order: Vec<Option<u32>> = vec![None; n];
    let mut reps: Vec<usize> = Vec::new();
    let start_class = class[d.start as usize] as usize;
    order[start_class] = Some(0);
    reps.push(d.start as usize);
    let mut at = 0;
    while at < reps.len() {
        let s = reps[at];
        for l in 0..letters {
            let t = d.next[(s << d.atoms) | l] as usize;
            let c = class[t] as usize;
            if order[c].is_none() {
                order[c] = Some(reps.len() as u32);
                reps.push(t);
            }
        }
        at += 1;
    }
    let mut next = Vec::with_capacity(reps.len() * letters);
    for &s in &reps {
        for l in 0..letters {
            let t = d.next[(s << d.atoms) | l] as usize;
            next.push(order[class[t] as usize].unwrap_or(0));
        }
    }
    Dfa {
        atoms: d.atoms,
        next,
        accepting: reps.iter().map(|&s| d.accepting[s]).collect(),
        start: 0,
    }
}
