//! Portfolios of runs (`runs = K`, src/evolve/search.rs): run k is the single
//! run of its own seed, the bytes do not depend on threads or ranks, the
//! answer is chosen on common validation worlds, successive halving drops
//! the weaker half, a checkpoint resumes a portfolio, and `--target` stops at
//! the first run that passes on worlds `fsac eval` does not test on.

// Settings read best as a list of overrides.
#![allow(clippy::field_reassign_with_default)]

use crate::native::{explore, group, single as whole};

use crate::support::timeless;
use fsac::evolve::islands::{Exchange, LocalGroup};
use fsac::evolve::run::{Control, End, Event, Target};
use fsac::evolve::search::run_seed;
use fsac::evolve::{
    evaluate, load_checkpoint, save_checkpoint, tag, Run, RunConfig, RunResult, Search,
};
use fsac::rng;
use fsac::settings::Settings;
use std::sync::atomic::AtomicBool;

fn settings(runs: usize) -> Settings {
    let mut s = Settings::default();
    s.population = 16;
    s.generations = 6;
    s.trials = 12;
    s.initial_states = 20;
    s.seed = 5;
    s.crossover_rate = 0.5;
    s.elitism = 2;
    s.final_candidates = 3;
    s.final_trials = 40;
    s.runs = runs;
    s
}

#[test]
fn run_k_of_a_portfolio_is_the_single_run_of_its_seed() {
    let s = settings(3);
    let problem = explore::Explore::new(s.max_transitions);
    let mut portfolio = Search::new(&problem, s.clone()).unwrap();
    let mut alone: Vec<Search<'_, explore::Explore>> = (0..3)
        .map(|k| {
            let mut one = s.clone();
            one.runs = 1;
            one.seed = run_seed(s.seed, k);
            Search::new(&problem, one).unwrap()
        })
        .collect();
    assert_eq!(run_seed(s.seed, 0), s.seed, "run 0 is the plain run");
    for _ in 0..5 {
        portfolio.step();
        for (k, a) in alone.iter_mut().enumerate() {
            a.step();
            let n = s.population;
            let slice = &portfolio.state().population[k * n..(k + 1) * n];
            assert_eq!(
                slice,
                &a.state().population[..],
                "run {k}, generation {}",
                a.state().generation
            );
        }
    }
    // One statistics row per run and generation, each that run's own.
    let rows = &portfolio.state().run_history;
    assert_eq!(rows.len(), 3 * 5);
    for (k, a) in alone.iter().enumerate() {
        let mine: Vec<_> = rows.iter().filter(|r| r.run == k).collect();
        for (row, want) in mine.iter().zip(&a.state().history) {
            assert_eq!(
                (row.generation, row.best, row.mean, row.best_states),
                (want.generation, want.best, want.mean, want.best_states)
            );
        }
    }
}

#[test]
fn a_portfolio_gives_the_same_bytes_whatever_the_threads() {
    let mut s = settings(4);
    s.halving_every = 2;
    let one = whole(&s, 1);
    assert_eq!(one, whole(&s, 2));
    assert_eq!(one, whole(&s, 3));
}

#[test]
fn the_answer_is_the_best_run_answer_on_common_validation_worlds() {
    let s = settings(4);
    let problem = explore::Explore::new(s.max_transitions);
    let stop = AtomicBool::new(false);
    let (result, state) = fsac::evolve::evolve(&problem, s.clone(), &stop, |_| {}).unwrap();
    let search = Search::resume(&problem, state).unwrap();
    let each: Vec<RunResult> = (0..4)
        .map(|k| search.finish_runs(&[k], &mut Vec::new()).unwrap())
        .collect();
    let scores: Vec<f64> = each.iter().map(|r| r.validation.unwrap()).collect();
    let best = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // The first run with the best score: ties go to the lower run.
    let first = scores.iter().position(|&v| v == best).unwrap();
    assert_eq!(result.run, first, "{scores:?}");
    assert_eq!(result.validation, Some(best));
    assert_eq!(result.best, each[first].best);
    // The validation worlds are the portfolio seed's, the same for every run.
    let fsa = fsac::evolve::automaton(&problem, &result.best, "a");
    let prepared = fsac::evolve::Problem::prepare(&problem, &fsa);
    let again = evaluate(&problem, &prepared, s.final_trials as u64, |t| {
        rng::stream(s.seed, &[tag::VALIDATE, t])
    });
    assert_eq!(again.mean_reward, best);
}

