//! How the families grow their plants: a branch is a smooth path that bends (a slowly turning
//! heading), droops (gravity pulls its heading down along it) and tapers; children leave it at an
//! angle, narrower than it, and grow children of their own up to a maximum order. At every fork
//! the parent keeps its direction and width and the child is the new branch (DESIGN.md §5.4).

use crate::rng::SplitMix64;
use crate::scene::{Rgb, V2};

/// One planned branch: the centreline as drawn (a child's starts on its parent's centreline).
#[derive(Debug, Clone)]
pub struct Planned {
    /// Centreline from base to tip, every few pixels.
    pub points: Vec<V2>,
    /// Width at each point, pixels.
    pub widths: Vec<f64>,
    /// 0 = stem or trunk, 1 = grows from order 0, …
    pub order: u32,
    /// Index of the branch it grows from.
    pub parent: Option<usize>,
    /// Length at the base hidden inside the parent (half the parent's width there), pixels.
    pub hidden_base_px: f64,
    /// Bark colour at each point.
    pub colours: Vec<Rgb>,
}

/// How a path bends.
#[derive(Debug, Clone, Copy)]
pub struct Bend {
    /// Largest steady turn over the whole length, degrees.
    pub curl_deg: f64,
    /// Largest wavy turn (one period over the length), degrees.
    pub wave_deg: f64,
    /// Gravity: how far the heading is pulled down by the tip (0 none, 1 strong).
    pub droop: f64,
}

/// A smooth path from `start` along `dir` of `length` pixels, tapering `w0` → `w1`.
pub fn grow_path(
    r: &mut SplitMix64,
    start: V2,
    dir: V2,
    length: f64,
    w0: f64,
    w1: f64,
    bend: &Bend,
) -> (Vec<V2>, Vec<f64>) {
    let n = ((length / 3.0).ceil() as usize).max(6);
    let step = length / n as f64;
    let curl = r.uniform(-1.0, 1.0) * bend.curl_deg;
    let wave = r.uniform(-1.0, 1.0) * bend.wave_deg;
    let phase = r.uniform(0.0, std::f64::consts::TAU);
    let mut heading = dir.y.atan2(dir.x);
    let mut p = start;
    let (mut points, mut widths) = (vec![p], vec![w0]);
    for k in 1..=n {
        let t = k as f64 / n as f64;
        let turn = curl + wave * std::f64::consts::TAU * (std::f64::consts::TAU * t + phase).cos();
        heading += (turn / n as f64).to_radians();
        let (s, c) = heading.sin_cos();
        // Gravity: blend the heading towards straight down, more towards the tip.
        let v = V2::new(c, s + bend.droop * t);
        let v = v.scale(1.0 / v.len());
        p = p.add(v.scale(step));
        points.push(p);
        widths.push(w0 + (w1 - w0) * t.powf(0.8));
    }
    (points, widths)
}

/// Position and unit direction at arc length `s` along `points`, and the index of its segment.
pub fn at_arc(points: &[V2], s: f64) -> (V2, V2, usize) {
    let mut left = s;
    for i in 0..points.len() - 1 {
        let d = points[i + 1].sub(points[i]);
        let len = d.len();
        if left <= len || i == points.len() - 2 {
            let dir = d.scale(1.0 / len.max(1e-9));
            return (points[i].add(dir.scale(left.min(len))), dir, i);
        }
        left -= len;
    }
    unreachable!("a path has at least two points")
}

/// Length of a path, pixels.
pub fn arc_length(points: &[V2]) -> f64 {
    points.windows(2).map(|w| w[1].sub(w[0]).len()).sum()
}

/// How long a child grows.
#[derive(Debug, Clone, Copy)]
pub enum ChildLength {
    /// A share (uniform in the range) of the parent's length beyond the fork: trees, shrubs.
    OfRemaining(f64, f64),
    /// Pixels, uniform in the range, whatever the parent: a vine's shoots along its arms.
    Pixels(f64, f64),
}

/// How children branch off a parent, per order.
#[derive(Debug, Clone, Copy)]
pub struct Branching {
    /// Highest order grown.
    pub max_order: u32,
    /// Children per 100 px of parent, per order of the parent (0, 1, 2).
    pub per_100px: [f64; 3],
    /// Angle from the parent's direction, degrees.
    pub angle_deg: (f64, f64),
    /// Child length.
    pub length: ChildLength,
    /// Child base width / the parent's width at the fork (≤ 0.8: the parent stays the thicker).
    pub width_ratio: (f64, f64),
    /// Where along the parent children may leave (fractions of its length).
    pub along: (f64, f64),
    /// Children shorter than this are not grown, pixels.
    pub min_length_px: f64,
    /// Thinnest tip, pixels.
    pub min_width_px: f64,
    /// The bend of each child.
    pub bend: Bend,
    /// Bias of the children's side angle towards up (0: symmetric about the parent; 1: always
    /// the side nearer to up). Tree scaffolds grow up and out.
    pub upward: f64,
}

/// Grows the children of `plants[parent]` (and theirs), colouring each with `colour`.
pub fn grow_children(
    r: &mut SplitMix64,
    plants: &mut Vec<Planned>,
    parent: usize,
    b: &Branching,
    colour: &dyn Fn(&mut SplitMix64) -> Rgb,
) {
    let order = plants[parent].order;
    if order >= b.max_order {
        return;
    }
    let length = arc_length(&plants[parent].points);
    let expected = b.per_100px[order.min(2) as usize] * length / 100.0;
    let count = (expected + r.uniform(-0.5, 0.5)).round().max(0.0) as usize;
    let mut side = r.sign();
    let mut positions: Vec<f64> = (0..count).map(|_| r.uniform(b.along.0, b.along.1)).collect();
    positions.sort_by(f64::total_cmp);
    for frac in positions {
        let s = frac * length;
        let (at, dir, i) = at_arc(&plants[parent].points, s);
        let parent_w = plants[parent].widths[i];
        side = -side;
        // Up-facing side more often (image y is down).
        let up_side = if dir.rotate(30.0).y < dir.rotate(-30.0).y { 1.0 } else { -1.0 };
        let this_side = if r.chance(b.upward) { up_side } else { side };
        let angle = r.uniform(b.angle_deg.0, b.angle_deg.1);
        let child_dir = dir.rotate(this_side * angle);
        let child_len = match b.length {
            ChildLength::OfRemaining(lo, hi) => (length - s) * r.uniform(lo, hi),
            ChildLength::Pixels(lo, hi) => r.uniform(lo, hi),
        };
        if child_len < b.min_length_px {
            continue;
        }
        let w0 = (parent_w * r.uniform(b.width_ratio.0, b.width_ratio.1)).max(b.min_width_px);
        let w1 = (w0 * r.uniform(0.3, 0.5)).max(b.min_width_px);
        let (points, widths) = grow_path(r, at, child_dir, child_len, w0, w1, &b.bend);
        let c = colour(r);
        plants.push(Planned {
            colours: vec![c; points.len()],
            points,
            widths,
            order: order + 1,
            parent: Some(parent),
            hidden_base_px: parent_w / 2.0 / angle.to_radians().sin().max(0.3),
        });
        let child = plants.len() - 1;
        grow_children(r, plants, child, b, colour);
    }
}
