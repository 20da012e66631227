//! `fsac check` and `fsac explain`: run the checker over files and report.

use super::fs::FsLoader;
use super::{render_options, Status};
use crate::diag::{self, Code, Diagnostic};
use crate::source::SourceMap;
use clap::{Args, ValueEnum};
use std::collections::BTreeSet;
use std::path::PathBuf;

include!(concat!(env!("OUT_DIR"), "/error_pages.rs"));

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The .fsa files to check (each is checked with everything it `use`s).
    #[arg(required_unless_present = "explain")]
    files: Vec<PathBuf>,
    /// Print the skill table: every skill's outcomes, parameters, genes and slots.
    #[arg(long)]
    table: bool,
    /// Output format: text; JSON (one diagnostic per line; the table as one
    /// document); SARIF 2.1.0 (one log for all files); GitHub Actions annotations.
    #[arg(long, value_enum, default_value_t = CheckFormat::Text)]
    format: CheckFormat,
    /// Print the explanation of a diagnostic code instead of checking.
    #[arg(long, value_name = "CODE")]
    explain: Option<String>,
    /// Print each property proved on an automaton (`satisfies`): its
    /// verdict, the product states visited and the proof's time (median of 11).
    #[arg(long)]
    proofs: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum CheckFormat {
    /// Human-readable text on stderr.
    Text,
    /// One JSON object per diagnostic and line.
    Json,
    /// One SARIF 2.1.0 log (code scanning, review tools).
    Sarif,
    /// GitHub Actions workflow commands: annotations on the changed lines.
    Github,
}

pub fn run(args: CheckArgs, color: bool) -> Status {
    if let Some(code) = &args.explain {
        return explain(code);
    }
    if args.table && matches!(args.format, CheckFormat::Sarif | CheckFormat::Github) {
        eprintln!("error: `--table` prints text or JSON, not `--format sarif` or `github`");
        return Status::Failed;
    }
    let mut sarif = (args.format == CheckFormat::Sarif).then(|| {
        diag::sarif::Builder::new(env!("CARGO_PKG_VERSION"), ERROR_PAGES, &super::help_base())
    });
    let mut status = Status::Ok;
    // A file given and also `use`d by another given file is checked twice;
    // each diagnostic is reported once, at its first check.
    let mut seen = BTreeSet::new();
    for path in &args.files {
        let Ok((name, text)) = super::load::read_source(path) else {
            status = Status::Failed;
            continue;
        };
        let checked = crate::check::check(&name, &text, &FsLoader::for_entry(path));
        let fresh: Vec<Diagnostic> = checked
            .diagnostics
            .iter()
            .filter(|d| seen.insert(identity(d, &checked.sources)))
            .cloned()
            .collect();
        match args.format {
            CheckFormat::Text => {
                if !fresh.is_empty() {
                    eprintln!(
                        "{}\n",
                        diag::render::render_all(&fresh, &checked.sources, render_options(color))
                    );
                }
            }
            CheckFormat::Json => {
                for d in &fresh {
                    let json = diag::render::to_json(d, &checked.sources);
                    outln!("{}", serde_json::to_string(&json).unwrap_or_default());
                }
            }
            CheckFormat::Sarif => {
                if let Some(builder) = &mut sarif {
                    builder.add(&fresh, &checked.sources);
                }
            }
            CheckFormat::Github => {
                for d in &fresh {
                    outln!("{}", diag::sarif::github(d, &checked.sources));
                }
            }
        }
        let has_errors = diag::has_errors(&checked.diagnostics);
        if args.table && !has_errors {
            match args.format {
                CheckFormat::Json => outln!(
                    "{}",
                    serde_json::to_string_pretty(&checked.table).unwrap_or_default()
                ),
                _ => outln!("{}", crate::check::table::render_table(&checked.table)),
            }
        }
        if args.proofs {
            proofs(&checked);
        }
        if has_errors && status == Status::Ok {
            status = Status::Problems;
        }
        if args.format == CheckFormat::Text {
            summarise(&name, &fresh, &checked.sources);
        }
    }
    if let Some(builder) = sarif {
        let log = builder.finish();
        outln!("{}", serde_json::to_string_pretty(&log).unwrap_or_default());
    }
    status
}

/// `--proofs`: one line per property proved, on stdout.
fn proofs(checked: &crate::check::Checked) {
    for line in &checked.proofs {
        if line.resolved.property.is_monitored() {
            outln!(
                "{} on {}: monitored (a world atom: not decided on the abstraction; `fsac eval` measures its violation rate), DFA of {} states",
                line.property,
                line.automaton,
                line.dfa_states
            );
            continue;
        }
        let mut times: Vec<std::time::Duration> = (0..11)
            .map(|_| {
                let t = std::time::Instant::now();
                std::hint::black_box(crate::check::reprove(checked, line));
                t.elapsed()
            })
            .collect();
        times.sort();
        outln!(
            "{} on {}: {} ({} product states, DFA of {} states), {:.3} ms",
            line.property,
            line.automaton,
            line.verdict,
            line.nodes,
            line.dfa_states,
            times[5].as_secs_f64() * 1e3
        );
    }
}

/// What makes two diagnostics from two checks the same one: where it is
/// (file, lines and columns) and what it says. `./a.fsa` and `a.fsa` are
/// one file.
fn identity(d: &Diagnostic, sources: &SourceMap) -> String {
    let mut json = diag::render::to_json(d, sources);
    json.file = json.file.map(|f| {
        let p: PathBuf = std::path::Path::new(&f)
            .components()
            .filter(|c| !matches!(c, std::path::Component::CurDir))
            .collect();
        p.to_string_lossy().into_owned()
    });
    let labels: Vec<String> = d.labels.iter().map(|l| l.message.clone()).collect();
    format!(
        "{}\u{0}{}",
        serde_json::to_string(&json).unwrap_or_default(),
        labels.join("\u{0}")
    )
}

/// One summary line per file the diagnostics are in (the checked file's
/// name for those without a place), in order of first appearance.
fn summarise(checked: &str, diagnostics: &[Diagnostic], sources: &SourceMap) {
    let mut files: Vec<(String, usize, usize)> = Vec::new();
    for d in diagnostics {
        let file = diag::render::to_json(d, sources)
            .file
            .unwrap_or_else(|| checked.to_string());
        let i = match files.iter().position(|(f, ..)| *f == file) {
            Some(i) => i,
            None => {
                files.push((file, 0, 0));
                files.len() - 1
            }
        };
        if d.is_error() {
            files[i].1 += 1;
        } else {
            files[i].2 += 1;
        }
    }
    for (file, n_err, n_warn) in files {
        if n_err > 0 {
            eprintln!(
                "{file}: {n_err} error{}, {n_warn} warning{}",
                plural(n_err),
                plural(n_warn)
            );
        } else {
            eprintln!("{file}: ok, {n_warn} warning{}", plural(n_warn));
        }
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

pub fn explain(code: &str) -> Status {
    let Some(known) = Code::parse(code) else {
        eprintln!("error: `{code}` is not a diagnostic code of fsac");
        eprintln!("help: codes look like E0101 or W0401; `fsac check` prints them in brackets");
        return Status::Failed;
    };
    match ERROR_PAGES.iter().find(|(c, _)| *c == known.as_str()) {
        Some((_, page)) => {
            outln!("{}", page.trim_end());
            Status::Ok
        }
        None => {
            outln!("{}: {}", known.as_str(), known.title());
            Status::Ok
        }
    }
}
