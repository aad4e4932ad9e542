//! Times each pipeline stage (median of N runs) and the whole analysis, printing one JSON object a
//! line; `bench/compare_peers.sh` joins them with the Python peers' (`bench/peers.py`).
//!
//! ```text
//! cargo run --release --example bench_stages -- stages IMAGE... [--runs 51] [--mask-dir DIR]
//! cargo run --release --example bench_stages -- overlay IMAGE [--runs 11]   # downscale methods
//! cargo run --release --example bench_stages -- png IMAGE [--runs 11]       # PNG settings
//! cargo run --release --example bench_stages -- decode IMAGE [--runs 11]       # full and scaled decode
//! cargo run --release --example bench_stages -- fixture IN OUT.jpg WIDTH HEIGHT  # as benches/pipeline.rs
//! cargo run --release --example bench_stages -- loop IMAGE [--runs 200] [--preset default] [--model lines|skeleton] [--scaled] [--pool] [--portable|--avx2]  # for profilers
//! cargo run --release --example bench_stages -- digest IMAGE... [--pool] [--portable|--avx2]  # a hash of every stage's output, per preset and size
//! ```
//!
//! `digest` is the before/after check of speed work: a change that keeps every number keeps every
//! line of its output (the overlay is hashed as decoded pixels, so a different PNG encoding of the
//! same pixels gives the same digest; the PNG's size is printed beside it).
//!
//! `--scaled` (and the `whole_scaled` stage) runs the request path with the decode-time
//! downscaling the service uses (`decode_image_scaled` with `required_long_side_px`, then
//! `analyze_decoded`): same analysis and overlay sizes.
//!
//! `stages` runs both presets with `max_side_px = 0` (the image as given) for the stage timings, and
//! the whole request path (decode → analysis → JSON with the overlay PNG inline) with the preset as
//! shipped. With `--mask-dir` it writes each preset's size-filtered mask as
//! `mask_{preset}_{W}x{H}.png` so the peers can run their Hough on the very same mask.

use std::hint::black_box;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use image::codecs::png::{CompressionType, FilterType as PngFilter, PngEncoder};
use image::imageops::{self, FilterType};
use image::{GrayImage, ImageFormat};
use plantbranch::params;
use plantbranch::pipeline::decode::{DecodeLimits, decode_image, decode_image_scaled, required_long_side_px};
use plantbranch::pipeline::resize;
use plantbranch::pipeline::vesselness::simd;
use plantbranch::pipeline::{
    Control, Options, StageCapture, analyze, analyze_decoded, branches, components, gray, hough, overlay, threshold,
    vesselness,
};
use plantbranch::report::{build_report, encode_png};
use serde_json::json;

const LIMITS: DecodeLimits = DecodeLimits { max_pixels: 40_000_000 };

/// Median wall time of `runs` calls of `f`, after one warm-up call.
fn median_ms<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    black_box(f());
    let mut times: Vec<Duration> = (0..runs.max(1))
        .map(|_| {
            let t = Instant::now();
            black_box(f());
            t.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2].as_secs_f64() * 1e3
}

fn emit(image: &str, preset: &str, stage: &str, ms: f64, runs: usize, extra: serde_json::Value) {
    let mut line = json!({"side": "rust", "image": image, "preset": preset, "stage": stage,
                          "ms": (ms * 1e4).round() / 1e4, "runs": runs,
                          "threads": rayon::current_num_threads()});
    if let (Some(obj), Some(more)) = (line.as_object_mut(), extra.as_object()) {
        obj.extend(more.clone());
    }
    println!("{line}");
}

