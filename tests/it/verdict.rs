//! Answers a user can trust (issue 26, cases 2 and 3), through the real
//! binary: the headline counts the exits declared as success, the mean
//! reward and every declared metric carry a 95% interval (also paired, in
//! `diff --eval`), a cost is minimised and reported as a cost, and a reward
//! hack (an answer that scores at its transition limit) or a dead end ends
//! `evolve` and `eval` with a warning and the `eval --states` line.

use crate::support::{code, copy_dir, examples_copy, fsac_bin as fsac, root, stderr, stdout};
use serde_json::Value;
use std::path::Path;

fn json(out: &std::process::Output) -> Value {
    serde_json::from_str(&stdout(out))
        .unwrap_or_else(|e| panic!("{e}: {}\n{}", stdout(out), stderr(out)))
}

/// `fsac eval ... --format json` in `dir`.
fn eval_json(dir: &Path, args: &[&str]) -> Value {
    let mut all = vec!["eval"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--format", "json"]);
    let out = fsac(&all, dir);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    json(&out)
}

/// The `kind` of each warning of a JSON report.
fn warning_kinds(report: &Value) -> Vec<&str> {
    report["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .map(|w| w["kind"].as_str().unwrap())
        .collect()
}

/// `(low, high)` of a JSON interval.
fn interval(v: &Value) -> (f64, f64) {
    (v[0].as_f64().expect("low"), v[1].as_f64().expect("high"))
}

#[test]
fn hop_evolved_opens_with_the_share_of_its_declared_success_exit() {
    let out = fsac(
        &["eval", "examples/hop-evolved.fsa", "--trials", "5000"],
        &root(),
    );
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = stdout(&out);
    let second = text.lines().nth(1).expect("a headline");
    // 4999 of 5000 trials end in `done`, which the file declares success.
    assert!(
        second.starts_with("success rate  99.98%  (95% interval 99.89% to 100.00%)"),
        "{text}"
    );
    assert!(second.ends_with("(exit done)"), "{text}");
    let ev = eval_json(&root(), &["examples/hop-evolved.fsa", "--trials", "5000"]);
    assert_eq!(ev["successes"], 4999);
    assert_eq!(ev["success_exits"], serde_json::json!(["done"]));
}

#[test]
fn the_mean_reward_always_has_an_interval() {
    let out = fsac(
        &["eval", "examples/explorer.fsa", "--trials", "500"],
        &root(),
    );
    let text = stdout(&out);
    let line = text
        .lines()
        .find(|l| l.starts_with("mean reward"))
        .expect("a reward line");
    assert!(line.contains("(95% interval "), "{text}");
    // The exit named `success` stays the headline, as before.
    assert!(text.lines().nth(1).unwrap().ends_with("%)"), "{text}");
    let ev = eval_json(&root(), &["examples/explorer.fsa", "--trials", "500"]);
    let (lo, hi) = interval(&ev["reward_ci95"]);
    let mean = ev["mean_reward"].as_f64().unwrap();
    assert!(lo < mean && mean < hi && hi - lo < 0.1, "{lo} {mean} {hi}");
}

#[test]
fn declared_metrics_are_reported_with_their_intervals() {
    let out = fsac(&["eval", "examples/tidy.fsa", "--trials", "2000"], &root());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = stdout(&out);
    let in_box = text
        .lines()
        .find(|l| l.starts_with("metric in_box"))
        .expect("in_box");
    assert!(
        in_box.contains("% (95% interval ") || in_box.contains("%  (95% interval "),
        "{text}"
    );
    assert!(text.lines().any(|l| l.starts_with("metric left")), "{text}");
    assert!(!stderr(&out).contains("warning:"), "{}", stderr(&out));

    let ev = eval_json(&root(), &["examples/tidy.fsa", "--trials", "2000"]);
    let metrics = ev["metrics"].as_array().expect("metrics");
    assert_eq!(metrics.len(), 2, "{metrics:?}");
    let (rate, mean) = (&metrics[0], &metrics[1]);
    assert_eq!(rate["name"], "in_box");
    assert_eq!(rate["rate"], true);
    assert_eq!(rate["trials"], 2000);
    let p = rate["mean"].as_f64().unwrap();
    // The toy is in the box only when the trial ended in `done`.
    let done = ev["successes"].as_f64().unwrap() / 2000.0;
    assert!(p > 0.9 && p <= done, "{p} {done}");
    let (lo, hi) = interval(&rate["ci95"]);
    assert!(lo < p && p < hi && hi <= 1.0, "{lo} {p} {hi}");
    assert_eq!(mean["name"], "left");
    assert_eq!(mean["rate"], false);
    let m = mean["mean"].as_f64().unwrap();
    let (lo, hi) = interval(&mean["ci95"]);
    assert!(0.0 < lo && lo < m && m < hi && hi < 0.1, "{lo} {m} {hi}");
}

/// A spec (in a fresh folder) with an automaton and `extra` items.
fn spec(extra: &str, fsa_header: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    let text = format!(
        "world W {{\n    x: real = uniform(0.0, 1.0)\n}}\n\n\
         skill Go -> exit done | exit lost {{\n    if x < 0.5 {{ done }} else {{ lost }}\n}}\n\n\
         reward r = x\n\n{extra}\n\
         fsa A -> done | lost {{\n    start Go_1\n    reward r\n{fsa_header}    state Go_1 = Go {{}}\n}}\n"
    );
    std::fs::write(dir.path().join("s.fsa"), text).expect("write");
    dir
}

#[test]
fn a_success_line_names_exits_of_the_automaton() {
    let dir = spec("", "    success finished\n");
    let out = fsac(&["check", "s.fsa"], dir.path());
    assert_eq!(code(&out), 1);
    let err = stderr(&out);
    assert!(err.contains("E0460") && err.contains("done, lost"), "{err}");

    // Two exits count: every trial ends in one of them.
    let dir = spec("", "    success done | lost\n");
    let ev = eval_json(dir.path(), &["s.fsa", "--trials", "300"]);
    assert_eq!(ev["success_rate"], 1.0);
    let dir = spec("", "    success lost\n");
    let ev = eval_json(dir.path(), &["s.fsa", "--trials", "300"]);
    let lost = ev["exits"][1]["count"].as_u64().unwrap();
    assert_eq!(ev["successes"].as_u64().unwrap(), lost);
    assert!(lost > 100 && lost < 200, "{ev}");
}

#[test]
fn a_metric_that_faults_is_not_counted_and_leaves_the_trial_alone() {
    let dir = spec("metric half = x < 0.5\n\nmetric broken = x / (x - x)\n", "");
    let ev = eval_json(dir.path(), &["s.fsa", "--trials", "300"]);
    assert_eq!(ev["faults"], 0, "{ev}");
    let metrics = ev["metrics"].as_array().expect("metrics");
    assert_eq!(metrics[0]["trials"], 300);
    // `half` is the trials that ended in `done`.
    assert_eq!(
        (metrics[0]["mean"].as_f64().unwrap() * 300.0).round() as u64,
        ev["exits"][0]["count"].as_u64().unwrap()
    );
    assert_eq!(metrics[1]["trials"], 0);
    assert_eq!(metrics[1]["not_counted"], 300);
}

#[test]
fn a_metric_is_not_a_reward() {
    let dir = spec("metric m = x < 0.5\n", "");
    let text = std::fs::read_to_string(dir.path().join("s.fsa"))
        .unwrap()
        .replace("    reward r\n", "    reward m\n");
    std::fs::write(dir.path().join("s.fsa"), text).unwrap();
    let out = fsac(&["check", "s.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("metric"), "{}", stderr(&out));
}

/// `fsac evolve` of `tests/data/verdict/NAME.fsa` in a copy of that folder;
/// the folder, the output's path and what it printed.
fn evolve(name: &str) -> (tempfile::TempDir, std::process::Output) {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_dir(&root().join("tests/data/verdict"), dir.path());
    let spec = format!("{name}.fsa");
    let out = fsac(&["evolve", &spec, "-q", "-o", "out.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    (dir, out)
}

#[test]
fn an_evolved_timeout_hack_ends_with_the_warning_in_text_and_json() {
    let (dir, out) = evolve("hover");
    let err = stderr(&out);
    let lines: Vec<&str> = err.lines().collect();
    // The last lines, where a user looks: the warnings and what to run.
    let tail = lines[lines.len().saturating_sub(4)..].join("\n");
    assert!(
        tail.contains("of the trials end in `timeout`; they make"),
        "{err}"
    );
    assert!(tail.contains("(a reward hack?)"), "{err}");
    assert!(tail.contains("exit `done` ends none"), "{err}");
    assert!(
        tail.contains("look: fsac eval out.fsa --trials 1000 --states"),
        "{err}"
    );
    assert!(lines.last().unwrap().contains("--states"), "{err}");

    let out = fsac(&["eval", "out.fsa"], dir.path());
    let err = stderr(&out);
    assert!(
        err.contains("warning: 100.00% of the trials end in `timeout`"),
        "{err}"
    );
    assert!(
        err.contains("look: fsac eval out.fsa --trials 5000 --seed 1 --states"),
        "{err}"
    );
    let ev = eval_json(dir.path(), &["out.fsa"]);
    let kinds = warning_kinds(&ev);
    assert!(
        kinds.contains(&"timeouts") && kinds.contains(&"unreached_exit"),
        "{ev}"
    );
    assert!(ev["warnings"][0]["look"]
        .as_str()
        .unwrap()
        .ends_with("--states"));
    assert_eq!(ev["metrics"][0]["name"], "dropped");
    assert_eq!(ev["metrics"][0]["mean"], 0.0);
}

#[test]
fn evolve_reports_the_hack_and_its_metrics_in_json_and_the_stats() {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_dir(&root().join("tests/data/verdict"), dir.path());
    let args = [
        "evolve",
        "hover.fsa",
        "-q",
        "-o",
        "out.fsa",
        "--format",
        "json",
    ];
    let out = fsac(&args, dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let report = json(&out);
    let kinds = warning_kinds(&report);
    assert!(
        kinds.contains(&"timeouts") && kinds.contains(&"unreached_exit"),
        "{report}"
    );
    assert_eq!(report["end"], "done");
    assert_eq!(report["status"], 0);
    assert_eq!(report["output"], "out.fsa");
    assert_eq!(report["generation"], 8);
    assert_eq!(report["measure"], "reward");
    assert_eq!(report["held_out"]["trials"], 1000);
    assert_eq!(report["held_out"]["metrics"][0]["name"], "dropped");
    assert_eq!(report["held_out"]["metrics"][0]["mean"], 0.0);
    // The text report is on stderr as without --format json.
    assert!(
        stderr(&out).contains("on 1,000 of `fsac eval`'s held-out worlds:"),
        "{}",
        stderr(&out)
    );
    assert!(stderr(&out).contains("  metric dropped  0.00%"));
    // A generation's row carries its best's metrics, by name.
    let stats = std::fs::read_to_string(dir.path().join("out.stats.csv")).unwrap();
    let mut lines = stats.lines();
    let header = lines.next().unwrap();
    assert!(header.ends_with(",elapsed,metric_dropped"), "{stats}");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 9, "{stats}");
    let rates: Vec<f64> = rows
        .iter()
        .map(|row| row.rsplit(',').next().unwrap().parse().expect("a rate"))
        .collect();
    for r in &rates {
        // A share of the generation's 40 trials.
        assert!((0.0..=1.0).contains(r), "{stats}");
        assert_eq!((r * 40.0).round() / 40.0, *r, "{stats}");
    }
    // Some generations' best drops, some hover (a hack the answer takes).
    assert!(
        rates.iter().any(|&r| r > 0.0) && rates.contains(&0.0),
        "{stats}"
    );

    // The automaton and the report cannot both go to stdout.
    let args = ["evolve", "hover.fsa", "-q", "-o", "-", "--format", "json"];
    let out = fsac(&args, dir.path());
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    assert!(stderr(&out).contains("give the automaton a file"));
}

#[test]
fn eval_names_the_states_no_trial_visits() {
    let dir = examples_copy();
    // A state nothing leads to.
    let text = std::fs::read_to_string(dir.path().join("tidy.fsa")).unwrap().replace(
        "    state Release_5 = Release {}\n",
        "    state Release_5 = Release {}\n    state Carry_9 = Carry(step: 0.2) {\n        moved -> Look_4\n    }\n",
    );
    std::fs::write(dir.path().join("tidy.fsa"), text).unwrap();
    let out = fsac(&["eval", "tidy.fsa", "--trials", "300"], dir.path());
    let err = stderr(&out);
    assert!(
        err.contains("a state is never visited in 300 trials: Carry_9"),
        "{err}"
    );
    assert!(
        err.contains("look: fsac eval tidy.fsa --trials 300 --seed 1 --states"),
        "{err}"
    );
}

#[test]
fn diff_eval_pairs_the_reward_and_the_metrics_on_the_same_worlds() {
    let dir = examples_copy();
    let text = std::fs::read_to_string(dir.path().join("tidy.fsa")).unwrap();
    std::fs::write(
        dir.path().join("wide.fsa"),
        text.replace("Carry(step: 0.1)", "Carry(step: 0.3)"),
    )
    .unwrap();
    let out = fsac(
        &["diff", "tidy.fsa", "wide.fsa", "--eval", "1000"],
        dir.path(),
    );
    let text = stdout(&out);
    assert!(text.contains("    success 98."), "{text}");
    let reward = text
        .lines()
        .find(|l| l.contains("mean reward"))
        .expect("reward");
    assert!(reward.contains("(95% interval -"), "{text}");
    assert!(text.contains("    metric in_box "), "{text}");
    assert!(text.contains("    metric left "), "{text}");

    let out = fsac(
        &[
            "diff", "tidy.fsa", "wide.fsa", "--eval", "1000", "--format", "json",
        ],
        dir.path(),
    );
    let b = &json(&out)["behaviour"];
    let metrics = b["metrics"].as_array().expect("metrics");
    let in_box = &metrics[0];
    assert_eq!(in_box["name"], "in_box");
    let d = in_box["difference"].as_f64().unwrap();
    let (lo, hi) = interval(&in_box["difference_ci95"]);
    // Longer strides overshoot the box: far fewer toys end in it.
    assert!(lo < d && d < hi && hi < -0.3, "{lo} {d} {hi}");
    let (old, new) = (
        in_box["old"].as_f64().unwrap(),
        in_box["new"].as_f64().unwrap(),
    );
    assert!((new - old - d).abs() < 1e-9);
    let (lo, hi) = interval(&b["reward_difference_ci95"]);
    assert!(hi < 0.0 && lo < hi, "{lo} {hi}");
}

#[test]
fn a_cost_is_minimised_and_reported_as_a_cost() {
    let (dir, out) = evolve("miss");
    let err = stderr(&out);
    assert!(err.contains("best cost "), "{err}");
    let text = std::fs::read_to_string(dir.path().join("out.fsa")).unwrap();
    assert!(
        text.lines().nth(1).unwrap().starts_with("// Cost "),
        "{text}"
    );
    let out = fsac(&["eval", "out.fsa", "--trials", "1000"], dir.path());
    let shown = stdout(&out);
    assert!(shown.contains("mean cost "), "{shown}");
    let ev = eval_json(dir.path(), &["out.fsa", "--trials", "1000"]);
    assert_eq!(ev["cost"], true);
    // Left where it starts, the hand misses by 1.5 on average; a search
    // that maximised would carry it further still.
    let cost = ev["mean_reward"].as_f64().unwrap();
    assert!(cost < 0.5, "{cost}");
}

#[test]
fn eval_warns_when_the_result_is_far_from_the_headers_estimate() {
    let dir = examples_copy();
    let file = dir.path().join("hop-evolved.fsa");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(
        text.contains("// Fitness 0.4873 over 200 trials."),
        "{text}"
    );
    let ev = eval_json(dir.path(), &["hop-evolved.fsa", "--trials", "1000"]);
    let kinds = |ev: &Value| -> Vec<String> {
        ev["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w["kind"].as_str().unwrap().to_string())
            .collect()
    };
    // The recorded estimate is within the re-test's reach: no warning.
    assert!(!kinds(&ev).contains(&"estimate".to_string()), "{ev}");
    std::fs::write(
        &file,
        text.replace("// Fitness 0.4873", "// Fitness 0.9000"),
    )
    .unwrap();
    let ev = eval_json(dir.path(), &["hop-evolved.fsa", "--trials", "1000"]);
    assert!(kinds(&ev).contains(&"estimate".to_string()), "{ev}");
    let out = fsac(&["eval", "hop-evolved.fsa", "--trials", "1000"], dir.path());
    assert!(
        stderr(&out).contains("far from the search's estimate 0.9000"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn metrics_do_not_change_what_a_search_finds() {
    let dir = examples_copy();
    let with = std::fs::read_to_string(dir.path().join("tidy.fsa")).unwrap();
    let without: String = with
        .lines()
        .filter(|l| !l.starts_with("metric "))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(without.len() < with.len());
    std::fs::write(dir.path().join("plain.fsa"), without).unwrap();
    let run = |spec: &str, out: &str| {
        let o = fsac(
            &["evolve", spec, "-q", "--generations", "4", "-o", out],
            dir.path(),
        );
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let text = std::fs::read_to_string(dir.path().join(out)).unwrap();
        // Past the provenance (the sources differ) and the `use` line.
        text.lines()
            .filter(|l| !l.starts_with("//") && !l.starts_with("use "))
            .map(|l| format!("{l}\n"))
            .collect::<String>()
    };
    let a = run("tidy.fsa", "a.fsa");
    let b = run("plain.fsa", "b.fsa");
    assert_eq!(a, b);
    let csv = |f: &str| -> Vec<String> {
        std::fs::read_to_string(dir.path().join(f))
            .unwrap()
            .lines()
            // Up to `elapsed` (the one column that varies), without the metrics.
            .map(|l| l.split(',').take(9).collect::<Vec<_>>().join(","))
            .collect()
    };
    assert_eq!(csv("a.stats.csv"), csv("b.stats.csv"));
    let header = |f: &str| {
        let text = std::fs::read_to_string(dir.path().join(f)).unwrap();
        text.lines().next().unwrap().to_string()
    };
    assert!(header("a.stats.csv").contains(",elapsed,metric_"));
    assert!(header("b.stats.csv").ends_with(",elapsed"));
}
