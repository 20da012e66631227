//! The product of an automaton with a property's DFA, searched breadth first
//! for the shortest trace the DFA rejects.
//!
//! A node is where a trial can be between two steps: the stack of running
//! automata (each frame: which automaton, its current state, and the
//! executions of its own states when its own limit can end a trace before
//! the trial's does), the steps taken, and the DFA's state. Each step
//! follows the trial machine (`sim::trial`): a state's skill returns any
//! outcome it declares; a state whose skill is an automaton counts one step
//! and starts it; an exit of a nested automaton is the outcome of the state
//! that ran it; an exit outcome the automaton does not declare ends the
//! trace (a broken exit, a fault at run time); the trace also ends when the
//! trial's limit or the running automaton's own is reached. Breadth first,
//! the first rejected ending is a shortest counterexample.
//!
//! Cost: at most nodes × outcomes steps, where nodes ≤ limit × (reachable
//! stacks) × DFA states, and the search stops at `max_nodes`. A node whose
//! DFA state accepts every continuation is not expanded.

use super::dfa::Dfa;
use super::formula::{Atom, Property};
use crate::fsa::model::state_name;
use crate::fsa::{Fsa, SkillId, SkillSig, Target};
use std::collections::HashSet;

/// An automaton that a skill of the table stands for, with its own limit.
#[derive(Clone, Copy, Debug)]
pub struct Nested<'a> {
    pub fsa: &'a Fsa,
    /// Executions of its own states per entry (`u32::MAX`: none).
    pub limit: u32,
}

/// What the search needs of a program: the automaton proved, its limit, the
/// skills by `SkillId`, and the automata that skills stand for.
#[derive(Clone, Copy, Debug)]
pub struct Machine<'a> {
    pub top: &'a Fsa,
    pub limit: u32,
    pub skills: &'a [SkillSig],
    /// `nested[id]`: the automaton skill `id` runs, if it is one.
    pub nested: &'a [Option<Nested<'a>>],
    /// How deep automata may run automata (`check::limits::MAX_NESTING`):
    /// a state that would start one deeper ends the trace with a fault.
    pub max_depth: usize,
}

/// One step of a counterexample, as `fsac run --trace` shows a state.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Step {
    /// 1-based.
    pub step: u32,
    /// 0 for the automaton proved, 1 for one it runs as a skill, ...
    pub depth: usize,
    pub automaton: String,
    /// The state as `fsac run --trace` names it: the states that run the
    /// nested automata it is in, then its own, joined with `/`.
    pub state: String,
    pub skill: String,
    /// The outcome the skill returned; `None` for a state that starts a
    /// nested automaton (its outcome is that automaton's exit, later).
    pub outcome: Option<String>,
    /// The exits of the nested automata this outcome ended, innermost first.
    pub exits: Vec<String>,
}

/// A shortest trace that violates a property.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Counterexample {
    pub steps: Vec<Step>,
    /// How it ends: `exit NAME`, `timeout` or `fault` (a broken exit).
    pub ending: String,
}

/// The result of a proof.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Every trace satisfies the property; `nodes` product nodes were visited.
    Holds {
        nodes: usize,
    },
    Refuted(Counterexample),
    /// The search would visit more than its node budget.
    TooLarge {
        nodes: usize,
    },
}

