//! The project's own `exp` and σ: the same bits on every platform and in
//! every executor (the networks, the language's `exp`, the classifier's
//! kernel, the scalar and the lockstep trial paths), whatever the system's
//! libm does.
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
}
