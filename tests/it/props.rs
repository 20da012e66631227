//! Temporal properties (issue 27): `fsac check` refutes a property with a
//! shortest counterexample and proves it on the fixed automaton; the DFA
//! translation agrees with the direct LTLf semantics on every short trace
//! and with ltlf2dfa + MONA (an independent tool) on 1,000 random formulas;
//! the product search agrees with an enumeration of every trace of random
//! automata (nested ones included); the search keeps its automata inside the
//! spec's properties.

use crate::support::{code, copy_dir, fsac_command, root, stderr, venv_python};
use fsac::fsa::{Fsa, SkillId, SkillSig, State, Target};
use fsac::props::dfa::translate;
use fsac::props::{prove, Atom, Cmp, Ltl, Machine, Nested, Property, Verdict};
use fsac::rng::{self, Rng};
use rand::Rng as _;
use std::collections::BTreeMap;

fn data(name: &str) -> String {
    root()
        .join("tests/data/props")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

/// The violating automaton fails `fsac check` (exit 1) with E0474 and its
/// shortest counterexample, in text, JSON and SARIF; the fixed one passes.
#[test]
fn check_refutes_with_a_counterexample_and_proves_the_fix() {
    let out = fsac_command()
        .args(["check", &data("bad.fsa")])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(code(&out), 1, "{err}");
    assert!(err.contains("E0474"), "{err}");
    assert!(
        err.contains("can violate property `checked_first`"),
        "{err}"
    );
    // The shortest trace: the check fails, yet Grasp runs, then the lift ends it.
    let trace = "  1. Check                    -> unreachable\n    2. Take                     -> success\n    3. Up                       -> success\n  ended: exit success after 3 transitions";
    let flat = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat(&err).contains(&flat(trace)), "{err}");
    // `ends` holds on it: only the one property is refuted.
    assert!(!err.contains("property `ends`"), "{err}");

    let json = fsac_command()
        .args(["check", "--format", "json", &data("bad.fsa")])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&json.stdout).into_owned() + &stderr(&json);
    assert!(
        text.contains("E0474") && text.contains("1. Check"),
        "{text}"
    );
    let sarif = fsac_command()
        .args(["check", "--format", "sarif", &data("bad.fsa")])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&sarif.stdout).into_owned();
    assert!(
        text.contains("E0474") && text.contains("ended: exit success after 3 transitions"),
        "{text}"
    );

    let out = fsac_command()
        .args(["check", &data("fixed.fsa")])
        .output()
        .unwrap();
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

