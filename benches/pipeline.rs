//! Criterion benchmarks: each stage and the whole request path (decode → analysis → JSON and
//! overlay PNG) for both presets (`default` is the skeleton model), and `default` with `model=lines`, at 384×512, 1024×768 and
//! 4000×3000, as pixels per second; and the 12 MP JPEG decoded at full size, 1/2 and 1/4 (`decode/`).
//!
//! Run: `cargo bench --bench pipeline` (HTML reports in target/criterion/). The photo is the
//! `original_image.jpg` fixture resized to each size, so the content stays a real plant.

use std::hint::black_box;
use std::io::Cursor;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use image::imageops::FilterType;
use image::{ImageFormat, RgbImage};
use plantbranch::params;
use plantbranch::pipeline::decode::{
    DecodeLimits, DecodedImage, decode_image, decode_image_scaled, required_long_side_px,
};
use plantbranch::pipeline::{
    Model, Options, Preset, analyze, branches, components, gray, hough, resize, threshold, vesselness,
};
use plantbranch::report::{build_report, encode_png};

const SIZES: [(u32, u32); 3] = [(384, 512), (1024, 768), (4000, 3000)];

/// The rest of a request after decoding (started at `started`): analysis, overlay PNG, the JSON.
fn analyze_to_json(decoded: &DecodedImage, options: &Options, started: std::time::Instant) -> Vec<u8> {
    let decode = started.elapsed();
    let analysis = analyze(&decoded.rgb, options).unwrap();
    let png = analysis.overlay.as_ref().map(encode_png);
    let report = build_report(&analysis, options, decode, decoded.orientation, png.as_deref(), started.elapsed());
    serde_json::to_vec(&report).unwrap()
}

fn photo(w: u32, h: u32) -> RgbImage {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/original_image.jpg");
    let original = image::open(path).expect("fixture photo").into_rgb8();
    image::imageops::resize(&original, w, h, FilterType::Triangle)
}

fn jpeg(image: &RgbImage) -> Vec<u8> {
    let mut out = Vec::new();
    image.write_to(&mut Cursor::new(&mut out), ImageFormat::Jpeg).expect("JPEG encoding");
    out
}

