//! Branches from the graph: a base per connected piece, then at each junction the path goes on
//! along the most collinear edge of similar width, and the other edges start branches whose parent
//! it is (DESIGN.md §5.4, step 4; the rule of PlantCV's `segment_sort` and of root tracing tools
//! such as RhizoVision Explorer: Seethepalli et al., Plant Phenomics 2021,
//! doi:10.34133/2021/9834256). Two side edges that leave a branch on opposite sides, close
//! together and in one line, are one branch crossing it (roots over roots, a twig over a twig):
//! on the real roots' `train/` split that took the mean |count error| from 4.98 to 4.29.
//!
//! The base of a piece: a trial walk from each tip; among the longest (at least 0.6 of the
//! longest) the one from the widest tip. A stem's foot is often not a tip (it meets a pot's rim,
//! the soil line, a seed) and a leaf blade at a twig's tip is wider than the stem, so that walk
//! may run from a twig's tip down the stem into its foot. It is then walked back from the junction
//! it ended at, and that junction is the base when the side branches met point ahead more on the
//! way back (`Walk::ahead`): branches leave their parent at acute angles pointing away from its
//! base, whichever way the plant grows (up for shoots, down for roots). The other edges at such a
//! base grow from the piece's first branch; two of them in one line on either side of it are one
//! path crossing its foot (a pot's rim, the soil line), paired as along a branch. On the scene
//! families' tuning seeds (12 scenes each, with the widths below) the share of matched branches
//! whose order is the true one went from 0.505 / 0.410 / 0.474 / 0.579 to 0.553 / 0.450 / 0.484 /
//! 0.605 (potted 0.566 → 0.775 on seed 1); README, Accuracy: *Where a plant starts*.
//!
//! Widths at a junction (the continuation's width term, the crossings') are read where the
//! directions are, beyond the junction: at the junction itself the distance to the background is
//! the junction's own, and a fork crowded by leaves reads wide there.

use std::collections::VecDeque;

use super::graph::{NodeKind, SkeletonGraph, path_length};

/// Tunables of [`assemble_branches`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HierarchyOptions {
    /// At a junction a branch goes on along an edge only if it turns by at most this (degrees).
    pub max_turn_deg: f64,
    /// Degrees of turn one unit of `|ln(width ratio)|` counts as, when choosing the continuation.
    pub width_weight_deg: f64,
    /// Pixels over which a path's direction at its ends is measured where it is not asked at a
    /// junction (crossings' reach, corners, the base's width).
    pub tangent_px: usize,
    /// Pixels over which the direction of a path (arriving) and of an edge (leaving) is measured
    /// at a junction, to choose the continuation and pair crossings …
    pub direction_px: usize,
    /// … starting this many of its widths from the junction (a path too short for both is
    /// measured whole): a thinned centreline bends towards a fork over about its width. Chosen
    /// on the scene families' tuning seeds and the real roots' `train/`; on tuning seed 1's
    /// potted plants, found branches lying on a true branch another already matched (mostly a
    /// stem cut at a fork) went from 43 to 28 with 2 widths over 12 px (0 over 6 px before).
    pub direction_skip_widths: f64,
    /// Two side edges met along a branch within this many of its widths of each other (at least
    /// `tangent_px`), on opposite sides of it, of similar width and turning by at most
    /// [`crossing_turn_deg`](Self::crossing_turn_deg) from one to the other, are one branch that
    /// crosses it, not two that fork from it.
    pub crossing_widths: f64,
    /// See [`crossing_widths`](Self::crossing_widths), degrees.
    pub crossing_turn_deg: f64,
    /// A junction more than this many pixels across is not a fork but a blob, a mesh or a net (its
    /// thinned centreline one cluster of many edges): walks end at it, as at the photo's border,
    /// and what lies beyond it is a piece of its own. On the real roots and the fixtures (every
    /// polarity) junctions are at most 31 px across at 512 px; a 5-px grid's is the whole grid.
    pub max_junction_px: f64,
    /// A path that turns by more than this (degrees) between the `2 · tangent_px` pixels before a
    /// point and those after it is two branches meeting there ([`split_at_corners`]): a branch
    /// bends, it does not fold back on itself; 180 splits none.
    pub max_bend_deg: f64,
}

/// Where a branch starts: one edge from a junction, or two edges that cross another branch and
/// are one path through it (`between`: the crossed branch's pixels from the first to the second).
#[derive(Debug, Clone)]
enum Seed {
    Edge((usize, bool)),
    Through { first: (usize, bool), second: (usize, bool), between: Vec<[u32; 2]> },
}

/// A side edge met by [`Walker::walk`]: the edge, where along the path it leaves, its direction
/// and width, and the path's heading there.
struct Side {
    edge: (usize, bool),
    at: usize,
    direction: (f64, f64),
    width: f64,
    heading: (f64, f64),
}

/// An edge's direction leaving a junction and its mean width there ([`Walker::head`]).
type Head = ((f64, f64), f64);

/// What [`Walker::walk`] found.
struct Walk {
    /// The path's pixels, from the start edge's first.
    path: Vec<[u32; 2]>,
    /// Where the branches met along it start (empty for a trial).
    seeds: Vec<Seed>,
    /// The last edge walked, and the end it was walked from.
    last: (usize, bool),
    /// How far the side edges met point the way the path goes: over every junction passed (and the
    /// one it ends at), the sum over its unwalked edges of the cosine between the path's heading
    /// and the edge's direction, each weighted by its length up to `direction_px` (short stubs
    /// count less). Side branches leave a stem at acute angles pointing away from its base
    /// (DESIGN.md §5.4), so walked from its base a plant scores high, walked from a tip it meets
    /// them head-on and scores low.
    ahead: f64,
}

