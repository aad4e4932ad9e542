//! The multi-scale Frangi vesselness measure of a grey image (Frangi et al. 1998, eq. (15) in 2-D).

use std::borrow::Cow;

use image::ImageBuffer;
use rayon::prelude::*;

use super::hessian::{Execution, HessianRow, ROWS_PER_TASK, eigenvalues, for_each_row};
use super::kernels::ScaleKernels;
use super::simd::dispatch;
use super::spare;
use crate::pipeline::definitions::{GrayF32, RidgePolarity};

/// Parameters of [`frangi`], named as in Frangi et al. and in Kroon's `FrangiFilter2D`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrangiOptions {
    /// Gaussian scales σ in pixels, each in `(0, 32]`; a ridge of Gaussian half-width `w` responds
    /// most at σ ≈ √2·w. The output is the per-pixel maximum over these scales.
    pub sigmas: Vec<f32>,
    /// β (Kroon's `FrangiBetaOne`, 0.5 in the paper): how strongly a blob-like pixel (`|λa| ≈ |λb|`)
    /// is suppressed; smaller β suppresses more.
    pub beta: f32,
    /// c (Kroon's `FrangiBetaTwo`), on 0–255 grey levels: the Hessian strength at which a ridge counts
    /// as structure rather than noise; larger c needs more contrast.
    pub c: StructureConstant,
    /// Which ridges respond: dark on light or light on dark.
    pub polarity: RidgePolarity,
    /// Which derivative kernels and border rule compute the Hessian.
    pub kernels: KernelStyle,
}

/// How the structure constant c of [`FrangiOptions::c`] is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StructureConstant {
    /// This c, in grey levels (the same units as the σ²-scaled Hessian), > 0.
    Fixed(f32),
    /// `c = ½ · max ‖σ²H‖_F`, the maximum taken over every pixel and every scale of the Frobenius
    /// norm `√(Hxx² + 2·Hxy² + Hyy²) = √(λa² + λb²)` of the scale-normalised Hessian — Frangi et al.'s
    /// "half the value of the maximum Hessian norm", applied once across all scales (scikit-image
    /// takes it from the first scale only). Scaling the image by k scales c by k, so the output does
    /// not depend on contrast. Up to [`CACHE_MAX_PIXELS`] pixels the two c-independent factors of V
    /// at every scale are kept from the one pass of convolutions (8 bytes per pixel per scale);
    /// larger images pay a second pass instead. A flat image (max norm 0) gives V = 0 everywhere.
    Auto,
}

/// Which Hessian kernels [`frangi`] uses (see [`ScaleKernels`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelStyle {
    /// The paper's, as Kroon's `Hessian2D`: sampled Gaussian 2nd-derivative kernels on
    /// `−round(3σ)…round(3σ)`, not renormalised, zero padding, × σ² ([`ScaleKernels::kroon`]).
    /// They do not sum to zero, so flat regions respond in proportion to their brightness.
    Kroon,
    /// Ours: σ²-normalised separable kernels corrected to be exact on quadratics (so they sum to 0),
    /// radius `ceil(4σ)`, reflecting borders ([`ScaleKernels::zero_sum`]); from σ = 3 on, the
    /// image smoothed by the same Gaussian and then differentiated by five-point differences, as
    /// exact and a third of the convolutions. Since the kernels ignore
    /// a constant offset, the image is first centred on its mid-range `(min + max)/2`, which only
    /// reduces rounding error (a flat image gives exactly 0).
    ZeroSum,
}

/// Kroon replaces `λb = 0` by MATLAB's `eps` (f64 machine epsilon) before dividing by it.
const KROON_EPS: f32 = f64::EPSILON as f32;

