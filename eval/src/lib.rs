//! The evaluation harness of plantbranch: seeded synthetic plant photos with exact ground truth
//! ([`scene`]), a scorer ([`score`]), the real root photos and their scorer ([`roots`]), and a
//! runner that analyses every photo with each preset. A crate of its own so that the product holds
//! no scene generator and its dependency tree does not grow with the evaluation's.
//!
//! # Layout
//! - [`polyline`]: sampling, "within a tolerance", length recall/precision, branch matching.
//! - [`rng`]: SplitMix64, the seeded generator behind every scene.
//! - [`scene`]: the synthetic scenes and their ground truth.
//! - [`families`]: the scene families (potted, orchard sky, orchard row, vine, shrub) with
//!   per-branch polyline ground truth, their drawing toolkit and growth model.
//! - [`score`]: counts and segment matching on the synthetic scenes.
//! - [`roots`]: real root photos with human tracings (RSML) and the polyline scorer.
//! - this module: [`evaluate`], the Markdown tables, [`found_polyline`] (the one place that reads a
//!   found branch's centreline) and [`options_from_overrides`].
//! - tools (`src/bin/`): `eval` (the synthetic table), `families` (the scene families' table of
//!   both models × both presets, the tuning–reporting gap, contact sheets), `tune` (variants side
//!   by side; refuses [`REPORTING_SEEDS`]), `diagnose` (per-photo failures), `roots` (the
//!   real-roots table): `cargo run --release -p plantbranch-eval --bin NAME -- --help`.
//!
//! A set is `N` scenes × [`LIGHT_LEVELS`] (100%, 60% and 35% of the linear light); each scene
//! depends only on the set's seed and its index, and the results do not depend on the number of
//! threads (scenes run in parallel, results are collected in scene order).
//!
//! # Definitions
//! One image = one scene at one light level. A true branch is a straight woody segment: the stem
//! counts as one, each side branch as one, and a leaf lying across a segment does not split it
//! (DESIGN.md §4); the true count is the number of true segments.
//! - **exact-count rate**: share of images whose found count equals the true count.
//! - **percentage of detection** (the paper's, Table 1): `100 · (1 − |found − true| / true)` per
//!   image, averaged; negative when more than twice the true count is found, reported as is.
//! - **mean absolute count error**: mean of `|found − true|` over images.
//! - **segment precision / recall**: a found segment matches a true one when the undirected
//!   directions differ by ≤ 6°, the found midpoint is within `max(width, 3 px)/2 + 1.5 px` of the
//!   true axis (the 1.5 px absorbs rasterisation) and projects inside the true segment; matching is
//!   one-to-one, greedy by the smallest distance. Precision = matched found / all found, recall =
//!   matched true / all true, micro-averaged over the set.
//! - **illumination stability**: share of scenes whose found count at 35% light equals the found
//!   count at full light.
//!

pub mod families;
pub mod polyline;
pub mod rng;
pub mod roots;
pub mod scene;
pub mod score;
pub mod tunables;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::time::{Duration, Instant};

use image::RgbImage;
use plantbranch::params::{RawValue, options_from_pairs};
use plantbranch::pipeline::branches::Branch;
use plantbranch::pipeline::definitions::Point;
use plantbranch::pipeline::{self, Options, OverlayMode, Preset};
use rayon::prelude::*;
use scene::{Photo, Scene, SceneSpec};
use score::{ImageScore, Segment, Summary, summarize};

/// Seeds parameters may be chosen on (`tune`, `diagnose`): the synthetic set's and the families'.
pub const TUNING_SEEDS: [u64; 4] = [1, 3, 7, 11];
/// Seeds the tables are reported on; never choose a parameter on them (`tune` refuses them).
pub const REPORTING_SEEDS: [u64; 1] = [2013];

/// `Err` with the reason when `seed` is a reporting seed (parameters are never chosen on those).
pub fn check_tuning_seed(seed: u64) -> Result<(), String> {
    if REPORTING_SEEDS.contains(&seed) {
        Err(format!("seed {seed} is a reporting seed (REPORTING_SEEDS); tune on one of TUNING_SEEDS {TUNING_SEEDS:?}"))
    } else {
        Ok(())
    }
}

/// Light levels every scene is photographed at: multipliers of linear intensity.
pub const LIGHT_LEVELS: [f64; 3] = [1.0, 0.6, 0.35];

