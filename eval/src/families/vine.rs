//! The trellised vine or espalier: a trunk from the ground, long arms along 1–3 wires (the top
//! tier's one arm is the trunk bent along its wire), short upright shoots with leaves, against a
//! brick wall, a plain wall or a field.

use super::Drawn;
use super::draw::Canvas;
use super::growth::{Bend, Branching, ChildLength, Planned, grow_children};
use super::scenery::{Foliage, bark, draw_bricks, draw_indoor, draw_outdoor, draw_pole, draw_wire, finish};
use crate::rng::SplitMix64;
use crate::scene::{REFERENCE_HEIGHT_PX, V2, hsv, linear};

/// An arm from `from` along the wire at height `wire_y` towards `to_x`: it rises from `from` to
/// the wire over about 5 % of the width, then follows the wire with a small wave. Every ~3 px.
fn arm_points(r: &mut SplitMix64, from: V2, wire_y: f64, to_x: f64, width: f64) -> Vec<V2> {
    let rise = (from.y - wire_y).max(0.0);
    let reach = 0.05 * width;
    let (amp, period, phase) = (r.uniform(0.5, 2.5), r.uniform(40.0, 90.0), r.uniform(0.0, 6.3));
    let n = (((to_x - from.x).abs() / 3.0).ceil() as usize).max(4);
    (1..=n)
        .map(|k| {
            let dx = (to_x - from.x) * k as f64 / n as f64;
            let y = wire_y
                + rise * (-dx.abs() / reach).exp()
                + amp * (dx.abs() / period * 6.3 + phase).sin() * (1.0 - (-dx.abs() / reach).exp());
            V2::new(from.x + dx, y)
        })
        .collect()
}

fn tapered(points: &[V2], w0: f64, w1: f64) -> Vec<f64> {
    let n = points.len().max(2) - 1;
    (0..points.len()).map(|i| w0 + (w1 - w0) * i as f64 / n as f64).collect()
}

