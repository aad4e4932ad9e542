//! Evidence that a traced path is a branch: what is not one is dropped (DESIGN.md §5.4, step 5).
//!
//! Poles, wires, door frames, rails and the borders of a case or a photo are straight over their
//! whole length; branches bend, fork and taper. A path is *straight* when it lies within
//! `straight_share` of its length (and at least 1.5 px) of its chord. A path that runs along the
//! photo's border for most of its length is dropped (a frame, a case's edge); a straight path is
//! dropped when it runs from one border of the photo to another (a wire, a frame edge), or when it
//! is long and not plant-coloured (a grey pole, a white frame; bark and stems are green to brown,
//! [`crate::pipeline::colour`]), and so is a path with one long straight stretch that is not (a
//! rail bending into the floor) unless branches grow from it (a thin stem is as grey as the wall
//! behind it: JPEG's halved chroma mixes them). For the same reason a straight path that branches
//! grow from is not judged by colour when it stands upright (its chord nearer vertical than
//! horizontal) and has no end at the photo's border: a pole or a frame enters from the border, a
//! rail or a shelf lies across. On the scene families' tuning seeds that kept the straight grey
//! stems of potted plants (all length recall +0.017 / +0.018, precision unchanged); without the
//! upright condition it kept a plant holder's bar on the `setaria` fixture. Pieces with little
//! centreline in all are clutter.
//! A path shorter than a few of its own widths (`min_aspect`) is the midline of a blob, not a
//! branch: a leaf blade with its petiole, a knot, a clump of foliage. A branch is narrower than the
//! one it grows from: a path that grows nothing, is wider than its parent, at least `leaf_width_px`
//! wide and shorter than `leaf_aspect` of its widths is a blade on its petiole.
//!
//! The colour rules do not judge a pale path that lies inside the photo. A path brighter than both
//! its sides ([`is_pale_ridge`]) is pale, and pale has no hue to judge: white and cream roots on
//! paper, a trunk painted white, bleached or sunlit stems against shade are all "not
//! plant-coloured" by the hue test. On the real root photos (`eval` `roots --split train`,
//! `ridges=bright`) the colour rules dropped most long straight roots (length recall 0.85 with
//! them, 0.94 without, precision 0.856 / 0.850). A pale path with an end at the photo's border
//! is still judged by colour: a highlight along a chamber's wall or a white frame enters from the
//! border, a root grows from its seed.
//!
//! A branch is a ridge: the same background on both of its sides, itself brighter or darker. A
//! path traced along a step edge — a rail against a white wall, a door frame, a pot's rim, the
//! outline of a leaf against the wall, each side of a trunk too wide for the largest scale — has
//! the centre between its two sides' brightness and the sides unlike each other. A path whose
//! samples are mostly like that ([`is_edge`]) is dropped. A path that is a ridge over a stretch
//! and runs along step edges before or after it — a cane into a leaf and round its outline, a twig
//! whose base and tip both lie in the outlines of the leaves there — keeps the ridge
//! ([`ridge_run`]).
//!
//! A wire crosses the whole photo and every branch and pole it passes cuts it into pieces: a thin
//! straight path whose line, drawn on to the borders, lies along the centreline is a piece of one
//! ([`is_wire`]), not a branch, and no branch of the pole it leaves.
//!
//! A plant grows up from the ground and nothing of it reaches below its foot: a level path that
//! passes under the foot of a rising stem, with the tree all above it, is the ground it stands on
//! (the soil along a pot's rim, [`is_ground_line`]), judged once the trees are known.

use image::{Luma, RgbImage};

use super::graph::{SkeletonGraph, path_length};
use super::{hierarchy, simplify};
use crate::pipeline::colour::is_plant_coloured;
use crate::pipeline::definitions::{Mask, Point, polyline_length};
use crate::pipeline::gray;

/// Tunables of [`is_man_made`] and of the length rules. Lengths are pixels of the analysed image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvidenceOptions {
    /// A path within this share of its length of its chord is straight.
    pub straight_share: f64,
    /// A straight path at least this long needs plant colour to stay.
    pub man_made_px: f64,
    /// Share of a straight path's samples that must be plant-coloured for it to stay.
    pub min_plant_share: f64,
    /// Within this distance of the image's edge a point touches the border.
    pub border_px: f64,
    /// A branch shorter than this is dropped (a leaf nub, a hair).
    pub min_branch_px: f64,
    /// A branch shorter than this many times its mean width is dropped: the midline of a blob (a
    /// leaf blade, a knot, a clump), not a branch; 0 keeps every path.
    pub min_aspect: f64,
    /// A path that grows nothing, is wider than the path it grows from, at least this wide and
    /// shorter than `leaf_aspect` times its width is a leaf's blade on its petiole, not a branch:
    /// a branch is narrower than the one it grows from. Infinity keeps every path.
    pub leaf_width_px: f64,
    /// See `leaf_width_px`.
    pub leaf_aspect: f64,
    /// A tree of kept branches (an order-0 branch and all that grows from it) whose lengths add up
    /// to less than this is dropped (clutter).
    pub min_tree_px: f64,
    /// A path more than this share of whose samples lie on a step edge rather than a ridge is
    /// dropped ([`is_edge`]); 1 keeps every path.
    pub max_edge_share: f64,
    /// An edge of the centreline's graph at least `min_branch_px` long more than this share of
    /// whose samples lie on a step edge is cut out before the hierarchy ([`cut_step_edges`]);
    /// 1 cuts none, the default: 0.85 recalled more length on every seed of the scene families
    /// and cost the potted scenes of the reporting seed branch precision (README, accuracy).
    pub cut_edge_share: f64,
    /// A path standing alone that is at least this long, enters from the border and is straight is
    /// a pole ([`is_lone_pole`]); infinity keeps every path.
    pub lone_pole_px: f64,
    /// A path dropped as a step edge ([`is_edge`]) whose stretch along a ridge ([`ridge_run`]) is
    /// at least this long (and `min_branch_px`, and `min_aspect` of its widths) is cut at either
    /// end of it, the parts judged apart; infinity judges every path whole.
    pub ridge_prefix_px: f64,
    /// A straight path at most this wide whose line runs along the centreline across the photo
    /// for `wire_cover` of its length is a piece of a wire ([`is_wire`]), and does not count as a
    /// branch growing from the path it leaves (a pole with wires on it stands alone).
    pub wire_width_px: f64,
    /// See `wire_width_px`; outside (0, 1] no path is a wire.
    pub wire_cover: f64,
    /// A path that passes under the foot of a rising tree and lies within this angle of level
    /// there is the ground the tree stands on ([`is_ground_line`]); below 0 no path is.
    pub ground_tilt_deg: f64,
}

