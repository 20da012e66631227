//! Warm starts, `fsac evolve --from` (src/cli/seeds.rs, `Search::with_seeds`):
//! the automata are generation 0's first individuals and candidates of the
//! answer, so it never re-tests worse than the best of them; an automaton
//! that does not fit the item's skills is refused with a span, exit 1.

// Settings read best as a list of overrides.
#![allow(clippy::field_reassign_with_default)]

#[path = "../../benches/native/explore.rs"]
#[allow(clippy::duplicate_mod)]
mod explore;

use crate::support::{code, examples_copy, fsac_bin, stderr};
use fsac::evolve::{evaluate, tag, Problem, Search};
use fsac::rng;
use fsac::settings::Settings;
use std::sync::atomic::AtomicBool;

fn small(seed: u64) -> Settings {
    let mut s = Settings::default();
    s.population = 16;
    s.generations = 8;
    s.trials = 12;
    s.initial_states = 20;
    s.seed = seed;
    s.elitism = 2;
    s.final_candidates = 2;
    s.final_trials = 200;
    s
}

#[test]
fn a_seeded_run_starts_from_its_seeds_and_never_answers_worse() {
    let problem = explore::Explore::new(30);
    let stop = AtomicBool::new(false);
    // A seed worth keeping: the answer of a longer run.
    let (earlier, _) = fsac::evolve::evolve(&problem, small(3), &stop, |_| {}).unwrap();
    for runs in [1, 2] {
        let mut s = small(9);
        s.generations = 1;
        s.runs = runs;
        let mut search = Search::new(&problem, s.clone())
            .unwrap()
            .with_seeds(vec![earlier.best.clone()])
            .unwrap();
        search.step();
        for k in 0..runs {
            assert_eq!(search.state().population[k * 16].genome, earlier.best);
        }
        // The rest is what an unseeded run draws.
        let mut plain = Search::new(&problem, s.clone()).unwrap();
        plain.step();
        assert_eq!(
            search.state().population[1].genome,
            plain.state().population[1].genome
        );
        search.step();
        let answer = search.finish().unwrap();
        let fsa = fsac::evolve::automaton(&problem, &earlier.best, "seed");
        let seed_score = evaluate(&problem, &problem.prepare(&fsa), 200, |t| {
            rng::stream(9, &[tag::VALIDATE, t])
        })
        .mean_reward;
        assert!(
            answer.validation.unwrap() >= seed_score,
            "{runs} runs: {answer:?} vs the seed's {seed_score}"
        );
    }
}

const TINY: &[&str] = &[
    "evolve",
    "explore.fsa",
    "-q",
    "-o",
    "out.fsa",
    "--generations",
    "2",
    "--set",
    "runs=1",
    "--set",
    "target=0",
    "--set",
    "map_elites=0",
    "--set",
    "population=12",
    "--set",
    "trials=10",
    "--set",
    "initial_states=10",
];

fn evolve_from(dir: &std::path::Path, files: &[&str]) -> std::process::Output {
    let mut args = TINY.to_vec();
    args.push("--from");
    args.extend(files);
    fsac_bin(&args, dir)
}

#[test]
fn evolve_from_a_hand_written_and_an_evolved_automaton() {
    let dir = examples_copy();
    let out = evolve_from(dir.path(), &["figure2.fsa", "explorer.fsa"]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = std::fs::read_to_string(dir.path().join("out.fsa")).unwrap();
    assert!(text.contains("fsa Explorer -> success"), "{text}");
}

#[test]
fn evolve_from_refuses_what_does_not_fit_before_the_search() {
    let dir = examples_copy();
    let write = |name: &str, text: &str| std::fs::write(dir.path().join(name), text).unwrap();
    // Another spec's automaton: skills the search does not use.
    let out = evolve_from(dir.path(), &["pregrasp-evolved.fsa"]);
    let err = stderr(&out);
    assert_eq!(code(&out), 1, "{err}");
    assert!(err.contains("E0580"), "{err}");
    assert!(err.contains("is not one the search uses"), "{err}");
    assert!(err.contains("pregrasp-evolved.fsa:"), "a span: {err}");
    assert!(!dir.path().join("out.fsa").exists(), "nothing written");

    // A state whose outcome leads straight to an exit.
    write(
        "direct.fsa",
        "use pr2.skills.{RobotMove}\nuse explore.found\n\nfsa D -> success {\n    start RobotMove_1\n    state RobotMove_1 = RobotMove {\n        success -> exit success\n        failure -> RobotMove_1\n    }\n}\n",
    );
    let out = evolve_from(dir.path(), &["direct.fsa"]);
    let err = stderr(&out);
    assert_eq!(code(&out), 1, "{err}");
    assert!(
        err.contains("leads straight to the exit `success`"),
        "{err}"
    );
    assert!(
        err.contains("direct.fsa:7:"),
        "the transition's span: {err}"
    );

    // A skill of the same name declared with other outcomes.
    write(
        "other.fsa",
        "skill RobotMove -> success | failure | stuck { success }\nskill ExitSuccess -> failure | exit success { success }\n\nfsa O -> success {\n    start RobotMove_1\n    state RobotMove_1 = RobotMove {\n        success -> ExitSuccess_2\n        failure -> RobotMove_1\n        stuck -> RobotMove_1\n    }\n    state ExitSuccess_2 = ExitSuccess { failure -> RobotMove_1 }\n}\n",
    );
    let out = evolve_from(dir.path(), &["other.fsa"]);
    let err = stderr(&out);
    assert_eq!(code(&out), 1, "{err}");
    assert!(err.contains("has no outcome `stuck`"), "{err}");

    // A file that does not check: its own diagnostics, exit 1.
    write("broken.fsa", "fsa B -> success {\n    start Nope_1\n}\n");
    let out = evolve_from(dir.path(), &["broken.fsa"]);
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    // `--from` and `--resume` do not go together.
    let out = evolve_from(dir.path(), &["figure2.fsa", "--resume", "ck"]);
    assert_eq!(code(&out), 2, "{}", stderr(&out));
}
