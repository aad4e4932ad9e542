//! The skeleton model (DESIGN.md §5.4) on rendered scenes: an arc (over sky, and over grass as grey as
//! it), a Y, a wire on a post, and the
//! same tree at 12 MP (as pixels, and as a JPEG decoded at half scale) and at 384×512.

use image::codecs::jpeg::JpegEncoder;
use image::{Rgb, RgbImage};
use plantbranch::params::{RawValue, options_from_pairs};
use plantbranch::pipeline::decode::{DecodeLimits, decode_image_scaled, required_long_side_px};
use plantbranch::pipeline::definitions::Point;
use plantbranch::pipeline::{Analysis, Control, Options, analyze, analyze_decoded};

const SKY: Rgb<u8> = Rgb([205, 210, 215]);
const BARK: Rgb<u8> = Rgb([105, 75, 45]);

/// Paints the polyline `points` `width` pixels wide.
fn paint(photo: &mut RgbImage, points: &[(f64, f64)], width: f64, colour: Rgb<u8>) {
    let half = width / 2.0;
    for w in points.windows(2) {
        let (a, b) = (Point::new(w[0].0, w[0].1), Point::new(w[1].0, w[1].1));
        let (x0, x1) = ((a.x.min(b.x) - half).floor().max(0.0) as u32, (a.x.max(b.x) + half).ceil() as u32);
        let (y0, y1) = ((a.y.min(b.y) - half).floor().max(0.0) as u32, (a.y.max(b.y) + half).ceil() as u32);
        for y in y0..=y1.min(photo.height() - 1) {
            for x in x0..=x1.min(photo.width() - 1) {
                if Point::new(f64::from(x), f64::from(y)).distance_to_segment(a, b) <= half {
                    photo.put_pixel(x, y, colour);
                }
            }
        }
    }
}

fn skeleton_options() -> Options {
    options_from_pairs([("model", RawValue::Text("skeleton"))]).unwrap()
}

fn arc_points(centre: (f64, f64), radius: f64, from_deg: f64, to_deg: f64) -> Vec<(f64, f64)> {
    (0..=120)
        .map(|k| {
            let t = (from_deg + (to_deg - from_deg) * f64::from(k) / 120.0).to_radians();
            (centre.0 + radius * t.cos(), centre.1 + radius * t.sin())
        })
        .collect()
}

fn path_length(points: &[Point]) -> f64 {
    points.windows(2).map(|w| w[0].distance(w[1])).sum()
}

#[test]
fn a_rendered_arc_is_one_branch_along_it() {
    let mut photo = RgbImage::from_pixel(384, 512, SKY);
    let (centre, radius) = ((-100.0, 256.0), 380.0);
    let arc = arc_points(centre, radius, -38.0, 38.0);
    paint(&mut photo, &arc, 5.0, BARK);
    let analysis = analyze(&photo, &skeleton_options()).unwrap();
    assert_eq!(analysis.branches.len(), 1, "{:#?}", analysis.branches);
    let b = &analysis.branches[0];
    let off = |p: &Point| ((p.x - centre.0).hypot(p.y - centre.1) - radius).abs();
    assert!(b.polyline.iter().all(|p| off(p) <= 2.0), "{:?}", b.polyline);
    for w in b.polyline.windows(2) {
        let mid = Point::new((w[0].x + w[1].x) / 2.0, (w[0].y + w[1].y) / 2.0);
        assert!(off(&mid) <= 2.0, "segment {w:?} leaves the arc by {}", off(&mid));
    }
    let arc_length = radius * 76f64.to_radians();
    assert!(b.path_length_px() >= 0.85 * arc_length, "{} of {arc_length}", b.path_length_px());
    assert!(b.polyline.len() >= 4, "a curve, not a chord: {:?}", b.polyline);
    assert_eq!((b.order, b.parent), (Some(0), None));
    let w = b.width_px.expect("the skeleton model measures width");
    assert!((3.0..=8.0).contains(&w), "width {w}");
}

