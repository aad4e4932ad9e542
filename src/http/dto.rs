//! Request DTOs: what `POST /v1/analyze` received, converted once, at the edge, into pipeline
//! [`Options`] with `TryFrom` (the rules live in [`crate::params`]); and the parameter schemas of
//! the OpenAPI document (DESIGN.md §3a).

use axum::body::Bytes;
use serde::Serialize;
use serde_json::Value;
use utoipa::{IntoParams, ToSchema};

use super::error::ApiError;
use crate::params::{self, RawValue};
use crate::pipeline::{Options, PipelineError};

/// The parameters of one request, as the client wrote them: query-string pairs and, for multipart
/// uploads, the `params` part's JSON.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawParams {
    /// `key=value` pairs of the query string, in order.
    pub query: Vec<(String, String)>,
    /// The `params` part, parsed as JSON.
    pub json: Option<Value>,
}

impl TryFrom<&RawParams> for Options {
    type Error = ApiError;

    /// Validates every key (unknown, repeated — also across query and `params` — wrong type, out
    /// of range) and builds the options.
    fn try_from(raw: &RawParams) -> Result<Options, ApiError> {
        let mut pairs: Vec<(&str, RawValue)> = raw.query.iter().map(|(k, v)| (k.as_str(), RawValue::Text(v))).collect();
        match &raw.json {
            None => {}
            Some(Value::Object(map)) => pairs.extend(map.iter().map(|(k, v)| (k.as_str(), RawValue::Json(v)))),
            Some(other) => {
                return Err(PipelineError::invalid("params", other, "a JSON object of parameters").into());
            }
        }
        Ok(params::options_from_pairs(pairs)?)
    }
}

/// What the client asked for in `Accept`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Representation {
    /// The analysis JSON.
    Json,
    /// The overlay PNG, the count in `X-Branch-Count`.
    Png,
}

/// One upload, ready to analyse.
#[derive(Debug, Clone)]
pub struct AnalyzeRequest {
    /// The encoded image.
    pub image: Bytes,
    /// The validated parameters.
    pub options: Options,
    /// The answer's form.
    pub representation: Representation,
}

/// A `multipart/form-data` upload.
#[derive(Debug, ToSchema)]
#[allow(dead_code)] // a schema only: the multipart body is read part by part
pub struct AnalyzeForm {
    /// The photo: JPEG, PNG, WebP, TIFF or BMP (HEIC is refused with 415).
    #[schema(value_type = String, content_media_type = "application/octet-stream")]
    image: Vec<u8>,
    /// Optional: a JSON object of parameters (`Content-Type: application/json` or text).
    #[schema(nullable = false)]
    params: Option<AnalyzeParams>,
}

/// `auto`, `otsu` (the keyword the key accepts) or a number.
#[derive(Debug, Serialize, ToSchema)]
#[serde(untagged)]
#[allow(dead_code)] // a schema only
pub enum KeywordOrNumber {
    /// `auto` for `c`, `otsu` for `threshold`.
    Keyword(String),
    /// A number in the key's range.
    Number(f64),
}