fn stages(path: &Path, runs: usize, mask_dir: Option<&Path>) {
    let bytes = std::fs::read(path).expect("readable image");
    let rgb = decode_image(&bytes, &LIMITS).expect("decodable image").rgb;
    let (w, h) = rgb.dimensions();
    let name = format!("{w}x{h}");
    let none = json!({});
    emit(&name, "-", "decode", median_ms(runs, || decode_image(&bytes, &LIMITS).unwrap()), runs, none.clone());
    let g = gray::rgb_to_gray(&rgb);
    emit(&name, "-", "gray", median_ms(runs, || gray::rgb_to_gray(&rgb)), runs, none.clone());
    for preset in ["paper", "default"] {
        let shipped = params::options_from_pairs([("preset", params::RawValue::Text(preset))]).unwrap();
        let o = Options { max_side_px: 0, ..shipped.clone() };
        let v = vesselness::frangi(&g, &o.frangi);
        emit(&name, preset, "vesselness", median_ms(runs, || vesselness::frangi(&g, &o.frangi)), runs, none.clone());
        let level = threshold::threshold_level(&v, o.threshold);
        let t = median_ms(runs, || threshold::binarize(&v, threshold::threshold_level(&v, o.threshold)));
        emit(&name, preset, "threshold", t, runs, none.clone());
        let mask = threshold::binarize(&v, level);
        let t = median_ms(runs, || components::remove_small_components(&mask, &o.size_filter));
        emit(&name, preset, "size_filter", t, runs, none.clone());
        let filtered = components::remove_small_components(&mask, &o.size_filter);
        let foreground = filtered.pixels().filter(|p| p.0[0] != 0).count();
        if let Some(dir) = mask_dir {
            let out = GrayImage::from_fn(w, h, |x, y| image::Luma([filtered.get_pixel(x, y).0[0].min(1) * 255]));
            out.save(dir.join(format!("mask_{preset}_{name}.png"))).expect("writable mask dir");
        }
        let t = median_ms(runs, || hough::hough_transform(&filtered, &o.hough));
        emit(&name, preset, "hough_transform", t, runs, json!({"foreground_px": foreground}));
        let acc = hough::hough_transform(&filtered, &o.hough);
        emit(&name, preset, "hough_peaks", median_ms(runs, || hough::find_peaks(&acc, &o.peaks)), runs, none.clone());
        let peaks = hough::find_peaks(&acc, &o.peaks);
        let t = median_ms(runs, || hough::extract_segments(&filtered, &acc, &peaks, &o.segments));
        emit(&name, preset, "hough_segments", t, runs, none.clone());
        let t = median_ms(runs, || {
            let acc = hough::hough_transform(&filtered, &o.hough);
            hough::find_peaks(&acc, &o.peaks)
        });
        emit(&name, preset, "hough_transform_peaks", t, runs, json!({"max_votes": acc.max_votes()}));
        let segments = hough::extract_segments(&filtered, &acc, &peaks, &o.segments);
        let t = median_ms(runs, || branches::cluster_lines(&segments, &o.branches));
        emit(&name, preset, "branches", t, runs, none.clone());
        let found = branches::cluster_lines(&segments, &o.branches);
        let t = median_ms(runs, || overlay::draw_overlay(&rgb, &found, &o.overlay));
        emit(&name, preset, "overlay_draw", t, runs, none.clone());
        let drawn = overlay::draw_overlay(&rgb, &found, &o.overlay);
        emit(&name, preset, "png_encode", median_ms(runs, || encode_png(&drawn)), runs, none.clone());
        let analysis = analyze(&rgb, &o).unwrap();
        let t = median_ms(runs, || analyze(&rgb, &o).unwrap());
        emit(&name, preset, "analyze", t, runs, json!({"count": analysis.branches.len()}));
        let t = median_ms(runs, || whole_request(&bytes, &shipped));
        emit(&name, preset, "whole", t, runs, json!({"json_bytes": whole_request(&bytes, &shipped).len()}));
        let t = median_ms(runs, || whole_request_scaled(&bytes, &shipped));
        emit(&name, preset, "whole_scaled", t, runs, json!({"max_side_px": shipped.max_side_px}));
    }
}

/// [`whole_request`] with decode-time downscaling: the JPEG decoded at the smallest scale (1/4 in
/// the DCT domain, or 1/2) that still covers the analysis and overlay sizes, then analysed in the
/// upload's frame (`analyze_decoded`), exactly as `POST /v1/analyze` does.
fn whole_request_scaled(bytes: &[u8], options: &Options) -> Vec<u8> {
    let started = Instant::now();
    let decoded = decode_image_scaled(bytes, &LIMITS, required_long_side_px(options)).unwrap();
    let decode = started.elapsed();
    let control = Control { cancel: None, capture: StageCapture::Discard };
    let analysis = analyze_decoded(&decoded, options, &control).unwrap();
    let png = analysis.overlay.as_ref().map(encode_png);
    let report = build_report(&analysis, options, decode, decoded.orientation, png.as_deref(), started.elapsed());
    serde_json::to_vec(&report).unwrap()
}

