//! The indoor families: a potted plant (a stem and side branches, the kind `scene` draws, drawn
//! more variously) and a potted shrub (several curved stems forking into up to three orders).

use super::Drawn;
use super::draw::Canvas;
use super::growth::{Bend, Branching, ChildLength, Planned, grow_children, grow_path};
use super::scenery::{Foliage, Pot, bark, cast_shadow, draw_indoor, finish};
use crate::rng::SplitMix64;
use crate::scene::{REFERENCE_HEIGHT_PX, up_tilted};

/// A stem planted in `pot`: from under the rim (hidden by it) up along `tilt_deg`, `length`
/// pixels above the rim, `w0` → `w1` wide; its truth starts at the rim's top.
fn planted_stem(
    r: &mut SplitMix64,
    pot: &Pot,
    x: f64,
    tilt_deg: f64,
    length: f64,
    (w0, w1): (f64, f64),
    bend: &Bend,
) -> Planned {
    let below = pot.rim_h * 1.5;
    let up = up_tilted(tilt_deg);
    let foot = crate::scene::V2::new(x, pot.top + below);
    let (points, widths) = grow_path(r, foot, up, length + below, w0, w1, bend);
    let v = r.uniform(0.2, 0.42);
    let colour = bark(r, v);
    Planned { colours: vec![colour; points.len()], points, widths, order: 0, parent: None, hidden_base_px: below }
}

/// Half the time, the plant's soft shadow on the wall (a lamp or a window to one side).
fn maybe_shadow(r: &mut SplitMix64, canvas: &mut Canvas, plants: &[Planned], s: f64) {
    if r.chance(0.5) {
        let offset = crate::scene::V2::new(r.sign() * s * r.uniform(8.0, 40.0), s * r.uniform(-5.0, 15.0));
        let (blur, strength) = (s * r.uniform(1.5, 6.0), r.uniform(0.15, 0.4));
        cast_shadow(canvas, plants, offset, blur, strength);
    }
}

/// A pot and the room it stands in.
fn room(r: &mut SplitMix64, width: usize, height: usize) -> (Pot, Canvas) {
    let pot = Pot::random(r, width as f64, height as f64);
    let mut canvas = Canvas::new(width, height, [0.5; 3]);
    let table_y = pot.bottom - height as f64 * r.uniform(0.03, 0.07);
    draw_indoor(r, &mut canvas, pot.x, table_y);
    pot.draw_soil(r, &mut canvas);
    (pot, canvas)
}

/// The potted plant indoors.
pub(super) fn draw_potted(r: &mut SplitMix64, width: usize, height: usize) -> Drawn {
    let h = height as f64;
    let s = h / REFERENCE_HEIGHT_PX;
    let (pot, mut canvas) = room(r, width, height);
    let stem_w0 = s * r.uniform(4.0, 9.0);
    let stem_bend = Bend { curl_deg: r.uniform(0.0, 12.0), wave_deg: r.uniform(0.0, 3.0), droop: 0.0 };
    let length = (h * r.uniform(0.5, 0.72)).min(pot.top - 0.05 * h);
    let (tilt, stem_w1) = (r.uniform(-7.0, 7.0), stem_w0 * r.uniform(0.45, 0.65));
    let stem = planted_stem(r, &pot, pot.x, tilt, length, (stem_w0, stem_w1), &stem_bend);
    let mut plants = vec![stem];
    let branching = Branching {
        max_order: if r.chance(0.3) { 2 } else { 1 },
        per_100px: [r.uniform(0.8, 2.0), 0.5, 0.0],
        angle_deg: (25.0, 70.0),
        length: ChildLength::OfRemaining(0.35, 0.75),
        width_ratio: (0.4, 0.8),
        along: (0.15, 0.85),
        min_length_px: 0.1 * h,
        min_width_px: 1.5 * s,
        bend: Bend { curl_deg: r.uniform(0.0, 15.0), wave_deg: 3.0, droop: r.uniform(0.0, 0.3) },
        upward: 0.3,
    };
    let bark_v = r.uniform(0.2, 0.42);
    grow_children(r, &mut plants, 0, &branching, &|r| bark(r, bark_v));
    maybe_shadow(r, &mut canvas, &plants, s);
    let foliage = |r: &mut SplitMix64| Foliage {
        per_100px: r.uniform(0.5, 2.5),
        from_order: 0,
        length: (0.04, 0.09),
        aspect: (0.35, 0.55),
        at_tip: (1, 4),
        hue: r.uniform(80.0, 130.0),
        value: r.uniform(0.3, 0.6),
    };
    finish(r, canvas, plants, (0.0, 0.25), &|r, canvas| pot.draw(r, canvas), &foliage)
}

/// The potted shrub: 2–4 stems from the soil, curved and forking, drooping tips, leaves.
pub(super) fn draw_shrub(r: &mut SplitMix64, width: usize, height: usize) -> Drawn {
    let h = height as f64;
    let s = h / REFERENCE_HEIGHT_PX;
    let (pot, mut canvas) = room(r, width, height);
    let bark_v = r.uniform(0.18, 0.4);
    let mut plants = Vec::new();
    let stems = r.between(2, 4);
    for k in 0..stems {
        let spread = (k as f64 - (stems - 1) as f64 / 2.0) * r.uniform(10.0, 20.0);
        let x = pot.x + pot.top_w * 0.25 * r.uniform(-1.0, 1.0);
        let w0 = s * r.uniform(3.5, 7.0);
        let length = (h * r.uniform(0.3, 0.6)).min(pot.top - 0.05 * h);
        let bend = Bend { curl_deg: r.uniform(10.0, 35.0), wave_deg: r.uniform(2.0, 8.0), droop: r.uniform(0.0, 0.15) };
        let tilt = spread + r.uniform(-8.0, 8.0);
        plants.push(planted_stem(r, &pot, x, tilt, length, (w0, w0 * 0.4), &bend));
    }
    let branching = Branching {
        max_order: if r.chance(0.5) { 3 } else { 2 },
        per_100px: [r.uniform(1.0, 2.0), r.uniform(0.6, 1.4), 0.6],
        angle_deg: (20.0, 55.0),
        length: ChildLength::OfRemaining(0.35, 0.8),
        width_ratio: (0.45, 0.75),
        along: (0.2, 0.85),
        min_length_px: 0.05 * h,
        min_width_px: 1.3 * s,
        bend: Bend { curl_deg: r.uniform(15.0, 40.0), wave_deg: 8.0, droop: r.uniform(0.1, 0.6) },
        upward: 0.5,
    };
    for stem in 0..plants.len() {
        grow_children(r, &mut plants, stem, &branching, &|r| bark(r, bark_v));
    }
    maybe_shadow(r, &mut canvas, &plants, s);
    let foliage = |r: &mut SplitMix64| Foliage {
        per_100px: r.uniform(0.5, 2.5),
        from_order: 1,
        length: (0.025, 0.06),
        aspect: (0.35, 0.6),
        at_tip: (0, 3),
        hue: r.uniform(75.0, 130.0),
        value: r.uniform(0.3, 0.6),
    };
    finish(r, canvas, plants, (0.05, 0.3), &|r, canvas| pot.draw(r, canvas), &foliage)
}