#[test]
fn a_brown_branch_over_grass_as_grey_as_it_is_found_by_its_colour() {
    // Grass and bark of the same grey (luma 78.0 and 77.9), the grass's grey mottled by ±8 levels
    // (the same in each channel: its excess green stays 47): only the colour tells them apart.
    let (grass, bark) = ([72u8, 86, 53], Rgb([100, 72, 50]));
    let mut photo = RgbImage::from_fn(384, 512, |x, y| {
        let mottle = ((x.wrapping_mul(7919) ^ y.wrapping_mul(104_729)).wrapping_mul(2_654_435_761) >> 28) as u8;
        Rgb(grass.map(|c| c - 8 + mottle))
    });
    let (centre, radius) = ((-100.0, 256.0), 380.0);
    paint(&mut photo, &arc_points(centre, radius, -38.0, 38.0), 5.0, bark);
    let off = |p: &Point| ((p.x - centre.0).hypot(p.y - centre.1) - radius).abs();
    let along_the_arc = |a: &Analysis| {
        a.branches.iter().filter(|b| b.polyline.iter().filter(|p| off(p) <= 3.0).count() * 2 > b.polyline.len()).count()
    };
    let analysis = analyze(&photo, &skeleton_options()).unwrap();
    assert_eq!(analysis.branches.len(), 1, "{:#?}", analysis.branches);
    let b = &analysis.branches[0];
    assert!(b.polyline.iter().all(|p| off(p) <= 2.0), "{:?}", b.polyline);
    assert!(b.path_length_px() >= 0.85 * radius * 76f64.to_radians(), "{}", b.path_length_px());
    // Without the green background lifted, the branch is lost in the grass's grey.
    let mut unlifted = skeleton_options();
    unlifted.skeleton.background.gain = 0.0;
    let unlifted = analyze(&photo, &unlifted).unwrap();
    assert_eq!(along_the_arc(&unlifted), 0, "{:#?}", unlifted.branches);
}

/// A stem thick at its base (the bottom), forking at (192, 250) into a continuation that keeps its
/// direction and a side branch.
fn y_scene(scale: f64) -> RgbImage {
    y_scene_of_widths(scale, [9.0, 6.0, 5.0])
}

/// The Y with its stem and two arms `widths` px wide (at scale 1).
fn y_scene_of_widths(scale: f64, widths: [f64; 3]) -> RgbImage {
    let s = |p: (f64, f64)| (p.0 * scale, p.1 * scale);
    let mut photo = RgbImage::from_pixel((384.0 * scale) as u32, (512.0 * scale) as u32, SKY);
    paint(&mut photo, &[s((192.0, 490.0)), s((192.0, 250.0))], widths[0] * scale, BARK);
    paint(&mut photo, &[s((192.0, 250.0)), s((205.0, 140.0)), s((230.0, 40.0))], widths[1] * scale, BARK);
    paint(&mut photo, &[s((192.0, 250.0)), s((140.0, 180.0)), s((80.0, 130.0))], widths[2] * scale, BARK);
    photo
}

fn assert_y(analysis: &Analysis, scale: f64) {
    let b = &analysis.branches;
    assert_eq!(b.len(), 2, "{b:#?}");
    assert_eq!((b[0].order, b[0].parent), (Some(0), None));
    assert_eq!((b[1].order, b[1].parent), (Some(1), Some(0)));
    let near = |p: Point, x: f64, y: f64| p.distance(Point::new(x * scale, y * scale)) <= 12.0 * scale;
    assert!(near(b[0].start, 192.0, 490.0), "the stem's base is at the bottom: {:?}", b[0].start);
    assert!(near(b[0].end, 230.0, 40.0), "the stem goes on along the collinear arm: {:?}", b[0].end);
    assert!(near(b[1].start, 192.0, 250.0), "the side branch starts at the fork: {:?}", b[1].start);
    assert!(near(b[1].end, 80.0, 130.0), "{:?}", b[1].end);
}

#[test]
fn a_y_is_two_branches_the_second_grows_from_the_first() {
    let analysis = analyze(&y_scene(1.0), &skeleton_options()).unwrap();
    assert_y(&analysis, 1.0);
    assert_eq!((analysis.structure.tips, analysis.structure.junctions), (3, 1));
}

