//! The single integration test binary of fsac, one module per area.
//!
//! Data-driven tests read `tests/data/<kind>/` and keep their snapshots
//! beside the inputs (`tests/data/<kind>/snapshots/`).

// Tests read data files and the environment, and print what they compare.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

mod alps;
mod arrays;
mod bounds;
mod bridge;
mod check;
mod ci_formats;
mod cli;
mod diff;
mod drivers;
mod elites;
mod evolve;
mod evolve_run;
mod evolved;
mod export_hostile;
mod export_robot;
mod files;
mod fmt;
mod formats;
mod fuzz;
mod ir_bounds;
mod islands;
#[cfg(feature = "jit")]
mod jit;
mod knows;
mod lockstep;
mod lsp;
mod modules;
mod monitor;
mod native;
mod paths;
mod portfolio;
mod props;
mod reuse;
mod robot_py;
mod runs;
mod settings;
mod sim;
mod support;
mod syntax;
mod target;
mod tidy;
mod traces;
mod units;
mod verdict;
mod views;
mod warm;
