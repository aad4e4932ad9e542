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

/// The source taps of each output index along one axis, padded with zero weights to one count
/// `len` for all outputs, so that the horizontal pass runs a fixed number of taps (a constant of
/// the compiled loop, [`horizontal_taps`]): output `i` is `Σₖ weights[i·len + k] · src[first[i] + k]`,
/// weights summing to 2¹².
struct Taps {
    first: Vec<u32>,
    len: usize,
    weights: Vec<u32>,
}

impl Taps {
    /// Area-average taps from `src_len` source pixels to `dst_len` output pixels.
    fn new(src_len: u32, dst_len: u32) -> Taps {
        let (n, m) = (u64::from(src_len), u64::from(dst_len));
        // In units of 1/(src_len·dst_len) of the image: output i covers [i·n, (i+1)·n),
        // source j covers [j·m, (j+1)·m).
        let window = |i: u64| ((i * n) / m, ((i + 1) * n).div_ceil(m).min(n));
        let len = (0..m).map(window).map(|(j0, j1)| j1 - j0).max().unwrap_or(1) as usize;
        let mut first = Vec::with_capacity(dst_len as usize);
        let mut weights = vec![0; dst_len as usize * len];
        for (i, row) in (0..m).zip(weights.chunks_exact_mut(len)) {
            let (j0, j1) = window(i);
            // Every window fits the source (its own taps do), so a window at the end starts
            // earlier and its leading weights stay 0.
            let start = j0.min(n - len as u64);
            first.push(start as u32);
            let (a, b) = (i * n, (i + 1) * n);
            // Cumulative rounding keeps every weight ≥ 0 and the sum exactly WEIGHT_ONE.
            let cum = |p: u64| ((p - a) * WEIGHT_ONE + n / 2) / n;
            for j in j0..j1 {
                let lo = (j * m).max(a);
                let hi = ((j + 1) * m).min(b);
                row[(j - start) as usize] = (cum(hi) - cum(lo)) as u32;
            }
        }
        Taps { first, len, weights }
    }

    fn get(&self, i: usize) -> (usize, &[u32]) {
        (self.first[i] as usize, &self.weights[i * self.len..(i + 1) * self.len])
    }
}

/// The rounding constant and the shift back from the two axes' fixed point.
const ROUND: u32 = 1 << (2 * WEIGHT_BITS - 1);
const SHIFT: u32 = 2 * WEIGHT_BITS;

/// The horizontal pass over one vertically accumulated row (`acc`, interleaved RGB) with `len`
/// taps an output pixel. Inlined into [`horizontal`] with `len` a constant, so that the taps
/// unroll into straight-line multiply-adds.
#[inline(always)]
fn horizontal_taps(acc: &[u32], xs: &Taps, out_row: &mut [u8], len: usize) {
    for ((out_px, &x0), w) in out_row.chunks_exact_mut(3).zip(&xs.first).zip(xs.weights.chunks_exact(len)) {
        let mut sum = [ROUND; 3];
        for (px, &weight) in acc[x0 as usize * 3..][..3 * len].chunks_exact(3).zip(w) {
            sum[0] += weight * px[0];
            sum[1] += weight * px[1];
            sum[2] += weight * px[2];
        }
        for (o, s) in out_px.iter_mut().zip(sum) {
            *o = (s >> SHIFT) as u8;
        }
    }
}

/// [`horizontal_taps`] compiled for `T` taps; called through a function pointer
/// ([`horizontal_pass`]), once a row.
fn horizontal<const T: usize>(acc: &[u32], xs: &Taps, out_row: &mut [u8]) {
    horizontal_taps(acc, xs, out_row, T);
}

/// [`horizontal_taps`] for any tap count (windows wider than 16 source pixels: reductions beyond 15×).
fn horizontal_any(acc: &[u32], xs: &Taps, out_row: &mut [u8]) {
    horizontal_taps(acc, xs, out_row, xs.len);
}

/// The horizontal pass for `xs`'s tap count.
fn horizontal_pass(len: usize) -> fn(&[u32], &Taps, &mut [u8]) {
    macro_rules! fixed {
        ($($t:literal)+) => {
            match len {
                $($t => horizontal::<$t>,)+
                _ => horizontal_any,
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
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
    let horizontal = horizontal_pass(xs.len);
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
                let row = |k: usize| &src[(y0 + k) * src_stride..(y0 + k + 1) * src_stride];
                let mut taps = wy.iter().enumerate().filter(|&(_, &weight)| weight != 0);
                // The first tap writes the accumulator, the others add to it.
                let (k, &weight) = taps.next().expect("the weights sum to 2^12");
                for (a, &p) in acc.iter_mut().zip(row(k)) {
                    *a = weight * u32::from(p);
                }
                for (k, &weight) in taps {
                    for (a, &p) in acc.iter_mut().zip(row(k)) {
                        *a += weight * u32::from(p);
                    }
                }
            },
        );
        horizontal(acc, &xs, out_row);
    };
    if rayon::current_thread_index().is_none() && u64::from(w) * u64::from(h) >= PARALLEL_MIN_SOURCE_PIXELS {
        out.par_chunks_mut(dst_stride).enumerate().for_each_init(|| vec![0u32; src_stride], row_job);
    } else {
        let mut acc = vec![0u32; src_stride];
        out.chunks_mut(dst_stride).enumerate().for_each(|item| row_job(&mut acc, item));
    }
    RgbImage::from_raw(width, height, out).expect("the buffer has width × height × 3 bytes")
}

