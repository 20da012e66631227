//! The formatter and printer: one canonical layout of a tree, with its comments.
//!
//! One `fmt_*` method per node builds a [`Doc`]; `doc::render` lays it out in
//! 100 columns. Comments come from `Trivia` through a cursor that only moves
//! forward (Gleam's approach): before each line unit (item, member,
//! statement, state, transition) the comments that start before it are
//! printed on their own lines; a comment on the same line as the end of a
//! unit stays trailing; comments inside a unit's expressions are hoisted
//! above it, up to its first nested block (whose statements take their own).
//! Since the cursor never moves back and every comment is printed when it is
//! taken, the sequence of comment texts is unchanged.
//!
//! Canonical choices (documented in `docs/language.md`): 4-space indent;
//! items separated by one blank line, except consecutive `use` lines, which
//! keep the user's choice; at most one blank line kept between members and
//! statements; states and everything else in source order; numbers and
//! parentheses as written; `;` never printed except before a statement that
//! starts with `-` (which a line break would join to the previous one).

use super::ast::*;
use super::doc::{self, concat, group, hard, if_break, if_flat, line, nest, softline, text, Doc};
use super::trivia::blank_between;
use crate::diag::Diagnostic;
use crate::source::SourceId;

const WIDTH: usize = 100;
const INDENT: usize = 4;

/// Formats a parsed file with its comments. `text` is the source the tree and
/// trivia were parsed from (used to tell trailing comments from leading ones).
pub fn format(parsed_file: &File, trivia: &Trivia, text: &str) -> String {
    // The text as `parse` saw it: a lone CR is a line break (and comes out as `\n`).
    let text = crate::source::lone_cr_as_lf(text);
    let mut f = Fmt {
        text: &text,
        trivia,
        next: 0,
    };
    let d = f.file(parsed_file);
    finish(doc::render(&d, WIDTH))
}

/// The canonical text of a tree without comments, e.g. an automaton built by
/// evolution with `Span::DETACHED` spans.
pub fn print(file: &File) -> String {
    format(file, &Trivia::default(), "")
}

/// The canonical text of one expression on one line (a `world(...)` atom
/// in a formula, which prints as one line).
pub fn expr_text(e: &Expr) -> String {
    let trivia = Trivia::default();
    let mut f = Fmt {
        text: "",
        trivia: &trivia,
        next: 0,
    };
    doc::render(&f.expr(e), usize::MAX / 2)
}

impl Formula {
    /// The formula as it is written, one line, operators spaced, parentheses
    /// where the source has them (what `fsac fmt` prints).
    pub fn text(&self) -> String {
        let mut out = String::new();
        // An explicit stack: formulas are bounded (`MAX_FORMULA_NODES`) but
        // this never recurses anyway.
        enum Job<'f> {
            F(&'f Formula),
            S(&'static str),
            O(String),
        }
        let mut stack = vec![Job::F(self)];
        while let Some(job) = stack.pop() {
            match job {
                Job::S(s) => out.push_str(s),
                Job::O(s) => out.push_str(&s),
                Job::F(f) => match &f.kind {
                    FormulaKind::Const(b) => out.push_str(if *b { "true" } else { "false" }),
                    FormulaKind::Timeout => out.push_str("timeout"),
                    FormulaKind::Atom { skill, outcome } => {
                        out.push_str(&skill.name);
                        if let Some(o) = outcome {
                            out.push('.');
                            out.push_str(&o.name);
                        }
                    }
                    FormulaKind::State(path) => {
                        out.push_str("state ");
                        let names: Vec<&str> = path.iter().map(|i| i.name.as_str()).collect();
                        out.push_str(&names.join("."));
                    }
                    FormulaKind::Exit(e) => {
                        out.push_str("exit ");
                        out.push_str(&e.name);
                    }
                    FormulaKind::World(e) => {
                        out.push_str("world(");
                        out.push_str(&expr_text(e));
                        out.push(')');
                    }
                    FormulaKind::Step { op, n } => {
                        out.push_str("step ");
                        out.push_str(op);
                        out.push(' ');
                        out.push_str(&n.text);
                    }
                    FormulaKind::Unary { op, operand } => {
                        let word = match op {
                            LtlUnary::Not => "not ".to_string(),
                            LtlUnary::Always => "always ".to_string(),
                            LtlUnary::Eventually => "eventually ".to_string(),
                            LtlUnary::Never => "never ".to_string(),
                            LtlUnary::Next => "next ".to_string(),
                            LtlUnary::WeakNext => "wnext ".to_string(),
                            LtlUnary::Within(n) => format!("within {} ", n.text),
                        };
                        out.push_str(&word);
                        stack.push(Job::F(operand));
                    }
                    FormulaKind::Binary { op, lhs, rhs } => {
                        stack.push(Job::F(rhs));
                        stack.push(Job::O(format!(" {} ", op.as_str())));
                        stack.push(Job::F(lhs));
                    }
                    FormulaKind::Paren(inner) => {
                        out.push('(');
                        stack.push(Job::S(")"));
                        stack.push(Job::F(inner));
                    }
                },
            }
        }
        out
    }
}

/// Parses and formats `text`; the parse diagnostics if it has errors.
pub fn format_source(source: SourceId, text: &str) -> Result<String, Vec<Diagnostic>> {
    let parsed = super::parse(source, text);
    if parsed.has_errors() {
        return Err(parsed.diagnostics);
    }
    Ok(format(&parsed.file, &parsed.trivia, text))
}

/// One final newline; nothing for an empty file.
fn finish(mut out: String) -> String {
    let trimmed = out.trim_end().len();
    out.truncate(trimmed);
    if !out.is_empty() {
        out.push('\n');
    }
    out
}

/// A line unit: where it starts and ends, and up to where its inner comments are hoisted.
#[derive(Clone, Copy)]
struct Unit {
    start: u32,
    end: u32,
    hoist: u32,
    /// Items: a blank line before it is required (not only kept).
    blank: bool,
}

struct Fmt<'a> {
    text: &'a str,
    trivia: &'a Trivia,
    /// Index of the first comment not printed yet.
    next: usize,
}

