//! Age layers (ALPS, src/evolve/alps.rs): off they leave the search as it
//! was, on they give the same bytes whatever the threads and across a
//! checkpoint, ages grow by one a generation and the bottom layer is drawn
//! afresh every `age_gap` generations, the best is never lost, and a small
//! search with them still learns.

// Settings read best as a list of overrides.
#![allow(clippy::field_reassign_with_default)]

#[path = "../../benches/native/explore.rs"]
#[allow(clippy::duplicate_mod)]
mod explore;

use crate::support::timeless;
use fsac::evolve::alps;
use fsac::evolve::{load_checkpoint, save_checkpoint, Genome, RunState, Search};
use fsac::settings::{ElitismMode, Selection, Settings};
use std::sync::atomic::AtomicBool;

pub fn settings() -> Settings {
    let mut s = Settings::default();
    s.population = 24;
    s.generations = 9;
    s.trials = 12;
    s.initial_states = 20;
    s.seed = 11;
    s.crossover_rate = 0.5;
    s.selection = Selection::Tournament;
    s.elitism = 4;
    s.final_candidates = 3;
    s.final_trials = 40;
    s.age_layers = 3;
    s.age_gap = 3;
    s
}

pub fn whole(s: &Settings, threads: usize) -> String {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let problem = explore::Explore::new(s.max_transitions);
        let stop = AtomicBool::new(false);
        let (result, state) = fsac::evolve::evolve(&problem, s.clone(), &stop, |_| {}).unwrap();
        format!(
            "{}\n{}",
            serde_json::to_string(&result).unwrap(),
            timeless(&state)
        )
    })
}

/// The population's genomes and scores, and the history's scores: what
/// the search computed, without the settings (whose keys grow).
pub fn digest(state: &RunState) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for i in &state.population {
        eat(serde_json::to_string(&i.genome).unwrap().as_bytes());
        eat(&i.fitness.to_bits().to_le_bytes());
    }
    for g in &state.history {
        eat(&g.best.to_bits().to_le_bytes());
        eat(&g.mean.to_bits().to_le_bytes());
    }
    h
}

pub fn state_of(s: &Settings) -> RunState {
    let problem = explore::Explore::new(s.max_transitions);
    let stop = AtomicBool::new(false);
    fsac::evolve::evolve(&problem, s.clone(), &stop, |_| {})
        .unwrap()
        .1
}

#[test]
fn without_layers_the_search_is_what_it_was() {
    // The digest of this run before age layers existed (commit ab3754d): a
    // change of the plain search's bytes fails here.
    let mut s = settings();
    s.age_layers = 0;
    let plain = state_of(&s);
    assert!(plain.ages.is_empty());
    assert_eq!(digest(&plain), 0x203f_7da9_f387_b25a);
    // One layer is no layers.
    s.age_layers = 1;
    let one = state_of(&s);
    assert_eq!(one.population, plain.population);
    assert_eq!(one.history.len(), plain.history.len());
    assert!(one.ages.is_empty());
    // And the layered search is another.
    s.age_layers = 3;
    assert_ne!(state_of(&s).population, plain.population);
}

#[test]
fn layers_give_the_same_bytes_whatever_the_threads() {
    let s = settings();
    let one = whole(&s, 1);
    assert_eq!(one, whole(&s, 2));
    // Inside each island of each run of a portfolio, with migration.
    let mut s = settings();
    s.population = 36;
    s.islands = 2;
    s.migrants = 1;
    s.runs = 2;
    s.halving_every = 4;
    let one = whole(&s, 1);
    assert_eq!(one, whole(&s, 3));
}

