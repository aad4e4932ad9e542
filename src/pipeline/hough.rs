//! Straight lines in a binary mask by the Hough transform, with the semantics of MATLAB's `hough`,
//! `houghpeaks` and `houghlines`.
//!
//! Three steps, kept separate as in scikit-image (`hough_line` / `hough_line_peaks`):
//! [`hough_transform`] votes every foreground pixel into an [`Accumulator`] of (ρ, θ) bins,
//! [`find_peaks`] takes its strongest, mutually separated bins, and [`extract_segments`] turns each
//! peak back into the line segments of the pixels that voted for it. Coordinates, ρ and θ follow
//! [`definitions`](super::definitions): `ρ = x·cos θ + y·sin θ`, `θ ∈ [−90°, 90°)`, origin at the centre
//! of the top-left pixel, `x` = column, `y` = row.
//!
//! # References
//! - R. O. Duda and P. E. Hart, *Use of the Hough transformation to detect lines and curves in
//!   pictures*, Commun. ACM 15(1), 11–15, 1972, doi:10.1145/361237.361242.
//! - MATLAB Image Processing Toolbox documentation: `hough`, `houghpeaks`, `houghlines`:
//!   <https://www.mathworks.com/help/images/ref/hough.html>,
//!   <https://www.mathworks.com/help/images/ref/houghpeaks.html>,
//!   <https://www.mathworks.com/help/images/ref/houghlines.html>.
//!
//! # Binning
//! A pixel whose normal distance is `ρ` falls in the 0-based ρ bin
//! `⌊(ρ − ρ_first) · slope + 0.5⌋` with `slope = (n_rho − 1) / (ρ_last − ρ_first)`, evaluated in `f64`
//! with `θ = deg · π / 180` and exactly this operation order (MATLAB `houghpixels`' form; MATLAB
//! rounds half away from zero, which equals `⌊v + 0.5⌋` for the non-negative `v` here). For the
//! paper's `rho_step_px = 1` the slope is exactly 1 and this is `⌊(x·cos θ + y·sin θ) + q + 0.5⌋`,
//! bit for bit; ties at .5 are common (cos 60° ≈ 0.5), so the formula and its precision matter. For
//! other steps the slope is `1 / rho_step_px` up to rounding. The transform and
//! [`extract_segments`] use the same function, so a segment's pixels are exactly those that voted for
//! its peak.

use rayon::prelude::*;

use super::components::push_runs;
use super::definitions::Mask;
use super::vesselness::simd::dispatch;

/// Resolution of the Hough accumulator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoughOptions {
    /// Angular resolution in degrees, in `[0.1, 10]`. As MATLAB's `ThetaResolution`, the actual step
    /// is `90 / ceil(90 / theta_step_deg)`, so that −90° and 0° are both bins (1° gives −90…89).
    pub theta_step_deg: f64,
    /// Distance resolution in pixels, in `[0.1, 10]` (MATLAB `RhoResolution`).
    pub rho_step_px: f64,
}

/// Votes, row-major: `n_rho` rows (ρ ascending) × `n_theta` columns (θ ascending).
///
/// For an image of `rows × cols` pixels, `D = √((rows−1)² + (cols−1)²)`, `q = ceil(D / rho_step_px)`
/// and `rhos_px = −q·step, …, q·step` (`n_rho = 2q + 1`), as MATLAB `hough`.
#[derive(Debug, Clone, PartialEq)]
pub struct Accumulator {
    /// Vote counts, `votes[rho_index * n_theta + theta_index]`.
    pub votes: Vec<u32>,
    /// Number of ρ rows.
    pub n_rho: usize,
    /// Number of θ columns.
    pub n_theta: usize,
    /// The θ of each column, degrees, ascending, in `[−90, 90)`.
    pub thetas_deg: Vec<f64>,
    /// The ρ of each row, pixels, ascending and evenly spaced.
    pub rhos_px: Vec<f64>,
}

impl Accumulator {
    /// The votes of bin (`rho_index`, `theta_index`), both 0-based.
    ///
    /// # Panics
    /// If either index is out of range.
    pub fn get(&self, rho_index: usize, theta_index: usize) -> u32 {
        assert!(rho_index < self.n_rho && theta_index < self.n_theta, "accumulator index out of range");
        self.votes[rho_index * self.n_theta + theta_index]
    }

    /// The largest vote count (0 for an empty accumulator).
    pub fn max_votes(&self) -> u32 {
        self.votes.iter().copied().max().unwrap_or(0)
    }
}

/// From this many votes (foreground pixels × θ bins) on, the θ columns are voted in parallel.
/// Measured on 2 busy cores: at 0.9 M votes (5,000 pixels) the parallel path only matched the
/// serial one, at 3.5 M it was faster; below, serial also saves an allocation.
const PARALLEL_MIN_VOTES: usize = 2 * 1024 * 1024;

/// Accumulator rows per parallel task when the column-major votes are transposed.
const TRANSPOSE_BAND_ROWS: usize = 64;

/// The foreground pixels `[x, y]` of `mask`, row by row.
fn foreground_pixels(mask: &Mask) -> Vec<[u32; 2]> {
    // Masks are sparse: the size filter's run finder skips all-zero stretches 16 bytes at a time.
    let width = mask.width() as usize;
    let mut pixels = Vec::new();
    if width == 0 {
        return pixels;
    }
    let mut runs = Vec::new();
    for (y, row) in mask.as_raw().chunks_exact(width).enumerate() {
        runs.clear();
        push_runs(row, &mut runs);
        pixels.extend(runs.iter().flat_map(|&(start, end)| (start..end).map(move |x| [x, y as u32])));
    }
    pixels
}