/// Largest distance of `points` from the chord `points[0]`–last, pixels.
fn deviation_from_chord(points: &[Point]) -> f64 {
    let (a, b) = (points[0], points[points.len() - 1]);
    points.iter().map(|p| p.distance_to_segment(a, b)).fold(0.0, f64::max)
}

/// Whether `p` lies within `border_px` of the left, top, right and bottom border of `photo`.
fn near_border(p: &Point, photo: &RgbImage, border_px: f64) -> [bool; 4] {
    let (w, h) = (f64::from(photo.width()) - 1.0, f64::from(photo.height()) - 1.0);
    [p.x <= border_px, p.y <= border_px, p.x >= w - border_px, p.y >= h - border_px]
}

/// Whether `points` lie within `share` of their chord's length (and at least 1.5 px) of it.
fn is_straight(points: &[Point], share: f64) -> bool {
    let chord = points[0].distance(points[points.len() - 1]);
    deviation_from_chord(points) <= (share * chord).max(1.5)
}

/// Whether `points` (a branch's centreline `width_px` wide, pixels of `photo`, the analysed image)
/// is a straight man-made line rather than a branch, by the rules of the module doc;
/// `has_branches`: whether a traced path of branch length grows from it (such a path is not
/// judged by the colour of one straight stretch, nor by its colour at all when it stands upright
/// inside the photo).
pub fn is_man_made(
    points: &[Point],
    photo: &RgbImage,
    width_px: f64,
    has_branches: bool,
    options: &EvidenceOptions,
) -> bool {
    if points.len() < 2 {
        return false;
    }
    let near = |p: &Point| near_border(p, photo, options.border_px);
    let samples = sample(points, 1.0);
    if samples.iter().filter(|p| near(p).iter().any(|&n| n)).count() * 2 > samples.len() {
        // Along the photo's (or a case's) edge for most of its length: a frame, straight or not.
        return true;
    }
    let (first, last) = (near(&points[0]), near(&points[points.len() - 1]));
    let touches_border = first.iter().chain(&last).any(|&n| n);
    // Whether the path is not plant-coloured, asked of a pale ridge only when it enters from the
    // border (module doc); the cross-sections are read once, when a colour rule first needs them.
    let mut pale = None;
    let mut not_plant = |samples: &[Point]| {
        plant_share(samples, photo) < options.min_plant_share
            && (touches_border || !*pale.get_or_insert_with(|| is_pale_ridge(points, photo, width_px)))
    };
    // A long straight stretch (one segment of the simplified polyline) that is not plant-coloured:
    // a rail or a frame that bends into the floor or a wall at its end. Not asked of a path that
    // branches grow from: a thin stem's colour is mostly its background's (module doc).
    if !has_branches
        && points.windows(2).any(|w| w[0].distance(w[1]) >= options.man_made_px && not_plant(&sample(w, 1.0)))
    {
        return true;
    }
    let length = polyline_length(points);
    // The last pixels before a junction bend into it whatever meets there: judged without them.
    let trim = (samples.len() / 10).min(8);
    if !is_straight(&samples[trim..samples.len() - trim], options.straight_share) {
        return false;
    }
    if first.iter().any(|&f| f) && last.iter().any(|&l| l) && first != last {
        return true;
    }
    // A pole or a frame enters from the border, a rail or a shelf lies across; a thin upright stem
    // inside the photo that branches grow from is as grey as the wall behind it.
    let (a, b) = (points[0], points[points.len() - 1]);
    let upright = (b.y - a.y).abs() >= (b.x - a.x).abs();
    if length < options.man_made_px || (has_branches && upright && !touches_border) {
        return false;
    }
    not_plant(&samples)
}

/// Whether `points` (a path standing alone: no parent, no branch growing from it) is a pole or a
/// frame's edge rather than a branch: at least `lone_pole_px` long, with an end within `border_px`
/// of the photo's border, and straight (as [`is_man_made`] has it) over its middle 80 %, whatever
/// its colour. A branch that enters the photo grows branches of its own, and one that bends at an
/// end (a frame's edge meeting the floor) is still straight between.
pub fn is_lone_pole(points: &[Point], photo: &RgbImage, options: &EvidenceOptions) -> bool {
    if points.len() < 2 || polyline_length(points) < options.lone_pole_px {
        return false;
    }
    let at_border = |p: &Point| near_border(p, photo, options.border_px).contains(&true);
    if !at_border(&points[0]) && !at_border(&points[points.len() - 1]) {
        return false;
    }
    let samples = sample(points, 1.0);
    let trim = samples.len() / 10;
    is_straight(&samples[trim..samples.len() - trim], options.straight_share)
}

/// The share of a ground line's length that must lie on either side of the foot it passes under.
pub const GROUND_SIDE_SHARE: f64 = 0.25;

/// The unit direction in which `pixels` (a path from its base) leaves its base, read over its
/// first `reach` pixels (or half of them); `None` for a path of one pixel.
fn leaving_direction(pixels: &[[u32; 2]], reach: usize) -> Option<(f64, f64)> {
    let n = pixels.len();
    let reach = reach.min(n / 2).max(1).min(n - 1);
    let (a, b) = (pixels[0], *pixels.get(reach)?);
    let (dx, dy) = (f64::from(b[0]) - f64::from(a[0]), f64::from(b[1]) - f64::from(a[1]));
    let len = dx.hypot(dy);
    (len > 0.0).then(|| (dx / len, dy / len))
}

