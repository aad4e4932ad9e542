//! The numeric core: the branch pipeline, one module per stage, and the two presets.
//!
//! Stages, in order (Amean et al., ACRA 2013, Figure 2): [`gray`] → [`vesselness`] → [`threshold`]
//! → [`components`] (size filter) → [`hough`] (transform, then peaks and segments, or
//! [`progressive`] search) → [`branches`] → [`colour`] and [`tree`] (evidence a line is a branch of
//! the plant) → [`overlay`]. With [`Model::Skeleton`] the [`skeleton`] model replaces the Hough,
//! branch and evidence stages: centrelines traced into curved branches with a hierarchy.
//! [`analyze`] runs them all; each stage is also usable alone. This module
//! depends on std, `image`, `imageproc` (drawing), `rayon`, `pulp` and `thiserror` — nothing of
//! HTTP or JSON.

pub mod branches;
pub mod colour;
pub mod components;
pub mod decode;
pub mod definitions;
pub mod error;
pub mod gray;
pub mod hough;
pub mod overlay;
pub mod progressive;
pub mod resize;
pub mod skeleton;
pub mod threshold;
pub mod tree;
pub mod vesselness;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use image::RgbImage;

use branches::{Branch, BranchOptions};
use colour::ColourOptions;
use components::SizeFilterOptions;
use decode::DecodedImage;
use definitions::{Connectivity, GrayF32, Mask, Point, RidgePolarity};
pub use error::PipelineError;
use hough::{Accumulator, HoughOptions, HoughSegment, PeakOptions, SegmentOptions};
use overlay::OverlayOptions;
use progressive::ProgressiveOptions;
use skeleton::background::BackgroundOptions;
use skeleton::centreline::CentrelineOptions;
use skeleton::evidence::EvidenceOptions;
use skeleton::graph::{GraphOptions, SkeletonGraph};
use skeleton::hierarchy::HierarchyOptions;
use skeleton::{SkeletonOptions, StructureCounts};
use threshold::ThresholdMethod;
use tree::TreeOptions;
use vesselness::{FrangiOptions, KernelStyle, StructureConstant};

/// The base parameter set; every parameter can be overridden on top of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// The published method with MATLAB semantics (DESIGN.md §5.1).
    Paper,
    /// Our own, tuned by measurement (DESIGN.md §5.3).
    Default,
}

impl Preset {
    /// The parameter spelling: `paper` or `default`.
    pub fn as_str(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Default => "default",
        }
    }
}

/// How branches are found in the vesselness (DESIGN.md §3a `model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// Straight Hough segments grouped into branches (the paper's; §5.1, §5.3).
    Lines,
    /// Centrelines traced into curved branches with order and parent ([`skeleton`]; §5.4).
    Skeleton,
}

impl Model {
    /// The parameter spelling: `lines` or `skeleton`.
    pub fn as_str(self) -> &'static str {
        match self {
            Model::Lines => "lines",
            Model::Skeleton => "skeleton",
        }
    }
}

/// Whether an overlay image is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverlayMode {
    /// Draw it (the JSON carries it as `overlay_png`).
    Inline,
    /// Skip it.
    None,
}

/// How lines are picked from the Hough accumulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineSearch {
    /// MATLAB `houghpeaks` then `houghlines` (the paper): [`Options::peaks`].
    Peaks,
    /// The strongest line, its pixels erased, again ([`progressive`]): [`Options::progressive`].
    Progressive,
}

impl LineSearch {
    /// The parameter spelling: `peaks` or `progressive`.
    pub fn as_str(self) -> &'static str {
        match self {
            LineSearch::Peaks => "peaks",
            LineSearch::Progressive => "progressive",
        }
    }
}

/// Every tunable of the pipeline. Build one with [`Options::preset`], override fields, then
/// [`Options::validate`] (done by [`analyze`] too).
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The preset the other values started from.
    pub preset: Preset,
    /// Straight lines or traced skeleton branches.
    pub model: Model,
    /// Vesselness filter.
    pub frangi: FrangiOptions,
    /// Binarisation of the vesselness.
    pub threshold: ThresholdMethod,
    /// Size filter.
    pub size_filter: SizeFilterOptions,
    /// Hough transform resolution.
    pub hough: HoughOptions,
    /// How lines are picked from the accumulator.
    pub line_search: LineSearch,
    /// Hough peak picking ([`LineSearch::Peaks`]).
    pub peaks: PeakOptions,
    /// Progressive line search ([`LineSearch::Progressive`]); its `max_lines` is set from
    /// `peaks.num_peaks` (one key, `num_peaks`, bounds the lines of either search).
    pub progressive: ProgressiveOptions,
    /// Hough segment extraction.
    pub segments: SegmentOptions,
    /// Grouping into branches.
    pub branches: BranchOptions,
    /// Colour evidence a branch needs.
    pub colour: ColourOptions,
    /// Plant structure: branches must grow from the stem's tree.
    pub tree: TreeOptions,
    /// The skeleton model's tunables ([`Model::Skeleton`]).
    pub skeleton: SkeletonOptions,
    /// Analyse a copy whose longest side is at most this many pixels; 0 = never downscale.
    pub max_side_px: u32,
    /// Whether to draw the overlay.
    pub overlay_mode: OverlayMode,
    /// Overlay size.
    pub overlay: OverlayOptions,
}

