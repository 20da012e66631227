//! The project's own `exp` and σ, `atan2` and `hypot`: the same bits on
//! every platform and in every executor (the networks, the language's
//! `exp`, `atan2` and `hypot`, the classifier's kernel, the scalar and the
//! lockstep trial paths), whatever the system's libm does.
//!
//! Method (the classic one of fdlibm's `exp`, written anew): x = k·ln 2 + r
//! with k = round(x / ln 2) and |r| ≤ ln 2 / 2 (ln 2 split in two, the high
//! part with 21 trailing zero bits, so that k·hi is exact). With t = r², a
//! minimax polynomial R of degree 5 in t (its coefficients are fdlibm's)
//! gives c = r − t·R(t) and e^r = N / D with D = 2 − c and N = D + 2r, to
//! within an ulp. So e^x = 2^k · N / D, and σ(z) = 1 / (1 + e^(−z)) =
//! D / (D + 2^k·N): one division either way, no table, so the lockstep
//! path's lanes vectorise. 2^k is built from its bits; in `exp` as two
//! factors, so that results below the normal range round once into
//! subnormals and those above overflow to ∞ (σ clamps instead, see
//! [`sigmoid`]). Plain IEEE additions, multiplications and divisions
//! in round-to-nearest in a fixed order: Rust never fuses `a * b + c` on its
//! own, so no step depends on the target's FMA. Tests compare both with
//! libm over the whole range.
//!
//! Below x = −746 `exp` is 0, above 710 it is +∞; NaN stays NaN.

/// ln 2, high part: its 21 low bits are zero, so k·LN2_HI is exact for |k| < 2²¹.
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
/// ln 2 − LN2_HI.
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
/// 1.5·2⁵²: adding it rounds a number below 2⁵¹ to an integer (ties to
/// even), which its low bits then hold.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// R(t) ≈ (r·(e^r + 1)/(e^r − 1) − 2) / t on |r| ≤ ln 2 / 2 (fdlibm's
/// coefficients, as bits).
const P1: f64 = f64::from_bits(0x3FC5_5555_5555_553E); // 0.16666666666666602
const P2: f64 = f64::from_bits(0xBF66_C16C_16BE_BD93); // -0.0027777777777015593
const P3: f64 = f64::from_bits(0x3F11_566A_AF25_DE2C); // 6.613756321437934e-05
const P4: f64 = f64::from_bits(0xBEBB_BD41_C5D2_6BF1); // -1.6533902205465252e-06
const P5: f64 = f64::from_bits(0x3E66_3769_72BE_A4D0); // 4.1381367970572385e-08

/// k = round(x / ln 2), as a float.
#[inline(always)]
fn k_of(x: f64) -> f64 {
    (x * std::f64::consts::LOG2_E + ROUNDER) - ROUNDER
}

/// r = x − k·ln 2, in two steps.
#[inline(always)]
fn r_of(x: f64, kf: f64) -> f64 {
    (x - kf * LN2_HI) - kf * LN2_LO
}

/// D = 2 − c, with c = r − t·R(t), t = r².
#[inline(always)]
fn d_of(r: f64) -> f64 {
    let t = r * r;
    let t2 = t * t;
    let big_r = (P1 + t * P2) + t2 * (P3 + t * P4) + (t2 * t2) * P5;
    let c = r - t * big_r;
    2.0 - c
}

/// (N, D, k) with e^x = 2^k · N / D (k a whole number, as a float).
#[inline(always)]
fn reduced(x: f64) -> (f64, f64, f64) {
    let kf = k_of(x);
    let r = r_of(x, kf);
    let d = d_of(r);
    (d + 2.0 * r, d, kf)
}

/// 2^k for a whole k in −1022..=1023, from the bits of ROUNDER + k (NaN
/// in: the caller's result is NaN anyway).
#[inline(always)]
fn pow2(k: f64) -> f64 {
    let k = (k + ROUNDER).to_bits().wrapping_sub(ROUNDER.to_bits());
    f64::from_bits(k.wrapping_add(1023) << 52)
}