/// Names in formulas are checked with spans and codes.
#[test]
fn bad_atoms_get_codes() {
    let cases = [
        ("never Grasp.dropped", "E0470"),
        ("eventually state Nowhere", "E0471"),
        ("eventually exit finished", "E0472"),
        ("within 0 exit success", "E0473"),
        ("always Grab", "E0101"),
    ];
    let base = std::fs::read_to_string(data("fixed.fsa")).unwrap();
    for (formula, want) in cases {
        let text = base.replace(
            "property ends = eventually (exit success or timeout)",
            &format!("property ends = {formula}"),
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("spec.fsa");
        std::fs::write(&path, text).unwrap();
        let out = fsac_command()
            .args(["check", path.to_str().unwrap()])
            .output()
            .unwrap();
        let err = stderr(&out);
        assert_eq!(code(&out), 1, "{formula}: {err}");
        assert!(err.contains(want), "{formula}: wants {want}:\n{err}");
        // Reported once, though the property is resolved for its use and on its own.
        assert_eq!(
            err.matches(&format!("{want}\n")).count(),
            1,
            "{formula}:\n{err}"
        );
    }
}

/// Precedence: prefix operators bind tightest, then `until`/`before`,
/// `and`, `or`, `implies` (right-associative); `fsac fmt` keeps the text.
#[test]
fn formulas_parse_by_precedence_and_format_back() {
    let text = "property p = always a implies b or c and d until e implies f\n";
    let parsed = fsac::syntax::parse(fsac::source::SourceId(0), text);
    assert!(parsed.diagnostics.is_empty(), "{:?}", parsed.diagnostics);
    let fsac::syntax::ast::Item::Property(p) = &parsed.file.items[0] else {
        panic!("not a property")
    };
    assert_eq!(
        fsac::syntax::formula_tree(&p.formula),
        "[always[a] implies [[b or [c and [d until e]]] implies f]]"
    );
    assert_eq!(fsac::syntax::print(&parsed.file), text);
    let spaced = "warn  property   q=not(next a)  before within 3 step<=2\n";
    let parsed = fsac::syntax::parse(fsac::source::SourceId(0), spaced);
    assert!(parsed.diagnostics.is_empty(), "{:?}", parsed.diagnostics);
    assert_eq!(
        fsac::syntax::print(&parsed.file),
        "warn property q = not (next a) before within 3 step <= 2\n"
    );
}

// ---------------------------------------------------------------- random formulas

pub(crate) fn random_formula(r: &mut Rng, atoms: usize, depth: u32) -> Ltl {
    let b = Box::new;
    if depth == 0 || r.random_range(0..4) == 0 {
        return match r.random_range(0..12) {
            0 => Ltl::True,
            1 => Ltl::False,
            _ => Ltl::Atom(r.random_range(0..atoms)),
        };
    }
    let mut sub = || random_formula(r, atoms, depth - 1);
    let (x, y) = (sub(), sub());
    match r.random_range(0..13) {
        0 => Ltl::Not(b(x)),
        1 => Ltl::And(b(x), b(y)),
        2 => Ltl::Or(b(x), b(y)),
        3 => Ltl::Implies(b(x), b(y)),
        4 => Ltl::Next(b(x)),
        5 => Ltl::WeakNext(b(x)),
        6 => Ltl::Always(b(x)),
        7 => Ltl::Eventually(b(x)),
        8 => Ltl::Until(b(x), b(y)),
        9 => Ltl::Before(b(x), b(y)),
        10 => Ltl::Within(1 + (depth % 3), b(x)),
        11 => Ltl::Not(b(Ltl::Until(b(x), b(y)))),
        _ => Ltl::Not(b(Ltl::Within(2, b(x)))),
    }
}

/// Every trace of length 1..=max over `atoms` atoms, as letter sequences.
fn all_traces(atoms: usize, max: usize) -> Vec<Vec<u32>> {
    let mut out = Vec::new();
    let mut layer: Vec<Vec<u32>> = vec![Vec::new()];
    for _ in 0..max {
        let mut next = Vec::new();
        for t in &layer {
            for l in 0..1u32 << atoms {
                let mut u = t.clone();
                u.push(l);
                next.push(u);
            }
        }
        out.extend(next.iter().cloned());
        layer = next;
    }
    out
}

/// The DFA accepts exactly the traces the formula's textbook semantics
/// accepts: 300 random formulas over 2 atoms, every trace up to 6 steps.
#[test]
fn dfa_matches_the_semantics_on_every_short_trace() {
    let traces = all_traces(2, 6);
    for i in 0..300u64 {
        let mut r = rng::stream(27, &[1, i]);
        let f = random_formula(&mut r, 2, 3);
        let dfa = translate(&f, 2).expect("translates");
        for t in &traces {
            assert_eq!(
                dfa.accepts(t),
                f.holds(t, 0),
                "formula {f:?} on trace {t:?}"
            );
        }
    }
}

/// The formula in ltlf2dfa's syntax over atoms `a`, `b`, `c`, ...
fn ltlf2dfa_text(f: &Ltl) -> String {
    let p = |x: &Ltl| ltlf2dfa_text(x);
    match f {
        Ltl::True => "true".into(),
        Ltl::False => "false".into(),
        Ltl::Atom(k) => ((b'a' + *k as u8) as char).to_string(),
        Ltl::Not(x) => format!("!({})", p(x)),
        Ltl::And(x, y) => format!("({}) & ({})", p(x), p(y)),
        Ltl::Or(x, y) => format!("({}) | ({})", p(x), p(y)),
        Ltl::Implies(x, y) => format!("({}) -> ({})", p(x), p(y)),
        Ltl::Next(x) => format!("X({})", p(x)),
        Ltl::WeakNext(x) => format!("WX({})", p(x)),
        Ltl::Always(x) => format!("G({})", p(x)),
        Ltl::Eventually(x) => format!("F({})", p(x)),
        Ltl::Until(x, y) => format!("({}) U ({})", p(x), p(y)),
        // a before b = !b W a = a R (a | !b)
        Ltl::Before(a, b) => format!("({}) R (({}) | !({}))", p(a), p(a), p(b)),
        Ltl::Within(k, x) => {
            let mut s = p(x);
            for _ in 1..*k {
                s = format!("({}) | X({s})", p(x));
            }
            s
        }
    }
}

/// ltlf2dfa + MONA against fsac's translation on 1,000 random formulas over
/// 3 atoms: the same accepted traces of every length up to 8 (the DFAs are
/// compared exactly, by walking their product, and every trace up to 4
/// steps directly). Needs the venv's `ltlf2dfa` and Debian's `mona`.
#[test]
fn translation_agrees_with_ltlf2dfa_and_mona() {
    let Some(python) = crate::support::external_tool("ltlf2dfa in the venv, and mona", || {
        let mona = std::process::Command::new("mona").output().is_ok();
        venv_python("ltlf2dfa").filter(|_| mona)
    }) else {
        return;
    };
    const N: u64 = 1000;
    let atoms = 3;
    let formulas: Vec<Ltl> = (0..N)
        .map(|i| random_formula(&mut rng::stream(27, &[2, i]), atoms, 3))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("formulas.txt");
    let lines: Vec<String> = formulas.iter().map(ltlf2dfa_text).collect();
    std::fs::write(&input, lines.join("\n") + "\n").unwrap();
    let out = std::process::Command::new(python)
        .arg(root().join("tests/python/ltlf_oracle.py"))
        .arg(&input)
        .arg(atoms.to_string())
        .output()
        .expect("python runs");
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let oracle: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(oracle.len(), formulas.len());
    let short = all_traces(atoms, 4);
    let mut disagreements = Vec::new();
    for (i, (f, o)) in formulas.iter().zip(&oracle).enumerate() {
        let ours = translate(f, atoms).expect("translates");
        let init = o["init"].as_u64().unwrap() as usize;
        let accepting: Vec<bool> = o["accepting"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_bool().unwrap())
            .collect();
        let delta: Vec<Vec<usize>> = o["delta"]
            .as_array()
            .unwrap()
            .iter()
            .map(|row| {
                row.as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap() as usize)
                    .collect()
            })
            .collect();
        let theirs = |t: &[u32]| {
            let mut s = init;
            for &l in t {
                s = delta[s][l as usize];
            }
            accepting[s]
        };
        // Their DFA against ours on every pair of states reachable by the
        // same non-empty word, up to 8 letters (breadth first).
        let mut seen = std::collections::BTreeSet::new();
        let mut layer = vec![(ours.start, init)];
        let mut differ = None;
        'walk: for len in 1..=8 {
            let mut next = Vec::new();
            for &(a, b) in &layer {
                for l in 0..1u32 << atoms {
                    let pair = (ours.step(a, l), delta[b][l as usize]);
                    if ours.accepting[pair.0 as usize] != accepting[pair.1] {
                        differ = Some(len);
                        break 'walk;
                    }
                    if seen.insert(pair) {
                        next.push(pair);
                    }
                }
            }
            layer = next;
        }
        let direct = short.iter().find(|t| ours.accepts(t) != theirs(t));
        if differ.is_some() || direct.is_some() {
            disagreements.push(format!(
                "#{i} {}: differ at length {differ:?}, trace {direct:?}",
                lines[i]
            ));
        }
    }
    assert!(
        disagreements.is_empty(),
        "{} disagreements:\n{}",
        disagreements.len(),
        disagreements.join("\n")
    );
}