/// Whether `pixels` (a path of the centreline) is the ground a tree stands on — the soil along a
/// pot's rim, the line where a bed or a table meets the wall — rather than a branch: it passes
/// under the tree's foot (`stem`'s first pixel, the base of a tree whose stem is `stem_width_px`
/// wide), within that width (and 2 px) of it, with at least [`GROUND_SIDE_SHARE`] of its pixels on
/// either side; it lies within `ground_tilt_deg` of level there (over `reach_px` pixels each way,
/// the stem's rise over its first `reach_px`), and neither of its ends lies higher than that slope
/// from the foot (a pot's rim seen from above is a flat arc; scaffolds or twigs leaving a foot
/// level rise from it); and the stem rises from it
/// (within 45° of straight up; rows grow downwards). A plant grows up from the ground and no
/// branch leaves its very foot level to both sides; what passes there is where it stands. Asked
/// of upright photos only by nature of the rule: a root system on paper grows down from its seed.
pub fn is_ground_line(
    pixels: &[[u32; 2]],
    stem: &[[u32; 2]],
    stem_width_px: f64,
    reach_px: usize,
    options: &EvidenceOptions,
) -> bool {
    if !(0.0..).contains(&options.ground_tilt_deg) || pixels.len() < 3 || stem.len() < 2 {
        return false;
    }
    let Some((_, rise_y)) = leaving_direction(stem, reach_px) else { return false };
    if rise_y > -std::f64::consts::FRAC_1_SQRT_2 {
        return false;
    }
    let foot = stem[0];
    let dist2 = |p: &[u32; 2]| {
        let (dx, dy) = (f64::from(p[0]) - f64::from(foot[0]), f64::from(p[1]) - f64::from(foot[1]));
        dx * dx + dy * dy
    };
    let (i, nearest) =
        pixels.iter().enumerate().map(|(i, p)| (i, dist2(p))).min_by(|a, b| a.1.total_cmp(&b.1)).expect("pixels");
    let n = pixels.len();
    let side = (GROUND_SIDE_SHARE * n as f64).ceil() as usize;
    if nearest.sqrt() > stem_width_px.max(2.0) || i < side || n - 1 - i < side {
        return false;
    }
    let (a, b) = (pixels[i.saturating_sub(reach_px)], pixels[(i + reach_px).min(n - 1)]);
    let (dx, dy) = (f64::from(b[0]) - f64::from(a[0]), f64::from(b[1]) - f64::from(a[1]));
    let slope = options.ground_tilt_deg.to_radians().tan();
    // Nor does it rise towards either end more steeply: branches leaving the foot rise from it.
    let rises =
        |e: [u32; 2]| f64::from(foot[1]) - f64::from(e[1]) > slope * (f64::from(e[0]) - f64::from(foot[0])).abs();
    dy.abs().atan2(dx.abs()).to_degrees() <= options.ground_tilt_deg && !rises(pixels[0]) && !rises(pixels[n - 1])
}

/// Whether `points` (a path of the `centreline`, `width_px` wide) is a piece of a wire: at most
/// `wire_width_px` wide, straight (at least [`WIRE_STRAIGHT_SHARE`] of its points, every pixel
/// along it, within two thirds of `wire_width_px` of its chord: where the wire crosses a branch
/// the path may follow the branch a little way), and its chord's line, drawn on from its ends to
/// the photo's borders, runs along the centreline over at least `wire_cover` of that length (a
/// pixel of it within 1 px, and 1 px more every 100 px away from the piece: the chord's direction
/// is known to a pixel). A wire crosses the whole photo and is cut into pieces by every branch and
/// pole it passes; a twig or a thin stem is not that straight for that long. A piece that spans
/// nine tenths of its line is a wire by itself.
pub fn is_wire(points: &[Point], centreline: &Mask, width_px: f64, options: &EvidenceOptions) -> bool {
    let cover = options.wire_cover;
    if points.len() < 2 || width_px > options.wire_width_px || !(cover > 0.0 && cover <= 1.0) {
        return false;
    }
    let (w, h) = (i64::from(centreline.width()), i64::from(centreline.height()));
    let (a, b) = (points[0], points[points.len() - 1]);
    let inside = |p: Point| p.x >= 0.0 && p.y >= 0.0 && p.x <= (w - 1) as f64 && p.y <= (h - 1) as f64;
    let length = a.distance(b);
    if length < 1.0 || !inside(a) || !inside(b) {
        return false;
    }
    let tolerance = options.wire_width_px * 2.0 / 3.0;
    let samples = sample(points, 1.0);
    let near = samples.iter().filter(|p| p.distance_to_segment(a, b) <= tolerance).count();
    if (near as f64) < WIRE_STRAIGHT_SHARE * samples.len() as f64 {
        return false;
    }
    let (dx, dy) = ((b.x - a.x) / length, (b.y - a.y) / length);
    // The line's extent inside the photo, as the range of t in a + t·(dx, dy); the piece is
    // t ∈ [0, length].
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (p, d, size) in [(a.x, dx, w), (a.y, dy, h)] {
        if d.abs() > 1e-12 {
            let (t0, t1) = (-p / d, ((size - 1) as f64 - p) / d);
            (lo, hi) = (lo.max(t0.min(t1)), hi.min(t0.max(t1)));
        }
    }
    let (before, after) = ((-lo).max(0.0), (hi - length).max(0.0));
    if before + after < 0.1 * (hi - lo) {
        return true;
    }
    let raw = centreline.as_raw();
    let on = |t: f64| {
        let r = 1 + (t.min(length - t).abs() / 100.0) as i64;
        let (x, y) = ((a.x + dx * t).round() as i64, (a.y + dy * t).round() as i64);
        (y - r..=y + r).filter(|v| (0..h).contains(v)).any(|v| {
            let (x0, x1) = ((x - r).max(0), (x + r).min(w - 1));
            x0 <= x1 && raw[(v * w + x0) as usize..=(v * w + x1) as usize].iter().any(|&p| p != 0)
        })
    };
    // Sampled every pixel beyond the piece's ends; stopped once the share is reached or out of
    // reach.
    let (n_before, n_after) = (before.floor() as usize, after.floor() as usize);
    let n = n_before + n_after;
    let needed = (cover * n as f64).ceil() as usize;
    let (mut covered, mut missed) = (0usize, 0usize);
    for t in (1..=n_before).map(|i| -(i as f64)).chain((1..=n_after).map(|i| length + i as f64)) {
        if on(t) {
            covered += 1;
        } else {
            missed += 1;
        }
        if covered >= needed {
            return true;
        }
        if missed > n - needed {
            return false;
        }
    }
    covered >= needed
}

/// [`is_wire`]: the share of a wire's piece that must lie near its chord.
pub const WIRE_STRAIGHT_SHARE: f64 = 0.8;

