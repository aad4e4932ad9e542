//! Separable Gaussian-derivative kernels for the Hessian at one scale: Kroon's sampled kernels (the
//! paper's) and our zero-sum, scale-normalised ones (from σ = 3 a smoothing kernel and finite
//! differences, [`Derivatives::SmoothedDifferences`]).
//!
//! Every kernel here is a 1-D *correlation* kernel `k` on the offsets `−radius..=radius` (the
//! finite differences on `−2..=2`), applied as `out(i) = Σ_j k(j)·in(i + j)`, and stored as its
//! non-negative half `k[0..=radius]`: the smoothing
//! and second-derivative kernels are even (`k(−j) = k(j)`), the first-derivative kernel is odd
//! (`k(−j) = −k(j)`, `k(0) = 0`). The σ² scale normalisation (Lindeberg's γ = 2) is folded into the
//! kernels: `second ⊗ smooth` and `first ⊗ first` give σ²-scaled second derivatives directly.

use std::f64::consts::PI;

/// How a convolution reads pixels outside the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Border {
    /// Outside pixels are 0 (MATLAB `imfilter`'s default, which Kroon's `Hessian2D` uses).
    Zero,
    /// Half-sample symmetric reflection `d c b a | a b c d | d c b a` (scipy's `mode='reflect'`,
    /// repeated as often as needed when the kernel is wider than the image).
    Reflect,
}

/// How the derivative kernels combine with the smoothing kernel ([`ScaleKernels`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derivatives {
    /// Each component by its own separable pair, all three kernels on `−radius..=radius`:
    /// `Hxx = smooth(y) ∘ second(x)`, `Hyy = second(y) ∘ smooth(x)`, `Hxy = first(y) ∘ first(x)`.
    Separable,
    /// The image smoothed once by `smooth` along both axes, then differentiated by `first` and
    /// `second` on a few offsets (finite differences): `Hxx = second(x) ∘ S`,
    /// `Hyy = second(y) ∘ S`, `Hxy = first(y) ∘ first(x) ∘ S` with `S = smooth(y) ∘ smooth(x)`, the
    /// border rule applied to the image and again to `S`. Two 1-D convolutions a pixel instead of
    /// six.
    SmoothedDifferences,
}

/// The separable factors of the σ²-scaled Hessian at one scale, with `x` the column and `y` the
/// row, combined as [`Derivatives`] says.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleKernels {
    /// The Gaussian scale σ, in pixels.
    pub sigma: f32,
    /// Half-width of `smooth` (and, when [`Derivatives::Separable`], of `first` and `second`): the
    /// kernel covers offsets `−radius..=radius`, in pixels.
    pub radius: usize,
    /// Even smoothing kernel, `smooth[j] = k(±j)`.
    pub smooth: Vec<f32>,
    /// Odd first-derivative kernel, `first[j] = k(j) = −k(−j)`; `first[0] = 0`.
    pub first: Vec<f32>,
    /// Even second-derivative kernel, `second[j] = k(±j)`.
    pub second: Vec<f32>,
    /// The border rule the kernels are meant to be applied with.
    pub border: Border,
    /// Whether the derivatives follow the smoothing or are convolved into it.
    pub derivatives: Derivatives,
}

impl ScaleKernels {
    /// Kroon's `Hessian2D` kernels (the paper's): the 2nd derivatives of a 2-D Gaussian sampled on
    /// `−round(3σ)…round(3σ)` (round half away from zero, as MATLAB), not renormalised, each
    /// derivative × σ², zero padding.
    ///
    /// Kroon's `DGaussxx = 1/(2πσ⁴)·(X²/σ² − 1)·exp(−(X² + Y²)/(2σ²))` and
    /// `DGaussxy = 1/(2πσ⁶)·X·Y·exp(−(X² + Y²)/(2σ²))` factor exactly into the 1-D kernels below, so the
    /// separable convolution equals his 2-D `imfilter(…, 'conv')` up to rounding.
    pub fn kroon(sigma: f32) -> Self {
        let radius = kroon_radius(sigma);
        let s = f64::from(sigma);
        let s2 = s * s;
        let gauss = |j: f64| (-j * j / (2.0 * s2)).exp();
        // σ²·1/(2πσ⁴) on the second derivative; σ²·1/(2πσ⁶) on the cross term, split evenly.
        let second_scale = 1.0 / (2.0 * PI * s2);
        let first_scale = 1.0 / (s2 * (2.0 * PI).sqrt());
        let taps = |f: &dyn Fn(f64) -> f64| (0..=radius).map(|j| f(j as f64) as f32).collect::<Vec<_>>();
        ScaleKernels {
            sigma,
            radius,
            smooth: taps(&gauss),
            first: taps(&|j| first_scale * j * gauss(j)),
            second: taps(&|j| second_scale * (j * j / s2 - 1.0) * gauss(j)),
            border: Border::Zero,
            derivatives: Derivatives::Separable,
        }
    }

