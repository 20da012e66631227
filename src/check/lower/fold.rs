//! Constant folding: a node whose operands are constants becomes a constant
//! as the IR is built (`fold`). The values are `ir::ops`', the executors'
//! own, so a folded constant is what the run would have computed. A fill of
//! a constant (`[0.0; 65536]`) stays one `Fill` node; it counts as a
//! constant operand, spelled out only when an operation on it is folded.

use super::mk;
use crate::check::ir::ops::{self, bool_f};
use crate::check::ir::{self, BinOp};
use crate::source::Span;
use std::borrow::Cow;

pub(crate) fn konst(values: Vec<f64>, span: Span) -> ir::Expr {
    let width = values.len() as u32;
    mk(ir::ExprKind::Const(values), width, span)
}

/// The values of a constant, or of a fill of one (nested fills too).
fn as_const(e: &ir::Expr) -> Option<Cow<'_, [f64]>> {
    match &e.kind {
        ir::ExprKind::Const(v) => Some(Cow::Borrowed(v)),
        ir::ExprKind::Fill { value, count } => {
            as_const(value).map(|v| Cow::Owned(v.repeat(*count as usize)))
        }
        _ => None,
    }
}

/// Whether `e` is a constant or a fill of one.
pub(super) fn is_const(e: &ir::Expr) -> bool {
    match &e.kind {
        ir::ExprKind::Const(_) => true,
        ir::ExprKind::Fill { value, .. } => is_const(value),
        _ => false,
    }
}

/// The values of a constant expression (a `const` item's), spelled out.
pub(super) fn const_values(e: &ir::Expr) -> Option<Vec<f64>> {
    as_const(e).map(Cow::into_owned)
}

pub(super) fn scalar(e: &ir::Expr) -> Option<f64> {
    as_const(e).filter(|v| v.len() == 1).map(|v| v[0])
}

/// Folds the top node of `e` if its operands are constants.
pub(super) fn fold(e: ir::Expr) -> ir::Expr {
    use ir::ExprKind as K;
    let span = e.span;
    let value: Option<Vec<f64>> = match &e.kind {
        K::Unary { op, expr } => scalar(expr).map(|v| vec![ops::unary(*op, v)]),
        K::Binary { op, lhs, rhs } => match (as_const(lhs), as_const(rhs)) {
            (Some(l), Some(r)) => match op {
                BinOp::Eq => Some(vec![bool_f(l[..] == r[..])]),
                BinOp::Ne => Some(vec![bool_f(l[..] != r[..])]),
                // Division by zero is a run-time fault (`None`): left to the run.
                _ if l.len() == 1 && r.len() == 1 && e.width == 1 => {
                    ops::binary(*op, l[0], r[0]).map(|v| vec![v])
                }
                // Element-wise on arrays, as the executors compute it.
                _ => {
                    let mut v = [&l[..], &r[..]].concat();
                    ops::elementwise(*op, &mut v, 0, l.len()).map(|()| v)
                }
            },
            _ => None,
        },
        K::Pack(parts) => {
            let mut out = Vec::new();
            let mut all = true;
            for p in parts {
                match as_const(p) {
                    Some(v) => out.extend_from_slice(&v),
                    None => all = false,
                }
            }
            all.then_some(out)
        }
        K::Extract { expr, offset } => as_const(expr).and_then(|v| {
            let start = *offset as usize;
            v.get(start..start + e.width as usize).map(<[f64]>::to_vec)
        }),
        K::Builtin { func, args } if func.over_arrays() => {
            let consts: Option<Vec<Cow<'_, [f64]>>> = args.iter().map(as_const).collect();
            consts.and_then(|c| {
                let (a, b) = (c.first()?, c.get(1).map_or(&[][..], |b| &b[..]));
                ops::reduce(*func, a, b).map(|v| vec![v])
            })
        }
        // Random draws are never folded (`ops::math` gives `None`).
        K::Builtin { func, args } if func.arity() == Some(args.len()) => {
            let mut a = [0.0; 3];
            let mut all = true;
            for (slot, arg) in a.iter_mut().zip(args) {
                match scalar(arg) {
                    Some(v) => *slot = v,
                    None => all = false,
                }
            }
            all.then(|| ops::math(*func, a)).flatten().map(|x| vec![x])
        }
        _ => None,
    };
    match value {
        Some(v) if v.len() as u32 == e.width => konst(v, span),
        _ => e,
    }
}
