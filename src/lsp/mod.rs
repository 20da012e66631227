//! The language server's logic (`fsac lsp`): open documents, diagnostics,
//! and the answers to requests, as functions from text and JSON params to
//! results as JSON text. The stdio transport is `cli/lsp.rs`.
//!
//! - `text`: byte offsets against LSP positions (UTF-16), edits, URIs;
//! - `features`: hover, definition, symbols, completion, formatting;
//! - `frame`: the base protocol's frames, read in bounded memory.
//!
//! A document is checked as `fsac check` checks its file, with every open
//! buffer overriding the file on disk (`Overlay`), and modules resolved by
//! the CLI's loader (`project` lines, the project root). Changes only mark
//! documents; [`Server::flush`] (called by the transport when no message
//! is waiting, and before each request) checks each marked document once,
//! at its latest text, with every open document that loaded one of them
//! and every one whose import failed when a document opened. A buffer over
//! [`frame::MAX_BUFFER_BYTES`] is not checked (one diagnostic says so).
//! Requests read the check's syntax tree and one line index per version of
//! a document (`Doc::tree`, `Doc::lines`). Nothing here touches
//! the file system: the CLI gives a [`Disk`] that reads files, and the folder
//! where it wrote the `std` modules (read-only) so definitions can open them.

mod features;
pub mod frame;
pub mod text;

/// The protocol's types, for callers that drive [`Server`] (the fuzz targets).
pub use lsp_types;

use crate::check::Checked;
use crate::diag::{self, Severity};
use crate::source::Loader;
use crate::syntax::ast::File;
use lsp_types::{
    DiagnosticRelatedInformation, DiagnosticSeverity, Location, NumberOrString,
    PublishDiagnosticsParams, Range, Uri,
};
use serde_json::Value;
use std::cell::{Cell, OnceCell};
use std::collections::{BTreeMap, BTreeSet};
use std::str::FromStr;
use text::LineIndex;

/// JSON-RPC error codes the server answers with.
pub mod errors {
    pub const INVALID_PARAMS: i32 = -32602;
    pub const METHOD_NOT_FOUND: i32 = -32601;
    pub const INTERNAL: i32 = -32603;
    /// LSP's RequestFailed: the request was understood but cannot be answered.
    pub const REQUEST_FAILED: i32 = -32803;
}

/// A request that got no result: the JSON-RPC error code and message.
pub type Failure = (i32, String);

/// Reads files for the checker: the CLI's file-system loader of a compilation.
pub trait Disk {
    /// The loader for a compilation whose entry file is `entry` (a path).
    fn loader(&self, entry: &str) -> Box<dyn Loader + '_>;
}

/// One open document.
#[derive(Debug)]
struct Doc {
    uri: Uri,
    text: String,
    /// The last check of this document as the entry file.
    checked: Option<Checked>,
    /// Source names that check read (the document's imports, transitively).
    deps: BTreeSet<String>,
    /// The syntax tree of `text` (`None` inside: it does not parse): the
    /// check's, or parsed at the first request that needs it. Requests on a
    /// big document must not each parse it again.
    tree: OnceCell<Option<File>>,
    /// The last tree that parsed, for completion while the text does not.
    last_good: Option<File>,
    /// The line index of `text`, built at the first request that needs it.
    lines: OnceCell<LineIndex>,
    /// The last skill table that had skills: while a line is half typed the
    /// file may not parse, and completion still needs the skills.
    table: Option<crate::check::SkillTable>,
    /// The work done on this document since it opened (`fsac/stats`).
    stats: Stats,
}

/// How often a document was checked, parsed, and line-indexed: once per
/// version each, however many requests read it.
#[derive(Debug, Default)]
struct Stats {
    checks: Cell<u64>,
    parses: Cell<u64>,
    line_indexes: Cell<u64>,
}

fn bump(c: &Cell<u64>) {
    c.set(c.get() + 1);
}

impl Doc {
    fn new(uri: Uri, text: String) -> Doc {
        Doc {
            uri,
            text,
            checked: None,
            deps: BTreeSet::new(),
            tree: OnceCell::new(),
            last_good: None,
            lines: OnceCell::new(),
            table: None,
            stats: Stats::default(),
        }
    }

    /// The tree of the current text if it parses, else the last that did.
    fn tree(&self) -> Option<&File> {
        let tree = self.tree.get_or_init(|| {
            bump(&self.stats.parses);
            features::parse(&self.text)
        });
        tree.as_ref().or(self.last_good.as_ref())
    }