/// The results of one preset on a set.
#[derive(Debug, Clone)]
pub struct PresetReport {
    /// Which preset.
    pub preset: Preset,
    /// The row's name in the tables: the preset's, unless the caller renames it.
    pub label: String,
    /// Per image, in scene order then light order.
    pub scores: Vec<ImageScore>,
    /// Over all images.
    pub summary: Summary,
    /// Per light level, over that level's images.
    pub by_light: Vec<(f64, Summary)>,
    /// Per image size (width, height), smallest first.
    pub by_size: Vec<((u32, u32), Summary)>,
    /// Sum over images of the time spent in [`pipeline::analyze`] (scenes run concurrently, so
    /// this is core-seconds, not wall time).
    pub analysis: Duration,
    /// Images the pipeline returned an error for (scored as no branches found).
    pub failures: usize,
}

/// The results of [`evaluate`].
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// One per preset, in the order given.
    pub reports: Vec<PresetReport>,
    /// Sum over scenes of the time spent generating photos (core-seconds).
    pub generation: Duration,
    /// Wall time of the whole run.
    pub wall: Duration,
}

/// Photographs every scene of `specs` at `lights`, analyses each photo with each of `presets`
/// (with the overlay switched off) and scores it.
pub fn evaluate(specs: &[SceneSpec], presets: &[Options], lights: &[f64]) -> Evaluation {
    evaluate_with(specs, presets, lights, &|_, _| {})
}

/// [`evaluate`], also handing every scene and its photos to `visit` (e.g. to write them out).
/// `visit` is called from several threads, in no particular order.
pub fn evaluate_with(
    specs: &[SceneSpec],
    presets: &[Options],
    lights: &[f64],
    visit: &(dyn Fn(&Scene, &[Photo]) + Sync),
) -> Evaluation {
    let wall = Instant::now();
    let presets: Vec<Options> =
        presets.iter().map(|o| Options { overlay_mode: OverlayMode::None, ..o.clone() }).collect();
    struct Outcome {
        score: ImageScore,
        time: Duration,
        failed: bool,
    }
    let per_scene: Vec<(Duration, Vec<Vec<Outcome>>)> = specs
        .par_iter()
        .map(|spec| {
            let t = Instant::now();
            let scene = Scene::generate(spec);
            let photos = scene.photographs(lights);
            let generation = t.elapsed();
            visit(&scene, &photos);
            let outcomes = presets
                .iter()
                .map(|options| {
                    photos
                        .iter()
                        .map(|photo| {
                            let t = Instant::now();
                            let result = pipeline::analyze(&photo.image, options);
                            let time = t.elapsed();
                            let branches = result.as_ref().map(|a| a.branches.as_slice()).unwrap_or_default();
                            let found: Vec<Segment> = branches.iter().map(Segment::from).collect();
                            let polylines: Vec<Vec<Point>> = branches.iter().map(found_polyline).collect();
                            let tolerance = polyline::tolerance_px(spec.width, spec.height);
                            let score = ImageScore::new(spec.index, photo.light, &found, &scene.truth.branches)
                                .with_polylines(&polylines, &scene.truth.branches, tolerance);
                            Outcome { score, time, failed: result.is_err() }
                        })
                        .collect()
                })
                .collect();
            (generation, outcomes)
        })
        .collect();

    let size_of: HashMap<usize, (u32, u32)> = specs.iter().map(|s| (s.index, (s.width, s.height))).collect();
    let reports = presets
        .iter()
        .enumerate()
        .map(|(p, options)| {
            let outcomes: Vec<&Outcome> = per_scene.iter().flat_map(|(_, o)| &o[p]).collect();
            let scores: Vec<ImageScore> = outcomes.iter().map(|o| o.score).collect();
            let by_light = lights
                .iter()
                .map(|&light| {
                    let at: Vec<ImageScore> = scores.iter().copied().filter(|s| s.light == light).collect();
                    (light, summarize(&at))
                })
                .collect();
            let mut sizes: Vec<(u32, u32)> = specs.iter().map(|s| (s.width, s.height)).collect();
            sizes.sort_unstable();
            sizes.dedup();
            let by_size = sizes
                .into_iter()
                .map(|size| {
                    let at: Vec<ImageScore> = scores.iter().copied().filter(|s| size_of[&s.scene] == size).collect();
                    (size, summarize(&at))
                })
                .collect();
            PresetReport {
                preset: options.preset,
                label: options.preset.as_str().to_string(),
                by_size,
                summary: summarize(&scores),
                scores,
                by_light,
                analysis: outcomes.iter().map(|o| o.time).sum(),
                failures: outcomes.iter().filter(|o| o.failed).count(),
            }
        })
        .collect();
    Evaluation { reports, generation: per_scene.iter().map(|(g, _)| *g).sum(), wall: wall.elapsed() }
}