/// Per-pixel maximum over scales of the Frangi vesselness, in [0, 1]; same size as the input.
///
/// At each σ, with λa, λb the eigenvalues of the σ²-scaled Hessian (`|λa| ≤ |λb|`),
/// `V = exp(−(λa/λb)²/(2β²))·(1 − exp(−(λa² + λb²)/(2c²)))`, and V = 0 where `λb < 0` for
/// [`RidgePolarity::Dark`] (`λb > 0` for [`RidgePolarity::Bright`]); `λb = 0` is replaced by `eps`
/// first, as in Kroon's code. Uses rayon for images of at least
/// [`super::hessian::PARALLEL_MIN_PIXELS`] pixels.
///
/// References: A. F. Frangi, W. J. Niessen, K. L. Vincken, M. A. Viergever, *Multiscale vessel
/// enhancement filtering*, MICCAI 1998, doi:10.1007/BFb0056195; D.-J. Kroon, *Hessian based Frangi
/// Vesselness filter*, MATLAB File Exchange 24409.
pub fn frangi(image: &GrayF32, options: &FrangiOptions) -> GrayF32 {
    frangi_with(image, options, Execution::for_size(image.width() as usize, image.height() as usize))
}

/// [`frangi`] with the execution mode chosen by the caller (the output does not depend on it).
pub fn frangi_with(image: &GrayF32, options: &FrangiOptions, execution: Execution) -> GrayF32 {
    frangi_impl(image, options, execution, CACHE_MAX_PIXELS)
}

