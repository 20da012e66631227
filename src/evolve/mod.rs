//! Evolutionary search over automata.

pub mod settings;