/// e^x, the same bits everywhere (see the module header).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    // `clamp` keeps NaN; past the ends the result is 0 or ∞ anyway.
    let (n, d, kf) = reduced(x.clamp(-746.0, 710.0));
    // k in −1077..=1024 as k1 + k2 (k1 = k/2 rounded to even): each 2^k_i
    // is a normal number.
    let k1 = (kf * 0.5 + ROUNDER) - ROUNDER;
    (n / d) * pow2(k1) * pow2(kf - k1)
}

/// σ(z) = 1 / (1 + e^(−z)), the networks' squashing function, as
/// D / (D + 2^k·N). Above z = 40 it is 1 (as the true value rounds), below
/// z = −709 it is 0 (the true value is below the smallest normal number):
/// so k stays in −58..=1023 and 2^k is one factor, a few operations fewer
/// per neuron update than `exp`.
#[inline(always)]
pub fn sigmoid(z: f64) -> f64 {
    let x = sigmoid_arg(z);
    let kf = k_of(x);
    let r = r_of(x, kf);
    sigmoid_end(z, d_of(r), r, kf)
}

/// The argument of e^x in σ(z): −z, clamped (see [`sigmoid`]).
#[inline(always)]
fn sigmoid_arg(z: f64) -> f64 {
    (-z).clamp(-40.0, 709.0)
}

/// σ(z) = D / (D + 2^k·N) from D, r and k of its argument.
#[inline(always)]
fn sigmoid_end(z: f64, d: f64, r: f64, kf: f64) -> f64 {
    let n = d + 2.0 * r;
    let v = d / (d + n * pow2(kf));
    if -z > 709.0 {
        0.0
    } else {
        v
    }
}

/// [`sigmoid`] of every element of `z`, in place, with the same bits as
/// `sigmoid` element by element. Each stage of the computation runs over
/// the whole array before the next: the elements' chains of dependent
/// operations then interleave in the instruction stream, so that a long
/// chain (the division above all) of one element waits while others
/// compute, instead of relying on the CPU's reorder window to find them.
#[inline(always)]
pub fn sigmoid_array<const K: usize>(z: &mut [f64; K]) {
    let mut x = [0.0f64; K];
    for (x, &z) in x.iter_mut().zip(z.iter()) {
        *x = sigmoid_arg(z);
    }
    let mut kf = [0.0f64; K];
    for (k, &x) in kf.iter_mut().zip(&x) {
        *k = k_of(x);
    }
    let mut r = [0.0f64; K];
    for ((r, &x), &k) in r.iter_mut().zip(&x).zip(&kf) {
        *r = r_of(x, k);
    }
    let mut d = [0.0f64; K];
    for (d, &r) in d.iter_mut().zip(&r) {
        *d = d_of(r);
    }
    for (i, z) in z.iter_mut().enumerate() {
        *z = sigmoid_end(*z, d[i], r[i], kf[i]);
    }
}

// ---- atan2 and hypot ----
//
// The same for the plane geometry of worlds (`atan2` and `hypot` in the
// language: the view tests of the shipped examples): the platform's libm
// rounds their last bit as it likes (glibc: correctly, by a slower method
// chosen at run time), so a search could diverge between machines.
//
// atan: fdlibm's method, written anew with one division instead of two.
// q = |y/x| is brought into [0, 7/16) by atan q = atan c + atan((q − c)/(1 +
// c·q)) for c = 1/2, 1, 3/2, and by atan q = π/2 − atan(1/q) above 39/16,
// each reduced argument computed from |y| and |x| directly; atan c is split
// in a high and a low part. An odd polynomial of degree 23 (fdlibm's
// coefficients), its even and odd terms in two chains, gives atan on the
// reduced argument. atan2(y, x) is atan |y/x| put in the quadrant of (x, y),
// with the special cases of IEEE 754 (C's Annex F). hypot is
// sqrt(a² + b²) of the magnitudes, scaled by a power of two when a square
// would overflow or lose bits below the normal range: within an ulp, and
// five times faster than glibc's correctly rounded one.

