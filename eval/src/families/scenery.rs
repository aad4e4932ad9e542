//! What the families draw around their plants: indoor walls with door frames and shelves, pots,
//! sky with clouds and a horizon, grass, brick walls, poles, wires, foliage on branches, and
//! drawing the planned branches themselves.

use super::Drawn;
use super::draw::{Camera, Canvas, Label, Leaf, LeafShape, Stroke, surface_texture, value_noise};
use super::growth::{Planned, arc_length, at_arc};
use crate::rng::SplitMix64;
use crate::scene::{Rgb, V2, hsv, linear, times};

/// A bark colour: brown to green-brown (hue 20–70°) or grey bark, of value `v`.
pub fn bark(r: &mut SplitMix64, v: f64) -> Rgb {
    if r.chance(0.25) {
        linear(hsv(r.uniform(20.0, 60.0), r.uniform(0.05, 0.18), v * r.uniform(0.9, 1.15)))
    } else {
        linear(hsv(r.uniform(18.0, 70.0), r.uniform(0.3, 0.65), v * r.uniform(0.85, 1.15)))
    }
}

/// A leaf green of value about `v`.
pub fn leaf_green(r: &mut SplitMix64, hue: f64, v: f64) -> Rgb {
    linear(hsv(hue + r.uniform(-10.0, 10.0), r.uniform(0.45, 0.8), (v * r.uniform(0.8, 1.2)).min(0.8)))
}

/// Share of the side branches that grow behind their parent (drawn before every other branch).
pub const BEHIND_SHARE: f64 = 0.25;

/// Draws every planned branch, each labelled with its index: first [`BEHIND_SHARE`] of the side
/// branches (chosen by `seed`), which their parents then cover where they cross, then the others,
/// parents before children.
pub fn draw_plants(canvas: &mut Canvas, plants: &[Planned], texture: f64, seed: u64) {
    let behind =
        |k: usize| plants[k].parent.is_some() && SplitMix64::stream(seed ^ 0xB0, k as u64).chance(BEHIND_SHARE);
    let order = (0..plants.len()).filter(|&k| behind(k)).chain((0..plants.len()).filter(|&k| !behind(k)));
    for k in order {
        let p = &plants[k];
        let stroke = Stroke {
            points: p.points.clone(),
            widths: p.widths.clone(),
            colours: p.colours.clone(),
            shading: 0.22,
            texture,
            seed: crate::rng::derive_seed(seed, k as u64),
        };
        canvas.draw_stroke(&stroke, Label::Branch(k));
    }
}

/// The soft shadow of `plants` cast on the wall behind, offset by `offset` and blurred over
/// `blur_px`, darkening it by up to `strength` (a lamp or window to one side): drawn before them.
pub fn cast_shadow(canvas: &mut Canvas, plants: &[Planned], offset: V2, blur_px: f64, strength: f64) {
    let mut shade = Canvas::new(canvas.width, canvas.height, [1.0; 3]);
    for p in plants {
        let stroke = Stroke {
            points: p.points.iter().map(|q| q.add(offset)).collect(),
            widths: p.widths.clone(),
            colours: vec![[0.0; 3]; p.points.len()],
            shading: 0.0,
            texture: 0.0,
            seed: 0,
        };
        shade.draw_stroke(&stroke, Label::Background);
    }
    shade.blur(blur_px);
    canvas.shade_by(&shade, strength);
}

/// The end every family's drawing shares: the plants (bark texture of an amplitude drawn from
/// `texture`), then `over_plants` (a pot over the stems' feet), then the leaves of `foliage`; the
/// camera is drawn last.
pub fn finish(
    r: &mut SplitMix64,
    mut canvas: Canvas,
    plants: Vec<Planned>,
    texture: (f64, f64),
    over_plants: &dyn Fn(&mut SplitMix64, &mut Canvas),
    foliage: &dyn Fn(&mut SplitMix64) -> Foliage,
) -> Drawn {
    let amplitude = r.uniform(texture.0, texture.1);
    draw_plants(&mut canvas, &plants, amplitude, r.next_u64());
    over_plants(r, &mut canvas);
    let f = foliage(r);
    draw_foliage(r, &mut canvas, &plants, &f);
    let scale = canvas.height as f64 / crate::scene::REFERENCE_HEIGHT_PX;
    Drawn { canvas, plants, camera: Camera::random(r, scale) }
}