/// The summary table, one Markdown row per preset.
pub fn markdown_table(reports: &[PresetReport]) -> String {
    let mut out = String::from(
        "| options | images | exact-count rate | mean % detection | mean abs count error | segment precision \
         | segment recall | length recall | length precision | branch recall | branch precision \
         | illumination stability | analysis s | ms/image |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in reports {
        let s = &r.summary;
        let per_image_ms = if s.images == 0 { 0.0 } else { r.analysis.as_secs_f64() * 1e3 / s.images as f64 };
        let stability = s.illumination_stability.map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}"));
        writeln!(
            out,
            "| {} | {} | {:.3} | {:.1} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {:.1} | {:.1} |",
            r.label,
            s.images,
            s.exact_count_rate,
            s.mean_detection_pct,
            s.mean_abs_count_error,
            s.precision,
            s.recall,
            s.length_recall,
            s.length_precision,
            s.branch_recall,
            s.branch_precision,
            stability,
            r.analysis.as_secs_f64(),
            per_image_ms,
        )
        .expect("writing to a String cannot fail");
    }
    out
}

/// Per light level: the counts and segment scores of each level's images.
pub fn markdown_table_by_light(reports: &[PresetReport]) -> String {
    let rows = reports
        .iter()
        .flat_map(|r| r.by_light.iter().map(move |(light, s)| (r.label.as_str(), format!("{:.0}%", light * 100.0), s)));
    breakdown_table("light", rows)
}

/// Per image size: the counts and segment scores of each size's images.
pub fn markdown_table_by_size(reports: &[PresetReport]) -> String {
    let rows =
        reports.iter().flat_map(|r| r.by_size.iter().map(move |((w, h), s)| (r.label.as_str(), format!("{w}×{h}"), s)));
    breakdown_table("size", rows)
}

fn breakdown_table<'a>(what: &str, rows: impl Iterator<Item = (&'a str, String, &'a Summary)>) -> String {
    let mut out = format!(
        "| options | {what} | images | exact-count rate | mean % detection | mean abs count error | precision | recall \
         | length recall | length precision | branch recall | branch precision | found / true |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    );
    for (label, key, s) in rows {
        writeln!(
            out,
            "| {label} | {key} | {} | {:.3} | {:.1} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} / {} |",
            s.images,
            s.exact_count_rate,
            s.mean_detection_pct,
            s.mean_abs_count_error,
            s.precision,
            s.recall,
            s.length_recall,
            s.length_precision,
            s.branch_recall,
            s.branch_precision,
            s.found_total,
            s.true_total,
        )
        .expect("writing to a String cannot fail");
    }
    out
}

/// A found branch's centreline from base to tip, in the photo's pixels.
pub fn found_polyline(b: &Branch) -> Vec<Point> {
    b.polyline.clone()
}

/// The found branches' centrelines of one analysis of `photo` (none when it fails), and the time
/// the analysis took. The overlay is switched off.
pub fn found_polylines(photo: &RgbImage, options: &Options) -> (Result<Vec<Vec<Point>>, String>, Duration) {
    let (found, time) = found_branches(photo, options);
    (found.map(|f| f.into_iter().map(|(polyline, _)| polyline).collect()), time)
}

/// [`found_polylines`] with each branch's order (`None` from the line model, which gives no
/// hierarchy).
#[allow(clippy::type_complexity)]
pub fn found_branches(
    photo: &RgbImage,
    options: &Options,
) -> (Result<Vec<(Vec<Point>, Option<u32>)>, String>, Duration) {
    let options = Options { overlay_mode: OverlayMode::None, ..options.clone() };
    let t = Instant::now();
    let result = pipeline::analyze(photo, &options);
    let time = t.elapsed();
    (result.map(|a| a.branches.iter().map(|b| (found_polyline(b), b.order)).collect()).map_err(|e| e.to_string()), time)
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
