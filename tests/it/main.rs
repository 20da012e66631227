//! The single integration test binary of fsac, one module per area.
//!
//! Data-driven tests read `tests/data/<kind>/` and keep their snapshots
//! beside the inputs (`tests/data/<kind>/snapshots/`).

mod check;
mod cli;
mod evolve;
mod fmt;
mod reuse;
mod settings;
mod sim;
mod support;
mod syntax;