/// A lit indoor wall (hue, gradient) with, at random, a wall corner, a shelf, a door frame and a
/// table top below `table_y`: long straight edges that are not plant. Returns the wall colour.
pub fn draw_indoor(r: &mut SplitMix64, canvas: &mut Canvas, plant_x: f64, table_y: f64) -> Rgb {
    let (w, h) = (canvas.width as f64, canvas.height as f64);
    let wall = linear(hsv(r.uniform(20.0, 220.0), r.uniform(0.03, 0.18), r.uniform(0.62, 0.93)));
    let g = r.uniform(-0.15, 0.15);
    let (seed, blotch, grain) = (r.next_u64(), r.uniform(0.0, 0.06), r.uniform(0.0, 0.04));
    let blotch_px = h * r.uniform(0.05, 0.2);
    canvas.fill_with(&|x, y| {
        times(wall, (1.0 + g * (x / w - 0.5)) * surface_texture(seed, x, y, blotch_px, blotch, grain))
    });
    let full = |canvas: &mut Canvas, x0: f64, x1: f64, colour: Rgb| {
        canvas.blend_rows(
            0,
            canvas.height,
            &move |x, _| (((x - x0 + 0.5).min(x1 - x + 0.5)).clamp(0.0, 1.0) as f32, colour),
            None,
        );
    };
    if r.chance(0.3) {
        let xc = w * if r.chance(0.5) { r.uniform(0.05, 0.25) } else { r.uniform(0.75, 0.95) };
        let shade = times(wall, r.uniform(0.7, 0.9));
        if xc < plant_x { full(canvas, -10.0, xc, shade) } else { full(canvas, xc, w + 10.0, shade) }
    }
    if r.chance(0.45) {
        let fw = w * r.uniform(0.03, 0.06);
        let mut x0 = w * r.uniform(0.04, 0.9);
        for _ in 0..10 {
            if (x0 + fw / 2.0 - plant_x).abs() > 0.1 * w + fw {
                break;
            }
            x0 = w * r.uniform(0.04, 0.9);
        }
        let colour = if r.chance(0.5) {
            times(wall, r.uniform(0.75, 0.9))
        } else {
            linear(hsv(r.uniform(20.0, 40.0), r.uniform(0.3, 0.6), r.uniform(0.4, 0.7)))
        };
        full(canvas, x0, x0 + fw, colour);
    }
    if r.chance(0.4) {
        let y0 = h * r.uniform(0.15, 0.5);
        let thick = h * r.uniform(0.012, 0.025);
        let colour = linear(hsv(r.uniform(20.0, 45.0), r.uniform(0.1, 0.5), r.uniform(0.45, 0.85)));
        let shadow = times(wall, 0.7);
        canvas.blend_rows(
            0,
            canvas.height,
            &move |_, y| {
                let a = (y - y0 + 0.5).min(y0 + thick - y + 0.5).clamp(0.0, 1.0);
                let s = ((y - y0 - thick) / (0.02 * h)).clamp(0.0, 1.0);
                if a > 0.0 {
                    (a as f32, colour)
                } else if (0.0..1.0).contains(&s) {
                    ((0.6 * (1.0 - s)) as f32, shadow)
                } else {
                    (0.0, colour)
                }
            },
            None,
        );
    }
    if r.chance(0.6) {
        let colour = linear(hsv(r.uniform(15.0, 45.0), r.uniform(0.05, 0.5), r.uniform(0.3, 0.75)));
        canvas.blend_rows(0, canvas.height, &move |_, y| ((y - table_y + 0.5).clamp(0.0, 1.0) as f32, colour), None);
    }
    wall
}

/// A pot: a trapezoid body under a wider rim, centred at `x`, its rim's top at `top`.
#[derive(Debug, Clone, Copy)]
pub struct Pot {
    pub x: f64,
    pub top: f64,
    pub bottom: f64,
    pub rim_h: f64,
    pub top_w: f64,
    pub bottom_w: f64,
    pub rim_w: f64,
}

