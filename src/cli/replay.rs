//! `fsac run --replay LOG`: one trial of a `fsac serve --log` step log,
//! shown as `fsac run` shows a trace.

use super::trace::{self, Shown};
use super::Status;
use serde::Deserialize;
use serde_json::Value;
use std::path::Path;

/// The log may be large (every step of every trial), but not unbounded.
const MAX_LOG: u64 = 1 << 30;

/// What the replay reads of a step-log record (`bridge::protocol::Record`):
/// its values as JSON, so that a log holding them in their types (as the
/// bridge's messages do) reads as well as one holding numbers.
#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum Line {
    Start {
        world_types: Vec<(String, String)>,
    },
    Trial {
        trial: u64,
        world: Vec<trace::Field>,
    },
    Step {
        trial: u64,
        #[serde(flatten)]
        step: trace::Step,
    },
    End {
        trial: u64,
        ending: String,
        reward: f64,
        transitions: u32,
        fault: Option<String>,
    },
    Stop {},
}

pub fn replay(path: &Path, trial: u64, detail: bool, json: bool) -> Status {
    let text = match super::fs::read_regular(path, MAX_LOG, "step log") {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return Status::Failed;
        }
    };
    let mut shown = Shown::default();
    let mut types: Vec<(String, String)> = Vec::new();
    let mut found = false;
    let mut fault = None;
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record: Line = match serde_json::from_str(line) {
            Ok(r) => r,
            Err(e) => {
                eprintln!(
                    "error: {}:{}: not a step-log record: {e}",
                    path.display(),
                    n + 1
                );
                return Status::Failed;
            }
        };
        match record {
            Line::Start { world_types } => types = world_types,
            Line::Trial { trial: t, world } if t == trial => {
                found = true;
                shown.world = world;
            }
            Line::Step { trial: t, step } if t == trial => shown.steps.push(step),
            Line::End {
                trial: t,
                ending,
                reward,
                transitions,
                fault: f,
            } if t == trial => {
                found = true;
                shown.ending = ending;
                shown.reward = reward;
                shown.transitions = transitions;
                fault = f;
            }
            _ => {}
        }
    }
    if !found {
        eprintln!("error: `{}` holds no trial {trial}", path.display());
        return Status::Failed;
    }
    if retype(&mut shown, &types) {
        eprintln!(
            "note: `{}` gives values as numbers, and the types of world fields by name only: \
             enum fields and slots show as numbers",
            path.display()
        );
    }
    if json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&shown).unwrap_or_default()
        );
        return Status::Ok;
    }
    // The log's steps carry no parameter values: the automaton's file has them.
    let no_params = |_: &str, _: u32| Vec::new();
    trace::print(&shown, detail.then_some(&no_params));
    if let Some(f) = fault {
        eprintln!("fault: {f}");
    }
    Status::Ok
}

/// Types the values of a log that gives every value as a list of numbers
/// (what `fsac serve` writes today; a log in types gives a scalar bare) by
/// the world's type names: a `bool` field true/false, an `int` whole; a
/// slot or an enum field stays numbers. True when some value stayed numbers
/// for want of its type.
fn retype(shown: &mut Shown, types: &[(String, String)]) -> bool {
    let numbers = |v: &Value| {
        v.as_array()
            .and_then(|xs| xs.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
    };
    let values = shown
        .world
        .iter()
        .map(|f| &f.value)
        .chain(shown.steps.iter().flat_map(|s| {
            s.slots
                .iter()
                .map(|x| &x.value)
                .filter(|v| !v.is_null())
                .chain(s.changed.iter().flat_map(|c| [&c.before, &c.after]))
        }));
    if !values.into_iter().all(|v| numbers(v).is_some()) {
        return false;
    }
    let mut untyped = false;
    let mut retype = |v: &mut Value, ty: Option<&str>| {
        let Some(xs) = numbers(v) else { return };
        let shape = ty.and_then(|t| trace::shape_of_type(t, xs.len()));
        untyped |= shape.is_none();
        *v = crate::bridge::protocol::typed(shape.as_ref(), &xs);
    };
    let type_of = |name: &str| {
        types
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t.as_str())
    };
    for f in &mut shown.world {
        retype(&mut f.value, type_of(&f.name));
    }
    for step in &mut shown.steps {
        for c in &mut step.changed {
            retype(&mut c.before, type_of(&c.name));
            retype(&mut c.after, type_of(&c.name));
        }
        for s in &mut step.slots {
            retype(&mut s.value, None);
        }
    }
    untyped
}
