//! Colour evidence for a branch: the share of its length whose colour is plant-like.
//!
//! Bark and stems are green to brown: in HSV, a hue from orange-brown to green and a clear
//! saturation. Walls, door frames, shelves, pot rims and white pots are grey or pale (low saturation),
//! so straight edges there fail the test even when the vesselness and Hough stages accept them.
//! Saturation, `(max − min) / max`, and hue do not change when the light is dimmed, so the test holds
//! in poor light. Reference: excess-green and HSV segmentation are standard in plant imaging, e.g.
//! Hamuda, Glavin & Jones, *A survey of image processing techniques for plant extraction and
//! segmentation in the field*, Computers and Electronics in Agriculture 125, 2016,
//! doi:10.1016/j.compag.2016.04.024.

use image::RgbImage;

use super::definitions::Point;

/// Tunables of [`plant_fraction`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourOptions {
    /// Branches whose plant-coloured share of length is below this (in `[0, 1]`) are dropped;
    /// 0 keeps every branch (the paper's behaviour).
    pub min_plant_fraction: f64,
}

/// Lowest saturation counted as plant-coloured.
pub const MIN_PLANT_SATURATION: f32 = 0.2;
/// Hue range counted as plant-coloured, degrees: orange-brown through green.
pub const PLANT_HUE_DEG: (f32, f32) = (10.0, 170.0);

/// Whether one pixel is plant-coloured (green to brown, saturated enough).
pub fn is_plant_coloured([r, g, b]: [u8; 3]) -> bool {
    let (r, g, b) = (f32::from(r), f32::from(g), f32::from(b));
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    if max < 8.0 || (max - min) / max < MIN_PLANT_SATURATION {
        return false;
    }
    let d = max - min;
    let hue = if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (PLANT_HUE_DEG.0..=PLANT_HUE_DEG.1).contains(&hue)
}

/// The share of samples along `a`–`b` (one a pixel) that are plant-coloured, looking up to one pixel
/// to either side of the line so that a fit a pixel off a thin branch still sees the branch.
pub fn plant_fraction(photo: &RgbImage, a: Point, b: Point) -> f64 {
    let (w, h) = (photo.width() as i64, photo.height() as i64);
    let length = a.distance(b);
    let n = length.ceil().max(1.0) as usize;
    let (dx, dy) = ((b.x - a.x) / length.max(1e-9), (b.y - a.y) / length.max(1e-9));
    let (nx, ny) = (-dy, dx);
    let mut inside = 0usize;
    let mut plant = 0usize;
    for i in 0..n {
        let t = (i as f64 + 0.5) / n as f64;
        let (x, y) = (a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t);
        let mut seen = false;
        let mut hit = false;
        for off in [0.0, -1.0, 1.0] {
            let (px, py) = ((x + nx * off).round() as i64, (y + ny * off).round() as i64);
            if px < 0 || py < 0 || px >= w || py >= h {
                continue;
            }
            seen = true;
            if is_plant_coloured(photo.get_pixel(px as u32, py as u32).0) {
                hit = true;
                break;
            }
        }
        inside += usize::from(seen);
        plant += usize::from(hit);
    }
    if inside == 0 { 0.0 } else { plant as f64 / inside as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    #[test]
    fn bark_and_leaves_are_plant_walls_and_pots_are_not() {
        assert!(is_plant_coloured([110, 80, 40]), "brown bark");
        assert!(is_plant_coloured([60, 120, 40]), "green stem");
        assert!(is_plant_coloured([30, 22, 11]), "brown bark in poor light");
        assert!(!is_plant_coloured([200, 200, 195]), "grey wall");
        assert!(!is_plant_coloured([240, 240, 240]), "white pot");
        assert!(!is_plant_coloured([40, 60, 200]), "blue");
        assert!(!is_plant_coloured([200, 40, 60]), "red");
        assert!(!is_plant_coloured([3, 1, 0]), "black");
    }

    #[test]
    fn fraction_counts_the_plant_part_of_a_line() {
        // Left half brown, right half grey.
        let photo = RgbImage::from_fn(100, 20, |x, _| if x < 50 { Rgb([110, 80, 40]) } else { Rgb([200, 200, 200]) });
        let f = plant_fraction(&photo, Point::new(0.0, 10.0), Point::new(99.0, 10.0));
        assert!((f - 0.5).abs() < 0.03, "{f}");
        assert_eq!(plant_fraction(&photo, Point::new(60.0, 0.0), Point::new(60.0, 19.0)), 0.0);
        assert_eq!(plant_fraction(&photo, Point::new(10.0, 0.0), Point::new(10.0, 19.0)), 1.0);
    }
}
