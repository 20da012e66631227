//! The front end's syntax layer: parsing `.fsa` text to a tree, printing and formatting it.
//!
//! - [`parse`]: text to [`ast::File`] plus [`ast::Trivia`] (comments, blank
//!   lines) and the syntax diagnostics (pest stops at the first error; the
//!   parse restarts at the next item to find more).
//! - [`format`] / [`format_source`]: the canonical layout, keeping every comment.
//! - [`print`]: the canonical layout of a tree without comments (emitted automata).
//! - [`dump`]: a compact, span-free tree listing for tests and debugging.

pub mod ast;
mod doc;
mod dump;
mod format;
mod grammar;
mod lower;
mod trivia;

pub use dump::{dump, formula_tree};
pub use format::{expr_text, format, format_source, item_span, print};

use crate::diag::{Code, Diagnostic};
use crate::source::{SourceId, Span};
use pest::Parser as _;

/// The deepest bracket nesting (`(`, `[`, `{`) accepted before parsing starts.
pub const MAX_NESTING: usize = 256;

/// The result of parsing one source: the tree (empty, or what could be read,
/// after a syntax error), its comments and blank lines, and the diagnostics.
#[derive(Clone, Debug)]
pub struct Parsed {
    pub file: ast::File,
    pub trivia: ast::Trivia,
    pub diagnostics: Vec<Diagnostic>,
}

impl Parsed {
    /// True if parsing reported an error.
    pub fn has_errors(&self) -> bool {
        crate::diag::has_errors(&self.diagnostics)
    }
}

/// Parses one source. Never panics; on a syntax error `file` has no items and
/// `diagnostics` holds an E0001 for it and for each later item that has one
/// too, up to [`MAX_SYNTAX_ERRORS`] (E0002 for nesting beyond [`MAX_NESTING`]).
/// A file or folder name a `use` path can spell (the grammar's
/// `module_word`): a letter or `_` first, then letters, digits, `_`, and `-`
/// between them.
pub fn is_module_name(s: &str) -> bool {
    let b = s.as_bytes();
    let word = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    b.first()
        .is_some_and(|&c| c.is_ascii_alphabetic() || c == b'_')
        && b.iter()
            .enumerate()
            .all(|(i, &c)| word(c) || (c == b'-' && b.get(i + 1).is_some_and(|&n| word(n))))
}

pub fn parse(source: SourceId, text: &str) -> Parsed {
    limits();
    // A lone CR ends a line for the grammar, the trivia scan and the restarts
    // alike: they all see it as LF (offsets do not move).
    let text = &*crate::source::lone_cr_as_lf(text);
    let whole = Span::new(source, 0, text.len().min(u32::MAX as usize));
    let empty = ast::File {
        items: Vec::new(),
        span: whole,
    };
    if text.len() > u32::MAX as usize {
        let d = Diagnostic::new(Code::SyntaxError, "the file is larger than 4 GiB")
            .at(Span::new(source, 0, 0), "this file")
            .with_help("split it into several files joined with `use`");
        return Parsed {
            file: empty,
            trivia: ast::Trivia::default(),
            diagnostics: vec![d],
        };
    }
    let scan = trivia::scan(source, text, MAX_NESTING);
    if let Some(at) = scan.too_deep {
        let d = Diagnostic::new(
            Code::NestingTooDeep,
            format!("brackets nested more than {MAX_NESTING} deep"),
        )
        .at(
            Span::new(source, at, at + 1),
            format!("this bracket is {} levels deep", MAX_NESTING + 1),
        )
        .with_help("split the expression with `let` statements or helper functions");
        return Parsed {
            file: empty,
            trivia: scan.trivia,
            diagnostics: vec![d],
        };
    }
    let (file, diagnostics) = if scan.max_depth <= SHALLOW {
        parse_tree(
            source,
            text,
            &scan.trivia.comments,
            &scan.unclosed,
            scan.unclosed_string,
        )
    } else {
        // pest and lowering recurse once per bracket level, with large frames in
        // debug builds; deeply nested (but accepted) text gets a thread with room.
        let unclosed = &scan.unclosed;
        let comments = &scan.trivia.comments;
        let unclosed_string = scan.unclosed_string;
        let run = std::thread::scope(|s| {
            std::thread::Builder::new()
                .name("fsac-parse".into())
                .stack_size(DEEP_STACK)
                .spawn_scoped(s, || {
                    parse_tree(source, text, comments, unclosed, unclosed_string)
                })
                .ok()
                .and_then(|h| h.join().ok())
        });
        match run {
            Some(result) => result,
            None => {
                let d = Diagnostic::new(
                    Code::NestingTooDeep,
                    "brackets nested too deeply to parse here",
                )
                .at(Span::new(source, 0, 0), "in this file")
                .with_help("split the expression with `let` statements or helper functions");
                (None, vec![d])
            }
        }
    };
    Parsed {
        file: file.unwrap_or(empty),
        trivia: scan.trivia,
        diagnostics,
    }
}