/// `edge` (not walked) as a side edge of a path, leaving it at the path's pixel `at` where the path
/// runs along `heading`, with `edge`'s head (direction and width, [`Walker::head`]); claimed in
/// `used`. `None` when another walk met it as a side edge before.
fn claim_side(
    used: &mut impl Marks,
    edge: (usize, bool),
    (direction, width): Head,
    at: usize,
    heading: (f64, f64),
) -> Option<Side> {
    if used.is_claimed(edge.0) {
        return None;
    }
    used.claim(edge.0);
    Some(Side { edge, at, direction, width, heading })
}

/// How many times over its pixels a piece's trial walks (one from each tip, to choose the base)
/// may walk it in all.
pub const TRIAL_WALKS: usize = 16;

/// One branch as a pixel path of the analysed image, base first.
#[derive(Debug, Clone, PartialEq)]
pub struct TracedBranch {
    /// 8-connected pixels `[x, y]` from the base (or where it leaves its parent) to the tip.
    pub pixels: Vec<[u32; 2]>,
    /// 0 for the piece's stem, parent's + 1 otherwise.
    pub order: u32,
    /// Index (in the returned list) of the branch it grows from.
    pub parent: Option<usize>,
}

/// Mean of `width` (a `stride`-wide map) over `pixels`.
pub(super) fn mean_width(pixels: &[[u32; 2]], width: &[f32], stride: usize) -> f64 {
    let sum: f64 = pixels.iter().map(|p| f64::from(width[p[1] as usize * stride + p[0] as usize])).sum();
    sum / pixels.len().max(1) as f64
}

/// Which edges a walk may no longer take: the branches' own marks ([`BranchMarks`]), or a
/// trial's ([`TrialMarks`]).
trait Marks {
    fn is_used(&self, e: usize) -> bool;
    fn mark(&mut self, e: usize);
    /// Whether a walk already met edge `e` as a side edge (its seed is queued).
    fn is_claimed(&self, _e: usize) -> bool {
        false
    }
    fn claim(&mut self, _e: usize) {}
}

/// The edges walked by a branch, and those queued as another's side edge: an edge met again (at a
/// junction of many edges, where every walk that arrives meets all of them) is not queued again,
/// so the seeds stay as many as the edges and the crossings to pair as many as a junction's edges
/// once, not once per walk through it.
struct BranchMarks {
    used: Vec<bool>,
    claimed: Vec<bool>,
}

impl Marks for BranchMarks {
    fn is_used(&self, e: usize) -> bool {
        self.used[e]
    }
    fn mark(&mut self, e: usize) {
        self.used[e] = true;
    }
    fn is_claimed(&self, e: usize) -> bool {
        self.claimed[e]
    }
    fn claim(&mut self, e: usize) {
        self.claimed[e] = true;
    }
}

/// The marks of one trial walk, stamped with the trial's number so that a new trial starts clean
/// without clearing (or copying) a mark per edge of the graph: a piece with many tips (a mesh, a
/// net) costs its walks, not tips × edges.
struct TrialMarks<'a> {
    stamp: &'a mut [u32],
    now: u32,
}

impl Marks for TrialMarks<'_> {
    fn is_used(&self, e: usize) -> bool {
        self.stamp[e] == self.now
    }
    fn mark(&mut self, e: usize) {
        self.stamp[e] = self.now;
    }
}

/// Unit vector from `a` to `b` (zero when they are the same pixel).
fn direction(a: [u32; 2], b: [u32; 2]) -> (f64, f64) {
    let (dx, dy) = (f64::from(b[0]) - f64::from(a[0]), f64::from(b[1]) - f64::from(a[1]));
    let len = dx.hypot(dy);
    if len == 0.0 { (0.0, 0.0) } else { (dx / len, dy / len) }
}

struct Walker<'a> {
    graph: &'a SkeletonGraph,
    /// Edges at each node: (edge index, whether the node is the edge's `from`).
    at: Vec<Vec<(usize, bool)>>,
    width: &'a [f32],
    stride: usize,
    options: &'a HierarchyOptions,
    /// Nodes that end walks ([`HierarchyOptions::max_junction_px`]).
    barrier: Vec<bool>,
    /// Asked every [`STOP_CHECK_STEPS`] steps of a walk; `true` ends it (the analysis is cancelled).
    stop: &'a dyn Fn() -> bool,
}

/// Steps of a walk between two calls of the `stop` closure given to [`assemble_branches`].
pub const STOP_CHECK_STEPS: usize = 1024;

