//! The command line: clap commands; the only place that prints, touches files or exits.
//!
//! Exit codes, for every command: 0 success; 1 fsac ran and found problems
//! (errors in a spec, unformatted files with `fmt --check`, a failed run);
//! 2 fsac could not do its job (unreadable files, bad arguments).

// The CLI is the one layer allowed to print and to touch the file system.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

// First, so that its macros (`outln!`, `out!`) are seen by the commands.
#[macro_use]
mod out;

mod check;
mod data;
mod diff;
mod draw;
mod eval;
mod evolve;
pub mod export;
mod fmt;
mod fs;
mod load;
mod lsp;
mod mpi;
mod replay;
mod seeds;
mod serve;
mod sources;
mod trace;
mod upgrade;
mod verdict;

use clap::{Parser, Subcommand, ValueEnum};
use std::process::ExitCode;

/// Compose robot skills into finite state automata by evolutionary search.
///
/// Write skills, a minimal simulator and a reward in an `.fsa` file; `fsac
/// check` checks it, `fsac evolve` searches for an automaton, `fsac eval`
/// re-tests one.
///
/// Exit codes: 0 success, 1 problems found, 2 could not run.
#[derive(Debug, Parser)]
#[command(name = "fsac", version, propagate_version = true)]
pub struct Cli {
    /// When to colour diagnostics.
    #[arg(long, value_enum, global = true, default_value_t = Color::Auto)]
    color: Color,
    /// The project folder of every spec this command checks: modules and
    /// model data are read only inside it (and the spec's own folder), and a
    /// spec's `project` line must name it (docs/language.md, "Project folder").
    #[arg(long, global = true, value_name = "DIR")]
    project: Option<std::path::PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum Color {
    Auto,
    Always,
    Never,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, Default)]
enum Format {
    /// Human-readable text.
    #[default]
    Text,
    /// JSON: one object per line (diagnostics) or one document (tables, results).
    Json,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check .fsa files: names, types, skills, slots, automata, settings.
    Check(check::CheckArgs),
    /// Print the explanation of a diagnostic code (e.g. `fsac explain E0101`),
    /// or with `settings` the page of `evolve` settings.
    Explain {
        /// The code, as shown in a diagnostic, or `settings`.
        code: String,
    },
    /// Rewrite .fsa files in the canonical style (comments are kept).
    Fmt(fmt::FmtArgs),
    /// Rewrite files of an older format in place: genes into values in
    /// units, and the evolved file's header (format line, source records).
    Upgrade(upgrade::UpgradeArgs),
    /// Evolve an automaton from a spec's `evolve` item and write it as .fsa source.
    Evolve(evolve::EvolveArgs),
    /// Re-test an automaton on fresh random worlds: success rate, endings, transitions.
    Eval(eval::EvalArgs),
    /// Run an automaton on one random world, step by step.
    Run(eval::RunArgs),
    /// Run an automaton with its robot skills on a robot process speaking
    /// JSON-RPC 2.0 on stdin/stdout (docs/bridge.md).
    Serve(serve::ServeArgs),
    /// Export an automaton to a robot runtime: SMACH, BehaviorTree.CPP, SCXML or YASMIN.
    Export(export::ExportArgs),
    /// Draw an automaton as a Graphviz DOT graph (or SVG with --svg).
    Dot(draw::DotArgs),
    /// Chart the fitness and size per generation from `fsac evolve`'s statistics, as SVG.
    Plot(draw::PlotArgs),
    /// Run the language server on stdin and stdout (for editors; docs/editors.md).
    Lsp,
    /// Compare two automata by meaning: states, transitions, parameters, behaviour.
    /// Also git's external diff driver and textconv (docs/vcs.md).
    Diff(diff::DiffArgs),
    /// Write the synthetic data sets the examples use (they say where they are stand-ins).
    Data(data::DataArgs),
}

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse_from(diff::paths_as_positional(std::env::args_os().collect())) {
        Ok(cli) => cli,
        Err(err) => {
            let _ = err.print();
            // clap's own convention: 0 for --help/--version, 2 for usage errors.
            return ExitCode::from(if err.use_stderr() { 2 } else { 0 });
        }
    };
    if let Some(dir) = &cli.project {
        if let Err(e) = fs::set_project_override(dir) {
            eprintln!("error: {e}");
            return ExitCode::from(Status::Failed as u8);
        }
    }
    let color = match cli.color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => {
            std::env::var_os("NO_COLOR").is_none()
                && std::io::IsTerminal::is_terminal(&std::io::stderr())
        }
    };
    let status = match cli.command {
        Command::Check(args) => check::run(args, color),
        Command::Explain { code } if code == "settings" => {
            out!("{}", crate::settings::markdown());
            Status::Ok
        }
        Command::Explain { code } => check::explain(&code),
        Command::Fmt(args) => fmt::run(args, color),
        Command::Upgrade(args) => upgrade::run(args, color),
        Command::Evolve(args) => evolve::run(args, color),
        Command::Eval(args) => eval::eval(args, color),
        Command::Run(args) => eval::run(args, color),
        Command::Serve(args) => serve::run(args, color),
        Command::Export(args) => export::run(args, color),
        Command::Dot(args) => draw::dot(args, color),
        Command::Plot(args) => draw::plot(args),
        Command::Data(args) => data::run(args),
        Command::Diff(args) => diff::run(args, color),
        Command::Lsp => lsp::run(),
    };
    ExitCode::from(status as u8)
}

/// What a command reports back to `main`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Ok = 0,
    Problems = 1,
    Failed = 2,
}

fn render_options(color: bool) -> crate::diag::render::RenderOptions {
    let width = std::env::var("COLUMNS")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(100);
    crate::diag::render::RenderOptions { color, width }
}

/// Where the pages of `docs/errors/` are published, for SARIF rules and the
/// language server's code links: `FSAC_DOCS_URL` (ending in `/`), else the default.
fn help_base() -> String {
    std::env::var("FSAC_DOCS_URL")
        .ok()
        .filter(|u| !u.is_empty())
        .map(|u| if u.ends_with('/') { u } else { format!("{u}/") })
        .unwrap_or_else(|| crate::diag::sarif::DEFAULT_HELP_BASE.to_string())
}