/// The skeleton model's values, in pixels of a copy whose longest side is [`ANALYSIS_SIDE_PX`]
/// (README, accuracy section: chosen on the real roots' `train/` split and the fixtures); an
/// analysed copy of another size gets them in proportion ([`SkeletonOptions::scaled`]).
pub const SKELETON_OPTIONS: SkeletonOptions = SkeletonOptions {
    background: BackgroundOptions { gain: 1.0, radius_px: 24.0, share: [0.6, 0.9] },
    centreline: CentrelineOptions { low_ratio: 0.5, min_hole_px: 30.0, max_hole_px: 0.0 },
    graph: GraphOptions { spur_widths: 3.0, spur_min_px: 6.0, bridge_px: 12.0, bridge_angle_deg: 35.0 },
    hierarchy: HierarchyOptions {
        max_turn_deg: 60.0,
        width_weight_deg: 30.0,
        tangent_px: 6,
        direction_px: 12,
        direction_skip_widths: 2.0,
        crossing_widths: 4.0,
        crossing_turn_deg: 35.0,
        max_junction_px: 48.0,
        max_bend_deg: 100.0,
    },
    evidence: EvidenceOptions {
        straight_share: 0.02,
        man_made_px: 100.0,
        min_plant_share: 0.5,
        border_px: 8.0,
        min_branch_px: 15.0,
        min_aspect: 6.0,
        leaf_width_px: 5.0,
        leaf_aspect: 10.0,
        min_tree_px: 60.0,
        max_edge_share: 0.5,
        cut_edge_share: 1.0,
        lone_pole_px: 100.0,
        ridge_prefix_px: 15.0,
        wire_width_px: 3.0,
        wire_cover: 0.45,
        ground_tilt_deg: 30.0,
    },
};

/// Largest accepted σ, pixels: bounds the kernel radius (≤ 4σ = 128 px).
pub const MAX_SIGMA_PX: f32 = 32.0;
/// Most σ values accepted.
pub const MAX_SIGMAS: usize = 16;
/// Most Hough accumulator cells (ρ bins × θ bins) an analysis may allocate: 40 M cells are 160 MB
/// of `u32`, and peak finding keeps one working copy.
pub const MAX_ACCUMULATOR_CELLS: u64 = 40_000_000;
/// Most cells with [`LineSearch::Progressive`], which keeps per cell a working vote count, a flag
/// and a queue entry besides the accumulator (≤ 17 bytes a cell: 170 MB at this limit).
pub const MAX_PROGRESSIVE_CELLS: u64 = 10_000_000;
/// The `default` preset's analysis resolution: photos are analysed with this longest side, so its
/// pixel-valued parameters are fractions of the photo (a 12 MP photo and its 384×512 copy give the
/// same branches).
pub const ANALYSIS_SIDE_PX: u32 = 512;
/// Smallest non-zero `max_side_px`: below it nothing of a plant is left to analyse.
pub const MIN_ANALYSIS_SIDE_PX: u32 = 64;

impl Options {
    /// The values of `preset`.
    pub fn preset(preset: Preset) -> Options {
        match preset {
            Preset::Paper => Options::paper(),
            Preset::Default => Options::default_preset(),
        }
    }

    /// The values of `preset` for `model`: the `default` preset's skeleton model filters at
    /// σ = 1, 2, 4 px (a trunk many times a twig's width must respond across its whole width, or
    /// its centreline splits into its two edges and its width reads as an edge's), its line model
    /// at σ = 2 px; everything else is the preset's.
    pub fn preset_for(preset: Preset, model: Model) -> Options {
        let mut options = match preset {
            Preset::Paper => Options::paper(),
            Preset::Default => Options::default_lines(),
        };
        options.model = model;
        if (preset, model) == (Preset::Default, Model::Skeleton) {
            options.frangi.sigmas = vec![1.0, 2.0, 4.0];
        }
        options
    }

    /// Preset `default`: the skeleton model ([`Options::preset_for`]); README, accuracy section:
    /// over the five scene families and the real roots it finds 2–4× the branch length of the
    /// line model at a third of its count error.
    pub fn default_preset() -> Options {
        Options::preset_for(Preset::Default, Model::Skeleton)
    }