/// Bracket nesting up to which parsing runs on the caller's stack.
const SHALLOW: usize = 24;

/// The stack for parsing text nested deeper than [`SHALLOW`]: a debug build
/// needs about 15 KiB per bracket level, so [`MAX_NESTING`] fits with room.
const DEEP_STACK: usize = 64 << 20;

/// pest, then lowering and ExprIds; `None` for the file after an error.
fn parse_tree(
    source: SourceId,
    text: &str,
    comments: &[ast::Comment],
    unclosed: &[usize],
    unclosed_string: Option<usize>,
) -> (Option<ast::File>, Vec<Diagnostic>) {
    let pairs = match grammar::FsaParser::parse(grammar::Rule::file, text) {
        Ok(pairs) => pairs,
        Err(_) => {
            return (
                None,
                more_syntax_errors(source, text, unclosed, unclosed_string),
            )
        }
    };
    let mut lower = lower::Lower::new(source, text, comments);
    let Some(root) = pairs.into_iter().next() else {
        return (None, Vec::new());
    };
    match lower.file(root) {
        Ok(mut file) => {
            lower::number_exprs(&mut file);
            (Some(file), lower.diagnostics)
        }
        Err(lower::Abort(d)) => {
            let mut diagnostics = lower.diagnostics;
            diagnostics.push(d);
            (None, diagnostics)
        }
    }
}

/// Syntax errors reported for one file at most (the first, then one per
/// later restart).
pub const MAX_SYNTAX_ERRORS: usize = 20;

/// The first syntax error, then more: pest stops at the first error, so the
/// parse restarts at the next item that begins a line (`skill`, `fn`, ...,
/// in column 0) from the line of each error on, on the text with everything
/// before that point blanked out, which keeps every offset. Brackets and
/// strings left open before the restart are not the later errors' business.
fn more_syntax_errors(
    source: SourceId,
    text: &str,
    unclosed: &[usize],
    unclosed_string: Option<usize>,
) -> Vec<Diagnostic> {
    let mut diagnostics = vec![grammar::explain_failure(
        source,
        text,
        unclosed,
        unclosed_string,
    )];
    let mut from = 0usize;
    while diagnostics.len() < MAX_SYNTAX_ERRORS {
        let at = diagnostics
            .last()
            .and_then(|d| d.primary_span())
            .map_or(text.len(), |s| s.start as usize)
            .max(from);
        let Some(start) = next_item_line(text, at, from) else {
            break;
        };
        from = start;
        // Blanking bytes (not characters) keeps every offset; `start` begins
        // a line, so no character is cut in two.
        let mut bytes = text.as_bytes().to_vec();
        for b in &mut bytes[..start] {
            if *b != b'\n' {
                *b = b' ';
            }
        }
        let Ok(blanked) = String::from_utf8(bytes) else {
            break;
        };
        if grammar::FsaParser::parse(grammar::Rule::file, &blanked).is_ok() {
            break;
        }
        let later: Vec<usize> = unclosed.iter().copied().filter(|&u| u >= start).collect();
        let string = unclosed_string.filter(|&u| u >= start);
        let d = grammar::explain_failure(source, &blanked, &later, string);
        if diagnostics
            .iter()
            .any(|e| e.primary_span() == d.primary_span())
        {
            break;
        }
        diagnostics.push(d);
    }
    diagnostics
}

/// The offset of the first line that starts (in column 0) with an item
/// keyword or a doc comment, after `after` and after the line holding `at`;
/// an error in column 0 (the item itself was unexpected) restarts at its line.
fn next_item_line(text: &str, at: usize, after: usize) -> Option<usize> {
    const STARTS: &[&str] = &[
        "use", "const", "type", "fn", "world", "slot", "skill", "model", "reward", "evolve", "fsa",
    ];
    let line_start = text.get(..at)?.rfind('\n').map_or(0, |i| i + 1);
    let mut offset = if at == line_start {
        line_start
    } else {
        text.get(at..)?.find('\n')? + at + 1
    };
    for line in text.get(offset..)?.split_inclusive('\n') {
        let word_end = line
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(line.len());
        if offset > after && (STARTS.contains(&&line[..word_end]) || line.starts_with("///")) {
            return Some(offset);
        }
        offset += line.len();
    }
    None
}

/// pest's process-wide guards, set once: a cumulative call budget against
/// pathological backtracking (generous: a 20,000-line file needs a few million calls).
fn limits() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        pest::set_call_limit(std::num::NonZeroUsize::new(1 << 30));
    });
}
