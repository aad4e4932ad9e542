//! Scores variants of a preset on the evaluation harness, one table row each: the tool behind the
//! `default` preset's choices (README, accuracy section).
//!
//! `cargo run --release -p plantbranch-eval --bin tune -- [--scenes 30] [--seed 2013] [--base default|paper] \
//!   "min_coverage=0.6" "min_coverage=0.6;min_plant_colour=0.5" …` — each argument is one variant,
//! `;`-separated `KEY=VALUE` overrides (keys as in the API); the base preset alone is always row 0.

use clap::Parser;
use plantbranch::params::{RawValue, options_from_pairs};
use plantbranch_eval::scene::{SizeSet, scene_specs};
use plantbranch_eval::{LIGHT_LEVELS, evaluate, markdown_table};

#[derive(Debug, Parser)]
struct Args {
    /// Number of scenes (each photographed at every light level).
    #[arg(long, default_value_t = 30)]
    scenes: usize,
    /// Seed of the scene set.
    #[arg(long, default_value_t = 2013)]
    seed: u64,
    /// The preset the variants start from.
    #[arg(long, default_value = "default")]
    base: String,
    /// Variants: `KEY=VALUE;KEY=VALUE`.
    variants: Vec<String>,
}

fn main() -> Result<(), String> {
    let args = Args::parse();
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
    let specs = scene_specs(args.scenes, args.seed, SizeSet::Small);
    let evaluation = evaluate(&specs, &presets, &LIGHT_LEVELS);
    let table = markdown_table(&evaluation.reports);
    for (k, line) in table.lines().enumerate() {
        let label = match k {
            0 => "variant".to_string(),
            1 => "---".to_string(),
            _ => format!("`{}`", if variants[k - 2].is_empty() { args.base.as_str() } else { &variants[k - 2] }),
        };
        println!("| {label} {line}");
    }
    Ok(())
}