fn sep_list(items: Vec<Doc>) -> Vec<Doc> {
    let mut out = Vec::with_capacity(items.len() * 3);
    for (i, item) in items.into_iter().enumerate() {
        if i > 0 {
            out.push(text(","));
            out.push(line());
        }
        out.push(item);
    }
    out
}

/// Items separated by `, `, each break taken only when the next item does not fit.
fn fill_list(items: Vec<Doc>) -> Vec<Doc> {
    let mut out = Vec::with_capacity(items.len() * 3);
    for (i, item) in items.into_iter().enumerate() {
        if i > 0 {
            out.push(text(","));
            out.push(group(line()));
        }
        out.push(item);
    }
    out
}

/// `open items close` on one line, or one item per line with a trailing comma.
fn bracketed(open: &'static str, items: Vec<Doc>, close: &'static str) -> Doc {
    around(open, sep_list(items), close)
}

/// Like [`bracketed`], but broken lists are filled: as many items per line as fit.
fn filled(open: &'static str, items: Vec<Doc>, close: &'static str) -> Doc {
    around(open, fill_list(items), close)
}

/// A separated list between brackets: on one line, or broken inside them
/// with a trailing comma.
fn around(open: &'static str, list: Vec<Doc>, close: &'static str) -> Doc {
    if list.is_empty() {
        return text(format!("{open}{close}"));
    }
    let mut inner = vec![softline()];
    inner.extend(list);
    inner.push(if_break(","));
    group(concat(vec![
        text(open),
        nest(INDENT, concat(inner)),
        softline(),
        text(close),
    ]))
}

fn ident(i: &Ident) -> Doc {
    text(i.name.clone())
}

fn names(ids: &[Ident], sep: &'static str) -> Doc {
    text(
        ids.iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join(sep),
    )
}

fn ty(t: &TypeExpr) -> Doc {
    match t {
        TypeExpr::Real(_) => text("real"),
        TypeExpr::Int(_) => text("int"),
        TypeExpr::Bool(_) => text("bool"),
        TypeExpr::Vector { len, .. } => text(format!("real[{}]", len.text)),
        TypeExpr::Named(i) => ident(i),
        TypeExpr::Array { elem, dims, .. } => {
            let mut parts = vec![ty(elem)];
            for d in dims {
                parts.push(text(format!("[{}]", super::dump::array_len(d))));
            }
            concat(parts)
        }
    }
}

fn range(r: &RangeLit) -> String {
    format!("{}..{}", r.lo.text, r.hi.text)
}

fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        if c == '"' || c == '\\' {
            out.push('\\');
        }
        out.push(c);
    }
    out.push('"');
    out
}

/// True if the expression's first token is `-`, which would join a previous line.
fn starts_with_minus(e: &Expr) -> bool {
    let mut e = e;
    loop {
        match &e.kind {
            ExprKind::Unary {
                op: UnaryOp::Neg, ..
            } => return true,
            ExprKind::Num(n) => return n.text.starts_with('-'),
            ExprKind::Binary { lhs, .. } => e = lhs,
            ExprKind::Method { receiver, .. } => e = receiver,
            ExprKind::Field { expr, .. } | ExprKind::Index { expr, .. } => e = expr,
            _ => return false,
        }
    }
}

