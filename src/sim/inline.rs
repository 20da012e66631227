//! Inlining of small function calls, done once before a program is run.
//!
//! The standard library's helpers (`lerp`, `contains`, `overlaps`,
//! `centered_box`, ...) are single expressions, and a call costs more than
//! their body: a frame, copied arguments, a block. A call is replaced by the
//! callee's expression, with each read of a parameter replaced by the
//! argument, when that cannot change the result:
//!
//! - the callee's body is one expression with no statements anywhere inside
//!   (so no `return`, no local frame of its own);
//! - every argument is cheap and pure (constants, loads, fields, packs and
//!   arithmetic other than `/` on ints and `%`, which can fault), so
//!   evaluating it where the parameter is read, any number of times, gives
//!   the same value, draws nothing and cannot fault.
//!
//! Random draws inside the callee stay in the same order. Other calls stay
//! calls. Arithmetic on two constants is then folded (same bits as at run
//! time). The inlined expression is wrapped in `ExprKind::Inlined` at the
//! call's span, which takes the call's step of the trial (and those of
//! inlined calls in its arguments, which would step while they are
//! computed): every call is a step, so the closures count what the walk of
//! the program as checked counts, and a fault at the budget is at the same
//! call.

use crate::check::ir::ops;
use crate::check::ir::{Base, BinOp, Block, Expr, ExprKind, Function, Program, Stmt, UnOp};
use crate::source::Span;

/// Callee bodies larger than this (in expression nodes) are not copied.
const MAX_BODY_NODES: usize = 400;
/// Passes over the function bodies (each pass inlines one level deeper).
const FN_PASSES: usize = 4;

/// Inlines the calls that qualify, everywhere in `program`.
pub fn inline_calls(program: &mut Program) {
    for _ in 0..FN_PASSES {
        let snapshot = program.fns.clone();
        for f in &mut program.fns {
            block(&mut f.body, &snapshot);
        }
    }
    let fns = &program.fns;
    block(&mut program.world.init, fns);
    for r in &mut program.world.rejects {
        expr(r, fns);
    }
    for s in &mut program.skills {
        if let crate::check::ir::SkillImpl::Body(b) = &mut s.body {
            block(b, fns);
        }
    }
    for r in &mut program.rewards {
        expr(&mut r.body, fns);
    }
}

fn block(b: &mut Block, fns: &[Function]) {
    for s in &mut b.stmts {
        match s {
            Stmt::Let { value, .. }
            | Stmt::WriteSlot { value, .. }
            | Stmt::Return(value)
            | Stmt::Expr(value) => expr(value, fns),
            Stmt::LetElse { else_block, .. } => block(else_block, fns),
            Stmt::Store { index, value, .. } => {
                for step in index {
                    expr(&mut step.index, fns);
                }
                expr(value, fns);
            }
            Stmt::For { lo, hi, body, .. } => {
                expr(lo, fns);
                expr(hi, fns);
                block(body, fns);
            }
            Stmt::Break | Stmt::Continue => {}
        }
    }
    if let Some(t) = &mut b.tail {
        expr(t, fns);
    }
}

/// Inlines inside `e` (children first), then `e` itself if it is a call that qualifies.
fn expr(e: &mut Expr, fns: &[Function]) {
    match &mut e.kind {
        ExprKind::Const(_)
        | ExprKind::Load { .. }
        | ExprKind::Outcome(_)
        | ExprKind::Ending
        | ExprKind::Transitions => {}
        ExprKind::Pack(items)
        | ExprKind::Call { args: items, .. }
        | ExprKind::Builtin { args: items, .. } => {
            for i in items {
                expr(i, fns);
            }
        }
        ExprKind::Extract { expr: x, .. }
        | ExprKind::Unary { expr: x, .. }
        | ExprKind::Classify { input: x, .. }
        | ExprKind::Fill { value: x, .. }
        | ExprKind::Inlined { body: x, .. } => expr(x, fns),
        ExprKind::Index { expr: a, index: b }
        | ExprKind::Binary { lhs: a, rhs: b, .. }
        | ExprKind::Settle {
            input: a, steps: b, ..
        } => {
            expr(a, fns);
            expr(b, fns);
        }
        ExprKind::Coalesce { default, .. } => expr(default, fns),
        ExprKind::If {
            cond,
            then_block,
            else_block,
        } => {
            expr(cond, fns);
            block(then_block, fns);
            if let Some(b) = else_block {
                block(b, fns);
            }
        }
        ExprKind::Block(b) => block(b, fns),
    }
    if let ExprKind::Call { func, args } = &e.kind {
        if let Some(f) = fns.get(func.0 as usize) {
            if let Some(new) = try_inline(f, args, e.width, e.span) {
                *e = new;
            }
        }
    }
    fold(e);
}

