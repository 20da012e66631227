//! `fsac run --replay LOG`: one trial of a `fsac serve --log` step log,
//! shown as `fsac run` shows a trace.

use super::eval::print_trace;
use super::Status;
use crate::bridge::protocol::Record;
use crate::sim::Trace;
use std::path::Path;

/// The log may be large (every step of every trial), but not unbounded.
const MAX_LOG: u64 = 1 << 30;

pub fn replay(path: &Path, trial: u64, detail: bool, json: bool) -> Status {
    let text = match super::fs::read_regular(path, MAX_LOG, "step log") {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return Status::Failed;
        }
    };
    let mut trace = Trace::default();
    let mut types: Vec<(String, String)> = Vec::new();
    let mut found = false;
    let mut fault = None;
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record: Record = match serde_json::from_str(line) {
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
            Record::Start { world_types, .. } => types = world_types,
            Record::Trial { trial: t, world } if t == trial => {
                found = true;
                trace.world = world;
            }
            Record::Step { trial: t, step, .. } if t == trial => trace.steps.push(step),
            Record::End {
                trial: t,
                ending,
                reward,
                transitions,
                fault: f,
            } if t == trial => {
                found = true;
                trace.ending = ending;
                trace.reward = reward;
                trace.transitions = transitions;
                fault = f;
            }
            _ => {}
        }
    }
    if !found {
        eprintln!("error: `{}` holds no trial {trial}", path.display());
        return Status::Failed;
    }
    if json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&trace).unwrap_or_default()
        );
        return Status::Ok;
    }
    let is_bool = |name: &str, v: &[f64]| {
        (v.len() == 1 && types.iter().any(|(n, t)| n == name && t == "bool"))
            .then(|| (v[0] != 0.0).to_string())
    };
    // The log's steps carry no parameter values: the automaton's file has them.
    let no_params = |_: &str, _: u32| Vec::new();
    print_trace(&trace, &is_bool, detail.then_some(&no_params));
    if let Some(f) = fault {
        eprintln!("fault: {f}");
    }
    Status::Ok
}
