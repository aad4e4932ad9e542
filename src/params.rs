//! The parameter keys (DESIGN.md §3a), parsed once at the edge into [`crate::pipeline::Options`].
//!
//! The same keys arrive as text (`--set KEY=VALUE`, the query string) or as JSON (the multipart
//! `params` part). Unknown keys, wrong types and out-of-range values are errors naming the key and
//! the allowed range, never silently clamped. [`echo`] gives the effective values back.

use serde_json::{Map, Value, json};

use crate::pipeline::definitions::RidgePolarity;
use crate::pipeline::threshold::ThresholdMethod;
use crate::pipeline::vesselness::StructureConstant;
use crate::pipeline::{LineSearch, MAX_SIGMAS, Model, Options, OverlayMode, PipelineError, Preset};

/// Every accepted key, in the order [`echo`] lists them.
pub const KEYS: [&str; 27] = [
    "preset",
    "model",
    "sigmas",
    "beta",
    "c",
    "ridges",
    "threshold",
    "min_area_px",
    "theta_step_deg",
    "rho_step_px",
    "line_search",
    "num_peaks",
    "peak_threshold",
    "min_votes",
    "erase_px",
    "fill_gap_px",
    "min_length_px",
    "merge_angle_deg",
    "merge_rho_px",
    "outlier_px",
    "min_coverage",
    "collinear_px",
    "min_plant_colour",
    "attach_px",
    "max_side_px",
    "overlay",
    "overlay_max_side_px",
];

/// One parameter value as the client wrote it.
#[derive(Debug, Clone, Copy)]
pub enum RawValue<'a> {
    /// From the command line or a query string.
    Text(&'a str),
    /// From a JSON object.
    Json(&'a Value),
}

impl RawValue<'_> {
    fn shown(&self) -> String {
        match self {
            RawValue::Text(s) => s.to_string(),
            RawValue::Json(v) => v.to_string(),
        }
    }

    fn text(&self) -> Option<String> {
        match self {
            RawValue::Text(s) => Some(s.trim().to_string()),
            RawValue::Json(Value::String(s)) => Some(s.trim().to_string()),
            RawValue::Json(_) => None,
        }
    }

    fn number(&self) -> Option<f64> {
        match self {
            RawValue::Text(s) => s.trim().parse::<f64>().ok(),
            RawValue::Json(Value::Number(n)) => n.as_f64(),
            RawValue::Json(_) => None,
        }
    }
}

/// Builds validated options from `(key, value)` pairs: `preset` first picks the base values (the
/// `default` preset when absent), then every other key overrides one of them.
pub fn options_from_pairs<'a, I>(pairs: I) -> Result<Options, PipelineError>
where
    I: IntoIterator<Item = (&'a str, RawValue<'a>)>,
{
    let pairs: Vec<(&str, RawValue)> = pairs.into_iter().collect();
    for (i, (key, _)) in pairs.iter().enumerate() {
        if !KEYS.contains(key) {
            return Err(PipelineError::invalid(key, "(unknown key)", &format!("one of: {}", KEYS.join(", "))));
        }
        if pairs[..i].iter().any(|(k, _)| k == key) {
            return Err(PipelineError::invalid(key, "(given twice)", "each key at most once"));
        }
    }
    let preset = match pairs.iter().find(|(k, _)| *k == "preset") {
        None => Preset::Default,
        Some((_, v)) => match v.text().as_deref() {
            Some("paper") => Preset::Paper,
            Some("default") => Preset::Default,
            _ => return Err(PipelineError::invalid("preset", v.shown(), "`paper` or `default`")),
        },
    };
    let model = match pairs.iter().find(|(k, _)| *k == "model") {
        None => Options::preset(preset).model,
        Some((_, v)) => match v.text().as_deref() {
            Some("lines") => Model::Lines,
            Some("skeleton") => Model::Skeleton,
            _ => return Err(PipelineError::invalid("model", v.shown(), "`lines` or `skeleton`")),
        },
    };
    let mut options = Options::preset_for(preset, model);
    for (key, value) in pairs.iter().filter(|(k, _)| *k != "preset" && *k != "model") {
        apply(&mut options, key, value)?;
    }
    options.validate()?;
    Ok(options)
}

