//! `fsac diff`: two automata compared by meaning (states matched by name,
//! then by structure), as text or JSON, optionally by behaviour on the same
//! worlds; also git's external diff driver and textconv (docs/vcs.md).
//!
//! Exit codes as `diff`: 0 the same, 1 different, 2 could not compare. As a
//! git driver it always exits 0, since git stops the whole diff (and every
//! file after this one) on any other status.

use super::fs::{read_regular, FsLoader, MAX_MODULE_BYTES};
use super::{render_options, Format, Status};
use crate::check::Checked;
use crate::diag::{self, Diagnostic};
use crate::diff::{self, behaviour, report, Automaton};
use crate::fsa::SkillId;
use crate::settings::Settings;
use crate::sim::Simulation;
use clap::Args;
use serde::Serialize;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// git runs the driver as `COMMAND PATH OLD-FILE OLD-HEX OLD-MODE NEW-FILE
/// NEW-HEX NEW-MODE [NEW-PATH XFRM]` and a textconv as `COMMAND FILE`, with
/// tracked paths as they are: a file named `--name=x.fsa` would be read as a
/// flag. The documented commands end in `--`; for a configuration without
/// it, a `--` is put before arguments of git's shape (the hex and mode
/// fields where git puts them, or the one file after `--textconv`).
pub fn paths_as_positional(mut args: Vec<OsString>) -> Vec<OsString> {
    let Some(at) = args.iter().skip(1).position(|a| a == "diff").map(|k| k + 1) else {
        return args;
    };
    let rest = &args[at + 1..];
    if rest.iter().any(|a| a == "--") {
        return args;
    }
    let is = |a: &OsString, f: fn(char) -> bool| {
        a.to_str()
            .is_some_and(|s| s == "." || (!s.is_empty() && s.chars().all(f)))
    };
    let git_shape = |tail: &[OsString]| {
        is(&tail[2], |c| c.is_ascii_hexdigit())
            && is(&tail[3], |c| matches!(c, '0'..='7'))
            && is(&tail[5], |c| c.is_ascii_hexdigit())
            && is(&tail[6], |c| matches!(c, '0'..='7'))
    };
    let from = if rest.len() >= 9 && git_shape(&rest[rest.len() - 9..]) {
        Some(rest.len() - 9)
    } else if rest.len() >= 7 && git_shape(&rest[rest.len() - 7..]) {
        Some(rest.len() - 7)
    } else if rest.len() >= 2
        && rest.iter().any(|a| a == "--textconv")
        && rest[rest.len() - 1] != "--textconv"
    {
        Some(rest.len() - 1)
    } else {
        None
    };
    if let Some(k) = from {
        args.insert(at + 1 + k, OsString::from("--"));
    }
    args
}

#[derive(Debug, Args)]
pub struct DiffArgs {
    /// OLD NEW; or git's seven (or nine) external-diff arguments `PATH
    /// OLD-FILE OLD-HEX OLD-MODE NEW-FILE NEW-HEX NEW-MODE`; or, with
    /// `--textconv`, one FILE.
    #[arg(required = true, num_args = 1..=9, value_name = "FILES")]
    files: Vec<PathBuf>,
    /// Print FILE as lines for git's own diff (no `use` is resolved).
    #[arg(long)]
    textconv: bool,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// Also run both automata on N fresh worlds (the same for both) and compare.
    #[arg(long, value_name = "N")]
    eval: Option<u32>,
    /// Seed of the worlds for `--eval` (as in `fsac eval` and `fsac run`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Which automaton, when a file declares several.
    #[arg(long)]
    name: Option<String>,
    /// List every change (the text cuts long lists).
    #[arg(long)]
    full: bool,
}

/// `--format json`: the report and the behaviour.
#[derive(Serialize)]
struct Json<'a> {
    old: &'a str,
    new: &'a str,
    equal: bool,
    #[serde(flatten)]
    report: &'a diff::Report,
    #[serde(skip_serializing_if = "Option::is_none")]
    behaviour: Option<&'a behaviour::Behaviour>,
    /// With `--eval`: the sources either file was evolved from that changed since.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    stale_sources: &'a [StaleSide<'a>],
}

