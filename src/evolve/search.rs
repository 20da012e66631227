//! The generational loop: selection, elitism, parallel evaluation on common random numbers, statistics, checkpoints.
//!
//! Randomness: generation 0's genome `i` comes from `stream(seed, [INIT, i])`;
//! the pair `p` bred for generation `g` from `stream(seed, [BREED, g, p])`
//! (selection, crossover and mutation of that pair); trial `t` of generation
//! `g` from `stream(seed, [TRIAL, g, t])`, the same for every individual
//! (common random numbers; without them `[TRIAL, g, i, t]`). So a run is a
//! pure function of its settings and problem, whatever the thread count, and
//! a checkpoint (the population after a generation) resumes to the same end.

use crate::evolve::evaluation::{evaluate, run_trials, run_trials_from};
use crate::evolve::genome::{Genome, Shape};
use crate::evolve::islands::Exchange;
use crate::evolve::operators;
use crate::evolve::problem::Problem;
use crate::evolve::stats::{GenerationStats, Individual, IslandStats};
use crate::fsa::{Fsa, SkillSig};
use crate::rng::{self, Rng};
use crate::settings::{ElitismMode, Selection, Settings};
use rand::Rng as _;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// First path entries of the search's random streams.
pub mod tag {
    /// Generation-0 genomes: `[INIT, individual]`.
    pub const INIT: u64 = 1;
    /// Breeding: `[BREED, generation, pair]`.
    pub const BREED: u64 = 2;
    /// Training trials: `[TRIAL, generation, trial]` (or `[TRIAL, generation, individual, trial]`).
    pub const TRIAL: u64 = 3;
    /// The final re-test of candidates: `[VALIDATE, trial]`.
    pub const VALIDATE: u64 = 4;
    /// Held-out tests (`fsac eval`, research): `[TEST, trial]`; never used by the search.
    pub const TEST: u64 = 5;
}

/// Version of the checkpoint format (2: skills carry their table row and
/// parameter names).
pub const CHECKPOINT_FORMAT: u32 = 2;

/// Everything needed to continue a run: what a checkpoint holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    pub format: u32,
    pub settings: Settings,
    /// The skill table the run was started with; resuming against another is refused.
    pub skills: Vec<SkillSig>,
    pub exits: Vec<String>,
    /// The generation `population` belongs to (evaluated).
    pub generation: u64,
    /// Empty until generation 0 has been evaluated.
    pub population: Vec<Individual>,
    pub history: Vec<GenerationStats>,
    pub evaluations: u64,
    pub elapsed: f64,
    /// The best of each of the last `final_candidates` generations, oldest first.
    pub recent_best: VecDeque<Individual>,
    /// Per island and generation, with `islands > 1` (absent otherwise, so
    /// one-island checkpoints keep their shape).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub island_history: Vec<IslandStats>,
}

/// The outcome of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    pub best: Genome,
    /// Its score in the last generation it was evaluated in.
    pub fitness: f64,
    /// Its score in the final re-test (`final_candidates > 0`).
    pub validation: Option<f64>,
    /// Candidates re-tested at the end.
    pub candidates: usize,
    pub generation: u64,
    /// The run ended at the stop flag before `generations`.
    pub stopped: bool,
}

/// Pyevolve `LinearScaling` (c = 1.2) of raw scores, exactly as the original
/// computes it, including its condition `min > c·avg − max/c − 1`.
pub fn linear_scaling(raw: &[f64]) -> Vec<f64> {
    const C: f64 = 1.2;
    if raw.is_empty() {
        return Vec::new();
    }
    let max = raw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = raw.iter().copied().fold(f64::INFINITY, f64::min);
    let avg = raw.iter().sum::<f64>() / raw.len() as f64;
    let (a, b) = if avg == max {
        (1.0, 0.0)
    } else if min > C * avg - max / C - 1.0 {
        let delta = max - avg;
        ((C - 1.0) * avg / delta, avg * (max - C * avg) / delta)
    } else {
        let delta = avg - min;
        (avg / delta, -min * avg / delta)
    };
    raw.iter().map(|&f| (f * a + b).max(0.0)).collect()
}

