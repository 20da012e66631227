//! The generational loop: selection, elitism, parallel evaluation on common random numbers, statistics, checkpoints.
//!
//! Randomness: generation 0's genome `i` comes from `stream(seed, [INIT, i])`;
//! the pair `p` bred for generation `g` from `stream(seed, [BREED, g, p])`
//! (selection, crossover and mutation of that pair); trial `t` of generation
//! `g` from `stream(seed, [TRIAL, g, t])`, the same for every individual
//! (common random numbers; without them `[TRIAL, g, i, t]`). So a run is a
//! pure function of its settings and problem, whatever the thread count, and
//! a checkpoint (the population after a generation) resumes to the same end.
//!
//! A portfolio (`runs = K`) holds K runs side by side in one population:
//! run `k` draws every stream above from its own seed ([`run_seed`]) with
//! indices local to it, so it is, generation by generation, the single run
//! of that seed; the runs share the threads and are scored together, and
//! the answer is chosen among them on common validation worlds.

use crate::evolve::alps;
use crate::evolve::elites;
use crate::evolve::evaluation::{evaluate, run_trials, run_trials_from, Evaluation};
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
    /// The seed of portfolio run `k > 0`: `stream_key(seed, [RUN, k])`.
    pub const RUN: u64 = 6;
    /// The held-out worlds of `--target`'s re-tests: `[RETEST, trial]`, so that
    /// `fsac eval`'s default worlds (`[TEST, trial]`) are not the ones a
    /// target answer was chosen on.
    pub const RETEST: u64 = 7;
    /// Fresh automata of the bottom age layer (ALPS, src/evolve/alps.rs):
    /// `[ALPS, generation, index in the run]`.
    pub const ALPS: u64 = 8;
}

/// The seed of run `run` of a portfolio: the run seed itself for run 0, so
/// that `runs = 1` is the plain run; a derived one (63 bits, a valid `seed`
/// setting, so `--seed` reproduces that run alone) for the others.
pub fn run_seed(seed: u64, run: usize) -> u64 {
    if run == 0 {
        seed
    } else {
        rng::stream_key(seed, &[tag::RUN, run as u64]) >> 1
    }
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
    /// The best of each of the last `final_candidates` generations, oldest
    /// first (of run 0 in a portfolio).
    pub recent_best: VecDeque<Individual>,
    /// The same for runs 1.. of a portfolio (absent with one run).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recent_best_of_runs: Vec<VecDeque<Individual>>,
    /// Runs that successive halving dropped, with the generation it did (in
    /// the order dropped). A dropped run is neither bred nor scored again.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dropped: Vec<(usize, u64)>,
    /// Automata the run was started from (`fsac evolve --from`): the first
    /// individuals of generation 0 in every run, and candidates of every
    /// answer, so that the answer never re-tests worse than the best of them
    /// (with their scores in generation 0 of run 0, once it was scored).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seeds: Vec<Individual>,
    /// Per run and generation, with `runs > 1` (`run` set; `evaluations`,
    /// `faults` and `elapsed` are the portfolio's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub run_history: Vec<GenerationStats>,
    /// Per island and generation, with `islands > 1` (absent otherwise, so
    /// one-island checkpoints keep their shape).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub island_history: Vec<IslandStats>,
    /// With age layers (src/evolve/alps.rs), the age of each individual of
    /// `population`; empty without them, and until the first generation
    /// bred with them (generation 0's ages are all 0).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ages: Vec<u64>,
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
    /// The portfolio run it comes from (0 with one run).
    #[serde(default)]
    pub run: usize,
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
    // The even split ALPS cuts an island into layers with.
    let n = islands.clamp(1, (population / 2).max(1));
    super::alps::layer_ranges(0..population, n)
}

/// The fitness of an evaluation: the mean reward, or minus the mean cost
/// (so that every comparison of the search maximises).
pub fn fitness<P: Problem>(problem: &P, ev: &Evaluation) -> f64 {
    if problem.cost() {
        -ev.mean_reward
    } else {
        ev.mean_reward
    }
}

/// Indices by fitness, best first; ties keep the lower index first.
fn ranking(pop: &[Individual]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..pop.len()).collect();
    order.sort_by(|&a, &b| pop[b].fitness.total_cmp(&pop[a].fitness));
    order
}

