//! Helpers shared by the test modules: a `Loader` over a directory,
//! diagnostics as text and as codes, and one trial of an automaton.

use fsac::check::ir::Program;
use fsac::check::Checked;
use fsac::diag::render::{render_all, RenderOptions};
use fsac::fsa::Fsa;
use fsac::rng::Rng;
use fsac::sim::{Executable, PreparedFsa, RunOptions, Scratch, Trace, TrialResult};
use fsac::source::{Loader, ProjectError};
use std::path::{Component, Path, PathBuf};

/// Reads files below `root`; names are paths relative to it with `/` separators.
pub struct DirLoader {
    pub root: PathBuf,
}

/// `dir/../x` → `x`, so that a file has one name however it is reached.
pub fn normalise(path: &Path) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in path.components() {
        match c {
            Component::ParentDir => {
                parts.pop();
            }
            Component::Normal(p) => parts.push(p.to_string_lossy().into_owned()),
            _ => {}
        }
    }
    parts.join("/")
}

impl Loader for DirLoader {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let dir = Path::new(relative_to).parent().unwrap_or(Path::new(""));
        let name = normalise(&dir.join(path));
        std::fs::read_to_string(self.root.join(&name))
            .map(|text| (name.clone(), text))
            .map_err(|e| format!("{name}: {e}"))
    }

    /// A `project` line naming a folder under the root is accepted (it
    /// changes nothing here: every path is from the root already).
    fn set_project(&self, from: &str, dir: &str) -> Result<(), ProjectError> {
        let folder = Path::new(from).parent().unwrap_or(Path::new(""));
        let name = normalise(&folder.join(dir));
        if self.root.join(&name).is_dir() {
            Ok(())
        } else {
            Err(ProjectError::Unusable(format!("{name}: not a folder")))
        }
    }
}

/// The loader over `examples/`.
pub fn examples_loader() -> DirLoader {
    DirLoader {
        root: Path::new(env!("CARGO_MANIFEST_DIR")).join("examples"),
    }
}

/// The diagnostics as the terminal shows them, without colour ("(none)" if none).
pub fn rendered(checked: &Checked) -> String {
    if checked.diagnostics.is_empty() {
        return "(none)".into();
    }
    render_all(
        &checked.diagnostics,
        &checked.sources,
        RenderOptions {
            color: false,
            width: 100,
        },
    )
}

/// The diagnostics' codes, in order.
pub fn codes(checked: &Checked) -> Vec<&'static str> {
    checked
        .diagnostics
        .iter()
        .map(|d| d.code.as_str())
        .collect()
}

/// One trial of `fsa` on `program` as users run it (compiled), traced when asked.
pub fn run_trial(
    program: &Program,
    fsa: &Fsa,
    options: RunOptions,
    rng: &mut Rng,
    trace: Option<&mut Trace>,
) -> TrialResult {
    let exe = Executable::new(program.clone());
    PreparedFsa::new(&exe, fsa, options).run_trial(&exe, rng, &mut Scratch::new(), trace)
}

/// The `fsac` binary without colour and with wide lines, so that messages
/// are not wrapped inside the words the tests look for.
pub fn fsac_command() -> std::process::Command {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_fsac"));
    cmd.env("NO_COLOR", "1").env("COLUMNS", "1000");
    cmd
}

/// Runs the `fsac` binary in `dir` without colour.
pub fn fsac_bin(args: &[&str], dir: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_fsac"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("the fsac binary runs")
}

/// Copies the tree `from` to `to` (created).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for entry in std::fs::read_dir(from).expect("read dir") {
        let path = entry.expect("entry").path();
        let target = to.join(path.file_name().expect("name"));
        if path.is_dir() {
            copy_dir(&path, &target);
        } else {
            std::fs::copy(&path, &target).expect("copy");
        }
    }
}

/// The exit status of a finished `fsac` (-1 when killed by a signal).
pub fn code(out: &std::process::Output) -> i32 {
    out.status.code().unwrap_or(-1)
}

pub fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

pub fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The repository's folder.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A temporary copy of `examples/`, so evolved output can `use` the skills beside it.
pub fn examples_copy() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_dir(&root().join("examples"), dir.path());
    dir
}

/// A tool the tests need from outside cargo (the venv's Python, an npm
/// package): `Some` when `probe` finds it; when it does not, `None` with the
/// reason printed, or a failure under `CI_STRICT=1` (set by `.ci/run`, which
/// installs the tools), so CI cannot pass by skipping.
pub fn external_tool<T>(what: &str, probe: impl FnOnce() -> Option<T>) -> Option<T> {
    if let Some(found) = probe() {
        return Some(found);
    }
    let why = format!("{what} not found (`.ci/run` installs it; see .ci/tools-env.sh)");
    assert!(std::env::var_os("CI_STRICT").is_none(), "CI_STRICT: {why}");
    println!("skipped: {why}");
    None
}

/// The Python of the tools' venv (`FSAC_PYTHON`, else `target/ci-tools/venv`)
/// if it imports `module`.
pub fn venv_python(module: &str) -> Option<PathBuf> {
    let python = std::env::var_os("FSAC_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/ci-tools/venv/bin/python"));
    let ok = std::process::Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    ok.then_some(python)
}

/// The npm prefix the tools' packages are installed under (`FSAC_NODE_PREFIX`,
/// else `target/ci-tools/node`), if it holds `package`.
pub fn node_package(package: &str) -> Option<PathBuf> {
    let prefix = std::env::var_os("FSAC_NODE_PREFIX")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/ci-tools/node"));
    prefix
        .join("node_modules")
        .join(package)
        .is_dir()
        .then_some(prefix)
}

/// The smallest search `fsac evolve` accepts, for tests that need a written
/// automaton, not a good one.
pub const TINY_EVOLVE: [&str; 17] = [
    "--generations",
    "1",
    "--set",
    "runs=1",
    "--set",
    "target=0",
    "--set",
    "map_elites=0",
    "--set",
    "population=4",
    "--set",
    "elitism=1",
    "--set",
    "trials=2",
    "--set",
    "initial_states=3",
    "-q",
];

/// A search's run state as its checkpoint text, without wall times (the
/// only thing two runs of one seed may differ in).
pub fn timeless(state: &fsac::evolve::RunState) -> String {
    let mut st = state.clone();
    st.elapsed = 0.0;
    for h in st.history.iter_mut().chain(&mut st.run_history) {
        h.elapsed = 0.0;
    }
    fsac::evolve::save_checkpoint(&st).unwrap()
}
