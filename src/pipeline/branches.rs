//! Groups Hough segments into branches and fits one segment per branch.
//!
//! Reference: Amean et al., ACRA 2013, §III-D/E: lines with close (θ, ρ) are one branch; each
//! branch's points are ordered and one line fitted, points far from it dropped. The fit is a total
//! least-squares line (principal axis of the points), refitted once after the outliers are dropped.

use super::definitions::{Point, direction_deg, polyline_length};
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
    /// A branch is kept only if its inlier pixels cover at least this share (in `[0, 1]`) of its
    /// length, counted in 1-pixel steps along the fitted line; 0 keeps every branch (the paper).
    /// A line that only grazes pixels of several different branches covers little of its length.
    pub min_coverage: f64,
    /// After fitting, two branches join when their directions differ by at most `merge_angle_deg`,
    /// both end points of one lie within this distance (pixels) of the other's line, and they
    /// overlap or nearly touch along it; 0 switches this off (the paper groups by (θ, ρ) only).
    /// (θ, ρ) bins miss collinear pieces far from the origin, where a small tilt moves ρ a lot.
    pub collinear_px: f64,
}

/// One branch: a straight woody segment of the plant (the line model) or a traced curved one
/// ([`super::skeleton`]), with the structure fields of DESIGN.md §4a. Coordinates per
/// `definitions.rs`.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Normal angle of the chord `start`–`end`, degrees in `[−90, 90)`.
    pub theta_deg: f64,
    /// Signed distance of the chord's line from the origin, pixels: `ρ = x·cos θ + y·sin θ`.
    pub rho_px: f64,
    /// One end of the branch: the base where the model knows it (`polyline[0]`); for the line model
    /// the end nearer the first point in houghlines order.
    pub start: Point,
    /// The other end (the tip; the last point of `polyline`).
    pub end: Point,
    /// Number of distinct mask (or centreline) pixels supporting the branch.
    pub votes: u32,
    /// The centreline from `start` to `end`, ≥ 2 points, simplified to within about 1 px;
    /// `[start, end]` for the line model.
    pub polyline: Vec<Point>,
    /// Mean width along the branch, pixels; `None` where the model does not measure it.
    pub width_px: Option<f64>,
    /// 0 = stem or trunk, 1 = grows from an order-0 branch, …; `None` without a hierarchy.
    pub order: Option<u32>,
    /// 0-based index (in the same list) of the branch this one grows from; `None` for order 0 or
    /// without a hierarchy.
    pub parent: Option<usize>,
}

impl Branch {
    /// A straight branch of the line model: polyline `[start, end]`, no width, no hierarchy.
    pub fn line(theta_deg: f64, rho_px: f64, start: Point, end: Point, votes: u32) -> Branch {
        Branch {
            theta_deg,
            rho_px,
            start,
            end,
            votes,
            polyline: vec![start, end],
            width_px: None,
            order: None,
            parent: None,
        }
    }

    /// Length along the polyline, pixels (`length_px` is the chord).
    pub fn path_length_px(&self) -> f64 {
        polyline_length(&self.polyline)
    }

    /// Segment length in pixels.
    pub fn length_px(&self) -> f64 {
        self.start.distance(self.end)
    }

    /// Direction of the segment, 0° right, 90° up, in `[0, 180)`.
    pub fn angle_deg(&self) -> f64 {
        direction_deg(self.start, self.end)
    }

    /// The branch with every coordinate mapped through `map` (e.g. from an analysed copy back to the
    /// upload's pixels); θ and ρ are recomputed from the mapped end points. The width is scaled by
    /// the mean of the map's two axis scales, measured on the chord.
    pub fn mapped(&self, map: impl Fn(Point) -> Point) -> Branch {
        let (start, end) = (map(self.start), map(self.end));
        let (theta_deg, rho_px) = normal_form(start, end).unwrap_or((self.theta_deg, self.rho_px));
        let polyline: Vec<Point> = self.polyline.iter().map(|&p| map(p)).collect();
        let (o, ux, uy) = (map(Point::new(0.0, 0.0)), map(Point::new(1.0, 0.0)), map(Point::new(0.0, 1.0)));
        let scale = 0.5 * (o.distance(ux) + o.distance(uy));
        Branch { theta_deg, rho_px, start, end, polyline, width_px: self.width_px.map(|w| w * scale), ..self.clone() }
    }
}

