//! Islands across ranks (src/evolve/islands.rs): a group of in-process ranks
//! equals one process with as many islands, whatever the threads; migration moves genomes;
//! without migrants, island 0 is the one-island run.

// Settings read best as a list of overrides.
#![allow(clippy::field_reassign_with_default)]

use crate::native::{explore, group, single};

use fsac::evolve::islands::{Exchange, LocalGroup};
use fsac::evolve::run::{Control, End, Event};
use fsac::evolve::{Run, RunConfig, Search};
use fsac::settings::Settings;
use std::sync::atomic::AtomicBool;

fn settings(islands: usize) -> Settings {
    let mut s = Settings::default();
    s.population = 18;
    s.generations = 6;
    s.trials = 10;
    s.initial_states = 20;
    s.seed = 11;
    s.crossover_rate = 0.5;
    s.final_candidates = 2;
    s.final_trials = 30;
    s.islands = islands;
    s.elitism = 2;
    s.migration_interval = 2;
    s.migrants = 2;
    s
}

#[test]
fn one_rank_equals_the_single_process_run() {
    let s = settings(1);
    let want = single(&s, 2);
    assert_eq!(group(&s, 1, 2), vec![want]);
}

#[test]
fn ranks_equal_one_process_with_as_many_islands_whatever_the_threads() {
    for k in [2, 3] {
        let s = settings(k);
        let want = single(&s, 2);
        assert!(want.1.contains("island_history"), "per-island statistics");
        for threads in [1, 2] {
            let got = group(&s, k, threads);
            assert_eq!(got.len(), k);
            for (rank, run) in got.iter().enumerate() {
                assert_eq!(run, &want, "rank {rank} of {k}, {threads} threads");
            }
        }
    }
}

#[test]
fn a_rank_count_that_is_not_the_island_count_is_refused() {
    let s = settings(3);
    let problem = explore::Explore::new(s.max_transitions);
    let group = LocalGroup::new(2);
    let ranks = group.ranks();
    let err = Search::new(&problem, s)
        .unwrap()
        .with_exchange(&ranks[0] as &dyn Exchange)
        .err()
        .unwrap();
    assert!(err.contains("2 ranks need islands = 2"), "{err}");
}

/// Generations (after the first) in which the two islands share a genome.
fn shared_generations(migrants: usize) -> Vec<u64> {
    let mut s = settings(2);
    s.migration_interval = 1;
    s.migrants = migrants;
    s.final_candidates = 0;
    let problem = explore::Explore::new(s.max_transitions);
    let mut search = Search::new(&problem, s).unwrap();
    let mut shared = Vec::new();
    for _ in 0..6 {
        search.step();
        let pop = &search.state().population;
        let (a, b) = pop.split_at(pop.len() / 2);
        if a.iter().any(|x| b.iter().any(|y| y.genome == x.genome)) {
            shared.push(search.state().generation);
        }
    }
    shared
}

#[test]
fn migration_moves_genomes_between_islands() {
    // With migration every generation after the first shares a genome
    // between the islands; without it, islands bred apart share none.
    assert_eq!(shared_generations(1), vec![1, 2, 3, 4, 5]);
    assert_eq!(shared_generations(0), Vec::<u64>::new());
}

#[test]
fn without_migrants_island_zero_is_the_one_island_run() {
    // docs/scale.md, "Independent islands": island 0 draws the streams of the
    // one-island run of its seed (initial genomes, breeding pairs, trials),
    // so with `migrants: 0` it is that run, genome and fitness bits alike.
    let mut two = settings(2);
    two.migrants = 0;
    two.final_candidates = 0;
    let mut one = two.clone();
    one.islands = 1;
    one.population = two.population / 2;
    let problem = explore::Explore::new(two.max_transitions);
    let mut a = Search::new(&problem, one).unwrap();
    let mut b = Search::new(&problem, two).unwrap();
    for _ in 0..6 {
        a.step();
        b.step();
        let alone = &a.state().population;
        let island0 = &b.state().population[..alone.len()];
        assert_eq!(island0, &alone[..], "generation {}", a.state().generation);
        let island1 = &b.state().population[alone.len()..];
        assert_ne!(island1, &alone[..], "the second island is another search");
    }
}

