//! The skeleton model's internal tunables, set by name for tuning runs (`skeleton.GROUP.FIELD=V`,
//! e.g. `skeleton.hierarchy.crossing_turn_deg=45`). They are not API parameters: the service uses
//! [`SKELETON_OPTIONS`](plantbranch::pipeline::SKELETON_OPTIONS); a value found better here is
//! written there, with the figure that justified it.

use plantbranch::pipeline::Options;
use plantbranch::pipeline::skeleton::SkeletonOptions;

/// Every tunable: its name and how a value is written into [`SkeletonOptions`].
type Setter = fn(&mut SkeletonOptions, f64);
const TUNABLES: [(&str, Setter); 34] = [
    ("skeleton.background.gain", |s, v| s.background.gain = v as f32),
    ("skeleton.background.radius_px", |s, v| s.background.radius_px = v),
    ("skeleton.centreline.low_ratio", |s, v| s.centreline.low_ratio = v as f32),
    ("skeleton.centreline.min_hole_px", |s, v| s.centreline.min_hole_px = v),
    ("skeleton.centreline.max_hole_px", |s, v| s.centreline.max_hole_px = v),
    ("skeleton.graph.spur_widths", |s, v| s.graph.spur_widths = v),
    ("skeleton.graph.spur_min_px", |s, v| s.graph.spur_min_px = v),
    ("skeleton.graph.bridge_px", |s, v| s.graph.bridge_px = v),
    ("skeleton.graph.bridge_angle_deg", |s, v| s.graph.bridge_angle_deg = v),
    ("skeleton.hierarchy.max_turn_deg", |s, v| s.hierarchy.max_turn_deg = v),
    ("skeleton.hierarchy.width_weight_deg", |s, v| s.hierarchy.width_weight_deg = v),
    ("skeleton.hierarchy.tangent_px", |s, v| s.hierarchy.tangent_px = v as usize),
    ("skeleton.hierarchy.direction_px", |s, v| s.hierarchy.direction_px = v as usize),
    ("skeleton.hierarchy.direction_skip_widths", |s, v| s.hierarchy.direction_skip_widths = v),
    ("skeleton.hierarchy.crossing_widths", |s, v| s.hierarchy.crossing_widths = v),
    ("skeleton.hierarchy.crossing_turn_deg", |s, v| s.hierarchy.crossing_turn_deg = v),
    ("skeleton.hierarchy.max_junction_px", |s, v| s.hierarchy.max_junction_px = v),
    ("skeleton.hierarchy.max_bend_deg", |s, v| s.hierarchy.max_bend_deg = v),
    ("skeleton.evidence.straight_share", |s, v| s.evidence.straight_share = v),
    ("skeleton.evidence.man_made_px", |s, v| s.evidence.man_made_px = v),
    ("skeleton.evidence.min_plant_share", |s, v| s.evidence.min_plant_share = v),
    ("skeleton.evidence.border_px", |s, v| s.evidence.border_px = v),
    ("skeleton.evidence.min_branch_px", |s, v| s.evidence.min_branch_px = v),
    ("skeleton.evidence.min_aspect", |s, v| s.evidence.min_aspect = v),
    ("skeleton.evidence.leaf_width_px", |s, v| s.evidence.leaf_width_px = v),
    ("skeleton.evidence.leaf_aspect", |s, v| s.evidence.leaf_aspect = v),
    ("skeleton.evidence.min_tree_px", |s, v| s.evidence.min_tree_px = v),
    ("skeleton.evidence.max_edge_share", |s, v| s.evidence.max_edge_share = v),
    ("skeleton.evidence.cut_edge_share", |s, v| s.evidence.cut_edge_share = v),
    ("skeleton.evidence.lone_pole_px", |s, v| s.evidence.lone_pole_px = v),
    ("skeleton.evidence.ground_tilt_deg", |s, v| s.evidence.ground_tilt_deg = v),
    ("skeleton.evidence.ridge_prefix_px", |s, v| s.evidence.ridge_prefix_px = v),
    ("skeleton.evidence.wire_width_px", |s, v| s.evidence.wire_width_px = v),
    ("skeleton.evidence.wire_cover", |s, v| s.evidence.wire_cover = v),
];

/// Every tunable's name, for error messages.
pub fn names() -> impl Iterator<Item = &'static str> {
    TUNABLES.iter().map(|t| t.0)
}

/// Splits `items` (`KEY=VALUE`, `;`-separated) into the API overrides, returned as one string, and
/// the tunables, applied to `options` by [`apply`] once the API ones are parsed.
pub fn split(items: &[&str]) -> (String, Vec<(String, String)>) {
    let mut api = Vec::new();
    let mut tunables = Vec::new();
    for item in items.iter().flat_map(|i| i.split(';')).map(str::trim).filter(|s| !s.is_empty()) {
        match item.split_once('=') {
            Some((k, v)) if k.trim().starts_with("skeleton.") => {
                tunables.push((k.trim().to_string(), v.trim().to_string()))
            }
            _ => api.push(item),
        }
    }
    (api.join(";"), tunables)
}

/// Options from `items` (`KEY=VALUE`, `;`-separated): the API overrides parsed by
/// [`options_from_overrides`](crate::options_from_overrides), then the tunables applied.
pub fn options_with_tunables(items: &[&str]) -> Result<Options, String> {
    let (api, tuned) = split(items);
    let mut options = crate::options_from_overrides([api.as_str()])?;
    for (key, value) in &tuned {
        apply(&mut options, key, value)?;
    }
    Ok(options)
}

/// Sets the tunable `key` of `options` to `value` (`tangent_px` takes a whole number).
pub fn apply(options: &mut Options, key: &str, value: &str) -> Result<(), String> {
    let Some((_, set)) = TUNABLES.iter().find(|t| t.0 == key) else {
        return Err(format!("`{key}` is not a tunable; these are: {}", names().collect::<Vec<_>>().join(", ")));
    };
    let whole = key == "skeleton.hierarchy.tangent_px";
    let v = value
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && (!whole || (v.fract() == 0.0 && *v >= 0.0)))
        .ok_or_else(|| format!("`{key}={value}`: not a {}", if whole { "whole number" } else { "number" }))?;
    set(&mut options.skeleton, v);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_tunable_is_set_and_others_are_refused() {
        for name in names() {
            let mut o = Options::preset(plantbranch::pipeline::Preset::Default);
            let before = o.skeleton;
            apply(&mut o, name, "7").unwrap();
            assert_ne!(o.skeleton, before, "{name} changed nothing");
        }
        assert!(
            apply(&mut Options::preset(plantbranch::pipeline::Preset::Default), "skeleton.graph.nope", "1")
                .unwrap_err()
                .contains("not a tunable")
        );
        assert!(
            apply(&mut Options::preset(plantbranch::pipeline::Preset::Default), "skeleton.graph.bridge_px", "x")
                .is_err()
        );
        let (api, t) = split(&["model=skeleton;skeleton.graph.bridge_px=20", "ridges=bright"]);
        assert_eq!(api, "model=skeleton;ridges=bright");
        assert_eq!(t, [("skeleton.graph.bridge_px".to_string(), "20".to_string())]);
    }
}
