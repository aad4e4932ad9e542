//! The grey the skeleton model filters: a green background lifted away from the wood in front of it.
//!
//! Bark is grey to brown; grass, a hedge or a row of trees behind a branch is green. In grey levels
//! the two are often alike (a brown branch over grass: luma 74 against 81 on the scene families'
//! orchard rows, where the same branch against the sky stands 100 grey levels darker than it), and
//! the branch is lost there; in colour it is not. Excess green, `2G − R − B` (Woebbecke et al.,
//! *Color indices for weed identification under various soil, residue, and lighting conditions*,
//! Trans. ASAE 38(1), 1995, doi:10.13031/2013.27838; Hamuda, Glavin & Jones 2016, see
//! [`crate::pipeline::colour`]), is large on green and near 0 on bark, soil, sky and walls. Where
//! most of a window round a pixel is green — a green background, not a green stem or a leaf against
//! a wall — the pixel's grey is moved by `gain` times its excess green, away from the ridges the
//! pass looks for (brighter for dark ridges, darker for bright ones), so wood in front of it stands
//! out with the contrast its colour gives. A green stem on a pale wall keeps its grey (its window
//! is mostly wall), and a photo with no green (roots on paper, a grey image) is not changed.
//! Excess green scales with the light as the grey does, so the lift does not change with exposure.
//!
//! Measured on the scene families' four tuning seeds (README, accuracy section, *Wood over grass*):
//! `all` length recall +0.030 to +0.044, branch recall +0.016 to +0.027, mean |count error| −0.21
//! to −0.66, length precision −0.001 to −0.025; a lift of every green pixel, whatever its window
//! (tried first), cost the potted and shrub scenes their green stems.

use image::RgbImage;

use crate::pipeline::definitions::RidgePolarity;

/// Tunables of [`lift_green_background`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackgroundOptions {
    /// Grey levels the grey moves per grey level of excess green (`2G − R − B`) where the window
    /// is green enough; 0 changes nothing.
    pub gain: f32,
    /// The square window round each pixel in which the green share is read reaches this many
    /// pixels of the analysed image (rounded) to each side: `2·r + 1` pixels across.
    pub radius_px: f64,
    /// The green share of the window at which the lift starts, and at which it is whole (linear
    /// between), each in `[0, 1]`, the first below the second.
    pub share: [f32; 2],
}

/// The largest analysed image (pixels) whose background is lifted: the lifted copy of the photo
/// and the window table cost 7 bytes a pixel more, which at a full-resolution analysis of a large
/// photo is beyond the skeleton model's memory weight (`config::full_resolution_weight`: measured
/// 26.8 MB a megapixel at 40 MP with the lift, 22.8 without, against 3 × 8). The `default`
/// preset's 512-px analysis is 0.26 MP; a full-resolution analysis above 1 MP is not lifted.
pub const MAX_LIFTED_PIXELS: u64 = 1 << 20;

/// Columns [`lift_green_background`] skips together when none of their windows can be green enough.
const CHUNK_PX: usize = 16;

/// Whether a pixel is green: its green channel the largest and its excess green above a tenth of
/// its brightness (`R + G + B`), so that a grey or a nearly grey pixel is not.
#[inline]
fn is_green([r, g, b]: [u8; 3]) -> bool {
    let (r, g, b) = (i32::from(r), i32::from(g), i32::from(b));
    g > r && g > b && 10 * (2 * g - r - b) > r + g + b
}

/// A pixel's excess green `2G − R − B`, at least 0.
#[inline]
fn excess_green([r, g, b]: [u8; 3]) -> f32 {
    (2.0 * f32::from(g) - f32::from(r) - f32::from(b)).max(0.0)
}

/// The weight of the lift for a window whose green share is `share`.
#[inline]
fn weight(share: f32, [from, to]: [f32; 2]) -> f32 {
    ((share - from) * (1.0 / (to - from).max(f32::EPSILON))).clamp(0.0, 1.0)
}

/// The sign a pass of `polarity` moves a green background's grey by: away from its ridges; 0 for
/// `both` (each pixel keeps its stronger polarity: a lift would help one and hurt the other).
fn direction(polarity: RidgePolarity) -> f32 {
    match polarity {
        RidgePolarity::Dark => 1.0,
        RidgePolarity::Bright => -1.0,
        RidgePolarity::Both | RidgePolarity::Auto => 0.0,
    }
}