#[test]
fn halving_drops_the_weaker_half_and_stops_breeding_it() {
    let mut s = settings(4);
    s.halving_every = 2;
    s.generations = 5;
    let problem = explore::Explore::new(s.max_transitions);
    let mut search = Search::new(&problem, s.clone()).unwrap();
    search.step();
    search.step();
    search.step();
    // At generation 2, two of four runs go, the ones whose answers scored less.
    let dropped = search.state().dropped.clone();
    assert_eq!(dropped.len(), 2, "{dropped:?}");
    assert!(dropped.iter().all(|&(_, g)| g == 2));
    let frozen: Vec<_> = dropped
        .iter()
        .map(|&(k, _)| search.state().population[k * 16..(k + 1) * 16].to_vec())
        .collect();
    search.step();
    search.step();
    // At generation 4, one of the two left; dropped runs keep their last generation.
    assert_eq!(search.state().dropped.len(), 3);
    for (&(k, _), before) in dropped.iter().zip(&frozen) {
        assert_eq!(
            &search.state().population[k * 16..(k + 1) * 16],
            &before[..]
        );
        assert!(!search
            .state()
            .run_history
            .iter()
            .any(|r| r.run == k && r.generation > 2));
    }
    let alive = search.alive_runs();
    assert_eq!(alive.len(), 1);
    assert_eq!(search.finish().unwrap().run, alive[0]);
}

#[test]
fn a_portfolio_resumes_from_a_checkpoint_as_if_never_stopped() {
    let mut s = settings(3);
    s.halving_every = 3;
    let problem = explore::Explore::new(s.max_transitions);
    let stop = AtomicBool::new(false);
    let (straight, straight_state) =
        fsac::evolve::evolve(&problem, s.clone(), &stop, |_| {}).unwrap();
    let mut first = s.clone();
    first.generations = 4;
    let (_, half) = fsac::evolve::evolve(&problem, first, &stop, |_| {}).unwrap();
    let mut loaded = load_checkpoint(&save_checkpoint(&half).unwrap()).unwrap();
    assert_eq!(loaded, half);
    loaded.settings.generations = s.generations;
    let mut run = Run::new(
        Search::resume(&problem, loaded).unwrap(),
        RunConfig::default(),
    );
    let go = |_: Event<'_, '_, explore::Explore>| Ok::<_, ()>(Control::Continue);
    run.run(&stop, go).unwrap();
    let resumed = run.answer(go).unwrap().unwrap().result;
    assert_eq!(resumed, straight);
    assert_eq!(timeless(run.search().state()), timeless(&straight_state));
}

#[test]
fn ranks_that_divide_the_runs_give_the_single_process_bytes() {
    let mut s = settings(4);
    s.halving_every = 3;
    let want = whole(&s, 2);
    for n in [2, 4] {
        for (rank, got) in group(&s, n, 1).iter().enumerate() {
            assert_eq!(got, &want, "rank {rank} of {n}");
        }
    }
    // Three ranks cannot share four runs' islands evenly.
    let problem = explore::Explore::new(s.max_transitions);
    let group = LocalGroup::new(3);
    let handles = group.ranks();
    let err = Search::new(&problem, s)
        .unwrap()
        .with_exchange(&handles[0] as &dyn Exchange)
        .err()
        .unwrap();
    assert!(
        err.contains("3 ranks must divide the portfolio's 4 islands"),
        "{err}"
    );
}

