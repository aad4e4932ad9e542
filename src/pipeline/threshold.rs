//! Binarisation of the vesselness map: MATLAB `graythresh` (Otsu) and `im2bw`.
//!
//! References: N. Otsu, *A Threshold Selection Method from Gray-Level Histograms*, IEEE Trans. SMC
//! 9(1), 1979, doi:10.1109/TSMC.1979.4310076; MATLAB `graythresh` and `im2bw` documentation.

use super::definitions::{GrayF32, Mask};
use super::vesselness::simd::dispatch;

/// How the vesselness (in `[0, 1]`) is turned into a mask.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThresholdMethod {
    /// MATLAB `graythresh`: Otsu's level on a 256-bin histogram of `round(255·V)`.
    Otsu,
    /// A fixed level in `[0, 1]`.
    Fixed(f32),
}

/// MATLAB `graythresh` of an image with values in `[0, 1]`: the Otsu level in `[0, 1]`.
///
/// Values are quantised as `im2uint8` does (`round(255·v)`, half away from zero, clamped to
/// 0–255); non-finite values count as 0. When several bins share the maximal between-class variance
/// their mean index is used; when no finite maximum exists (a constant image) the level is 0.
pub fn otsu_level(image: &GrayF32) -> f32 {
    let counts = histogram(image.as_raw());
    let total = image.as_raw().len() as f64;
    if total == 0.0 {
        return 0.0;
    }
    // omega(k) and mu(k) are cumulative sums with 1-based bin indices k, as in graythresh.m.
    let mut omega = [0f64; 256];
    let mut mu = [0f64; 256];
    let (mut w, mut m) = (0.0, 0.0);
    for k in 0..256 {
        let p = counts[k] as f64 / total;
        w += p;
        m += p * (k + 1) as f64;
        omega[k] = w;
        mu[k] = m;
    }
    let mu_t = mu[255];
    let sigma_b: Vec<f64> =
        (0..256).map(|k| (mu_t * omega[k] - mu[k]).powi(2) / (omega[k] * (1.0 - omega[k]))).collect();
    // MATLAB's max ignores NaN; 0/0 at the ends is NaN, x/0 is inf (then "no finite maximum").
    let max = sigma_b.iter().copied().filter(|v| !v.is_nan()).fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return 0.0;
    }
    let idx: Vec<f64> = (0..256).filter(|&k| sigma_b[k] == max).map(|k| (k + 1) as f64).collect();
    let mean_idx = idx.iter().sum::<f64>() / idx.len() as f64;
    ((mean_idx - 1.0) / 255.0) as f32
}

/// `im2uint8`'s level of `v`: `round(255·v)` half away from zero, clamped to 0–255; 0 for a
/// non-finite `v`. Written without `f32::round`, which is a library call on baseline x86-64
/// (a third of the stage's time), and without a float-to-integer conversion, which costs several
/// instructions a lane in vector code: adding 2²³ to `0 ≤ x ≤ 255` leaves its nearest integer in
/// the low mantissa bits; one less when that rounded up gives `⌊x⌋`, and both `⌊x⌋` and `x − ⌊x⌋`
/// are exact, so comparing the fraction with ½ rounds exactly as `round` does (tested).
#[inline(always)]
fn quantise(v: f32) -> usize {
    const TWO_POW_23: f32 = 8_388_608.0;
    let x = (255.0 * v).clamp(0.0, 255.0);
    let shifted = x + TWO_POW_23;
    let nearest = shifted - TWO_POW_23;
    let rounded_up = nearest > x;
    let floor = nearest - if rounded_up { 1.0 } else { 0.0 };
    let whole = (shifted.to_bits() & 0x1ff).wrapping_sub(u32::from(rounded_up));
    let level = whole + u32::from(x - floor >= 0.5);
    (if v.is_finite() { level } else { 0 }) as usize
}

/// Values quantised per block of [`histogram`].
const BLOCK: usize = 1024;
/// Blocks between flushes of [`histogram`]'s `u32` tables into the `u64` counts.
const FLUSH_EVERY_BLOCKS: usize = 1 << 20;