/// [`frangi_with`], caching the eigenvalues under [`StructureConstant::Auto`] only for images of at
/// most `cache_max_pixels` pixels.
fn frangi_impl(image: &GrayF32, options: &FrangiOptions, execution: Execution, cache_max_pixels: usize) -> GrayF32 {
    debug_assert!(!options.sigmas.is_empty(), "sigmas must not be empty");
    debug_assert!(options.sigmas.iter().all(|&s| s > 0.0 && s <= 32.0), "sigmas must be in (0, 32]");
    debug_assert!(options.beta > 0.0 && options.beta.is_finite(), "beta must be positive");
    debug_assert!(
        match options.c {
            StructureConstant::Fixed(c) => c > 0.0 && c.is_finite(),
            StructureConstant::Auto => true,
        },
        "c must be positive"
    );
    let (w, h) = (image.width(), image.height());
    let (width, height) = (w as usize, h as usize);
    let mut out = vec![0.0f32; width * height];
    if width == 0 || height == 0 {
        return to_image(w, h, out);
    }

    let (input, kernels): (Cow<'_, [f32]>, Vec<ScaleKernels>) = match options.kernels {
        KernelStyle::Kroon => {
            (Cow::Borrowed(image.as_raw()), options.sigmas.iter().map(|&s| ScaleKernels::kroon(s)).collect())
        }
        KernelStyle::ZeroSum => {
            let (lo, hi) = min_max(image.as_raw());
            let mid = if lo.is_finite() && hi.is_finite() { 0.5 * lo + 0.5 * hi } else { 0.0 };
            let mut centred = Vec::with_capacity(width * height);
            dispatch(
                #[inline(always)]
                || centred.extend(image.as_raw().iter().map(|&v| v - mid)),
            );
            (Cow::Owned(centred), options.sigmas.iter().map(|&s| ScaleKernels::zero_sum(s)).collect())
        }
    };

    // Rejected where sign·λb < 0: λb < 0 for dark ridges, λb > 0 for bright ones; with both, never
    // (at each pixel and scale only one polarity responds, so this is the larger of the two). `Auto`
    // is resolved by the pipeline, which runs this with each polarity; here it is `Both`.
    let sign = match options.polarity {
        RidgePolarity::Dark => 1.0,
        RidgePolarity::Bright => -1.0,
        RidgePolarity::Both | RidgePolarity::Auto => 0.0,
    };
    let blobness = Blobness { inv_two_beta_sq: 1.0 / (2.0 * options.beta * options.beta), sign };
    let measure = |c: f32| Measure { blobness, inv_two_c_sq: 1.0 / (2.0 * c * c) };

    let c = match options.c {
        StructureConstant::Fixed(c) => c,
        StructureConstant::Auto if width * height <= cache_max_pixels => {
            // One pass of convolutions: keep each scale's c-independent factors of V (the blobness
            // term, 0 where the polarity rejects the pixel, and S²), then take c from the norms.
            let mut factors: Vec<(Vec<f32>, Vec<f32>)> = Vec::with_capacity(kernels.len());
            for k in &kernels {
                // Written in full by `cache_scale` before anything reads them.
                let (mut blob, mut s2) = (spare::take(width * height), spare::take(width * height));
                cache_scale(&input, width, k, execution, blobness, &mut out, &mut blob, &mut s2);
                factors.push((blob, s2));
            }
            let c = auto_structure_constant(&out);
            let result = match c {
                None => {
                    out.fill(0.0);
                    to_image(w, h, out)
                }
                Some(c) => {
                    let measure = measure(c);
                    let chunk = ROWS_PER_TASK * width;
                    let job = |(i, out): (usize, &mut [f32])| {
                        let range = i * chunk..i * chunk + out.len();
                        dispatch(
                            #[inline(always)]
                            || {
                                // The first scale overwrites the norms `out` held (max with 0, the
                                // value the cleared buffer gave); the others take the maximum.
                                for (scale, (blob, s2)) in factors.iter().enumerate() {
                                    let (blob, s2) = (&blob[range.clone()], &s2[range.clone()]);
                                    if scale == 0 {
                                        measure.assign(blob, s2, out);
                                    } else {
                                        measure.accumulate(blob, s2, out);
                                    }
                                }
                            },
                        )
                    };
                    match execution {
                        Execution::Serial => out.chunks_mut(chunk).enumerate().for_each(job),
                        Execution::Parallel => out.par_chunks_mut(chunk).enumerate().for_each(job),
                    }
                    to_image(w, h, out)
                }
            };
            for (blob, s2) in factors {
                spare::give_back(blob);
                spare::give_back(s2);
            }
            return result;
        }
        StructureConstant::Auto => {
            // Large images: two passes of convolutions instead of caching every scale.
            // First pass: the largest squared Frobenius norm over all scales, per pixel in `out`.
            for k in &kernels {
                for_each_row(
                    &input,
                    width,
                    k,
                    execution,
                    [&mut out],
                    #[inline(always)]
                    |row, [out_row]| {
                        for (o, ((&xx, &xy), &yy)) in out_row.iter_mut().zip(row.xx.iter().zip(row.xy).zip(row.yy)) {
                            *o = o.max(frobenius_sq(xx, xy, yy));
                        }
                    },
                );
            }
            let c = auto_structure_constant(&out);
            out.fill(0.0);
            let Some(c) = c else {
                return to_image(w, h, out);
            };
            c
        }
    };

    let measure = measure(c);
    for k in &kernels {
        for_each_row(
            &input,
            width,
            k,
            execution,
            [&mut out],
            #[inline(always)]
            |row, [out_row]| measure.accumulate_row(row, out_row),
        );
    }
    to_image(w, h, out)
}

/// The smallest and largest of `values`, NaN ignored (`(∞, −∞)` when none is left), as a fold
/// with `f32::min` / `f32::max`; eight running extremes per direction, so that it vectorises.
fn min_max(values: &[f32]) -> (f32, f32) {
    const LANES: usize = 8;
    dispatch(
        #[inline(always)]
        || {
            let (mut lo, mut hi) = ([f32::INFINITY; LANES], [f32::NEG_INFINITY; LANES]);
            let chunks = values.chunks_exact(LANES);
            let tail = chunks.remainder();
            for chunk in chunks {
                for ((lo, hi), &v) in lo.iter_mut().zip(hi.iter_mut()).zip(chunk) {
                    // A comparison with NaN is false: NaN never replaces an extreme.
                    *lo = if v < *lo { v } else { *lo };
                    *hi = if v > *hi { v } else { *hi };
                }
            }
            let fold = |(lo, hi): (f32, f32), (&l, &h): (&f32, &f32)| (lo.min(l), hi.max(h));
            let lanes = lo.iter().zip(&hi).fold((f32::INFINITY, f32::NEG_INFINITY), fold);
            tail.iter().zip(tail).fold(lanes, fold)
        },
    )
}

