//! The centreline as a graph: tips, junctions and the pixel paths between them; spurs pruned and
//! gaps bridged.
//!
//! The model is skan's (J. Nunez-Iglesias, A. J. Blanch, O. Looker, M. W. Dixon, L. Tilley, *A new
//! Python library to analyse skeleton images confirms malaria parasite remodelling of the red blood
//! cell membrane*, PeerJ 6:e4312, 2018, doi:10.7717/peerj.4312): centreline pixels with one
//! neighbour are tips, 8-connected clusters of pixels with three or more are one junction each,
//! and every maximal run of two-neighbour pixels between them is an edge (a closed loop without
//! either gets a node of its own). Pruning and bridging edit the centreline image; the graph is
//! then built again from it.

use std::collections::HashMap;

use crate::pipeline::components::{RunComponents, find, union};
use crate::pipeline::definitions::{Connectivity, Mask, Point};

use super::centreline::{RING, nonzero_indices, remove_corners};

/// What a node is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    /// A free end: one neighbour (or none, for an isolated pixel).
    Tip,
    /// A fork: a cluster of pixels with three or more neighbours.
    Junction,
    /// A point picked on a closed loop that has neither tips nor junctions.
    Loop,
}

/// A node of [`SkeletonGraph`].
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The mean of its pixels, analysed-image pixels (`definitions.rs`).
    pub position: Point,
    /// Tip, junction or loop point.
    pub kind: NodeKind,
    /// Its pixels `[x, y]`.
    pub pixels: Vec<[u32; 2]>,
}

/// An edge of [`SkeletonGraph`]: a pixel path from a pixel of node `from` to a pixel of node `to`.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    /// Node index at `pixels[0]`.
    pub from: usize,
    /// Node index at the last pixel.
    pub to: usize,
    /// The path, end pixels (of the two nodes) included; 8-connected.
    pub pixels: Vec<[u32; 2]>,
}

impl Edge {
    /// Length along the path, pixels (1 per straight step, √2 per diagonal one).
    pub fn length_px(&self) -> f64 {
        path_length(&self.pixels)
    }
}

/// Length of an 8-connected pixel path, pixels.
pub fn path_length(pixels: &[[u32; 2]]) -> f64 {
    pixels
        .windows(2)
        .map(|w| if w[0][0] != w[1][0] && w[0][1] != w[1][1] { std::f64::consts::SQRT_2 } else { 1.0 })
        .sum()
}

/// Nodes and edges of a centreline image.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkeletonGraph {
    /// Tips, junctions and loop points.
    pub nodes: Vec<Node>,
    /// Paths between them.
    pub edges: Vec<Edge>,
}

impl SkeletonGraph {
    /// Number of edge ends at each node (a loop counts twice).
    pub fn degrees(&self) -> Vec<usize> {
        let mut d = vec![0; self.nodes.len()];
        for e in &self.edges {
            d[e.from] += 1;
            d[e.to] += 1;
        }
        d
    }
}

/// Tunables of [`prune_spurs`] and [`bridge_gaps`]. Lengths are pixels of the analysed image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraphOptions {
    /// A spur (an edge from a tip to a junction) shorter than this many local widths is pruned …
    pub spur_widths: f64,
    /// … or shorter than this many pixels.
    pub spur_min_px: f64,
    /// A tip is joined to another piece of centreline at most this far away …
    pub bridge_px: f64,
    /// … that lies within this angle (degrees) of the direction the tip points in.
    pub bridge_angle_deg: f64,
}

struct Raster<'a> {
    w: i64,
    h: i64,
    px: &'a [u8],
}

impl Raster<'_> {
    fn on(&self, x: i64, y: i64) -> bool {
        x >= 0 && y >= 0 && x < self.w && y < self.h && self.px[(y * self.w + x) as usize] != 0
    }

    fn neighbours(&self, x: i64, y: i64) -> impl Iterator<Item = (i64, i64)> + '_ {
        RING.iter().map(move |&(dx, dy)| (x + i64::from(dx), y + i64::from(dy))).filter(|&(a, b)| self.on(a, b))
    }
}

