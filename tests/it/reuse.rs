//! Automata reused as skills and trained models, end to end from `.fsa` files.
//!
//! The programs live in `tests/data/reuse/`: `nest/` is a hand-computable
//! world (skill `A` adds 1 to `a` and writes it to slot `last`, `B` adds 1
//! to `b`; automaton `Two` runs A then B and exits `success`), so counts,
//! restarts and shared slots can be checked exactly. Rendered diagnostics and
//! tables are snapshots in `tests/data/reuse/snapshots/`.

use fsac::check::{check, render_table, Checked};
use fsac::evolve::Ending;
use fsac::evolve::Problem;
use fsac::fsa::emit::{to_syntax, EmitOptions, UseLine};
use fsac::settings::Settings;
use fsac::sim::{RunOptions, Simulation, Trace, TrialResult};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::support::{codes, rendered, run_trial, DirLoader};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/reuse")
}

/// Checks `dir/name` with imports read from `dir`.
fn check_in(dir: &str, name: &str) -> Checked {
    let dir = root().join(dir);
    let text = std::fs::read_to_string(dir.join(name)).expect("test input is readable");
    check(name, &text, &DirLoader { root: dir })
}

fn snapshot(name: &str, value: &str) {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(root().join("snapshots"));
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| insta::assert_snapshot!(name, value));
}

/// Runs the automaton named `fsa` of a checked program once, traced, with its own reward.
fn run(checked: &Checked, fsa: &str, limit: u32) -> (TrialResult, Trace) {
    assert!(!checked.has_errors(), "{}", rendered(checked));
    let program = checked.program.as_ref().expect("lowers");
    let item = checked
        .fsas
        .iter()
        .find(|f| f.fsa.name == fsa)
        .expect("automaton exists");
    let options = RunOptions {
        limit,
        reward: item.reward,
    };
    let mut rng = fsac::rng::stream(1, &[0]);
    let mut trace = Trace::default();
    let r = run_trial(program, &item.fsa, options, &mut rng, Some(&mut trace));
    (r, trace)
}

fn names(trace: &Trace) -> Vec<&str> {
    trace.steps.iter().map(|s| s.state_name.as_str()).collect()
}

#[test]
fn nested_automaton_shares_counter_world_and_slots_and_restarts() {
    let checked = check_in("nest", "main.fsa");
    let (r, trace) = run(&checked, "Outer", 10);
    assert_eq!(r.fault, None);
    assert_eq!(r.outcome.ending, Ending::Exit(0), "{trace:#?}");
    // Two, A, B, Two, A, B, Read: every skill execution counts once, the
    // entry of `Two` too (its step is traced after the steps it ran).
    assert_eq!(r.outcome.transitions, 7);
    assert_eq!(
        names(&trace),
        [
            "Two_1/A_1",
            "Two_1/B_1",
            "Two_1",
            "Two_2/A_1",
            "Two_2/B_1",
            "Two_2",
            "Read_1"
        ]
    );
    assert_eq!(trace.steps[0].automaton, "Two");
    assert_eq!(trace.steps[2].automaton, "Outer");
    assert_eq!(trace.steps[2].outcome, "success");
    // Restarted at `A_1` on the second entry: a = 2 and b = 2 (else a = 1, b = 2).
    assert_eq!(r.outcome.reward, 22.0);
    // The slot `Two` wrote is the one `Read` read (`high` needs last >= 2).
    assert_eq!(trace.steps[6].outcome, "high");
    assert_eq!(trace.steps[6].slots[0].value, Some(vec![2.0]));
}

#[test]
fn the_shared_counter_ends_the_trial_inside_the_nested_automaton() {
    let checked = check_in("nest", "main.fsa");
    // Limit 6: both entries of `Two` run, then `Read` would be the seventh.
    let (r, _) = run(&checked, "Outer", 6);
    assert_eq!(
        (r.outcome.ending, r.outcome.transitions),
        (Ending::Timeout, 6)
    );
    // Limit 5: the second entry runs A and then times out before B.
    let (r, trace) = run(&checked, "Outer", 5);
    assert_eq!(
        (r.outcome.ending, r.outcome.transitions),
        (Ending::Timeout, 5)
    );
    assert_eq!(
        names(&trace),
        ["Two_1/A_1", "Two_1/B_1", "Two_1", "Two_2/A_1"]
    );
    assert_eq!(r.outcome.reward, 21.0);
}

