//! Which state of the old automaton is which state of the new one.
//!
//! By name first (evolved states keep their numbers for life). The states
//! left over are matched by structure: colour refinement over skill,
//! outcomes and the colours of neighbours (matched states have their own
//! colour), pairing colours that are unique on both sides, until nothing
//! changes; then states of one skill that share a matched neighbour through
//! the same outcome. When this leaves states unpaired and the two have as
//! many states, a search for an isomorphism of the whole shapes (states
//! paired on skill and outcomes, transitions on outcome names, start on
//! start) gives the pairing if it finds one within a step budget
//! ([`SHAPE_BUDGET`]: pairs tried, not time, so the result is the same on
//! every machine); when the budget runs out the partial matching stands and
//! the report says so.

mod shape;

use super::model::Automaton;
use crate::fsa::view::To;
use std::collections::hash_map::DefaultHasher;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};

/// `old[i]` is the new state matched with old state `i`; `new[j]` the reverse.
#[derive(Clone, Debug, Default)]
pub struct Matching {
    pub old: Vec<Option<usize>>,
    pub new: Vec<Option<usize>>,
    /// The two automata have the same shape (an isomorphism was found).
    pub isomorphic: bool,
    /// The shape search ran out of its budget before it found an
    /// isomorphism or proved there is none: the pairing is the partial one
    /// of names and refinement.
    pub gave_up: bool,
    /// Pairs the shape search tried (at most twice the budget: it searches
    /// with parameter values, then without).
    pub steps: u64,
}

impl Matching {
    fn pair(&mut self, i: usize, j: usize) {
        self.old[i] = Some(j);
        self.new[j] = Some(i);
    }

    /// True if old destination `a` is new destination `b` under the matching.
    pub fn same_dest(&self, a: &To, b: &To) -> bool {
        match (a, b) {
            (To::State(i), To::State(j)) => self.old.get(*i).copied().flatten() == Some(*j),
            (To::Exit(x), To::Exit(y)) => x == y,
            _ => false,
        }
    }
}

/// The pairs the shape search may try (each costs about one state's
/// transitions): well under a second, while isomorphisms of automata that
/// refinement leaves ambiguous take a few hundred steps (a search of the
/// whole shape can take exponential time on symmetric shapes).
pub const SHAPE_BUDGET: u64 = 200_000;

pub fn match_states(old: &Automaton, new: &Automaton) -> Matching {
    match_states_within(old, new, SHAPE_BUDGET)
}

/// [`match_states`] with the shape search limited to `budget` pairs tried.
pub fn match_states_within(old: &Automaton, new: &Automaton, budget: u64) -> Matching {
    let mut m = Matching {
        old: vec![None; old.states.len()],
        new: vec![None; new.states.len()],
        isomorphic: false,
        gave_up: false,
        steps: 0,
    };
    let by_name: HashMap<&str, usize> = new
        .states
        .iter()
        .enumerate()
        .map(|(j, s)| (s.name.as_str(), j))
        .collect();
    for (i, s) in old.states.iter().enumerate() {
        if let Some(&j) = by_name.get(s.name.as_str()) {
            m.pair(i, j);
        }
    }
    refine(old, new, &mut m);
    neighbours(old, new, &mut m);
    // A matching of the same shape is kept unless structure alone paired
    // states whose values differ: twins that refinement cannot tell apart
    // may have been paired the wrong way round (names are trusted: an
    // evolved state keeps its name for life, while its values move).
    let shape_done = perfect(old, new, &m);
    if !(shape_done && values_kept(old, new, &m)) && old.states.len() == new.states.len() {
        let mut steps = 0;
        let found = shape::isomorphism(old, new, &m, budget, &mut steps);
        match found {
            shape::Found::Yes(iso) => m = iso,
            shape::Found::No => {}
            shape::Found::GaveUp => m.gave_up = !shape_done,
        }
        m.steps = steps;
    }
    m.isomorphic = m.isomorphic || perfect(old, new, &m);
    m
}

/// Every pair of states not paired by name has the same parameter values.
fn values_kept(old: &Automaton, new: &Automaton, m: &Matching) -> bool {
    m.old.iter().enumerate().all(|(i, j)| {
        j.is_none_or(|j| {
            let (a, b) = (&old.states[i], &new.states[j]);
            // By name and numbers: the kinds (bounds) may differ between files.
            a.name == b.name
                || (a.params.len() == b.params.len()
                    && a.params
                        .iter()
                        .zip(&b.params)
                        .all(|(p, q)| p.name == q.name && p.units == q.units))
        })
    })
}

/// Every state is paired, with the same skill and the same transitions.
fn perfect(old: &Automaton, new: &Automaton, m: &Matching) -> bool {
    old.states.len() == new.states.len()
        && old.states.iter().enumerate().all(|(i, a)| {
            m.old[i].is_some_and(|j| {
                let b = &new.states[j];
                a.skill == b.skill
                    && a.edges.len() == b.edges.len()
                    && a.edges
                        .iter()
                        .zip(&b.edges)
                        .all(|((oa, da), (ob, db))| oa == ob && m.same_dest(da, db))
            })
        })
        && m.old.get(old.start).copied().flatten() == Some(new.start)
}

