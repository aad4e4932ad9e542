//! Scene families: seeded synthetic photos of five kinds of plant, each with exact ground truth
//! per branch, drawn with one toolkit (`draw.rs`) and grown with one model (`growth.rs`).
//!
//! - [`Family::Potted`]: a potted plant indoors (the kind [`scene`](crate::scene) draws), drawn
//!   more variously: a slightly curved stem, straight to gently bent side branches, leaves of four
//!   shapes that overlap, bark texture, walls, door frames, shelves.
//! - [`Family::OrchardSky`]: a bare orchard tree against the sky: dark twigs on a bright sky, a
//!   trunk (often white-painted low down) against darker grass, a horizon with a far treeline.
//! - [`Family::OrchardRow`]: a tree in an orchard row: blurred trees behind, support poles, a
//!   stake beside the trunk, wires across the whole photo.
//! - [`Family::Vine`]: a trellised vine or espalier: a trunk, long arms along wires, short upright
//!   shoots with leaves, against a brick wall, a plain wall or a field.
//! - [`Family::Shrub`]: a potted shrub: several curved stems from the soil, forking into up to
//!   three orders, drooping tips, leaves.
//!
//! Every scene is photographed at [`LIGHT_LEVELS`](crate::LIGHT_LEVELS) by a
//! camera of its own (`draw::Camera`: white balance, gradient, vignette, defocus, noise, JPEG).
//! Lengths are relative to the image height `H`; widths are given at 512 px height and scaled.
//!
//! # Ground truth
//! A true branch is what a person would trace as one (DESIGN.md §5.4): its centreline from where
//! it leaves its parent's outline (or the ground, or the pot's rim) to its tip; at a fork the
//! continuation that keeps direction and width is the same branch. Each carries its width along
//! the centreline, its order, its parent, and its **visible fraction**: the share of its
//! centreline inside the photo with bark on top (not a leaf, pot, pole). A branch is **scored**
//! (counted, and recalled) when its visible fraction is ≥ [`MIN_VISIBLE_FRACTION`] and its
//! centreline inside the photo is ≥ [`MIN_LENGTH_FRACTION`] of `H`; found length is precise near
//! any true centreline, scored or not.

pub(crate) mod draw;
pub(crate) mod growth;
mod orchard;
mod potted;
mod scenery;
mod vine;

use serde::{Deserialize, Serialize};

use crate::polyline::tolerance_px;
use crate::rng::SplitMix64;
use crate::scene::{Photo, V2};
use crate::score::{ImageScore, Summary, summarize};
use draw::{Camera, Canvas, Label};
use growth::Planned;
use plantbranch::pipeline::Options;
use plantbranch::pipeline::definitions::Point;

/// A branch is scored when at least this share of its centreline is visible.
pub const MIN_VISIBLE_FRACTION: f64 = 0.5;
/// A branch is scored when its centreline inside the photo is at least this share of `H`.
pub const MIN_LENGTH_FRACTION: f64 = 0.04;
/// The size the families are reported at (width × height).
pub const FAMILY_SIZE: (u32, u32) = (384, 512);

/// A kind of scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// A potted plant indoors.
    Potted,
    /// A bare orchard tree against the sky.
    OrchardSky,
    /// A tree in an orchard row with poles and wires.
    OrchardRow,
    /// A trellised vine or espalier.
    Vine,
    /// A potted shrub with curved, forking branches.
    Shrub,
}

impl Family {
    /// Every family, in table order.
    pub const ALL: [Family; 5] = [Family::Potted, Family::OrchardSky, Family::OrchardRow, Family::Vine, Family::Shrub];

    /// The name in tables and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Family::Potted => "potted",
            Family::OrchardSky => "orchard-sky",
            Family::OrchardRow => "orchard-row",
            Family::Vine => "vine",
            Family::Shrub => "shrub",
        }
    }

    /// The family called `name` ([`Family::as_str`]).
    pub fn parse(name: &str) -> Option<Family> {
        Family::ALL.into_iter().find(|f| f.as_str() == name)
    }

    fn stream(self) -> u64 {
        match self {
            Family::Potted => 101,
            Family::OrchardSky => 102,
            Family::OrchardRow => 103,
            Family::Vine => 104,
            Family::Shrub => 105,
        }
    }
}

/// What determines a family scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FamilySpec {
    /// Which family.
    pub family: Family,
    /// Position in its family's set, from 0.
    pub index: usize,
    /// The scene's own seed (from the set's seed, the family and `index`).
    pub seed: u64,
    /// Pixels.
    pub width: u32,
    /// Pixels.
    pub height: u32,
}

