//! The bridge's wire format: JSON-RPC 2.0 messages, one per line
//! (`docs/bridge.md`), and the encoding of fsac's flat values as JSON.
//!
//! A value of type `real` is a number, `int` a whole number, `bool`
//! `true`/`false`, an enum the name of its variant; an array or a record is
//! the list of its leaves, flattened in layout order (the order of `fsac
//! check --table`), each written as its own type. An empty slot is `null`.

use crate::check::ir::{Leaf, Program, ValueShape};
use crate::sim::{FieldValue, TraceStep};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

/// The protocol version; a client must answer `initialize` with the same.
pub const PROTOCOL: u64 = 1;

/// A request fsac sends: `{"jsonrpc": "2.0", "id": N, "method": M, "params": P}`.
pub fn request(id: u64, method: &str, params: Value) -> String {
    json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}).to_string()
}

/// A notification fsac sends (no reply expected).
pub fn notification(method: &str, params: Value) -> String {
    json!({"jsonrpc": "2.0", "method": method, "params": params}).to_string()
}

/// One line from the robot, classified.
#[derive(Debug, PartialEq)]
pub enum Incoming {
    /// The reply to request `id`: its `result`, or its `error` message.
    Reply {
        id: u64,
        result: Result<Value, String>,
    },
    /// A notification or request from the robot: `stop` (cancel the run), `log`.
    Call { method: String, params: Value },
}

/// Reads one line; `Err` says why it is not a JSON-RPC 2.0 message.
pub fn parse(line: &str) -> Result<Incoming, String> {
    let v: Value = serde_json::from_str(line).map_err(|e| format!("not JSON: {e}"))?;
    let Value::Object(m) = v else {
        return Err("not a JSON object".into());
    };
    if m.get("jsonrpc").and_then(Value::as_str) != Some("2.0") {
        return Err("`jsonrpc` is not \"2.0\"".into());
    }
    if let Some(method) = m.get("method") {
        let method = method.as_str().ok_or("`method` is not a string")?;
        return Ok(Incoming::Call {
            method: method.to_string(),
            params: m.get("params").cloned().unwrap_or(Value::Null),
        });
    }
    let id = m
        .get("id")
        .and_then(Value::as_u64)
        .ok_or("a reply without a numeric `id`")?;
    match (m.get("result"), m.get("error")) {
        (Some(r), None) => Ok(Incoming::Reply {
            id,
            result: Ok(r.clone()),
        }),
        (None, Some(e)) => {
            let msg = e
                .get("message")
                .and_then(Value::as_str)
                .unwrap_or("(no message)");
            Ok(Incoming::Reply {
                id,
                result: Err(msg.to_string()),
            })
        }
        _ => Err("a reply needs exactly one of `result` and `error`".into()),
    }
}

/// The JSON form of `values`, a value of shape `shape`: a scalar as its
/// leaf, an array or a record as the list of its leaves.
pub fn encode(shape: &ValueShape, values: &[f64]) -> Value {
    match (shape.scalar, shape.leaves.first(), values) {
        (true, Some(leaf), [x]) => encode_leaf(leaf, *x),
        _ => Value::Array(
            shape
                .leaves
                .iter()
                .zip(values)
                .map(|(leaf, x)| encode_leaf(leaf, *x))
                .collect(),
        ),
    }
}

/// One `f64` as its type writes it: an `int` whole, a `bool` true/false, an
/// enum by name (a value the type cannot hold stays a number).
fn encode_leaf(leaf: &Leaf, x: f64) -> Value {
    let num = |x: f64| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
    match leaf {
        Leaf::Real => num(x),
        Leaf::Int if x.fract() == 0.0 && x.abs() <= MAX_EXACT => Value::from(x as i64),
        Leaf::Int => num(x),
        Leaf::Bool => Value::Bool(x != 0.0),
        Leaf::Enum(e) => {
            variant(x, &e.variants).map_or_else(|| num(x), |n| Value::from(n.as_str()))
        }
    }
}

/// Ints are exact in an `f64` up to 2^53.
const MAX_EXACT: f64 = 9_007_199_254_740_992.0;

fn variant(x: f64, variants: &[String]) -> Option<&String> {
    (x.fract() == 0.0 && x >= 0.0)
        .then(|| variants.get(x as usize))
        .flatten()
}

/// The flat values of a JSON value of shape `shape`, each leaf checked
/// against its type; `Err` says what was expected (and, in a list, where).
pub fn decode(shape: &ValueShape, v: &Value) -> Result<Vec<f64>, String> {
    if let (true, [leaf]) = (shape.scalar, &shape.leaves[..]) {
        return decode_leaf(leaf, v).map(|x| vec![x]);
    }
    let n = shape.leaves.len();
    let xs = v
        .as_array()
        .filter(|xs| xs.len() == n)
        .ok_or_else(|| format!("expected a list of {n} values"))?;
    shape
        .leaves
        .iter()
        .zip(xs)
        .enumerate()
        .map(|(i, (leaf, x))| decode_leaf(leaf, x).map_err(|e| format!("element {i}: {e}")))
        .collect()
}