/// 0, atan(1/2), atan(1), atan(3/2), atan(∞) = π/2: high parts.
const ATAN_HI: [f64; 5] = [
    0.0,
    f64::from_bits(0x3FDD_AC67_0561_BB4F), // 0.4636476090008061
    f64::from_bits(0x3FE9_21FB_5444_2D18), // 0.7853981633974483
    f64::from_bits(0x3FEF_730B_D281_F69B), // 0.982793723247329
    f64::from_bits(0x3FF9_21FB_5444_2D18), // 1.5707963267948966
];
/// The low parts: `ATAN_HI[i] + ATAN_LO[i]` is atan of the point to about 2⁻¹⁰⁶.
const ATAN_LO: [f64; 5] = [
    0.0,
    f64::from_bits(0x3C7A_2B7F_222F_65E2), // 2.2698777452961687e-17
    f64::from_bits(0x3C81_A626_3314_5C07), // 3.061616997868383e-17
    f64::from_bits(0x3C70_0788_7AF0_CBBD), // 1.3903311031230998e-17
    f64::from_bits(0x3C91_A626_3314_5C07), // 6.123233995736766e-17
];
/// atan t ≈ t − t·(s₁ + s₂) on |t| < 7/16 with z = t², w = z²:
/// s₁ = z·(A0 + w·(A2 + …)), s₂ = w·(A1 + w·(A3 + …)).
const AT: [f64; 11] = [
    f64::from_bits(0x3FD5_5555_5555_550D), // 0.3333333333333293
    f64::from_bits(0xBFC9_9999_9998_EBC4), // -0.19999999999876483
    f64::from_bits(0x3FC2_4924_9200_83FF), // 0.14285714272503466
    f64::from_bits(0xBFBC_71C6_FE23_1671), // -0.11111110405462356
    f64::from_bits(0x3FB7_45CD_C54C_206E), // 0.09090887133436507
    f64::from_bits(0xBFB3_B0F2_AF74_9A6D), // -0.0769187620504483
    f64::from_bits(0x3FB1_0D66_A0D0_3D51), // 0.06661073137387531
    f64::from_bits(0xBFAD_DE2D_52DE_FD9A), // -0.058335701337905735
    f64::from_bits(0x3FA9_7B4B_2476_0DEB), // 0.049768779946159324
    f64::from_bits(0xBFA2_B444_2C6A_6C2F), // -0.036531572744216916
    f64::from_bits(0x3F90_AD3A_E322_DA11), // 0.016285820115365782
];
/// π, and π − PI as a double (for the quadrants left of the y axis).
const PI: f64 = std::f64::consts::PI;
const PI_LO: f64 = f64::from_bits(0x3CA1_A626_3314_5C07); // 1.2246467991473532e-16
const FRAC_PI_2: f64 = std::f64::consts::FRAC_PI_2;
const FRAC_PI_4: f64 = std::f64::consts::FRAC_PI_4;

/// The reductions of [`atan_ratio`] by range of a/b: below 7/16, below
/// 11/16 (c = 1/2), below 19/16 (c = 1), below 39/16 (c = 3/2), above.
/// t = (P·a − Q·b)/(P·b + Q·a): a/b, (2a − b)/(2b + a), (a − b)/(b + a),
/// (2a − 3b)/(2b + 3a), −b/a. In each range the numerator's two terms are
/// within a factor of two of each other, so their subtraction is exact.
const BOUNDS: [f64; 4] = [0.4375, 0.6875, 1.1875, 2.4375];
const P: [f64; 5] = [1.0, 2.0, 1.0, 2.0, 0.0];
const Q: [f64; 5] = [0.0, 1.0, 1.0, 3.0, 1.0];

/// atan(a / b) for finite a, b > 0 whose exponents differ by at most 60:
/// one division, and no branch on the range (random angles would mispredict it).
fn atan_ratio(a: f64, b: f64) -> f64 {
    // Keeps 3·a and 2·b finite; exact, as both are far above the subnormals.
    const LARGE: f64 = f64::from_bits((1023 + 1020) << 52); // 2¹⁰²⁰
    const SHRINK: f64 = 0.0625;
    let (a, b) = if a > LARGE || b > LARGE {
        (a * SHRINK, b * SHRINK)
    } else {
        (a, b)
    };
    let i = BOUNDS
        .iter()
        .map(|&c| usize::from(a >= c * b))
        .sum::<usize>();
    let t = (P[i] * a - Q[i] * b) / (P[i] * b + Q[i] * a);
    let z = t * t;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    // For i = 0 this is −(t·s − t) = t − t·s, to the bit.
    ATAN_HI[i] - ((t * (s1 + s2) - ATAN_LO[i]) - t)
}

