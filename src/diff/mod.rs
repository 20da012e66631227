//! `fsac diff`: a semantic diff of two automata.
//!
//! - `model`: the automaton by names and units, from a checked file; which
//!   automaton of a file (E0700, E0701) and whether two run in one world (E0702);
//! - `matching`: which old state is which new state (names, then structure,
//!   then a search of the whole shape within a step budget);
//! - `equivalence`: whether the two behave the same whatever their layout,
//!   and which states do what;
//! - `report`: what changed (start, states, transitions, parameters, limit,
//!   reward), as text and JSON;
//! - `behaviour`: `--eval N`, both automata on the same fresh worlds;
//! - `textconv`: the no-imports line form for git's textconv.

pub mod behaviour;
pub mod equivalence;
pub mod matching;
pub mod model;
pub mod report;
pub mod textconv;

pub use model::Automaton;
pub use report::Report;

/// The semantic diff of two automata.
pub fn diff(old: &Automaton, new: &Automaton) -> Report {
    let m = matching::match_states(old, new);
    report::report(old, new, &m, equivalence::equivalence(old, new))
}