/// Top automaton's frames use this instead of a skill id.
const TOP: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Frame {
    /// `TOP` or the `SkillId` of the nested automaton.
    auto: u32,
    state: u32,
    /// Executions of this automaton's own states in this entry; kept at 0
    /// when its limit cannot end a trace before the trial's.
    own: u32,
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum Ending {
    Exit(String),
    Timeout,
    Fault,
}

/// One way a step can go from a node.
struct Move {
    frames: Vec<Frame>,
    /// Which choice this was (an outcome's index in wired-then-exits order;
    /// `u32::MAX`: entering a nested automaton).
    choice: u32,
    outcome: Option<String>,
    /// (skill, outcome) pairs taken at this step, innermost first.
    taken: Vec<(SkillId, String)>,
    ending: Option<Ending>,
    /// Steps this move takes: 1, or the steps of a summarised nested run
    /// (all but its last read the blank letter).
    len: u32,
}

/// A frame's `state` while a summarised nested automaton runs.
const SUMMARY: u32 = u32::MAX - 1;

/// How a nested automaton's run can end, for a property that sees nothing
/// inside it (no atom names its skills or states, no `step` atom): the
/// property then reads a blank letter at each of its steps but the last, so
/// a run is only its length and how it ends.
#[derive(Clone, Debug, Default)]
struct Summary {
    /// Per exit name, the lengths (steps) after which a run takes it.
    exits: Vec<(String, Vec<u32>)>,
    /// Lengths after which a run ends in a broken exit.
    faults: Vec<u32>,
    /// `inside[j]`: some run is still running after `j` steps.
    inside: Vec<bool>,
}

impl<'a> Machine<'a> {
    /// The summary of every nested automaton `p` allows one for.
    fn summaries(&self, p: &Property) -> Vec<Option<Summary>> {
        let has_step = p.atoms.iter().any(|a| matches!(a, Atom::Step(..)));
        (0..self.nested.len())
            .map(|id| {
                let n = self.nested[id].as_ref()?;
                if has_step {
                    return None;
                }
                let sees = |a: &Atom| match a {
                    Atom::Runs(s) | Atom::Outcome(s, _) => {
                        n.fsa.states.iter().any(|st| st.skill == *s)
                    }
                    Atom::State {
                        automaton: Some(a), ..
                    } => a.0 as usize == id,
                    _ => false,
                };
                let flat = n.fsa.states.iter().all(|st| {
                    self.nested
                        .get(st.skill.0 as usize)
                        .is_none_or(|x| x.is_none())
                });
                if !flat || p.atoms.iter().any(sees) {
                    return None;
                }
                Some(self.summarise(n))
            })
            .collect()
    }

    /// Every run of `n` up to `min(its limit, the trial's)` steps, by length.
    fn summarise(&self, n: &Nested<'_>) -> Summary {
        let cap = n.limit.min(self.limit) as usize;
        let mut sum = Summary {
            inside: vec![false; cap + 1],
            ..Summary::default()
        };
        let mut layer = vec![false; n.fsa.states.len()];
        if let Some(l) = layer.get_mut(n.fsa.start as usize) {
            *l = true;
        }
        sum.inside[0] = true;
        for len in 1..=cap as u32 {
            let mut next = vec![false; layer.len()];
            for (i, _) in layer.iter().enumerate().filter(|(_, on)| **on) {
                for (_, go) in self.inner_outcomes(n.fsa, i) {
                    match go {
                        InnerGo::Stay(t) => next[t as usize] = true,
                        InnerGo::Exit(e) => match sum.exits.iter_mut().find(|(x, _)| *x == e) {
                            Some((_, ls)) => {
                                if ls.last() != Some(&len) {
                                    ls.push(len)
                                }
                            }
                            None => sum.exits.push((e, vec![len])),
                        },
                        InnerGo::Fault => {
                            if sum.faults.last() != Some(&len) {
                                sum.faults.push(len)
                            }
                        }
                    }
                }
            }
            sum.inside[len as usize] = next.iter().any(|&b| b);
            layer = next;
        }
        sum
    }

    /// Where each outcome of state `i` of a flat nested automaton leads, in
    /// outcome order.
    fn inner_outcomes(&self, fsa: &Fsa, i: usize) -> Vec<(String, InnerGo)> {
        let Some(st) = fsa.states.get(i) else {
            return Vec::new();
        };
        let Some(sig) = self.sig(st.skill) else {
            return Vec::new();
        };
        let exit = |name: &String| {
            if fsa.exits.contains(name) {
                InnerGo::Exit(name.clone())
            } else {
                InnerGo::Fault
            }
        };
        let mut out = Vec::new();
        for (k, o) in sig.wired.iter().enumerate() {
            let go = match st.next.get(k) {
                Some(Target::State(t)) => InnerGo::Stay(*t),
                Some(Target::Exit(x)) => match fsa.exits.get(*x as usize) {
                    Some(e) => InnerGo::Exit(e.clone()),
                    None => InnerGo::Fault,
                },
                None => InnerGo::Fault,
            };
            out.push((o.clone(), go));
        }
        for o in &sig.exits {
            out.push((o.clone(), exit(o)));
        }
        out
    }

    /// A run of `len` steps of the flat nested automaton `fsa` that ends as
    /// `end` says (`None`: still running after it): its states and outcomes.
    fn inner_path(&self, fsa: &Fsa, len: u32, end: &Option<InnerGo>) -> Vec<(usize, String)> {
        // layers[j][state] = (previous state, outcome) of a run that is in `state` after j steps.
        let n = fsa.states.len();
        let mut layers: Vec<Vec<Option<(usize, String)>>> = vec![vec![None; n]];
        let start = fsa.start as usize;
        if start < n {
            layers[0][start] = Some((usize::MAX, String::new()));
        }
        for j in 0..len as usize {
            let mut next: Vec<Option<(usize, String)>> = vec![None; n];
            for i in 0..n {
                if layers[j][i].is_none() {
                    continue;
                }
                for (o, go) in self.inner_outcomes(fsa, i) {
                    // The last step must end as asked.
                    if j + 1 == len as usize {
                        if let Some(want) = end {
                            if go == *want {
                                let mut path = back(&layers, j, i);
                                path.push((i, o));
                                return path;
                            }
                            continue;
                        }
                    }
                    if let InnerGo::Stay(t) = go {
                        if next[t as usize].is_none() {
                            next[t as usize] = Some((i, o));
                        }
                    }
                }
            }
            layers.push(next);
        }
        // Still running after `len` steps: any state of the last layer.
        let last = layers.len() - 1;
        match (0..n).find(|&i| layers[last][i].is_some()) {
            Some(i) if last > 0 => {
                let (prev, o) = layers[last][i].clone().unwrap_or_default();
                let mut path = back(&layers, last - 1, prev);
                path.push((prev, o));
                path
            }
            _ => Vec::new(),
        }
    }

    fn fsa(&self, auto: u32) -> Option<&'a Fsa> {
        if auto == TOP {
            Some(self.top)
        } else {
            self.nested
                .get(auto as usize)
                .and_then(|n| n.as_ref())
                .map(|n| n.fsa)
        }
    }

    fn own_limit(&self, auto: u32) -> u32 {
        if auto == TOP {
            return u32::MAX;
        }
        match self.nested.get(auto as usize).and_then(|n| n.as_ref()) {
            Some(n) if n.limit < self.limit => n.limit,
            _ => u32::MAX,
        }
    }

    fn sig(&self, id: SkillId) -> Option<&'a SkillSig> {
        self.skills.get(id.0 as usize)
    }

    /// Every way the next step (number `count + 1`) can go from `frames`
    /// (a summarised nested run: every way it can end).
    fn moves(&self, sums: &[Option<Summary>], frames: &[Frame], count: u32) -> Vec<Move> {
        let Some(&cur) = frames.last() else {
            return Vec::new();
        };
        if cur.state == SUMMARY {
            return self.summarised_moves(sums, frames, count);
        }
        let Some(fsa) = self.fsa(cur.auto) else {
            return Vec::new();
        };
        let Some(st) = fsa.states.get(cur.state as usize) else {
            return Vec::new();
        };
        let count = count + 1;
        let mut base = frames.to_vec();
        if let Some(top) = base.last_mut() {
            if self.own_limit(top.auto) != u32::MAX {
                top.own += 1;
            }
        }
        let nested = self
            .nested
            .get(st.skill.0 as usize)
            .and_then(|n| n.as_ref());
        if let Some(inner) = nested {
            let mut frames = base;
            let ending = if frames.len() > self.max_depth {
                Some(Ending::Fault)
            } else {
                let summarised = sums.get(st.skill.0 as usize).is_some_and(|x| x.is_some());
                frames.push(Frame {
                    auto: st.skill.0,
                    state: if summarised { SUMMARY } else { inner.fsa.start },
                    own: 0,
                });
                self.timeout(&frames, count)
            };
            return vec![Move {
                frames,
                choice: u32::MAX,
                outcome: None,
                taken: Vec::new(),
                ending,
                len: 1,
            }];
        }
        let Some(sig) = self.sig(st.skill) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        let outcomes = sig
            .wired
            .iter()
            .map(|o| (o, true))
            .chain(sig.exits.iter().map(|o| (o, false)));
        for (k, (name, wired)) in outcomes.enumerate() {
            let mut frames = base.clone();
            let mut taken = vec![(st.skill, name.clone())];
            let target = if wired {
                st.next.get(k).copied().map(Go::Target)
            } else {
                Some(Go::Named(name.clone()))
            };
            let ending = self.follow(&mut frames, target, &mut taken);
            let ending = ending.or_else(|| self.timeout(&frames, count));
            out.push(Move {
                frames,
                choice: k as u32,
                outcome: Some(name.clone()),
                taken,
                ending,
                len: 1,
            });
        }
        out
    }

    /// The ways a summarised nested run (the last frame) can end, `count`
    /// steps into the trace: each exit at each length it can take, a broken
    /// exit, or the first limit reached while it still runs.
    fn summarised_moves(
        &self,
        sums: &[Option<Summary>],
        frames: &[Frame],
        count: u32,
    ) -> Vec<Move> {
        let Some(&cur) = frames.last() else {
            return Vec::new();
        };
        let (Some(Some(sum)), Some(Some(n))) = (
            sums.get(cur.auto as usize),
            self.nested.get(cur.auto as usize),
        ) else {
            return Vec::new();
        };
        // After inner step j the trace stops at a limit when count + j
        // reaches the trial's or j the automaton's own.
        let room = self.limit.saturating_sub(count).min(n.limit);
        let mut out = Vec::new();
        let parent = &frames[..frames.len() - 1];
        for (e, lengths) in &sum.exits {
            for &len in lengths.iter().filter(|&&l| l <= room) {
                let mut fr = parent.to_vec();
                let mut taken = vec![(SkillId(cur.auto), e.clone())];
                let go = fr.last().and_then(|p| {
                    let pst = self.fsa(p.auto)?.states.get(p.state as usize)?;
                    let psig = self.sig(pst.skill)?;
                    match psig.wired.iter().position(|o| o == e) {
                        Some(k) => pst.next.get(k).copied().map(Go::Target),
                        None => psig.exits.contains(e).then(|| Go::Named(e.clone())),
                    }
                });
                let ending = self.follow(&mut fr, go, &mut taken);
                let ending = ending.or_else(|| self.timeout(&fr, count + len));
                out.push(Move {
                    frames: fr,
                    choice: out.len() as u32,
                    outcome: None,
                    taken,
                    ending,
                    len,
                });
            }
        }
        for &len in sum.faults.iter().filter(|&&l| l <= room) {
            out.push(Move {
                frames: frames.to_vec(),
                choice: out.len() as u32,
                outcome: None,
                taken: Vec::new(),
                ending: Some(Ending::Fault),
                len,
            });
        }
        if room > 0 && sum.inside.get(room as usize).copied().unwrap_or(false) {
            out.push(Move {
                frames: frames.to_vec(),
                choice: out.len() as u32,
                outcome: None,
                taken: Vec::new(),
                ending: Some(Ending::Timeout),
                len: room,
            });
        }
        out
    }

    /// The steps of a summarised move, for a counterexample: a run of the
    /// nested automaton of its length that ends as the move does.
    fn summarised_steps(&self, frames: &[Frame], count: u32, m: &Move) -> Vec<Step> {
        let Some(&cur) = frames.last() else {
            return Vec::new();
        };
        let Some(fsa) = self.fsa(cur.auto) else {
            return Vec::new();
        };
        // An exit it took (whatever the parent made of it), else a broken
        // exit inside it, else a limit while it ran.
        let end = match (m.taken.first(), &m.ending) {
            (Some((_, e)), _) => Some(InnerGo::Exit(e.clone())),
            (None, Some(Ending::Fault)) => Some(InnerGo::Fault),
            _ => None,
        };
        let mut prefix = Vec::new();
        for f in &frames[..frames.len() - 1] {
            if let Some(pf) = self.fsa(f.auto) {
                prefix.push(state_name(pf, f.state as usize, self.skills));
            }
        }
        let path = self.inner_path(fsa, m.len, &end);
        let last = path.len();
        path.into_iter()
            .enumerate()
            .map(|(j, (state, outcome))| {
                let mut names = prefix.clone();
                names.push(state_name(fsa, state, self.skills));
                let skill = fsa.states.get(state).map(|s| s.skill);
                Step {
                    step: count + 1 + j as u32,
                    depth: frames.len() - 1,
                    automaton: fsa.name.clone(),
                    state: names.join("/"),
                    skill: skill
                        .and_then(|s| self.sig(s))
                        .map_or("?".into(), |s| s.name.clone()),
                    outcome: Some(outcome),
                    exits: if j + 1 == last {
                        m.taken.iter().map(|(_, o)| o.clone()).collect()
                    } else {
                        Vec::new()
                    },
                }
            })
            .collect()
    }

    /// Follows an outcome of the running frame out of every automaton it
    /// makes exit; the trace's ending, if it ends.
    fn follow(
        &self,
        frames: &mut Vec<Frame>,
        mut go: Option<Go>,
        taken: &mut Vec<(SkillId, String)>,
    ) -> Option<Ending> {
        loop {
            let cur = frames.last_mut()?;
            let fsa = self.fsa(cur.auto)?;
            let exit = match go.take() {
                Some(Go::Target(Target::State(i))) => {
                    cur.state = i;
                    return None;
                }
                Some(Go::Target(Target::Exit(i))) => fsa.exits.get(i as usize).cloned()?,
                Some(Go::Named(name)) if fsa.exits.contains(&name) => name,
                _ => return Some(Ending::Fault),
            };
            if frames.len() == 1 {
                return Some(Ending::Exit(exit));
            }
            frames.pop();
            let parent = frames.last()?;
            let pfsa = self.fsa(parent.auto)?;
            let pst = pfsa.states.get(parent.state as usize)?;
            let psig = self.sig(pst.skill)?;
            taken.push((pst.skill, exit.clone()));
            go = if let Some(k) = psig.wired.iter().position(|o| *o == exit) {
                pst.next.get(k).copied().map(Go::Target)
            } else if psig.exits.contains(&exit) {
                Some(Go::Named(exit))
            } else {
                None
            };
        }
    }

    fn timeout(&self, frames: &[Frame], count: u32) -> Option<Ending> {
        let cur = frames.last()?;
        let own_limit = self.own_limit(cur.auto);
        (count >= self.limit || (own_limit != u32::MAX && cur.own >= own_limit))
            .then_some(Ending::Timeout)
    }

    fn letter(&self, p: &Property, frames: &[Frame], count: u32, m: &Move) -> u32 {
        let Some(cur) = frames.last() else { return 0 };
        let state = self
            .fsa(cur.auto)
            .and_then(|f| f.states.get(cur.state as usize));
        let skill = state.map(|s| s.skill);
        let mut bits = 0u32;
        for (k, atom) in p.atoms.iter().enumerate() {
            let holds = match atom {
                Atom::Runs(s) => skill == Some(*s),
                Atom::Outcome(s, o) => m.taken.iter().any(|(t, n)| t == s && n == o),
                Atom::State { automaton, state } => {
                    let auto = automaton.map_or(TOP, |a| a.0);
                    cur.auto == auto && cur.state == *state
                }
                Atom::Exit(e) => matches!(&m.ending, Some(Ending::Exit(x)) if x == e),
                Atom::Timeout => m.ending == Some(Ending::Timeout),
                Atom::Step(c, n) => c.holds(count + 1, *n),
                // Not decided here: the checker never proves a monitored property.
                Atom::World(_) => false,
            };
            if holds {
                bits |= 1 << k;
            }
        }
        bits
    }

    fn describe(&self, frames: &[Frame], count: u32, m: &Move) -> Option<Step> {
        let cur = frames.last()?;
        let fsa = self.fsa(cur.auto)?;
        let st = fsa.states.get(cur.state as usize)?;
        let mut path = Vec::with_capacity(frames.len());
        for f in frames {
            path.push(state_name(self.fsa(f.auto)?, f.state as usize, self.skills));
        }
        Some(Step {
            step: count + 1,
            depth: frames.len() - 1,
            automaton: fsa.name.clone(),
            state: path.join("/"),
            skill: self.sig(st.skill).map_or("?".into(), |s| s.name.clone()),
            outcome: m.outcome.clone(),
            exits: m.taken.iter().skip(1).map(|(_, o)| o.clone()).collect(),
        })
    }
}