/// MATLAB `hough`'s θ vector: `linspace(−90, 0, ceil(90/step) + 1)` followed by its mirror image
/// `−fliplr(θ(2:end−1))`, i.e. `2·ceil(90/step)` angles in `[−90, 90)`.
fn theta_vector_deg(step: f64) -> Vec<f64> {
    let n = (90.0 / step).ceil() as usize;
    // MATLAB linspace: d1 + k·(d2 − d1)/n1, with the last value set to d2 exactly.
    let half: Vec<f64> = (0..=n).map(|k| if k == n { 0.0 } else { -90.0 + k as f64 * 90.0 / n as f64 }).collect();
    half.iter().copied().chain(half[1..n].iter().rev().map(|&t| -t)).collect()
}

/// The per-bin constants of the ρ binning (module doc): `(ρ_first, slope)`.
pub(super) fn rho_binning(rhos_px: &[f64]) -> (f64, f64) {
    match rhos_px {
        [] => (0.0, 1.0),
        // One bin (a 1×1 image): every ρ is 0, any finite slope does.
        [only] => (*only, 1.0),
        [first, .., last] => (*first, (rhos_px.len() - 1) as f64 / (last - first)),
    }
}

/// The 0-based ρ bin of `rho` as a float (module doc); the caller floors it.
#[inline(always)]
fn rho_bin_f64(rho: f64, rho_first: f64, slope: f64) -> f64 {
    (rho - rho_first) * slope + 0.5
}

/// `cos θ` and `sin θ` with `θ = deg · π / 180`, the radians MATLAB computes.
fn cos_sin(theta_deg: f64) -> (f64, f64) {
    let radians = theta_deg * std::f64::consts::PI / 180.0;
    (radians.cos(), radians.sin())
}

/// `(cos θ, sin θ)` of each of `acc`'s θ columns, as the transform computes them.
pub(super) fn trig_table(acc: &Accumulator) -> Vec<(f64, f64)> {
    acc.thetas_deg.iter().map(|&t| cos_sin(t)).collect()
}

/// `⌊v⌋` for `0 ≤ v < 2³¹`, in a form that vectorises on baseline x86-64.
///
/// A saturating `v as u32` compiles to one scalar conversion per lane there and kept the voting
/// loop at ~2× its time (measured). Adding 2⁵² rounds `v` to the nearest integer in the low
/// mantissa bits (round-to-nearest is Rust's only floating-point mode); one is subtracted when that
/// rounded up.
#[inline(always)]
fn floor_to_u32(v: f64) -> u32 {
    const TWO_POW_52: f64 = 4_503_599_627_370_496.0;
    let shifted = v + TWO_POW_52;
    let rounded = shifted - TWO_POW_52;
    (shifted.to_bits() as u32).wrapping_sub(u32::from(rounded > v))
}

/// The 0-based ρ bin of every pixel at one θ, into `bins`. Kept apart from the counting (a scatter)
/// so that it vectorises.
#[inline(always)]
fn rho_bins(xs: &[f64], ys: &[f64], (cos_t, sin_t): (f64, f64), (rho_first, slope): (f64, f64), bins: &mut [u32]) {
    for ((bin, &x), &y) in bins.iter_mut().zip(xs).zip(ys) {
        *bin = floor_to_u32(rho_bin_f64(x * cos_t + y * sin_t, rho_first, slope));
    }
}

/// Whether [`tally`] adds votes or takes them back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Tally {
    /// One vote more per θ column.
    Add,
    /// One vote less per θ column (saturating at 0).
    Remove,
}

/// Adds (or removes) the votes of the pixels `(xs[k], ys[k])` in `votes`, row-major ρ × θ with
/// `trig.len()` columns (`trig[t]` = `(cos θ, sin θ)` of column `t`): per θ column, every pixel's ρ
/// bin (module doc, *Binning*) into `bins`, then one count per pixel. `bins` is scratch.
///
/// The bin loop runs under [`dispatch`] (8 `f64` lanes with AVX-512, 4 with AVX2, 2 without); the
/// products and sums are the same IEEE operations in any width (Rust never fuses them), so the
/// bins are too.
pub(super) fn tally(
    votes: &mut [u32],
    trig: &[(f64, f64)],
    binning: (f64, f64),
    (xs, ys): (&[f64], &[f64]),
    bins: &mut Vec<u32>,
    tally: Tally,
) {
    let n_theta = trig.len();
    bins.resize(xs.len(), 0);
    dispatch(
        // `move`: n_theta by value (captured by reference it was re-read from memory at every
        // vote); with the column as a slice, a multiply and the bounds check are left per vote.
        #[inline(always)]
        move || {
            for (t, &cs) in trig.iter().enumerate() {
                rho_bins(xs, ys, cs, binning, bins);
                let column = &mut votes[t..];
                match tally {
                    Tally::Add => bins.iter().for_each(|&bin| column[bin as usize * n_theta] += 1),
                    Tally::Remove => bins.iter().for_each(|&bin| {
                        let v = &mut column[bin as usize * n_theta];
                        *v = v.saturating_sub(1);
                    }),
                }
            }
        },
    );
}

