//! Source texts and byte spans: `SourceId`, `SourceMap`, `Span`.
//!
//! Every diagnostic and every syntax node points into a source through a
//! `Span`; line and column are computed only when something is rendered.

use serde::Serialize;
use std::borrow::Cow;
use std::path::{Component, Path, PathBuf};

/// Index of one source text inside a [`SourceMap`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize)]
pub struct SourceId(pub u32);

/// A byte range `start..end` in one source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize)]
pub struct Span {
    pub source: SourceId,
    pub start: u32,
    pub end: u32,
}

impl Span {
    /// The span of code that was not read from any text (emitted by `fsac evolve`).
    pub const DETACHED: Span = Span {
        source: SourceId(u32::MAX),
        start: 0,
        end: 0,
    };

    pub fn new(source: SourceId, start: usize, end: usize) -> Span {
        Span {
            source,
            start: start as u32,
            end: end as u32,
        }
    }

    pub fn is_detached(self) -> bool {
        self.source.0 == u32::MAX
    }

    pub fn len(self) -> usize {
        (self.end - self.start) as usize
    }

    pub fn is_empty(self) -> bool {
        self.start == self.end
    }

    /// The smallest span covering both (both must be in the same source).
    pub fn to(self, other: Span) -> Span {
        Span {
            source: self.source,
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }

    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// One loaded source text with its name (a path as the user wrote it, or `std/...`).
#[derive(Clone, Debug)]
pub struct Source {
    pub name: String,
    pub text: String,
    line_starts: Vec<u32>,
}

impl Source {
    /// A lone CR is stored as LF (see [`lone_cr_as_lf`]), so lines here are
    /// the lines a terminal or an editor shows.
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Source {
        let mut text: String = text.into();
        if let Cow::Owned(fixed) = lone_cr_as_lf(&text) {
            text = fixed;
        }
        let mut line_starts = vec![0u32];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i as u32 + 1));
        Source {
            name: name.into(),
            text,
            line_starts,
        }
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: u32) -> (usize, usize) {
        let line = match self.line_starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i - 1,
        };
        let start = self.line_starts[line] as usize;
        let end = (offset as usize).min(self.text.len());
        let col = self
            .text
            .get(start..end)
            .map_or(end - start, |s| s.chars().count());
        (line + 1, col + 1)
    }
}

/// The text with every CR that is not followed by LF replaced by LF.
///
/// Terminals and editors break lines at a lone CR; if fsac did not, a comment
/// could hide code that the reader sees (`// c\rconst B = 1`). One byte for
/// one byte, so every offset into the original text stays valid.
pub fn lone_cr_as_lf(text: &str) -> Cow<'_, str> {
    let bytes = text.as_bytes();
    let lone = |i: usize| bytes[i] == b'\r' && bytes.get(i + 1) != Some(&b'\n');
    if !(0..bytes.len()).any(lone) {
        return Cow::Borrowed(text);
    }
    let fixed: String = text
        .char_indices()
        .map(|(i, c)| if c == '\r' && lone(i) { '\n' } else { c })
        .collect();
    Cow::Owned(fixed)
}

/// All sources of one compilation, in load order.
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    sources: Vec<Source>,
}

impl SourceMap {
    pub fn new() -> SourceMap {
        SourceMap::default()
    }

    pub fn add(&mut self, name: impl Into<String>, text: impl Into<String>) -> SourceId {
        self.sources.push(Source::new(name, text));
        SourceId(self.sources.len() as u32 - 1)
    }

    pub fn get(&self, id: SourceId) -> &Source {
        &self.sources[id.0 as usize]
    }

    pub fn try_get(&self, id: SourceId) -> Option<&Source> {
        self.sources.get(id.0 as usize)
    }

    pub fn len(&self) -> usize {
        self.sources.len()
    }

    pub fn is_empty(&self) -> bool {
        self.sources.is_empty()
    }

    pub fn iter(&self) -> impl Iterator<Item = (SourceId, &Source)> {
        self.sources
            .iter()
            .enumerate()
            .map(|(i, s)| (SourceId(i as u32), s))
    }
}

/// How the checker asks for the text of files it did not load itself
/// (`use` targets, model data). The CLI implements it with the file system,
/// tests with a map; the library never touches the file system.
pub trait Loader {
    /// Read a file named relative to the directory of `relative_to` (a source
    /// name), returning its canonical name and text, or an I/O error message.
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String>;

    /// A module the folder beside the importer does not hold, read from the
    /// project's module root instead (`path` relative to that root). `None`:
    /// this loader has no root, so only the folder beside counts.
    fn load_from_root(&self, path: &str) -> Option<Result<(String, String), String>> {
        let _ = path;
        None
    }

    /// The file `from` declares `project DIR` (relative to its folder): the
    /// entry's sets the module root; another file's must name the same one.
    fn set_project(&self, from: &str, dir: &str) -> Result<(), ProjectError> {
        let _ = from;
        Err(ProjectError::Unusable(format!(
            "`project \"{dir}\"` is read only when fsac checks files on disk"
        )))
    }
}

/// Why a `project` line was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ProjectError {
    /// Not a folder that can be read (the reason).
    Unusable(String),
    /// A folder other than the one the checked files already resolve from.
    Mismatch(String),
    /// A folder outside what a `project` line may name (the reason; the
    /// help says to give it on the command line instead).
    Outside(String),
}

/// `./a/x/../b` as `a/b`, without asking the file system (a leading `..`
/// stays): how a file is named for diagnostics and provenance, whichever
/// way the user spelled it.
pub fn lexical_path(path: &Path) -> PathBuf {
    let mut parts: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(parts.last(), Some(Component::Normal(_))) => {
                parts.pop();
            }
            other => parts.push(other),
        }
    }
    parts.iter().collect()
}
