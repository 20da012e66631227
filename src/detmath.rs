//! The project's own `exp`: the same bits on every platform and in every
//! executor (the networks' sigmoid, the language's `exp`, the scalar and the
//! lockstep trial paths), whatever the system's libm does.
//!
//! Method: x = k·ln 2 + r with k = round(x / ln 2) and |r| ≤ ln 2 / 2
//! (ln 2 split in two, the high part with trailing zero bits so that k·hi is
//! exact); e^r by its Taylor polynomial of degree 12 (the first omitted term
//! is below 2⁻⁵² relative), evaluated by Estrin's scheme in a fixed order;
//! then the product with 2^k, built from its bits as two factors so that
//! results below the normal range round once into subnormals. Plain IEEE
//! additions and multiplications in round-to-nearest only: Rust never fuses
//! `a * b + c` on its own, so no step depends on the target's FMA. Within
//! 2 ulp of e^x (a test compares it with libm over the whole range).
//!
//! Below x = −746 the result is 0, above 710 it is +∞, NaN stays NaN.

/// ln 2, high part: its 21 low bits are zero, so k·LN2_HI is exact for |k| < 2²¹.
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
/// ln 2 − LN2_HI.
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
/// 1.5·2⁵²: adding it rounds a number below 2⁵¹ to an integer (ties to even).
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// 1/k! for k = 0..=12, each one correctly rounded at compile time.
const C: [f64; 13] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
];

/// e^x, the same bits everywhere (see the module header).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    // `clamp` keeps NaN; past the ends the result is 0 or ∞ anyway.
    let x = x.clamp(-746.0, 710.0);
    let kf = (x * std::f64::consts::LOG2_E + ROUNDER) - ROUNDER;
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    // e^r = 1 + (r + s): the small part first, the 1 added last, so that
    // the rounding errors of the sum stay below those of the result.
    let s = r2 * (C[2] + C[3] * r)
        + r4 * ((C[4] + C[5] * r) + (C[6] + C[7] * r) * r2)
        + r8 * ((C[8] + C[9] * r) + (C[10] + C[11] * r) * r2 + C[12] * r4);
    let p = C[0] + (C[1] * r + s);
    // k in −1076..=1024 as two factors 2^k1 · 2^k2 (k1 = k/2 rounded to
    // even), each a normal number; integers are read from the bits of
    // ROUNDER + k (ulp 1 there), so no float-to-int conversion is needed.
    let k1f = (kf * 0.5 + ROUNDER) - ROUNDER;
    let k2f = kf - k1f;
    p * pow2(k1f) * pow2(k2f)
}

/// 2^k for a whole k in −1022..=1023, from its bits (NaN for NaN: the
/// caller's product is NaN then anyway).
#[inline(always)]
fn pow2(k: f64) -> f64 {
    let k = (k + ROUNDER).to_bits().wrapping_sub(ROUNDER.to_bits());
    f64::from_bits(k.wrapping_add(1023) << 52)
}

/// σ(z) = 1 / (1 + e^(−z)), the networks' squashing function.
#[inline(always)]
pub fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + exp(-z))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (both finite, same sign, or both zero).
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn close_to_libm_everywhere() {
        let mut worst = 0;
        let mut x = -745.0f64;
        while x < 709.7 {
            for dx in [0.0, 1e-9, 0.123_456_789, 0.5, 0.71] {
                let v = x + dx;
                let (ours, libm) = (exp(v), v.exp());
                if libm > f64::MIN_POSITIVE {
                    worst = worst.max(ulps(ours, libm));
                } else {
                    // Subnormal: absolute error within one subnormal step or two.
                    assert!((ours - libm).abs() <= 2.0 * 4.9e-324, "exp({v})");
                }
            }
            x += 0.0137;
        }
        assert!(worst <= 2, "worst error {worst} ulp");
    }

    #[test]
    fn exact_points_and_ends() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert!(ulps(exp(1.0), std::f64::consts::E) <= 1);
        assert_eq!(exp(-800.0), 0.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(sigmoid(0.0), 0.5);
        assert_eq!(sigmoid(1000.0), 1.0);
        assert_eq!(sigmoid(-1000.0), 0.0);
    }
}
