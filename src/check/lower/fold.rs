//! Constant folding: a node whose operands are constants becomes a constant
//! as the IR is built (`fold`), with the values of the deterministic builtins.

use super::mk;
use crate::check::ir::{self, BinOp, Builtin, UnOp};
use crate::source::Span;

pub(crate) fn konst(values: Vec<f64>, span: Span) -> ir::Expr {
    let width = values.len() as u32;
    mk(ir::ExprKind::Const(values), width, span)
}

fn as_const(e: &ir::Expr) -> Option<&[f64]> {
    match &e.kind {
        ir::ExprKind::Const(v) => Some(v),
        _ => None,
    }
}

pub(super) fn scalar(e: &ir::Expr) -> Option<f64> {
    as_const(e).filter(|v| v.len() == 1).map(|v| v[0])
}

pub(super) fn b2f(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Folds the top node of `e` if its operands are constants.
pub(super) fn fold(e: ir::Expr) -> ir::Expr {
    use ir::ExprKind as K;
    let span = e.span;
    let value: Option<Vec<f64>> = match &e.kind {
        K::Unary { op, expr } => scalar(expr).map(|v| {
            vec![match op {
                UnOp::Neg => -v,
                UnOp::Not => b2f(v == 0.0),
            }]
        }),
        K::Binary { op, lhs, rhs } => match (as_const(lhs), as_const(rhs)) {
            (Some(l), Some(r)) => match op {
                BinOp::Eq => Some(vec![b2f(l == r)]),
                BinOp::Ne => Some(vec![b2f(l != r)]),
                _ if l.len() == 1 && r.len() == 1 => {
                    let (a, b) = (l[0], r[0]);
                    match op {
                        BinOp::Add => Some(a + b),
                        BinOp::Sub => Some(a - b),
                        BinOp::Mul => Some(a * b),
                        BinOp::Div => Some(a / b),
                        // Division by zero is a run-time fault; leave it to the interpreter.
                        BinOp::IntDiv if b != 0.0 => Some((a / b).trunc()),
                        BinOp::Rem if b != 0.0 => Some(a % b),
                        BinOp::Lt => Some(b2f(a < b)),
                        BinOp::Le => Some(b2f(a <= b)),
                        BinOp::Gt => Some(b2f(a > b)),
                        BinOp::Ge => Some(b2f(a >= b)),
                        BinOp::And => Some(b2f(a != 0.0 && b != 0.0)),
                        BinOp::Or => Some(b2f(a != 0.0 || b != 0.0)),
                        _ => None,
                    }
                    .map(|v| vec![v])
                }
                _ => None,
            },
            _ => None,
        },
        K::Pack(parts) => {
            let mut out = Vec::new();
            let mut all = true;
            for p in parts {
                match as_const(p) {
                    Some(v) => out.extend_from_slice(v),
                    None => all = false,
                }
            }
            all.then_some(out)
        }
        K::Extract { expr, offset } => as_const(expr).and_then(|v| {
            let start = *offset as usize;
            v.get(start..start + e.width as usize).map(<[f64]>::to_vec)
        }),
        K::Builtin { func, args } => {
            let vals: Option<Vec<f64>> = args.iter().map(scalar).collect();
            vals.and_then(|v| pure_builtin(*func, &v)).map(|x| vec![x])
        }
        _ => None,
    };
    match value {
        Some(v) if v.len() as u32 == e.width => konst(v, span),
        _ => e,
    }
}

/// The value of a deterministic builtin on constants (random ones are not folded).
fn pure_builtin(func: Builtin, a: &[f64]) -> Option<f64> {
    use Builtin as B;
    Some(match (func, a) {
        (B::Sqrt, [x]) => x.sqrt(),
        (B::Abs, [x]) => x.abs(),
        (B::Sin, [x]) => x.sin(),
        (B::Cos, [x]) => x.cos(),
        (B::Tan, [x]) => x.tan(),
        (B::Exp, [x]) => x.exp(),
        (B::Ln, [x]) => x.ln(),
        (B::Floor, [x]) => x.floor(),
        (B::Ceil, [x]) => x.ceil(),
        (B::Atan2, [y, x]) => y.atan2(*x),
        (B::Pow, [x, y]) => x.powf(*y),
        (B::Hypot, [x, y]) => x.hypot(*y),
        (B::Min, [x, y]) => x.min(*y),
        (B::Max, [x, y]) => x.max(*y),
        (B::Clamp, [x, lo, hi]) => x.max(*lo).min(*hi),
        _ => return None,
    })
}