/// Parent selection over one generation, built once per generation.
enum Selector {
    /// Individuals by scaled fitness, descending, with normalised cumulative sums.
    Roulette {
        order: Vec<usize>,
        cumulative: Vec<f64>,
    },
    Tournament {
        fitness: Vec<f64>,
        size: usize,
    },
}

impl Selector {
    fn new(pop: &[Individual], s: &Settings) -> Selector {
        let raw: Vec<f64> = pop.iter().map(|i| i.fitness).collect();
        match s.selection {
            Selection::Tournament => Selector::Tournament {
                fitness: raw,
                size: s.tournament_size.max(1),
            },
            Selection::Roulette => {
                let scaled = linear_scaling(&raw);
                let mut order: Vec<usize> = (0..pop.len()).collect();
                order.sort_by(|&a, &b| scaled[b].total_cmp(&scaled[a]));
                let max = scaled.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let min = scaled.iter().copied().fold(f64::INFINITY, f64::min);
                let n = order.len();
                let mut cumulative = Vec::with_capacity(n);
                let mut total = 0.0;
                for &i in &order {
                    total += scaled[i];
                    cumulative.push(total);
                }
                if max == min || total <= 0.0 {
                    // Pyevolve: a flat population gives a uniform wheel.
                    cumulative = (0..n).map(|i| (i + 1) as f64 / n as f64).collect();
                } else {
                    for c in &mut cumulative {
                        *c /= total;
                    }
                }
                Selector::Roulette { order, cumulative }
            }
        }
    }

    fn select(&self, rng: &mut Rng) -> usize {
        match self {
            Selector::Roulette { order, cumulative } => {
                // Pyevolve: the first slot whose cumulative sum exceeds the cutoff.
                let cutoff = rng.random::<f64>();
                let slot = cumulative.partition_point(|&c| c <= cutoff);
                order[slot.min(order.len() - 1)]
            }
            Selector::Tournament { fitness, size } => {
                let mut best = rng.random_range(0..fitness.len());
                for _ in 1..*size {
                    let c = rng.random_range(0..fitness.len());
                    if fitness[c] > fitness[best] {
                        best = c;
                    }
                }
                best
            }
        }
    }
}

/// Contiguous slices of the population, one per island; the first
/// `population % islands` islands get one more individual.
fn island_ranges(population: usize, islands: usize) -> Vec<std::ops::Range<usize>> {
    let n = islands.clamp(1, (population / 2).max(1));
    let (base, extra) = (population / n, population % n);
    let mut start = 0;
    (0..n)
        .map(|j| {
            let len = base + usize::from(j < extra);
            let r = start..start + len;
            start += len;
            r
        })
        .collect()
}

/// Indices by fitness, best first; ties keep the lower index first.
fn ranking(pop: &[Individual]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..pop.len()).collect();
    order.sort_by(|&a, &b| pop[b].fitness.total_cmp(&pop[a].fitness));
    order
}

fn trial_rng(s: &Settings, generation: u64, individual: usize, trial: usize) -> Rng {
    if s.common_random_numbers {
        rng::stream(s.seed, &[tag::TRIAL, generation, trial as u64])
    } else {
        rng::stream(
            s.seed,
            &[tag::TRIAL, generation, individual as u64, trial as u64],
        )
    }
}

/// The automaton of `genome` for `problem` (its skills by table row).
pub fn automaton<P: Problem>(problem: &P, genome: &Genome, name: &str) -> Fsa {
    genome.to_fsa(name, &Shape::from_skills(problem.skills()), problem.exits())
}

