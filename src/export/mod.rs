//! Writers of automata: DOT, JSON, and others.
