//! Polylines as the harness compares them: sampling every ≤ 1 px, "within a tolerance of" queries,
//! the length near another set of polylines, and one-to-one branch matching.
//!
//! # Definitions
//! - **tolerance**: [`tolerance_px`] = max(6 px, 0.6 % of the photo's diagonal), at the photo's
//!   resolution; distances are inclusive.
//! - **length within**: the length of the samples of some polylines (every ≤ 1 px, each standing
//!   for its piece) whose distance to the nearest segment of other polylines is ≤ the tolerance.
//! - **branch match**: a found branch and a true one are a candidate pair when at least
//!   [`MIN_MATCH_SHARE`] of each one's length lies within the tolerance of the other; pairs are
//!   made one-to-one, greedily by the larger smaller-share (ties: lower indices).
//! - **why a true branch is unmatched** ([`unmatched_causes`]): *missed* when less than
//!   [`MIN_MATCH_SHARE`] of its length lies within the tolerance of the found polylines taken
//!   together; else *joined* when one found polyline covers at least that share of it (the found
//!   one runs on along other branches, or was matched to another); else *split* (found, but in
//!   pieces none of which covers half of it).

use plantbranch::pipeline::definitions::Point;

/// A candidate branch pair shares at least this much of each one's length, 0–1.
pub const MIN_MATCH_SHARE: f64 = 0.5;

/// The tolerance of the root scorer for a `width × height` photo, pixels:
/// max(6 px, 0.6 % of the diagonal).
pub fn tolerance_px(width: u32, height: u32) -> f64 {
    (0.006 * f64::from(width).hypot(f64::from(height))).max(6.0)
}

/// Samples of a polyline every ≤ `step_px`: the midpoints of equal pieces of each segment, each
/// with the length it stands for (they sum to the polyline's length).
pub fn sample_polyline(polyline: &[Point], step_px: f64) -> Vec<(Point, f64)> {
    let mut out = Vec::new();
    for w in polyline.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = a.distance(b);
        if len == 0.0 {
            continue;
        }
        let n = (len / step_px).ceil().max(1.0) as usize;
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            out.push((Point::new(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t), len / n as f64));
        }
    }
    out
}

/// The segments of a set of polylines in a uniform grid, to answer "is a point within `reach` of
/// any of them?" by looking at one cell.
pub struct NearIndex {
    reach: f64,
    cell: f64,
    origin: Point,
    columns: usize,
    rows: usize,
    cells: Vec<Vec<(Point, Point)>>,
}

impl NearIndex {
    /// Indexes the segments of `polylines` for queries with distance ≤ `reach` pixels.
    pub fn new(polylines: &[Vec<Point>], reach: f64) -> NearIndex {
        let segments: Vec<(Point, Point)> = polylines
            .iter()
            .flat_map(|p| p.windows(2).map(|w| (w[0], w[1])))
            .chain(polylines.iter().filter(|p| p.len() == 1).map(|p| (p[0], p[0])))
            .collect();
        let cell = reach.max(1.0) * 2.0;
        let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for &(a, b) in &segments {
            x0 = x0.min(a.x.min(b.x));
            y0 = y0.min(a.y.min(b.y));
            x1 = x1.max(a.x.max(b.x));
            y1 = y1.max(a.y.max(b.y));
        }
        if segments.is_empty() {
            return NearIndex { reach, cell, origin: Point::new(0.0, 0.0), columns: 0, rows: 0, cells: Vec::new() };
        }
        let origin = Point::new(x0 - reach, y0 - reach);
        let columns = (((x1 + reach - origin.x) / cell).floor() as usize + 1).min(1 << 16);
        let rows = (((y1 + reach - origin.y) / cell).floor() as usize + 1).min(1 << 16);
        let mut cells = vec![Vec::new(); columns * rows];
        for &(a, b) in &segments {
            let c0 = ((a.x.min(b.x) - reach - origin.x) / cell).floor().max(0.0) as usize;
            let c1 = (((a.x.max(b.x) + reach - origin.x) / cell).floor() as usize).min(columns - 1);
            let r0 = ((a.y.min(b.y) - reach - origin.y) / cell).floor().max(0.0) as usize;
            let r1 = (((a.y.max(b.y) + reach - origin.y) / cell).floor() as usize).min(rows - 1);
            for r in r0..=r1 {
                for c in c0..=c1 {
                    cells[r * columns + c].push((a, b));
                }
            }
        }
        NearIndex { reach, cell, origin, columns, rows, cells }
    }

    /// Whether `p` lies within `reach` (inclusive) of an indexed segment.
    pub fn is_near(&self, p: Point) -> bool {
        let (cx, cy) = ((p.x - self.origin.x) / self.cell, (p.y - self.origin.y) / self.cell);
        if self.columns == 0 || cx < 0.0 || cy < 0.0 || cx >= self.columns as f64 || cy >= self.rows as f64 {
            return false;
        }
        self.cells[cy as usize * self.columns + cx as usize]
            .iter()
            .any(|&(a, b)| p.distance_to_segment(a, b) <= self.reach)
    }
}

/// The share of `polylines`' length within `reach` of `reference` (0 when `polylines` have no
/// length), and that length in pixels.
pub fn length_within(polylines: &[Vec<Point>], reference: &[Vec<Point>], reach: f64) -> (f64, f64) {
    let (near, total) = near_length(polylines, reference, reach);
    (if total > 0.0 { near / total } else { 0.0 }, total)
}