/// decode → analysis → JSON with the overlay PNG inline, as `POST /v1/analyze` does.
fn whole_request(bytes: &[u8], options: &Options) -> Vec<u8> {
    let started = Instant::now();
    let decoded = decode_image(bytes, &LIMITS).unwrap();
    let decode = started.elapsed();
    let analysis = analyze(&decoded.rgb, options).unwrap();
    let png = analysis.overlay.as_ref().map(encode_png);
    let report = build_report(&analysis, options, decode, decoded.orientation, png.as_deref(), started.elapsed());
    serde_json::to_vec(&report).unwrap()
}

/// FNV-1a over `bytes`: a stable digest for comparing outputs across builds.
fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

fn digest_f32(values: &[f32]) -> u64 {
    fnv1a(values.iter().flat_map(|v| v.to_bits().to_le_bytes()))
}

/// One line per preset and analysis size: digests of every stage, the branches and the overlay.
fn digest(path: &Path) {
    use plantbranch::pipeline::analyze_with;
    let bytes = std::fs::read(path).expect("readable image");
    let rgb = decode_image(&bytes, &LIMITS).expect("decodable image").rgb;
    let name = format!("{}x{}", rgb.width(), rgb.height());
    for preset in ["paper", "default"] {
        let shipped = params::options_from_pairs([("preset", params::RawValue::Text(preset))]).unwrap();
        for max_side in [shipped.max_side_px, 256] {
            let o = Options { max_side_px: max_side, ..shipped.clone() };
            let control = Control { cancel: None, capture: StageCapture::Keep };
            let a = analyze_with(&rgb, &o, &control).unwrap();
            let s = a.stages.as_ref().expect("stages kept");
            let segments: Vec<u8> = s
                .segments
                .iter()
                .flat_map(|g| {
                    let head = [g.start[0], g.start[1], g.end[0], g.end[1], g.votes, g.pixels.len() as u32];
                    head.into_iter()
                        .flat_map(u32::to_le_bytes)
                        .chain(g.theta_deg.to_le_bytes())
                        .chain(g.rho_px.to_le_bytes())
                        .chain(g.pixels.iter().flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes())))
                        .collect::<Vec<u8>>()
                })
                .collect();
            let branches: Vec<u8> = a
                .branches
                .iter()
                .flat_map(|b| {
                    [b.theta_deg, b.rho_px, b.start.x, b.start.y, b.end.x, b.end.y]
                        .into_iter()
                        .flat_map(f64::to_le_bytes)
                        .chain(b.votes.to_le_bytes())
                        .collect::<Vec<u8>>()
                })
                .collect();
            let overlay = a.overlay.as_ref().expect("overlay drawn");
            let png = encode_png(overlay);
            let decoded =
                image::load_from_memory_with_format(&png, ImageFormat::Png).expect("our PNG decodes").into_rgb8();
            assert_eq!(&decoded, overlay, "the PNG decodes to the overlay");
            let line = json!({
                "image": name, "preset": preset, "max_side_px": max_side,
                "gray": format!("{:016x}", digest_f32(s.gray.as_raw())),
                "vesselness": format!("{:016x}", digest_f32(s.vesselness.as_raw())),
                "level": s.threshold_level.to_bits(),
                "mask": format!("{:016x}", fnv1a(s.mask.as_raw().iter().copied())),
                "filtered": format!("{:016x}", fnv1a(s.filtered.as_raw().iter().copied())),
                "votes": format!("{:016x}", fnv1a(s.accumulator.iter().flat_map(|a| a.votes.iter().flat_map(|v| v.to_le_bytes())))),
                "segments": format!("{}:{:016x}", s.segments.len(), fnv1a(segments)),
                "branches": format!("{}:{:016x}", a.branches.len(), fnv1a(branches)),
                "overlay": format!("{:016x}", fnv1a(overlay.as_raw().iter().copied())),
                "png_bytes": png.len(),
            });
            println!("{line}");
        }
    }
}

