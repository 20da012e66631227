//! `fsac fmt`: rewrite files in the canonical style, or list those that would change.

use super::fs::{collect_fsa_files, landing, refuse_read_only, write_atomic};
use super::{render_options, Status};
use crate::diag;
use crate::source::SourceMap;
use clap::Args;
use std::io::Read;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct FmtArgs {
    /// Files or directories (searched for .fsa files); `-` reads stdin and writes stdout.
    #[arg(required = true)]
    paths: Vec<PathBuf>,
    /// Change nothing: list the files that would change, and exit 1 if any would.
    #[arg(long)]
    check: bool,
}

pub fn run(args: FmtArgs, color: bool) -> Status {
    if args.paths.len() == 1 && args.paths[0].as_os_str() == "-" {
        return stdin(color, args.check);
    }
    let files = match collect_fsa_files(&args.paths) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return Status::Failed;
        }
    };
    let mut status = Status::Ok;
    let mut n_changed = 0;
    for path in &files {
        let Ok((name, text)) = super::load::read_source(path) else {
            status = Status::Failed;
            continue;
        };
        let Some(formatted) = format_text(&name, &text, color) else {
            if status == Status::Ok {
                status = Status::Problems;
            }
            continue;
        };
        if formatted == text {
            continue;
        }
        n_changed += 1;
        if args.check {
            outln!("{name}");
            if status == Status::Ok {
                status = Status::Problems;
            }
        } else if let Err(e) = landing(path).and_then(|at| refuse_read_only(path, &at)) {
            eprintln!("error: {e}");
            status = Status::Failed;
        } else if let Err(e) = write_atomic(path, formatted.as_bytes()) {
            eprintln!("error: cannot write `{name}`: {e}");
            status = Status::Failed;
        }
    }
    if args.check && n_changed > 0 {
        eprintln!(
            "{n_changed} file{} would be reformatted; run `fsac fmt` on them",
            if n_changed == 1 { "" } else { "s" }
        );
    }
    status
}

fn stdin(color: bool, check: bool) -> Status {
    let mut text = String::new();
    if let Err(e) = std::io::stdin().read_to_string(&mut text) {
        eprintln!("error: cannot read stdin: {e}");
        return Status::Failed;
    }
    let Some(formatted) = format_text("<stdin>", &text, color) else {
        return Status::Problems;
    };
    if check {
        return if formatted == text {
            Status::Ok
        } else {
            Status::Problems
        };
    }
    super::out::bytes(formatted.as_bytes());
    Status::Ok
}

/// The formatted text, or `None` after printing why the file cannot be formatted.
fn format_text(name: &str, text: &str, color: bool) -> Option<String> {
    let mut sources = SourceMap::new();
    let id = sources.add(name, text);
    match crate::syntax::format_source(id, text) {
        Ok(formatted) => Some(formatted),
        Err(diagnostics) => {
            eprintln!(
                "{}\n",
                diag::render::render_all(&diagnostics, &sources, render_options(color))
            );
            None
        }
    }
}