    /// Our kernels (below σ = [`SMOOTHED_DIFFERENCES_MIN_SIGMA`]; above, see the end): sampled
    /// Gaussian derivatives on `−ceil(4σ)…ceil(4σ)`, corrected so that they are
    /// exact on polynomials up to degree 2, then × σ² (as a product), with reflecting borders.
    ///
    /// - `smooth` sums to 1;
    /// - `first` sums to 0 (it is odd) and `Σ k(j)·j = σ` (the σ-scaled derivative of a ramp);
    /// - `second` sums to 0 and `Σ k(j)·j²/2 = σ²` (the σ²-scaled second derivative of a parabola).
    ///
    /// Because `second` sums to zero, a flat region reads 0 at any brightness, unlike [`Self::kroon`].
    ///
    /// From σ = [`SMOOTHED_DIFFERENCES_MIN_SIGMA`] on, the derivatives are five-point differences
    /// of the smoothed image instead ([`Self::smoothed_differences`]).
    pub fn zero_sum(sigma: f32) -> Self {
        if sigma >= SMOOTHED_DIFFERENCES_MIN_SIGMA {
            return Self::smoothed_differences(sigma);
        }
        Self::zero_sum_separable(sigma)
    }

    /// [`Self::zero_sum`]'s separable kernels at any σ.
    pub fn zero_sum_separable(sigma: f32) -> Self {
        let radius = zero_sum_radius(sigma);
        let s = f64::from(sigma);
        let s2 = s * s;
        let gauss: Vec<f64> = (0..=radius).map(|j| (-((j * j) as f64) / (2.0 * s2)).exp()).collect();
        // Sums over the whole kernel −r..=r of an even half `h` with weight w(j).
        let even_sum = |h: &dyn Fn(usize) -> f64| h(0) + 2.0 * (1..=radius).map(h).sum::<f64>();

        let gauss_sum = even_sum(&|j| gauss[j]);
        let smooth: Vec<f32> = gauss.iter().map(|g| (g / gauss_sum) as f32).collect();

        // k(j) ∝ j·g(j), scaled so that Σ_{−r..r} k(j)·j = 1, then × σ.
        let moment1 = 2.0 * (1..=radius).map(|j| (j * j) as f64 * gauss[j]).sum::<f64>();
        let first: Vec<f32> = (0..=radius).map(|j| (s * j as f64 * gauss[j] / moment1) as f32).collect();

        // k = α·(h − β·g) with h(j) = (j² − σ²)·g(j): β makes Σ k = 0, α makes Σ k·j²/2 = 1.
        let raw: Vec<f64> = (0..=radius).map(|j| ((j * j) as f64 - s2) * gauss[j]).collect();
        let beta = even_sum(&|j| raw[j]) / gauss_sum;
        let centred: Vec<f64> = (0..=radius).map(|j| raw[j] - beta * gauss[j]).collect();
        let moment2 = 2.0 * (1..=radius).map(|j| centred[j] * (j * j) as f64 / 2.0).sum::<f64>();
        let mut second: Vec<f64> = centred.iter().map(|c| s2 * c / moment2).collect();
        // Put the rounding residue on the centre tap so the sum is zero to f64 precision.
        second[0] = -2.0 * second[1..].iter().sum::<f64>();
        let second = second.into_iter().map(|v| v as f32).collect();

        ScaleKernels {
            sigma,
            radius,
            smooth,
            first,
            second,
            border: Border::Reflect,
            derivatives: Derivatives::Separable,
        }
    }