/// Builds options from a JSON object (the multipart `params` part).
pub fn options_from_json(value: &Value) -> Result<Options, PipelineError> {
    let Value::Object(map) = value else {
        return Err(PipelineError::invalid("params", value, "a JSON object of parameters"));
    };
    options_from_pairs(map.iter().map(|(k, v)| (k.as_str(), RawValue::Json(v))))
}

fn number(key: &str, v: &RawValue, allowed: &str) -> Result<f64, PipelineError> {
    match v.number() {
        Some(n) if n.is_finite() => Ok(n),
        _ => Err(PipelineError::invalid(key, v.shown(), allowed)),
    }
}

fn integer(key: &str, v: &RawValue, lo: u64, hi: u64, allowed: &str) -> Result<u64, PipelineError> {
    let n = number(key, v, allowed)?;
    if n.fract() != 0.0 || n < lo as f64 || n > hi as f64 {
        return Err(PipelineError::invalid(key, v.shown(), allowed));
    }
    Ok(n as u64)
}

fn sigmas(v: &RawValue) -> Result<Vec<f32>, PipelineError> {
    const ALLOWED: &str = "1 to 16 numbers, each in (0, 32] px (`0.55,1,2` as text, an array in JSON)";
    let bad = || PipelineError::invalid("sigmas", v.shown(), ALLOWED);
    let values: Vec<f64> = match v {
        RawValue::Text(s) => {
            s.split(',').map(|p| p.trim().parse::<f64>().map_err(|_| bad())).collect::<Result<_, _>>()?
        }
        RawValue::Json(Value::Array(items)) => {
            items.iter().map(|i| i.as_f64().ok_or_else(bad)).collect::<Result<_, _>>()?
        }
        RawValue::Json(Value::Number(n)) => vec![n.as_f64().ok_or_else(bad)?],
        RawValue::Json(_) => return Err(bad()),
    };
    if values.is_empty()
        || values.len() > MAX_SIGMAS
        || values.iter().any(|s| !(s.is_finite() && *s > 0.0 && *s <= 32.0))
    {
        return Err(bad());
    }
    Ok(values.into_iter().map(|s| s as f32).collect())
}

fn apply(o: &mut Options, key: &str, v: &RawValue) -> Result<(), PipelineError> {
    const NON_NEG: &str = "a finite number ≥ 0";
    match key {
        "sigmas" => o.frangi.sigmas = sigmas(v)?,
        "beta" => o.frangi.beta = number(key, v, "a finite number > 0")? as f32,
        "c" => {
            o.frangi.c = match v.text().as_deref() {
                Some("auto") => StructureConstant::Auto,
                _ => StructureConstant::Fixed(number(key, v, "`auto` or a finite number > 0")? as f32),
            }
        }
        "ridges" => {
            o.frangi.polarity = match v.text().as_deref() {
                Some("dark") => RidgePolarity::Dark,
                Some("bright") => RidgePolarity::Bright,
                Some("both") => RidgePolarity::Both,
                Some("auto") => RidgePolarity::Auto,
                _ => return Err(PipelineError::invalid(key, v.shown(), "`dark`, `bright`, `both` or `auto`")),
            }
        }
        "threshold" => {
            o.threshold = match v.text().as_deref() {
                Some("otsu") => ThresholdMethod::Otsu,
                _ => ThresholdMethod::Fixed(number(key, v, "`otsu` or a number in [0, 1]")? as f32),
            }
        }
        "min_area_px" => o.size_filter.min_area_px = integer(key, v, 0, u64::from(u32::MAX), "an integer ≥ 0")? as u32,
        "theta_step_deg" => o.hough.theta_step_deg = number(key, v, "a number in [0.1, 10]")?,
        "rho_step_px" => o.hough.rho_step_px = number(key, v, "a number in [0.1, 10]")?,
        "line_search" => {
            o.line_search = match v.text().as_deref() {
                Some("peaks") => LineSearch::Peaks,
                Some("progressive") => LineSearch::Progressive,
                _ => return Err(PipelineError::invalid(key, v.shown(), "`peaks` or `progressive`")),
            }
        }
        "min_votes" => o.progressive.min_votes = integer(key, v, 1, 100_000, "an integer in [1, 100000]")? as u32,
        "erase_px" => o.progressive.erase_px = number(key, v, "a number in [0, 64]")?,
        "num_peaks" => o.peaks.num_peaks = integer(key, v, 1, 1000, "an integer in [1, 1000]")? as usize,
        "peak_threshold" => o.peaks.threshold_ratio = number(key, v, "a number in (0, 1]")?,
        "fill_gap_px" => o.segments.fill_gap_px = number(key, v, NON_NEG)?,
        "min_length_px" => o.segments.min_length_px = number(key, v, NON_NEG)?,
        "merge_angle_deg" => o.branches.merge_angle_deg = number(key, v, NON_NEG)?,
        "merge_rho_px" => o.branches.merge_rho_px = number(key, v, NON_NEG)?,
        "outlier_px" => o.branches.outlier_px = number(key, v, NON_NEG)?,
        "min_coverage" => o.branches.min_coverage = number(key, v, "a number in [0, 1]")?,
        "collinear_px" => o.branches.collinear_px = number(key, v, NON_NEG)?,
        "min_plant_colour" => o.colour.min_plant_fraction = number(key, v, "a number in [0, 1]")?,
        "attach_px" => o.tree.attach_px = number(key, v, "a number in [0, 256]")?,
        "max_side_px" => {
            o.max_side_px = integer(key, v, 0, u64::from(u32::MAX), "0 (never downscale) or an integer ≥ 64")? as u32
        }
        "overlay" => {
            o.overlay_mode = match v.text().as_deref() {
                Some("inline") => OverlayMode::Inline,
                Some("none") => OverlayMode::None,
                _ => return Err(PipelineError::invalid(key, v.shown(), "`inline` or `none`")),
            }
        }
        "overlay_max_side_px" => o.overlay.max_side_px = integer(key, v, 64, 8192, "an integer in [64, 8192]")? as u32,
        _ => unreachable!("keys are checked against KEYS first; preset and model are read before the rest"),
    }
    Ok(())
}

