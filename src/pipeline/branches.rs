//! Groups Hough segments into branches and fits one segment per branch.
//!
//! Reference: Amean et al., ACRA 2013, §III-D/E: lines with close (θ, ρ) are one branch; each
//! branch's points are ordered and one line fitted, points far from it dropped. The fit is a total
//! least-squares line (principal axis of the points), refitted once after the outliers are dropped.

use super::definitions::{Point, direction_deg};
use super::hough::HoughSegment;

/// Tunables of [`cluster_lines`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchOptions {
    /// Lines whose θ differ by at most this (degrees, wrapping at ±90°) may join one branch …
    pub merge_angle_deg: f64,
    /// … if their ρ also differ by at most this (pixels).
    pub merge_rho_px: f64,
    /// Points farther than this (pixels) from the branch's first fitted line are dropped.
    pub outlier_px: f64,
}

/// One branch: a straight woody segment of the plant. Coordinates per `definitions.rs`.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Normal angle of the fitted line, degrees in `[−90, 90)`.
    pub theta_deg: f64,
    /// Signed distance of the fitted line from the origin, pixels: `ρ = x·cos θ + y·sin θ`.
    pub rho_px: f64,
    /// One end of the fitted segment (the end nearer the first point in houghlines order).
    pub start: Point,
    /// The other end.
    pub end: Point,
    /// Number of distinct mask pixels supporting the segment after outliers were dropped.
    pub votes: u32,
}

impl Branch {
    /// Segment length in pixels.
    pub fn length_px(&self) -> f64 {
        self.start.distance(self.end)
    }

    /// Direction of the segment, 0° right, 90° up, in `[0, 180)`.
    pub fn angle_deg(&self) -> f64 {
        direction_deg(self.start, self.end)
    }

    /// The branch with every coordinate mapped through `map` (e.g. from an analysed copy back to the
    /// upload's pixels); θ and ρ are recomputed from the mapped end points.
    pub fn mapped(&self, map: impl Fn(Point) -> Point) -> Branch {
        let (start, end) = (map(self.start), map(self.end));
        let (theta_deg, rho_px) = normal_form(start, end).unwrap_or((self.theta_deg, self.rho_px));
        Branch { theta_deg, rho_px, start, end, votes: self.votes }
    }
}

/// `(θ, ρ)` of the line through `a` and `b`, θ in `[−90, 90)`; `None` when they coincide.
pub fn normal_form(a: Point, b: Point) -> Option<(f64, f64)> {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len = dx.hypot(dy);
    if len == 0.0 {
        return None;
    }
    let (mut nx, mut ny) = (-dy / len, dx / len);
    let mut theta = ny.atan2(nx).to_degrees();
    if theta >= 90.0 {
        theta -= 180.0;
        (nx, ny) = (-nx, -ny);
    } else if theta < -90.0 {
        theta += 180.0;
        (nx, ny) = (-nx, -ny);
    }
    if theta >= 90.0 {
        theta = -90.0;
    }
    Some((theta, a.x * nx + a.y * ny))
}

/// Whether two lines in normal form are within the merge tolerances, allowing for the wrap at ±90°
/// where `(θ, ρ)` and `(θ ± 180°, −ρ)` are the same line.
fn close(a: (f64, f64), b: (f64, f64), options: &BranchOptions) -> bool {
    let direct = (a.0 - b.0).abs() <= options.merge_angle_deg && (a.1 - b.1).abs() <= options.merge_rho_px;
    let wrapped_theta = 180.0 - (a.0 - b.0).abs();
    let wrapped = wrapped_theta <= options.merge_angle_deg && (a.1 + b.1).abs() <= options.merge_rho_px;
    direct || wrapped
}

type Group = ((f64, f64), Vec<[u32; 2]>);

/// Groups `segments` (in houghlines order, strongest peak first) into branches and fits one segment
/// to each group. A segment joins the first group whose first (strongest) line is close to it.
/// Branches are returned by votes, descending (ties keep group order).
pub fn cluster_lines(segments: &[HoughSegment], options: &BranchOptions) -> Vec<Branch> {
    // Each group: its first line's (θ, ρ) and the pixels of all its lines.
    let mut groups: Vec<Group> = Vec::new();
    for seg in segments {
        let line = (seg.theta_deg, seg.rho_px);
        match groups.iter_mut().find(|(rep, _)| close(*rep, line, options)) {
            Some((_, pixels)) => pixels.extend_from_slice(&seg.pixels),
            None => groups.push((line, seg.pixels.clone())),
        }
    }
    let mut branches: Vec<Branch> =
        groups.into_iter().filter_map(|(_, px)| fit_branch(px, options.outlier_px)).collect();
    branches.sort_by_key(|b| std::cmp::Reverse(b.votes));
    branches
}