// ---------------------------------------------------------------- random automata

/// The skills of the random automata: `A` (wired `x`, `y`), `B` (wired `x`,
/// exit `done`), `N` (an automaton: wired `ok`, exit `stop`).
fn sigs() -> Vec<SkillSig> {
    let sig = |id: u32, name: &str, wired: &[&str], exits: &[&str]| SkillSig {
        id: SkillId(id),
        name: name.into(),
        params: Vec::new(),
        wired: wired.iter().map(|s| s.to_string()).collect(),
        exits: exits.iter().map(|s| s.to_string()).collect(),
    };
    vec![
        sig(0, "A", &["x", "y"], &[]),
        sig(1, "B", &["x"], &["done"]),
        sig(2, "N", &["ok"], &["stop"]),
    ]
}

fn random_fsa(r: &mut Rng, name: &str, skills: &[u32], exits: &[&str], sigs: &[SkillSig]) -> Fsa {
    let n = r.random_range(1..=4u32);
    let states = (0..n)
        .map(|i| {
            let skill = skills[r.random_range(0..skills.len())];
            let wired = sigs[skill as usize].wired.len();
            let next = (0..wired)
                .map(|_| {
                    if r.random_range(0..4) == 0 {
                        Target::Exit(r.random_range(0..exits.len() as u32))
                    } else {
                        Target::State(r.random_range(0..n))
                    }
                })
                .collect();
            State {
                number: i,
                skill: SkillId(skill),
                values: Vec::new(),
                next,
                name: Some(format!("S{i}")),
            }
        })
        .collect();
    Fsa {
        name: name.into(),
        exits: exits.iter().map(|s| s.to_string()).collect(),
        start: 0,
        states,
    }
}