/// MATLAB `hough(BW, 'ThetaResolution', …, 'RhoResolution', …)`: every foreground pixel of `mask`
/// votes once per θ column, in the ρ bin of its normal distance (module doc, *Binning*).
///
/// An empty mask gives an all-zero accumulator of the usual shape.
///
/// # Panics
/// If a step is not finite and positive (validated at the edge; see [`HoughOptions`]).
pub fn hough_transform(mask: &Mask, options: &HoughOptions) -> Accumulator {
    let HoughOptions { theta_step_deg, rho_step_px } = *options;
    assert!(theta_step_deg.is_finite() && theta_step_deg > 0.0, "theta_step_deg must be positive");
    assert!(rho_step_px.is_finite() && rho_step_px > 0.0, "rho_step_px must be positive");

    let (width, height) = mask.dimensions();
    let thetas_deg = theta_vector_deg(theta_step_deg);
    let n_theta = thetas_deg.len();
    let rows_m1 = f64::from(height.saturating_sub(1));
    let cols_m1 = f64::from(width.saturating_sub(1));
    let diagonal = (rows_m1 * rows_m1 + cols_m1 * cols_m1).sqrt();
    let q = (diagonal / rho_step_px).ceil() as usize;
    let n_rho = 2 * q + 1;
    // (k − q)·step: symmetric about 0 and exact for integer steps (MATLAB's linspace can differ in
    // the last bit for other steps).
    let rhos_px: Vec<f64> = (0..n_rho).map(|k| (k as f64 - q as f64) * rho_step_px).collect();
    let (rho_first, slope) = rho_binning(&rhos_px);

    let pixels = foreground_pixels(mask);
    let xs: Vec<f64> = pixels.iter().map(|p| f64::from(p[0])).collect();
    let ys: Vec<f64> = pixels.iter().map(|p| f64::from(p[1])).collect();
    drop(pixels);
    let trig: Vec<(f64, f64)> = thetas_deg.iter().map(|&t| cos_sin(t)).collect();
    let binning = (rho_first, slope);

    let mut votes = vec![0u32; n_rho * n_theta];
    if xs.len() * n_theta < PARALLEL_MIN_VOTES {
        tally(&mut votes, &trig, binning, (&xs, &ys), &mut Vec::new(), Tally::Add);
    } else {
        // Each task owns whole θ columns of a column-major copy, then whole row bands of the result:
        // the same counts as the serial loop, in any schedule.
        let mut by_theta = vec![0u32; n_rho * n_theta];
        by_theta.par_chunks_mut(n_rho).zip(trig.par_iter()).for_each_init(
            || vec![0u32; xs.len()],
            |bins, (column, &cs)| {
                dispatch(
                    #[inline(always)]
                    || rho_bins(&xs, &ys, cs, binning, bins),
                );
                for &bin in bins.iter() {
                    column[bin as usize] += 1;
                }
            },
        );
        votes.par_chunks_mut(TRANSPOSE_BAND_ROWS * n_theta).enumerate().for_each(|(band, rows)| {
            for (k, row) in rows.chunks_exact_mut(n_theta).enumerate() {
                let r = band * TRANSPOSE_BAND_ROWS + k;
                for (t, out) in row.iter_mut().enumerate() {
                    *out = by_theta[t * n_rho + r];
                }
            }
        });
    }
    Accumulator { votes, n_rho, n_theta, thetas_deg, rhos_px }
}

/// Peak selection (MATLAB `houghpeaks`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakOptions {
    /// Most peaks returned, in `1..=1000` (MATLAB `numpeaks`).
    pub num_peaks: usize,
    /// In `(0, 1]`: a peak needs votes ≥ `threshold_ratio` × the accumulator's maximum (inclusive;
    /// MATLAB `Threshold` = `0.5 * max(H(:))` by default).
    pub threshold_ratio: f64,
}

/// A bin of the accumulator chosen by [`find_peaks`]. Indices are 0-based (MATLAB's minus one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peak {
    /// Row of the accumulator (index into `rhos_px`).
    pub rho_index: usize,
    /// Column of the accumulator (index into `thetas_deg`).
    pub theta_index: usize,
    /// The bin's vote count.
    pub votes: u32,
}

/// MATLAB `houghpeaks`' default suppression size along an axis of `len` bins: its code's
/// `max(2·ceil(len/50/2) + 1, 1)`, and 1 when `len < 3`. That is *not* always the "smallest odd
/// ≥ size(H)/50" its documentation states: for 150 it is 5, not 3; for the fixtures' 1043 and 1635
/// ρ rows it is 23 and 35, not 21 and 33. The fixtures' reference peaks agree with either rule;
/// we follow the code.
fn neighbourhood_size(len: usize) -> usize {
    if len < 3 { 1 } else { 2 * len.div_ceil(100) + 1 }
}