/// `photo` (the analysed image) with its grey moved where a green background lies behind, for a
/// pass looking for ridges of `polarity` (module doc): each pixel's three channels by the same
/// `gain · w · (2G − R − B)` (rounded, within 0–255), `w` from the share of green pixels in the
/// window of `radius_px` round it ([`BackgroundOptions`]), so that the vesselness and the
/// evidence's cross-sections read the same grey. `None` for `both`, a gain of 0, an empty photo or
/// one without a green pixel. The window sums
/// come from a summed-area table: O(1) a pixel, whatever the radius.
pub fn lift_green_background(
    photo: &RgbImage,
    polarity: RidgePolarity,
    options: &BackgroundOptions,
) -> Option<RgbImage> {
    let sign = direction(polarity);
    let (w, h) = (photo.width() as usize, photo.height() as usize);
    if sign == 0.0 || options.gain == 0.0 || w == 0 || h == 0 {
        return None;
    }
    // Summed-area table of the green pixels, one row and one column of zeros in front.
    let rgb = &photo.as_raw()[..3 * w * h];
    let stride = w + 1;
    let mut table = vec![0u32; stride * (h + 1)];
    let mut any = false;
    for (y, row) in rgb.chunks_exact(3 * w).enumerate() {
        let (above, here) = table[y * stride..(y + 2) * stride].split_at_mut(stride);
        let mut sum = 0u32;
        for ((p, t), a) in row.chunks_exact(3).zip(&mut here[1..]).zip(&above[1..]) {
            let green = is_green([p[0], p[1], p[2]]);
            any |= green;
            sum += u32::from(green);
            *t = a + sum;
        }
    }
    if !any {
        return None;
    }
    let r = options.radius_px.round().max(0.0) as usize;
    let from = options.share[0];
    // Each column's window: its first and one-past-last column, and 1 / its width.
    let columns: Vec<(usize, usize, f32)> = (0..w)
        .map(|x| {
            let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
            (x0, x1, 1.0 / (x1 - x0) as f32)
        })
        .collect();
    let gain = sign * options.gain;
    let mut lifted = photo.clone();
    let out = &mut lifted.as_mut()[..3 * w * h];
    for (y, (row, out)) in rgb.chunks_exact(3 * w).zip(out.chunks_exact_mut(3 * w)).enumerate() {
        let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
        let (top, bottom) = (&table[y0 * stride..][..stride], &table[y1 * stride..][..stride]);
        let per_row = 1.0 / (y1 - y0) as f32;
        for ((columns, row), out) in
            columns.chunks(CHUNK_PX).zip(row.chunks(3 * CHUNK_PX)).zip(out.chunks_mut(3 * CHUNK_PX))
        {
            // No window of these columns can be green enough when all of them together are not:
            // most of a photo without a green background is skipped so.
            let (first, last) = (columns[0], columns[columns.len() - 1]);
            let green = bottom[last.1] + top[first.0] - top[last.1] - bottom[first.0];
            let narrowest = (first.1 - first.0).min(last.1 - last.0);
            if (green as f32) < from * ((y1 - y0) * narrowest) as f32 {
                continue;
            }
            for ((&(x0, x1, per_column), p), o) in columns.iter().zip(row.chunks_exact(3)).zip(out.chunks_exact_mut(3))
            {
                let green = bottom[x1] + top[x0] - top[x1] - bottom[x0];
                let share = green as f32 * per_column * per_row;
                let k = weight(share, options.share);
                if k > 0.0 {
                    moved(o, gain * k * excess_green([p[0], p[1], p[2]]));
                }
            }
        }
    }
    Some(lifted)
}

/// Each channel of a pixel moved by `by` grey levels, rounded and kept within 0–255.
#[inline]
fn moved(pixel: &mut [u8], by: f32) {
    for c in pixel {
        *c = (f32::from(*c) + by).round().clamp(0.0, 255.0) as u8;
    }
}

/// [`lift_green_background`] with each window counted pixel by pixel: the reference (the photo
/// itself when nothing moves).
pub fn lift_green_background_reference(
    photo: &RgbImage,
    polarity: RidgePolarity,
    options: &BackgroundOptions,
) -> RgbImage {
    let sign = direction(polarity);
    let (w, h) = (photo.width() as usize, photo.height() as usize);
    let r = options.radius_px.round().max(0.0) as usize;
    let mut lifted = photo.clone();
    for y in 0..h {
        for x in 0..w {
            let (mut green, mut all) = (0usize, 0usize);
            for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                    green += usize::from(is_green(photo.get_pixel(xx as u32, yy as u32).0));
                    all += 1;
                }
            }
            let (rows, columns) = ((y + r + 1).min(h) - y.saturating_sub(r), (x + r + 1).min(w) - x.saturating_sub(r));
            debug_assert_eq!(rows * columns, all);
            let k = weight(green as f32 * (1.0 / columns as f32) * (1.0 / rows as f32), options.share);
            if k > 0.0 {
                let by = sign * options.gain * k * excess_green(photo.get_pixel(x as u32, y as u32).0);
                moved(&mut lifted.get_pixel_mut(x as u32, y as u32).0, by);
            }
        }
    }
    lifted
}