impl Walker<'_> {
    /// Edge `e`'s pixels starting at the end where `from_side` says.
    fn oriented(&self, e: usize, from_side: bool) -> impl Iterator<Item = [u32; 2]> + '_ {
        let p = &self.graph.edges[e].pixels;
        let (forward, backward) = if from_side { (Some(p.iter()), None) } else { (None, Some(p.iter().rev())) };
        forward.into_iter().flatten().chain(backward.into_iter().flatten()).copied()
    }

    /// Direction and mean width of edge `e` leaving the end where `from_side` says, both over its
    /// [`direction_span`](Self::direction_span) (found from the mean width of its first
    /// `tangent_px + 1` pixels): at the junction itself the distance to the background is the
    /// junction's, and a fork crowded by leaves or a leaf blade at a stem's apex reads wide there.
    fn head(&self, e: usize, from_side: bool) -> Head {
        let p = &self.graph.edges[e].pixels;
        let n = p.len().min(self.options.tangent_px + 1);
        let run = if from_side { &p[..n] } else { &p[p.len() - n..] };
        let (a, b) = self.direction_span(p.len(), mean_width(run, self.width, self.stride));
        let at = |i: usize| if from_side { p[i] } else { p[p.len() - 1 - i] };
        let span = if from_side { &p[a..=b] } else { &p[p.len() - 1 - b..=p.len() - 1 - a] };
        (direction(at(a), at(b)), mean_width(span, self.width, self.stride))
    }

    /// The span (indices from the junction's end) of a path of `len` pixels and width `w` over
    /// which its direction at a junction is measured: [`HierarchyOptions::direction_px`] pixels,
    /// [`HierarchyOptions::direction_skip_widths`] widths out; a path too short for both is
    /// measured whole.
    fn direction_span(&self, len: usize, w: f64) -> (usize, usize) {
        let o = self.options;
        let skip = (o.direction_skip_widths * w).round() as usize;
        if skip + o.direction_px >= len { (0, len - 1) } else { (skip, skip + o.direction_px) }
    }

    fn far_node(&self, e: usize, from_side: bool) -> usize {
        let edge = &self.graph.edges[e];
        if from_side { edge.to } else { edge.from }
    }

    /// Follows the most collinear continuation from node `start` along `(e, side)`, marking edges in
    /// `used`, until no edge continues it, [`stop`](Self::stop) says so, or (for a trial) its work
    /// (pixels walked and edges looked at) reaches `max_work`; returns the path, its last edge,
    /// how far its side edges point ahead ([`Walk::ahead`]) and, when `seeds` is asked for, where
    /// the edges met at its junctions that were not met before start branches.
    fn walk(&self, start_edge: (usize, bool), used: &mut impl Marks, seeds: bool, max_work: usize) -> Walk {
        let (mut e, mut side) = start_edge;
        let mut path: Vec<[u32; 2]> = self.oriented(e, side).collect();
        let mut side_edges = Vec::new();
        // The unwalked edges at the current junction with their heads ([`Self::head`]), read once
        // for the continuation and again for the side edges.
        let mut heads: Vec<((usize, bool), Head)> = Vec::new();
        let mut ahead = 0.0;
        used.mark(e);
        let k = self.options.tangent_px;
        let mut work = path.len();
        for step in 1.. {
            let node = self.far_node(e, side);
            work += self.at[node].len();
            if self.barrier[node] || work >= max_work || (step % STOP_CHECK_STEPS == 0 && (self.stop)()) {
                break;
            }
            let tail = &path[path.len().saturating_sub(k + 1)..];
            let (near, far) = self.direction_span(path.len(), mean_width(tail, self.width, self.stride));
            let heading = direction(path[path.len() - 1 - far], path[path.len() - 1 - near]);
            // The path's width where its heading is measured, as `head` measures the edges'.
            let here = mean_width(&path[path.len() - 1 - far..path.len() - near], self.width, self.stride);
            // The best continuation: its score, edge, side, and its share of `ahead`.
            let mut best: Option<(f64, usize, bool, f64)> = None;
            let mut pointing = 0.0;
            heads.clear();
            heads.extend(self.at[node].iter().filter(|&&(c, _)| !used.is_used(c)).map(|&c| (c, self.head(c.0, c.1))));
            for &((c, c_side), (t, w)) in &heads {
                let cos = (heading.0 * t.0 + heading.1 * t.1).clamp(-1.0, 1.0);
                let reach = (self.graph.edges[c].pixels.len() as f64 / self.options.direction_px as f64).min(1.0);
                pointing += reach * cos;
                let turn = cos.acos().to_degrees();
                let score = turn + self.options.width_weight_deg * (w.max(0.5) / here.max(0.5)).ln().abs();
                if turn <= self.options.max_turn_deg && best.is_none_or(|(s, ..)| score < s) {
                    best = Some((score, c, c_side, reach * cos));
                }
            }
            // The edges not walked on are the side edges.
            ahead += pointing - best.map_or(0.0, |b| b.3);
            if seeds {
                for &(edge, head) in heads.iter().filter(|(c, _)| best.is_none_or(|(_, b, ..)| b != c.0)) {
                    side_edges.extend(claim_side(used, edge, head, path.len() - 1, heading));
                }
            }
            let Some((_, c, c_side, _)) = best else { break };
            used.mark(c);
            // The edge's first pixel is a pixel of the junction; so is the path's last.
            path.extend(self.oriented(c, c_side).skip(1));
            work += self.graph.edges[c].pixels.len();
            (e, side) = (c, c_side);
        }
        let seeds = if seeds { self.pair_crossings(&path, side_edges) } else { Vec::new() };
        Walk { path, seeds, last: (e, side), ahead }
    }

    /// Pairs the side edges of `path` that are one branch crossing it (see
    /// [`HierarchyOptions::crossing_widths`]), most collinear pairs first; the rest start branches
    /// of their own.
    fn pair_crossings(&self, path: &[[u32; 2]], sides: Vec<Side>) -> Vec<Seed> {
        let o = self.options;
        // Length along `path` up to each pixel, so that the distance between two sides is O(1);
        // sides come in path order, so each is compared only with those within the longest reach
        // after it (a grid of ridges meets thousands of sides along one walk).
        let mut along_path = vec![0.0; path.len()];
        for k in 1..path.len() {
            along_path[k] = along_path[k - 1] + path_length(&path[k - 1..=k]);
        }
        let widest = sides.iter().map(|s| s.width).fold(0.0, f64::max);
        let longest_reach = (o.crossing_widths * widest).max(o.tangent_px as f64);
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, a) in sides.iter().enumerate() {
            for (j, b) in sides.iter().enumerate().skip(i + 1) {
                let along = (along_path[b.at] - along_path[a.at]).abs();
                if along > longest_reach {
                    break;
                }
                let reach = (o.crossing_widths * a.width.max(b.width)).max(o.tangent_px as f64);
                let cross = |d: (f64, f64), h: (f64, f64)| h.0 * d.1 - h.1 * d.0;
                let opposite_sides = cross(a.direction, a.heading) * cross(b.direction, b.heading) < 0.0;
                let similar = (a.width.max(0.5) / b.width.max(0.5)).ln().abs() <= std::f64::consts::LN_2;
                let turn = (-(a.direction.0 * b.direction.0) - a.direction.1 * b.direction.1)
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees();
                if along <= reach && opposite_sides && similar && turn <= o.crossing_turn_deg {
                    pairs.push((turn, i, j));
                }
            }
        }
        pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut paired = vec![false; sides.len()];
        let mut seeds = Vec::new();
        for (_, i, j) in pairs {
            if paired[i] || paired[j] {
                continue;
            }
            paired[i] = true;
            paired[j] = true;
            let (a, b) = (&sides[i], &sides[j]);
            let between = if a.at <= b.at {
                path[a.at..=b.at].to_vec()
            } else {
                path[b.at..=a.at].iter().rev().copied().collect()
            };
            seeds.push(Seed::Through { first: a.edge, second: b.edge, between });
        }
        seeds.extend(sides.iter().zip(&paired).filter(|(_, p)| !**p).map(|(s, _)| Seed::Edge(s.edge)));
        seeds
    }
}

