//! Running checked programs: the runtime of a trial, the engine, the trial
//! machine and its drivers, and `Simulation`, the search's `Problem`.
//!
//! The files form a stack; each uses only those above it in this list:
//! `ctrnn` (the paper's recurrent network); `runtime` (a trial's buffers,
//! faults, the evaluation context and the helpers both executors share);
//! `walk` (the reference tree walk, feature `reference`: the tests'
//! oracle); `compile` (the IR as closures, what every command runs); `jit` (feature
//! `jit`: bodies as machine code beside the closures, the only module
//! allowed `unsafe`);
//! `inline` (calls of one-expression functions replaced by their bodies);
//! `bind` (an automaton bound to a program, `PreparedFsa`); `engine`
//! (`Executable` and its entry points: draw a world, run a body, score a
//! reward); `trial` (the trial machine, the only code that steps an
//! automaton, and the scalar driver); `trace` (the observer behind
//! `run --trace`); `forced` (the driver of `run --outcomes`, which replays
//! a counterexample's outcomes); `lockstep` (the driver that runs trials side by side);
//! `monitor` (the observer that runs monitored properties' DFAs on
//! trials); `problem` (`Simulation`). The bridge (`src/bridge`) is one more driver.

mod bind;
mod compile;
pub mod ctrnn;
mod engine;
mod forced;
mod inline;
#[cfg(feature = "jit")]
mod jit;
mod lockstep;
mod monitor;
mod problem;
mod runtime;
mod trace;
mod trial;
#[cfg(feature = "reference")]
mod walk;

pub use bind::{PreparedFsa, RunOptions, MAX_NESTING};
pub use ctrnn::Ctrnn;
pub use engine::{Engine, Executable};
pub use forced::NotDeclared;
#[cfg(feature = "reference")]
pub use inline::inline_calls;
pub use monitor::{MonitorTally, Monitors, Violations};
pub use problem::{Simulation, Usage};
pub use runtime::{
    Fault, Interp, Scratch, Slots, StateParams, MAX_SETTLE_STEPS, MAX_WORLD_ATTEMPTS,
};
pub use trace::{
    world_values, FieldChange, FieldValue, SlotValue, Steps, Trace, TraceStep, Tracer,
};
pub use trial::{run as run_trial, At, DrawnWorld, Observer, Request, Trial, TrialResult};