/// The c-independent half of the vesselness measure.
#[derive(Debug, Clone, Copy)]
struct Blobness {
    inv_two_beta_sq: f32,
    sign: f32,
}

impl Blobness {
    /// `(exp(−R_B²/(2β²)), S²)` at one pixel from its eigenvalues (`|la| ≤ |lb|`), the first
    /// factor 0 where the polarity rejects the pixel: V = first · (1 − exp(−S²/(2c²))).
    #[inline(always)]
    fn factors(&self, la: f32, lb: f32) -> (f32, f32) {
        let lb = if lb == 0.0 { KROON_EPS } else { lb };
        let rb = (la / lb) * (la / lb); // Frangi's R_B², eq. (11)
        let s2 = la * la + lb * lb; // S², eq. (12)
        let blob = exp_nonpositive(-rb * self.inv_two_beta_sq);
        (if self.sign * lb < 0.0 { 0.0 } else { blob }, s2)
    }
}

/// The scale-independent constants of the vesselness measure.
#[derive(Debug, Clone, Copy)]
struct Measure {
    blobness: Blobness,
    inv_two_c_sq: f32,
}

impl Measure {
    /// `out[x] = max(out[x], V(x))` along one row (written as straight-line code so it vectorises).
    #[inline(always)]
    fn accumulate_row(&self, row: HessianRow<'_>, out: &mut [f32]) {
        for (o, ((&xx, &xy), &yy)) in out.iter_mut().zip(row.xx.iter().zip(row.xy).zip(row.yy)) {
            let (la, lb) = eigenvalues(xx, xy, yy);
            let (blob, s2) = self.blobness.factors(la, lb);
            *o = o.max(self.value(blob, s2));
        }
    }

    /// `out[i] = max(0, V(blob[i], s2[i]))` from cached [`Blobness::factors`]: what
    /// [`Self::accumulate`] gives on a cleared `out`.
    #[inline(always)]
    fn assign(&self, blob: &[f32], s2: &[f32], out: &mut [f32]) {
        for (o, (&blob, &s2)) in out.iter_mut().zip(blob.iter().zip(s2)) {
            *o = 0.0f32.max(self.value(blob, s2));
        }
    }

    /// `out[i] = max(out[i], V(blob[i], s2[i]))` from cached [`Blobness::factors`].
    #[inline(always)]
    fn accumulate(&self, blob: &[f32], s2: &[f32], out: &mut [f32]) {
        for (o, (&blob, &s2)) in out.iter_mut().zip(blob.iter().zip(s2)) {
            *o = o.max(self.value(blob, s2));
        }
    }

    /// V from the factors of [`Blobness::factors`], eq. (15): the rejected pixels' blob factor is
    /// 0, so V is 0 there too.
    #[inline(always)]
    fn value(&self, blob: f32, s2: f32) -> f32 {
        blob * (1.0 - exp_nonpositive(-s2 * self.inv_two_c_sq))
    }
}

/// Images up to this many pixels (4 MP, e.g. 2048 × 2048) with [`StructureConstant::Auto`] run the
/// convolutions once and keep each scale's factors of V (8 bytes per pixel per scale: 128 MB for
/// 4 scales at 4 MP); larger ones recompute the Hessian in a second pass to bound memory.
pub const CACHE_MAX_PIXELS: usize = 4 << 20;

/// The squared Frobenius norm `Hxx² + 2·Hxy² + Hyy²` of the Hessian.
#[inline(always)]
fn frobenius_sq(xx: f32, xy: f32, yy: f32) -> f32 {
    xx * xx + 2.0 * xy * xy + yy * yy
}

