//! Runs of the native exploration world that several test modules compare:
//! one process on a pool of N threads, and a group of in-process ranks (a
//! distributed run), each ending with its answer and its state's bytes.

use crate::support::timeless;
use fsac::evolve::islands::{Exchange, LocalGroup};
use fsac::evolve::run::{Control, End, Event};
use fsac::evolve::{evaluate, tag, Genome, Problem as _, Run, RunConfig, RunResult, Search};
use fsac::settings::Settings;
use std::sync::atomic::AtomicBool;

#[path = "../../benches/native/explore.rs"]
#[allow(clippy::duplicate_mod)]
pub mod explore;

pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

/// The small search whose answer the "beats its first generation" tests
/// of the plain search, ALPS and the archive compare with its start.
pub fn small_search() -> Settings {
    Settings {
        population: 40,
        generations: 25,
        trials: 40,
        initial_states: 30,
        selection: fsac::settings::Selection::Tournament,
        elitism: 2,
        seed: 3,
        ..Settings::default()
    }
}

/// A run of `s` to its end: the held-out mean reward (400 `[TEST, t]`
/// worlds of seed 99) of generation 0's best, and of the answer.
pub fn first_and_answer_held_out(s: &Settings) -> (f64, f64) {
    let problem = explore::Explore::new(s.max_transitions);
    let mut search = Search::new(&problem, s.clone()).unwrap();
    search.step();
    let first = search.best().unwrap().genome.clone();
    let mut run = Run::new(search, RunConfig::default());
    let go = |_: Event<'_, '_, explore::Explore>| Ok::<_, ()>(Control::Continue);
    run.run(&AtomicBool::new(false), go).unwrap();
    let last = run.answer(go).unwrap().unwrap().result.best;
    let score = |g: &Genome| {
        let prepared = problem.prepare(&fsac::evolve::automaton(&problem, g, "x"));
        evaluate(&problem, &prepared, 400, |t| {
            fsac::rng::stream(99, &[tag::TEST, t])
        })
        .mean_reward
    };
    (score(&first), score(&last))
}

/// One process on `threads` threads: the answer and the state.
pub fn single(s: &Settings, threads: usize) -> (RunResult, String) {
    pool(threads).install(|| {
        let problem = explore::Explore::new(s.max_transitions);
        let stop = AtomicBool::new(false);
        let (result, state) = fsac::evolve::evolve(&problem, s.clone(), &stop, |_| {}).unwrap();
        (result, timeless(&state))
    })
}

/// `ranks` threads as the ranks of one run, each scoring on its own
/// `threads` pool: what every rank ends with.
pub fn group(s: &Settings, ranks: usize, threads: usize) -> Vec<(RunResult, String)> {
    let group = LocalGroup::new(ranks);
    let handles = group.ranks();
    std::thread::scope(|scope| {
        let runs: Vec<_> = handles
            .iter()
            .map(|rank| {
                scope.spawn(move || {
                    pool(threads).install(|| {
                        let problem = explore::Explore::new(s.max_transitions);
                        let search = Search::new(&problem, s.clone())
                            .unwrap()
                            .with_exchange(rank as &dyn Exchange)
                            .unwrap();
                        let mut run = Run::new(search, RunConfig::default());
                        let go =
                            |_: Event<'_, '_, explore::Explore>| Ok::<_, ()>(Control::Continue);
                        assert_eq!(run.run(&AtomicBool::new(false), go), Ok(End::Done));
                        let answer = run.answer(go).unwrap().unwrap();
                        (answer.result, timeless(run.search().state()))
                    })
                })
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    })
}
