//! The analysis JSON (DESIGN.md §4): what the CLI prints and `POST /v1/analyze` answers.

use std::io::Cursor;
use std::time::Duration;

use base64::Engine;
use image::RgbImage;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use serde::Serialize;
use serde_json::value::RawValue;
use serde_json::{Map, Value};
use utoipa::ToSchema;

use crate::params;
use crate::pipeline::overlay::color_hex;
use crate::pipeline::{Analysis, Options};

/// The analysis of one photo.
#[derive(Debug, Clone, Serialize, ToSchema)]
#[schema(example = json!({
    "count": 1,
    "branches": [{"id": 1, "theta_deg": -12.0, "rho_px": 183.0, "start": [120.0, 40.5], "end": [152.3, 190.0],
                  "length_px": 152.9, "angle_deg": 77.8, "votes": 96, "color": "#e6194b",
                  "polyline": [[120.0, 40.5], [152.3, 190.0]], "path_length_px": 152.9, "width_px": null,
                  "order": null, "parent": null}],
    "structure": {"tips": 2, "junctions": 0, "total_length_px": 152.9, "count_by_order": []},
    "image": {"width": 384, "height": 512, "orientation_applied": 1, "ridges": "dark"},
    "params": {"preset": "default"},
    "timings_ms": {"decode": 0.8, "vesselness": 2.4, "threshold": 0.1, "size_filter": 0.2, "hough": 0.6,
                   "branches": 0.05, "overlay": 1.3, "total": 5.5}
}))]
pub struct AnalysisReport {
    /// Number of branches found (the main stem counts as one).
    pub count: usize,
    /// The branches, by votes descending.
    pub branches: Vec<BranchReport>,
    /// Tips, junctions, total length and count by order of the branches (DESIGN.md §4a).
    pub structure: StructureReport,
    /// The uploaded image.
    pub image: ImageReport,
    /// The effective parameters.
    #[schema(value_type = Object)]
    pub params: Map<String, Value>,
    /// Time per stage, milliseconds.
    pub timings_ms: TimingsReport,
    /// The overlay PNG, base64, unless `overlay=none` (never printed by the CLI).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub overlay_png: Option<Box<RawValue>>,
}

/// One branch. Coordinates are pixels of the uploaded image after EXIF orientation, origin at the
/// top-left pixel's centre, x right, y down.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct BranchReport {
    /// 1-based, in `branches` order.
    pub id: usize,
    /// Normal angle of the line, degrees in [−90, 90): ρ = x·cosθ + y·sinθ.
    pub theta_deg: f64,
    /// Signed distance of the line from the origin, pixels.
    pub rho_px: f64,
    /// One end point `[x, y]`.
    pub start: [f64; 2],
    /// The other end point `[x, y]`.
    pub end: [f64; 2],
    /// Segment length, pixels.
    pub length_px: f64,
    /// Direction: 0 = pointing right, 90 = pointing up, in [0, 180).
    pub angle_deg: f64,
    /// Mask pixels supporting the branch.
    pub votes: u32,
    /// Overlay colour, `#rrggbb`.
    pub color: String,
    /// The centreline from `start` (the base, where the model knows it) to `end` (the tip), `[x,
    /// y]` points simplified to within about 1 px; `[start, end]` for the line model.
    pub polyline: Vec<[f64; 2]>,
    /// Length along the polyline, pixels (`length_px` is the chord).
    pub path_length_px: f64,
    /// Mean width along the branch, pixels; null where the model does not measure it.
    pub width_px: Option<f64>,
    /// 0 = the stem or trunk, 1 = grows from order 0, …; null where the model builds no hierarchy.
    pub order: Option<u32>,
    /// `id` of the branch this one grows from; null for order 0 or without a hierarchy.
    pub parent: Option<usize>,
}

/// A summary of the branch structure.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct StructureReport {
    /// Free ends of the branches (the line model: two per segment).
    pub tips: usize,
    /// Forks where branches meet (the line model finds none).
    pub junctions: usize,
    /// Sum of the branches' path lengths, pixels.
    pub total_length_px: f64,
    /// Number of branches of order 0, 1, 2, …; empty where there is no hierarchy.
    pub count_by_order: Vec<usize>,
}

/// The uploaded image's size and how it was analysed.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ImageReport {
    /// Width after EXIF orientation, pixels.
    pub width: u32,
    /// Height after EXIF orientation, pixels.
    pub height: u32,
    /// The EXIF orientation applied (1 = none), 1–8.
    pub orientation_applied: u8,
    /// Width of the downscaled copy analysed, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub analysed_width: Option<u32>,
    /// Height of the downscaled copy analysed, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub analysed_height: Option<u32>,
    /// The ridge polarity analysed, `dark`, `bright` or `both`: the parameter `ridges`, or with
    /// `ridges=auto` the one chosen for this photo.
    #[schema(pattern = "^(dark|bright|both)$")]
    pub ridges: &'static str,
}

/// Milliseconds per stage.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct TimingsReport {
    pub decode: f64,
    pub vesselness: f64,
    pub threshold: f64,
    pub size_filter: f64,
    pub hough: f64,
    pub branches: f64,
    pub overlay: f64,
    /// Includes PNG encoding of the overlay.
    pub total: f64,
}

fn ms(d: Duration) -> f64 {
    (d.as_secs_f64() * 1e6).round() / 1e3
}

fn round3(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}

