//! Temporal properties of automata: LTL over finite traces (LTLf).
//!
//! This module owns the meaning of a `property` once its names are resolved
//! (the checker resolves them, `check/props.rs`): the formula over atoms
//! ([`formula`]), its translation, once per formula, to a small minimal DFA
//! over the atoms' valuations ([`dfa`]), and the search of the product of an
//! automaton with that DFA for the shortest trace that violates it
//! ([`product`]). It knows automata only through the model (`fsa`), never
//! syntax, so the checker, the search and the tests all prove the same way.
//!
//! The abstraction: any skill may return any outcome it declares, an
//! automaton used as a skill runs its own states (expanded, not summarised),
//! and the transition limits (the trial's and each nested automaton's own)
//! end every trace, as the trial machine (`sim::trial`) does. A property
//! that holds there holds for every trial that does not fault at run time.

pub mod dfa;
pub mod formula;
pub mod product;

pub use dfa::{Dfa, Monitor, TranslateError};
pub use formula::{Atom, Cmp, Ltl, Property};
pub use product::{prove, Counterexample, Machine, Nested, Step, Verdict};
