//! fsac: compose robot skills into finite state automata by evolutionary search.
//!
//! The pipeline, one way (docs/ARCHITECTURE.md has the layer table, which
//! `tests/it/tidy.rs` enforces): `.fsa` text is parsed (`syntax`) into a
//! tree with spans and comments; `check` resolves names across files and
//! `std`, checks types, outcomes and slots, and builds the skill table and
//! the IR; `sim` runs the IR (compiled once per program) and automata over
//! it; `evolve` searches for automata through its `Problem` contract;
//! `evolved` writes the best back as source; `export` draws them. Only `cli`
//! prints, touches files, or exits.

pub mod bridge;
pub mod check;
pub mod cli;
mod datagen;
pub mod detmath;
pub mod diag;
pub mod diff;
pub mod evolve;
pub mod evolved;
mod export;
pub mod fsa;
pub mod lsp;
pub mod props;
mod rbf;
pub mod rng;
pub mod settings;
pub mod sim;
pub mod source;
pub mod stdlib;
pub mod syntax;

// The API a program embedding fsac needs, in one place.
pub use check::{check, Checked, CheckedEvolve, CheckedFsa, SkillTable};
pub use diag::Diagnostic;
pub use evolve::{Evaluation, Problem, RunResult, Search};
pub use fsa::{Fsa, SkillId, SkillSig};
pub use settings::Settings;
pub use sim::{Executable, Fault, PreparedFsa, RunOptions, Simulation, Trace};
pub use source::{Loader, SourceMap, Span};
