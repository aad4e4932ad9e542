//! The drawing toolkit the scene families share: a canvas of linear RGB albedo with a label layer
//! (which branch, if any, is on top at each pixel), shapes drawn with coverage anti-aliasing
//! (tapered polyline strokes with bark shading and texture, leaves of a few shapes, convex
//! polygons, soft blobs), a Gaussian blur, and the camera that photographs the canvas.
//!
//! Coverage of a pixel is `clamp(0.5 − d, 0, 1)` for the signed distance `d` in pixels from the
//! shape's outline (as in [`scene`](crate::scene)). A stroke's coverage is the maximum over its
//! segments, so the joints of a polyline are not drawn twice.

use image::{ImageFormat, RgbImage};
use rayon::prelude::*;

use crate::rng::SplitMix64;
use crate::scene::{LUT_SIZE, Photo, Rgb, V2, encode_jpeg, outward_edges, point_segment_distance, srgb_lut};

/// What is on top at a pixel: nothing woody, an occluder (leaf, pot, pole), or branch `k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Label {
    /// Background, or something drawn without a label.
    Background,
    /// Something that hides a branch (a leaf, a pot, a pole in front).
    Occluder,
    /// Branch `k` of the scene's ground truth.
    Branch(usize),
}

const LABEL_BACKGROUND: u32 = 0;
const LABEL_OCCLUDER: u32 = u32::MAX;

impl Label {
    fn code(self) -> u32 {
        match self {
            Label::Background => LABEL_BACKGROUND,
            Label::Occluder => LABEL_OCCLUDER,
            Label::Branch(k) => k as u32 + 1,
        }
    }

    fn from_code(code: u32) -> Label {
        match code {
            LABEL_BACKGROUND => Label::Background,
            LABEL_OCCLUDER => Label::Occluder,
            k => Label::Branch(k as usize - 1),
        }
    }
}

/// Linear RGB albedo, row-major, and the label on top at each pixel.
#[derive(Debug, Clone)]
pub struct Canvas {
    /// Pixels.
    pub width: usize,
    /// Pixels.
    pub height: usize,
    pixels: Vec<f32>,
    labels: Vec<u32>,
}

/// A tapered polyline: a branch, a pole, a wire. Width and colour are given per point and
/// interpolated between them; the ends are round.
#[derive(Debug, Clone)]
pub struct Stroke {
    /// The centreline.
    pub points: Vec<V2>,
    /// Width at each point, pixels.
    pub widths: Vec<f64>,
    /// Colour at each point (linear albedo).
    pub colours: Vec<Rgb>,
    /// Darkening towards the edges, 0–1 (a lit cylinder: 0.2 for bark, 0 for a flat wire).
    pub shading: f64,
    /// Amplitude of the bark texture (multiplicative value noise along the stroke), 0–1.
    pub texture: f64,
    /// Seed of the texture.
    pub seed: u64,
}

/// The outline of a leaf blade along its axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeafShape {
    /// An ellipse.
    Elliptic,
    /// Narrow and pointed at both ends.
    Lanceolate,
    /// Widest near the base, pointed at the tip.
    Ovate,
    /// Nearly round.
    Round,
}

/// A leaf blade, from its base along `dir`.
#[derive(Debug, Clone, Copy)]
pub struct Leaf {
    /// Where the blade starts.
    pub base: V2,
    /// Unit direction from base to tip.
    pub dir: V2,
    /// Base to tip, pixels.
    pub length: f64,
    /// Widest width, pixels.
    pub width: f64,
    /// Outline.
    pub shape: LeafShape,
    /// Linear albedo.
    pub colour: Rgb,
    /// Brightness of the midrib relative to the blade (1 = none drawn).
    pub midrib: f64,
    /// Seed of the blade's mottle.
    pub seed: u64,
}

impl Leaf {
    /// The blade's half width at `u` ∈ [0, 1] from base to tip, relative to its widest half width.
    fn profile(&self, u: f64) -> f64 {
        if !(0.0..=1.0).contains(&u) {
            return 0.0;
        }
        let e = (4.0 * u * (1.0 - u)).sqrt();
        match self.shape {
            LeafShape::Elliptic => e,
            LeafShape::Lanceolate => 4.0 * u * (1.0 - u),
            LeafShape::Ovate => (e * (1.35 - 0.7 * u)).min(1.0) * (1.0 - u).sqrt().min(1.0),
            LeafShape::Round => e.sqrt(),
        }
    }
}