impl Branch {
    /// The branch clipped to a `width × height` image's extent (pixel centres `0..=width−1` by
    /// `0..=height−1`), along its own line (Liang–Barsky); `None` if nothing of it is inside.
    /// Merging extends a branch along its line, which can leave the image near a border.
    pub fn clipped_to(&self, width: u32, height: u32) -> Option<Branch> {
        let (x_max, y_max) = (f64::from(width.max(1) - 1), f64::from(height.max(1) - 1));
        let (dx, dy) = (self.end.x - self.start.x, self.end.y - self.start.y);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [(-dx, self.start.x), (dx, x_max - self.start.x), (-dy, self.start.y), (dy, y_max - self.start.y)]
        {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 { t0 = t0.max(r) } else { t1 = t1.min(r) }
            }
        }
        if t0 > t1 {
            return None;
        }
        if t0 == 0.0 && t1 == 1.0 {
            return Some(self.clone());
        }
        let at = |t: f64| Point::new(self.start.x + dx * t, self.start.y + dy * t);
        let (start, end) = (at(t0), at(t1));
        Some(Branch { start, end, polyline: vec![start, end], ..self.clone() })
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
    let mut branches: Vec<Branch> = groups
        .into_iter()
        .filter_map(|(_, px)| fit_branch(px, options.outlier_px))
        .filter(|(_, coverage)| *coverage >= options.min_coverage)
        .map(|(branch, _)| branch)
        .collect();
    branches.sort_by_key(|b| std::cmp::Reverse(b.votes));
    if options.collinear_px > 0.0 {
        merge_collinear(&mut branches, options);
    }
    branches
}

/// Undirected angle between two segments' directions, degrees in `[0, 90]`.
fn angle_between(a: &Branch, b: &Branch) -> f64 {
    let d = (a.angle_deg() - b.angle_deg()).abs();
    d.min(180.0 - d)
}

/// Joins collinear branches (see [`BranchOptions::collinear_px`]) into the stronger one, whose line
/// is extended to cover the other; votes add up. Order by votes is kept.
fn merge_collinear(branches: &mut Vec<Branch>, options: &BranchOptions) {
    'restart: loop {
        for i in 0..branches.len() {
            for j in i + 1..branches.len() {
                let (a, b) = (&branches[i], &branches[j]);
                if angle_between(a, b) > options.merge_angle_deg {
                    continue;
                }
                let len = a.length_px().max(1e-9);
                let dir = ((a.end.x - a.start.x) / len, (a.end.y - a.start.y) / len);
                let along = |p: Point| (p.x - a.start.x) * dir.0 + (p.y - a.start.y) * dir.1;
                let off = |p: Point| ((p.x - a.start.x) * dir.1 - (p.y - a.start.y) * dir.0).abs();
                if off(b.start) > options.collinear_px || off(b.end) > options.collinear_px {
                    continue;
                }
                let (t0, t1) = (along(b.start).min(along(b.end)), along(b.start).max(along(b.end)));
                // Overlapping, or a gap no longer than the branch's own width tolerance.
                if t0 > len + options.collinear_px || t1 < -options.collinear_px {
                    continue;
                }
                let (lo, hi) = (t0.min(0.0), t1.max(len));
                let at = |t: f64| Point::new(a.start.x + dir.0 * t, a.start.y + dir.1 * t);
                let (start, end) = (at(lo), at(hi));
                let (theta_deg, rho_px) = normal_form(start, end).unwrap_or((a.theta_deg, a.rho_px));
                let votes = a.votes + b.votes;
                branches[i] = Branch::line(theta_deg, rho_px, start, end, votes);
                branches.remove(j);
                branches.sort_by_key(|b| std::cmp::Reverse(b.votes));
                continue 'restart;
            }
        }
        break;
    }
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