/// A changed source of one side of the diff.
#[derive(serde::Serialize)]
struct StaleSide<'a> {
    /// The automaton file whose header records the source.
    automaton: &'a str,
    #[serde(flatten)]
    stale: crate::evolved::Stale,
}

pub fn run(args: DiffArgs, color: bool) -> Status {
    if args.textconv {
        return textconv(&args, color);
    }
    match args.files.len() {
        2 => {
            let (old, new) = (&args.files[0], &args.files[1]);
            let (a, b) = (display(old), display(new));
            compare(&args, (&a, old, None), (&b, new, None), color)
        }
        7 | 9 => git_driver(&args, color),
        n => {
            eprintln!("error: `fsac diff` takes OLD NEW (or git's seven arguments), not {n} files");
            eprintln!("help: `fsac diff old.fsa new.fsa`; docs/vcs.md sets it up for git");
            Status::Failed
        }
    }
}

fn display(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// One side: the name to show and to check it under (its work-tree path in
/// git mode), and the file its text is read from.
type Side<'a> = (&'a str, &'a Path, Option<&'a Path>);

fn compare(args: &DiffArgs, old: Side<'_>, new: Side<'_>, color: bool) -> Status {
    let Some((ca, ia)) = load(old, args.name.as_deref(), color) else {
        return Status::Failed;
    };
    let Some((cb, ib)) = load(new, args.name.as_deref(), color) else {
        return Status::Failed;
    };
    if let Err(d) = diff::model::same_world(&ca, &cb) {
        show(&[d], &cb, color);
        return Status::Failed;
    }
    let (a, b) = (
        Automaton::from_checked(&ca, ia),
        Automaton::from_checked(&cb, ib),
    );
    let rep = diff::diff(&a, &b);
    // Behaviour is scored on today's sources: say when they are not the
    // ones a file was evolved from.
    let mut stale = Vec::new();
    if args.eval.is_some() {
        for (side, checked) in [(old, &ca), (new, &cb)] {
            for s in super::sources::warn_stale(side.1, checked) {
                stale.push(StaleSide {
                    automaton: side.0,
                    stale: s,
                });
            }
        }
    }
    let behaviour = match args.eval {
        Some(n) => match (simulation(&ca, ia), simulation(&cb, ib)) {
            (Ok(sa), Ok(sb)) => Some(behaviour::compare(
                &sa,
                &ca.fsas[ia].fsa,
                &sb,
                &cb.fsas[ib].fsa,
                u64::from(n),
                args.seed,
            )),
            (Err(d), _) | (_, Err(d)) => {
                eprintln!("error: {}", d.message);
                return Status::Failed;
            }
        },
        None => None,
    };
    let differs = !rep.is_empty() || behaviour.as_ref().is_some_and(|b| b.disagreements > 0);
    match args.format {
        Format::Json => outln!(
            "{}",
            serde_json::to_string_pretty(&Json {
                old: old.0,
                new: new.0,
                equal: !differs,
                report: &rep,
                behaviour: behaviour.as_ref(),
                stale_sources: &stale,
            })
            .unwrap_or_default()
        ),
        Format::Text => {
            out!("{}", report::text(&rep, old.0, new.0, args.full));
            if let Some(bh) = &behaviour {
                out!("{}", behaviour::text(bh));
            }
        }
    }
    if differs {
        Status::Problems
    } else {
        Status::Ok
    }
}

/// Reads and checks one side; prints why not and gives `None` when it cannot.
fn load(side: Side<'_>, name: Option<&str>, color: bool) -> Option<(Checked, usize)> {
    let (shown, path, text_from) = side;
    let from = text_from.unwrap_or(path);
    let text = match read_regular(from, MAX_MODULE_BYTES, "an automaton") {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read `{}`: {e}", from.display());
            return None;
        }
    };
    let mut checked = crate::check::check(shown, &text, &FsLoader::for_entry(path));
    // A file in the gene format is compared as `fsac upgrade` would write
    // it, in units, so an upgrade alone is no change.
    let entry = checked.sources.iter().next().map(|(id, _)| id);
    let edits: Vec<_> = checked
        .upgrade
        .iter()
        .filter(|(span, _)| Some(span.source) == entry)
        .map(|(span, t)| (span.start as usize..span.end as usize, t.clone()))
        .collect();
    if !edits.is_empty() {
        let upgraded = crate::fsa::format::rewrite(&text, &edits, None);
        let again = crate::check::check(shown, &upgraded, &FsLoader::for_entry(path));
        if !again.has_errors() {
            eprintln!("note: `{shown}` holds genes (the format before values in units); compared in units, as `fsac upgrade` writes it");
            checked = again;
        }
    }
    if checked.has_errors() {
        show(&checked.diagnostics, &checked, color);
        eprintln!("{shown}: cannot compare a file with errors; `fsac check {shown}` lists them");
        return None;
    }
    match diff::model::pick(&checked, name) {
        Ok(i) => Some((checked, i)),
        Err(d) => {
            show(&[d], &checked, color);
            None
        }
    }
}

