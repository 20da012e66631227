//! Lines from the robot, in bounded memory: a line is at most `MAX_LINE`
//! bytes and must be UTF-8, or it is a protocol error (the session stops
//! with it; `fsac serve --pure` answers it and reads on). Also [`Pipe`], the
//! in-process [`Transport`] over any reader and writer, for tests and
//! fuzzing.

use super::{Recv, Transport};
use std::io::{BufRead, ErrorKind, Write};
use std::time::Duration;

/// The longest line fsac reads: the CLI's bound on a spec file, far above
/// any reply (a slot of `limits::MAX_VALUE_WIDTH` reals is about 1.5 MB).
pub const MAX_LINE: usize = 8 << 20;

/// What one read gives.
#[derive(Debug, PartialEq)]
pub enum ReadLine {
    /// A line, without its `\n` (a last line may lack one).
    Line(String),
    /// A line that breaks the transport: too long (the rest of it is
    /// skipped by the next read) or not UTF-8. Why, for the message.
    Bad(String),
    /// The other end closed.
    End,
    /// Reading failed: why.
    Failed(String),
}

/// Splits a byte stream into lines, holding at most `max` bytes of one.
pub struct LineReader<R> {
    inner: R,
    max: usize,
    buf: Vec<u8>,
    /// Inside a line already reported as too long: drop bytes to its end.
    skipping: bool,
}

impl<R: BufRead> LineReader<R> {
    pub fn new(inner: R) -> LineReader<R> {
        LineReader::with_limit(inner, MAX_LINE)
    }

    pub fn with_limit(inner: R, max: usize) -> LineReader<R> {
        LineReader {
            inner,
            max,
            buf: Vec::new(),
            skipping: false,
        }
    }

    pub fn next_line(&mut self) -> ReadLine {
        self.buf.clear();
        loop {
            let chunk = match self.inner.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return ReadLine::Failed(e.to_string()),
            };
            if chunk.is_empty() {
                if self.buf.is_empty() || self.skipping {
                    return ReadLine::End;
                }
                break;
            }
            let (take, used, ends) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i, i + 1, true),
                None => (chunk.len(), chunk.len(), false),
            };
            let skipping = self.skipping;
            let over = !skipping && self.buf.len() + take > self.max;
            if !skipping && !over {
                self.buf.extend_from_slice(&chunk[..take]);
            }
            self.inner.consume(used);
            if skipping {
                self.skipping = !ends;
                if ends {
                    self.buf.clear();
                }
                continue;
            }
            if over {
                // Reported now, not at its end: a line may never end.
                self.buf.clear();
                self.skipping = !ends;
                return ReadLine::Bad(format!("a line longer than {} bytes", self.max));
            }
            if ends {
                break;
            }
        }
        match String::from_utf8(std::mem::take(&mut self.buf)) {
            Ok(line) => ReadLine::Line(line),
            Err(e) => ReadLine::Bad(format!(
                "a line that is not UTF-8 (invalid byte at {})",
                e.utf8_error().valid_up_to()
            )),
        }
    }
}

/// The robot as a reader of its replies and a writer for fsac's messages,
/// in this process. A read does not time out: for readers that answer at
/// once (memory, tests, the fuzz targets); a process's pipe goes through a
/// thread instead (`src/cli/serve.rs`), so a wait can end.
pub struct Pipe<R, W> {
    lines: LineReader<R>,
    out: W,
    ended: Option<String>,
}

impl<R: BufRead, W: Write> Pipe<R, W> {
    pub fn new(replies: R, out: W) -> Pipe<R, W> {
        Pipe {
            lines: LineReader::new(replies),
            out,
            ended: None,
        }
    }

    /// The writer, with everything fsac sent.
    pub fn into_writer(self) -> W {
        self.out
    }
}

impl<R: BufRead, W: Write> Transport for Pipe<R, W> {
    fn send(&mut self, line: &str) -> Result<(), String> {
        writeln!(self.out, "{line}")
            .and_then(|()| self.out.flush())
            .map_err(|e| e.to_string())
    }

    fn recv(&mut self, _timeout: Duration) -> Recv {
        if let Some(why) = &self.ended {
            return Recv::Closed(why.clone());
        }
        let closed = match self.lines.next_line() {
            ReadLine::Line(l) => return Recv::Line(l),
            ReadLine::Bad(why) => return Recv::Malformed(why),
            ReadLine::End => "its end of the pipe closed".to_string(),
            ReadLine::Failed(why) => why,
        };
        self.ended = Some(closed.clone());
        Recv::Closed(closed)
    }
}
