//! The orchard families: a bare tree against the sky, and a tree in an orchard row with poles,
//! a stake, wires and blurred trees behind.

use super::Drawn;
use super::draw::{Camera, Canvas, Label, Stroke};
use super::growth::{Bend, Branching, ChildLength, Planned, grow_children, grow_path};
use super::scenery::{bark, draw_outdoor, draw_plants, draw_pole, draw_wire};
use crate::rng::SplitMix64;
use crate::scene::{REFERENCE_HEIGHT_PX, Rgb, V2, hsv, linear, up_tilted};

/// A trunk from the ground at `foot`, `length` long, white-painted low down at random.
fn trunk(r: &mut SplitMix64, foot: V2, length: f64, w0: f64, bend: &Bend, colour: Rgb) -> Planned {
    let (tilt, w1) = (r.uniform(-6.0, 6.0), w0 * r.uniform(0.15, 0.3));
    let (points, widths) = grow_path(r, foot, up_tilted(tilt), length, w0, w1, bend);
    let painted = r
        .chance(0.5)
        .then(|| (length * r.uniform(0.15, 0.45), linear(hsv(40.0, r.uniform(0.0, 0.08), r.uniform(0.8, 0.95)))));
    let mut arc = 0.0;
    let colours = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i > 0 {
                arc += p.sub(points[i - 1]).len();
            }
            match painted {
                Some((up_to, white)) if arc <= up_to => white,
                _ => colour,
            }
        })
        .collect();
    Planned { points, widths, colours, order: 0, parent: None, hidden_base_px: 0.0 }
}

/// A bare tree of up to three orders grown from `plants[0]`, a trunk.
fn crown(r: &mut SplitMix64, plants: &mut Vec<Planned>, s: f64, h: f64, droop: f64, twig_v: f64) {
    let branching = Branching {
        max_order: if r.chance(0.6) { 3 } else { 2 },
        per_100px: [r.uniform(1.6, 2.6), r.uniform(1.4, 2.4), r.uniform(0.8, 1.6)],
        angle_deg: (25.0, 65.0),
        length: ChildLength::OfRemaining(0.45, 0.9),
        width_ratio: (0.35, 0.7),
        along: (0.25, 0.9),
        min_length_px: 0.05 * h,
        min_width_px: 1.2 * s,
        bend: Bend { curl_deg: r.uniform(15.0, 40.0), wave_deg: r.uniform(4.0, 12.0), droop },
        upward: 0.5,
    };
    grow_children(r, plants, 0, &branching, &|r| bark(r, twig_v));
}

/// The bare orchard tree against the sky.
pub(super) fn draw_sky(r: &mut SplitMix64, width: usize, height: usize) -> Drawn {
    let (w, h) = (width as f64, height as f64);
    let s = h / REFERENCE_HEIGHT_PX;
    let mut canvas = Canvas::new(width, height, [0.5; 3]);
    let horizon = h * r.uniform(0.6, 0.85);
    draw_outdoor(r, &mut canvas, horizon);
    let foot = V2::new(w * r.uniform(0.38, 0.62), h * r.uniform(0.95, 1.02));
    let twig_v = r.uniform(0.12, 0.3);
    let bend = Bend { curl_deg: r.uniform(5.0, 20.0), wave_deg: r.uniform(1.0, 5.0), droop: 0.0 };
    let trunk_colour = bark(r, twig_v * 1.3);
    let (length, w0) = (foot.y - h * r.uniform(0.04, 0.15), s * r.uniform(14.0, 28.0));
    let mut plants = vec![trunk(r, foot, length, w0, &bend, trunk_colour)];
    let droop = r.uniform(0.0, 0.4);
    crown(r, &mut plants, s, h, droop, twig_v);
    draw_plants(&mut canvas, &plants, r.uniform(0.1, 0.35), r.next_u64());
    Drawn { canvas, plants, camera: Camera::random(r, s) }
}

