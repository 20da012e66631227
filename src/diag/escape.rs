//! Control characters made visible before a diagnostic reaches a terminal.
//!
//! A source (or a message quoting it) may hold ANSI escapes that would
//! repaint or retitle the terminal. Each control character (C0 but tab and
//! line feed, DEL, C1 U+0080–U+009F) becomes one visible character: its
//! Control Pictures glyph (ESC → `␛`, BEL → `␇`, DEL → `␡`), or `�` for C1,
//! which has no glyphs. One character for one keeps character columns; the
//! byte lengths differ, so spans into an escaped source go through [`Escaped::map`].

use std::borrow::Cow;

/// The visible stand-in for a control character; `None` for anything else.
pub fn visible(c: char) -> Option<char> {
    match c {
        '\t' | '\n' => None,
        '\u{0}'..='\u{1f}' => char::from_u32(0x2400 + c as u32),
        '\u{7f}' => Some('\u{2421}'),
        '\u{80}'..='\u{9f}' => Some('\u{fffd}'),
        _ => None,
    }
}

/// A message, label or name with its control characters made visible.
pub fn escape(text: &str) -> Cow<'_, str> {
    if !text.chars().any(|c| visible(c).is_some()) {
        return Cow::Borrowed(text);
    }
    Cow::Owned(text.chars().map(|c| visible(c).unwrap_or(c)).collect())
}

/// A source text with its control characters made visible, and how to move
/// a byte offset of the original into it.
pub struct Escaped {
    pub text: String,
    /// For each replaced character: its end in the original, and how many
    /// bytes longer the escaped text is from there on.
    shifts: Vec<(usize, usize)>,
}

impl Escaped {
    /// Escapes a source text; CR before LF stays, since the renderer reads
    /// CRLF as one line break (a lone CR is already LF, see `Source::new`).
    pub fn source(original: &str) -> Escaped {
        let mut text = String::with_capacity(original.len());
        let mut shifts = Vec::new();
        let mut extra = 0;
        let mut chars = original.char_indices().peekable();
        while let Some((i, c)) = chars.next() {
            let crlf = c == '\r' && chars.peek().is_some_and(|&(_, n)| n == '\n');
            match visible(c).filter(|_| !crlf) {
                Some(v) => {
                    text.push(v);
                    extra += v.len_utf8() - c.len_utf8();
                    shifts.push((i + c.len_utf8(), extra));
                }
                None => text.push(c),
            }
        }
        Escaped { text, shifts }
    }

    /// The offset in the escaped text of a character boundary of the original.
    pub fn map(&self, offset: usize) -> usize {
        let i = self.shifts.partition_point(|&(end, _)| end <= offset);
        offset + i.checked_sub(1).map_or(0, |i| self.shifts[i].1)
    }
}
