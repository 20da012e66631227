//! Fuzz target `diff` (issue 23): two automata from the fuzz bytes, diffed.
//!
//! Most inputs build automata structurally over the explorer's skill table
//! (`examples/explorer.fsa` checked once: its skills, their outcomes and
//! parameters), so that nearly every input reaches the matcher, the shape
//! search and the equivalence; an input starting with `#` is instead two
//! `.fsa` texts split at a line `----`, each checked over the in-memory
//! examples/ (`check_text`). The second automaton of a structural input is
//! the first itself, a renumbered and reordered copy, a copy with a few
//! edits, or one of its own.
//!
//! The property: no panic; the diff of an automaton with itself is empty;
//! with a renumbered copy it reports only renames (and the two equivalent),
//! unless the shape search ran out of its budget; every diff's shape search
//! stays within its step budget (the sizes are bounded here, so time and
//! memory are too); and the report's text and JSON render.

use crate::check_text;
use fsac::diff::matching::{self, SHAPE_BUDGET};
use fsac::diff::{self, equivalence, report, Automaton};
use fsac::fsa::view::{Param, StateView, To};
use fsac::fsa::ParamKind;
use std::sync::OnceLock;

/// States per structural automaton at most (the examples have up to 40).
const MAX_STATES: usize = 40;

/// Parameter values drawn from a few, so that states often agree.
const VALUES: [f64; 4] = [0.0, 0.5, -1.25, 3.0];

/// One skill as automata see it: name, wired outcomes, (parameter, values).
struct Skill {
    name: String,
    outcomes: Vec<String>,
    params: Vec<(String, ParamKind)>,
}

/// The explorer's skill table and its automaton's exits.
fn table() -> &'static (Vec<Skill>, Vec<String>) {
    static T: OnceLock<(Vec<Skill>, Vec<String>)> = OnceLock::new();
    T.get_or_init(|| {
        let text = std::fs::read_to_string(crate::repo_root().join("examples/explorer.fsa"))
            .unwrap_or_default();
        let checked = check_text(&text);
        let skills = checked
            .table
            .signatures()
            .into_iter()
            .map(|s| Skill {
                name: s.name,
                outcomes: s.wired,
                params: s.params,
            })
            .collect();
        let exits = checked
            .fsas
            .first()
            .map(|f| f.fsa.exits.clone())
            .unwrap_or_else(|| vec!["success".to_string()]);
        (skills, exits)
    })
}

/// The fuzz bytes, read one at a time (zeros once they run out).
struct Bytes<'a>(&'a [u8], usize);

impl Bytes<'_> {
    fn next(&mut self) -> usize {
        let b = self.0.get(self.1).copied().unwrap_or(0);
        self.1 += 1;
        usize::from(b)
    }
}

fn automaton(b: &mut Bytes<'_>, prefix: &str) -> Automaton {
    let (skills, exits) = table();
    let n = 1 + b.next() % MAX_STATES;
    let states = (0..n)
        .map(|i| {
            let skill = &skills[b.next() % skills.len().max(1)];
            let next = skill
                .outcomes
                .iter()
                .map(|o| {
                    let t = b.next() % (n + exits.len());
                    let d = if t < n {
                        To::State(t)
                    } else {
                        To::Exit(exits[t - n].clone())
                    };
                    (o.clone(), d)
                })
                .collect();
            let v = b.next();
            let params = skill
                .params
                .iter()
                .map(|(p, kind)| {
                    // One byte per state: its values all alike, from a few,
                    // so that equal states are common.
                    Param::new(p, kind, vec![VALUES[v % VALUES.len()]; kind.n_genes()])
                })
                .collect();
            StateView {
                name: format!("{}_{prefix}{i}", skill.name),
                skill: skill.name.clone(),
                edges: next,
                ends: Vec::new(),
                params,
            }
        })
        .collect();
    Automaton {
        name: "Fuzzed".to_string(),
        exits: exits.clone(),
        start: b.next() % n,
        states,
        limit: Some(30),
        reward: None,
    }
}

