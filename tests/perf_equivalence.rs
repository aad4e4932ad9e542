//! The speed work changes no result beyond rounding: a DCT-scaled JPEG decode followed by the area
//! downscale gives the analysis of the full decode followed by the same downscale.

use std::io::Cursor;

use image::codecs::jpeg::JpegEncoder;
use image::imageops::{self, FilterType};
use image::{ImageFormat, RgbImage};
use plantbranch::pipeline::decode::{DecodeLimits, decode_image, decode_image_scaled, required_long_side_px};
use plantbranch::pipeline::resize::{downscale_area, fit_within};
use plantbranch::pipeline::{Control, Model, Options, OverlayMode, Preset, analyze, analyze_decoded};

#[path = "common/exif.rs"]
mod exif;

use exif::with_exif_orientation;

const LIMITS: DecodeLimits = DecodeLimits { max_pixels: 40_000_000 };

/// The fixture photo (400 × 713) upscaled 4× (1600 × 2852) as a quality-90 JPEG: a "large upload".
fn large_jpeg() -> Vec<u8> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/original_image.jpg");
    let photo = image::open(path).expect("fixture photo").into_rgb8();
    let (w, h) = photo.dimensions();
    let large = imageops::resize(&photo, 4 * w, 4 * h, FilterType::Triangle);
    let mut out = Vec::new();
    large.write_with_encoder(JpegEncoder::new_with_quality(&mut out, 90)).expect("JPEG encoding");
    out
}

fn mean_abs_diff(a: &RgbImage, b: &RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let sum: u64 = a.as_raw().iter().zip(b.as_raw()).map(|(&x, &y)| u64::from(x.abs_diff(y))).sum();
    sum as f64 / a.as_raw().len() as f64
}

#[test]
fn scaled_decode_picks_the_smallest_scale_that_covers_the_request() {
    let bytes = large_jpeg();
    let full = decode_image(&bytes, &LIMITS).unwrap();
    assert_eq!((full.width, full.height), (1600, 2852));
    assert!(!full.is_reduced());
    for (side, decoded) in [
        (0, (1600, 2852)),
        (1600, (1600, 2852)),
        (1427, (1600, 2852)),
        (1426, (800, 1426)),
        (714, (800, 1426)),
        (713, (400, 713)),
        (300, (400, 713)),
    ] {
        let d = decode_image_scaled(&bytes, &LIMITS, side).unwrap();
        assert_eq!(d.rgb.dimensions(), decoded, "min side {side}");
        assert_eq!((d.width, d.height), (1600, 2852), "the frame is the upload's");
    }
    // EXIF orientation 6 (rotate 90° clockwise) is applied to the reduced copy and the frame.
    let rotated = with_exif_orientation(&bytes, 6);
    let d = decode_image_scaled(&rotated, &LIMITS, 700).unwrap();
    assert_eq!((d.orientation, d.width, d.height, d.rgb.dimensions()), (6, 2852, 1600, (713, 400)));
    let f = decode_image(&rotated, &LIMITS).unwrap();
    assert_eq!((f.orientation, f.width, f.height), (6, 2852, 1600));
    let (nw, nh) = fit_within(2852, 1600, 700).unwrap();
    assert!(mean_abs_diff(&downscale_area(&f.rgb, nw, nh), &downscale_area(&d.rgb, nw, nh)) < 1.0);
    // And to the 1/2-scale copy, which turns after halving.
    let d = decode_image_scaled(&rotated, &LIMITS, 1000).unwrap();
    assert_eq!((d.orientation, d.width, d.height, d.rgb.dimensions()), (6, 2852, 1600, (1426, 800)));
    let (nw, nh) = fit_within(2852, 1600, 1000).unwrap();
    assert!(mean_abs_diff(&downscale_area(&f.rgb, nw, nh), &downscale_area(&d.rgb, nw, nh)) < 0.5);
}

#[test]
fn scaled_decode_then_area_downscale_matches_the_full_decode_within_a_grey_level() {
    let bytes = large_jpeg();
    let full = decode_image(&bytes, &LIMITS).unwrap().rgb;
    for side in [1426, 1000, 700, 357] {
        let scaled = decode_image_scaled(&bytes, &LIMITS, side).unwrap();
        assert!(scaled.is_reduced());
        let (nw, nh) = fit_within(1600, 2852, side).unwrap();
        let diff = mean_abs_diff(&downscale_area(&full, nw, nh), &downscale_area(&scaled.rgb, nw, nh));
        assert!(diff < 1.0, "min side {side}: mean |difference| {diff} grey levels");
    }
    // PNG has no scaled decoding: the full image comes back.
    let mut png = Vec::new();
    full.write_to(&mut Cursor::new(&mut png), ImageFormat::Png).unwrap();
    assert_eq!(decode_image_scaled(&png, &LIMITS, 400).unwrap().rgb.dimensions(), (1600, 2852));
}

