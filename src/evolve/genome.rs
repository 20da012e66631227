//! The genome: a directed multigraph of states (skill, genes, stable number) with one edge per wired outcome.
//!
//! Nodes are states, edges carry the index of the wired outcome they stand
//! for. Parallel edges and self-loops are allowed, as in the original.
//!
//! State numbers are stable for a lineage: a new state takes the genome's
//! counter `next_number`, which only grows, so a number is never reused
//! (the original reused the smallest free id ≥ the node count). Numbers are
//! what a person sees (`RobotMove_88`), and stable numbers keep the diff
//! between two printed generations small.
//!
//! Every random choice the operators make walks the genome in a canonical
//! order (states by ascending number, edges by outcome index, incoming
//! edges by (source number, outcome)), never petgraph's internal indices.
//! So a genome rebuilt from its serialised form behaves exactly like the
//! original, which is what makes checkpoints resume to the same result.

use crate::fsa::{Fsa, SkillId, SkillSig, State, Target};
use petgraph::stable_graph::{NodeIndex, StableDiGraph};
use petgraph::visit::EdgeRef;
use petgraph::Direction;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// A skill as the genome knows it: its place in the problem's list of
/// skills (`Problem::skills`), not its `SkillId`. [`Shape`] maps one to the
/// other, when a genome becomes an automaton and back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Pick(pub u32);

/// What the operators need to know of the problem's skills, by [`Pick`].
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Wired outcomes per skill (out-degree of a state of that skill).
    pub degrees: Vec<usize>,
    /// Genes per skill.
    pub genes: Vec<usize>,
    /// Per skill, per gene: how many values a discrete gene (int, bool,
    /// choice) takes, 0 for a real gene.
    pub levels: Vec<Vec<u64>>,
    /// The skill table row of each pick.
    pub ids: Vec<SkillId>,
    /// The signatures, for the gene → value map of [`Genome::to_fsa`].
    pub sigs: Vec<SkillSig>,
}

impl Shape {
    pub fn from_skills(skills: &[SkillSig]) -> Shape {
        let levels = skills
            .iter()
            .map(|s| {
                s.params
                    .iter()
                    .flat_map(|(_, k)| std::iter::repeat_n(k.levels().unwrap_or(0), k.n_genes()))
                    .collect()
            })
            .collect();
        Shape {
            degrees: skills.iter().map(|s| s.wired.len()).collect(),
            genes: skills.iter().map(SkillSig::n_genes).collect(),
            levels,
            ids: skills.iter().map(|s| s.id).collect(),
            sigs: skills.to_vec(),
        }
    }

    /// Genes → values for a state of `pick` (genes as they are when the
    /// pick has no signature, as in hand-built shapes of tests).
    pub fn decode(&self, pick: Pick, genes: &[f64]) -> Vec<f64> {
        match self.sigs.get(pick.0 as usize) {
            Some(sig) => sig.decode(genes),
            None => genes.to_vec(),
        }
    }

    /// Values → genes for a state of `pick` (see [`Shape::decode`]).
    pub fn encode(&self, pick: Pick, values: &[f64]) -> Vec<f64> {
        match self.sigs.get(pick.0 as usize) {
            Some(sig) => sig.encode(values),
            None => values.to_vec(),
        }
    }

    /// The skill table row of `pick` (the boundary between the genome's
    /// numbering and the automaton's).
    pub fn id(&self, pick: Pick) -> Option<SkillId> {
        self.ids.get(pick.0 as usize).copied()
    }

    /// The pick of the skill with table row `id`.
    pub fn pick(&self, id: SkillId) -> Option<Pick> {
        self.ids
            .iter()
            .position(|&i| i == id)
            .map(|k| Pick(k as u32))
    }

    pub fn n_skills(&self) -> usize {
        self.degrees.len()
    }
}

/// The content of a node: what crossover swaps between two genomes.
#[derive(Clone, Debug, PartialEq)]
pub struct Content {
    pub skill: Pick,
    pub genes: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq)]
struct Node {
    number: u32,
    content: Content,
}

