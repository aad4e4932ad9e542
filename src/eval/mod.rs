//! The evaluation harness: seeded synthetic plant photos with exact ground truth ([`scene`]), a
//! scorer ([`score`]) and a runner that analyses every photo with each preset.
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
//! Run it with `cargo run --release --example eval -- --help`.

pub mod rng;
pub mod scene;
pub mod score;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::pipeline::{self, Options, OverlayMode, Preset};
use scene::{Photo, Scene, SceneSpec};
use score::{ImageScore, Segment, Summary, summarize};

/// Light levels every scene is photographed at: multipliers of linear intensity.
pub const LIGHT_LEVELS: [f64; 3] = [1.0, 0.6, 0.35];

/// The results of one preset on a set.
#[derive(Debug, Clone)]
pub struct PresetReport {
    /// Which preset.
    pub preset: Preset,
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
                            let found: Vec<Segment> = result
                                .as_ref()
                                .map(|a| a.branches.iter().map(Segment::from).collect())
                                .unwrap_or_default();
                            let score = ImageScore::new(spec.index, photo.light, &found, &scene.truth.branches);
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
        "| preset | images | exact-count rate | mean % detection | mean abs count error | segment precision \
         | segment recall | illumination stability | analysis s | ms/image |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in reports {
        let s = &r.summary;
        let per_image_ms = if s.images == 0 { 0.0 } else { r.analysis.as_secs_f64() * 1e3 / s.images as f64 };
        let stability = s.illumination_stability.map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}"));
        writeln!(
            out,
            "| {} | {} | {:.3} | {:.1} | {:.2} | {:.3} | {:.3} | {} | {:.1} | {:.1} |",
            r.preset.as_str(),
            s.images,
            s.exact_count_rate,
            s.mean_detection_pct,
            s.mean_abs_count_error,
            s.precision,
            s.recall,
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
        .flat_map(|r| r.by_light.iter().map(move |(light, s)| (r.preset, format!("{:.0}%", light * 100.0), s)));
    breakdown_table("light", rows)
}

/// Per image size: the counts and segment scores of each size's images.
pub fn markdown_table_by_size(reports: &[PresetReport]) -> String {
    let rows = reports.iter().flat_map(|r| r.by_size.iter().map(move |((w, h), s)| (r.preset, format!("{w}×{h}"), s)));
    breakdown_table("size", rows)
}

fn breakdown_table<'a>(what: &str, rows: impl Iterator<Item = (Preset, String, &'a Summary)>) -> String {
    let mut out = format!(
        "| preset | {what} | images | exact-count rate | mean % detection | mean abs count error | precision | recall \
         | found / true |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    );
    for (preset, key, s) in rows {
        writeln!(
            out,
            "| {} | {key} | {} | {:.3} | {:.1} | {:.2} | {:.3} | {:.3} | {} / {} |",
            preset.as_str(),
            s.images,
            s.exact_count_rate,
            s.mean_detection_pct,
            s.mean_abs_count_error,
            s.precision,
            s.recall,
            s.found_total,
            s.true_total,
        )
        .expect("writing to a String cannot fail");
    }
    out
}