/// Whether `points` (a branch's centreline in `photo`, `width_px` wide) lies along a step edge
/// rather than a ridge for more than `max_edge_share` of its cross-sections (the luminance at the
/// centre and `max(width_px, 2)` px out on either side, every 2 px along the path); a section is
/// edge-like when the two sides differ more than the centre differs from their mean.
pub fn is_edge(points: &[Point], photo: &RgbImage, width_px: f64, options: &EvidenceOptions) -> bool {
    if points.len() < 2 || options.max_edge_share >= 1.0 {
        return false;
    }
    edge_share(points, photo, width_px).is_some_and(|share| share > options.max_edge_share)
}

/// The share of the cross-sections of `points` (every 2 px, as [`is_edge`] reads them) that lie on
/// a step edge; `None` when there are none.
fn edge_share(points: &[Point], photo: &RgbImage, width_px: f64) -> Option<f64> {
    let sections = cross_sections(points, photo, width_px);
    let edge = sections.iter().filter(|&&section| is_edge_section(section)).count();
    (!sections.is_empty()).then(|| edge as f64 / sections.len() as f64)
}

/// Where a path that [`is_edge`] drops is a ridge: the pixels `start..end` of it (`pixels`, from
/// its base, `width_px` wide in the analysed `photo`) over which ridge cross-sections most
/// outweigh edge-like ones (each ridge section counts `max_edge_share`, each edge-like one
/// `1 − max_edge_share`, so the stretch is at most `max_edge_share` edge-like and what lies on
/// either side of it at least as much; a stretch ending one pixel short of the path's end runs to
/// it). `None` when that stretch is shorter than `min_px`, the path is not an
/// edge by these sections, it has fewer than 8 pixels, or `max_edge_share` is 1 or more. A shoot
/// that runs into a leaf and round its outline, a root that ends along a case's edge, a twig whose
/// base and tip both lie in the outlines of the leaves at them: the stretch is wood, and dropped
/// as a whole it goes with the outlines. The cross-sections are [`is_edge`]'s, read at every
/// second pixel, each across the chord of the pixels 3 before and 3 after it. When several
/// stretches score the same, the one nearest the base, and the longest of those that start
/// there: a base as edge-like as it is ridge-like stays with the wood, so that a path whose
/// ridge starts at its base is cut where the prefix rule of 2026-12-22 (`ridge_prefix`) cut it.
pub fn ridge_run(
    pixels: &[[u32; 2]],
    photo: &RgbImage,
    width_px: f64,
    min_px: f64,
    options: &EvidenceOptions,
) -> Option<(usize, usize)> {
    let m = options.max_edge_share;
    if m >= 1.0 || pixels.len() < 8 {
        return None;
    }
    let side = width_px.max(2.0);
    let at = |i: usize| Point::new(f64::from(pixels[i][0]), f64::from(pixels[i][1]));
    const HALF: usize = 3;
    // Each section's pixel and whether it is edge-like.
    let sections: Vec<(usize, bool)> = (0..pixels.len())
        .step_by(2)
        .filter_map(|i| {
            let (a, b) = (at(i.saturating_sub(HALF)), at((i + HALF).min(pixels.len() - 1)));
            let length = a.distance(b);
            (length >= 1e-9).then(|| {
                let normal = (-(b.y - a.y) / length, (b.x - a.x) / length);
                (i, is_edge_section(cross_section(photo, at(i), normal, side)))
            })
        })
        .collect();
    let edges = sections.iter().filter(|s| s.1).count();
    if sections.is_empty() || edges as f64 <= m * sections.len() as f64 {
        return None;
    }
    let (start, mut end) = best_stretch(&sections, m)?;
    // The last section of a path of an even number of pixels is one short of its end.
    if end + 1 >= pixels.len() {
        end = pixels.len();
    }
    (end > start + 1 && path_length(&pixels[start..end]) >= min_px).then_some((start, end))
}

/// The pixels `start..end` spanned by the consecutive `sections` (each a pixel index and whether
/// it is edge-like) whose scores, `m` a ridge section and `m − 1` an edge-like one, have the
/// largest sum (Kadane's algorithm), `end` one past the last section's pixel; `None` when no
/// sum is above 0. Of stretches with the same sum the first, as long as it can be towards the
/// first section: a stretch restarts only after a part that sums below 0.
fn best_stretch(sections: &[(usize, bool)], m: f64) -> Option<(usize, usize)> {
    // `run`: the sum of the stretch that ends at the section read last, with its first pixel.
    let (mut run, mut run_start) = (0.0f64, sections.first()?.0);
    let mut best: Option<(f64, (usize, usize))> = None;
    for &(i, edge) in sections {
        if run < 0.0 {
            (run, run_start) = (0.0, i);
        }
        run += if edge { m - 1.0 } else { m };
        if run > best.map_or(0.0, |b| b.0) {
            best = Some((run, (run_start, i + 1)));
        }
    }
    best.map(|b| b.1)
}

/// [`cut_step_edges`] leaves this many pixels of a cut edge at each of its ends: the fork it left
/// stays a fork. Cut whole, a leaf's outline leaving a stem where a side branch does makes the
/// stem and the side branch one path through a point of two neighbours.
pub const CUT_STUB_PX: usize = 2;

