//! Genome operators: initialisation, mutation (add, remove, start, big change, re-route, genes), crossover, pruning.
//!
//! Crossover swaps whole states, so a discrete gene always stays at the
//! centre of one of its bins.
//!
//! These follow the paper-time Graph-Evolve operators (original-system.md
//! §2.2–2.5). Where the original has a quirk, the sound behaviour is the
//! default and the faithful one a setting; docs/search.md lists each choice.
//! After every public operator the invariants of [`Genome::check`] hold
//! (with `prune: always`).

use crate::evolve::genome::{Content, Genome, Pick, Shape};
use crate::fsa::param::{bin, centre};
use crate::rng::Rng;
use crate::settings::{GeneMutation, Pairing, Prune, Settings};
use rand::Rng as _;
use rand_distr::StandardNormal;
use std::collections::{BTreeMap, BTreeSet, VecDeque};

fn flip(rng: &mut Rng, p: f64) -> bool {
    // Always draw, so a rate of 0 or 1 does not shift later draws.
    rng.random::<f64>() < p
}

fn pick<T: Copy>(rng: &mut Rng, items: &[T]) -> Option<T> {
    if items.is_empty() {
        None
    } else {
        Some(items[rng.random_range(0..items.len())])
    }
}

fn fresh_content(shape: &Shape, rng: &mut Rng) -> Content {
    let skill = rng.random_range(0..shape.n_skills());
    let levels = shape.levels.get(skill).map_or(&[][..], Vec::as_slice);
    // One U(0,1) draw per gene whatever its kind (a discrete gene takes the
    // centre of the bin it falls in), so real-only skills draw as before.
    let genes = (0..shape.genes[skill])
        .map(|i| snap(rng.random::<f64>(), levels.get(i).copied().unwrap_or(0)))
        .collect();
    Content {
        skill: Pick(skill as u32),
        genes,
    }
}

fn degree(g: &Genome, shape: &Shape, n: u32) -> u32 {
    g.content(n)
        .map(|c| shape.degrees[c.skill.0 as usize] as u32)
        .unwrap_or(0)
}

/// Gives every outcome of `n` a uniformly random target (itself included).
fn wire_randomly(g: &mut Genome, shape: &Shape, n: u32, rng: &mut Rng) {
    let all = g.numbers();
    for k in 0..degree(g, shape, n) {
        if let Some(t) = pick(rng, &all) {
            g.set_target(n, k, t);
        }
    }
}

/// A random genome (§2.2): `n_states` states of uniformly random skills with
/// U(0,1) genes, each outcome wired to a uniformly random state, a random
/// start, then pruning.
pub fn random_genome(shape: &Shape, n_states: usize, settings: &Settings, rng: &mut Rng) -> Genome {
    let n_states = n_states.max(1);
    let mut g = Genome::empty(0);
    for _ in 0..n_states {
        let number = g.take_number();
        let content = fresh_content(shape, rng);
        g.insert(number, content);
    }
    let all = g.numbers();
    for &n in &all {
        for k in 0..degree(&g, shape, n) {
            if let Some(t) = pick(rng, &all) {
                g.set_target(n, k, t);
            }
        }
    }
    select_random_start(&mut g, rng);
    prune(&mut g, settings.prune);
    g
}

/// §2.3: uniform among states with an edge to another state, else among all.
pub fn select_random_start(g: &mut Genome, rng: &mut Rng) {
    let all = g.numbers();
    let good: Vec<u32> = all
        .iter()
        .copied()
        .filter(|&n| g.out_edges(n).iter().any(|&(_, t)| t != n))
        .collect();
    let from = if good.is_empty() { &all } else { &good };
    if let Some(s) = pick(rng, from) {
        g.set_start(s);
    }
}

/// Re-selects the start if it is gone or leads only to itself (the original's
/// two checks, "no out-edge" and "only self-loops", folded into one).
pub fn fix_start(g: &mut Genome, rng: &mut Rng) {
    let s = g.start();
    if !g.contains(s) || g.out_edges(s).iter().all(|&(_, t)| t == s) {
        select_random_start(g, rng);
    }
}

/// Removes the states unreachable from the start. `Prune::Original` keeps
/// them when at most 2 states are reachable (the original's rule).
pub fn prune(g: &mut Genome, mode: Prune) {
    let reach = g.reachable();
    if mode == Prune::Original && reach.len() <= 2 {
        return;
    }
    for n in g.numbers() {
        if !reach.contains(&n) {
            g.remove(n);
        }
    }
}