fn coverage(d: f64) -> f32 {
    (0.5 - d).clamp(0.0, 1.0) as f32
}

/// Pixel rectangle `[x0, x1) × [y0, y1)` around the box `lo`–`hi` grown by `pad`, clipped.
fn pixel_box(lo: V2, hi: V2, pad: f64, width: usize, height: usize) -> (usize, usize, usize, usize) {
    let cx = |v: f64| v.clamp(0.0, width as f64) as usize;
    let cy = |v: f64| v.clamp(0.0, height as f64) as usize;
    (cx((lo.x - pad).floor()), cx((hi.x + pad).ceil() + 1.0), cy((lo.y - pad).floor()), cy((hi.y + pad).ceil() + 1.0))
}

fn bounds_of(points: &[V2]) -> (V2, V2) {
    points
        .iter()
        .fold((V2::new(f64::INFINITY, f64::INFINITY), V2::new(f64::NEG_INFINITY, f64::NEG_INFINITY)), |(lo, hi), p| {
            (V2::new(lo.x.min(p.x), lo.y.min(p.y)), V2::new(hi.x.max(p.x), hi.y.max(p.y)))
        })
}

/// Smooth value noise in about [−1, 1] at `t` (lattice spacing 1), from `seed`.
pub fn value_noise(seed: u64, t: f64) -> f64 {
    let i = t.floor();
    let f = t - i;
    let at = |k: f64| SplitMix64::stream(seed, k as i64 as u64).next_f64() * 2.0 - 1.0;
    let s = f * f * (3.0 - 2.0 * f);
    at(i) + (at(i + 1.0) - at(i)) * s
}

/// Smooth 2-D value noise in about [−1, 1] at (x, y) (lattice spacing 1), from `seed`.
pub fn value_noise_2d(seed: u64, x: f64, y: f64) -> f64 {
    let (ix, iy) = (x.floor(), y.floor());
    let (fx, fy) = (x - ix, y - iy);
    let at = |i: f64, j: f64| {
        let key =
            (i as i64 as u64).wrapping_mul(0x9E37_79B9) ^ (j as i64 as u64).wrapping_mul(0x85EB_CA6B).rotate_left(29);
        SplitMix64::stream(seed, key).next_f64() * 2.0 - 1.0
    };
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let top = at(ix, iy) + (at(ix + 1.0, iy) - at(ix, iy)) * sx;
    let bottom = at(ix, iy + 1.0) + (at(ix + 1.0, iy + 1.0) - at(ix, iy + 1.0)) * sx;
    top + (bottom - top) * sy
}

/// A surface's texture at (x, y): 1 + blotches over `blotch_px` of amplitude `blotch` + grain
/// over 2 px of amplitude `grain` (plaster, paint, a pot's clay).
pub fn surface_texture(seed: u64, x: f64, y: f64, blotch_px: f64, blotch: f64, grain: f64) -> f64 {
    1.0 + blotch * value_noise_2d(seed, x / blotch_px, y / blotch_px)
        + grain * value_noise_2d(seed ^ 0xA5, x / 2.0, y / 2.0)
}

impl Canvas {
    /// A canvas filled with `colour`, all background.
    pub fn new(width: usize, height: usize, colour: Rgb) -> Canvas {
        let mut pixels = vec![0f32; width * height * 3];
        pixels.par_chunks_mut(3).for_each(|px| px.copy_from_slice(&colour));
        Canvas { width, height, pixels, labels: vec![LABEL_BACKGROUND; width * height] }
    }

