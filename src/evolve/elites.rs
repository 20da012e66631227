//! A MAP-Elites archive (Mouret & Clune 2015), a search option
//! (`map_elites: A`, `cell_states: C`): the behaviour cell of an automaton,
//! the archive of an island (the best automaton of each cell), and the plan
//! of the island's next generation (the archive, then children bred from
//! it). The generational loop (src/evolve/search.rs) breeds and scores what
//! the plan says.
//!
//! Why: a single run's population converges on one structure early (see
//! docs/search.md §8); an archive keeps the best automaton of every kind of
//! structure, so a structure that is poor until its weights are tuned is
//! not crowded out by the leading one.
//!
//! The cell of an automaton is, for each skill, the octave of the count of
//! its reachable states of that skill (none, 1, 2–3, 4–7, …), capped at C
//! (so a spec with K skills has at most (C + 1)^K cells): "which skills it
//! uses, and how much". It is read off the genome, so it costs no trials.
//!
//! The archive is not kept beside the population: it is the population's
//! best of each cell. Every individual of a generation is scored on that
//! generation's common trials, so the archive's members and the children
//! that compete with them for a cell are compared on the same worlds (an
//! archive of old scores would keep the luckiest, since scores are noisy).
//! Each generation an island keeps its A best cells' elites (re-scored, as
//! elites are, with `elite_reevaluate`) and fills the rest of its places
//! with children whose parents are selected from the archive by the
//! settings' selection (`tournament_size: 1` is MAP-Elites' uniform choice).

use crate::evolve::genome::{Genome, Shape};
use crate::evolve::stats::Individual;
use crate::settings::{ElitismMode, Settings};
use std::collections::BTreeMap;
use std::ops::Range;

/// Whether the settings ask for an archive.
pub fn on(s: &Settings) -> bool {
    s.map_elites > 0
}

/// What the settings table cannot say about archive settings.
pub fn validate(s: &Settings) -> Result<(), String> {
    if !on(s) {
        return Ok(());
    }
    if s.elitism_mode == ElitismMode::Original {
        return Err("map_elites needs elitism_mode `copy` (the archive is kept as elites)".into());
    }
    if s.age_layers > 1 {
        return Err("map_elites and age_layers are two population structures: choose one".into());
    }
    Ok(())
}

/// The cell of `genome`: per skill, the octave of its count of reachable
/// states of that skill (0 for none, 1 for one, 2 for 2–3, 3 for 4–7, …),
/// at most `cap`. Octaves, because a good explorer has some twenty states
/// and a difference of one state matters less the more there are.
pub fn cell(genome: &Genome, shape: &Shape, cap: usize) -> Vec<u8> {
    let mut counts = vec![0u32; shape.n_skills()];
    for n in genome.reachable() {
        if let Some(c) = genome.content(n) {
            if let Some(slot) = counts.get_mut(c.skill.0 as usize) {
                *slot += 1;
            }
        }
    }
    let cap = cap.min(u8::MAX as usize) as u32;
    counts
        .into_iter()
        .map(|c| ((u32::BITS - c.leading_zeros()).min(cap)) as u8)
        .collect()
}

/// The archive of `island` (indices into `old`): the best of each cell
/// (ties to the earlier), the `limit` best cells, best first (ties to the
/// earlier individual). With `cap` 0 there are no cells: the archive is
/// the `limit` best automata.
pub fn archive(
    old: &[Individual],
    island: Range<usize>,
    shape: &Shape,
    cap: usize,
    limit: usize,
) -> Vec<usize> {
    let mut best: BTreeMap<Vec<u8>, usize> = BTreeMap::new();
    for i in island {
        // `cap` 0: no cells, each automaton its own (the ablation of docs/search.md §9).
        let key = if cap == 0 {
            i.to_le_bytes().to_vec()
        } else {
            cell(&old[i].genome, shape, cap)
        };
        match best.get(&key) {
            Some(&j) if old[j].fitness >= old[i].fitness => {}
            _ => {
                best.insert(key, i);
            }
        }
    }
    let mut elites: Vec<usize> = best.into_values().collect();
    elites.sort_by(|&a, &b| old[b].fitness.total_cmp(&old[a].fitness).then(a.cmp(&b)));
    elites.truncate(limit);
    elites
}

/// One island's next generation, in population order: genomes, and the
/// scores of those that keep theirs.
#[derive(Debug, Default)]
pub struct Plan {
    pub genomes: Vec<Genome>,
    pub kept: Vec<Option<f64>>,
    /// Breeding pairs used (their streams are `first_pair..first_pair + pairs`).
    pub pairs: usize,
}

/// Plans the next generation of `island` (a slice of `old`).
/// `breed(pool, first_pair, count)` breeds `count` children from `pool`.
pub fn plan_island(
    old: &[Individual],
    island: Range<usize>,
    shape: &Shape,
    s: &Settings,
    first_pair: usize,
    breed: impl Fn(&[Individual], usize, usize) -> Vec<Genome>,
) -> Plan {
    let len = island.len();
    // An archive fills at most half an island, so that a small island
    // still breeds (with 16, an archive of 10 leaves 6 children a
    // generation, too few: measured, a 40-generation run found nothing).
    let limit = s.map_elites.min(len / 2).max(1);
    let elites = archive(old, island, shape, s.cell_states, limit);
    let mut plan = Plan::default();
    for &x in &elites {
        plan.genomes.push(old[x].genome.clone());
        plan.kept
            .push((!s.elite_reevaluate).then_some(old[x].fitness));
    }
    let pool: Vec<Individual> = elites.iter().map(|&x| old[x].clone()).collect();
    let count = len - elites.len();
    plan.genomes.extend(breed(&pool, first_pair, count));
    plan.kept.extend(std::iter::repeat_n(None, count));
    plan.pairs = count.div_ceil(2);
    plan
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evolve::genome::{GenomeData, Pick, StateData};

    fn shape(skills: usize) -> Shape {
        Shape {
            degrees: vec![1; skills],
            genes: vec![0; skills],
            levels: vec![Vec::new(); skills],
            ids: Vec::new(),
            sigs: Vec::new(),
        }
    }

    /// A chain of states with these skills, the last leading to itself,
    /// and one unreachable state of skill 2.
    fn chain(skills: &[u32]) -> Genome {
        let n = skills.len() as u32;
        let mut states: Vec<StateData> = skills
            .iter()
            .enumerate()
            .map(|(i, &k)| StateData {
                number: i as u32,
                skill: Pick(k),
                genes: Vec::new(),
                next: vec![(i as u32 + 1).min(n - 1)],
            })
            .collect();
        states.push(StateData {
            number: n,
            skill: Pick(2),
            genes: Vec::new(),
            next: vec![0],
        });
        Genome::from_data(&GenomeData {
            start: 0,
            next_number: n + 1,
            states,
        })
        .unwrap()
    }

    #[test]
    fn a_cell_is_the_octave_of_each_skills_reachable_states() {
        let s = shape(3);
        // Skill 0: 1 state, skill 1: 5 states (octave 3: 4–7), skill 2: only unreachable.
        let g = chain(&[0, 1, 1, 1, 1, 1]);
        assert_eq!(cell(&g, &s, 6), vec![1, 3, 0]);
        assert_eq!(cell(&g, &s, 2), vec![1, 2, 0]);
        let g = chain(&[1, 1, 0, 0, 0]);
        assert_eq!(cell(&g, &s, 6), vec![2, 2, 0]);
    }
}
