//! The properties fsac is fuzzed for (issues 13 and 23), shared by the
//! cargo-fuzz targets (`fuzz_targets/`) and the uninstrumented loop
//! (`src/bin/fuzzloop.rs`). Each returns `Err(what)` on a violated property;
//! a panic inside fsac is a finding in its own right (the targets let it
//! through, the loop catches it). See docs/fuzzing.md.

// The loader reads the seed tree (examples/, tests/data/) once, from disk:
// fuzzing is a tool beside the crate, not a library layer.
#![allow(clippy::disallowed_methods)]

use fsac::check::Checked;
use fsac::diag::render::{render_all, to_json, RenderOptions};
use fsac::rng::Rng;
use fsac::sim::{Engine, Executable, PreparedFsa, RunOptions, Scratch, Simulation, Trace};
use fsac::source::{Loader, SourceId};
use fsac::syntax;
use rand::{RngCore as _, SeedableRng};
use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};
use std::sync::OnceLock;

pub mod bridge_exchange;
pub mod bridge_line;
pub mod diff;
pub mod export;
pub mod lsp_edits;
pub mod lsp_frames;
pub mod targets;

/// The name the fuzzed text is checked under: the root of the virtual tree,
/// beside `pr2/`, `explore.fsa`, `data/…`, so the examples' `use` items resolve.
pub const ENTRY: &str = "input.fsa";

/// The transition limit of one fuzzed trial (below the automaton's own `limit`).
pub const TRIAL_LIMIT: u32 = 50;

/// Programs whose world plus slots are wider than this many `f64` are not run
/// (the checker's own size bound is being added; until then a `real[60000]`
/// world is legal and each trial copies it): recorded as skipped.
pub const MAX_RUN_WIDTH: u64 = 1 << 16;

/// The repository root (the parent of this package).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// Every file with one of `exts` below `dir`, sorted (none if it does not exist).
pub fn files_below(dir: &Path, exts: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| exts.iter().any(|e| x == *e)) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The seed inputs: every `.fsa` of examples/, stdlib/ and tests/data/.
pub fn seed_files() -> Vec<PathBuf> {
    let root = repo_root();
    ["examples", "stdlib", "tests/data"]
        .iter()
        .flat_map(|d| files_below(&root.join(d), &["fsa"]))
        .collect()
}

/// `dir/../x` → `x` (the same normalisation as the tests' loaders).
fn normalise(path: &Path) -> String {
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

/// An in-memory file tree: examples/ at the root (`pr2/world.fsa`,
/// `data/reachability.csv`, …), read once. `std` modules are embedded in
/// fsac and need no loader.
pub struct MemLoader(BTreeMap<String, String>);

impl MemLoader {
    pub fn examples() -> MemLoader {
        let root = repo_root().join("examples");
        let mut map = BTreeMap::new();
        for p in files_below(&root, &["fsa", "csv"]) {
            if let (Ok(rel), Ok(text)) = (p.strip_prefix(&root), std::fs::read_to_string(&p)) {
                map.insert(normalise(rel), text);
            }
        }
        MemLoader(map)
    }
}

impl Loader for MemLoader {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let dir = Path::new(relative_to).parent().unwrap_or(Path::new(""));
        let name = normalise(&dir.join(path));
        self.0
            .get(&name)
            .map(|t| (name.clone(), t.clone()))
            .ok_or_else(|| format!("{name}: no such file"))
    }
}

/// The one loader of this process.
pub fn loader() -> &'static MemLoader {
    static L: OnceLock<MemLoader> = OnceLock::new();
    L.get_or_init(MemLoader::examples)
}

/// The checker on `text` as the entry file.
pub fn check_text(text: &str) -> Checked {
    fsac::check(ENTRY, text, loader())
}