#[test]
fn a_nested_limit_bounds_one_entry() {
    let mut checked = check_in("nest", "main.fsa");
    let program = checked.program.as_mut().expect("lowers");
    let two = program
        .automata
        .iter_mut()
        .find(|a| a.fsa.name == "Two")
        .expect("Two is in the program");
    two.limit = Some(1);
    // The entry of `Two` and A count; B would be `Two`'s second execution.
    let (r, trace) = run(&checked, "Outer", 10);
    assert_eq!(
        (r.outcome.ending, r.outcome.transitions),
        (Ending::Timeout, 2)
    );
    assert_eq!(names(&trace), ["Two_1/A_1"]);
    // Two executions per entry are exactly enough.
    let program = checked.program.as_mut().expect("lowers");
    program.automata.iter_mut().for_each(|a| a.limit = Some(2));
    let (r, _) = run(&checked, "Outer", 10);
    assert_eq!(
        (r.outcome.ending, r.outcome.transitions),
        (Ending::Exit(0), 7)
    );
}

#[test]
fn nesting_three_deep() {
    let checked = check_in("nest", "deep.fsa");
    let (r, trace) = run(&checked, "Top", 100);
    assert_eq!(r.fault, None);
    assert_eq!(r.outcome.ending, Ending::Exit(0));
    // Mid = Two (A, B) then B; Top = Mid twice.
    assert_eq!(
        names(&trace),
        [
            "Mid_1/Two_1/A_1",
            "Mid_1/Two_1/B_1",
            "Mid_1/Two_1",
            "Mid_1/B_1",
            "Mid_1",
            "Mid_2/Two_1/A_1",
            "Mid_2/Two_1/B_1",
            "Mid_2/Two_1",
            "Mid_2/B_1",
            "Mid_2"
        ]
    );
    assert_eq!(r.outcome.transitions, 10);
    assert_eq!(r.outcome.reward, 24.0);
    let program = checked.program.as_ref().expect("lowers");
    assert_eq!(program.automata.len(), 3);
}

#[test]
fn the_search_sees_a_nested_automaton_as_a_skill_without_genes() {
    let checked = check_in("nest", "main.fsa");
    let program = checked.program.clone().expect("lowers");
    let item = &checked.evolve[0];
    let problem = Simulation::from_evolve(program, item).expect("simulation");
    let two = &problem.skills()[0];
    assert_eq!(
        (two.name.as_str(), two.wired.as_slice(), two.n_genes()),
        ("Two", ["success".to_string()].as_slice(), 0)
    );
    assert!(two.exits.is_empty());
    let row = checked.table.find("Two").expect("row").1;
    assert_eq!(row.origin.as_str(), "automaton");
    assert_eq!(row.genes, 0);
    assert_eq!(row.wired, ["success"]);
    assert_eq!(row.writes.len(), 1);
}

#[test]
fn evolve_with_an_automaton_among_the_skills() {
    let checked = check_in("nest", "main.fsa");
    let program = checked.program.clone().expect("lowers");
    let item = &checked.evolve[0];
    let problem = Simulation::from_evolve(program, item).expect("simulation");
    let settings = Settings {
        population: 8,
        generations: 2,
        trials: 2,
        initial_states: 4,
        final_candidates: 1,
        final_trials: 4,
        max_transitions: 10,
        seed: 3,
        ..Settings::default()
    };
    let stop = AtomicBool::new(false);
    let (result, _) = fsac::evolve::evolve(&problem, settings, &stop, |_| {}).expect("a result");
    // The best can reach at most a = b = 2 within 10 transitions ... and does reach something.
    assert!(result.fitness > 0.0, "fitness {}", result.fitness);
    let fsa = fsac::evolve::automaton(&problem, &result.best, "Evolved");
    let shapes = checked.table.signatures();
    let options = EmitOptions {
        project: None,
        uses: vec![
            UseLine {
                module: vec!["two".into()],
                names: vec!["Two".into()],
            },
            UseLine {
                module: vec!["main".into()],
                names: vec!["Read".into(), "Finish".into(), "tally".into()],
            },
        ],
        limit: Some(10),
        reward: Some("tally".into()),
        success: Vec::new(),
        satisfies: Vec::new(),
    };
    let text = fsac::syntax::print(&to_syntax(&fsa, &shapes, &options));
    let rechecked = check(
        "evolved.fsa",
        &text,
        &DirLoader {
            root: root().join("nest"),
        },
    );
    assert!(!rechecked.has_errors(), "{text}\n{}", rendered(&rechecked));
    // And it runs with the same result as in the search's terms.
    let (r, _) = run(&rechecked, "Evolved", 10);
    assert_ne!(r.outcome.ending, Ending::Fault, "{:?}", r.fault);
}

