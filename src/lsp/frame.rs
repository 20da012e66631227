//! The LSP base protocol's frames (`Content-Length: N\r\n\r\n` + N bytes of
//! JSON), read from any byte stream in bounded memory.
//!
//! lsp-server's reader allocates the announced length before reading a
//! byte, panics on lengths that overflow, keeps a header line of any length
//! and gives up on a body that is not UTF-8. Here every line and body has a
//! bound: an over-long header line or body is read past (never stored) and
//! reported; a header block without a usable `Content-Length` is reported
//! and the reader looks for the next `Content-Length` line; a body that is
//! not UTF-8 (replacement characters) or holds a lone UTF-16 surrogate in a
//! `\u` escape (U+FFFD) is repaired and read, with a note; a body that is
//! still not JSON-RPC is reported. Nothing the client sends ends the server
//! except the end of the stream.

use lsp_server::Message;
use std::io::{self, BufRead, Read};

/// Largest buffer the server checks: the CLI's cap on a spec or module
/// (`MAX_MODULE_BYTES`), so the editor and `fsac check` agree.
pub const MAX_BUFFER_BYTES: usize = 8 << 20;
/// Largest frame body read: a buffer at the limit inside JSON, where
/// quotes, backslashes and line ends take two bytes each (twice the
/// buffer), plus 1 MiB for the rest of the message. A bigger body is read
/// past and reported.
pub const MAX_BODY_BYTES: u64 = 2 * MAX_BUFFER_BYTES as u64 + (1 << 20);
/// Longest header line kept (`Content-Length: …`, `Content-Type: …` are tens of bytes).
pub const MAX_HEADER_LINE: usize = 1024;
/// Most header lines in one frame (the protocol defines two).
pub const MAX_HEADER_LINES: usize = 32;

/// What one read of the stream gave.
#[derive(Debug)]
pub enum Frame {
    /// A message; `note` says what was repaired in its body, if anything.
    Message {
        message: Message,
        note: Option<String>,
    },
    /// A frame that was read past: why (for the log; the server goes on).
    Skipped(String),
    /// The stream ended (possibly inside a frame).
    End,
}

/// Reads the next frame. An I/O error of the stream itself is returned;
/// the client's bytes never are.
pub fn read(r: &mut impl BufRead) -> io::Result<Frame> {
    let mut length: Option<u64> = None;
    let mut problem: Option<String> = None;
    let mut lines = 0usize;
    let mut started = false;
    loop {
        let line = match read_line(r)? {
            Line::End => return Ok(Frame::End),
            Line::TooLong(n) => {
                problem.get_or_insert(format!(
                    "a header line of {n} bytes or more (the limit is {MAX_HEADER_LINE})"
                ));
                lines += 1;
                started = true;
                continue;
            }
            Line::Text(l) => l,
        };
        let text = String::from_utf8_lossy(&line);
        let text = text.trim_end_matches(['\r', '\n']);
        if text.is_empty() {
            if !started {
                // Blank lines between frames: nothing to read yet.
                continue;
            }
            break;
        }
        started = true;
        lines += 1;
        if lines > MAX_HEADER_LINES {
            problem.get_or_insert(format!(
                "more than {MAX_HEADER_LINES} header lines in one frame"
            ));
            continue;
        }
        // After a frame that could not be framed, its body runs into the
        // next header: find `Content-Length` anywhere on the line.
        let lower = text.to_ascii_lowercase();
        let text = match lower.find("content-length") {
            Some(0) | None => text,
            Some(k) => {
                problem.get_or_insert(format!("{k} bytes before a header were read past"));
                &text[k..]
            }
        };
        match text.split_once(':') {
            Some((name, value)) if name.trim().eq_ignore_ascii_case("Content-Length") => {
                match value.trim().parse::<u64>() {
                    Ok(n) => length = Some(n),
                    Err(_) => {
                        problem.get_or_insert(format!(
                            "Content-Length `{}` is not a byte count",
                            shorten(value.trim())
                        ));
                    }
                }
            }
            Some(_) => {}
            None => {
                problem.get_or_insert(format!("a header line without `:`: `{}`", shorten(text)));
            }
        }
    }
    let Some(length) = length else {
        return Ok(Frame::Skipped(
            problem.unwrap_or_else(|| "a frame without Content-Length".to_string()),
        ));
    };
    if length > MAX_BODY_BYTES {
        let read = io::copy(&mut r.take(length), &mut io::sink())?;
        if read < length {
            return Ok(Frame::End);
        }
        return Ok(Frame::Skipped(format!(
            "a message of {length} bytes, over the limit of {} MiB (an open document may hold {} MiB)",
            MAX_BODY_BYTES >> 20,
            MAX_BUFFER_BYTES >> 20
        )));
    }
    // Grown as bytes arrive, never to the announced length up front.
    let mut body = Vec::with_capacity((length as usize).min(64 << 10));
    r.take(length).read_to_end(&mut body)?;
    if (body.len() as u64) < length {
        return Ok(Frame::End);
    }
    if let Some(p) = problem {
        // A header problem beside a usable length: the body is still framed.
        return Ok(match decode(&body) {
            Ok((message, note)) => Frame::Message {
                message,
                note: Some(match note {
                    Some(n) => format!("{p}; {n}"),
                    None => p,
                }),
            },
            Err(e) => Frame::Skipped(format!("{p}; {e}")),
        });
    }
    Ok(match decode(&body) {
        Ok((message, note)) => Frame::Message { message, note },
        Err(e) => Frame::Skipped(e),
    })
}