/// `parse_format`: a text that parses formats to one that parses cleanly to
/// the same tree (span-free `syntax::dump`) with the same comments, and
/// formatting that again changes nothing. Returns whether it parsed.
pub fn parse_format(text: &str) -> Result<bool, String> {
    let before = syntax::parse(SourceId(0), text);
    if !before.diagnostics.is_empty() {
        return Ok(false);
    }
    let once = syntax::format(&before.file, &before.trivia, text);
    let after = syntax::parse(SourceId(0), &once);
    if !after.diagnostics.is_empty() {
        return Err(format!(
            "the formatted text does not parse: {:?}\n--- formatted ---\n{once}",
            after
                .diagnostics
                .iter()
                .map(|d| &d.message)
                .collect::<Vec<_>>()
        ));
    }
    let (d0, d1) = (syntax::dump(&before.file), syntax::dump(&after.file));
    if d0 != d1 {
        return Err(format!(
            "formatting changed the tree\n--- before ---\n{d0}--- after ---\n{d1}--- formatted ---\n{once}"
        ));
    }
    let comments = |p: &syntax::Parsed| -> Vec<String> {
        p.trivia.comments.iter().map(|c| c.text.clone()).collect()
    };
    if comments(&before) != comments(&after) {
        return Err(format!(
            "formatting changed the comments: {:?} -> {:?}",
            comments(&before),
            comments(&after)
        ));
    }
    let twice = syntax::format(&after.file, &after.trivia, &once);
    if twice != once {
        return Err(format!(
            "formatting is not idempotent\n--- once ---\n{once}--- twice ---\n{twice}"
        ));
    }
    Ok(true)
}

/// `check`: every label of every diagnostic names a source of the map and
/// lies inside its text, on char boundaries; rendering (terminal and JSON)
/// does not panic, and the uncoloured terminal text has no control
/// characters but line feeds. Returns the checker's result for the next properties.
pub fn check_spans(text: &str) -> Result<Checked, String> {
    let checked = check_text(text);
    for d in &checked.diagnostics {
        for l in &d.labels {
            let Some(src) = checked.sources.try_get(l.span.source) else {
                return Err(format!(
                    "{} {:?}: label {:?} names source {} of {}",
                    d.code.as_str(),
                    d.message,
                    l.message,
                    l.span.source.0,
                    checked.sources.len()
                ));
            };
            let (s, e) = (l.span.start as usize, l.span.end as usize);
            if s > e || e > src.text.len() {
                return Err(format!(
                    "{} {:?}: label {:?} spans {s}..{e} in {} of {} bytes",
                    d.code.as_str(),
                    d.message,
                    l.message,
                    src.name,
                    src.text.len()
                ));
            }
            if !src.text.is_char_boundary(s) || !src.text.is_char_boundary(e) {
                return Err(format!(
                    "{} {:?}: label {:?} spans {s}..{e} in {}, not on char boundaries",
                    d.code.as_str(),
                    d.message,
                    l.message,
                    src.name
                ));
            }
        }
    }
    let options = RenderOptions {
        color: false,
        width: 100,
    };
    let rendered = render_all(&checked.diagnostics, &checked.sources, options);
    // Without colour the terminal text is plain: a control character from
    // the source (ESC, a lone CR, BEL) would act on the user's terminal
    // (a tab only moves the cursor on).
    if let Some(c) = rendered
        .chars()
        .find(|&c| c.is_control() && c != '\n' && c != '\t')
    {
        return Err(format!(
            "rendered diagnostics contain the control character {c:?}\n--- rendered ---\n{}",
            rendered.escape_debug()
        ));
    }
    for d in &checked.diagnostics {
        let json = to_json(d, &checked.sources);
        serde_json::to_string(&json).map_err(|e| format!("JSON diagnostic: {e}"))?;
    }
    Ok(checked)
}

/// What one program's trials did, for the loop's statistics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ran {
    /// Errors, or no program.
    NotRun,
    /// World plus slots wider than `MAX_RUN_WIDTH`.
    TooWide,
    /// This many automata ran one trial each.
    Trials(usize),
}

/// Sum of the world's and the slots' widths, in `f64`.
pub fn run_width(checked: &Checked) -> u64 {
    checked.program.as_ref().map_or(0, |p| {
        u64::from(p.world.width) + p.slots.iter().map(|s| u64::from(s.width)).sum::<u64>()
    })
}

