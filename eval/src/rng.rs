//! A small seeded pseudo-random generator (SplitMix64), so that scenes are identical on every
//! machine, platform and thread count.
//!
//! Reference: G. Steele, D. Lea, C. Flood, *Fast splittable pseudorandom number generators*,
//! OOPSLA 2014, doi:10.1145/2660193.2660195 (the `mix64` finaliser of `SplittableRandom`).

/// SplitMix64: a 64-bit state advanced by a Weyl increment and hashed on output.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

impl SplitMix64 {
    /// A generator whose sequence is determined by `seed` alone.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// A generator for sub-stream `stream` of `seed` (per scene, per row, per light level …):
    /// streams of one seed and equal streams of different seeds are unrelated.
    pub fn stream(seed: u64, stream: u64) -> Self {
        SplitMix64::new(derive_seed(seed, stream))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        mix64(self.state)
    }

    /// Uniform in `[0, 1)`, 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// Uniform integer in `[0, n)`; `n` must be > 0 (Lemire's multiply-shift, bias < n / 2⁶⁴).
    pub fn below(&mut self, n: u64) -> u64 {
        assert!(n > 0, "below(0)");
        ((u128::from(self.next_u64()) * u128::from(n)) >> 64) as u64
    }

    /// Uniform integer in `lo..=hi`.
    pub fn between(&mut self, lo: u32, hi: u32) -> u32 {
        lo + self.below(u64::from(hi - lo) + 1) as u32
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.next_f64() < p
    }

    /// −1 or +1 with equal probability.
    pub fn sign(&mut self) -> f64 {
        if self.next_u64() >> 63 == 0 { -1.0 } else { 1.0 }
    }

    /// Approximately standard normal: the Irwin–Hall sum of four 16-bit uniforms from one draw,
    /// centred and scaled to unit variance (bounded at ±2√3 ≈ ±3.46; "Gaussian-ish" sensor noise).
    pub fn normal(&mut self) -> f64 {
        let bits = self.next_u64();
        let sum: u64 = (0..4).map(|k| (bits >> (16 * k)) & 0xFFFF).sum();
        // Each term is uniform on {0, …, 65535}: mean 32767.5, variance (65536² − 1)/12.
        let mean = 4.0 * 32767.5;
        let sd = (4.0 * (65536.0f64 * 65536.0 - 1.0) / 12.0).sqrt();
        (sum as f64 - mean) / sd
    }
}

/// A seed for sub-stream `stream` of `seed`.
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    mix64(seed ^ mix64(stream.wrapping_add(GOLDEN_GAMMA)))
}

fn mix64(z: u64) -> u64 {
    let z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_sequence() {
        // First outputs of Java's SplittableRandom / Vigna's splitmix64.c for seed 1234567.
        let mut r = SplitMix64::new(1_234_567);
        assert_eq!(r.next_u64(), 6_457_827_717_110_365_317);
        assert_eq!(r.next_u64(), 3_203_168_211_198_807_973);
    }

    #[test]
    fn uniform_and_normal_have_the_right_moments() {
        let mut r = SplitMix64::new(7);
        let n = 100_000;
        let (mut s, mut s2, mut z, mut z2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let u = r.next_f64();
            assert!((0.0..1.0).contains(&u));
            s += u;
            s2 += u * u;
            let g = r.normal();
            z += g;
            z2 += g * g;
        }
        let nf = f64::from(n);
        assert!((s / nf - 0.5).abs() < 0.01);
        assert!((s2 / nf - 1.0 / 3.0).abs() < 0.01);
        assert!((z / nf).abs() < 0.02);
        assert!((z2 / nf - 1.0).abs() < 0.02);
    }

    #[test]
    fn streams_differ() {
        let a = SplitMix64::stream(2013, 0).next_u64();
        let b = SplitMix64::stream(2013, 1).next_u64();
        let c = SplitMix64::stream(2014, 0).next_u64();
        assert!(a != b && a != c && b != c);
        assert_eq!(a, SplitMix64::stream(2013, 0).next_u64());
    }

    #[test]
    fn below_stays_in_range() {
        let mut r = SplitMix64::new(3);
        let mut seen = [false; 5];
        for _ in 0..1000 {
            seen[r.below(5) as usize] = true;
            let v = r.between(2, 7);
            assert!((2..=7).contains(&v));
        }
        assert!(seen.iter().all(|&s| s));
    }
}