/// `a` then `b`, without repeating a pixel where they meet and with a straight run of pixels
/// across a gap between them (the pixels of a junction cluster), so the path stays 8-connected.
fn append_path(a: &mut Vec<[u32; 2]>, b: impl IntoIterator<Item = [u32; 2]>) {
    for p in b {
        if let Some(&q) = a.last() {
            let (dx, dy) = (i64::from(p[0]) - i64::from(q[0]), i64::from(p[1]) - i64::from(q[1]));
            let steps = dx.abs().max(dy.abs());
            for k in 1..steps {
                let at = |from: u32, d: i64| (i64::from(from) + (d * k + steps / 2 * d.signum()) / steps) as u32;
                a.push([at(q[0], dx), at(q[1], dy)]);
            }
            if steps == 0 {
                continue;
            }
        }
        a.push(p);
    }
}

/// The index along `pixels` where the path turns by more than `max_bend_deg` between the `k`
/// pixels before and the `k` after (the sharpest such point), if any, at least `k` from each end.
fn sharpest_corner(pixels: &[[u32; 2]], k: usize, max_bend_deg: f64) -> Option<usize> {
    let at = |i: usize| (f64::from(pixels[i][0]), f64::from(pixels[i][1]));
    let mut best: Option<(f64, usize)> = None;
    for i in k..pixels.len().saturating_sub(k) {
        let (a, b, c) = (at(i - k), at(i), at(i + k));
        let (u, v) = ((b.0 - a.0, b.1 - a.1), (c.0 - b.0, c.1 - b.1));
        let turn = (u.0 * v.1 - u.1 * v.0).atan2(u.0 * v.0 + u.1 * v.1).abs().to_degrees();
        if turn > max_bend_deg && best.is_none_or(|(t, _)| turn > t) {
            best = Some((turn, i));
        }
    }
    best.map(|(_, i)| i)
}

/// `branches` (parents before children) with every path that folds back on itself
/// ([`HierarchyOptions::max_bend_deg`]) cut at its sharpest corner, again until none does
/// ([`split_paths`]); `None` when no path folds back. Two branches that meet at a base the
/// vesselness did not see (a white trunk under dark scaffolds, a trunk hidden by a leaf) are traced
/// as one path with a V in it.
pub fn split_at_corners(
    branches: &[TracedBranch],
    options: &HierarchyOptions,
) -> Option<(Vec<TracedBranch>, Vec<usize>)> {
    let k = 2 * options.tangent_px;
    if options.max_bend_deg >= 180.0
        || !branches.iter().any(|b| sharpest_corner(&b.pixels, k, options.max_bend_deg).is_some())
    {
        return None;
    }
    Some(split_paths(branches, |_, rest| sharpest_corner(rest, k, options.max_bend_deg)))
}

/// `branches` (parents before children) with each path cut where `cut(index, rest)` says, asked
/// of the path's pixels and then of what is left beyond each cut until it says `None`: the part
/// beyond a cut (`rest[i..]`) becomes a branch of its own, growing from the part before it, right
/// after it in the list, and the children that leave the path beyond the cut grow from it.
/// Returned with the index in `branches` each piece comes from.
pub fn split_paths(
    branches: &[TracedBranch],
    mut cut: impl FnMut(usize, &[[u32; 2]]) -> Option<usize>,
) -> (Vec<TracedBranch>, Vec<usize>) {
    let mut origin = Vec::with_capacity(branches.len());
    let mut out: Vec<TracedBranch> = Vec::with_capacity(branches.len());
    // Where each input branch went: its pieces in `out`, each with the pixels it holds.
    let mut pieces_of: Vec<Vec<usize>> = Vec::with_capacity(branches.len());
    for (index, b) in branches.iter().enumerate() {
        // The parent: the piece of the input parent nearest to where this branch leaves it.
        let parent = b.parent.map(|q| {
            let first = b.pixels[0];
            let distance = |p: &[u32; 2]| first[0].abs_diff(p[0]).max(first[1].abs_diff(p[1]));
            *pieces_of[q]
                .iter()
                .min_by_key(|&&piece| out[piece].pixels.iter().map(distance).min().unwrap_or(u32::MAX))
                .expect("a branch has a piece")
        });
        let order = parent.map_or(0, |p| out[p].order + 1);
        let mut pieces = Vec::new();
        let mut rest = b.pixels.clone();
        let mut piece_parent = parent;
        let mut piece_order = order;
        while let Some(i) = cut(index, &rest).filter(|&i| i > 0 && i < rest.len()) {
            let tail = rest.split_off(i);
            out.push(TracedBranch { pixels: rest, order: piece_order, parent: piece_parent });
            pieces.push(out.len() - 1);
            piece_parent = Some(out.len() - 1);
            piece_order += 1;
            rest = tail;
        }
        out.push(TracedBranch { pixels: rest, order: piece_order, parent: piece_parent });
        pieces.push(out.len() - 1);
        origin.resize(out.len(), index);
        pieces_of.push(pieces);
    }
    (out, origin)
}