/// The trellised vine.
pub(super) fn draw_vine(r: &mut SplitMix64, width: usize, height: usize) -> Drawn {
    let (w, h) = (width as f64, height as f64);
    let s = h / REFERENCE_HEIGHT_PX;
    let mut canvas = Canvas::new(width, height, [0.5; 3]);
    let ground = h * r.uniform(0.9, 0.97);
    let outdoor = match r.below(3) {
        0 => {
            draw_bricks(r, &mut canvas);
            false
        }
        1 => {
            draw_indoor(r, &mut canvas, w / 2.0, ground);
            false
        }
        _ => {
            let horizon = h * r.uniform(0.55, 0.8);
            draw_outdoor(r, &mut canvas, horizon);
            true
        }
    };
    if !outdoor {
        let soil = linear(hsv(r.uniform(20.0, 40.0), r.uniform(0.3, 0.6), r.uniform(0.2, 0.4)));
        canvas.blend_rows(0, height, &move |_, y| ((y - ground + 0.5).clamp(0.0, 1.0) as f32, soil), None);
    }
    let tiers = r.between(1, 3) as usize;
    let gap = h * r.uniform(0.16, 0.24);
    let top_y = h * r.uniform(0.2, 0.3);
    let wires: Vec<f64> = (0..tiers).map(|k| top_y + gap * k as f64).collect();
    let wire_colour = linear(hsv(0.0, 0.0, r.uniform(0.15, 0.6)));
    let wire_w = s * r.uniform(1.0, 1.8);
    if outdoor {
        for x in [w * r.uniform(0.0, 0.08), w * r.uniform(0.92, 1.0)] {
            let pole_w = s * r.uniform(8.0, 14.0);
            draw_pole(r, &mut canvas, V2::new(x, ground + 0.03 * h), top_y - 0.05 * h, pole_w);
        }
    }
    for &y in &wires {
        draw_wire(&mut canvas, y, y + r.uniform(-3.0, 3.0) * s, s * r.uniform(0.0, 4.0), wire_w, wire_colour);
    }

    // Trunk: up from the ground to just under the top wire, then along it to one side.
    let x0 = w * r.uniform(0.35, 0.65);
    let trunk_w = s * r.uniform(8.0, 16.0);
    let arm_w = trunk_w * r.uniform(0.5, 0.75);
    let join = 0.04 * h;
    let lean = r.uniform(-0.04, 0.04) * w;
    let (wave, period) = (r.uniform(1.0, 4.0) * s, r.uniform(60.0, 140.0) * s);
    let top = V2::new(x0 + lean, top_y + join);
    let rise = ground - top.y;
    let steps = (rise / 3.0).ceil() as usize;
    let mut points: Vec<V2> = (0..=steps)
        .map(|k| {
            let t = k as f64 / steps as f64;
            V2::new(x0 + lean * t + wave * (t * rise / period * 6.3).sin(), ground + 0.02 * h - (rise + 0.02 * h) * t)
        })
        .collect();
    let trunk_len = points.len();
    let first_side = r.sign();
    let end_x =
        |side: f64, r: &mut SplitMix64| if side > 0.0 { w * r.uniform(0.9, 1.05) } else { w * r.uniform(-0.05, 0.1) };
    let to = end_x(first_side, r);
    points.extend(arm_points(r, *points.last().expect("a trunk"), top_y, to, w));
    let mut widths = tapered(&points[..trunk_len], trunk_w, arm_w);
    widths.extend(tapered(&points[trunk_len..], arm_w, arm_w * 0.5));
    let bark_v = r.uniform(0.2, 0.4);
    let colour = bark(r, bark_v);
    let mut plants = vec![Planned {
        colours: vec![colour; points.len()],
        points: points.clone(),
        widths,
        order: 0,
        parent: None,
        hidden_base_px: 0.02 * h,
    }];
    // The other arms: the top tier's other side, and both sides of each lower tier.
    let mut arms = Vec::new();
    if r.chance(0.8) {
        arms.push((top_y, -first_side, points[trunk_len - 1]));
    }
    for &y in &wires[1..] {
        let at = points[..trunk_len]
            .iter()
            .copied()
            .min_by(|a, b| (a.y - y - join).abs().total_cmp(&(b.y - y - join).abs()))
            .expect("a trunk");
        for side in [-1.0, 1.0] {
            if r.chance(0.9) {
                arms.push((y, side, at));
            }
        }
    }
    for (y, side, from) in arms {
        let to = end_x(side, r);
        let mut pts = vec![from];
        pts.extend(arm_points(r, from, y, to, w));
        let widths = tapered(&pts, arm_w * r.uniform(0.8, 1.0), arm_w * 0.45);
        plants.push(Planned {
            colours: vec![bark(r, bark_v); pts.len()],
            points: pts,
            widths,
            order: 1,
            parent: Some(0),
            hidden_base_px: trunk_w / 2.0,
        });
    }
    // Short upright shoots from the arms (and from the trunk's arm part).
    let shoots = Branching {
        max_order: 2,
        per_100px: [r.uniform(0.4, 1.0), r.uniform(1.5, 3.0), 0.0],
        angle_deg: (55.0, 95.0),
        length: ChildLength::Pixels(0.06 * h, 0.15 * h),
        width_ratio: (0.3, 0.55),
        along: (0.3, 0.95),
        min_length_px: 0.05 * h,
        min_width_px: 1.3 * s,
        bend: Bend { curl_deg: r.uniform(10.0, 30.0), wave_deg: 6.0, droop: r.uniform(0.0, 0.3) },
        upward: 0.9,
    };
    for arm in 0..plants.len() {
        grow_children(r, &mut plants, arm, &shoots, &|r| {
            linear(hsv(r.uniform(40.0, 80.0), r.uniform(0.3, 0.6), r.uniform(0.25, 0.45)))
        });
    }
    let foliage = |r: &mut SplitMix64| Foliage {
        per_100px: r.uniform(3.0, 6.0),
        from_order: 2,
        length: (0.03, 0.07),
        aspect: (0.7, 0.9),
        at_tip: (1, 2),
        hue: r.uniform(70.0, 120.0),
        value: r.uniform(0.3, 0.6),
    };
    finish(r, canvas, plants, (0.1, 0.35), &|_, _| {}, &foliage)
}