/// Analysis parameters as a JSON object (the multipart `params` part). Every key is optional (none
/// may be `null`); the
/// `preset` gives the base values. Unknown keys, wrong types and out-of-range values are a 400.
#[derive(Debug, Serialize, ToSchema)]
#[schema(example = json!({"preset": "default", "sigmas": [1, 2, 4], "min_area_px": 80, "overlay_max_side_px": 800}))]
#[allow(dead_code)] // a schema only: parsing is `crate::params`
pub struct AnalyzeParams {
    /// `paper` (the published method) or `default` (ours): the base values.
    #[schema(nullable = false, pattern = "^(paper|default)$")]
    preset: Option<String>,
    /// `lines` (straight Hough segments) or `skeleton` (traced curved branches with a hierarchy);
    /// without it, `skeleton` with preset `default` and `lines` with `paper`.
    #[schema(nullable = false, pattern = "^(lines|skeleton)$")]
    model: Option<String>,
    /// Frangi scales, 1–16 values, each in (0, 32] px.
    #[schema(nullable = false, min_items = 1, max_items = 16)]
    sigmas: Option<Vec<f64>>,
    /// Blobness sensitivity, > 0.
    #[schema(nullable = false)]
    beta: Option<f64>,
    /// Structure sensitivity, `auto` or a number > 0 (grey levels 0–255).
    #[schema(nullable = false)]
    c: Option<KeywordOrNumber>,
    /// Ridge polarity: `dark`, `bright`, `both` (each pixel keeps the stronger) or `auto` (`dark` or
    /// `bright`, whichever finds the longer branches in this photo; `image.ridges` says which).
    #[schema(nullable = false, pattern = "^(dark|bright|both|auto)$")]
    ridges: Option<String>,
    /// Binarisation: `otsu` or a number in [0, 1].
    #[schema(nullable = false)]
    threshold: Option<KeywordOrNumber>,
    /// Size filter: 8-connected components with fewer pixels are removed; integer ≥ 0.
    #[schema(nullable = false, minimum = 0)]
    min_area_px: Option<u64>,
    /// Hough angle resolution, degrees in [0.1, 10].
    #[schema(nullable = false, minimum = 0.1, maximum = 10)]
    theta_step_deg: Option<f64>,
    /// Hough distance resolution, pixels in [0.1, 10].
    #[schema(nullable = false, minimum = 0.1, maximum = 10)]
    rho_step_px: Option<f64>,
    /// How lines are picked: `peaks` (MATLAB houghpeaks, the paper) or `progressive` (the
    /// strongest line, its pixels erased, again).
    #[schema(nullable = false, pattern = "^(peaks|progressive)$")]
    line_search: Option<String>,
    /// Most Hough peaks (lines, with `progressive`) taken, integer in [1, 1000].
    #[schema(nullable = false, minimum = 1, maximum = 1000)]
    num_peaks: Option<u32>,
    /// `peaks`: peaks need votes ≥ this × the accumulator maximum, in (0, 1].
    #[schema(nullable = false, exclusive_minimum = 0, maximum = 1)]
    peak_threshold: Option<f64>,
    /// `progressive`: a line needs at least this many votes (pixels), integer in [1, 100000].
    #[schema(nullable = false, minimum = 1, maximum = 100000)]
    min_votes: Option<u32>,
    /// `progressive`: pixels within this distance of an accepted segment are erased, in [0, 64].
    #[schema(nullable = false, minimum = 0, maximum = 64)]
    erase_px: Option<f64>,
    /// Gaps up to this many pixels are bridged within a segment, ≥ 0.
    #[schema(nullable = false, minimum = 0)]
    fill_gap_px: Option<f64>,
    /// Shorter segments are dropped, pixels ≥ 0.
    #[schema(nullable = false, minimum = 0)]
    min_length_px: Option<f64>,
    /// Lines closer than this in θ join one branch (with `merge_rho_px`), degrees ≥ 0.
    #[schema(nullable = false, minimum = 0)]
    merge_angle_deg: Option<f64>,
    /// … if also closer than this in ρ, pixels ≥ 0.
    #[schema(nullable = false, minimum = 0)]
    merge_rho_px: Option<f64>,
    /// Points farther than this from a branch's fitted line are dropped, pixels ≥ 0.
    #[schema(nullable = false, minimum = 0)]
    outlier_px: Option<f64>,
    /// A branch is kept only if its pixels cover at least this share of its length, in [0, 1]
    /// (0 keeps every branch).
    #[schema(nullable = false, minimum = 0, maximum = 1)]
    min_coverage: Option<f64>,
    /// Fitted branches in about the same direction join when one's end points lie within this
    /// distance of the other's line, pixels ≥ 0 (0 = off).
    #[schema(nullable = false, minimum = 0)]
    collinear_px: Option<f64>,
    /// A branch is kept only if at least this share of its length is plant-coloured (green to
    /// brown), in [0, 1] (0 keeps every branch).
    #[schema(nullable = false, minimum = 0, maximum = 1)]
    min_plant_colour: Option<f64>,
    /// A branch is kept only if it grows from the stem's tree: its base within this distance of
    /// a branch of it, pixels in [0, 256] (0 = off).
    #[schema(nullable = false, minimum = 0, maximum = 256)]
    attach_px: Option<f64>,
    /// Analyse a copy whose longest side is at most this; 0 = never downscale, else ≥ 64.
    #[schema(nullable = false, minimum = 0)]
    max_side_px: Option<u32>,
    /// `inline` (the JSON carries `overlay_png`) or `none`.
    #[schema(nullable = false, pattern = "^(inline|none)$")]
    overlay: Option<String>,
    /// The overlay PNG's longest side, integer in [64, 8192].
    #[schema(nullable = false, minimum = 64, maximum = 8192)]
    overlay_max_side_px: Option<u32>,
}

