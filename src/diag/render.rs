//! Rendering diagnostics: to text through miette's graphical handler, and to JSON lines.
//!
//! Labels that point into another source than the primary label are rendered
//! as related reports, so a diagnostic can show spans in two files.
//!
//! Control characters in sources, names and messages are made visible
//! (`escape.rs`) in both forms, so a diagnostic cannot drive the terminal.

use super::escape::{escape, Escaped};
use super::{Diagnostic, Severity};
use crate::source::{SourceId, SourceMap, Span};
use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource, SourceSpan};
use serde::Serialize;
use std::fmt;

/// How to draw diagnostics as text.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    pub color: bool,
    pub width: usize,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            color: false,
            width: 100,
        }
    }
}

/// Renders one diagnostic as text (no trailing blank line).
pub fn render(diagnostic: &Diagnostic, sources: &SourceMap, options: RenderOptions) -> String {
    let theme = if options.color {
        GraphicalTheme::unicode()
    } else {
        GraphicalTheme::unicode_nocolor()
    };
    let handler = GraphicalReportHandler::new_themed(theme)
        .with_width(options.width)
        .with_links(false);
    let report = Report::build(diagnostic, sources);
    let mut out = String::new();
    if handler.render_report(&mut out, &report).is_err() {
        // Rendering into a String cannot fail on I/O; fall back to a plain line.
        out = format!(
            "{}[{}]: {}",
            severity_word(diagnostic.severity),
            diagnostic.code.as_str(),
            escape(&diagnostic.message)
        );
    }
    out.trim_end().to_string()
}

/// Renders many diagnostics, separated by blank lines.
pub fn render_all(
    diagnostics: &[Diagnostic],
    sources: &SourceMap,
    options: RenderOptions,
) -> String {
    diagnostics
        .iter()
        .map(|d| render(d, sources, options))
        .collect::<Vec<_>>()
        .join("\n\n")
}

fn severity_word(severity: Severity) -> &'static str {
    match severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}

/// One diagnostic as a flat record for editors and CI (`fsac check --format json`).
#[derive(Clone, Debug, Serialize)]
pub struct JsonDiagnostic {
    pub file: Option<String>,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub end_line: Option<usize>,
    pub end_column: Option<usize>,
    pub severity: Severity,
    pub code: &'static str,
    pub message: String,
    pub help: Option<String>,
    /// Further context (a property's counterexample); left out when empty.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

pub fn to_json(diagnostic: &Diagnostic, sources: &SourceMap) -> JsonDiagnostic {
    let mut res = JsonDiagnostic {
        file: None,
        line: None,
        column: None,
        end_line: None,
        end_column: None,
        severity: diagnostic.severity,
        code: diagnostic.code.as_str(),
        message: escape(&diagnostic.message).into_owned(),
        help: diagnostic.help.as_deref().map(|h| escape(h).into_owned()),
        notes: diagnostic
            .notes
            .iter()
            .map(|n| escape(n).into_owned())
            .collect(),
    };
    if let Some(span) = diagnostic.primary_span() {
        if let Some(source) = sources.try_get(span.source) {
            let (line, column) = source.line_col(span.start);
            let (end_line, end_column) = source.line_col(span.end);
            res.file = Some(source.name.clone());
            res.line = Some(line);
            res.column = Some(column);
            res.end_line = Some(end_line);
            res.end_column = Some(end_column);
        }
    }
    res
}

/// A diagnostic bound to the text of one source, in the shape miette draws.
#[derive(Debug)]
struct Report {
    message: String,
    code: Option<String>,
    severity: miette::Severity,
    help: Option<String>,
    source: Option<NamedSource<CharColumns>>,
    labels: Vec<LabeledSpan>,
    related: Vec<Report>,
}

impl Report {
    fn build(diagnostic: &Diagnostic, sources: &SourceMap) -> Report {
        let severity = match diagnostic.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        };
        let home = diagnostic
            .primary_span()
            .map(|s| s.source)
            .filter(|id| sources.try_get(*id).is_some());
        let mut help = diagnostic.help.clone();
        for note in &diagnostic.notes {
            help = Some(match help {
                Some(h) => format!("{h}\nnote: {note}"),
                None => format!("note: {note}"),
            });
        }
        let home_text = home.map(|id| Escaped::source(&sources.get(id).text));
        let mut res = Report {
            message: escape(&diagnostic.message).into_owned(),
            code: Some(diagnostic.code.as_str().to_string()),
            severity,
            help: help.map(|h| escape(&h).into_owned()),
            source: None,
            labels: Vec::new(),
            related: Vec::new(),
        };
        for label in &diagnostic.labels {
            if label.span.is_detached() || sources.try_get(label.span.source).is_none() {
                continue;
            }
            match &home_text {
                Some(escaped) if Some(label.span.source) == home => {
                    res.labels
                        .push(labeled(escaped, label.span, &label.message, label.primary));
                }
                _ => {
                    let escaped = Escaped::source(&sources.get(label.span.source).text);
                    res.related.push(Report {
                        message: escape(&label.message).into_owned(),
                        code: None,
                        severity: miette::Severity::Advice,
                        help: None,
                        labels: vec![labeled(&escaped, label.span, &label.message, true)],
                        source: Some(named(sources, label.span.source, escaped)),
                        related: Vec::new(),
                    });
                }
            }
        }
        res.source = home
            .zip(home_text)
            .map(|(id, escaped)| named(sources, id, escaped));
        res
    }
}

