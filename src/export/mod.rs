//! Writers of automata: DOT, JSON, and others.
pub mod dot;
pub mod plot;