/// Fills the ellipse centred at `centre` with semi-axes `a` along `angle_deg` and `b` across it.
fn fill_ellipse(photo: &mut RgbImage, centre: (f64, f64), (a, b): (f64, f64), angle_deg: f64, colour: Rgb<u8>) {
    let (sin, cos) = angle_deg.to_radians().sin_cos();
    for y in (centre.1 - a).floor().max(0.0) as u32..=((centre.1 + a).ceil() as u32).min(photo.height() - 1) {
        for x in (centre.0 - a).floor().max(0.0) as u32..=((centre.0 + a).ceil() as u32).min(photo.width() - 1) {
            let (dx, dy) = (f64::from(x) - centre.0, f64::from(y) - centre.1);
            let (u, v) = (dx * cos + dy * sin, -dx * sin + dy * cos);
            if (u / a).powi(2) + (v / b).powi(2) <= 1.0 {
                photo.put_pixel(x, y, colour);
            }
        }
    }
}

/// Leaf blades on short petioles along both arms of the Y are leaves, not branches: the Y's two
/// branches stay. Without the blob rule (`min_aspect` 0) the blades' midlines are traced too.
#[test]
fn leaf_blades_on_a_y_are_not_branches() {
    const LEAF: Rgb<u8> = Rgb([60, 110, 45]);
    let mut photo = y_scene(1.0);
    // (where the petiole leaves the arm, its direction in degrees): blades 26 × 11 px.
    for ((x, y), dir) in [
        ((199.0, 190.0), 10.0),
        ((205.0, 140.0), 170.0),
        ((214.0, 100.0), 20.0),
        ((160.0, 207.0), 250.0),
        ((125.0, 168.0), 290.0),
    ] {
        let (sin, cos) = f64::to_radians(dir).sin_cos();
        let tip = (x + 8.0 * cos, y + 8.0 * sin);
        paint(&mut photo, &[(x, y), tip], 2.0, LEAF);
        fill_ellipse(&mut photo, (tip.0 + 13.0 * cos, tip.1 + 13.0 * sin), (13.0, 5.5), dir, LEAF);
    }
    let options = skeleton_options();
    assert_y(&analyze(&photo, &options).unwrap(), 1.0);
    let mut without = options;
    without.skeleton.evidence.min_aspect = 0.0;
    let traced = analyze(&photo, &without).unwrap();
    assert!(traced.branches.len() > 2, "the blades make paths of their own: {:#?}", traced.branches);
}

/// A door frame's edge beside the Y — straight from the top border down, bending along the floor at
/// its foot, bark-brown — stands alone and is not a branch; without the lone-pole rule it is one.
#[test]
fn a_door_frames_edge_beside_a_y_is_not_a_branch() {
    let mut photo = y_scene(1.0);
    paint(&mut photo, &[(40.0, 0.0), (41.0, 420.0), (46.0, 432.0), (90.0, 434.0)], 4.0, BARK);
    let options = skeleton_options();
    assert_y(&analyze(&photo, &options).unwrap(), 1.0);
    let mut without = options;
    without.skeleton.evidence.lone_pole_px = f64::INFINITY;
    assert_eq!(analyze(&photo, &without).unwrap().branches.len(), 3);
}

/// `ridges=auto` analyses a photo as dark or bright ridges, whichever finds the longer branches: the
/// Y in bark on the sky is dark, the same Y as white roots on dark blotting paper is bright, and
/// each gives what its own polarity gives: the Y's two branches (the white stem, long, straight and
/// not plant-coloured, stays: a pale path inside the photo is not judged by its colour).
#[test]
fn auto_ridges_take_the_polarity_of_the_plant() {
    let with = |ridges: &str| {
        options_from_pairs([("model", RawValue::Text("skeleton")), ("ridges", RawValue::Text(ridges))]).unwrap()
    };
    let bark = y_scene(1.0);
    let mut roots = bark.clone();
    for p in roots.pixels_mut() {
        *p = if *p == BARK { Rgb([236, 232, 222]) } else { Rgb([52, 58, 70]) };
    }
    for (photo, expected, wrong) in [(&bark, "dark", "bright"), (&roots, "bright", "dark")] {
        let auto = analyze(photo, &with("auto")).unwrap();
        assert_eq!(auto.polarity.as_str(), expected);
        assert_y(&auto, 1.0);
        let own = analyze(photo, &with(expected)).unwrap();
        assert_eq!(format!("{:?}", auto.branches), format!("{:?}", own.branches));
        let other = analyze(photo, &with(wrong)).unwrap();
        let length = |a: &Analysis| a.branches.iter().map(|b| b.path_length_px()).sum::<f64>();
        assert!(length(&other) < length(&auto), "{wrong}: {:#?}", other.branches);
    }
}