/// An automaton under evolution.
#[derive(Clone, Debug)]
pub struct Genome {
    graph: StableDiGraph<Node, u32>,
    by_number: BTreeMap<u32, NodeIndex>,
    start: u32,
    next_number: u32,
}

impl PartialEq for Genome {
    fn eq(&self, other: &Self) -> bool {
        self.to_data() == other.to_data()
    }
}

/// The serialised form of one state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateData {
    pub number: u32,
    pub skill: Pick,
    pub genes: Vec<f64>,
    /// Target state number of each wired outcome, by outcome index.
    pub next: Vec<u32>,
}

/// The serialised form of a genome: states by ascending number.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenomeData {
    pub start: u32,
    pub next_number: u32,
    pub states: Vec<StateData>,
}

impl Serialize for Genome {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_data().serialize(s)
    }
}

impl<'de> Deserialize<'de> for Genome {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let data = GenomeData::deserialize(d)?;
        Genome::from_data(&data).map_err(serde::de::Error::custom)
    }
}

impl Genome {
    /// An empty genome whose first new state will be numbered `next_number`.
    pub(crate) fn empty(next_number: u32) -> Genome {
        Genome {
            graph: StableDiGraph::new(),
            by_number: BTreeMap::new(),
            start: 0,
            next_number,
        }
    }

    pub fn len(&self) -> usize {
        self.by_number.len()
    }

    pub fn is_empty(&self) -> bool {
        self.by_number.is_empty()
    }

    /// State numbers, ascending.
    pub fn numbers(&self) -> Vec<u32> {
        self.by_number.keys().copied().collect()
    }

    pub fn contains(&self, number: u32) -> bool {
        self.by_number.contains_key(&number)
    }

    pub fn start(&self) -> u32 {
        self.start
    }

    pub(crate) fn set_start(&mut self, number: u32) {
        self.start = number;
    }

    /// The number the next added state will get.
    pub fn next_number(&self) -> u32 {
        self.next_number
    }

    pub(crate) fn take_number(&mut self) -> u32 {
        let n = self.next_number;
        self.next_number = self.next_number.saturating_add(1);
        n
    }

    fn idx(&self, number: u32) -> Option<NodeIndex> {
        self.by_number.get(&number).copied()
    }

    pub fn content(&self, number: u32) -> Option<&Content> {
        self.idx(number).map(|i| &self.graph[i].content)
    }

    pub(crate) fn content_mut(&mut self, number: u32) -> Option<&mut Content> {
        let i = self.idx(number)?;
        Some(&mut self.graph[i].content)
    }

    /// Adds a state without edges. The caller keeps numbers unique.
    pub(crate) fn insert(&mut self, number: u32, content: Content) {
        let i = self.graph.add_node(Node { number, content });
        self.by_number.insert(number, i);
        if number >= self.next_number {
            self.next_number = number.saturating_add(1);
        }
    }

    /// Removes a state and all its edges.
    pub(crate) fn remove(&mut self, number: u32) {
        if let Some(i) = self.by_number.remove(&number) {
            self.graph.remove_node(i);
        }
    }

    /// Outgoing edges `(outcome, target)`, by outcome.
    pub fn out_edges(&self, number: u32) -> Vec<(u32, u32)> {
        let Some(i) = self.idx(number) else {
            return Vec::new();
        };
        let mut out: Vec<(u32, u32)> = self
            .graph
            .edges_directed(i, Direction::Outgoing)
            .map(|e| (*e.weight(), self.graph[e.target()].number))
            .collect();
        out.sort_unstable();
        out
    }

    /// Incoming edges `(source, outcome)`, sorted; self-loops included.
    pub fn in_edges(&self, number: u32) -> Vec<(u32, u32)> {
        let Some(i) = self.idx(number) else {
            return Vec::new();
        };
        let mut ins: Vec<(u32, u32)> = self
            .graph
            .edges_directed(i, Direction::Incoming)
            .map(|e| (self.graph[e.source()].number, *e.weight()))
            .collect();
        ins.sort_unstable();
        ins
    }

    /// Target of outcome `k` of a state.
    pub fn target(&self, number: u32, k: u32) -> Option<u32> {
        let i = self.idx(number)?;
        self.graph
            .edges_directed(i, Direction::Outgoing)
            .find(|e| *e.weight() == k)
            .map(|e| self.graph[e.target()].number)
    }