/// The biased exponent field of `x` (0 for zeros and subnormals).
fn exponent_bits(x: f64) -> i32 {
    ((x.to_bits() >> 52) & 0x7ff) as i32
}

/// The angle of the point (`x`, `y`) from the +x axis, in [−π, π]: within
/// an ulp of the exact value, the same bits everywhere.
pub fn atan2(y: f64, x: f64) -> f64 {
    if x.is_nan() || y.is_nan() {
        return x + y;
    }
    let (left, below) = (x.is_sign_negative(), y.is_sign_negative());
    let signed = |v: f64| if below { -v } else { v };
    if y == 0.0 {
        // ±0 to the right (or at +0), ±π to the left (or at −0).
        return if left { signed(PI) } else { y };
    }
    if x == 0.0 {
        return signed(FRAC_PI_2);
    }
    if x.is_infinite() {
        return signed(match (left, y.is_infinite()) {
            (false, false) => 0.0,
            (false, true) => FRAC_PI_4,
            (true, false) => PI,
            (true, true) => 3.0 * FRAC_PI_4,
        });
    }
    if y.is_infinite() {
        return signed(FRAC_PI_2);
    }
    // |y/x| beyond 2⁶⁰ is π/2; below 2⁻⁶⁰ on the left, the angle is π.
    let k = exponent_bits(y) - exponent_bits(x);
    let z = if k > 60 {
        FRAC_PI_2 + 0.5 * PI_LO
    } else if left && k < -60 {
        0.0
    } else {
        atan_ratio(y.abs(), x.abs())
    };
    // Left of the y axis π − z, then the sign of y (−(π − (z − lo)) is
    // (z − lo) − π to the bit).
    signed(if left { PI - (z - PI_LO) } else { z })
}

