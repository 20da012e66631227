//! Tests of the evolutionary search: operator invariants, determinism, checkpoints, a small evolution, scaling.

// Settings read best as a list of overrides.
#![allow(clippy::field_reassign_with_default)]

#[path = "../../benches/native/explore.rs"]
mod explore;

use crate::support::timeless;
use fsac::evolve::genome::{Genome, Shape};
use fsac::evolve::operators;
use fsac::evolve::run::{Control, Event};
use fsac::evolve::{
    evaluate, linear_scaling, load_checkpoint, save_checkpoint, tag, Problem, Run, RunConfig,
    Search,
};
use fsac::fsa::SkillId;
use fsac::rng;
use fsac::settings::{GeneMutation, Pairing, Selection, Settings};
use proptest::prelude::*;
use rand::Rng as _;
use std::sync::atomic::AtomicBool;

fn toy_shape() -> Shape {
    // A skill with three outcomes, one with none (exit-only), one with genes;
    // skill 3 has a real and a 4-valued gene, skill 4 one 3-valued gene.
    Shape {
        degrees: vec![1, 2, 1, 3, 0],
        genes: vec![21, 0, 0, 2, 1],
        levels: vec![vec![0; 21], vec![], vec![], vec![0, 4], vec![3]],
        ids: (0..5).map(SkillId).collect(),
        sigs: Vec::new(),
    }
}

fn explore_shape() -> Shape {
    Shape::from_skills(explore::Explore::new(30).skills())
}

fn settings_from(r: &mut rng::Rng) -> Settings {
    let mut s = Settings::default();
    s.mutation_rate = r.random::<f64>();
    s.add_state_rate = r.random::<f64>();
    s.remove_state_rate = r.random::<f64>();
    s.big_change_rate = r.random::<f64>();
    s.reroute_rate = r.random::<f64>();
    s.gene_rate = r.random::<f64>();
    s.start_change_rate = r.random::<f64>();
    s.gene_sigma = r.random::<f64>() * 0.5;
    s.max_states = if r.random::<bool>() { 0 } else { 8 };
    s.gene_mutation = if r.random::<bool>() {
        GeneMutation::Pyevolve
    } else {
        GeneMutation::Independent
    };
    s.crossover_pairing = if r.random::<bool>() {
        Pairing::Bfs
    } else {
        Pairing::Number
    };
    s
}

fn check_all(g: &Genome, shape: &Shape, issued: &mut u32) {
    g.check(shape, true).unwrap();
    // Numbers are never reused: the counter only grows.
    assert!(g.next_number() >= *issued);
    *issued = g.next_number();
    let back = Genome::from_data(&g.to_data()).unwrap();
    assert_eq!(&back, g);
    let fsa = g.to_fsa("t", shape, &["success".to_string()]);
    assert!(fsa.states.windows(2).all(|w| w[0].number < w[1].number));
    assert_eq!(fsa.states[fsa.start as usize].number, g.start());
    // Back from the automaton: the same states and edges, and genes that map
    // to the same values (several genes can map to one value, so the genes
    // themselves may differ in the last bits).
    let again = Genome::from_fsa(&fsa, shape).unwrap();
    let strip = |g: &Genome| {
        let mut d = g.to_data().states;
        d.iter_mut().for_each(|s| s.genes.clear());
        d
    };
    assert_eq!(strip(&again), strip(g));
    assert_eq!(again.to_fsa("t", shape, &["success".to_string()]), fsa);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn operators_keep_the_invariants(seed in any::<u64>(), ops in 1usize..25, toy in any::<bool>(), n in 1usize..40) {
        let shape = if toy { toy_shape() } else { explore_shape() };
        let mut r = rng::stream(seed, &[]);
        let s = settings_from(&mut r);
        let mut a = operators::random_genome(&shape, n, &s, &mut r);
        let mut b = operators::random_genome(&shape, n + 3, &s, &mut r);
        let (mut ia, mut ib) = (0, 0);
        check_all(&a, &shape, &mut ia);
        check_all(&b, &shape, &mut ib);
        for _ in 0..ops {
            match r.random_range(0..6) {
                0 => operators::mutate(&mut a, &shape, &s, &mut r),
                1 => {
                    operators::add_state(&mut a, &shape, s.max_states, &mut r);
                    operators::prune(&mut a, s.prune);
                }
                2 => {
                    operators::remove_state(&mut a, &mut r);
                    operators::fix_start(&mut a, &mut r);
                    operators::prune(&mut a, s.prune);
                }
                3 => {
                    let nums = a.numbers();
                    let n = nums[r.random_range(0..nums.len())];
                    operators::mutate_state(&mut a, &shape, n, &s, &mut r);
                    operators::fix_start(&mut a, &mut r);
                    operators::prune(&mut a, s.prune);
                }
                4 => {
                    operators::select_random_start(&mut a, &mut r);
                    operators::prune(&mut a, s.prune);
                }
                _ => {
                    let (c, d) = operators::crossover(&a, &b, &shape, &s, &mut r);
                    a = c;
                    b = d;
                    check_all(&b, &shape, &mut ib);
                }
            }
            check_all(&a, &shape, &mut ia);
        }
    }
}

