//! Evolutionary search over automata: genome, operators, selection, the generational loop, checkpoints.
//!
//! The search sees a simulator only through [`Problem`]; it hands out random
//! streams derived from the run seed (see [`search`]) so that a run depends
//! on nothing but its settings. Design choices and measurements are in
//! docs/search.md.

pub mod genome;
pub mod operators;
pub mod problem;
pub mod search;

pub use genome::{Genome, GenomeData, Shape, StateData};
pub use problem::{Ending, Problem, SkillSig, TrialOutcome};
pub use search::{
    evaluate, evolve, linear_scaling, load_checkpoint, save_checkpoint, tag, Evaluation,
    GenerationStats, Individual, RunResult, RunState, Search,
};