/// One step of an enumerated trace: what the atoms read.
#[derive(Clone, Debug)]
struct Event {
    skill: u32,
    /// `None`: the top automaton.
    auto: Option<u32>,
    state: u32,
    taken: Vec<(u32, String)>,
    ending: Option<String>,
}

/// Every complete trace, written as directly as the trial machine reads:
/// a recursive walk over the outcome choices.
fn enumerate(
    top: &Fsa,
    limit: u32,
    nested: &Fsa,
    nested_limit: u32,
    sigs: &[SkillSig],
) -> Vec<Vec<Event>> {
    // A frame: (None = top | Some(2) = N, state, own count).
    type Frames = Vec<(Option<u32>, u32, u32)>;
    fn fsa_of<'a>(top: &'a Fsa, nested: &'a Fsa, auto: Option<u32>) -> &'a Fsa {
        if auto.is_some() {
            nested
        } else {
            top
        }
    }
    #[allow(clippy::too_many_arguments)]
    fn walk(
        top: &Fsa,
        limit: u32,
        nested: &Fsa,
        nested_limit: u32,
        sigs: &[SkillSig],
        frames: Frames,
        count: u32,
        trace: &mut Vec<Event>,
        out: &mut Vec<Vec<Event>>,
    ) {
        let (auto, cur, own) = *frames.last().unwrap();
        let fsa = fsa_of(top, nested, auto);
        let st = &fsa.states[cur as usize];
        let count = count + 1;
        let own = own + 1;
        let mut frames = frames;
        frames.last_mut().unwrap().2 = own;
        let timed_out = |frames: &Frames| {
            let (auto, _, own) = *frames.last().unwrap();
            count >= limit || (auto.is_some() && own >= nested_limit)
        };
        if st.skill.0 == 2 {
            let mut inner = frames.clone();
            inner.push((Some(2), nested.start, 0));
            let ending = timed_out(&inner).then(|| "timeout".to_string());
            trace.push(Event {
                skill: 2,
                auto,
                state: cur,
                taken: vec![],
                ending: ending.clone(),
            });
            if ending.is_some() {
                out.push(trace.clone());
            } else {
                walk(
                    top,
                    limit,
                    nested,
                    nested_limit,
                    sigs,
                    inner,
                    count,
                    trace,
                    out,
                );
            }
            trace.pop();
            return;
        }
        let sig = &sigs[st.skill.0 as usize];
        let choices: Vec<(String, Option<Target>)> = sig
            .wired
            .iter()
            .enumerate()
            .map(|(k, o)| (o.clone(), Some(st.next[k])))
            .chain(sig.exits.iter().map(|o| (o.clone(), None)))
            .collect();
        for (outcome, target) in choices {
            let mut fr = frames.clone();
            let mut taken = vec![(st.skill.0, outcome.clone())];
            let mut go = target;
            let mut name = outcome.clone();
            // Follow out of nested automata.
            let ending = loop {
                let (auto, _, _) = *fr.last().unwrap();
                let fsa = fsa_of(top, nested, auto);
                let exit = match go {
                    Some(Target::State(i)) => {
                        fr.last_mut().unwrap().1 = i;
                        break None;
                    }
                    Some(Target::Exit(i)) => fsa.exits[i as usize].clone(),
                    None if fsa.exits.contains(&name) => name.clone(),
                    None => break Some("fault".to_string()),
                };
                if fr.len() == 1 {
                    break Some(format!("exit {exit}"));
                }
                fr.pop();
                let (pauto, pstate, _) = *fr.last().unwrap();
                let pst = &fsa_of(top, nested, pauto).states[pstate as usize];
                taken.push((2, exit.clone()));
                // N: `ok` wired, `stop` an exit.
                go = if exit == "ok" {
                    Some(pst.next[0])
                } else {
                    None
                };
                name = exit;
            };
            let ending = ending.or_else(|| timed_out(&fr).then(|| "timeout".to_string()));
            trace.push(Event {
                skill: st.skill.0,
                auto,
                state: cur,
                taken,
                ending: ending.clone(),
            });
            if ending.is_some() {
                out.push(trace.clone());
            } else {
                walk(
                    top,
                    limit,
                    nested,
                    nested_limit,
                    sigs,
                    fr,
                    count,
                    trace,
                    out,
                );
            }
            trace.pop();
        }
    }
    let mut out = Vec::new();
    walk(
        top,
        limit,
        nested,
        nested_limit,
        sigs,
        vec![(None, top.start, 0)],
        0,
        &mut Vec::new(),
        &mut out,
    );
    out
}