impl Pot {
    /// A pot of random shape at the bottom of a `w × h` photo, centred near the middle.
    pub fn random(r: &mut SplitMix64, w: f64, h: f64) -> Pot {
        let bottom = h * r.uniform(0.97, 1.02);
        let top = bottom - h * r.uniform(0.13, 0.2);
        let top_w = w * r.uniform(0.26, 0.42);
        Pot {
            x: w * r.uniform(0.42, 0.58),
            top,
            bottom,
            rim_h: h * r.uniform(0.02, 0.04),
            top_w,
            bottom_w: top_w * r.uniform(0.68, 0.85),
            rim_w: top_w * r.uniform(1.02, 1.1),
        }
    }

    /// At random, the soil seen over the rim (the camera a little above the pot): a dark
    /// ellipse at the rim's top, drawn before the plants so that the stems rise from it.
    pub fn draw_soil(&self, r: &mut SplitMix64, canvas: &mut Canvas) {
        if r.chance(0.6) {
            let soil = linear(hsv(r.uniform(15.0, 35.0), r.uniform(0.3, 0.6), r.uniform(0.1, 0.25)));
            let (rx, ry) = (self.rim_w / 2.0 * 0.96, self.rim_h * r.uniform(0.4, 1.0));
            canvas.draw_blob(V2::new(self.x, self.top + 1.0), rx, ry, soil, 1.0, 1.0);
        }
    }

    /// Draws the pot (terracotta, dark plastic or grey) and a dark soil line at its mouth.
    pub fn draw(&self, r: &mut SplitMix64, canvas: &mut Canvas) {
        let colour = linear(match r.below(3) {
            0 => hsv(r.uniform(12.0, 24.0), r.uniform(0.45, 0.7), r.uniform(0.4, 0.6)),
            1 => hsv(r.uniform(0.0, 360.0), r.uniform(0.05, 0.2), r.uniform(0.12, 0.28)),
            _ => hsv(r.uniform(0.0, 360.0), r.uniform(0.0, 0.1), r.uniform(0.35, 0.55)),
        });
        let body_top = self.top + self.rim_h;
        let body = [
            V2::new(self.x - self.top_w / 2.0, body_top),
            V2::new(self.x + self.top_w / 2.0, body_top),
            V2::new(self.x + self.bottom_w / 2.0, self.bottom),
            V2::new(self.x - self.bottom_w / 2.0, self.bottom),
        ];
        let rim = [
            V2::new(self.x - self.rim_w / 2.0, self.top),
            V2::new(self.x + self.rim_w / 2.0, self.top),
            V2::new(self.x + self.rim_w / 2.0, body_top),
            V2::new(self.x - self.rim_w / 2.0, body_top),
        ];
        canvas.fill_convex(&body, colour, self.x, self.top_w / 2.0);
        canvas.fill_convex(&rim, times(colour, r.uniform(0.85, 1.2)), self.x, self.rim_w / 2.0);
    }
}

