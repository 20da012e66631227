//! `lsp_edits`: a random session of didOpen / didChange / didClose and
//! completion, hover, definition, documentSymbol and formatting requests,
//! decoded from the fuzz bytes and driven through the server's logic
//! (`fsac::lsp::Server`) in process, over the examples' tree in memory. No
//! panic; every request gets a result or an error; after every flush each
//! published diagnostic's range lies inside the text of its document (as
//! the client has it: the same edits applied to a mirror).

use crate::loader;
use fsac::lsp::{Disk, Server};
use fsac::source::Loader;
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// The most operations decoded from one input (each check of the
/// explorer takes about a millisecond).
pub const MAX_OPS: usize = 48;

struct Examples;

impl Disk for Examples {
    fn loader(&self, _entry: &str) -> Box<dyn Loader + '_> {
        Box::new(Shared)
    }
}

/// The process's one in-memory tree, as a loader the server can own.
struct Shared;

impl Loader for Shared {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        loader().load(relative_to, path)
    }
}

/// Documents at the root of the virtual tree, beside `pr2/` and `explore.fsa`.
const URIS: [&str; 3] = [
    "file:///input.fsa",
    "file:///explore.fsa",
    "file:///pr2/skills.fsa",
];

const PIECES: [&str; 16] = [
    "",
    "state ",
    "{",
    "}",
    "->",
    " exit ",
    "é",
    "😀",
    "\n",
    "\r\n",
    "use std.",
    "RobotMove",
    "=",
    "(",
    "//",
    "fsa F -> success {\n    start A\n    state A = ",
];

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn byte(&mut self) -> Option<u8> {
        let (&b, rest) = self.0.split_first()?;
        self.0 = rest;
        Some(b)
    }
    fn small(&mut self, n: u32) -> u32 {
        self.byte().map_or(0, |b| u32::from(b) % n.max(1))
    }
    /// Up to `n` raw bytes, as the client would send them (UTF-8, lossy).
    fn text(&mut self, n: usize) -> String {
        let k = (self.small(n as u32 + 1) as usize).min(self.0.len());
        let (t, rest) = self.0.split_at(k);
        self.0 = rest;
        String::from_utf8_lossy(t).into_owned()
    }
}

/// The client's side of the text, written from the LSP spec and not from
/// the server's code (a mirror built on the server's own functions would
/// agree with any mistake in them): `\n`, `\r\n` and `\r` end a line, a
/// line break belongs to no line, characters are UTF-16 code units.
mod client {
    /// Each line of `text` as (start, end of its text) in bytes.
    pub fn lines(text: &str) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut start = 0;
        let mut rest = text;
        while let Some(i) = rest.find(['\r', '\n']) {
            let width = if rest[i..].starts_with("\r\n") { 2 } else { 1 };
            out.push((start, start + i));
            start += i + width;
            rest = &rest[i + width..];
        }
        out.push((start, text.len()));
        out
    }

    /// The UTF-16 length of each line of `text`.
    pub fn line_lengths(text: &str) -> Vec<u32> {
        lines(text)
            .into_iter()
            .map(|(s, e)| text[s..e].encode_utf16().count() as u32)
            .collect()
    }

    /// The byte offset of (line, character). The spec: a character past
    /// the line's length is the line's length. Past the last line, the end
    /// of the text (as editors do). A character inside a surrogate pair (the
    /// spec leaves it undefined) rounds up to the next character.
    pub fn offset(text: &str, line: u32, character: u32) -> usize {
        let Some(&(start, end)) = lines(text).get(line as usize) else {
            return text.len();
        };
        let mut units = 0;
        for (i, c) in text[start..end].char_indices() {
            if units >= character as usize {
                return start + i;
            }
            units += c.len_utf16();
        }
        end
    }

    /// An incremental change (a range whose end is before its start
    /// replaces nothing before the insertion).
    pub fn apply(text: &mut String, start: (u32, u32), end: (u32, u32), new_text: &str) {
        let s = offset(text, start.0, start.1);
        let e = offset(text, end.0, end.1).max(s);
        text.replace_range(s..e, new_text);
    }
}

fn position_inside(p: &Value, lines: &[u32]) -> Result<(u32, u32), String> {
    let line = p["line"].as_u64().ok_or("a position without a line")? as u32;
    let ch = p["character"]
        .as_u64()
        .ok_or("a position without a character")? as u32;
    match lines.get(line as usize) {
        Some(&len) if ch <= len => Ok((line, ch)),
        Some(&len) => Err(format!(
            "character {ch} past the end of line {line} ({len} units)"
        )),
        None => Err(format!("line {line} of a text of {} lines", lines.len())),
    }
}