/// `photo` at half size, `⌈w/2⌉ × ⌈h/2⌉`: each output pixel the rounded mean of a 2×2 block (an
/// odd last column or row is averaged with itself, as a scaled JPEG decode pads its edge blocks).
/// For even sides this is exactly [`downscale_area`] to half the size, in one pass with 16-bit
/// sums instead of the general taps: what stands in for a 1/2-scale JPEG decode
/// ([`decode_image_scaled`](super::decode::decode_image_scaled)), so that the later area downscales
/// read a quarter of the pixels.
pub fn halve_area(photo: &RgbImage) -> RgbImage {
    let (w, h) = photo.dimensions();
    let (hw, hh) = (w.div_ceil(2), h.div_ceil(2));
    let src = photo.as_raw();
    let src_stride = w as usize * 3;
    let dst_stride = hw as usize * 3;
    let mut out = vec![0u8; dst_stride * hh as usize];
    if out.is_empty() {
        return RgbImage::new(hw, hh);
    }
    // Per output row: the two source rows' sums (16 bits), then at every byte the rounded mean of
    // its sum and the one a pixel to the right (both contiguous loops, which vectorise), then the
    // means of every second pixel kept, two output pixels at a time.
    let pairs = (w / 2) as usize;
    let row_job = |(sum, means): &mut (Vec<u16>, Vec<u8>), (y, out_row): (usize, &mut [u8])| {
        let top = &src[2 * y * src_stride..][..src_stride];
        let bottom = if 2 * y + 1 < h as usize { &src[(2 * y + 1) * src_stride..][..src_stride] } else { top };
        dispatch(
            #[inline(always)]
            || {
                for ((s, &a), &b) in sum.iter_mut().zip(top).zip(bottom) {
                    *s = u16::from(a) + u16::from(b);
                }
                for ((m, &a), &b) in means.iter_mut().zip(sum.iter()).zip(&sum[3..]) {
                    *m = ((a + b + 2) >> 2) as u8;
                }
            },
        );
        for (o, m) in out_row[..pairs / 2 * 6].chunks_exact_mut(6).zip(means.chunks_exact(12)) {
            o[..3].copy_from_slice(&m[..3]);
            o[3..].copy_from_slice(&m[6..9]);
        }
        if pairs % 2 == 1 {
            let x = pairs - 1;
            out_row[3 * x..3 * x + 3].copy_from_slice(&means[6 * x..6 * x + 3]);
        }
        if w % 2 == 1 {
            let (o, s) = (&mut out_row[dst_stride - 3..], &sum[src_stride - 3..]);
            for (o, &s) in o.iter_mut().zip(s) {
                *o = ((2 * s + 2) >> 2) as u8;
            }
        }
    };
    // `means` has a row's length; its last pixel (no right-hand neighbour) is never read.
    let buffers = || (vec![0u16; src_stride], vec![0u8; src_stride]);
    if rayon::current_thread_index().is_none() && u64::from(w) * u64::from(h) >= PARALLEL_MIN_SOURCE_PIXELS {
        out.par_chunks_mut(dst_stride).enumerate().for_each_init(buffers, row_job);
    } else {
        let mut scratch = buffers();
        out.chunks_mut(dst_stride).enumerate().for_each(|item| row_job(&mut scratch, item));
    }
    RgbImage::from_raw(hw, hh, out).expect("the buffer has ⌈w/2⌉ × ⌈h/2⌉ × 3 bytes")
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
    use crate::test_noise::SplitMix64;
    use image::Rgb;

    #[test]
    fn taps_sum_to_one_and_cover_the_source() {
        for (n, m) in [(4000, 1600), (3000, 1200), (7, 3), (5, 5), (3, 7), (1024, 1), (1, 1)] {
            let t = Taps::new(n, m);
            for i in 0..m as usize {
                let (first, w) = t.get(i);
                assert_eq!(w.iter().sum::<u32>(), 1 << WEIGHT_BITS, "{n}→{m} at {i}");
                assert_eq!(w.len(), t.len);
                assert!(first + t.len <= n as usize);
            }
        }
    }

    /// The area average by its definition, pixel by pixel in `u64`: the weight of source pixel `j`
    /// in output `i` is its share of `[i·n, (i+1)·n)` in cumulatively rounded 2¹² fixed point.
    fn reference(photo: &RgbImage, width: u32, height: u32) -> RgbImage {
        let weights = |n: u64, m: u64, i: u64| -> Vec<(u64, u64)> {
            let (a, b) = (i * n, (i + 1) * n);
            let cum = |p: u64| ((p - a) * WEIGHT_ONE + n / 2) / n;
            (a / m..b.div_ceil(m).min(n)).map(|j| (j, cum(((j + 1) * m).min(b)) - cum((j * m).max(a)))).collect()
        };
        let (w, h) = photo.dimensions();
        RgbImage::from_fn(width, height, |x, y| {
            let mut sum = [u64::from(ROUND); 3];
            for (sy, wy) in weights(u64::from(h), u64::from(height), u64::from(y)) {
                for (sx, wx) in weights(u64::from(w), u64::from(width), u64::from(x)) {
                    let p = photo.get_pixel(sx as u32, sy as u32);
                    for (s, &v) in sum.iter_mut().zip(&p.0) {
                        *s += wx * wy * u64::from(v);
                    }
                }
            }
            Rgb(sum.map(|s| (s >> SHIFT) as u8))
        })
    }

    #[test]
    fn every_tap_count_gives_the_area_average_by_its_definition() {
        // Noise, so that a tap read from the wrong source pixel shows; factors from 1 to 40, tap
        // windows of 1 to 41 pixels (the fixed-count passes up to 16, `horizontal_any` above).
        let mut rng = SplitMix64::new(0x2545_f491);
        let photo = RgbImage::from_fn(403, 117, |_, _| {
            let [r, g, b, ..] = rng.next_u64().to_le_bytes();
            Rgb([r, g, b])
        });
        let sizes = [(403, 116), (402, 117), (201, 58), (134, 39), (100, 50), (57, 17), (31, 9), (10, 3), (1, 1)];
        let lens: Vec<usize> = sizes.iter().map(|&(width, _)| Taps::new(403, width).len).collect();
        assert!(lens.contains(&1) && lens.contains(&4) && lens.iter().any(|&len| len > 16), "{lens:?}");
        for (width, height) in sizes {
            assert_eq!(downscale_area(&photo, width, height), reference(&photo, width, height), "{width}×{height}");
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
    fn halving_is_the_area_average_of_2x2_blocks() {
        let mut rng = SplitMix64::new(0x51ed_270b);
        let mut noise = |w, h| {
            RgbImage::from_fn(w, h, |_, _| {
                let [r, g, b, ..] = rng.next_u64().to_le_bytes();
                Rgb([r, g, b])
            })
        };
        // Even sides: exactly the general area downscale to half the size.
        for (w, h) in [(402, 116), (2, 2), (64, 48)] {
            let photo = noise(w, h);
            assert_eq!(halve_area(&photo), reference(&photo, w / 2, h / 2), "{w}×{h}");
        }
        // Odd sides: the last column and row are averaged with themselves.
        let photo = noise(5, 3);
        let half = halve_area(&photo);
        assert_eq!(half.dimensions(), (3, 2));
        let mean = |points: &[(u32, u32)], c: usize| {
            let sum: u32 = points.iter().map(|&(x, y)| u32::from(photo.get_pixel(x, y).0[c])).sum();
            ((4 / points.len() as u32) * sum + 2) >> 2
        };
        for c in 0..3 {
            let at = |x, y| u32::from(half.get_pixel(x, y).0[c]);
            assert_eq!(at(0, 0), mean(&[(0, 0), (1, 0), (0, 1), (1, 1)], c));
            assert_eq!(at(2, 0), mean(&[(4, 0), (4, 1)], c));
            assert_eq!(at(1, 1), mean(&[(2, 2), (3, 2)], c));
            assert_eq!(at(2, 1), mean(&[(4, 2)], c));
        }
        let photo = RgbImage::from_pixel(7, 9, Rgb([255, 7, 0]));
        assert!(halve_area(&photo).pixels().all(|p| *p == Rgb([255, 7, 0])));
        assert_eq!(halve_area(&RgbImage::new(1, 1)).dimensions(), (1, 1));
    }

    #[test]
    fn halve_area_in_parallel_equals_serial() {
        // 2049 × 2049 ≥ PARALLEL_MIN_SOURCE_PIXELS: outside a pool the rows go to rayon, inside a
        // one-thread pool (as the service runs) they are serial. Odd sides take the edge paths.
        let photo = RgbImage::from_fn(2049, 2049, |x, y| {
            let v = x.wrapping_mul(2_654_435_761).wrapping_add(y.wrapping_mul(40_503));
            Rgb([(v >> 3) as u8, (v >> 11) as u8, (v >> 19) as u8])
        });
        assert!(u64::from(photo.width()) * u64::from(photo.height()) >= PARALLEL_MIN_SOURCE_PIXELS);
        let parallel = halve_area(&photo);
        let serial = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| halve_area(&photo));
        assert_eq!(parallel.dimensions(), (1025, 1025));
        assert!(parallel == serial);
    }

    #[test]
    fn fit_within_keeps_the_aspect() {
        assert_eq!(fit_within(4000, 3000, 1600), Some((1600, 1200)));
        assert_eq!(fit_within(384, 512, 1600), None);
        assert_eq!(fit_within(384, 512, 0), None);
    }
}