#[test]
fn the_default_analysis_is_the_same_from_a_scaled_decode() {
    let bytes = large_jpeg();
    let mut options = Options::preset_for(Preset::Default, Model::Lines);
    options.max_side_px = 512;
    options.overlay_mode = OverlayMode::None;
    let side = required_long_side_px(&options);
    assert_eq!(side, 512);
    let full = decode_image(&bytes, &LIMITS).unwrap().rgb;
    let scaled = decode_image_scaled(&bytes, &LIMITS, side).unwrap();
    assert_eq!(scaled.rgb.dimensions(), (400, 713), "1/4 scale");
    // What `analyze` does with `max_side_px = 512`: the area downscale to 512 px, then the stages.
    let (nw, nh) = fit_within(1600, 2852, 512).unwrap();
    let at_size = Options { max_side_px: 0, ..options };
    let a = analyze(&downscale_area(&full, nw, nh), &at_size).unwrap();
    let b = analyze(&downscale_area(&scaled.rgb, nw, nh), &at_size).unwrap();
    assert!(!a.branches.is_empty());
    assert_eq!(a.branches.len(), b.branches.len());
    for (x, y) in a.branches.iter().zip(&b.branches) {
        let far = |p: plantbranch::pipeline::definitions::Point, q: plantbranch::pipeline::definitions::Point| {
            (p.x - q.x).hypot(p.y - q.y)
        };
        // The input differs by ~0.3 grey levels on average; the progressive Hough moves a short,
        // weak branch (≈ 40 px, 40 votes) by a few pixels and degrees under such noise.
        assert!(far(x.start, y.start) < 8.0 && far(x.end, y.end) < 8.0, "{x:?} vs {y:?}");
        assert!((x.theta_deg - y.theta_deg).abs() <= 5.0, "{x:?} vs {y:?}");
    }
}

#[test]
fn the_service_path_from_a_scaled_decode_reports_the_uploads_frame() {
    // What `POST /v1/analyze` and `plantbranch analyze` do: decode at the scale the options allow,
    // then analyse in the upload's frame.
    let bytes = large_jpeg();
    let full = decode_image(&bytes, &LIMITS).unwrap();
    // A 400-px overlay: the 1/4-scale decode; a 1000-px overlay: the 1/2-scale one.
    for (overlay_side, decoded_size) in [(400, (400, 713)), (1000, (800, 1426))] {
        let mut options = Options::preset_for(Preset::Default, Model::Lines);
        options.overlay.max_side_px = overlay_side;
        let scaled = decode_image_scaled(&bytes, &LIMITS, required_long_side_px(&options)).unwrap();
        assert_eq!(scaled.rgb.dimensions(), decoded_size);
        let a = analyze(&full.rgb, &options).unwrap();
        let b = analyze_decoded(&scaled, &options, &Control::default()).unwrap();
        assert_eq!((b.width, b.height), (1600, 2852));
        assert_eq!((a.analysed_width, a.analysed_height), (b.analysed_width, b.analysed_height));
        let overlay = |x: &plantbranch::pipeline::Analysis| x.overlay.as_ref().unwrap().dimensions();
        assert_eq!(overlay(&a), overlay(&b));
        assert_eq!(overlay(&b), fit_within(1600, 2852, overlay_side).unwrap());
        assert!(!a.branches.is_empty());
        assert_eq!(a.branches.len(), b.branches.len(), "overlay {overlay_side}");
        // The same branches in upload pixels: ends within 2 % of the diagonal.
        let tolerance = 0.02 * 1600f64.hypot(2852.0);
        for (x, y) in a.branches.iter().zip(&b.branches) {
            let ends = [(x.start, y.start), (x.end, y.end)];
            assert!(ends.iter().all(|(p, q)| p.distance(*q) < tolerance), "{x:?} vs {y:?}");
        }
        // A photo already the size of its frame is analysed as by `analyze`.
        let c = analyze_decoded(&full, &options, &Control::default()).unwrap();
        assert_eq!(a.branches, c.branches);
    }
}
