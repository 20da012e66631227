//! The single integration test binary; each phase adds its module here.
//!
//! Data-driven tests read `tests/data/<kind>/` and keep their snapshots
//! beside the inputs (`tests/data/<kind>/snapshots/`).

mod fmt;
mod syntax;