/// The branches of every connected piece of `graph`, parents before children. `width` is the
/// local width at each pixel of the `stride`-wide analysed image. A piece's base is, among its
/// tips whose continuation path is at least 60 % as long as the longest, the thickest; a piece
/// without tips (a loop) starts at its widest node. `None` when `stop` said so (it is asked
/// between walks and every [`STOP_CHECK_STEPS`] steps of one).
///
/// The work is bounded by the graph's size, whatever its shape: each edge is walked once and
/// queued as a seed at most once, the trial walks of a piece do at most [`TRIAL_WALKS`] times its
/// size in work, and the crossings compared at a junction are those of its edges, once. A mesh or
/// a net (a junction of a thousand edges) costs what its pixels cost, not their square.
pub fn assemble_branches(
    graph: &SkeletonGraph,
    width: &[f32],
    stride: usize,
    options: &HierarchyOptions,
    stop: &dyn Fn() -> bool,
) -> Option<Vec<TracedBranch>> {
    let mut at = vec![Vec::new(); graph.nodes.len()];
    for (k, e) in graph.edges.iter().enumerate() {
        at[e.from].push((k, true));
        at[e.to].push((k, false));
    }
    let o = options;
    let barrier = graph
        .nodes
        .iter()
        .map(|n| {
            let extent = |axis: usize| {
                let (lo, hi) = n.pixels.iter().fold((u32::MAX, 0), |(lo, hi), p| (lo.min(p[axis]), hi.max(p[axis])));
                f64::from(hi.saturating_sub(lo) + 1)
            };
            n.kind == NodeKind::Junction && extent(0).max(extent(1)) > o.max_junction_px
        })
        .collect();
    let walker = Walker { graph, at, width, stride, options, barrier, stop };
    // Pieces: nodes joined by edges.
    let mut piece_of = vec![usize::MAX; graph.nodes.len()];
    let mut pieces: Vec<Vec<usize>> = Vec::new();
    for start in 0..graph.nodes.len() {
        if piece_of[start] != usize::MAX || walker.at[start].is_empty() || walker.barrier[start] {
            continue;
        }
        let id = pieces.len();
        let mut members = vec![start];
        piece_of[start] = id;
        let mut k = 0;
        while k < members.len() {
            let n = members[k];
            for &(e, side) in &walker.at[n] {
                let m = walker.far_node(e, side);
                if piece_of[m] == usize::MAX && !walker.barrier[m] {
                    piece_of[m] = id;
                    members.push(m);
                }
            }
            k += 1;
        }
        pieces.push(members);
    }

    let mut used = BranchMarks { used: vec![false; graph.edges.len()], claimed: vec![false; graph.edges.len()] };
    let (mut stamps, mut trial_stamp) = (vec![0u32; graph.edges.len()], 0u32);
    let mut out: Vec<TracedBranch> = Vec::new();
    for members in &pieces {
        let tips: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&n| graph.nodes[n].kind == NodeKind::Tip && walker.at[n].len() == 1)
            .collect();
        // The base: the start edge, and the other edges at the base when it is a junction.
        let (start_edge, at_base) = if tips.is_empty() {
            let widest = *members
                .iter()
                .max_by(|&&a, &&b| {
                    let w = |n: usize| mean_width(&graph.nodes[n].pixels, width, stride);
                    w(a).total_cmp(&w(b))
                })
                .expect("a piece has a node");
            (walker.at[widest][0], Vec::new())
        } else {
            // A trial walk from each tip, together at most TRIAL_WALKS times the piece's work (its
            // pixels and edge ends): a plant's piece (tens of tips) is walked whole from every tip,
            // a mesh or a net (thousands) is not walked thousands of times over.
            let piece_work: usize = members
                .iter()
                .flat_map(|&n| &walker.at[n])
                .map(|&(e, _)| graph.edges[e].pixels.len() + 1)
                .sum::<usize>();
            let max_work = (piece_work * TRIAL_WALKS / tips.len()).max(2 * options.tangent_px + 1);
            let mut trial_walk = |first: (usize, bool)| {
                trial_stamp += 1;
                walker.walk(first, &mut TrialMarks { stamp: &mut stamps, now: trial_stamp }, false, max_work)
            };
            // Each tip's first edge, its walk, the walk's length and its base's width.
            let trials: Vec<((usize, bool), Walk, f64, f64)> = tips
                .iter()
                .map(|&t| {
                    let first = walker.at[t][0];
                    let walk = trial_walk(first);
                    let base = &walk.path[..walk.path.len().min(options.tangent_px * 2 + 1)];
                    let (length, base_width) = (path_length(&walk.path), mean_width(base, width, stride));
                    (first, walk, length, base_width)
                })
                .collect();
            let longest = trials.iter().map(|t| t.2).fold(0.0, f64::max);
            let (first, chosen, _, _) = trials
                .iter()
                .filter(|t| t.2 >= 0.6 * longest)
                .max_by(|a, b| a.3.total_cmp(&b.3).then(a.2.total_cmp(&b.2)))
                .expect("the longest qualifies");
            // Walked from a tip, the path may end at a junction that is the plant's real base: a
            // stem's foot meets a pot's rim or the soil line there, and a leaf at a twig's tip is
            // wider than the stem. Walked back from that junction, if its side branches point
            // ahead of it more than they do on the way in (Walk::ahead), the base is there.
            let (last, last_side) = chosen.last;
            let end = walker.far_node(last, last_side);
            let back = (graph.nodes[end].kind == NodeKind::Junction && !walker.barrier[end])
                .then(|| trial_walk((last, !last_side)))
                .filter(|b| path_length(&b.path) >= 0.6 * longest && b.ahead > chosen.ahead);
            match back {
                Some(_) => ((last, !last_side), walker.at[end].iter().copied().filter(|&(c, _)| c != last).collect()),
                None => (*first, Vec::new()),
            }
        };
        if stop() {
            return None;
        }
        used.claim(start_edge.0);
        let first_of_piece = out.len();
        let mut queue = VecDeque::from([(Seed::Edge(start_edge), 0u32, None::<usize>)]);
        while let Some((seed, order, parent)) = queue.pop_front() {
            if stop() {
                return None;
            }
            let (pixels, others) = match seed {
                Seed::Edge(edge) if !used.is_used(edge.0) => {
                    let walk = walker.walk(edge, &mut used, true, usize::MAX);
                    (walk.path, walk.seeds)
                }
                Seed::Through { first, second, between } if !used.is_used(first.0) && !used.is_used(second.0) => {
                    // Both halves walked outward from the crossing; the thicker end is the base.
                    let Walk { path: one, seeds: mut others, .. } = walker.walk(first, &mut used, true, usize::MAX);
                    let Walk { path: two, seeds: more, .. } = walker.walk(second, &mut used, true, usize::MAX);
                    others.extend(more);
                    let end_width = |p: &[[u32; 2]]| mean_width(&p[..p.len().min(o.tangent_px * 2 + 1)], width, stride);
                    let (base_half, tip_half, between) = if end_width(&one) >= end_width(&two) {
                        (one, two, between)
                    } else {
                        (two, one, between.into_iter().rev().collect())
                    };
                    let mut pixels: Vec<[u32; 2]> = base_half.into_iter().rev().collect();
                    append_path(&mut pixels, between);
                    append_path(&mut pixels, tip_half);
                    (pixels, others)
                }
                Seed::Through { first, second, .. } => {
                    // One half already belongs to another branch: the other starts its own.
                    match [first, second].into_iter().find(|e| !used.is_used(e.0)) {
                        Some(edge) => {
                            let walk = walker.walk(edge, &mut used, true, usize::MAX);
                            (walk.path, walk.seeds)
                        }
                        None => continue,
                    }
                }
                Seed::Edge(_) => continue,
            };
            let index = out.len();
            if index == first_of_piece && !at_base.is_empty() {
                // A base at a junction: its other edges grow from the piece's first branch, and two
                // of them in one line on either side of it are one path crossing its foot (a pot's
                // rim, the soil line), as along the branch.
                let heading = direction(pixels[0], pixels[pixels.len().min(o.direction_px + 1) - 1]);
                let mut sides: Vec<Side> = Vec::new();
                for &edge in &at_base {
                    if !used.is_used(edge.0) {
                        sides.extend(claim_side(&mut used, edge, walker.head(edge.0, edge.1), 0, heading));
                    }
                }
                queue.extend(walker.pair_crossings(&pixels, sides).into_iter().map(|seed| (seed, 1, Some(index))));
            }
            out.push(TracedBranch { pixels, order, parent });
            queue.extend(others.into_iter().map(|o| (o, order + 1, Some(index))));
        }
    }
    Some(out)
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::graph::build_graph;
    use super::*;
    use crate::pipeline::definitions::{Mask, Point};

    const OPTIONS: HierarchyOptions = HierarchyOptions {
        max_turn_deg: 60.0,
        width_weight_deg: 30.0,
        tangent_px: 6,
        direction_px: 12,
        direction_skip_widths: 2.0,
        crossing_widths: 4.0,
        crossing_turn_deg: 35.0,
        max_junction_px: 48.0,
        max_bend_deg: 180.0,
    };

    #[test]
    fn a_stem_with_a_side_branch_is_two_branches_the_side_one_its_child() {
        // A vertical stem (x = 20, y 5..60), thicker at the bottom, and a branch leaving it at y = 30
        // up and to the right at 45°.
        let mut m = Mask::new(60, 64);
        for y in 5..=60 {
            m.put_pixel(20, y, image::Luma([255]));
        }
        for k in 1..=20 {
            m.put_pixel(20 + k, 30 - k, image::Luma([255]));
        }
        let width: Vec<f32> = (0..60 * 64).map(|i| if i / 60 > 40 { 6.0 } else { 3.0 }).collect();
        let g = build_graph(&m);
        let b = assemble_branches(&g, &width, 60, &OPTIONS, &|| false).unwrap();
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!((b[0].order, b[0].parent), (0, None));
        assert_eq!(b[0].pixels[0], [20, 60], "the base is the thick end");
        assert_eq!(*b[0].pixels.last().unwrap(), [20, 5], "the stem goes straight through the fork");
        assert_eq!((b[1].order, b[1].parent), (1, Some(0)));
        assert_eq!(*b[1].pixels.last().unwrap(), [40, 10]);
    }

    #[test]
    fn the_stem_goes_on_where_its_centreline_bends_into_the_fork() {
        // A stem 3 px wide (6 px at the bottom) up to a fork at (40, 60); beyond it the thinned
        // centreline first bends 5 px up and to the left into the fork, then goes straight up
        // (x = 35); a side branch leaves the fork at 35° from the vertical.
        let m = centreline_of(
            80,
            110,
            &[[[40, 100], [40, 60]], [[40, 60], [35, 55]], [[35, 55], [35, 10]], [[40, 60], [63, 27]]],
        );
        let width: Vec<f32> = (0..80 * 110).map(|i| if i / 80 > 80 { 6.0 } else { 3.0 }).collect();
        let g = build_graph(&m);
        let b = assemble_branches(&g, &width, 80, &OPTIONS, &|| false).unwrap();
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!(b[0].pixels[0], [40, 100]);
        assert_eq!(*b[0].pixels.last().unwrap(), [35, 10], "the stem goes on up");
        assert_eq!((b[1].parent, *b[1].pixels.last().unwrap()), (Some(0), [63, 27]));
        // Measured over the first 6 px from the fork, the bend turns by 40°, the side branch by 35°.
        let near = HierarchyOptions { direction_px: 6, direction_skip_widths: 0.0, ..OPTIONS };
        let b = assemble_branches(&g, &width, 80, &near, &|| false).unwrap();
        assert_eq!(*b[0].pixels.last().unwrap(), [63, 27], "the stem taken into the side branch");
    }

    #[test]
    fn the_base_is_where_the_side_branches_point_away_from_not_the_widest_tip() {
        // A stem (x = 40) from its foot on a pot's rim (y = 100, x 20..60) up to a leaf blade at
        // its apex (8 px wide over its top 12 px, the stem 3 px), two side branches leaving it up
        // and outwards at 45°. The widest tip is the apex, and every trial walk from a tip ends at
        // the foot (the rim turns by 90° there) or runs along the rim.
        let m = centreline_of(
            80,
            110,
            &[[[40, 100], [40, 10]], [[20, 100], [60, 100]], [[40, 70], [60, 50]], [[40, 45], [22, 27]]],
        );
        let width: Vec<f32> = (0..80 * 110).map(|i| if i / 80 < 22 { 8.0 } else { 3.0 }).collect();
        let g = build_graph(&m);
        let b = assemble_branches(&g, &width, 80, &OPTIONS, &|| false).unwrap();
        assert_eq!(b.len(), 4, "{b:?}");
        assert_eq!((b[0].order, b[0].parent), (0, None));
        let (base, tip) = (b[0].pixels[0], *b[0].pixels.last().unwrap());
        assert!(base[0] == 40 && base[1] >= 99 && tip == [40, 10], "from the foot up: {base:?} to {tip:?}");
        let ends: Vec<([u32; 2], u32, Option<usize>)> =
            b[1..].iter().map(|t| (*t.pixels.last().unwrap(), t.order, t.parent)).collect();
        for end in [[60, 50], [22, 27]] {
            assert!(ends.contains(&(end, 1, Some(0))), "{end:?} grows from the stem: {ends:?}");
        }
        // The rim's two halves, in one line on either side of the foot, are one path crossing it.
        let ends = |t: &TracedBranch| {
            let mut e = [t.pixels[0], *t.pixels.last().unwrap()];
            e.sort();
            e
        };
        let rim = b.iter().find(|t| ends(t) == [[20, 100], [60, 100]]).expect("the rim, whole");
        assert_eq!((rim.order, rim.parent), (1, Some(0)));
    }

    /// A `w × h` one-pixel centreline of the straight runs `runs` ([`pixel_line`]).
    pub(in crate::pipeline::skeleton) fn centreline_of(w: u32, h: u32, runs: &[[[i32; 2]; 2]]) -> Mask {
        let mut m = Mask::new(w, h);
        for p in runs.iter().flat_map(|&[a, b]| pixel_line(a, b)) {
            m.put_pixel(p[0], p[1], image::Luma([255]));
        }
        m
    }

    /// The 8-connected pixels from `a` to `b`, both included.
    pub(in crate::pipeline::skeleton) fn pixel_line(a: [i32; 2], b: [i32; 2]) -> Vec<[u32; 2]> {
        let n = (b[0] - a[0]).abs().max((b[1] - a[1]).abs());
        (0..=n)
            .map(|k| {
                let t = f64::from(k) / f64::from(n.max(1));
                let at = |i: usize| (f64::from(a[i]) + t * f64::from(b[i] - a[i])).round() as u32;
                [at(0), at(1)]
            })
            .collect()
    }

    #[test]
    fn a_path_that_folds_back_is_cut_at_its_corner() {
        let options = HierarchyOptions { max_bend_deg: 100.0, ..OPTIONS };
        // Two scaffolds meeting at a V (the trunk below them unseen), each arm 60 px, turning by
        // 143° at the bottom; a twig leaving the second arm; a gently curved branch elsewhere.
        let mut v = pixel_line([100, 100], [120, 160]);
        v.extend(pixel_line([120, 160], [140, 100]).into_iter().skip(1));
        let twig = pixel_line([137, 110], [160, 105]);
        let mut arc = pixel_line([300, 200], [330, 150]);
        arc.extend(pixel_line([330, 150], [340, 100]).into_iter().skip(1));
        let input = vec![
            TracedBranch { pixels: v.clone(), order: 0, parent: None },
            TracedBranch { pixels: twig.clone(), order: 1, parent: Some(0) },
            TracedBranch { pixels: arc.clone(), order: 0, parent: None },
        ];
        let (out, origin) = split_at_corners(&input, &options).expect("the V folds back");
        assert_eq!(origin, vec![0, 0, 1, 2]);
        assert_eq!(out.len(), 4, "{out:?}");
        // The V: its first arm, then its second growing from it, cut at the bottom.
        assert_eq!(out[0].pixels.last(), Some(&[120, 159]));
        assert_eq!(out[1].pixels[0], [120, 160]);
        assert_eq!((out[0].order, out[0].parent, out[1].order, out[1].parent), (0, None, 1, Some(0)));
        assert_eq!([out[0].pixels.clone(), out[1].pixels.clone()].concat(), v);
        // The twig grows from the second arm now, parents before children.
        assert_eq!((out[2].pixels.clone(), out[2].order, out[2].parent), (twig, 2, Some(1)));
        // The arc turns by 22°: one branch.
        assert_eq!((out[3].pixels.clone(), out[3].parent), (arc, None));
        // 180° cuts nothing.
        assert_eq!(split_at_corners(&input, &OPTIONS), None);
        // Nor does a list of paths none of which folds back.
        assert_eq!(split_at_corners(&input[2..], &options), None);
    }

    #[test]
    fn a_root_that_crosses_the_stem_is_one_branch_not_two() {
        // The stem of the test above, crossed at y = 30 by a straight path from (2, 48) to (44, 6).
        let mut m = Mask::new(60, 64);
        for y in 5..=60 {
            m.put_pixel(20, y, image::Luma([255]));
        }
        for k in -18..=24 {
            m.put_pixel((20 + k) as u32, (30 - k) as u32, image::Luma([255]));
        }
        let width: Vec<f32> = (0..60 * 64).map(|i| if i / 60 > 40 { 6.0 } else { 3.0 }).collect();
        let g = build_graph(&m);
        let b = assemble_branches(&g, &width, 60, &OPTIONS, &|| false).unwrap();
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!(b[0].pixels[0], [20, 60]);
        let ends = [b[1].pixels[0], *b[1].pixels.last().unwrap()];
        assert!(ends.contains(&[2, 48]) && ends.contains(&[44, 6]), "{ends:?}");
        assert!(b[1].pixels.windows(2).all(|w| w[0][0].abs_diff(w[1][0]) <= 1 && w[0][1].abs_diff(w[1][1]) <= 1));
        assert_eq!((b[1].order, b[1].parent), (1, Some(0)));

        // The same two paths meeting at 90° but the second one turning back on its side: a fork.
        let mut m = Mask::new(60, 64);
        for y in 5..=60 {
            m.put_pixel(20, y, image::Luma([255]));
        }
        for k in 1..=20 {
            m.put_pixel(20 + k, 30 - k, image::Luma([255]));
            m.put_pixel(20 + k, 30 + k, image::Luma([255]));
        }
        let b = assemble_branches(&build_graph(&m), &width, 60, &OPTIONS, &|| false).unwrap();
        assert_eq!(b.len(), 3, "two side branches on one side of the stem are two: {b:?}");
    }

    /// One junction with `n` loops, each leaving it at its own angle and coming back: the
    /// centreline of a checkerboard or of a fine net, whose thinning leaves one junction of
    /// hundreds of edges.
    fn flower(n: usize) -> SkeletonGraph {
        use super::super::graph::{Edge, Node};
        let centre = [200u32, 200u32];
        let node = Node { position: Point::new(200.0, 200.0), kind: NodeKind::Junction, pixels: vec![centre] };
        let edges = (0..n)
            .map(|k| {
                let a = k as f64 / n as f64 * std::f64::consts::TAU;
                let out = (1..=40).map(|r| {
                    [(200.0 + f64::from(r) * a.cos()).round() as u32, (200.0 + f64::from(r) * a.sin()).round() as u32]
                });
                let back = (1..40).rev().map(|r| {
                    [
                        (200.0 + f64::from(r) * (a + 0.05).cos()).round() as u32,
                        (200.0 + f64::from(r) * (a + 0.05).sin()).round() as u32,
                    ]
                });
                let pixels = std::iter::once(centre).chain(out).chain(back).chain(std::iter::once(centre)).collect();
                Edge { from: 0, to: 0, pixels }
            })
            .collect();
        SkeletonGraph { nodes: vec![node], edges }
    }

    #[test]
    fn a_junction_of_many_edges_costs_its_edges_not_their_square() {
        // Every walk that comes back to the junction meets all its unwalked edges; before the
        // seeds were queued once per edge, 600 loops made ~180 000 seeds (and as many crossings
        // compared per walk), seconds and gigabytes for a checkerboard photo.
        let g = flower(600);
        let width = vec![2.0f32; 400 * 400];
        let calls = std::cell::Cell::new(0usize);
        let stop = || {
            calls.set(calls.get() + 1);
            false
        };
        let b = assemble_branches(&g, &width, 400, &OPTIONS, &stop).unwrap();
        assert!(!b.is_empty() && b.len() <= g.edges.len());
        // `stop` is asked once a seed taken from the queue and once every STOP_CHECK_STEPS steps.
        assert!(calls.get() <= 2 * g.edges.len() + 2, "{} seeds and checks for {} edges", calls.get(), g.edges.len());
        let walked: usize = b.iter().map(|t| t.pixels.len()).sum();
        assert!(walked <= g.edges.iter().map(|e| e.pixels.len()).sum::<usize>() + b.len());
    }

    #[test]
    fn a_stop_request_ends_the_walks() {
        let g = flower(50);
        let width = vec![2.0f32; 400 * 400];
        let calls = std::cell::Cell::new(0usize);
        let stop = || {
            calls.set(calls.get() + 1);
            calls.get() > 3
        };
        assert!(assemble_branches(&g, &width, 400, &OPTIONS, &stop).is_none());
        assert_eq!(calls.get(), 4, "the walks stop at the first request");
    }
}