/// Two scaffolds meeting in a V whose trunk the photo does not show (a white-painted trunk under a
/// dark crown, a trunk hidden by a leaf): no junction at the V, one centreline path through it,
/// but two branches, cut at the corner; the second grows from the first. With the corner rule off
/// (`max_bend_deg` 180) they are one branch.
#[test]
fn two_scaffolds_meeting_in_a_v_are_two_branches() {
    let mut photo = RgbImage::from_pixel(384, 512, SKY);
    paint(&mut photo, &[(100.0, 100.0), (150.0, 260.0), (192.0, 400.0)], 5.0, BARK);
    paint(&mut photo, &[(192.0, 400.0), (240.0, 250.0), (290.0, 110.0)], 5.0, BARK);
    let options = skeleton_options();
    let b = analyze(&photo, &options).unwrap().branches;
    assert_eq!(b.len(), 2, "{b:#?}");
    assert_eq!((b[1].order, b[1].parent), (Some(1), Some(0)));
    let near = |p: Point, x: f64, y: f64| p.distance(Point::new(x, y)) <= 15.0;
    for arm in &b {
        let (s, e) = (arm.start, arm.end);
        let at_v = near(s, 192.0, 400.0) || near(e, 192.0, 400.0);
        let at_tip = [s, e].iter().any(|&p| near(p, 100.0, 100.0) || near(p, 290.0, 110.0));
        assert!(at_v && at_tip, "each arm from the V to its tip: {arm:#?}");
    }
    let mut off = options;
    off.skeleton.hierarchy.max_bend_deg = 180.0;
    assert_eq!(analyze(&photo, &off).unwrap().branches.len(), 1);
}

#[test]
fn a_wire_on_a_post_is_not_a_plant() {
    let mut photo = RgbImage::from_pixel(384, 512, SKY);
    paint(&mut photo, &[(192.0, 511.0), (192.0, 100.0)], 10.0, Rgb([128, 128, 128]));
    paint(&mut photo, &[(0.0, 100.0), (383.0, 104.0)], 2.0, Rgb([70, 70, 70]));
    let analysis = analyze(&photo, &skeleton_options()).unwrap();
    assert!(analysis.branches.is_empty(), "{:#?}", analysis.branches);
}

#[test]
fn the_same_tree_at_12_mp_and_at_384x512_gives_the_same_branches() {
    let scale = 3000.0 / 384.0;
    let (big, small) = (y_scene(scale), y_scene(1.0));
    assert_eq!(big.dimensions(), (3000, 4000));
    let options = skeleton_options();
    let (a, b) = (analyze(&big, &options).unwrap(), analyze(&small, &options).unwrap());
    assert_same_tree(&a, &b, scale);
}

/// `big` (at `scale`) and `small` (at 1) found the same Y: ends within 2 % of the 12 MP diagonal,
/// path lengths within 5 %.
fn assert_same_tree(a: &Analysis, b: &Analysis, scale: f64) {
    assert_y(a, scale);
    assert_y(b, 1.0);
    let tolerance = 0.02 * 3000f64.hypot(4000.0);
    for (x, y) in a.branches.iter().zip(&b.branches) {
        let up = |p: Point| Point::new((p.x + 0.5) * scale - 0.5, (p.y + 0.5) * scale - 0.5);
        assert!(x.start.distance(up(y.start)) <= tolerance && x.end.distance(up(y.end)) <= tolerance);
        let ratio = x.path_length_px() / (y.path_length_px() * scale);
        assert!((0.95..=1.05).contains(&ratio), "path lengths {} vs {}", x.path_length_px(), y.path_length_px());
    }
}