fn overlay_methods(path: &Path, runs: usize) {
    let rgb = image::open(path).expect("readable image").into_rgb8();
    let (w, h) = rgb.dimensions();
    let name = format!("{w}x{h}");
    for side in [1600u32, 1024] {
        let Some((nw, nh)) = resize::fit_within(w, h, side) else { continue };
        let extra = json!({"to": format!("{nw}x{nh}")});
        let t = median_ms(runs, || imageops::resize(&rgb, nw, nh, FilterType::Triangle));
        emit(&name, "-", "resize_triangle", t, runs, extra.clone());
        let t = median_ms(runs, || imageops::thumbnail(&rgb, nw, nh));
        emit(&name, "-", "resize_thumbnail", t, runs, extra.clone());
        let t = median_ms(runs, || resize::downscale_area(&rgb, nw, nh));
        emit(&name, "-", "resize_area_int", t, runs, extra.clone());
        let a = imageops::resize(&rgb, nw, nh, FilterType::Triangle);
        let b = resize::downscale_area(&rgb, nw, nh);
        let diff: u64 = a.as_raw().iter().zip(b.as_raw()).map(|(&x, &y)| u64::from(x.abs_diff(y))).sum();
        let mean = diff as f64 / a.as_raw().len() as f64;
        emit(&name, "-", "resize_mean_abs_diff_triangle_vs_area", mean, 1, extra);
    }
}

fn png_settings(path: &Path, runs: usize) {
    let rgb = image::open(path).expect("readable image").into_rgb8();
    let (w, h) = rgb.dimensions();
    let canvas = match resize::fit_within(w, h, 1600) {
        Some((nw, nh)) => resize::downscale_area(&rgb, nw, nh),
        None => rgb,
    };
    let name = format!("{}x{}", canvas.width(), canvas.height());
    let encode = |c: CompressionType, f: PngFilter| {
        let mut out = Vec::new();
        canvas.write_with_encoder(PngEncoder::new_with_quality(Cursor::new(&mut out), c, f)).unwrap();
        out
    };
    let settings = [
        ("Fast", CompressionType::Fast),
        ("Level1", CompressionType::Level(1)),
        ("Default", CompressionType::Default),
        ("Uncompressed", CompressionType::Uncompressed),
    ];
    let filters = [
        ("Adaptive", PngFilter::Adaptive),
        ("NoFilter", PngFilter::NoFilter),
        ("Sub", PngFilter::Sub),
        ("Up", PngFilter::Up),
        ("Paeth", PngFilter::Paeth),
    ];
    for (cn, c) in settings {
        for (fname, f) in filters {
            if matches!(c, CompressionType::Uncompressed) && fname != "NoFilter" {
                continue;
            }
            // PNG_ONLY=Fast_Paeth runs one setting (e.g. under callgrind).
            if std::env::var("PNG_ONLY").is_ok_and(|only| only != format!("{cn}_{fname}")) {
                continue;
            }
            let t = median_ms(runs, || encode(c, f));
            let bytes = encode(c, f).len();
            emit(&name, "-", &format!("png_{cn}_{fname}"), t, runs, json!({"bytes": bytes}));
        }
    }
}

