//! The evolved file's header fields: which format its values are in, and a
//! record of the sources it was evolved from (a hash per file), as comment
//! lines at the top of the file that the checker and the CLI read.
//!
//! ```text
//! // Evolved by fsac from explore.fsa (sources sha256 5fe65fcbdd4d816a), seed 1, ...
//! // ...
//! // fsac format 2
//! // source sha256 0123456789abcdef explore.fsa
//! // source sha256 fedcba9876543210 pr2/skills.fsa
//! ```
//!
//! Format 1 is the layout written before values in units: every real and
//! network parameter a list of genes in [0, 1] (`Move(step: [0.238])`).
//! Format 2 holds values in the parameters' units. A file without a format
//! line is hand-written, or an evolved file from before the line existed
//! (the checker tells genes from units there; `check/automata.rs`).
//! Comments, so that the formatter, the language server and older readers
//! keep them as they keep any comment; only the leading comment block is
//! read, one field a line, and anything else in it is ordinary comment.

use std::ops::Range;

/// The format `fsac evolve` writes: values in units.
pub const CURRENT: u32 = 2;

/// The format before values in units: genes in [0, 1].
pub const GENES: u32 = 1;

const EVOLVED: &str = "// Evolved by fsac from ";
const FORMAT: &str = "// fsac format ";
const SOURCE: &str = "// source sha256 ";

/// What a file's leading comments say about it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Header {
    /// `// fsac format N`: N, and the line's byte range (without its newline).
    pub format: Option<(u32, Range<usize>)>,
    /// The first line is `// Evolved by fsac from ...`: `fsac evolve` wrote it.
    pub evolved: bool,
    /// The spec named on that line (relative to the file's folder).
    pub spec: Option<String>,
    /// The hash of all the spec's sources together, on that line.
    pub combined: Option<String>,
    /// `// source sha256 HASH NAME` lines: each source's name (relative to
    /// the file's folder, `/`-separated; `std/...` for the standard library)
    /// and the hash of its text.
    pub sources: Vec<(String, String)>,
    /// Where the leading comment block ends (the byte after its last newline).
    pub end: usize,
}

/// Reads the header fields from the comment lines that open `text`.
pub fn read(text: &str) -> Header {
    let mut h = Header::default();
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        let bare = line.trim_end_matches(['\n', '\r']);
        let trimmed = bare.trim();
        // A doc comment belongs to the item below it, not to the header.
        if !trimmed.starts_with("//") || trimmed.starts_with("///") {
            break;
        }
        if at == 0 {
            if let Some(rest) = bare.strip_prefix(EVOLVED) {
                h.evolved = true;
                if let Some((spec, after)) = rest.split_once(" (sources sha256 ") {
                    h.spec = Some(spec.to_string());
                    h.combined = after.split_once(')').map(|(hash, _)| hash.to_string());
                }
            }
        }
        if let Some(rest) = bare.strip_prefix(FORMAT) {
            let n = rest.split_whitespace().next().and_then(|n| n.parse().ok());
            if let (Some(n), None) = (n, &h.format) {
                h.format = Some((n, at..at + bare.len()));
            }
        } else if let Some(rest) = bare.strip_prefix(SOURCE) {
            if let Some((hash, name)) = rest.split_once(' ') {
                h.sources.push((name.to_string(), hash.to_string()));
            }
        }
        at += line.len();
        h.end = at;
    }
    h
}

/// The header lines after the provenance: the format line, then one line per source.
pub fn lines(sources: &[(String, String)]) -> String {
    format!("{FORMAT}{CURRENT}\n{}", source_lines(sources))
}

fn source_lines(sources: &[(String, String)]) -> String {
    sources
        .iter()
        .map(|(name, hash)| format!("{SOURCE}{hash} {name}\n"))
        .collect()
}

/// The hash a source record holds: the first 8 bytes of the SHA-256 of the text, in hex.
pub fn text_hash(text: &str) -> String {
    use sha2::{Digest, Sha256};
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// `text` with each `(range, replacement)` applied (ranges into `text`, not
/// overlapping) and its header in the current format: the format line
/// replaced or added at the end of the leading comment block, and the source
/// lines replaced by `sources` when given. Comments elsewhere are untouched.
pub fn rewrite(
    text: &str,
    edits: &[(Range<usize>, String)],
    sources: Option<&[(String, String)]>,
) -> String {
    let mut edits: Vec<&(Range<usize>, String)> = edits.iter().collect();
    edits.sort_by_key(|(r, _)| r.start);
    let header = read(text);
    let mut out = String::with_capacity(text.len());
    // The header block: every line but the format and (when replaced) source lines.
    let mut kept_sources = Vec::new();
    for line in text[..header.end].split_inclusive('\n') {
        let bare = line.trim_end_matches(['\n', '\r']);
        if bare.starts_with(FORMAT) {
            continue;
        }
        if bare.starts_with(SOURCE) {
            kept_sources.push(line);
            continue;
        }
        out.push_str(line);
        if !line.ends_with('\n') {
            out.push('\n');
        }
    }
    out.push_str(&format!("{FORMAT}{CURRENT}\n"));
    match sources {
        Some(s) => out.push_str(&source_lines(s)),
        None => kept_sources.iter().for_each(|l| out.push_str(l)),
    }
    let mut at = header.end;
    for (range, replacement) in edits {
        if range.start < at || range.end > text.len() {
            continue;
        }
        out.push_str(&text[at..range.start]);
        out.push_str(replacement);
        at = range.end;
    }
    out.push_str(&text[at..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_what_it_writes() {
        let text = format!(
            "// Evolved by fsac from explore.fsa (sources sha256 0011223344556677), seed 1.\n// Re-test.\n{}use a.B\n",
            lines(&[("pr2/skills.fsa".into(), "aa".into())])
        );
        let h = read(&text);
        assert!(h.evolved);
        assert_eq!(h.spec.as_deref(), Some("explore.fsa"));
        assert_eq!(h.combined.as_deref(), Some("0011223344556677"));
        assert_eq!(h.format.as_ref().map(|f| f.0), Some(CURRENT));
        assert_eq!(
            h.sources,
            [("pr2/skills.fsa".to_string(), "aa".to_string())]
        );
        assert_eq!(&text[h.end..], "use a.B\n");
    }

    #[test]
    fn rewrite_adds_the_format_line_and_applies_edits() {
        let text = "// hand-written\nfsa A -> x {\n    state S = S(step: [0.5]) {}\n}\n";
        let at = text.find("[0.5]").unwrap();
        let out = rewrite(text, &[(at..at + 5, "0.55".into())], None);
        assert_eq!(
            out,
            "// hand-written\n// fsac format 2\nfsa A -> x {\n    state S = S(step: 0.55) {}\n}\n"
        );
        assert_eq!(rewrite(&out, &[], None), out);
    }
}