    /// The tree of the current text, only if it parses.
    fn current_tree(&self) -> Option<&File> {
        self.tree();
        self.tree.get().and_then(Option::as_ref)
    }

    fn lines(&self) -> &LineIndex {
        self.lines.get_or_init(|| {
            bump(&self.stats.line_indexes);
            LineIndex::new(&self.text)
        })
    }

    /// Forgets what was derived from the text, before the text changes; a
    /// tree that parsed is kept as the last good one.
    fn edit(&mut self) -> &mut String {
        if let Some(Some(tree)) = self.tree.take() {
            self.last_good = Some(tree);
        }
        self.lines.take();
        &mut self.text
    }
}

pub struct Server {
    /// By source name (a file path, or the URI for documents not on disk).
    docs: BTreeMap<String, Doc>,
    disk: Box<dyn Disk>,
    /// Where the `std` modules were written, if anywhere.
    std_dir: Option<String>,
    /// `(code, page)` of every `docs/errors` page, for hovers.
    pages: &'static [(&'static str, &'static str)],
    help_base: String,
    /// Documents changed since the last [`Server::flush`].
    pending: BTreeSet<String>,
    /// A document opened since the last flush: documents whose imports
    /// failed are rechecked, in case it is one of them.
    opened: bool,
}

/// A notification for the client (`textDocument/publishDiagnostics`).
#[derive(Clone, Debug)]
pub struct Outgoing {
    pub method: &'static str,
    pub params: Value,
}

/// Serves buffers in place of files on disk.
struct Overlay<'a> {
    docs: &'a BTreeMap<String, Doc>,
    disk: Box<dyn Loader + 'a>,
}

impl Overlay<'_> {
    /// The open buffer named `name`, if any, in place of the file's text.
    fn buffer(&self, name: &str) -> Option<Result<(String, String), String>> {
        let doc = self.docs.get(name)?;
        Some(if doc.text.len() > frame::MAX_BUFFER_BYTES {
            Err(too_big(name, doc.text.len()))
        } else {
            Ok((name.to_string(), doc.text.clone()))
        })
    }

    fn over(&self, found: (String, String)) -> Result<(String, String), String> {
        self.buffer(&found.0).unwrap_or(Ok(found))
    }
}

fn too_big(name: &str, len: usize) -> String {
    format!(
        "the buffer of `{name}` is {len} bytes, over the limit of {} MiB for a spec or module; fsac does not check it",
        frame::MAX_BUFFER_BYTES >> 20
    )
}

/// Resolution is the disk loader's (the CLI's: beside the importer, then
/// the project root, `project` lines); only the texts of open buffers win.
impl Loader for Overlay<'_> {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let guess = normalize(&format!("{}/{path}", parent(relative_to)));
        if let Some(found) = self.buffer(&guess) {
            return found;
        }
        self.over(self.disk.load(relative_to, path)?)
    }

    fn load_from_root(&self, path: &str) -> Option<Result<(String, String), String>> {
        Some(self.disk.load_from_root(path)?.and_then(|f| self.over(f)))
    }

    fn set_project(&self, from: &str, dir: &str) -> Result<(), crate::source::ProjectError> {
        self.disk.set_project(from, dir)
    }
}

fn parent(path: &str) -> &str {
    match path.rfind('/') {
        Some(0) => "/",
        Some(i) => &path[..i],
        None => ".",
    }
}

/// `/a/./b/../c` → `/a/c` (the form the CLI's loader names files in).
fn normalize(path: &str) -> String {
    let mut parts: Vec<&str> = Vec::new();
    for p in path.split('/') {
        match p {
            "" | "." => {}
            ".." if parts.last().is_some_and(|l| *l != "..") => {
                parts.pop();
            }
            other => parts.push(other),
        }
    }
    let joined = parts.join("/");
    if path.starts_with('/') {
        format!("/{joined}")
    } else {
        joined
    }
}

fn params<T: serde::de::DeserializeOwned>(value: Value) -> Result<T, Failure> {
    serde_json::from_value(value)
        .map_err(|e| (errors::INVALID_PARAMS, format!("invalid params: {e}")))
}

impl Server {
    pub fn new(
        disk: Box<dyn Disk>,
        std_dir: Option<String>,
        pages: &'static [(&'static str, &'static str)],
    ) -> Server {
        Server {
            docs: BTreeMap::new(),
            disk,
            std_dir,
            pages,
            help_base: diag::sarif::DEFAULT_HELP_BASE.to_string(),
            pending: BTreeSet::new(),
            opened: false,
        }
    }

