//! The automaton as the diff sees it: the automaton's view (`fsa::view`:
//! states by name with their skill's name, transitions by outcome name,
//! parameter values in their units) with its limit and reward; which
//! automaton of a file (E0700, E0701), and whether two run in one world (E0702).
//!
//! Two files are checked separately, so their skill ids need not agree;
//! everything here is by name.

use crate::check::Checked;
use crate::diag::{Code, Diagnostic};
use crate::fsa::view::{StateView, View};
use crate::source::Span;

#[derive(Clone, Debug, PartialEq)]
pub struct Automaton {
    pub name: String,
    pub exits: Vec<String>,
    /// Index into `states`.
    pub start: usize,
    pub states: Vec<StateView>,
    pub limit: Option<u32>,
    pub reward: Option<String>,
}

impl Automaton {
    /// The automaton `checked.fsas[idx]` (a checked file without errors).
    pub fn from_checked(checked: &Checked, idx: usize) -> Automaton {
        let item = &checked.fsas[idx];
        let View {
            name,
            exits,
            start,
            states,
        } = View::new(&item.fsa, &checked.table.signatures());
        let reward = item.reward.and_then(|r| {
            checked
                .program
                .as_ref()
                .and_then(|p| p.rewards.get(r))
                .map(|r| r.name.clone())
        });
        Automaton {
            name,
            exits,
            start,
            states,
            limit: item.limit,
            reward,
        }
    }
}

/// The automaton a diff compares in a checked file: the one `fsa` item of
/// the entry file, or the one named `name`. A file without one (a spec, a
/// file of skills) is not an automaton: E0700; several and no name: E0701.
pub fn pick(checked: &Checked, name: Option<&str>) -> Result<usize, Diagnostic> {
    let entry = checked.sources.iter().next().map(|(id, _)| id);
    let own: Vec<usize> = (0..checked.fsas.len())
        .filter(|&i| Some(checked.fsas[i].span.source) == entry)
        .collect();
    let file_start = Span::new(entry.unwrap_or_default(), 0, 0);
    let file_name = entry
        .and_then(|e| checked.sources.try_get(e))
        .map_or("", |s| s.name.as_str());
    match name {
        Some(n) => own
            .iter()
            .copied()
            .find(|&i| checked.fsas[i].fsa.name == n)
            .ok_or_else(|| {
                let names: Vec<&str> = own
                    .iter()
                    .map(|&i| checked.fsas[i].fsa.name.as_str())
                    .collect();
                Diagnostic::new(
                    Code::DiffNotAnAutomaton,
                    format!("`{file_name}` declares no automaton `{n}`"),
                )
                .at(file_start, "in this file")
                .with_help(if names.is_empty() {
                    "`fsac diff` compares two files that each declare an `fsa` item".to_string()
                } else {
                    format!("it declares {}", names.join(", "))
                })
            }),
        None if own.len() == 1 => Ok(own[0]),
        None if own.is_empty() => Err(Diagnostic::new(
            Code::DiffNotAnAutomaton,
            format!("`{file_name}` declares no `fsa` item to compare"),
        )
        .at(file_start, "this file has no automaton")
        .with_help(
            "`fsac diff` compares automata (hand-written or from `fsac evolve`); `git diff` compares other files",
        )),
        None => {
            let mut d = Diagnostic::new(
                Code::DiffSeveralAutomata,
                format!("`{file_name}` declares {} automata", own.len()),
            )
            .with_help("choose the one to compare with `--name NAME`");
            for (k, &i) in own.iter().enumerate() {
                let f = &checked.fsas[i];
                let span = head(f.span, 4 + f.fsa.name.len());
                let label = format!("automaton `{}`", f.fsa.name);
                d = if k == 0 {
                    d.at(span, label)
                } else {
                    d.with_label(span, label)
                };
            }
            Err(d)
        }
    }
}

/// The first `n` bytes of an item's span (`fsa NAME`, `world NAME`): the
/// label points at the head, not the whole item.
fn head(span: Span, n: usize) -> Span {
    Span::new(
        span.source,
        span.start as usize,
        (span.start as usize + n).min(span.end as usize),
    )
}

/// The world a checked file runs in: its name and its declaration's text.
fn world(checked: &Checked) -> Option<(String, String, Span)> {
    let program = checked.program.as_ref()?;
    let w = &program.world;
    let text = checked
        .sources
        .try_get(w.span.source)
        .and_then(|s| s.text.get(w.span.range()))
        .unwrap_or("")
        .to_string();
    Some((w.name.clone(), text, w.span))
}

/// Two automata can be compared by running them only in the same world:
/// the same name and the same declaration. E0702 (on the new file) if not.
pub fn same_world(old: &Checked, new: &Checked) -> Result<(), Diagnostic> {
    let (Some(a), Some(b)) = (world(old), world(new)) else {
        return Ok(());
    };
    if a.0 == b.0 && a.1 == b.1 {
        return Ok(());
    }
    let what = if a.0 == b.0 {
        format!(
            "the world `{}` is declared differently in the two files",
            b.0
        )
    } else {
        format!(
            "the automata run in different worlds (`{}` and `{}`)",
            a.0, b.0
        )
    };
    let mut d = Diagnostic::new(Code::DiffDifferentWorlds, what)
        .with_help("compare two automata of the same spec: evolved from it, or written for it");
    if !b.2.is_detached() {
        d = d.at(head(b.2, 6 + b.0.len()), "the new automaton's world");
    }
    let old_file = old
        .sources
        .try_get(a.2.source)
        .map_or(String::new(), |s| s.name.clone());
    Err(d.with_note(format!(
        "the old automaton's world `{}` is declared in `{old_file}`",
        a.0
    )))
}