fn decode_only(path: &Path, runs: usize) {
    let bytes = std::fs::read(path).expect("readable image");
    let d = decode_image(&bytes, &LIMITS).expect("decodable image");
    let (w, h) = d.rgb.dimensions();
    let name = format!("{w}x{h}");
    let t = median_ms(runs, || decode_image(&bytes, &LIMITS).unwrap());
    emit(&name, "-", "decode", t, runs, json!({"bytes": bytes.len()}));
    // Scaled decodes (1/2 for the 1600-px overlay, 1/4 in the DCT domain for the 512-px analysis),
    // and how far their area downscale is from the full decode's.
    for side in [1600u32, 512] {
        let scaled = decode_image_scaled(&bytes, &LIMITS, side).unwrap();
        let t = median_ms(runs, || decode_image_scaled(&bytes, &LIMITS, side).unwrap());
        let (sw, sh) = scaled.rgb.dimensions();
        let Some((nw, nh)) = resize::fit_within(w, h, side) else { continue };
        let a = resize::downscale_area(&d.rgb, nw, nh);
        let b = resize::downscale_area(&scaled.rgb, nw, nh);
        let diffs: Vec<u8> = a.as_raw().iter().zip(b.as_raw()).map(|(&x, &y)| x.abs_diff(y)).collect();
        let mean = diffs.iter().map(|&d| f64::from(d)).sum::<f64>() / diffs.len() as f64;
        let max = diffs.iter().copied().max().unwrap_or(0);
        let t_area = median_ms(runs, || resize::downscale_area(&scaled.rgb, nw, nh));
        let t_area_full = median_ms(runs, || resize::downscale_area(&d.rgb, nw, nh));
        emit(
            &name,
            "-",
            &format!("decode_scaled_for_{side}"),
            t,
            runs,
            json!({"decoded": format!("{sw}x{sh}"), "to": format!("{nw}x{nh}"),
                   "mean_abs_diff_vs_full": (mean * 1e4).round() / 1e4, "max_abs_diff_vs_full": max,
                   "area_ms_from_scaled": t_area, "area_ms_from_full": t_area_full}),
        );
    }
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut take = |flag: &str| -> Option<String> {
        let i = args.iter().position(|a| a == flag)?;
        let value = args.get(i + 1).cloned();
        args.drain(i..(i + 2).min(args.len()));
        value
    };
    let runs: Option<usize> = take("--runs").map(|r| r.parse().expect("--runs N"));
    let mask_dir = take("--mask-dir").map(PathBuf::from);
    let preset = take("--preset").unwrap_or_else(|| "default".into());
    // `loop` only: the model (`lines` or `skeleton`) instead of the preset's.
    let model = take("--model");
    let mut flag = |name: &str| args.iter().position(|a| a == name).map(|i| args.remove(i)).is_some();
    let (scaled, portable, avx2, pool) = (flag("--scaled"), flag("--portable"), flag("--avx2"), flag("--pool"));
    // --portable / --avx2 (imply --pool): the baseline or AVX2 build of the dispatched loops
    // instead of the widest the CPU has. The limit is per thread, hence the pool.
    let isa = match (portable, avx2) {
        (true, _) => simd::Isa::Portable,
        (false, true) => simd::Isa::Avx2,
        (false, false) => simd::Isa::Best,
    };
    let pool = pool || isa != simd::Isa::Best;
    // --pool: as one job on a 1-thread rayon pool, as the service does (the stages then run serially).
    let run = |job: &(dyn Fn() + Sync)| {
        if pool {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a thread");
            pool.install(|| simd::with_isa(isa, job));
        } else {
            job();
        }
    };
    if args.first().map(String::as_str) == Some("fixture") {
        let [_, input, output, w, h] = &args[..] else {
            eprintln!("usage: bench_stages fixture IN OUT.jpg WIDTH HEIGHT");
            std::process::exit(2);
        };
        let (w, h): (u32, u32) = (w.parse().expect("WIDTH"), h.parse().expect("HEIGHT"));
        let rgb = image::open(input).expect("readable image").into_rgb8();
        // The same resampling and JPEG settings as benches/pipeline.rs.
        let resized = imageops::resize(&rgb, w, h, FilterType::Triangle);
        resized.save_with_format(output, ImageFormat::Jpeg).expect("writable output");
        return;
    }
    let Some((command, images)) = args.split_first() else {
        eprintln!("usage: bench_stages stages|overlay|png|decode IMAGE... [--runs N] [--mask-dir DIR]");
        std::process::exit(2);
    };
    for image in images {
        let path = Path::new(image);
        match command.as_str() {
            "stages" => stages(path, runs.unwrap_or(51), mask_dir.as_deref()),
            "overlay" => overlay_methods(path, runs.unwrap_or(11)),
            "png" => png_settings(path, runs.unwrap_or(11)),
            "decode" => decode_only(path, runs.unwrap_or(11)),
            "digest" => run(&|| digest(path)),
            "loop" => {
                // The whole request path, over and over: a target for perf / callgrind.
                let bytes = std::fs::read(path).expect("readable image");
                let mut pairs = vec![("preset", params::RawValue::Text(&preset))];
                if let Some(model) = &model {
                    pairs.push(("model", params::RawValue::Text(model)));
                }
                let options = params::options_from_pairs(pairs).unwrap();
                let t = Instant::now();
                let n = runs.unwrap_or(200);
                let requests = || {
                    for _ in 0..n {
                        black_box(if scaled {
                            whole_request_scaled(&bytes, &options)
                        } else {
                            whole_request(&bytes, &options)
                        });
                    }
                };
                run(&requests);
                eprintln!("{n} requests, {:.3} ms each", t.elapsed().as_secs_f64() * 1e3 / n as f64);
            }
            other => {
                eprintln!("unknown command {other}");
                std::process::exit(2);
            }
        }
    }
}
