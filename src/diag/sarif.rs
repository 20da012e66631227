//! Diagnostics for code-review pages: SARIF 2.1.0 (`fsac check --format
//! sarif`) and GitHub Actions workflow commands (`--format github`).
//!
//! The SARIF types are written by hand: the log fsac writes needs about ten
//! structs, lighter than a generated crate. One rule per diagnostic code, in
//! registry order, with its explanation (the code's page) and a help URI
//! into `docs/errors/`; results point at rules by id and index.

use super::escape::escape;
use super::{Code, Diagnostic, Severity};
use crate::source::{Source, SourceMap};
use serde::Serialize;

/// Where the pages of `docs/errors/` are published; `CODE.md` is appended.
pub const DEFAULT_HELP_BASE: &str = "https://github.com/fsac/fsac/blob/main/docs/errors/";

/// The project's home page.
pub const INFORMATION_URI: &str = "https://github.com/fsac/fsac";

const SCHEMA: &str = "https://json.schemastore.org/sarif-2.1.0.json";

#[derive(Debug, Serialize)]
pub struct Log {
    #[serde(rename = "$schema")]
    pub schema: &'static str,
    pub version: &'static str,
    pub runs: Vec<Run>,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Run {
    pub tool: Tool,
    pub results: Vec<SarifResult>,
    /// Columns count characters, as everywhere in fsac.
    pub column_kind: &'static str,
}

#[derive(Debug, Serialize)]
pub struct Tool {
    pub driver: Driver,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Driver {
    pub name: &'static str,
    pub version: String,
    pub information_uri: String,
    pub rules: Vec<Rule>,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Rule {
    pub id: &'static str,
    pub name: String,
    pub short_description: Message,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub full_description: Option<Message>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub help: Option<MultiMessage>,
    pub help_uri: String,
    pub default_configuration: Configuration,
}

#[derive(Debug, Serialize)]
pub struct Configuration {
    pub level: &'static str,
}

#[derive(Debug, Serialize)]
pub struct Message {
    pub text: String,
}

#[derive(Debug, Serialize)]
pub struct MultiMessage {
    pub text: String,
    pub markdown: String,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct SarifResult {
    pub rule_id: &'static str,
    pub rule_index: usize,
    pub level: &'static str,
    pub message: Message,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub locations: Vec<Location>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub related_locations: Vec<Location>,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Location {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub id: Option<usize>,
    pub physical_location: PhysicalLocation,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<Message>,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct PhysicalLocation {
    pub artifact_location: ArtifactLocation,
    pub region: Region,
}

#[derive(Debug, Serialize)]
pub struct ArtifactLocation {
    pub uri: String,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Region {
    pub start_line: usize,
    pub start_column: usize,
    pub end_line: usize,
    pub end_column: usize,
}

/// Collects the diagnostics of several checked files into one SARIF log.
#[derive(Debug)]
pub struct Builder {
    log: Log,
}

impl Builder {
    /// `pages` are `(code, markdown page)` pairs (`docs/errors/`); `help_base`
    /// is the URI the pages are under (see [`DEFAULT_HELP_BASE`]).
    pub fn new(version: &str, pages: &[(&str, &str)], help_base: &str) -> Builder {
        let rules = Code::ALL
            .iter()
            .map(|&code| {
                let page = pages.iter().find(|(c, _)| *c == code.as_str()).map(|p| p.1);
                Rule {
                    id: code.as_str(),
                    name: format!("{code:?}"),
                    short_description: Message {
                        text: code.title().to_string(),
                    },
                    full_description: page.and_then(first_paragraph).map(|text| Message { text }),
                    help: page.map(|p| MultiMessage {
                        text: p.trim().to_string(),
                        markdown: p.trim().to_string(),
                    }),
                    help_uri: format!("{help_base}{}.md", code.as_str()),
                    default_configuration: Configuration {
                        level: level(code.severity()),
                    },
                }
            })
            .collect();
        Builder {
            log: Log {
                schema: SCHEMA,
                version: "2.1.0",
                runs: vec![Run {
                    tool: Tool {
                        driver: Driver {
                            name: "fsac",
                            version: version.to_string(),
                            information_uri: INFORMATION_URI.to_string(),
                            rules,
                        },
                    },
                    results: Vec::new(),
                    column_kind: "unicodeCodePoints",
                }],
            },
        }
    }

    /// Adds the diagnostics of one checked file (`sources` holds its texts).
    pub fn add(&mut self, diagnostics: &[Diagnostic], sources: &SourceMap) {
        let run = &mut self.log.runs[0];
        for d in diagnostics {
            let rule_index = Code::ALL.iter().position(|c| *c == d.code).unwrap_or(0);
            let mut text = escape(&d.message).into_owned();
            if let Some(help) = &d.help {
                text.push_str("\nhelp: ");
                text.push_str(&escape(help));
            }
            for note in &d.notes {
                text.push_str("\nnote: ");
                text.push_str(&escape(note));
            }
            let primary = d.primary_span();
            let mut locations = Vec::new();
            let mut related = Vec::new();
            for label in &d.labels {
                let Some(source) = sources.try_get(label.span.source) else {
                    continue;
                };
                let message = (!label.message.is_empty()).then(|| Message {
                    text: escape(&label.message).into_owned(),
                });
                let physical = physical(source, label.span.start, label.span.end);
                if Some(label.span) == primary && locations.is_empty() {
                    locations.push(Location {
                        id: None,
                        physical_location: physical,
                        message,
                    });
                } else {
                    related.push(Location {
                        id: Some(related.len()),
                        physical_location: physical,
                        message,
                    });
                }
            }
            run.results.push(SarifResult {
                rule_id: d.code.as_str(),
                rule_index,
                level: level(d.severity),
                message: Message { text },
                locations,
                related_locations: related,
            });
        }
    }

    pub fn finish(self) -> Log {
        self.log
    }
}

fn level(severity: Severity) -> &'static str {
    match severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}

fn physical(source: &Source, start: u32, end: u32) -> PhysicalLocation {
    let (start_line, start_column) = source.line_col(start);
    let (end_line, end_column) = source.line_col(end.max(start));
    PhysicalLocation {
        artifact_location: ArtifactLocation {
            uri: file_uri(&source.name),
        },
        region: Region {
            start_line,
            start_column,
            end_line,
            end_column,
        },
    }
}

/// A source name as a URI reference: relative paths stay relative (to the
/// directory fsac ran in), absolute ones become `file://` URIs; characters
/// outside the unreserved set are percent-encoded.
pub fn file_uri(name: &str) -> String {
    let name = name.replace('\\', "/");
    let mut out = String::new();
    if name.starts_with('/') {
        out.push_str("file://");
    }
    for b in name.bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'/' => {
                out.push(b as char)
            }
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out
}

/// The first paragraph of a page after its `# CODE: title` heading.
fn first_paragraph(page: &str) -> Option<String> {
    let body = page.split_once('\n').map_or("", |(_, rest)| rest);
    let para: Vec<&str> = body
        .trim_start()
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .collect();
    (!para.is_empty()).then(|| para.join(" "))
}

/// One diagnostic as a GitHub Actions workflow command (`::error file=...::message`),
/// which the Actions page shows as an annotation on the line.
pub fn github(diagnostic: &Diagnostic, sources: &SourceMap) -> String {
    let kind = match diagnostic.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    };
    let mut props = Vec::new();
    if let Some(span) = diagnostic.primary_span() {
        if let Some(source) = sources.try_get(span.source) {
            let (line, col) = source.line_col(span.start);
            let (end_line, end_col) = source.line_col(span.end.max(span.start));
            props.push(format!("file={}", property(&source.name)));
            props.push(format!("line={line}"));
            props.push(format!("col={col}"));
            props.push(format!("endLine={end_line}"));
            // GitHub takes endColumn only on one line.
            if end_line == line {
                props.push(format!("endColumn={end_col}"));
            }
        }
    }
    let title = format!("{} {}", diagnostic.code.as_str(), diagnostic.code.title());
    props.push(format!("title={}", property(&title)));
    let mut message = escape(&diagnostic.message).into_owned();
    if let Some(help) = &diagnostic.help {
        message.push_str("\nhelp: ");
        message.push_str(&escape(help));
    }
    format!("::{kind} {}::{}", props.join(","), data(&message))
}

/// Escapes a workflow command's message (`%`, CR, LF).
fn data(text: &str) -> String {
    text.replace('%', "%25")
        .replace('\r', "%0D")
        .replace('\n', "%0A")
}

/// Escapes a workflow command's property value (also `:` and `,`).
fn property(text: &str) -> String {
    data(&escape(text)).replace(':', "%3A").replace(',', "%2C")
}
