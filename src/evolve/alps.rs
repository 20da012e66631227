//! The age-layered population structure (ALPS, Hornby 2006), a search option
//! (`age_layers: L`, `age_gap: G`): the layers of an island, the ages of its
//! automata, who moves up a layer, and the plan of an island's next
//! generation (elites, children and fresh automata, with their ages). The
//! generational loop (src/evolve/search.rs) breeds and scores what the plan
//! says; it keeps the ages beside the population (`RunState::ages`).
//!
//! Why: a single run's structures converge early, and a new structure cannot
//! compete with automata tuned for hundreds of generations. ALPS lets fresh
//! random automata in at the bottom every G generations and makes them
//! compete only with automata of about their age.
//!
//! An automaton's age is the number of generations since its oldest random
//! ancestor was drawn: 0 when drawn, +1 each generation it survives as an
//! elite, and a child's is its older parent's + 1. Each island of each run
//! is split into L equal layers (the first ones one larger when it does not
//! divide); layer i admits ages below G × 1, 2, 4, 9, 16, 25, … (Hornby's
//! polynomial scheme; the top layer admits any age). Before a generation is
//! bred, from the top layer down, the automata too old for their layer (all
//! of the bottom layer when it is drawn afresh) leave it: each, best first,
//! takes a free place in the layer above or replaces that layer's worst if it
//! is at least as good, else it is dropped. So the best of an island only
//! ever moves up and is never lost. Each layer then keeps its best
//! (elitism × layer / island, rounded up, at least 1 with elitism > 0) and
//! breeds the rest from its own and the lower layer's automata; every G
//! generations the bottom layer is instead drawn afresh, as the first
//! generation is drawn, from the streams `[ALPS, generation, index in run]`
//! (`search::fresh_genomes`, passed in as a closure so that this module
//! does not import the loop).

use crate::evolve::genome::Genome;
use crate::evolve::stats::Individual;
use crate::settings::{ElitismMode, Settings};
use std::ops::Range;

/// Whether the settings ask for age layers.
pub fn on(s: &Settings) -> bool {
    s.age_layers > 1
}

/// What the settings table cannot say about ALPS settings.
pub fn validate(s: &Settings) -> Result<(), String> {
    if !on(s) {
        return Ok(());
    }
    if s.elitism_mode == ElitismMode::Original {
        return Err(
            "age_layers needs elitism_mode `copy` (each layer keeps its own elites)".into(),
        );
    }
    let per_island = s.population / s.islands.max(1);
    if per_island < 2 * s.age_layers {
        return Err(format!(
            "age_layers = {} needs at least {} individuals per island (population {} over {} island(s))",
            s.age_layers,
            2 * s.age_layers,
            s.population,
            s.islands.max(1)
        ));
    }
    Ok(())
}

/// Hornby's polynomial scheme: 1, 2, 4, 9, 16, 25, … age gaps.
fn scale(layer: usize) -> u64 {
    match layer {
        0 => 1,
        1 => 2,
        i => (i * i) as u64,
    }
}

/// The ages layer `layer` of `layers` admits are those below this (none for the top layer).
pub fn age_limit(layer: usize, layers: usize, gap: u64) -> Option<u64> {
    (layer + 1 < layers).then(|| scale(layer).saturating_mul(gap))
}

/// The bottom layer is drawn afresh in generation `g`.
pub fn refreshes(s: &Settings, g: u64) -> bool {
    g > 0 && g.is_multiple_of(s.age_gap.max(1))
}

/// The layers of an island: `layers` contiguous slices, the first
/// `len % layers` one longer.
pub fn layer_ranges(island: Range<usize>, layers: usize) -> Vec<Range<usize>> {
    let n = layers.max(1);
    let (base, extra) = (island.len() / n, island.len() % n);
    let mut start = island.start;
    (0..n)
        .map(|j| {
            let len = base + usize::from(j < extra);
            let r = start..start + len;
            start += len;
            r
        })
        .collect()
}

/// Positions of `members` by fitness, best first; ties keep the earlier first.
fn ranked(old: &[Individual], members: &[usize]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..members.len()).collect();
    order.sort_by(|&a, &b| old[members[b]].fitness.total_cmp(&old[members[a]].fitness));
    order
}