fn presets() -> [(&'static str, Options); 2] {
    let mut paper = Options::paper();
    // The stages of the line model (Hough, grouping) with the `default` preset's values.
    let mut default = Options::preset_for(Preset::Default, Model::Lines);
    // Benchmarks measure the analysis at the size given, not the default's downscaling.
    paper.max_side_px = 0;
    default.max_side_px = 0;
    [("paper", paper), ("default", default)]
}

fn stages(c: &mut Criterion) {
    for (w, h) in SIZES {
        let rgb = photo(w, h);
        let pixels = u64::from(w) * u64::from(h);
        let mut group = c.benchmark_group(format!("stages/{w}x{h}"));
        group.throughput(Throughput::Elements(pixels));
        if pixels > 5_000_000 {
            group.sample_size(10).measurement_time(Duration::from_secs(8));
        }
        let gray_image = gray::rgb_to_gray(&rgb);
        group.bench_function("gray", |b| b.iter(|| gray::rgb_to_gray(black_box(&rgb))));
        // `default`'s analysis copy and the overlay (both presets), area-downscaled from a larger photo.
        let default = Options::default_preset();
        for (stage, side) in
            [("downscale_analysis", default.max_side_px), ("downscale_overlay", default.overlay.max_side_px)]
        {
            if let Some((nw, nh)) = resize::fit_within(w, h, side) {
                group.bench_function(stage, |b| b.iter(|| resize::downscale_area(black_box(&rgb), nw, nh)));
            }
        }
        for (name, options) in presets() {
            let v = vesselness::frangi(&gray_image, &options.frangi);
            group.bench_function(BenchmarkId::new("vesselness", name), |b| {
                b.iter(|| vesselness::frangi(black_box(&gray_image), &options.frangi))
            });
            let level = threshold::threshold_level(&v, options.threshold);
            group.bench_function(BenchmarkId::new("threshold", name), |b| {
                b.iter(|| threshold::binarize(&v, threshold::threshold_level(black_box(&v), options.threshold)))
            });
            let mask = threshold::binarize(&v, level);
            group.bench_function(BenchmarkId::new("size_filter", name), |b| {
                b.iter(|| components::remove_small_components(black_box(&mask), &options.size_filter))
            });
            let filtered = components::remove_small_components(&mask, &options.size_filter);
            group.bench_function(BenchmarkId::new("hough_transform", name), |b| {
                b.iter(|| hough::hough_transform(black_box(&filtered), &options.hough))
            });
            let acc = hough::hough_transform(&filtered, &options.hough);
            group.bench_function(BenchmarkId::new("hough_peaks_segments", name), |b| {
                b.iter(|| {
                    let peaks = hough::find_peaks(black_box(&acc), &options.peaks);
                    hough::extract_segments(&filtered, &acc, &peaks, &options.segments)
                })
            });
            let peaks = hough::find_peaks(&acc, &options.peaks);
            let segments = hough::extract_segments(&filtered, &acc, &peaks, &options.segments);
            group.bench_function(BenchmarkId::new("branches", name), |b| {
                b.iter(|| branches::cluster_lines(black_box(&segments), &options.branches))
            });
        }
        group.finish();
    }
}

fn whole_request(c: &mut Criterion) {
    for (w, h) in SIZES {
        let bytes = jpeg(&photo(w, h));
        let pixels = u64::from(w) * u64::from(h);
        let mut group = c.benchmark_group(format!("request/{w}x{h}"));
        group.throughput(Throughput::Elements(pixels));
        if pixels > 5_000_000 {
            group.sample_size(10).measurement_time(Duration::from_secs(10));
        }
        for (name, _) in presets() {
            let options = params::options_from_pairs([("preset", params::RawValue::Text(name))]).unwrap();
            group.bench_function(BenchmarkId::new("decode_analyze_json_png", name), |b| {
                b.iter(|| {
                    let started = std::time::Instant::now();
                    let decoded = decode_image(black_box(&bytes), &DecodeLimits { max_pixels: 40_000_000 }).unwrap();
                    analyze_to_json(&decoded, &options, started)
                })
            });
            if name == "default" {
                // The line model in the same request (DESIGN.md §5.4 budget: `default`, now the
                // skeleton model, within 2× of `default_lines`).
                let pairs = [("preset", params::RawValue::Text(name)), ("model", params::RawValue::Text("lines"))];
                let lines = params::options_from_pairs(pairs).unwrap();
                group.bench_function(BenchmarkId::new("decode_analyze_json_png", "default_lines"), |b| {
                    b.iter(|| {
                        let started = std::time::Instant::now();
                        let decoded =
                            decode_image(black_box(&bytes), &DecodeLimits { max_pixels: 40_000_000 }).unwrap();
                        analyze_to_json(&decoded, &lines, started)
                    })
                });
            }
            // JSON without the overlay, the JPEG decoded at the smallest scale that
            // covers the analysis size (what the service does once `analyze` takes the frame).
            let pairs = [("preset", params::RawValue::Text(name)), ("overlay", params::RawValue::Text("none"))];
            let options = params::options_from_pairs(pairs).unwrap();
            let side = required_long_side_px(&options);
            if side > 0 && 4 * side <= w.max(h) {
                group.bench_function(BenchmarkId::new("scaled_decode_analyze_json", name), |b| {
                    b.iter(|| {
                        let started = std::time::Instant::now();
                        let limits = DecodeLimits { max_pixels: 40_000_000 };
                        let decoded = decode_image_scaled(black_box(&bytes), &limits, side).unwrap();
                        analyze_to_json(&decoded, &options, started)
                    })
                });
            }
        }
        group.finish();
    }
}

/// The JPEG decodes of a 12 MP photo as the service takes them (issue 18): full size, and at 1/2
/// (for the 1600-px overlay) and 1/4 (for the 512-px analysis alone) in the DCT domain.
fn decodes(c: &mut Criterion) {
    let (w, h) = (4000, 3000);
    let bytes = jpeg(&photo(w, h));
    let limits = DecodeLimits { max_pixels: 40_000_000 };
    let mut group = c.benchmark_group(format!("decode/{w}x{h}"));
    group.throughput(Throughput::Elements(u64::from(w) * u64::from(h)));
    group.sample_size(10).measurement_time(Duration::from_secs(5));
    for (name, side) in [("full", 0), ("half", 1600), ("quarter", 512)] {
        group.bench_function(name, |b| b.iter(|| decode_image_scaled(black_box(&bytes), &limits, side).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, stages, whole_request, decodes);
criterion_main!(benches);
