//! The MAP-Elites archive (src/evolve/elites.rs): off it leaves the search
//! as it was, on it gives the same bytes whatever the threads and across a
//! checkpoint, each generation opens with the best automaton of each cell
//! of the last one (one per cell, the best cells first), the best is never
//! lost, bad settings are refused, and a small search with it still learns.

// Settings read best as a list of overrides.
#![allow(clippy::field_reassign_with_default)]

#[path = "../../benches/native/explore.rs"]
#[allow(clippy::duplicate_mod)]
mod explore;

use crate::alps::{digest, state_of, whole};
use crate::support::timeless;
use fsac::evolve::{elites, load_checkpoint, save_checkpoint, Problem, Search, Shape};
use fsac::settings::{ElitismMode, Settings};
use std::collections::BTreeSet;

fn settings() -> Settings {
    let mut s = crate::alps::settings();
    s.age_layers = 0;
    s.map_elites = 8;
    s.cell_states = 3;
    s
}

#[test]
fn without_an_archive_the_search_is_what_it_was() {
    // ALPS's pinned digest of the plain search (tests/it/alps.rs), taken
    // before either option existed.
    let mut s = settings();
    s.map_elites = 0;
    let plain = state_of(&s);
    assert_eq!(digest(&plain), 0x203f_7da9_f387_b25a);
    s.map_elites = 8;
    assert_ne!(state_of(&s).population, plain.population);
}

#[test]
fn the_archive_gives_the_same_bytes_whatever_the_threads() {
    let s = settings();
    assert_eq!(whole(&s, 1), whole(&s, 2));
    // Inside each island of each run of a portfolio, with migration.
    let mut s = settings();
    s.population = 36;
    s.islands = 2;
    s.migrants = 1;
    s.runs = 2;
    s.halving_every = 4;
    s.map_elites = 6;
    assert_eq!(whole(&s, 1), whole(&s, 3));
}

#[test]
fn each_generation_opens_with_the_last_ones_best_of_each_cell() {
    let mut s = settings();
    s.elite_reevaluate = false;
    let problem = explore::Explore::new(s.max_transitions);
    let shape = Shape::from_skills(problem.skills());
    let mut search = Search::new(&problem, s.clone()).unwrap();
    search.step();
    let mut best_before = f64::MIN;
    let mut widest = 0;
    for g in 1..=s.generations {
        let old = search.state().population.clone();
        let archive = elites::archive(&old, 0..old.len(), &shape, s.cell_states, s.map_elites);
        search.step();
        let new = &search.state().population;
        assert_eq!(new.len(), s.population);
        // One per cell, best cells first, each the best of its cell.
        let cells: BTreeSet<Vec<u8>> = archive
            .iter()
            .map(|&i| elites::cell(&old[i].genome, &shape, s.cell_states))
            .collect();
        assert_eq!(cells.len(), archive.len(), "generation {g}");
        for w in archive.windows(2) {
            assert!(old[w[0]].fitness >= old[w[1]].fitness);
        }
        for &i in &archive {
            let c = elites::cell(&old[i].genome, &shape, s.cell_states);
            for o in &old {
                if elites::cell(&o.genome, &shape, s.cell_states) == c {
                    assert!(o.fitness <= old[i].fitness, "generation {g}");
                }
            }
        }
        // The next generation starts with them, scores kept.
        for (k, &i) in archive.iter().enumerate() {
            assert_eq!(new[k].genome, old[i].genome, "generation {g}, elite {k}");
            assert_eq!(new[k].fitness, old[i].fitness);
        }
        widest = widest.max(archive.len());
        let best = new.iter().map(|i| i.fitness).fold(f64::MIN, f64::max);
        assert!(best >= best_before, "generation {g}");
        best_before = best;
    }
    // The archive holds more than one structure: it is not plain elitism.
    assert!(widest > 2, "{widest}");
}