    /// [`Derivatives::SmoothedDifferences`]: [`Self::zero_sum`]'s smoothing kernel, then the
    /// σ²-scaled five-point differences `first = σ·(1, −8, 0, 8, −1)/12` and
    /// `second = σ²·(−1, 16, −30, 16, −1)/12`, with reflecting borders.
    ///
    /// The moments of [`Self::zero_sum`] hold (`Σ k(j)·j = σ`, `Σ k(j)·j²/2 = σ²`, `second` sums to
    /// 0), so a quadratic's Hessian is exact and a flat region reads 0; the differences are exact
    /// up to degree 4 and their error on a frequency ω is ω⁵/30 (first) and ω⁶/90 (second): on a
    /// signal smoothed at σ, at most ≈ 0.3 % of the peak response at σ = 3 and 0.1 % at σ = 4,
    /// below the separable kernels' own difference from scikit-image's. (Three-point central
    /// differences blur like a box of variance ⅓ px²: 4 % of max|H| off scikit-image's cross term
    /// at σ = 4, where these are as close as the separable kernels.) It costs two 1-D convolutions
    /// a pixel and a few differences, where the separable kernels cost six convolutions.
    pub fn smoothed_differences(sigma: f32) -> Self {
        let separable = Self::zero_sum_separable(sigma);
        let s = f64::from(sigma);
        let scaled = |k: &[f64], by: f64| k.iter().map(|v| (v * by / 12.0) as f32).collect::<Vec<f32>>();
        let mut second = scaled(&[-30.0, 16.0, -1.0], s * s);
        // The centre tap as the f32 sum of the others, so a constant reads (nearly) 0 in f32 too.
        second[0] = -2.0 * (second[1] + second[2]);
        ScaleKernels {
            first: scaled(&[0.0, 8.0, -1.0], s),
            second,
            derivatives: Derivatives::SmoothedDifferences,
            ..separable
        }
    }
}

/// The σ from which [`ScaleKernels::zero_sum`] differentiates the smoothed image
/// ([`Derivatives::SmoothedDifferences`]), pixels.
pub const SMOOTHED_DIFFERENCES_MIN_SIGMA: f32 = 3.0;

/// Kroon's half-width `round(3σ)` (half away from zero, as MATLAB's `round`), in pixels.
pub fn kroon_radius(sigma: f32) -> usize {
    (3.0 * f64::from(sigma)).round().max(0.0) as usize
}

/// Our half-width `ceil(4σ)`, at least 1, in pixels (scipy truncates at 4σ as well).
pub fn zero_sum_radius(sigma: f32) -> usize {
    (4.0 * f64::from(sigma)).ceil().max(1.0) as usize
}