/// A tree in an orchard row: blurred trees behind, poles, a stake, wires.
pub(super) fn draw_row(r: &mut SplitMix64, width: usize, height: usize) -> Drawn {
    let (w, h) = (width as f64, height as f64);
    let s = h / REFERENCE_HEIGHT_PX;
    let mut canvas = Canvas::new(width, height, [0.5; 3]);
    let horizon = h * r.uniform(0.4, 0.6);
    draw_outdoor(r, &mut canvas, horizon);
    // The row behind: smaller trees, hazier, then defocused.
    let far_v = r.uniform(0.25, 0.45);
    let behind = r.between(2, 5);
    for k in 0..behind {
        let x = w * (k as f64 + r.uniform(0.2, 0.8)) / behind as f64;
        let foot = V2::new(x, horizon + h * r.uniform(0.02, 0.1));
        let bend = Bend { curl_deg: 15.0, wave_deg: 4.0, droop: 0.0 };
        let (length, w0, colour) = (foot.y - h * r.uniform(0.1, 0.25), s * r.uniform(6.0, 12.0), bark(r, far_v));
        let mut tree = vec![trunk(r, foot, length, w0, &bend, colour)];
        crown(r, &mut tree, s * 0.6, h * 0.6, 0.3, far_v);
        for b in &tree {
            let stroke = Stroke {
                points: b.points.clone(),
                widths: b.widths.clone(),
                colours: b.colours.clone(),
                shading: 0.1,
                texture: 0.0,
                seed: 0,
            };
            canvas.draw_stroke(&stroke, Label::Background);
        }
        let leafy = linear(hsv(r.uniform(70.0, 120.0), 0.4, r.uniform(0.25, 0.4)));
        for _ in 0..r.between(0, 6) {
            let c = V2::new(x + w * r.uniform(-0.12, 0.12), horizon - h * r.uniform(0.05, 0.3));
            canvas.draw_blob(c, w * r.uniform(0.03, 0.08), h * r.uniform(0.02, 0.05), leafy, 0.8, 3.0);
        }
    }
    canvas.blur(s * r.uniform(2.0, 5.0));
    // Poles and wires of the row, then the tree, its stake and a pole in front at random.
    let ground = h * r.uniform(0.9, 1.0);
    let wires: Vec<f64> = (0..r.between(2, 4)).map(|k| h * (0.2 + 0.15 * k as f64 + r.uniform(-0.03, 0.03))).collect();
    let top = wires.iter().copied().fold(h, f64::min) - h * 0.05;
    let pole_w = s * r.uniform(6.0, 14.0);
    let foot = V2::new(w * r.uniform(0.38, 0.62), ground);
    for _ in 0..r.between(1, 2) {
        let mut x = w * r.uniform(0.05, 0.95);
        if (x - foot.x).abs() < 0.12 * w {
            x = if x < foot.x { x - 0.12 * w } else { x + 0.12 * w };
        }
        draw_pole(r, &mut canvas, V2::new(x, ground), top, pole_w);
    }
    let wire_colour = linear(hsv(0.0, 0.0, r.uniform(0.1, 0.35)));
    let wire_w = s * r.uniform(1.0, 1.8);
    for &y in &wires {
        draw_wire(
            &mut canvas,
            y + r.uniform(-4.0, 4.0) * s,
            y + r.uniform(-4.0, 4.0) * s,
            s * r.uniform(0.0, 6.0),
            wire_w,
            wire_colour,
        );
    }
    let stake_x = foot.x + r.sign() * s * r.uniform(12.0, 22.0);
    let (stake_top, stake_w) = (h * r.uniform(0.25, 0.5), s * r.uniform(3.0, 5.0));
    draw_pole(r, &mut canvas, V2::new(stake_x, ground), stake_top, stake_w);
    let twig_v = r.uniform(0.15, 0.35);
    let bend = Bend { curl_deg: r.uniform(3.0, 10.0), wave_deg: r.uniform(1.0, 4.0), droop: 0.0 };
    let trunk_colour = bark(r, twig_v * 1.2);
    let (length, w0) = (ground - h * r.uniform(0.05, 0.15), s * r.uniform(10.0, 20.0));
    let mut plants = vec![trunk(r, foot, length, w0, &bend, trunk_colour)];
    // Spindle training: laterals bent down towards the horizontal.
    let droop = r.uniform(0.2, 0.8);
    crown(r, &mut plants, s, h, droop, twig_v);
    draw_plants(&mut canvas, &plants, r.uniform(0.1, 0.3), r.next_u64());
    if r.chance(0.3) {
        let x = if r.chance(0.5) { w * r.uniform(0.05, 0.25) } else { w * r.uniform(0.75, 0.95) };
        draw_pole(r, &mut canvas, V2::new(x, h + 5.0), top, pole_w * 1.3);
    }
    Drawn { canvas, plants, camera: Camera::random(r, s) }
}