#[test]
fn a_checkpoint_resumes_to_the_same_bytes() {
    let s = settings();
    let straight = state_of(&s);
    let mut first = s.clone();
    first.generations = 4;
    let half = state_of(&first);
    let mut loaded = load_checkpoint(&save_checkpoint(&half).unwrap()).unwrap();
    loaded.settings.generations = s.generations;
    let problem = explore::Explore::new(s.max_transitions);
    let mut search = Search::resume(&problem, loaded).unwrap();
    while !search.is_done() {
        search.step();
    }
    assert_eq!(timeless(search.state()), timeless(&straight));
}

#[test]
fn settings_an_archive_cannot_hold_are_refused() {
    let problem = explore::Explore::new(30);
    let mut s = settings();
    s.elitism_mode = ElitismMode::Original;
    let e = Search::new(&problem, s).err().unwrap();
    assert!(e.contains("elitism_mode"), "{e}");
    let mut s = settings();
    s.age_layers = 2;
    let e = Search::new(&problem, s).err().unwrap();
    assert!(e.contains("choose one"), "{e}");
}

#[test]
fn an_island_smaller_than_the_archive_keeps_fewer_cells() {
    // 24 over 4 islands: 6 each, so at most 3 cells and 3 children each.
    let mut s = settings();
    s.islands = 4;
    s.map_elites = 10;
    s.elite_reevaluate = false;
    let problem = explore::Explore::new(s.max_transitions);
    let shape = Shape::from_skills(problem.skills());
    let mut search = Search::new(&problem, s.clone()).unwrap();
    search.step();
    for _ in 0..4 {
        let old = search.state().population.clone();
        search.step();
        let new = &search.state().population;
        for island in 0..4 {
            let r = island * 6..island * 6 + 6;
            let archive = elites::archive(&old, r.clone(), &shape, s.cell_states, 3);
            // The archive's best opens the island (migrants replace the worst).
            assert_eq!(new[r.start].genome, old[archive[0]].genome);
        }
    }
    assert_eq!(whole(&s, 1), whole(&s, 2));
}

#[test]
fn a_small_search_with_an_archive_beats_its_first_generation() {
    let mut s = crate::native::small_search();
    s.map_elites = 12;
    let (a, b) = crate::native::first_and_answer_held_out(&s);
    assert!(b > a + 0.05, "first {a}, last {b}");
}

#[test]
fn fsac_evolve_searches_with_an_archive() {
    // `--set map_elites=10` on examples/explore.fsa: `fsac evolve` uses it
    // (the populations differ from the ones without), and its bytes do
    // not depend on the threads.
    use crate::support::{code, examples_copy, fsac_bin, stderr};
    let dir = examples_copy();
    let run = |out: &str, threads: &str, extra: &[&str]| {
        let mut args = vec![
            "evolve",
            "explore.fsa",
            "-q",
            "-o",
            out,
            "--threads",
            threads,
            "--generations",
            "3",
            "--set",
            "runs=1",
            "--set",
            "target=0",
            "--set",
            "population=24",
            "--set",
            "trials=10",
            "--set",
            "initial_states=10",
        ];
        args.extend_from_slice(extra);
        let o = fsac_bin(&args, dir.path());
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let stats = out.replace(".fsa", ".stats.csv");
        // The statistics without their wall-time column.
        let stats = std::fs::read_to_string(dir.path().join(stats)).unwrap();
        let header = stats.lines().next().unwrap().split(',').collect::<Vec<_>>();
        let keep: Vec<usize> = (0..header.len())
            .filter(|&i| header[i] != "elapsed")
            .collect();
        let stats: Vec<String> = stats
            .lines()
            .map(|l| {
                let cells: Vec<&str> = l.split(',').collect();
                keep.iter().map(|&i| cells[i]).collect::<Vec<_>>().join(",")
            })
            .collect();
        (
            std::fs::read_to_string(dir.path().join(out)).unwrap(),
            stats,
        )
    };
    let archive = ["--set", "map_elites=10"];
    let with = run("a.fsa", "1", &archive);
    assert_eq!(with, run("b.fsa", "2", &archive));
    let without = run("c.fsa", "1", &[]);
    // The same first generation, then other populations.
    assert_eq!(with.1[..2], without.1[..2]);
    assert_ne!(with.1, without.1);
}