enum Line {
    Text(Vec<u8>),
    /// A line longer than the limit, read past up to its `\n`: its length so far.
    TooLong(usize),
    End,
}

/// One line up to `\n`, kept only up to `MAX_HEADER_LINE` bytes.
fn read_line(r: &mut impl BufRead) -> io::Result<Line> {
    let mut out = Vec::new();
    let mut total = 0usize;
    loop {
        let buf = match r.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if buf.is_empty() {
            return Ok(if total == 0 {
                Line::End
            } else if total > MAX_HEADER_LINE {
                Line::TooLong(total)
            } else {
                Line::Text(out)
            });
        }
        let (take, done) = match buf.iter().position(|&b| b == b'\n') {
            Some(i) => (i + 1, true),
            None => (buf.len(), false),
        };
        if total + take <= MAX_HEADER_LINE {
            out.extend_from_slice(&buf[..take]);
        } else {
            out = Vec::new();
        }
        total = total.saturating_add(take);
        r.consume(take);
        if done {
            return Ok(if total > MAX_HEADER_LINE {
                Line::TooLong(total)
            } else {
                Line::Text(out)
            });
        }
    }
}

fn shorten(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if out.len() < s.len() {
        out.push('…');
    }
    out.escape_debug().to_string()
}

/// A body as a message, repairing what can be: bytes that are not UTF-8,
/// and lone surrogates in `\u` escapes (which serde_json refuses).
pub fn decode(body: &[u8]) -> Result<(Message, Option<String>), String> {
    let mut notes = Vec::new();
    let text = match std::str::from_utf8(body) {
        Ok(t) => std::borrow::Cow::Borrowed(t),
        Err(_) => {
            notes.push("bytes that are not UTF-8 were replaced by U+FFFD");
            String::from_utf8_lossy(body)
        }
    };
    let repaired = repair_surrogates(&text);
    if repaired.is_some() {
        notes.push("lone UTF-16 surrogates in `\\u` escapes were replaced by U+FFFD");
    }
    let json = repaired.as_deref().unwrap_or(&text);
    let message: Message = serde_json::from_str(json)
        .map_err(|e| format!("a message that is not JSON-RPC ({} bytes): {e}", body.len()))?;
    Ok((message, (!notes.is_empty()).then(|| notes.join("; "))))
}

