//! A trial as `fsac run` shows it (text with `--trace`, or `--format
//! json`), and as `fsac run --replay` shows a step log's trial: every value
//! in its declared type, through one encoding (the bridge's, which `serve`
//! sends robots), for world fields and slots alike.

use crate::bridge::protocol::{typed_step, typed_world};
pub(super) use crate::bridge::protocol::{Field, Step};
use crate::check::ir::{Leaf, Program, ValueShape};
use crate::sim::Trace;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// A trial with its values typed (an enum by variant name, an `int` whole,
/// a `bool` true/false, an array or record as the list of its leaves). Its
/// JSON is `fsac run --format json`; a step log's trial reads into it.
#[derive(Debug, Default, Serialize, Deserialize)]
pub(super) struct Shown {
    pub world: Vec<Field>,
    pub steps: Vec<Step>,
    pub ending: String,
    pub reward: f64,
    pub transitions: u32,
    pub fault: Option<Value>,
}

impl Shown {
    /// `trace` with each value typed by the shape `program` gives its field or slot.
    pub fn new(trace: &Trace, program: &Program) -> Shown {
        Shown {
            world: typed_world(program, &trace.world),
            steps: trace.steps.iter().map(|s| typed_step(program, s)).collect(),
            ending: trace.ending.clone(),
            reward: trace.reward,
            transitions: trace.transitions,
            fault: trace
                .fault
                .as_ref()
                .and_then(|f| serde_json::to_value(f).ok()),
        }
    }
}

/// The shape a type name of the step log's `world_types` gives (`bool`,
/// `int[3]`), for `width` numbers; `None` for one it cannot say (an enum or
/// a record: the log does not give their variants or members).
pub(super) fn shape_of_type(ty: &str, width: usize) -> Option<ValueShape> {
    let (base, array) = match ty.find('[') {
        Some(at) => (&ty[..at], true),
        None => (ty, false),
    };
    let leaf = match base {
        "real" => Leaf::Real,
        "int" => Leaf::Int,
        "bool" => Leaf::Bool,
        _ => return None,
    };
    Some(ValueShape {
        scalar: !array && width == 1,
        leaves: vec![leaf; width],
    })
}

/// A typed value as the text trace writes it: reals to four decimals, an
/// enum's variant bare, a list in brackets.
pub(super) fn text(v: &Value) -> String {
    match v {
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            format!("{}", (x * 1e4).round() / 1e4)
        }
        Value::String(s) => s.clone(),
        Value::Array(xs) => {
            let parts: Vec<String> = xs.iter().map(text).collect();
            format!("[{}]", parts.join(", "))
        }
        other => other.to_string(),
    }
}

/// A state's parameter values to show (name, value in units), by automaton and state index.
pub(super) type ParamsOf<'a> = &'a dyn Fn(&str, u32) -> Vec<(String, String)>;

/// Prints `trace`; `detail`: with each step's parameters, slots and world changes.
pub(super) fn print(trace: &Shown, detail: Option<ParamsOf>) {
    outln!("world:");
    for f in &trace.world {
        outln!("    {} = {}", f.name, text(&f.value));
    }
    for step in &trace.steps {
        outln!(
            "{:>3}. {:<24} -> {}",
            step.step,
            step.state_name,
            step.outcome
        );
        if let Some(params) = detail {
            for (name, value) in params(&step.automaton, step.state) {
                outln!("       param {name} = {value}");
            }
            for s in &step.slots {
                let value = match &s.value {
                    Value::Null => "(empty)".to_string(),
                    v => text(v),
                };
                outln!("       slot {} = {value}", s.name);
            }
            for c in &step.changed {
                outln!(
                    "       {}: {} -> {}",
                    c.name,
                    text(&c.before),
                    text(&c.after)
                );
            }
        }
    }
    outln!(
        "ended: {} after {} transitions, reward {}",
        trace.ending,
        trace.transitions,
        trace.reward
    );
}
