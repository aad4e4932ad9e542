//! Local contrast normalisation of a grey image: each pixel's difference from its neighbourhood's
//! mean, divided by the neighbourhood's standard deviation (floored), so that a branch against dark
//! grass responds to the Hessian as strongly as one against a bright sky.
//!
//! Reference: the divisive normalisation of Pinto, Cox and DiCarlo, *Why is real-world visual object
//! recognition hard?*, PLoS Comput. Biol. 4(1), 2008, doi:10.1371/journal.pcbi.0040027 (their
//! "local normalisation": subtract the local mean, divide by the local norm where it exceeds a
//! floor), with a triangular window (a box applied twice) instead of a flat one, so that the local
//! mean has no kinks for the Hessian to read as ridges where a strong edge enters the window.

use super::definitions::GrayF32;

/// Tunables of [`normalize_local_contrast`]; lengths are pixels of the analysed image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContrastOptions {
    /// Radius of each of the two box passes of the window (the triangular window reaches twice as
    /// far), pixels; 0 turns the normalisation off.
    pub window_px: f64,
    /// The floor of the local standard deviation as a share of its 90th percentile over the image,
    /// in `(0, 1]`: flat regions (sensor noise, a clear sky) are amplified at most by its inverse
    /// relative to the most contrasted ones. 1 divides every pixel by the same value.
    pub floor_share: f64,
}

/// `(g − m) · p90(s) / max(s, floor_share · p90(s))` per pixel, with `m` and `s` the mean and the
/// standard deviation of `gray` over the triangular window of [`ContrastOptions::window_px`]
/// (clipped at the image's borders), and `p90` the 90th percentile of `s` over the image. The
/// output keeps the grey levels' scale where the contrast is strongest; scaling `gray` by `k`
/// scales the output by `k`. A flat image gives 0 everywhere; `window_px` 0 returns `gray` as is.
pub fn normalize_local_contrast(gray: &GrayF32, options: &ContrastOptions) -> GrayF32 {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let r = options.window_px.round() as usize;
    if r == 0 || w == 0 || h == 0 {
        return gray.clone();
    }
    let g = &gray.as_raw()[..w * h];
    let values: Vec<f64> = g.iter().map(|&v| f64::from(v)).collect();
    let squares: Vec<f64> = values.iter().map(|v| v * v).collect();
    let triangle = |v: &[f64]| box_mean(&box_mean(v, w, h, r), w, h, r);
    let mean = triangle(&values);
    let mean_sq = triangle(&squares);
    let deviation: Vec<f32> = mean.iter().zip(&mean_sq).map(|(m, m2)| (m2 - m * m).max(0.0).sqrt() as f32).collect();
    let reference = percentile_90(&deviation);
    if reference <= 0.0 {
        return GrayF32::from_raw(w as u32, h as u32, vec![0.0; w * h]).expect("one value per pixel");
    }
    let floor = (options.floor_share as f32 * reference).max(f32::MIN_POSITIVE);
    let out = g
        .iter()
        .zip(&mean)
        .zip(&deviation)
        .map(|((&v, &m), &s)| (f64::from(v) - m) as f32 * (reference / s.max(floor)))
        .collect();
    GrayF32::from_raw(w as u32, h as u32, out).expect("one value per pixel")
}

/// The mean of `values` (row-major `w × h`) over the `(2r + 1)²` box around each pixel, clipped at
/// the borders (the mean of the pixels inside the image): a row pass and a column pass of prefix
/// sums.
fn box_mean(values: &[f64], w: usize, h: usize, r: usize) -> Vec<f64> {
    let mut rows = vec![0.0; w * h];
    let mut prefix = vec![0.0; w.max(h) + 1];
    for (row, out) in values.chunks_exact(w).zip(rows.chunks_exact_mut(w)) {
        for (x, &v) in row.iter().enumerate() {
            prefix[x + 1] = prefix[x] + v;
        }
        for (x, o) in out.iter_mut().enumerate() {
            let (a, b) = (x.saturating_sub(r), (x + r + 1).min(w));
            *o = (prefix[b] - prefix[a]) / (b - a) as f64;
        }
    }
    let mut out = vec![0.0; w * h];
    let mut column = vec![0.0; h];
    for x in 0..w {
        for y in 0..h {
            prefix[y + 1] = prefix[y] + rows[y * w + x];
        }
        for (y, c) in column.iter_mut().enumerate() {
            let (a, b) = (y.saturating_sub(r), (y + r + 1).min(h));
            *c = (prefix[b] - prefix[a]) / (b - a) as f64;
        }
        for (y, &c) in column.iter().enumerate() {
            out[y * w + x] = c;
        }
    }
    out
}