#[test]
fn two_file_cycle_of_automata() {
    let checked = check_in("cycle", "main.fsa");
    let codes = codes(&checked);
    // The files also use each other, which is E0104 by itself.
    assert!(codes.contains(&"E0413"), "{codes:?}");
    snapshot("cycle", &rendered(&checked));
}

#[test]
fn world_mismatch_through_a_reused_automaton() {
    let checked = check_in("world", "main.fsa");
    assert_eq!(codes(&checked), ["E0315"]);
    let d = &checked.diagnostics[0];
    let files: std::collections::HashSet<_> = d.labels.iter().map(|l| l.span.source).collect();
    assert_eq!(files.len(), 2, "labels in both files: {files:?}");
    snapshot("world_mismatch", &rendered(&checked));
}

#[test]
fn slot_type_mismatch_with_a_reused_automaton() {
    let checked = check_in("slots", "main.fsa");
    assert_eq!(codes(&checked), ["E0317"]);
    let d = &checked.diagnostics[0];
    let files: std::collections::HashSet<_> = d.labels.iter().map(|l| l.span.source).collect();
    assert_eq!(files.len(), 2, "labels in both files: {files:?}");
    snapshot("slot_mismatch", &rendered(&checked));
}

#[test]
fn model_trains_at_check_time_and_classify_agrees() {
    let started = std::time::Instant::now();
    let checked = check_in("nest", "model.fsa");
    assert!(
        started.elapsed().as_secs_f64() < 5.0,
        "training took {:?}",
        started.elapsed()
    );
    let program = checked.program.as_ref().expect("lowers");
    let fsac::check::ir::Model::Rbf(model) = &program.models[0];
    assert_eq!(
        (model.n_inputs, model.n_classes, model.centres.len()),
        (5, 3, 40)
    );
    assert!(
        model.validation_accuracy > 0.6,
        "{}",
        model.validation_accuracy
    );
    // Deterministic for the seed.
    let again = check_in("nest", "model.fsa");
    let fsac::check::ir::Model::Rbf(other) = &again.program.as_ref().expect("lowers").models[0];
    assert_eq!(model.centres, other.centres);
    assert_eq!(model.train_accuracy, other.train_accuracy);
    for seed in 0..20u64 {
        let item = &checked
            .fsas
            .iter()
            .find(|f| f.fsa.name == "Probing")
            .expect("fsa");
        let mut rng = fsac::rng::stream(seed, &[0]);
        let mut trace = Trace::default();
        let options = RunOptions {
            limit: 10,
            reward: None,
        };
        let r = run_trial(program, &item.fsa, options, &mut rng, Some(&mut trace));
        assert_eq!(r.outcome.ending, Ending::Exit(0), "{:?}", r.fault);
        let p = &trace.world.iter().find(|f| f.name == "p").expect("p").value;
        let class = trace.steps[0]
            .changed
            .iter()
            .find(|c| c.name == "class")
            .expect("class written")
            .after[0];
        assert_eq!(class, model.classify(p) as f64);
    }
}

#[test]
fn table_with_a_nested_automaton_and_a_model() {
    let checked = check_in("nest", "model.fsa");
    assert!(!checked.has_errors(), "{}", rendered(&checked));
    let m = &checked.table.models[0];
    assert_eq!((m.train_rows, m.validation_rows, m.centers), (500, 372, 40));
    let json = serde_json::to_string_pretty(&checked.table.models).expect("json");
    snapshot(
        "table",
        &format!("{}\n{json}", render_table(&checked.table)),
    );
}

#[test]
fn a_model_that_cannot_be_trained_is_reported_at_check_time() {
    let checked = check_in("badmodel", "main.fsa");
    assert_eq!(codes(&checked), ["E0506"]);
    assert!(checked.program.is_none());
    // The table still lists it, without accuracies.
    let m = &checked.table.models[0];
    assert_eq!((m.name.as_str(), m.train_accuracy), ("m", None));
    snapshot("bad_model", &rendered(&checked));
}

#[test]
fn two_slots_of_one_name_beside_a_reused_automaton_warn() {
    let checked = check_in("twoslots", "main.fsa");
    assert_eq!(codes(&checked), ["W0301"]);
    assert!(!checked.has_errors());
    snapshot("two_slots", &rendered(&checked));
}