const TINY: &[&str] = &[
    "evolve",
    "explore.fsa",
    "-q",
    "--set",
    "runs=1",
    "--set",
    "target=0",
    "--set",
    "map_elites=0",
    "--generations",
    "2",
    "--set",
    "population=12",
    "--set",
    "trials=10",
    "--set",
    "initial_states=10",
];

#[test]
fn islands_flag_outside_an_mpi_job_is_refused_with_exit_2() {
    let dir = crate::support::examples_copy();
    let mut args = TINY.to_vec();
    args.extend(["-o", "x.fsa", "--islands"]);
    let out = crate::support::fsac_bin(&args, dir.path());
    let err = crate::support::stderr(&out);
    assert_eq!(crate::support::code(&out), 2, "{err}");
    // Without the feature, the build is named; with it, the missing launcher.
    let why = if cfg!(feature = "mpi") {
        "no MPI launcher"
    } else {
        "built with MPI"
    };
    assert!(err.contains(why) && err.contains("docs/scale.md"), "{err}");
    assert!(!dir.path().join("x.fsa").exists());
}

#[test]
fn two_islands_write_per_island_statistics_beside_the_usual_ones() {
    let dir = crate::support::examples_copy();
    let mut args = TINY.to_vec();
    args.extend(["-o", "two.fsa", "--set", "islands=2"]);
    let out = crate::support::fsac_bin(&args, dir.path());
    assert_eq!(
        crate::support::code(&out),
        0,
        "{}",
        crate::support::stderr(&out)
    );
    let stats = std::fs::read_to_string(dir.path().join("two.stats.csv")).unwrap();
    assert!(stats.starts_with(fsac::evolve::GenerationStats::CSV_HEADER));
    assert_eq!(stats.lines().count(), 4, "{stats}");
    let islands = std::fs::read_to_string(dir.path().join("two.islands.csv")).unwrap();
    let lines: Vec<&str> = islands.lines().collect();
    assert_eq!(
        lines[0],
        "generation,island,best,mean,worst,best_states,mean_states"
    );
    // Generations 0..=2, islands 0 and 1.
    let keys: Vec<&str> = lines[1..].iter().map(|l| &l[..3]).collect();
    assert_eq!(keys, ["0,0", "0,1", "1,0", "1,1", "2,0", "2,1"]);
    // One island writes no such file.
    let mut args = TINY.to_vec();
    args.extend(["-o", "one.fsa"]);
    let out = crate::support::fsac_bin(&args, dir.path());
    assert_eq!(
        crate::support::code(&out),
        0,
        "{}",
        crate::support::stderr(&out)
    );
    assert!(!dir.path().join("one.islands.csv").exists());
}

#[test]
fn a_stop_on_one_rank_stops_every_rank_after_the_same_generation() {
    let s = &settings(2);
    let group = LocalGroup::new(2);
    let handles = group.ranks();
    let ends: Vec<u64> = std::thread::scope(|scope| {
        let runs: Vec<_> = handles
            .iter()
            .map(|rank| {
                scope.spawn(move || {
                    let problem = explore::Explore::new(s.max_transitions);
                    let search = Search::new(&problem, s.clone())
                        .unwrap()
                        .with_exchange(rank as &dyn Exchange)
                        .unwrap();
                    let mut run = Run::new(search, RunConfig::default());
                    let end = run.run(&AtomicBool::new(false), |e: Event<'_, '_, _>| {
                        // Only rank 1 is asked to stop, after generation 2.
                        Ok::<_, ()>(match e {
                            Event::Generation(g) if rank.rank() == 1 && g.stats.generation == 2 => {
                                Control::Stop
                            }
                            _ => Control::Continue,
                        })
                    });
                    // Rank 0 was not asked, yet it stops too.
                    assert_eq!(end, Ok(End::Stopped));
                    run.search().state().generation
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    assert_eq!(ends, vec![2, 2]);
}