/// `count` scenes of `family` from the set seed `seed` at `size`; scene `i` depends only on the
/// seed, the family and `i` (a longer set starts with the shorter one).
pub fn family_specs(family: Family, count: usize, seed: u64, size: (u32, u32)) -> Vec<FamilySpec> {
    let family_seed = crate::rng::derive_seed(seed, family.stream());
    (0..count)
        .map(|index| FamilySpec {
            family,
            index,
            seed: crate::rng::derive_seed(family_seed, index as u64),
            width: size.0,
            height: size.1,
        })
        .collect()
}

/// The specs of every family in [`Family::ALL`], `count` each.
pub fn all_family_specs(count: usize, seed: u64, size: (u32, u32)) -> Vec<FamilySpec> {
    Family::ALL.into_iter().flat_map(|f| family_specs(f, count, seed, size)).collect()
}

/// One true branch (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilyBranch {
    /// Centreline from base to tip inside the photo, `[x, y]` pixels.
    pub polyline: Vec<[f64; 2]>,
    /// Width at each point of `polyline`, pixels.
    pub width_px: Vec<f64>,
    /// 0 = stem or trunk, 1 = grows from order 0, …
    pub order: u32,
    /// Index in [`FamilyTruth::branches`] of its parent.
    pub parent: Option<usize>,
    /// Share of the centreline inside the photo and not hidden, 0–1.
    pub visible_fraction: f64,
    /// Counted and recalled (see the module doc).
    pub scored: bool,
}

impl FamilyBranch {
    /// The centreline as points.
    pub fn points(&self) -> Vec<Point> {
        self.polyline.iter().map(|&[x, y]| Point::new(x, y)).collect()
    }
}

/// Everything known about a family scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilyTruth {
    /// What it was made from.
    pub spec: FamilySpec,
    /// The scored branches' count.
    pub count: usize,
    /// Every woody branch drawn, parents before children.
    pub branches: Vec<FamilyBranch>,
    /// The camera.
    pub noise_sigma: f64,
    /// JPEG quality.
    pub jpeg_quality: u8,
    /// Defocus, pixels.
    pub blur_sigma_px: f64,
}

impl FamilyTruth {
    /// The centrelines of the scored branches.
    pub fn scored_polylines(&self) -> Vec<Vec<Point>> {
        self.branches.iter().filter(|b| b.scored).map(FamilyBranch::points).collect()
    }

    /// The orders of the scored branches, in [`FamilyTruth::scored_polylines`]'s order.
    pub fn scored_orders(&self) -> Vec<u32> {
        self.branches.iter().filter(|b| b.scored).map(|b| b.order).collect()
    }

    /// The centrelines of every woody branch.
    pub fn woody_polylines(&self) -> Vec<Vec<Point>> {
        self.branches.iter().map(FamilyBranch::points).collect()
    }
}

/// What a family's drawing hands back: the canvas with everything drawn (branch `k` labelled
/// `Label::Branch(k)`), the branches as planned, and the camera.
pub(crate) struct Drawn {
    pub canvas: Canvas,
    pub plants: Vec<Planned>,
    pub camera: Camera,
}

/// A family scene, drawn, ready to photograph.
#[derive(Debug, Clone)]
pub struct FamilyScene {
    /// Ground truth.
    pub truth: FamilyTruth,
    canvas: Canvas,
    camera: Camera,
}

impl FamilyScene {
    /// Draws the scene `spec`.
    pub fn generate(spec: &FamilySpec) -> FamilyScene {
        let mut r = SplitMix64::stream(spec.seed, 1);
        let (w, h) = (spec.width as usize, spec.height as usize);
        let drawn = match spec.family {
            Family::Potted => potted::draw_potted(&mut r, w, h),
            Family::Shrub => potted::draw_shrub(&mut r, w, h),
            Family::OrchardSky => orchard::draw_sky(&mut r, w, h),
            Family::OrchardRow => orchard::draw_row(&mut r, w, h),
            Family::Vine => vine::draw_vine(&mut r, w, h),
        };
        let branches = true_branches(&drawn.plants, &drawn.canvas);
        let c = &drawn.camera;
        let truth = FamilyTruth {
            spec: *spec,
            count: branches.iter().filter(|b| b.scored).count(),
            branches,
            noise_sigma: c.noise_sigma,
            jpeg_quality: c.jpeg_quality,
            blur_sigma_px: c.blur_sigma_px,
        };
        FamilyScene { truth, canvas: drawn.canvas, camera: drawn.camera }
    }