/// Start of the first block inside `e`, in source order.
fn first_block(e: &Expr) -> Option<u32> {
    match &e.kind {
        ExprKind::Num(_) | ExprKind::Bool(_) | ExprKind::Str(_) | ExprKind::Name(_) => None,
        ExprKind::Vector(items) => items.iter().find_map(first_block),
        ExprKind::Fill { value, count } => first_block(value).or_else(|| first_block(count)),
        ExprKind::Paren(inner)
        | ExprKind::Unary { expr: inner, .. }
        | ExprKind::Field { expr: inner, .. } => first_block(inner),
        ExprKind::Binary { lhs, rhs, .. } => first_block(lhs).or_else(|| first_block(rhs)),
        ExprKind::Call { args, .. } => args.iter().find_map(|a| first_block(&a.value)),
        ExprKind::Method { receiver, args, .. } => {
            first_block(receiver).or_else(|| args.iter().find_map(|a| first_block(&a.value)))
        }
        ExprKind::Index { expr, index } => first_block(expr).or_else(|| first_block(index)),
        ExprKind::If {
            cond, then_block, ..
        } => first_block(cond).or(Some(then_block.span.start)),
    }
}

fn stmt_unit(s: &Stmt) -> Unit {
    let span = s.span();
    let hoist = match s {
        Stmt::Let {
            value, else_block, ..
        } => first_block(value).or(else_block.as_ref().map(|b| b.span.start)),
        Stmt::Assign { target, value, .. } => first_block(target).or_else(|| first_block(value)),
        Stmt::Return { value, .. } => first_block(value),
        Stmt::Expr { expr, .. } => first_block(expr),
        Stmt::For { iter, hi, body, .. } => first_block(iter)
            .or_else(|| hi.as_ref().and_then(first_block))
            .or(Some(body.span.start)),
        Stmt::Break(_) | Stmt::Continue(_) => None,
    };
    Unit {
        start: span.start,
        end: span.end,
        hoist: hoist.unwrap_or(span.end),
        blank: false,
    }
}

fn expr_unit(e: &Expr) -> Unit {
    Unit {
        start: e.span.start,
        end: e.span.end,
        hoist: first_block(e).unwrap_or(e.span.end),
        blank: false,
    }
}

fn simple_unit(start: u32, end: u32) -> Unit {
    Unit {
        start,
        end,
        hoist: end,
        blank: false,
    }
}

impl<'a> Fmt<'a> {
    // ------------------------------------------------------------ comments