/// `c = ½ · max ‖H‖_F` from `max_norm_sq`, the per-pixel largest squared Frobenius norm over all
/// scales; `None` when the image is flat (no finite positive `c`), whose vesselness is all zeros.
fn auto_structure_constant(max_norm_sq: &[f32]) -> Option<f32> {
    let c = 0.5 * max_norm_sq.iter().fold(0.0f32, |m, &v| m.max(v)).sqrt();
    (c > 0.0 && c.is_finite()).then_some(c)
}

/// One scale of the cached path: `norm[x] = max(norm[x], ‖H‖²_F)` and the two factors of
/// [`Blobness::factors`] into `blob`, `s2`.
#[allow(clippy::too_many_arguments)]
fn cache_scale(
    image: &[f32],
    width: usize,
    kernels: &ScaleKernels,
    execution: Execution,
    blobness: Blobness,
    norm: &mut [f32],
    blob: &mut [f32],
    s2: &mut [f32],
) {
    for_each_row(
        image,
        width,
        kernels,
        execution,
        [norm, blob, s2],
        #[inline(always)]
        |row, [norm, blob, s2]| {
            let pixels = norm.iter_mut().zip(blob.iter_mut().zip(s2.iter_mut()));
            for ((n, (b, s)), ((&xx, &xy), &yy)) in pixels.zip(row.xx.iter().zip(row.xy).zip(row.yy)) {
                *n = n.max(frobenius_sq(xx, xy, yy));
                let (la, lb) = eigenvalues(xx, xy, yy);
                (*b, *s) = blobness.factors(la, lb);
            }
        },
    );
}

/// `e^x` for `x ≤ 0` (clamped at −87, where it is ≈ 1.6e-38), relative error below 3e-7, without
/// branches or library calls so that the row loop vectorises.
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    // 1.5·2²³: adding it rounds to an integer and leaves that integer in the low mantissa bits.
    const ROUNDER: f32 = 12_582_912.0;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    let x = if x >= -87.0 { x.min(0.0) } else { -87.0 }; // NaN → −87 too
    let t = x * std::f32::consts::LOG2_E + ROUNDER;
    let n = t - ROUNDER;
    // e^x = 2^n · e^r with |r| ≤ ln2/2 (Cody–Waite reduction).
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let exponent = t.to_bits().wrapping_sub(ROUNDER.to_bits()) as i32; // n, in [−126, 0]
    p * f32::from_bits(((exponent + 127) as u32) << 23)
}

fn to_image(w: u32, h: u32, data: Vec<f32>) -> GrayF32 {
    ImageBuffer::from_raw(w, h, data).expect("buffer matches the image size")
}

#[cfg(test)]
mod tests {
    use super::super::simd::{Isa, with_isa};
    use super::*;
    use image::Luma;

    fn options(kernels: KernelStyle, sigmas: &[f32], c: StructureConstant, polarity: RidgePolarity) -> FrangiOptions {
        FrangiOptions { sigmas: sigmas.to_vec(), beta: 0.5, c, polarity, kernels }
    }