    /// Points outcome `k` of `from` at `to`, replacing any edge for `k`.
    pub(crate) fn set_target(&mut self, from: u32, k: u32, to: u32) {
        let (Some(a), Some(b)) = (self.idx(from), self.idx(to)) else {
            return;
        };
        self.clear_outcome(a, k);
        self.graph.add_edge(a, b, k);
    }

    fn clear_outcome(&mut self, a: NodeIndex, k: u32) {
        let old: Vec<_> = self
            .graph
            .edges_directed(a, Direction::Outgoing)
            .filter(|e| *e.weight() == k)
            .map(|e| e.id())
            .collect();
        for e in old {
            self.graph.remove_edge(e);
        }
    }

    /// Removes every outgoing edge of a state.
    pub(crate) fn clear_out_edges(&mut self, number: u32) {
        let Some(a) = self.idx(number) else { return };
        let old: Vec<_> = self
            .graph
            .edges_directed(a, Direction::Outgoing)
            .map(|e| e.id())
            .collect();
        for e in old {
            self.graph.remove_edge(e);
        }
    }

    /// Neighbours ignoring direction, ascending, without the state itself.
    pub fn undirected_neighbours(&self, number: u32) -> Vec<u32> {
        let Some(i) = self.idx(number) else {
            return Vec::new();
        };
        let set: BTreeSet<u32> = self
            .graph
            .neighbors_undirected(i)
            .map(|j| self.graph[j].number)
            .filter(|&n| n != number)
            .collect();
        set.into_iter().collect()
    }

    /// States reachable from the start along directed edges (start included).
    pub fn reachable(&self) -> BTreeSet<u32> {
        let mut seen = BTreeSet::new();
        if !self.contains(self.start) {
            return seen;
        }
        let mut queue = VecDeque::from([self.start]);
        seen.insert(self.start);
        while let Some(n) = queue.pop_front() {
            for (_, t) in self.out_edges(n) {
                if seen.insert(t) {
                    queue.push_back(t);
                }
            }
        }
        seen
    }

    /// Checks the invariants: one edge per wired outcome, gene counts and
    /// ranges, a live start, and (with `require_reachable`) every state
    /// reachable from the start.
    pub fn check(&self, shape: &Shape, require_reachable: bool) -> Result<(), String> {
        if self.is_empty() {
            return Err("the automaton has no states".into());
        }
        if !self.contains(self.start) {
            return Err(format!("start state {} does not exist", self.start));
        }
        for (&n, &i) in &self.by_number {
            let node = &self.graph[i];
            if node.number != n {
                return Err(format!("state {n} is filed under the wrong number"));
            }
            if n >= self.next_number {
                return Err(format!("state {n} is not below the number counter"));
            }
            let skill = node.content.skill.0 as usize;
            if skill >= shape.n_skills() {
                return Err(format!("state {n} has unknown skill {skill}"));
            }
            if node.content.genes.len() != shape.genes[skill] {
                return Err(format!(
                    "state {n} has {} genes, its skill needs {}",
                    node.content.genes.len(),
                    shape.genes[skill]
                ));
            }
            if node.content.genes.iter().any(|g| !(0.0..=1.0).contains(g)) {
                return Err(format!("state {n} has a gene outside [0, 1]"));
            }
            let outs = self.out_edges(n);
            let want: Vec<u32> = (0..shape.degrees[skill] as u32).collect();
            let have: Vec<u32> = outs.iter().map(|&(k, _)| k).collect();
            if have != want {
                return Err(format!(
                    "state {n} has transitions for outcomes {have:?}, expected {want:?}"
                ));
            }
        }
        if require_reachable {
            let reach = self.reachable();
            if reach.len() != self.len() {
                return Err(format!(
                    "{} of {} states are unreachable from the start",
                    self.len() - reach.len(),
                    self.len()
                ));
            }
        }
        Ok(())
    }

