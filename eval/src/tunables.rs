//! The skeleton model's internal tunables, set by name for tuning runs (`skeleton.GROUP.FIELD=V`,
//! e.g. `skeleton.hierarchy.crossing_turn_deg=45`). They are not API parameters: the service uses
//! [`SKELETON_OPTIONS`](plantbranch::pipeline::SKELETON_OPTIONS); a value found better here is
//! written there, with the figure that justified it.

use plantbranch::pipeline::Options;

/// Every tunable's name, for error messages.
pub const NAMES: [&str; 18] = [
    "skeleton.centreline.low_ratio",
    "skeleton.graph.spur_widths",
    "skeleton.graph.spur_min_px",
    "skeleton.graph.bridge_px",
    "skeleton.graph.bridge_angle_deg",
    "skeleton.hierarchy.max_turn_deg",
    "skeleton.hierarchy.width_weight_deg",
    "skeleton.hierarchy.tangent_px",
    "skeleton.hierarchy.crossing_widths",
    "skeleton.hierarchy.crossing_turn_deg",
    "skeleton.hierarchy.max_junction_px",
    "skeleton.evidence.straight_share",
    "skeleton.evidence.man_made_px",
    "skeleton.evidence.min_plant_share",
    "skeleton.evidence.border_px",
    "skeleton.evidence.min_branch_px",
    "skeleton.evidence.min_tree_px",
    "skeleton.evidence.max_edge_share",
];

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

/// Sets the tunable `key` of `options` to `value`.
pub fn apply(options: &mut Options, key: &str, value: &str) -> Result<(), String> {
    let bad = || format!("`{key}={value}`: not a number");
    let f = || value.parse::<f64>().map_err(|_| bad());
    let s = &mut options.skeleton;
    match key {
        "skeleton.centreline.low_ratio" => s.centreline.low_ratio = f()? as f32,
        "skeleton.graph.spur_widths" => s.graph.spur_widths = f()?,
        "skeleton.graph.spur_min_px" => s.graph.spur_min_px = f()?,
        "skeleton.graph.bridge_px" => s.graph.bridge_px = f()?,
        "skeleton.graph.bridge_angle_deg" => s.graph.bridge_angle_deg = f()?,
        "skeleton.hierarchy.max_turn_deg" => s.hierarchy.max_turn_deg = f()?,
        "skeleton.hierarchy.width_weight_deg" => s.hierarchy.width_weight_deg = f()?,
        "skeleton.hierarchy.tangent_px" => s.hierarchy.tangent_px = value.parse().map_err(|_| bad())?,
        "skeleton.hierarchy.crossing_widths" => s.hierarchy.crossing_widths = f()?,
        "skeleton.hierarchy.crossing_turn_deg" => s.hierarchy.crossing_turn_deg = f()?,
        "skeleton.hierarchy.max_junction_px" => s.hierarchy.max_junction_px = f()?,
        "skeleton.evidence.straight_share" => s.evidence.straight_share = f()?,
        "skeleton.evidence.man_made_px" => s.evidence.man_made_px = f()?,
        "skeleton.evidence.min_plant_share" => s.evidence.min_plant_share = f()?,
        "skeleton.evidence.border_px" => s.evidence.border_px = f()?,
        "skeleton.evidence.min_branch_px" => s.evidence.min_branch_px = f()?,
        "skeleton.evidence.min_tree_px" => s.evidence.min_tree_px = f()?,
        "skeleton.evidence.max_edge_share" => s.evidence.max_edge_share = f()?,
        _ => return Err(format!("`{key}` is not a tunable; these are: {}", NAMES.join(", "))),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_tunable_is_set_and_others_are_refused() {
        for name in NAMES {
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