    #[test]
    fn fast_exp_matches_std() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -87.0 * f64::from(i) / 200_000.0;
            let got = f64::from(exp_nonpositive(x as f32));
            let want = f64::from(x as f32).exp();
            worst = worst.max((got - want).abs() / want);
        }
        assert!(worst < 3e-7, "worst relative error {worst}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert!(exp_nonpositive(-1e30) < 2e-38);
        assert!(exp_nonpositive(f32::NAN).is_finite());
    }

    #[test]
    fn min_max_is_the_nan_ignoring_fold() {
        let fold = |v: &[f32]| v.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        let ramp: Vec<f32> = (0..203).map(|i| ((i * 37) % 101) as f32 - 50.5).collect();
        let mut with_nan = ramp.clone();
        with_nan[3] = f32::NAN;
        with_nan[170] = f32::NAN;
        for v in [&ramp[..], &ramp[..5], &ramp[..16], &with_nan[..], &[f32::NAN; 9][..], &[][..]] {
            assert_eq!(min_max(v), fold(v), "{v:?}");
        }
    }

    #[test]
    fn a_dark_line_responds_on_the_line_only() {
        // ASCII art: a dark vertical line (.) on a light background (#).
        let art = ["##.##", "##.##", "##.##", "##.##", "##.##"];
        let image = GrayF32::from_fn(5, 5, |x, y| {
            Luma([if art[y as usize].as_bytes()[x as usize] == b'.' { 50.0 } else { 200.0 }])
        });
        for style in [KernelStyle::Kroon, KernelStyle::ZeroSum] {
            let v = frangi(&image, &options(style, &[0.55], StructureConstant::Fixed(7.0), RidgePolarity::Dark));
            assert!(v.get_pixel(2, 2)[0] > 0.9, "{style:?}");
            assert!(v.get_pixel(0, 2)[0] < 0.1, "{style:?}");
            let bright = frangi(&image, &options(style, &[0.55], StructureConstant::Fixed(7.0), RidgePolarity::Bright));
            assert_eq!(bright.get_pixel(2, 2)[0], 0.0, "{style:?}");
        }
    }

    #[test]
    fn parallel_equals_serial() {
        let image = GrayF32::from_fn(320, 260, |x, y| {
            Luma([((x * 7 + y * 13) % 23) as f32 * 10.0 + ((x / 9 + y / 5) % 2) as f32 * 40.0])
        });
        for (style, sigmas, c) in [
            (KernelStyle::Kroon, &[0.55f32][..], StructureConstant::Fixed(7.0)),
            (KernelStyle::ZeroSum, &[1.0, 2.0, 4.0][..], StructureConstant::Auto),
        ] {
            let o = options(style, sigmas, c, RidgePolarity::Dark);
            assert_eq!(frangi_with(&image, &o, Execution::Serial), frangi_with(&image, &o, Execution::Parallel));
        }
    }

    #[test]
    fn wide_instructions_give_the_portable_result_bit_for_bit() {
        let image = GrayF32::from_fn(101, 67, |x, y| {
            Luma([((x * 5 + y * 11) % 19) as f32 * 12.0 + ((x / 7 + y / 4) % 2) as f32 * 50.0])
        });
        for (style, c) in
            [(KernelStyle::Kroon, StructureConstant::Fixed(7.0)), (KernelStyle::ZeroSum, StructureConstant::Auto)]
        {
            let o = options(style, &[0.55, 1.5, 4.0], c, RidgePolarity::Dark);
            let wide = frangi_with(&image, &o, Execution::Serial);
            for isa in Isa::NARROWER {
                let narrow = with_isa(isa, || frangi_with(&image, &o, Execution::Serial));
                assert_eq!(wide, narrow, "{style:?} {isa:?}");
                let two_pass = with_isa(isa, || frangi_impl(&image, &o, Execution::Serial, 0));
                assert_eq!(wide, two_pass, "{style:?} {isa:?}");
            }
        }
    }

    #[test]
    fn cached_eigenvalues_equal_the_two_pass_path() {
        let image = GrayF32::from_fn(97, 61, |x, y| {
            Luma([((x * 5 + y * 11) % 19) as f32 * 12.0 + ((x / 7 + y / 4) % 2) as f32 * 50.0])
        });
        for style in [KernelStyle::Kroon, KernelStyle::ZeroSum] {
            for polarity in [RidgePolarity::Dark, RidgePolarity::Bright] {
                let o = options(style, &[0.55, 1.5, 2.5, 4.0], StructureConstant::Auto, polarity);
                for execution in [Execution::Serial, Execution::Parallel] {
                    let cached = frangi_impl(&image, &o, execution, usize::MAX);
                    assert_eq!(cached, frangi_impl(&image, &o, execution, 0), "{style:?} {polarity:?}");
                    assert!(cached.as_raw().iter().any(|&v| v > 0.0));
                }
            }
        }
    }
}