/// The 90th percentile of `values` (the value at rank `⌊0.9·(n − 1)⌋` in ascending order).
fn percentile_90(values: &[f32]) -> f32 {
    let mut sorted = values.to_vec();
    let rank = (sorted.len() - 1) * 9 / 10;
    *sorted.select_nth_unstable_by(rank, f32::total_cmp).1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> GrayF32 {
        GrayF32::from_fn(w, h, |x, y| image::Luma([f(x, y)]))
    }

    const OPTIONS: ContrastOptions = ContrastOptions { window_px: 6.0, floor_share: 0.2 };

    /// The box mean by its definition, pixel by pixel.
    fn box_mean_reference(values: &[f64], w: usize, h: usize, r: usize) -> Vec<f64> {
        let mut out = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                let (mut sum, mut n) = (0.0, 0.0);
                for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                    for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                        sum += values[yy * w + xx];
                        n += 1.0;
                    }
                }
                out[y * w + x] = sum / n;
            }
        }
        out
    }

    #[test]
    fn box_mean_equals_its_definition() {
        let (w, h) = (13, 9);
        let values: Vec<f64> = (0..w * h).map(|i| ((i * 37) % 11) as f64 - 3.0).collect();
        for r in [1, 2, 5, 20] {
            let fast = box_mean(&values, w, h, r);
            let reference = box_mean_reference(&values, w, h, r);
            for (a, b) in fast.iter().zip(&reference) {
                assert!((a - b).abs() < 1e-9, "r {r}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn a_flat_image_gives_zero_and_off_gives_the_input() {
        let flat = image(20, 15, |_, _| 120.0);
        assert!(normalize_local_contrast(&flat, &OPTIONS).as_raw().iter().all(|&v| v == 0.0));
        let ramp = image(20, 15, |x, y| (x * 3 + y) as f32);
        assert_eq!(normalize_local_contrast(&ramp, &ContrastOptions { window_px: 0.0, ..OPTIONS }), ramp);
    }

    #[test]
    fn scaling_the_image_scales_the_output() {
        let stripes = image(40, 30, |x, y| 100.0 + 40.0 * ((x as f32 * 0.7).sin() + (y % 7) as f32 * 0.3));
        let a = normalize_local_contrast(&stripes, &OPTIONS);
        let dim = image(40, 30, |x, y| 0.35 * stripes.get_pixel(x, y)[0]);
        let b = normalize_local_contrast(&dim, &OPTIONS);
        for (&a, &b) in a.as_raw().iter().zip(b.as_raw()) {
            assert!((0.35 * a - b).abs() < 1e-3, "{a} · 0.35 vs {b}");
        }
    }

    /// Two equal lines, one drawn at a fifth of the other's contrast on its own side of the image:
    /// normalised, they stand out from their surroundings alike.
    #[test]
    fn a_low_contrast_line_is_raised_to_a_high_contrast_ones_level() {
        let (w, h) = (80, 40);
        let line = |x: u32, y: u32, at: u32, depth: f32| {
            let base = if x < w / 2 { 200.0 } else { 60.0 };
            if x == at { base - depth } else { base + if (x + 3 * y) % 5 == 0 { 1.0 } else { 0.0 } }
        };
        let img = image(w, h, |x, y| if x < w / 2 { line(x, y, 20, 50.0) } else { line(x, y, 60, 10.0) });
        let out = normalize_local_contrast(&img, &ContrastOptions { window_px: 8.0, floor_share: 0.05 });
        let depth = |at: u32| out.get_pixel(at, 20)[0] - 0.5 * (out.get_pixel(at - 3, 20)[0] + out.get_pixel(at + 3, 20)[0]);
        let (strong, weak) = (depth(20), depth(60));
        assert!(strong < 0.0 && weak < 0.0, "{strong} {weak}");
        assert!((weak / strong - 1.0).abs() < 0.25, "strong {strong}, weak {weak}: before 50 vs 10");
        // Without the normalisation's division the ratio stays a fifth.
        let flat = normalize_local_contrast(&img, &ContrastOptions { window_px: 8.0, floor_share: 1.0 });
        let d = |at: u32| flat.get_pixel(at, 20)[0] - 0.5 * (flat.get_pixel(at - 3, 20)[0] + flat.get_pixel(at + 3, 20)[0]);
        assert!((d(60) / d(20) - 0.2).abs() < 0.02, "{} {}", d(20), d(60));
    }
}