/// MATLAB `houghpeaks(H, num_peaks, 'Threshold', ratio * max(H(:)))` with the default neighbourhood.
///
/// Repeatedly takes the largest remaining bin — the first in column-major order (θ column, then ρ
/// row) on ties, as MATLAB's `max(H(:))` — and zeroes its neighbourhood (see `neighbourhood_size`),
/// which wraps across θ = ±90° onto the mirrored ρ row (a line at θ = −90° − δ, ρ is the line at
/// 90° − δ, −ρ). Stops after `num_peaks` peaks or when the largest remaining bin is below the
/// threshold or is 0. Peaks are in the order found (votes non-increasing). An all-zero accumulator
/// has no peaks.
pub fn find_peaks(acc: &Accumulator, options: &PeakOptions) -> Vec<Peak> {
    let (n_rho, n_theta) = (acc.n_rho, acc.n_theta);
    let max = acc.max_votes();
    if max == 0 || options.num_peaks == 0 {
        return Vec::new();
    }
    let threshold = options.threshold_ratio * f64::from(max);
    let half_rho = neighbourhood_size(n_rho) / 2;
    let half_theta = neighbourhood_size(n_theta) / 2;

    // A column-major working copy (MATLAB's `hnew`) and each column's (max, first row of it), so
    // that a peak costs a scan of the columns its neighbourhood touched, not of the whole array.
    let mut work = vec![0u32; n_rho * n_theta];
    for (r, row) in acc.votes.chunks_exact(n_theta).enumerate() {
        for (t, &v) in row.iter().enumerate() {
            work[t * n_rho + r] = v;
        }
    }
    let column_best = |column: &[u32]| {
        column.iter().enumerate().fold((0u32, 0usize), |best, (r, &v)| if v > best.0 { (v, r) } else { best })
    };
    let mut best: Vec<(u32, usize)> = work.chunks_exact(n_rho).map(column_best).collect();

    let mut peaks = Vec::with_capacity(options.num_peaks.min(n_rho * n_theta));
    while peaks.len() < options.num_peaks {
        let (theta_index, &(votes, rho_index)) =
            best.iter().enumerate().fold((0, &best[0]), |a, b| if b.1.0 > a.1.0 { b } else { a });
        if votes == 0 || f64::from(votes) < threshold {
            break;
        }
        peaks.push(Peak { rho_index, theta_index, votes });

        let rows = rho_index.saturating_sub(half_rho)..=(rho_index + half_rho).min(n_rho - 1);
        for offset in 0..=2 * half_theta {
            // Column theta_index − half_theta + offset, wrapped once across ±90° (MATLAB does the
            // same; half_theta < n_theta always holds for its neighbourhood rule).
            let shifted = theta_index + offset;
            let (column, mirrored) = if shifted < half_theta {
                (shifted + n_theta - half_theta, true)
            } else if shifted - half_theta >= n_theta {
                (shifted - half_theta - n_theta, true)
            } else {
                (shifted - half_theta, false)
            };
            let cells = &mut work[column * n_rho..(column + 1) * n_rho];
            let mut best_zeroed = false;
            for r in rows.clone() {
                let row = if mirrored { n_rho - 1 - r } else { r };
                cells[row] = 0;
                best_zeroed |= row == best[column].1;
            }
            // Cells only drop to 0, so a column whose first maximum survived keeps it.
            if best_zeroed {
                best[column] = column_best(cells);
            }
        }
    }
    peaks
}

/// Segment extraction (MATLAB `houghlines`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentOptions {
    /// Pixels of one peak farther apart than this (pixels, exclusive: a gap of exactly
    /// `fill_gap_px` is bridged) start a new segment (MATLAB `FillGap`, default 20).
    pub fill_gap_px: f64,
    /// Segments shorter than this (pixels, end to end; kept if ≥) are dropped (MATLAB `MinLength`,
    /// default 40).
    pub min_length_px: f64,
}

/// One houghlines segment. Coordinates per [`definitions`](super::definitions) (0-based x = column,
/// y = row).
#[derive(Debug, Clone, PartialEq)]
pub struct HoughSegment {
    /// First pixel `[x, y]` (MATLAB `point1` − 1).
    pub start: [u32; 2],
    /// Last pixel `[x, y]` (MATLAB `point2` − 1).
    pub end: [u32; 2],
    /// The peak's θ, degrees.
    pub theta_deg: f64,
    /// The peak's ρ, pixels.
    pub rho_px: f64,
    /// The peak's votes (all pixels of the bin, not only this segment's; in the progressive search,
    /// the bin's votes left when it was taken).
    pub votes: u32,
    /// The segment's pixels `[x, y]`, from `start` to `end` in houghlines' sorted order.
    pub pixels: Vec<[u32; 2]>,
}

/// MATLAB `houghlines(BW, theta, rho, peaks, 'FillGap', …, 'MinLength', …)`.
///
/// For each peak: the foreground pixels of `mask` in the peak's (ρ, θ) bin (module doc, *Binning*),
/// sorted as MATLAB's `reSortHoughPixels` — by row then column if the rows span more than the
/// columns, else by column then row — then split where consecutive pixels are more than
/// `fill_gap_px` apart; a piece is kept when its end pixels are at least `min_length_px` apart.
/// Squared distances are compared, as MATLAB does. Segments come in peak order, then along the
/// line. `acc` supplies only the θ and ρ vectors, so it may describe a mask other than the one it
/// was computed from (MATLAB allows it too).
///
/// # Panics
/// If a peak's index is outside `acc`.
pub fn extract_segments(mask: &Mask, acc: &Accumulator, peaks: &[Peak], options: &SegmentOptions) -> Vec<HoughSegment> {
    let foreground = foreground_pixels(mask);
    let (rho_first, slope) = rho_binning(&acc.rhos_px);
    let mut segments = Vec::new();
    let mut on_line: Vec<[u32; 2]> = Vec::new();
    for peak in peaks {
        let theta_deg = acc.thetas_deg[peak.theta_index];
        let rho_px = acc.rhos_px[peak.rho_index];
        let (cos_t, sin_t) = cos_sin(theta_deg);
        on_line.clear();
        on_line.extend(foreground.iter().copied().filter(|&[x, y]| {
            let bin = rho_bin_f64(f64::from(x) * cos_t + f64::from(y) * sin_t, rho_first, slope);
            bin >= 0.0 && bin.floor() == peak.rho_index as f64
        }));
        split_into_segments(&mut on_line, theta_deg, rho_px, peak.votes, options, &mut segments);
    }
    segments
}