/// §2.4 add: a new state with the next number, a random skill and genes; one
/// incoming edge of a uniformly chosen state with in-degree ≥ 2 is split off
/// to it (so the donor stays reachable more often); then its own outcomes
/// are wired at random. Skipped when the genome has `max_states` states.
pub fn add_state(g: &mut Genome, shape: &Shape, max_states: usize, rng: &mut Rng) {
    if max_states > 0 && g.len() >= max_states {
        return;
    }
    let content = fresh_content(shape, rng);
    let number = g.take_number();
    g.insert(number, content);
    let crowded: Vec<u32> = g
        .numbers()
        .into_iter()
        .filter(|&n| g.in_edges(n).len() >= 2)
        .collect();
    if let Some(c) = pick(rng, &crowded) {
        let ins = g.in_edges(c);
        if let Some((src, k)) = pick(rng, &ins) {
            g.set_target(src, k, number);
        }
    }
    wire_randomly(g, shape, number, rng);
}

/// §2.4 remove: a uniformly chosen state (the start too) is deleted; each
/// edge that led to it from another state is re-pointed at a uniformly
/// random survivor. No-op with 2 states or fewer.
pub fn remove_state(g: &mut Genome, rng: &mut Rng) {
    if g.len() <= 2 {
        return;
    }
    let all = g.numbers();
    let Some(v) = pick(rng, &all) else { return };
    let ins: Vec<(u32, u32)> = g.in_edges(v).into_iter().filter(|&(s, _)| s != v).collect();
    g.remove(v);
    let rest = g.numbers();
    for (src, k) in ins {
        if let Some(t) = pick(rng, &rest) {
            g.set_target(src, k, t);
        }
    }
    if g.start() == v {
        select_random_start(g, rng);
    }
}

/// A gene of a discrete kind with `levels` values (0: a real gene, kept as it is)
/// moved to the centre of its bin.
fn snap(g: f64, levels: u64) -> f64 {
    if levels == 0 {
        g
    } else {
        centre(bin(g, levels), levels)
    }
}

/// Gene mutation (Pyevolve's two regimes or independent genes): a real gene
/// takes a Gaussian step, clamped to [0, 1]; a discrete gene (`levels[i]`
/// values, 0 for a real gene or past the end) takes another of its values,
/// uniformly among the others.
pub fn mutate_genes(
    genes: &mut [f64],
    levels: &[u64],
    rate: f64,
    sigma: f64,
    mode: GeneMutation,
    rng: &mut Rng,
) {
    let len = genes.len();
    if len == 0 {
        return;
    }
    let expected = rate * len as f64;
    let bump = |g: &mut f64, levels: u64, rng: &mut Rng| {
        if levels == 0 {
            let z: f64 = rng.sample(StandardNormal);
            *g = (*g + z * sigma).clamp(0.0, 1.0);
        } else if levels > 1 {
            let k = bin(*g, levels);
            let mut other = rng.random_range(0..levels - 1);
            if other >= k {
                other += 1;
            }
            *g = centre(other, levels);
        }
    };
    let level = |i: usize| levels.get(i).copied().unwrap_or(0);
    if mode == GeneMutation::Independent || expected < 1.0 {
        for (i, g) in genes.iter_mut().enumerate() {
            if flip(rng, rate) {
                bump(g, level(i), rng);
            }
        }
    } else {
        for _ in 0..expected.round() as usize {
            let i = rng.random_range(0..len);
            bump(&mut genes[i], level(i), rng);
        }
    }
}

/// §2.4 mutate_node: with `big_change_rate` a new skill, fresh genes and fresh
/// transitions; otherwise (with `reroute_rate`) one transition re-routed to
/// a random state, then the genes mutated. Unlike the original, genes are
/// mutated even when the state has no transitions.
pub fn mutate_state(g: &mut Genome, shape: &Shape, n: u32, s: &Settings, rng: &mut Rng) {
    if !g.contains(n) {
        return;
    }
    if flip(rng, s.big_change_rate) {
        let content = fresh_content(shape, rng);
        if let Some(c) = g.content_mut(n) {
            *c = content;
        }
        g.clear_out_edges(n);
        wire_randomly(g, shape, n, rng);
    } else {
        let outs = g.out_edges(n);
        if !outs.is_empty() && flip(rng, s.reroute_rate) {
            let all = g.numbers();
            let (k, _) = outs[rng.random_range(0..outs.len())];
            if let Some(t) = pick(rng, &all) {
                g.set_target(n, k, t);
            }
        }
        if let Some(c) = g.content_mut(n) {
            let levels = shape
                .levels
                .get(c.skill.0 as usize)
                .map_or(&[][..], Vec::as_slice);
            mutate_genes(
                &mut c.genes,
                levels,
                s.gene_rate,
                s.gene_sigma,
                s.gene_mutation,
                rng,
            );
        }
    }
}