    /// Preset `paper`: the published method (DESIGN.md §5.1).
    pub fn paper() -> Options {
        Options {
            preset: Preset::Paper,
            model: Model::Lines,
            frangi: FrangiOptions {
                sigmas: vec![0.55],
                beta: 0.5,
                c: StructureConstant::Fixed(7.0),
                polarity: RidgePolarity::Dark,
                kernels: KernelStyle::Kroon,
            },
            threshold: ThresholdMethod::Otsu,
            size_filter: SizeFilterOptions { min_area_px: 50, connectivity: Connectivity::Eight },
            hough: HoughOptions { theta_step_deg: 1.0, rho_step_px: 1.0 },
            line_search: LineSearch::Peaks,
            peaks: PeakOptions { num_peaks: 20, threshold_ratio: 0.5 },
            progressive: ProgressiveOptions { min_votes: 20, erase_px: 3.0, max_lines: 20 },
            segments: SegmentOptions { fill_gap_px: 20.0, min_length_px: 40.0 },
            branches: BranchOptions {
                merge_angle_deg: 5.0,
                merge_rho_px: 15.0,
                outlier_px: 5.0,
                min_coverage: 0.0,
                collinear_px: 0.0,
            },
            colour: ColourOptions { min_plant_fraction: 0.0 },
            tree: TreeOptions { attach_px: 0.0 },
            skeleton: SKELETON_OPTIONS,
            max_side_px: 0,
            overlay_mode: OverlayMode::Inline,
            overlay: OverlayOptions { max_side_px: 1600 },
        }
    }

    /// Preset `default` with the line model: scale-normalised Frangi with zero-sum kernels and an
    /// automatic structure constant on a copy at [`ANALYSIS_SIDE_PX`], progressive Hough, and
    /// branches kept only when they cover their line, look plant-coloured and grow from the
    /// stem's tree (DESIGN.md §5.3).
    fn default_lines() -> Options {
        let paper = Options::paper();
        Options {
            preset: Preset::Default,
            frangi: FrangiOptions {
                sigmas: vec![2.0],
                beta: 0.5,
                c: StructureConstant::Auto,
                polarity: RidgePolarity::Dark,
                kernels: KernelStyle::ZeroSum,
            },
            // README, accuracy section: each of these raised the harness scores
            // (`cargo run --release --example tune`). Lengths are pixels of the analysed copy,
            // whose longest side is `max_side_px`: relative units of the photo.
            line_search: LineSearch::Progressive,
            peaks: PeakOptions { num_peaks: 12, threshold_ratio: 0.3 },
            progressive: ProgressiveOptions { min_votes: 40, erase_px: 3.0, max_lines: 20 },
            segments: SegmentOptions { fill_gap_px: 10.0, min_length_px: 30.0 },
            branches: BranchOptions { merge_rho_px: 4.0, min_coverage: 0.5, collinear_px: 12.0, ..paper.branches },
            colour: ColourOptions { min_plant_fraction: 0.5 },
            tree: TreeOptions { attach_px: 10.0 },
            max_side_px: ANALYSIS_SIDE_PX,
            ..paper
        }
    }

    /// Checks every value against its allowed range; the error names the parameter key.
    pub fn validate(&self) -> Result<(), PipelineError> {
        let f = &self.frangi;
        if f.sigmas.is_empty() || f.sigmas.len() > MAX_SIGMAS {
            let value = format!("{} values", f.sigmas.len());
            return Err(PipelineError::invalid("sigmas", value, "1 to 16 values, each in (0, 32] px"));
        }
        for &s in &f.sigmas {
            if !(s > 0.0 && s <= MAX_SIGMA_PX) {
                return Err(PipelineError::invalid("sigmas", s, "each value in (0, 32] px"));
            }
        }
        positive("beta", f64::from(f.beta))?;
        if let StructureConstant::Fixed(c) = f.c {
            positive("c", f64::from(c))?;
        }
        if let ThresholdMethod::Fixed(t) = self.threshold
            && !(0.0..=1.0).contains(&t)
        {
            return Err(PipelineError::invalid("threshold", t, "`otsu` or a number in [0, 1]"));
        }
        in_range("theta_step_deg", self.hough.theta_step_deg, 0.1, 10.0)?;
        in_range("rho_step_px", self.hough.rho_step_px, 0.1, 10.0)?;
        if !(1..=1000).contains(&self.peaks.num_peaks) {
            return Err(PipelineError::invalid("num_peaks", self.peaks.num_peaks, "an integer in [1, 1000]"));
        }
        let ratio = self.peaks.threshold_ratio;
        if !(ratio > 0.0 && ratio <= 1.0) {
            return Err(PipelineError::invalid("peak_threshold", ratio, "a number in (0, 1]"));
        }
        let p = &self.progressive;
        if !(1..=100_000).contains(&p.min_votes) {
            return Err(PipelineError::invalid("min_votes", p.min_votes, "an integer in [1, 100000]"));
        }
        in_range("erase_px", p.erase_px, 0.0, 64.0)?;
        non_negative("fill_gap_px", self.segments.fill_gap_px)?;
        non_negative("min_length_px", self.segments.min_length_px)?;
        non_negative("merge_angle_deg", self.branches.merge_angle_deg)?;
        non_negative("merge_rho_px", self.branches.merge_rho_px)?;
        non_negative("outlier_px", self.branches.outlier_px)?;
        unit_interval("min_coverage", self.branches.min_coverage)?;
        non_negative("collinear_px", self.branches.collinear_px)?;
        unit_interval("min_plant_colour", self.colour.min_plant_fraction)?;
        in_range("attach_px", self.tree.attach_px, 0.0, 256.0)?;
        if self.max_side_px != 0 && self.max_side_px < MIN_ANALYSIS_SIDE_PX {
            return Err(PipelineError::invalid(
                "max_side_px",
                self.max_side_px,
                "0 (never downscale) or an integer ≥ 64",
            ));
        }
        if !(64..=8192).contains(&self.overlay.max_side_px) {
            return Err(PipelineError::invalid(
                "overlay_max_side_px",
                self.overlay.max_side_px,
                "an integer in [64, 8192]",
            ));
        }
        Ok(())
    }
}

