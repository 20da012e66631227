//! `fsac evolve --target`: the run stops at the first re-test of its answer
//! on held-out worlds that reaches the rate (worlds `fsac eval` does not test
//! on), writes what it re-tested, says when a target was not reached,
//! refuses bad rates, and ends the same for any thread count and across a resume.

use crate::support::{code, examples_copy, fsac_bin, stderr, stdout};
use std::path::Path;
use std::process::Output;

/// A small search over explore.fsa, re-testing every 2 generations on 500
/// held-out worlds (`cli.rs`'s `TINY` budget).
const SMALL: &[&str] = &["--retest-every", "2", "--retest-trials", "500"];

fn evolve(dir: &Path, out: &str, extra: &[&str]) -> Output {
    let mut args = vec!["evolve", "-o", out, "explore.fsa", "-q"];
    args.extend(crate::cli::TINY);
    args.extend(SMALL);
    args.extend(extra);
    fsac_bin(&args, dir)
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).expect("output written")
}

/// The generation and the figure of the line `target R reached at generation G: X% on ...`.
fn reached(err: &str) -> (u64, String) {
    let line = err
        .lines()
        .find(|l| l.starts_with("target ") && l.contains(" reached at generation "))
        .unwrap_or_else(|| panic!("no `target ... reached` line in: {err}"));
    let rest = line.split(" reached at generation ").nth(1).expect("rest");
    let (generation, rest) = rest.split_once(": ").expect("figure");
    let figure = rest.split(' ').next().expect("rate");
    (generation.parse().expect("generation"), figure.to_string())
}

#[test]
fn a_reachable_target_stops_early_on_worlds_eval_does_not_test_on() {
    let dir = examples_copy();
    let out = evolve(
        dir.path(),
        "t.fsa",
        &["--generations", "40", "--target", "35%"],
    );
    let err = stderr(&out);
    assert_eq!(code(&out), 0, "{err}");
    let (generation, figure) = reached(&err);
    assert!(
        generation < 40 && generation % 2 == 0,
        "stops at a re-test before the budget: {err}"
    );
    assert!(err.contains("on 500 held-out worlds after "), "{err}");
    assert!(
        err.contains(&format!("stopped at generation {generation}:")),
        "{err}"
    );
    let text = read(dir.path(), "t.fsa");
    assert!(
        text.contains(&format!("generation {generation} of 40, stopped early")),
        "{text}"
    );
    // The statistics end where the run stopped.
    let stats = read(dir.path(), "t.stats.csv");
    let last = stats.lines().last().expect("a row");
    assert!(last.starts_with(&format!("{generation},")), "{stats}");

    // The re-tests ran on worlds `fsac eval` does not test on, so its
    // default figure is a fresh one, not the one the run was stopped on.
    let eval = fsac_bin(&["eval", "t.fsa", "--trials", "500"], dir.path());
    assert_eq!(code(&eval), 0, "{}", stderr(&eval));
    let shown = stdout(&eval);
    assert!(shown.contains("success rate  "), "{shown}");
    assert!(
        !shown.contains(&format!("success rate  {figure}  ")),
        "evolve said {figure} on eval's own worlds:\n{shown}"
    );
    let rate: f64 = figure.trim_end_matches('%').parse().expect("a number");
    assert!(rate >= 35.0, "{figure}");
}

#[test]
fn an_unreached_target_is_said_the_best_is_written_and_the_status_is_1() {
    let dir = examples_copy();
    let out = evolve(
        dir.path(),
        "t.fsa",
        &["--generations", "3", "--target", "99%"],
    );
    let err = stderr(&out);
    assert_eq!(code(&out), 1, "{err}");
    assert!(
        err.contains("target 99% not reached by generation 3: the best re-tests at "),
        "{err}"
    );
    assert!(err.contains("finished generation 3:"), "{err}");
    let text = read(dir.path(), "t.fsa");
    assert!(text.contains("generation 3 of 3."), "{text}");
}

#[test]
fn bad_rates_and_retest_settings_are_usage_errors() {
    let dir = examples_copy();
    let cases: &[(&[&str], &str)] = &[
        (&["--target", "93"], "write 93% for a percentage"),
        (&["--target", "abc"], "is not a rate"),
        (&["--target", "0"], "between 0 (excluded) and 100%"),
        (&["--target", "150%"], "between 0 (excluded) and 100%"),
        (&["--target", "-5%"], "between 0 (excluded) and 100%"),
        (&["--target", "NaN"], "is not a rate"),
        (
            &["--target", "0.9", "--retest-every", "0"],
            "--retest-every",
        ),
        (
            &["--target", "0.9", "--retest-trials", "0"],
            "--retest-trials",
        ),
        // SMALL has --retest-every 2: without --target, it has nothing to re-test.
        (&[], "--target"),
    ];
    for (extra, why) in cases {
        let out = evolve(dir.path(), "bad.fsa", extra);
        let err = stderr(&out);
        assert_eq!(code(&out), 2, "{extra:?}: {err}");
        assert!(err.contains(why), "{extra:?}: expected `{why}` in {err}");
        assert!(!dir.path().join("bad.fsa").exists(), "{extra:?}");
    }
    // Both spellings of a rate are one target.
    for rate in ["35%", "0.35", " 35 % "] {
        let out = evolve(
            dir.path(),
            "ok.fsa",
            &["--generations", "0", "--target", rate],
        );
        let err = stderr(&out);
        assert!(
            err.contains("target 35% not reached by generation 0"),
            "{rate}: {err}"
        );
    }
}

#[test]
fn a_target_run_is_the_same_for_any_thread_count_and_across_a_resume() {
    let dir = examples_copy();
    let goal = ["--generations", "40", "--target", "35%"];
    let one = evolve(
        dir.path(),
        "one.fsa",
        &[&goal[..], &["--threads", "1"]].concat(),
    );
    let two = evolve(
        dir.path(),
        "two.fsa",
        &[&goal[..], &["--threads", "2"]].concat(),
    );
    assert_eq!(code(&one), 0, "{}", stderr(&one));
    assert_eq!(code(&two), 0, "{}", stderr(&two));
    let straight = read(dir.path(), "one.fsa");
    assert_eq!(straight, read(dir.path(), "two.fsa"));
    assert_eq!(reached(&stderr(&one)), reached(&stderr(&two)));

    // Interrupted at generation 10 (below the target: status 1), then resumed.
    let first = evolve(
        dir.path(),
        "resumed.fsa",
        &[
            "--generations",
            "10",
            "--target",
            "35%",
            "--checkpoint",
            "ck",
            "--checkpoint-every",
            "1",
        ],
    );
    assert_eq!(code(&first), 1, "{}", stderr(&first));
    let resumed = evolve(
        dir.path(),
        "resumed.fsa",
        &[&goal[..], &["--resume", "ck", "--checkpoint", "ck"]].concat(),
    );
    assert_eq!(code(&resumed), 0, "{}", stderr(&resumed));
    assert_eq!(straight, read(dir.path(), "resumed.fsa"));
    assert_eq!(reached(&stderr(&one)), reached(&stderr(&resumed)));

    // The checkpoint of a run that reached its target resumes to the same end at once.
    let again = evolve(
        dir.path(),
        "again.fsa",
        &[&goal[..], &["--resume", "ck"]].concat(),
    );
    assert_eq!(code(&again), 0, "{}", stderr(&again));
    assert_eq!(straight, read(dir.path(), "again.fsa"));
}
