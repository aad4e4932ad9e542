//! Fast area-average ("box") downscaling of RGB photos in integer arithmetic.
//!
//! Each output pixel is the mean of the source pixels it covers, partial pixels weighted by the
//! covered fraction (the exact area average of a piecewise-constant image, as OpenCV's
//! `INTER_AREA`). Weights are fixed point summing to exactly 2¹² per axis, so a constant image stays
//! exactly constant and the accumulators fit `u32` (255 · 2¹² · 2¹² + 2²³ < 2³²).
//!
//! The vertical pass runs first, one output row at a time (rows in parallel with rayon): every
//! source row is read once, contiguously, which auto-vectorises; the horizontal pass then works on
//! one accumulated row. On a 12 MP photo → 1600 px this is several times faster than
//! `imageops::resize(.., FilterType::Triangle)`, which computes in `f32` with wider kernels.

use image::RgbImage;
use rayon::prelude::*;

use super::vesselness::simd::dispatch;

/// Sources with at least this many pixels (4 Mi, e.g. a full-size 12 MP photo) are resampled with
/// rows in parallel when called from outside a rayon pool; smaller ones, and every call from a pool
/// job (the HTTP service's analyses), serially — see
/// [`Execution::for_size`](super::vesselness::hessian::Execution::for_size) for why.
pub const PARALLEL_MIN_SOURCE_PIXELS: u64 = 1 << 22;

/// Fixed-point bits of each axis' weights.
const WEIGHT_BITS: u32 = 12;
const WEIGHT_ONE: u64 = 1 << WEIGHT_BITS;

/// The source taps of each output index along one axis: output `i` is
/// `Σ weights[offsets[i]..offsets[i + 1]][k] · src[first[i] + k]`, weights summing to 2¹².
struct Taps {
    first: Vec<u32>,
    offsets: Vec<u32>,
    weights: Vec<u32>,
}

impl Taps {
    /// Area-average taps from `src_len` source pixels to `dst_len` output pixels.
    fn new(src_len: u32, dst_len: u32) -> Taps {
        let (n, m) = (u64::from(src_len), u64::from(dst_len));
        let mut first = Vec::with_capacity(dst_len as usize);
        let mut offsets = Vec::with_capacity(dst_len as usize + 1);
        let mut weights = Vec::new();
        offsets.push(0);
        // In units of 1/(src_len·dst_len) of the image: output i covers [i·n, (i+1)·n),
        // source j covers [j·m, (j+1)·m).
        for i in 0..m {
            let (a, b) = (i * n, (i + 1) * n);
            let (j0, j1) = (a / m, b.div_ceil(m).min(n));
            first.push(j0 as u32);
            // Cumulative rounding keeps every weight ≥ 0 and the sum exactly WEIGHT_ONE.
            let cum = |p: u64| ((p - a) * WEIGHT_ONE + n / 2) / n;
            for j in j0..j1 {
                let lo = (j * m).max(a);
                let hi = ((j + 1) * m).min(b);
                weights.push((cum(hi) - cum(lo)) as u32);
            }
            offsets.push(weights.len() as u32);
        }
        Taps { first, offsets, weights }
    }

    fn get(&self, i: usize) -> (usize, &[u32]) {
        (self.first[i] as usize, &self.weights[self.offsets[i] as usize..self.offsets[i + 1] as usize])
    }
}

