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
/// `None` when dividing by zero, which is a run-time fault.
#[inline(always)]
pub fn int_div(a: f64, b: f64) -> Option<f64> {
    const LIM: f64 = 9.0e18;
    if b == 0.0 {
        None
    } else if a.fract() == 0.0 && b.fract() == 0.0 && a.abs() < LIM && b.abs() < LIM {
        Some(((a as i64) / (b as i64)) as f64)
    } else {
        Some((a / b).trunc())
    }
}

/// The remainder with the sign of the dividend (as Rust's `%`); `None` by zero.
#[inline(always)]
pub fn rem(a: f64, b: f64) -> Option<f64> {
    if b == 0.0 {
        None
    } else {
        Some(a % b)
    }
}

/// One function per operator that cannot fail, so that an executor that
/// fixes the operator when it builds its code calls exactly one of them.
macro_rules! infallible {
    ($($(#[$doc:meta])* $name:ident($a:ident, $b:ident) = $body:expr;)*) => {
        $(
            $(#[$doc])*
            #[inline(always)]
            pub fn $name($a: f64, $b: f64) -> f64 {
                $body
            }
        )*
    };
}

infallible! {
    add(a, b) = a + b;
    sub(a, b) = a - b;
    mul(a, b) = a * b;
    /// Real division (IEEE: by zero gives an infinity or NaN).
    div(a, b) = a / b;
    lt(a, b) = bool_f(a < b);
    le(a, b) = bool_f(a <= b);
    gt(a, b) = bool_f(a > b);
    ge(a, b) = bool_f(a >= b);
    eq(a, b) = bool_f(a == b);
    ne(a, b) = bool_f(a != b);
    /// `&&` on two evaluated operands (the executors short-circuit).
    and(a, b) = bool_f(a != 0.0 && b != 0.0);
    /// `||` on two evaluated operands (the executors short-circuit).
    or(a, b) = bool_f(a != 0.0 || b != 0.0);
}

/// `op` on two one-number operands. `None`: an integer division or
/// remainder by zero, which is a run-time fault (the caller reports it).
#[inline(always)]
pub fn binary(op: BinOp, a: f64, b: f64) -> Option<f64> {
    Some(match op {
        BinOp::Add => add(a, b),
        BinOp::Sub => sub(a, b),
        BinOp::Mul => mul(a, b),
        BinOp::Div => div(a, b),
        BinOp::IntDiv => return int_div(a, b),
        BinOp::Rem => return rem(a, b),
        BinOp::Lt => lt(a, b),
        BinOp::Le => le(a, b),
        BinOp::Gt => gt(a, b),
        BinOp::Ge => ge(a, b),
        BinOp::Eq => eq(a, b),
        BinOp::Ne => ne(a, b),
        BinOp::And => and(a, b),
        BinOp::Or => or(a, b),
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
        Builtin::Exp => crate::detmath::exp(x),
        Builtin::Ln => x.ln(),
        Builtin::Floor => x.floor(),
        Builtin::Ceil => x.ceil(),
        Builtin::Atan2 => crate::detmath::atan2(x, y),
        Builtin::Pow => x.powf(y),
        Builtin::Hypot => crate::detmath::hypot(x, y),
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
        Builtin::Trunc => x.trunc(),
        Builtin::Round => x.round(),
        Builtin::Uniform
        | Builtin::Normal
        | Builtin::RandomUnit
        | Builtin::Chance
        | Builtin::UniformInt => return None,
        // Over whole arrays (`reduce`).
        _ => return None,
    })
}

/// A builtin over whole arrays (`Builtin::over_arrays`) on the array `a`
/// (and `b`, `Dot`'s second). Left to right, from the first element, so a
/// sum is the one `a[0] + a[1] + ...` would give; min and max are the
/// two-argument builtins', the arg forms give the first index of the
/// extreme. `None`: not such a builtin, an empty array, or arrays of
/// different lengths (malformed IR: the checker never lowers one).
pub fn reduce(func: Builtin, a: &[f64], b: &[f64]) -> Option<f64> {
    let (&first, rest) = a.split_first()?;
    let arg = |better: fn(f64, f64) -> bool| {
        let mut best = 0;
        for (i, &x) in a.iter().enumerate().skip(1) {
            if better(x, a[best]) {
                best = i;
            }
        }
        best as f64
    };
    Some(match func {
        Builtin::Sum => rest.iter().fold(first, |s, &x| add(s, x)),
        Builtin::MinOf => rest.iter().fold(first, |s, &x| s.min(x)),
        Builtin::MaxOf => rest.iter().fold(first, |s, &x| s.max(x)),
        Builtin::ArgMin => arg(|x, best| x < best),
        Builtin::ArgMax => arg(|x, best| x > best),
        Builtin::Any => bool_f(a.iter().any(|&x| x != 0.0)),
        Builtin::All => bool_f(a.iter().all(|&x| x != 0.0)),
        Builtin::Count => a.iter().filter(|&&x| x != 0.0).count() as f64,
        Builtin::Dot => return dot(a, b),
        Builtin::Norm => dot(a, a)?.sqrt(),
        _ => return None,
    })
}

/// `a[0] * b[0] + a[1] * b[1] + ...`, left to right; `None` for lengths that differ or are 0.
fn dot(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() || a.is_empty() {
        return None;
    }
    let mut s = mul(a[0], b[0]);
    for (x, y) in a.iter().zip(b).skip(1) {
        s = add(s, mul(*x, *y));
    }
    Some(s)
}

/// Element-wise `op` (`Add`, `Sub`, `Mul`, `Div`) on two operands pushed
/// one after the other on `stack` (`stack[start..mid]`, `stack[mid..]`),
/// replaced by the result: operands of one width, or one of them a single
/// number applying to every element of the other. `None` (and the stack
/// untouched) for other widths or operators.
pub fn elementwise(op: BinOp, stack: &mut Vec<f64>, start: usize, mid: usize) -> Option<()> {
    let f: fn(f64, f64) -> f64 = match op {
        BinOp::Add => add,
        BinOp::Sub => sub,
        BinOp::Mul => mul,
        BinOp::Div => div,
        _ => return None,
    };
    let (n, m) = (mid.checked_sub(start)?, stack.len().checked_sub(mid)?);
    if n == m {
        for i in 0..n {
            stack[start + i] = f(stack[start + i], stack[mid + i]);
        }
        stack.truncate(mid);
    } else if n == 1 {
        let x = stack[start];
        for v in &mut stack[mid..] {
            *v = f(x, *v);
        }
        stack.copy_within(mid.., start);
        stack.truncate(start + m);
    } else if m == 1 {
        let y = stack[mid];
        for v in &mut stack[start..mid] {
            *v = f(*v, y);
        }
        stack.truncate(mid);
    } else {
        return None;
    }
    Some(())
}