    /// Paints every pixel with `colour(x, y)` (rows in parallel), labels unchanged.
    pub fn fill_with(&mut self, colour: &(dyn Fn(f64, f64) -> Rgb + Sync)) {
        let w = self.width;
        self.pixels.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
            for (x, px) in row.chunks_exact_mut(3).enumerate() {
                px.copy_from_slice(&colour(x as f64, y as f64));
            }
        });
    }

    /// Paints `colour(x, y, old)` with alpha `alpha(x, y)` over the rows `y0..y1`.
    pub fn blend_rows(
        &mut self,
        y0: usize,
        y1: usize,
        paint: &(dyn Fn(f64, f64) -> (f32, Rgb) + Sync),
        label: Option<Label>,
    ) {
        let (w, y1) = (self.width, y1.min(self.height));
        if y0 >= y1 {
            return;
        }
        self.pixels[y0 * w * 3..y1 * w * 3]
            .par_chunks_mut(w * 3)
            .zip(self.labels[y0 * w..y1 * w].par_chunks_mut(w))
            .enumerate()
            .for_each(|(dy, (row, labels))| {
                let y = (y0 + dy) as f64;
                for (x, (px, l)) in row.chunks_exact_mut(3).zip(labels.iter_mut()).enumerate() {
                    let (a, c) = paint(x as f64, y);
                    if a > 0.0 {
                        for k in 0..3 {
                            px[k] += (c[k] - px[k]) * a;
                        }
                        if let Some(label) = label
                            && a >= 0.5
                        {
                            *l = label.code();
                        }
                    }
                }
            });
    }

    /// The label on top at pixel (x, y); background outside the canvas.
    pub fn label_at(&self, x: f64, y: f64) -> Label {
        let (xi, yi) = (x.round(), y.round());
        if xi < 0.0 || yi < 0.0 || xi >= self.width as f64 || yi >= self.height as f64 {
            return Label::Background;
        }
        Label::from_code(self.labels[yi as usize * self.width + xi as usize])
    }

    /// The linear albedo at pixel (x, y) (clamped to the canvas).
    #[cfg(test)]
    pub fn albedo_at(&self, x: usize, y: usize) -> Rgb {
        let i = (y.min(self.height - 1) * self.width + x.min(self.width - 1)) * 3;
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]]
    }

    /// Blends a coverage patch (`x0`, `y0`, `pw` wide) with per-pixel colours into the canvas.
    fn blend_patch(&mut self, x0: usize, y0: usize, pw: usize, patch: &[(f32, Rgb)], label: Label) {
        for (i, &(a, c)) in patch.iter().enumerate() {
            if a <= 0.0 {
                continue;
            }
            let (x, y) = (x0 + i % pw, y0 + i / pw);
            let p = y * self.width + x;
            for (v, ck) in self.pixels[p * 3..p * 3 + 3].iter_mut().zip(c) {
                *v += (ck - *v) * a;
            }
            if a >= 0.5 {
                self.labels[p] = label.code();
            }
        }
    }

    /// Draws a tapered polyline stroke, labelling its pixels (coverage ≥ ½) `label`.
    pub fn draw_stroke(&mut self, stroke: &Stroke, label: Label) {
        let n = stroke.points.len();
        assert!(n >= 2 && stroke.widths.len() == n && stroke.colours.len() == n, "a stroke needs ≥ 2 points");
        let max_w = stroke.widths.iter().copied().fold(0.0, f64::max);
        let (lo, hi) = bounds_of(&stroke.points);
        let (x0, x1, y0, y1) = pixel_box(lo, hi, max_w / 2.0 + 2.0, self.width, self.height);
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let pw = x1 - x0;
        // Per pixel: coverage, the across position (−1…1), the arc length, the segment and its t.
        let mut best = vec![(0f32, 0f64, 0f64, 0usize, 0f64); pw * (y1 - y0)];
        let mut arc = 0.0;
        for i in 0..n - 1 {
            let (a, b) = (stroke.points[i], stroke.points[i + 1]);
            let (wa, wb) = (stroke.widths[i], stroke.widths[i + 1]);
            let ab = b.sub(a);
            let len = ab.len();
            if len < 1e-9 {
                continue;
            }
            let dir = ab.scale(1.0 / len);
            let (slo, shi) = bounds_of(&[a, b]);
            let (sx0, sx1, sy0, sy1) = pixel_box(slo, shi, wa.max(wb) / 2.0 + 2.0, self.width, self.height);
            for y in sy0..sy1 {
                for x in sx0..sx1 {
                    let rel = V2::new(x as f64, y as f64).sub(a);
                    let t = (rel.dot(dir) / len).clamp(0.0, 1.0);
                    let across = rel.dot(dir.perp());
                    let d = point_segment_distance(V2::new(x as f64, y as f64), a, b);
                    let w = wa + (wb - wa) * t;
                    let c = coverage(d - w / 2.0);
                    let cell = &mut best[(y - y0) * pw + (x - x0)];
                    if c > cell.0 {
                        *cell = (c, (across / (w / 2.0).max(0.5)).clamp(-1.0, 1.0), arc + t * len, i, t);
                    }
                }
            }
            arc += len;
        }
        let patch: Vec<(f32, Rgb)> = best
            .iter()
            .map(|&(c, q, s, i, t)| {
                if c <= 0.0 {
                    return (0.0, [0.0; 3]);
                }
                let (ca, cb) = (stroke.colours[i], stroke.colours[i + 1]);
                let base: Rgb = std::array::from_fn(|k| ca[k] + (cb[k] - ca[k]) * t as f32);
                let grain = value_noise(stroke.seed, s / 3.0) + 0.5 * value_noise(stroke.seed ^ 1, s / 1.3 + 3.0 * q);
                let k = (1.0 - stroke.shading * q * q - 0.3 * stroke.shading * q) * (1.0 + stroke.texture * grain);
                (c, base.map(|v| (f64::from(v) * k.max(0.0)).min(1.0) as f32))
            })
            .collect();
        self.blend_patch(x0, y0, pw, &patch, label);
    }

    /// Draws a leaf blade (an occluder).
    pub fn draw_leaf(&mut self, leaf: &Leaf) {
        let tip = leaf.base.add(leaf.dir.scale(leaf.length));
        let (lo, hi) = bounds_of(&[leaf.base, tip]);
        let (x0, x1, y0, y1) = pixel_box(lo, hi, leaf.width / 2.0 + 2.0, self.width, self.height);
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let pw = x1 - x0;
        let half = leaf.width / 2.0;
        let mut patch = Vec::with_capacity(pw * (y1 - y0));
        for y in y0..y1 {
            for x in x0..x1 {
                let rel = V2::new(x as f64, y as f64).sub(leaf.base);
                let along = rel.dot(leaf.dir);
                let across = rel.dot(leaf.dir.perp());
                let u = along / leaf.length;
                let hw = half * leaf.profile(u);
                // Inside: the distance to the side outline; beyond the ends: to the end.
                let d = (across.abs() - hw).max(-along).max(along - leaf.length);
                let c = coverage(d);
                let v = (across / half.max(0.5)).clamp(-1.0, 1.0);
                // Lit on one side of the midrib, a little darker towards the tip, a faint mottle.
                let mut k =
                    (0.92 + 0.1 * v) * (1.04 - 0.1 * u) * (1.0 + 0.06 * value_noise(leaf.seed, along / 2.5 + 7.0 * v));
                if leaf.midrib != 1.0 && across.abs() < 0.6 && (0.05..0.9).contains(&u) {
                    k *= leaf.midrib;
                }
                patch.push((c, leaf.colour.map(|ch| (f64::from(ch) * k).min(1.0) as f32)));
            }
        }
        self.blend_patch(x0, y0, pw, &patch, Label::Occluder);
    }

    /// Fills a convex polygon (vertices in order) with horizontal cylinder shading about
    /// `centre_x` ± `half_width`, as an occluder.
    pub fn fill_convex(&mut self, vertices: &[V2], colour: Rgb, centre_x: f64, half_width: f64) {
        let edges = outward_edges(vertices);
        let (lo, hi) = bounds_of(vertices);
        let (x0, x1, y0, y1) = pixel_box(lo, hi, 2.0, self.width, self.height);
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let pw = x1 - x0;
        let mut patch = Vec::with_capacity(pw * (y1 - y0));
        for y in y0..y1 {
            for x in x0..x1 {
                let p = V2::new(x as f64, y as f64);
                let d = edges.iter().map(|&(a, nrm)| p.sub(a).dot(nrm)).fold(f64::NEG_INFINITY, f64::max);
                let u = ((p.x - centre_x) / half_width).clamp(-1.0, 1.0);
                patch.push((coverage(d), colour.map(|c| (f64::from(c) * (1.0 - 0.35 * u * u + 0.08 * u)) as f32)));
            }
        }
        self.blend_patch(x0, y0, pw, &patch, Label::Occluder);
    }

    /// A soft elliptic blob (foliage far away, a cloud): alpha `opacity` inside, fading over
    /// `soft_px` at the edge; no label.
    pub fn draw_blob(&mut self, centre: V2, rx: f64, ry: f64, colour: Rgb, opacity: f64, soft_px: f64) {
        let r = rx.max(ry) + soft_px;
        let y0 = (centre.y - r).floor().max(0.0) as usize;
        let y1 = ((centre.y + r).ceil() + 1.0).max(0.0) as usize;
        let paint = move |x: f64, y: f64| {
            let (u, v) = ((x - centre.x) / rx, (y - centre.y) / ry);
            let f = (u * u + v * v).sqrt();
            let d = (f - 1.0) * rx.min(ry);
            (((0.5 - d / soft_px.max(1.0)).clamp(0.0, 1.0) * opacity) as f32, colour)
        };
        self.blend_rows(y0, y1, &paint, None);
    }

    /// Darkens the canvas where `shade` (a canvas of the same size, 1 = unshaded) is dark: each
    /// pixel is multiplied by `1 − strength · (1 − shade)`; labels unchanged.
    pub fn shade_by(&mut self, shade: &Canvas, strength: f64) {
        let k = strength as f32;
        self.pixels.par_iter_mut().zip(&shade.pixels).for_each(|(v, &s)| *v *= 1.0 - k * (1.0 - s));
    }

    /// Gaussian blur of the albedo with standard deviation `sigma_px` (separable, edges clamped).
    pub fn blur(&mut self, sigma_px: f64) {
        self.pixels = blurred(&self.pixels, self.width, self.height, sigma_px);
    }
}