    fn comment(&self, i: usize) -> Option<&'a Comment> {
        self.trivia.comments.get(i)
    }

    /// True if a comment not printed yet starts before `pos`.
    fn has_comment_before(&self, pos: u32) -> bool {
        self.comment(self.next).is_some_and(|c| c.span.start < pos)
    }

    /// Takes the comments that start before `pos`.
    fn take_before(&mut self, pos: u32) -> &'a [Comment] {
        let all: &'a [Comment] = &self.trivia.comments;
        let from = self.next.min(all.len());
        let mut to = from;
        while to < all.len() && all[to].span.start < pos {
            to += 1;
        }
        self.next = to;
        &all[from..to]
    }

    /// Takes the next comment if it starts at or after `end`, before `limit`,
    /// with no line break between: a trailing comment of the unit ending at `end`.
    fn take_trailing(&mut self, end: u32, limit: u32) -> Option<&'a Comment> {
        let c = self.comment(self.next)?;
        if c.span.start < end || c.span.start >= limit {
            return None;
        }
        let between = self.text.get(end as usize..c.span.start as usize)?;
        if between.contains('\n') {
            return None;
        }
        self.next += 1;
        Some(c)
    }

    fn blank(&self, from: u32, to: u32) -> bool {
        blank_between(self.trivia, from, to)
    }

    /// Units one per line with their comments; `close` is where the container
    /// ends (comments before it that no unit took are printed last).
    /// `build` makes the doc of unit `k`.
    fn lines(
        &mut self,
        units: &[Unit],
        close: u32,
        mut build: impl FnMut(&mut Self, usize) -> Doc,
    ) -> Doc {
        let mut parts: Vec<Doc> = Vec::new();
        let mut prev_end: Option<u32> = None;
        for (k, unit) in units.iter().enumerate() {
            let mut required = unit.blank;
            for c in self.take_before(unit.start) {
                self.separate(&mut parts, prev_end, c.span.start, required);
                required = false;
                parts.push(text(c.text.clone()));
                prev_end = Some(c.span.end);
            }
            self.separate(&mut parts, prev_end, unit.start, required);
            for c in self.take_before(unit.hoist) {
                parts.push(text(c.text.clone()));
                parts.push(hard());
            }
            parts.push(build(self, k));
            let limit = units.get(k + 1).map_or(close, |u| u.start);
            match self.take_trailing(unit.end, limit) {
                Some(c) => {
                    parts.push(text(format!(" {}", c.text)));
                    // A line comment ends the line: its group cannot be flat.
                    parts.push(Doc::BreakParent);
                    prev_end = Some(c.span.end);
                }
                None => prev_end = Some(unit.end),
            }
        }
        for c in self.take_before(close) {
            self.separate(&mut parts, prev_end, c.span.start, false);
            parts.push(text(c.text.clone()));
            prev_end = Some(c.span.end);
        }
        concat(parts)
    }

    /// A line break before what starts at `next`, and a blank line if the user
    /// wrote one (or `required`). Nothing before the first line of a container.
    fn separate(&self, parts: &mut Vec<Doc>, prev_end: Option<u32>, next: u32, required: bool) {
        let Some(prev) = prev_end else { return };
        parts.push(hard());
        if required || self.blank(prev, next) {
            parts.push(hard());
        }
    }

    /// `{ units }`, always broken, or `{}` when there is nothing inside.
    fn container(
        &mut self,
        units: &[Unit],
        close: u32,
        build: impl FnMut(&mut Self, usize) -> Doc,
    ) -> Doc {
        if units.is_empty() && !self.has_comment_before(close) {
            return text("{}");
        }
        let body = self.lines(units, close, build);
        concat(vec![
            text("{"),
            nest(INDENT, concat(vec![hard(), body])),
            hard(),
            text("}"),
        ])
    }

    // ------------------------------------------------------------ items

    fn file(&mut self, file: &File) -> Doc {
        let mut units = Vec::with_capacity(file.items.len());
        for (k, item) in file.items.iter().enumerate() {
            let span = item_span(item);
            // `use` lines (and the `project` line above them) stay together.
            let both_use = k > 0
                && matches!(item, Item::Use(_))
                && matches!(file.items[k - 1], Item::Use(_) | Item::Project(_));
            units.push(Unit {
                start: span.start,
                end: span.end,
                hoist: item_hoist(item),
                blank: k > 0 && !both_use,
            });
        }
        self.lines(&units, u32::MAX, |f, k| f.item(&file.items[k]))
    }

    fn item(&mut self, item: &Item) -> Doc {
        match item {
            Item::Project(p) => concat(vec![text("project "), text(quote(&p.path))]),
            Item::Use(u) => {
                let path = names(&u.path, ".");
                let tail = if u.braced {
                    filled("{", u.names.iter().map(ident).collect(), "}")
                } else {
                    names(&u.names, ", ")
                };
                concat(vec![text("use "), path, text("."), tail])
            }
            Item::Const(c) => {
                let mut parts = vec![text("const "), ident(&c.name)];
                if let Some(t) = &c.ty {
                    parts.push(text(": "));
                    parts.push(ty(t));
                }
                parts.push(text(" = "));
                parts.push(self.expr(&c.value));
                concat(parts)
            }
            Item::Type(t) => self.type_item(t),
            Item::Enum(e) => self.enum_item(e),
            Item::Fn(f) => {
                let params = t_fields(&f.params);
                let body = self.body(&f.body).into_doc();
                concat(vec![
                    text("fn "),
                    ident(&f.name),
                    bracketed("(", params, ")"),
                    text(" -> "),
                    ty(&f.ret),
                    text(" "),
                    body,
                ])
            }
            Item::World(w) => {
                let units: Vec<Unit> = w
                    .members
                    .iter()
                    .map(|m| match m {
                        WorldMember::Field { init, span, .. } => Unit {
                            start: span.start,
                            end: span.end,
                            hoist: first_block(init).unwrap_or(span.end),
                            blank: false,
                        },
                        WorldMember::Reject { cond, span } => Unit {
                            start: span.start,
                            end: span.end,
                            hoist: first_block(cond).unwrap_or(span.end),
                            blank: false,
                        },
                    })
                    .collect();
                let body = self.container(&units, w.span.end, |f, k| match &w.members[k] {
                    WorldMember::Field {
                        name, ty: t, init, ..
                    } => concat(vec![
                        ident(name),
                        text(": "),
                        ty(t),
                        text(" = "),
                        f.expr(init),
                    ]),
                    WorldMember::Reject { cond, .. } => {
                        concat(vec![text("reject if "), f.expr(cond)])
                    }
                });
                concat(vec![text("world "), ident(&w.name), text(" "), body])
            }
            Item::Slot(s) => concat(vec![text("slot "), ident(&s.name), text(": "), ty(&s.ty)]),
            Item::Skill(s) => self.skill(s),
            Item::Model(m) => concat(vec![
                text("model "),
                ident(&m.name),
                text(" = "),
                self.expr(&m.value),
            ]),
            Item::Reward(r) => concat(vec![
                text(r.kind.keyword()),
                text(" "),
                ident(&r.name),
                text(" = "),
                self.expr(&r.value),
            ]),
            Item::Evolve(e) => {
                let units: Vec<Unit> = e
                    .settings
                    .iter()
                    .map(|s| simple_unit(s.span.start, s.span.end))
                    .collect();
                let body = self.container(&units, e.span.end, |f, k| {
                    let s = &e.settings[k];
                    let values: Vec<Doc> = s.values.iter().map(|v| f.expr(v)).collect();
                    concat(vec![
                        ident(&s.key),
                        text(": "),
                        nest(INDENT, concat(fill_list(values))),
                    ])
                });
                concat(vec![text("evolve "), ident(&e.name), text(" "), body])
            }
            Item::Fsa(fsa) => self.fsa(fsa),
            Item::Property(p) => concat(vec![
                text(if p.warn {
                    "warn property "
                } else {
                    "property "
                }),
                ident(&p.name),
                text(" = "),
                text(p.formula.text()),
            ]),
        }
    }

    fn enum_item(&mut self, e: &EnumItem) -> Doc {
        let head = concat(vec![text("enum "), ident(&e.name), text(" ")]);
        if self.has_comment_before(e.span.end) {
            // Comments among the variants: one variant per line, each with its comments.
            let units: Vec<Unit> = e
                .variants
                .iter()
                .map(|v| simple_unit(v.span.start, v.span.end))
                .collect();
            let body = self.container(&units, e.span.end, |_, k| ident(&e.variants[k]));
            return concat(vec![head, body]);
        }
        if e.variants.is_empty() {
            return concat(vec![head, text("{}")]);
        }
        let mut inner = vec![line()];
        for (i, v) in e.variants.iter().enumerate() {
            if i > 0 {
                inner.push(text(","));
                inner.push(line());
            }
            inner.push(ident(v));
        }
        concat(vec![
            head,
            group(concat(vec![
                text("{"),
                nest(INDENT, concat(inner)),
                if_break(","),
                line(),
                text("}"),
            ])),
        ])
    }

    fn type_item(&mut self, t: &TypeItem) -> Doc {
        let head = concat(vec![text("type "), ident(&t.name), text(" ")]);
        if self.has_comment_before(t.span.end) {
            // Comments among the fields: one field per line, each with its comments.
            let units: Vec<Unit> = t
                .fields
                .iter()
                .map(|f| simple_unit(f.span.start, f.span.end))
                .collect();
            let body = self.container(&units, t.span.end, |_, k| field(&t.fields[k]));
            return concat(vec![head, body]);
        }
        if t.fields.is_empty() {
            return concat(vec![head, text("{}")]);
        }
        let mut inner = vec![line()];
        for (i, f) in t.fields.iter().enumerate() {
            if i > 0 {
                inner.push(if_flat(","));
                inner.push(line());
            }
            inner.push(field(f));
        }
        concat(vec![
            head,
            group(concat(vec![
                text("{"),
                nest(INDENT, concat(inner)),
                line(),
                text("}"),
            ])),
        ])
    }

    fn skill(&mut self, s: &SkillItem) -> Doc {
        let kw = if s.robot { "robot skill " } else { "skill " };
        let mut head = vec![text(kw), ident(&s.name)];
        if !s.params.is_empty() {
            head.push(bracketed("(", s.params.iter().map(param).collect(), ")"));
        }
        let mut clauses = Vec::new();
        if !s.reads.is_empty() {
            clauses.push(line());
            clauses.push(concat(vec![text("reads "), names(&s.reads, ", ")]));
        }
        if !s.writes.is_empty() {
            clauses.push(line());
            clauses.push(concat(vec![text("writes "), names(&s.writes, ", ")]));
        }
        let outcomes: Vec<String> = s.outcomes.iter().map(|o| o.label()).collect();
        clauses.push(line());
        clauses.push(text(format!("-> {}", outcomes.join(" | "))));
        head.push(nest(INDENT, concat(clauses)));
        match &s.body {
            None => group(concat(head)),
            Some(b) => {
                // When the signature breaks, `{` goes on a line of its own.
                head.push(line());
                let header = group(concat(head));
                match self.body(b) {
                    BodyDoc::Empty => concat(vec![header, text("{}")]),
                    BodyDoc::Lines(inner) => {
                        concat(vec![header, text("{"), inner, hard(), text("}")])
                    }
                }
            }
        }
    }

    /// A function or skill body: always broken, `{}` when empty.
    fn body(&mut self, b: &Block) -> BodyDoc {
        let units = block_units(b);
        if units.is_empty() && !self.has_comment_before(b.span.end) {
            return BodyDoc::Empty;
        }
        let inner = self.block_lines(b, &units);
        BodyDoc::Lines(nest(INDENT, concat(vec![hard(), inner])))
    }

    fn fsa(&mut self, fsa: &FsaItem) -> Doc {
        let head = concat(vec![
            text("fsa "),
            ident(&fsa.name),
            text(" -> "),
            names(&fsa.outcomes, " | "),
            text(" "),
        ]);
        // Header lines, then states; each state's comments up to its first transition are hoisted.
        enum Line<'t> {
            Start,
            Limit(&'t Num),
            Reward(&'t Ident),
            Success,
            Satisfies,
            State(&'t StateDecl),
        }
        let mut lines = vec![Line::Start];
        let mut units = vec![simple_unit(fsa.start.span.start, fsa.start.span.end)];
        if let Some(l) = &fsa.limit {
            lines.push(Line::Limit(l));
            units.push(simple_unit(l.span.start, l.span.end));
        }
        if let Some(r) = &fsa.reward {
            lines.push(Line::Reward(r));
            units.push(simple_unit(r.span.start, r.span.end));
        }
        if let (Some(a), Some(b)) = (fsa.success.first(), fsa.success.last()) {
            lines.push(Line::Success);
            units.push(simple_unit(a.span.start, b.span.end));
        }
        if let (Some(first), Some(last)) = (fsa.satisfies.first(), fsa.satisfies.last()) {
            lines.push(Line::Satisfies);
            units.push(simple_unit(first.span.start, last.span.end));
        }
        for s in &fsa.states {
            lines.push(Line::State(s));
            // Comments in the header (the gene lists) go above the state; those after
            // its `{` stay inside, with the transitions.
            let hoist = s.args.last().map_or(s.skill.span.end, |a| a.span.end);
            units.push(Unit {
                start: s.span.start,
                end: s.span.end,
                hoist,
                blank: false,
            });
        }
        let body = self.container(&units, fsa.span.end, |f, k| match &lines[k] {
            Line::Start => concat(vec![text("start "), ident(&fsa.start)]),
            Line::Limit(n) => text(format!("limit {}", n.text)),
            Line::Reward(r) => concat(vec![text("reward "), ident(r)]),
            Line::Success => concat(vec![text("success "), names(&fsa.success, " | ")]),
            Line::Satisfies => concat(vec![text("satisfies "), names(&fsa.satisfies, ", ")]),
            Line::State(s) => f.state(s),
        });
        concat(vec![head, body])
    }

    fn state(&mut self, s: &StateDecl) -> Doc {
        let mut parts = vec![text("state "), ident(&s.name), text(" = "), ident(&s.skill)];
        if !s.args.is_empty() {
            if s.args.len() == 1 {
                // One gene list hugs the parentheses: `S(brain: [` ... `])`.
                parts.push(text("("));
                parts.push(self.arg(&s.args[0]));
                parts.push(text(")"));
            } else {
                let args: Vec<Doc> = s.args.iter().map(|a| self.arg(a)).collect();
                parts.push(bracketed("(", args, ")"));
            }
        }
        parts.push(text(" "));
        let units: Vec<Unit> = s
            .transitions
            .iter()
            .map(|t| simple_unit(t.span.start, t.span.end))
            .collect();
        parts.push(self.container(&units, s.span.end, |_, k| {
            let t = &s.transitions[k];
            let target = match &t.target {
                Target::State(i) => i.name.clone(),
                Target::Exit(i) => format!("exit {}", i.name),
            };
            text(format!("{} -> {target}", t.outcome.name))
        }));
        concat(parts)
    }

    // ------------------------------------------------------------ bodies

    /// The statements and tail of a block, one per line.
    fn block_lines(&mut self, b: &Block, units: &[Unit]) -> Doc {
        let n = units.len();
        self.lines(units, b.span.end, |f, k| {
            let d = if k < b.stmts.len() {
                f.stmt(&b.stmts[k])
            } else {
                match &b.tail {
                    Some(t) => f.expr(t),
                    None => Doc::Nil,
                }
            };
            let next_minus = k + 1 < n
                && if k + 1 < b.stmts.len() {
                    stmt_starts_with_minus(&b.stmts[k + 1])
                } else {
                    b.tail.as_deref().is_some_and(starts_with_minus)
                };
            if next_minus {
                concat(vec![d, text(";")])
            } else {
                d
            }
        })
    }

    /// A block inside an expression: flat `{ x }` when it has one line and fits
    /// (decided by the enclosing group), broken otherwise.
    fn inline_block(&mut self, b: &Block) -> Doc {
        let units = block_units(b);
        if units.is_empty() && !self.has_comment_before(b.span.end) {
            return text("{}");
        }
        let single = units.len() == 1;
        let inner = self.block_lines(b, &units);
        if single {
            concat(vec![
                text("{"),
                nest(INDENT, concat(vec![line(), inner])),
                line(),
                text("}"),
            ])
        } else {
            concat(vec![
                text("{"),
                nest(INDENT, concat(vec![hard(), inner])),
                hard(),
                text("}"),
            ])
        }
    }

    fn stmt(&mut self, s: &Stmt) -> Doc {
        match s {
            Stmt::Let {
                name,
                value,
                else_block,
                ..
            } => {
                let mut parts = vec![text("let "), ident(name), text(" = "), self.expr(value)];
                if let Some(b) = else_block {
                    parts.push(text(" else "));
                    let block = self.inline_block(b);
                    parts.push(group(block));
                }
                concat(parts)
            }
            Stmt::Assign { target, value, .. } => {
                concat(vec![self.expr(target), text(" = "), self.expr(value)])
            }
            Stmt::Return { value, .. } => concat(vec![text("return "), self.expr(value)]),
            Stmt::Expr { expr, .. } => self.expr(expr),
            Stmt::For {
                var,
                iter,
                hi,
                body,
                ..
            } => {
                let mut parts = vec![text("for "), ident(var), text(" in "), self.expr(iter)];
                if let Some(h) = hi {
                    parts.push(text(".."));
                    parts.push(self.expr(h));
                }
                parts.push(text(" "));
                let block = self.inline_block(body);
                parts.push(group(block));
                concat(parts)
            }
            Stmt::Break(_) => text("break"),
            Stmt::Continue(_) => text("continue"),
        }
    }

    // ------------------------------------------------------------ expressions

    fn expr(&mut self, e: &Expr) -> Doc {
        match &e.kind {
            ExprKind::Num(n) => text(n.text.clone()),
            ExprKind::Bool(b) => text(if *b { "true" } else { "false" }),
            ExprKind::Str(s) => text(quote(s)),
            ExprKind::Name(i) => ident(i),
            ExprKind::Fill { value, count } => concat(vec![
                text("["),
                self.expr(value),
                text("; "),
                self.expr(count),
                text("]"),
            ]),
            ExprKind::Vector(items) => {
                let docs: Vec<Doc> = items.iter().map(|i| self.expr(i)).collect();
                if items.iter().all(is_number) {
                    filled("[", docs, "]")
                } else {
                    bracketed("[", docs, "]")
                }
            }
            ExprKind::Paren(inner) => concat(vec![text("("), self.expr(inner), text(")")]),
            ExprKind::Unary { op, expr } => concat(vec![text(op.as_str()), self.expr(expr)]),
            ExprKind::Binary { op, .. } => {
                // A left-leaning chain of one precedence is one group, broken before each operator.
                let prec = op.precedence();
                let mut rights: Vec<(&BinaryOp, &Expr)> = Vec::new();
                let mut left = e;
                while let ExprKind::Binary { op, lhs, rhs } = &left.kind {
                    if op.precedence() != prec {
                        break;
                    }
                    rights.push((op, rhs));
                    left = lhs;
                }
                let mut parts = vec![self.expr(left)];
                let mut tail = Vec::new();
                for (op, rhs) in rights.into_iter().rev() {
                    tail.push(line());
                    tail.push(text(format!("{} ", op.as_str())));
                    tail.push(self.expr(rhs));
                }
                parts.push(nest(INDENT, concat(tail)));
                group(concat(parts))
            }
            ExprKind::Call { callee, args } => concat(vec![ident(callee), self.args(args)]),
            ExprKind::Method {
                receiver,
                name,
                args,
            } => concat(vec![
                self.expr(receiver),
                text("."),
                ident(name),
                self.args(args),
            ]),
            ExprKind::Field { expr, name } => concat(vec![self.expr(expr), text("."), ident(name)]),
            ExprKind::Index { expr, index } => concat(vec![
                self.expr(expr),
                text("["),
                self.expr(index),
                text("]"),
            ]),
            ExprKind::If { .. } => {
                // The whole chain is one group: all its blocks are flat, or all broken.
                // A chain with `else if` is always broken: one branch per line reads best.
                let mut parts = Vec::new();
                if matches!(&e.kind, ExprKind::If { else_branch: Some(b), .. } if matches!(**b, ElseBranch::If(_)))
                {
                    parts.push(Doc::BreakParent);
                }
                let mut cur = e;
                while let ExprKind::If {
                    cond,
                    then_block,
                    else_branch,
                } = &cur.kind
                {
                    parts.push(text("if "));
                    parts.push(self.expr(cond));
                    parts.push(text(" "));
                    parts.push(self.inline_block(then_block));
                    match else_branch.as_deref() {
                        None => break,
                        Some(ElseBranch::Block(b)) => {
                            parts.push(text(" else "));
                            parts.push(self.inline_block(b));
                            break;
                        }
                        Some(ElseBranch::If(next)) => {
                            parts.push(text(" else "));
                            cur = next;
                        }
                    }
                }
                group(concat(parts))
            }
        }
    }

    fn args(&mut self, args: &[Arg]) -> Doc {
        let docs: Vec<Doc> = args.iter().map(|a| self.arg(a)).collect();
        bracketed("(", docs, ")")
    }

    fn arg(&mut self, a: &Arg) -> Doc {
        match &a.name {
            Some(n) => concat(vec![ident(n), text(": "), self.expr(&a.value)]),
            None => self.expr(&a.value),
        }
    }
}

/// A body's doc: `{}` or its nested lines (the caller adds the braces).
enum BodyDoc {
    Empty,
    Lines(Doc),
}

impl BodyDoc {
    fn into_doc(self) -> Doc {
        match self {
            BodyDoc::Empty => text("{}"),
            BodyDoc::Lines(inner) => concat(vec![text("{"), inner, hard(), text("}")]),
        }
    }
}

fn is_number(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Num(_) => true,
        ExprKind::Unary {
            op: UnaryOp::Neg,
            expr,
        } => matches!(expr.kind, ExprKind::Num(_)),
        _ => false,
    }
}

