//! The run loop in the library (src/evolve/run.rs): the events it reports
//! and in what order, when checkpoints are due, the re-test policy for a
//! target (also across a resume), the stops (a callback, an error, every
//! trial faulted), and that `fsac evolve` is this loop drawn: the same
//! generations, re-tests and answer.

// Settings read best as a list of overrides.
#![allow(clippy::field_reassign_with_default)]

#[path = "../../benches/native/explore.rs"]
#[allow(clippy::duplicate_mod)]
mod explore;

use crate::support::{code, examples_copy, examples_loader, fsac_bin, stderr, timeless};
use explore::Explore;
use fsac::evolve::run::{Control, End, Event, Target};
use fsac::evolve::{Run, RunConfig, RunState, Search};
use fsac::settings::Settings;
use fsac::sim::Simulation;
use std::sync::atomic::AtomicBool;

fn settings() -> Settings {
    let mut s = Settings::default();
    s.population = 16;
    s.generations = 7;
    s.trials = 12;
    s.initial_states = 20;
    s.seed = 7;
    s.crossover_rate = 0.5;
    s.final_candidates = 3;
    s.final_trials = 40;
    s
}

/// A target no automaton reaches (all of 200 held-out worlds), re-tested
/// every 2 generations.
fn unreachable() -> Target {
    Target {
        rate: 1.0,
        every: 2,
        trials: 200,
        seed: 1,
    }
}

/// What a callback saw, one short line per event.
fn line(event: &Event<'_, '_, Explore>) -> String {
    match event {
        Event::Retest(r) => format!("retest {}", r.generation),
        Event::Generation(g) => format!("generation {}", g.stats.generation),
        Event::Checkpoint(state) => format!("checkpoint {}", state.generation),
    }
}

/// Runs `run` to its answer, recording the events; `stop_after`: the
/// callback asks to stop at that generation's event.
fn record(
    run: &mut Run<'_, Explore>,
    stop_after: Option<u64>,
) -> (End, Vec<String>, fsac::evolve::run::Answer) {
    let mut seen = Vec::new();
    let mut on_event = |event: Event<'_, '_, Explore>| {
        seen.push(line(&event));
        Ok::<_, ()>(match event {
            Event::Generation(g) if Some(g.stats.generation) == stop_after => Control::Stop,
            _ => Control::Continue,
        })
    };
    let end = run.run(&AtomicBool::new(false), &mut on_event).unwrap();
    let answer = run.answer(&mut on_event).unwrap().expect("an answer");
    (end, seen, answer)
}

#[test]
fn events_come_in_order_with_checkpoints_when_due() {
    let problem = Explore::new(30);
    let config = RunConfig {
        target: Some(unreachable()),
        checkpoint_every: Some(3),
    };
    let mut run = Run::new(Search::new(&problem, settings()).unwrap(), config);
    let (end, seen, answer) = record(&mut run, None);
    assert_eq!(end, End::Done);
    // A generation's re-test comes before it, its checkpoint after; the last
    // generation is re-tested and checkpointed whatever the period.
    let want = [
        "generation 0",
        "checkpoint 0",
        "generation 1",
        "retest 2",
        "generation 2",
        "generation 3",
        "checkpoint 3",
        "retest 4",
        "generation 4",
        "generation 5",
        "retest 6",
        "generation 6",
        "checkpoint 6",
        "retest 7",
        "generation 7",
        "checkpoint 7",
    ];
    assert_eq!(seen, want);
    // The answer is the last re-test's, which is the plain finish of the run.
    let retest = answer.retest.expect("re-tested");
    assert_eq!(retest.generation, 7);
    assert!(!retest.reached);
    assert_eq!(retest.eval.trials, 200);
    assert_eq!(Some(answer.result), run.search().finish());
}

#[test]
fn a_reachable_target_ends_the_run_at_the_first_re_test_that_reaches_it() {
    let problem = Explore::new(30);
    let config = RunConfig {
        target: Some(Target {
            rate: 1e-9, // any success at all
            ..unreachable()
        }),
        checkpoint_every: Some(100),
    };
    let mut run = Run::new(Search::new(&problem, settings()).unwrap(), config);
    let (end, seen, answer) = record(&mut run, None);
    assert_eq!(end, End::Reached);
    let retest = answer.retest.expect("re-tested");
    assert!(retest.reached && retest.eval.successes > 0);
    let at = retest.generation;
    assert!(at < 7 && at % 2 == 0, "{seen:?}");
    assert_eq!(run.search().state().generation, at);
    // The reached generation is checkpointed, though not a multiple of 100,
    // and the answer is that re-test's, not a new one.
    let last: Vec<&str> = seen
        .iter()
        .rev()
        .take(3)
        .rev()
        .map(String::as_str)
        .collect();
    let want = [
        format!("retest {at}"),
        format!("generation {at}"),
        format!("checkpoint {at}"),
    ];
    assert_eq!(last, want);
}

