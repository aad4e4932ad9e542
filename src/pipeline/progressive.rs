//! Progressive Hough line search: take the strongest line, keep its segments, erase their pixels
//! from the mask and their votes from the accumulator, and look again.
//!
//! Why (preset `default`): `houghpeaks` keeps only peaks above a share of the strongest one
//! ([`PeakOptions::threshold_ratio`](super::hough::PeakOptions)), so a long stem hides every short
//! side branch, and the pixels of one thick branch vote for many neighbouring bins, which fill the
//! peak list with near-duplicates of it. Here a line's pixels are gone before the next line is
//! sought: the threshold is absolute (a bin's votes are the pixels on its line), and each pixel
//! of an accepted segment supports that line only (pixels of a bin too scattered to give a segment
//! stay and may vote for a later line). The search ends after `max_lines` lines, when no bin has
//! enough pixels left, or after 1024 + 64 per line bins that gave no segment (a bound on time).
//!
//! Reference: J. Matas, C. Galambos and J. Kittler, *Robust detection of lines using the progressive
//! probabilistic Hough transform*, Computer Vision and Image Understanding 78(1), 119–137, 2000,
//! doi:10.1006/cviu.1999.0831 (OpenCV's `HoughLinesP`). That method votes pixels in random order and
//! stops early; this one votes every pixel (the same [`hough_transform`](super::hough::hough_transform))
//! and always takes the global maximum, so its result does not depend on chance or thread count.
//! Lines are cut into segments exactly as `houghlines` does
//! ([`extract_segments`](super::hough::extract_segments)).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::definitions::Mask;
use super::hough::{
    Accumulator, HoughSegment, Peak, SegmentOptions, Tally, pixels_in_bin, rho_binning, split_into_segments, tally,
    trig_table,
};
use super::vesselness::simd::dispatch;

/// Tunables of [`progressive_segments`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProgressiveOptions {
    /// A line is sought only while some bin has at least this many votes (pixels), ≥ 1.
    pub min_votes: u32,
    /// Pixels within this distance (pixels) of an accepted segment are erased: about half the
    /// widest branch's mask, so that its other side does not come back as a second line.
    pub erase_px: f64,
    /// Stop after this many lines (bins that gave at least one segment), ≥ 1.
    pub max_lines: usize,
}

/// Bins taken that gave no segment (too few or too scattered pixels) before the search gives up,
/// per line sought, plus a fixed allowance: bounds the time on dense, fragmented masks (a request
/// could otherwise walk every bin with `min_votes` votes).
const FRUITLESS_PER_LINE: usize = 64;
const FRUITLESS_BASE: usize = 1024;
/// How often (bins taken) `stop` is asked.
const STOP_EVERY: usize = 64;

/// The segments of `mask`'s lines, strongest first, found progressively (module doc). `acc` must be
/// [`hough_transform`](super::hough::hough_transform) of `mask`; it is not changed. `stop` is asked
/// now and then; when it says yes the search ends with what it has (the caller cancels).
pub fn progressive_segments(
    mask: &Mask,
    acc: &Accumulator,
    segments: &SegmentOptions,
    options: &ProgressiveOptions,
    stop: &dyn Fn() -> bool,
) -> Vec<HoughSegment> {
    search(mask, acc, segments, options, stop).0
}

/// The fewest pixels a bin needs to give a segment of `min_length_px`: consecutive pixels of one
/// piece are at most `fill_gap_px` (and at least 1) apart.
fn pixels_needed(segments: &SegmentOptions) -> u32 {
    let gap = segments.fill_gap_px.max(1.0);
    let needed = (segments.min_length_px / gap).ceil() + 1.0;
    if needed.is_finite() { needed.min(f64::from(u32::MAX)) as u32 } else { u32::MAX }
}