/// Folds `fold` through a whole expression (children first).
fn fold_all(e: &mut Expr) {
    match &mut e.kind {
        ExprKind::Pack(items)
        | ExprKind::Call { args: items, .. }
        | ExprKind::Builtin { args: items, .. } => items.iter_mut().for_each(fold_all),
        ExprKind::Extract { expr: x, .. }
        | ExprKind::Unary { expr: x, .. }
        | ExprKind::Classify { input: x, .. }
        | ExprKind::Fill { value: x, .. }
        | ExprKind::Inlined { body: x, .. } => fold_all(x),
        ExprKind::Index { expr: a, index: b }
        | ExprKind::Binary { lhs: a, rhs: b, .. }
        | ExprKind::Settle {
            input: a, steps: b, ..
        } => {
            fold_all(a);
            fold_all(b);
        }
        ExprKind::Coalesce { default, .. } => fold_all(default),
        ExprKind::If {
            cond,
            then_block,
            else_block,
        } => {
            fold_all(cond);
            for b in std::iter::once(then_block).chain(else_block.as_mut()) {
                if let Some(t) = &mut b.tail {
                    fold_all(t);
                }
            }
        }
        ExprKind::Block(b) => {
            if let Some(t) = &mut b.tail {
                fold_all(t);
            }
        }
        _ => {}
    }
    fold(e);
}

/// Replaces arithmetic on two constants by its value: IEEE arithmetic gives
/// the same bits now as at run time. Int division and remainder (which can
/// fault) and everything else are left alone.
fn fold(e: &mut Expr) {
    let c = |x: &Expr| match &x.kind {
        ExprKind::Const(v) if v.len() == 1 && x.width == 1 => Some(v[0]),
        _ => None,
    };
    let v = match &e.kind {
        ExprKind::Unary {
            op: UnOp::Neg,
            expr,
        } => c(expr).map(|a| ops::unary(UnOp::Neg, a)),
        ExprKind::Binary { op, lhs, rhs } if e.width == 1 => match (op, c(lhs), c(rhs)) {
            (BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div, Some(a), Some(b)) => {
                ops::binary(*op, a, b)
            }
            _ => None,
        },
        _ => None,
    };
    if let Some(v) = v {
        e.kind = ExprKind::Const(vec![v]);
    }
}

/// The call of `f` on `args` at `span` as `ExprKind::Inlined`, if it qualifies.
///
/// The marker keeps the call's span: a budget fault, or a fault reported
/// at the expression (a `reject if` that always holds, a reward), points
/// where it did before inlining; faults inside keep the callee's spans.
fn try_inline(f: &Function, args: &[Expr], width: u32, span: Span) -> Option<Expr> {
    if !f.body.stmts.is_empty() {
        return None;
    }
    let tail = f.body.tail.as_deref()?;
    if tail.width != width || nodes(tail) > MAX_BODY_NODES {
        return None;
    }
    // An argument that is itself an inlined call gives its steps first, as
    // it would while the arguments are computed; what is left must be cheap.
    let mut calls = Vec::new();
    let mut plain = Vec::with_capacity(args.len());
    for a in args {
        let a = match &a.kind {
            ExprKind::Inlined { calls: c, body } => {
                calls.extend_from_slice(c);
                body.as_ref()
            }
            _ => a,
        };
        if !cheap(a, 0) {
            return None;
        }
        plain.push(a.clone());
    }
    calls.push(span);
    let mut ranges = Vec::with_capacity(plain.len());
    let mut start = 0u32;
    for a in &plain {
        ranges.push(start);
        start += a.width;
    }
    if start != f.params_width {
        return None;
    }
    let mut body = subst(tail, &plain, &ranges)?;
    // The substituted body may now hold constant operations.
    fold_all(&mut body);
    // Calls at the start of the body step right after this one.
    if let ExprKind::Inlined { calls: c, body: b } = body.kind {
        calls.extend(c);
        body = *b;
    }
    Some(Expr {
        kind: ExprKind::Inlined {
            calls,
            body: Box::new(body),
        },
        width,
        span,
    })
}