/// The graph of a one-pixel centreline (as [`super::centreline::thin`] gives).
pub fn build_graph(centreline: &Mask) -> SkeletonGraph {
    let (w, h) = (i64::from(centreline.width()), i64::from(centreline.height()));
    let r = Raster { w, h, px: centreline.as_raw() };
    let idx = |x: i64, y: i64| (y * w + x) as usize;
    let n = (w * h) as usize;
    // The centreline's pixels in raster order: a few percent of the image, so every later scan
    // visits only them (this is built five times an analysis: three spur prunings, the bridging,
    // the graph itself).
    let on: Vec<(i64, i64)> = nonzero_indices(centreline.as_raw()).map(|i| ((i as i64) % w, (i as i64) / w)).collect();
    // One byte a pixel: the degree (low four bits), whether a traced path passed it (VISITED),
    // whether it belongs to a node (NODE; the node's id is in `node_of`, kept for node pixels
    // only). Five graphs an analysis: one dense byte instead of six (degree, visited, a u32 node
    // id) is what zeroing the buffers costs.
    const DEGREE: u8 = 0x0f;
    const VISITED: u8 = 0x10;
    const NODE: u8 = 0x20;
    let mut state = vec![0u8; n];
    for &(x, y) in &on {
        state[idx(x, y)] = r.neighbours(x, y).count() as u8;
    }
    let mut node_of: HashMap<usize, usize> = HashMap::new();
    let mut nodes: Vec<Node> = Vec::new();
    let new_node = |nodes: &mut Vec<Node>, pixels: Vec<[u32; 2]>, kind: NodeKind| {
        let k = pixels.len() as f64;
        let (sx, sy) = pixels.iter().fold((0.0, 0.0), |(a, b), p| (a + f64::from(p[0]), b + f64::from(p[1])));
        nodes.push(Node { position: Point::new(sx / k, sy / k), kind, pixels });
        nodes.len() - 1
    };
    for &(x, y) in &on {
        let i = idx(x, y);
        if state[i] & DEGREE == 2 || state[i] & NODE != 0 {
            continue;
        }
        if state[i] & DEGREE <= 1 {
            let id = new_node(&mut nodes, vec![[x as u32, y as u32]], NodeKind::Tip);
            state[i] |= NODE;
            node_of.insert(i, id);
            continue;
        }
        // A cluster of junction pixels.
        let id = nodes.len();
        let mut pixels = Vec::new();
        let mut stack = vec![(x, y)];
        state[i] |= NODE;
        node_of.insert(i, id);
        while let Some((cx, cy)) = stack.pop() {
            pixels.push([cx as u32, cy as u32]);
            for (nx, ny) in r.neighbours(cx, cy) {
                let j = idx(nx, ny);
                if state[j] & DEGREE >= 3 && state[j] & NODE == 0 {
                    state[j] |= NODE;
                    node_of.insert(j, id);
                    stack.push((nx, ny));
                }
            }
        }
        new_node(&mut nodes, pixels, NodeKind::Junction);
    }

    let mut edges = Vec::new();
    let mut direct = std::collections::HashSet::new();
    let trace =
        |from: usize, start: (i64, i64), first: (i64, i64), state: &mut [u8], node_of: &HashMap<usize, usize>| {
            let mut pixels = vec![[start.0 as u32, start.1 as u32], [first.0 as u32, first.1 as u32]];
            let (mut prev, mut cur) = (start, first);
            state[idx(cur.0, cur.1)] |= VISITED;
            loop {
                let next = r.neighbours(cur.0, cur.1).find(|&q| q != prev)?;
                pixels.push([next.0 as u32, next.1 as u32]);
                let j = idx(next.0, next.1);
                if state[j] & NODE != 0 {
                    return Some(Edge { from, to: node_of[&j], pixels });
                }
                if state[j] & VISITED != 0 {
                    return None;
                }
                state[j] |= VISITED;
                (prev, cur) = (cur, next);
            }
        };
    let node_pixels: Vec<(usize, [u32; 2])> =
        nodes.iter().enumerate().flat_map(|(id, n)| n.pixels.iter().map(move |&p| (id, p))).collect();
    for (id, [px, py]) in node_pixels {
        let start = (i64::from(px), i64::from(py));
        let around: Vec<(i64, i64)> = r.neighbours(start.0, start.1).collect();
        for q in around {
            let j = idx(q.0, q.1);
            let node = (state[j] & NODE != 0).then(|| node_of[&j]);
            if node == Some(id) {
                continue;
            }
            if let Some(other) = node {
                if direct.insert((id.min(other), id.max(other))) {
                    edges.push(Edge { from: id, to: other, pixels: vec![[px, py], [q.0 as u32, q.1 as u32]] });
                }
            } else if state[j] & VISITED == 0
                && let Some(edge) = trace(id, start, q, &mut state, &node_of)
            {
                edges.push(edge);
            }
        }
    }
    // Closed loops: every pixel has two neighbours and none was reached from a node.
    for &(x, y) in &on {
        let i = idx(x, y);
        if state[i] & (VISITED | NODE) != 0 {
            continue;
        }
        let id = new_node(&mut nodes, vec![[x as u32, y as u32]], NodeKind::Loop);
        state[i] |= NODE | VISITED;
        node_of.insert(i, id);
        if let Some(first) = r.neighbours(x, y).next()
            && let Some(edge) = trace(id, (x, y), first, &mut state, &node_of)
        {
            edges.push(edge);
        }
    }
    SkeletonGraph { nodes, edges }
}

