//! The front end's syntax layer: parsing `.fsa` text to a tree, printing and formatting it.

pub mod ast;