/// A separable Gaussian blur of an RGB float image, edges clamped.
fn blurred(pixels: &[f32], width: usize, height: usize, sigma_px: f64) -> Vec<f32> {
    if sigma_px < 0.2 {
        return pixels.to_vec();
    }
    let radius = (3.0 * sigma_px).ceil() as isize;
    let kernel: Vec<f32> =
        (-radius..=radius).map(|i| (-(i * i) as f64 / (2.0 * sigma_px * sigma_px)).exp() as f32).collect();
    let sum: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
    let (w, h) = (width as isize, height as isize);
    let mut rows = vec![0f32; pixels.len()];
    rows.par_chunks_mut(width * 3).enumerate().for_each(|(y, out)| {
        let src = &pixels[y * width * 3..(y + 1) * width * 3];
        for x in 0..w {
            let mut acc = [0f32; 3];
            for (j, k) in kernel.iter().enumerate() {
                let xx = (x + j as isize - radius).clamp(0, w - 1) as usize;
                for c in 0..3 {
                    acc[c] += k * src[xx * 3 + c];
                }
            }
            out[x as usize * 3..x as usize * 3 + 3].copy_from_slice(&acc);
        }
    });
    let mut out = vec![0f32; pixels.len()];
    out.par_chunks_mut(width * 3).enumerate().for_each(|(y, dst)| {
        for x in 0..width {
            let mut acc = [0f32; 3];
            for (j, k) in kernel.iter().enumerate() {
                let yy = (y as isize + j as isize - radius).clamp(0, h - 1) as usize;
                for c in 0..3 {
                    acc[c] += k * rows[(yy * width + x) * 3 + c];
                }
            }
            dst[x * 3..x * 3 + 3].copy_from_slice(&acc);
        }
    });
    out
}