    /// Links diagnostic codes to pages under `base` (ending in `/`).
    pub fn with_help_base(mut self, base: String) -> Server {
        self.help_base = base;
        self
    }

    /// What the server can do, for the `initialize` result.
    pub fn capabilities() -> lsp_types::ServerCapabilities {
        use lsp_types::*;
        ServerCapabilities {
            text_document_sync: Some(TextDocumentSyncCapability::Options(
                TextDocumentSyncOptions {
                    open_close: Some(true),
                    change: Some(TextDocumentSyncKind::INCREMENTAL),
                    save: Some(TextDocumentSyncSaveOptions::Supported(true)),
                    ..Default::default()
                },
            )),
            hover_provider: Some(HoverProviderCapability::Simple(true)),
            definition_provider: Some(OneOf::Left(true)),
            document_symbol_provider: Some(OneOf::Left(true)),
            document_formatting_provider: Some(OneOf::Left(true)),
            completion_provider: Some(CompletionOptions {
                trigger_characters: Some(vec!["=".into(), ">".into(), " ".into()]),
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    /// The source name of a URI: its path for `file:` URIs, else the URI itself.
    fn name_of(uri: &Uri) -> String {
        text::uri_to_path(uri.as_str()).unwrap_or_else(|| uri.as_str().to_string())
    }

    /// The URI of a source name (the `std` folder for `std/NAME.fsa`).
    fn uri_of(&self, name: &str) -> Option<Uri> {
        if let Some(doc) = self.docs.get(name) {
            return Some(doc.uri.clone());
        }
        let path = match (name.strip_prefix("std/"), &self.std_dir) {
            (Some(rest), Some(dir)) => format!("{dir}/{rest}"),
            (Some(_), None) => return None,
            (None, _) if name.starts_with('/') => name.to_string(),
            (None, _) => return None,
        };
        Uri::from_str(&text::path_to_uri(&path)).ok()
    }

    /// Handles a notification; returns the notifications to send back now.
    /// Changes are only recorded: [`Server::flush`] checks them.
    pub fn notification(&mut self, method: &str, value: Value) -> Vec<Outgoing> {
        use lsp_types::*;
        match method {
            "textDocument/didOpen" => {
                let Ok(p) = params::<DidOpenTextDocumentParams>(value) else {
                    return Vec::new();
                };
                let name = Server::name_of(&p.text_document.uri);
                let doc = Doc::new(p.text_document.uri, p.text_document.text);
                self.docs.insert(name.clone(), doc);
                self.pending.insert(name);
                self.opened = true;
                Vec::new()
            }
            "textDocument/didChange" => {
                let Ok(p) = params::<DidChangeTextDocumentParams>(value) else {
                    return Vec::new();
                };
                let name = Server::name_of(&p.text_document.uri);
                let Some(doc) = self.docs.get_mut(&name) else {
                    return Vec::new();
                };
                for c in &p.content_changes {
                    text::apply_change(doc.edit(), c.range, &c.text);
                }
                self.pending.insert(name);
                Vec::new()
            }
            "textDocument/didSave" => {
                let Ok(p) = params::<DidSaveTextDocumentParams>(value) else {
                    return Vec::new();
                };
                let name = Server::name_of(&p.text_document.uri);
                if let (Some(doc), Some(t)) = (self.docs.get_mut(&name), p.text) {
                    *doc.edit() = t;
                }
                if self.docs.contains_key(&name) {
                    self.pending.insert(name);
                }
                Vec::new()
            }
            "textDocument/didClose" => {
                let Ok(p) = params::<DidCloseTextDocumentParams>(value) else {
                    return Vec::new();
                };
                let name = Server::name_of(&p.text_document.uri);
                let Some(doc) = self.docs.remove(&name) else {
                    return Vec::new();
                };
                // Documents that loaded the buffer now read the file.
                let dependents = self.dependents(&BTreeSet::from([name.clone()]));
                self.pending.extend(dependents);
                self.pending.remove(&name);
                vec![publish(doc.uri, Vec::new())]
            }
            _ => Vec::new(),
        }
    }

    /// Whether a change waits for [`Server::flush`].
    pub fn has_pending(&self) -> bool {
        !self.pending.is_empty()
    }

    /// Checks every document changed since the last flush, at its latest
    /// text, and every open document that loaded one of them (or, after an
    /// open, whose imports failed), each once; returns their diagnostics.
    pub fn flush(&mut self) -> Vec<Outgoing> {
        let changed = std::mem::take(&mut self.pending);
        let mut todo = self.dependents(&changed);
        if std::mem::take(&mut self.opened) {
            todo.extend(
                self.docs
                    .iter()
                    .filter(|(_, d)| {
                        d.checked.as_ref().is_some_and(|c| {
                            c.diagnostics
                                .iter()
                                .any(|g| g.code == crate::diag::Code::ModuleNotFound)
                        })
                    })
                    .map(|(n, _)| n.clone()),
            );
        }
        todo.extend(changed.into_iter().filter(|n| self.docs.contains_key(n)));
        todo.iter().filter_map(|d| self.recheck(d)).collect()
    }

    /// The open documents whose last check loaded one of `names` (not those themselves).
    fn dependents(&self, names: &BTreeSet<String>) -> BTreeSet<String> {
        self.docs
            .iter()
            .filter(|(n, d)| {
                !names.contains(n.as_str()) && d.deps.iter().any(|x| names.contains(x))
            })
            .map(|(n, _)| n.clone())
            .collect()
    }

    fn recheck(&mut self, name: &str) -> Option<Outgoing> {
        let doc = self.docs.get(name)?;
        if doc.text.len() > frame::MAX_BUFFER_BYTES {
            let message = too_big(name, doc.text.len());
            let doc = self.docs.get_mut(name)?;
            doc.checked = None;
            doc.deps = BTreeSet::new();
            let d = lsp_types::Diagnostic {
                severity: Some(DiagnosticSeverity::ERROR),
                source: Some("fsac".to_string()),
                message,
                ..Default::default()
            };
            return Some(publish(doc.uri.clone(), vec![d]));
        }
        let mut checked = {
            let overlay = Overlay {
                docs: &self.docs,
                disk: self.disk.loader(name),
            };
            crate::check::check(name, &doc.text, &overlay)
        };
        let deps = checked
            .sources
            .iter()
            .skip(1)
            .map(|(_, s)| s.name.clone())
            .collect();
        let diagnostics = self.to_lsp(name, &checked);
        let doc = self.docs.get_mut(name)?;
        if !checked.table.skills.is_empty() {
            doc.table = Some(checked.table.clone());
        }
        bump(&doc.stats.checks);
        // The check parsed the text: its tree serves the requests.
        bump(&doc.stats.parses);
        let tree = checked.entry_tree.take();
        if doc.tree.get().is_none() {
            let _ = doc.tree.set(tree);
        }
        doc.checked = Some(checked);
        doc.deps = deps;
        Some(publish(doc.uri.clone(), diagnostics))
    }

    /// The diagnostics of a check of `name`, as the client shows them on
    /// that document. One whose place is in another file (an imported
    /// module) is shown on the document's first line, with the place as
    /// related information.
    fn to_lsp(&self, name: &str, checked: &Checked) -> Vec<lsp_types::Diagnostic> {
        let mut indexes: BTreeMap<u32, LineIndex> = BTreeMap::new();
        let mut range_in = |id: crate::source::SourceId, start: u32, end: u32| {
            let source = checked.sources.try_get(id)?;
            let index = indexes
                .entry(id.0)
                .or_insert_with(|| LineIndex::new(&source.text));
            Some((
                source.name.clone(),
                index.range(&source.text, start as usize, end as usize),
            ))
        };
        let mut out = Vec::new();
        for d in &checked.diagnostics {
            let primary = d.primary_span();
            let place = primary.and_then(|s| range_in(s.source, s.start, s.end));
            let mut message = diag::escape::escape(&d.message).into_owned();
            if let Some(h) = &d.help {
                message.push_str("\nhelp: ");
                message.push_str(&diag::escape::escape(h));
            }
            for n in &d.notes {
                message.push_str("\nnote: ");
                message.push_str(&diag::escape::escape(n));
            }
            let mut related = Vec::new();
            let range = match &place {
                Some((file, range)) if file == name => *range,
                Some((file, range)) => {
                    if let Some(uri) = self.uri_of(file) {
                        related.push(DiagnosticRelatedInformation {
                            location: Location::new(uri, *range),
                            message: format!("the problem is in `{file}`"),
                        });
                    }
                    message = format!("in `{file}` (line {}): {message}", range.start.line + 1);
                    Range::default()
                }
                None => Range::default(),
            };
            for l in &d.labels {
                if Some(l.span) == primary || l.message.is_empty() {
                    continue;
                }
                let Some((file, r)) = range_in(l.span.source, l.span.start, l.span.end) else {
                    continue;
                };
                if let Some(uri) = self.uri_of(&file) {
                    related.push(DiagnosticRelatedInformation {
                        location: Location::new(uri, r),
                        message: diag::escape::escape(&l.message).into_owned(),
                    });
                }
            }
            out.push(lsp_types::Diagnostic {
                range,
                severity: Some(match d.severity {
                    Severity::Error => DiagnosticSeverity::ERROR,
                    Severity::Warning => DiagnosticSeverity::WARNING,
                }),
                code: Some(NumberOrString::String(d.code.as_str().to_string())),
                code_description: Uri::from_str(&format!(
                    "{}{}.md",
                    self.help_base,
                    d.code.as_str()
                ))
                .ok()
                .map(|href| lsp_types::CodeDescription { href }),
                source: Some("fsac".to_string()),
                message,
                related_information: (!related.is_empty()).then_some(related),
                tags: None,
                data: None,
            });
        }
        out
    }

    /// Answers a request (not `initialize` or `shutdown`, which the
    /// transport does) with its result as JSON text. The result is
    /// serialised straight from the protocol's types: as a `serde_json`
    /// tree, 350,000 symbols took gigabytes and most of the time.
    pub fn request(&mut self, method: &str, value: Value) -> Result<String, Failure> {
        use lsp_types::*;
        match method {
            "textDocument/hover" => {
                let p: HoverParams = params(value)?;
                let (doc, offset) = self.doc_at(&p.text_document_position_params)?;
                json(&features::hover(self, doc, offset))
            }
            "textDocument/definition" => {
                let p: GotoDefinitionParams = params(value)?;
                let (doc, offset) = self.doc_at(&p.text_document_position_params)?;
                json(&features::definition(self, doc, offset))
            }
            "textDocument/documentSymbol" => {
                let p: DocumentSymbolParams = params(value)?;
                json(&features::symbols(self.doc(&p.text_document.uri)?))
            }
            "textDocument/completion" => {
                let p: CompletionParams = params(value)?;
                let (doc, offset) = self.doc_at(&p.text_document_position)?;
                json(&CompletionResponse::Array(features::completion(
                    doc, offset,
                )))
            }
            "textDocument/formatting" => {
                let p: DocumentFormattingParams = params(value)?;
                json(&features::formatting(self.doc(&p.text_document.uri)?)?)
            }
            // fsac's own: the work done on an open document (`docs/editors.md`).
            "fsac/stats" => {
                let p: StatsParams = params(value)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(&serde_json::json!({
                    "checks": doc.stats.checks.get(),
                    "parses": doc.stats.parses.get(),
                    "lineIndexes": doc.stats.line_indexes.get(),
                }))
            }
            _ => Err((
                errors::METHOD_NOT_FOUND,
                format!("fsac lsp does not answer `{method}`"),
            )),
        }
    }

    fn doc(&self, uri: &Uri) -> Result<&Doc, Failure> {
        let name = Server::name_of(uri);
        let doc = self.docs.get(&name).ok_or_else(|| {
            (
                errors::REQUEST_FAILED,
                format!("`{}` is not open", uri.as_str()),
            )
        })?;
        if doc.text.len() > frame::MAX_BUFFER_BYTES {
            return Err((errors::REQUEST_FAILED, too_big(&name, doc.text.len())));
        }
        Ok(doc)
    }

    fn doc_at(&self, p: &lsp_types::TextDocumentPositionParams) -> Result<(&Doc, usize), Failure> {
        let doc = self.doc(&p.text_document.uri)?;
        let offset = doc.lines().offset(&doc.text, p.position);
        Ok((doc, offset))
    }
}

/// `fsac/stats`: `{"textDocument": {"uri": …}}`.
#[derive(serde::Deserialize)]
#[serde(rename_all = "camelCase")]
struct StatsParams {
    text_document: lsp_types::TextDocumentIdentifier,
}

fn json<T: serde::Serialize>(result: &T) -> Result<String, Failure> {
    serde_json::to_string(result)
        .map_err(|e| (errors::INTERNAL, format!("cannot write the result: {e}")))
}

fn publish(uri: Uri, diagnostics: Vec<lsp_types::Diagnostic>) -> Outgoing {
    Outgoing {
        method: "textDocument/publishDiagnostics",
        params: serde_json::to_value(PublishDiagnosticsParams {
            uri,
            diagnostics,
            version: None,
        })
        .unwrap_or(Value::Null),
    }
}
