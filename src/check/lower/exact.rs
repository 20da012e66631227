//! Integers stay exact: an `int` is an `f64` at run time, which holds every
//! integer in ±2^53 and rounds beyond; and integer division used as a real.
//!
//! An `int` literal or a folded `int` constant outside ±2^53 is an error
//! (E0219): there it would silently equal its neighbour. Values computed at
//! run time are not checked; they round as reals (docs/language.md).
//! An `int / int` that feeds a real computation truncates first, which is
//! rarely what was meant (W0201).

use super::fold::scalar;
use super::unparen;
use crate::check::ir::{self, BinOp};
use crate::check::resolve::Checker;
use crate::check::ty::Ty;
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, BinaryOp, ExprKind};

/// The largest integer from which every smaller one is an exact `f64`: 2^53.
pub(crate) const MAX_EXACT_INT: u64 = 1 << 53;

/// E0219 for an `int` literal beyond 2^53 (a literal has no sign; `-` is an operator).
pub(super) fn literal(num: &ast::Num, span: Span) -> Option<Diagnostic> {
    // Beyond i64 the syntax layer has reported it (E0003).
    let exact = num
        .text
        .parse::<i64>()
        .map_or(true, |v| v as u64 <= MAX_EXACT_INT);
    (!exact).then(|| {
        Diagnostic::new(
            Code::IntOutOfRange,
            format!("the integer `{}` is larger than 2^53", num.text),
        )
        .at(span, "not exact as an `int`")
        .with_help(format!(
            "`int`s are exact within ±{MAX_EXACT_INT}; for a larger number write a `real` such as `{}.0`",
            num.text
        ))
    })
}

/// E0219 for `int` arithmetic on constants whose exact result leaves ±2^53
/// (the folded `f64` would have rounded it, so it is computed again exactly).
pub(super) fn folded(op: BinOp, l: &ir::Expr, r: &ir::Expr, span: Span) -> Option<Diagnostic> {
    let (l, r) = (scalar(l)? as i128, scalar(r)? as i128);
    let exact = match op {
        BinOp::Add => l + r,
        BinOp::Sub => l - r,
        BinOp::Mul => l.checked_mul(r)?,
        // |a / b| and |a % b| are at most |a|: they cannot leave the range.
        _ => return None,
    };
    (exact.unsigned_abs() > u128::from(MAX_EXACT_INT)).then(|| {
        Diagnostic::new(
            Code::IntOutOfRange,
            format!("this `int` constant is {exact}, outside ±2^53"),
        )
        .at(span, "would round as an `int`")
        .with_help(format!(
            "`int`s are exact within ±{MAX_EXACT_INT}; compute with `real`s (`1.0 * a`) if rounding is acceptable"
        ))
    })
}

/// `a / b` of two `int`s (parentheses aside), as the checker types it.
fn int_division(e: &ast::Expr, ty: &Ty) -> Option<Span> {
    let e = unparen(e);
    match &e.kind {
        ExprKind::Binary {
            op: BinaryOp::Div, ..
        } if *ty == Ty::Int => Some(e.span),
        _ => None,
    }
}

impl Checker<'_> {
    /// W0201 if `e`, of type `found`, is an integer division used where a
    /// `real` is wanted: as an operand beside a `real`, or a `real` value.
    pub(super) fn warn_int_division(&mut self, want: &Ty, found: &Ty, e: &ast::Expr) {
        if *want != Ty::Real {
            return;
        }
        let Some(span) = int_division(e, found) else {
            return;
        };
        let d = Diagnostic::new(
            Code::IntDivisionAsReal,
            "an integer division used as a real: the fraction is dropped first",
        )
        .at(span, "`int / int` rounds toward zero")
        .with_help(
            "divide as reals by making one side a `real`: `1.0 * a / b`, or a literal such as `2.0`",
        );
        self.report(d);
    }
}