#[cfg(test)]
mod tests {
    use image::Rgb;

    use super::*;
    use crate::pipeline::definitions::GrayF32;
    use crate::pipeline::gray::rgb_to_gray;

    const OPTIONS: BackgroundOptions = BackgroundOptions { gain: 1.0, radius_px: 6.0, share: [0.6, 0.9] };
    const GRASS: Rgb<u8> = Rgb([72, 86, 53]);
    const BARK: Rgb<u8> = Rgb([90, 74, 60]);

    /// 60×40 of `background` with a 4-px vertical bar of `bar` at x = 28..32.
    fn bar_on(background: Rgb<u8>, bar: Rgb<u8>) -> RgbImage {
        RgbImage::from_fn(60, 40, |x, _| if (28..32).contains(&x) { bar } else { background })
    }

    /// Grey of the background at x = 10 minus the bar's.
    fn contrast(photo: &RgbImage) -> f32 {
        let g: GrayF32 = rgb_to_gray(photo);
        g.get_pixel(10, 20).0[0] - g.get_pixel(30, 20).0[0]
    }

    #[test]
    fn a_brown_branch_on_grass_gains_contrast_away_from_the_polarity() {
        let photo = bar_on(GRASS, BARK);
        assert!(contrast(&photo).abs() < 5.0, "alike in grey: {}", contrast(&photo));
        // The grass's channels moved by its excess green (2·86 − 72 − 53 = 47), the bark's (none) not.
        let dark = lift_green_background(&photo, RidgePolarity::Dark, &OPTIONS).expect("green to lift");
        assert_eq!(dark.get_pixel(10, 20), &Rgb([119, 133, 100]));
        assert_eq!(dark.get_pixel(30, 20), &BARK);
        assert!((contrast(&dark) - contrast(&photo) - 47.0).abs() < 0.01, "{}", contrast(&dark));
        let bright = lift_green_background(&photo, RidgePolarity::Bright, &OPTIONS).expect("green to lift");
        assert_eq!(bright.get_pixel(10, 20), &Rgb([25, 39, 6]));
        assert!((contrast(&bright) - contrast(&photo) + 47.0).abs() < 0.01, "{}", contrast(&bright));
        assert_eq!(lift_green_background(&photo, RidgePolarity::Both, &OPTIONS), None);
    }

    #[test]
    fn a_green_stem_on_a_wall_and_a_photo_without_green_keep_their_grey() {
        // The stem's windows are at most 4 / 13 green: below the share the lift starts at.
        let stem = bar_on(Rgb([200, 200, 195]), Rgb([70, 120, 50]));
        assert_eq!(lift_green_background(&stem, RidgePolarity::Dark, &OPTIONS), Some(stem));
        let paper = bar_on(Rgb([120, 110, 100]), Rgb([230, 225, 215]));
        assert_eq!(lift_green_background(&paper, RidgePolarity::Bright, &OPTIONS), None);
    }

    #[test]
    fn the_summed_area_table_equals_counting_each_window() {
        // Patches of grass, bark, sky and a green stem; windows clipped at every border.
        let photo = RgbImage::from_fn(37, 29, |x, y| match ((x * 7 + y * 3) / 11) % 5 {
            0 | 1 => GRASS,
            2 => BARK,
            3 => Rgb([150, 170, 200]),
            _ => Rgb([(x * 5) as u8, (100 + y * 3) as u8, 40]),
        });
        for radius_px in [0.0, 2.0, 5.0, 40.0] {
            for polarity in [RidgePolarity::Dark, RidgePolarity::Bright] {
                let options = BackgroundOptions { radius_px, share: [0.3, 0.5], ..OPTIONS };
                let fast = lift_green_background(&photo, polarity, &options).expect("green to lift");
                assert_eq!(fast, lift_green_background_reference(&photo, polarity, &options), "radius {radius_px}");
                assert_ne!(fast, photo, "radius {radius_px}: something moved");
            }
        }
    }
}