enum Go {
    Target(Target),
    Named(String),
}

/// Where an outcome leads inside a flat nested automaton.
#[derive(Clone, Debug, PartialEq, Eq)]
enum InnerGo {
    Stay(u32),
    Exit(String),
    Fault,
}

/// The run that reaches `state` after `j` steps, as (state, outcome) steps.
fn back(layers: &[Vec<Option<(usize, String)>>], j: usize, state: usize) -> Vec<(usize, String)> {
    let mut path = Vec::new();
    let (mut j, mut i) = (j, state);
    while j > 0 {
        let Some((prev, o)) = layers[j][i].clone() else {
            break;
        };
        path.push((prev, o));
        i = prev;
        j -= 1;
    }
    path.reverse();
    path
}

struct Node {
    frames: Vec<Frame>,
    count: u32,
    dfa: u32,
    parent: u32,
    choice: u32,
}

/// Proves `p` (translated to `dfa`) on `m`, visiting at most `max_nodes` nodes.
pub fn prove(m: &Machine<'_>, p: &Property, dfa: &Dfa, max_nodes: usize) -> Verdict {
    let settled = dfa.settled();
    let sums = m.summaries(p);
    let start = vec![Frame {
        auto: TOP,
        state: m.top.start,
        own: 0,
    }];
    if m.top.states.get(m.top.start as usize).is_none() {
        return Verdict::Holds { nodes: 0 };
    }
    let mut nodes = vec![Node {
        frames: start.clone(),
        count: 0,
        dfa: dfa.start,
        parent: u32::MAX,
        choice: 0,
    }];
    let mut seen: HashSet<(Vec<Frame>, u32, u32)> = HashSet::new();
    seen.insert((start, 0, dfa.start));
    // Nodes by steps taken: a summarised move takes several, so nodes are
    // expanded in order of steps, and a refutation is the shortest once no
    // node with fewer steps is left.
    let mut buckets: Vec<Vec<u32>> = vec![vec![0]];
    let mut best: Option<(u32, usize, Move)> = None;
    let mut b = 0usize;
    while b < buckets.len() {
        if best
            .as_ref()
            .is_some_and(|(len, _, _)| *len as usize <= b + 1)
        {
            break;
        }
        let mut k = 0;
        while k < buckets[b].len() {
            let at = buckets[b][k] as usize;
            k += 1;
            let (frames, count, d) = (nodes[at].frames.clone(), nodes[at].count, nodes[at].dfa);
            for mv in m.moves(&sums, &frames, count) {
                let letter = m.letter(p, &frames, count, &mv);
                let mut next = d;
                for _ in 1..mv.len {
                    next = dfa.step(next, 0);
                }
                let next = dfa.step(next, letter);
                let to = count + mv.len;
                if mv.ending.is_some() {
                    if !dfa.accepting[next as usize]
                        && best.as_ref().is_none_or(|(l, _, _)| to < *l)
                    {
                        best = Some((to, at, mv));
                    }
                    continue;
                }
                if settled[next as usize] == Some(true) {
                    continue;
                }
                let key = (mv.frames.clone(), to, next);
                if seen.contains(&key) {
                    continue;
                }
                if nodes.len() >= max_nodes {
                    return Verdict::TooLarge { nodes: nodes.len() };
                }
                seen.insert(key);
                if buckets.len() <= to as usize {
                    buckets.resize(to as usize + 1, Vec::new());
                }
                buckets[to as usize].push(nodes.len() as u32);
                nodes.push(Node {
                    frames: mv.frames,
                    count: to,
                    dfa: next,
                    parent: at as u32,
                    choice: mv.choice,
                });
            }
        }
        b += 1;
    }
    match best {
        Some((_, at, mv)) => Verdict::Refuted(counterexample(m, &sums, &nodes, at, &mv)),
        None => Verdict::Holds { nodes: nodes.len() },
    }
}