/// `run_trial`: a program that checks without errors compiles, and one trial
/// of each of its automata (seed 1, at most `TRIAL_LIMIT` transitions) runs
/// without panicking, traced and untraced alike, and machine code, closures
/// and the tree walk give it the same result and leave the stream at the
/// same place; each `evolve` item builds
/// its simulation. A fault is an ordinary outcome, not a finding.
pub fn run_trials(checked: &Checked) -> Ran {
    let Some(program) = checked.program.as_ref() else {
        return Ran::NotRun;
    };
    if checked.has_errors() {
        return Ran::NotRun;
    }
    if run_width(checked) > MAX_RUN_WIDTH {
        return Ran::TooWide;
    }
    // The three engines (issue 28): machine code, closures, the tree walk.
    let exe = Executable::with_engine(program.clone(), Engine::Jit);
    let closures = Executable::with_engine(program.clone(), Engine::Closures);
    let walk = Executable::walking_the_tree(program.clone());
    let mut scratch = Scratch::new();
    for cf in &checked.fsas {
        let options = RunOptions {
            limit: cf.limit.unwrap_or(TRIAL_LIMIT).min(TRIAL_LIMIT),
            reward: cf.reward,
        };
        // A trial on `exe` from seed 1: its result and where it left the stream.
        let mut one = |exe: &Executable, trace: Option<&mut Trace>| {
            let prepared = PreparedFsa::new(exe, &cf.fsa, options);
            let mut rng = Rng::seed_from_u64(1);
            let r = prepared.run_trial(exe, &mut rng, &mut scratch, trace);
            let bits = r.outcome.reward.to_bits();
            (format!("{r:?}"), bits, rng.next_u64())
        };
        let plain = one(&exe, None);
        let mut trace = Trace::default();
        let traced = one(&exe, Some(&mut trace));
        // Tracing only records: the same stream gives the same trial.
        assert_eq!(plain, traced, "a traced trial differs from the untraced one");
        assert_eq!(
            plain,
            one(&closures, None),
            "machine code and closures differ"
        );
        assert_eq!(plain, one(&walk, None), "machine code and the tree walk differ");
    }
    for ev in &checked.evolve {
        let _ = Simulation::from_evolve(program.clone(), ev);
    }
    Ran::Trials(checked.fsas.len())
}

/// The diagnostics as (code, message) pairs, in order.
pub fn code_messages(checked: &Checked) -> Vec<(String, String)> {
    checked
        .diagnostics
        .iter()
        .map(|d| (d.code.as_str().to_string(), d.message.clone()))
        .collect()
}

/// `fmt_check`: formatting a text that parses leaves the checker's verdict
/// alone: the same codes and messages, in the same order (spans may move).
/// Returns whether the comparison ran (the text parsed).
pub fn fmt_check(text: &str, original: &Checked) -> Result<bool, String> {
    let Ok(formatted) = syntax::format_source(SourceId(0), text) else {
        return Ok(false);
    };
    let after = check_text(&formatted);
    let (a, b) = (code_messages(original), code_messages(&after));
    if a != b {
        return Err(format!(
            "formatting changed the diagnostics\n--- before ---\n{a:#?}\n--- after ---\n{b:#?}\n--- formatted ---\n{formatted}"
        ));
    }
    Ok(true)
}

/// All four properties on one text (the loop's unit of work); `Ok` carries
/// what ran, for the per-target counts.
#[derive(Clone, Debug, Default)]
pub struct Counts {
    pub parsed: bool,
    /// The checker's codes, sorted and de-duplicated.
    pub codes: Vec<&'static str>,
    pub fmt_compared: bool,
    pub ran: Option<usize>,
    pub too_wide: bool,
    pub errors: bool,
}

pub fn all_properties(text: &str) -> Result<Counts, String> {
    let mut c = Counts {
        parsed: parse_format(text)?,
        ..Counts::default()
    };
    let checked = check_spans(text)?;
    c.errors = checked.has_errors();
    c.codes = checked
        .diagnostics
        .iter()
        .map(|d| d.code.as_str())
        .collect();
    c.codes.sort_unstable();
    c.codes.dedup();
    if c.parsed {
        c.fmt_compared = fmt_check(text, &checked)?;
    }
    match run_trials(&checked) {
        Ran::NotRun => {}
        Ran::TooWide => c.too_wide = true,
        Ran::Trials(n) => c.ran = Some(n),
    }
    Ok(c)
}