pub(super) fn hash_of(x: impl Hash) -> u64 {
    // SipHash with fixed keys: the same colours in every run.
    let mut h = DefaultHasher::new();
    x.hash(&mut h);
    h.finish()
}

/// Colours of every state of one side: matched states get the colour of
/// their pair, the others their skill and outcomes, refined `rounds` times by
/// the colours of their successors and predecessors.
fn colours(a: &Automaton, pairs: &[Option<usize>], is_old: bool, rounds: usize) -> Vec<u64> {
    let fixed = |i: usize| pairs[i].map(|p| hash_of(("matched", if is_old { p } else { i })));
    let mut col: Vec<u64> = a
        .states
        .iter()
        .enumerate()
        .map(|(i, s)| {
            fixed(i).unwrap_or_else(|| {
                let outs: Vec<&str> = s.edges.iter().map(|(o, _)| o.as_str()).collect();
                hash_of((&s.skill, outs, i == a.start))
            })
        })
        .collect();
    let mut preds: Vec<Vec<(usize, usize)>> = vec![Vec::new(); a.states.len()];
    for (i, s) in a.states.iter().enumerate() {
        for (k, (_, d)) in s.edges.iter().enumerate() {
            if let To::State(t) = d {
                if let Some(p) = preds.get_mut(*t) {
                    p.push((i, k));
                }
            }
        }
    }
    for _ in 0..rounds {
        let next: Vec<u64> = a
            .states
            .iter()
            .enumerate()
            .map(|(i, s)| {
                if let Some(c) = fixed(i) {
                    return c;
                }
                let outs: Vec<u64> = s
                    .edges
                    .iter()
                    .map(|(o, d)| match d {
                        To::State(t) => hash_of((o, col.get(*t).copied().unwrap_or(0))),
                        To::Exit(e) => hash_of((o, "exit", e)),
                    })
                    .collect();
                let mut ins: Vec<u64> = preds[i]
                    .iter()
                    .map(|&(p, k)| hash_of((col[p], &a.states[p].edges[k].0)))
                    .collect();
                ins.sort_unstable();
                hash_of((col[i], outs, ins))
            })
            .collect();
        col = next;
    }
    col
}

/// Pairs unmatched states whose refined colour is unique on both sides,
/// until no new pair appears.
fn refine(old: &Automaton, new: &Automaton, m: &mut Matching) {
    for _ in 0..64 {
        if m.old.iter().all(Option::is_some) || m.new.iter().all(Option::is_some) {
            return;
        }
        let mut found = false;
        for rounds in [1, 3] {
            let co = colours(old, &m.old, true, rounds);
            let cn = colours(new, &m.new, false, rounds);
            let count = |cols: &[u64], pairs: &[Option<usize>]| {
                let mut c: HashMap<u64, (usize, usize)> = HashMap::new();
                for (i, &x) in cols.iter().enumerate() {
                    if pairs[i].is_none() {
                        let e = c.entry(x).or_insert((0, i));
                        e.0 += 1;
                    }
                }
                c
            };
            let (uo, un) = (count(&co, &m.old), count(&cn, &m.new));
            // In old-state order, so the pairing does not depend on hash order.
            for (i, colour) in co.iter().enumerate() {
                if m.old[i].is_some() {
                    continue;
                }
                let Some(&(1, _)) = uo.get(colour) else {
                    continue;
                };
                if let Some(&(1, j)) = un.get(colour) {
                    if m.new[j].is_none() && old.states[i].skill == new.states[j].skill {
                        m.pair(i, j);
                        found = true;
                    }
                }
            }
            if found {
                break;
            }
        }
        if !found {
            return;
        }
    }
}

/// Pairs unmatched states of one skill that lead, by the same outcome, to
/// states already paired with each other (the best-supported pairs first).
fn neighbours(old: &Automaton, new: &Automaton, m: &mut Matching) {
    let mut preds: Vec<Vec<(usize, &str)>> = vec![Vec::new(); new.states.len()];
    for (j, s) in new.states.iter().enumerate() {
        for (o, d) in &s.edges {
            if let To::State(t) = d {
                if let Some(p) = preds.get_mut(*t) {
                    p.push((j, o.as_str()));
                }
            }
        }
    }
    let mut votes: Vec<(usize, usize, usize)> = Vec::new();
    for (i, s) in old.states.iter().enumerate() {
        if m.old[i].is_some() {
            continue;
        }
        let mut cands: Vec<usize> = Vec::new();
        for (o, d) in &s.edges {
            let To::State(t) = d else { continue };
            let Some(tn) = m.old.get(*t).copied().flatten() else {
                continue;
            };
            for &(j, oj) in &preds[tn] {
                if oj == o && m.new[j].is_none() && new.states[j].skill == s.skill {
                    cands.push(j);
                }
            }
        }
        cands.sort_unstable();
        for chunk in cands.chunk_by(|a, b| a == b) {
            votes.push((chunk.len(), i, chunk[0]));
        }
    }
    votes.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    for (_, i, j) in votes {
        if m.old[i].is_none() && m.new[j].is_none() {
            m.pair(i, j);
        }
    }
}
