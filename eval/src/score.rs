//! Scores found branches against ground truth: counts (the paper's measure) and segments.
//!
//! Definitions (every mean is over images; one image = one scene at one light level):
//! - **exact-count rate**: share of images whose found count equals the true count.
//! - **percentage of detection** (Amean et al. 2013, Table 1): `100 · (1 − |found − true| / true)`
//!   per image, then averaged. It is negative when more than twice the true count is found; it is
//!   reported as is, not clamped.
//! - **mean absolute count error**: mean of `|found − true|`.
//! - **segment matching**: a found segment matches a true one when (1) their undirected directions
//!   differ by at most [`MatchTolerance::max_angle_deg`] (6°, modulo 180°), (2) the found segment's
//!   midpoint is within `max(width_px, min_width_px) / 2 + slack_px` (min width 3 px, slack 1.5 px for
//!   rasterisation and anti-aliasing) of the true segment's axis, measured perpendicular to it, and
//!   (3) that midpoint's projection onto the axis falls between the true segment's end points
//!   (inclusive). Pairs are made one-to-one, greedily by the smallest perpendicular distance (ties:
//!   smaller angle difference, then lower indices).
//! - **segment precision** = matched found / all found and **segment recall** = matched true / all
//!   true, both micro-averaged (totals over the whole set). Precision is 0 when nothing was found.
//! - **length recall / precision, branch recall / precision** (DESIGN.md §4a): the polyline
//!   definitions of [`polyline`](crate::polyline), with the tolerance
//!   [`tolerance_px`](crate::polyline::tolerance_px) of the image's size; length recall = true
//!   centreline length within the tolerance of a found polyline / all true length, length
//!   precision = found length within the tolerance of a true centreline / all found length, branch
//!   recall / precision = one-to-one polyline matches / true / found branches; all micro-averaged.
//! - **order agreement** (the scene families, whose truth has orders): share of those one-to-one
//!   matches whose found branch has the true branch's order (0 = stem or trunk, 1 = grows from
//!   it, …), micro-averaged; the line model gives no orders and agrees on none. It says whether
//!   the hierarchy starts at the plant's base: a stem traced from a twig's tip is order 1 or more.
//! - **illumination stability**: share of scenes whose found count at the lowest light level equals
//!   the found count at the highest (35% and 100% in the standard set). It says nothing of
//!   correctness: a detector that always finds nothing is perfectly stable.

use serde::{Deserialize, Serialize};

use crate::polyline::{match_polylines, near_length, unmatched_causes};
use crate::scene::TrueBranch;
use plantbranch::pipeline::branches::Branch;
use plantbranch::pipeline::definitions::{Point, direction_deg};

/// A found segment, in the photo's pixels (see [`definitions`](plantbranch::pipeline::definitions)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// One end.
    pub start: Point,
    /// The other end.
    pub end: Point,
}

impl From<&Branch> for Segment {
    fn from(b: &Branch) -> Segment {
        Segment { start: b.start, end: b.end }
    }
}

/// How close a found segment must be to a true one to match it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchTolerance {
    /// Largest difference of undirected directions, degrees (inclusive).
    pub max_angle_deg: f64,
    /// True segments narrower than this count as this wide, pixels.
    pub min_width_px: f64,
    /// Added to the half width, pixels: rasterisation and anti-aliasing.
    pub slack_px: f64,
}

/// The tolerance the harness reports with.
pub const TOLERANCE: MatchTolerance = MatchTolerance { max_angle_deg: 6.0, min_width_px: 3.0, slack_px: 1.5 };

/// Undirected difference of two directions given in degrees, in `[0, 90]`.
pub fn angle_difference_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