/// Analysis parameters in the query string (raw image bodies; also allowed with multipart, but a
/// key may be given only once across both). The same keys and ranges as the `params` object.
#[derive(Debug, IntoParams)]
#[into_params(parameter_in = Query)]
#[allow(dead_code)] // a schema only: parsing is `crate::params`
pub struct AnalyzeQuery {
    /// `paper` or `default`: the base values.
    #[param(example = "paper")]
    preset: Option<String>,
    /// `lines` or `skeleton`; without it, `skeleton` with preset `default`, `lines` with `paper`.
    #[param(example = "skeleton")]
    model: Option<String>,
    /// Frangi scales, comma-separated: 1–16 values, each in (0, 32] px.
    #[param(example = "0.55,1,2")]
    sigmas: Option<String>,
    /// Blobness sensitivity, > 0.
    beta: Option<f64>,
    /// Structure sensitivity: `auto` or a number > 0.
    #[param(example = "auto")]
    c: Option<String>,
    /// `dark`, `bright`, `both` or `auto`.
    ridges: Option<String>,
    /// `otsu` or a number in [0, 1].
    threshold: Option<String>,
    /// Size filter, pixels, integer ≥ 0 (components with fewer are removed).
    #[param(example = 50)]
    min_area_px: Option<u64>,
    /// Hough angle resolution, degrees in [0.1, 10].
    theta_step_deg: Option<f64>,
    /// Hough distance resolution, pixels in [0.1, 10].
    rho_step_px: Option<f64>,
    /// `peaks` or `progressive`.
    line_search: Option<String>,
    /// Most Hough peaks (progressive: lines), integer in [1, 1000].
    num_peaks: Option<u32>,
    /// Peak votes ≥ this × the maximum, in (0, 1] (`peaks`).
    peak_threshold: Option<f64>,
    /// Least votes of a line, integer in [1, 100000] (`progressive`).
    min_votes: Option<u32>,
    /// Erase distance around an accepted segment, pixels in [0, 64] (`progressive`).
    erase_px: Option<f64>,
    /// houghlines FillGap, pixels ≥ 0.
    fill_gap_px: Option<f64>,
    /// houghlines MinLength, pixels ≥ 0.
    min_length_px: Option<f64>,
    /// Merge tolerance in θ, degrees ≥ 0.
    merge_angle_deg: Option<f64>,
    /// Merge tolerance in ρ, pixels ≥ 0.
    merge_rho_px: Option<f64>,
    /// Outlier distance from a branch's line, pixels ≥ 0.
    outlier_px: Option<f64>,
    /// Least share of a branch's length its pixels cover, in [0, 1].
    min_coverage: Option<f64>,
    /// Collinear join distance, pixels ≥ 0 (0 = off).
    collinear_px: Option<f64>,
    /// Least plant-coloured share of a branch's length, in [0, 1].
    min_plant_colour: Option<f64>,
    /// Attachment distance of a branch's base to the stem's tree, pixels in [0, 256] (0 = off).
    attach_px: Option<f64>,
    /// Analysis size: 0 = never downscale, else ≥ 64.
    max_side_px: Option<u32>,
    /// `inline` or `none`.
    overlay: Option<String>,
    /// Overlay PNG longest side, integer in [64, 8192].
    #[param(example = 200)]
    overlay_max_side_px: Option<u32>,
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn raw(query: &[(&str, &str)], json: Option<Value>) -> RawParams {
        RawParams { query: query.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(), json }
    }

    fn failing(r: Result<Options, ApiError>) -> String {
        match r {
            Err(ApiError::InvalidParameter(detail)) => detail,
            other => panic!("expected an invalid parameter, got {other:?}"),
        }
    }

    #[test]
    fn query_and_json_combine_and_may_not_repeat_a_key() {
        let o = Options::try_from(&raw(&[("min_area_px", "7")], Some(json!({"beta": 2})))).unwrap();
        assert_eq!(o.size_filter.min_area_px, 7);
        assert_eq!(o.frangi.beta, 2.0);
        assert!(failing(Options::try_from(&raw(&[("beta", "1")], Some(json!({"beta": 2}))))).contains("`beta`"));
        assert!(failing(Options::try_from(&raw(&[], Some(json!([1]))))).contains("`params`"));
        assert_eq!(Options::try_from(&RawParams::default()).unwrap(), Options::default_preset());
    }
}
