//! Evolutionary search over automata: genome, operators, selection, the
//! generational loop, checkpoints, the run loop around it (re-tests for a
//! target, when to checkpoint, when to stop), and the evaluation of automata
//! over trials.
//!
//! The search sees a simulator only through [`Problem`]; it hands out random
//! streams derived from the run seed (see [`search`]) so that a run depends
//! on nothing but its settings. Design choices and measurements are in
//! docs/search.md.

pub mod alps;
pub mod elites;
pub mod evaluation;
pub mod genome;
pub mod islands;
pub mod operators;
pub mod problem;
pub mod run;
pub mod search;
pub mod stats;

pub use evaluation::{
    evaluate, mean_ci, run_trials, run_trials_from, wilson, Evaluation, ExitCount, MetricSummary,
    Tally, Welford, Z95,
};
pub use genome::{Genome, GenomeData, Pick, Shape, StateData};
pub use problem::{Ending, MetricInfo, Metrics, Problem, TrialOutcome, MAX_METRICS};
pub use run::{evolve, Run, RunConfig};
pub use search::{
    automaton, linear_scaling, load_checkpoint, save_checkpoint, tag, RunResult, RunState, Search,
};
pub use stats::{GenerationStats, Individual, IslandStats};