/// The perpendicular distance from `found`'s midpoint to `truth`'s axis, if the pair matches under
/// `tol`; `None` otherwise.
pub fn match_distance(found: &Segment, truth: &TrueBranch, tol: &MatchTolerance) -> Option<f64> {
    let (a, b) = (truth.start, truth.end);
    let len = a.distance(b);
    if len == 0.0 || found.start.distance(found.end) == 0.0 {
        return None;
    }
    if angle_difference_deg(direction_deg(found.start, found.end), truth.angle_deg()) > tol.max_angle_deg {
        return None;
    }
    let mid = Point::new((found.start.x + found.end.x) / 2.0, (found.start.y + found.end.y) / 2.0);
    let (ux, uy) = ((b.x - a.x) / len, (b.y - a.y) / len);
    let (rx, ry) = (mid.x - a.x, mid.y - a.y);
    let along = rx * ux + ry * uy;
    let across = (ry * ux - rx * uy).abs();
    let reach = truth.width_px.max(tol.min_width_px) / 2.0 + tol.slack_px;
    ((0.0..=len).contains(&along) && across <= reach).then_some(across)
}

/// One-to-one matches `(found index, true index)`, greedy by the smallest distance.
pub fn match_segments(found: &[Segment], truth: &[TrueBranch], tol: &MatchTolerance) -> Vec<(usize, usize)> {
    let mut candidates: Vec<(f64, f64, usize, usize)> = Vec::new();
    for (i, f) in found.iter().enumerate() {
        for (j, t) in truth.iter().enumerate() {
            if let Some(d) = match_distance(f, t, tol) {
                let da = angle_difference_deg(direction_deg(f.start, f.end), t.angle_deg());
                candidates.push((d, da, i, j));
            }
        }
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.cmp(&y.2)).then(x.3.cmp(&y.3)));
    let (mut used_found, mut used_true) = (vec![false; found.len()], vec![false; truth.len()]);
    let mut pairs = Vec::new();
    for (_, _, i, j) in candidates {
        if !used_found[i] && !used_true[j] {
            used_found[i] = true;
            used_true[j] = true;
            pairs.push((i, j));
        }
    }
    pairs
}

/// The paper's percentage of detection for one image: `100 · (1 − |found − true| / true)`.
/// `true_count` must be > 0 (every scene has a stem).
pub fn detection_percentage(found: usize, true_count: usize) -> f64 {
    assert!(true_count > 0, "percentage of detection needs a true count > 0");
    100.0 * (1.0 - found.abs_diff(true_count) as f64 / true_count as f64)
}

/// The outcome on one image.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ImageScore {
    /// Scene index.
    pub scene: usize,
    /// Light level of the photo (1 = full).
    pub light: f64,
    /// Number of true segments.
    pub true_count: usize,
    /// Number of branches found.
    pub found_count: usize,
    /// One-to-one matched pairs.
    pub matched: usize,
    /// Length of the true centrelines, pixels (0 until [`ImageScore::with_polylines`]).
    pub true_length_px: f64,
    /// Length of the found polylines, pixels.
    pub found_length_px: f64,
    /// True centreline length within the tolerance of a found polyline, pixels.
    pub recalled_length_px: f64,
    /// Found length within the tolerance of a true centreline, pixels.
    pub precise_length_px: f64,
    /// One-to-one polyline matches.
    pub branches_matched: usize,
    /// The true branches left unmatched, by cause: `[missed, split, joined]`
    /// ([`unmatched_causes`]).
    #[serde(default)]
    pub branches_unmatched: [usize; 3],
    /// Matched pairs whose found branch has the true branch's order (0 without orders).
    #[serde(default)]
    pub orders_agreed: usize,
}

impl ImageScore {
    /// Scores `found` against `truth` with [`TOLERANCE`].
    pub fn new(scene: usize, light: f64, found: &[Segment], truth: &[TrueBranch]) -> ImageScore {
        let matched = match_segments(found, truth, &TOLERANCE).len();
        ImageScore { scene, light, true_count: truth.len(), found_count: found.len(), matched, ..ImageScore::default() }
    }

