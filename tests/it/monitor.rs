//! Monitored properties (issue 27, item 3): a `world(...)` atom makes a
//! property one that `fsac check` does not prove (`--proofs` says
//! `monitored`) and `fsac eval` measures on every trial: its violation
//! rate with a 95% Wilson interval, in text and JSON, equal to what the
//! trials' own traces (`fsac run`) say; bad atoms get codes and spans; the
//! formatter keeps them; the step-by-step monitor agrees with the direct
//! LTLf semantics.

use crate::support::{code, fsac_command, root, stderr, stdout};
use fsac::props::dfa::translate;
use fsac::props::{Ltl, Monitor};
use fsac::rng;
use rand::Rng as _;

fn room() -> String {
    root()
        .join("tests/data/props/room.fsa")
        .to_string_lossy()
        .into_owned()
}

fn eval_json(trials: u32) -> serde_json::Value {
    eval_json_of("Roam", trials)
}

fn eval_json_of(name: &str, trials: u32) -> serde_json::Value {
    let out = fsac_command()
        .args([
            "eval",
            &room(),
            "--format",
            "json",
            "--seed",
            "1",
            "--name",
            name,
        ])
        .args(["--trials", &trials.to_string()])
        .output()
        .unwrap();
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    serde_json::from_str(&stdout(&out)).unwrap()
}

fn monitored<'v>(report: &'v serde_json::Value, name: &str) -> &'v serde_json::Value {
    report["monitored"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["property"] == name)
        .unwrap_or_else(|| panic!("no `{name}` in {report}"))
}

/// Some trials leave the room: a rate strictly between 0 and 100% inside
/// its interval; the property that always holds is violated on none.
#[test]
fn eval_reports_violation_rates_in_text_and_json() {
    let report = eval_json(2000);
    let in_room = monitored(&report, "in_room");
    let (n, v) = (
        in_room["trials"].as_u64().unwrap(),
        in_room["violations"].as_u64().unwrap(),
    );
    assert_eq!(n, 2000, "{in_room}");
    assert!(v > 0 && v < n, "{in_room}");
    let rate = in_room["rate"].as_f64().unwrap();
    assert_eq!(rate, v as f64 / n as f64);
    let (lo, hi) = (
        in_room["ci95"][0].as_f64().unwrap(),
        in_room["ci95"][1].as_f64().unwrap(),
    );
    assert!(0.0 < lo && lo < rate && rate < hi && hi < 1.0, "{in_room}");
    let near = monitored(&report, "near_room");
    assert_eq!(near["violations"], 0, "{near}");
    assert_eq!(near["trials"], 2000, "{near}");
    // Read after the step's skill, with its outcome and the exit: these
    // hold on every trial (read before the step, `stuck_is_out` would not).
    for name in ["stuck_is_out", "stops_outside"] {
        let m = monitored(&report, name);
        assert_eq!(m["violations"], 0, "{m}");
        assert_eq!(m["trials"], 2000, "{m}");
    }
    // `ends` is proved, not monitored.
    assert_eq!(report["monitored"].as_array().unwrap().len(), 4, "{report}");

    let out = fsac_command()
        .args([
            "eval",
            &room(),
            "--seed",
            "1",
            "--trials",
            "2000",
            "--name",
            "Roam",
        ])
        .output()
        .unwrap();
    let text = stdout(&out);
    let line = format!(
        "property in_room violated on {:.2}% of 2000 trials ({v} of them; 95% CI {:.2}%..{:.2}%",
        100.0 * rate,
        100.0 * lo,
        100.0 * hi
    );
    assert!(text.contains(&line), "{line}\n{text}");
    assert!(
        text.contains("property near_room violated on 0.00% of 2000 trials (0 of them"),
        "{text}"
    );
}

/// The rate counts exactly the trials whose own trace (`fsac run`, the
/// same worlds) leaves `0.0 <= x <= 10.0` after some step.
#[test]
fn violations_match_the_trials_traces() {
    let trials = 60u32;
    let mut violated = 0;
    for t in 0..trials {
        let out = fsac_command()
            .args([
                "run",
                &room(),
                "--seed",
                "1",
                "--format",
                "json",
                "--name",
                "Roam",
            ])
            .args(["--trial", &t.to_string()])
            .output()
            .unwrap();
        let trace: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
        let mut x = trace["world"][0]["value"].as_f64().unwrap();
        let mut out_of_room = false;
        for step in trace["steps"].as_array().unwrap() {
            for c in step["changed"].as_array().unwrap() {
                if c["name"] == "x" {
                    x = c["after"].as_f64().unwrap();
                }
            }
            out_of_room |= !(0.0..=10.0).contains(&x);
        }
        violated += u64::from(out_of_room);
    }
    let report = eval_json(trials);
    let in_room = monitored(&report, "in_room");
    assert_eq!(in_room["violations"], violated, "{in_room}");
    assert!(violated > 0 && violated < u64::from(trials), "{violated}");
}