/// `photo` resampled to `width × height` by area averaging (meant for downscaling; upscaling works
/// but is a plain box/linear mix). Returns a copy when the size is unchanged.
///
/// # Panics
/// When `width` or `height` is 0.
pub fn downscale_area(photo: &RgbImage, width: u32, height: u32) -> RgbImage {
    assert!(width > 0 && height > 0, "the output must have pixels");
    let (w, h) = photo.dimensions();
    if (w, h) == (width, height) {
        return photo.clone();
    }
    if w == 0 || h == 0 {
        return RgbImage::new(width, height);
    }
    let xs = Taps::new(w, width);
    let ys = Taps::new(h, height);
    let src = photo.as_raw();
    let src_stride = w as usize * 3;
    let dst_stride = width as usize * 3;
    let mut out = vec![0u8; dst_stride * height as usize];
    let row_job = |acc: &mut Vec<u32>, (y, out_row): (usize, &mut [u8])| {
        // AVX-512 or AVX2 when the CPU has it: the vertical pass's u32 multiply-adds go 16 or 8 lanes wide.
        dispatch(
            #[inline(always)]
            || {
                let (y0, wy) = ys.get(y);
                acc.fill(0);
                for (k, &weight) in wy.iter().enumerate() {
                    let row = &src[(y0 + k) * src_stride..(y0 + k + 1) * src_stride];
                    for (a, &p) in acc.iter_mut().zip(row) {
                        *a += weight * u32::from(p);
                    }
                }
                for (x, out_px) in out_row.chunks_exact_mut(3).enumerate() {
                    let (x0, wx) = xs.get(x);
                    let mut sum = [1u32 << (2 * WEIGHT_BITS - 1); 3];
                    for (k, &weight) in wx.iter().enumerate() {
                        let a = &acc[(x0 + k) * 3..(x0 + k) * 3 + 3];
                        sum[0] += weight * a[0];
                        sum[1] += weight * a[1];
                        sum[2] += weight * a[2];
                    }
                    for (o, s) in out_px.iter_mut().zip(sum) {
                        *o = (s >> (2 * WEIGHT_BITS)) as u8;
                    }
                }
            },
        )
    };
    if rayon::current_thread_index().is_none() && u64::from(w) * u64::from(h) >= PARALLEL_MIN_SOURCE_PIXELS {
        out.par_chunks_mut(dst_stride).enumerate().for_each_init(|| vec![0u32; src_stride], row_job);
    } else {
        let mut acc = vec![0u32; src_stride];
        out.chunks_mut(dst_stride).enumerate().for_each(|item| row_job(&mut acc, item));
    }
    RgbImage::from_raw(width, height, out).expect("the buffer has width × height × 3 bytes")
}

/// The size of `(w, h)` scaled so that its longest side is `max_side` (rounded, at least 1), or
/// `None` when it already fits or `max_side` is 0.
pub fn fit_within(w: u32, h: u32, max_side: u32) -> Option<(u32, u32)> {
    let longest = w.max(h);
    if max_side == 0 || longest <= max_side {
        return None;
    }
    let scale = f64::from(max_side) / f64::from(longest);
    let nw = ((f64::from(w) * scale).round() as u32).max(1);
    let nh = ((f64::from(h) * scale).round() as u32).max(1);
    Some((nw, nh))
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    #[test]
    fn taps_sum_to_one_and_cover_the_source() {
        for (n, m) in [(4000, 1600), (3000, 1200), (7, 3), (5, 5), (3, 7), (1024, 1), (1, 1)] {
            let t = Taps::new(n, m);
            for i in 0..m as usize {
                let (first, w) = t.get(i);
                assert_eq!(w.iter().sum::<u32>(), 1 << WEIGHT_BITS, "{n}→{m} at {i}");
                assert!(first + w.len() <= n as usize);
            }
        }
    }

    #[test]
    fn constant_stays_constant_and_integer_factors_are_exact_means() {
        let photo = RgbImage::from_pixel(401, 203, Rgb([255, 7, 0]));
        let small = downscale_area(&photo, 97, 31);
        assert!(small.pixels().all(|p| *p == Rgb([255, 7, 0])));
        // 2×2 blocks: the mean of 0, 10, 20, 30 is 15.
        let photo = RgbImage::from_fn(4, 2, |x, y| {
            let v = [0u8, 10, 20, 30][(x % 2 + 2 * y) as usize];
            Rgb([v, v, 255 - v])
        });
        let small = downscale_area(&photo, 2, 1);
        assert_eq!(small.get_pixel(0, 0), &Rgb([15, 15, 240]));
        assert_eq!(small.get_pixel(1, 0), &Rgb([15, 15, 240]));
    }

    #[test]
    fn fractional_factor_weights_partial_pixels() {
        // 3 → 2: output 0 = (p0 + p1/2)/1.5, output 1 = (p1/2 + p2)/1.5.
        let photo = RgbImage::from_fn(3, 1, |x, _| Rgb([[0u8, 90, 180][x as usize]; 3]));
        let small = downscale_area(&photo, 2, 1);
        assert_eq!(small.get_pixel(0, 0).0[0], 30);
        assert_eq!(small.get_pixel(1, 0).0[0], 150);
    }

    #[test]
    fn fit_within_keeps_the_aspect() {
        assert_eq!(fit_within(4000, 3000, 1600), Some((1600, 1200)));
        assert_eq!(fit_within(384, 512, 1600), None);
        assert_eq!(fit_within(384, 512, 0), None);
    }
}
