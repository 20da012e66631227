//! A small document algebra for pretty printing (Lindig's "Strictly Pretty", as in Gleam).
//!
//! A [`Doc`] is text, line breaks that a group may lay out flat, forced
//! breaks, nesting and groups. [`render`] is one loop over an explicit stack:
//! a group is laid out flat when everything up to the next possible break
//! fits in the width, otherwise its lines break. No recursion, so documents
//! as deep as the trees the parser accepts render on any stack.

use std::borrow::Cow;

#[derive(Clone, Debug)]
pub(crate) enum Doc {
    Nil,
    Text(Cow<'static, str>),
    /// A break: `flat` when its group is flat, a newline and the indent otherwise.
    Line {
        flat: &'static str,
    },
    /// Always a newline; a group containing one never lays out flat.
    Hard,
    /// Nothing, but the group containing it never lays out flat (after a line comment).
    BreakParent,
    /// `flat` or `broken`, chosen by the enclosing group's mode (separators, trailing commas).
    Alt {
        flat: &'static str,
        broken: &'static str,
    },
    Nest(usize, Box<Doc>),
    Group(Box<Doc>),
    Concat(Vec<Doc>),
}

pub(crate) fn text(s: impl Into<Cow<'static, str>>) -> Doc {
    Doc::Text(s.into())
}

/// A break that is a space when flat.
pub(crate) fn line() -> Doc {
    Doc::Line { flat: " " }
}

/// A break that is nothing when flat.
pub(crate) fn softline() -> Doc {
    Doc::Line { flat: "" }
}

pub(crate) fn hard() -> Doc {
    Doc::Hard
}

/// Text only when the enclosing group is broken (a trailing comma).
pub(crate) fn if_break(s: &'static str) -> Doc {
    Doc::Alt {
        flat: "",
        broken: s,
    }
}

/// Text only when the enclosing group is flat.
pub(crate) fn if_flat(s: &'static str) -> Doc {
    Doc::Alt {
        flat: s,
        broken: "",
    }
}

pub(crate) fn nest(indent: usize, doc: Doc) -> Doc {
    Doc::Nest(indent, Box::new(doc))
}

pub(crate) fn group(doc: Doc) -> Doc {
    Doc::Group(Box::new(doc))
}

pub(crate) fn concat(docs: Vec<Doc>) -> Doc {
    Doc::Concat(docs)
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Mode {
    Flat,
    Break,
}

fn width_of(s: &str) -> usize {
    if s.is_ascii() {
        s.len()
    } else {
        s.chars().count()
    }
}

/// Lays `doc` out in `width` columns. Lines carry no trailing spaces.
pub(crate) fn render(doc: &Doc, width: usize) -> String {
    let mut out = String::new();
    let mut col = 0usize;
    // Indentation is written lazily, so empty lines stay empty.
    let mut pending: Option<usize> = None;
    let mut stack: Vec<(usize, Mode, &Doc)> = vec![(0, Mode::Break, doc)];
    while let Some((indent, mode, d)) = stack.pop() {
        match d {
            Doc::Nil | Doc::BreakParent => {}
            Doc::Text(s) => {
                if let Some(n) = pending.take() {
                    out.extend(std::iter::repeat_n(' ', n));
                    col = n;
                }
                out.push_str(s);
                col += width_of(s);
            }
            Doc::Alt { flat, broken } => {
                let s = if mode == Mode::Flat { flat } else { broken };
                if !s.is_empty() {
                    if let Some(n) = pending.take() {
                        out.extend(std::iter::repeat_n(' ', n));
                        col = n;
                    }
                    out.push_str(s);
                    col += width_of(s);
                }
            }
            Doc::Line { flat } if mode == Mode::Flat => {
                out.push_str(flat);
                col += flat.len();
            }
            Doc::Line { .. } | Doc::Hard => {
                out.push('\n');
                pending = Some(indent);
                col = indent;
            }
            Doc::Nest(n, inner) => stack.push((indent + n, mode, inner)),
            Doc::Group(inner) => {
                let m = if mode == Mode::Flat
                    || fits(width.saturating_sub(col), (indent, inner), &stack)
                {
                    Mode::Flat
                } else {
                    Mode::Break
                };
                stack.push((indent, m, inner));
            }
            Doc::Concat(items) => {
                for item in items.iter().rev() {
                    stack.push((indent, mode, item));
                }
            }
        }
    }
    out
}

/// Whether `first`, laid out flat, and what follows it up to the next break fit in `room` columns.
fn fits(mut room: usize, first: (usize, &Doc), rest: &[(usize, Mode, &Doc)]) -> bool {
    let mut local: Vec<(Mode, &Doc)> = vec![(Mode::Flat, first.1)];
    let mut rest_index = rest.len();
    loop {
        let (mode, d) = match local.pop() {
            Some(x) => x,
            None => {
                if rest_index == 0 {
                    return true;
                }
                rest_index -= 1;
                let (_, m, d) = rest[rest_index];
                (m, d)
            }
        };
        match d {
            Doc::Nil => {}
            Doc::Text(s) => {
                let w = width_of(s);
                if w > room {
                    return false;
                }
                room -= w;
            }
            Doc::Alt { flat, broken } => {
                let s = if mode == Mode::Flat { flat } else { broken };
                if s.len() > room {
                    return false;
                }
                room -= s.len();
            }
            Doc::Line { flat } => {
                if mode == Mode::Break {
                    return true;
                }
                if flat.len() > room {
                    return false;
                }
                room -= flat.len();
            }
            Doc::Hard => return mode == Mode::Break,
            Doc::BreakParent => {
                if mode == Mode::Flat {
                    return false;
                }
            }
            Doc::Nest(_, inner) => local.push((mode, inner)),
            // A group after the one being measured keeps its parent's mode: its
            // first break ends the line being measured.
            Doc::Group(inner) => local.push((mode, inner)),
            Doc::Concat(items) => {
                for item in items.iter().rev() {
                    local.push((mode, item));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn list(items: &[&'static str]) -> Doc {
        let mut parts = vec![text("("), softline()];
        for (i, item) in items.iter().enumerate() {
            if i > 0 {
                parts.push(text(","));
                parts.push(line());
            }
            parts.push(text(*item));
        }
        parts.push(if_break(","));
        group(concat(vec![
            text("f"),
            nest(4, concat(parts)),
            softline(),
            text(")"),
        ]))
    }

    #[test]
    fn a_group_that_fits_is_flat() {
        assert_eq!(render(&list(&["a", "b"]), 20), "f(a, b)");
    }

    #[test]
    fn a_group_that_does_not_fit_breaks_every_line() {
        assert_eq!(
            render(&list(&["aaaa", "bbbb"]), 8),
            "f(\n    aaaa,\n    bbbb,\n)"
        );
    }

    #[test]
    fn a_hard_break_forces_its_group() {
        let d = group(concat(vec![
            text("{"),
            nest(4, concat(vec![line(), text("x"), hard(), text("y")])),
            line(),
            text("}"),
        ]));
        assert_eq!(render(&d, 100), "{\n    x\n    y\n}");
    }

    #[test]
    fn text_after_a_group_counts() {
        // "f(a, b)" fits in 8 but " {" after it does not.
        let d = concat(vec![list(&["a", "b"]), text(" {")]);
        assert_eq!(render(&d, 8), "f(\n    a,\n    b,\n) {");
    }

    #[test]
    fn blank_lines_have_no_indent() {
        let d = nest(4, concat(vec![text("a"), hard(), hard(), text("b")]));
        assert_eq!(render(&d, 100), "a\n\n    b");
    }

    #[test]
    fn if_flat_and_if_break() {
        let d = group(concat(vec![text("a"), if_flat(","), line(), text("b")]));
        assert_eq!(render(&d, 100), "a, b");
        assert_eq!(render(&d, 2), "a\nb");
    }
}
