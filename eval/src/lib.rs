//! The evaluation harness of plantbranch, a crate of its own so that the product holds no scene
//! generator: scorers, the real-roots data set and the tools that print the accuracy tables.
//!
//! # Layout
//! - [`roots`]: real root photos with human tracings (RSML) and the polyline scorer.
//! - [`found_polyline`]: the one place that reads a found branch's centreline.
//! - Tools (`src/bin/`): `roots` (the real-roots table).

pub mod roots;

use std::time::{Duration, Instant};

use image::RgbImage;
use plantbranch::params::{RawValue, options_from_pairs};
use plantbranch::pipeline::branches::Branch;
use plantbranch::pipeline::definitions::Point;
use plantbranch::pipeline::{self, Options, OverlayMode};

/// A found branch's centreline from base to tip, in the photo's pixels.
pub fn found_polyline(b: &Branch) -> Vec<Point> {
    vec![b.start, b.end]
}

/// The found branches' centrelines of one analysis of `photo` (none when it fails), and the time
/// the analysis took. The overlay is switched off.
pub fn found_polylines(photo: &RgbImage, options: &Options) -> (Result<Vec<Vec<Point>>, String>, Duration) {
    let options = Options { overlay_mode: OverlayMode::None, ..options.clone() };
    let t = Instant::now();
    let result = pipeline::analyze(photo, &options);
    let time = t.elapsed();
    (result.map(|a| a.branches.iter().map(found_polyline).collect()).map_err(|e| e.to_string()), time)
}

/// Options from `base` then `KEY=VALUE` overrides (`;`-separated in each item); a later value of a
/// key replaces an earlier one. `preset` may be among them.
pub fn options_from_overrides<'a>(items: impl IntoIterator<Item = &'a str>) -> Result<Options, String> {
    let mut pairs: Vec<(&str, RawValue)> = Vec::new();
    for item in items.into_iter().flat_map(|i| i.split(';')).filter(|s| !s.trim().is_empty()) {
        let (k, v) = item.split_once('=').ok_or_else(|| format!("`{item}` is not KEY=VALUE"))?;
        pairs.retain(|(key, _)| *key != k.trim());
        pairs.push((k.trim(), RawValue::Text(v.trim())));
    }
    options_from_pairs(pairs).map_err(|e| e.to_string())
}