/// Checks what the settings table's bounds cannot express.
/// Tries of a child (or a first-generation automaton) that breaks the
/// problem's rules before the search falls back (`Problem::admissible`).
pub const REDRAWS: usize = 20;

fn admissible<P: Problem>(problem: &P, g: &Genome) -> bool {
    problem.admissible(&automaton(problem, g, "candidate"))
}

/// The first generation: `population` random genomes, each from its own
/// stream. Under a problem that screens, each is drawn again (up to
/// [`REDRAWS`] times) until it keeps the rules, and one that never does is
/// replaced by a copy of one that does; if none does, they stay as drawn
/// (see [`first_generation_admissible`]).
pub fn initial_genomes<P: Problem>(problem: &P, s: &Settings) -> Vec<Genome> {
    let shape = Shape::from_skills(problem.skills());
    let drawn: Vec<(Genome, bool)> = (0..s.population)
        .into_par_iter()
        .map(|i| {
            let mut r = rng::stream(s.seed, &[tag::INIT, i as u64]);
            let mut g = operators::random_genome(&shape, s.initial_states, s, &mut r);
            if !problem.screens() {
                return (g, true);
            }
            for _ in 1..REDRAWS {
                if admissible(problem, &g) {
                    return (g, true);
                }
                g = operators::random_genome(&shape, s.initial_states, s, &mut r);
            }
            let ok = admissible(problem, &g);
            (g, ok)
        })
        .collect();
    let good: Vec<usize> = (0..drawn.len()).filter(|&i| drawn[i].1).collect();
    if good.is_empty() {
        return drawn.into_iter().map(|(g, _)| g).collect();
    }
    let mut k = 0;
    (0..drawn.len())
        .map(|i| {
            if drawn[i].1 {
                drawn[i].0.clone()
            } else {
                k += 1;
                drawn[good[(k - 1) % good.len()]].0.clone()
            }
        })
        .collect()
}

/// Whether the first generation holds an automaton that keeps the
/// problem's rules (always, for a problem that does not screen); the first
/// generation's first automaton otherwise, for the diagnostic.
pub fn first_generation_admissible<P: Problem>(problem: &P, s: &Settings) -> Result<(), Fsa> {
    if !problem.screens() {
        return Ok(());
    }
    let genomes = initial_genomes(problem, s);
    match genomes.first() {
        Some(g) if !admissible(problem, g) => Err(automaton(problem, g, "candidate")),
        _ => Ok(()),
    }
}

fn validate(s: &Settings) -> Result<(), String> {
    if s.population < 2 {
        return Err("the population needs at least 2 individuals".into());
    }
    if s.elitism >= s.population {
        return Err(format!(
            "elitism ({}) must be smaller than the population ({})",
            s.elitism, s.population
        ));
    }
    if s.trials == 0 || s.final_trials == 0 {
        return Err("trials and final_trials must be at least 1".into());
    }
    Ok(())
}

/// A running search over one problem.
pub struct Search<'p, P: Problem> {
    problem: &'p P,
    shape: Shape,
    state: RunState,
    /// Faulted trials of the generation being scored.
    faults: AtomicU64,
    /// The other ranks of a distributed run (see [`crate::evolve::islands`]).
    exchange: Option<&'p dyn Exchange>,
}

impl<'p, P: Problem> Search<'p, P> {
    /// A new run; generation 0 is drawn and scored by the first [`Search::step`].
    pub fn new(problem: &'p P, settings: Settings) -> Result<Self, String> {
        if problem.skills().is_empty() {
            return Err("an evolve problem needs at least one skill".into());
        }
        validate(&settings)?;
        let state = RunState {
            format: CHECKPOINT_FORMAT,
            settings,
            skills: problem.skills().to_vec(),
            exits: problem.exits().to_vec(),
            generation: 0,
            population: Vec::new(),
            history: Vec::new(),
            evaluations: 0,
            elapsed: 0.0,
            recent_best: VecDeque::new(),
            island_history: Vec::new(),
        };
        Ok(Search {
            problem,
            shape: Shape::from_skills(problem.skills()),
            state,
            faults: AtomicU64::new(0),
            exchange: None,
        })
    }

