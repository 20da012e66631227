//! An evolved file's record of the sources it was evolved from, against
//! the sources it reads now: the stale-sources warning of `eval`, `run`,
//! `diff --eval` and `serve`, and the records `fsac upgrade` writes.

use super::fs::FsLoader;
use crate::check::Checked;
use crate::evolved::{self, Stale};
use crate::fsa::format::{self, Header};
use std::path::{Path, PathBuf};

/// A source of a check by its name: its canonical path.
fn locate(name: &str) -> Result<PathBuf, String> {
    std::fs::canonicalize(name).map_err(|e| format!("cannot find `{name}`: {e}"))
}

/// The canonical folder of `path`.
fn folder(path: &Path) -> PathBuf {
    let dir = super::fs::parent_dir(path);
    std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf())
}

/// The records of `checked`'s sources, named from the folder of `file`.
pub fn records(checked: &Checked, file: &Path) -> Vec<(String, String)> {
    evolved::source_records(checked, &folder(file), &locate)
}

/// The spec an evolved file names in its header, checked as it is now (for
/// the hash of all its sources together); `None` when it cannot be read.
pub fn spec_now(file: &Path, header: &Header) -> Option<Checked> {
    let spec = header.spec.as_deref()?;
    let path = super::fs::parent_dir(file).join(spec);
    let path = crate::source::lexical_path(&path);
    let text = super::fs::read_regular(&path, super::fs::MAX_MODULE_BYTES, "a spec").ok()?;
    let name = path.to_string_lossy().into_owned();
    Some(crate::check::check(
        &name,
        &text,
        &FsLoader::for_entry(&path),
    ))
}

/// The sources of the evolved file `file` (checked as `checked`) that
/// changed since it was evolved. Files that record a hash per source are
/// compared source by source; older ones by the hash of all of them, from
/// the spec their header names.
pub fn stale(file: &Path, checked: &Checked) -> Vec<Stale> {
    let Some((_, entry)) = checked.sources.iter().next() else {
        return Vec::new();
    };
    let header = format::read(&entry.text);
    if !header.evolved {
        return Vec::new();
    }
    if !header.sources.is_empty() {
        return evolved::stale_sources(&header, &records(checked, file));
    }
    let Some(recorded) = header.combined.clone() else {
        return Vec::new();
    };
    let now = match spec_now(file, &header) {
        Some(spec) => evolved::sources_hash(&spec),
        None => "(its spec cannot be read)".to_string(),
    };
    if now == recorded {
        return Vec::new();
    }
    vec![Stale {
        file: None,
        recorded,
        now,
    }]
}

/// [`stale`], each printed as a warning on stderr.
pub fn warn_stale(file: &Path, checked: &Checked) -> Vec<Stale> {
    let found = stale(file, checked);
    let shown = file.display();
    for s in &found {
        match &s.file {
            Some(name) => eprintln!(
                "warning: `{shown}` was evolved from another `{name}`: it changed since (sha256 recorded {}, now {})",
                s.recorded, s.now
            ),
            None => eprintln!(
                "warning: `{shown}` was evolved from other sources: the hash of all its sources differs (recorded {}, now {}); the file records no hash per source, so which one changed is unknown",
                s.recorded, s.now
            ),
        }
    }
    if !found.is_empty() {
        eprintln!(
            "  = the automaton is scored against the sources as they are now; evolve it again to search on them, or, if the change does not matter, `fsac upgrade --record-sources {shown}` records them\n"
        );
    }
    found
}