fn positive(name: &str, v: f64) -> Result<(), PipelineError> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { Err(PipelineError::invalid(name, v, "a finite number > 0")) }
}

fn non_negative(name: &str, v: f64) -> Result<(), PipelineError> {
    if v.is_finite() && v >= 0.0 { Ok(()) } else { Err(PipelineError::invalid(name, v, "a finite number ≥ 0")) }
}

fn unit_interval(name: &str, v: f64) -> Result<(), PipelineError> {
    if (0.0..=1.0).contains(&v) { Ok(()) } else { Err(PipelineError::invalid(name, v, "a number in [0, 1]")) }
}

fn in_range(name: &str, v: f64, lo: f64, hi: f64) -> Result<(), PipelineError> {
    if v >= lo && v <= hi { Ok(()) } else { Err(PipelineError::invalid(name, v, &format!("a number in [{lo}, {hi}]"))) }
}

/// Wall-clock time spent in each stage (with `ridges=auto`, summed over its two passes).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimings {
    /// Downscaling and grey conversion plus the vesselness filter.
    pub vesselness: Duration,
    /// Threshold selection and binarisation.
    pub threshold: Duration,
    /// Size filter.
    pub size_filter: Duration,
    /// Transform, peaks and segments.
    pub hough: Duration,
    /// Grouping and fitting.
    pub branches: Duration,
    /// Drawing the overlay.
    pub overlay: Duration,
}

/// Every intermediate result, in the analysed frame (DESIGN.md §3 `--dump`).
#[derive(Debug, Clone)]
pub struct Stages {
    /// Grey levels, 0–255.
    pub gray: GrayF32,
    /// Vesselness, 0–1.
    pub vesselness: GrayF32,
    /// The level used to binarise.
    pub threshold_level: f32,
    /// After thresholding.
    pub mask: Mask,
    /// After the size filter.
    pub filtered: Mask,
    /// The Hough accumulator ([`Model::Lines`]).
    pub accumulator: Option<Accumulator>,
    /// All Hough segments ([`Model::Lines`]; empty otherwise).
    pub segments: Vec<HoughSegment>,
    /// The one-pixel centreline after pruning and bridging ([`Model::Skeleton`]).
    pub centreline: Option<Mask>,
    /// Its graph of tips, junctions and paths ([`Model::Skeleton`]).
    pub graph: Option<SkeletonGraph>,
}

/// What [`analyze_with`] keeps besides the result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageCapture {
    /// Only the branches (and the overlay).
    Discard,
    /// Every intermediate result too.
    Keep,
}

/// Run-time controls of an analysis.
#[derive(Debug, Clone, Copy)]
pub struct Control<'a> {
    /// When set to true, the analysis stops at the next stage boundary with
    /// [`PipelineError::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
    /// Whether to keep intermediate stages.
    pub capture: StageCapture,
}

impl Default for Control<'_> {
    fn default() -> Self {
        Control { cancel: None, capture: StageCapture::Discard }
    }
}

impl Control<'_> {
    /// Whether the cancel flag is set.
    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|flag| flag.load(Ordering::Relaxed))
    }

    /// [`PipelineError::Cancelled`] once the cancel flag is set: the check between stages.
    fn check(&self) -> Result<(), PipelineError> {
        if self.cancelled() { Err(PipelineError::Cancelled) } else { Ok(()) }
    }
}

