//! Lists, per harness photo, what a preset found and missed: the tool for reading the harness's
//! failures one by one (README, accuracy section).
//!
//! `cargo run --release -p plantbranch-eval --bin diagnose -- [--scenes 20] [--seed 1] [--base default] \
//!   [--set "k=v;k=v"] [--only-wrong] [--overlays DIR]` — one block per photo: the true and found
//! counts, every unmatched found segment (with the nearest non-plant edge) and every missed true
//! branch. `--overlays DIR` writes each listed photo (JPEG) and
//! an overlay PNG with truth (white), matched found (blue) and unmatched found (red).
//! A missed branch that the same preset finds with the plant-tree filter off (`attach_px=0`) is
//! marked `tree:` with the gap from its nearer end to the nearest kept branch, in analysis pixels
//! (the unit of `attach_px`), and whether its tip hangs below its base.

use std::path::PathBuf;

use clap::Parser;
use image::Rgb;
use imageproc::drawing::draw_line_segment_mut;
use plantbranch::params::{RawValue, options_from_pairs};
use plantbranch::pipeline::branches::Branch;
use plantbranch::pipeline::definitions::{Point, direction_deg};
use plantbranch::pipeline::{OverlayMode, analyze};
use plantbranch_eval::LIGHT_LEVELS;
use plantbranch_eval::scene::{NonPlantEdge, Scene, SizeSet, scene_specs};
use plantbranch_eval::score::{Segment, TOLERANCE, angle_difference_deg, match_segments};

#[derive(Debug, Parser)]
struct Args {
    /// Number of scenes.
    #[arg(long, default_value_t = 20)]
    scenes: usize,
    /// Seed of the scene set.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The preset.
    #[arg(long, default_value = "default")]
    base: String,
    /// Overrides, `KEY=VALUE;KEY=VALUE`.
    #[arg(long, default_value = "")]
    set: String,
    /// List only photos whose count is wrong.
    #[arg(long)]
    only_wrong: bool,
    /// Write overlays of the listed photos here.
    #[arg(long)]
    overlays: Option<PathBuf>,
}

