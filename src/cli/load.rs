//! Reading and checking a spec for the commands that run it (`evolve`, `eval`, `run`, `dot`).

use super::fs::{read_regular, FsLoader, MAX_MODULE_BYTES};
use super::{render_options, Status};
use crate::check::{Checked, CheckedFsa};
use crate::diag;
use std::path::{Path, PathBuf};

/// Reads a spec as text (a regular file, at most `MAX_MODULE_BYTES`); says
/// why not (and returns the exit status) when it cannot.
pub fn read_source(path: &Path) -> Result<(String, String), Status> {
    let name = path.to_string_lossy().into_owned();
    match read_regular(path, MAX_MODULE_BYTES, "a spec") {
        Ok(text) => Ok((name, text)),
        Err(e) => {
            eprintln!("error: cannot read `{name}`: {e}");
            Err(Status::Failed)
        }
    }
}

/// Sets the worker threads of the whole process (`None`: all cores).
pub fn set_threads(threads: Option<usize>) -> Result<(), Status> {
    let Some(n) = threads else { return Ok(()) };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n.max(1))
        .build_global()
        .map_err(|e| {
            eprintln!("error: cannot start {n} threads: {e}");
            Status::Failed
        })
}

/// Which code runs skill bodies (`--engine`); no result depends on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EngineArg {
    /// Machine code where the host allows it, closures elsewhere.
    Jit,
    /// The closures only.
    Closures,
}

/// Builds the executables of this process with `engine`'s code.
pub fn set_engine(engine: EngineArg) {
    crate::sim::Engine::set_current(match engine {
        EngineArg::Jit => crate::sim::Engine::Jit,
        EngineArg::Closures => crate::sim::Engine::Closures,
    });
}

/// The one-line note of an executable whose machine code was asked for and not built.
pub fn engine_note(exe: &crate::sim::Executable) {
    if let Some(n) = exe.jit_note() {
        eprintln!("note: {n}");
    }
}

/// Reads and checks `path`; prints its diagnostics (warnings too). On errors
/// the status to exit with. Also the canonical paths of every file the check
/// read (the spec, its modules, model data), and the spec's project folder.
pub fn checked_reading(
    path: &Path,
    color: bool,
) -> Result<(Checked, Vec<PathBuf>, PathBuf), Status> {
    checked_reading_tolerating(path, color, &[])
}

/// [`checked_reading`], running despite the errors of `tolerated` codes
/// (`fsac run --outcomes` replays a refuted property's counterexample: that
/// E0474 is why it runs).
pub fn checked_reading_tolerating(
    path: &Path,
    color: bool,
    tolerated: &[diag::Code],
) -> Result<(Checked, Vec<PathBuf>, PathBuf), Status> {
    let (name, text) = read_source(path)?;
    let loader = FsLoader::for_entry(path);
    let res = crate::check::check(&name, &text, &loader);
    let mut read = loader.files_read();
    read.extend(std::fs::canonicalize(path).ok());
    if !res.diagnostics.is_empty() {
        eprintln!(
            "{}\n",
            diag::render::render_all(&res.diagnostics, &res.sources, render_options(color))
        );
    }
    let blocking = res
        .diagnostics
        .iter()
        .any(|d| d.is_error() && !tolerated.contains(&d.code));
    if blocking || res.program.is_none() {
        eprintln!("{name}: cannot run a spec with errors; `fsac check {name}` lists them");
        return Err(Status::Problems);
    }
    Ok((res, read, loader.root()))
}

/// Reads and checks a file that declares an automaton to run; returns the
/// check, the index of that automaton in `Checked::fsas`, and the canonical
/// paths of every file the check read (for [`guard`]).
pub fn checked_fsa_reading(
    path: &Path,
    name: Option<&str>,
    color: bool,
    tolerated: &[diag::Code],
) -> Result<(Checked, usize, Vec<PathBuf>), Status> {
    let (res, read, _) = checked_reading_tolerating(path, color, tolerated)?;
    let item = entry_fsa(&res, name, path)?;
    let idx = res
        .fsas
        .iter()
        .position(|f| std::ptr::eq(f, item))
        .ok_or(Status::Failed)?;
    Ok((res, idx, read))
}

/// [`super::fs::guard_writes`] for a command: on a refusal, the message and status 2.
pub fn guard(outputs: &[&Path], inputs: &[PathBuf]) -> Result<(), Status> {
    super::fs::guard_writes(outputs, inputs).map_err(|e| {
        eprintln!("error: {e}");
        Status::Failed
    })
}

fn entry_fsa<'c>(
    checked: &'c Checked,
    name: Option<&str>,
    path: &Path,
) -> Result<&'c CheckedFsa, Status> {
    let entry = checked.sources.iter().next().map(|(id, _)| id);
    let own: Vec<&CheckedFsa> = checked
        .fsas
        .iter()
        .filter(|f| Some(f.span.source) == entry)
        .collect();
    let pick = match name {
        Some(n) => own.iter().find(|f| f.fsa.name == n).copied(),
        None if own.len() == 1 => Some(own[0]),
        None => None,
    };
    pick.ok_or_else(|| {
        let names: Vec<&str> = own.iter().map(|f| f.fsa.name.as_str()).collect();
        match (name, names.is_empty()) {
            (_, true) => eprintln!("error: `{}` declares no `fsa` item to run", path.display()),
            (Some(n), false) => eprintln!(
                "error: no automaton `{n}` in `{}`; it declares {}",
                path.display(),
                names.join(", ")
            ),
            (None, false) => eprintln!(
                "error: `{}` declares several automata ({}); choose one with --name",
                path.display(),
                names.join(", ")
            ),
        }
        Status::Failed
    })
}
