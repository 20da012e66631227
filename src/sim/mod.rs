//! The interpreter of IR: world draws, skill bodies, rewards, builtins, the
//! recurrent network, and the search's `Problem` over interpreted programs.
//!
//! Layout: `interp` evaluates IR over flat `f64` buffers; `compile` turns
//! IR into closures with the same meaning (what trials run); `ctrnn` is the
//! paper's recurrent network; `inline` replaces calls of one-expression
//! functions by their bodies; `problem` wraps a program as a `Problem`. The
//! automaton executor that drives them lives in `crate::fsa::exec`.

pub mod compile;
pub mod ctrnn;
pub mod inline;
pub mod interp;
pub mod problem;

// The random streams and the search contract, under the names `sim` and
// `fsa` use for them (`crate::rng`, and `crate::evolve`'s `Problem` types).
pub use crate::evolve as api;
pub use crate::rng;

pub use ctrnn::Ctrnn;
pub use interp::{Fault, Scratch, Slots};
pub use problem::Simulation;