/// Total least-squares line through `points`: centroid and unit direction.
fn principal_axis(points: &[Point]) -> (Point, (f64, f64)) {
    let n = points.len() as f64;
    let cx = points.iter().map(|p| p.x).sum::<f64>() / n;
    let cy = points.iter().map(|p| p.y).sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p.x - cx, p.y - cy);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (Point::new(cx, cy), (angle.cos(), angle.sin()))
}

/// Fits one segment to a group's pixels (in houghlines order); `None` if fewer than two remain.
fn fit_branch(mut pixels: Vec<[u32; 2]>, outlier_px: f64) -> Option<Branch> {
    // The first pixel in houghlines order decides which end is `start`.
    let first = *pixels.first()?;
    pixels.sort_unstable();
    pixels.dedup();
    let points: Vec<Point> = pixels.iter().map(|p| Point::new(f64::from(p[0]), f64::from(p[1]))).collect();
    if points.len() < 2 {
        return None;
    }
    let (c, d) = principal_axis(&points);
    let off_line = |p: &Point, c: Point, d: (f64, f64)| ((p.x - c.x) * d.1 - (p.y - c.y) * d.0).abs();
    let inliers: Vec<Point> = points.iter().copied().filter(|p| off_line(p, c, d) <= outlier_px).collect();
    if inliers.len() < 2 {
        return None;
    }
    let (c, d) = principal_axis(&inliers);
    let t = |p: &Point| (p.x - c.x) * d.0 + (p.y - c.y) * d.1;
    let (t_min, t_max) =
        inliers.iter().map(t).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let at = |s: f64| Point::new(c.x + s * d.0, c.y + s * d.1);
    let first_t = t(&Point::new(f64::from(first[0]), f64::from(first[1])));
    let (start, end) = if (first_t - t_min).abs() <= (first_t - t_max).abs() {
        (at(t_min), at(t_max))
    } else {
        (at(t_max), at(t_min))
    };
    let (theta_deg, rho_px) = normal_form(start, end)?;
    Some(Branch { theta_deg, rho_px, start, end, votes: inliers.len() as u32 })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn segment(theta_deg: f64, rho_px: f64, pixels: Vec<[u32; 2]>) -> HoughSegment {
        HoughSegment {
            start: pixels[0],
            end: *pixels.last().unwrap(),
            theta_deg,
            rho_px,
            votes: pixels.len() as u32,
            pixels,
        }
    }

    const OPTS: BranchOptions = BranchOptions { merge_angle_deg: 5.0, merge_rho_px: 15.0, outlier_px: 5.0 };

    #[test]
    fn normal_form_is_in_range_and_wraps() {
        let (t, r) = normal_form(Point::new(3.0, 0.0), Point::new(3.0, 10.0)).unwrap();
        assert!(t.abs() < 1e-9 && (r - 3.0).abs() < 1e-9, "{t} {r}");
        let (t, r) = normal_form(Point::new(0.0, 4.0), Point::new(10.0, 4.0)).unwrap();
        assert!((t + 90.0).abs() < 1e-9 && (r + 4.0).abs() < 1e-9, "{t} {r}");
        assert!(normal_form(Point::new(1.0, 1.0), Point::new(1.0, 1.0)).is_none());
    }

    #[test]
    fn close_lines_merge_and_far_lines_do_not() {
        let vertical: Vec<[u32; 2]> = (0..50).map(|y| [10, y]).collect();
        let parallel: Vec<[u32; 2]> = (0..50).map(|y| [13, y]).collect();
        let far: Vec<[u32; 2]> = (0..50).map(|y| [60, y]).collect();
        let segs = vec![segment(0.0, 10.0, vertical), segment(0.0, 13.0, parallel), segment(0.0, 60.0, far)];
        let branches = cluster_lines(&segs, &OPTS);
        assert_eq!(branches.len(), 2);
        assert_eq!(branches[0].votes, 100);
        assert!((branches[0].start.x - 11.5).abs() < 1e-9);
        assert!((branches[0].length_px() - 49.0).abs() < 1e-9);
        assert!((branches[0].angle_deg() - 90.0).abs() < 1e-9);
    }

    #[test]
    fn lines_either_side_of_the_wrap_merge() {
        // A near-horizontal line reported at θ = 89° and at θ = −89° with ρ negated.
        assert!(close((89.0, 40.0), (-89.0, -41.0), &OPTS));
        assert!(!close((89.0, 40.0), (-89.0, 41.0), &OPTS));
    }

    #[test]
    fn outliers_are_dropped_from_the_ends() {
        let mut pixels: Vec<[u32; 2]> = (0..40).map(|x| [x, 20]).collect();
        pixels.push([45, 40]);
        let b = cluster_lines(&[segment(-90.0, -20.0, pixels)], &OPTS);
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].votes, 40);
        assert!((b[0].end.x - 39.0).abs() < 1e-6 && (b[0].end.y - 20.0).abs() < 1e-6, "{:?}", b[0]);
    }
}