/// `(near, total)`: the length of `polylines` within `reach` of `reference`, and their whole
/// length, pixels.
pub fn near_length(polylines: &[Vec<Point>], reference: &[Vec<Point>], reach: f64) -> (f64, f64) {
    let index = NearIndex::new(reference, reach);
    let (mut near, mut total) = (0.0, 0.0);
    for p in polylines {
        for (q, w) in sample_polyline(p, 1.0) {
            total += w;
            if index.is_near(q) {
                near += w;
            }
        }
    }
    (near, total)
}

/// The share of `a`'s length within `reach` of `b` (0 when `a` has no length).
fn share_near(a: &Vec<Point>, b: &Vec<Point>, reach: f64) -> f64 {
    let (near, total) = near_length(std::slice::from_ref(a), std::slice::from_ref(b), reach);
    if total > 0.0 { near / total } else { 0.0 }
}

/// One-to-one branch matches `(found index, true index)` (see the module doc).
pub fn match_polylines(found: &[Vec<Point>], truth: &[Vec<Point>], reach: f64) -> Vec<(usize, usize)> {
    let mut candidates: Vec<(f64, usize, usize)> = Vec::new();
    for (i, f) in found.iter().enumerate() {
        for (j, t) in truth.iter().enumerate() {
            let s = share_near(f, t, reach);
            if s < MIN_MATCH_SHARE {
                continue;
            }
            let s = s.min(share_near(t, f, reach));
            if s >= MIN_MATCH_SHARE {
                candidates.push((s, i, j));
            }
        }
    }
    candidates.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let (mut used_found, mut used_true) = (vec![false; found.len()], vec![false; truth.len()]);
    let mut pairs = Vec::new();
    for (_, i, j) in candidates {
        if !used_found[i] && !used_true[j] {
            used_found[i] = true;
            used_true[j] = true;
            pairs.push((i, j));
        }
    }
    pairs
}

/// Why the true branches that `pairs` ([`match_polylines`] of the same polylines) leaves
/// unmatched are so, counted `[missed, split, joined]` (see the module doc).
pub fn unmatched_causes(
    found: &[Vec<Point>],
    truth: &[Vec<Point>],
    reach: f64,
    pairs: &[(usize, usize)],
) -> [usize; 3] {
    let mut causes = [0usize; 3];
    for (_, t) in truth.iter().enumerate().filter(|(j, _)| !pairs.iter().any(|p| p.1 == *j)) {
        let (near, total) = near_length(std::slice::from_ref(t), found, reach);
        let (missed, split, joined) = (0, 1, 2);
        let cause = if total <= 0.0 || near / total < MIN_MATCH_SHARE {
            missed
        } else if found.iter().any(|f| share_near(t, f, reach) >= MIN_MATCH_SHARE) {
            joined
        } else {
            split
        };
        causes[cause] += 1;
    }
    causes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Point> {
        vec![Point::new(x0, y0), Point::new(x1, y1)]
    }

    #[test]
    fn matching_is_one_to_one_and_needs_half_of_each() {
        let truth = vec![line(100.0, 400.0, 100.0, 100.0), line(100.0, 300.0, 250.0, 200.0)];
        // The stem in two pieces: the longer piece matches it, the other is extra.
        let found =
            vec![line(100.0, 400.0, 100.0, 180.0), line(100.0, 180.0, 100.0, 100.0), line(100.0, 300.0, 250.0, 200.0)];
        assert_eq!(match_polylines(&found, &truth, 6.0), vec![(2, 1), (0, 0)]);
        // A short piece of a long branch is near it, but covers too little of it.
        assert!(match_polylines(&[line(100.0, 400.0, 100.0, 300.0)], &truth, 6.0).is_empty());
        // Far away: nothing.
        assert!(match_polylines(&[line(300.0, 400.0, 300.0, 100.0)], &truth, 6.0).is_empty());
    }

    #[test]
    fn an_unmatched_branch_is_missed_split_or_joined() {
        let truth = vec![
            line(100.0, 400.0, 100.0, 100.0), // the stem: found in three pieces
            line(100.0, 300.0, 250.0, 200.0), // a branch: found as part of one path with a third
            line(250.0, 200.0, 350.0, 100.0),
            line(300.0, 500.0, 300.0, 450.0), // not found at all
            line(50.0, 50.0, 150.0, 50.0),    // found whole: matched
        ];
        let found = vec![
            line(100.0, 400.0, 100.0, 300.0),
            line(100.0, 300.0, 100.0, 200.0),
            line(100.0, 200.0, 100.0, 100.0),
            vec![
                Point::new(100.0, 300.0),
                Point::new(250.0, 200.0),
                Point::new(350.0, 100.0),
                Point::new(600.0, 100.0),
            ],
            line(50.0, 50.0, 150.0, 50.0),
        ];
        let pairs = match_polylines(&found, &truth, 6.0);
        assert_eq!(pairs, vec![(4, 4)]);
        assert_eq!(unmatched_causes(&found, &truth, 6.0, &pairs), [1, 1, 2]);
        // Nothing found: every true branch is missed.
        assert_eq!(unmatched_causes(&[], &truth, 6.0, &[]), [5, 0, 0]);
    }

    #[test]
    fn near_length_counts_the_pixels_within_reach() {
        let (near, total) = near_length(&[line(0.0, 0.0, 100.0, 0.0)], &[line(0.0, 5.0, 50.0, 5.0)], 6.0);
        assert!((total - 100.0).abs() < 1e-9);
        // x from 0 to 50 + the 3.3 px of the round end (√(6² − 5²)).
        assert!((near - 53.0).abs() <= 1.0, "{near}");
    }
}