/// What the camera does to the scene: white balance, an illumination gradient and vignette,
/// defocus blur, sensor noise (the same absolute σ at every light level, so dark photos are
/// noisier) and JPEG compression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Per-channel gain (R, G, B) of a wrong white balance, ≈ 1.
    pub white_balance: [f64; 3],
    /// Illumination gradient across x and y (relative change edge to edge).
    pub gradient: (f64, f64),
    /// Darkening at the corners, 0–1.
    pub vignette: f64,
    /// Gaussian defocus, pixels (at the photo's resolution).
    pub blur_sigma_px: f64,
    /// Sensor noise, standard deviation in 8-bit levels.
    pub noise_sigma: f64,
    /// JPEG quality, 1–100.
    pub jpeg_quality: u8,
}

impl Camera {
    /// A camera drawn at random: white balance ±12 % per channel, gradients ±0.3, vignette ≤ 0.3,
    /// blur 0–1.2 px (at 512 px height, times `scale`), noise σ 1.5–5, JPEG quality 60–92.
    pub fn random(r: &mut SplitMix64, scale: f64) -> Camera {
        let warm = r.uniform(-0.12, 0.12);
        Camera {
            white_balance: [1.0 + warm, 1.0 + r.uniform(-0.04, 0.04), 1.0 - warm],
            gradient: (r.uniform(-0.3, 0.3), r.uniform(-0.3, 0.3)),
            vignette: r.uniform(0.0, 0.3),
            blur_sigma_px: if r.chance(0.6) { r.uniform(0.3, 1.2) * scale } else { 0.0 },
            noise_sigma: r.uniform(1.5, 5.0),
            jpeg_quality: r.between(60, 92) as u8,
        }
    }