/// Encodes an overlay as PNG with fast compression (DESIGN.md §2: size and time matter on tablets).
///
/// Filter `Paeth` on every row rather than `Adaptive` (which tries all five filters per row and
/// keeps the best): on photo overlays it gives the same size (+0.2 %) for a third less work
/// (docs/performance.md, PNG encoding).
pub fn encode_png(image: &RgbImage) -> Vec<u8> {
    let mut out = Vec::new();
    let encoder = PngEncoder::new_with_quality(Cursor::new(&mut out), CompressionType::Fast, FilterType::Paeth);
    image.write_with_encoder(encoder).expect("PNG encoding into memory cannot fail");
    out
}

/// Builds the report. `decode` is the decode time; `orientation` the EXIF value applied;
/// `overlay_png` the encoded overlay to embed, if any; `total` the whole request's time so far.
pub fn build_report(
    analysis: &Analysis,
    options: &Options,
    decode: Duration,
    orientation: u8,
    overlay_png: Option<&[u8]>,
    total: Duration,
) -> AnalysisReport {
    let branches = analysis
        .branches
        .iter()
        .enumerate()
        .map(|(k, b)| BranchReport {
            id: k + 1,
            theta_deg: round3(b.theta_deg),
            rho_px: round3(b.rho_px),
            start: [round3(b.start.x), round3(b.start.y)],
            end: [round3(b.end.x), round3(b.end.y)],
            length_px: round3(b.length_px()),
            angle_deg: round3(b.angle_deg()),
            votes: b.votes,
            color: color_hex(k),
            polyline: b.polyline.iter().map(|p| [round3(p.x), round3(p.y)]).collect(),
            path_length_px: round3(b.path_length_px()),
            width_px: b.width_px.map(round3),
            order: b.order,
            parent: b.parent.map(|p| p + 1),
        })
        .collect();
    let mut count_by_order: Vec<usize> = Vec::new();
    for order in analysis.branches.iter().filter_map(|b| b.order) {
        let o = order as usize;
        if count_by_order.len() <= o {
            count_by_order.resize(o + 1, 0);
        }
        count_by_order[o] += 1;
    }
    let structure = StructureReport {
        tips: analysis.structure.tips,
        junctions: analysis.structure.junctions,
        total_length_px: round3(analysis.branches.iter().map(|b| b.path_length_px()).sum()),
        count_by_order,
    };
    let downscaled = (analysis.analysed_width, analysis.analysed_height) != (analysis.width, analysis.height);
    let t = &analysis.timings;
    AnalysisReport {
        count: analysis.branches.len(),
        branches,
        structure,
        image: ImageReport {
            width: analysis.width,
            height: analysis.height,
            orientation_applied: orientation,
            analysed_width: downscaled.then_some(analysis.analysed_width),
            analysed_height: downscaled.then_some(analysis.analysed_height),
            ridges: analysis.polarity.as_str(),
        },
        params: params::echo(options),
        timings_ms: TimingsReport {
            decode: ms(decode),
            vesselness: ms(t.vesselness),
            threshold: ms(t.threshold),
            size_filter: ms(t.size_filter),
            hough: ms(t.hough),
            branches: ms(t.branches),
            overlay: ms(t.overlay),
            total: ms(total),
        },
        overlay_png: overlay_png.map(base64_json_string),
    }
}

/// `png` in base64 as a JSON string, quotes included. Base64 has nothing to escape, and
/// serde_json would check every byte of a `String` for escapes as it writes it (≈ 1.3 M
/// instructions of a 384×512 request); a `RawValue` is written as it is, after a check here
/// that reads 8 bytes at a time.
fn base64_json_string(png: &[u8]) -> Box<RawValue> {
    let mut json = String::with_capacity(png.len().div_ceil(3) * 4 + 2);
    json.push('"');
    base64::engine::general_purpose::STANDARD.encode_string(png, &mut json);
    json.push('"');
    RawValue::from_string(json).expect("base64 in quotes is a JSON string")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::StageTimings;

    fn report_with_overlay(png: Option<&[u8]>) -> AnalysisReport {
        let analysis = Analysis {
            branches: Vec::new(),
            width: 40,
            height: 30,
            analysed_width: 40,
            analysed_height: 30,
            polarity: crate::pipeline::definitions::RidgePolarity::Dark,
            structure: Default::default(),
            timings: StageTimings::default(),
            overlay: None,
            stages: None,
        };
        let options = Options::default_preset();
        build_report(&analysis, &options, Duration::from_micros(1500), 1, png, Duration::from_millis(7))
    }

    #[test]
    fn overlay_json_is_what_serde_json_writes_for_the_base64_string() {
        // A PNG signature then every byte value, at three lengths: base64's `+` and `/`, and 0, 1
        // and 2 padding characters.
        let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
        bytes.extend(0..=255u8);
        for len in [bytes.len(), bytes.len() - 1, bytes.len() - 2] {
            let png = &bytes[..len];
            let base64 = base64::engine::general_purpose::STANDARD.encode(png);
            let json = serde_json::to_string(&report_with_overlay(Some(png))).unwrap();
            // The former field, an `Option<String>` written last: the same object, then the string.
            let mut expected = serde_json::to_value(report_with_overlay(None)).unwrap();
            expected.as_object_mut().unwrap().insert("overlay_png".into(), Value::String(base64.clone()));
            assert_eq!(json, serde_json::to_string(&expected).unwrap());
            assert!(json.ends_with(&format!(",\"overlay_png\":\"{base64}\"}}")), "{json}");
            let parsed: Value = serde_json::from_str(&json).unwrap();
            let decoded = base64::engine::general_purpose::STANDARD.decode(parsed["overlay_png"].as_str().unwrap());
            assert_eq!(decoded.unwrap(), png);
        }
    }

    #[test]
    fn no_overlay_no_field() {
        let json = serde_json::to_string(&report_with_overlay(None)).unwrap();
        assert!(!json.contains("overlay_png"), "{json}");
    }
}