fn letter(atoms: &[Atom], e: &Event, step: u32) -> u32 {
    let mut bits = 0;
    for (k, a) in atoms.iter().enumerate() {
        let holds = match a {
            Atom::Runs(s) => e.skill == s.0,
            Atom::Outcome(s, o) => e.taken.iter().any(|(t, n)| *t == s.0 && n == o),
            Atom::State { automaton, state } => {
                e.auto == automaton.map(|a| a.0) && e.state == *state
            }
            Atom::Exit(x) => e.ending.as_deref() == Some(&format!("exit {x}")),
            Atom::Timeout => e.ending.as_deref() == Some("timeout"),
            Atom::Step(c, n) => c.holds(step, *n),
            // The random properties have no world atoms.
            Atom::World(_) => false,
        };
        if holds {
            bits |= 1 << k;
        }
    }
    bits
}

/// The product search's verdict on random automata (a nested automaton
/// among their skills, broken exits, both limits) against every trace
/// enumerated: a property holds exactly when no trace violates it, and a
/// counterexample is a violating trace of the shortest length.
#[test]
fn product_search_matches_enumerating_every_trace() {
    let sigs = sigs();
    let pool = [
        Atom::Runs(SkillId(0)),
        Atom::Runs(SkillId(2)),
        Atom::Outcome(SkillId(0), "y".into()),
        Atom::Outcome(SkillId(2), "ok".into()),
        Atom::State {
            automaton: None,
            state: 1,
        },
        Atom::State {
            automaton: Some(SkillId(2)),
            state: 0,
        },
        Atom::Exit("done".into()),
        Atom::Timeout,
        Atom::Step(Cmp::Le, 3),
    ];
    let (mut holds, mut refuted) = (0, 0);
    for i in 0..400u64 {
        let mut r = rng::stream(27, &[3, i]);
        let nested = random_fsa(&mut r, "N", &[0, 1], &["ok", "stop"], &sigs);
        let exits: &[&str] = if r.random_range(0..3) == 0 {
            &["done"]
        } else {
            &["done", "stop"]
        };
        let top = random_fsa(&mut r, "T", &[0, 1, 2], exits, &sigs);
        let limit = r.random_range(1..=7);
        let nested_limit = if r.random_range(0..2) == 0 {
            r.random_range(1..=4)
        } else {
            u32::MAX
        };
        let atoms: Vec<Atom> = (0..3)
            .map(|_| pool[r.random_range(0..pool.len())].clone())
            .collect();
        let formula = random_formula(&mut r, atoms.len(), 3);
        let property = Property {
            name: "p".into(),
            atoms: atoms.clone(),
            formula: formula.clone(),
        };
        let dfa = translate(&formula, atoms.len()).unwrap();
        let nest = vec![
            None,
            None,
            Some(Nested {
                fsa: &nested,
                limit: nested_limit,
            }),
        ];
        let machine = Machine {
            top: &top,
            limit,
            skills: &sigs,
            nested: &nest,
            max_depth: 16,
        };
        let verdict = prove(&machine, &property, &dfa, 1 << 20);
        let traces = enumerate(&top, limit, &nested, nested_limit, &sigs);
        let violating: Vec<&Vec<Event>> = traces
            .iter()
            .filter(|t| {
                let letters: Vec<u32> = t
                    .iter()
                    .enumerate()
                    .map(|(j, e)| letter(&atoms, e, j as u32 + 1))
                    .collect();
                !formula.holds(&letters, 0)
            })
            .collect();
        let shortest_violation = violating.iter().map(|t| t.len()).min();
        match (&verdict, shortest_violation) {
            (Verdict::Holds { .. }, None) => holds += 1,
            (Verdict::Refuted(cx), Some(n)) => {
                assert_eq!(cx.steps.len(), n, "case {i}: {formula:?} on {top:?}\n{:?}", cx.lines());
                // Steps 1..=n, and a violating trace of that length ends as it does.
                let numbers: Vec<u32> = cx.steps.iter().map(|s| s.step).collect();
                assert_eq!(numbers, (1..=n as u32).collect::<Vec<_>>(), "case {i}");
                assert!(
                    violating.iter().any(|t| t.len() == n
                        && t.last().and_then(|e| e.ending.as_deref()) == Some(cx.ending.as_str())),
                    "case {i}: no violating trace of {n} steps ends with {}",
                    cx.ending
                );
                refuted += 1;
            }
            _ => panic!("case {i}: {verdict:?}, enumeration {shortest_violation:?}\n{formula:?}\n{top:?}\n{nested:?}"),
        }
    }
    // Both verdicts are exercised.
    assert!(
        holds > 40 && refuted > 40,
        "holds {holds}, refuted {refuted}"
    );
}

