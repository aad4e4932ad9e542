//! Accuracy regression on synthetic plant photos, and checks of the scorer and the generator.
//!
//! The regression set is the first [`SCENES`] scenes of the headline set (seed 2013, small sizes)
//! at the three light levels; `cargo run --release -p plantbranch-eval --bin eval` prints the full table. Floors
//! are set a little (≈ 0.05) under the values measured when they were last raised; raise them when
//! the detector improves, never above the measured value.

use plantbranch::pipeline::definitions::Point;
use plantbranch::pipeline::{Model, Options, Preset};
use plantbranch_eval::scene::{BranchKind, Scene, SizeSet, TrueBranch, scene_specs};
use plantbranch_eval::score::{
    ImageScore, Segment, TOLERANCE, detection_percentage, illumination_stability, match_segments, summarize,
};
use plantbranch_eval::{LIGHT_LEVELS, evaluate, markdown_table, markdown_table_by_light};

const SEED: u64 = 2013;
const SCENES: usize = 12;

/// Floors for the `default` preset on the regression set. Rates are ≈ 0.05 under the measured
/// value, the percentage 5 points under, the count error 0.25 over; measured values in the comments
/// (`cargo test --release -p plantbranch-eval --test accuracy -- --nocapture` prints them).
struct Floors {
    exact_count_rate: f64,
    mean_detection_pct: f64,
    precision: f64,
    recall: f64,
    illumination_stability: f64,
    /// A ceiling, not a floor.
    max_mean_abs_count_error: f64,
}

const DEFAULT_FLOORS: Floors = Floors {
    exact_count_rate: 0.94,         // measured 1.000 (34 of 36 images still pass)
    mean_detection_pct: 95.0,       // measured 100.0
    precision: 0.95,                // measured 1.000
    recall: 0.95,                   // measured 1.000
    illumination_stability: 0.91,   // measured 1.000 (one scene of 12 may differ)
    max_mean_abs_count_error: 0.25, // measured 0.00
};

#[test]
fn default_preset_stays_above_its_floors() {
    let specs = scene_specs(SCENES, SEED, SizeSet::Small);
    let evaluation =
        evaluate(&specs, &[Options::paper(), Options::preset_for(Preset::Default, Model::Lines)], &LIGHT_LEVELS);
    println!("{}", markdown_table(&evaluation.reports));
    println!("{}", markdown_table_by_light(&evaluation.reports));
    for r in &evaluation.reports {
        assert_eq!(r.summary.images, SCENES * LIGHT_LEVELS.len());
        assert_eq!(r.failures, 0, "{} failed on some images", r.preset.as_str());
    }
    let default = evaluation.reports.iter().find(|r| r.preset == Preset::Default).expect("default was run");
    let s = &default.summary;
    let f = &DEFAULT_FLOORS;
    assert!(s.exact_count_rate >= f.exact_count_rate, "exact-count rate {}", s.exact_count_rate);
    assert!(s.mean_detection_pct >= f.mean_detection_pct, "mean % detection {}", s.mean_detection_pct);
    assert!(s.mean_abs_count_error <= f.max_mean_abs_count_error, "mean abs count error {}", s.mean_abs_count_error);
    assert!(s.precision >= f.precision, "segment precision {}", s.precision);
    assert!(s.recall >= f.recall, "segment recall {}", s.recall);
    let stability = s.illumination_stability.expect("three light levels");
    assert!(stability >= f.illumination_stability, "illumination stability {stability}");
}

#[test]
fn the_generator_is_deterministic_and_thread_count_independent() {
    let first = |seed: u64| {
        let spec = scene_specs(1, seed, SizeSet::Small)[0];
        Scene::generate(&spec).photographs(&[1.0]).remove(0)
    };
    let a = first(SEED);
    let b = first(SEED);
    assert_eq!(a.jpeg, b.jpeg, "same seed, different bytes");
    let single = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| first(SEED));
    assert_eq!(a.jpeg, single.jpeg, "bytes depend on the thread count");
    let other = first(SEED + 1);
    assert_ne!(a.jpeg, other.jpeg, "different seeds, same bytes");

    let spec = scene_specs(1, SEED, SizeSet::Small)[0];
    assert_eq!(Scene::generate(&spec).truth, Scene::generate(&spec).truth);
    // The saved ground truth reads back (serde_json's float parsing may differ in the last bit).
    let truth = Scene::generate(&spec).truth;
    let json = serde_json::to_string(&truth).unwrap();
    let back: plantbranch_eval::scene::GroundTruth = serde_json::from_str(&json).unwrap();
    assert_eq!((back.count, back.branches.len(), back.jpeg_quality), (truth.count, truth.count, truth.jpeg_quality));
    for (a, b) in back.branches.iter().zip(&truth.branches) {
        assert_eq!(a.kind, b.kind);
        assert!(a.start.distance(b.start) < 1e-9 && a.end.distance(b.end) < 1e-9);
    }
}

