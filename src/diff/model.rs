//! The automaton as the diff sees it: states by name with their skill's
//! name, transitions by outcome name, parameter values in their units.
//!
//! Two files are checked separately, so their skill ids need not agree;
//! everything here is by name. The one place that reads a parameter's values
//! from a state is [`param_values`].

use crate::check::Checked;
use crate::diag::{Code, Diagnostic};
use crate::fsa::{State, Target};
use crate::source::Span;

/// Where a transition leads.
#[derive(Clone, Debug, PartialEq)]
pub enum Dest {
    /// Index into [`Automaton::states`].
    State(usize),
    /// The automaton ends with this exit.
    Exit(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct StateView {
    pub name: String,
    pub skill: String,
    /// One entry per wired outcome of the skill, in the skill's order.
    pub next: Vec<(String, Dest)>,
    /// Each parameter's values in the parameter's units, in declaration order.
    pub params: Vec<(String, Vec<f64>)>,
}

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

/// A parameter's values in its units (`at`: its first value in the state's
/// run of values; ints, bools and choices as numbers, a choice its index).
pub fn param_values(state: &State, at: usize, n: usize) -> Vec<f64> {
    state.values.get(at..at + n).unwrap_or(&[]).to_vec()
}

impl Automaton {
    /// The automaton `checked.fsas[idx]` (a checked file without errors).
    pub fn from_checked(checked: &Checked, idx: usize) -> Automaton {
        let item = &checked.fsas[idx];
        let fsa = &item.fsa;
        let sigs = checked.table.signatures();
        let names: Vec<String> = (0..fsa.states.len())
            .map(|i| crate::fsa::emit::state_name(fsa, i, &sigs))
            .collect();
        let states = fsa
            .states
            .iter()
            .zip(&names)
            .map(|(st, name)| {
                let row = checked.table.skills.get(st.skill.0 as usize);
                let next = st
                    .next
                    .iter()
                    .enumerate()
                    .map(|(k, t)| {
                        let outcome = row
                            .and_then(|r| r.wired.get(k))
                            .cloned()
                            .unwrap_or_else(|| format!("#{k}"));
                        let dest = match *t {
                            Target::State(s) => Dest::State(s as usize),
                            Target::Exit(e) => {
                                Dest::Exit(fsa.exits.get(e as usize).cloned().unwrap_or_default())
                            }
                        };
                        (outcome, dest)
                    })
                    .collect();
                let mut at = 0;
                let params = row
                    .map(|r| {
                        r.params
                            .iter()
                            .map(|p| {
                                let v = param_values(st, at, p.genes);
                                at += p.genes;
                                (p.name.clone(), v)
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                StateView {
                    name: name.clone(),
                    skill: row.map_or_else(|| "?".to_string(), |r| r.name.clone()),
                    next,
                    params,
                }
            })
            .collect();
        let reward = item.reward.and_then(|r| {
            checked
                .program
                .as_ref()
                .and_then(|p| p.rewards.get(r))
                .map(|r| r.name.clone())
        });
        Automaton {
            name: fsa.name.clone(),
            exits: fsa.exits.clone(),
            start: fsa.start as usize,
            states,
            limit: item.limit,
            reward,
        }
    }

    /// The name of a destination, as a transition prints it.
    pub fn dest_name(&self, dest: &Dest) -> String {
        match dest {
            Dest::State(s) => self
                .states
                .get(*s)
                .map_or_else(|| "?".to_string(), |s| s.name.clone()),
            Dest::Exit(e) => format!("exit {e}"),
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