    /// Photographs `canvas` at `light` (a multiplier of linear intensity); the noise is drawn from
    /// `seed` and the light level.
    pub fn photograph(&self, canvas: &Canvas, light: f64, seed: u64) -> Photo {
        let (w, h) = (canvas.width, canvas.height);
        let sharp = blurred(&canvas.pixels, w, h, self.blur_sigma_px);
        let lut = srgb_lut();
        let norm = 1.0 + self.gradient.0.abs() / 2.0 + self.gradient.1.abs() / 2.0;
        let gain = self.white_balance.map(|g| (g * light / norm) as f32);
        let noise_seed = crate::rng::derive_seed(seed, light.to_bits());
        let sigma = self.noise_sigma as f32;
        let mut out = vec![0u8; w * h * 3];
        out.par_chunks_mut(w * 3).zip(sharp.par_chunks(w * 3)).enumerate().for_each(|(y, (row, src))| {
            let mut rng = SplitMix64::stream(noise_seed, y as u64);
            let v = y as f64 / h as f64 - 0.5;
            for (x, (dst, px)) in row.chunks_exact_mut(3).zip(src.chunks_exact(3)).enumerate() {
                let u = x as f64 / w as f64 - 0.5;
                let field =
                    (1.0 + self.gradient.0 * u + self.gradient.1 * v - self.vignette * 2.0 * (u * u + v * v)) as f32;
                for c in 0..3 {
                    let pos = (px[c] * gain[c] * field).clamp(0.0, 1.0) * (LUT_SIZE - 1) as f32;
                    let i = (pos as usize).min(LUT_SIZE - 2);
                    let value = lut[i] + (lut[i + 1] - lut[i]) * (pos - i as f32) + sigma * rng.normal() as f32;
                    dst[c] = (value.clamp(0.0, 255.0) + 0.5) as u8;
                }
            }
        });
        let raw = RgbImage::from_raw(w as u32, h as u32, out).expect("buffer matches its size");
        let jpeg = encode_jpeg(&raw, self.jpeg_quality);
        let image = image::load_from_memory_with_format(&jpeg, ImageFormat::Jpeg)
            .expect("a JPEG we just encoded decodes")
            .into_rgb8();
        Photo { light, jpeg, image }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stroke_labels_its_pixels_and_tapers() {
        let mut c = Canvas::new(40, 40, [0.8; 3]);
        let stroke = Stroke {
            points: vec![V2::new(5.0, 20.0), V2::new(35.0, 20.0)],
            widths: vec![8.0, 2.0],
            colours: vec![[0.1; 3]; 2],
            shading: 0.0,
            texture: 0.0,
            seed: 1,
        };
        c.draw_stroke(&stroke, Label::Branch(3));
        assert_eq!(c.label_at(6.0, 23.0), Label::Branch(3), "wide at the start");
        assert_eq!(c.label_at(33.0, 23.0), Label::Background, "narrow at the end");
        assert_eq!(c.label_at(33.0, 20.0), Label::Branch(3));
        assert!((c.albedo_at(20, 20)[0] - 0.1).abs() < 1e-6);
        assert!((c.albedo_at(20, 30)[0] - 0.8).abs() < 1e-6);
        c.draw_leaf(&Leaf {
            base: V2::new(20.0, 10.0),
            dir: V2::new(0.0, 1.0),
            length: 20.0,
            width: 8.0,
            shape: LeafShape::Elliptic,
            colour: [0.2, 0.5, 0.1],
            midrib: 1.0,
            seed: 2,
        });
        assert_eq!(c.label_at(20.0, 20.0), Label::Occluder);
    }

    #[test]
    fn blur_keeps_the_mean_and_the_camera_is_deterministic() {
        let mut c = Canvas::new(32, 32, [0.2; 3]);
        c.draw_blob(V2::new(16.0, 16.0), 6.0, 6.0, [0.9; 3], 1.0, 1.0);
        let before: f32 = c.pixels.iter().sum();
        c.blur(2.0);
        let after: f32 = c.pixels.iter().sum();
        assert!((before - after).abs() / before < 0.01);
        let cam = Camera::random(&mut SplitMix64::new(5), 1.0);
        assert_eq!(cam.photograph(&c, 0.6, 9).jpeg, cam.photograph(&c, 0.6, 9).jpeg);
    }
}