#[test]
fn pyevolve_gene_mutation_perturbs_a_fixed_number_of_genes() {
    // 21 genes at rate 0.1: round(2.1) = 2 draws (with replacement), so at most 2 change.
    for seed in 0..200 {
        let mut r = rng::stream(seed, &[]);
        let mut genes = vec![0.5; 21];
        operators::mutate_genes(&mut genes, &[], 0.1, 0.05, GeneMutation::Pyevolve, &mut r);
        let changed = genes.iter().filter(|&&g| g != 0.5).count();
        assert!((1..=2).contains(&changed), "{changed}");
        assert!(genes.iter().all(|g| (0.0..=1.0).contains(g)));
    }
}

#[test]
fn linear_scaling_formula() {
    let close = |a: &[f64], b: &[f64]| {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    };
    // First branch: a = 0.2·avg/(max − avg), b = avg·(max − 1.2·avg)/(max − avg).
    close(&linear_scaling(&[0.1, 0.5, 0.9]), &[0.4, 0.5, 0.6]);
    // avg 0.3, max 0.9: a = 0.1, b = 0.27.
    close(&linear_scaling(&[0.0, 0.0, 0.9]), &[0.27, 0.27, 0.36]);
    // Second branch (min ≤ 1.2·avg − max/1.2 − 1): avg 16.2, a = 16.2/15.2, b = −a.
    close(
        &linear_scaling(&[1.0, 20.0, 20.0, 20.0, 20.0]),
        &[0.0, 20.25, 20.25, 20.25, 20.25],
    );
    // Flat: unchanged.
    close(&linear_scaling(&[0.2, 0.2]), &[0.2, 0.2]);
}

fn small_settings() -> Settings {
    let mut s = Settings::default();
    s.population = 16;
    s.generations = 6;
    s.trials = 12;
    s.initial_states = 20;
    s.seed = 7;
    s.crossover_rate = 0.5;
    s.final_candidates = 3;
    s.final_trials = 40;
    s
}

fn run_in_pool(threads: usize, s: &Settings) -> (String, String) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let problem = explore::Explore::new(s.max_transitions);
        let stop = AtomicBool::new(false);
        let (result, state) = fsac::evolve::evolve(&problem, s.clone(), &stop, |_| {}).unwrap();
        (serde_json::to_string(&result).unwrap(), timeless(&state))
    })
}

#[test]
fn same_seed_same_result_whatever_the_thread_count() {
    for selection in [Selection::Roulette, Selection::Tournament] {
        let mut s = small_settings();
        s.selection = selection;
        let one = run_in_pool(1, &s);
        let two = run_in_pool(2, &s);
        assert_eq!(one, two);
    }
    let mut s = small_settings();
    s.islands = 3;
    s.migration_interval = 2;
    s.migrants = 2;
    assert_eq!(run_in_pool(1, &s), run_in_pool(2, &s));
    let mut s = small_settings();
    s.common_random_numbers = false;
    s.elitism_mode = fsac::settings::ElitismMode::Original;
    assert_eq!(run_in_pool(1, &s), run_in_pool(2, &s));
}

#[test]
fn checkpoint_resume_gives_the_same_run() {
    let s = small_settings();
    let problem = explore::Explore::new(s.max_transitions);
    let stop = AtomicBool::new(false);
    let (straight, straight_state) =
        fsac::evolve::evolve(&problem, s.clone(), &stop, |_| {}).unwrap();

    let mut first = s.clone();
    first.generations = 3;
    let (_, half) = fsac::evolve::evolve(&problem, first, &stop, |_| {}).unwrap();
    let text = save_checkpoint(&half).unwrap();
    let mut loaded = load_checkpoint(&text).unwrap();
    assert_eq!(loaded, half);
    loaded.settings.generations = s.generations;
    let mut run = Run::new(
        Search::resume(&problem, loaded).unwrap(),
        RunConfig::default(),
    );
    let mut seen = Vec::new();
    let mut on_event = |event: Event<'_, '_, explore::Explore>| {
        if let Event::Generation(g) = event {
            seen.push(g.stats.generation);
        }
        Ok::<_, ()>(Control::Continue)
    };
    run.run(&stop, &mut on_event).unwrap();
    let resumed = run.answer(&mut on_event).unwrap().unwrap().result;
    assert_eq!(seen, vec![4, 5, 6]);
    assert_eq!(resumed, straight);
    // History and population agree too (the settings differ only in `generations`, restored above).
    assert_eq!(timeless(run.search().state()), timeless(&straight_state));
}