fn show(diagnostics: &[Diagnostic], checked: &Checked, color: bool) {
    eprintln!(
        "{}\n",
        diag::render::render_all(diagnostics, &checked.sources, render_options(color))
    );
}

/// The simulation `fsac eval` would build for `checked.fsas[idx]`.
fn simulation(checked: &Checked, idx: usize) -> Result<Simulation, Diagnostic> {
    let item = &checked.fsas[idx];
    let program = checked
        .program
        .clone()
        .ok_or_else(|| Diagnostic::new(diag::Code::MalformedIr, "no program"))?;
    let all: Vec<SkillId> = (0..checked.table.skills.len())
        .map(|i| SkillId(i as u32))
        .collect();
    let limit = item.limit.unwrap_or(Settings::DEFAULT.max_transitions);
    Simulation::new(program, &all, item.reward, limit).map(|s| s.with_success(&item.success))
}

/// git's external diff: `PATH OLD-FILE OLD-HEX OLD-MODE NEW-FILE NEW-HEX
/// NEW-MODE [NEW-PATH XFRM]`. Both texts are checked under the work-tree
/// path (the old one arrives as a temporary file elsewhere), so their `use`
/// lines resolve beside it. Prints a `diff --fsac` header, then the report.
fn git_driver(args: &DiffArgs, color: bool) -> Status {
    let f = &args.files;
    let path = display(&f[0]);
    let new_path = if f.len() == 9 {
        display(&f[7])
    } else {
        path.clone()
    };
    let (old_file, new_file) = (f[1].as_path(), f[4].as_path());
    outln!("diff --fsac a/{path} b/{new_path}");
    let null = Path::new("/dev/null");
    if old_file == null || new_file == null {
        outln!(
            "{} file: {}",
            if old_file == null { "new" } else { "deleted" },
            if old_file == null { &new_path } else { &path }
        );
        return Status::Ok;
    }
    let old = (path.as_str(), f[0].as_path(), Some(old_file));
    let new = (new_path.as_str(), Path::new(&new_path), Some(new_file));
    // A panic is a defect of fsac's, but git must still show the files
    // after this one: it is reported like any version that cannot be compared.
    let status = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        compare(args, old, new, color)
    }))
    .unwrap_or(Status::Failed);
    if status == Status::Failed {
        outln!("(fsac could not compare the two versions; `git diff --no-ext-diff -- {path}` shows the text)");
    }
    Status::Ok
}

fn textconv(args: &DiffArgs, color: bool) -> Status {
    let [file] = args.files.as_slice() else {
        eprintln!("error: `fsac diff --textconv` takes one file");
        return Status::Failed;
    };
    let text = match read_regular(file, MAX_MODULE_BYTES, "a spec") {
        Ok(t) => t,
        Err(e) => {
            // git stops the whole diff when a textconv fails: a line saying
            // why stands for the text, and git goes on.
            eprintln!("error: cannot read `{}`: {e}", file.display());
            outln!("(fsac diff --textconv could not read this version: {e})");
            return Status::Ok;
        }
    };
    match diff::textconv::textconv(&text) {
        Ok(lines) => {
            out!("{lines}");
            Status::Ok
        }
        Err(diags) => {
            // git shows what textconv prints, and stops on a failure: the text
            // as it is, after the errors on stderr, and status 0.
            let mut sources = crate::source::SourceMap::new();
            sources.add(display(file), text.clone());
            eprintln!(
                "{}",
                diag::render::render_all(&diags, &sources, render_options(color))
            );
            out!("{text}");
            Status::Ok
        }
    }
}