#[test]
fn a_target_stops_at_the_first_run_that_passes_on_worlds_eval_does_not_use() {
    let mut s = settings(3);
    s.generations = 30;
    let target = Target {
        rate: 0.3,
        every: 2,
        trials: 200,
        seed: 1,
    };
    let problem = explore::Explore::new(s.max_transitions);
    let config = RunConfig {
        target: Some(target),
        checkpoint_every: None,
    };
    let mut run = Run::new(Search::new(&problem, s.clone()).unwrap(), config);
    let mut retests = Vec::new();
    let mut on_event = |event: Event<'_, '_, explore::Explore>| {
        if let Event::Retest(r) = event {
            retests.push(r.clone());
        }
        Ok::<_, ()>(Control::Continue)
    };
    assert_eq!(
        run.run(&AtomicBool::new(false), &mut on_event),
        Ok(End::Reached)
    );
    let last = retests.last().unwrap().clone();
    assert!(last.reached);
    // No earlier run's own answer passed at that generation.
    let search = run.search();
    let fsa_of = |g: &fsac::evolve::Genome| fsac::evolve::automaton(&problem, g, "a");
    let held_out = |g: &fsac::evolve::Genome, kind: u64| {
        let prepared = fsac::evolve::Problem::prepare(&problem, &fsa_of(g));
        evaluate(&problem, &prepared, 200, |t| rng::stream(1, &[kind, t]))
    };
    for k in 0..last.result.run {
        let r = search.finish_runs(&[k], &mut Vec::new()).unwrap();
        assert!(held_out(&r.best, tag::RETEST).success_rate < 0.3, "run {k}");
    }
    // The re-test's worlds are the RETEST streams, not `fsac eval`'s TEST ones.
    let want = held_out(&last.result.best, tag::RETEST);
    assert_eq!(last.eval.success_rate, want.success_rate);
    assert_eq!(
        search
            .finish_runs(&[last.result.run], &mut Vec::new())
            .unwrap()
            .best,
        last.result.best
    );
}

#[test]
fn fsac_evolve_runs_a_portfolio_and_names_the_run_that_won() {
    let dir = crate::support::examples_copy();
    let out = crate::support::fsac_bin(
        &[
            "evolve",
            "explore.fsa",
            "-q",
            "-o",
            "p.fsa",
            "--generations",
            "3",
            "--set",
            "runs=3",
            "--set",
            "target=0",
            "--set",
            "halving_every=2",
            "--set",
            "population=12",
            "--set",
            "trials=10",
            "--set",
            "initial_states=10",
            "--set",
            "final_trials=100",
        ],
        dir.path(),
    );
    let err = crate::support::stderr(&out);
    assert_eq!(crate::support::code(&out), 0, "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("the answer is run "))
        .unwrap_or_else(|| panic!("no portfolio line: {err}"));
    assert!(line.contains(" of 3 (that run alone: --seed "), "{line}");
    assert!(line.contains("halving dropped runs "), "{line}");
    let text = std::fs::read_to_string(dir.path().join("p.fsa")).unwrap();
    assert!(
        text.contains("of a portfolio of 3 (that run alone: seed "),
        "{text}"
    );
    // One statistics row per run still going and generation, with its run.
    let csv = std::fs::read_to_string(dir.path().join("p.stats.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(
        lines.next().unwrap().starts_with("generation,run,best,"),
        "{csv}"
    );
    let keys: Vec<(String, String)> = lines
        .map(|l| {
            let mut f = l.split(',');
            (f.next().unwrap().into(), f.next().unwrap().into())
        })
        .collect();
    let of = |g: &str| keys.iter().filter(|(x, _)| x == g).count();
    assert_eq!((of("0"), of("1"), of("2"), of("3")), (3, 3, 3, 2), "{csv}");
    // `fsac plot` draws one line of them.
    let plot = crate::support::fsac_bin(&["plot", "p.stats.csv", "-o", "p.svg"], dir.path());
    assert_eq!(
        crate::support::code(&plot),
        0,
        "{}",
        crate::support::stderr(&plot)
    );
}
