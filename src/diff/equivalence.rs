//! Whether two automata behave the same, whatever their layout.
//!
//! Two states are equivalent when they run the same skill with the same
//! parameter values (bit for bit) and each outcome leads to the same exit or
//! to equivalent states: the coarsest such relation (a bisimulation, found
//! by splitting classes until they are stable, as in minimising an
//! automaton) over the states the two starts reach. Two automata are
//! equivalent when their starts are: from the start, on every world, they
//! run the same skills with the same values and end the same way, transition
//! for transition. The classes say which states of one do what which states
//! of the other do (several states of one may do what one state of the other
//! does). Unreachable states never run, so they take no part.

use super::model::Automaton;
use crate::fsa::view;
use serde::Serialize;
use std::collections::BTreeMap;

/// States of the old and the new automaton that do the same, by name.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Correspondence {
    pub old: Vec<String>,
    pub new: Vec<String>,
}

/// The states `a` reaches from its start, as a mask.
fn reachable(a: &Automaton) -> Vec<bool> {
    let mut seen = vec![false; a.states.len()];
    let mut todo = vec![a.start];
    while let Some(i) = todo.pop() {
        if i >= seen.len() || std::mem::replace(&mut seen[i], true) {
            continue;
        }
        for (_, d) in &a.states[i].edges {
            if let view::To::State(t) = d {
                todo.push(*t);
            }
        }
    }
    seen
}

/// A class key's transition part: an exit by name, or a state's class.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum To {
    Exit(String),
    Class(usize),
}

/// The classes of equivalent reachable states, if the two starts are
/// equivalent; `None` if they are not.
pub fn equivalence(old: &Automaton, new: &Automaton) -> Option<Vec<Correspondence>> {
    let sides = [old, new];
    // Every reachable state of both: (side, index), old first, in index order.
    let nodes: Vec<(usize, usize)> = sides
        .iter()
        .enumerate()
        .flat_map(|(s, a)| {
            reachable(a)
                .into_iter()
                .enumerate()
                .filter(|(_, r)| *r)
                .map(move |(i, _)| (s, i))
        })
        .collect();
    let at: BTreeMap<(usize, usize), usize> =
        nodes.iter().enumerate().map(|(k, &n)| (n, k)).collect();
    // The first partition: skill, parameter values (as bits) and outcomes.
    type Label = (String, Vec<(String, Vec<u64>)>, Vec<String>);
    let mut first: BTreeMap<Label, usize> = BTreeMap::new();
    let mut class: Vec<usize> = nodes
        .iter()
        .map(|&(s, i)| {
            let st = &sides[s].states[i];
            let label = (
                st.skill.clone(),
                st.params
                    .iter()
                    .map(|p| {
                        (
                            p.name.clone(),
                            p.units.iter().map(|x| x.to_bits()).collect(),
                        )
                    })
                    .collect(),
                st.edges.iter().map(|(o, _)| o.clone()).collect(),
            );
            let n = first.len();
            *first.entry(label).or_insert(n)
        })
        .collect();
    let mut count = first.len();
    // Split until stable: each round at least one class splits, or it stops.
    loop {
        let mut keys: BTreeMap<(usize, Vec<To>), usize> = BTreeMap::new();
        let next: Vec<usize> = nodes
            .iter()
            .enumerate()
            .map(|(k, &(s, i))| {
                let to = sides[s].states[i]
                    .edges
                    .iter()
                    .map(|(_, d)| match d {
                        view::To::Exit(e) => To::Exit(e.clone()),
                        view::To::State(t) => {
                            To::Class(at.get(&(s, *t)).map_or(usize::MAX, |&n| class[n]))
                        }
                    })
                    .collect();
                let n = keys.len();
                *keys.entry((class[k], to)).or_insert(n)
            })
            .collect();
        let now = keys.len();
        class = next;
        if now == count {
            break;
        }
        count = now;
    }
    let start = |s: usize| at.get(&(s, sides[s].start)).map(|&k| class[k]);
    if start(0).is_none() || start(0) != start(1) {
        return None;
    }
    // One correspondence per class, in the order of its first old state.
    let mut out: Vec<Correspondence> = Vec::new();
    let mut place: BTreeMap<usize, usize> = BTreeMap::new();
    for (k, &(s, i)) in nodes.iter().enumerate() {
        let p = *place.entry(class[k]).or_insert_with(|| {
            out.push(Correspondence {
                old: Vec::new(),
                new: Vec::new(),
            });
            out.len() - 1
        });
        let name = sides[s].states[i].name.clone();
        if s == 0 {
            out[p].old.push(name);
        } else {
            out[p].new.push(name);
        }
    }
    Some(out)
}