/// Where run `k` of a portfolio lives: its slice of the population, its
/// islands (slices of the population) and its seed.
#[derive(Clone, Debug)]
struct RunSlot {
    range: std::ops::Range<usize>,
    islands: Vec<std::ops::Range<usize>>,
    seed: u64,
}

/// The runs of a portfolio, run 0 first, each of `population` individuals.
fn run_slots(s: &Settings) -> Vec<RunSlot> {
    let n = s.population;
    (0..s.runs.max(1))
        .map(|k| {
            let start = k * n;
            RunSlot {
                range: start..start + n,
                islands: island_ranges(n, s.islands)
                    .into_iter()
                    .map(|r| r.start + start..r.end + start)
                    .collect(),
                seed: run_seed(s.seed, k),
            }
        })
        .collect()
}

/// Every island of every run, in population order.
fn all_islands(s: &Settings) -> Vec<std::ops::Range<usize>> {
    run_slots(s).into_iter().flat_map(|r| r.islands).collect()
}

/// Individuals of the whole portfolio.
fn total_population(s: &Settings) -> usize {
    s.population * s.runs.max(1)
}

fn trial_rng(s: &Settings, seed: u64, generation: u64, individual: usize, trial: usize) -> Rng {
    if s.common_random_numbers {
        rng::stream(seed, &[tag::TRIAL, generation, trial as u64])
    } else {
        rng::stream(
            seed,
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

/// The first generation of the run of `seed`: `population` random genomes, each from its own
/// stream. Under a problem that screens, each is drawn again (up to
/// [`REDRAWS`] times) until it keeps the rules, and one that never does is
/// replaced by a copy of one that does; if none does, they stay as drawn
/// (see [`first_generation_admissible`]).
pub fn initial_genomes<P: Problem>(problem: &P, s: &Settings, seed: u64) -> Vec<Genome> {
    draw_genomes(problem, s, s.population, |i| {
        rng::stream(seed, &[tag::INIT, i as u64])
    })
}

/// `count` random genomes as [`initial_genomes`] draws them, genome `i`
/// from `stream(i)`.
pub fn draw_genomes<P: Problem>(
    problem: &P,
    s: &Settings,
    count: usize,
    stream: impl Fn(usize) -> Rng + Sync,
) -> Vec<Genome> {
    let shape = Shape::from_skills(problem.skills());
    let drawn: Vec<(Genome, bool)> = (0..count)
        .into_par_iter()
        .map(|i| {
            let mut r = stream(i);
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

/// `count` random automata of generation `g` for the places `first..` of
/// the run of `seed`, drawn as the first generation's are: ALPS's fresh
/// bottom layer (src/evolve/alps.rs).
pub fn fresh_genomes<P: Problem>(
    problem: &P,
    s: &Settings,
    seed: u64,
    g: u64,
    first: usize,
    count: usize,
) -> Vec<Genome> {
    draw_genomes(problem, s, count, |i| {
        rng::stream(seed, &[tag::ALPS, g, (first + i) as u64])
    })
}

/// Whether the first generation holds an automaton that keeps the
/// problem's rules (always, for a problem that does not screen); the first
/// generation's first automaton otherwise, for the diagnostic.
pub fn first_generation_admissible<P: Problem>(problem: &P, s: &Settings) -> Result<(), Fsa> {
    if !problem.screens() {
        return Ok(());
    }
    let genomes = initial_genomes(problem, s, s.seed);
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
    alps::validate(s)?;
    elites::validate(s)
}

const NO_RECENT: &VecDeque<Individual> = &VecDeque::new();

/// A generation's trial starts of one run, and the streams where they leave off.
type Worlds<P> = (Vec<<P as Problem>::Start>, Vec<Rng>);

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
            recent_best_of_runs: Vec::new(),
            dropped: Vec::new(),
            seeds: Vec::new(),
            run_history: Vec::new(),
            island_history: Vec::new(),
            ages: Vec::new(),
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
        let recent = state.recent_best_of_runs.iter().flatten();
        let genomes = state
            .population
            .iter()
            .chain(state.recent_best.iter())
            .chain(recent)
            .chain(&state.seeds)
            .map(|i| &i.genome);
        for (i, genome) in genomes.enumerate() {
            genome
                .check(&shape, false)
                .map_err(|e| format!("checkpoint individual {i}: {e}"))?;
        }
        let s = &state.settings;
        if !state.population.is_empty() && state.population.len() != total_population(s) {
            return Err("the checkpoint's population does not match its settings".into());
        }
        if !state.ages.is_empty() && state.ages.len() != state.population.len() {
            return Err("the checkpoint's ages do not match its population".into());
        }
        if state.recent_best_of_runs.len() > s.runs.max(1) - 1
            || state.dropped.iter().any(|&(k, _)| k >= s.runs.max(1))
        {
            return Err("the checkpoint's runs do not match its settings".into());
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
    /// islands and gets the other scores from `exchange`. With one run, one
    /// island per rank (`islands` must equal the rank count); with a
    /// portfolio, the rank count must divide the islands of all runs
    /// (`runs × islands`), and each rank scores a contiguous block of them.
    pub fn with_exchange(mut self, exchange: &'p dyn Exchange) -> Result<Self, String> {
        let s = &self.state.settings;
        let size = exchange.size();
        if s.runs <= 1 {
            let n = island_ranges(s.population, s.islands).len();
            if s.islands != size || n != size {
                return Err(format!(
                    "{} ranks need islands = {} and a population of at least {} (have islands = {}, population = {})",
                    size,
                    size,
                    2 * size,
                    s.islands,
                    s.population
                ));
            }
        } else {
            let n = all_islands(s).len();
            if !n.is_multiple_of(size) {
                return Err(format!(
                    "{size} ranks must divide the portfolio's {n} islands (runs = {}, islands = {})",
                    s.runs, s.islands
                ));
            }
        }
        self.exchange = Some(exchange);
        Ok(self)
    }

    /// Starts a new run from these automata: the first individuals of every
    /// run's generation 0 (at most `population`; the rest are drawn as in a
    /// run without seeds, from the same streams).
    pub fn with_seeds(mut self, seeds: Vec<Genome>) -> Result<Self, String> {
        if !self.state.population.is_empty() {
            return Err("a resumed run cannot take new seeds".into());
        }
        for (i, g) in seeds.iter().enumerate() {
            g.check(&self.shape, false)
                .map_err(|e| format!("seed automaton {}: {e}", i + 1))?;
        }
        let n = seeds.len().min(self.state.settings.population);
        self.state.seeds = seeds
            .into_iter()
            .take(n)
            .map(|genome| Individual {
                genome,
                fitness: 0.0,
            })
            .collect();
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
    /// `generations` to extend a resumed run). `population` and `runs` must
    /// stay as they are once generation 0 exists: the next generation is
    /// bred from slices of the current one.
    pub fn settings_mut(&mut self) -> &mut Settings {
        &mut self.state.settings
    }

    /// All generations are done.
    pub fn is_done(&self) -> bool {
        !self.state.population.is_empty()
            && self.state.generation >= self.state.settings.generations
    }

    /// Which runs are still going (not dropped by successive halving).
    pub fn alive(&self) -> Vec<bool> {
        let mut alive = vec![true; self.state.settings.runs.max(1)];
        for &(k, _) in &self.state.dropped {
            if let Some(a) = alive.get_mut(k) {
                *a = false;
            }
        }
        alive
    }

    /// The indices of the runs still going.
    pub fn alive_runs(&self) -> Vec<usize> {
        let alive = self.alive();
        (0..alive.len()).filter(|&k| alive[k]).collect()
    }

    /// The best individual of the current generation (among the runs still going).
    pub fn best(&self) -> Option<&Individual> {
        self.best_slot(None).map(|i| &self.state.population[i])
    }

    /// The best of each recent generation of run `k`, oldest first.
    fn recent(&self, k: usize) -> &VecDeque<Individual> {
        match k {
            0 => &self.state.recent_best,
            _ => self
                .state
                .recent_best_of_runs
                .get(k - 1)
                .unwrap_or(NO_RECENT),
        }
    }

    fn recent_mut(&mut self, k: usize) -> &mut VecDeque<Individual> {
        if k == 0 {
            return &mut self.state.recent_best;
        }
        let runs = &mut self.state.recent_best_of_runs;
        if runs.len() < k {
            runs.resize(k, VecDeque::new());
        }
        &mut runs[k - 1]
    }

    /// The run and the index within it of a population slot; slots past the
    /// population name the extra streams of re-scored elites (`total + e`
    /// for elite `e`: its run's `population + e'`).
    fn locate(&self, slot: usize) -> (usize, usize) {
        let s = &self.state.settings;
        let (n, total) = (s.population, total_population(s));
        if slot < total {
            (slot / n, slot % n)
        } else {
            let e = slot - total;
            (e / n, n + e % n)
        }
    }

    /// Mean reward of each genome over generation `g`'s trials; `slots[i]`
    /// is the population index (it names the run, and the stream without
    /// common random numbers).
    fn score(&self, genomes: &[&Genome], slots: &[usize], generation: u64) -> Vec<f64> {
        let s = &self.state.settings;
        let problem = self.problem;
        let exits = problem.exits();
        // Borrowed apart from `self`, whose exchange need not be `Sync`.
        let shape = &self.shape;
        let trials = s.trials.max(1) as u64;
        let seeds: Vec<u64> = run_slots(s).iter().map(|r| r.seed).collect();
        let located: Vec<(usize, usize)> = slots.iter().map(|&sl| self.locate(sl)).collect();
        // With common random numbers every genome of a run plays the same
        // streams, so what a trial draws before its automaton acts (the
        // world) is drawn once per run here, not once per genome.
        let mut shared: Vec<Option<Worlds<P>>> = Vec::new();
        if s.common_random_numbers {
            shared.resize_with(seeds.len(), || None);
            let mut wanted: Vec<usize> = located.iter().map(|&(k, _)| k).collect();
            wanted.sort_unstable();
            wanted.dedup();
            let drawn: Vec<(usize, Worlds<P>)> = wanted
                .par_iter()
                .map(|&k| {
                    let (starts, streams) = (0..trials as usize)
                        .into_par_iter()
                        .map(|t| {
                            let mut rng = trial_rng(s, seeds[k], generation, 0, t);
                            (problem.start(&mut rng), rng)
                        })
                        .unzip();
                    (k, (starts, streams))
                })
                .collect();
            for (k, worlds) in drawn {
                shared[k] = Some(worlds);
            }
        }
        let shared = &shared;
        let scored: Vec<(f64, u64)> = genomes
            .par_iter()
            .zip(located.par_iter())
            .map(|(g, &(run, slot))| {
                let prepared = problem.prepare(&g.to_fsa("candidate", shape, exits));
                let ev = match shared.get(run).and_then(Option::as_ref) {
                    Some((starts, streams)) => run_trials_from(problem, &prepared, starts, streams),
                    None => run_trials(problem, &prepared, trials, |t| {
                        trial_rng(s, seeds[run], generation, slot, t as usize)
                    }),
                };
                (fitness(problem, &ev), ev.faults)
            })
            .collect();
        let faults: u64 = scored.iter().map(|&(_, f)| f).sum();
        self.faults.fetch_add(faults, Ordering::Relaxed);
        scored.into_iter().map(|(m, _)| m).collect()
    }

    /// [`Search::score`] over the whole population; in a distributed run
    /// this rank scores the slots of its islands and gathers the rest.
    fn score_shared(&self, genomes: &[&Genome], slots: &[usize], generation: u64) -> Vec<f64> {
        let Some(ex) = self.exchange else {
            return self.score(genomes, slots, generation);
        };
        let s = &self.state.settings;
        let islands = all_islands(s);
        let (n, size) = (islands.len(), ex.size());
        let owner = |slot: usize| {
            islands
                .iter()
                .position(|r| r.contains(&slot))
                .map(|island| island * size / n)
        };
        let owned: Vec<Vec<usize>> = (0..size)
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
        let s = &self.state.settings;
        let slots = run_slots(s);
        // Each run draws its own first generation, as the single run of its
        // seed does; the `--from` automata take the first places of each.
        let mut genomes = Vec::with_capacity(total_population(s));
        for run in &slots {
            let mut drawn = initial_genomes(self.problem, s, run.seed);
            for (g, seed) in drawn.iter_mut().zip(&self.state.seeds) {
                *g = seed.genome.clone();
            }
            genomes.extend(drawn);
        }
        genomes
    }

    /// `count` children bred from `pop` (one island of the run of `seed`);
    /// pair `p` draws from `[BREED, generation, first_pair + p]`.
    fn breed(
        &self,
        pop: &[Individual],
        seed: u64,
        generation: u64,
        first_pair: usize,
        count: usize,
    ) -> Vec<Genome> {
        let children = self.breed_with_parents(pop, seed, generation, first_pair, count);
        children.into_iter().map(|(child, _)| child).collect()
    }

    /// [`Search::breed`], with each child's parents (positions in `pop`).
    fn breed_with_parents(
        &self,
        pop: &[Individual],
        seed: u64,
        generation: u64,
        first_pair: usize,
        count: usize,
    ) -> Vec<(Genome, [usize; 2])> {
        let s = &self.state.settings;
        let selector = Selector::new(pop, s);
        let shape = &self.shape;
        let pairs = count.div_ceil(2);
        let children: Vec<(Genome, Genome, [usize; 2])> = (0..pairs)
            .into_par_iter()
            .map(|p| {
                let path = [tag::BREED, generation, (first_pair + p) as u64];
                let mut r = rng::stream(seed, &path);
                let parents = [selector.select(&mut r), selector.select(&mut r)];
                let mom = &pop[parents[0]].genome;
                let dad = &pop[parents[1]].genome;
                let mut tries = 0;
                let (a, b) = loop {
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
                };
                (a, b, parents)
            })
            .collect();
        children
            .into_iter()
            .flat_map(|(a, b, parents)| [(a, parents), (b, parents)])
            .take(count)
            .collect()
    }

    /// The next generation, run by run and island by island; a dropped run
    /// keeps its individuals and their scores.
    fn next_generation(&mut self, s: &Settings, g: u64) -> Vec<Individual> {
        let trials = s.trials as u64;
        let runs = run_slots(s);
        let alive = self.alive();
        let old = std::mem::take(&mut self.state.population);
        // With age layers, the ages of `old` (all 0 in the first generation
        // bred with layers) and of the new generation (src/evolve/alps.rs).
        let layered = alps::on(s);
        let mut ages = std::mem::take(&mut self.state.ages);
        if layered && ages.len() != old.len() {
            ages = vec![0; old.len()];
        }
        let mut next_ages: Vec<u64> = Vec::new();
        let cx = alps::Context {
            old: &old,
            ages: &ages,
            s,
            g,
        };
        // Genomes of the new generation, and the scores of those that keep theirs.
        let mut genomes: Vec<Genome> = Vec::with_capacity(old.len());
        let mut kept: Vec<Option<f64>> = Vec::with_capacity(old.len());
        let mut elites_of: Vec<(std::ops::Range<usize>, Vec<usize>)> = Vec::new();
        for (run, going) in runs.iter().zip(&alive) {
            if !going {
                for ind in &old[run.range.clone()] {
                    genomes.push(ind.genome.clone());
                    kept.push(Some(ind.fitness));
                }
                if layered {
                    next_ages.extend_from_slice(&ages[run.range.clone()]);
                }
                continue;
            }
            let mut first_pair = 0;
            for range in &run.islands {
                if layered {
                    let plan = alps::plan_island(
                        &cx,
                        range.clone(),
                        run.range.start,
                        first_pair,
                        |pool, pair, n| self.breed_with_parents(pool, run.seed, g, pair, n),
                        |first, n| fresh_genomes(self.problem, s, run.seed, g, first, n),
                    );
                    genomes.extend(plan.genomes);
                    kept.extend(plan.kept);
                    next_ages.extend(plan.ages);
                    first_pair += plan.pairs;
                    continue;
                }
                if elites::on(s) {
                    let plan = elites::plan_island(
                        &old,
                        range.clone(),
                        &self.shape,
                        s,
                        first_pair,
                        |pool, pair, n| self.breed(pool, run.seed, g, pair, n),
                    );
                    genomes.extend(plan.genomes);
                    kept.extend(plan.kept);
                    first_pair += plan.pairs;
                    continue;
                }
                let sub = &old[range.clone()];
                let order = ranking(sub);
                let e = s.elitism.min(sub.len().saturating_sub(1));
                let elites = order[..e].iter().map(|&i| range.start + i).collect();
                elites_of.push((range.clone(), elites));
                let n_children = match s.elitism_mode {
                    ElitismMode::Copy => {
                        for &i in &order[..e] {
                            genomes.push(sub[i].genome.clone());
                            kept.push((!s.elite_reevaluate).then_some(sub[i].fitness));
                        }
                        range.len() - e
                    }
                    ElitismMode::Original => range.len(),
                };
                let children = self.breed(sub, run.seed, g, first_pair, n_children);
                kept.extend(std::iter::repeat_n(None, children.len()));
                genomes.extend(children);
                first_pair += n_children.div_ceil(2);
            }
        }
        let slots: Vec<usize> = (0..genomes.len()).filter(|&i| kept[i].is_none()).collect();
        let refs: Vec<&Genome> = slots.iter().map(|&i| &genomes[i]).collect();
        let fitness = self.score_shared(&refs, &slots, g);
        self.state.evaluations += trials * slots.len() as u64;
        let mut scores: Vec<f64> = kept.iter().map(|k| k.unwrap_or(0.0)).collect();
        for (&i, f) in slots.iter().zip(fitness) {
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
            let total = total_population(s);
            for (range, elites) in &elites_of {
                for &e in elites {
                    let elite = &old[e];
                    let score = if s.elite_reevaluate {
                        self.state.evaluations += trials;
                        self.score(&[&elite.genome], &[total + e], g)[0]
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
        for (run, going) in runs.iter().zip(&alive) {
            if *going {
                migrate(&mut next, &mut next_ages, &run.islands, s, g);
            }
        }
        self.state.ages = next_ages;
        next
    }

    /// Runs one generation: generation 0 if nothing was evaluated yet, else
    /// the next one. Returns its statistics (over the runs still going).
    pub fn step(&mut self) -> GenerationStats {
        let started = Instant::now();
        let mut s = self.state.settings.clone();
        // Settings may have been changed through `settings_mut`; keep them usable.
        s.population = s.population.max(2);
        s.elitism = s.elitism.min(s.population - 1);
        s.islands = s.islands.max(1);
        s.runs = s.runs.max(1);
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
            let population = &self.state.population;
            for (seed, scored) in self.state.seeds.iter_mut().zip(population) {
                seed.fitness = scored.fitness;
            }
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
        stats.metrics = self
            .best_slot(None)
            .map_or(Vec::new(), |i| self.metrics_of(i));
        let slots = run_slots(&s);
        for k in self.alive_runs() {
            if s.final_candidates == 0 {
                break;
            }
            let slice = &self.state.population[slots[k].range.clone()];
            if let Some(&i) = ranking(slice).first() {
                let best = slice[i].clone();
                let recent = self.recent_mut(k);
                recent.push_back(best);
                while recent.len() > s.final_candidates {
                    recent.pop_front();
                }
            }
        }
        self.state.history.push(stats.clone());
        if s.runs > 1 {
            for k in self.alive_runs() {
                let pop = &self.state.population[slots[k].range.clone()];
                let line = IslandStats::of(self.state.generation, k, pop);
                let metrics = self
                    .best_slot(Some(k))
                    .map_or(Vec::new(), |i| self.metrics_of(i));
                self.state.run_history.push(GenerationStats {
                    generation: line.generation,
                    run: k,
                    best: line.best,
                    mean: line.mean,
                    worst: line.worst,
                    best_states: line.best_states,
                    mean_states: line.mean_states,
                    metrics,
                    ..stats.clone()
                });
            }
        }
        if s.islands > 1 {
            for (j, r) in all_islands(&s).into_iter().enumerate() {
                let pop = &self.state.population[r];
                let line = IslandStats::of(self.state.generation, j, pop);
                self.state.island_history.push(line);
            }
        }
        self.halve(&s);
        stats
    }

    /// Successive halving: at every `halving_every`-th generation, the
    /// weaker half of the runs still going (by their answers' scores on the
    /// validation worlds; ties keep the lower run) is dropped.
    fn halve(&mut self, s: &Settings) {
        let g = self.state.generation;
        let alive = self.alive_runs();
        if s.runs <= 1 || s.halving_every == 0 || g == 0 || alive.len() < 2 {
            return;
        }
        if !g.is_multiple_of(s.halving_every) {
            return;
        }
        let scores: Vec<f64> = alive
            .iter()
            .map(|&k| {
                self.finish_runs(&[k], &mut Vec::new())
                    .and_then(|r| r.validation)
                    .unwrap_or(f64::NEG_INFINITY)
            })
            .collect();
        let mut order: Vec<usize> = (0..alive.len()).collect();
        order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
        let mut dropped: Vec<usize> = order[alive.len().div_ceil(2)..]
            .iter()
            .map(|&i| alive[i])
            .collect();
        dropped.sort_unstable();
        self.state
            .dropped
            .extend(dropped.into_iter().map(|k| (k, g)));
    }

    /// The population index of the best individual of run `k` (`None`: of
    /// the runs still going): the first of equal fitness, in run order.
    fn best_slot(&self, k: Option<usize>) -> Option<usize> {
        let slots = run_slots(&self.state.settings);
        let runs = match k {
            Some(k) => vec![k],
            None => self.alive_runs(),
        };
        let pop = &self.state.population;
        let mut best: Option<usize> = None;
        for k in runs {
            let range = slots.get(k)?.range.clone();
            let slice = pop.get(range.clone()).unwrap_or(&[]);
            if let Some(&i) = ranking(slice).first() {
                if best.is_none_or(|b| slice[i].fitness > pop[b].fitness) {
                    best = Some(range.start + i);
                }
            }
        }
        best
    }

    /// The mean of each of the problem's metrics for the individual in
    /// `slot`, over the current generation's trials (replayed: the
    /// population keeps scores only; nothing without metrics). Every rank
    /// of a distributed run computes the same, so nothing is exchanged.
    fn metrics_of(&self, slot: usize) -> Vec<f64> {
        let problem = self.problem;
        if problem.metrics().is_empty() {
            return Vec::new();
        }
        let s = &self.state.settings;
        let (run, local) = self.locate(slot);
        let seed = run_slots(s)[run].seed;
        let genome = &self.state.population[slot].genome;
        let prepared = problem.prepare(&genome.to_fsa("candidate", &self.shape, problem.exits()));
        let g = self.state.generation;
        let ev = run_trials(problem, &prepared, s.trials.max(1) as u64, |t| {
            trial_rng(s, seed, g, local, t as usize)
        });
        ev.metrics.iter().map(|m| m.mean).collect()
    }

    /// Statistics of the individuals of the runs still going.
    fn stats(&self) -> GenerationStats {
        let slots = run_slots(&self.state.settings);
        let alive = self.alive_runs();
        let pop: Vec<&Individual> = alive
            .iter()
            .flat_map(|&k| &self.state.population[slots[k].range.clone()])
            .collect();
        let n = pop.len().max(1) as f64;
        let best = self.best();
        GenerationStats {
            generation: self.state.generation,
            run: 0,
            best: best.map(|b| b.fitness).unwrap_or(0.0),
            mean: pop.iter().map(|i| i.fitness).sum::<f64>() / n,
            worst: pop.iter().map(|i| i.fitness).fold(f64::INFINITY, f64::min),
            best_states: best.map(|b| b.genome.len()).unwrap_or(0),
            mean_states: pop.iter().map(|i| i.genome.len() as f64).sum::<f64>() / n,
            evaluations: self.state.evaluations,
            trials: 0,
            faults: 0,
            elapsed: self.state.elapsed,
            metrics: Vec::new(),
        }
    }

    /// The run's answer: the best of the current generation, or, with
    /// `final_candidates > 0`, the best of the candidates (the final
    /// generation's top ones and the best of each recent generation) re-tested
    /// on `final_trials` fresh trials (`[VALIDATE, t]`, common to all). In
    /// a portfolio, the candidates of every run still going, re-tested on
    /// the same worlds (with `final_candidates = 0`, each run's best).
    pub fn finish(&self) -> Option<RunResult> {
        self.finish_with(&mut Vec::new())
    }

    /// [`Search::finish`], taking the re-test scores of candidates already
    /// in `known` from there (the re-test trials are the same whatever the
    /// generation, so a genome's score cannot change) and leaving in it the
    /// scores of this call's candidates: for answers asked for again and
    /// again during a run (`fsac evolve --target`). The result is the same.
    pub fn finish_with(&self, known: &mut Vec<(Genome, f64)>) -> Option<RunResult> {
        self.finish_runs(&self.alive_runs(), known)
    }

    /// [`Search::finish_with`] over the candidates of the given runs only
    /// (the answer run `k` alone would give, with `&[k]`); ties go to the
    /// candidate listed first, so to the lower run.
    pub fn finish_runs(&self, runs: &[usize], known: &mut Vec<(Genome, f64)>) -> Option<RunResult> {
        let s = &self.state.settings;
        let stopped = self.state.generation < s.generations;
        let pop = &self.state.population;
        if pop.is_empty() {
            return None;
        }
        let slots = run_slots(s);
        if s.final_candidates == 0 && s.runs <= 1 && self.state.seeds.is_empty() {
            let best = &pop[*ranking(pop).first()?];
            return Some(RunResult {
                best: best.genome.clone(),
                fitness: best.fitness,
                validation: None,
                candidates: 1,
                generation: self.state.generation,
                stopped,
                run: 0,
            });
        }
        let mut candidates: Vec<(usize, &Individual)> = Vec::new();
        for &k in runs {
            let slice = &pop[slots[k].range.clone()];
            let order = ranking(slice);
            let from_population = order
                .iter()
                .take(s.final_candidates.max(1))
                .map(|&i| &slice[i]);
            for c in from_population.chain(self.recent(k).iter().rev()) {
                if !candidates.iter().any(|(_, k)| k.genome == c.genome) {
                    candidates.push((k, c));
                }
            }
        }
        // The seeds last, as candidates of the first run asked for.
        let first = runs.first().copied().unwrap_or(0);
        for c in &self.state.seeds {
            if !candidates.iter().any(|(_, k)| k.genome == c.genome) {
                candidates.push((first, c));
            }
        }
        if candidates.is_empty() {
            return None;
        }
        let exits = self.problem.exits();
        let scores: Vec<f64> = candidates
            .iter()
            .map(|(_, c)| match known.iter().find(|(g, _)| *g == c.genome) {
                Some(&(_, score)) => score,
                None => {
                    let fsa = c.genome.to_fsa("candidate", &self.shape, exits);
                    let prepared = self.problem.prepare(&fsa);
                    let ev = evaluate(self.problem, &prepared, s.final_trials as u64, |t| {
                        rng::stream(s.seed, &[tag::VALIDATE, t])
                    });
                    fitness(self.problem, &ev)
                }
            })
            .collect();
        *known = candidates
            .iter()
            .zip(&scores)
            .map(|((_, c), &score)| (c.genome.clone(), score))
            .collect();
        let mut pick = 0;
        for (i, &sc) in scores.iter().enumerate() {
            if sc > scores[pick] {
                pick = i;
            }
        }
        let (run, best) = candidates[pick];
        Some(RunResult {
            best: best.genome.clone(),
            fitness: best.fitness,
            validation: Some(scores[pick]),
            candidates: candidates.len(),
            generation: self.state.generation,
            stopped,
            run,
        })
    }
}

/// Ring migration among the islands of one run: the best of each island
/// replace the worst of the next, all chosen before any is moved; their
/// ages (if any: age layers) go with them.
fn migrate(
    next: &mut [Individual],
    ages: &mut [u64],
    islands: &[std::ops::Range<usize>],
    s: &Settings,
    g: u64,
) {
    if islands.len() < 2 || s.migrants == 0 || !g.is_multiple_of(s.migration_interval.max(1)) {
        return;
    }
    let moves: Vec<(usize, Vec<(Individual, u64)>)> = islands
        .iter()
        .enumerate()
        .map(|(j, r)| {
            let order = ranking(&next[r.clone()]);
            let m = s.migrants.min(r.len() - 1);
            let out = order[..m]
                .iter()
                .map(|&i| {
                    let at = r.start + i;
                    (next[at].clone(), ages.get(at).copied().unwrap_or(0))
                })
                .collect();
            ((j + 1) % islands.len(), out)
        })
        .collect();
    for (to, migrants) in moves {
        let r = islands[to].clone();
        let order = ranking(&next[r.clone()]);
        for (k, (m, age)) in migrants.into_iter().enumerate() {
            let worst = r.start + order[order.len() - 1 - k];
            next[worst] = m;
            if let Some(a) = ages.get_mut(worst) {
                *a = age;
            }
        }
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