/// The centreline with spurs removed: edges from a tip to a junction shorter than
/// `max(spur_widths · width at the junction, spur_min_px)`, pixels of the junction kept; the
/// graph is rebuilt and pruned again (a fork left with two edges becomes one path) up to three
/// times. `width` is the local width at every pixel, row-major.
pub fn prune_spurs(centreline: &Mask, width: &[f32], options: &GraphOptions) -> Mask {
    let mut out = centreline.clone();
    let w = out.width() as usize;
    for _ in 0..3 {
        let graph = build_graph(&out);
        let degrees = graph.degrees();
        let mut changed = false;
        for e in &graph.edges {
            let (a, b) = (&graph.nodes[e.from], &graph.nodes[e.to]);
            let (tip_first, junction) = match (a.kind, b.kind) {
                (NodeKind::Tip, NodeKind::Junction) if degrees[e.to] >= 3 => (true, b),
                (NodeKind::Junction, NodeKind::Tip) if degrees[e.from] >= 3 => (false, a),
                _ => continue,
            };
            let [jx, jy] = junction.pixels[0];
            let local = f64::from(width[jy as usize * w + jx as usize]);
            if e.length_px() >= (options.spur_widths * local).max(options.spur_min_px) {
                continue;
            }
            let pixels = if tip_first { &e.pixels[..e.pixels.len() - 1] } else { &e.pixels[1..] };
            for p in pixels {
                out.put_pixel(p[0], p[1], image::Luma([0]));
            }
            changed = true;
        }
        if !changed {
            break;
        }
        out = remove_corners(&out);
    }
    out
}

/// The centreline with gaps bridged: from each tip, a straight line to the nearest centreline pixel
/// of another piece within `bridge_px` and within `bridge_angle_deg` of the tip's direction (taken
/// over its last 6 pixels). Leaves and forks break a traced branch; this joins the pieces again.
pub fn bridge_gaps(centreline: &Mask, options: &GraphOptions) -> Mask {
    if options.bridge_px <= 0.0 {
        return centreline.clone();
    }
    let graph = build_graph(centreline);
    let pieces = RunComponents::new(centreline, Connectivity::Eight);
    let labels = pieces.labels();
    // The pieces joined so far, by label (labels are roots plus one, 0 unused).
    let mut root: Vec<u32> = (0..=pieces.runs.len() as u32).collect();
    let (w, h) = (centreline.width() as i64, centreline.height() as i64);
    let mut out = centreline.clone();
    let reach = options.bridge_px.ceil() as i64;
    let cos_limit = options.bridge_angle_deg.to_radians().cos();
    for e in &graph.edges {
        for (node, forward) in [(e.from, false), (e.to, true)] {
            if graph.nodes[node].kind != NodeKind::Tip || e.pixels.len() < 3 {
                continue;
            }
            let path: Vec<[u32; 2]> = if forward { e.pixels.clone() } else { e.pixels.iter().rev().copied().collect() };
            let tip = path[path.len() - 1];
            let back = path[path.len().saturating_sub(7)];
            let (dx, dy) = (f64::from(tip[0]) - f64::from(back[0]), f64::from(tip[1]) - f64::from(back[1]));
            let len = dx.hypot(dy);
            if len == 0.0 {
                continue;
            }
            let (ux, uy) = (dx / len, dy / len);
            let own = labels[tip[1] as usize * w as usize + tip[0] as usize];
            let mut best: Option<(f64, i64, i64)> = None;
            let (tx, ty) = (i64::from(tip[0]), i64::from(tip[1]));
            for y in (ty - reach).max(0)..=(ty + reach).min(h - 1) {
                for x in (tx - reach).max(0)..=(tx + reach).min(w - 1) {
                    let label = labels[(y * w + x) as usize];
                    if label == 0 || find(&mut root, label as usize) == find(&mut root, own as usize) {
                        continue;
                    }
                    let (vx, vy) = ((x - tx) as f64, (y - ty) as f64);
                    let d = vx.hypot(vy);
                    if d > options.bridge_px || (vx * ux + vy * uy) < cos_limit * d {
                        continue;
                    }
                    if best.is_none_or(|(bd, _, _)| d < bd) {
                        best = Some((d, x, y));
                    }
                }
            }
            if let Some((_, x, y)) = best {
                draw_line(&mut out, (tx, ty), (x, y));
                union(&mut root, own as usize, labels[(y * w + x) as usize] as usize);
            }
        }
    }
    out
}

