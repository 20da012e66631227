//! Fuzz target `bridge_line` (issue 23): the bridge's line decoder
//! (`fsac::bridge::wire::LineReader`) on any bytes. The first byte picks the
//! line limit and the read buffer's size (so lines straddle reads); the rest
//! is the robot's output. Each read must give exactly what splitting the
//! bytes at `\n` gives: a line of at most the limit that is UTF-8, else a
//! protocol error naming the limit or UTF-8; an over-long line is reported
//! before more than the limit plus one buffer of it is read (a line may
//! never end); every read consumes input, so the decoder ends. Each line
//! then goes through `protocol::parse` (a message or an error, no panic).

use fsac::bridge::protocol;
use fsac::bridge::wire::{LineReader, ReadLine};
use std::cell::Cell;
use std::io::{BufReader, Read};
use std::rc::Rc;

/// A reader that counts the bytes taken from it.
struct Counted<'a> {
    data: &'a [u8],
    taken: Rc<Cell<usize>>,
}

impl Read for Counted<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.data.read(buf)?;
        self.taken.set(self.taken.get() + n);
        Ok(n)
    }
}

/// What splitting `data` at `\n` should give, line by line.
fn expected(data: &[u8], limit: usize) -> Vec<ReadLine> {
    let mut out = Vec::new();
    let mut parts: Vec<&[u8]> = data.split(|&b| b == b'\n').collect();
    // After the last `\n` (or in empty input) there is no line, only the end.
    if parts.last().is_some_and(|p| p.is_empty()) {
        parts.pop();
    }
    for p in parts {
        out.push(if p.len() > limit {
            ReadLine::Bad(format!("a line longer than {limit} bytes"))
        } else {
            match String::from_utf8(p.to_vec()) {
                Ok(s) => ReadLine::Line(s),
                Err(e) => ReadLine::Bad(format!(
                    "a line that is not UTF-8 (invalid byte at {})",
                    e.utf8_error().valid_up_to()
                )),
            }
        });
    }
    out.push(ReadLine::End);
    out
}

pub fn fuzz_bridge_line(data: &[u8]) -> Result<(), String> {
    let Some((&pick, rest)) = data.split_first() else {
        return Ok(());
    };
    let limit = [
        1usize,
        2,
        7,
        16,
        64,
        300,
        4096,
        fsac::bridge::wire::MAX_LINE,
    ][usize::from(pick & 7)];
    let capacity = [1usize, 3, 8, 64, 8192][usize::from(pick >> 3) % 5];
    let taken = Rc::new(Cell::new(0));
    let reader = BufReader::with_capacity(
        capacity,
        Counted {
            data: rest,
            taken: Rc::clone(&taken),
        },
    );
    let mut lines = LineReader::with_limit(reader, limit);
    let want = expected(rest, limit);
    let mut line_start = 0usize;
    for (i, w) in want.iter().enumerate() {
        let got = lines.next_line();
        if got != *w {
            return Err(format!(
                "read {i}: got {got:?}, expected {w:?} (limit {limit}, buffer {capacity})"
            ));
        }
        if let ReadLine::Bad(why) = &got {
            if why.contains("longer than") && taken.get() > line_start + limit + capacity + 1 {
                return Err(format!(
                    "read {i}: an over-long line reported after {} bytes of it (limit {limit}, buffer {capacity})",
                    taken.get() - line_start
                ));
            }
        }
        if let ReadLine::Line(l) = &got {
            let _ = protocol::parse(l);
        }
        // The next line starts after this one's `\n`.
        line_start += rest[line_start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(rest.len() - line_start, |p| p + 1);
    }
    match lines.next_line() {
        ReadLine::End => Ok(()),
        other => Err(format!("after the end: {other:?}")),
    }
}

/// A few realistic robot outputs: replies, notifications, a line without
/// its end, one not UTF-8, one over a small limit.
pub fn seeds_bridge_line() -> Vec<Vec<u8>> {
    let replies = concat!(
        r#"{"jsonrpc": "2.0", "id": 1, "result": {"protocol": 1}}"#,
        "\n",
        r#"{"jsonrpc": "2.0", "id": 2, "result": {"world": {"n": 3, "o": ["busy"]}}}"#,
        "\n",
        r#"{"jsonrpc": "2.0", "method": "log", "params": {"text": "moving"}}"#,
        "\n",
        r#"{"jsonrpc": "2.0", "id": 3, "result": {"outcome": "success", "slots": {"k": [1, 2, 3]}}}"#,
        "\r\n",
        r#"{"jsonrpc": "2.0", "id": 4, "error": {"code": -32000, "message": "arm stuck"}}"#,
    );
    let mut out = Vec::new();
    for pick in [0x05u8, 0x0c, 0x17, 0x20, 0x07] {
        let mut v = vec![pick];
        v.extend_from_slice(replies.as_bytes());
        out.push(v);
    }
    let mut bad = vec![0x1c];
    bad.extend_from_slice(b"{\"jsonrpc\": \"2.0\", \"id\": 1, \"result\": \"\xff\xfe\"}\n\n");
    bad.extend_from_slice(&[b' '; 700]);
    bad.extend_from_slice(b"\n{\"jsonrpc\": \"2.0\", \"method\": \"stop\"}");
    out.push(bad);
    out
}