/// Pure, cannot fault, draws nothing, and costs a few operations.
fn cheap(e: &Expr, depth: u32) -> bool {
    if depth > 4 {
        return false;
    }
    match &e.kind {
        ExprKind::Const(_) | ExprKind::Load { .. } | ExprKind::Outcome(_) => true,
        ExprKind::Extract { expr, .. } | ExprKind::Unary { expr, .. } => cheap(expr, depth + 1),
        // A fill of a constant was a constant before fills were one node.
        ExprKind::Fill { value, .. } => cheap(value, depth),
        ExprKind::Pack(items) => items.iter().all(|i| cheap(i, depth + 1)),
        ExprKind::Binary { op, lhs, rhs } => {
            !matches!(op, BinOp::IntDiv | BinOp::Rem)
                && cheap(lhs, depth + 1)
                && cheap(rhs, depth + 1)
        }
        // An inlined call (`Inlined`) takes steps, which can fault and must
        // be taken once: never copied to where a parameter is read (an
        // argument that is one gives its steps to the call, `try_inline`).
        _ => false,
    }
}

fn nodes(e: &Expr) -> usize {
    let b = |b: &Block| -> usize {
        b.tail.as_deref().map_or(0, nodes)
            + if b.stmts.is_empty() {
                0
            } else {
                MAX_BODY_NODES
            }
    };
    1 + match &e.kind {
        ExprKind::Pack(v) | ExprKind::Call { args: v, .. } | ExprKind::Builtin { args: v, .. } => {
            v.iter().map(nodes).sum()
        }
        ExprKind::Extract { expr, .. }
        | ExprKind::Unary { expr, .. }
        | ExprKind::Classify { input: expr, .. }
        | ExprKind::Fill { value: expr, .. }
        | ExprKind::Inlined { body: expr, .. } => nodes(expr),
        ExprKind::Index { expr: a, index: c }
        | ExprKind::Binary { lhs: a, rhs: c, .. }
        | ExprKind::Settle {
            input: a, steps: c, ..
        } => nodes(a) + nodes(c),
        ExprKind::Coalesce { default, .. } => nodes(default),
        ExprKind::If {
            cond,
            then_block,
            else_block,
        } => nodes(cond) + b(then_block) + else_block.as_ref().map_or(0, b),
        ExprKind::Block(blk) => b(blk),
        _ => 0,
    }
}

/// The callee expression `e` with its parameter reads replaced by `args`
/// (`ranges[i]` is the offset of argument i among the parameters); `None`
/// if some part cannot be substituted.
fn subst(e: &Expr, args: &[Expr], ranges: &[u32]) -> Option<Expr> {
    let s = |x: &Expr| subst(x, args, ranges);
    let sb = |x: &Expr| subst(x, args, ranges).map(Box::new);
    let kind = match &e.kind {
        ExprKind::Load {
            base: Base::Local,
            offset,
        } => {
            let i = ranges.iter().rposition(|&r| r <= *offset)?;
            let d = offset - ranges[i];
            if d + e.width > args[i].width {
                return None; // a read across two arguments
            }
            return Some(extract_of(args[i].clone(), d, e.width, e.span));
        }
        ExprKind::Extract { expr, offset } => {
            return Some(extract_of(s(expr)?, *offset, e.width, e.span))
        }
        ExprKind::Const(_)
        | ExprKind::Load { .. }
        | ExprKind::Outcome(_)
        | ExprKind::Ending
        | ExprKind::Transitions => e.kind.clone(),
        ExprKind::Pack(items) => ExprKind::Pack(items.iter().map(s).collect::<Option<_>>()?),
        ExprKind::Fill { value, count } => ExprKind::Fill {
            value: sb(value)?,
            count: *count,
        },
        ExprKind::Inlined { calls, body } => ExprKind::Inlined {
            calls: calls.clone(),
            body: sb(body)?,
        },
        ExprKind::Index { expr, index } => ExprKind::Index {
            expr: sb(expr)?,
            index: sb(index)?,
        },
        ExprKind::Unary { op, expr } => ExprKind::Unary {
            op: *op,
            expr: sb(expr)?,
        },
        ExprKind::Binary { op, lhs, rhs } => ExprKind::Binary {
            op: *op,
            lhs: sb(lhs)?,
            rhs: sb(rhs)?,
        },
        ExprKind::Call { func, args: a } => ExprKind::Call {
            func: *func,
            args: a.iter().map(s).collect::<Option<_>>()?,
        },
        ExprKind::Builtin { func, args: a } => ExprKind::Builtin {
            func: *func,
            args: a.iter().map(s).collect::<Option<_>>()?,
        },
        ExprKind::Settle {
            param,
            input,
            steps,
        } => ExprKind::Settle {
            param: *param,
            input: sb(input)?,
            steps: sb(steps)?,
        },
        ExprKind::Classify { model, input } => ExprKind::Classify {
            model: *model,
            input: sb(input)?,
        },
        ExprKind::Coalesce { slot, default } => ExprKind::Coalesce {
            slot: *slot,
            default: sb(default)?,
        },
        ExprKind::If {
            cond,
            then_block,
            else_block,
        } => ExprKind::If {
            cond: sb(cond)?,
            then_block: subst_block(then_block, args, ranges)?,
            else_block: match else_block {
                Some(b) => Some(subst_block(b, args, ranges)?),
                None => None,
            },
        },
        ExprKind::Block(b) => ExprKind::Block(subst_block(b, args, ranges)?),
    };
    Some(Expr {
        kind,
        width: e.width,
        span: e.span,
    })
}