fn decode_leaf(leaf: &Leaf, v: &Value) -> Result<f64, String> {
    let finite = v.as_f64().filter(|f| f.is_finite());
    match leaf {
        Leaf::Real => finite.ok_or_else(|| "expected a finite number".into()),
        Leaf::Int => finite
            .filter(|x| x.fract() == 0.0 && x.abs() <= MAX_EXACT)
            .ok_or_else(|| "expected a whole number".into()),
        Leaf::Bool => v
            .as_bool()
            .map(|b| f64::from(u8::from(b)))
            .ok_or_else(|| "expected true or false".into()),
        Leaf::Enum(e) => v
            .as_str()
            .and_then(|name| e.variants.iter().position(|n| n == name))
            .map(|i| i as f64)
            .ok_or_else(|| {
                let names: Vec<String> = e.variants.iter().map(|n| format!("`{n}`")).collect();
                format!("expected the name of a `{}`: {}", e.name, names.join(", "))
            }),
    }
}

/// A JSON value for a message: at most about 200 characters of it.
pub fn shown(v: &Value) -> String {
    let text = v.to_string();
    match text.char_indices().nth(200) {
        Some((at, _)) => format!("{}…", &text[..at]),
        None => text,
    }
}

/// The world's fields by leaf name (`robot.x`), as `trial/start` sends them.
pub fn world_json(
    program: &crate::check::ir::Program,
    world: &[f64],
) -> serde_json::Map<String, Value> {
    program
        .world
        .layout
        .iter()
        .map(|f| {
            let (o, w) = (f.offset as usize, f.width as usize);
            (
                f.name.clone(),
                encode(&f.shape, world.get(o..o + w).unwrap_or(&[])),
            )
        })
        .collect()
}

/// One record of the step log (`fsac serve --log`), one JSON object a line;
/// `fsac run --replay` shows a trial of it as a trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Record {
    /// The session: what runs, and the world's field types (for showing values).
    Start {
        protocol: u64,
        automaton: String,
        trials: u64,
        seed: u64,
        world_types: Vec<(String, String)>,
    },
    /// A trial begins: fsac's mirror of the world after the robot's report.
    Trial { trial: u64, world: Vec<Field> },
    /// One skill execution.
    Step {
        trial: u64,
        /// Whether the robot ran it (else fsac did).
        robot: bool,
        /// The parameter values sent, in units (robot skills only).
        params: Value,
        /// Wall time of the step in milliseconds (the round trip for robot skills).
        ms: f64,
        #[serde(flatten)]
        step: Step,
    },
    /// A trial ends.
    End {
        trial: u64,
        ending: String,
        reward: f64,
        transitions: u32,
        fault: Option<String>,
    },
    /// The session ends: why, when not after every trial.
    Stop {
        reason: Option<String>,
        trials_run: u64,
        successes: u64,
    },
}

/// A world field or a slot with its value in its type ([`typed`]), as the
/// step log and `fsac run` write them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Field {
    pub name: String,
    /// `null` for an empty slot.
    pub value: Value,
}

/// A world field a step changed, before and after, in its type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Change {
    pub name: String,
    pub before: Value,
    pub after: Value,
}

/// One skill execution (`sim::TraceStep`) with its values in their types.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    pub step: u32,
    pub automaton: String,
    pub state: u32,
    pub state_name: String,
    pub skill: String,
    pub outcome: String,
    pub slots: Vec<Field>,
    pub changed: Vec<Change>,
}

/// `values` in the type `shape` gives, when its width matches; else (no
/// shape, another width) as reals.
pub fn typed(shape: Option<&ValueShape>, values: &[f64]) -> Value {
    match shape {
        Some(s) if s.leaves.len() == values.len() => encode(s, values),
        _ if values.len() == 1 => encode(&ValueShape::real(), values),
        _ => encode(&ValueShape::reals(values.len()), values),
    }
}

/// The world's fields, each in its type.
pub fn typed_world(program: &Program, fields: &[FieldValue]) -> Vec<Field> {
    fields
        .iter()
        .map(|f| Field {
            name: f.name.clone(),
            value: typed(field_shape(program, &f.name), &f.value),
        })
        .collect()
}

/// A trace's step with every value in its type.
pub fn typed_step(program: &Program, s: &TraceStep) -> Step {
    let slot = |name: &str| {
        program
            .slots
            .iter()
            .find(|x| x.name == name)
            .map(|x| &x.shape)
    };
    Step {
        step: s.step,
        automaton: s.automaton.clone(),
        state: s.state,
        state_name: s.state_name.clone(),
        skill: s.skill.clone(),
        outcome: s.outcome.clone(),
        slots: s
            .slots
            .iter()
            .map(|x| Field {
                name: x.name.clone(),
                value: x
                    .value
                    .as_deref()
                    .map_or(Value::Null, |v| typed(slot(&x.name), v)),
            })
            .collect(),
        changed: s
            .changed
            .iter()
            .map(|c| Change {
                name: c.name.clone(),
                before: typed(field_shape(program, &c.name), &c.before),
                after: typed(field_shape(program, &c.name), &c.after),
            })
            .collect(),
    }
}

fn field_shape<'p>(program: &'p Program, name: &str) -> Option<&'p ValueShape> {
    program
        .world
        .layout
        .iter()
        .find(|f| f.name == name)
        .map(|f| &f.shape)
}