#[test]
fn the_same_tree_as_a_12_mp_jpeg_decoded_at_half_scale_gives_the_same_branches() {
    // The service's path (`POST /v1/analyze`, `plantbranch analyze`): the 1600-px overlay lets the
    // 4000-px JPEG decode at 1/2, the analysis copy and the overlay are downscaled from that.
    let scale = 3000.0 / 384.0;
    let mut jpeg = Vec::new();
    y_scene(scale).write_with_encoder(JpegEncoder::new_with_quality(&mut jpeg, 90)).unwrap();
    let options = skeleton_options();
    let limits = DecodeLimits { max_pixels: 40_000_000 };
    let decoded = decode_image_scaled(&jpeg, &limits, required_long_side_px(&options)).unwrap();
    assert_eq!((decoded.rgb.dimensions(), decoded.width, decoded.height), ((1500, 2000), 3000, 4000));
    let a = analyze_decoded(&decoded, &options, &Control::default()).unwrap();
    assert_eq!(a.overlay.as_ref().map(|o| o.dimensions()), Some((1200, 1600)));
    assert_same_tree(&a, &analyze(&y_scene(1.0), &options).unwrap(), scale);
}

#[test]
fn every_branch_of_every_model_carries_the_structure_fields() {
    for model in ["lines", "skeleton"] {
        for preset in ["paper", "default"] {
            // `paper`'s σ = 0.55 sees a 5–9 px branch as its two edges, which the skeleton model
            // drops as edges, not ridges: the paper's own thin branches for it.
            let photo = if preset == "paper" { y_scene_of_widths(1.0, [2.0, 2.0, 2.0]) } else { y_scene(1.0) };
            let options =
                options_from_pairs([("preset", RawValue::Text(preset)), ("model", RawValue::Text(model))]).unwrap();
            let analysis = analyze(&photo, &options).unwrap();
            assert!(!analysis.branches.is_empty(), "{model} {preset}");
            for (k, b) in analysis.branches.iter().enumerate() {
                assert!(b.polyline.len() >= 2, "{model} {preset}: {b:?}");
                assert_eq!((b.polyline[0], *b.polyline.last().unwrap()), (b.start, b.end));
                assert!(b.path_length_px() >= b.length_px() - 1e-9);
                if model == "lines" {
                    assert_eq!(b.polyline.len(), 2);
                    assert_eq!((b.width_px, b.order, b.parent), (None, None, None));
                } else {
                    assert!(b.width_px.is_some_and(|w| w > 0.0));
                    let order = b.order.expect("an order");
                    match b.parent {
                        None => assert_eq!(order, 0),
                        Some(p) => {
                            assert!(p < k, "parents come first");
                            assert_eq!(analysis.branches[p].order, Some(order - 1));
                        }
                    }
                }
            }
            assert!((path_length(&analysis.branches[0].polyline) - analysis.branches[0].path_length_px()).abs() < 1e-9);
        }
    }
}

/// A 512×512 pattern: `wire(x, y)` pixels grey (galvanised wire), the rest sky.
fn pattern(wire: impl Fn(u32, u32) -> bool) -> RgbImage {
    RgbImage::from_fn(512, 512, |x, y| if wire(x, y) { Rgb([110, 110, 110]) } else { SKY })
}

#[test]
fn a_wire_mesh_a_net_or_a_checkerboard_is_not_a_plant() {
    // Hundreds of crossings, whose thinned centreline holds junctions of hundreds of edges (the
    // checkerboard's: one junction of ~1000 loops). They cost the skeleton model 10–50 s and
    // 2–6 GB before its walks were bounded by the graph's size (hierarchy.rs) and its thinning by
    // the mask's area (centreline.rs); they hold no branch.
    let scenes = [
        ("grid of 2-px wires every 5 px", pattern(|x, y| x % 5 < 2 || y % 5 < 2), &["dark"][..]),
        ("grid of 3-px wires every 12 px", pattern(|x, y| x % 12 < 3 || y % 12 < 3), &["dark", "both"][..]),
        ("2-px checkerboard", pattern(|x, y| (x / 2 + y / 2) % 2 == 0), &["dark", "both"][..]),
        ("diagonal net", pattern(|x, y| (x + y) % 7 < 2 || (x + 512 - y) % 7 < 2), &["dark", "both"][..]),
    ];
    for (what, photo, polarities) in &scenes {
        for ridges in *polarities {
            let options =
                options_from_pairs([("model", RawValue::Text("skeleton")), ("ridges", RawValue::Text(ridges))])
                    .unwrap();
            let analysis = analyze(photo, &options).unwrap();
            assert!(analysis.branches.is_empty(), "{what}, ridges={ridges}: {} branches", analysis.branches.len());
        }
    }
}