    /// Continues a run from its state (a loaded checkpoint).
    pub fn resume(problem: &'p P, state: RunState) -> Result<Self, String> {
        if state.format != CHECKPOINT_FORMAT {
            return Err(format!(
                "checkpoint format {} is not supported (expected {CHECKPOINT_FORMAT})",
                state.format
            ));
        }
        if state.skills != problem.skills() {
            return Err("the checkpoint was made with a different skill table".into());
        }
        if state.exits != problem.exits() {
            return Err("the checkpoint was made with different exit outcomes".into());
        }
        validate(&state.settings)?;
        let shape = Shape::from_skills(problem.skills());
        for (i, ind) in state
            .population
            .iter()
            .chain(state.recent_best.iter())
            .enumerate()
        {
            ind.genome
                .check(&shape, false)
                .map_err(|e| format!("checkpoint individual {i}: {e}"))?;
        }
        if !state.population.is_empty() && state.population.len() != state.settings.population {
            return Err("the checkpoint's population does not match its settings".into());
        }
        Ok(Search {
            problem,
            shape,
            state,
            faults: AtomicU64::new(0),
            exchange: None,
        })
    }

    /// Makes this search one rank of a distributed run: it scores only its
    /// island (island `rank` of `islands`, which must equal the rank count)
    /// and gets the other scores from `exchange`.
    pub fn with_exchange(mut self, exchange: &'p dyn Exchange) -> Result<Self, String> {
        let s = &self.state.settings;
        let n = island_ranges(s.population, s.islands).len();
        if s.islands != exchange.size() || n != exchange.size() {
            return Err(format!(
                "{} ranks need islands = {} and a population of at least {} (have islands = {}, population = {})",
                exchange.size(),
                exchange.size(),
                2 * exchange.size(),
                s.islands,
                s.population
            ));
        }
        self.exchange = Some(exchange);
        Ok(self)
    }

    /// Whether any rank says yes (a stop request must stop all of them at
    /// the same generation); `mine` alone in a single process.
    pub fn any_rank(&self, mine: bool) -> bool {
        match self.exchange {
            Some(ex) => ex.all_gather(&[u64::from(mine)]).iter().any(|w| w[0] != 0),
            None => mine,
        }
    }

    pub fn state(&self) -> &RunState {
        &self.state
    }