#[test]
fn a_stop_from_the_callback_ends_after_that_generation_with_a_checkpoint() {
    let problem = Explore::new(30);
    let config = RunConfig {
        target: Some(unreachable()),
        checkpoint_every: Some(10),
    };
    let mut run = Run::new(Search::new(&problem, settings()).unwrap(), config);
    let (end, seen, answer) = record(&mut run, Some(3));
    assert_eq!(end, End::Stopped);
    assert_eq!(run.search().state().generation, 3);
    // The stopped generation is checkpointed; it was not a re-test
    // generation, so the answer re-tests it.
    let want = [
        "generation 0",
        "checkpoint 0",
        "generation 1",
        "retest 2",
        "generation 2",
        "generation 3",
        "checkpoint 3",
        "retest 3",
    ];
    assert_eq!(seen, want);
    assert!(answer.result.stopped);
    assert_eq!(answer.retest.map(|r| r.generation), Some(3));
}

#[test]
fn a_callback_error_ends_the_loop_at_once() {
    let problem = Explore::new(30);
    let mut run = Run::new(
        Search::new(&problem, settings()).unwrap(),
        RunConfig::default(),
    );
    let end = run.run(&AtomicBool::new(false), |event| match event {
        Event::Generation(g) if g.stats.generation == 1 => Err("disk full"),
        _ => Ok(Control::Continue),
    });
    assert_eq!(end, Err("disk full"));
    assert_eq!(run.search().state().generation, 1);
}

#[test]
fn a_run_resumed_at_a_re_test_generation_re_tests_first_and_ends_as_the_straight_run() {
    let problem = Explore::new(30);
    let config = RunConfig {
        target: Some(unreachable()),
        checkpoint_every: None,
    };
    let mut straight = Run::new(Search::new(&problem, settings()).unwrap(), config);
    let (_, straight_seen, straight_answer) = record(&mut straight, None);

    // Stopped at generation 4 (a re-test generation), saved, resumed.
    let mut first = Run::new(Search::new(&problem, settings()).unwrap(), config);
    let mut saved: Option<RunState> = None;
    let end = first.run(&AtomicBool::new(false), |event| {
        Ok::<_, ()>(match event {
            Event::Generation(g) if g.stats.generation == 4 => {
                saved = Some(g.search().state().clone());
                Control::Stop
            }
            _ => Control::Continue,
        })
    });
    assert_eq!(end, Ok(End::Stopped));
    let text = fsac::evolve::save_checkpoint(&saved.expect("saved")).unwrap();
    let state = fsac::evolve::load_checkpoint(&text).unwrap();
    let mut resumed = Run::new(Search::resume(&problem, state).unwrap(), config);
    let (end, seen, answer) = record(&mut resumed, None);
    assert_eq!(end, End::Done);
    assert_eq!(seen[0], "retest 4", "the straight run re-tested there too");
    let after_4 = straight_seen
        .iter()
        .position(|l| l == "generation 4")
        .unwrap()
        + 1;
    assert_eq!(seen[1..], straight_seen[after_4..]);
    assert_eq!(answer, straight_answer);
    assert_eq!(
        timeless(resumed.search().state()),
        timeless(straight.search().state())
    );
}

#[test]
fn a_generation_whose_every_trial_faults_ends_the_loop_without_a_checkpoint() {
    let text =
        std::fs::read_to_string(crate::support::root().join("tests/data/runs/all_faults.fsa"))
            .unwrap();
    let checked = fsac::check::check("all_faults.fsa", &text, &examples_loader());
    let item = &checked.evolve[0];
    let problem = Simulation::from_evolve(checked.program.clone().unwrap(), item).unwrap();
    let config = RunConfig {
        target: None,
        checkpoint_every: Some(1),
    };
    let mut run = Run::new(
        Search::new(&problem, item.settings.clone()).unwrap(),
        config,
    );
    let mut seen = Vec::new();
    let end = run.run(&AtomicBool::new(false), |event| {
        seen.push(match event {
            Event::Retest(_) => "retest",
            Event::Generation(_) => "generation",
            Event::Checkpoint(_) => "checkpoint",
        });
        Ok::<_, ()>(Control::Continue)
    });
    let Ok(End::AllFaulted(stats)) = end else {
        panic!("{end:?}");
    };
    assert_eq!((stats.generation, stats.faults, stats.trials), (0, 12, 12));
    assert_eq!(seen, ["generation"]);
}

/// The number after `prefix` in `text` (up to a space).
fn after<'t>(text: &'t str, prefix: &str) -> &'t str {
    let rest = text
        .split(prefix)
        .nth(1)
        .unwrap_or_else(|| panic!("no `{prefix}` in {text}"));
    rest.split(' ').next().unwrap()
}