/// Who is in each layer of `island` once the automata too old for their
/// layer have moved up or been dropped (indices into `old`), for generation
/// `g`; `ages` are those of `old`.
pub fn settle(
    old: &[Individual],
    ages: &[u64],
    island: Range<usize>,
    s: &Settings,
    g: u64,
) -> Vec<Vec<usize>> {
    let ranges = layer_ranges(island, s.age_layers);
    let n = ranges.len();
    let mut members: Vec<Vec<usize>> = ranges.iter().map(|r| r.clone().collect()).collect();
    let refresh = refreshes(s, g);
    for i in (0..n.saturating_sub(1)).rev() {
        let limit = age_limit(i, n, s.age_gap).unwrap_or(u64::MAX);
        let leaves = |x: usize| (i == 0 && refresh) || ages[x].saturating_add(1) >= limit;
        let (leaving, staying): (Vec<usize>, Vec<usize>) =
            members[i].iter().partition(|&&x| leaves(x));
        members[i] = staying;
        let cap = ranges[i + 1].len();
        for pos in ranked(old, &leaving) {
            let x = leaving[pos];
            let above = &mut members[i + 1];
            if above.len() < cap {
                above.push(x);
                continue;
            }
            // An empty layer (settings changed mid-run) takes no one.
            let Some(&worst) = ranked(old, above).last() else {
                continue;
            };
            if old[x].fitness >= old[above[worst]].fitness {
                above[worst] = x;
            }
        }
    }
    members
}

/// One island's next generation, in population order: genomes, the scores
/// of those that keep theirs, and ages.
#[derive(Debug, Default)]
pub struct Plan {
    pub genomes: Vec<Genome>,
    pub kept: Vec<Option<f64>>,
    pub ages: Vec<u64>,
    /// Breeding pairs used (their streams are `first_pair..first_pair + pairs`).
    pub pairs: usize,
}

/// What every island of a generation is planned from.
pub struct Context<'a> {
    /// The current population, and its ages.
    pub old: &'a [Individual],
    pub ages: &'a [u64],
    pub s: &'a Settings,
    /// The generation being planned.
    pub g: u64,
}

/// Plans the next generation of `island` (a slice of `cx.old`, in the run
/// that starts at `run_start`). `breed(pool, first_pair, count)` breeds
/// `count` children from `pool`, each with the positions of its parents in
/// `pool`; `fresh(first, count)` draws `count` random automata for the
/// places `first..` of the run.
pub fn plan_island(
    cx: &Context<'_>,
    island: Range<usize>,
    run_start: usize,
    first_pair: usize,
    breed: impl Fn(&[Individual], usize, usize) -> Vec<(Genome, [usize; 2])>,
    fresh: impl Fn(usize, usize) -> Vec<Genome>,
) -> Plan {
    let Context { old, ages, s, g } = *cx;
    let ranges = layer_ranges(island.clone(), s.age_layers);
    let members = settle(old, ages, island.clone(), s, g);
    let mut plan = Plan::default();
    for (i, range) in ranges.iter().enumerate() {
        let cap = range.len();
        let mine = &members[i];
        let pool: Vec<usize> = if i == 0 {
            mine.clone()
        } else {
            mine.iter().chain(&members[i - 1]).copied().collect()
        };
        if (i == 0 && refreshes(s, g)) || pool.is_empty() {
            plan.genomes.extend(fresh(range.start - run_start, cap));
            plan.kept.extend(std::iter::repeat_n(None, cap));
            plan.ages.extend(std::iter::repeat_n(0, cap));
            continue;
        }
        let e = if s.elitism == 0 || cap < 2 {
            0
        } else {
            (s.elitism * cap)
                .div_ceil(island.len().max(1))
                .clamp(1, cap - 1)
                .min(mine.len())
        };
        for &pos in &ranked(old, mine)[..e] {
            let x = mine[pos];
            plan.genomes.push(old[x].genome.clone());
            plan.kept
                .push((!s.elite_reevaluate).then_some(old[x].fitness));
            plan.ages.push(ages[x].saturating_add(1));
        }
        let count = cap - e;
        let parents: Vec<Individual> = pool.iter().map(|&x| old[x].clone()).collect();
        for (child, [mom, dad]) in breed(&parents, first_pair + plan.pairs, count) {
            plan.genomes.push(child);
            plan.kept.push(None);
            plan.ages
                .push(ages[pool[mom]].max(ages[pool[dad]]).saturating_add(1));
        }
        plan.pairs += count.div_ceil(2);
    }
    plan
}
