//! False-colour overlay: each branch drawn in its own colour over the photo.
//!
//! The palette is Sasha Trubetskoy's "20 simple, distinct colours" (2017), the same order every time,
//! so branch `id` k always has colour k. Lines are anti-aliased (Xiaolin Wu, via `imageproc`).

use image::{Rgb, RgbImage};
use imageproc::drawing::draw_antialiased_line_segment_mut;
use imageproc::pixelops::interpolate;

use super::branches::Branch;
use super::definitions::{Mask, Point};
use super::hough::HoughSegment;

use super::resize;

/// The fixed palette, in branch order; branch k (0-based) gets `PALETTE[k % 20]`.
pub const PALETTE: [[u8; 3]; 20] = [
    [0xe6, 0x19, 0x4b],
    [0x3c, 0xb4, 0x4b],
    [0xff, 0xe1, 0x19],
    [0x43, 0x63, 0xd8],
    [0xf5, 0x82, 0x31],
    [0x91, 0x1e, 0xb4],
    [0x46, 0xf0, 0xf0],
    [0xf0, 0x32, 0xe6],
    [0xbc, 0xf6, 0x0c],
    [0xfa, 0xbe, 0xbe],
    [0x00, 0x80, 0x80],
    [0xe6, 0xbe, 0xff],
    [0x9a, 0x63, 0x24],
    [0xff, 0xfa, 0xc8],
    [0x80, 0x00, 0x00],
    [0xaa, 0xff, 0xc3],
    [0x80, 0x80, 0x00],
    [0xff, 0xd8, 0xb1],
    [0x00, 0x00, 0x75],
    [0x80, 0x80, 0x80],
];

/// The colour of the branch at 0-based position `index`, as `#rrggbb`.
pub fn color_hex(index: usize) -> String {
    let [r, g, b] = PALETTE[index % PALETTE.len()];
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// Tunables of [`draw_overlay`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OverlayOptions {
    /// The overlay's longest side, pixels: larger photos are scaled down to it (never up).
    pub max_side_px: u32,
}

/// Draws each of `branches`' polylines (in the photo's pixel coordinates) over a copy of `photo` scaled to fit
/// `options.max_side_px` (area average, [`resize::downscale_area`]); line width follows the
/// overlay's size.
pub fn draw_overlay(photo: &RgbImage, branches: &[Branch], options: &OverlayOptions) -> RgbImage {
    draw_overlay_in_frame(photo, photo.dimensions(), branches, options)
}

/// [`draw_overlay`] for a `photo` that is a reduced copy (e.g. a DCT-scaled JPEG decode) of an
/// upload of `frame = (width, height)` pixels, the frame the branch coordinates refer to: the
/// overlay has the size it would have from the full photo, `fit_within(frame, max_side_px)`.
pub fn draw_overlay_in_frame(
    photo: &RgbImage,
    frame: (u32, u32),
    branches: &[Branch],
    options: &OverlayOptions,
) -> RgbImage {
    let (w, h) = frame;
    let (nw, nh) = resize::fit_within(w, h, options.max_side_px.max(1)).unwrap_or((w, h));
    let mut canvas = if photo.dimensions() == (nw, nh) { photo.clone() } else { resize::downscale_area(photo, nw, nh) };
    let (sx, sy) = (f64::from(canvas.width()) / f64::from(w), f64::from(canvas.height()) / f64::from(h));
    let to_canvas = |p: Point| ((p.x + 0.5) * sx - 0.5, (p.y + 0.5) * sy - 0.5);
    let half_width = (f64::from(canvas.width().max(canvas.height())) / 400.0).max(1.0);
    for (k, branch) in branches.iter().enumerate() {
        for piece in branch.polyline.windows(2) {
            draw_thick_line(
                &mut canvas,
                to_canvas(piece[0]),
                to_canvas(piece[1]),
                half_width,
                Rgb(PALETTE[k % PALETTE.len()]),
            );
        }
    }
    canvas
}

/// A line of about `2·half_width + 1` pixels drawn as parallel anti-aliased strokes.
pub fn draw_thick_line(canvas: &mut RgbImage, a: (f64, f64), b: (f64, f64), half_width: f64, color: Rgb<u8>) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy).max(1e-9);
    let (nx, ny) = (-dy / len, dx / len);
    let steps = (half_width * 2.0).ceil() as i32;
    for s in -steps..=steps {
        let off = f64::from(s) * 0.5;
        if off.abs() > half_width {
            continue;
        }
        let p = ((a.0 + nx * off).round() as i32, (a.1 + ny * off).round() as i32);
        let q = ((b.0 + nx * off).round() as i32, (b.1 + ny * off).round() as i32);
        draw_antialiased_line_segment_mut(canvas, p, q, color, interpolate);
    }
}

/// Every Hough segment drawn over a dimmed copy of `mask` (the `lines.png` stage dump), one palette
/// colour per segment.
pub fn draw_segments(mask: &Mask, segments: &[HoughSegment]) -> RgbImage {
    let mut canvas = RgbImage::from_fn(mask.width(), mask.height(), |x, y| {
        let v = if mask.get_pixel(x, y).0[0] != 0 { 110 } else { 0 };
        Rgb([v, v, v])
    });
    for (k, s) in segments.iter().enumerate() {
        let a = (f64::from(s.start[0]), f64::from(s.start[1]));
        let b = (f64::from(s.end[0]), f64::from(s.end[1]));
        draw_thick_line(&mut canvas, a, b, 0.5, Rgb(PALETTE[k % PALETTE.len()]));
    }
    canvas
}

#[cfg(test)]
mod tests {
    use super::*;

    fn branch(start: Point, end: Point) -> Branch {
        Branch::line(0.0, 0.0, start, end, 1)
    }

    #[test]
    fn palette_colours_are_distinct_and_first_is_red() {
        assert_eq!(color_hex(0), "#e6194b");
        let mut all: Vec<_> = PALETTE.to_vec();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), 20);
        assert_eq!(color_hex(20), color_hex(0));
    }

    #[test]
    fn draws_in_branch_colours_and_scales_down() {
        let photo = RgbImage::from_pixel(400, 200, Rgb([255, 255, 255]));
        let b = [branch(Point::new(10.0, 100.0), Point::new(390.0, 100.0))];
        let small = draw_overlay(&photo, &b, &OverlayOptions { max_side_px: 100 });
        assert_eq!(small.dimensions(), (100, 50));
        assert_eq!(small.get_pixel(50, 25), &Rgb(PALETTE[0]));
        assert_eq!(small.get_pixel(50, 5), &Rgb([255, 255, 255]));
        let full = draw_overlay(&photo, &b, &OverlayOptions { max_side_px: 1600 });
        assert_eq!(full.dimensions(), (400, 200));
        assert_eq!(full.get_pixel(200, 100), &Rgb(PALETTE[0]));
    }

    #[test]
    fn a_reduced_photo_gives_the_overlay_of_the_full_one() {
        // The 400×200 upload decoded at half scale: same overlay size, lines at the same place.
        let (photo, half) =
            (RgbImage::from_pixel(400, 200, Rgb([9, 99, 199])), RgbImage::from_pixel(200, 100, Rgb([9, 99, 199])));
        let b = [branch(Point::new(10.0, 100.0), Point::new(390.0, 100.0))];
        for side in [100, 300, 1600] {
            let options = OverlayOptions { max_side_px: side };
            assert_eq!(
                draw_overlay(&photo, &b, &options),
                draw_overlay_in_frame(&half, (400, 200), &b, &options),
                "{side}"
            );
        }
    }
}
