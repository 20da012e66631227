//! The interpreter of IR: world draws, skill bodies, rewards, builtins, the
//! recurrent network, and the search's `Problem` over interpreted programs.
//!
//! Layout: `interp` evaluates IR over flat `f64` buffers; `ctrnn` is the
//! paper's recurrent network; `problem` wraps a program as a `Problem`. The
//! automaton executor that drives them lives in `crate::fsa::exec`.

pub mod ctrnn;
pub mod interp;
pub mod problem;
mod temp;

// The random stream and the search contract. TEMP until evolve branch lands:
// at merge these become `pub use crate::rng;` and
// `pub use crate::evolve as api;` (or wherever `Problem` lives).
pub use temp::api;
pub use temp::rng;

pub use ctrnn::Ctrnn;
pub use interp::{Fault, Scratch, Slots};
pub use problem::Simulation;
