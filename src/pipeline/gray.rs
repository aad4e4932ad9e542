//! RGB to grey conversion with MATLAB `rgb2gray` weights, on the 0–255 scale.
//!
//! Reference: MATLAB `rgb2gray` (ITU-R BT.601 luma: 0.2989 R + 0.5870 G + 0.1140 B), computed in
//! floating point without rounding, as the paper's MATLAB pipeline did on `double` images.

use image::RgbImage;

use super::definitions::GrayF32;
use super::vesselness::simd::dispatch;

/// MATLAB's `rgb2gray` coefficients as its documentation gives them (they sum to 0.9999; the
/// reference arrays were computed with exactly these).
pub const RGB2GRAY_WEIGHTS: [f32; 3] = [0.2989, 0.5870, 0.1140];

/// Pixels converted per block of [`rgb_to_gray`]: the channels are split into three arrays of this
/// length, so that the weighted sum runs as wide as the CPU's vectors (16 lanes with AVX-512).
const BLOCK_PX: usize = 64;

/// One pixel's grey level: `wr·R + wg·G + wb·B`, summed left to right.
#[inline(always)]
fn gray_of(r: f32, g: f32, b: f32) -> f32 {
    let [wr, wg, wb] = RGB2GRAY_WEIGHTS;
    wr * r + wg * g + wb * b
}

/// One pixel's grey level in `[0, 255]`, in `f64` (the weights of [`RGB2GRAY_WEIGHTS`]): what the
/// skeleton model's evidence reads at single points of the photo.
pub fn luma(pixel: [u8; 3]) -> f64 {
    pixel.iter().zip(RGB2GRAY_WEIGHTS).map(|(&v, k)| f64::from(k) * f64::from(v)).sum()
}

/// Converts an RGB photo to grey levels in `[0, 255]`.
///
/// Block by block (`BLOCK_PX` pixels): the interleaved bytes are split into R, G and B arrays,
/// then `gray_of` runs over the arrays, vectorised under [`dispatch`]. The same IEEE operations in
/// the same order as [`rgb_to_gray_reference`], so the same values bit for bit (tested).
pub fn rgb_to_gray(image: &RgbImage) -> GrayF32 {
    let rgb = image.as_raw();
    let mut data = Vec::with_capacity(rgb.len() / 3);
    dispatch(
        #[inline(always)]
        || {
            let blocks = rgb.chunks_exact(3 * BLOCK_PX);
            let tail = blocks.remainder();
            let (mut r, mut g, mut b) = ([0f32; BLOCK_PX], [0f32; BLOCK_PX], [0f32; BLOCK_PX]);
            let mut out = [0f32; BLOCK_PX];
            for block in blocks {
                for (k, p) in block.chunks_exact(3).enumerate() {
                    (r[k], g[k], b[k]) = (f32::from(p[0]), f32::from(p[1]), f32::from(p[2]));
                }
                for (o, ((&r, &g), &b)) in out.iter_mut().zip(r.iter().zip(&g).zip(&b)) {
                    *o = gray_of(r, g, b);
                }
                data.extend_from_slice(&out);
            }
            data.extend(tail.chunks_exact(3).map(|p| gray_of(f32::from(p[0]), f32::from(p[1]), f32::from(p[2]))));
        },
    );
    GrayF32::from_raw(image.width(), image.height(), data).expect("one grey value per RGB pixel")
}

/// [`rgb_to_gray`] one pixel at a time: the reference it is tested against.
pub fn rgb_to_gray_reference(image: &RgbImage) -> GrayF32 {
    let data =
        image.as_raw().chunks_exact(3).map(|p| gray_of(f32::from(p[0]), f32::from(p[1]), f32::from(p[2]))).collect();
    GrayF32::from_raw(image.width(), image.height(), data).expect("one grey value per RGB pixel")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::vesselness::simd::{Isa, with_isa};

    #[test]
    fn white_maps_to_the_weight_sum() {
        let img = RgbImage::from_pixel(3, 2, image::Rgb([255, 255, 255]));
        let g = rgb_to_gray(&img);
        assert_eq!(g.dimensions(), (3, 2));
        assert!(g.pixels().all(|p| (p.0[0] - 255.0 * 0.9999).abs() < 1e-3));
    }

    #[test]
    fn blocks_equal_the_reference_bit_for_bit() {
        // Sizes with and without a partial last block; every byte value in every channel.
        for (w, h) in [(1, 1), (7, 3), (64, 1), (65, 2), (100, 37)] {
            let img = RgbImage::from_fn(w, h, |x, y| {
                let k = (x * 31 + y * 17) as u8;
                image::Rgb([k, k.wrapping_mul(7).wrapping_add(3), k.wrapping_mul(13).wrapping_add(101)])
            });
            let fast = rgb_to_gray(&img);
            assert_eq!(fast, rgb_to_gray_reference(&img), "{w}×{h}");
            for isa in Isa::NARROWER {
                assert_eq!(with_isa(isa, || rgb_to_gray(&img)), fast, "{w}×{h} {isa:?}");
            }
        }
    }

    #[test]
    fn pure_channels_get_their_weight() {
        let img = RgbImage::from_fn(3, 1, |x, _| {
            let mut p = [0u8; 3];
            p[x as usize] = 100;
            image::Rgb(p)
        });
        let g = rgb_to_gray(&img);
        for (x, w) in RGB2GRAY_WEIGHTS.iter().enumerate() {
            assert!((g.get_pixel(x as u32, 0).0[0] - 100.0 * w).abs() < 1e-4);
        }
    }
}