/// `houghlines`' second half for one peak: sorts `on_line` (the bin's pixels) along the line and
/// appends its pieces of at least `min_length_px` to `out` (see [`extract_segments`]).
pub(super) fn split_into_segments(
    on_line: &mut [[u32; 2]],
    theta_deg: f64,
    rho_px: f64,
    votes: u32,
    options: &SegmentOptions,
    out: &mut Vec<HoughSegment>,
) {
    if on_line.is_empty() {
        return;
    }
    let fill_gap_sq = options.fill_gap_px * options.fill_gap_px;
    let min_length_sq = options.min_length_px * options.min_length_px;
    let distance_sq = |a: [u32; 2], b: [u32; 2]| {
        let dx = f64::from(a[0]) - f64::from(b[0]);
        let dy = f64::from(a[1]) - f64::from(b[1]);
        dx * dx + dy * dy
    };
    let span = |axis: usize| {
        let (lo, hi) = on_line.iter().fold((u32::MAX, 0), |(lo, hi), p| (lo.min(p[axis]), hi.max(p[axis])));
        hi - lo
    };
    if span(1) > span(0) {
        on_line.sort_unstable_by_key(|&[x, y]| (y, x));
    } else {
        on_line.sort_unstable_by_key(|&[x, y]| (x, y));
    }
    let mut first = 0;
    for i in 1..=on_line.len() {
        if i < on_line.len() && distance_sq(on_line[i - 1], on_line[i]) <= fill_gap_sq {
            continue;
        }
        let piece = &on_line[first..i];
        let (start, end) = (piece[0], piece[piece.len() - 1]);
        if distance_sq(start, end) >= min_length_sq {
            out.push(HoughSegment { start, end, theta_deg, rho_px, votes, pixels: piece.to_vec() });
        }
        first = i;
    }
}