#[test]
fn ages_grow_and_the_bottom_layer_is_drawn_afresh_every_age_gap() {
    let s = settings();
    let problem = explore::Explore::new(s.max_transitions);
    let mut search = Search::new(&problem, s.clone()).unwrap();
    search.step();
    let layers = alps::layer_ranges(0..s.population, s.age_layers);
    let (gap, bottom) = (s.age_gap, layers[0].clone());
    let mut refreshed = 0;
    for g in 1..=s.generations {
        search.step();
        let st = search.state();
        assert_eq!(st.ages.len(), st.population.len());
        if g < gap {
            // Everything descends from generation 0.
            assert!(st.ages.iter().all(|&a| a == g), "{g}: {:?}", st.ages);
        }
        if g % gap == 0 {
            refreshed += 1;
            assert!(st.ages[bottom.clone()].iter().all(|&a| a == 0), "{g}");
            let fresh =
                fsac::evolve::search::fresh_genomes(&problem, &s, s.seed, g, 0, bottom.len());
            let got: Vec<Genome> = st.population[bottom.clone()]
                .iter()
                .map(|i| i.genome.clone())
                .collect();
            assert_eq!(got, fresh, "generation {g}");
            // The rest is one generation older than anything drawn since.
            assert!(st.ages[bottom.end..].iter().all(|&a| a >= 1), "{g}");
        } else {
            assert!(st.ages[bottom.clone()].iter().all(|&a| a == g % gap), "{g}");
        }
        // Each layer below the top holds only ages it admits; the oldest
        // lineage is generation 0's.
        for (i, r) in layers.iter().enumerate() {
            if let Some(limit) = alps::age_limit(i, layers.len(), gap) {
                assert!(st.ages[r.clone()].iter().all(|&a| a < limit), "{g} {i}");
            }
        }
        assert_eq!(st.ages.iter().max(), Some(&g));
    }
    assert_eq!(refreshed, 3);
}

#[test]
fn the_best_is_never_lost() {
    // Elites keep their scores: the best score may only grow, also in the
    // generations where the bottom layer is drawn afresh.
    let mut s = settings();
    s.elite_reevaluate = false;
    s.age_gap = 2;
    s.generations = 10;
    let state = state_of(&s);
    for w in state.history.windows(2) {
        assert!(w[1].best >= w[0].best, "{:?}", state.history);
    }
}

#[test]
fn a_checkpoint_resumes_to_the_same_bytes() {
    let s = settings();
    let straight = state_of(&s);
    for cut in [0, 4] {
        let mut first = s.clone();
        first.generations = cut;
        let half = state_of(&first);
        let mut loaded = load_checkpoint(&save_checkpoint(&half).unwrap()).unwrap();
        assert_eq!(loaded, half);
        loaded.settings.generations = s.generations;
        let problem = explore::Explore::new(s.max_transitions);
        let mut search = Search::resume(&problem, loaded).unwrap();
        while !search.is_done() {
            search.step();
        }
        assert_eq!(
            timeless(search.state()),
            timeless(&straight),
            "cut at {cut}"
        );
    }
    // Ages that do not fit the population are refused.
    let mut bad = straight.clone();
    bad.ages.pop();
    let problem = explore::Explore::new(s.max_transitions);
    assert!(Search::resume(&problem, bad).is_err());
}

#[test]
fn settings_layers_cannot_hold_are_refused() {
    let problem = explore::Explore::new(30);
    let mut s = settings();
    s.elitism_mode = ElitismMode::Original;
    let e = Search::new(&problem, s).err().unwrap();
    assert!(e.contains("elitism_mode"), "{e}");
    let mut s = settings();
    s.age_layers = 13;
    let e = Search::new(&problem, s).err().unwrap();
    assert!(e.contains("at least 26 individuals per island"), "{e}");
    let mut s = settings();
    s.islands = 5;
    assert!(Search::new(&problem, s).is_err());
}

#[test]
fn a_small_layered_search_beats_its_first_generation() {
    let mut s = crate::native::small_search();
    s.age_layers = 4;
    s.age_gap = 5;
    let (a, b) = crate::native::first_and_answer_held_out(&s);
    assert!(b > a + 0.05, "first {a}, last {b}");
}