#[test]
fn resume_refuses_another_skill_table() {
    let s = small_settings();
    let problem = explore::Explore::new(s.max_transitions);
    let stop = AtomicBool::new(false);
    let (_, mut state) = fsac::evolve::evolve(&problem, s, &stop, |_| {}).unwrap();
    state.skills[0].params = vec![(
        "brain".into(),
        fsac::fsa::ParamKind::Real {
            len: 3,
            lo: 0.0,
            hi: 1.0,
        },
    )];
    assert!(Search::resume(&problem, state).is_err());
}

#[test]
fn stop_flag_ends_the_run_early() {
    let s = small_settings();
    let problem = explore::Explore::new(s.max_transitions);
    let stop = AtomicBool::new(false);
    let progress = |g: &fsac::evolve::GenerationStats| {
        if g.generation == 2 {
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    };
    let (r, _) = fsac::evolve::evolve(&problem, s, &stop, progress).unwrap();
    assert!(r.stopped);
    assert_eq!(r.generation, 2);
}

#[test]
fn finish_with_a_memo_answers_as_finish_does() {
    // `evolve --target` asks for the answer again and again, keeping the
    // candidates' re-test scores between calls: the answers must not change.
    let mut s = small_settings();
    s.generations = 12;
    s.final_candidates = 4;
    let problem = explore::Explore::new(s.max_transitions);
    let mut search = Search::new(&problem, s).unwrap();
    let mut memo = Vec::new();
    let mut reused = 0;
    while !search.is_done() {
        search.step();
        let known: Vec<Genome> = memo
            .iter()
            .map(|(g, _): &(Genome, f64)| g.clone())
            .collect();
        let with = search.finish_with(&mut memo).unwrap();
        assert_eq!(
            with,
            search.finish().unwrap(),
            "generation {}",
            search.state().generation
        );
        reused += memo.iter().filter(|(g, _)| known.contains(g)).count();
        // The memo holds exactly this call's candidates.
        assert_eq!(memo.len(), with.candidates);
    }
    assert!(reused > 0, "consecutive generations share candidates");
}

#[test]
fn a_small_evolution_beats_its_first_generation() {
    let s = crate::native::small_search();
    let (a, b) = crate::native::first_and_answer_held_out(&s);
    assert!(b > a + 0.05, "first {a}, last {b}");
}

#[test]
fn native_world_geometry() {
    use explore::sees;
    use std::f64::consts::PI;
    assert!(sees((0.0, 0.0, 0.0), 1.0, 0.0));
    assert!(!sees((0.0, 0.0, 0.0), 1.5, 0.0), "range is strict");
    assert!(
        sees((0.0, 0.0, 0.0), 1.0, 1.0),
        "the cone edge is inclusive"
    );
    assert!(!sees((0.0, 0.0, 0.0), 1.0, 1.01));
    assert!(sees((0.0, 0.0, PI), -1.0, 0.01), "bearing wraps once");
    assert!(!sees((0.0, 0.0, 0.0), -1.0, 0.0));
    for t in 0..500 {
        let mut r = rng::stream(5, &[t]);
        let w = explore::World::draw(&mut r).unwrap();
        assert!(!sees(w.robot, w.obj_x, w.obj_y) && !sees(w.robot, w.table_x, w.table_y));
        assert!((3.3..5.0).contains(&w.size_x) && (3.3..5.0).contains(&w.size_y));
        assert!((w.obj_x - w.table_x).abs() <= w.table_w / 2.0);
    }
}

#[test]
fn native_trials_are_repeatable_and_bounded() {
    let problem = explore::Explore::new(30);
    let fsa = explore::figure2(&mut rng::stream(1, &[0]));
    let shape = explore_shape();
    Genome::from_fsa(&fsa, &shape)
        .unwrap()
        .check(&shape, true)
        .unwrap();
    let p = problem.prepare(&fsa);
    for t in 0..50 {
        let a = problem.trial(&p, &mut rng::stream(2, &[t]));
        let b = problem.trial(&p, &mut rng::stream(2, &[t]));
        assert_eq!(a, b);
        assert!(a.transitions <= 30);
    }
}

/// `evaluate` adds trials chunk by chunk (memory does not grow with the
/// trials) and gives exactly what the one-by-one `run_trials` gives.
#[test]
fn parallel_evaluation_in_chunks_equals_the_sequential_one() {
    let problem = explore::Explore::new(30);
    let fsa = explore::figure2(&mut rng::stream(4, &[0]));
    let prepared = problem.prepare(&fsa);
    let stream = |t: u64| rng::stream(9, &[tag::TEST, t]);
    // More than one chunk (16,384 trials), and a partial last one.
    let trials = 20_000;
    let a = evaluate(&problem, &prepared, trials, stream);
    let b = fsac::evolve::run_trials(&problem, &prepared, trials, stream);
    assert_eq!(a, b);
    assert_eq!(a.trials, trials);
    assert_eq!(a.successes + a.failures + a.timeouts + a.faults, trials);
}