#[test]
fn every_light_level_is_a_photo_of_the_same_scene() {
    let spec = scene_specs(1, SEED, SizeSet::Small)[0];
    let photos = Scene::generate(&spec).photographs(&LIGHT_LEVELS);
    assert_eq!(photos.len(), 3);
    let mean = |i: usize| photos[i].image.as_raw().iter().map(|&v| f64::from(v)).sum::<f64>();
    assert!(mean(0) > mean(1) && mean(1) > mean(2));
    for p in &photos {
        assert_eq!(p.image.dimensions(), (spec.width, spec.height));
        assert_eq!(&p.jpeg[..2], &[0xFF, 0xD8], "a JPEG file");
    }
}

// ---------------------------------------------------------------------------------------------
// The scorer on hand-made cases

fn truth(x0: f64, y0: f64, x1: f64, y1: f64, width_px: f64) -> TrueBranch {
    TrueBranch { kind: BranchKind::Side, start: Point::new(x0, y0), end: Point::new(x1, y1), width_px }
}

fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment { start: Point::new(x0, y0), end: Point::new(x1, y1) }
}

fn plant() -> Vec<TrueBranch> {
    vec![
        TrueBranch { kind: BranchKind::Stem, ..truth(100.0, 400.0, 110.0, 100.0, 6.0) },
        truth(105.0, 300.0, 200.0, 220.0, 4.0),
        truth(103.0, 250.0, 20.0, 180.0, 3.0),
    ]
}

fn as_found(t: &[TrueBranch]) -> Vec<Segment> {
    t.iter().map(|b| Segment { start: b.start, end: b.end }).collect()
}

#[test]
fn perfect_detection_scores_one() {
    let t = plant();
    let score = ImageScore::new(0, 1.0, &as_found(&t), &t);
    assert_eq!(score.matched, 3);
    let s = summarize(&[score]);
    assert_eq!((s.exact_count_rate, s.mean_detection_pct, s.mean_abs_count_error), (1.0, 100.0, 0.0));
    assert_eq!((s.precision, s.recall), (1.0, 1.0));
    // The polyline scores of the same answer (straight branches are 2-point polylines).
    let polylines: Vec<Vec<Point>> = t.iter().map(TrueBranch::polyline).collect();
    let s = summarize(&[score.with_polylines(&polylines, &t, 6.0)]);
    assert_eq!((s.length_recall, s.length_precision, s.branch_recall, s.branch_precision), (1.0, 1.0, 1.0, 1.0));
    // Half of a side branch missing: its length is missed, the branch still matches (≥ half each way).
    let mut cut = polylines.clone();
    cut[1] = vec![t[1].start, Point::new((t[1].start.x + t[1].end.x) / 2.0, (t[1].start.y + t[1].end.y) / 2.0)];
    cut.pop();
    let s = summarize(&[ImageScore::new(0, 1.0, &as_found(&t), &t).with_polylines(&cut, &t, 6.0)]);
    let total: f64 = t.iter().map(TrueBranch::length_px).sum();
    let missed = t[1].length_px() / 2.0 + t[2].length_px();
    // A little more is recalled than drawn: the missed pieces' ends lie within the tolerance of the
    // stem and of the kept half (≈ 6 px each).
    let drawn = (total - missed) / total;
    assert!((drawn..drawn + 0.03).contains(&s.length_recall), "{} vs {drawn}", s.length_recall);
    assert_eq!(s.length_precision, 1.0);
    assert!((s.branch_recall - 2.0 / 3.0).abs() < 1e-12);
}

#[test]
fn a_missed_branch_lowers_recall_only() {
    let t = plant();
    let found = &as_found(&t)[..2];
    let s = summarize(&[ImageScore::new(0, 1.0, found, &t)]);
    assert_eq!(s.precision, 1.0);
    assert!((s.recall - 2.0 / 3.0).abs() < 1e-12);
    assert_eq!(s.exact_count_rate, 0.0);
    assert!((s.mean_detection_pct - 100.0 * (1.0 - 1.0 / 3.0)).abs() < 1e-9);
}

#[test]
fn a_spurious_branch_lowers_precision_only() {
    let t = plant();
    let mut found = as_found(&t);
    // A pot rim: horizontal, far from every branch.
    found.push(seg(40.0, 420.0, 180.0, 420.0));
    let s = summarize(&[ImageScore::new(0, 1.0, &found, &t)]);
    assert_eq!(s.recall, 1.0);
    assert!((s.precision - 0.75).abs() < 1e-12);
    assert_eq!(s.mean_abs_count_error, 1.0);
}