fn named(sources: &SourceMap, id: SourceId, escaped: Escaped) -> NamedSource<CharColumns> {
    let name = escape(&sources.get(id).name).into_owned();
    NamedSource::new(name, CharColumns(escaped.text))
}

/// A source text whose columns count characters, not bytes (miette counts
/// bytes), so the `file:line:col` of a report is the one JSON gives.
#[derive(Debug)]
struct CharColumns(String);

impl miette::SourceCode for CharColumns {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        context_lines_before: usize,
        context_lines_after: usize,
    ) -> Result<Box<dyn miette::SpanContents<'a> + 'a>, miette::MietteError> {
        let inner = self
            .0
            .read_span(span, context_lines_before, context_lines_after)?;
        let at = span.offset().min(self.0.len());
        let line = self.0.get(..at).unwrap_or("");
        let line = &line[line.rfind('\n').map_or(0, |i| i + 1)..];
        Ok(Box::new(miette::MietteSpanContents::new(
            inner.data(),
            *inner.span(),
            inner.line(),
            line.chars().count(),
            inner.line_count(),
        )))
    }
}

/// A label on the escaped text: its span moved by what escaping added before it.
fn labeled(escaped: &Escaped, span: Span, message: &str, primary: bool) -> LabeledSpan {
    let text = if message.is_empty() {
        None
    } else {
        Some(escape(message).into_owned())
    };
    let (start, end) = (
        escaped.map(span.start as usize),
        escaped.map(span.end as usize),
    );
    let span = SourceSpan::new(start.into(), end - start);
    if primary {
        LabeledSpan::new_primary_with_span(text, span)
    } else {
        LabeledSpan::new_with_span(text, span)
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Report {}

impl miette::Diagnostic for Report {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.code
            .as_ref()
            .map(|c| Box::new(c) as Box<dyn fmt::Display>)
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(self.severity)
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        self.source.as_ref().map(|s| s as &dyn miette::SourceCode)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        if self.labels.is_empty() {
            None
        } else {
            Some(Box::new(self.labels.iter().cloned()))
        }
    }

    fn related<'a>(&'a self) -> Option<Box<dyn Iterator<Item = &'a dyn miette::Diagnostic> + 'a>> {
        if self.related.is_empty() {
            None
        } else {
            Some(Box::new(
                self.related.iter().map(|r| r as &dyn miette::Diagnostic),
            ))
        }
    }
}