/// The trace to node `at`, then `last`: the choices replayed from the start.
fn counterexample(
    m: &Machine<'_>,
    sums: &[Option<Summary>],
    nodes: &[Node],
    at: usize,
    last: &Move,
) -> Counterexample {
    let mut path = Vec::new();
    let mut i = at;
    while i != 0 {
        path.push(i);
        i = nodes[i].parent as usize;
    }
    path.reverse();
    let mut steps = Vec::new();
    let describe = |steps: &mut Vec<Step>, frames: &[Frame], count: u32, mv: &Move| {
        if mv.len > 1 || frames.last().is_some_and(|f| f.state == SUMMARY) {
            steps.extend(m.summarised_steps(frames, count, mv));
        } else {
            steps.extend(m.describe(frames, count, mv));
        }
    };
    let mut prev = 0usize;
    for &i in &path {
        let (frames, count) = (&nodes[prev].frames, nodes[prev].count);
        let choice = nodes[i].choice;
        if let Some(mv) = m
            .moves(sums, frames, count)
            .into_iter()
            .find(|mv| mv.choice == choice)
        {
            describe(&mut steps, frames, count, &mv);
        }
        prev = i;
    }
    describe(&mut steps, &nodes[at].frames, nodes[at].count, last);
    let ending = match &last.ending {
        Some(Ending::Exit(e)) => format!("exit {e}"),
        Some(Ending::Timeout) => "timeout".to_string(),
        _ => "fault".to_string(),
    };
    Counterexample { steps, ending }
}

