//! Comments and blank lines, read straight from the text, and the bracket-depth pre-pass.
//!
//! The grammar treats comments as whitespace; this one linear scan finds them
//! (skipping string literals, which are the only other place `//` can occur),
//! records blank lines, and measures bracket nesting so that hostile input is
//! refused before the recursive parser sees it.

use crate::source::{SourceId, Span};
use crate::syntax::ast::{Comment, Trivia};

/// What one pass over the text found.
pub(crate) struct Scan {
    pub trivia: Trivia,
    /// Offset of the first bracket that opens deeper than the limit.
    pub too_deep: Option<usize>,
    /// Offsets of opening brackets still open at the end of the text, innermost last.
    pub unclosed: Vec<usize>,
    /// The deepest bracket nesting seen.
    pub max_depth: usize,
    /// Offset of the first string literal that is not closed on its line.
    pub unclosed_string: Option<usize>,
}

/// Scans `text` once. `max_depth` is the deepest bracket nesting accepted.
pub(crate) fn scan(source: SourceId, text: &str, max_depth: usize) -> Scan {
    let bytes = text.as_bytes();
    let mut comments = Vec::new();
    let mut blank_lines = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    let mut too_deep = None;
    let mut deepest = 0;
    let mut unclosed_string = None;
    let mut i = 0;
    // Start of the current line, and whether only whitespace was seen on it so far.
    let mut line_start = 0;
    let mut line_blank = true;
    while i < bytes.len() {
        let b = bytes[i];
        match b {
            b'\n' => {
                if line_blank {
                    blank_lines.push(line_start as u32);
                }
                line_start = i + 1;
                line_blank = true;
                i += 1;
                continue;
            }
            b' ' | b'\t' | b'\r' => {
                i += 1;
                continue;
            }
            _ => {}
        }
        line_blank = false;
        match b {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                let end = bytes[i..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .map_or(bytes.len(), |p| i + p);
                // Trailing spaces are not part of the comment: the formatter drops them.
                let body = text[i..end].trim_end();
                let doc = body.starts_with("///") && !body.starts_with("////");
                comments.push(Comment {
                    text: body.to_string(),
                    doc,
                    span: Span::new(source, i, i + body.len()),
                });
                i = end;
            }
            b'"' => {
                let start = i;
                let mut closed = false;
                i += 1;
                while i < bytes.len() {
                    match bytes[i] {
                        b'\\' if i + 1 < bytes.len() && bytes[i + 1] != b'\n' => i += 2,
                        b'"' => {
                            i += 1;
                            closed = true;
                            break;
                        }
                        // An unterminated string ends at the line break; the parser reports it.
                        b'\n' => break,
                        _ => i += 1,
                    }
                }
                if !closed && unclosed_string.is_none() {
                    unclosed_string = Some(start);
                }
            }
            b'(' | b'[' | b'{' => {
                open.push(i);
                deepest = deepest.max(open.len());
                if open.len() > max_depth && too_deep.is_none() {
                    too_deep = Some(i);
                }
                i += 1;
            }
            b')' | b']' | b'}' => {
                open.pop();
                i += 1;
            }
            _ => i += 1,
        }
    }
    if line_blank && line_start < bytes.len() {
        blank_lines.push(line_start as u32);
    }
    Scan {
        trivia: Trivia {
            comments,
            blank_lines,
        },
        too_deep,
        unclosed: open,
        max_depth: deepest,
        unclosed_string,
    }
}

/// True if a blank line starts inside `start..end` (offsets in the scanned text).
#[allow(dead_code)] // used by the formatter
pub(crate) fn blank_between(trivia: &Trivia, start: u32, end: u32) -> bool {
    if start >= end {
        return false;
    }
    let i = trivia.blank_lines.partition_point(|&b| b < start);
    trivia.blank_lines.get(i).is_some_and(|&b| b < end)
}