    /// Photographs the scene at each light level in `lights`.
    pub fn photographs(&self, lights: &[f64]) -> Vec<Photo> {
        lights.iter().map(|&light| self.camera.photograph(&self.canvas, light, self.truth.spec.seed)).collect()
    }
}

/// Whether the centreline point `p` shows bark: the nearest pixel is a branch's, or it is
/// background beside a branch's pixel (a twig under a pixel wide).
fn shows_bark(canvas: &Canvas, p: V2) -> bool {
    match canvas.label_at(p.x, p.y) {
        Label::Branch(_) => true,
        Label::Occluder => false,
        Label::Background => (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
            .any(|(dx, dy)| matches!(canvas.label_at(p.x + f64::from(dx), p.y + f64::from(dy)), Label::Branch(_))),
    }
}

/// The ground truth of the planned branches, read against the drawn canvas.
fn true_branches(plants: &[Planned], canvas: &Canvas) -> Vec<FamilyBranch> {
    let (w, h) = (canvas.width as f64, canvas.height as f64);
    let inside = |p: V2| p.x >= 0.0 && p.y >= 0.0 && p.x <= w - 1.0 && p.y <= h - 1.0;
    plants
        .iter()
        .map(|plant| {
            // Start where the branch leaves its parent's outline.
            let base = plant.points[0];
            let start = plant.points.iter().position(|p| p.sub(base).len() >= plant.hidden_base_px).unwrap_or(0);
            let (points, widths) = (&plant.points[start..], &plant.widths[start..]);
            let (mut total, mut visible) = (0.0, 0.0);
            for pair in points.windows(2) {
                let len = pair[1].sub(pair[0]).len();
                let n = len.ceil().max(1.0) as usize;
                for k in 0..n {
                    let p = pair[0].add(pair[1].sub(pair[0]).scale((k as f64 + 0.5) / n as f64));
                    total += len / n as f64;
                    if inside(p) && shows_bark(canvas, p) {
                        visible += len / n as f64;
                    }
                }
            }
            // The first run of points inside the photo.
            let first = points.iter().position(|&p| inside(p)).unwrap_or(points.len());
            let run = points[first..].iter().take_while(|&&p| inside(p)).count();
            let kept: Vec<[f64; 2]> = points[first..first + run].iter().map(|p| [p.x, p.y]).collect();
            let kept_widths = widths[first..first + run].to_vec();
            let length: f64 = kept.windows(2).map(|q| (q[1][0] - q[0][0]).hypot(q[1][1] - q[0][1])).sum();
            let visible_fraction = if total > 0.0 { visible / total } else { 0.0 };
            FamilyBranch {
                scored: kept.len() >= 2
                    && visible_fraction >= MIN_VISIBLE_FRACTION
                    && length >= MIN_LENGTH_FRACTION * h,
                polyline: kept,
                width_px: kept_widths,
                order: plant.order,
                parent: plant.parent,
                visible_fraction,
            }
        })
        .collect()
}

/// The scores of every image of a family run: per spec, per options, per light.
#[derive(Debug, Clone)]
pub struct FamilyResults {
    /// The family of each spec, in the order given.
    pub families: Vec<Family>,
    /// `scores[spec][options][light]`.
    pub scores: Vec<Vec<Vec<ImageScore>>>,
    /// Images an analysis failed on (scored as nothing found), per options.
    pub failures: Vec<usize>,
}

impl FamilyResults {
    /// The summary of options `o` over the images of `family` (all families if `None`).
    pub fn summary(&self, o: usize, family: Option<Family>) -> Summary {
        let scores: Vec<ImageScore> = self
            .families
            .iter()
            .zip(&self.scores)
            .filter(|(f, _)| family.is_none_or(|want| **f == want))
            .flat_map(|(_, per_options)| per_options[o].iter().copied())
            .collect();
        summarize(&scores)
    }

    /// Options `b` minus options `a` on the images of `family` (all if `None`), each figure of
    /// [`PAIRED_FIGURES`] with its 95 % paired bootstrap interval over scenes: `resamples` times,
    /// as many scenes as there are drawn with replacement (all light levels of a scene together,
    /// the same scenes for both options), both summarised, the difference taken; the interval is
    /// the 2.5th to 97.5th percentile of those differences. An interval that holds 0 is a
    /// difference these scenes cannot tell from chance (Efron & Tibshirani, *An Introduction to
    /// the Bootstrap*, 1993, ch. 13, the percentile interval). Deterministic in `seed`.
    pub fn paired_difference(
        &self,
        a: usize,
        b: usize,
        family: Option<Family>,
        resamples: usize,
        seed: u64,
    ) -> Vec<PairedDifference> {
        let scenes: Vec<usize> =
            (0..self.families.len()).filter(|&k| family.is_none_or(|want| self.families[k] == want)).collect();
        let figures = |drawn: &mut dyn Iterator<Item = usize>| -> Vec<f64> {
            let (mut of_a, mut of_b) = (Vec::new(), Vec::new());
            for k in drawn {
                of_a.extend_from_slice(&self.scores[k][a]);
                of_b.extend_from_slice(&self.scores[k][b]);
            }
            let (sa, sb) = (summarize(&of_a), summarize(&of_b));
            PAIRED_FIGURES.iter().map(|(_, f)| f(&sb) - f(&sa)).collect()
        };
        let observed = figures(&mut scenes.iter().copied());
        let mut rng = SplitMix64::new(seed);
        let mut drawn: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); PAIRED_FIGURES.len()];
        if !scenes.is_empty() {
            for _ in 0..resamples {
                let picks: Vec<usize> =
                    (0..scenes.len()).map(|_| scenes[rng.below(scenes.len() as u64) as usize]).collect();
                for (d, v) in drawn.iter_mut().zip(figures(&mut picks.into_iter())) {
                    d.push(v);
                }
            }
        }
        let percentile = |sorted: &[f64], q: f64| -> f64 {
            if sorted.is_empty() {
                return 0.0;
            }
            sorted[((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)]
        };
        PAIRED_FIGURES
            .iter()
            .zip(observed)
            .zip(drawn)
            .map(|(((name, _), delta), mut d)| {
                d.sort_by(f64::total_cmp);
                PairedDifference { figure: name, delta, low: percentile(&d, 0.025), high: percentile(&d, 0.975) }
            })
            .collect()
    }
}