/// `json` with every `\uD800`–`\uDFFF` escape that is not half of a valid
/// pair replaced by `\uFFFD`; `None` if there was none.
fn repair_surrogates(json: &str) -> Option<String> {
    let b = json.as_bytes();
    let hex = |i: usize| -> Option<u32> {
        let s = json.get(i..i + 4)?;
        if !s.bytes().all(|c| c.is_ascii_hexdigit()) {
            return None;
        }
        u32::from_str_radix(s, 16).ok()
    };
    // `\u` escapes at byte i (the backslash), with their value.
    let escape_at = |i: usize| -> Option<u32> {
        (b.get(i) == Some(&b'\\') && b.get(i + 1) == Some(&b'u'))
            .then(|| hex(i + 2))
            .flatten()
    };
    let mut out: Option<String> = None;
    let mut copied = 0;
    let mut i = 0;
    while i < b.len() {
        if b[i] != b'\\' {
            i += 1;
            continue;
        }
        let Some(v) = escape_at(i) else {
            // Any other escape: skip the escaped character (so `\\u` is not read as `\u`).
            i += 2;
            continue;
        };
        let lone = match v {
            0xD800..=0xDBFF => match escape_at(i + 6) {
                Some(0xDC00..=0xDFFF) => {
                    i += 12;
                    continue;
                }
                _ => true,
            },
            0xDC00..=0xDFFF => true,
            _ => false,
        };
        if lone {
            let o = out.get_or_insert_with(|| String::with_capacity(json.len()));
            o.push_str(&json[copied..i]);
            o.push_str("\\uFFFD");
            copied = i + 6;
        }
        i += 6;
    }
    out.map(|mut o| {
        o.push_str(&json[copied..]);
        o
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(bytes: &[u8]) -> Vec<String> {
        let mut r = io::BufReader::new(bytes);
        let mut out = Vec::new();
        loop {
            match read(&mut r).expect("no I/O error") {
                Frame::End => return out,
                Frame::Skipped(why) => out.push(format!("skipped: {why}")),
                Frame::Message { message, note } => {
                    let m = match message {
                        Message::Notification(n) => n.method,
                        Message::Request(q) => q.method,
                        Message::Response(_) => "response".into(),
                    };
                    out.push(format!("{m} {note:?}"));
                }
            }
        }
    }

    fn frame(body: &str) -> String {
        format!("Content-Length: {}\r\n\r\n{body}", body.len())
    }

    #[test]
    fn hostile_frames() {
        let ok = frame(r#"{"jsonrpc":"2.0","method":"x","params":null}"#);
        let mut input = String::new();
        input.push_str("Content-Length: 18446744073709551615\r\n\r\n");
        let out = frames(input.as_bytes());
        assert_eq!(out, Vec::<String>::new());
        input = format!("Content-Length: 99999999999999999999999\r\n\r\n{ok}");
        let out = frames(input.as_bytes());
        assert!(out[0].starts_with("skipped: Content-Length"), "{out:?}");
        assert_eq!(out[1], "x None");
        input = format!("Content-Length: x\r\n\r\n{{\n\"junk\"}}{ok}");
        let out = frames(input.as_bytes());
        assert_eq!(out.len(), 2, "{out:?}");
        assert!(out[1].starts_with("x Some("), "{out:?}");
        let long = "X".repeat(5000);
        input = format!("{long}\r\n{ok}");
        let out = frames(input.as_bytes());
        assert!(out[0].contains("header line of 5002 bytes"), "{out:?}");
        let body = r#"{"jsonrpc":"2.0","method":"y\ud800\\ud800\udc00\ud83d\ude00","params":null}"#;
        let out = frames(frame(body).as_bytes());
        assert!(
            out[0].starts_with("y\u{fffd}\\ud800\u{fffd}😀 Some"),
            "{out:?}"
        );
    }

    #[test]
    fn surrogates() {
        assert_eq!(repair_surrogates(r#""\ud83d\ude00""#), None);
        assert_eq!(repair_surrogates(r#""\\ud800""#), None);
        assert_eq!(
            repair_surrogates(r#""a\udc00b\ud800""#).as_deref(),
            Some(r#""a\uFFFDb\uFFFD""#)
        );
    }
}