#[test]
fn matching_tolerances_are_as_documented() {
    // A vertical true segment, 4 px wide: half width 2 + 1.5 px slack.
    let t = [truth(50.0, 200.0, 50.0, 100.0, 4.0)];
    let matches = |f: Segment| match_segments(&[f], &t, &TOLERANCE).len() == 1;
    assert!(matches(seg(50.0, 180.0, 50.0, 120.0)), "a piece of the segment");
    assert!(matches(seg(50.0, 120.0, 50.0, 180.0)), "reversed: directions are undirected");
    assert!(matches(seg(53.4, 180.0, 53.4, 120.0)), "3.4 px off the axis");
    assert!(!matches(seg(53.6, 180.0, 53.6, 120.0)), "3.6 px off the axis");
    // Narrow segments count as 3 px wide: 1.5 + 1.5 px.
    let narrow = [truth(50.0, 200.0, 50.0, 100.0, 1.0)];
    assert_eq!(match_segments(&[seg(52.9, 180.0, 52.9, 120.0)], &narrow, &TOLERANCE).len(), 1);
    assert_eq!(match_segments(&[seg(53.1, 180.0, 53.1, 120.0)], &narrow, &TOLERANCE).len(), 0);
    // Angles: rotate a 60 px segment about the true segment's midpoint.
    let rotated = |deg: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        seg(50.0 - 30.0 * s, 150.0 + 30.0 * c, 50.0 + 30.0 * s, 150.0 - 30.0 * c)
    };
    assert!(matches(rotated(5.9)));
    assert!(!matches(rotated(6.1)));
    assert!(matches(rotated(-5.9)));
    // The midpoint must project inside the true segment (y from 100 to 200).
    assert!(matches(seg(50.0, 230.0, 50.0, 170.0)), "midpoint at y = 200");
    assert!(!matches(seg(50.0, 240.0, 50.0, 180.0)), "midpoint at y = 210");
    // The angle check wraps at 180°: a near-horizontal true segment and a found one at 179°.
    let flat = [truth(0.0, 50.0, 100.0, 50.0, 4.0)];
    assert_eq!(match_segments(&[seg(100.0, 49.0, 0.0, 50.5)], &flat, &TOLERANCE).len(), 1);
}

#[test]
fn matching_is_one_to_one_and_prefers_the_closest() {
    let t = [truth(50.0, 200.0, 50.0, 100.0, 6.0)];
    // Both sides of a wide branch (σ = 0.55 sees its two edges): one match, the closer one.
    let found = [seg(52.5, 190.0, 52.5, 110.0), seg(48.0, 190.0, 48.0, 110.0)];
    assert_eq!(match_segments(&found, &t, &TOLERANCE), vec![(1, 0)]);
    let s = summarize(&[ImageScore::new(0, 1.0, &found, &t)]);
    assert_eq!((s.precision, s.recall), (0.5, 1.0));
}

#[test]
fn percentage_of_detection_reproduces_the_papers_table_1() {
    // (true, found, printed %) from Amean et al. 2013, Table 1.
    let table = [
        (5, 5, 100.0),
        (8, 7, 87.5),
        (4, 3, 75.0),
        (5, 4, 80.0),
        (5, 6, 80.0),
        (6, 4, 66.7),
        (5, 4, 80.0),
        (7, 5, 71.4),
        (5, 4, 80.0),
        (7, 4, 57.2), // the paper prints 57.2 for 100·(1 − 3/7) = 57.14
        (5, 4, 80.0),
        (5, 5, 100.0),
    ];
    for (true_count, found, printed) in table {
        let ours = detection_percentage(found, true_count);
        assert!((ours - printed).abs() < 0.1, "{found}/{true_count}: {ours} vs {printed}");
    }
    // Not clamped: more than twice the true count is negative.
    assert!((detection_percentage(11, 5) - (-20.0)).abs() < 1e-12);
    assert_eq!(detection_percentage(0, 5), 0.0);
}

#[test]
fn illumination_stability_compares_the_darkest_with_the_brightest() {
    let score =
        |scene, light, found_count| ImageScore { scene, light, true_count: 5, found_count, ..ImageScore::default() };
    let scores = [
        score(0, 1.0, 5),
        score(0, 0.6, 2),
        score(0, 0.35, 5), // stable: 5 and 5
        score(1, 1.0, 5),
        score(1, 0.6, 5),
        score(1, 0.35, 3), // not stable
    ];
    assert_eq!(illumination_stability(&scores), Some(0.5));
    assert_eq!(illumination_stability(&scores[..1]), None, "one light level: nothing to compare");
    let s = summarize(&scores);
    assert!((s.exact_count_rate - 4.0 / 6.0).abs() < 1e-12);
}