#[test]
fn fsac_evolve_draws_the_library_loop() {
    // `fsac evolve --target` with a target it does not reach in 6
    // generations, and the library loop on the same spec and settings:
    // the same statistics, re-tests and answer.
    let dir = examples_copy();
    let mut args = vec![
        "evolve",
        "explore.fsa",
        "-q",
        "-o",
        "t.fsa",
        "--generations",
        "6",
    ];
    args.extend(crate::cli::TINY);
    args.extend([
        "--target",
        "99%",
        "--retest-every",
        "2",
        "--retest-trials",
        "300",
    ]);
    let out = fsac_bin(&args, dir.path());
    let err = stderr(&out);
    assert_eq!(code(&out), 1, "not reached: {err}");

    let text = std::fs::read_to_string(dir.path().join("explore.fsa")).unwrap();
    let checked = fsac::check::check("explore.fsa", &text, &examples_loader());
    let item = &checked.evolve[0];
    let problem = Simulation::from_evolve(checked.program.clone().unwrap(), item).unwrap();
    let mut s = item.settings.clone();
    s.generations = 6;
    s.population = 16;
    s.trials = 20;
    s.initial_states = 12;
    // `TINY` runs one run with no target setting (the spec's are a portfolio's).
    s.runs = 1;
    s.target = 0.0;
    s.map_elites = 0;
    let config = RunConfig {
        target: Some(Target {
            rate: 0.99,
            every: 2,
            trials: 300,
            seed: 1, // the seed --target's re-tests use (their RETEST worlds)
        }),
        checkpoint_every: None,
    };
    let mut run = Run::new(Search::new(&problem, s).unwrap(), config);
    let mut retests = Vec::new();
    let mut on_event = |event: Event<'_, '_, Simulation>| {
        if let Event::Retest(r) = event {
            retests.push((r.generation, r.eval.success_rate));
        }
        Ok::<_, ()>(Control::Continue)
    };
    assert_eq!(
        run.run(&AtomicBool::new(false), &mut on_event),
        Ok(End::Done)
    );
    let answer = run.answer(&mut on_event).unwrap().unwrap();
    assert_eq!(retests.iter().map(|r| r.0).collect::<Vec<_>>(), [2, 4, 6]);

    // The statistics file is the loop's history (but for wall times).
    let csv = std::fs::read_to_string(dir.path().join("t.stats.csv")).unwrap();
    let timeless_rows = |rows: Vec<String>| -> Vec<String> {
        rows.iter()
            .map(|r| r.rsplit_once(',').unwrap().0.to_string())
            .collect()
    };
    let history = run
        .search()
        .state()
        .history
        .iter()
        .map(|h| h.csv_row())
        .collect();
    assert_eq!(
        timeless_rows(csv.lines().skip(1).map(String::from).collect()),
        timeless_rows(history)
    );
    // The last re-test, as the CLI reports it.
    let (generation, rate) = retests[2];
    assert!(
        err.contains(&format!(
            "not reached by generation {generation}: the best re-tests at {:.2}% on 300 held-out worlds",
            100.0 * rate
        )),
        "{err}"
    );
    // The answer written: its fitness and re-test in the header.
    let written = std::fs::read_to_string(dir.path().join("t.fsa")).unwrap();
    let header = written
        .lines()
        .find(|l| l.starts_with("// Fitness "))
        .unwrap();
    let fitness: f64 = after(header, "// Fitness ").parse().unwrap();
    assert_eq!(
        format!("{fitness:.4}"),
        format!("{:.4}", answer.result.fitness)
    );
    let validation: f64 = after(header, "; ").parse().unwrap();
    assert_eq!(
        format!("{validation:.4}"),
        format!("{:.4}", answer.result.validation.unwrap())
    );
}

#[test]
fn a_first_ctrl_c_ends_the_generation_and_writes_the_best_so_far() {
    // SIGINT through the real `kill`, once the run has started (its first
    // checkpoint is there): the loop stops after that generation, and the
    // automaton, statistics and checkpoint all end at it.
    let dir = examples_copy();
    let child = crate::support::fsac_command()
        .args([
            "evolve",
            "explore.fsa",
            "-q",
            "-o",
            "s.fsa",
            "--generations",
            "100000",
        ])
        .args(crate::cli::TINY)
        .args([
            "--checkpoint",
            "ck",
            "--checkpoint-every",
            "100000",
            "--threads",
            "1",
        ])
        .current_dir(dir.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("fsac runs");
    let checkpoint = dir.path().join("ck/checkpoint.json");
    let begun = std::time::Instant::now();
    while !checkpoint.exists() {
        assert!(begun.elapsed().as_secs() < 60, "no first checkpoint");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(kill.success());
    let out = child.wait_with_output().expect("fsac ends");
    let err = stderr(&out);
    assert_eq!(code(&out), 0, "{err}");
    assert!(err.contains("stopping after this generation"), "{err}");
    let generation = after(&err, "stopped at generation ").trim_end_matches(':');
    let written = std::fs::read_to_string(dir.path().join("s.fsa")).unwrap();
    assert!(
        written.contains(&format!("generation {generation} of 100000, stopped early")),
        "{written}"
    );
    let stats = std::fs::read_to_string(dir.path().join("s.stats.csv")).unwrap();
    let last = stats.lines().last().unwrap();
    assert_eq!(last.split(',').next(), Some(generation));
    let saved = fsac::evolve::load_checkpoint(&std::fs::read_to_string(checkpoint).unwrap());
    assert_eq!(saved.unwrap().generation.to_string(), generation);
}
