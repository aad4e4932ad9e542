//! Pipeline regression against reference numbers and whole-pipeline properties.
//!
//! Reference arrays are copies from `shared/reference/` (scikit-image 0.26 and emulations of
//! Kroon's FrangiFilter2D and MATLAB graythresh/bwareaopen; see tests/fixtures/reference/README.md).

use std::path::PathBuf;

use image::{Rgb, RgbImage};
use plantbranch::npy::read_npy;
use plantbranch::pipeline::components::remove_small_components;
use plantbranch::pipeline::definitions::GrayF32;
use plantbranch::pipeline::gray::rgb_to_gray;
use plantbranch::pipeline::threshold::{binarize, otsu_level};
use plantbranch::pipeline::{Model, Options, Preset, analyze};
use serde_json::Value;

const STEMS: [&str; 3] = ["original_image", "original_img", "setaria_small_plant_rgb"];

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

fn reference(name: &str) -> PathBuf {
    fixture("reference").join(name)
}

fn read_f32(name: &str) -> GrayF32 {
    let bytes = std::fs::read(reference(name)).unwrap();
    let (shape, data) = read_npy::<f32>(&bytes).unwrap();
    GrayF32::from_raw(shape[1] as u32, shape[0] as u32, data).unwrap()
}

fn hough_json(stem: &str) -> Value {
    serde_json::from_slice(&std::fs::read(reference(&format!("{stem}.paper_hough_dark.json"))).unwrap()).unwrap()
}

#[test]
fn gray_of_the_png_fixture_matches_matlab_rgb2gray() {
    let photo = image::open(fixture("setaria_small_plant_rgb.png")).unwrap().into_rgb8();
    let ours = rgb_to_gray(&photo);
    let expected = read_f32("setaria_small_plant_rgb.gray.npy");
    assert_eq!(ours.dimensions(), expected.dimensions());
    let max_diff = ours.as_raw().iter().zip(expected.as_raw()).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
    assert!(max_diff <= 1e-3, "max |Δ| = {max_diff}");
}

#[test]
fn otsu_level_and_size_filter_match_graythresh_and_bwareaopen() {
    for stem in STEMS {
        let vesselness = read_f32(&format!("{stem}.paper_frangi_dark.npy"));
        let expected = hough_json(stem);
        let level = otsu_level(&vesselness);
        let want = expected["otsu_threshold"].as_f64().unwrap();
        assert!((f64::from(level) - want).abs() < 1e-6, "{stem}: level {level} vs {want}");
        let mask = binarize(&vesselness, level);
        let foreground = mask.as_raw().iter().filter(|&&v| v != 0).count();
        assert_eq!(foreground as u64, expected["foreground_px"].as_u64().unwrap(), "{stem}: foreground");
        let filtered = remove_small_components(&mask, &Options::paper().size_filter);
        let want_mask = image::open(reference(&format!("{stem}.paper_filtered_dark.png"))).unwrap().into_luma8();
        assert_eq!(filtered.dimensions(), want_mask.dimensions());
        let mismatches =
            filtered.as_raw().iter().zip(want_mask.as_raw()).filter(|(a, b)| (**a != 0) != (**b != 0)).count();
        assert_eq!(mismatches, 0, "{stem}: filtered mask differs in {mismatches} pixels");
        let kept = filtered.as_raw().iter().filter(|&&v| v != 0).count();
        assert_eq!(kept as u64, expected["filtered_px"].as_u64().unwrap(), "{stem}: filtered");
    }
}

/// A straight bar from one end point to the other, `(x, y)` pixels.
type Bar = ((f64, f64), (f64, f64));

/// A light background with `bars` dark straight bars of width `width`, drawn from end to end.
fn bars_image(w: u32, h: u32, bars: &[Bar], width: f64) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let (px, py) = (f64::from(x), f64::from(y));
        let on_bar = bars.iter().any(|&((ax, ay), (bx, by))| {
            let (dx, dy) = (bx - ax, by - ay);
            let len2 = dx * dx + dy * dy;
            let t = ((px - ax) * dx + (py - ay) * dy) / len2;
            if !(0.0..=1.0).contains(&t) {
                return false;
            }
            let dist = ((px - ax) * dy - (py - ay) * dx).abs() / len2.sqrt();
            dist <= width / 2.0
        });
        if on_bar { Rgb([60, 50, 40]) } else { Rgb([220, 220, 215]) }
    })
}

fn end_points_match(found: &[plantbranch::pipeline::branches::Branch], want: &[Bar], tol: f64) {
    for &(a, b) in want {
        let hit = found.iter().any(|br| {
            let d = |p: plantbranch::pipeline::definitions::Point, q: (f64, f64)| (p.x - q.0).hypot(p.y - q.1);
            (d(br.start, a) <= tol && d(br.end, b) <= tol) || (d(br.start, b) <= tol && d(br.end, a) <= tol)
        });
        assert!(hit, "no branch within {tol} px of {a:?}–{b:?}; found {found:#?}");
    }
}

#[test]
fn separated_bars_give_one_branch_each_with_end_points_within_3px() {
    let bars = [((40.0, 30.0), (40.0, 230.0)), ((110.0, 40.0), (260.0, 120.0)), ((120.0, 220.0), (270.0, 220.0))];
    let photo = bars_image(300, 260, &bars, 1.0);
    for options in [Options::paper(), Options::preset_for(Preset::Default, Model::Lines)] {
        let analysis = analyze(&photo, &options).unwrap();
        assert_eq!(analysis.branches.len(), bars.len(), "{:?}: {:#?}", options.preset, analysis.branches);
        end_points_match(&analysis.branches, &bars, 3.0);
    }
}

#[test]
fn blank_image_has_no_branches_for_either_preset() {
    for value in [0u8, 128, 255] {
        let photo = RgbImage::from_pixel(120, 90, Rgb([value, value, value]));
        for options in [Options::paper(), Options::preset_for(Preset::Default, Model::Lines), Options::default_preset()]
        {
            let analysis = analyze(&photo, &options).unwrap();
            assert!(analysis.branches.is_empty(), "{value}: {:?}", analysis.branches);
            let overlay = analysis.overlay.unwrap();
            assert_eq!(overlay.dimensions(), (120, 90));
        }
    }
}

#[test]
fn downscaled_analysis_reports_photo_coordinates() {
    let bars = [((100.0, 60.0), (100.0, 700.0)), ((300.0, 100.0), (700.0, 500.0))];
    let photo = bars_image(800, 760, &bars, 4.0);
    let mut options = Options::preset_for(Preset::Default, Model::Lines);
    options.max_side_px = 400;
    let analysis = analyze(&photo, &options).unwrap();
    assert_eq!((analysis.width, analysis.height), (800, 760));
    assert_eq!((analysis.analysed_width, analysis.analysed_height), (400, 380));
    assert_eq!(analysis.branches.len(), 2, "{:#?}", analysis.branches);
    end_points_match(&analysis.branches, &bars, 8.0);
}