/// [`progressive_segments`], also returning the mask and the votes that are left.
fn search(
    mask: &Mask,
    acc: &Accumulator,
    segments: &SegmentOptions,
    options: &ProgressiveOptions,
    stop: &dyn Fn() -> bool,
) -> (Vec<HoughSegment>, Mask, Vec<u32>) {
    let n_theta = acc.n_theta;
    let min_votes = options.min_votes.max(1);
    // A bin with fewer pixels cannot give a segment; bins come largest first, so none after it can.
    let useful = min_votes.max(pixels_needed(segments));
    let mut votes = acc.votes.clone();
    let mut dead = vec![false; votes.len()];
    // Largest votes first; on ties the lowest cell index (row-major ρ, θ), so the order is fixed.
    let mut heap = BinaryHeap::from(cells_at_least(&votes, useful));
    let trig = trig_table(acc);
    let binning = rho_binning(&acc.rhos_px);
    // The pixels erased for one bin, whose votes are then taken back all at once (vectorised).
    let (mut erased_x, mut erased_y, mut bins) = (Vec::new(), Vec::new(), Vec::new());
    let mut work = mask.clone();
    let mut on_line = Vec::new();
    let mut found = Vec::new();
    let (mut lines, mut fruitless, mut taken) = (0, 0, 0usize);
    let fruitless_limit = FRUITLESS_BASE + FRUITLESS_PER_LINE * options.max_lines;

    while lines < options.max_lines && fruitless < fruitless_limit {
        let Some((stored, Reverse(cell))) = heap.pop() else { break };
        let cell = cell as usize;
        if dead[cell] {
            continue;
        }
        let current = votes[cell];
        if current < stored {
            // Erasing took votes from this bin since it was queued: queue it again as it is now.
            if current >= useful {
                heap.push((current, Reverse(cell as u32)));
            }
            continue;
        }
        taken += 1;
        if taken % STOP_EVERY == 0 && stop() {
            break;
        }
        dead[cell] = true;
        let peak = Peak { rho_index: cell / n_theta, theta_index: cell % n_theta, votes: current };
        pixels_in_bin(&work, acc, &peak, &mut on_line);
        let mut pieces = Vec::new();
        split_into_segments(
            &mut on_line,
            acc.thetas_deg[peak.theta_index],
            acc.rhos_px[peak.rho_index],
            current,
            segments,
            &mut pieces,
        );
        for piece in &pieces {
            erase_near(&mut work, piece, options.erase_px, |x, y| {
                erased_x.push(f64::from(x));
                erased_y.push(f64::from(y));
            });
        }
        // Bins are ρ bins of a pixel inside the image, so inside the accumulator (the transform's
        // rule), and each erased pixel voted once per column: the counts stay exact.
        tally(&mut votes, &trig, binning, (&erased_x, &erased_y), &mut bins, Tally::Remove);
        erased_x.clear();
        erased_y.clear();
        if pieces.is_empty() {
            fruitless += 1;
        } else {
            lines += 1;
        }
        found.extend(pieces);
    }
    (found, work, votes)
}

/// The cells of `votes` with at least `min` votes, as heap entries `(votes, Reverse(index))` in
/// index order. Most cells of a sparse mask's accumulator are below `min`: blocks of
/// [`SCAN_BLOCK`] cells are skipped on their maximum (a vectorised reduction) before any cell of
/// them is looked at.
fn cells_at_least(votes: &[u32], min: u32) -> Vec<(u32, Reverse<u32>)> {
    let mut cells = Vec::new();
    dispatch(
        #[inline(always)]
        || {
            for (k, block) in votes.chunks(SCAN_BLOCK).enumerate() {
                if block.iter().fold(0, |m, &v| m.max(v)) >= min {
                    let first = k * SCAN_BLOCK;
                    let kept = block.iter().enumerate().filter(|&(_, &v)| v >= min);
                    cells.extend(kept.map(|(i, &v)| (v, Reverse((first + i) as u32))));
                }
            }
        },
    );
    cells
}

/// Cells per block of [`cells_at_least`]'s scan.
const SCAN_BLOCK: usize = 256;

