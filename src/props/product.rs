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
}

impl<'a> Machine<'a> {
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

    /// Every way the next step (number `count + 1`) can go from `frames`.
    fn moves(&self, frames: &[Frame], count: u32) -> Vec<Move> {
        let Some(&cur) = frames.last() else {
            return Vec::new();
        };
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
                frames.push(Frame {
                    auto: st.skill.0,
                    state: inner.fsa.start,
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
            });
        }
        out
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
    let mut at = 0;
    while at < nodes.len() {
        let (frames, count, d) = (nodes[at].frames.clone(), nodes[at].count, nodes[at].dfa);
        for mv in m.moves(&frames, count) {
            let letter = m.letter(p, &frames, count, &mv);
            let next = dfa.step(d, letter);
            if mv.ending.is_some() {
                if !dfa.accepting[next as usize] {
                    return Verdict::Refuted(counterexample(m, &nodes, at, &mv));
                }
                continue;
            }
            if settled[next as usize] == Some(true) {
                continue;
            }
            let key = (mv.frames.clone(), count + 1, next);
            if seen.contains(&key) {
                continue;
            }
            if nodes.len() >= max_nodes {
                return Verdict::TooLarge { nodes: nodes.len() };
            }
            seen.insert(key);
            nodes.push(Node {
                frames: mv.frames,
                count: count + 1,
                dfa: next,
                parent: at as u32,
                choice: mv.choice,
            });
        }
        at += 1;
    }
    Verdict::Holds { nodes: nodes.len() }
}

/// The trace to node `at`, then `last`: the choices replayed from the start.
fn counterexample(m: &Machine<'_>, nodes: &[Node], at: usize, last: &Move) -> Counterexample {
    let mut path = Vec::new();
    let mut i = at;
    while i != 0 {
        path.push(i);
        i = nodes[i].parent as usize;
    }
    path.reverse();
    let mut steps = Vec::new();
    let mut prev = 0usize;
    for &i in &path {
        let (frames, count) = (&nodes[prev].frames, nodes[prev].count);
        let choice = nodes[i].choice;
        if let Some(mv) = m
            .moves(frames, count)
            .into_iter()
            .find(|mv| mv.choice == choice)
        {
            steps.extend(m.describe(frames, count, &mv));
        }
        prev = i;
    }
    steps.extend(m.describe(&nodes[at].frames, nodes[at].count, last));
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