/// `centreline` without the inner pixels (all but [`CUT_STUB_PX`] at each end) of the edges of
/// its `graph` that lie on a step edge (more than `cut_edge_share` of their cross-sections, as
/// [`is_edge`] judges; edges shorter than `min_branch_px` are not judged), `width` being the local
/// width at each pixel of the `stride`-wide analysed image `photo`; `None` when none is. A pot's
/// rim and sides, a table's edge and a leaf's outline meet a plant's centreline at junctions: left
/// in, they are walked as the stem's continuation (the stem's base is a junction with the rim, not
/// a tip) and the whole path goes as an edge, the stem with it. Cut out first, the stem starts at
/// the rim. An edge whose removal would part two pieces that both hold wood (an edge of branch
/// length that is not on a step edge) stays: a leaf's outline at a fork may be all that joins a
/// stem to its side branch.
pub fn cut_step_edges(
    centreline: &Mask,
    graph: &SkeletonGraph,
    photo: &RgbImage,
    width: &[f32],
    stride: usize,
    options: &EvidenceOptions,
) -> Option<Mask> {
    if options.cut_edge_share >= 1.0 {
        return None;
    }
    let long: Vec<bool> = graph.edges.iter().map(|e| path_length(&e.pixels) >= options.min_branch_px).collect();
    let inner = |k: usize| {
        let p = &graph.edges[k].pixels;
        &p[1..p.len().saturating_sub(1).max(1)]
    };
    let step: Vec<bool> = (0..graph.edges.len())
        .map(|k| {
            let (inner, polyline) = (inner(k), simplify::polyline(inner(k)));
            long[k]
                && polyline.len() >= 2
                && edge_share(&polyline, photo, hierarchy::mean_width(inner, width, stride))
                    .is_some_and(|share| share > options.cut_edge_share)
        })
        .collect();
    if !step.contains(&true) {
        return None;
    }
    let mut adjacent: Vec<Vec<usize>> = vec![Vec::new(); graph.nodes.len()];
    for (k, e) in graph.edges.iter().enumerate() {
        adjacent[e.from].push(k);
        adjacent[e.to].push(k);
    }
    // Over the edges reached from `node` without `edge` and those cut: whether one of them is
    // wood (of branch length, not a step edge), and whether `other` is among their ends.
    let reach = |node: usize, edge: usize, other: usize, cut: &[bool]| -> (bool, bool) {
        let mut seen = vec![false; graph.nodes.len()];
        let (mut stack, mut wood, mut found) = (vec![node], false, node == other);
        seen[node] = true;
        while let Some(n) = stack.pop() {
            for &k in adjacent[n].iter().filter(|&&k| k != edge && !cut[k]) {
                let e = &graph.edges[k];
                let m = if e.from == n { e.to } else { e.from };
                wood |= long[k] && !step[k];
                if !seen[m] {
                    seen[m] = true;
                    found |= m == other;
                    stack.push(m);
                }
            }
        }
        (wood, found)
    };
    let mut cut = vec![false; graph.edges.len()];
    let mut centre = centreline.clone();
    for k in (0..graph.edges.len()).filter(|&k| step[k]) {
        let e = &graph.edges[k];
        let (near_wood, joined) = reach(e.from, k, e.to, &cut);
        if !joined && near_wood && reach(e.to, k, e.from, &cut).0 {
            continue;
        }
        cut[k] = true;
        let inner = inner(k);
        let stub = CUT_STUB_PX.min(inner.len() / 2);
        for p in &inner[stub..inner.len() - stub] {
            centre.put_pixel(p[0], p[1], Luma([0]));
        }
    }
    Some(centre)
}

/// Whether `points` (a branch's centreline in `photo`, `width_px` wide) is brighter than both of
/// its sides on more than half of its cross-sections (as [`is_edge`]): a pale ridge.
pub fn is_pale_ridge(points: &[Point], photo: &RgbImage, width_px: f64) -> bool {
    let sections = cross_sections(points, photo, width_px);
    let pale = sections.iter().filter(|&&[l, c, r]| c > l.max(r)).count();
    pale * 2 > sections.len()
}

/// The luminance `[left, centre, right]` across the polyline `points` every 2 px: at the centre and
/// on either side `max(width_px, 2)` px out (each side the mean of that sample and one a pixel
/// further).
fn cross_sections(points: &[Point], photo: &RgbImage, width_px: f64) -> Vec<[f64; 3]> {
    let side = width_px.max(2.0);
    let mut out = Vec::new();
    for seg in points.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let length = a.distance(b);
        if length < 1e-9 {
            continue;
        }
        let normal = (-(b.y - a.y) / length, (b.x - a.x) / length);
        let n = (length / 2.0).ceil() as usize;
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            let centre = Point::new(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t);
            out.push(cross_section(photo, centre, normal, side));
        }
    }
    out
}

/// The luminance `[left, centre, right]` across `centre` along the unit `normal`: at the centre
/// and `side` px out on either side (each side the mean of that sample and one a pixel further).
fn cross_section(photo: &RgbImage, centre: Point, (nx, ny): (f64, f64), side: f64) -> [f64; 3] {
    let (w, h) = (f64::from(photo.width()) - 1.0, f64::from(photo.height()) - 1.0);
    let luma =
        |x: f64, y: f64| gray::luma(photo.get_pixel(x.round().clamp(0.0, w) as u32, y.round().clamp(0.0, h) as u32).0);
    let (x, y) = (centre.x, centre.y);
    let at = |sign: f64| {
        (luma(x + sign * nx * side, y + sign * ny * side)
            + luma(x + sign * nx * (side + 1.0), y + sign * ny * (side + 1.0)))
            / 2.0
    };
    [at(-1.0), luma(x, y), at(1.0)]
}

/// Whether a cross-section lies on a step edge: its two sides differ more than its centre differs
/// from their mean.
fn is_edge_section([l, c, r]: [f64; 3]) -> bool {
    (l - r).abs() > (c - (l + r) / 2.0).abs()
}

/// The share of `samples` whose pixel in `photo` is plant-coloured.
fn plant_share(samples: &[Point], photo: &RgbImage) -> f64 {
    let (w, h) = (f64::from(photo.width()) - 1.0, f64::from(photo.height()) - 1.0);
    let plant = samples
        .iter()
        .filter(|p| {
            let (x, y) = (p.x.round().clamp(0.0, w) as u32, p.y.round().clamp(0.0, h) as u32);
            is_plant_coloured(photo.get_pixel(x, y).0)
        })
        .count();
    plant as f64 / samples.len().max(1) as f64
}