/// The effective values of every key, as the response's `params` object.
pub fn echo(o: &Options) -> Map<String, Value> {
    // An f32 as the shortest decimal that reads back as it (0.55, not 0.550000011920929): exact, so
    // the echo is accepted again as the same value (rounding to decimals turned 1e-30 into 0).
    let round = |v: f32| v.to_string().parse::<f64>().unwrap_or(f64::from(v));
    let mut m = Map::new();
    m.insert("preset".into(), json!(o.preset.as_str()));
    m.insert("model".into(), json!(o.model.as_str()));
    m.insert("sigmas".into(), json!(o.frangi.sigmas.iter().map(|&s| round(s)).collect::<Vec<_>>()));
    m.insert("beta".into(), json!(round(o.frangi.beta)));
    m.insert(
        "c".into(),
        match o.frangi.c {
            StructureConstant::Auto => json!("auto"),
            StructureConstant::Fixed(c) => json!(round(c)),
        },
    );
    m.insert("ridges".into(), json!(o.frangi.polarity.as_str()));
    m.insert(
        "threshold".into(),
        match o.threshold {
            ThresholdMethod::Otsu => json!("otsu"),
            ThresholdMethod::Fixed(t) => json!(round(t)),
        },
    );
    m.insert("min_area_px".into(), json!(o.size_filter.min_area_px));
    m.insert("theta_step_deg".into(), json!(o.hough.theta_step_deg));
    m.insert("rho_step_px".into(), json!(o.hough.rho_step_px));
    m.insert("line_search".into(), json!(o.line_search.as_str()));
    m.insert("num_peaks".into(), json!(o.peaks.num_peaks));
    m.insert("peak_threshold".into(), json!(o.peaks.threshold_ratio));
    m.insert("min_votes".into(), json!(o.progressive.min_votes));
    m.insert("erase_px".into(), json!(o.progressive.erase_px));
    m.insert("fill_gap_px".into(), json!(o.segments.fill_gap_px));
    m.insert("min_length_px".into(), json!(o.segments.min_length_px));
    m.insert("merge_angle_deg".into(), json!(o.branches.merge_angle_deg));
    m.insert("merge_rho_px".into(), json!(o.branches.merge_rho_px));
    m.insert("outlier_px".into(), json!(o.branches.outlier_px));
    m.insert("min_coverage".into(), json!(o.branches.min_coverage));
    m.insert("collinear_px".into(), json!(o.branches.collinear_px));
    m.insert("min_plant_colour".into(), json!(o.colour.min_plant_fraction));
    m.insert("attach_px".into(), json!(o.tree.attach_px));
    m.insert("max_side_px".into(), json!(o.max_side_px));
    m.insert(
        "overlay".into(),
        json!(match o.overlay_mode {
            OverlayMode::Inline => "inline",
            OverlayMode::None => "none",
        }),
    );
    m.insert("overlay_max_side_px".into(), json!(o.overlay.max_side_px));
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(pairs: &[(&'static str, &'static str)]) -> Result<Options, PipelineError> {
        options_from_pairs(pairs.iter().map(|(k, v)| (*k, RawValue::Text(v))))
    }

    fn failing_key(r: Result<Options, PipelineError>) -> String {
        match r {
            Err(PipelineError::InvalidParameter { name, .. }) => name,
            other => panic!("expected an invalid parameter, got {other:?}"),
        }
    }

    #[test]
    fn echo_of_tiny_values_is_accepted_again() {
        // Found by fuzz/parse_params: the echo used to round to 6 decimals, turning these into 0.
        for (key, value) in [("beta", "1e-30"), ("sigmas", "1e-7"), ("c", "3e-9")] {
            let o = text(&[(key, value)]).unwrap();
            let again = options_from_json(&Value::Object(echo(&o))).unwrap();
            assert_eq!(again, o, "{key} = {value}");
        }
    }

    #[test]
    fn echo_lists_every_key_and_round_trips() {
        for preset in [Options::paper(), Options::default_preset()] {
            let echoed = echo(&preset);
            assert_eq!(echoed.keys().count(), KEYS.len());
            let back = options_from_json(&Value::Object(echoed)).unwrap();
            assert_eq!(back, preset);
        }
    }

    #[test]
    fn text_and_json_agree() {
        let a = text(&[("preset", "paper"), ("sigmas", "0.55,1,2"), ("c", "auto"), ("num_peaks", "5")]).unwrap();
        let b = options_from_json(&json!({"preset": "paper", "sigmas": [0.55, 1, 2], "c": "auto", "num_peaks": 5}))
            .unwrap();
        assert_eq!(a, b);
        assert_eq!(a.frangi.sigmas, vec![0.55, 1.0, 2.0]);
    }

    #[test]
    fn bad_values_name_their_key() {
        assert_eq!(failing_key(text(&[("sigmas", "0")])), "sigmas");
        assert_eq!(failing_key(text(&[("sigmas", "1e6")])), "sigmas");
        assert_eq!(failing_key(text(&[("sigmas", "")])), "sigmas");
        assert_eq!(failing_key(text(&[("beta", "NaN")])), "beta");
        assert_eq!(failing_key(text(&[("beta", "-1")])), "beta");
        assert_eq!(failing_key(text(&[("c", "0")])), "c");
        assert_eq!(failing_key(text(&[("c", "inf")])), "c");
        assert_eq!(failing_key(text(&[("min_area_px", "-5")])), "min_area_px");
        assert_eq!(failing_key(text(&[("theta_step_deg", "0")])), "theta_step_deg");
        assert_eq!(failing_key(text(&[("num_peaks", "1e9")])), "num_peaks");
        assert_eq!(failing_key(text(&[("num_peaks", "2.5")])), "num_peaks");
        assert_eq!(failing_key(text(&[("threshold", "1.5")])), "threshold");
        assert_eq!(failing_key(text(&[("bogus", "1")])), "bogus");
        assert_eq!(failing_key(text(&[("beta", "1"), ("beta", "2")])), "beta");
        assert_eq!(failing_key(options_from_json(&json!({"beta": "x"}))), "beta");
        assert_eq!(failing_key(options_from_json(&json!({"sigmas": ["a"]}))), "sigmas");
        assert_eq!(failing_key(options_from_json(&json!([1, 2]))), "params");
    }

    #[test]
    fn no_preset_means_default() {
        assert_eq!(text(&[]).unwrap(), Options::default_preset());
    }
}