// ---------------------------------------------------------------- search

/// `fsac evolve` on a spec with properties writes an answer that satisfies
/// them (its header says so, and `fsac check` proves them again), on 5 seeds.
#[test]
fn evolve_keeps_the_properties() {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&root().join("examples/pr2"), &dir.path().join("pr2"));
    std::fs::copy(data("explore.fsa"), dir.path().join("explore.fsa")).unwrap();
    let mut rates = BTreeMap::new();
    for seed in 1..=5 {
        let out_path = dir.path().join(format!("out{seed}.fsa"));
        let out = fsac_command()
            .current_dir(dir.path())
            .args([
                "evolve",
                "explore.fsa",
                "-q",
                "--generations",
                "2",
                "--seed",
                &seed.to_string(),
            ])
            .args([
                "--set",
                "population=16",
                "--set",
                "trials=8",
                "-o",
                out_path.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert_eq!(code(&out), 0, "{}", stderr(&out));
        let text = std::fs::read_to_string(&out_path).unwrap();
        assert!(
            text.contains("// Satisfies moved_first, ends on every trace"),
            "{text}"
        );
        assert!(text.contains("satisfies moved_first, ends"), "{text}");
        let check = fsac_command()
            .args(["check", out_path.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(code(&check), 0, "{}", stderr(&check));
        rates.insert(seed, text.lines().nth(1).unwrap_or_default().to_string());
    }
    assert_eq!(rates.len(), 5);
}

/// A property no automaton of the search can satisfy stops `fsac evolve`
/// before any trial, with the property's diagnostic.
#[test]
fn evolve_stops_when_the_first_generation_cannot_satisfy() {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&root().join("examples/pr2"), &dir.path().join("pr2"));
    let spec = std::fs::read_to_string(data("explore.fsa"))
        .unwrap()
        .replace(
            "property ends = eventually (exit success or timeout)",
            "property ends = eventually exit success",
        );
    std::fs::write(dir.path().join("explore.fsa"), spec).unwrap();
    let out = fsac_command()
        .current_dir(dir.path())
        .args([
            "evolve",
            "explore.fsa",
            "-q",
            "--generations",
            "1",
            "-o",
            "out.fsa",
        ])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_ne!(code(&out), 0, "{err}");
    assert!(
        err.contains("E0474") && err.contains("no automaton of the first generation"),
        "{err}"
    );
    assert!(!dir.path().join("out.fsa").exists());
}

/// The counterexample's replay line runs in the simulator: the trace takes
/// exactly the counterexample's outcomes; an outcome the step's skill does
/// not declare, or no skill has, is refused with the step and the skill.
#[test]
fn a_counterexample_replays_in_the_simulator() {
    let dir = crate::support::examples_copy();
    let path = dir.path().join("explorer.fsa");
    let text = std::fs::read_to_string(&path).unwrap();
    let at = text.find("fsa Explorer").unwrap();
    let claimed = format!(
        "{}property replan = always (RobotMove.failure implies wnext not RobotMove)\n\n{}",
        &text[..at],
        &text[at..]
    )
    .replacen(
        "    reward found\n",
        "    reward found\n    satisfies replan\n",
        1,
    );
    std::fs::write(&path, claimed).unwrap();
    let out = fsac_command()
        .current_dir(dir.path())
        .args(["check", "explorer.fsa", "--format", "json"])
        .output()
        .unwrap();
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let line = text
        .split("--trace --outcomes ")
        .nth(1)
        .unwrap_or_else(|| panic!("no replay line: {text}"));
    let list: String = line
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == ',' || *c == '-' || *c == '_')
        .collect();
    assert_eq!(list, "success,failure,success,success", "{text}");
    let run = |list: &str| {
        fsac_command()
            .current_dir(dir.path())
            .args([
                "run",
                "explorer.fsa",
                "--name",
                "Explorer",
                "--outcomes",
                list,
            ])
            .output()
            .unwrap()
    };
    let out = run(&list);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let shown = String::from_utf8_lossy(&out.stdout).into_owned();
    let outcomes: Vec<&str> = shown
        .lines()
        .filter_map(|l| l.split(" -> ").nth(1))
        .collect();
    assert_eq!(
        outcomes,
        ["success", "failure", "success", "success"],
        "{shown}"
    );
    assert!(
        shown.contains("ended: success after 4 transitions"),
        "{shown}"
    );
    // Without it, the same world goes its own way.
    let own = fsac_command()
        .current_dir(dir.path())
        .args(["run", "explorer.fsa", "--name", "Explorer"])
        .output()
        .unwrap();
    assert_ne!(String::from_utf8_lossy(&own.stdout), shown);
    let out = run("failure");
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    assert!(
        stderr(&out).contains("step 1 runs `NeuralNetwork`, which has no outcome `failure`"),
        "{}",
        stderr(&out)
    );
    let out = run("succes");
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains("no skill of the program has an outcome `succes`"));
}
