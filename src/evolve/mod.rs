//! Evolutionary search over automata.