/// The result of [`analyze`].
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Branches in the photo's pixel coordinates, by votes descending.
    pub branches: Vec<Branch>,
    /// The photo's size, pixels.
    pub width: u32,
    /// The photo's size, pixels.
    pub height: u32,
    /// The size of the copy that was analysed (equal to the photo's unless downscaled).
    pub analysed_width: u32,
    /// See `analysed_width`.
    pub analysed_height: u32,
    /// The ridge polarity analysed: `options.frangi.polarity`, or with [`RidgePolarity::Auto`]
    /// the one chosen.
    pub polarity: RidgePolarity,
    /// Tips and junctions of the branches found (the line model: two free ends a segment, no
    /// junctions).
    pub structure: StructureCounts,
    /// Time per stage.
    pub timings: StageTimings,
    /// The overlay, if [`OverlayMode::Inline`].
    pub overlay: Option<image::RgbImage>,
    /// Intermediate results, if [`StageCapture::Keep`].
    pub stages: Option<Box<Stages>>,
}

/// Runs the whole pipeline on `photo` with `options`.
pub fn analyze(photo: &RgbImage, options: &Options) -> Result<Analysis, PipelineError> {
    analyze_with(photo, options, &Control::default())
}

/// [`analyze`] with cancellation and stage capture.
pub fn analyze_with(photo: &RgbImage, options: &Options, control: &Control) -> Result<Analysis, PipelineError> {
    analyze_in_frame(photo, photo.dimensions(), options, control)
}

/// Runs the whole pipeline on a decoded upload ([`decode::decode_image_scaled`] with
/// [`decode::required_long_side_px`] of the same `options`, or [`decode::decode_image`]): whatever
/// the scale `decoded.rgb` was decoded at, every coordinate and the overlay are in the upload's
/// frame (`decoded.width × decoded.height` pixels, EXIF orientation applied), and the analysis copy
/// has the size the full-size decode would give it.
pub fn analyze_decoded(
    decoded: &DecodedImage,
    options: &Options,
    control: &Control,
) -> Result<Analysis, PipelineError> {
    analyze_in_frame(&decoded.rgb, (decoded.width, decoded.height), options, control)
}

/// [`analyze_with`] for a `photo` that may be a reduced copy of an upload of `frame = (width,
/// height)` pixels (a DCT-scaled JPEG decode, [`decode::decode_image_scaled`]): the analysis copy
/// and the overlay have the sizes the full upload would give them, and every coordinate is in the
/// upload's pixels. With `frame` = the photo's size this is [`analyze_with`]; callers reach it
/// through that or [`analyze_decoded`], which pairs a decode with its frame.
fn analyze_in_frame(
    photo: &RgbImage,
    frame: (u32, u32),
    options: &Options,
    control: &Control,
) -> Result<Analysis, PipelineError> {
    options.validate()?;
    let (width, height) = frame;
    if width == 0 || height == 0 || photo.width() == 0 || photo.height() == 0 {
        return Err(PipelineError::TooSmall { width, height, min_side: 1 });
    }
    let mut timings = StageTimings::default();

    let t = Instant::now();
    let downscaled = downscale_to_fit(photo, frame, options.max_side_px);
    let analysed = downscaled.as_ref().unwrap_or(photo);
    let (aw, ah) = analysed.dimensions();
    if options.model == Model::Lines {
        check_accumulator_size(aw, ah, &options.hough, options.line_search)?;
    }
    // Under `StageCapture::Discard` each plane is dropped once the next stage has read it, so that
    // a large photo's peak is the Frangi stage's (photo, grey, vesselness), not every plane at once
    // (with `ridges=auto` the second pass makes its grey again rather than hold the first's).
    let keep = control.capture == StageCapture::Keep;
    // The skeleton model's lengths are pixels of a copy whose longest side is ANALYSIS_SIDE_PX: a
    // smaller photo, or a full-resolution analysis, gets them in proportion.
    let skeleton_options = options.skeleton.scaled(analysed_scale(aw, ah));
    // `ridges=auto`: a pass with each polarity, and the one whose branches are the longer in total
    // (ties: dark, the paper's). Its stage times are the sums over both passes.
    let polarities: &[RidgePolarity] = match options.frangi.polarity {
        RidgePolarity::Auto => &[RidgePolarity::Dark, RidgePolarity::Bright],
        one => &[one][..],
    };
    let mut best: Option<Run> = None;
    let mut t = t;
    for (i, &polarity) in polarities.iter().enumerate() {
        if i > 0 {
            control.check()?;
            t = Instant::now();
        }
        // The skeleton model's pass reads the photo with its green background lifted
        // ([`skeleton::background`]), in its vesselness and in its evidence alike.
        let lifted = match options.model {
            Model::Skeleton if u64::from(aw) * u64::from(ah) <= skeleton::background::MAX_LIFTED_PIXELS => {
                skeleton::background::lift_green_background(analysed, polarity, &skeleton_options.background)
            }
            Model::Skeleton | Model::Lines => None,
        };
        let seen = lifted.as_ref().unwrap_or(analysed);
        let g = gray::rgb_to_gray(seen);
        let frangi = vesselness::FrangiOptions { polarity, ..options.frangi.clone() };
        let vesselness = vesselness::frangi(&g, &frangi);
        let g = keep.then_some(g);
        timings.vesselness += t.elapsed();
        control.check()?;
        let run = Run {
            gray: g,
            ..find_in_vesselness(seen, vesselness, polarity, options, &skeleton_options, control, &mut timings)?
        };
        if best.as_ref().is_none_or(|b| run.found.total_length() > b.found.total_length()) {
            best = Some(run);
        }
    }
    let Run { polarity, level, gray, vesselness, mask, filtered, found } = best.expect("at least one polarity");

    let (sx, sy) = (f64::from(width) / f64::from(aw), f64::from(height) / f64::from(ah));
    let to_photo = |p: Point| Point::new((p.x + 0.5) * sx - 0.5, (p.y + 0.5) * sy - 0.5);
    let t = Instant::now();
    let branches: Vec<Branch> = if (aw, ah) != (width, height) {
        found.branches.iter().map(|b| b.mapped(to_photo)).collect()
    } else {
        found.branches
    };
    timings.branches += t.elapsed();

    let t = Instant::now();
    let overlay = match options.overlay_mode {
        OverlayMode::Inline => Some(overlay::draw_overlay_in_frame(photo, frame, &branches, &options.overlay)),
        OverlayMode::None => None,
    };
    timings.overlay = t.elapsed();

    let stages = match (gray, vesselness, mask, filtered) {
        (Some(gray), Some(vesselness), Some(mask), Some(filtered)) => Some(Box::new(Stages {
            gray,
            vesselness,
            threshold_level: level,
            mask,
            filtered,
            accumulator: found.accumulator,
            segments: found.segments,
            centreline: found.centreline,
            graph: found.graph,
        })),
        _ => None,
    };
    let structure = found.structure;
    Ok(Analysis {
        branches,
        width,
        height,
        analysed_width: aw,
        analysed_height: ah,
        polarity,
        structure,
        timings,
        overlay,
        stages,
    })
}