    /// Adds the polyline scores of `found` centrelines against `truth` within `tolerance_px`.
    pub fn with_polylines(self, found: &[Vec<Point>], truth: &[TrueBranch], tolerance_px: f64) -> ImageScore {
        let truth: Vec<Vec<Point>> = truth.iter().map(TrueBranch::polyline).collect();
        self.with_polyline_scores(found, &truth, &truth, tolerance_px, None)
    }

    /// Scores found centrelines against true ones only (no segment matching: `matched` is 0):
    /// counts, recall and branch matches against `scored`, length precision against `woody` (every
    /// true centreline, scored or not; a superset of `scored`); with `orders` (the found
    /// branches', `None` where a model gives none, and the scored true branches'), how many
    /// matched pairs agree on the order.
    pub fn from_polylines(
        scene: usize,
        light: f64,
        found: &[Vec<Point>],
        scored: &[Vec<Point>],
        woody: &[Vec<Point>],
        tolerance_px: f64,
        orders: Option<(&[Option<u32>], &[u32])>,
    ) -> ImageScore {
        let counts =
            ImageScore { scene, light, true_count: scored.len(), found_count: found.len(), ..ImageScore::default() };
        counts.with_polyline_scores(found, scored, woody, tolerance_px, orders)
    }

    fn with_polyline_scores(
        self,
        found: &[Vec<Point>],
        scored: &[Vec<Point>],
        woody: &[Vec<Point>],
        tolerance_px: f64,
        orders: Option<(&[Option<u32>], &[u32])>,
    ) -> ImageScore {
        let (recalled_length_px, true_length_px) = near_length(scored, found, tolerance_px);
        let (precise_length_px, found_length_px) = near_length(found, woody, tolerance_px);
        let pairs = match_polylines(found, scored, tolerance_px);
        let branches_unmatched = unmatched_causes(found, scored, tolerance_px, &pairs);
        let orders_agreed = orders.map_or(0, |(found, truth)| {
            pairs.iter().filter(|&&(f, t)| found.get(f).copied().flatten() == truth.get(t).copied()).count()
        });
        ImageScore {
            orders_agreed,
            true_length_px,
            found_length_px,
            recalled_length_px,
            precise_length_px,
            branches_matched: pairs.len(),
            branches_unmatched,
            ..self
        }
    }
}

/// Set-level scores (see the module doc for the definitions).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of images.
    pub images: usize,
    /// Share of images with the exact count, 0–1.
    pub exact_count_rate: f64,
    /// Mean percentage of detection, may be negative.
    pub mean_detection_pct: f64,
    /// Mean `|found − true|`.
    pub mean_abs_count_error: f64,
    /// Matched found / all found (0 when nothing was found).
    pub precision: f64,
    /// Matched true / all true.
    pub recall: f64,
    /// Share of scenes whose count at the lowest light equals the count at the highest; `None` if
    /// no scene was photographed at two light levels.
    pub illumination_stability: Option<f64>,
    /// Total true segments.
    pub true_total: usize,
    /// Total found branches.
    pub found_total: usize,
    /// Total matched pairs.
    pub matched_total: usize,
    /// Recalled true length / true length (0 when there is none).
    pub length_recall: f64,
    /// Precise found length / found length (0 when nothing was found).
    pub length_precision: f64,
    /// Polyline-matched branches / true branches.
    pub branch_recall: f64,
    /// Polyline-matched branches / found branches (0 when nothing was found).
    pub branch_precision: f64,
    /// The true branches left unmatched, by cause: `[missed, split, joined]`
    /// ([`unmatched_causes`]), totals.
    #[serde(default)]
    pub branches_unmatched: [usize; 3],
    /// Matched branches whose found order is the true one / matched branches (0 when none is).
    #[serde(default)]
    pub order_agreement: f64,
}

