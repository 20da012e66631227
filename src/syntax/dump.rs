//! A compact, span-free listing of a syntax tree, for snapshots and tree comparisons.
//!
//! One line per item, member and statement; expressions as S-expressions.
//! Spans and ExprIds are left out on purpose, so two trees that differ only
//! in layout dump to the same text (the formatter's round-trip tests use this).

use super::ast::*;
use std::fmt::Write;

/// Lists `file`, one line per item, member and statement.
pub fn dump(file: &File) -> String {
    let mut out = String::new();
    for item in &file.items {
        item_(&mut out, item);
    }
    out
}

fn line(out: &mut String, indent: usize, text: &str) {
    for _ in 0..indent {
        out.push_str("  ");
    }
    out.push_str(text);
    out.push('\n');
}

fn names(ids: &[Ident]) -> String {
    ids.iter()
        .map(|i| i.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

fn ty(t: &TypeExpr) -> String {
    match t {
        TypeExpr::Real(_) => "real".into(),
        TypeExpr::Int(_) => "int".into(),
        TypeExpr::Bool(_) => "bool".into(),
        TypeExpr::Vector { len, .. } => format!("real[{}]", len.text),
        TypeExpr::Named(i) => i.name.clone(),
        TypeExpr::Array { elem, dims, .. } => {
            let mut s = ty(elem);
            for d in dims {
                s.push_str(&format!("[{}]", array_len(d)));
            }
            s
        }
    }
}

pub(crate) fn array_len(d: &ArrayLen) -> &str {
    match d {
        ArrayLen::Num(n) => &n.text,
        ArrayLen::Const(i) => &i.name,
    }
}

fn fields(fs: &[FieldDecl]) -> String {
    fs.iter()
        .map(|f| format!("{}: {}", f.name.name, ty(&f.ty)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn range(r: &RangeLit) -> String {
    format!("{}..{}", r.lo.text, r.hi.text)
}

fn item_(out: &mut String, item: &Item) {
    match item {
        Item::Project(p) => line(out, 0, &format!("project {:?}", p.path)),
        Item::Use(u) => {
            let path = names(&u.path).replace(", ", ".");
            let ns = if u.braced {
                format!("{{{}}}", names(&u.names))
            } else {
                names(&u.names)
            };
            line(out, 0, &format!("use {path} {ns}"));
        }
        Item::Const(c) => {
            let t =
                c.ty.as_ref()
                    .map(|t| format!(": {}", ty(t)))
                    .unwrap_or_default();
            line(
                out,
                0,
                &format!("const {}{t} = {}", c.name.name, expr(&c.value)),
            );
        }
        Item::Type(t) => line(
            out,
            0,
            &format!("type {} {{{}}}", t.name.name, fields(&t.fields)),
        ),
        Item::Enum(e) => line(
            out,
            0,
            &format!(
                "enum {} {{{}}}",
                e.name.name,
                e.variants
                    .iter()
                    .map(|v| v.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ),
        Item::Fn(f) => {
            line(
                out,
                0,
                &format!(
                    "fn {}({}) -> {}",
                    f.name.name,
                    fields(&f.params),
                    ty(&f.ret)
                ),
            );
            block_lines(out, 1, &f.body);
        }
        Item::World(w) => {
            line(out, 0, &format!("world {}", w.name.name));
            for m in &w.members {
                match m {
                    WorldMember::Field {
                        name, ty: t, init, ..
                    } => line(
                        out,
                        1,
                        &format!("field {}: {} = {}", name.name, ty(t), expr(init)),
                    ),
                    WorldMember::Reject { cond, .. } => {
                        line(out, 1, &format!("reject {}", expr(cond)))
                    }
                }
            }
        }
        Item::Slot(s) => line(out, 0, &format!("slot {}: {}", s.name.name, ty(&s.ty))),
        Item::Skill(s) => {
            let params = s
                .params
                .iter()
                .map(|p| {
                    let t = match &p.ty {
                        ParamTy::Real { range: r, .. } => format!("real in {}", range(r)),
                        ParamTy::Vector { len, range: r, .. } => {
                            format!("real[{}] in {}", len.text, range(r))
                        }
                        ParamTy::Int { range: r, .. } => format!("int in {}", range(r)),
                        ParamTy::Bool { .. } => "bool".to_string(),
                        ParamTy::Named { name, .. } => name.name.clone(),
                        ParamTy::Kind { kind, args, .. } => {
                            let args = args
                                .iter()
                                .map(|a| match &a.value {
                                    KindValue::Num(n) => format!("{}: {}", a.name.name, n.text),
                                    KindValue::Range(r) => format!("{}: {}", a.name.name, range(r)),
                                })
                                .collect::<Vec<_>>()
                                .join(", ");
                            format!("{}({args})", kind.name)
                        }
                    };
                    format!("{}: {t}", p.name.name)
                })
                .collect::<Vec<_>>()
                .join(", ");
            let outcomes = s
                .outcomes
                .iter()
                .map(|o| o.label())
                .collect::<Vec<_>>()
                .join(" | ");
            line(
                out,
                0,
                &format!(
                    "{}skill {}({params}) reads [{}] writes [{}] -> {outcomes}",
                    if s.robot { "robot " } else { "" },
                    s.name.name,
                    names(&s.reads),
                    names(&s.writes)
                ),
            );
            match &s.body {
                Some(b) => block_lines(out, 1, b),
                None => line(out, 1, "(no body)"),
            }
        }
        Item::Model(m) => line(
            out,
            0,
            &format!("model {} = {}", m.name.name, expr(&m.value)),
        ),
        Item::Reward(r) => line(
            out,
            0,
            &format!("{} {} = {}", r.kind.keyword(), r.name.name, expr(&r.value)),
        ),
        Item::Property(p) => line(
            out,
            0,
            &format!(
                "{}property {} = {}",
                if p.warn { "warn " } else { "" },
                p.name.name,
                formula_tree(&p.formula)
            ),
        ),
        Item::Evolve(e) => {
            line(out, 0, &format!("evolve {}", e.name.name));
            for s in &e.settings {
                let vs = s.values.iter().map(expr).collect::<Vec<_>>().join(", ");
                line(out, 1, &format!("setting {}: {vs}", s.key.name));
            }
        }
        Item::Fsa(f) => {
            line(
                out,
                0,
                &format!(
                    "fsa {} -> {}",
                    f.name.name,
                    names(&f.outcomes).replace(", ", " | ")
                ),
            );
            line(out, 1, &format!("start {}", f.start.name));
            if let Some(l) = &f.limit {
                line(out, 1, &format!("limit {}", l.text));
            }
            if let Some(r) = &f.reward {
                line(out, 1, &format!("reward {}", r.name));
            }
            if !f.success.is_empty() {
                line(
                    out,
                    1,
                    &format!("success {}", names(&f.success).replace(", ", " | ")),
                );
            }
            if !f.satisfies.is_empty() {
                line(out, 1, &format!("satisfies {}", names(&f.satisfies)));
            }
            for s in &f.states {
                line(
                    out,
                    1,
                    &format!(
                        "state {} = {}({})",
                        s.name.name,
                        s.skill.name,
                        args(&s.args)
                    ),
                );
                for t in &s.transitions {
                    let target = match &t.target {
                        Target::State(s) => s.name.clone(),
                        Target::Exit(e) => format!("exit {}", e.name),
                    };
                    line(out, 2, &format!("{} -> {target}", t.outcome.name));
                }
            }
        }
    }
}

fn block_lines(out: &mut String, indent: usize, b: &Block) {
    for s in &b.stmts {
        match s {
            Stmt::Let {
                name,
                value,
                else_block,
                ..
            } => {
                line(out, indent, &format!("let {} = {}", name.name, expr(value)));
                if let Some(b) = else_block {
                    line(out, indent + 1, "else");
                    block_lines(out, indent + 2, b);
                }
            }
            Stmt::Assign { target, value, .. } => line(
                out,
                indent,
                &format!("assign {} = {}", expr(target), expr(value)),
            ),
            Stmt::Return { value, .. } => line(out, indent, &format!("return {}", expr(value))),
            Stmt::Expr { expr: e, .. } => line(out, indent, &format!("expr {}", expr(e))),
            Stmt::For {
                var,
                iter,
                hi,
                body,
                ..
            } => {
                let over = match hi {
                    Some(h) => format!("{}..{}", expr(iter), expr(h)),
                    None => expr(iter),
                };
                line(out, indent, &format!("for {} in {over}", var.name));
                block_lines(out, indent + 1, body);
            }
            Stmt::Break(_) => line(out, indent, "break"),
            Stmt::Continue(_) => line(out, indent, "continue"),
        }
    }
    if let Some(t) = &b.tail {
        line(out, indent, &format!("tail {}", expr(t)));
    }
}

fn args(args: &[Arg]) -> String {
    args.iter()
        .map(|a| match &a.name {
            Some(n) => format!("{}: {}", n.name, expr(&a.value)),
            None => expr(&a.value),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn inline_block(b: &Block) -> String {
    let mut parts = Vec::new();
    for s in &b.stmts {
        parts.push(match s {
            Stmt::Let {
                name,
                value,
                else_block,
                ..
            } => match else_block {
                Some(e) => format!(
                    "let {} = {} else {}",
                    name.name,
                    expr(value),
                    inline_block(e)
                ),
                None => format!("let {} = {}", name.name, expr(value)),
            },
            Stmt::Assign { target, value, .. } => format!("{} = {}", expr(target), expr(value)),
            Stmt::Return { value, .. } => format!("return {}", expr(value)),
            Stmt::Expr { expr: e, .. } => format!("expr {}", expr(e)),
            Stmt::For {
                var,
                iter,
                hi,
                body,
                ..
            } => match hi {
                Some(h) => format!(
                    "for {} in {}..{} {}",
                    var.name,
                    expr(iter),
                    expr(h),
                    inline_block(body)
                ),
                None => format!("for {} in {} {}", var.name, expr(iter), inline_block(body)),
            },
            Stmt::Break(_) => "break".into(),
            Stmt::Continue(_) => "continue".into(),
        });
    }
    if let Some(t) = &b.tail {
        parts.push(expr(t));
    }
    format!("{{{}}}", parts.join("; "))
}

/// An expression as an S-expression: `(+ a (* b c))`.
fn expr(e: &Expr) -> String {
    let mut s = String::new();
    expr_into(&mut s, e);
    s
}

fn expr_into(s: &mut String, e: &Expr) {
    match &e.kind {
        ExprKind::Num(n) => s.push_str(&n.text),
        ExprKind::Bool(b) => {
            let _ = write!(s, "{b}");
        }
        ExprKind::Str(t) => {
            let _ = write!(s, "{t:?}");
        }
        ExprKind::Name(i) => s.push_str(&i.name),
        ExprKind::Fill { value, count } => {
            s.push('[');
            expr_into(s, value);
            s.push_str("; ");
            expr_into(s, count);
            s.push(']');
        }
        ExprKind::Vector(items) => {
            s.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    s.push(' ');
                }
                expr_into(s, item);
            }
            s.push(']');
        }
        ExprKind::Paren(inner) => {
            s.push_str("(paren ");
            expr_into(s, inner);
            s.push(')');
        }
        ExprKind::Unary { op, expr } => {
            s.push_str(if *op == UnaryOp::Neg {
                "(neg "
            } else {
                "(not "
            });
            expr_into(s, expr);
            s.push(')');
        }
        ExprKind::Binary { op, lhs, rhs } => {
            let _ = write!(s, "({} ", op.as_str());
            expr_into(s, lhs);
            s.push(' ');
            expr_into(s, rhs);
            s.push(')');
        }
        ExprKind::Call { callee, args: a } => {
            let _ = write!(s, "(call {}", callee.name);
            if !a.is_empty() {
                let _ = write!(s, " {}", args(a));
            }
            s.push(')');
        }
        ExprKind::Method {
            receiver,
            name,
            args: a,
        } => {
            s.push_str("(method ");
            expr_into(s, receiver);
            let _ = write!(s, " {}", name.name);
            if !a.is_empty() {
                let _ = write!(s, " {}", args(a));
            }
            s.push(')');
        }
        ExprKind::Field { expr, name } => {
            s.push_str("(. ");
            expr_into(s, expr);
            let _ = write!(s, " {})", name.name);
        }
        ExprKind::Index { expr, index } => {
            s.push_str("(index ");
            expr_into(s, expr);
            s.push(' ');
            expr_into(s, index);
            s.push(')');
        }
        ExprKind::If {
            cond,
            then_block,
            else_branch,
        } => {
            s.push_str("(if ");
            expr_into(s, cond);
            let _ = write!(s, " {}", inline_block(then_block));
            match else_branch.as_deref() {
                Some(ElseBranch::Block(b)) => {
                    let _ = write!(s, " else {}", inline_block(b));
                }
                Some(ElseBranch::If(e)) => {
                    s.push_str(" else ");
                    expr_into(s, e);
                }
                None => {}
            }
            s.push(')');
        }
    }
}

/// A formula with every operator's operands in brackets, so the dump shows
/// how precedence grouped it (depth bounded by the parser).
pub fn formula_tree(f: &Formula) -> String {
    match &f.kind {
        FormulaKind::Unary { op, operand } => {
            let word = match op {
                LtlUnary::Not => "not".to_string(),
                LtlUnary::Always => "always".to_string(),
                LtlUnary::Eventually => "eventually".to_string(),
                LtlUnary::Never => "never".to_string(),
                LtlUnary::Next => "next".to_string(),
                LtlUnary::WeakNext => "wnext".to_string(),
                LtlUnary::Within(n) => format!("within {}", n.text),
            };
            format!("{word}[{}]", formula_tree(operand))
        }
        FormulaKind::Binary { op, lhs, rhs } => {
            format!(
                "[{} {} {}]",
                formula_tree(lhs),
                op.as_str(),
                formula_tree(rhs)
            )
        }
        FormulaKind::Paren(inner) => formula_tree(inner),
        _ => f.text(),
    }
}