/// Points every `step_px` along the polyline.
fn sample(points: &[Point], step_px: f64) -> Vec<Point> {
    let mut out = vec![points[0]];
    for w in points.windows(2) {
        let d = w[0].distance(w[1]);
        let n = (d / step_px).ceil().max(1.0) as usize;
        for k in 1..=n {
            let t = k as f64 / n as f64;
            out.push(Point::new(w[0].x + (w[1].x - w[0].x) * t, w[0].y + (w[1].y - w[0].y) * t));
        }
    }
    out
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::pipeline::skeleton::hierarchy::tests::centreline_of;

    const OPTIONS: EvidenceOptions = EvidenceOptions {
        straight_share: 0.02,
        man_made_px: 100.0,
        min_plant_share: 0.5,
        border_px: 3.0,
        min_branch_px: 8.0,
        min_aspect: 0.0,
        leaf_width_px: f64::INFINITY,
        leaf_aspect: 10.0,
        min_tree_px: 20.0,
        max_edge_share: 0.5,
        cut_edge_share: 0.85,
        lone_pole_px: 100.0,
        ridge_prefix_px: 15.0,
        wire_width_px: 3.0,
        wire_cover: 0.45,
        ground_tilt_deg: 30.0,
    };

    /// Pixels from `a` to `b`, one a step along the longer axis.
    fn segment(a: [i32; 2], b: [i32; 2]) -> Vec<[u32; 2]> {
        let n = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).max(1);
        (0..=n)
            .map(|i| {
                let at =
                    |u: i32, v: i32| (f64::from(u) + f64::from(v - u) * f64::from(i) / f64::from(n)).round() as u32;
                [at(a[0], b[0]), at(a[1], b[1])]
            })
            .collect()
    }

    #[test]
    fn a_level_line_under_a_rising_stem_is_the_ground_a_rising_or_one_sided_or_steep_one_is_not() {
        // A stem rising from (100, 150) to (100, 40), 4 px wide; lines through or near its foot.
        let stem = segment([100, 150], [100, 40]);
        let ground = |a: [i32; 2], b: [i32; 2]| is_ground_line(&segment(a, b), &stem, 4.0, 12, &OPTIONS);
        assert!(ground([40, 151], [160, 151]), "a pot's rim under the foot");
        assert!(ground([40, 160], [160, 144]), "tilted 8 degrees");
        let rim: Vec<[u32; 2]> =
            [segment([40, 170], [60, 152]), segment([61, 151], [139, 151]), segment([140, 152], [160, 170])].concat();
        assert!(is_ground_line(&rim, &stem, 4.0, 12, &OPTIONS), "a flat arc whose ends go down the pot's sides");
        assert!(!ground([40, 157], [160, 157]), "7 px below the foot: not under it");
        assert!(!ground([100, 151], [200, 151]), "leaving the foot to one side: a low branch");
        assert!(!ground([85, 151], [200, 151]), "an eighth of it on one side");
        assert!(!ground([40, 210], [160, 90]), "steeper than 30 degrees");
        let v: Vec<[u32; 2]> = [segment([40, 110], [100, 151]), segment([101, 150], [160, 110])].concat();
        assert!(!is_ground_line(&v, &stem, 4.0, 12, &OPTIONS), "two scaffolds rising from the foot");
        let bowl = |up: i32| {
            [segment([20, 151 - up], [90, 151]), segment([91, 151], [110, 151]), segment([111, 151], [180, 151 - up])]
                .concat()
        };
        assert!(!is_ground_line(&bowl(60), &stem, 4.0, 12, &OPTIONS), "level at the foot, its ends 37 degrees up");
        assert!(is_ground_line(&bowl(25), &stem, 4.0, 12, &OPTIONS), "a rim's front arc, its ends 17 degrees up");
        let root = segment([100, 150], [100, 260]);
        assert!(!is_ground_line(&segment([40, 151], [160, 151]), &root, 4.0, 12, &OPTIONS), "a root grows down");
        let off = EvidenceOptions { ground_tilt_deg: -1.0, ..OPTIONS };
        assert!(!is_ground_line(&segment([40, 151], [160, 151]), &stem, 4.0, 12, &off));
    }

    #[test]
    fn a_straight_path_from_the_border_is_a_lone_pole_a_bent_or_inner_or_short_one_is_not() {
        let photo = RgbImage::from_pixel(200, 320, image::Rgb([110, 80, 50]));
        // From the top border down, bending along the floor at its lower end (a door frame's edge).
        let frame = [Point::new(40.0, 0.0), Point::new(41.0, 270.0), Point::new(44.0, 280.0), Point::new(60.0, 281.0)];
        assert!(is_lone_pole(&frame, &photo, &OPTIONS));
        let off = EvidenceOptions { lone_pole_px: f64::INFINITY, ..OPTIONS };
        assert!(!is_lone_pole(&frame, &photo, &off));
        let inner = [Point::new(40.0, 30.0), Point::new(41.0, 200.0)];
        assert!(!is_lone_pole(&inner, &photo, &OPTIONS), "no end at the border");
        let short = [Point::new(40.0, 0.0), Point::new(41.0, 90.0)];
        assert!(!is_lone_pole(&short, &photo, &OPTIONS), "shorter than lone_pole_px");
        // 96 px in eight segments of 12 px (sampled at 1 px, each rounds up: the length is summed).
        let pieces: Vec<Point> = (0..=8).map(|k| Point::new(40.0, 12.0 * f64::from(k))).collect();
        assert!(!is_lone_pole(&pieces, &photo, &OPTIONS), "96 px is shorter than 100");
        let bent: Vec<Point> = (0..=20)
            .map(|k| {
                let t = f64::from(k) / 20.0;
                Point::new(40.0 + 30.0 * (t * std::f64::consts::PI).sin(), 200.0 * t)
            })
            .collect();
        assert!(!is_lone_pole(&bent, &photo, &OPTIONS), "a bent branch entering the photo");
    }

    #[test]
    fn a_wire_across_the_photo_and_a_grey_pole_are_man_made_a_bent_grey_root_is_not() {
        let grey = RgbImage::from_pixel(200, 160, image::Rgb([128, 128, 128]));
        let wire = [Point::new(0.0, 40.0), Point::new(199.0, 44.0)];
        assert!(is_man_made(&wire, &grey, 3.0, false, &OPTIONS));
        let pole = [Point::new(100.0, 20.0), Point::new(101.0, 150.0)];
        assert!(is_man_made(&pole, &grey, 3.0, false, &OPTIONS));
        let bent = [Point::new(100.0, 20.0), Point::new(120.0, 80.0), Point::new(101.0, 150.0)];
        assert!(!is_man_made(&bent, &grey, 3.0, false, &OPTIONS));
        let rail = [Point::new(60.0, 10.0), Point::new(60.0, 130.0), Point::new(90.0, 140.0)];
        assert!(is_man_made(&rail, &grey, 3.0, false, &OPTIONS), "a rail bending into the floor");
        // The same shape with branches growing from it is a stem whose straight stretch is thin
        // enough to take its background's colour; straight over its whole length it would not be.
        assert!(!is_man_made(&rail, &grey, 3.0, true, &OPTIONS), "a bent stem that branches grow from");
        let from_the_ground = [Point::new(100.0, 20.0), Point::new(101.0, 159.0)];
        assert!(is_man_made(&from_the_ground, &grey, 3.0, true, &OPTIONS), "a straight grey pole, branches or not");
        assert!(
            !is_man_made(&pole, &grey, 3.0, true, &OPTIONS),
            "an upright grey stem inside the photo, with branches"
        );
        let shelf = [Point::new(40.0, 80.0), Point::new(170.0, 81.0)];
        assert!(is_man_made(&shelf, &grey, 3.0, true, &OPTIONS), "a grey shelf inside the photo, branches or not");
        let short = [Point::new(100.0, 20.0), Point::new(100.0, 80.0)];
        assert!(!is_man_made(&short, &grey, 3.0, false, &OPTIONS));
        let frame =
            [Point::new(10.0, 158.0), Point::new(100.0, 157.0), Point::new(190.0, 159.0), Point::new(197.0, 120.0)];
        assert!(is_man_made(&frame, &grey, 3.0, false, &OPTIONS), "along the bottom edge, bent at the corner");
    }

    #[test]
    fn a_long_straight_brown_stem_stays() {
        let bark = RgbImage::from_pixel(200, 160, image::Rgb([110, 80, 40]));
        let stem = [Point::new(100.0, 20.0), Point::new(101.0, 150.0)];
        assert!(!is_man_made(&stem, &bark, 3.0, false, &OPTIONS));
    }

    #[test]
    fn a_long_straight_white_root_on_grey_paper_stays_a_grey_pole_on_a_pale_wall_does_not() {
        // A 5-px white root at x = 100 on grey paper; a 5-px grey pole at x = 100 on a pale wall.
        let stripe = |on: [u8; 3], off: [u8; 3]| {
            RgbImage::from_fn(200, 160, move |x, _| image::Rgb(if (98..=102).contains(&x) { on } else { off }))
        };
        let (paper, wall) = (stripe([235, 230, 215], [120, 120, 120]), stripe([120, 120, 120], [225, 225, 220]));
        let straight = [Point::new(100.0, 20.0), Point::new(100.0, 150.0)];
        assert!(is_pale_ridge(&straight, &paper, 5.0));
        assert!(!is_man_made(&straight, &paper, 5.0, false, &OPTIONS));
        assert!(!is_pale_ridge(&straight, &wall, 5.0));
        assert!(is_man_made(&straight, &wall, 5.0, false, &OPTIONS));
        let across = [Point::new(0.0, 40.0), Point::new(199.0, 44.0)];
        assert!(is_man_made(&across, &paper, 5.0, false, &OPTIONS), "border to border stays man-made, pale or not");
        let from_top = [Point::new(100.0, 0.0), Point::new(100.0, 150.0)];
        assert!(is_pale_ridge(&from_top, &paper, 5.0));
        assert!(is_man_made(&from_top, &paper, 5.0, false, &OPTIONS), "a pale stripe entering from the border");
    }

    #[test]
    fn a_pot_s_rim_is_cut_from_the_stem_a_leaf_s_outline_between_stem_and_branch_is_not() {
        let wall = image::Rgb([220, 220, 215]);
        let dark = image::Rgb([60, 50, 40]);
        let width = vec![1.0f32; 100 * 100];
        // A 3-px stem at x = 50 down to a pot whose top (y = 60) is a step edge; the centreline
        // runs up the stem and along the rim both ways (a T).
        let photo =
            RgbImage::from_fn(100, 100, |x, y| if y >= 61 || (49..=51).contains(&x) && y < 60 { dark } else { wall });
        let t = centreline_of(100, 100, &[[[50, 10], [50, 60]], [[20, 60], [80, 60]]]);
        let graph = super::super::graph::build_graph(&t);
        let cut = cut_step_edges(&t, &graph, &photo, &width, 100, &OPTIONS).expect("the rim is cut");
        assert!(cut.get_pixel(50, 30)[0] != 0, "the stem stays");
        assert!(cut.get_pixel(30, 60)[0] == 0 && cut.get_pixel(70, 60)[0] == 0, "both arms of the rim go");
        let off = EvidenceOptions { cut_edge_share: 1.0, ..OPTIONS };
        assert!(cut_step_edges(&t, &graph, &photo, &width, 100, &off).is_none());
        // Two upright stems at x = 30 and 70 joined at y = 50 along the top of a dark leaf (a step
        // edge): cut, the two would part, each holding wood; it stays.
        let photo = RgbImage::from_fn(100, 100, |x, y| {
            let stem = (29..=31).contains(&x) || (69..=71).contains(&x);
            if stem || (33..=67).contains(&x) && (51..=60).contains(&y) { dark } else { wall }
        });
        let h = centreline_of(100, 100, &[[[30, 10], [30, 90]], [[70, 10], [70, 90]], [[31, 50], [69, 50]]]);
        let graph = super::super::graph::build_graph(&h);
        let kept = cut_step_edges(&h, &graph, &photo, &width, 100, &OPTIONS).unwrap_or_else(|| h.clone());
        assert_eq!(kept, h, "nothing is cut");
    }

    #[test]
    fn a_straight_thin_path_on_a_line_across_the_photo_is_a_wire_a_twig_is_not() {
        // A 200 × 160 centreline: a wire at y = 60 across the photo, cut at x = 97..=103 where a
        // trunk (x = 100) crosses it; a straight twig from the trunk at y = 120 to x = 160.
        let centreline = centreline_of(
            200,
            160,
            &[[[0, 60], [96, 60]], [[104, 60], [199, 60]], [[100, 0], [100, 159]], [[101, 120], [160, 120]]],
        );
        let piece = [Point::new(104.0, 60.0), Point::new(199.0, 60.0)];
        assert!(is_wire(&piece, &centreline, 1.5, &OPTIONS));
        // The same piece with a detour where a twig crossed it: still a wire.
        let bent = [
            Point::new(104.0, 60.0),
            Point::new(140.0, 60.0),
            Point::new(146.0, 55.0),
            Point::new(152.0, 60.0),
            Point::new(199.0, 60.0),
        ];
        assert!(is_wire(&bent, &centreline, 1.5, &OPTIONS));
        let twig = [Point::new(101.0, 120.0), Point::new(160.0, 120.0)];
        assert!(!is_wire(&twig, &centreline, 1.5, &OPTIONS), "a twig's line is not drawn across the photo");
        assert!(!is_wire(&piece, &centreline, 4.0, &OPTIONS), "wider than a wire");
        let curved = [Point::new(104.0, 60.0), Point::new(150.0, 70.0), Point::new(199.0, 60.0)];
        assert!(!is_wire(&curved, &centreline, 1.5, &OPTIONS));
        assert!(!is_wire(&piece, &centreline, 1.5, &EvidenceOptions { wire_cover: 2.0, ..OPTIONS }));
    }

    /// A light wall (200 × 160) with a 3-px dark shoot at x = 99..=101 from y = 140 up to y = 100,
    /// where it meets a dark leaf (x < 100, y < 100) and its centreline runs on up the leaf's edge to
    /// y = 50 (shorter than `man_made_px`: not a straight pole).
    pub(in crate::pipeline::skeleton) fn shoot_into_a_leaf() -> (RgbImage, Vec<[u32; 2]>) {
        let photo = RgbImage::from_fn(200, 160, |x, y| {
            let dark = (y < 100 && x < 100) || (y >= 100 && (99..=101).contains(&x));
            if dark { image::Rgb([40, 60, 30]) } else { image::Rgb([220, 220, 215]) }
        });
        (photo, (50..=140).rev().map(|y| [100, y]).collect())
    }

    /// A light wall (200 × 220) with a 3-px dark twig at x = 99..=101 from y = 150 up to y = 120,
    /// a dark leaf below it (x < 100, y > 150) and one above (x > 100, y < 120); its centreline
    /// runs from y = 175 up the lower leaf's edge, the twig and the upper leaf's edge to y = 90
    /// (shorter than `man_made_px`: not a straight pole).
    pub(in crate::pipeline::skeleton) fn twig_between_two_leaves() -> (RgbImage, Vec<[u32; 2]>) {
        let photo = RgbImage::from_fn(200, 220, |x, y| {
            let dark =
                (y > 150 && x < 100) || (y < 120 && x > 100) || ((120..=150).contains(&y) && (99..=101).contains(&x));
            if dark { image::Rgb([40, 60, 30]) } else { image::Rgb([220, 220, 215]) }
        });
        (photo, (90..=175).rev().map(|y| [100, y]).collect())
    }

    #[test]
    fn a_twig_whose_ends_lie_along_leaf_edges_is_a_ridge_between_them() {
        let (photo, pixels) = twig_between_two_leaves();
        let points: Vec<Point> = pixels.iter().map(|p| Point::new(f64::from(p[0]), f64::from(p[1]))).collect();
        assert!(is_edge(&points, &photo, 3.0, &OPTIONS), "judged whole, the twig goes with the outlines");
        let (start, end) = ridge_run(&pixels, &photo, 3.0, 15.0, &OPTIONS).expect("a ridge between the leaves");
        // The twig is pixels 25..=55 (y 150..=120); the sections read 3 px out on either side.
        let (from, to) = (pixels[start][1], pixels[end - 1][1]);
        assert!((146..=154).contains(&from) && (116..=124).contains(&to), "the stretch y = {from}..{to}");
        assert!(!is_edge(&points[start..end], &photo, 3.0, &OPTIONS));
        assert!(is_edge(&points[..start], &photo, 3.0, &OPTIONS) && is_edge(&points[end..], &photo, 3.0, &OPTIONS));
    }

    #[test]
    fn the_best_stretch_keeps_a_base_as_edge_like_as_ridge_like() {
        let sections = |pattern: &str| pattern.bytes().enumerate().map(|(k, c)| (2 * k, c == b'E')).collect::<Vec<_>>();
        // R E R R R, then an outline: the base's E is offset by the R before it (sum 0 there).
        assert_eq!(best_stretch(&sections("RERRREEEEEE"), 0.5), Some((0, 9)));
        assert_eq!(best_stretch(&sections("RERERERREEEEEEEE"), 0.5), Some((0, 15)));
        // An outline first: the stretch starts after it, and ends before the next one.
        assert_eq!(best_stretch(&sections("EEERRRREEEE"), 0.5), Some((6, 13)));
        // Two stretches of the same sum: the first.
        assert_eq!(best_stretch(&sections("RRREEEEERRR"), 0.5), Some((0, 5)));
        assert_eq!(best_stretch(&sections("EEEE"), 0.5), None);
        assert_eq!(best_stretch(&[], 0.5), None);
    }

    #[test]
    fn a_shoot_that_runs_on_along_a_leaf_s_edge_is_a_ridge_up_to_the_leaf() {
        let (photo, pixels) = shoot_into_a_leaf();
        let points: Vec<Point> = pixels.iter().map(|p| Point::new(f64::from(p[0]), f64::from(p[1]))).collect();
        assert!(is_edge(&points, &photo, 3.0, &OPTIONS), "judged whole, the shoot goes with the outline");
        let (start, end) = ridge_run(&pixels, &photo, 3.0, 15.0, &OPTIONS).expect("a ridge before the leaf");
        assert_eq!(start, 0, "the shoot starts at the path's base");
        // The shoot is pixels 0..=40 (y 140..=100); the sections read 3 px out on either side.
        let y = pixels[end - 1][1];
        assert!((96..=104).contains(&y), "cut at y = {y}");
        assert!(is_edge(&points[end..], &photo, 3.0, &OPTIONS) && !is_edge(&points[..end], &photo, 3.0, &OPTIONS));
        // Too short a stretch, a path that is a ridge all along, and the rule off: no cut.
        assert_eq!(ridge_run(&pixels, &photo, 3.0, 60.0, &OPTIONS), None);
        assert_eq!(ridge_run(&pixels[..60], &photo, 3.0, 15.0, &OPTIONS), None);
        assert_eq!(ridge_run(&pixels, &photo, 3.0, 15.0, &EvidenceOptions { max_edge_share: 1.0, ..OPTIONS }), None);
    }

    #[test]
    fn a_path_along_a_step_edge_is_an_edge_a_ridge_is_not() {
        // A dark rail (x < 60) against a white wall; a bright 5-px root at x = 140 on grey paper.
        let photo = RgbImage::from_fn(200, 160, |x, _| {
            if x < 60 {
                image::Rgb([30, 30, 30])
            } else if (138..=142).contains(&x) {
                image::Rgb([230, 225, 210])
            } else if x >= 100 {
                image::Rgb([120, 120, 120])
            } else {
                image::Rgb([240, 240, 240])
            }
        });
        let along_edge = [Point::new(60.0, 10.0), Point::new(60.0, 150.0)];
        assert!(is_edge(&along_edge, &photo, 3.0, &OPTIONS));
        let root = [Point::new(140.0, 10.0), Point::new(140.0, 150.0)];
        assert!(!is_edge(&root, &photo, 5.0, &OPTIONS));
        assert!(!is_edge(&along_edge, &photo, 3.0, &EvidenceOptions { max_edge_share: 1.0, ..OPTIONS }));
    }
}
