//! RGB to grey conversion with MATLAB `rgb2gray` weights, on the 0–255 scale.
//!
//! Reference: MATLAB `rgb2gray` (ITU-R BT.601 luma: 0.2989 R + 0.5870 G + 0.1140 B), computed in
//! floating point without rounding, as the paper's MATLAB pipeline did on `double` images.

use image::RgbImage;

use super::definitions::GrayF32;

/// MATLAB's `rgb2gray` coefficients as its documentation gives them (they sum to 0.9999; the
/// reference arrays were computed with exactly these).
pub const RGB2GRAY_WEIGHTS: [f32; 3] = [0.2989, 0.5870, 0.1140];

/// Converts an RGB photo to grey levels in `[0, 255]`.
pub fn rgb_to_gray(image: &RgbImage) -> GrayF32 {
    let [wr, wg, wb] = RGB2GRAY_WEIGHTS;
    let data = image
        .as_raw()
        .chunks_exact(3)
        .map(|p| wr * f32::from(p[0]) + wg * f32::from(p[1]) + wb * f32::from(p[2]))
        .collect();
    GrayF32::from_raw(image.width(), image.height(), data).expect("one grey value per RGB pixel")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_maps_to_the_weight_sum() {
        let img = RgbImage::from_pixel(3, 2, image::Rgb([255, 255, 255]));
        let g = rgb_to_gray(&img);
        assert_eq!(g.dimensions(), (3, 2));
        assert!(g.pixels().all(|p| (p.0[0] - 255.0 * 0.9999).abs() < 1e-3));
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