fn stmt_starts_with_minus(s: &Stmt) -> bool {
    match s {
        Stmt::Assign { target, .. } => starts_with_minus(target),
        Stmt::Expr { expr, .. } => starts_with_minus(expr),
        Stmt::Let { .. }
        | Stmt::Return { .. }
        | Stmt::For { .. }
        | Stmt::Break(_)
        | Stmt::Continue(_) => false,
    }
}

fn block_units(b: &Block) -> Vec<Unit> {
    let mut units: Vec<Unit> = b.stmts.iter().map(stmt_unit).collect();
    if let Some(t) = &b.tail {
        units.push(expr_unit(t));
    }
    units
}

fn field(f: &FieldDecl) -> Doc {
    concat(vec![ident(&f.name), text(": "), ty(&f.ty)])
}

fn t_fields(fs: &[FieldDecl]) -> Vec<Doc> {
    fs.iter().map(field).collect()
}

fn param(p: &SkillParam) -> Doc {
    let t = match &p.ty {
        ParamTy::Real { range: r, .. } => text(format!("real in {}", range(r))),
        ParamTy::Vector { len, range: r, .. } => {
            text(format!("real[{}] in {}", len.text, range(r)))
        }
        ParamTy::Int { range: r, .. } => text(format!("int in {}", range(r))),
        ParamTy::Bool { .. } => text("bool"),
        ParamTy::Named { name, .. } => ident(name),
        ParamTy::Kind { kind, args, .. } => {
            let args: Vec<Doc> = args
                .iter()
                .map(|a| match &a.value {
                    KindValue::Num(n) => text(format!("{}: {}", a.name.name, n.text)),
                    KindValue::Range(r) => text(format!("{}: {}", a.name.name, range(r))),
                })
                .collect();
            concat(vec![ident(kind), bracketed("(", args, ")")])
        }
    };
    concat(vec![ident(&p.name), text(": "), t])
}

