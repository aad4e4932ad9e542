//! Synthetic side-view plant photos with exact ground truth: a seeded scene generator.
//!
//! A scene is a lit wall (with a brightness gradient and vignette; sometimes a door frame, a wall
//! corner, a shelf, a skirting board or a table edge — long straight edges that are not plant), a
//! pot with a rim at the bottom, a tapering stem rising from it and 2–7 straight side branches,
//! with green elliptic leaves near the tips (some lying across a branch). Everything is drawn at 1×
//! with coverage-based anti-aliasing (the coverage of a pixel is `clamp(0.5 − d, 0, 1)` for the
//! signed distance `d` in pixels from the shape's outline), then photographed: linear intensities
//! times the illumination field times the light level, sRGB-encoded, sensor noise added (the same
//! absolute σ at every light level, so dark photos are noisier), quantised, JPEG-compressed and
//! decoded again. The scorer sees the decoded photo.
//!
//! Lengths are chosen relative to the image height `H`; widths are given at the 512-px-tall
//! reference size and scaled by `H / 512`, so a 3000×4000 scene is the same plant as a 384×512
//! one, magnified (only the noise and the JPEG blocks stay at pixel scale).
//!
//! # Ground truth
//! Every straight woody segment is one true branch (DESIGN.md §4): the stem, from the top of the
//! pot rim to its tip, and each side branch, from where its axis leaves the stem's outline to its
//! tip. A leaf lying across a segment does not split it. Leaves never hide more than
//! [`MAX_HIDDEN_FRACTION`] of any segment's axis; side branches never touch each other; nearly
//! parallel side branches are at least 5% of `H` apart. Coordinates follow
//! [`definitions`](plantbranch::pipeline::definitions).

use std::io::Cursor;

use image::codecs::jpeg::JpegEncoder;
use image::{ImageFormat, RgbImage};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::rng::SplitMix64;
use plantbranch::pipeline::definitions::{Point, direction_deg};

/// Image sizes (width × height, portrait) of `--sizes small`.
pub const SMALL_SIZES: [(u32, u32); 2] = [(384, 512), (768, 1024)];
/// The large sizes `--sizes all` adds: 3 MP and 12 MP.
pub const LARGE_SIZES: [(u32, u32); 2] = [(1536, 2048), (3000, 4000)];
/// With [`SizeSet::All`], scene `i` is large when `i % LARGE_EVERY == LARGE_EVERY − 1`.
pub const LARGE_EVERY: usize = 10;
/// The image height at which widths are specified, pixels.
pub const REFERENCE_HEIGHT_PX: f64 = 512.0;
/// Leaves cover at most this share of any true segment's axis.
pub const MAX_HIDDEN_FRACTION: f64 = 0.30;

/// Which image sizes a scene set uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SizeSet {
    /// [`SMALL_SIZES`] only.
    Small,
    /// Also [`LARGE_SIZES`], for every [`LARGE_EVERY`]th scene.
    All,
}

/// What determines a scene: its seed and size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneSpec {
    /// Position in the set, from 0.
    pub index: usize,
    /// The scene's own seed (derived from the set's seed and `index`).
    pub seed: u64,
    /// Pixels.
    pub width: u32,
    /// Pixels.
    pub height: u32,
}

const STREAM_SIZE: u64 = 0;
const STREAM_LAYOUT: u64 = 1;
const STREAM_NOISE: u64 = 2;

/// The specs of a set of `count` scenes drawn from `seed`. Scene `i` depends only on `seed` and `i`
/// (and, for every [`LARGE_EVERY`]th scene, on `sizes`): a longer set starts with the shorter one.
pub fn scene_specs(count: usize, seed: u64, sizes: SizeSet) -> Vec<SceneSpec> {
    (0..count)
        .map(|index| {
            let scene_seed = crate::rng::derive_seed(seed, index as u64);
            let (width, height) = if sizes == SizeSet::All && index % LARGE_EVERY == LARGE_EVERY - 1 {
                LARGE_SIZES[(index / LARGE_EVERY) % LARGE_SIZES.len()]
            } else {
                let mut r = SplitMix64::stream(scene_seed, STREAM_SIZE);
                SMALL_SIZES[r.below(SMALL_SIZES.len() as u64) as usize]
            };
            SceneSpec { index, seed: scene_seed, width, height }
        })
        .collect()
}

/// What a true segment is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BranchKind {
    /// The main stem.
    Stem,
    /// A side branch.
    Side,
}

/// One true branch: a straight woody segment, in image pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrueBranch {
    /// Stem or side branch.
    pub kind: BranchKind,
    /// The visible start (top of the pot rim for the stem; the stem's outline for a side branch),
    /// serialised as `[x, y]`.
    #[serde(with = "xy")]
    pub start: Point,
    /// The tip, serialised as `[x, y]`.
    #[serde(with = "xy")]
    pub end: Point,
    /// Mean width along the visible segment, pixels.
    pub width_px: f64,
}

impl TrueBranch {
    /// Segment length, pixels.
    pub fn length_px(&self) -> f64 {
        self.start.distance(self.end)
    }

    /// Direction, 0° right, 90° up, in `[0, 180)`.
    pub fn angle_deg(&self) -> f64 {
        direction_deg(self.start, self.end)
    }

    /// The centreline from base to tip (DESIGN.md §4a): a straight segment is `[start, end]`.
    pub fn polyline(&self) -> Vec<Point> {
        vec![self.start, self.end]
    }

    /// Branching order: 0 for the stem, 1 for a side branch (it grows from the stem).
    pub fn order(&self) -> u32 {
        match self.kind {
            BranchKind::Stem => 0,
            BranchKind::Side => 1,
        }
    }