/// The full kernel on offsets `−radius..=radius` from its stored half; `odd` for the first derivative.
pub fn full_kernel(half: &[f32], odd: bool) -> Vec<f32> {
    let sign = if odd { -1.0 } else { 1.0 };
    half.iter().skip(1).rev().map(|&v| sign * v).chain(half.iter().copied()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sum(k: &[f32]) -> f64 {
        k.iter().map(|&v| f64::from(v)).sum()
    }

    fn moment(k: &[f32], power: i32) -> f64 {
        let r = (k.len() / 2) as i32;
        k.iter().enumerate().map(|(i, &v)| f64::from(v) * f64::from(i as i32 - r).powi(power)).sum()
    }

    #[test]
    fn kroon_sigma_055_is_5x5_and_does_not_sum_to_zero() {
        let k = ScaleKernels::kroon(0.55);
        assert_eq!(k.radius, 2);
        let (smooth, second) = (full_kernel(&k.smooth, false), full_kernel(&k.second, false));
        assert_eq!(second.len(), 5);
        // DESIGN.md §5.2: Σ Kxx = −0.2025 over the unscaled 5×5 kernel; ours carries σ².
        let total = sum(&second) * sum(&smooth) / (0.55f64 * 0.55);
        assert!((total - (-0.202_527)).abs() < 1e-5, "{total}");
    }

    #[test]
    fn kroon_radius_rounds_half_away_from_zero() {
        assert_eq!(kroon_radius(0.5), 2); // 1.5 → 2
        assert_eq!(kroon_radius(1.0), 3);
        assert_eq!(kroon_radius(0.1), 0);
        assert_eq!(ScaleKernels::kroon(0.1).second.len(), 1);
    }

    #[test]
    fn kroon_factors_reproduce_the_2d_kernels() {
        let sigma = 1.3f64;
        let k = ScaleKernels::kroon(sigma as f32);
        let (smooth, first, second) =
            (full_kernel(&k.smooth, false), full_kernel(&k.first, true), full_kernel(&k.second, false));
        let r = k.radius as i32;
        for (i, x) in (-r..=r).enumerate() {
            for (j, y) in (-r..=r).enumerate() {
                let (x, y) = (f64::from(x), f64::from(y));
                let e = (-(x * x + y * y) / (2.0 * sigma * sigma)).exp();
                let xx = sigma.powi(2) / (2.0 * PI * sigma.powi(4)) * (x * x / sigma.powi(2) - 1.0) * e;
                let xy = sigma.powi(2) / (2.0 * PI * sigma.powi(6)) * x * y * e;
                assert!((f64::from(second[i] * smooth[j]) - xx).abs() < 1e-6);
                assert!((f64::from(first[i] * first[j]) - xy).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn zero_sum_kernels_are_exact_on_quadratics() {
        for sigma in [0.55f32, 1.0, 1.5, 2.0, 3.0, 4.0, 8.0, 12.0, 32.0] {
            let k = ScaleKernels::zero_sum_separable(sigma);
            let s = f64::from(sigma);
            let (smooth, first, second) =
                (full_kernel(&k.smooth, false), full_kernel(&k.first, true), full_kernel(&k.second, false));
            assert_eq!(second.len(), 2 * zero_sum_radius(sigma) + 1);
            assert!((sum(&smooth) - 1.0).abs() < 1e-6, "σ={sigma}");
            assert!(sum(&first).abs() < 1e-6, "σ={sigma}");
            assert!(sum(&second).abs() < 1e-6, "σ={sigma}: Σ = {}", sum(&second));
            assert!((moment(&first, 1) - s).abs() < 1e-5 * s, "σ={sigma}");
            assert!((moment(&second, 2) / 2.0 - s * s).abs() < 1e-5 * s * s, "σ={sigma}");
            // Odd moments of the even kernels vanish by symmetry.
            assert!(moment(&second, 1).abs() < 1e-6 && moment(&smooth, 1).abs() < 1e-6);
        }
    }

    #[test]
    fn smoothed_differences_keep_the_moments_from_sigma_3() {
        assert_eq!(ScaleKernels::zero_sum(2.9).derivatives, Derivatives::Separable);
        for sigma in [3.0f32, 4.0, 8.0, 32.0] {
            let k = ScaleKernels::zero_sum(sigma);
            assert_eq!(k.derivatives, Derivatives::SmoothedDifferences);
            let s = f64::from(sigma);
            let (first, second) = (full_kernel(&k.first, true), full_kernel(&k.second, false));
            assert_eq!(second.len(), 5);
            assert!(sum(&second).abs() < 1e-6 * s * s, "σ={sigma}");
            assert!((moment(&first, 1) - s).abs() < 1e-6 * s, "σ={sigma}");
            assert!((moment(&second, 2) / 2.0 - s * s).abs() < 1e-6 * s * s, "σ={sigma}");
            // Exact up to degree 4: the odd kernel's third moment and the even one's fourth vanish.
            assert!(moment(&first, 3).abs() < 1e-5 * s, "σ={sigma}");
            assert!(moment(&second, 4).abs() < 1e-5 * s * s, "σ={sigma}");
        }
    }

    #[test]
    fn full_kernel_mirrors_the_half() {
        assert_eq!(full_kernel(&[3.0, 2.0, 1.0], false), vec![1.0, 2.0, 3.0, 2.0, 1.0]);
        assert_eq!(full_kernel(&[0.0, 2.0, 1.0], true), vec![-1.0, -2.0, 0.0, 2.0, 1.0]);
    }
}
