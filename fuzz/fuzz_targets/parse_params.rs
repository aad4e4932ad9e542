//! Arbitrary parameters → `options_from_pairs` / `options_from_json` → `validate`: never a panic,
//! and whatever is accepted stays inside the documented bounds and analyses a small photo.
//!
//! Input: the first line is a query string (`key=value&key=value`, no percent-decoding, as
//! `--set KEY=VALUE` and the decoded query reach [`params`]); the rest, when present, is the
//! `params` JSON. Each is parsed alone, then both together as the HTTP layer merges them.

#![no_main]

use std::sync::LazyLock;

use image::{Rgb, RgbImage};
use libfuzzer_sys::fuzz_target;
use plantbranch::params::{self, RawValue};
use plantbranch::pipeline::{MAX_SIGMA_PX, MAX_SIGMAS, Options, analyze};
use plantbranch_fuzz::check_analysis;
use serde_json::Value;

/// 96 × 48: a `max_side_px` in [64, 95] downscales it.
const PHOTO_SIZE: (u32, u32) = (96, 48);

/// A light background crossed by a dark vertical stem and a dark diagonal branch.
static PHOTO: LazyLock<RgbImage> = LazyLock::new(|| {
    let (w, h) = PHOTO_SIZE;
    RgbImage::from_fn(w, h, |x, y| {
        let on_stem = x.abs_diff(w / 2) <= 1;
        let on_branch = x > w / 2 && (y + x / 2).abs_diff(h + w / 4) <= 1;
        if on_stem || on_branch { Rgb([90, 60, 30]) } else { Rgb([200, 215, 190]) }
    })
});

fuzz_target!(|data: &[u8]| {
    let (line, rest) = match data.iter().position(|&b| b == b'\n') {
        Some(i) => (&data[..i], Some(&data[i + 1..])),
        None => (data, None),
    };
    let Ok(query) = std::str::from_utf8(line) else { return };
    let pairs: Vec<(&str, RawValue)> = query
        .split('&')
        .filter(|p| !p.is_empty())
        .map(|p| p.split_once('=').unwrap_or((p, "")))
        .map(|(k, v)| (k, RawValue::Text(v)))
        .collect();
    let json: Option<Value> = rest.and_then(|r| serde_json::from_slice(r).ok());

    let mut accepted: Vec<Options> = Vec::new();
    accepted.extend(params::options_from_pairs(pairs.iter().copied()).ok());
    if let Some(json) = &json {
        accepted.extend(params::options_from_json(json).ok());
        if let Value::Object(map) = json {
            let merged = pairs.iter().copied().chain(map.iter().map(|(k, v)| (k.as_str(), RawValue::Json(v))));
            accepted.extend(params::options_from_pairs(merged).ok());
        }
    }
    accepted.dedup();
    for options in &accepted {
        check_bounds(options);
        analyze_photo(options);
    }
});

/// The bounds that keep one analysis' memory and time in check.
fn check_bounds(o: &Options) {
    if let Err(e) = o.validate() {
        panic!("accepted options fail validate(): {e}\n{o:?}");
    }
    let sigmas = &o.frangi.sigmas;
    assert!((1..=MAX_SIGMAS).contains(&sigmas.len()), "{} sigmas accepted", sigmas.len());
    assert!(sigmas.iter().all(|&s| s > 0.0 && s <= MAX_SIGMA_PX), "sigmas {sigmas:?} accepted");
    assert!(o.hough.theta_step_deg >= 0.1 && o.hough.rho_step_px >= 0.1, "hough {:?} accepted", o.hough);
    assert!((1..=1000).contains(&o.peaks.num_peaks), "num_peaks {} accepted", o.peaks.num_peaks);
    assert!((64..=8192).contains(&o.overlay.max_side_px), "overlay_max_side_px {} accepted", o.overlay.max_side_px);
    // The effective values that the response echoes must themselves be accepted.
    let echoed = Value::Object(params::echo(o));
    if let Err(e) = params::options_from_json(&echoed) {
        panic!("the echo of accepted options is refused: {e}\necho: {echoed}\n{o:?}");
    }
}

fn analyze_photo(o: &Options) {
    let (w, h) = PHOTO_SIZE;
    match analyze(&PHOTO, o) {
        Ok(analysis) => check_analysis(&analysis, w, h, o),
        Err(e) => panic!("accepted options fail on a {w}×{h} photo: {e}\n{o:?}"),
    }
}
