//! The meaning of the IR's operators and deterministic builtins on numbers.
//!
//! One home for the checker's constant folder, the inliner and both
//! executors, so that a folded constant is, to the bit, the value the run
//! would compute. Short-circuit control flow (`&&`, `||`), random draws and
//! faults with their spans stay with their callers; here are only values.

use super::{BinOp, Builtin, UnOp};

/// A truth value as the IR stores it.
#[inline(always)]
pub fn bool_f(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Truncating division of two ints; exact through i64 where they fit.
pub fn int_div(a: f64, b: f64) -> f64 {
    const LIM: f64 = 9.0e18;
    if a.fract() == 0.0 && b.fract() == 0.0 && a.abs() < LIM && b.abs() < LIM {
        ((a as i64) / (b as i64)) as f64
    } else {
        (a / b).trunc()
    }
}

/// `op` on two one-number operands. `None`: an integer division or
/// remainder by zero, which is a run-time fault (the caller reports it).
/// `&&` and `||` give the value of both operands evaluated; their
/// short-circuit order is the executors' business.
#[inline(always)]
pub fn binary(op: BinOp, a: f64, b: f64) -> Option<f64> {
    Some(match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::IntDiv | BinOp::Rem if b == 0.0 => return None,
        BinOp::IntDiv => int_div(a, b),
        BinOp::Rem => a % b,
        BinOp::Lt => bool_f(a < b),
        BinOp::Le => bool_f(a <= b),
        BinOp::Gt => bool_f(a > b),
        BinOp::Ge => bool_f(a >= b),
        BinOp::Eq => bool_f(a == b),
        BinOp::Ne => bool_f(a != b),
        BinOp::And => bool_f(a != 0.0 && b != 0.0),
        BinOp::Or => bool_f(a != 0.0 || b != 0.0),
    })
}

#[inline(always)]
pub fn unary(op: UnOp, x: f64) -> f64 {
    match op {
        UnOp::Neg => -x,
        UnOp::Not => bool_f(x == 0.0),
    }
}

/// A deterministic builtin on its arguments (unused ones are ignored);
/// `None` for the random draws, which need the trial's stream.
#[inline(always)]
pub fn math(func: Builtin, a: [f64; 3]) -> Option<f64> {
    let [x, y, z] = a;
    Some(match func {
        Builtin::Sqrt => x.sqrt(),
        Builtin::Abs => x.abs(),
        Builtin::Sin => x.sin(),
        Builtin::Cos => x.cos(),
        Builtin::Tan => x.tan(),
        Builtin::Exp => x.exp(),
        Builtin::Ln => x.ln(),
        Builtin::Floor => x.floor(),
        Builtin::Ceil => x.ceil(),
        Builtin::Atan2 => x.atan2(y),
        Builtin::Pow => x.powf(y),
        Builtin::Hypot => x.hypot(y),
        Builtin::Min => x.min(y),
        Builtin::Max => x.max(y),
        // Not `f64::clamp`, which panics when lo > hi.
        Builtin::Clamp => {
            if x < y {
                y
            } else if x > z {
                z
            } else {
                x
            }
        }
        Builtin::Uniform | Builtin::Normal | Builtin::RandomUnit | Builtin::Chance => return None,
    })
}
