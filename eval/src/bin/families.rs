//! Scores both models with both presets on every scene family and prints the table (per family
//! and overall) and the tuning − reporting gap per family; optionally writes contact sheets and
//! overlays.
//!
//! `cargo run --profile test -p plantbranch-eval --bin families -- [--scenes 12] [--seed 2013]
//! [--tuning-seed 1 | --no-gap] [--family NAME …] [--sheets DIR] [--write DIR] ["KEY=VALUE;…" …]`
//! (positional arguments replace the four rows lines/skeleton × default/paper; `skeleton.GROUP.FIELD`
//! keys set the skeleton model's tunables, `plantbranch_eval::tunables`). With two rows or more,
//! each row's difference from the first is printed with a 95 % paired bootstrap interval over the
//! scenes: whether a change is a gain these scenes can tell from chance.
//!
//! Metric definitions: the `plantbranch_eval` crate docs and `families` module docs.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use image::{Rgb, RgbImage, imageops};
use plantbranch::pipeline::{Model, Options, OverlayMode, Preset, analyze};
use plantbranch_eval::families::{
    BOOTSTRAP_RESAMPLES, FAMILY_SIZE, FAMILY_TABLE_HEADER, Family, FamilyResults, FamilyScene, GAP_TABLE_HEADER,
    evaluate_families, family_specs, markdown_family_row, markdown_gap_row, markdown_paired_row, paired_table_header,
};
use plantbranch_eval::tunables::options_with_tunables;
use plantbranch_eval::{LIGHT_LEVELS, REPORTING_SEEDS, TUNING_SEEDS};

/// Score the models and presets on the scene families.
#[derive(Debug, Parser)]
struct Args {
    /// Scenes per family (each at 100 %, 60 % and 35 % light).
    #[arg(long, default_value_t = 12)]
    scenes: usize,
    /// Seed of the reported set (a reporting seed).
    #[arg(long, default_value_t = REPORTING_SEEDS[0])]
    seed: u64,
    /// Seed of the tuning set the gap is measured against.
    #[arg(long, default_value_t = TUNING_SEEDS[0])]
    tuning_seed: u64,
    /// Skip the tuning set (no gap table; half the time).
    #[arg(long)]
    no_gap: bool,
    /// Only these families (`potted`, `orchard-sky`, `orchard-row`, `vine`, `shrub`); all if none.
    #[arg(long = "family")]
    families: Vec<String>,
    /// Write a contact sheet per family and one overlay per family and model into DIR.
    #[arg(long, value_name = "DIR")]
    sheets: Option<PathBuf>,
    /// Write every photo (JPEG) and its ground truth (JSON) into DIR.
    #[arg(long, value_name = "DIR")]
    write: Option<PathBuf>,
    /// Rows instead of the four standard ones: each `KEY=VALUE;…`.
    variants: Vec<String>,
}

/// The standard rows: both models with both presets.
fn standard_rows() -> Vec<(String, Options)> {
    let mut rows = Vec::new();
    for model in [Model::Lines, Model::Skeleton] {
        for preset in [Preset::Default, Preset::Paper] {
            rows.push((format!("{} {}", model.as_str(), preset.as_str()), Options::preset_for(preset, model)));
        }
    }
    rows
}

fn run(families: &[Family], count: usize, seed: u64, options: &[Options]) -> FamilyResults {
    let specs: Vec<_> = families.iter().flat_map(|&f| family_specs(f, count, seed, FAMILY_SIZE)).collect();
    evaluate_families(&specs, options, &LIGHT_LEVELS)
}

/// Ground truth drawn on a photo: order 0 red, 1 yellow, 2 cyan, 3 magenta; unscored grey.
fn draw_truth(photo: &RgbImage, scene: &FamilyScene) -> RgbImage {
    let mut out = photo.clone();
    let colours = [Rgb([255, 40, 40]), Rgb([255, 230, 0]), Rgb([0, 230, 255]), Rgb([255, 0, 255])];
    for b in &scene.truth.branches {
        let c = if b.scored { colours[(b.order as usize).min(3)] } else { Rgb([150, 150, 150]) };
        for w in b.polyline.windows(2) {
            let (a, z) = ((w[0][0] as f32, w[0][1] as f32), (w[1][0] as f32, w[1][1] as f32));
            imageproc::drawing::draw_line_segment_mut(&mut out, a, z, c);
        }
    }
    out
}

fn small(image: &RgbImage, height: u32) -> RgbImage {
    let width = (u64::from(image.width()) * u64::from(height) / u64::from(image.height())) as u32;
    imageops::resize(image, width, height, imageops::FilterType::Triangle)
}

/// `docs/families/<family>.png`: four scenes at full light and the first one's ground truth;
/// `<family>_lines.png`, `<family>_skeleton.png`: the first scene's overlay with `default`.
fn write_sheets(dir: &Path, family: Family, seed: u64) -> Result<(), String> {
    const TILE_H: u32 = 160;
    let specs = family_specs(family, 4, seed, FAMILY_SIZE);
    let mut tiles = Vec::new();
    let mut first = None;
    for spec in &specs {
        let scene = FamilyScene::generate(spec);
        let photo = scene.photographs(&[1.0]).remove(0).image;
        tiles.push(small(&photo, TILE_H));
        if first.is_none() {
            tiles.push(small(&draw_truth(&photo, &scene), TILE_H));
            first = Some(photo);
        }
    }
    let width: u32 = tiles.iter().map(RgbImage::width).sum();
    let mut sheet = RgbImage::new(width, TILE_H);
    let mut x = 0;
    for t in &tiles {
        imageops::replace(&mut sheet, t, i64::from(x), 0);
        x += t.width();
    }
    let save = |image: &RgbImage, name: String| image.save(dir.join(&name)).map_err(|e| format!("{name}: {e}"));
    save(&sheet, format!("{}.png", family.as_str()))?;
    let photo = first.expect("four scenes");
    for model in [Model::Lines, Model::Skeleton] {
        let mut options = Options::preset_for(Preset::Default, model);
        options.overlay_mode = OverlayMode::Inline;
        options.overlay.max_side_px = 256;
        let analysis = analyze(&photo, &options).map_err(|e| e.to_string())?;
        let overlay = analysis.overlay.ok_or("no overlay")?;
        save(&overlay, format!("{}_{}.png", family.as_str(), model.as_str()))?;
    }
    Ok(())
}