    /// The serialisable form.
    pub fn to_data(&self) -> GenomeData {
        let states = self
            .by_number
            .iter()
            .map(|(&n, &i)| StateData {
                number: n,
                skill: self.graph[i].content.skill,
                genes: self.graph[i].content.genes.clone(),
                next: self.out_edges(n).into_iter().map(|(_, t)| t).collect(),
            })
            .collect();
        GenomeData {
            start: self.start,
            next_number: self.next_number,
            states,
        }
    }

    /// Rebuilds a genome; checks that numbers are unique and targets exist
    /// (skill-specific checks need a [`Shape`]: see [`Genome::check`]).
    pub fn from_data(data: &GenomeData) -> Result<Genome, String> {
        let mut g = Genome::empty(data.next_number);
        for s in &data.states {
            if g.contains(s.number) {
                return Err(format!("state number {} appears twice", s.number));
            }
            if s.number >= data.next_number {
                return Err(format!(
                    "state number {} is not below next_number {}",
                    s.number, data.next_number
                ));
            }
            g.insert(
                s.number,
                Content {
                    skill: s.skill,
                    genes: s.genes.clone(),
                },
            );
        }
        for s in &data.states {
            for (k, &t) in s.next.iter().enumerate() {
                if !g.contains(t) {
                    return Err(format!("state {} leads to missing state {t}", s.number));
                }
                g.set_target(s.number, k as u32, t);
            }
        }
        if !g.contains(data.start) {
            return Err(format!("start state {} does not exist", data.start));
        }
        g.start = data.start;
        Ok(g)
    }

    /// The automaton: states by ascending number, transitions by outcome
    /// index, skills by their table row (`shape` maps each pick to it),
    /// parameter values in units (the one place genes become values).
    pub fn to_fsa(&self, name: &str, shape: &Shape, exits: &[String]) -> Fsa {
        let index: BTreeMap<u32, u32> = self
            .by_number
            .keys()
            .enumerate()
            .map(|(i, &n)| (n, i as u32))
            .collect();
        let states = self
            .by_number
            .iter()
            .map(|(&n, &i)| State {
                number: n,
                skill: shape
                    .id(self.graph[i].content.skill)
                    .unwrap_or(SkillId(u32::MAX)),
                values: shape.decode(self.graph[i].content.skill, &self.graph[i].content.genes),
                next: self
                    .out_edges(n)
                    .into_iter()
                    .map(|(_, t)| Target::State(index[&t]))
                    .collect(),
                name: None,
            })
            .collect();
        Fsa {
            name: name.to_string(),
            exits: exits.to_vec(),
            start: index.get(&self.start).copied().unwrap_or(0),
            states,
        }
    }

    /// A genome from an automaton (to seed or continue a search). Every
    /// transition must lead to a state; names are dropped, numbers kept;
    /// values become the genes that map back to them.
    pub fn from_fsa(fsa: &Fsa, shape: &Shape) -> Result<Genome, String> {
        let mut states = Vec::with_capacity(fsa.states.len());
        for s in &fsa.states {
            let mut next = Vec::with_capacity(s.next.len());
            for t in &s.next {
                match t {
                    Target::State(i) => {
                        let target = fsa
                            .states
                            .get(*i as usize)
                            .ok_or_else(|| format!("state {} leads to missing state", s.number))?;
                        next.push(target.number);
                    }
                    Target::Exit(_) => {
                        return Err(format!(
                        "state {} wires an outcome straight to an exit, which a genome cannot hold",
                        s.number
                    ))
                    }
                }
            }
            let skill = shape.pick(s.skill).ok_or_else(|| {
                format!(
                    "state {} uses skill {}, which the search does not use",
                    s.number, s.skill.0
                )
            })?;
            states.push(StateData {
                number: s.number,
                skill,
                genes: shape.encode(skill, &s.values),
                next,
            });
        }
        let start = fsa
            .states
            .get(fsa.start as usize)
            .ok_or("the start state does not exist")?
            .number;
        let next_number = states
            .iter()
            .map(|s| s.number.saturating_add(1))
            .max()
            .unwrap_or(0);
        states.sort_by_key(|s| s.number);
        let g = Genome::from_data(&GenomeData {
            start,
            next_number,
            states,
        })?;
        g.check(shape, false)?;
        Ok(g)
    }
}
