//! fsac: compose robot skills into finite state automata by evolutionary search.
//!
//! The pipeline, one way: `.fsa` text is parsed (`syntax`) into a tree with
//! spans and comments; `check` resolves names across files and `std`, checks
//! types, outcomes and slots, and builds the skill table and the IR; `sim`
//! interprets the IR (world draws, skill bodies, rewards); `fsa` runs
//! automata over it; `evolve` searches for automata; `export` writes them out
//! (source, DOT, JSON). Only `cli` prints, touches files, or exits.

pub mod check;
pub mod cli;
pub mod datagen;
pub mod diag;
pub mod evolve;
pub mod evolved;
pub mod export;
pub mod fsa;
pub mod rbf;
pub mod rng;
pub mod settings;
pub mod sim;
pub mod source;
pub mod stdlib;
pub mod syntax;
