//! `plantbranch analyze`: one photo from disk, the analysis JSON on stdout (DESIGN.md §3).

use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;

use crate::npy::write_npy;
use crate::params::{self, RawValue};
use crate::pipeline::decode::{DecodeLimits, decode_image};
use crate::pipeline::overlay::draw_segments;
use crate::pipeline::{Control, OverlayMode, StageCapture, Stages, analyze_with};
use crate::report::{build_report, encode_png};

/// Arguments of `plantbranch analyze`.
#[derive(Debug, Clone, Args)]
pub struct AnalyzeArgs {
    /// The photo (JPEG, PNG, WebP, TIFF or BMP).
    pub image: PathBuf,
    /// Base parameter set: `paper` (the published method) or `default` (ours).
    #[arg(long, value_name = "paper|default")]
    pub preset: Option<String>,
    /// Override one parameter, e.g. `--set sigmas=1,2,4 --set min_area_px=80` (keys as in the API).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Write the overlay PNG here.
    #[arg(long, value_name = "OUT.png")]
    pub overlay: Option<PathBuf>,
    /// Write every stage into this directory: gray.npy, vesselness.npy, mask.png, filtered.png,
    /// accumulator.npy, lines.png, overlay.png.
    #[arg(long, value_name = "DIR")]
    pub dump: Option<PathBuf>,
    /// Most pixels an image may have.
    #[arg(long, default_value_t = 40_000_000, env = "PLANTBRANCH_MAX_PIXELS")]
    pub max_pixels: u64,
}

/// Runs `analyze`; the error is the one-line message for stderr.
pub fn run_analyze(args: &AnalyzeArgs) -> Result<(), String> {
    let started = Instant::now();
    let mut pairs: Vec<(&str, RawValue)> = Vec::new();
    if let Some(p) = &args.preset {
        pairs.push(("preset", RawValue::Text(p)));
    }
    for item in &args.set {
        let (k, v) = item.split_once('=').ok_or_else(|| format!("--set expects KEY=VALUE, got `{item}`"))?;
        pairs.push((k.trim(), RawValue::Text(v)));
    }
    let mut options = params::options_from_pairs(pairs).map_err(|e| e.to_string())?;
    let wants_overlay = args.overlay.is_some() || args.dump.is_some();
    if wants_overlay {
        options.overlay_mode = OverlayMode::Inline;
    }
    let bytes = fs::read(&args.image).map_err(|e| format!("cannot read {}: {e}", args.image.display()))?;
    let t = Instant::now();
    let decoded = decode_image(&bytes, &DecodeLimits { max_pixels: args.max_pixels })
        .map_err(|e| format!("{}: {e}", args.image.display()))?;
    let decode_time = t.elapsed();
    let capture = if args.dump.is_some() { StageCapture::Keep } else { StageCapture::Discard };
    let analysis = analyze_with(&decoded.rgb, &options, &Control { cancel: None, capture })
        .map_err(|e| format!("{}: {e}", args.image.display()))?;
    let overlay_png = analysis.overlay.as_ref().filter(|_| wants_overlay).map(encode_png);
    if let (Some(path), Some(png)) = (&args.overlay, &overlay_png) {
        fs::write(path, png).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    if let (Some(dir), Some(stages)) = (&args.dump, &analysis.stages) {
        write_dump(dir, stages, overlay_png.as_deref().unwrap_or_default())
            .map_err(|e| format!("cannot write the stage dump into {}: {e}", dir.display()))?;
    }
    let report = build_report(&analysis, &options, decode_time, decoded.orientation, None, started.elapsed());
    let json = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    println!("{json}");
    Ok(())
}

/// Writes the stage files of DESIGN.md §3 into `dir` (created if missing).
pub fn write_dump(dir: &Path, stages: &Stages, overlay_png: &[u8]) -> std::io::Result<()> {
    fs::create_dir_all(dir)?;
    let npy = |name: &str| fs::File::create(dir.join(name)).map(BufWriter::new);
    let (w, h) = (stages.gray.width() as usize, stages.gray.height() as usize);
    write_npy(npy("gray.npy")?, &[h, w], stages.gray.as_raw())?;
    write_npy(npy("vesselness.npy")?, &[h, w], stages.vesselness.as_raw())?;
    let acc = &stages.accumulator;
    write_npy(npy("accumulator.npy")?, &[acc.n_rho, acc.n_theta], &acc.votes)?;
    let png_err = |e: image::ImageError| std::io::Error::other(e.to_string());
    stages.mask.save(dir.join("mask.png")).map_err(png_err)?;
    stages.filtered.save(dir.join("filtered.png")).map_err(png_err)?;
    draw_segments(&stages.filtered, &stages.segments).save(dir.join("lines.png")).map_err(png_err)?;
    fs::write(dir.join("overlay.png"), overlay_png)
}
