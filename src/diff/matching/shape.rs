//! The search for an isomorphism of two whole automata, within a budget.
//!
//! A backtracking search in the manner of VF2, specialised to automata: a
//! state has one target per outcome, so pairing two states forces the pairs
//! of their targets, and everything the start reaches follows from pairing
//! the starts. Candidates are cut first by colour refinement of both sides
//! to a fixed point (an isomorphism keeps colours, and sides whose colour
//! counts differ have none); the choices left are between states that no
//! colour tells apart, tried in index order (the partner of names and
//! refinement first). Every pair tried counts one step against the budget.
//!
//! It runs twice: first with parameter values in the colours, so a pairing
//! that keeps every state's values wins over another of the same shape (a
//! renumbered copy is then paired state for state, not by an automorphism
//! that would show moved values), then on the shape alone.

use super::{hash_of, Matching};
use crate::diff::model::Automaton;
use crate::fsa::view::To;
use std::collections::BTreeMap;

pub enum Found {
    Yes(Matching),
    /// The shapes differ.
    No,
    /// The budget ran out first.
    GaveUp,
}

/// Rounds of refinement at most (each is one pass over the transitions);
/// colours after any round are invariants, so stopping early only leaves
/// more to the search.
const MAX_ROUNDS: usize = 64;

/// Colours of both sides by one function, so equal colours are comparable
/// across the two: skill, outcomes and exits, the start, then refined by the
/// colours of successors (by outcome) and predecessors until the number of
/// colours stops growing.
fn colours(old: &Automaton, new: &Automaton, values: bool) -> (Vec<u64>, Vec<u64>) {
    let initial = |a: &Automaton| -> Vec<u64> {
        a.states
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let outs: Vec<(&str, Option<&str>)> = s
                    .edges
                    .iter()
                    .map(|(o, d)| match d {
                        To::State(_) => (o.as_str(), None),
                        To::Exit(e) => (o.as_str(), Some(e.as_str())),
                    })
                    .collect();
                let bits: Vec<Vec<u64>> = if values {
                    s.params
                        .iter()
                        .map(|p| p.units.iter().map(|x| x.to_bits()).collect())
                        .collect()
                } else {
                    Vec::new()
                };
                hash_of((&s.skill, outs, i == a.start, bits))
            })
            .collect()
    };
    let preds = |a: &Automaton| -> Vec<Vec<(usize, usize)>> {
        let mut p = vec![Vec::new(); a.states.len()];
        for (i, s) in a.states.iter().enumerate() {
            for (k, (_, d)) in s.edges.iter().enumerate() {
                if let To::State(t) = d {
                    if let Some(v) = p.get_mut(*t) {
                        v.push((i, k));
                    }
                }
            }
        }
        p
    };
    let round = |a: &Automaton, preds: &[Vec<(usize, usize)>], col: &[u64]| -> Vec<u64> {
        a.states
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let outs: Vec<u64> = s
                    .edges
                    .iter()
                    .map(|(_, d)| match d {
                        To::State(t) => col.get(*t).copied().unwrap_or(0),
                        To::Exit(_) => 0,
                    })
                    .collect();
                let mut ins: Vec<(u64, usize)> =
                    preds[i].iter().map(|&(p, k)| (col[p], k)).collect();
                ins.sort_unstable();
                hash_of((col[i], outs, ins))
            })
            .collect()
    };
    let distinct = |a: &[u64], b: &[u64]| {
        let mut all: Vec<u64> = a.iter().chain(b).copied().collect();
        all.sort_unstable();
        all.dedup();
        all.len()
    };
    let (po, pn) = (preds(old), preds(new));
    let (mut co, mut cn) = (initial(old), initial(new));
    let mut classes = distinct(&co, &cn);
    for _ in 0..MAX_ROUNDS {
        let (no, nn) = (round(old, &po, &co), round(new, &pn, &cn));
        let now = distinct(&no, &nn);
        (co, cn) = (no, nn);
        if now == classes {
            break;
        }
        classes = now;
    }
    (co, cn)
}

struct Search<'a> {
    old: &'a Automaton,
    new: &'a Automaton,
    co: Vec<u64>,
    cn: Vec<u64>,
    /// New states by colour, in index order.
    by_colour: BTreeMap<u64, Vec<usize>>,
    m: Matching,
    /// Old states paired, in the order they were paired (for undoing).
    trail: Vec<usize>,
    /// The order in which old states are chosen: the start, then by how
    /// many states share their colour, fewest first.
    order: Vec<usize>,
    /// The partner names and refinement gave each old state (tried first).
    hint: Vec<Option<usize>>,
    steps: u64,
    budget: u64,
}

struct OutOfBudget;

