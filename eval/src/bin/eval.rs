//! Scores the presets on seeded synthetic plant photos and prints Markdown tables.
//!
//! `cargo run --release -p plantbranch-eval --bin eval -- [--scenes 60] [--seed 2013] [--sizes small|all]
//! [--preset paper|default|both] [--write DIR] ["KEY=VALUE;…" …]` (each positional argument is a
//! row of its own instead of `--preset`, e.g. `preset=default;model=lines` `preset=default;model=skeleton`)
//!
//! Metric definitions: the `plantbranch_eval` crate docs.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, ValueEnum};
use plantbranch::pipeline::{Model, Options, Preset};
use plantbranch_eval::scene::{Photo, Scene, SizeSet, scene_specs};
use plantbranch_eval::{
    LIGHT_LEVELS, evaluate_with, markdown_table, markdown_table_by_light, markdown_table_by_size,
    options_from_overrides,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Sizes {
    /// 384×512 and 768×1024.
    Small,
    /// Also 1536×2048 and 3000×4000, every 10th scene.
    All,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Which {
    Paper,
    Default,
    Both,
}

/// Evaluate the branch detector on synthetic plant photos with exact ground truth.
#[derive(Debug, Parser)]
struct Args {
    /// Number of scenes (each photographed at 100%, 60% and 35% light).
    #[arg(long, default_value_t = 60)]
    scenes: usize,
    /// Seed of the scene set.
    #[arg(long, default_value_t = 2013)]
    seed: u64,
    /// Image sizes.
    #[arg(long, value_enum, default_value_t = Sizes::Small)]
    sizes: Sizes,
    /// Which preset(s) to score.
    #[arg(long, value_enum, default_value_t = Which::Both)]
    preset: Which,
    /// Rows instead of `--preset`: each `KEY=VALUE;KEY=VALUE` (keys as in the API, `preset` among
    /// them), e.g. `preset=paper` `preset=default`.
    variants: Vec<String>,
    /// Also write every photo (JPEG, exactly as scored) and its ground truth (JSON) into DIR.
    #[arg(long, value_name = "DIR")]
    write: Option<PathBuf>,
}

fn write_scene(dir: &Path, scene: &Scene, photos: &[Photo]) -> std::io::Result<()> {
    let stem = format!("scene_{:03}", scene.truth.index);
    for photo in photos {
        let name = format!("{stem}_light{:03}.jpg", (photo.light * 100.0).round() as u32);
        std::fs::write(dir.join(name), &photo.jpeg)?;
    }
    let json = serde_json::to_vec_pretty(&scene.truth).map_err(std::io::Error::other)?;
    std::fs::write(dir.join(format!("{stem}.json")), json)
}

fn main() -> ExitCode {
    let args = Args::parse();
    let presets = match args.preset {
        Which::Paper => vec![Options::paper()],
        Which::Default => vec![Options::preset_for(Preset::Default, Model::Lines)],
        Which::Both => vec![Options::paper(), Options::preset_for(Preset::Default, Model::Lines)],
    };
    let presets = if args.variants.is_empty() {
        presets
    } else {
        match args.variants.iter().map(|v| options_from_overrides([v.as_str()])).collect::<Result<Vec<_>, _>>() {
            Ok(p) => p,
            Err(e) => {
                eprintln!("eval: {e}");
                return ExitCode::FAILURE;
            }
        }
    };
    let sizes = match args.sizes {
        Sizes::Small => SizeSet::Small,
        Sizes::All => SizeSet::All,
    };
    if let Some(dir) = &args.write
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        eprintln!("eval: cannot create {}: {e}", dir.display());
        return ExitCode::FAILURE;
    }
    let specs = scene_specs(args.scenes, args.seed, sizes);
    let write_errors = std::sync::Mutex::new(Vec::new());
    let visit = |scene: &Scene, photos: &[Photo]| {
        if let Some(dir) = &args.write
            && let Err(e) = write_scene(dir, scene, photos)
        {
            write_errors.lock().expect("no panics while holding the lock").push(e.to_string());
        }
    };
    let mut evaluation = evaluate_with(&specs, &presets, &LIGHT_LEVELS, &visit);
    for (report, variant) in evaluation.reports.iter_mut().zip(&args.variants) {
        report.label = format!("`{variant}`");
    }

    let sizes_name = match sizes {
        SizeSet::Small => "small",
        SizeSet::All => "all",
    };
    println!(
        "{} scenes × {} light levels (100%, 60%, 35%), seed {}, sizes {}; {} threads\n",
        args.scenes,
        LIGHT_LEVELS.len(),
        args.seed,
        sizes_name,
        rayon::current_num_threads()
    );
    print!("{}", markdown_table(&evaluation.reports));
    println!();
    print!("{}", markdown_table_by_light(&evaluation.reports));
    println!();
    print!("{}", markdown_table_by_size(&evaluation.reports));
    println!();
    for r in &evaluation.reports {
        if r.failures > 0 {
            println!("{}: {} images failed to analyse (scored as none found)", r.label, r.failures);
        }
    }
    println!(
        "generation {:.1} core-s, wall {:.1} s (analysis s = core-seconds inside analyze())",
        evaluation.generation.as_secs_f64(),
        evaluation.wall.as_secs_f64()
    );
    let errors = write_errors.into_inner().expect("no panics while holding the lock");
    if let Some(e) = errors.first() {
        eprintln!("eval: writing scenes failed: {e}");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
