//! What changed between two matched automata, and its text form.

use super::equivalence::Correspondence;
use super::matching::{Matching, SHAPE_BUDGET};
use super::model::Automaton;
use crate::fsa::view::to_name;
use serde::Serialize;
use std::fmt::Write;

/// A value before and after.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Change<T> {
    pub old: T,
    pub new: T,
}

fn change<T: PartialEq>(old: T, new: T) -> Option<Change<T>> {
    (old != new).then_some(Change { old, new })
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StateRef {
    pub name: String,
    pub skill: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rewire {
    /// The state, by its new name.
    pub state: String,
    pub outcome: String,
    /// The old target by its old name (`exit NAME` for an exit); `None` when
    /// the outcome is new.
    pub old: Option<String>,
    /// The new target; `None` when the outcome is gone.
    pub new: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamChange {
    /// The state, by its new name.
    pub state: String,
    pub param: String,
    /// How many values differ.
    pub moved: usize,
    /// How many values the parameter has (in the new automaton).
    pub of: usize,
    /// The largest absolute change, in the parameter's units (`None` when
    /// the number of values changed).
    pub largest: Option<f64>,
}

/// Everything that differs; empty lists and `None` where nothing does.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub old_states: usize,
    pub new_states: usize,
    /// The shapes are the same (every state and transition corresponds).
    pub same_shape: bool,
    /// The search for the same shape ran out of its step budget: states are
    /// paired by names and refinement only, and the shapes may still be the same.
    pub shape_search_gave_up: bool,
    /// The two behave the same from their starts (the same skills with the
    /// same values, the same endings; `equivalence`), whatever their layout.
    pub equivalent: bool,
    /// When `equivalent`: which old states do what which new states do.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub correspondence: Vec<Correspondence>,
    pub name: Option<Change<String>>,
    /// By name: the old start's old name, the new start's new name.
    pub start: Option<Change<String>>,
    pub exits: Option<Change<Vec<String>>>,
    pub limit: Option<Change<Option<u32>>>,
    pub reward: Option<Change<Option<String>>>,
    pub removed: Vec<StateRef>,
    pub added: Vec<StateRef>,
    pub renamed: Vec<Change<String>>,
    /// States paired by name whose skill differs.
    pub skill_changed: Vec<Change<StateRef>>,
    pub rewired: Vec<Rewire>,
    pub params: Vec<ParamChange>,
    /// States per skill, where the counts differ.
    pub skills: Vec<SkillCount>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SkillCount {
    pub skill: String,
    pub old: usize,
    pub new: usize,
}

impl Report {
    pub fn is_empty(&self) -> bool {
        self.name.is_none()
            && self.start.is_none()
            && self.exits.is_none()
            && self.limit.is_none()
            && self.reward.is_none()
            && self.removed.is_empty()
            && self.added.is_empty()
            && self.renamed.is_empty()
            && self.skill_changed.is_empty()
            && self.rewired.is_empty()
            && self.params.is_empty()
            && self.skills.is_empty()
    }
}

fn state_ref(a: &Automaton, i: usize) -> StateRef {
    StateRef {
        name: a.states[i].name.clone(),
        skill: a.states[i].skill.clone(),
    }
}

pub fn report(
    old: &Automaton,
    new: &Automaton,
    m: &Matching,
    equivalence: Option<Vec<Correspondence>>,
) -> Report {
    let mut r = Report {
        old_states: old.states.len(),
        new_states: new.states.len(),
        same_shape: m.isomorphic,
        shape_search_gave_up: m.gave_up,
        equivalent: equivalence.is_some(),
        correspondence: equivalence.unwrap_or_default(),
        name: change(old.name.clone(), new.name.clone()),
        start: None,
        exits: change(old.exits.clone(), new.exits.clone()),
        limit: change(old.limit, new.limit),
        reward: change(old.reward.clone(), new.reward.clone()),
        removed: Vec::new(),
        added: Vec::new(),
        renamed: Vec::new(),
        skill_changed: Vec::new(),
        rewired: Vec::new(),
        params: Vec::new(),
        skills: Vec::new(),
    };
    let mut counts: std::collections::BTreeMap<&str, (usize, usize)> = Default::default();
    for s in &old.states {
        counts.entry(&s.skill).or_default().0 += 1;
    }
    for s in &new.states {
        counts.entry(&s.skill).or_default().1 += 1;
    }
    r.skills = counts
        .into_iter()
        .filter(|(_, (a, b))| a != b)
        .map(|(k, (a, b))| SkillCount {
            skill: k.to_string(),
            old: a,
            new: b,
        })
        .collect();
    if m.old.get(old.start).copied().flatten() != Some(new.start) {
        r.start = Some(Change {
            old: old
                .states
                .get(old.start)
                .map_or_else(String::new, |s| s.name.clone()),
            new: new
                .states
                .get(new.start)
                .map_or_else(String::new, |s| s.name.clone()),
        });
    }
    for (i, pair) in m.old.iter().enumerate() {
        if pair.is_none() {
            r.removed.push(state_ref(old, i));
        }
    }
    for (j, pair) in m.new.iter().enumerate() {
        let Some(i) = *pair else {
            r.added.push(state_ref(new, j));
            continue;
        };
        let (a, b) = (&old.states[i], &new.states[j]);
        if a.name != b.name {
            r.renamed.push(Change {
                old: a.name.clone(),
                new: b.name.clone(),
            });
        }
        if a.skill != b.skill {
            r.skill_changed.push(Change {
                old: state_ref(old, i),
                new: state_ref(new, j),
            });
        }
        for (o, db) in &b.edges {
            let da = a.edges.iter().find(|(oa, _)| oa == o).map(|(_, d)| d);
            if da.is_some_and(|da| m.same_dest(da, db)) {
                continue;
            }
            r.rewired.push(Rewire {
                state: b.name.clone(),
                outcome: o.clone(),
                old: da.map(|d| to_name(&old.states, d)),
                new: Some(to_name(&new.states, db)),
            });
        }
        for (o, da) in &a.edges {
            if !b.edges.iter().any(|(ob, _)| ob == o) {
                r.rewired.push(Rewire {
                    state: b.name.clone(),
                    outcome: o.clone(),
                    old: Some(to_name(&old.states, da)),
                    new: None,
                });
            }
        }
        if a.skill == b.skill {
            for pb in &b.params {
                let Some(pa) = a.params.iter().find(|q| q.name == pb.name) else {
                    continue;
                };
                if let Some(c) = param_change(&b.name, &pb.name, &pa.units, &pb.units) {
                    r.params.push(c);
                }
            }
        }
    }
    r
}

fn param_change(state: &str, param: &str, a: &[f64], b: &[f64]) -> Option<ParamChange> {
    if a.len() != b.len() {
        return Some(ParamChange {
            state: state.to_string(),
            param: param.to_string(),
            moved: b.len().max(a.len()),
            of: b.len(),
            largest: None,
        });
    }
    let mut moved = 0;
    let mut largest: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        if x.to_bits() != y.to_bits() {
            moved += 1;
            largest = largest.max((x - y).abs());
        }
    }
    (moved > 0).then(|| ParamChange {
        state: state.to_string(),
        param: param.to_string(),
        moved,
        of: b.len(),
        largest: Some(largest),
    })
}

/// At most this many lines per list, unless the whole report is asked for.
const SHOWN: usize = 8;

/// The report as text, one screen for automata of the examples' size: each
/// list is cut at a few entries unless `full`. Empty when nothing differs.
pub fn text(r: &Report, old_label: &str, new_label: &str, full: bool) -> String {
    let mut out = String::new();
    if r.is_empty() {
        return out;
    }
    let _ = writeln!(
        out,
        "{old_label} → {new_label}: {} → {} states{}",
        r.old_states,
        r.new_states,
        if r.same_shape {
            " (the same shape)"
        } else {
            ""
        }
    );
    if let Some(c) = &r.name {
        let _ = writeln!(out, "automaton: {} → {}", c.old, c.new);
    }
    if let Some(c) = &r.start {
        let _ = writeln!(out, "start: {} → {}", c.old, c.new);
    }
    if let Some(c) = &r.exits {
        let _ = writeln!(out, "exits: {} → {}", c.old.join(" | "), c.new.join(" | "));
    }
    if let Some(c) = &r.limit {
        let show = |l: Option<u32>| l.map_or_else(|| "none".to_string(), |l| l.to_string());
        let _ = writeln!(out, "limit: {} → {}", show(c.old), show(c.new));
    }
    if let Some(c) = &r.reward {
        let show = |l: &Option<String>| l.clone().unwrap_or_else(|| "none".to_string());
        let _ = writeln!(out, "reward: {} → {}", show(&c.old), show(&c.new));
    }
    let skills: Vec<String> = r
        .skills
        .iter()
        .map(|c| format!("{} {} → {}", c.skill, c.old, c.new))
        .collect();
    inline_list(&mut out, "states per skill", &skills, full);
    if r.shape_search_gave_up {
        let _ = writeln!(
            out,
            "the search for the same shape ran out of its budget ({SHAPE_BUDGET} steps): states are paired by names and structure only"
        );
    }
    if r.equivalent && !r.same_shape {
        let pairs: Vec<String> = r
            .correspondence
            .iter()
            .map(|c| format!("{} ↔ {}", c.old.join(", "), c.new.join(", ")))
            .collect();
        let _ = writeln!(
            out,
            "equivalent: from the start both run the same skills with the same values and end alike"
        );
        block_list(&mut out, "states that do the same, old ↔ new", &pairs, full);
    } else if r.old_states > 0 && r.removed.len() == r.old_states && r.added.len() == r.new_states {
        let _ = writeln!(
            out,
            "no state corresponds: the two share neither state names nor structure"
        );
    }
    let names = |v: &[StateRef]| v.iter().map(|s| s.name.clone()).collect::<Vec<_>>();
    inline_list(&mut out, "removed", &names(&r.removed), full);
    inline_list(&mut out, "added", &names(&r.added), full);
    let renamed: Vec<String> = r
        .renamed
        .iter()
        .map(|c| format!("{} → {}", c.old, c.new))
        .collect();
    inline_list(&mut out, "renamed", &renamed, full);
    let skills: Vec<String> = r
        .skill_changed
        .iter()
        .map(|c| format!("{}: {} → {}", c.new.name, c.old.skill, c.new.skill))
        .collect();
    block_list(&mut out, "skill changed", &skills, full);
    let rewired: Vec<String> = r
        .rewired
        .iter()
        .map(|w| match (&w.old, &w.new) {
            (Some(a), Some(b)) => format!("{}: {} → {b} (was {a})", w.state, w.outcome),
            (None, Some(b)) => format!("{}: {} → {b} (a new outcome)", w.state, w.outcome),
            (Some(a), None) => format!("{}: {} gone (was → {a})", w.state, w.outcome),
            (None, None) => format!("{}: {}", w.state, w.outcome),
        })
        .collect();
    block_list(&mut out, "rewired", &rewired, full);
    let params: Vec<String> = r
        .params
        .iter()
        .map(|p| match p.largest {
            Some(l) if p.of == 1 => format!("{}: {} moved by {}", p.state, p.param, num(l)),
            Some(l) => format!(
                "{}: {} {} of {} values moved, largest {}",
                p.state,
                p.param,
                p.moved,
                p.of,
                num(l)
            ),
            None => format!("{}: {} now has {} values", p.state, p.param, p.of),
        })
        .collect();
    block_list(&mut out, "parameters", &params, full);
    out
}

/// A number in four significant digits.
fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn more(n: usize) -> String {
    format!("… and {n} more (--full lists every one)")
}

/// `title (n): a, b, c` wrapped at 100 columns, cut at a few lines.
fn inline_list(out: &mut String, title: &str, items: &[String], full: bool) {
    if items.is_empty() {
        return;
    }
    let head = format!("{title} ({}): ", items.len());
    let mut line = head.clone();
    let mut lines = 0;
    for (k, item) in items.iter().enumerate() {
        let piece = if k + 1 < items.len() {
            format!("{item}, ")
        } else {
            item.clone()
        };
        if line.chars().count() + piece.chars().count() > 100 && line.len() > head.len() {
            lines += 1;
            if !full && lines >= 3 {
                let _ = writeln!(out, "{}", line.trim_end());
                let _ = writeln!(out, "    {}", more(items.len() - k));
                return;
            }
            let _ = writeln!(out, "{}", line.trim_end());
            line = "    ".to_string();
        }
        line.push_str(&piece);
    }
    let _ = writeln!(out, "{}", line.trim_end());
}

/// `title (n):` then one indented line per item, cut at a few.
fn block_list(out: &mut String, title: &str, items: &[String], full: bool) {
    if items.is_empty() {
        return;
    }
    let _ = writeln!(out, "{title} ({}):", items.len());
    let shown = if full {
        items.len()
    } else {
        SHOWN.min(items.len())
    };
    for item in &items[..shown] {
        let _ = writeln!(out, "    {item}");
    }
    if shown < items.len() {
        let _ = writeln!(out, "    {}", more(items.len() - shown));
    }
}