/// An automaton used as a skill: its exit is seen at the step of its last
/// state, with the world that step left; the same worlds give the nested
/// run's violations.
#[test]
fn nested_automata_are_monitored_at_their_steps() {
    let outer = eval_json_of("Outer", 1000);
    let nested = monitored(&outer, "nested_done");
    assert_eq!(nested["violations"], 0, "{nested}");
    assert_eq!(nested["trials"], 1000, "{nested}");
    let roam = eval_json_of("Roam", 1000);
    let (a, b) = (monitored(&outer, "in_room"), monitored(&roam, "in_room"));
    assert_eq!(a["violations"], b["violations"], "{a} {b}");
    assert!(a["violations"].as_u64().unwrap() > 0, "{a}");
}

/// `fsac check` proves what it can and says which properties it monitors.
#[test]
fn check_proofs_show_monitored_properties() {
    let out = fsac_command()
        .args(["check", "--proofs", &room()])
        .output()
        .unwrap();
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("in_room on Roam: monitored"), "{text}");
    assert!(text.contains("near_room on Roam: monitored"), "{text}");
    assert!(text.contains("nested_done on Outer: monitored"), "{text}");
    assert!(text.contains("ends on Roam: holds"), "{text}");
}

/// An unknown field, a world atom that is not a `bool`, and a reward's
/// `exit` in one: each a diagnostic with its code, at the atom's text.
#[test]
fn bad_world_atoms_get_codes_and_spans() {
    let base = std::fs::read_to_string(room()).unwrap();
    let cases = [
        ("always world(y >= 0.0)", "E0101", "y"),
        ("always world(x + 1.0)", "E0201", "x + 1.0"),
        ("always world(exit == done)", "E0110", "exit"),
    ];
    for (formula, want, at) in cases {
        let text = base.replace("always world(x >= 0.0 && x <= 10.0)", formula);
        assert_ne!(text, base);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("spec.fsa");
        std::fs::write(&path, &text).unwrap();
        let out = fsac_command()
            .args(["check", "--format", "json", path.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(code(&out), 1, "{formula}");
        let all = stdout(&out) + &stderr(&out);
        let line = text
            .lines()
            .position(|l| l.contains(formula))
            .map(|i| i + 1)
            .unwrap();
        let start = text.lines().nth(line - 1).unwrap().find(formula).unwrap();
        // Each bad part starts the atom's expression.
        let inner = formula.find("world(").unwrap() + "world(".len();
        assert!(formula[inner..].starts_with(at));
        let col = start + inner + 1;
        let found = all.lines().any(|l| {
            l.contains(&format!("\"code\":\"{want}\""))
                && l.contains(&format!("\"line\":{line},\"column\":{col},"))
        });
        assert!(found, "{formula}: wants {want} at {line}:{col}\n{all}");
        // Reported once, though resolved for its use and on its own.
        assert_eq!(
            all.matches(&format!("\"code\":\"{want}\"")).count(),
            1,
            "{formula}\n{all}"
        );
    }
}

/// `fsac fmt` prints a world atom canonically and keeps it (idempotent),
/// and the room spec is formatted.
#[test]
fn world_atoms_format_back() {
    let text = "property p = always world( x>=0.0&&x<= 10.0 ) or  world(x<0.0)\n";
    let parsed = fsac::syntax::parse(fsac::source::SourceId(0), text);
    assert!(parsed.diagnostics.is_empty(), "{:?}", parsed.diagnostics);
    let printed = fsac::syntax::print(&parsed.file);
    assert_eq!(
        printed,
        "property p = always world(x >= 0.0 && x <= 10.0) or world(x < 0.0)\n"
    );
    let again = fsac::syntax::parse(fsac::source::SourceId(0), &printed);
    assert_eq!(fsac::syntax::print(&again.file), printed);
    let fsac::syntax::ast::Item::Property(p) = &parsed.file.items[0] else {
        panic!("not a property")
    };
    assert_eq!(
        fsac::syntax::formula_tree(&p.formula),
        "[always[world(x >= 0.0 && x <= 10.0)] or world(x < 0.0)]"
    );
    let spec = std::fs::read_to_string(room()).unwrap();
    let formatted = fsac::syntax::format_source(fsac::source::SourceId(0), &spec).unwrap();
    assert_eq!(formatted, spec);
}

/// The step-by-step monitor (one letter late, the end bits added to the
/// last) gives the verdict of the direct semantics: hand-made traces, then
/// 200 random formulas on random traces.
#[test]
fn monitor_agrees_with_the_semantics() {
    let b = Box::new;
    // Atom 0: in the room; atom 1: the end (set only on the last letter).
    let always_in = Ltl::Always(b(Ltl::Atom(0)));
    let in_until_end = Ltl::Until(b(Ltl::Atom(0)), b(Ltl::Atom(1)));
    let cases: [(&Ltl, &[u32], bool); 5] = [
        (&always_in, &[1, 1, 1], true),
        (&always_in, &[1, 0, 1], false),
        (&always_in, &[0], false),
        (&in_until_end, &[1, 1, 0], true),
        (&in_until_end, &[1, 0, 0], false),
    ];
    let run = |f: &Ltl, trace: &[u32], end_bit: u32| {
        let dfa = translate(f, 2).unwrap();
        let mut m = Monitor::new(&dfa);
        for &l in trace {
            // Built in two parts, as a trial does: entry bits, then the world's.
            m.step(&dfa, l & !1);
            m.or_bits(l & 1);
        }
        m.end(&dfa, end_bit)
    };
    for (f, trace, want) in cases {
        let mut full = trace.to_vec();
        if let Some(last) = full.last_mut() {
            *last |= 2;
        }
        assert_eq!(f.holds(&full, 0), want, "{f:?} {trace:?}");
        assert_eq!(run(f, trace, 2), Some(want), "{f:?} {trace:?}");
    }
    assert_eq!(run(&always_in, &[], 2), None);
    for i in 0..200u64 {
        let mut r = rng::stream(27, &[7, i]);
        let f = crate::props::random_formula(&mut r, 2, 3);
        let len = r.random_range(1..8usize);
        let trace: Vec<u32> = (0..len).map(|_| r.random_range(0..4u32)).collect();
        let end = trace[len - 1];
        let dfa = translate(&f, 2).unwrap();
        let mut m = Monitor::new(&dfa);
        for (k, &l) in trace.iter().enumerate() {
            if k + 1 < len {
                m.step(&dfa, l);
            } else {
                m.step(&dfa, 0);
            }
        }
        assert_eq!(
            m.end(&dfa, end),
            Some(f.holds(&trace, 0)),
            "{f:?} {trace:?}"
        );
    }
}

/// An `evolve` item's monitored property: W0476, the search runs without
/// screening it, and the answer claims it, says it is monitored, and `fsac
/// eval` on the answer reports its rate.
#[test]
fn evolve_lets_monitored_properties_through_to_eval() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("spec.fsa");
    let text = "world Line {\n    x: real = uniform(0.5, 9.5)\n}\n\
        skill Walk -> moved | stuck {\n    x = x + uniform(-1.0, 1.0)\n    if x < 0.0 { stuck } else { moved }\n}\n\
        skill Stop -> exit done {\n    done\n}\n\
        reward inside = if x >= 0.0 { 1.0 } else { 0.0 }\n\
        property in_room = always world(x >= 0.0 && x <= 10.0)\n\
        evolve Roam {\n    world: Line\n    skills: Walk, Stop\n    reward: inside\n    success: done\n    satisfies: in_room\n\
        \x20   population: 20\n    generations: 3\n    trials: 20\n    final_candidates: 2\n    final_trials: 50\n    seed: 1\n}\n";
    std::fs::write(&spec, text).unwrap();
    let answer = dir.path().join("answer.fsa");
    let out = fsac_command()
        .args([
            "evolve",
            spec.to_str().unwrap(),
            "-o",
            answer.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(code(&out), 0, "{err}");
    assert!(err.contains("W0476"), "{err}");
    // The end of the run reports it on eval's held-out worlds, as eval does.
    assert!(
        err.contains("  property in_room violated on") && err.contains("of 1000 trials"),
        "{err}"
    );
    let evolved = std::fs::read_to_string(&answer).unwrap();
    assert!(evolved.contains("// Monitors in_room"), "{evolved}");
    assert!(!evolved.contains("// Satisfies in_room"), "{evolved}");
    assert!(evolved.contains("satisfies in_room"), "{evolved}");
    let out = fsac_command()
        .args(["eval", answer.to_str().unwrap(), "--trials", "500"])
        .output()
        .unwrap();
    let text = stdout(&out);
    assert!(
        text.contains("property in_room violated on") && text.contains("of 500 trials"),
        "{text}"
    );
}

/// The counts are integer sums over the same worlds: the same report for
/// any thread count.
#[test]
fn monitoring_does_not_depend_on_the_thread_count() {
    let run = |threads: &str| {
        let out = fsac_command()
            .args(["eval", &room(), "--format", "json", "--name", "Roam"])
            .args(["--trials", "3000", "--threads", threads])
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
        v["monitored"].clone()
    };
    let one = run("1");
    assert_eq!(one.as_array().map(Vec::len), Some(4), "{one}");
    assert_eq!(one, run("2"));
}