/// The 256-bin histogram of [`quantise`]`(v)` over `values`.
///
/// Block by block: the levels are computed first, vectorised under [`dispatch`] (the same
/// operations per value as `quantise` alone), then counted into four interleaved tables, so that
/// runs of equal levels — most of a vesselness map is 0 — do not wait on one counter's previous
/// increment.
fn histogram(values: &[f32]) -> [u64; 256] {
    let mut counts = [0u64; 256];
    let mut levels = [0u8; BLOCK];
    let mut tables = [[0u32; 256]; 4];
    for (k, block) in values.chunks(BLOCK).enumerate() {
        let levels = &mut levels[..block.len()];
        dispatch(
            #[inline(always)]
            || {
                for (level, &v) in levels.iter_mut().zip(block) {
                    *level = quantise(v) as u8;
                }
            },
        );
        let quads = levels.chunks_exact(4);
        for &l in quads.remainder() {
            tables[0][usize::from(l)] += 1;
        }
        for quad in quads {
            for (table, &l) in tables.iter_mut().zip(quad) {
                table[usize::from(l)] += 1;
            }
        }
        // A table counts at most BLOCK / 4 + 3 values a block: flush long before u32 overflows.
        if k % FLUSH_EVERY_BLOCKS == FLUSH_EVERY_BLOCKS - 1 {
            flush(&mut tables, &mut counts);
        }
    }
    flush(&mut tables, &mut counts);
    counts
}

fn flush(tables: &mut [[u32; 256]; 4], counts: &mut [u64; 256]) {
    for table in tables.iter_mut() {
        for (c, t) in counts.iter_mut().zip(table.iter_mut()) {
            *c += u64::from(std::mem::take(t));
        }
    }
}

/// The level `method` selects for `image`.
pub fn threshold_level(image: &GrayF32, method: ThresholdMethod) -> f32 {
    match method {
        ThresholdMethod::Otsu => otsu_level(image),
        ThresholdMethod::Fixed(level) => level,
    }
}

/// MATLAB `im2bw(image, level)`: foreground (255) where the value is strictly greater than `level`.
pub fn binarize(image: &GrayF32, level: f32) -> Mask {
    let mut data = Vec::with_capacity(image.as_raw().len());
    dispatch(
        #[inline(always)]
        || data.extend(image.as_raw().iter().map(|&v| if v > level { 255u8 } else { 0 })),
    );
    Mask::from_raw(image.width(), image.height(), data).expect("one mask value per pixel")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::vesselness::simd::{Isa, with_isa};

    fn image(values: &[f32]) -> GrayF32 {
        GrayF32::from_raw(values.len() as u32, 1, values.to_vec()).unwrap()
    }

    #[test]
    fn constant_image_has_level_zero() {
        assert_eq!(otsu_level(&image(&[0.3; 20])), 0.0);
        assert_eq!(otsu_level(&image(&[0.0; 20])), 0.0);
    }

    #[test]
    fn two_levels_are_split_between_them() {
        // Every bin between the two values separates them equally well; graythresh takes the mean
        // of the tied bins, so the level falls between the two quantised values.
        let level = otsu_level(&image(&[0.2, 0.2, 0.8, 0.8]));
        let q_low = (0.2f32 * 255.0).round();
        let q_high = (0.8f32 * 255.0).round();
        assert!(level * 255.0 >= q_low && level * 255.0 < q_high, "level {level}");
        let mask = binarize(&image(&[0.2, 0.2, 0.8, 0.8]), level);
        assert_eq!(mask.as_raw(), &vec![0, 0, 255, 255]);
    }

    #[test]
    fn binarize_is_strictly_greater() {
        let mask = binarize(&image(&[0.4, 0.5, 0.6]), 0.5);
        assert_eq!(mask.as_raw(), &vec![0, 0, 255]);
    }

    #[test]
    fn quantise_equals_round_then_clamp() {
        let reference = |v: f32| if v.is_finite() { (255.0 * v).round().clamp(0.0, 255.0) as usize } else { 0 };
        // Every 97th f32 in [0, 1.01], the values around each tie, and the non-finite ones.
        let positives = (0..=1.01f32.to_bits()).step_by(97).map(f32::from_bits);
        let ties = (0..=256u32).flat_map(|k| {
            let x = (k as f32 - 0.5) / 255.0;
            [x.next_down(), x, x.next_up(), -x]
        });
        for v in positives.chain(ties).chain([f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MAX, -0.0]) {
            assert_eq!(quantise(v), reference(v), "{v:e}");
        }
    }

    #[test]
    fn histogram_counts_each_value_once() {
        // More than one block, a partial last block, every level, non-finite values.
        let values: Vec<f32> = (0..5000u32)
            .map(|i| match i % 997 {
                0 => f32::NAN,
                1 => f32::INFINITY,
                _ => (i % 263) as f32 / 257.0,
            })
            .collect();
        let mut reference = [0u64; 256];
        for &v in &values {
            reference[quantise(v)] += 1;
        }
        assert_eq!(histogram(&values), reference);
        for isa in Isa::NARROWER {
            assert_eq!(with_isa(isa, || histogram(&values)), reference, "{isa:?}");
        }
        assert_eq!(histogram(&[]), [0u64; 256]);
    }

    #[test]
    fn nan_counts_as_zero() {
        let level = otsu_level(&image(&[f32::NAN, 0.0, 1.0, 1.0]));
        assert!(level.is_finite());
    }
}
