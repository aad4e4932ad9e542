//! Image types passed between stages and the coordinate conventions every geometric type follows.
//!
//! # Coordinates
//! Pixel coordinates are `(x, y)`: `x` is the column, growing to the right, `y` is the row, growing
//! down; the origin is the *centre* of the top-left pixel, so pixel `(col, row)` sits at
//! `x = col, y = row`. This is MATLAB's `hough` convention shifted to 0-based indices.
//!
//! Lines use the Hough normal form `ρ = x·cos θ + y·sin θ` with `θ ∈ [−90°, 90°)`; `θ` is the angle
//! of the line's normal measured from the x axis toward +y (downwards on screen).
//!
//! A segment's direction, `angle_deg`, is measured the way a person reads a photo: 0° points right,
//! 90° points up toward the top of the image, in `[0°, 180°)`.

use image::{GrayImage, ImageBuffer, Luma};

/// A single-channel float image, row-major. Grey levels are on the 0–255 scale unless a stage says
/// otherwise (vesselness is in `[0, 1]`).
pub type GrayF32 = ImageBuffer<Luma<f32>, Vec<f32>>;

/// A binary image: 0 is background, 255 is foreground (any non-zero value counts as foreground).
pub type Mask = GrayImage;

/// Which ridges the vesselness filter responds to, relative to their surroundings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RidgePolarity {
    /// Dark branches on a lighter background (Kroon `BlackWhite = true`, the paper's setting).
    Dark,
    /// Bright branches on a darker background.
    Bright,
    /// Either: each pixel keeps the stronger of the two (a white-painted trunk on dark ground and
    /// dark twigs on a bright sky in one photo).
    Both,
    /// One of `Dark` and `Bright`, chosen per photo by [`crate::pipeline::analyze`]: the one whose
    /// branches are the longer in total (white roots on dark paper, dark twigs on a bright sky).
    /// The vesselness filter alone, given `Auto`, responds to both, as with `Both`.
    Auto,
}

impl RidgePolarity {
    /// The parameter spelling: `dark`, `bright`, `both` or `auto`.
    pub fn as_str(self) -> &'static str {
        match self {
            RidgePolarity::Dark => "dark",
            RidgePolarity::Bright => "bright",
            RidgePolarity::Both => "both",
            RidgePolarity::Auto => "auto",
        }
    }
}

/// Pixel adjacency used when labelling connected components.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Connectivity {
    /// Edge neighbours only.
    Four,
    /// Edge and corner neighbours (MATLAB `bwareaopen`'s default in 2-D).
    Eight,
}

/// A point in image pixel coordinates (see the module doc for the convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Column coordinate, pixels, to the right.
    pub x: f64,
    /// Row coordinate, pixels, downwards.
    pub y: f64,
}

impl Point {
    /// A point at `(x, y)`.
    pub fn new(x: f64, y: f64) -> Self {
        Point { x, y }
    }

    /// Euclidean distance to `other`, in pixels.
    pub fn distance(self, other: Point) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// Euclidean distance to the nearest point of the segment `a`–`b` (to `a` if they coincide).
    pub fn distance_to_segment(self, a: Point, b: Point) -> f64 {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let len_sq = dx * dx + dy * dy;
        let t =
            if len_sq == 0.0 { 0.0 } else { (((self.x - a.x) * dx + (self.y - a.y) * dy) / len_sq).clamp(0.0, 1.0) };
        self.distance(Point::new(a.x + dx * t, a.y + dy * t))
    }
}

/// Length along the polyline `points`, pixels (0 for fewer than two points).
pub fn polyline_length(points: &[Point]) -> f64 {
    points.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// The direction of the segment from `a` to `b` as `angle_deg` (0° right, 90° up, in `[0, 180)`).
pub fn direction_deg(a: Point, b: Point) -> f64 {
    // Image y grows downwards, so "up" is −y.
    let deg = (-(b.y - a.y)).atan2(b.x - a.x).to_degrees();
    let wrapped = deg.rem_euclid(180.0);
    if wrapped >= 180.0 { 0.0 } else { wrapped }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_follows_photo_reading() {
        let o = Point::new(10.0, 10.0);
        assert!((direction_deg(o, Point::new(20.0, 10.0)) - 0.0).abs() < 1e-12);
        assert!((direction_deg(o, Point::new(10.0, 0.0)) - 90.0).abs() < 1e-12);
        // Pointing down is the same line as pointing up.
        assert!((direction_deg(o, Point::new(10.0, 20.0)) - 90.0).abs() < 1e-12);
        assert!((direction_deg(o, Point::new(20.0, 0.0)) - 45.0).abs() < 1e-12);
        assert!((direction_deg(o, Point::new(0.0, 0.0)) - 135.0).abs() < 1e-12);
    }
}