fn nearest_edge(s: &Segment, edges: &[NonPlantEdge]) -> String {
    let mid = Point::new((s.start.x + s.end.x) / 2.0, (s.start.y + s.end.y) / 2.0);
    let angle = direction_deg(s.start, s.end);
    edges
        .iter()
        .map(|e| {
            let da = angle_difference_deg(angle, direction_deg(e.start, e.end));
            (mid.distance_to_segment(e.start, e.end), da, e.kind)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(d, da, k)| format!("{k:?} at {d:.0} px, Δθ {da:.0}°"))
        .unwrap_or_else(|| "-".into())
}

/// Why the plant-tree filter dropped `b`: the gap from its nearer end to the nearest kept branch
/// (times `scale`, into analysis pixels) and whether its tip hangs below its base.
fn tree_gap(b: &Branch, kept: &[Branch], scale: f64) -> String {
    let gap = |p: Point| kept.iter().map(|k| p.distance_to_segment(k.start, k.end)).fold(f64::INFINITY, f64::min);
    let (gs, ge) = (gap(b.start), gap(b.end));
    let (base, tip, g) = if gs <= ge { (b.start, b.end, gs) } else { (b.end, b.start, ge) };
    let droop = (tip.y - base.y) / b.length_px().max(1e-9);
    format!("   tree: base {:.0} px from the plant, droop {droop:.2}, len {:.0} px", g * scale, b.length_px() * scale)
}

fn main() -> Result<(), String> {
    let args = Args::parse();
    let mut pairs = vec![("preset", RawValue::Text(&args.base))];
    for item in args.set.split(';').filter(|s| !s.trim().is_empty()) {
        let (k, v) = item.split_once('=').ok_or_else(|| format!("`{item}` is not KEY=VALUE"))?;
        pairs.push((k.trim(), RawValue::Text(v)));
    }
    let mut options = options_from_pairs(pairs).map_err(|e| e.to_string())?;
    options.overlay_mode = OverlayMode::None;
    let mut tree_off = options.clone();
    tree_off.tree.attach_px = 0.0;
    if let Some(dir) = &args.overlays {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    }
    let (mut wrong, mut total) = (0, 0);
    for spec in scene_specs(args.scenes, args.seed, SizeSet::Small) {
        let scene = Scene::generate(&spec);
        let truth = &scene.truth;
        for photo in scene.photographs(&LIGHT_LEVELS) {
            let analysis = analyze(&photo.image, &options).map_err(|e| e.to_string())?;
            let found: Vec<Segment> = analysis.branches.iter().map(Segment::from).collect();
            let pairs = match_segments(&found, &truth.branches, &TOLERANCE);
            total += 1;
            let ok = found.len() == truth.count;
            if !ok {
                wrong += 1;
            }
            if ok && args.only_wrong {
                continue;
            }
            println!(
                "scene {:>3} light {:.2} {}×{}: true {} found {} matched {}{}",
                spec.index,
                photo.light,
                truth.width,
                truth.height,
                truth.count,
                found.len(),
                pairs.len(),
                if ok { "" } else { "   <-- wrong" }
            );
            for (i, f) in found.iter().enumerate().filter(|(i, _)| !pairs.iter().any(|p| p.0 == *i)) {
                let b = &analysis.branches[i];
                println!(
                    "   extra  θ {:>6.1}° len {:>5.0} votes {:>4} ({:.0},{:.0})–({:.0},{:.0})  nearest: {}",
                    b.angle_deg(),
                    b.length_px(),
                    b.votes,
                    f.start.x,
                    f.start.y,
                    f.end.x,
                    f.end.y,
                    nearest_edge(f, &truth.non_plant_edges)
                );
            }
            let missed: Vec<usize> = (0..truth.branches.len()).filter(|j| !pairs.iter().any(|p| p.1 == *j)).collect();
            let untreed = if missed.is_empty() || options.tree.attach_px <= 0.0 {
                None
            } else {
                let all = analyze(&photo.image, &tree_off).map_err(|e| e.to_string())?;
                let segments: Vec<Segment> = all.branches.iter().map(Segment::from).collect();
                let pairs = match_segments(&segments, &truth.branches, &TOLERANCE);
                Some((all, pairs))
            };
            for j in missed {
                let t = &truth.branches[j];
                let why = untreed
                    .as_ref()
                    .and_then(|(all, pairs)| pairs.iter().find(|p| p.1 == j).map(|p| &all.branches[p.0]))
                    .map(|b| {
                        tree_gap(b, &analysis.branches, f64::from(analysis.analysed_width) / f64::from(truth.width))
                    })
                    .unwrap_or_default();
                println!(
                    "   missed {:?} θ {:>6.1}° len {:>5.0} width {:.1} ({:.0},{:.0})–({:.0},{:.0}){why}",
                    t.kind,
                    t.angle_deg(),
                    t.length_px(),
                    t.width_px,
                    t.start.x,
                    t.start.y,
                    t.end.x,
                    t.end.y
                );
            }
            if let Some(dir) = &args.overlays {
                let mut canvas = photo.image.clone();
                let f32p = |p: Point| (p.x as f32, p.y as f32);
                for t in &truth.branches {
                    draw_line_segment_mut(&mut canvas, f32p(t.start), f32p(t.end), Rgb([255, 255, 255]));
                }
                for (i, f) in found.iter().enumerate() {
                    let colour = if pairs.iter().any(|p| p.0 == i) { Rgb([0, 90, 255]) } else { Rgb([255, 0, 0]) };
                    draw_line_segment_mut(&mut canvas, f32p(f.start), f32p(f.end), colour);
                }
                let name = format!("scene{:03}_light{:03}.png", spec.index, (photo.light * 100.0).round());
                canvas.save(dir.join(&name)).map_err(|e| e.to_string())?;
                std::fs::write(dir.join(name.replace(".png", ".jpg")), &photo.jpeg).map_err(|e| e.to_string())?;
            }
        }
    }
    println!("{wrong} of {total} photos have a wrong count");
    Ok(())
}