fn subst_block(b: &Block, args: &[Expr], ranges: &[u32]) -> Option<Block> {
    if !b.stmts.is_empty() {
        return None;
    }
    let tail = match &b.tail {
        Some(t) => Some(Box::new(subst(t, args, ranges)?)),
        None => None,
    };
    Some(Block {
        stmts: Vec::new(),
        tail,
        span: b.span,
    })
}

/// `width` values at `d` inside `inner`, folded where the shape allows.
fn extract_of(inner: Expr, d: u32, width: u32, span: Span) -> Expr {
    if d == 0 && width == inner.width {
        return inner;
    }
    let inner_shape = (inner.width, inner.span);
    match inner.kind {
        ExprKind::Load { base, offset } => Expr {
            kind: ExprKind::Load {
                base,
                offset: offset + d,
            },
            width,
            span,
        },
        ExprKind::Const(v) if (d + width) as usize <= v.len() => Expr {
            kind: ExprKind::Const(v[d as usize..(d + width) as usize].to_vec()),
            width,
            span,
        },
        ExprKind::Extract { expr, offset } => extract_of(*expr, offset + d, width, span),
        // Within one copy of a fill's value (the value is an argument, so
        // pure: taking it once or for the whole fill is the same).
        ExprKind::Fill { value, .. }
            if value.width > 0 && d % value.width + width <= value.width =>
        {
            let w = value.width;
            extract_of(*value, d % w, width, span)
        }
        ExprKind::Pack(items) => {
            let mut start = 0u32;
            let mut hit = None;
            for (i, it) in items.iter().enumerate() {
                if start <= d && d + width <= start + it.width {
                    hit = Some((i, start));
                    break;
                }
                start += it.width;
            }
            match hit {
                Some((i, s)) => {
                    let item = items
                        .into_iter()
                        .nth(i)
                        .unwrap_or_else(|| unreachable_item(span));
                    extract_of(item, d - s, width, span)
                }
                None => extract_node(ExprKind::Pack(items), inner_shape, d, width, span),
            }
        }
        kind => extract_node(kind, inner_shape, d, width, span),
    }
}

/// `width` values at `d` inside a value of `kind` and the given (width, span).
fn extract_node(kind: ExprKind, (iw, ispan): (u32, Span), d: u32, width: u32, span: Span) -> Expr {
    Expr {
        kind: ExprKind::Extract {
            expr: Box::new(Expr {
                kind,
                width: iw,
                span: ispan,
            }),
            offset: d,
        },
        width,
        span,
    }
}

/// Never used: `nth(i)` of a found index always exists. An empty constant
/// keeps this total without a panic.
fn unreachable_item(span: Span) -> Expr {
    Expr {
        kind: ExprKind::Const(Vec::new()),
        width: 0,
        span,
    }
}