    /// Index in [`GroundTruth::branches`] of the branch it grows from: the stem (index 0) for a side
    /// branch, none for the stem.
    pub fn parent(&self) -> Option<usize> {
        match self.kind {
            BranchKind::Stem => None,
            BranchKind::Side => Some(0),
        }
    }
}

/// What a straight non-plant edge belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeKind {
    /// A vertical door frame (its two sides; a dark gap line when present).
    DoorFrame,
    /// A vertical wall corner (a brightness step).
    WallCorner,
    /// A horizontal shelf (its edges and the shadow beneath).
    Shelf,
    /// A horizontal skirting board.
    Skirting,
    /// The back edge of the table the pot stands on.
    TableEdge,
    /// The pot's rim and sides.
    Pot,
}

/// A straight edge that is not plant, for looking at false positives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NonPlantEdge {
    /// Its origin.
    pub kind: EdgeKind,
    /// One end (clipped to the image), `[x, y]`.
    #[serde(with = "xy")]
    pub start: Point,
    /// The other end, `[x, y]`.
    #[serde(with = "xy")]
    pub end: Point,
}

/// Everything known about a scene, as written next to its JPEGs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Position in the set.
    pub index: usize,
    /// The scene's seed.
    pub seed: u64,
    /// Pixels.
    pub width: u32,
    /// Pixels.
    pub height: u32,
    /// The true count: the number of true segments (`branches.len()`).
    pub count: usize,
    /// The true segments; the stem first.
    pub branches: Vec<TrueBranch>,
    /// Straight edges in the scene that are not plant.
    pub non_plant_edges: Vec<NonPlantEdge>,
    /// Sensor noise, standard deviation in 8-bit grey levels.
    pub noise_sigma: f64,
    /// JPEG quality, 1–100.
    pub jpeg_quality: u8,
}

/// One photograph of a scene.
#[derive(Debug, Clone)]
pub struct Photo {
    /// The light level (1 = full) it was taken at.
    pub light: f64,
    /// The JPEG file.
    pub jpeg: Vec<u8>,
    /// The JPEG decoded: what is analysed.
    pub image: RgbImage,
}

/// A planned scene: geometry and ground truth, ready to photograph.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Ground truth.
    pub truth: GroundTruth,
    layout: Layout,
}

impl Scene {
    /// Plans the scene `spec` (cheap: no pixels yet).
    pub fn generate(spec: &SceneSpec) -> Scene {
        let (layout, truth) = plan(spec);
        Scene { truth, layout }
    }

    /// Photographs the scene at each light level in `lights` (multipliers of linear intensity).
    pub fn photographs(&self, lights: &[f64]) -> Vec<Photo> {
        let albedo = self.layout.render_albedo();
        lights
            .par_iter()
            .map(|&light| {
                let raw = self.layout.expose(&albedo, light, self.truth.seed);
                let jpeg = encode_jpeg(&raw, self.truth.jpeg_quality);
                let image = image::load_from_memory_with_format(&jpeg, ImageFormat::Jpeg)
                    .expect("a JPEG we just encoded decodes")
                    .into_rgb8();
                Photo { light, jpeg, image }
            })
            .collect()
    }
}

pub(crate) fn encode_jpeg(image: &RgbImage, quality: u8) -> Vec<u8> {
    let mut bytes = Cursor::new(Vec::new());
    JpegEncoder::new_with_quality(&mut bytes, quality).encode_image(image).expect("encoding into memory cannot fail");
    bytes.into_inner()
}

// ---------------------------------------------------------------------------------------------
// Geometry

#[derive(Debug, Clone, Copy)]
pub(crate) struct V2 {
    pub(crate) x: f64,
    pub(crate) y: f64,
}

