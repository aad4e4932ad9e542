//! Scores variants of a preset on the evaluation harness, one table row each: the tool behind the
//! `default` preset's choices (README, accuracy section).
//!
//! `cargo run --release -p plantbranch-eval --bin tune -- [--scenes 30] [--seed 2013] [--base default|paper] \
//!   "min_coverage=0.6" "min_coverage=0.6;min_plant_colour=0.5" …` — each argument is one variant,
//! `;`-separated `KEY=VALUE` overrides (keys as in the API); the base preset alone is always row 0.
//! `--family NAME` (repeatable) scores the variants on those scene families instead, one row per
//! family and variant. It refuses the reporting seeds (`REPORTING_SEEDS`): choose on
//! `TUNING_SEEDS`, report on the others.

use clap::Parser;
use plantbranch::params::{RawValue, options_from_pairs};
use plantbranch_eval::families::{
    FAMILY_SIZE, FAMILY_TABLE_HEADER, Family, evaluate_families, family_specs, markdown_family_row,
};
use plantbranch_eval::scene::{SizeSet, scene_specs};
use plantbranch_eval::{LIGHT_LEVELS, TUNING_SEEDS, check_tuning_seed, evaluate, markdown_table};

#[derive(Debug, Parser)]
struct Args {
    /// Number of scenes (each photographed at every light level).
    #[arg(long, default_value_t = 30)]
    scenes: usize,
    /// Seed of the scene set: one of the tuning seeds.
    #[arg(long, default_value_t = TUNING_SEEDS[0])]
    seed: u64,
    /// Score on these scene families (`potted`, `orchard-sky`, `orchard-row`, `vine`, `shrub`)
    /// instead of the synthetic set.
    #[arg(long = "family")]
    families: Vec<String>,
    /// The preset the variants start from.
    #[arg(long, default_value = "default")]
    base: String,
    /// Variants: `KEY=VALUE;KEY=VALUE`.
    variants: Vec<String>,
}

fn main() -> Result<(), String> {
    let args = Args::parse();
    check_tuning_seed(args.seed)?;
    let mut variants = vec![String::new()];
    variants.extend(args.variants.iter().cloned());
    let mut presets = Vec::new();
    for v in &variants {
        let mut pairs = vec![("preset", RawValue::Text(&args.base))];
        for item in v.split(';').filter(|s| !s.trim().is_empty()) {
            let (k, val) = item.split_once('=').ok_or_else(|| format!("`{item}` is not KEY=VALUE"))?;
            // A later value of a key replaces an earlier one, so variants can share a prefix.
            pairs.retain(|(key, _)| *key != k.trim());
            pairs.push((k.trim(), RawValue::Text(val)));
        }
        presets.push(options_from_pairs(pairs).map_err(|e| e.to_string())?);
    }
    let label = |k: usize| format!("`{}`", if variants[k].is_empty() { args.base.as_str() } else { &variants[k] });
    if !args.families.is_empty() {
        let families: Vec<Family> = args
            .families
            .iter()
            .map(|n| Family::parse(n).ok_or_else(|| format!("no family `{n}`")))
            .collect::<Result<_, _>>()?;
        let specs: Vec<_> =
            families.iter().flat_map(|&f| family_specs(f, args.scenes, args.seed, FAMILY_SIZE)).collect();
        let results = evaluate_families(&specs, &presets, &LIGHT_LEVELS);
        print!("{FAMILY_TABLE_HEADER}");
        for &f in &families {
            for k in 0..presets.len() {
                print!("{}", markdown_family_row(f.as_str(), &label(k), &results.summary(k, Some(f))));
            }
        }
        return Ok(());
    }
    let specs = scene_specs(args.scenes, args.seed, SizeSet::Small);
    let evaluation = evaluate(&specs, &presets, &LIGHT_LEVELS);
    let table = markdown_table(&evaluation.reports);
    for (k, line) in table.lines().enumerate() {
        let label = match k {
            0 => "variant".to_string(),
            1 => "---".to_string(),
            _ => label(k - 2),
        };
        println!("| {label} {line}");
    }
    Ok(())
}