/// Sky above `horizon` (a gradient, blue or overcast, with soft clouds) and ground below it
/// (grass: green to straw, darker near the camera, with grain), with a blurred far treeline.
pub fn draw_outdoor(r: &mut SplitMix64, canvas: &mut Canvas, horizon: f64) {
    let (w, h) = (canvas.width as f64, canvas.height as f64);
    let overcast = r.chance(0.4);
    let (zenith, near) = if overcast {
        let v = r.uniform(0.78, 0.95);
        (linear(hsv(210.0, 0.05, v * 0.9)), linear(hsv(210.0, 0.03, v)))
    } else {
        (
            linear(hsv(r.uniform(200.0, 220.0), r.uniform(0.35, 0.6), r.uniform(0.7, 0.9))),
            linear(hsv(205.0, 0.15, r.uniform(0.85, 0.97))),
        )
    };
    let grass = linear(hsv(r.uniform(55.0, 110.0), r.uniform(0.35, 0.7), r.uniform(0.25, 0.5)));
    let grass_seed = r.next_u64();
    canvas.fill_with(&move |x, y| {
        if y < horizon {
            let t = (y / horizon.max(1.0)) as f32;
            std::array::from_fn(|k| zenith[k] + (near[k] - zenith[k]) * t)
        } else {
            let depth = ((y - horizon) / (h - horizon).max(1.0)).clamp(0.0, 1.0);
            let grain = 0.18 * value_noise(grass_seed, x / 2.0 + 37.0 * (y / 3.0).floor())
                + 0.1 * value_noise(grass_seed ^ 7, y / 1.5 + 53.0 * (x / 7.0).floor());
            times(grass, (1.0 - 0.35 * depth) * (1.0 + grain))
        }
    });
    for _ in 0..r.between(0, 5) {
        let c = V2::new(r.uniform(0.0, w), r.uniform(0.0, horizon * 0.7));
        let white = linear(hsv(0.0, 0.0, r.uniform(0.9, 1.0)));
        canvas.draw_blob(c, w * r.uniform(0.1, 0.3), h * r.uniform(0.03, 0.07), white, r.uniform(0.3, 0.7), h * 0.04);
    }
    // Grass blades in front, longer towards the camera.
    let s = h / crate::scene::REFERENCE_HEIGHT_PX;
    let blades = (w * (h - horizon) / (150.0 * s * s)) as usize;
    for _ in 0..blades {
        let y = r.uniform(horizon, h);
        let depth = (y - horizon) / (h - horizon).max(1.0);
        let foot = V2::new(r.uniform(0.0, w), y);
        let tip = foot
            .add(crate::scene::up_tilted(r.uniform(-30.0, 30.0)).scale(s * r.uniform(2.0, 6.0) * (0.5 + 2.0 * depth)));
        let colour = times(grass, r.uniform(0.6, 1.4) * (1.0 - 0.3 * depth));
        let width = s * r.uniform(0.8, 1.5) * (0.5 + depth);
        let stroke = Stroke {
            points: vec![foot, tip],
            widths: vec![width, width * 0.3],
            colours: vec![colour; 2],
            shading: 0.0,
            texture: 0.0,
            seed: 0,
        };
        canvas.draw_stroke(&stroke, Label::Background);
    }
    // A far treeline on the horizon: dark green bumps.
    let tree_colour = linear(hsv(r.uniform(80.0, 140.0), r.uniform(0.2, 0.5), r.uniform(0.15, 0.35)));
    let bump = h * r.uniform(0.02, 0.06);
    let mut x = -bump;
    while x < w + bump {
        let rx = bump * r.uniform(0.8, 2.0);
        canvas.draw_blob(V2::new(x, horizon - bump * 0.3), rx, bump * r.uniform(0.6, 1.2), tree_colour, 0.9, 2.0);
        x += rx * r.uniform(0.8, 1.5);
    }
}

/// A brick wall: courses of bricks with mortar joints, the strongest grid a photo holds.
pub fn draw_bricks(r: &mut SplitMix64, canvas: &mut Canvas) {
    let h = canvas.height as f64;
    let brick = linear(hsv(r.uniform(5.0, 25.0), r.uniform(0.4, 0.7), r.uniform(0.35, 0.6)));
    let mortar = linear(hsv(r.uniform(30.0, 50.0), r.uniform(0.05, 0.2), r.uniform(0.6, 0.8)));
    let course = h * r.uniform(0.035, 0.06);
    let length = course * r.uniform(2.8, 3.4);
    let joint = (course * 0.15).max(1.0);
    let seed = r.next_u64();
    canvas.fill_with(&move |x, y| {
        let row = (y / course).floor();
        let x_in = x + if row as i64 % 2 == 0 { 0.0 } else { length / 2.0 };
        let col = (x_in / length).floor();
        let (dy, dx) = (y - row * course, x_in - col * length);
        let m = (joint / 2.0 - dy.min(course - dy)).max(joint / 2.0 - dx.min(length - dx)) + 0.5;
        let tone = 1.0 + 0.12 * value_noise(seed, row * 17.0 + col);
        let b = times(brick, tone);
        let a = m.clamp(0.0, 1.0) as f32;
        std::array::from_fn(|k| b[k] + (mortar[k] - b[k]) * a)
    });
}