/// One figure of [`FamilyResults::paired_difference`]: the difference and its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairedDifference {
    /// The figure's name, as in [`FAMILY_TABLE_HEADER`].
    pub figure: &'static str,
    /// The difference on the scenes as drawn.
    pub delta: f64,
    /// The interval's lower end.
    pub low: f64,
    /// The interval's upper end.
    pub high: f64,
}

impl PairedDifference {
    /// Whether the interval excludes 0: a difference these scenes can tell from chance.
    pub fn is_clear(&self) -> bool {
        self.low > 0.0 || self.high < 0.0
    }
}

/// A figure's name and how it is read off a [`Summary`].
pub type Figure = (&'static str, fn(&Summary) -> f64);

/// The figures [`FamilyResults::paired_difference`] compares.
pub const PAIRED_FIGURES: [Figure; 6] = [
    ("length recall", |s| s.length_recall),
    ("length precision", |s| s.length_precision),
    ("branch recall", |s| s.branch_recall),
    ("branch precision", |s| s.branch_precision),
    ("exact count", |s| s.exact_count_rate),
    ("mean abs count error", |s| s.mean_abs_count_error),
];

/// Resamples of [`FamilyResults::paired_difference`] the `families` tool draws.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// The header of [`markdown_paired_row`]'s table.
pub fn paired_table_header() -> String {
    let names: Vec<&str> = PAIRED_FIGURES.iter().map(|(n, _)| *n).collect();
    format!("| family | options | Δ {} |\n|---|---|{}\n", names.join(" | Δ "), "---:|".repeat(names.len()))
}

/// One row of the paired-difference table: each figure as `Δ [low, high]`, in bold when the
/// interval excludes 0.
pub fn markdown_paired_row(family: &str, label: &str, differences: &[PairedDifference]) -> String {
    let cells: Vec<String> = differences
        .iter()
        .map(|d| {
            let cell = format!("{:+.3} [{:+.3}, {:+.3}]", d.delta, d.low, d.high);
            if d.is_clear() { format!("**{cell}**") } else { cell }
        })
        .collect();
    format!("| {family} | {label} | {} |\n", cells.join(" | "))
}

/// Photographs every scene of `specs` at `lights`, analyses each photo with each of `options` and
/// scores its found polylines against the truth (scenes in parallel, results in order).
pub fn evaluate_families(specs: &[FamilySpec], options: &[Options], lights: &[f64]) -> FamilyResults {
    use rayon::prelude::*;
    let per_spec: Vec<Vec<Vec<(ImageScore, bool)>>> = specs
        .par_iter()
        .enumerate()
        .map(|(position, spec)| {
            let scene = FamilyScene::generate(spec);
            let photos = scene.photographs(lights);
            let (scored, woody) = (scene.truth.scored_polylines(), scene.truth.woody_polylines());
            let scored_orders = scene.truth.scored_orders();
            let tolerance = tolerance_px(spec.width, spec.height);
            options
                .iter()
                .map(|o| {
                    photos
                        .iter()
                        .map(|photo| {
                            let (found, _) = crate::found_branches(&photo.image, o);
                            let failed = found.is_err();
                            let (found, found_orders): (Vec<Vec<Point>>, Vec<Option<u32>>) =
                                found.unwrap_or_default().into_iter().unzip();
                            let orders = Some((&found_orders[..], &scored_orders[..]));
                            let score = ImageScore::from_polylines(
                                position,
                                photo.light,
                                &found,
                                &scored,
                                &woody,
                                tolerance,
                                orders,
                            );
                            (score, failed)
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let failures =
        (0..options.len()).map(|o| per_spec.iter().flat_map(|s| &s[o]).filter(|(_, failed)| *failed).count()).collect();
    FamilyResults {
        families: specs.iter().map(|s| s.family).collect(),
        scores: per_spec
            .into_iter()
            .map(|s| s.into_iter().map(|l| l.into_iter().map(|(x, _)| x).collect()).collect())
            .collect(),
        failures,
    }
}

/// The header of [`markdown_family_row`]'s table.
pub const FAMILY_TABLE_HEADER: &str = "| family | options | images | length recall | length precision | branch recall \
     | branch precision | exact count | % detection | mean abs count error | illumination stability | found / true \
     | unmatched true: missed / split / joined | order agreement |\n\
     |---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";

/// One row of the family table.
pub fn markdown_family_row(family: &str, label: &str, s: &Summary) -> String {
    let stability = s.illumination_stability.map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}"));
    format!(
        "| {family} | {label} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {:.2} | {stability} | {} / {} \
         | {} / {} / {} | {:.3} |\n",
        s.images,
        s.length_recall,
        s.length_precision,
        s.branch_recall,
        s.branch_precision,
        s.exact_count_rate,
        s.mean_detection_pct,
        s.mean_abs_count_error,
        s.found_total,
        s.true_total,
        s.branches_unmatched[0],
        s.branches_unmatched[1],
        s.branches_unmatched[2],
        s.order_agreement,
    )
}

/// The header of [`markdown_gap_row`]'s table.
pub const GAP_TABLE_HEADER: &str = "| family | options | Δ length recall | Δ length precision | Δ branch recall \
     | Δ branch precision | Δ exact count | Δ % detection |\n|---|---|---:|---:|---:|---:|---:|---:|\n";

/// One row of the tuning − reporting gap table.
pub fn markdown_gap_row(family: &str, label: &str, tuning: &Summary, reporting: &Summary) -> String {
    format!(
        "| {family} | {label} | {:+.3} | {:+.3} | {:+.3} | {:+.3} | {:+.3} | {:+.1} |\n",
        tuning.length_recall - reporting.length_recall,
        tuning.length_precision - reporting.length_precision,
        tuning.branch_recall - reporting.branch_recall,
        tuning.branch_precision - reporting.branch_precision,
        tuning.exact_count_rate - reporting.exact_count_rate,
        tuning.mean_detection_pct - reporting.mean_detection_pct,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use draw::{Leaf, LeafShape};

    fn straight(from: V2, to: V2, width: f64, parent: Option<usize>, hidden_base_px: f64) -> Planned {
        let n = 40;
        let points: Vec<V2> = (0..=n).map(|k| from.add(to.sub(from).scale(k as f64 / n as f64))).collect();
        Planned {
            widths: vec![width; points.len()],
            colours: vec![[0.1; 3]; points.len()],
            points,
            order: u32::from(parent.is_some()),
            parent,
            hidden_base_px,
        }
    }

    /// Scene `k`'s image at full light: 100 px of true centreline, `recalled` of it found.
    fn image(scene: usize, recalled: f64) -> ImageScore {
        ImageScore {
            scene,
            light: 1.0,
            true_count: 4,
            found_count: 4,
            true_length_px: 100.0,
            found_length_px: 100.0,
            recalled_length_px: recalled,
            precise_length_px: 90.0,
            branches_matched: 3,
            ..ImageScore::default()
        }
    }

    #[test]
    fn a_paired_bootstrap_tells_a_gain_on_every_scene_from_none() {
        // Options 0 and 1 alike; option 2 recalls 5–8 px more on every scene, whose own recall
        // varies far more (40–85 px) than the gain: paired, the gain is clear.
        let base = [40.0, 85.0, 60.0, 70.0, 50.0, 75.0];
        let gain = [5.0, 8.0, 6.0, 7.0, 5.0, 6.0];
        let results = FamilyResults {
            families: vec![Family::Potted; base.len()],
            scores: (0..base.len())
                .map(|k| vec![vec![image(k, base[k])], vec![image(k, base[k])], vec![image(k, base[k] + gain[k])]])
                .collect(),
            failures: vec![0; 3],
        };
        let same = results.paired_difference(0, 1, None, 500, 7);
        assert_eq!(same.len(), PAIRED_FIGURES.len());
        assert!(same.iter().all(|d| d.delta == 0.0 && d.low == 0.0 && d.high == 0.0 && !d.is_clear()), "{same:?}");
        let better = results.paired_difference(0, 2, Some(Family::Potted), 500, 7);
        let recall = better.iter().find(|d| d.figure == "length recall").expect("a figure");
        assert!((recall.delta - 37.0 / 600.0).abs() < 1e-12, "{recall:?}");
        assert!(
            recall.is_clear() && recall.low >= 0.05 && recall.high <= 0.08 && recall.low <= recall.delta,
            "{recall:?}"
        );
        assert!(better.iter().filter(|d| d.figure != "length recall").all(|d| d.delta == 0.0 && !d.is_clear()));
        assert_eq!(better, results.paired_difference(0, 2, None, 500, 7), "deterministic; one family is all");
        assert!(results.paired_difference(0, 2, Some(Family::Vine), 500, 7).iter().all(|d| d.delta == 0.0));
        let row = markdown_paired_row("potted", "x", &better);
        assert!(row.starts_with("| potted | x | **+0.062 [+0.05"), "{row}");
        assert_eq!(paired_table_header().lines().nth(1).map(|l| l.matches("---:").count()), Some(PAIRED_FIGURES.len()));
    }

    #[test]
    fn the_truth_reads_what_is_visible_and_starts_outside_the_parent() {
        let mut canvas = Canvas::new(200, 200, [0.8; 3]);
        let plants = vec![
            straight(V2::new(100.0, 190.0), V2::new(100.0, 20.0), 8.0, None, 0.0),
            // A side branch from the stem's centreline, leaving its outline 4 px out.
            straight(V2::new(100.0, 120.0), V2::new(180.0, 120.0), 4.0, Some(0), 4.0),
            // Half outside the photo.
            straight(V2::new(100.0, 60.0), V2::new(300.0, 60.0), 4.0, Some(0), 4.0),
        ];
        scenery::draw_plants(&mut canvas, &plants, 0.0, 1);
        // A leaf over the side branch from x = 140 to x = 180.
        canvas.draw_leaf(&Leaf {
            base: V2::new(140.0, 120.0),
            dir: V2::new(1.0, 0.0),
            length: 45.0,
            width: 30.0,
            shape: LeafShape::Round,
            colour: [0.1, 0.4, 0.1],
            midrib: 1.0,
            seed: 3,
        });
        let truth = true_branches(&plants, &canvas);
        assert!((truth[0].visible_fraction - 1.0).abs() < 0.02, "{}", truth[0].visible_fraction);
        assert!(truth[0].scored);
        assert!(truth[1].polyline[0][0] >= 104.0 - 1e-9, "starts at the stem's outline: {:?}", truth[1].polyline[0]);
        // 36 of 76 px visible (x = 104…140), the rest under the leaf.
        assert!((truth[1].visible_fraction - 36.0 / 76.0).abs() < 0.05, "{}", truth[1].visible_fraction);
        assert!(!truth[1].scored, "under half visible");
        // Inside the photo up to x = 199: 95 of 196 px.
        assert!((truth[2].visible_fraction - 95.0 / 196.0).abs() < 0.03, "{}", truth[2].visible_fraction);
        assert!(truth[2].polyline.iter().all(|p| p[0] <= 199.0));
        assert_eq!((truth[1].order, truth[1].parent), (1, Some(0)));
    }
}