fn check_published(
    out: &[fsac::lsp::Outgoing],
    docs: &BTreeMap<&str, String>,
) -> Result<(), String> {
    for o in out {
        if o.method != "textDocument/publishDiagnostics" {
            continue;
        }
        let uri = o.params["uri"].as_str().unwrap_or("");
        let diags = o.params["diagnostics"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        let Some(text) = docs.get(uri) else {
            if !diags.is_empty() {
                return Err(format!(
                    "diagnostics published for {uri}, which is not open"
                ));
            }
            continue;
        };
        let lines = client::line_lengths(text);
        for d in &diags {
            let start = position_inside(&d["range"]["start"], &lines);
            let end = position_inside(&d["range"]["end"], &lines);
            match (start, end) {
                (Ok(s), Ok(e)) if s <= e => {}
                (s, e) => {
                    return Err(format!(
                        "diagnostic {} range {} in {uri}: {s:?} {e:?}\n--- text ---\n{text}",
                        d["message"], d["range"]
                    ))
                }
            }
        }
    }
    Ok(())
}

fn seed_text(k: u32) -> String {
    let root = crate::repo_root().join("examples");
    let name = ["explorer.fsa", "explore.fsa", "pr2/skills.fsa", "hop.fsa"][k as usize % 4];
    std::fs::read_to_string(root.join(name)).unwrap_or_default()
}

pub fn fuzz_lsp_edits(data: &[u8]) -> Result<(), String> {
    let mut b = Bytes(data);
    let mut server = Server::new(Box::new(Examples), None, &[]);
    let mut docs: BTreeMap<&str, String> = BTreeMap::new();
    let mut version = 1;
    for _ in 0..MAX_OPS {
        let Some(op) = b.byte() else { break };
        let uri = URIS[b.small(URIS.len() as u32) as usize];
        let pos = |b: &mut Bytes| json!({"line": b.small(140), "character": b.small(100)});
        version += 1;
        match op % 10 {
            0 => {
                let text = if b.small(2) == 0 {
                    seed_text(b.small(4))
                } else {
                    b.text(200)
                };
                server.notification(
                    "textDocument/didOpen",
                    json!({"textDocument": {"uri": uri, "languageId": "fsa", "version": version, "text": text}}),
                );
                docs.insert(uri, text);
            }
            1 | 2 => {
                let (start, end) = (pos(&mut b), pos(&mut b));
                let insert = if b.small(3) == 0 {
                    b.text(24)
                } else {
                    PIECES[b.small(16) as usize].to_string()
                };
                let change = json!({"range": {"start": start, "end": end}, "text": insert});
                let out = server.notification(
                    "textDocument/didChange",
                    json!({"textDocument": {"uri": uri, "version": version}, "contentChanges": [change.clone()]}),
                );
                check_published(&out, &docs)?;
                if let Some(text) = docs.get_mut(uri) {
                    let at = |p: &Value| {
                        let n = |k: &str| p[k].as_u64().unwrap_or(0) as u32;
                        (n("line"), n("character"))
                    };
                    client::apply(
                        text,
                        at(&change["range"]["start"]),
                        at(&change["range"]["end"]),
                        change["text"].as_str().unwrap_or(""),
                    );
                }
            }
            3 => {
                let text = b.text(120);
                server.notification(
                    "textDocument/didChange",
                    json!({"textDocument": {"uri": uri, "version": version}, "contentChanges": [{"text": text}]}),
                );
                if let Some(t) = docs.get_mut(uri) {
                    *t = text;
                }
            }
            4 => {
                let out = server.notification(
                    "textDocument/didClose",
                    json!({"textDocument": {"uri": uri}}),
                );
                docs.remove(uri);
                check_published(&out, &docs)?;
            }
            5 => {
                let out = server.flush();
                check_published(&out, &docs)?;
            }
            k => {
                let method = [
                    "textDocument/completion",
                    "textDocument/hover",
                    "textDocument/definition",
                    "textDocument/documentSymbol",
                ][k as usize - 6];
                let method = if b.small(5) == 0 {
                    "textDocument/formatting"
                } else {
                    method
                };
                // As the transport does: the latest text is checked before a request.
                let out = server.flush();
                check_published(&out, &docs)?;
                let params = json!({"textDocument": {"uri": uri}, "position": pos(&mut b),
                    "options": {"tabSize": 4, "insertSpaces": true}});
                let _ = server.request(method, params);
            }
        }
    }
    let out = server.flush();
    check_published(&out, &docs)
}

/// Seeds: opening each example then editing and asking about it.
pub fn seeds_lsp_edits() -> Vec<Vec<u8>> {
    vec![
        vec![
            0, 0, 0, 0, 5, 6, 0, 10, 20, 7, 0, 3, 4, 9, 0, 1, 1, 0, 5, 0, 5, 0, 3, 7, 0, 8, 1, 2,
        ],
        vec![
            0, 1, 0, 1, 5, 6, 1, 4, 10, 1, 1, 2, 3, 4, 5, 1, 1, 1, 5, 9, 1, 2, 2,
        ],
        vec![
            0, 2, 0, 2, 0, 0, 0, 0, 5, 2, 0, 0, 2, 0, 1, 5, 4, 2, 5, 8, 0, 30, 4,
        ],
        b"\x00\x00\x01hello\x01\x00\x05\x03\x03\x00\x04\x06const X: real = nope\n\x05".to_vec(),
    ]
}
