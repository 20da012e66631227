//! Random streams: every random draw comes from a stream derived from the run seed and a path.
//!
//! A stream is a fresh [`Rng`] seeded by hashing `(seed, path[0], path[1], ...)`
//! with the SplitMix64 finaliser. Paths name *what* the draws are for (for
//! example `[TRIAL, generation, trial]`), never *which thread* makes them, so
//! results do not depend on the thread count or on evaluation order.
//!
//! [`uniform`] is the one definition of a uniform real draw; the interpreter
//! and the native worlds both use it so that the same stream yields the same
//! world, bit for bit.

use rand::{Rng as _, SeedableRng};

/// The generator behind every stream.
pub type Rng = rand_xoshiro::Xoshiro256PlusPlus;

const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// The SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The 64-bit key of a stream: `h = mix(seed + γ)`, then for each path entry
/// `p`, `h = mix(h + γ + mix(p + γ))`. The length of the path matters
/// (`[1]` and `[1, 0]` differ) because every entry goes through the mixer.
pub fn stream_key(seed: u64, path: &[u64]) -> u64 {
    let mut h = mix64(seed.wrapping_add(GAMMA));
    for &p in path {
        h = mix64(
            h.wrapping_add(GAMMA)
                .wrapping_add(mix64(p.wrapping_add(GAMMA))),
        );
    }
    h
}

/// A fresh generator for `(seed, path)`. The key seeds xoshiro256++ through
/// its `seed_from_u64` (which expands it with SplitMix64).
pub fn stream(seed: u64, path: &[u64]) -> Rng {
    Rng::seed_from_u64(stream_key(seed, path))
}

/// A uniform draw in `[lo, hi)`: exactly `lo + (hi - lo) * u` with
/// `u = rng.random::<f64>()` (53 random bits). Everything that draws a
/// uniform real in fsac goes through this function.
pub fn uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// A uniform whole number from `lo` to `hi`, both included (`lo <= hi`):
/// rand's unbiased integer sampling on this stream.
pub fn uniform_int(rng: &mut Rng, lo: i64, hi: i64) -> i64 {
    rng.random_range(lo..=hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_path_and_length() {
        let a = stream_key(1, &[1]);
        let b = stream_key(1, &[1, 0]);
        let c = stream_key(1, &[0, 1]);
        let d = stream_key(2, &[1]);
        assert!(a != b && a != c && b != c && a != d);
    }

    #[test]
    fn uniform_is_in_range_and_repeatable() {
        let mut r1 = stream(7, &[3, 4]);
        let mut r2 = stream(7, &[3, 4]);
        for _ in 0..1000 {
            let x = uniform(&mut r1, -2.0, 5.0);
            assert!((-2.0..5.0).contains(&x));
            assert_eq!(x.to_bits(), uniform(&mut r2, -2.0, 5.0).to_bits());
        }
    }
}