impl Search<'_> {
    /// Pairs `i` with `j` and everything that forces; false (with the pairs
    /// made left on the trail) on a contradiction.
    fn assign(&mut self, i: usize, j: usize) -> Result<bool, OutOfBudget> {
        let mut todo = vec![(i, j)];
        while let Some((i, j)) = todo.pop() {
            self.steps += 1;
            if self.steps > self.budget {
                return Err(OutOfBudget);
            }
            match (self.m.old[i], self.m.new[j]) {
                (Some(x), _) if x == j => continue,
                (None, None) => {}
                _ => return Ok(false),
            }
            if self.co[i] != self.cn[j] {
                return Ok(false);
            }
            let (a, b) = (&self.old.states[i], &self.new.states[j]);
            if a.skill != b.skill || a.edges.len() != b.edges.len() {
                return Ok(false);
            }
            self.m.pair(i, j);
            self.trail.push(i);
            for ((oa, da), (ob, db)) in a.edges.iter().zip(&b.edges) {
                if oa != ob {
                    return Ok(false);
                }
                match (da, db) {
                    (To::State(t), To::State(u))
                        if *t < self.old.states.len() && *u < self.new.states.len() =>
                    {
                        todo.push((*t, *u));
                    }
                    (To::Exit(x), To::Exit(y)) if x == y => {}
                    _ => return Ok(false),
                }
            }
        }
        Ok(true)
    }

    fn undo(&mut self, to: usize) {
        while self.trail.len() > to {
            if let Some(i) = self.trail.pop() {
                if let Some(j) = self.m.old[i].take() {
                    self.m.new[j] = None;
                }
            }
        }
    }

    /// Pairs every old state from `from` on in `order`. Iterative, so a
    /// large automaton cannot overflow the stack: each frame is the old
    /// state chosen, the trail length before it, and the next candidate.
    fn run(&mut self) -> Result<bool, OutOfBudget> {
        let mut frames: Vec<(usize, usize, usize, Vec<usize>)> = Vec::new();
        let mut at = 0;
        loop {
            while at < self.order.len() && self.m.old[self.order[at]].is_some() {
                at += 1;
            }
            if at == self.order.len() {
                return Ok(true);
            }
            let i = self.order[at];
            let mut cands: Vec<usize> =
                self.by_colour.get(&self.co[i]).cloned().unwrap_or_default();
            if let Some(h) = self.hint[i] {
                if let Some(k) = cands.iter().position(|&j| j == h) {
                    cands.remove(k);
                    cands.insert(0, h);
                }
            }
            frames.push((at, self.trail.len(), 0, cands));
            // Try the next candidate of the top frame; pop frames that have none.
            loop {
                let Some((fat, mark, next, cands)) = frames.last_mut() else {
                    return Ok(false);
                };
                let (fat, mark) = (*fat, *mark);
                let pick = cands[*next..]
                    .iter()
                    .position(|&j| self.m.new[j].is_none())
                    .map(|k| *next + k);
                let Some(k) = pick else {
                    frames.pop();
                    if let Some(&(_, mark, _, _)) = frames.last() {
                        self.undo(mark);
                    }
                    continue;
                };
                *next = k + 1;
                let j = cands[k];
                let i = self.order[fat];
                if self.assign(i, j)? {
                    at = fat + 1;
                    break;
                }
                self.undo(mark);
            }
        }
    }
}

/// An isomorphism of `old` and `new` (start to start), one that keeps
/// parameter values if there is one, preferring the pairs of `partial`
/// where they fit; each of the two searches within `budget` pairs tried
/// (the pairs tried are added to `steps`).
pub fn isomorphism(
    old: &Automaton,
    new: &Automaton,
    partial: &Matching,
    budget: u64,
    steps: &mut u64,
) -> Found {
    match search(old, new, partial, budget, steps, true) {
        Found::Yes(m) => Found::Yes(m),
        // No pairing keeps the values, or that search gave up: the shape alone.
        Found::No | Found::GaveUp => search(old, new, partial, budget, steps, false),
    }
}

fn search(
    old: &Automaton,
    new: &Automaton,
    partial: &Matching,
    budget: u64,
    steps: &mut u64,
    values: bool,
) -> Found {
    let n = old.states.len();
    if n != new.states.len() || n == 0 || old.start >= n || new.start >= n {
        return Found::No;
    }
    let (mut eo, mut en) = (old.exits.clone(), new.exits.clone());
    eo.sort();
    en.sort();
    if eo != en {
        return Found::No;
    }
    let (co, cn) = colours(old, new, values);
    let (mut so, mut sn) = (co.clone(), cn.clone());
    so.sort_unstable();
    sn.sort_unstable();
    if so != sn {
        return Found::No;
    }
    let mut by_colour: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (j, &c) in cn.iter().enumerate() {
        by_colour.entry(c).or_default().push(j);
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| (i != old.start, by_colour.get(&co[i]).map_or(0, Vec::len), i));
    let mut s = Search {
        old,
        new,
        co,
        cn,
        by_colour,
        m: Matching {
            old: vec![None; n],
            new: vec![None; n],
            isomorphic: true,
            gave_up: false,
            steps: 0,
        },
        trail: Vec::new(),
        order,
        hint: partial.old.clone(),
        steps: 0,
        budget,
    };
    // The starts pair first: an isomorphism keeps the start.
    let found = s
        .assign(old.start, new.start)
        .and_then(|ok| if ok { s.run() } else { Ok(false) });
    *steps += s.steps.min(budget);
    match found {
        Ok(true) => Found::Yes(s.m),
        Ok(false) => Found::No,
        Err(OutOfBudget) => Found::GaveUp,
    }
}