impl V2 {
    pub(crate) fn new(x: f64, y: f64) -> V2 {
        V2 { x, y }
    }
    pub(crate) fn add(self, o: V2) -> V2 {
        V2::new(self.x + o.x, self.y + o.y)
    }
    pub(crate) fn sub(self, o: V2) -> V2 {
        V2::new(self.x - o.x, self.y - o.y)
    }
    pub(crate) fn scale(self, k: f64) -> V2 {
        V2::new(self.x * k, self.y * k)
    }
    pub(crate) fn dot(self, o: V2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    pub(crate) fn len(self) -> f64 {
        self.x.hypot(self.y)
    }
    /// Perpendicular (rotated +90° in image coordinates).
    pub(crate) fn perp(self) -> V2 {
        V2::new(-self.y, self.x)
    }
    /// Rotated by `deg` clockwise on screen (image y grows down).
    pub(crate) fn rotate(self, deg: f64) -> V2 {
        let (s, c) = deg.to_radians().sin_cos();
        V2::new(self.x * c - self.y * s, self.x * s + self.y * c)
    }
    pub(crate) fn point(self) -> Point {
        Point::new(self.x, self.y)
    }
}

/// The unit vector pointing up, tilted `deg` clockwise (to the right).
pub(crate) fn up_tilted(deg: f64) -> V2 {
    let (s, c) = deg.to_radians().sin_cos();
    V2::new(s, -c)
}

fn segment_distance(a0: V2, a1: V2, b0: V2, b1: V2) -> f64 {
    if segments_cross(a0, a1, b0, b1) {
        return 0.0;
    }
    point_segment_distance(a0, b0, b1)
        .min(point_segment_distance(a1, b0, b1))
        .min(point_segment_distance(b0, a0, a1))
        .min(point_segment_distance(b1, a0, a1))
}

fn segments_cross(a0: V2, a1: V2, b0: V2, b1: V2) -> bool {
    let cross = |o: V2, p: V2, q: V2| (p.x - o.x) * (q.y - o.y) - (p.y - o.y) * (q.x - o.x);
    let (d1, d2) = (cross(b0, b1, a0), cross(b0, b1, a1));
    let (d3, d4) = (cross(a0, a1, b0), cross(a0, a1, b1));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

pub(crate) fn point_segment_distance(p: V2, a: V2, b: V2) -> f64 {
    let ab = b.sub(a);
    let t = (p.sub(a).dot(ab) / ab.dot(ab).max(1e-12)).clamp(0.0, 1.0);
    p.sub(a.add(ab.scale(t))).len()
}

fn undirected_angle_diff(a: V2, b: V2) -> f64 {
    let d = (a.y.atan2(a.x) - b.y.atan2(b.x)).to_degrees().rem_euclid(180.0);
    d.min(180.0 - d)
}

// ---------------------------------------------------------------------------------------------
// Colour

pub(crate) type Rgb = [f32; 3];

/// sRGB (0–1) from hue (degrees), saturation and value.
pub(crate) fn hsv(h: f64, s: f64, v: f64) -> [f64; 3] {
    let h = h.rem_euclid(360.0) / 60.0;
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

pub(crate) fn linear_to_srgb(c: f64) -> f64 {
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// Linear albedo of an sRGB colour (components clamped to 0–1).
pub(crate) fn linear(srgb: [f64; 3]) -> Rgb {
    srgb.map(|c| srgb_to_linear(c.clamp(0.0, 1.0)) as f32)
}

pub(crate) fn times(c: Rgb, k: f64) -> Rgb {
    c.map(|v| (f64::from(v) * k).min(1.0) as f32)
}

// ---------------------------------------------------------------------------------------------
// Shapes, drawn in order with coverage-based anti-aliasing

/// Pixels where `lo ≤ n·p ≤ hi` (n a unit normal), edges blurred over `soft_px`.
#[derive(Debug, Clone)]
struct Band {
    normal: V2,
    lo: f64,
    hi: f64,
    soft_px: f64,
    colour: Rgb,
}

/// A convex polygon with horizontal cylinder shading (a pot).
#[derive(Debug, Clone)]
struct Polygon {
    vertices: Vec<V2>,
    /// Per edge: a point on it and its outward unit normal.
    edges: Vec<(V2, V2)>,
    colour: Rgb,
    centre_x: f64,
    half_width: f64,
}

/// Per edge of a convex polygon (vertices in order): a point on it and its outward unit normal.
pub(crate) fn outward_edges(vertices: &[V2]) -> Vec<(V2, V2)> {
    let n = vertices.len();
    let centroid = vertices.iter().fold(V2::new(0.0, 0.0), |a, &v| a.add(v)).scale(1.0 / n as f64);
    (0..n)
        .map(|i| {
            let (a, b) = (vertices[i], vertices[(i + 1) % n]);
            let e = b.sub(a);
            let normal = e.perp().scale(1.0 / e.len());
            (a, if centroid.sub(a).dot(normal) > 0.0 { normal.scale(-1.0) } else { normal })
        })
        .collect()
}

impl Polygon {
    fn new(vertices: Vec<V2>, colour: Rgb, centre_x: f64, half_width: f64) -> Polygon {
        let edges = outward_edges(&vertices);
        Polygon { vertices, edges, colour, centre_x, half_width }
    }
}

/// A straight woody segment from `a` to `b`, width tapering `wa` → `wb`, round tip at `b`.
#[derive(Debug, Clone)]
struct Stroke {
    a: V2,
    b: V2,
    wa: f64,
    wb: f64,
    colour: Rgb,
}

/// An elliptic leaf.
#[derive(Debug, Clone)]
struct Leaf {
    centre: V2,
    dir: V2,
    semi_major: f64,
    semi_minor: f64,
    colour: Rgb,
}

impl Leaf {
    fn contains(&self, p: V2) -> bool {
        let d = p.sub(self.centre);
        let (u, v) = (d.dot(self.dir) / self.semi_major, d.dot(self.dir.perp()) / self.semi_minor);
        u * u + v * v <= 1.0
    }
}

#[derive(Debug, Clone)]
enum Shape {
    Band(Band),
    Polygon(Polygon),
    Stroke(Stroke),
    Leaf(Leaf),
}

/// Pixel bounds `[x0, x1) × [y0, y1)`.
type Bounds = (usize, usize, usize, usize);

impl Shape {
    fn bounds(&self, width: usize, height: usize) -> Bounds {
        let (w, h) = (width as f64, height as f64);
        let clip = |x0: f64, x1: f64, y0: f64, y1: f64| -> Bounds {
            let cx = |v: f64| v.clamp(0.0, w) as usize;
            let cy = |v: f64| v.clamp(0.0, h) as usize;
            (cx(x0.floor() - 2.0), cx(x1.ceil() + 3.0), cy(y0.floor() - 2.0), cy(y1.ceil() + 3.0))
        };
        match self {
            Shape::Band(b) => {
                let pad = b.soft_px + 1.0;
                if b.normal.x.abs() >= b.normal.y.abs() {
                    // Near-vertical: x = (v − n_y·y) / n_x at the top and bottom rows.
                    let xs: Vec<f64> = [b.lo - pad, b.hi + pad]
                        .iter()
                        .flat_map(|&v| [0.0, h].map(|y| (v.clamp(-1e7, 1e7) - b.normal.y * y) / b.normal.x))
                        .collect();
                    let (x0, x1) = min_max(&xs);
                    clip(x0, x1, 0.0, h)
                } else {
                    let ys: Vec<f64> = [b.lo - pad, b.hi + pad]
                        .iter()
                        .flat_map(|&v| [0.0, w].map(|x| (v.clamp(-1e7, 1e7) - b.normal.x * x) / b.normal.y))
                        .collect();
                    let (y0, y1) = min_max(&ys);
                    clip(0.0, w, y0, y1)
                }
            }
            Shape::Polygon(p) => {
                let (x0, x1) = min_max(&p.vertices.iter().map(|v| v.x).collect::<Vec<_>>());
                let (y0, y1) = min_max(&p.vertices.iter().map(|v| v.y).collect::<Vec<_>>());
                clip(x0, x1, y0, y1)
            }
            Shape::Stroke(s) => {
                let r = s.wa.max(s.wb) / 2.0;
                clip(s.a.x.min(s.b.x) - r, s.a.x.max(s.b.x) + r, s.a.y.min(s.b.y) - r, s.a.y.max(s.b.y) + r)
            }
            Shape::Leaf(l) => {
                let r = l.semi_major;
                clip(l.centre.x - r, l.centre.x + r, l.centre.y - r, l.centre.y + r)
            }
        }
    }

    /// Coverage in `[0, 1]` of the pixel centred at `p`, and the colour there.
    fn sample(&self, p: V2) -> (f64, Rgb) {
        let coverage = |d: f64| (0.5 - d).clamp(0.0, 1.0);
        match self {
            Shape::Band(b) => {
                let v = p.dot(b.normal);
                let d = (b.lo - v).max(v - b.hi);
                ((0.5 - d / b.soft_px.max(1.0)).clamp(0.0, 1.0), b.colour)
            }
            Shape::Polygon(poly) => {
                let d = poly.edges.iter().map(|&(a, n)| p.sub(a).dot(n)).fold(f64::NEG_INFINITY, f64::max);
                let u = ((p.x - poly.centre_x) / poly.half_width).clamp(-1.0, 1.0);
                (coverage(d), times(poly.colour, 1.0 - 0.35 * u * u + 0.08 * u))
            }
            Shape::Stroke(s) => {
                let ab = s.b.sub(s.a);
                let len = ab.len();
                let dir = ab.scale(1.0 / len);
                let rel = p.sub(s.a);
                let t = rel.dot(dir);
                let across = rel.dot(dir.perp());
                let w = s.wa + (s.wb - s.wa) * (t / len).clamp(0.0, 1.0);
                let d = if t > len { p.sub(s.b).len() - s.wb / 2.0 } else { (across.abs() - w / 2.0).max(-t) };
                let q = (across / (w / 2.0)).clamp(-1.0, 1.0);
                // Bark lit from the upper left: a soft cylinder, darker towards the edges.
                (coverage(d), times(s.colour, 1.0 - 0.22 * q * q - 0.06 * q))
            }
            Shape::Leaf(l) => {
                let rel = p.sub(l.centre);
                let u = rel.dot(l.dir) / l.semi_major;
                let v = rel.dot(l.dir.perp()) / l.semi_minor;
                let f = (u * u + v * v).sqrt();
                let d = if f < 1e-9 {
                    -l.semi_minor
                } else {
                    let gu = u / (l.semi_major * f);
                    let gv = v / (l.semi_minor * f);
                    (f - 1.0) / gu.hypot(gv)
                };
                (coverage(d), times(l.colour, 0.9 + 0.12 * v.clamp(-1.0, 1.0)))
            }
        }
    }
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

/// The illumination across the photo: a linear gradient and a vignette, at most 1.
#[derive(Debug, Clone, Copy)]
struct LightField {
    gx: f64,
    gy: f64,
    vignette: f64,
}

impl LightField {
    /// The field is a sum of a column term and a row term: `at(x, y) = columns[x] + rows[y]`.
    fn separable(&self, width: usize, height: usize) -> (Vec<f32>, Vec<f32>) {
        let norm = 1.0 + self.gx.abs() / 2.0 + self.gy.abs() / 2.0;
        let term = |i: usize, n: usize, g: f64, constant: f64| {
            let u = i as f64 / n as f64 - 0.5;
            ((constant + g * u - self.vignette * 2.0 * u * u) / norm) as f32
        };
        let columns = (0..width).map(|x| term(x, width, self.gx, 1.0)).collect();
        let rows = (0..height).map(|y| term(y, height, self.gy, 0.0)).collect();
        (columns, rows)
    }
}

#[derive(Debug, Clone)]
struct Layout {
    width: usize,
    height: usize,
    wall: Rgb,
    light: LightField,
    shapes: Vec<Shape>,
    noise_sigma: f64,
}

impl Layout {
    /// Linear albedo, 3 floats per pixel, row-major.
    fn render_albedo(&self) -> Vec<f32> {
        let (w, h) = (self.width, self.height);
        let mut buf = vec![0f32; w * h * 3];
        buf.par_chunks_mut(3).for_each(|px| px.copy_from_slice(&self.wall));
        for shape in &self.shapes {
            let (x0, x1, y0, y1) = shape.bounds(w, h);
            if x0 >= x1 || y0 >= y1 {
                continue;
            }
            buf[y0 * w * 3..y1 * w * 3].par_chunks_mut(w * 3).enumerate().for_each(|(dy, row)| {
                let y = (y0 + dy) as f64;
                for x in x0..x1 {
                    let (a, c) = shape.sample(V2::new(x as f64, y));
                    if a > 0.0 {
                        let a = a as f32;
                        let px = &mut row[x * 3..x * 3 + 3];
                        for k in 0..3 {
                            px[k] += (c[k] - px[k]) * a;
                        }
                    }
                }
            });
        }
        buf
    }

    /// The 8-bit photo at `light`: albedo × illumination × light, sRGB-encoded, plus noise.
    fn expose(&self, albedo: &[f32], light: f64, scene_seed: u64) -> RgbImage {
        let (w, h) = (self.width, self.height);
        let lut = srgb_lut();
        let sigma = self.noise_sigma as f32;
        let noise_seed = crate::rng::derive_seed(scene_seed, STREAM_NOISE ^ (light.to_bits() << 2));
        let (columns, rows) = self.light.separable(w, h);
        let light = light as f32;
        let mut out = vec![0u8; w * h * 3];
        out.par_chunks_mut(w * 3).zip(albedo.par_chunks(w * 3)).enumerate().for_each(|(y, (row, src))| {
            let mut rng = SplitMix64::stream(noise_seed, y as u64);
            for ((dst, px), &column) in row.chunks_exact_mut(3).zip(src.chunks_exact(3)).zip(&columns) {
                let k = light * (column + rows[y]);
                for (d, &a) in dst.iter_mut().zip(px) {
                    let pos = (a * k).clamp(0.0, 1.0) * (LUT_SIZE - 1) as f32;
                    let i = (pos as usize).min(LUT_SIZE - 2);
                    let v = lut[i] + (lut[i + 1] - lut[i]) * (pos - i as f32) + sigma * rng.normal() as f32;
                    // Clamped to [0, 255] first, so adding ½ and truncating rounds half up.
                    *d = (v.clamp(0.0, 255.0) + 0.5) as u8;
                }
            }
        });
        RgbImage::from_raw(w as u32, h as u32, out).expect("buffer matches its size")
    }
}

pub(crate) const LUT_SIZE: usize = 4096;

/// sRGB 8-bit values (unrounded) of linear intensities `i / (LUT_SIZE − 1)`.
pub(crate) fn srgb_lut() -> Vec<f32> {
    (0..LUT_SIZE).map(|i| (255.0 * linear_to_srgb(i as f64 / (LUT_SIZE - 1) as f64)) as f32).collect()
}

// ---------------------------------------------------------------------------------------------
// Planning a scene

fn plan(spec: &SceneSpec) -> (Layout, GroundTruth) {
    let mut r = SplitMix64::stream(spec.seed, STREAM_LAYOUT);
    let (w, h) = (f64::from(spec.width), f64::from(spec.height));
    let s = h / REFERENCE_HEIGHT_PX;
    let mut shapes = Vec::new();
    let mut edges = Vec::new();
    let mut edge = |kind: EdgeKind, a: V2, b: V2| edges.push(NonPlantEdge { kind, start: a.point(), end: b.point() });

    // Wall and light.
    let wall_srgb = hsv(r.uniform(20.0, 220.0), r.uniform(0.03, 0.15), r.uniform(0.75, 0.93));
    let wall = linear(wall_srgb);
    let light = LightField { gx: r.uniform(-0.3, 0.3), gy: r.uniform(-0.3, 0.3), vignette: r.uniform(0.0, 0.2) };

    // Pot geometry first: the stem rises from it and the table edge sits behind it.
    let pot_bottom = h * r.uniform(0.97, 1.02);
    let pot_top = pot_bottom - h * r.uniform(0.14, 0.2);
    let rim_h = h * r.uniform(0.025, 0.04);
    let stem_x = w * r.uniform(0.42, 0.58);
    let pot_wt = w * r.uniform(0.26, 0.4);
    let pot_wb = pot_wt * r.uniform(0.68, 0.82);
    let rim_w = pot_wt * r.uniform(1.04, 1.1);

    let vertical = |r: &mut SplitMix64| V2::new(1.0, 0.0).rotate(r.uniform(-0.6, 0.6));
    let horizontal = |r: &mut SplitMix64| V2::new(0.0, 1.0).rotate(r.uniform(-0.4, 0.4));
    // Where a band's boundary line `n·p = v` crosses the image, for the edge list.
    let line_ends = |n: V2, v: f64| -> (V2, V2) {
        if n.x.abs() >= n.y.abs() {
            (V2::new(v / n.x, 0.0), V2::new((v - n.y * (h - 1.0)) / n.x, h - 1.0))
        } else {
            (V2::new(0.0, v / n.y), V2::new(w - 1.0, (v - n.x * (w - 1.0)) / n.y))
        }
    };

    if r.chance(0.3) {
        // A wall corner: the wall beyond it is in shade.
        let n = vertical(&mut r);
        let xc = w * if r.chance(0.5) { r.uniform(0.05, 0.3) } else { r.uniform(0.7, 0.95) };
        let v = n.dot(V2::new(xc, h / 2.0));
        let shade = r.uniform(0.72, 0.9);
        let (lo, hi) = if xc < stem_x { (-1e9, v) } else { (v, 1e9) };
        shapes.push(Shape::Band(Band { normal: n, lo, hi, soft_px: 1.0, colour: times(wall, shade) }));
        let (a, b) = line_ends(n, v);
        edge(EdgeKind::WallCorner, a, b);
    }
    if r.chance(0.5) {
        // A shelf behind the plant, with a soft shadow beneath.
        let n = horizontal(&mut r);
        let y0 = h * r.uniform(0.15, 0.55);
        let thick = h * r.uniform(0.012, 0.025);
        let v0 = n.dot(V2::new(w / 2.0, y0));
        let shadow = h * r.uniform(0.008, 0.02);
        let shelf_colour = linear(hsv(r.uniform(20.0, 45.0), r.uniform(0.1, 0.5), r.uniform(0.45, 0.85)));
        shapes.push(Shape::Band(Band {
            normal: n,
            lo: v0 + thick,
            hi: v0 + thick + shadow,
            soft_px: shadow / 2.0,
            colour: times(wall, 0.7),
        }));
        shapes.push(Shape::Band(Band { normal: n, lo: v0, hi: v0 + thick, soft_px: 1.0, colour: shelf_colour }));
        for v in [v0, v0 + thick] {
            let (a, b) = line_ends(n, v);
            edge(EdgeKind::Shelf, a, b);
        }
    }
    if r.chance(0.35) {
        let n = horizontal(&mut r);
        let y0 = h * r.uniform(0.72, 0.88);
        let v0 = n.dot(V2::new(w / 2.0, y0));
        let thick = h * r.uniform(0.03, 0.06);
        let colour = if r.chance(0.5) { linear(hsv(0.0, 0.0, r.uniform(0.88, 0.97))) } else { times(wall, 0.75) };
        shapes.push(Shape::Band(Band { normal: n, lo: v0, hi: v0 + thick, soft_px: 1.0, colour }));
        for v in [v0, v0 + thick] {
            let (a, b) = line_ends(n, v);
            edge(EdgeKind::Skirting, a, b);
        }
    }
    if r.chance(0.45) {
        // A door frame: a vertical strip, sometimes with a dark gap line along its inner edge;
        // kept clear of the stem's foot.
        let n = vertical(&mut r);
        let fw = w * r.uniform(0.03, 0.06);
        let mut x0 = w * r.uniform(0.04, 0.9);
        for _ in 0..10 {
            if (x0 + fw / 2.0 - stem_x).abs() > 0.08 * w + fw / 2.0 {
                break;
            }
            x0 = w * r.uniform(0.04, 0.9);
        }
        let v0 = n.dot(V2::new(x0, h / 2.0));
        let colour = if r.chance(0.5) {
            times(wall, r.uniform(0.75, 0.9))
        } else {
            linear(hsv(r.uniform(20.0, 40.0), r.uniform(0.3, 0.6), r.uniform(0.4, 0.7)))
        };
        shapes.push(Shape::Band(Band { normal: n, lo: v0, hi: v0 + fw, soft_px: 1.0, colour }));
        for v in [v0, v0 + fw] {
            let (a, b) = line_ends(n, v);
            edge(EdgeKind::DoorFrame, a, b);
        }
        if r.chance(0.5) {
            let gap = s * r.uniform(1.0, 2.0);
            let v = if x0 < stem_x { v0 + fw } else { v0 - gap };
            shapes.push(Shape::Band(Band { normal: n, lo: v, hi: v + gap, soft_px: 1.0, colour: times(wall, 0.45) }));
        }
    }
    if r.chance(0.5) {
        let n = horizontal(&mut r);
        let yt = pot_bottom - h * r.uniform(0.03, 0.07);
        let v0 = n.dot(V2::new(w / 2.0, yt));
        let colour = linear(hsv(r.uniform(15.0, 45.0), r.uniform(0.05, 0.5), r.uniform(0.35, 0.75)));
        shapes.push(Shape::Band(Band { normal: n, lo: v0, hi: 1e9, soft_px: 1.0, colour }));
        let (a, b) = line_ends(n, v0);
        edge(EdgeKind::TableEdge, a, b);
    }

    // The plant's colours.
    let bark_hue = r.uniform(25.0, 100.0);
    let bark_sat = r.uniform(0.3, 0.65);
    let bark_val = r.uniform(0.22, 0.42);
    let bark = |r: &mut SplitMix64| {
        linear(hsv(bark_hue + r.uniform(-6.0, 6.0), bark_sat, (bark_val * r.uniform(0.9, 1.12)).min(0.5)))
    };
    let leaf_hue = r.uniform(80.0, 130.0);
    let leaf_sat = r.uniform(0.45, 0.8);
    let leaf_val = r.uniform(0.3, 0.62);
    let leaf_colour = |r: &mut SplitMix64| {
        linear(hsv(leaf_hue + r.uniform(-8.0, 8.0), leaf_sat, (leaf_val * r.uniform(0.85, 1.15)).min(0.75)))
    };

    // Stem: from below the rim top (hidden by the rim) to its tip.
    let tilt = r.uniform(-6.0, 6.0);
    let up = up_tilted(tilt);
    let rim_point = V2::new(stem_x, pot_top);
    let stem_len = (h * r.uniform(0.5, 0.72)).min((pot_top - 0.06 * h) / up.y.abs());
    let stem_w0 = s * r.uniform(4.0, 8.0);
    let stem_w1 = stem_w0 * r.uniform(0.55, 0.65);
    let stem_foot = rim_point.sub(up.scale(rim_h));
    let stem_tip = rim_point.add(up.scale(stem_len));
    let drawn_len = stem_len + rim_h;
    let stem_width_at = |dist_from_rim: f64| stem_w0 + (stem_w1 - stem_w0) * (dist_from_rim + rim_h) / drawn_len;
    let stem_colour = bark(&mut r);
    shapes.push(Shape::Stroke(Stroke { a: stem_foot, b: stem_tip, wa: stem_w0, wb: stem_w1, colour: stem_colour }));
    let mut truth = vec![TrueBranch {
        kind: BranchKind::Stem,
        start: rim_point.point(),
        end: stem_tip.point(),
        width_px: (stem_width_at(0.0) + stem_w1) / 2.0,
    }];

    // Side branches.
    let wanted = r.between(2, 7) as usize;
    let mut sides: Vec<(V2, V2, f64)> = Vec::new(); // (visible start, tip, width)
    let mut attempts = 0;
    while sides.len() < wanted && attempts < 60 * wanted {
        attempts += 1;
        let along = stem_len * r.uniform(0.15, 0.85);
        let attach = rim_point.add(up.scale(along));
        let side = r.sign();
        let spread = r.uniform(20.0, 70.0);
        let dir = up.rotate(side * spread);
        let stem_w_here = stem_width_at(along);
        let width = (s * r.uniform(2.0, 8.0)).min(stem_w_here);
        let offset = stem_w_here / 2.0 / spread.to_radians().sin();
        let start = attach.add(dir.scale(offset));
        let mut len = h * r.uniform(0.12, 0.34);
        // Keep the tip inside the photo and above the pot.
        let (xmin, xmax, ymin, ymax) = (0.03 * w, 0.97 * w, 0.03 * h, pot_top - 0.02 * h);
        if dir.x > 0.0 {
            len = len.min((xmax - start.x) / dir.x);
        } else if dir.x < 0.0 {
            len = len.min((xmin - start.x) / dir.x);
        }
        if dir.y < 0.0 {
            len = len.min((ymin - start.y) / dir.y);
        } else if dir.y > 0.0 {
            len = len.min((ymax - start.y) / dir.y);
        }
        if len < 0.12 * h {
            continue;
        }
        let tip = start.add(dir.scale(len));
        let clear = sides.iter().all(|&(s0, s1, w1)| {
            let apart = segment_distance(start, tip, s0, s1) > (width + w1) / 2.0 + 4.0 * s;
            let other_dir = s1.sub(s0);
            let distinct = undirected_angle_diff(dir, other_dir) >= 12.0 || {
                let mid = start.add(tip).scale(0.5);
                let n = other_dir.perp().scale(1.0 / other_dir.len());
                mid.sub(s0).dot(n).abs() >= 0.05 * h
            };
            apart && distinct
        });
        if !clear {
            continue;
        }
        sides.push((start, tip, width));
        let colour = bark(&mut r);
        shapes.push(Shape::Stroke(Stroke { a: attach, b: tip, wa: width, wb: width * 0.8, colour }));
        truth.push(TrueBranch {
            kind: BranchKind::Side,
            start: start.point(),
            end: tip.point(),
            width_px: width * 0.9,
        });
    }

    // The pot, over the stem's foot: a trapezoid body and a wider rim.
    let pot_colour = match r.below(3) {
        0 => hsv(r.uniform(12.0, 24.0), r.uniform(0.45, 0.7), r.uniform(0.4, 0.6)),
        1 => hsv(r.uniform(0.0, 360.0), r.uniform(0.05, 0.2), r.uniform(0.12, 0.28)),
        _ => hsv(r.uniform(0.0, 360.0), r.uniform(0.0, 0.1), r.uniform(0.35, 0.55)),
    };
    let pot_colour = linear(pot_colour);
    let rim_colour = times(pot_colour, r.uniform(0.85, 1.2));
    let body_top = pot_top + rim_h;
    let body = vec![
        V2::new(stem_x - pot_wt / 2.0, body_top),
        V2::new(stem_x + pot_wt / 2.0, body_top),
        V2::new(stem_x + pot_wb / 2.0, pot_bottom),
        V2::new(stem_x - pot_wb / 2.0, pot_bottom),
    ];
    let rim = vec![
        V2::new(stem_x - rim_w / 2.0, pot_top),
        V2::new(stem_x + rim_w / 2.0, pot_top),
        V2::new(stem_x + rim_w / 2.0, body_top),
        V2::new(stem_x - rim_w / 2.0, body_top),
    ];
    for (a, b) in [(rim[0], rim[1]), (rim[3], rim[2]), (body[1], body[2]), (body[0], body[3])] {
        edge(EdgeKind::Pot, a, b);
    }
    shapes.push(Shape::Polygon(Polygon::new(body, pot_colour, stem_x, pot_wt / 2.0)));
    shapes.push(Shape::Polygon(Polygon::new(rim, rim_colour, stem_x, rim_w / 2.0)));

    // Leaves near the tips, a few along the stem, some lying across a branch.
    let mut leaves: Vec<Leaf> = Vec::new();
    let mut leaf_at = |r: &mut SplitMix64, base: V2, dir: V2, reach: f64| {
        let length = h * r.uniform(0.045, 0.085);
        let semi_major = length / 2.0;
        let semi_minor = semi_major * r.uniform(0.35, 0.5);
        let colour = leaf_colour(r);
        leaves.push(Leaf { centre: base.add(dir.scale(semi_major * reach)), dir, semi_major, semi_minor, colour });
    };
    for b in &truth {
        let (start, end) = (V2::new(b.start.x, b.start.y), V2::new(b.end.x, b.end.y));
        let axis = end.sub(start);
        let d = axis.scale(1.0 / axis.len());
        let (near_tip, across) = match b.kind {
            BranchKind::Stem => (r.between(2, 3), r.between(0, 2)),
            BranchKind::Side => (r.between(1, 3), u32::from(r.chance(0.25))),
        };
        for _ in 0..near_tip {
            let base = start.add(axis.scale(r.uniform(0.72, 1.0)));
            let dir = d.rotate(r.sign() * r.uniform(30.0, 70.0));
            leaf_at(&mut r, base, dir, 0.92);
        }
        if r.chance(0.6) {
            let (dir, reach) = (d.rotate(r.uniform(-15.0, 15.0)), r.uniform(0.6, 0.95));
            leaf_at(&mut r, end, dir, reach);
        }
        for _ in 0..across {
            let base = start.add(axis.scale(r.uniform(0.35, 0.65)));
            let (dir, reach) = (d.rotate(r.sign() * r.uniform(65.0, 90.0)), r.uniform(-0.2, 0.3));
            leaf_at(&mut r, base, dir, reach);
        }
    }
    limit_hidden(&truth, &mut leaves);
    shapes.extend(leaves.into_iter().map(Shape::Leaf));

    let noise_sigma = r.uniform(2.0, 4.0);
    let jpeg_quality = r.between(75, 92) as u8;
    let layout = Layout { width: spec.width as usize, height: spec.height as usize, wall, light, shapes, noise_sigma };
    let truth = GroundTruth {
        index: spec.index,
        seed: spec.seed,
        width: spec.width,
        height: spec.height,
        count: truth.len(),
        branches: truth,
        non_plant_edges: edges,
        noise_sigma,
        jpeg_quality,
    };
    (layout, truth)
}

/// Share of `b`'s axis (sampled at 200 points) inside any of `leaves`.
fn hidden_fraction(b: &TrueBranch, leaves: &[Leaf]) -> f64 {
    const SAMPLES: usize = 200;
    let (start, end) = (V2::new(b.start.x, b.start.y), V2::new(b.end.x, b.end.y));
    let hidden = (0..SAMPLES)
        .filter(|&i| {
            let p = start.add(end.sub(start).scale((i as f64 + 0.5) / SAMPLES as f64));
            leaves.iter().any(|l| l.contains(p))
        })
        .count();
    hidden as f64 / SAMPLES as f64
}

/// Drops leaves, worst first, until no segment is more than [`MAX_HIDDEN_FRACTION`] hidden.
fn limit_hidden(truth: &[TrueBranch], leaves: &mut Vec<Leaf>) {
    for b in truth {
        while hidden_fraction(b, leaves) > MAX_HIDDEN_FRACTION {
            let worst = (0..leaves.len())
                .max_by(|&i, &j| {
                    let hi = hidden_fraction(b, std::slice::from_ref(&leaves[i]));
                    let hj = hidden_fraction(b, std::slice::from_ref(&leaves[j]));
                    hi.total_cmp(&hj).then(j.cmp(&i))
                })
                .expect("something hides the segment");
            leaves.remove(worst);
        }
    }
}

/// Serde for [`Point`] as `[x, y]`.
mod xy {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use plantbranch::pipeline::definitions::Point;

    pub fn serialize<S: Serializer>(p: &Point, s: S) -> Result<S::Ok, S::Error> {
        [p.x, p.y].serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Point, D::Error> {
        let [x, y] = <[f64; 2]>::deserialize(d)?;
        Ok(Point::new(x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_are_a_prefix_of_longer_sets() {
        let short = scene_specs(5, 2013, SizeSet::Small);
        let long = scene_specs(12, 2013, SizeSet::Small);
        assert_eq!(short[..], long[..5]);
        let all = scene_specs(20, 2013, SizeSet::All);
        assert_eq!((all[9].width, all[9].height), LARGE_SIZES[0]);
        assert_eq!((all[19].width, all[19].height), LARGE_SIZES[1]);
        assert_eq!(all[3], long[3]);
    }

    #[test]
    fn ground_truth_respects_its_rules() {
        for spec in scene_specs(40, 7, SizeSet::Small) {
            let scene = Scene::generate(&spec);
            let t = &scene.truth;
            assert_eq!(t.count, t.branches.len());
            assert!((3..=8).contains(&t.count), "scene {} has {} segments", spec.index, t.count);
            assert_eq!(t.branches[0].kind, BranchKind::Stem);
            let h = f64::from(t.height);
            for b in &t.branches {
                assert!(b.length_px() >= 0.12 * h - 1e-9);
                assert!(b.width_px > 0.0);
                for p in [b.start, b.end] {
                    assert!(p.x >= 0.0 && p.x < f64::from(t.width) && p.y >= 0.0 && p.y < h);
                }
                if b.kind == BranchKind::Side {
                    let from_vertical = (b.angle_deg() - 90.0).abs();
                    assert!(from_vertical <= 76.0 + 1e-9, "{from_vertical}");
                }
            }
        }
    }

    #[test]
    fn leaves_hide_at_most_the_limit() {
        for spec in scene_specs(30, 11, SizeSet::Small) {
            let scene = Scene::generate(&spec);
            let leaves: Vec<Leaf> = scene
                .layout
                .shapes
                .iter()
                .filter_map(|s| if let Shape::Leaf(l) = s { Some(l.clone()) } else { None })
                .collect();
            assert!(!leaves.is_empty());
            for b in &scene.truth.branches {
                assert!(hidden_fraction(b, &leaves) <= MAX_HIDDEN_FRACTION);
            }
        }
    }

    #[test]
    fn darker_light_is_darker_and_branches_are_darker_than_the_wall() {
        let spec = SceneSpec { index: 0, seed: 99, width: 384, height: 512 };
        let scene = Scene::generate(&spec);
        let photos = scene.photographs(&[1.0, 0.35]);
        let mean = |img: &RgbImage| img.as_raw().iter().map(|&v| f64::from(v)).sum::<f64>() / img.as_raw().len() as f64;
        assert!(mean(&photos[1].image) < mean(&photos[0].image) * 0.8);
        let grey = |img: &RgbImage, p: Point| {
            let px = img.get_pixel(p.x.round() as u32, p.y.round() as u32).0;
            f64::from(px[0]) * 0.299 + f64::from(px[1]) * 0.587 + f64::from(px[2]) * 0.114
        };
        let stem = &scene.truth.branches[0];
        let mid = Point::new((stem.start.x + stem.end.x) / 2.0, (stem.start.y + stem.end.y) / 2.0);
        let beside = Point::new(mid.x + 30.0, mid.y);
        assert!(grey(&photos[0].image, mid) + 20.0 < grey(&photos[0].image, beside));
    }

    #[test]
    fn hsv_primaries() {
        assert_eq!(hsv(0.0, 1.0, 1.0), [1.0, 0.0, 0.0]);
        assert_eq!(hsv(120.0, 1.0, 1.0), [0.0, 1.0, 0.0]);
        assert_eq!(hsv(240.0, 1.0, 0.5), [0.0, 0.0, 0.5]);
    }
}