/// The foreground pixels of `mask` in `peak`'s bin — the pixels [`extract_segments`] collects for
/// it — found by walking the line instead of scanning the mask: a pixel in the bin lies within half
/// a ρ step of the line, so only a few pixels either side of it per step are looked at.
pub(super) fn pixels_in_bin(mask: &Mask, acc: &Accumulator, peak: &Peak, out: &mut Vec<[u32; 2]>) {
    out.clear();
    let (width, height) = mask.dimensions();
    if width == 0 || height == 0 {
        return;
    }
    let (rho_first, slope) = rho_binning(&acc.rhos_px);
    let rho_px = acc.rhos_px[peak.rho_index];
    let (cos_t, sin_t) = cos_sin(acc.thetas_deg[peak.theta_index]);
    let rho_step = if acc.rhos_px.len() > 1 { acc.rhos_px[1] - acc.rhos_px[0] } else { 1.0 };
    let in_bin = |x: u32, y: u32| {
        let bin = rho_bin_f64(f64::from(x) * cos_t + f64::from(y) * sin_t, rho_first, slope);
        bin >= 0.0 && bin.floor() == peak.rho_index as f64
    };
    // Walk the axis the line runs along most; across it, the bin is at most this wide either side.
    let along_x = sin_t.abs() >= cos_t.abs();
    let (major, minor) = if along_x { (sin_t, cos_t) } else { (cos_t, sin_t) };
    let half = (rho_step / (2.0 * major.abs())).ceil() as i64 + 1;
    let (n_major, n_minor) = if along_x { (width, height) } else { (height, width) };
    for a in 0..n_major {
        let centre = ((rho_px - f64::from(a) * minor) / major).round() as i64;
        let lo = (centre - half).max(0);
        let hi = (centre + half).min(i64::from(n_minor) - 1);
        for b in lo..=hi {
            let (x, y) = if along_x { (a, b as u32) } else { (b as u32, a) };
            if mask.get_pixel(x, y)[0] != 0 && in_bin(x, y) {
                out.push([x, y]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_noise::SplitMix64;
    use image::GrayImage;

    /// A mask from ASCII art: `#` is foreground, `.` background, one string per row.
    fn mask_from(rows: &[&str]) -> Mask {
        let height = rows.len() as u32;
        let width = rows.first().map_or(0, |r| r.len()) as u32;
        GrayImage::from_fn(width, height, |x, y| {
            image::Luma([if rows[y as usize].as_bytes()[x as usize] == b'#' { 255 } else { 0 }])
        })
    }

    /// The oracle: every pixel, every θ, one vote at a time, straight from the module doc's formula.
    fn hough_reference(mask: &Mask, options: &HoughOptions) -> Accumulator {
        let thetas_deg = theta_vector_deg(options.theta_step_deg);
        let (w, h) = mask.dimensions();
        let d = (f64::from(h.saturating_sub(1)).powi(2) + f64::from(w.saturating_sub(1)).powi(2)).sqrt();
        let q = (d / options.rho_step_px).ceil() as usize;
        let n_rho = 2 * q + 1;
        // (k − q)·step: symmetric about 0 and exact for integer steps (MATLAB's linspace can differ in
        // the last bit for other steps).
        let rhos_px: Vec<f64> = (0..n_rho).map(|k| (k as f64 - q as f64) * options.rho_step_px).collect();
        let first = rhos_px[0];
        let slope = if n_rho == 1 { 1.0 } else { (n_rho - 1) as f64 / (rhos_px[n_rho - 1] - first) };
        let n_theta = thetas_deg.len();
        let mut votes = vec![0u32; n_rho * n_theta];
        for (x, y, p) in mask.enumerate_pixels() {
            if p[0] == 0 {
                continue;
            }
            for (t, &deg) in thetas_deg.iter().enumerate() {
                let theta = deg * std::f64::consts::PI / 180.0;
                let rho = f64::from(x) * theta.cos() + f64::from(y) * theta.sin();
                let bin = ((rho - first) * slope + 0.5).floor() as usize;
                votes[bin * n_theta + t] += 1;
            }
        }
        Accumulator { votes, n_rho, n_theta, thetas_deg, rhos_px }
    }

    /// A deterministic pseudo-random mask with about `density` foreground.
    fn random_mask(width: u32, height: u32, density: f64, seed: u64) -> Mask {
        let mut rng = SplitMix64::new(seed);
        GrayImage::from_fn(width, height, |_, _| image::Luma([if rng.next_f64() <= density { 255 } else { 0 }]))
    }

    /// The oracle for `find_peaks`: MATLAB's `houghpeaks` loop transcribed, a full column-major
    /// scan for the maximum per peak.
    fn find_peaks_reference(acc: &Accumulator, options: &PeakOptions) -> Vec<Peak> {
        let (m, n) = (acc.n_rho as isize, acc.n_theta as isize);
        let mut h = acc.votes.clone();
        let threshold = options.threshold_ratio * f64::from(acc.max_votes());
        let (c_rho, c_theta) =
            ((neighbourhood_size(acc.n_rho) / 2) as isize, (neighbourhood_size(acc.n_theta) / 2) as isize);
        let mut peaks = Vec::new();
        while peaks.len() < options.num_peaks {
            let (mut p, mut q, mut best) = (0, 0, 0);
            for t in 0..n {
                for r in 0..m {
                    let v = h[(r * n + t) as usize];
                    if v > best {
                        (p, q, best) = (r, t, v);
                    }
                }
            }
            if best == 0 || f64::from(best) < threshold {
                break;
            }
            peaks.push(Peak { rho_index: p as usize, theta_index: q as usize, votes: best });
            for qq in q - c_theta..=q + c_theta {
                for pp in (p - c_rho).max(0)..=(p + c_rho).min(m - 1) {
                    let (pp, qq) = if qq < 0 {
                        (m - 1 - pp, qq + n)
                    } else if qq >= n {
                        (m - 1 - pp, qq - n)
                    } else {
                        (pp, qq)
                    };
                    h[(pp * n + qq) as usize] = 0;
                }
            }
        }
        peaks
    }

    const PAPER: HoughOptions = HoughOptions { theta_step_deg: 1.0, rho_step_px: 1.0 };

    #[test]
    fn floor_to_u32_is_floor() {
        let below_three = f64::from_bits(3.0f64.to_bits() - 1);
        for v in [0.0, 0.25, 0.5, 1.0, 1.5, 2.5, below_three, 3.0, 1278.5, 2_147_483_647.75] {
            assert_eq!(floor_to_u32(v), v.floor() as u32, "{v}");
        }
        let mut v = 0.0;
        while v < 3000.0 {
            assert_eq!(floor_to_u32(v), v.floor() as u32, "{v}");
            v += 0.0625 + 1e-9;
        }
    }

    #[test]
    fn theta_vector_is_matlabs() {
        let one = theta_vector_deg(1.0);
        assert_eq!(one.len(), 180);
        assert_eq!(one, (-90..90).map(f64::from).collect::<Vec<_>>());
        let ten = theta_vector_deg(10.0);
        assert_eq!(ten, (-9..9).map(|k| f64::from(k) * 10.0).collect::<Vec<_>>());
        // 90/0.7 is not an integer: MATLAB spreads ceil(90/0.7) = 129 steps evenly over 90°.
        let odd = theta_vector_deg(0.7);
        assert_eq!(odd.len(), 258);
        assert_eq!((odd[0], odd[129]), (-90.0, 0.0));
        assert!(odd.windows(2).all(|w| w[1] > w[0]) && *odd.last().unwrap() < 90.0);
    }

    #[test]
    fn horizontal_line_votes_at_minus_90() {
        let mask = mask_from(&[
            ".....", //
            ".....", "#####", ".....",
        ]);
        let acc = hough_transform(&mask, &PAPER);
        // D = √(3² + 4²) = 5: ρ = −5…5.
        assert_eq!((acc.n_rho, acc.n_theta), (11, 180));
        assert_eq!(acc.rhos_px.first(), Some(&-5.0));
        // y = 2 has normal θ = −90°, ρ = −2: row 3; θ = 90° is not a bin (it is −90°, −ρ).
        assert_eq!(acc.get(3, 0), 5);
        assert_eq!(acc.max_votes(), 5);
        // Longer, the line is the accumulator's only maximum.
        let long = GrayImage::from_fn(30, 4, |_, y| image::Luma([if y == 2 { 255 } else { 0 }]));
        let acc = hough_transform(&long, &PAPER);
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 5, threshold_ratio: 1.0 });
        assert_eq!(peaks, vec![Peak { rho_index: acc.n_rho / 2 - 2, theta_index: 0, votes: 30 }]);
    }

    #[test]
    fn vertical_line_votes_at_0() {
        let mask = mask_from(&[
            "..#..", //
            "..#..", "..#..", "..#..",
        ]);
        let acc = hough_transform(&mask, &PAPER);
        assert_eq!(acc.get(5 + 2, 90), 4);
        assert_eq!(acc.max_votes(), 4);
    }

    #[test]
    fn fast_path_equals_reference_on_random_masks() {
        let steps = [(1.0, 1.0), (0.7, 0.3), (2.5, 1.7), (10.0, 10.0), (0.1, 0.1)];
        for (seed, &(theta_step_deg, rho_step_px)) in steps.iter().enumerate() {
            let options = HoughOptions { theta_step_deg, rho_step_px };
            for &(w, h, density) in &[(23, 17, 0.2), (64, 48, 0.05), (1, 9, 0.5), (9, 1, 0.5)] {
                let mask = random_mask(w, h, density, seed as u64 * 31 + u64::from(w));
                assert_eq!(hough_transform(&mask, &options), hough_reference(&mask, &options), "{w}×{h} {options:?}");
            }
        }
        // Large enough to take the parallel path.
        let mask = random_mask(600, 400, 0.06, 7);
        assert!(mask.pixels().filter(|p| p[0] != 0).count() * 180 >= PARALLEL_MIN_VOTES);
        assert_eq!(hough_transform(&mask, &PAPER), hough_reference(&mask, &PAPER));
        let coarse = HoughOptions { theta_step_deg: 0.5, rho_step_px: 2.5 };
        assert_eq!(hough_transform(&mask, &coarse), hough_reference(&mask, &coarse));
    }

    #[test]
    fn find_peaks_equals_reference() {
        for seed in 0..6u64 {
            let mask = random_mask(60 + 13 * seed as u32, 45, 0.04 + 0.03 * seed as f64, seed);
            let acc = hough_transform(&mask, &PAPER);
            for &(num_peaks, threshold_ratio) in &[(20, 0.5), (1000, 0.05), (1000, 1.0), (7, 0.3)] {
                let options = PeakOptions { num_peaks, threshold_ratio };
                assert_eq!(find_peaks(&acc, &options), find_peaks_reference(&acc, &options), "seed {seed} {options:?}");
            }
        }
        // Small counts: many ties.
        let mut acc = hough_transform(&GrayImage::new(30, 20), &PAPER);
        let noise = random_mask(acc.n_theta as u32, acc.n_rho as u32, 0.3, 99);
        for (v, p) in acc.votes.iter_mut().zip(noise.pixels()) {
            *v = u32::from(p[0] / 85) + u32::from(p[0] != 0);
        }
        let options = PeakOptions { num_peaks: 1000, threshold_ratio: 0.1 };
        let peaks = find_peaks(&acc, &options);
        assert!(peaks.len() > 50);
        assert_eq!(peaks, find_peaks_reference(&acc, &options));
    }

    #[test]
    fn segment_pixels_are_the_voters() {
        let mask = random_mask(70, 50, 0.08, 5);
        let acc = hough_transform(&mask, &PAPER);
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 30, threshold_ratio: 0.2 });
        let whole = SegmentOptions { fill_gap_px: f64::INFINITY, min_length_px: 0.0 };
        let segments = extract_segments(&mask, &acc, &peaks, &whole);
        assert_eq!(segments.len(), peaks.len());
        for (s, p) in segments.iter().zip(&peaks) {
            assert_eq!(s.pixels.len() as u32, p.votes);
            assert_eq!((s.theta_deg, s.rho_px), (acc.thetas_deg[p.theta_index], acc.rhos_px[p.rho_index]));
        }
    }

    #[test]
    fn every_pixel_votes_once_per_theta() {
        let mask = random_mask(40, 30, 0.1, 3);
        let acc = hough_transform(&mask, &PAPER);
        let count = mask.pixels().filter(|p| p[0] != 0).count() as u32;
        for t in 0..acc.n_theta {
            assert_eq!((0..acc.n_rho).map(|r| acc.get(r, t)).sum::<u32>(), count);
        }
    }

    #[test]
    fn empty_mask_gives_nothing() {
        let mask = GrayImage::new(7, 5);
        let acc = hough_transform(&mask, &PAPER);
        assert_eq!(acc.votes.len(), acc.n_rho * acc.n_theta);
        assert_eq!(acc.max_votes(), 0);
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 1000, threshold_ratio: 0.5 });
        assert!(peaks.is_empty());
        let segments = extract_segments(&mask, &acc, &peaks, &SegmentOptions { fill_gap_px: 20.0, min_length_px: 0.0 });
        assert!(segments.is_empty());
        // A 0×0 image is degenerate but harmless.
        let none = hough_transform(&GrayImage::new(0, 0), &PAPER);
        assert_eq!((none.n_rho, none.max_votes()), (1, 0));
    }

    #[test]
    fn one_pixel_mask_works() {
        let mask = mask_from(&["#"]);
        let acc = hough_transform(&mask, &PAPER);
        assert_eq!((acc.n_rho, acc.n_theta), (1, 180));
        assert!(acc.votes.iter().all(|&v| v == 1));
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 1000, threshold_ratio: 1.0 });
        // Each peak zeroes its 5-column neighbourhood (±2), so peaks fall every 3rd column from −90°.
        assert_eq!(peaks.len(), 60);
        assert_eq!(peaks[0], Peak { rho_index: 0, theta_index: 0, votes: 1 });
        assert_eq!(peaks[1].theta_index, 3);
        let segments =
            extract_segments(&mask, &acc, &peaks[..1], &SegmentOptions { fill_gap_px: 1.0, min_length_px: 0.0 });
        assert_eq!(segments.len(), 1);
        assert_eq!((segments[0].start, segments[0].end, segments[0].pixels.len()), ([0, 0], [0, 0], 1));
    }

    #[test]
    fn neighbourhood_follows_matlab_code() {
        assert_eq!(neighbourhood_size(180), 5);
        assert_eq!(neighbourhood_size(150), 5);
        assert_eq!(neighbourhood_size(1043), 23);
        assert_eq!(neighbourhood_size(1635), 35);
        assert_eq!((neighbourhood_size(2), neighbourhood_size(3)), (1, 3));
    }

    #[test]
    fn suppression_wraps_across_plus_minus_90_onto_mirrored_rho() {
        // Two bins equally strong: (ρ row 2, θ col 0) and its mirror across ±90°, (ρ row n−1−2, the
        // last θ col). The second lies in the first's wrapped neighbourhood and must be suppressed.
        let n_rho = 11;
        let mut acc = Accumulator {
            votes: vec![0; n_rho * 180],
            n_rho,
            n_theta: 180,
            thetas_deg: theta_vector_deg(1.0),
            rhos_px: (-5..=5).map(f64::from).collect(),
        };
        acc.votes[2 * 180] = 9;
        acc.votes[(n_rho - 1 - 2) * 180 + 179] = 9;
        acc.votes[2 * 180 + 179] = 8; // not mirrored: survives
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 10, threshold_ratio: 0.1 });
        assert_eq!(
            peaks,
            vec![Peak { rho_index: 2, theta_index: 0, votes: 9 }, Peak { rho_index: 2, theta_index: 179, votes: 8 }]
        );
    }

    #[test]
    fn ties_go_to_the_first_in_column_major_order() {
        let mut acc = hough_transform(&GrayImage::new(10, 10), &PAPER);
        let n_theta = acc.n_theta;
        acc.votes[6 * n_theta + 40] = 4; // a later column, an earlier row
        acc.votes[8 * n_theta + 20] = 4;
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 1, threshold_ratio: 1.0 });
        assert_eq!(peaks, vec![Peak { rho_index: 8, theta_index: 20, votes: 4 }]);
    }

    #[test]
    fn threshold_is_inclusive_and_num_peaks_bounds() {
        let mut acc = hough_transform(&GrayImage::new(20, 20), &PAPER);
        let n_theta = acc.n_theta;
        acc.votes[5 * n_theta + 10] = 10;
        acc.votes[20 * n_theta + 100] = 5;
        acc.votes[40 * n_theta + 150] = 4;
        let half = find_peaks(&acc, &PeakOptions { num_peaks: 20, threshold_ratio: 0.5 });
        let found: Vec<_> = half.iter().map(|p| (p.rho_index, p.theta_index, p.votes)).collect();
        assert_eq!(found, vec![(5, 10, 10), (20, 100, 5)], "5 = 0.5 × 10 is kept, 4 is not");
        let one = find_peaks(&acc, &PeakOptions { num_peaks: 1, threshold_ratio: 0.1 });
        assert_eq!(one, half[..1]);
    }

    #[test]
    fn segments_split_at_gaps_and_drop_short_pieces() {
        let mask = mask_from(&[
            "...........", //
            "###..####.#",
            "...........",
        ]);
        let acc = hough_transform(&mask, &PAPER);
        let peak = Peak { rho_index: acc.n_rho / 2 - 1, theta_index: 0, votes: acc.get(acc.n_rho / 2 - 1, 0) };
        assert_eq!(peak.votes, 8);
        let options = SegmentOptions { fill_gap_px: 2.0, min_length_px: 2.0 };
        let segments = extract_segments(&mask, &acc, &[peak], &options);
        // Gap 3 (x 2 → 5) splits, gap 2 (x 8 → 10) is bridged; the whole is sorted by x.
        let ends: Vec<_> = segments.iter().map(|s| (s.start, s.end, s.pixels.len())).collect();
        assert_eq!(ends, vec![([0, 1], [2, 1], 3), ([5, 1], [10, 1], 5)]);
        assert!(segments.iter().all(|s| s.theta_deg == -90.0 && s.rho_px == -1.0 && s.votes == 8));
        // Length is inclusive: 5 px end to end is kept at min_length 5, not at 5.01.
        let long = extract_segments(&mask, &acc, &[peak], &SegmentOptions { fill_gap_px: 2.0, min_length_px: 5.0 });
        assert_eq!(long.len(), 1);
        let none = extract_segments(&mask, &acc, &[peak], &SegmentOptions { fill_gap_px: 2.0, min_length_px: 5.01 });
        assert!(none.is_empty());
    }

    #[test]
    fn pixels_sort_along_the_longer_axis() {
        // A steep line: rows span more than columns, so pixels sort by row first.
        let mask = mask_from(&[
            "...#", //
            "...#", "..#.", "..#.", ".#..", ".#..",
        ]);
        let acc = hough_transform(&mask, &PAPER);
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 1, threshold_ratio: 1.0 });
        let segments = extract_segments(&mask, &acc, &peaks, &SegmentOptions { fill_gap_px: 20.0, min_length_px: 1.0 });
        assert_eq!(segments.len(), 1);
        assert_eq!(segments[0].pixels, vec![[3, 0], [3, 1], [2, 2], [2, 3], [1, 4], [1, 5]]);
        assert_eq!((segments[0].start, segments[0].end), ([3, 0], [1, 5]));
    }

    #[test]
    fn walking_a_line_finds_the_pixels_of_its_bin() {
        // A pseudo-random mask, every bin of several resolutions: the walk and the scan
        // that extract_segments does must give the same pixels.
        let mut rng = SplitMix64::new(0x2545_f491_4f6c_dd1d);
        let mask = GrayImage::from_fn(37, 23, |_, _| image::Luma([if rng.below(5) == 0 { 255 } else { 0 }]));
        let foreground = foreground_pixels(&mask);
        for (theta_step_deg, rho_step_px) in [(1.0, 1.0), (3.0, 2.5), (0.7, 0.4)] {
            let acc = hough_transform(&mask, &HoughOptions { theta_step_deg, rho_step_px });
            let (rho_first, slope) = rho_binning(&acc.rhos_px);
            let mut walked = Vec::new();
            for rho_index in 0..acc.n_rho {
                for theta_index in 0..acc.n_theta {
                    let peak = Peak { rho_index, theta_index, votes: acc.get(rho_index, theta_index) };
                    pixels_in_bin(&mask, &acc, &peak, &mut walked);
                    walked.sort_unstable();
                    let (c, s) = cos_sin(acc.thetas_deg[theta_index]);
                    let mut scanned: Vec<[u32; 2]> = foreground
                        .iter()
                        .copied()
                        .filter(|&[x, y]| {
                            let bin = rho_bin_f64(f64::from(x) * c + f64::from(y) * s, rho_first, slope);
                            bin >= 0.0 && bin.floor() == rho_index as f64
                        })
                        .collect();
                    scanned.sort_unstable();
                    assert_eq!(
                        walked, scanned,
                        "bin ({rho_index}, {theta_index}) at steps {theta_step_deg}/{rho_step_px}"
                    );
                    assert_eq!(walked.len() as u32, peak.votes);
                }
            }
        }
    }
}