/// √(x² + y²) without overflow or underflow on the way: within an ulp, the
/// same bits everywhere. ∞ if either is infinite (even with a NaN).
pub fn hypot(x: f64, y: f64) -> f64 {
    const BIG: f64 = f64::from_bits((1023 + 500) << 52); // 2⁵⁰⁰
    const SMALL: f64 = f64::from_bits((1023 - 500) << 52); // 2⁻⁵⁰⁰
    const DOWN: f64 = f64::from_bits((1023 - 600) << 52); // 2⁻⁶⁰⁰
    const UP: f64 = f64::from_bits((1023 + 600) << 52); // 2⁶⁰⁰
    let (a, b) = (x.abs(), y.abs());
    if a.is_infinite() || b.is_infinite() {
        return f64::INFINITY;
    }
    let (big, small) = if a >= b { (a, b) } else { (b, a) };
    if big.is_nan() || small.is_nan() {
        return f64::NAN;
    }
    // The common case on its own path: one scaled form for all three (scale
    // factors of 1 in the common case) measured 1.6 times slower.
    if big > BIG {
        let (p, q) = (big * DOWN, small * DOWN);
        (p * p + q * q).sqrt() * UP
    } else if big < SMALL {
        let (p, q) = (big * UP, small * UP);
        (p * p + q * q).sqrt() * DOWN
    } else {
        (big * big + small * small).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (same sign, or zero).
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    fn points(from: f64, to: f64) -> impl Iterator<Item = f64> {
        let steps = ((to - from) / 0.0137) as usize;
        (0..steps).flat_map(move |i| {
            let x = from + i as f64 * 0.0137;
            [0.0, 1e-9, 0.123_456_789, 0.5, 0.71, 0.0013, -0.0027].map(|d| x + d)
        })
    }

    #[test]
    fn exp_is_close_to_libm_everywhere() {
        let mut worst = 0;
        for v in points(-745.0, 709.7) {
            let (ours, libm) = (exp(v), v.exp());
            if libm > f64::MIN_POSITIVE {
                worst = worst.max(ulps(ours, libm));
            } else {
                // Subnormal: within a step or two of the smallest ones.
                assert!((ours - libm).abs() <= 2.0 * 4.9e-324, "exp({v})");
            }
        }
        assert!(worst <= 1, "worst error {worst} ulp");
    }

    #[test]
    fn sigmoid_is_close_to_libm_everywhere() {
        let mut worst = 0;
        for z in points(-709.0, 709.0) {
            let (ours, libm) = (sigmoid(z), 1.0 / (1.0 + (-z).exp()));
            if libm > f64::MIN_POSITIVE {
                worst = worst.max(ulps(ours, libm));
            }
        }
        assert!(worst <= 3, "worst error {worst} ulp");
    }

    #[test]
    fn sigmoid_array_is_sigmoid_bit_for_bit() {
        // The ends first: `chunks_exact` drops a short last chunk.
        let mut zs = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            40.0,
            -709.0,
            -709.5,
            0.0,
            -0.0,
        ];
        zs.extend(points(-720.0, 720.0));
        for chunk in zs.chunks_exact(16) {
            let mut a: [f64; 16] = chunk.try_into().expect("16");
            sigmoid_array(&mut a);
            for (&z, v) in chunk.iter().zip(a) {
                assert_eq!(v.to_bits(), sigmoid(z).to_bits(), "sigmoid_array at {z}");
            }
        }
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
        assert_eq!(sigmoid(40.0), 1.0);
        assert_eq!(sigmoid(-1000.0), 0.0);
        assert!(sigmoid(f64::NAN).is_nan());
        assert_eq!(sigmoid(-709.5), 0.0);
        assert!(sigmoid(-708.0) > 0.0);
    }

    /// Points spread over every magnitude: ± m·2^e for a few m and e in
    /// [−1074, 1023], and the points of [`points`].
    fn magnitudes() -> Vec<f64> {
        let mut v = Vec::new();
        for e in (-1074..=1023).step_by(7) {
            for m in [1.0, 1.000_000_000_1, 1.37, 1.5, 1.999_999_9] {
                let x = m * 2f64.powi(e);
                if x.is_finite() && x != 0.0 {
                    v.extend([x, -x]);
                }
            }
        }
        v.extend(points(-8.0, 8.0));
        v
    }

    /// The largest of `error(y, x)` over pairs of [`magnitudes`]: each y
    /// with every 13th x, so every pair of quadrants and magnitudes occurs.
    fn worst_over_pairs(error: impl Fn(f64, f64) -> u64) -> u64 {
        let xs = magnitudes();
        let mut worst = 0;
        for (i, &y) in xs.iter().enumerate() {
            for &x in xs.iter().skip(i % 13).step_by(13) {
                worst = worst.max(error(y, x));
            }
        }
        worst
    }

    #[test]
    fn atan2_is_within_an_ulp_of_libm_everywhere() {
        let worst = worst_over_pairs(|y, x| {
            let (ours, libm) = (atan2(y, x), y.atan2(x));
            let same_sign = ours.is_sign_negative() == libm.is_sign_negative();
            assert!(same_sign, "atan2({y}, {x}): {ours} against {libm}");
            ulps(ours, libm)
        });
        assert!(worst <= 1, "worst error {worst} ulp");
    }

    #[test]
    fn hypot_is_within_an_ulp_of_libm_everywhere() {
        let worst = worst_over_pairs(|y, x| ulps(hypot(x, y), x.hypot(y)));
        assert!(worst <= 1, "worst error {worst} ulp");
    }

    #[test]
    fn atan2_and_hypot_special_values_are_libm_s() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::MAX,
            -f64::MAX,
        ];
        // NaN where libm gives NaN, else within an ulp with libm's sign.
        let agree = |what: &str, ours: f64, libm: f64| {
            if libm.is_nan() {
                assert!(ours.is_nan(), "{what}: {ours} against NaN");
            } else {
                let close = ulps(ours, libm) <= 1;
                let same_sign = ours.is_sign_negative() == libm.is_sign_negative();
                assert!(close && same_sign, "{what}: {ours} against {libm}");
            }
        };
        for &y in &specials {
            for &x in &specials {
                agree(&format!("atan2({y}, {x})"), atan2(y, x), y.atan2(x));
                agree(&format!("hypot({x}, {y})"), hypot(x, y), x.hypot(y));
            }
        }
        assert_eq!(atan2(0.0, -1.0), PI);
        assert_eq!(atan2(-0.0, -1.0), -PI);
        assert_eq!(atan2(1.0, 1.0), FRAC_PI_4);
        assert_eq!(hypot(3.0, 4.0), 5.0);
    }
}
