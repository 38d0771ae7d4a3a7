//! A small seeded generator (SplitMix64): training's shuffles and scheduled-sampling draws, and
//! test and benchmark data.
//!
//! Training must be reproducible bit for bit from its seed: every random choice outside burn's
//! parameter initialisation comes from here, in a fixed order, so the same seed and backend give
//! the same weights.

/// SplitMix64 (Steele, Lea & Flood 2014): tiny, fast, and good enough for shuffles and coin flips.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in `[−a, a)`, as `f32`.
    pub fn uniform(&mut self, a: f32) -> f32 {
        ((2.0 * self.next_f64() - 1.0) * f64::from(a)) as f32
    }
    /// Uniform in `0..n` (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_f64() * n as f64) as usize % n.max(1)
    }
    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            v.swap(i, self.below(i + 1));
        }
    }
}
