//! `fsac check` and `fsac explain`: run the checker over files and report.

use super::fs::FsLoader;
use super::{render_options, Format, Status};
use crate::diag::{self, Code};
use clap::Args;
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
    /// Output format: text, or JSON (one diagnostic per line; the table as one document).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// Print the explanation of a diagnostic code instead of checking.
    #[arg(long, value_name = "CODE")]
    explain: Option<String>,
}

pub fn run(args: CheckArgs, color: bool) -> Status {
    if let Some(code) = &args.explain {
        return explain(code);
    }
    let mut status = Status::Ok;
    for path in &args.files {
        let Ok((name, text)) = super::load::read_source(path) else {
            status = Status::Failed;
            continue;
        };
        let checked = crate::check::check(&name, &text, &FsLoader::for_entry(path));
        match args.format {
            Format::Text => {
                if !checked.diagnostics.is_empty() {
                    eprintln!(
                        "{}\n",
                        diag::render::render_all(
                            &checked.diagnostics,
                            &checked.sources,
                            render_options(color)
                        )
                    );
                }
            }
            Format::Json => {
                for d in &checked.diagnostics {
                    let json = diag::render::to_json(d, &checked.sources);
                    outln!("{}", serde_json::to_string(&json).unwrap_or_default());
                }
            }
        }
        let has_errors = diag::has_errors(&checked.diagnostics);
        if args.table && !has_errors {
            match args.format {
                Format::Text => outln!("{}", crate::check::table::render_table(&checked.table)),
                Format::Json => outln!(
                    "{}",
                    serde_json::to_string_pretty(&checked.table).unwrap_or_default()
                ),
            }
        }
        if has_errors && status == Status::Ok {
            status = Status::Problems;
        }
        if args.format == Format::Text {
            let n_err = checked.diagnostics.iter().filter(|d| d.is_error()).count();
            let n_warn = checked.diagnostics.len() - n_err;
            if n_err > 0 {
                eprintln!(
                    "{name}: {n_err} error{}, {n_warn} warning{}",
                    plural(n_err),
                    plural(n_warn)
                );
            } else if n_warn > 0 {
                eprintln!("{name}: ok, {n_warn} warning{}", plural(n_warn));
            }
        }
    }
    status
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
