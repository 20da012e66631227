//! `fsac serve`: the runtime bridge on stdio. fsac is the executive; the
//! robot process talks JSON-RPC 2.0 on fsac's stdin and stdout, one message
//! a line (`docs/bridge.md`). This file only connects the library's
//! `bridge::Session` to the process: a reader thread on stdin (so that a
//! wait has a time-out), stdout, Ctrl-C, and the step log file.

use super::eval::simulation_reading;
use super::Status;
use crate::bridge::protocol::Record;
use crate::bridge::{Options, Recv, Session, Transport};
use clap::Args;
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// A .fsa file declaring the automaton to run.
    fsa: PathBuf,
    /// Which automaton, when the file declares several.
    #[arg(long)]
    name: Option<String>,
    /// How many trials to run (the robot resets its world at each `trial/start`).
    #[arg(long, default_value_t = 1)]
    trials: u64,
    /// Seed of fsac's world mirror and of the pure skills' random draws
    /// (trial t as in `fsac eval --seed`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Transition limit (default: the automaton's `limit`, else 30).
    #[arg(long)]
    limit: Option<u32>,
    /// Seconds to wait for the robot's reply to a `skill/run`.
    #[arg(long, default_value_t = 30.0)]
    timeout: f64,
    /// A skill's own time-out, as SKILL=SECONDS (repeatable).
    #[arg(long = "skill-timeout", value_name = "SKILL=SECONDS")]
    skill_timeouts: Vec<String>,
    /// Write the JSON-lines step log here (`fsac run --replay` shows it).
    #[arg(long)]
    log: Option<PathBuf>,
    /// Serve the automaton's pure skills to an executive that sends
    /// `pure/run` requests (the SMACH export) instead of running it.
    #[arg(long)]
    pure: bool,
}

/// The robot on fsac's stdio: lines from a reader thread, so a wait can time out.
struct Stdio {
    lines: Receiver<Result<String, String>>,
    out: std::io::Stdout,
    closed: Option<String>,
}

impl Stdio {
    fn new() -> Stdio {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let stdin = std::io::stdin();
            for line in stdin.lock().lines() {
                let end = line.is_err();
                if tx.send(line.map_err(|e| e.to_string())).is_err() || end {
                    return;
                }
            }
            let _ = tx.send(Err("its end of the pipe closed".into()));
        });
        Stdio {
            lines: rx,
            out: std::io::stdout(),
            closed: None,
        }
    }
}

impl Transport for Stdio {
    fn send(&mut self, line: &str) -> Result<(), String> {
        let mut out = self.out.lock();
        writeln!(out, "{line}")
            .and_then(|()| out.flush())
            .map_err(|e| e.to_string())
    }

    fn recv(&mut self, timeout: Duration) -> Recv {
        if let Some(why) = &self.closed {
            return Recv::Closed(why.clone());
        }
        match self.lines.recv_timeout(timeout) {
            Ok(Ok(line)) => Recv::Line(line),
            Ok(Err(why)) => {
                self.closed = Some(why.clone());
                Recv::Closed(why)
            }
            Err(RecvTimeoutError::Timeout) => Recv::Timeout,
            Err(RecvTimeoutError::Disconnected) => {
                Recv::Closed("its end of the pipe closed".into())
            }
        }
    }
}

fn seconds(s: f64, what: &str) -> Result<Duration, Status> {
    Duration::try_from_secs_f64(s)
        .ok()
        .filter(|d| !d.is_zero())
        .ok_or_else(|| {
            eprintln!("error: {what} must be a positive number of seconds, found {s}");
            Status::Failed
        })
}

pub fn run(args: ServeArgs, color: bool) -> Status {
    match serve(args, color) {
        Ok(s) | Err(s) => s,
    }
}

fn serve(args: ServeArgs, color: bool) -> Result<Status, Status> {
    let timeout = seconds(args.timeout, "--timeout")?;
    let mut skill_timeouts = BTreeMap::new();
    for spec in &args.skill_timeouts {
        let Some((skill, secs)) = spec.split_once('=') else {
            eprintln!("error: --skill-timeout takes SKILL=SECONDS, found `{spec}`");
            return Err(Status::Failed);
        };
        let secs = secs.trim().parse::<f64>().unwrap_or(f64::NAN);
        skill_timeouts.insert(skill.trim().to_string(), seconds(secs, "--skill-timeout")?);
    }
    let (checked, idx, sim, inputs) =
        simulation_reading(&args.fsa, args.name.as_deref(), args.limit, color)?;
    if let Some(log) = &args.log {
        super::load::guard(&[log], &inputs)?;
    }
    for skill in skill_timeouts.keys() {
        if checked.table.find(skill).is_none() {
            eprintln!(
                "error: --skill-timeout names `{skill}`, which is not a skill of the automaton"
            );
            return Err(Status::Failed);
        }
    }
    let fsa = &checked.fsas[idx].fsa;
    if args.pure {
        return Ok(serve_pure(&sim, &checked.table, fsa, args.seed));
    }
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = Arc::clone(&cancel);
        // Ctrl-C cancels the running skill and stops; a second one quits.
        let _ = ctrlc::set_handler(move || {
            if cancel.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }
    let mut log: Vec<u8> = Vec::new();
    let mut record = |r: &Record| {
        if let Ok(line) = serde_json::to_string(r) {
            log.extend_from_slice(line.as_bytes());
            log.push(b'\n');
        }
    };
    let options = Options {
        trials: args.trials,
        seed: args.seed,
        timeout,
        skill_timeouts,
        control_timeout: timeout,
    };
    let summary = Session::new(
        &sim,
        &checked.table,
        Stdio::new(),
        options,
        &cancel,
        &mut record,
    )
    .run(fsa);
    if let Some(path) = &args.log {
        if let Err(e) = super::fs::write_atomic(path, &log) {
            eprintln!("error: cannot write `{}`: {e}", path.display());
            return Err(Status::Failed);
        }
    }
    let total = summary.total.as_secs_f64();
    let own = (summary.total.saturating_sub(summary.waiting)).as_secs_f64();
    eprintln!(
        "served {} trials of `{}`: {} successes, {} steps ({} on the robot), {:.0} steps/s, {:.1}% of the time in fsac",
        summary.trials_run,
        fsa.name,
        summary.successes,
        summary.steps,
        summary.round_trips,
        summary.steps as f64 / total.max(1e-9),
        100.0 * own / total.max(1e-9),
    );
    match summary.stopped {
        Some(why) => {
            eprintln!("error: stopped: {why}");
            Ok(Status::Problems)
        }
        None => Ok(Status::Ok),
    }
}

/// `--pure`: answer one request a line until `shutdown` or the end of stdin.
fn serve_pure(
    sim: &crate::sim::Simulation,
    table: &crate::check::SkillTable,
    fsa: &crate::fsa::Fsa,
    seed: u64,
) -> Status {
    let mut server = crate::bridge::pure::PureServer::new(sim, table, fsa, seed);
    let stdout = std::io::stdout();
    for line in std::io::stdin().lock().lines() {
        let Ok(line) = line else { break };
        let (reply, end) = match server.handle(&line) {
            Ok(r) => (r, false),
            Err(r) => (r, true),
        };
        if let Some(r) = reply {
            let mut out = stdout.lock();
            if writeln!(out, "{r}").and_then(|()| out.flush()).is_err() {
                break;
            }
        }
        if end {
            break;
        }
    }
    Status::Ok
}
