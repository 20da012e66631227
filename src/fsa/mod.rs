//! Automata: the model, its executor, and conversion to and from the syntax tree.

pub mod exec;
pub mod model;
pub mod stats;

pub use model::{Fsa, SkillId, State, Target};
pub mod emit;