/// Fits one segment to a group's pixels (in houghlines order) and measures the share of its length
/// the inliers cover; `None` if fewer than two remain.
fn fit_branch(mut pixels: Vec<[u32; 2]>, outlier_px: f64) -> Option<(Branch, f64)> {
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
    let steps = (t_max - t_min).floor() as usize + 1;
    let mut covered = vec![false; steps];
    for p in &inliers {
        covered[((t(p) - t_min).floor() as usize).min(steps - 1)] = true;
    }
    let coverage = covered.iter().filter(|&&c| c).count() as f64 / steps as f64;
    Some((Branch::line(theta_deg, rho_px, start, end, inliers.len() as u32), coverage))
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

    const OPTS: BranchOptions = BranchOptions {
        merge_angle_deg: 5.0,
        merge_rho_px: 15.0,
        outlier_px: 5.0,
        min_coverage: 0.0,
        collinear_px: 0.0,
    };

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
    fn sparse_lines_fail_the_coverage_test() {
        // Pixels on every fourth column only: 25% coverage.
        let sparse: Vec<[u32; 2]> = (0..25).map(|k| [4 * k, 30]).collect();
        let dense: Vec<[u32; 2]> = (0..97).map(|x| [x, 60]).collect();
        let segs = vec![segment(-90.0, -30.0, sparse), segment(-90.0, -60.0, dense)];
        assert_eq!(cluster_lines(&segs, &OPTS).len(), 2);
        let strict = BranchOptions { min_coverage: 0.5, ..OPTS };
        let kept = cluster_lines(&segs, &strict);
        assert_eq!(kept.len(), 1);
        assert!((kept[0].start.y - 60.0).abs() < 1e-9);
    }

    #[test]
    fn collinear_pieces_far_from_the_origin_join() {
        // Two pieces of one tilted branch whose (θ, ρ) differ by 3° and 16 px.
        let a: Vec<[u32; 2]> = (0..60).map(|k| [300 + k, 300 + k]).collect();
        let b: Vec<[u32; 2]> = (0..40).map(|k| [362 + k, 361 + (k * 19) / 20]).collect();
        let segs = vec![segment(-45.0, 0.0, a), segment(-42.0, 16.0, b)];
        assert_eq!(cluster_lines(&segs, &OPTS).len(), 2);
        let joined = cluster_lines(&segs, &BranchOptions { collinear_px: 4.0, ..OPTS });
        assert_eq!(joined.len(), 1, "{joined:?}");
        assert_eq!(joined[0].votes, 100);
        assert!(joined[0].length_px() > 140.0, "{joined:?}");
        // A parallel branch 20 px away stays apart.
        let c: Vec<[u32; 2]> = (0..60).map(|k| [300 + k, 320 + k]).collect();
        let segs = vec![segment(-45.0, 0.0, (0..60).map(|k| [300 + k, 300 + k]).collect()), segment(-45.0, -14.0, c)];
        assert_eq!(cluster_lines(&segs, &BranchOptions { collinear_px: 4.0, merge_rho_px: 5.0, ..OPTS }).len(), 2);
    }

    #[test]
    fn clipping_keeps_the_line_and_cuts_at_the_border() {
        let b = Branch::line(-45.0, 0.0, Point::new(-5.0, -5.0), Point::new(20.0, 20.0), 3);
        let c = b.clipped_to(10, 12).unwrap();
        assert!((c.start.x - 0.0).abs() < 1e-12 && (c.start.y - 0.0).abs() < 1e-12, "{c:?}");
        assert!((c.end.x - 9.0).abs() < 1e-12 && (c.end.y - 9.0).abs() < 1e-12, "{c:?}");
        let outside = Branch::line(-45.0, 0.0, Point::new(-5.0, 3.0), Point::new(-1.0, 3.0), 3);
        assert!(outside.clipped_to(10, 12).is_none());
        let inside = Branch::line(-45.0, 0.0, Point::new(1.0, 1.0), Point::new(5.0, 3.0), 3);
        assert_eq!(inside.clipped_to(10, 12), Some(inside.clone()));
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