/// The span of a whole item (also used by `fsac diff --textconv` and the language server).
pub fn item_span(item: &Item) -> crate::source::Span {
    match item {
        Item::Project(i) => i.span,
        Item::Use(i) => i.span,
        Item::Const(i) => i.span,
        Item::Type(i) => i.span,
        Item::Enum(i) => i.span,
        Item::Fn(i) => i.span,
        Item::World(i) => i.span,
        Item::Slot(i) => i.span,
        Item::Skill(i) => i.span,
        Item::Model(i) => i.span,
        Item::Reward(i) => i.span,
        Item::Evolve(i) => i.span,
        Item::Fsa(i) => i.span,
        Item::Property(i) => i.span,
    }
}

/// Up to where an item's inner comments are hoisted above it: its first line
/// container (body, members) takes the rest.
fn item_hoist(item: &Item) -> u32 {
    match item {
        Item::Project(i) => i.span.end,
        Item::Use(i) => i.span.end,
        Item::Const(i) => first_block(&i.value).unwrap_or(i.span.end),
        Item::Type(i) => i.name.span.end,
        Item::Enum(i) => i.name.span.end,
        Item::Fn(i) => i.body.span.start,
        Item::World(i) => i.name.span.end,
        Item::Slot(i) => i.span.end,
        Item::Skill(i) => i.body.as_ref().map_or(i.span.end, |b| b.span.start),
        Item::Model(i) => first_block(&i.value).unwrap_or(i.span.end),
        Item::Reward(i) => first_block(&i.value).unwrap_or(i.span.end),
        Item::Evolve(i) => i.name.span.end,
        Item::Fsa(i) => i.name.span.end,
        // A formula is one line: its comments go above the item.
        Item::Property(i) => i.span.end,
    }
}