/// A straight pole from `foot` up to height `top_y`, `width` wide (concrete or wood), as an
/// occluder.
pub fn draw_pole(r: &mut SplitMix64, canvas: &mut Canvas, foot: V2, top_y: f64, width: f64) {
    let colour = if r.chance(0.5) {
        linear(hsv(0.0, 0.0, r.uniform(0.45, 0.75)))
    } else {
        linear(hsv(r.uniform(20.0, 35.0), r.uniform(0.3, 0.5), r.uniform(0.3, 0.5)))
    };
    let lean = r.uniform(-0.02, 0.02) * (foot.y - top_y);
    let top = V2::new(foot.x + lean, top_y);
    let stroke = Stroke {
        points: vec![foot, top],
        widths: vec![width, width],
        colours: vec![colour; 2],
        shading: 0.25,
        texture: 0.05,
        seed: r.next_u64(),
    };
    canvas.draw_stroke(&stroke, Label::Occluder);
}

/// A wire across the whole photo from height `y_left` to `y_right`, sagging by `sag` pixels,
/// `width` wide and dark, without a label (it hides nothing much).
pub fn draw_wire(canvas: &mut Canvas, y_left: f64, y_right: f64, sag: f64, width: f64, colour: Rgb) {
    let w = canvas.width as f64;
    let n = 24;
    let points: Vec<V2> = (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            V2::new(-5.0 + t * (w + 10.0), y_left + (y_right - y_left) * t + sag * 4.0 * t * (1.0 - t))
        })
        .collect();
    let stroke = Stroke {
        widths: vec![width; n + 1],
        colours: vec![colour; n + 1],
        points,
        shading: 0.0,
        texture: 0.0,
        seed: 0,
    };
    canvas.draw_stroke(&stroke, Label::Background);
}

/// How leaves are put on branches.
#[derive(Debug, Clone, Copy)]
pub struct Foliage {
    /// Leaves per 100 px of branch, on branches of order ≥ `from_order`.
    pub per_100px: f64,
    /// Only from this order up.
    pub from_order: u32,
    /// Leaf length as a share of `H`.
    pub length: (f64, f64),
    /// Width / length.
    pub aspect: (f64, f64),
    /// Extra leaves clustered at each tip.
    pub at_tip: (u32, u32),
    /// Hue of the greens.
    pub hue: f64,
    /// Value of the greens.
    pub value: f64,
}

/// Puts leaves on the branches (petiole angle 30–75° off the branch, some lying across it, clusters
/// at the tips, shapes mixed per plant), drawn over the branches.
pub fn draw_foliage(r: &mut SplitMix64, canvas: &mut Canvas, plants: &[Planned], f: &Foliage) {
    let h = canvas.height as f64;
    let shapes = [LeafShape::Elliptic, LeafShape::Lanceolate, LeafShape::Ovate, LeafShape::Round];
    let main_shape = shapes[r.below(4) as usize];
    let midrib = if r.chance(0.5) { r.uniform(1.1, 1.3) } else { 1.0 };
    for p in plants.iter().filter(|p| p.order >= f.from_order) {
        let len = arc_length(&p.points);
        let count = (f.per_100px * len / 100.0).round() as usize;
        let tips = r.between(f.at_tip.0, f.at_tip.1) as usize;
        for k in 0..count + tips {
            let s = if k < count { len * r.uniform(0.1, 1.0) } else { len * r.uniform(0.9, 1.0) };
            let (at, dir, _) = at_arc(&p.points, s);
            let length = h * r.uniform(f.length.0, f.length.1);
            let shape = if r.chance(0.8) { main_shape } else { shapes[r.below(4) as usize] };
            let aspect = match shape {
                LeafShape::Round => r.uniform(0.7, 0.9),
                LeafShape::Lanceolate => r.uniform(0.2, 0.35),
                _ => r.uniform(f.aspect.0, f.aspect.1),
            };
            let angle = if r.chance(0.12) { r.uniform(70.0, 90.0) } else { r.uniform(30.0, 75.0) };
            let leaf_dir = dir.rotate(r.sign() * angle);
            canvas.draw_leaf(&Leaf {
                base: at.add(leaf_dir.scale(p.widths[0].min(4.0) * 0.3)),
                dir: leaf_dir,
                length,
                width: length * aspect,
                shape,
                colour: leaf_green(r, f.hue, f.value),
                midrib,
                seed: r.next_u64(),
            });
        }
    }
}