/// The skeleton model's lengths are pixels of a copy whose longest side is [`ANALYSIS_SIDE_PX`]: an
/// analysed image `aw × ah` gets them times this.
fn analysed_scale(aw: u32, ah: u32) -> f64 {
    f64::from(aw.max(ah)) / f64::from(ANALYSIS_SIDE_PX)
}

/// One polarity's pass from the vesselness to the branches ([`find_in_vesselness`]).
struct Run {
    polarity: RidgePolarity,
    level: f32,
    /// The grey the pass filtered: kept under [`StageCapture::Keep`] only, as are `vesselness`,
    /// `mask` and `filtered`.
    gray: Option<GrayF32>,
    vesselness: Option<GrayF32>,
    mask: Option<Mask>,
    filtered: Option<Mask>,
    found: Found,
}

/// Binarisation, size filter and the model's branches from the `vesselness` of one `polarity`,
/// in the analysed frame, `skeleton` the skeleton model's options scaled to it; the run's `gray`
/// is the caller's to set (none here).
fn find_in_vesselness(
    analysed: &RgbImage,
    vesselness: GrayF32,
    polarity: RidgePolarity,
    options: &Options,
    skeleton: &SkeletonOptions,
    control: &Control,
    timings: &mut StageTimings,
) -> Result<Run, PipelineError> {
    let keep = control.capture == StageCapture::Keep;
    let t = Instant::now();
    let level = threshold::threshold_level(&vesselness, options.threshold);
    let mask = threshold::binarize(&vesselness, level);
    // The skeleton model reads the vesselness again after the size filter.
    let (vesselness, vesselness_for_skeleton) = match (keep, options.model) {
        (true, _) => (Some(vesselness), None),
        (false, Model::Skeleton) => (None, Some(vesselness)),
        (false, Model::Lines) => (None, None),
    };
    timings.threshold += t.elapsed();

    let t = Instant::now();
    let filtered = components::remove_small_components(&mask, &options.size_filter);
    let mask = keep.then_some(mask);
    timings.size_filter += t.elapsed();
    control.check()?;

    let found = match options.model {
        Model::Lines => find_lines(analysed, &filtered, options, control, timings)?,
        Model::Skeleton => {
            let t = Instant::now();
            let v = vesselness.as_ref().or(vesselness_for_skeleton.as_ref()).expect("kept for the skeleton model");
            let stop = || control.cancelled();
            let traced = skeleton::trace_branches(analysed, v, level, &options.size_filter, skeleton, &stop)?;
            timings.branches += t.elapsed();
            Found {
                branches: traced.branches,
                structure: traced.counts,
                accumulator: None,
                segments: Vec::new(),
                centreline: keep.then_some(traced.centreline),
                graph: keep.then_some(traced.graph),
            }
        }
    };
    // Under `StageCapture::Discard` a pass keeps only its branches: with `ridges=auto` the first
    // is held while the second runs (under `Keep`, its planes too: the stage dump's price).
    Ok(Run { polarity, level, gray: None, vesselness, mask, filtered: keep.then_some(filtered), found })
}