fn write_photos(dir: &Path, families: &[Family], count: usize, seed: u64) -> Result<(), String> {
    for &family in families {
        for spec in family_specs(family, count, seed, FAMILY_SIZE) {
            let scene = FamilyScene::generate(&spec);
            let stem = format!("{}_{:03}", family.as_str(), spec.index);
            for photo in scene.photographs(&LIGHT_LEVELS) {
                let name = format!("{stem}_light{:03}.jpg", (photo.light * 100.0).round() as u32);
                std::fs::write(dir.join(name), &photo.jpeg).map_err(|e| e.to_string())?;
            }
            let json = serde_json::to_vec_pretty(&scene.truth).map_err(|e| e.to_string())?;
            std::fs::write(dir.join(format!("{stem}.json")), json).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Every row after the first against the first, per family and overall, with 95 % paired
/// bootstrap intervals over the scenes (`FamilyResults::paired_difference`).
fn print_paired(results: &FamilyResults, rows: &[(String, Options)], families: &[Family], scenes: usize, seed: u64) {
    println!(
        "\nDifference from the first row (`{}`), seed {seed}: 95 % paired bootstrap interval over the {scenes} scenes \
         of a family ({} overall), {BOOTSTRAP_RESAMPLES} resamples; in bold where it excludes 0:\n",
        rows[0].0,
        scenes * families.len()
    );
    print!("{}", paired_table_header());
    let mut keys: Vec<Option<Family>> = families.iter().copied().map(Some).collect();
    keys.push(None);
    for key in keys {
        let name = key.map_or("**all**", Family::as_str);
        for (o, (label, _)) in rows.iter().enumerate().skip(1) {
            let d = results.paired_difference(0, o, key, BOOTSTRAP_RESAMPLES, seed);
            print!("{}", markdown_paired_row(name, label, &d));
        }
    }
}

fn main() -> ExitCode {
    match try_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("families: {e}");
            ExitCode::FAILURE
        }
    }
}

fn try_main() -> Result<(), String> {
    let args = Args::parse();
    let families: Vec<Family> = if args.families.is_empty() {
        Family::ALL.to_vec()
    } else {
        args.families
            .iter()
            .map(|n| Family::parse(n).ok_or_else(|| format!("no family `{n}`")))
            .collect::<Result<_, _>>()?
    };
    let rows: Vec<(String, Options)> = if args.variants.is_empty() {
        standard_rows()
    } else {
        args.variants
            .iter()
            .map(|v| options_with_tunables(&[v.as_str()]).map(|o| (format!("`{v}`"), o)))
            .collect::<Result<_, _>>()?
    };
    let options: Vec<Options> = rows.iter().map(|(_, o)| o.clone()).collect();
    for dir in [&args.sheets, &args.write].into_iter().flatten() {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    if let Some(dir) = &args.sheets {
        for &f in &families {
            write_sheets(dir, f, args.seed)?;
        }
    }
    if let Some(dir) = &args.write {
        write_photos(dir, &families, args.scenes, args.seed)?;
    }

    let t = Instant::now();
    let reporting = run(&families, args.scenes, args.seed, &options);
    let reporting_s = t.elapsed().as_secs_f64();
    println!(
        "{} scenes per family × {} light levels (100%, 60%, 35%) at {}×{}, seed {}; {} threads\n",
        args.scenes,
        LIGHT_LEVELS.len(),
        FAMILY_SIZE.0,
        FAMILY_SIZE.1,
        args.seed,
        rayon::current_num_threads()
    );
    print!("{FAMILY_TABLE_HEADER}");
    for &f in &families {
        for (o, (label, _)) in rows.iter().enumerate() {
            print!("{}", markdown_family_row(f.as_str(), label, &reporting.summary(o, Some(f))));
        }
    }
    for (o, (label, _)) in rows.iter().enumerate() {
        print!("{}", markdown_family_row("**all**", label, &reporting.summary(o, None)));
    }
    for (o, (label, _)) in rows.iter().enumerate() {
        if reporting.failures[o] > 0 {
            println!("{label}: {} images failed to analyse (scored as none found)", reporting.failures[o]);
        }
    }
    println!("\nreporting set: {reporting_s:.1} s wall");
    if rows.len() > 1 {
        print_paired(&reporting, &rows, &families, args.scenes, args.seed);
    }

    if !args.no_gap {
        let t = Instant::now();
        let tuning = run(&families, args.scenes, args.tuning_seed, &options);
        println!(
            "\nTuning − reporting gap (tuning seed {}, same counts; positive = the tuning set scores higher), {:.1} s wall:\n",
            args.tuning_seed,
            t.elapsed().as_secs_f64()
        );
        print!("{GAP_TABLE_HEADER}");
        let mut keys: Vec<Option<Family>> = families.iter().copied().map(Some).collect();
        keys.push(None);
        for key in keys {
            let name = key.map_or("**all**", Family::as_str);
            for (o, (label, _)) in rows.iter().enumerate() {
                print!("{}", markdown_gap_row(name, label, &tuning.summary(o, key), &reporting.summary(o, key)));
            }
        }
    }
    Ok(())
}