/// `a` with its states renamed (`R` in the name) and stored in another order.
fn renumbered(a: &Automaton, b: &mut Bytes<'_>) -> Automaton {
    let n = a.states.len();
    // A rotation and a stride coprime to n give a permutation.
    let stride = (1..=n)
        .cycle()
        .skip(b.next() % n)
        .find(|s| gcd(*s, n) == 1)
        .unwrap_or(1);
    let shift = b.next() % n;
    let place: Vec<usize> = (0..n).map(|i| (i * stride + shift) % n).collect();
    let mut states = vec![None; n];
    for (i, s) in a.states.iter().enumerate() {
        let mut s = s.clone();
        s.name = format!("{}_R{i}", s.skill);
        for (_, d) in &mut s.edges {
            if let To::State(t) = d {
                *t = place[*t];
            }
        }
        states[place[i]] = Some(s);
    }
    Automaton {
        start: place[a.start],
        states: states.into_iter().flatten().collect(),
        ..a.clone()
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// `a` with a few transitions and values changed.
fn edited(a: &Automaton, b: &mut Bytes<'_>) -> Automaton {
    let mut e = a.clone();
    let n = e.states.len();
    for _ in 0..1 + b.next() % 3 {
        let s = &mut e.states[b.next() % n];
        if b.next().is_multiple_of(2) {
            if let Some(k) = (!s.edges.is_empty()).then(|| b.next() % s.edges.len()) {
                s.edges[k].1 = To::State(b.next() % n);
            }
        } else if let Some(p) = s.params.first_mut() {
            let moved: Vec<f64> = p.units.iter().map(|x| x + 0.5).collect();
            *p = Param::new(&p.name, &p.kind, moved);
        }
    }
    e
}

/// Diffs `a` and `b` and checks what holds for every pair.
fn diff_checked(a: &Automaton, b: &Automaton) -> Result<diff::Report, String> {
    let m = matching::match_states(a, b);
    if m.steps > 2 * SHAPE_BUDGET {
        return Err(format!(
            "the shape search took {} steps, over twice its budget of {SHAPE_BUDGET}",
            m.steps
        ));
    }
    let r = report::report(a, b, &m, equivalence::equivalence(a, b));
    if r != diff::diff(a, b) {
        return Err("diff() and its parts disagree".to_string());
    }
    let _ = report::text(&r, "old", "new", false);
    let _ = report::text(&r, "old", "new", true);
    serde_json::to_string(&r).map_err(|e| format!("the report as JSON: {e}"))?;
    Ok(r)
}

fn same(a: &Automaton) -> Result<(), String> {
    let r = diff_checked(a, a)?;
    if !r.is_empty() {
        return Err(format!("an automaton differs from itself: {r:?}"));
    }
    Ok(())
}

pub fn fuzz_diff(data: &[u8]) -> Result<(), String> {
    if let Some(rest) = data.strip_prefix(b"#") {
        return texts(rest);
    }
    let mut b = Bytes(data, 0);
    let mode = b.next();
    let a = automaton(&mut b, "");
    same(&a)?;
    match mode % 4 {
        0 => {}
        1 => {
            let c = renumbered(&a, &mut b);
            same(&c)?;
            let r = diff_checked(&a, &c)?;
            if !r.equivalent {
                return Err(format!("a renumbered copy is not equivalent: {r:?}"));
            }
            let only_renames = r.removed.is_empty()
                && r.added.is_empty()
                && r.rewired.is_empty()
                && r.params.is_empty()
                && r.skill_changed.is_empty()
                && r.skills.is_empty()
                && r.start.is_none()
                && r.same_shape;
            if !only_renames && !r.shape_search_gave_up {
                return Err(format!("a renumbered copy shows changes: {r:?}"));
            }
        }
        2 => {
            let c = edited(&a, &mut b);
            diff_checked(&a, &c)?;
            diff_checked(&c, &a)?;
        }
        _ => {
            let c = automaton(&mut b, "N");
            same(&c)?;
            diff_checked(&a, &c)?;
            diff_checked(&c, &a)?;
        }
    }
    Ok(())
}

/// Two `.fsa` texts split at a line `----`: each that checks with an
/// automaton is diffed with itself and with the other.
fn texts(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else {
        return Ok(());
    };
    let (one, two) = text.split_once("\n----\n").unwrap_or((text, text));
    let load = |t: &str| {
        let checked = check_text(t);
        if checked.has_errors() {
            return None;
        }
        let idx = diff::model::pick(&checked, None).ok()?;
        Some(Automaton::from_checked(&checked, idx))
    };
    let (a, b) = (load(one), load(two));
    for x in [&a, &b].into_iter().flatten() {
        same(x)?;
    }
    if let (Some(a), Some(b)) = (&a, &b) {
        diff_checked(a, b)?;
    }
    Ok(())
}

/// Seeds: structural inputs of each mode, and the explorer with an edited copy as text.
pub fn seeds_diff() -> Vec<Vec<u8>> {
    let mut seeds: Vec<Vec<u8>> = (0u8..8)
        .map(|k| {
            let mut s = vec![k, 19 + k];
            s.extend(
                (0..200u32)
                    .map(|i| (i.wrapping_mul(37).wrapping_add(u32::from(k) * 11) % 251) as u8),
            );
            s
        })
        .collect();
    let explorer = std::fs::read_to_string(crate::repo_root().join("examples/explorer.fsa"))
        .unwrap_or_default();
    let edited = explorer.replacen(
        "failure -> NeuralNetwork_51",
        "failure -> ExitSuccess_33",
        1,
    );
    seeds.push(format!("#{explorer}\n----\n{edited}").into_bytes());
    seeds.push(format!("#{explorer}").into_bytes());
    seeds
}
