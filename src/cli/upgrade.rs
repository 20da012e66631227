//! `fsac upgrade`: rewrite files of an older format in the current one, in
//! place and atomically: genes into values in units (the ranges of the
//! skills the file imports), and the header's format line and source records.

use super::fs::{landing, refuse_read_only, write_atomic, FsLoader};
use super::{render_options, Status};
use crate::check::Checked;
use crate::diag;
use crate::fsa::format;
use clap::Args;
use std::ops::Range;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct UpgradeArgs {
    /// The .fsa files to rewrite in place.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Record the sources as they are now in an evolved file's header (the
    /// hash of all of them, and one per file), even when they changed since
    /// it was evolved: for a change known not to matter (comments, a
    /// re-evolution that gives the same automaton).
    #[arg(long)]
    record_sources: bool,
}

pub fn run(args: UpgradeArgs, color: bool) -> Status {
    let mut status = Status::Ok;
    for path in &args.files {
        if let Err(s) = upgrade(path, args.record_sources, color) {
            if s as u8 > status as u8 {
                status = s;
            }
        }
    }
    status
}

/// Upgrades one file; says what it did.
fn upgrade(path: &Path, record: bool, color: bool) -> Result<(), Status> {
    let (name, text) = super::load::read_source(path)?;
    let checked = crate::check::check(&name, &text, &FsLoader::for_entry(path));
    let entry = checked.sources.iter().next().map(|(id, _)| id);
    let edits: Vec<(Range<usize>, String)> = checked
        .upgrade
        .iter()
        .filter(|(span, _)| Some(span.source) == entry)
        .map(|(span, t)| (span.start as usize..span.end as usize, t.clone()))
        .collect();
    let header = format::read(&text);
    if !header.evolved && edits.is_empty() && header.format.is_none() {
        outln!("{name}: nothing to upgrade (no genes, and not an evolved file)");
        return Ok(());
    }
    let (text_in, sources, note) = sources(path, &text, &header, record);
    let rewritten = format::rewrite(&text_in, &edits, sources.as_deref());
    // In the canonical layout (long lists wrapped), as `fsac fmt` writes it.
    let mut map = crate::source::SourceMap::new();
    let id = map.add(name.clone(), rewritten.clone());
    let rewritten = crate::syntax::format_source(id, &rewritten).unwrap_or(rewritten);
    let again = crate::check::check(&name, &rewritten, &FsLoader::for_entry(path));
    if again.has_errors() {
        show(&again, color);
        eprintln!("{name}: not upgraded: it does not check after the upgrade either; fix the errors above first");
        return Err(Status::Problems);
    }
    if rewritten == text {
        outln!("{name}: already in format {}", format::CURRENT);
        return Ok(());
    }
    if let Err(e) = landing(path).and_then(|at| refuse_read_only(path, &at)) {
        eprintln!("error: {e}");
        return Err(Status::Failed);
    }
    if let Err(e) = write_atomic(path, rewritten.as_bytes()) {
        eprintln!("error: cannot write `{name}`: {e}");
        return Err(Status::Failed);
    }
    let what = if edits.is_empty() {
        "header".to_string()
    } else {
        format!(
            "{} value{} from genes into units",
            edits.len(),
            if edits.len() == 1 { "" } else { "s" }
        )
    };
    outln!(
        "{name}: upgraded to format {} ({what}){note}",
        format::CURRENT
    );
    Ok(())
}

/// The source records to write (and the text, its combined hash updated
/// when recording today's sources), with a note for the user. Per-file
/// hashes are recorded when the sources are those the file was evolved
/// from (the combined hash still matches), or when asked to.
fn sources(
    path: &Path,
    text: &str,
    header: &format::Header,
    record: bool,
) -> (String, Option<Vec<(String, String)>>, String) {
    let keep = (text.to_string(), None, String::new());
    if !header.evolved || (!header.sources.is_empty() && !record) {
        return keep;
    }
    let Some(spec) = super::sources::spec_now(path, header) else {
        return (
            text.to_string(),
            None,
            format!(
                "; its spec `{}` cannot be read, so no source is recorded",
                header.spec.as_deref().unwrap_or("?")
            ),
        );
    };
    if spec.has_errors() {
        return (
            text.to_string(),
            None,
            "; its spec has errors, so no source is recorded".into(),
        );
    }
    let now = crate::evolved::sources_hash(&spec);
    let records = super::sources::records(&spec, path);
    match header.combined.as_deref() {
        Some(old) if old == now => (text.to_string(), Some(records), String::new()),
        Some(old) if record => {
            let first = text.split_inclusive('\n').next().unwrap_or("");
            let updated = first.replacen(
                &format!("(sources sha256 {old})"),
                &format!("(sources sha256 {now})"),
                1,
            );
            let text = format!("{updated}{}", &text[first.len()..]);
            (
                text,
                Some(records),
                format!("; sources recorded as they are now (sha256 {now}, was {old})"),
            )
        }
        Some(old) => (
            text.to_string(),
            None,
            format!("; its sources changed since it was evolved (sha256 recorded {old}, now {now}), so no hash per source is recorded (`--record-sources` records today's)"),
        ),
        None => keep,
    }
}

fn show(checked: &Checked, color: bool) {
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