/// Aggregates per-image scores. An empty input gives zeros.
pub fn summarize(scores: &[ImageScore]) -> Summary {
    let n = scores.len();
    let mean = |f: &dyn Fn(&ImageScore) -> f64| if n == 0 { 0.0 } else { scores.iter().map(f).sum::<f64>() / n as f64 };
    let true_total: usize = scores.iter().map(|s| s.true_count).sum();
    let found_total: usize = scores.iter().map(|s| s.found_count).sum();
    let matched_total: usize = scores.iter().map(|s| s.matched).sum();
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    let total = |f: &dyn Fn(&ImageScore) -> f64| scores.iter().map(f).sum::<f64>();
    let share = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
    let branches_matched: usize = scores.iter().map(|s| s.branches_matched).sum();
    Summary {
        images: n,
        exact_count_rate: mean(&|s| f64::from(u8::from(s.found_count == s.true_count))),
        mean_detection_pct: mean(&|s| detection_percentage(s.found_count, s.true_count)),
        mean_abs_count_error: mean(&|s| s.found_count.abs_diff(s.true_count) as f64),
        precision: ratio(matched_total, found_total),
        recall: ratio(matched_total, true_total),
        illumination_stability: illumination_stability(scores),
        true_total,
        found_total,
        matched_total,
        length_recall: share(total(&|s| s.recalled_length_px), total(&|s| s.true_length_px)),
        length_precision: share(total(&|s| s.precise_length_px), total(&|s| s.found_length_px)),
        branch_recall: ratio(branches_matched, true_total),
        branch_precision: ratio(branches_matched, found_total),
        branches_unmatched: scores.iter().fold([0; 3], |t, s| std::array::from_fn(|k| t[k] + s.branches_unmatched[k])),
        order_agreement: ratio(scores.iter().map(|s| s.orders_agreed).sum(), branches_matched),
    }
}

/// Share of scenes whose found count at their lowest light equals that at their highest.
pub fn illumination_stability(scores: &[ImageScore]) -> Option<f64> {
    let mut scenes: Vec<usize> = scores.iter().map(|s| s.scene).collect();
    scenes.sort_unstable();
    scenes.dedup();
    let mut compared = 0usize;
    let mut stable = 0usize;
    for scene in scenes {
        let of_scene: Vec<&ImageScore> = scores.iter().filter(|s| s.scene == scene).collect();
        let brightest = of_scene.iter().max_by(|a, b| a.light.total_cmp(&b.light)).expect("non-empty");
        let darkest = of_scene.iter().min_by(|a, b| a.light.total_cmp(&b.light)).expect("non-empty");
        if brightest.light > darkest.light {
            compared += 1;
            stable += usize::from(brightest.found_count == darkest.found_count);
        }
    }
    (compared > 0).then(|| stable as f64 / compared as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(x: f64) -> Vec<Point> {
        vec![Point::new(x, 10.0), Point::new(x, 90.0)]
    }

    #[test]
    fn order_agreement_counts_the_matched_branches_whose_order_is_the_true_one() {
        // Three true branches (orders 0, 1, 1); found: the first two with orders 0 and 2, and a
        // third that matches nothing.
        let truth = [line(10.0), line(40.0), line(70.0)];
        let found = [line(10.5), line(40.5), line(200.0)];
        let orders: (&[Option<u32>], &[u32]) = (&[Some(0), Some(2), Some(1)], &[0, 1, 1]);
        let s = ImageScore::from_polylines(0, 1.0, &found, &truth, &truth, 6.0, Some(orders));
        assert_eq!((s.branches_matched, s.orders_agreed), (2, 1));
        assert_eq!(summarize(&[s]).order_agreement, 0.5);
        // Without orders (the line model gives none), nothing agrees.
        let none: (&[Option<u32>], &[u32]) = (&[None, None, None], &[0, 1, 1]);
        let s = ImageScore::from_polylines(0, 1.0, &found, &truth, &truth, 6.0, Some(none));
        assert_eq!(s.orders_agreed, 0);
        assert_eq!(ImageScore::from_polylines(0, 1.0, &found, &truth, &truth, 6.0, None).orders_agreed, 0);
    }
}
