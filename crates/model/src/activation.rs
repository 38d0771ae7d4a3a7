//! Vectorisable σ and tanh.
//!
//! [`tanh_approx`] is an odd [9/6] rational minimax approximation, `tanh(x) ≈ x·P(x²)/Q(x²)`
//! with P of degree 4 and Q of degree 3 in x², on `x` clamped to ±7.6235 (the coefficients are
//! XNNPACK's `f32-vtanh` "rational-9-6" kernel's; Eigen, XLA and MLAS use a costlier [13/6]
//! one). It has no branches and no calls — multiplications, additions, two compares-and-selects
//! and one division — so a loop of it auto-vectorises with the default target (SSE2). Its
//! absolute error against the exact tanh is below 1e-6 everywhere (tested on a dense grid of
//! [−20, 20]: 4.9e-7 at worst, near |x| = 6.8); [`sigmoid_approx`] is `0.5 + 0.5·tanh(x/2)`, so its error
//! is half that.

// The coefficients as published (more digits than an f32 holds).
#![allow(clippy::excessive_precision)]

/// Clamp beyond which the approximation is 1 to `f32` precision (without FMA); tanh(7.6235) is
/// 1 − 4.7e-7.
const CLAMP: f32 = 7.623543739319;

// XNNPACK's `f32-vtanh` rational-9-6 minimax coefficients (numerator odd, denominator even).
const ALPHA_1: f32 = -9.022999554873e-03;
const ALPHA_3: f32 = -1.146968104877e-03;
const ALPHA_5: f32 = -2.432360815874e-05;
const ALPHA_7: f32 = -6.458659385089e-08;
const ALPHA_9: f32 = 5.535878699892e-11;
const BETA_0: f32 = -9.023001417518e-03;
const BETA_2: f32 = -4.154618829489e-03;
const BETA_4: f32 = -2.061512641376e-04;
const BETA_6: f32 = -1.774490101525e-06;

/// tanh(x) to within 1e-6 absolute, branch-free (see the module doc). NaN in, NaN out.
#[inline(always)]
pub fn tanh_approx(x: f32) -> f32 {
    // Written as selects rather than `f32::max`/`min` (which would turn NaN into the clamp): a
    // NaN fails both comparisons and propagates; on x86 each select is one `maxps`/`minps`.
    let xc = if x < -CLAMP { -CLAMP } else { x };
    let xc = if xc > CLAMP { CLAMP } else { xc };
    let x2 = xc * xc;
    let mut p = ALPHA_9;
    p = p * x2 + ALPHA_7;
    p = p * x2 + ALPHA_5;
    p = p * x2 + ALPHA_3;
    p = p * x2 + ALPHA_1;
    p *= xc;
    let mut q = BETA_6;
    q = q * x2 + BETA_4;
    q = q * x2 + BETA_2;
    q = q * x2 + BETA_0;
    p / q
}

/// σ(x) = 1 / (1 + e^(−x)) to within 5e-7 absolute, as `0.5 + 0.5·tanh_approx(x / 2)`.
#[inline(always)]
pub fn sigmoid_approx(x: f32) -> f32 {
    0.5 + 0.5 * tanh_approx(0.5 * x)
}

/// The reference σ with the standard library's `exp`: `1 / (1 + e^(−x))`.
#[inline]
pub fn sigmoid_exact(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every 1e-4 over [−20, 20] (400 001 points) plus the points where f32 tanh saturates.
    #[test]
    fn approximation_error_is_below_1e_6() {
        let mut worst_t = 0.0f64;
        let mut worst_s = 0.0f64;
        let n = 400_000;
        for i in 0..=n {
            let x = (-20.0 + 40.0 * i as f64 / n as f64) as f32;
            let exact_t = f64::from(x).tanh();
            let exact_s = 1.0 / (1.0 + (-f64::from(x)).exp());
            worst_t = worst_t.max((f64::from(tanh_approx(x)) - exact_t).abs());
            worst_s = worst_s.max((f64::from(sigmoid_approx(x)) - exact_s).abs());
        }
        assert!(worst_t <= 1e-6, "tanh error {worst_t:e}");
        assert!(worst_s <= 1e-6, "sigmoid error {worst_s:e}");
        for x in [
            7.6f32,
            7.623_543_7,
            7.63,
            7.9,
            7.905_311,
            7.91,
            8.0,
            9.0,
            15.8,
            16.0,
            100.0,
            1e30,
        ] {
            assert!((f64::from(tanh_approx(x)) - f64::from(x).tanh()).abs() <= 1e-6);
            assert!((f64::from(tanh_approx(-x)) + f64::from(x).tanh()).abs() <= 1e-6);
            assert!(tanh_approx(x) <= 1.0);
        }
        assert_eq!(tanh_approx(f32::INFINITY), tanh_approx(CLAMP));
        assert_eq!(tanh_approx(0.0), 0.0);
        assert_eq!(sigmoid_approx(0.0), 0.5);
        assert!(tanh_approx(f32::NAN).is_nan());
        assert!(sigmoid_approx(f32::NAN).is_nan());
    }

    #[test]
    fn odd_and_monotone_near_zero() {
        for x in [1e-30f32, 1e-8, 1e-4, 0.1, 0.5, 1.0, 3.0] {
            assert_eq!(tanh_approx(-x), -tanh_approx(x));
        }
        assert!((tanh_approx(1e-8) - 1e-8).abs() < 1e-14);
    }
}