    pub fn problem(&self) -> &'p P {
        self.problem
    }

    pub fn settings(&self) -> &Settings {
        &self.state.settings
    }

    /// Lets the caller change settings between generations (for example
    /// `generations` to extend a resumed run). `population` is the one
    /// setting that must stay as it is once generation 0 exists: the next
    /// generation is bred from slices of the current one.
    pub fn settings_mut(&mut self) -> &mut Settings {
        &mut self.state.settings
    }

    /// All generations are done.
    pub fn is_done(&self) -> bool {
        !self.state.population.is_empty()
            && self.state.generation >= self.state.settings.generations
    }

    /// The best individual of the current generation.
    pub fn best(&self) -> Option<&Individual> {
        ranking(&self.state.population)
            .first()
            .map(|&i| &self.state.population[i])
    }

    /// Mean reward of each genome over generation `g`'s trials; `slots[i]`
    /// is the population index (it names the stream without common random numbers).
    fn score(&self, genomes: &[&Genome], slots: &[usize], generation: u64) -> Vec<f64> {
        let s = &self.state.settings;
        let problem = self.problem;
        let exits = problem.exits();
        // Borrowed apart from `self`, whose exchange need not be `Sync`.
        let shape = &self.shape;
        let trials = s.trials.max(1) as u64;
        // With common random numbers every genome plays the same streams, so
        // what a trial draws before its automaton acts (the world) is drawn
        // once here, not once per genome: the same trials, less work.
        let shared: Option<(Vec<P::Start>, Vec<Rng>)> = s.common_random_numbers.then(|| {
            (0..trials as usize)
                .into_par_iter()
                .map(|t| {
                    let mut rng = trial_rng(s, generation, 0, t);
                    (problem.start(&mut rng), rng)
                })
                .unzip()
        });
        let scored: Vec<(f64, u64)> = genomes
            .par_iter()
            .zip(slots.par_iter())
            .map(|(g, &slot)| {
                let prepared = problem.prepare(&g.to_fsa("candidate", shape, exits));
                let ev = match &shared {
                    Some((starts, streams)) => run_trials_from(problem, &prepared, starts, streams),
                    None => run_trials(problem, &prepared, trials, |t| {
                        trial_rng(s, generation, slot, t as usize)
                    }),
                };
                (ev.mean_reward, ev.faults)
            })
            .collect();
        let faults: u64 = scored.iter().map(|&(_, f)| f).sum();
        self.faults.fetch_add(faults, Ordering::Relaxed);
        scored.into_iter().map(|(m, _)| m).collect()
    }

    /// [`Search::score`] over the whole population; in a distributed run
    /// this rank scores the slots of its island and gathers the rest.
    fn score_shared(&self, genomes: &[&Genome], slots: &[usize], generation: u64) -> Vec<f64> {
        let Some(ex) = self.exchange else {
            return self.score(genomes, slots, generation);
        };
        let s = &self.state.settings;
        let ranges = island_ranges(s.population, s.islands);
        let owner = |slot: usize| ranges.iter().position(|r| r.contains(&slot));
        let owned: Vec<Vec<usize>> = (0..ex.size())
            .map(|r| {
                (0..slots.len())
                    .filter(|&i| owner(slots[i]) == Some(r))
                    .collect()
            })
            .collect();
        let mine = &owned[ex.rank()];
        let faults_before = self.faults.load(Ordering::Relaxed);
        let refs: Vec<&Genome> = mine.iter().map(|&i| genomes[i]).collect();
        let my_slots: Vec<usize> = mine.iter().map(|&i| slots[i]).collect();
        let scores = self.score(&refs, &my_slots, generation);
        let my_faults = self.faults.load(Ordering::Relaxed) - faults_before;
        let mut words: Vec<u64> = scores.iter().map(|f| f.to_bits()).collect();
        words.push(my_faults);
        let mut out = vec![0.0; slots.len()];
        let mut faults = 0;
        for (r, w) in ex.all_gather(&words).into_iter().enumerate() {
            for (&i, &bits) in owned[r].iter().zip(&w) {
                out[i] = f64::from_bits(bits);
            }
            faults += w.last().copied().unwrap_or(0);
        }
        self.faults.store(faults_before + faults, Ordering::Relaxed);
        out
    }

    fn initial_population(&self) -> Vec<Genome> {
        initial_genomes(self.problem, &self.state.settings)
    }

    /// `count` children bred from `pop` (one island); pair `p` draws from
    /// `[BREED, generation, first_pair + p]`.
    fn breed(
        &self,
        pop: &[Individual],
        generation: u64,
        first_pair: usize,
        count: usize,
    ) -> Vec<Genome> {
        let s = &self.state.settings;
        let selector = Selector::new(pop, s);
        let shape = &self.shape;
        let pairs = count.div_ceil(2);
        let children: Vec<(Genome, Genome)> = (0..pairs)
            .into_par_iter()
            .map(|p| {
                let path = [tag::BREED, generation, (first_pair + p) as u64];
                let mut r = rng::stream(s.seed, &path);
                let mom = &pop[selector.select(&mut r)].genome;
                let dad = &pop[selector.select(&mut r)].genome;
                let mut tries = 0;
                loop {
                    let (mut a, mut b) = if r.random::<f64>() < s.crossover_rate {
                        operators::crossover(mom, dad, shape, s, &mut r)
                    } else {
                        (mom.clone(), dad.clone())
                    };
                    operators::mutate(&mut a, shape, s, &mut r);
                    operators::mutate(&mut b, shape, s, &mut r);
                    // Children that break the problem's rules are bred again
                    // from the same parents and stream; after REDRAWS tries
                    // each is its parent (the parents keep the rules).
                    tries += 1;
                    if !self.problem.screens() {
                        break (a, b);
                    }
                    let (ok_a, ok_b) = (admissible(self.problem, &a), admissible(self.problem, &b));
                    if ok_a && ok_b {
                        break (a, b);
                    }
                    if tries >= REDRAWS {
                        let a = if ok_a { a } else { mom.clone() };
                        let b = if ok_b { b } else { dad.clone() };
                        break (a, b);
                    }
                }
            })
            .collect();
        children
            .into_iter()
            .flat_map(|(a, b)| [a, b])
            .take(count)
            .collect()
    }

    /// The next generation, island by island (one island unless `islands > 1`).
    fn next_generation(&mut self, s: &Settings, g: u64) -> Vec<Individual> {
        let trials = s.trials as u64;
        let islands = island_ranges(s.population, s.islands);
        let old = std::mem::take(&mut self.state.population);
        // Genomes of the new generation, which slots to score, and the scores of
        // elites that keep theirs.
        let mut genomes: Vec<Genome> = Vec::with_capacity(s.population);
        let mut kept: Vec<(usize, f64)> = Vec::new();
        let mut first_pair = 0;
        let mut elites_of: Vec<Vec<usize>> = Vec::new();
        for range in &islands {
            let sub = &old[range.clone()];
            let order = ranking(sub);
            let e = s.elitism.min(sub.len().saturating_sub(1));
            elites_of.push(order[..e].iter().map(|&i| range.start + i).collect());
            let n_children = match s.elitism_mode {
                ElitismMode::Copy => {
                    for &i in &order[..e] {
                        if !s.elite_reevaluate {
                            kept.push((genomes.len(), sub[i].fitness));
                        }
                        genomes.push(sub[i].genome.clone());
                    }
                    range.len() - e
                }
                ElitismMode::Original => range.len(),
            };
            genomes.extend(self.breed(sub, g, first_pair, n_children));
            first_pair += n_children.div_ceil(2);
        }
        let slots: Vec<usize> = (0..genomes.len())
            .filter(|i| !kept.iter().any(|&(k, _)| k == *i))
            .collect();
        let refs: Vec<&Genome> = slots.iter().map(|&i| &genomes[i]).collect();
        let fitness = self.score_shared(&refs, &slots, g);
        self.state.evaluations += trials * slots.len() as u64;
        let mut scores = vec![0.0; genomes.len()];
        for (&i, f) in slots.iter().zip(fitness) {
            scores[i] = f;
        }
        for &(i, f) in &kept {
            scores[i] = f;
        }
        let mut next: Vec<Individual> = genomes
            .into_iter()
            .zip(scores)
            .map(|(genome, fitness)| Individual { genome, fitness })
            .collect();
        if s.elitism_mode == ElitismMode::Original {
            // Each elite is re-scored (on the new trials; without common random
            // numbers, on the streams of an extra slot) and replaces the worst
            // of its island only if it beats the island's new best.
            for (range, elites) in islands.iter().zip(&elites_of) {
                for &e in elites {
                    let elite = &old[e];
                    let score = if s.elite_reevaluate {
                        self.state.evaluations += trials;
                        self.score(&[&elite.genome], &[s.population + e], g)[0]
                    } else {
                        elite.fitness
                    };
                    let order = ranking(&next[range.clone()]);
                    let best_new = next[range.start + order[0]].fitness;
                    if score > best_new {
                        let worst = range.start + order[order.len() - 1];
                        next[worst] = Individual {
                            genome: elite.genome.clone(),
                            fitness: score,
                        };
                    }
                }
            }
        }
        if islands.len() > 1 && s.migrants > 0 && g.is_multiple_of(s.migration_interval.max(1)) {
            // Ring migration: the best of each island replace the worst of the next,
            // all chosen before any is moved.
            let moves: Vec<(usize, Vec<Individual>)> = islands
                .iter()
                .enumerate()
                .map(|(j, r)| {
                    let order = ranking(&next[r.clone()]);
                    let m = s.migrants.min(r.len() - 1);
                    let out = order[..m]
                        .iter()
                        .map(|&i| next[r.start + i].clone())
                        .collect();
                    ((j + 1) % islands.len(), out)
                })
                .collect();
            for (to, migrants) in moves {
                let r = islands[to].clone();
                let order = ranking(&next[r.clone()]);
                for (k, m) in migrants.into_iter().enumerate() {
                    let worst = r.start + order[order.len() - 1 - k];
                    next[worst] = m;
                }
            }
        }
        next
    }

    /// Runs one generation: generation 0 if nothing was evaluated yet, else
    /// the next one. Returns its statistics.
    pub fn step(&mut self) -> GenerationStats {
        let started = Instant::now();
        let mut s = self.state.settings.clone();
        // Settings may have been changed through `settings_mut`; keep them usable.
        s.population = s.population.max(2);
        s.elitism = s.elitism.min(s.population - 1);
        s.islands = s.islands.max(1);
        s.trials = s.trials.max(1);
        let trials = s.trials as u64;
        let evaluations_before = self.state.evaluations;
        self.faults.store(0, Ordering::Relaxed);
        if self.state.population.is_empty() {
            let genomes = self.initial_population();
            let refs: Vec<&Genome> = genomes.iter().collect();
            let slots: Vec<usize> = (0..genomes.len()).collect();
            let fitness = self.score_shared(&refs, &slots, 0);
            self.state.evaluations += trials * genomes.len() as u64;
            self.state.population = genomes
                .into_iter()
                .zip(fitness)
                .map(|(genome, fitness)| Individual { genome, fitness })
                .collect();
            self.state.generation = 0;
        } else {
            let g = self.state.generation + 1;
            let next = self.next_generation(&s, g);
            self.state.population = next;
            self.state.generation = g;
        }
        self.state.elapsed += started.elapsed().as_secs_f64();
        let mut stats = self.stats();
        stats.trials = self.state.evaluations - evaluations_before;
        stats.faults = self.faults.load(Ordering::Relaxed);
        if s.final_candidates > 0 {
            if let Some(best) = self.best().cloned() {
                self.state.recent_best.push_back(best);
            }
            while self.state.recent_best.len() > s.final_candidates {
                self.state.recent_best.pop_front();
            }
        }
        self.state.history.push(stats.clone());
        if s.islands > 1 {
            for (j, r) in island_ranges(s.population, s.islands)
                .into_iter()
                .enumerate()
            {
                let pop = &self.state.population[r];
                let line = IslandStats::of(self.state.generation, j, pop);
                self.state.island_history.push(line);
            }
        }
        stats
    }

    fn stats(&self) -> GenerationStats {
        let pop = &self.state.population;
        let n = pop.len().max(1) as f64;
        let order = ranking(pop);
        let best = order.first().map(|&i| &pop[i]);
        GenerationStats {
            generation: self.state.generation,
            best: best.map(|b| b.fitness).unwrap_or(0.0),
            mean: pop.iter().map(|i| i.fitness).sum::<f64>() / n,
            worst: pop.iter().map(|i| i.fitness).fold(f64::INFINITY, f64::min),
            best_states: best.map(|b| b.genome.len()).unwrap_or(0),
            mean_states: pop.iter().map(|i| i.genome.len() as f64).sum::<f64>() / n,
            evaluations: self.state.evaluations,
            trials: 0,
            faults: 0,
            elapsed: self.state.elapsed,
        }
    }

    /// The run's answer: the best of the current generation, or, with
    /// `final_candidates > 0`, the best of the candidates (the final
    /// generation's top ones and the best of each recent generation) re-tested
    /// on `final_trials` fresh trials (`[VALIDATE, t]`, common to all).
    pub fn finish(&self) -> Option<RunResult> {
        self.finish_with(&mut Vec::new())
    }

    /// [`Search::finish`], taking the re-test scores of candidates already
    /// in `known` from there (the re-test trials are the same whatever the
    /// generation, so a genome's score cannot change) and leaving in it the
    /// scores of this call's candidates: for answers asked for again and
    /// again during a run (`fsac evolve --target`). The result is the same.
    pub fn finish_with(&self, known: &mut Vec<(Genome, f64)>) -> Option<RunResult> {
        let s = &self.state.settings;
        let stopped = self.state.generation < s.generations;
        let order = ranking(&self.state.population);
        let best = &self.state.population[*order.first()?];
        if s.final_candidates == 0 {
            return Some(RunResult {
                best: best.genome.clone(),
                fitness: best.fitness,
                validation: None,
                candidates: 1,
                generation: self.state.generation,
                stopped,
            });
        }
        let mut candidates: Vec<&Individual> = Vec::new();
        let from_population = order
            .iter()
            .take(s.final_candidates)
            .map(|&i| &self.state.population[i]);
        for c in from_population.chain(self.state.recent_best.iter().rev()) {
            if !candidates.iter().any(|k| k.genome == c.genome) {
                candidates.push(c);
            }
        }
        let exits = self.problem.exits();
        let scores: Vec<f64> = candidates
            .iter()
            .map(|c| match known.iter().find(|(g, _)| *g == c.genome) {
                Some(&(_, score)) => score,
                None => {
                    let fsa = c.genome.to_fsa("candidate", &self.shape, exits);
                    let prepared = self.problem.prepare(&fsa);
                    evaluate(self.problem, &prepared, s.final_trials as u64, |t| {
                        rng::stream(s.seed, &[tag::VALIDATE, t])
                    })
                    .mean_reward
                }
            })
            .collect();
        *known = candidates
            .iter()
            .zip(&scores)
            .map(|(c, &score)| (c.genome.clone(), score))
            .collect();
        let mut pick = 0;
        for (i, &sc) in scores.iter().enumerate() {
            if sc > scores[pick] {
                pick = i;
            }
        }
        Some(RunResult {
            best: candidates[pick].genome.clone(),
            fitness: candidates[pick].fitness,
            validation: Some(scores[pick]),
            candidates: candidates.len(),
            generation: self.state.generation,
            stopped,
        })
    }
}

/// The run state as readable JSON (floats print in their shortest exact form).
pub fn save_checkpoint(state: &RunState) -> Result<String, String> {
    serde_json::to_string_pretty(state).map_err(|e| format!("cannot write checkpoint: {e}"))
}

/// Reads a checkpoint written by [`save_checkpoint`]; [`Search::resume`] checks it against the problem.
pub fn load_checkpoint(text: &str) -> Result<RunState, String> {
    serde_json::from_str(text).map_err(|e| format!("cannot read checkpoint: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_scaling_matches_hand_computed_values() {
        // avg 0.5, max 0.9, min 0.1: min > 1.2·0.5 − 0.9/1.2 − 1 = −1.15,
        // so a = 0.2·0.5/0.4 = 0.25, b = 0.5·(0.9 − 0.6)/0.4 = 0.375.
        let f = linear_scaling(&[0.1, 0.5, 0.9]);
        let want = [0.4, 0.5, 0.6];
        for (a, b) in f.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{f:?}");
        }
        // A flat population keeps its raw scores.
        assert_eq!(linear_scaling(&[0.3, 0.3]), vec![0.3, 0.3]);
    }
}
