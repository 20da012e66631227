//! The bridge's wire format: JSON-RPC 2.0 messages, one per line
//! (`docs/bridge.md`), and the encoding of fsac's flat values as JSON.
//!
//! A value of type `real` or `int` is a number, `bool` is `true`/`false`,
//! `real[N]` is an array of N numbers, and a record is the array of its
//! flattened numbers (the order of `fsac check --table`'s layout). An empty
//! slot is `null`.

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

/// The JSON form of `values`, a value of type `ty` (as the IR writes it).
pub fn encode(ty: &str, values: &[f64]) -> Value {
    let num = |x: f64| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
    match (ty, values) {
        ("bool", [x]) => Value::Bool(*x != 0.0),
        ("real" | "int", [x]) => num(*x),
        _ => Value::Array(values.iter().map(|x| num(*x)).collect()),
    }
}

/// The flat values of a JSON value of type `ty` and width `width`; `Err`
/// says what was expected.
pub fn decode(ty: &str, width: usize, v: &Value) -> Result<Vec<f64>, String> {
    let finite = |x: &Value| x.as_f64().filter(|f| f.is_finite());
    match ty {
        "bool" => v
            .as_bool()
            .map(|b| vec![if b { 1.0 } else { 0.0 }])
            .ok_or_else(|| "expected true or false".into()),
        "real" => finite(v)
            .map(|x| vec![x])
            .ok_or_else(|| "expected a finite number".into()),
        "int" => finite(v)
            .filter(|x| x.fract() == 0.0 && x.abs() <= 9_007_199_254_740_992.0)
            .map(|x| vec![x])
            .ok_or_else(|| "expected a whole number".into()),
        _ => {
            let xs = v
                .as_array()
                .ok_or_else(|| format!("expected an array of {width} numbers"))?;
            let out: Vec<f64> = xs.iter().filter_map(finite).collect();
            if xs.len() != width || out.len() != width {
                return Err(format!("expected an array of {width} finite numbers"));
            }
            Ok(out)
        }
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
                encode(&f.ty, world.get(o..o + w).unwrap_or(&[])),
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
    Trial {
        trial: u64,
        world: Vec<crate::sim::FieldValue>,
    },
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
        step: crate::sim::TraceStep,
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