impl Counterexample {
    /// The trace as `fsac run --trace` prints one: a line per state as it
    /// finishes (a nested automaton's states before the state that ran it),
    /// then how it ended.
    /// The outcomes step by step, as `fsac run --outcomes` takes them (`-`
    /// for a state that starts a nested automaton: its outcome is the exit
    /// of that automaton, which its own steps decide).
    pub fn outcomes_arg(&self) -> String {
        let mut steps: Vec<&Step> = self.steps.iter().collect();
        steps.sort_by_key(|s| s.step);
        let each: Vec<&str> = steps
            .iter()
            .map(|s| s.outcome.as_deref().unwrap_or("-"))
            .collect();
        each.join(",")
    }

    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        // States that started a nested automaton, waiting for its exit.
        let mut open: Vec<&Step> = Vec::new();
        let line =
            |step: u32, state: &str, outcome: &str| format!("{step:>3}. {state:<24} -> {outcome}");
        for s in &self.steps {
            match &s.outcome {
                None => open.push(s),
                Some(o) => {
                    out.push(line(s.step, &s.state, o));
                    for e in &s.exits {
                        if let Some(n) = open.pop() {
                            out.push(line(n.step, &n.state, e));
                        }
                    }
                }
            }
        }
        while let Some(n) = open.pop() {
            out.push(line(n.step, &n.state, "(running)"));
        }
        out.push(format!(
            "ended: {} after {} transitions",
            self.ending,
            self.steps.len()
        ));
        out
    }
}
