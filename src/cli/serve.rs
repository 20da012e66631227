//! `fsac serve`: the runtime bridge on stdio. fsac is the executive; the
//! robot process talks JSON-RPC 2.0 on fsac's stdin and stdout, one message
//! a line (`docs/bridge.md`). This file only connects the library's
//! `bridge::Session` to the process: a reader thread on stdin (so that a
//! wait has a time-out; its queue is bounded, so a robot that floods fsac
//! waits for it), stdout, Ctrl-C, SIGTERM and SIGHUP, and the step log
//! file, written as the session runs.

use super::eval::simulation_reading;
use super::Status;
use crate::bridge::protocol::Record;
use crate::bridge::wire::{LineReader, ReadLine};
use crate::bridge::{Options, Recv, Session, Transport};
use clap::Args;
use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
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

/// Lines read ahead of the session: a robot that sends faster than fsac
/// handles its lines (a flood of `log` notifications) blocks on its pipe
/// instead of filling fsac's memory.
const QUEUE: usize = 8;

/// The robot on fsac's stdio: lines from a reader thread, so a wait can time out.
struct Stdio {
    lines: Receiver<ReadLine>,
    out: std::io::Stdout,
    closed: Option<String>,
}

impl Stdio {
    fn new() -> Stdio {
        let (tx, rx) = mpsc::sync_channel(QUEUE);
        std::thread::spawn(move || {
            let stdin = std::io::stdin();
            let mut lines = LineReader::new(stdin.lock());
            loop {
                let line = lines.next_line();
                let end = matches!(line, ReadLine::End | ReadLine::Failed(_));
                if tx.send(line).is_err() || end {
                    return;
                }
            }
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
        let why = match self.lines.recv_timeout(timeout) {
            Ok(ReadLine::Line(line)) => return Recv::Line(line),
            Ok(ReadLine::Bad(why)) => return Recv::Malformed(why),
            Err(RecvTimeoutError::Timeout) => return Recv::Timeout,
            Ok(ReadLine::Failed(why)) => why,
            Ok(ReadLine::End) | Err(RecvTimeoutError::Disconnected) => {
                "its end of the pipe closed".to_string()
            }
        };
        self.closed = Some(why.clone());
        Recv::Closed(why)
    }
}

/// The step log, written as the session runs: a record a line, flushed at
/// the start, at the end of each trial and at the stop, so that a run that
/// is killed keeps every trial it finished, in memory that does not grow.
struct StepLog {
    out: BufWriter<std::fs::File>,
    /// The first write that failed: the session is cancelled, then it is reported.
    failed: Option<std::io::Error>,
}

impl StepLog {
    fn create(path: &Path) -> std::io::Result<StepLog> {
        Ok(StepLog {
            out: BufWriter::new(std::fs::File::create(path)?),
            failed: None,
        })
    }

    /// Writes `record`; false once a write has failed.
    fn write(&mut self, record: &Record) -> bool {
        if self.failed.is_some() {
            return false;
        }
        let Ok(line) = serde_json::to_string(record) else {
            return true;
        };
        let flush = !matches!(record, Record::Step { .. } | Record::Trial { .. });
        let res =
            writeln!(self.out, "{line}").and_then(
                |()| {
                    if flush {
                        self.out.flush()
                    } else {
                        Ok(())
                    }
                },
            );
        match res {
            Ok(()) => true,
            Err(e) => {
                self.failed = Some(e);
                false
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
        simulation_reading(&args.fsa, args.name.as_deref(), args.limit, color, &[])?;
    // On stderr: stdout is the robot's protocol.
    super::sources::warn_stale(&args.fsa, &checked);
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
    let log = match &args.log {
        None => None,
        Some(path) => match StepLog::create(path) {
            Ok(l) => Some(Arc::new(Mutex::new(l))),
            Err(e) => {
                eprintln!("error: cannot write `{}`: {e}", path.display());
                return Err(Status::Failed);
            }
        },
    };
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = Arc::clone(&cancel);
        let log = log.clone();
        // Ctrl-C, SIGTERM and SIGHUP (ctrlc's `termination` feature) cancel
        // the running skill and stop, so the log gets its `stop` record; a
        // second one quits at once, after flushing what the log holds.
        let _ = ctrlc::set_handler(move || {
            if cancel.swap(true, Ordering::SeqCst) {
                if let Some(Ok(mut l)) = log.as_ref().map(|l| l.try_lock()) {
                    let _ = l.out.flush();
                }
                std::process::exit(130);
            }
        });
    }
    let mut record = |r: &Record| {
        let Some(log) = &log else { return };
        let ok = match log.lock() {
            Ok(mut l) => l.write(r),
            Err(_) => false,
        };
        if !ok {
            cancel.store(true, Ordering::SeqCst);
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
    if let (Some(path), Some(log)) = (&args.log, &log) {
        let failed = match log.lock() {
            Ok(mut l) => l.failed.take().or_else(|| l.out.flush().err()),
            Err(_) => Some(std::io::Error::other("the log's writer panicked")),
        };
        if let Some(e) = failed {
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
    let stdin = std::io::stdin();
    let mut lines = LineReader::new(stdin.lock());
    loop {
        let (reply, end) = match lines.next_line() {
            ReadLine::Line(line) => match server.handle(&line) {
                Ok(r) => (r, false),
                Err(r) => (r, true),
            },
            // The line is dropped; the next one is read as usual.
            ReadLine::Bad(why) => (Some(crate::bridge::pure::error_reply(&why)), false),
            ReadLine::End | ReadLine::Failed(_) => break,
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