/// An 8-connected line of foreground pixels from `a` to `b` (Bresenham).
fn draw_line(mask: &mut Mask, a: (i64, i64), b: (i64, i64)) {
    let (dx, dy) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
    let (sx, sy) = (if a.0 < b.0 { 1 } else { -1 }, if a.1 < b.1 { 1 } else { -1 });
    let (mut x, mut y, mut err) = (a.0, a.1, dx + dy);
    loop {
        mask.put_pixel(x as u32, y as u32, image::Luma([255]));
        if (x, y) == b {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::components::label_components;

    fn mask(rows: &[&str]) -> Mask {
        Mask::from_fn(rows[0].len() as u32, rows.len() as u32, |x, y| {
            image::Luma([if rows[y as usize].as_bytes()[x as usize] == b'#' { 255 } else { 0 }])
        })
    }

    fn kinds(g: &SkeletonGraph) -> (usize, usize, usize) {
        let count = |k| g.nodes.iter().filter(|n| n.kind == k).count();
        (count(NodeKind::Tip), count(NodeKind::Junction), count(NodeKind::Loop))
    }

    #[test]
    fn a_y_has_three_tips_one_junction_three_edges() {
        let y = mask(&[
            "#.....#", //
            ".#...#.", "..#.#..", "...#...", "...#...", "...#...",
        ]);
        let g = build_graph(&y);
        assert_eq!(kinds(&g), (3, 1, 0), "{g:?}");
        assert_eq!(g.edges.len(), 3);
        let mut lengths: Vec<f64> = g.edges.iter().map(Edge::length_px).collect();
        lengths.sort_by(f64::total_cmp);
        let diagonal = 3.0 * std::f64::consts::SQRT_2;
        assert_eq!(
            lengths.iter().map(|l| (l * 1e6).round() / 1e6).collect::<Vec<_>>(),
            [2.0, diagonal, diagonal].map(|l: f64| (l * 1e6).round() / 1e6)
        );
        assert!(g.degrees().iter().zip(&g.nodes).all(|(&d, n)| if n.kind == NodeKind::Tip { d == 1 } else { d == 3 }));
    }

    #[test]
    fn a_ring_is_one_loop_edge() {
        let ring = mask(&[".###.", "#...#", "#...#", ".###."]);
        let g = build_graph(&ring);
        assert_eq!(kinds(&g), (0, 0, 1));
        assert_eq!(g.edges.len(), 1);
        assert_eq!(g.edges[0].from, g.edges[0].to);
    }

    #[test]
    fn a_short_spur_is_pruned_and_a_long_arm_kept() {
        let mut rows = vec!["...................."; 9];
        rows[4] = "####################";
        let mut m = mask(&rows);
        // A 3-pixel spur at x = 6 and a 4-pixel arm at x = 14, both upward.
        for y in 1..4 {
            m.put_pixel(6, y, image::Luma([255]));
        }
        for y in 0..4 {
            m.put_pixel(14, y, image::Luma([255]));
        }
        let width = vec![1.0f32; 20 * 9];
        let o = GraphOptions { spur_widths: 3.0, spur_min_px: 3.0, bridge_px: 0.0, bridge_angle_deg: 30.0 };
        let pruned = prune_spurs(&m, &width, &o);
        assert!((1..4).all(|y| pruned.get_pixel(6, y).0[0] == 0), "the spur and its knob are gone");
        assert_eq!(pruned.get_pixel(14, 0).0[0], 255);
        assert_eq!(kinds(&build_graph(&pruned)), (3, 1, 0));
    }

    #[test]
    fn a_gap_in_line_with_a_tip_is_bridged_and_a_sideways_one_is_not() {
        let mut rows = vec!["........................"; 7];
        rows[3] = "##########.....#########";
        rows[0] = "..........#.............";
        let m = mask(&rows);
        let o = GraphOptions { spur_widths: 3.0, spur_min_px: 3.0, bridge_px: 8.0, bridge_angle_deg: 30.0 };
        let bridged = bridge_gaps(&m, &o);
        let (_, sizes) = label_components(&bridged, Connectivity::Eight);
        assert_eq!(sizes.len() - 1, 2, "the line is joined, the lone dot above stays apart");
        assert!((10..15).all(|x| bridged.get_pixel(x, 3).0[0] != 0));
        let far = GraphOptions { bridge_px: 4.0, ..o };
        let (_, sizes) = label_components(&bridge_gaps(&m, &far), Connectivity::Eight);
        assert_eq!(sizes.len() - 1, 3);
    }
}
