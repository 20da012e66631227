//! Automata: the model, its executor, and conversion to and from the syntax tree.

pub mod model;

pub use model::{Fsa, SkillId, State, Target};
pub mod emit;
