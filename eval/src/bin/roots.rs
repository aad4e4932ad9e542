//! Scores found branches against the human tracings of the real root photos (TILLMore-CDC) and
//! prints one Markdown row per split and option set.
//!
//! `cargo run --release -p plantbranch-eval --bin roots -- [--split train|test|test2 …] \
//!   [--set KEY=VALUE …] [--limit N] [--verbose] [--data DIR] ["KEY=VALUE;KEY=VALUE" …]`
//!
//! `--set` applies to every row; each positional argument is one more row of overrides on top of
//! it (without any, one row of `--set` alone). Tune on `train` only; `test` and `test2` are for
//! reporting. Keys `skeleton.GROUP.FIELD` set the skeleton model's internal tunables
//! (`plantbranch_eval::tunables`). Definitions: the `plantbranch_eval::roots` module docs.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use plantbranch_eval::found_polylines;
use plantbranch_eval::roots::{self, PhotoScore, Split, markdown_photo_rows, summarize};
use plantbranch_eval::tunables;
use rayon::prelude::*;

/// Score branch finding on real root photos against their RSML tracings.
#[derive(Debug, Parser)]
struct Args {
    /// The data set: a folder holding `train/`, `test/`, `test2/` (each `imgs/` + `rsml/`).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/real/tillmore-cdc"))]
    data: PathBuf,
    /// Splits to score (repeat for several).
    #[arg(long, value_enum, default_values_t = [Split::Train])]
    split: Vec<Split>,
    /// An override for every row, `KEY=VALUE` (keys as in the API; repeat, or `;`-separate).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Only the first N photos (by name) of each split.
    #[arg(long)]
    limit: Option<usize>,
    /// Also print one row per photo.
    #[arg(long)]
    verbose: bool,
    /// Rows: `KEY=VALUE;KEY=VALUE` on top of `--set`.
    variants: Vec<String>,
}

struct Row {
    split: Split,
    variant: usize,
    scores: Vec<PhotoScore>,
    failures: usize,
    analysis: Duration,
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("roots: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let args = Args::parse();
    let variants: Vec<String> = if args.variants.is_empty() { vec![String::new()] } else { args.variants.clone() };
    let labels: Vec<String> = variants
        .iter()
        .map(|v| {
            let all: Vec<&str> =
                args.set.iter().map(String::as_str).chain([v.as_str()]).filter(|s| !s.is_empty()).collect();
            if all.is_empty() { "default".to_string() } else { format!("`{}`", all.join(";")) }
        })
        .collect();
    let options = variants
        .iter()
        .map(|v| {
            let items: Vec<&str> = args.set.iter().map(String::as_str).chain([v.as_str()]).collect();
            tunables::options_with_tunables(&items)
        })
        .collect::<Result<Vec<_>, String>>()?;

    let mut jobs = Vec::new();
    for &split in &args.split {
        let dir = args.data.join(split.as_str());
        let mut pairs = roots::list_pairs(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        pairs.truncate(args.limit.unwrap_or(usize::MAX));
        jobs.extend(pairs.into_iter().map(|p| (split, p)));
    }
    // Per photo, per variant: (score, failed, time).
    let results: Vec<Vec<(PhotoScore, bool, Duration)>> = jobs
        .par_iter()
        .map(|(_, pair)| {
            let photo = image::open(&pair.image).map_err(|e| format!("{}: {e}", pair.image.display()))?.into_rgb8();
            let traced = roots::read_tracing(pair)?;
            let tolerance = roots::tolerance_px(photo.width(), photo.height());
            Ok(options
                .iter()
                .map(|o| {
                    let (found, time) = found_polylines(&photo, o);
                    let failed = found.is_err();
                    let found = found.unwrap_or_default();
                    (roots::score_photo(&pair.name, &found, &traced, tolerance), failed, time)
                })
                .collect())
        })
        .collect::<Result<_, String>>()?;

    let mut rows = Vec::new();
    for &split in &args.split {
        for variant in 0..options.len() {
            let of: Vec<&(PhotoScore, bool, Duration)> =
                jobs.iter().zip(&results).filter(|((s, _), _)| *s == split).map(|(_, r)| &r[variant]).collect();
            rows.push(Row {
                split,
                variant,
                scores: of.iter().map(|r| r.0.clone()).collect(),
                failures: of.iter().filter(|r| r.1).count(),
                analysis: of.iter().map(|r| r.2).sum(),
            });
        }
    }
    println!(
        "real roots (TILLMore-CDC) in {}; tolerance max(6 px, 0.6 % of the diagonal); {} threads\n",
        args.data.display(),
        rayon::current_num_threads()
    );
    println!(
        "| split | options | photos | length recall | length precision | mean abs count error | mean found / traced \
         | s/photo |\n|---|---|---:|---:|---:|---:|---:|---:|"
    );
    for r in &rows {
        let s = summarize(&r.scores);
        let per_photo = if s.photos == 0 { 0.0 } else { r.analysis.as_secs_f64() / s.photos as f64 };
        println!(
            "| {} | {} | {} | {:.3} | {:.3} | {:.2} | {:.1} / {:.1} | {:.2} |",
            r.split.as_str(),
            labels[r.variant],
            s.photos,
            s.length_recall,
            s.length_precision,
            s.mean_abs_count_error,
            s.mean_found,
            s.mean_traced,
            per_photo
        );
    }
    for r in rows.iter().filter(|r| r.failures > 0) {
        println!(
            "{} {}: {} photos failed to analyse (scored as none found)",
            r.split.as_str(),
            labels[r.variant],
            r.failures
        );
    }
    if args.verbose {
        for r in &rows {
            println!("\n{}", r.split.as_str());
            print!("{}", markdown_photo_rows(&labels[r.variant], &r.scores));
        }
    }
    Ok(())
}