/// Clears every foreground pixel of `mask` within `radius` of the segment `piece` (a capsule around
/// it) and calls `on_erase(x, y)` for each. The segment's own pixels are always cleared.
fn erase_near(mask: &mut Mask, piece: &HoughSegment, radius: f64, mut on_erase: impl FnMut(u32, u32)) {
    let (width, height) = mask.dimensions();
    let radius = radius.max(0.0);
    let (ax, ay) = (f64::from(piece.start[0]), f64::from(piece.start[1]));
    let (bx, by) = (f64::from(piece.end[0]), f64::from(piece.end[1]));
    let (dx, dy) = (bx - ax, by - ay);
    let len_sq = dx * dx + dy * dy;
    let reach = radius.ceil() as i64;
    let clamp = |v: f64, hi: u32| (v as i64).clamp(0, i64::from(hi) - 1) as u32;
    let (x0, x1) = (clamp(ax.min(bx) - reach as f64, width), clamp(ax.max(bx) + reach as f64, width));
    let (y0, y1) = (clamp(ay.min(by) - reach as f64, height), clamp(ay.max(by) + reach as f64, height));
    let radius_sq = radius * radius + 1e-9;
    for y in y0..=y1 {
        for x in x0..=x1 {
            if mask.get_pixel(x, y)[0] == 0 {
                continue;
            }
            let (px, py) = (f64::from(x) - ax, f64::from(y) - ay);
            let t = if len_sq == 0.0 { 0.0 } else { ((px * dx + py * dy) / len_sq).clamp(0.0, 1.0) };
            let (ex, ey) = (px - t * dx, py - t * dy);
            if ex * ex + ey * ey <= radius_sq {
                mask.put_pixel(x, y, image::Luma([0]));
                on_erase(x, y);
            }
        }
    }
    for &[x, y] in &piece.pixels {
        if mask.get_pixel(x, y)[0] != 0 {
            mask.put_pixel(x, y, image::Luma([0]));
            on_erase(x, y);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::hough::{HoughOptions, PeakOptions, extract_segments, find_peaks, hough_transform};
    use image::{GrayImage, Luma};

    const SEGMENTS: SegmentOptions = SegmentOptions { fill_gap_px: 5.0, min_length_px: 10.0 };
    const HOUGH: HoughOptions = HoughOptions { theta_step_deg: 1.0, rho_step_px: 1.0 };

    fn options(min_votes: u32) -> ProgressiveOptions {
        ProgressiveOptions { min_votes, erase_px: 2.0, max_lines: 50 }
    }

    /// A long vertical bar (the stem, 3 px wide) and a short diagonal one touching it.
    fn stem_and_branch() -> Mask {
        let mut m = GrayImage::new(120, 160);
        for y in 10..150 {
            for x in 59..62 {
                m.put_pixel(x, y, Luma([255]));
            }
        }
        for k in 0..30u32 {
            m.put_pixel(62 + k, 80 - k, Luma([255]));
        }
        m
    }

    #[test]
    fn finds_a_short_branch_that_relative_peaks_lose() {
        let mask = stem_and_branch();
        let acc = hough_transform(&mask, &HOUGH);
        // houghpeaks at half the maximum sees only the stem's bins.
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 20, threshold_ratio: 0.5 });
        let relative = extract_segments(&mask, &acc, &peaks, &SEGMENTS);
        assert!(relative.iter().all(|s| s.theta_deg.abs() < 5.0), "{relative:?}");

        let found = progressive_segments(&mask, &acc, &SEGMENTS, &options(15), &|| false);
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(found[0].theta_deg.abs() < 1.0 && found[0].votes >= 130, "the stem first: {:?}", found[0]);
        assert!((found[1].theta_deg.abs() - 45.0).abs() <= 1.0, "then the branch: {:?}", found[1]);
    }

    #[test]
    fn a_thick_bar_gives_one_line() {
        let mut m = GrayImage::new(100, 100);
        for y in 20..80 {
            for x in 40..46 {
                m.put_pixel(x, y, Luma([255]));
            }
        }
        let acc = hough_transform(&m, &HOUGH);
        let found =
            progressive_segments(&m, &acc, &SEGMENTS, &ProgressiveOptions { erase_px: 4.0, ..options(20) }, &|| false);
        assert_eq!(found.len(), 1, "{found:?}");
    }

    #[test]
    fn stops_at_min_votes_and_max_lines() {
        let mask = stem_and_branch();
        let acc = hough_transform(&mask, &HOUGH);
        assert_eq!(progressive_segments(&mask, &acc, &SEGMENTS, &options(200), &|| false).len(), 0);
        let one =
            progressive_segments(&mask, &acc, &SEGMENTS, &ProgressiveOptions { max_lines: 1, ..options(15) }, &|| {
                false
            });
        assert_eq!(one.len(), 1);
        let empty = GrayImage::new(30, 20);
        assert!(
            progressive_segments(&empty, &hough_transform(&empty, &HOUGH), &SEGMENTS, &options(1), &|| false)
                .is_empty()
        );
    }

    #[test]
    fn erasing_takes_back_exactly_the_votes_of_the_erased_pixels() {
        let mask = stem_and_branch();
        let acc = hough_transform(&mask, &HOUGH);
        let (found, left, votes) = search(&mask, &acc, &SEGMENTS, &options(15), &|| false);
        assert_eq!(found.len(), 2);
        assert!(left.pixels().filter(|p| p[0] != 0).count() < mask.pixels().filter(|p| p[0] != 0).count() / 4);
        assert_eq!(votes, hough_transform(&left, &HOUGH).votes, "the votes left are the remaining pixels' votes");
    }

    #[test]
    fn the_block_scan_keeps_exactly_the_cells_at_or_above_the_minimum() {
        // Lengths around the block size, large values in the first, a middle and the last cell;
        // every value present as the minimum, so that some block's maximum equals it.
        for len in [0, 1, SCAN_BLOCK - 1, SCAN_BLOCK, SCAN_BLOCK + 1, 3 * SCAN_BLOCK + 17] {
            let votes: Vec<u32> =
                (0..len).map(|i| if i % 97 == 0 || i + 1 == len { 50 + i as u32 % 7 } else { i as u32 % 40 }).collect();
            for min in votes.iter().copied().chain([1, 1000]) {
                let naive: Vec<(u32, Reverse<u32>)> = votes
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| **v >= min)
                    .map(|(i, &v)| (v, Reverse(i as u32)))
                    .collect();
                assert_eq!(cells_at_least(&votes, min), naive, "len {len} min {min}");
            }
        }
    }

    #[test]
    fn a_dense_mask_that_gives_no_segment_ends_quickly() {
        // Every bin has votes, none can give a segment this long: no bin is even walked.
        let full = GrayImage::from_pixel(200, 200, Luma([255]));
        let acc = hough_transform(&full, &HOUGH);
        let long = SegmentOptions { fill_gap_px: 1.0, min_length_px: 1e9 };
        assert!(progressive_segments(&full, &acc, &long, &options(1), &|| false).is_empty());
        // Bins that are walked but give nothing count against the bound, and `stop` ends it too.
        let scattered = GrayImage::from_fn(200, 200, |x, y| Luma([if (x * 7 + y * 13) % 11 == 0 { 255 } else { 0 }]));
        let acc = hough_transform(&scattered, &HOUGH);
        let gapless = SegmentOptions { fill_gap_px: 0.0, min_length_px: 3.0 };
        let calls = std::cell::Cell::new(0);
        let stopped = progressive_segments(&scattered, &acc, &gapless, &options(1), &|| {
            calls.set(calls.get() + 1);
            true
        });
        assert!(stopped.is_empty() && calls.get() == 1, "asked {} times", calls.get());
        assert_eq!(pixels_needed(&gapless), 4);
        assert_eq!(pixels_needed(&long), 1_000_000_001);
        assert_eq!(pixels_needed(&SegmentOptions { fill_gap_px: 0.5, min_length_px: f64::MAX }), u32::MAX);
    }
}
