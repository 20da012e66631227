//! Running checked programs: the runtime of a trial, the compiled executor,
//! the automaton executor, and `Simulation`, the search's `Problem`.
//!
//! Layout: `runtime` holds a trial's buffers, faults and the evaluation
//! context both executors share; `compile` turns the IR into closures (what
//! every command runs); `walk` is the reference tree walk (feature
//! `reference`: the tests' oracle); `inline` replaces calls of
//! one-expression functions by their bodies; `ctrnn` is the paper's
//! recurrent network; `exec` runs automata (`Executable`, `PreparedFsa`,
//! traces); `problem` is `Simulation`.

mod compile;
pub mod ctrnn;
mod exec;
mod inline;
mod lockstep;
mod problem;
mod runtime;
#[cfg(feature = "reference")]
mod walk;

pub use ctrnn::Ctrnn;
pub use exec::{
    DrawnWorld, Executable, FieldChange, FieldValue, PreparedFsa, RunOptions, SlotValue, Trace,
    TraceStep, TrialResult, MAX_NESTING,
};
#[cfg(feature = "reference")]
pub use inline::inline_calls;
pub use problem::{Simulation, Usage};
pub use runtime::{
    Fault, Interp, Scratch, Slots, StateParams, MAX_SETTLE_STEPS, MAX_WORLD_ATTEMPTS,
};