/// The branches a model found, in the analysed frame, and what it leaves for the stage dump.
struct Found {
    branches: Vec<Branch>,
    structure: StructureCounts,
    accumulator: Option<Accumulator>,
    segments: Vec<HoughSegment>,
    centreline: Option<Mask>,
    graph: Option<SkeletonGraph>,
}

impl Found {
    /// The branches' summed path length, pixels of the analysed frame.
    fn total_length(&self) -> f64 {
        self.branches.iter().map(Branch::path_length_px).sum()
    }
}

/// The line model: Hough transform, line search, grouping, and the colour and tree evidence.
fn find_lines(
    analysed: &RgbImage,
    filtered: &Mask,
    options: &Options,
    control: &Control,
    timings: &mut StageTimings,
) -> Result<Found, PipelineError> {
    let (aw, ah) = analysed.dimensions();
    let t = Instant::now();
    let accumulator = hough::hough_transform(filtered, &options.hough);
    let segments = match options.line_search {
        LineSearch::Peaks => {
            let peaks = hough::find_peaks(&accumulator, &options.peaks);
            hough::extract_segments(filtered, &accumulator, &peaks, &options.segments)
        }
        LineSearch::Progressive => {
            let progressive = ProgressiveOptions { max_lines: options.peaks.num_peaks, ..options.progressive };
            let stop = || control.cancelled();
            progressive::progressive_segments(filtered, &accumulator, &options.segments, &progressive, &stop)
        }
    };
    timings.hough += t.elapsed();
    control.check()?;

    let t = Instant::now();
    let mut found: Vec<Branch> =
        branches::cluster_lines(&segments, &options.branches).iter().filter_map(|b| b.clipped_to(aw, ah)).collect();
    if options.colour.min_plant_fraction > 0.0 {
        found.retain(|b| colour::plant_fraction(analysed, b.start, b.end) >= options.colour.min_plant_fraction);
    }
    let kept = tree::plant_tree(&found, &options.tree);
    if kept.len() < found.len() {
        found = kept.iter().map(|&i| found[i].clone()).collect();
    }
    timings.branches += t.elapsed();
    let structure = StructureCounts { tips: 2 * found.len(), junctions: 0 };
    let keep = control.capture == StageCapture::Keep;
    Ok(Found {
        branches: found,
        structure,
        accumulator: keep.then_some(accumulator),
        segments: if keep { segments } else { Vec::new() },
        centreline: None,
        graph: None,
    })
}

/// Refuses Hough resolutions whose accumulator for a `w × h` image exceeds
/// [`MAX_ACCUMULATOR_CELLS`] (MATLAB `hough`'s sizes: `2·ceil(90/θstep)` angles,
/// `2·ceil(D/ρstep) + 1` distances).
fn check_accumulator_size(w: u32, h: u32, hough: &HoughOptions, search: LineSearch) -> Result<(), PipelineError> {
    let limit = match search {
        LineSearch::Peaks => MAX_ACCUMULATOR_CELLS,
        LineSearch::Progressive => MAX_PROGRESSIVE_CELLS,
    };
    let diagonal = f64::from(w.saturating_sub(1)).hypot(f64::from(h.saturating_sub(1)));
    let n_rho = 2.0 * (diagonal / hough.rho_step_px).ceil() + 1.0;
    let n_theta = 2.0 * (90.0 / hough.theta_step_deg).ceil();
    if n_rho * n_theta > limit as f64 {
        let value = format!("{} (with theta_step_deg = {})", hough.rho_step_px, hough.theta_step_deg);
        let allowed = format!(
            "steps giving at most {limit} accumulator cells ({} search) for this {w}×{h} image \
             (this needs {}); use coarser steps or a smaller max_side_px",
            search.as_str(),
            n_rho * n_theta
        );
        return Err(PipelineError::invalid("rho_step_px", value, &allowed));
    }
    Ok(())
}

