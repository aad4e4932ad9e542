//! The real-roots scorer on the three TILLMore-CDC photos in `eval/fixtures/tillmore/` (train
//! split, GPL-3, see its README): the tracings read as documented, score themselves perfectly, and
//! the pipeline's answer on them stays above its floors. The whole splits are in
//! `shared/real/tillmore-cdc/`; `cargo run --release -p plantbranch-eval --bin roots` prints their
//! table.

use std::path::PathBuf;

use plantbranch::pipeline::definitions::Point;
use plantbranch_eval::roots::{self, list_pairs, read_tracing, score_photo, summarize, tolerance_px};
use plantbranch_eval::{found_polylines, options_from_overrides};

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/tillmore")
}

/// Floors for the `default` preset on the three photos: means over them. The line model finds
/// ≈ nothing along the roots (measured recall 0.014, precision 0.107, count error 8.33), so the
/// floors are zero until a model that traces roots is the default; then set them ≈ 0.05 under
/// the measured figures (printed by `cargo test --release -p plantbranch-eval --test roots --
/// --nocapture`).
const MIN_LENGTH_RECALL: f64 = 0.0;
const MIN_LENGTH_PRECISION: f64 = 0.0;
const MAX_MEAN_ABS_COUNT_ERROR: f64 = 30.0;

#[test]
fn the_fixture_tracings_read_as_documented() {
    let pairs = list_pairs(&fixtures()).unwrap();
    let names: Vec<&str> = pairs.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["439", "444R", "629"]);
    for pair in &pairs {
        let traced = read_tracing(pair).unwrap();
        let want = match pair.name.as_str() {
            "439" => 13,
            "444R" => 4,
            _ => 11,
        };
        assert_eq!(traced.len(), want, "{}: roots", pair.name);
        assert!(traced.iter().all(|r| r.len() >= 2), "{}: every root is a polyline", pair.name);
        // Every point is inside the photo.
        let (w, h) = image::image_dimensions(&pair.image).unwrap();
        let inside = |p: &Point| (0.0..f64::from(w)).contains(&p.x) && (0.0..f64::from(h)).contains(&p.y);
        assert!(traced.iter().flatten().all(inside), "{}: points inside {w}×{h}", pair.name);
        // The tracing scores itself 1/1/0; moved off the photo it scores 0.
        let tol = tolerance_px(w, h);
        let s = score_photo(&pair.name, &traced, &traced, tol);
        assert_eq!((s.length_recall, s.length_precision, s.count_error()), (1.0, 1.0, 0));
        let away: Vec<Vec<Point>> =
            traced.iter().map(|r| r.iter().map(|p| Point::new(p.x + f64::from(w), p.y)).collect()).collect();
        let s = score_photo(&pair.name, &away, &traced, tol);
        assert_eq!((s.length_recall, s.length_precision), (0.0, 0.0));
        // Every other root: about half the length (roots differ in length, so not exactly).
        let half: Vec<Vec<Point>> = traced.iter().step_by(2).cloned().collect();
        let s = score_photo(&pair.name, &half, &traced, tol);
        assert_eq!(s.length_precision, 1.0);
        assert!((0.3..=0.9).contains(&s.length_recall), "{}: recall {}", pair.name, s.length_recall);
    }
}

/// Scores the analysis with `overrides` (`KEY=VALUE;…`) of every fixture photo and prints the rows.
fn score_fixtures(overrides: &str) -> roots::Summary {
    let options = options_from_overrides([overrides]).unwrap();
    let mut scores = Vec::new();
    for pair in list_pairs(&fixtures()).unwrap() {
        let photo = image::open(&pair.image).unwrap().into_rgb8();
        let traced = read_tracing(&pair).unwrap();
        let (found, _) = found_polylines(&photo, &options);
        let found = found.unwrap_or_else(|e| panic!("{}: {e}", pair.name));
        scores.push(score_photo(&pair.name, &found, &traced, tolerance_px(photo.width(), photo.height())));
    }
    print!("{}", roots::markdown_photo_rows(if overrides.is_empty() { "default" } else { overrides }, &scores));
    let s = summarize(&scores);
    println!(
        "mean length recall {:.3}, precision {:.3}, |count error| {:.2}",
        s.length_recall, s.length_precision, s.mean_abs_count_error
    );
    s
}

#[test]
fn the_default_preset_stays_above_its_floors_on_the_fixture_roots() {
    let s = score_fixtures("");
    assert_eq!(s.photos, 3);
    assert!(s.length_recall >= MIN_LENGTH_RECALL, "length recall {}", s.length_recall);
    assert!(s.length_precision >= MIN_LENGTH_PRECISION, "length precision {}", s.length_precision);
    assert!(s.mean_abs_count_error <= MAX_MEAN_ABS_COUNT_ERROR, "count error {}", s.mean_abs_count_error);
}

/// Floors for `model=skeleton;ridges=bright` on the three photos: means over them, a little under
/// what was measured when they were last set (recall 0.974, precision 0.807, |count error| 1.00,
/// once pale paths inside the photo were no longer judged by colour; before: 0.948, 0.794, 1.00,
/// and 0.947, 0.768, 1.33 before crossing roots were paired).
const SKELETON_MIN_LENGTH_RECALL: f64 = 0.92;
const SKELETON_MIN_LENGTH_PRECISION: f64 = 0.76;
const SKELETON_MAX_MEAN_ABS_COUNT_ERROR: f64 = 2.0;

#[test]
fn the_skeleton_model_traces_the_fixture_roots() {
    let s = score_fixtures("model=skeleton;ridges=bright");
    assert!(s.length_recall >= SKELETON_MIN_LENGTH_RECALL, "length recall {}", s.length_recall);
    assert!(s.length_precision >= SKELETON_MIN_LENGTH_PRECISION, "length precision {}", s.length_precision);
    assert!(s.mean_abs_count_error <= SKELETON_MAX_MEAN_ABS_COUNT_ERROR, "count error {}", s.mean_abs_count_error);
}