/// The whole mutation of one child (§2.4): add, remove, per-state mutation,
/// start change, then start fix and pruning.
pub fn mutate(g: &mut Genome, shape: &Shape, s: &Settings, rng: &mut Rng) {
    if flip(rng, s.add_state_rate) {
        add_state(g, shape, s.max_states, rng);
    }
    if flip(rng, s.remove_state_rate) {
        remove_state(g, rng);
    }
    for n in g.numbers() {
        if flip(rng, s.mutation_rate) {
            mutate_state(g, shape, n, s, rng);
        }
    }
    if flip(rng, s.start_change_rate) || !g.contains(g.start()) {
        select_random_start(g, rng);
    }
    fix_start(g, rng);
    prune(g, s.prune);
}

/// The first `k` states found by breadth-first search from a random source,
/// ignoring edge direction, neighbours in ascending number. `None` if fewer
/// than `k` states are connected to the source.
fn bfs_pick(g: &Genome, k: usize, rng: &mut Rng) -> Option<Vec<u32>> {
    let all = g.numbers();
    let source = pick(rng, &all)?;
    let mut order = vec![source];
    let mut seen = BTreeSet::from([source]);
    let mut queue = VecDeque::from([source]);
    while let Some(n) = queue.pop_front() {
        if order.len() >= k {
            break;
        }
        for m in g.undirected_neighbours(n) {
            if seen.insert(m) {
                order.push(m);
                queue.push_back(m);
            }
        }
    }
    if order.len() < k {
        return None;
    }
    order.truncate(k);
    Some(order)
}

/// Edges `(from, outcome, to)` with both ends in `set`.
fn internal_edges(g: &Genome, set: &[u32]) -> Vec<(u32, u32, u32)> {
    let members: BTreeSet<u32> = set.iter().copied().collect();
    let mut out = Vec::new();
    for &u in set {
        for (k, v) in g.out_edges(u) {
            if members.contains(&v) {
                out.push((u, k, v));
            }
        }
    }
    out
}

/// Gives every missing outcome of the listed states a random target.
fn fix_out_edges(g: &mut Genome, shape: &Shape, set: &[u32], rng: &mut Rng) {
    let all = g.numbers();
    for &n in set {
        for k in 0..degree(g, shape, n) {
            if g.target(n, k).is_none() {
                if let Some(t) = pick(rng, &all) {
                    g.set_target(n, k, t);
                }
            }
        }
    }
}

/// §2.5 crossover of BFS neighbourhoods: k states around a random source in
/// each parent swap their contents pairwise, carry their internal edges
/// over, and get random targets for the outcomes left open. The children
/// are pruned here (the original left it to the mutation that follows), so
/// the invariants hold after crossover too.
pub fn crossover(
    mom: &Genome,
    dad: &Genome,
    shape: &Shape,
    s: &Settings,
    rng: &mut Rng,
) -> (Genome, Genome) {
    let mut c1 = mom.clone();
    let mut c2 = dad.clone();
    let max_k = (c1.len().min(c2.len()) / 2).max(1);
    let k = rng.random_range(1..=max_k);
    let s1 = bfs_pick(&c1, k, rng);
    let s2 = bfs_pick(&c2, k, rng);
    let (Some(mut s1), Some(mut s2)) = (s1, s2) else {
        return (c1, c2);
    };
    if s.crossover_pairing == Pairing::Number {
        s1.sort_unstable();
        s2.sort_unstable();
    }
    let int1 = internal_edges(&c1, &s1);
    let int2 = internal_edges(&c2, &s2);
    for &n in &s1 {
        c1.clear_out_edges(n);
    }
    for &n in &s2 {
        c2.clear_out_edges(n);
    }
    for (&a, &b) in s1.iter().zip(&s2) {
        let ca = c1.content(a).cloned();
        let cb = c2.content(b).cloned();
        if let (Some(ca), Some(cb)) = (ca, cb) {
            if let Some(x) = c1.content_mut(a) {
                *x = cb;
            }
            if let Some(x) = c2.content_mut(b) {
                *x = ca;
            }
        }
    }
    let to1: BTreeMap<u32, u32> = s2.iter().copied().zip(s1.iter().copied()).collect();
    let to2: BTreeMap<u32, u32> = s1.iter().copied().zip(s2.iter().copied()).collect();
    for (u, k, v) in int2 {
        c1.set_target(to1[&u], k, to1[&v]);
    }
    for (u, k, v) in int1 {
        c2.set_target(to2[&u], k, to2[&v]);
    }
    fix_out_edges(&mut c1, shape, &s1, rng);
    fix_out_edges(&mut c2, shape, &s2, rng);
    fix_start(&mut c1, rng);
    fix_start(&mut c2, rng);
    prune(&mut c1, s.prune);
    prune(&mut c2, s.prune);
    (c1, c2)
}