/// A copy of `photo` (a reduced copy of an upload of `frame` pixels, or the upload) whose longest
/// side is `max_side_px`, or `None` when the upload already fits (or `max_side_px` is 0). A reduced
/// photo already that size (or, by rounding, smaller) is analysed as it is.
fn downscale_to_fit(photo: &RgbImage, frame: (u32, u32), max_side_px: u32) -> Option<RgbImage> {
    let (nw, nh) = resize::fit_within(frame.0, frame.1, max_side_px)?;
    let (pw, ph) = photo.dimensions();
    (pw >= nw && ph >= nh && (pw, ph) != (nw, nh)).then(|| resize::downscale_area(photo, nw, nh))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        Options::paper().validate().unwrap();
        Options::default_preset().validate().unwrap();
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut o = Options::paper();
        o.frangi.sigmas = vec![0.0];
        assert!(matches!(o.validate(), Err(PipelineError::InvalidParameter { name, .. }) if name == "sigmas"));
        let mut o = Options::paper();
        o.frangi.beta = f32::NAN;
        assert!(matches!(o.validate(), Err(PipelineError::InvalidParameter { name, .. }) if name == "beta"));
        let mut o = Options::paper();
        o.peaks.num_peaks = 0;
        assert!(matches!(o.validate(), Err(PipelineError::InvalidParameter { name, .. }) if name == "num_peaks"));
        let mut o = Options::paper();
        o.hough.theta_step_deg = 0.0;
        assert!(matches!(o.validate(), Err(PipelineError::InvalidParameter { name, .. }) if name == "theta_step_deg"));
    }

    #[test]
    fn too_fine_a_hough_grid_is_refused_before_allocating() {
        let photo = RgbImage::from_pixel(4000, 3000, image::Rgb([200, 200, 200]));
        let mut o = Options::paper();
        o.hough = HoughOptions { theta_step_deg: 0.1, rho_step_px: 0.1 };
        assert!(
            matches!(analyze(&photo, &o), Err(PipelineError::InvalidParameter { name, .. }) if name == "rho_step_px")
        );
        assert!(check_accumulator_size(4000, 3000, &Options::paper().hough, LineSearch::Peaks).is_ok());
        // The progressive search keeps more per cell, so its limit is lower: 4000×3000 at 1°/1 px is
        // 1.8 M cells (fine), at 0.25°/0.5 px 14.4 M (refused, though the peak search takes it).
        let fine = HoughOptions { theta_step_deg: 0.25, rho_step_px: 0.5 };
        assert!(check_accumulator_size(4000, 3000, &Options::paper().hough, LineSearch::Progressive).is_ok());
        assert!(check_accumulator_size(4000, 3000, &fine, LineSearch::Progressive).is_err());
        assert!(check_accumulator_size(4000, 3000, &fine, LineSearch::Peaks).is_ok());
    }

    #[test]
    fn kept_stages_do_not_change_the_result() {
        // A dark diagonal bar on a light ground: something for every stage to find.
        let photo = RgbImage::from_fn(120, 90, |x, y| {
            let d = (x as i32 - y as i32 - 15).abs();
            if d < 3 { image::Rgb([60, 90, 40]) } else { image::Rgb([210, 205, 200]) }
        });
        let run = |capture| analyze_with(&photo, &Options::paper(), &Control { cancel: None, capture }).unwrap();
        let (kept, discarded) = (run(StageCapture::Keep), run(StageCapture::Discard));
        assert!(discarded.stages.is_none());
        let stages = kept.stages.expect("kept");
        assert_eq!(
            [stages.gray.dimensions(), stages.vesselness.dimensions(), stages.mask.dimensions()],
            [(120, 90); 3]
        );
        assert!(stages.filtered.pixels().any(|p| p[0] > 0), "the bar survives the size filter");
        assert!(!discarded.branches.is_empty());
        assert_eq!(kept.branches, discarded.branches);
    }

    #[test]
    fn the_dumped_grey_is_the_one_the_chosen_pass_filtered() {
        // A dark bar over a green ground, both polarities tried: each pass lifts the green its own
        // way (brighter for dark ridges, darker for bright ones), and the dump shows the grey of
        // the pass whose branches were taken, not the last pass's.
        let photo = RgbImage::from_fn(160, 120, |x, y| {
            let (x, y) = (f64::from(x), f64::from(y));
            let arc = 20.0 + 0.5 * x + 0.006 * (x - 80.0).powi(2);
            if (20.0..140.0).contains(&x) && (y - arc).abs() < 2.5 {
                image::Rgb([70, 50, 30])
            } else {
                image::Rgb([60, 140, 50])
            }
        });
        let mut o = Options::default_preset();
        assert_eq!(o.model, Model::Skeleton);
        o.frangi.polarity = RidgePolarity::Auto;
        let a = analyze_with(&photo, &o, &Control { cancel: None, capture: StageCapture::Keep }).unwrap();
        assert_eq!(a.polarity, RidgePolarity::Dark);
        assert!(!a.branches.is_empty());
        let background = o.skeleton.scaled(analysed_scale(160, 120)).background;
        let lifted = skeleton::background::lift_green_background(&photo, RidgePolarity::Dark, &background);
        // (`assert!`, not `assert_eq!`: a failure would print two 19 200-pixel planes.)
        let dumped = a.stages.expect("kept").gray;
        assert!(dumped == gray::rgb_to_gray(&lifted.expect("a green ground")), "not the dark pass's grey");
    }

    #[test]
    fn cancelled_analysis_stops() {
        let photo = RgbImage::from_pixel(64, 64, image::Rgb([200, 200, 200]));
        let flag = AtomicBool::new(true);
        let control = Control { cancel: Some(&flag), capture: StageCapture::Discard };
        assert_eq!(analyze_with(&photo, &Options::paper(), &control).unwrap_err(), PipelineError::Cancelled);
    }
}
