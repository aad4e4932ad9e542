//! Centrelines: the vesselness binarised with hysteresis, thinned to one pixel, and the local width.
//!
//! Hysteresis (Canny, *A computational approach to edge detection*, IEEE PAMI 8(6), 1986,
//! doi:10.1109/TPAMI.1986.4767851) keeps the weak parts of a ridge that touch a strong part, so a
//! branch fading where a leaf or the light crosses it stays one piece. Thinning is Zhang & Suen, *A
//! fast parallel algorithm for thinning digital patterns*, CACM 27(3), 1984,
//! doi:10.1145/357994.358023, followed by one sequential pass that removes the pixels an 8-connected
//! line does not need (the corners of its 4-connected staircases), so that every centreline pixel
//! with three or more neighbours is a real fork. Width comes from a 3-4 chamfer distance transform
//! (Borgefors, *Distance transformations in digital images*, CVGIP 34(3), 1986,
//! doi:10.1016/0734-189X(86)90122-2).

use image::RgbImage;

use crate::pipeline::components::{RunComponents, label_components};
use crate::pipeline::definitions::{Connectivity, GrayF32, Mask};
use crate::pipeline::gray;

/// Tunables of [`hysteresis_mask`] and [`fill_small_holes`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentrelineOptions {
    /// The weak threshold as a share of the strong one (the binarisation level), in `(0, 1]`:
    /// pixels above it are kept when their 8-connected piece holds a pixel above the strong one.
    pub low_ratio: f32,
    /// Holes of the mask (background enclosed by it, 4-connected) of at least this many pixels
    /// and at most `max_hole_px` may be filled before thinning ([`fill_small_holes`]): smaller
    /// ones are slivers at forks and between twigs that run close.
    pub min_hole_px: f64,
    /// See `min_hole_px`; 0 fills none, the default: measured on the scene families, 150 gained
    /// on the potted scenes of two tuning seeds of four and moved nothing beyond chance on the
    /// reporting seed (README, accuracy section).
    pub max_hole_px: f64,
}

/// Offsets of the 8 neighbours in ring order: N, NE, E, SE, S, SW, W, NW (y grows down).
pub const RING: [(i32, i32); 8] = [(0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1)];

/// Pixels above `low_ratio · level` whose 8-connected piece has a pixel above `level`.
pub fn hysteresis_mask(vesselness: &GrayF32, level: f32, options: &CentrelineOptions) -> Mask {
    let (w, h) = vesselness.dimensions();
    let v = &vesselness.as_raw()[..w as usize * h as usize];
    let weak = weak_mask(vesselness, level * options.low_ratio);
    // The weak pieces as runs ([`RunComponents`]): a piece is strong when one of its runs holds a
    // pixel above `level`.
    let pieces = RunComponents::new(&weak, Connectivity::Eight);
    let mut strong = vec![false; pieces.runs.len()];
    for (y, r) in pieces.row_runs() {
        let (start, end) = pieces.runs[r];
        let row = &v[y * w as usize..];
        if row[start as usize..end as usize].iter().any(|&v| v > level) {
            strong[pieces.root[r] as usize] = true;
        }
    }
    pieces.mask(|root| strong[root])
}

/// `mask` with some of its holes filled: the 4-connected pieces of its background that touch no
/// border of the image, of `min_area_px` to `max_area_px` pixels (none when `max_area_px` < 1),
/// whose mean luminance in `photo` (the image the mask was found in) lies nearer that of the mask
/// pixels round them than half way to the photo's median (read every 4th pixel of every 4th row).
/// A leaf wider than the largest scale responds along the inside of its outline, not across it,
/// and its mask is a ring; thinned, the ring is a loop, and a stem that passes a leaf is walked
/// round it and out along another branch. Filled, the leaf is a blob whose midline is a short wide
/// path. The sky or the wall seen between twigs that cross is the photo's background, not the
/// twigs' colour: it stays a hole.
pub fn fill_small_holes(mask: Mask, photo: &RgbImage, [min_area_px, max_area_px]: [f64; 2]) -> Mask {
    let (w, h) = mask.dimensions();
    if max_area_px < 1.0 || w == 0 || h == 0 || photo.dimensions() != (w, h) {
        return mask;
    }
    let (wu, hu) = (w as usize, h as usize);
    let raw = &mask.as_raw()[..wu * hu];
    let background =
        Mask::from_raw(w, h, raw.iter().map(|&v| if v == 0 { 255 } else { 0 }).collect()).expect("one value per pixel");
    let pieces = RunComponents::new(&background, Connectivity::Four);
    let mut area = vec![0.0f64; pieces.runs.len()];
    let mut open = vec![false; pieces.runs.len()];
    for (y, r) in pieces.row_runs() {
        let (start, end) = pieces.runs[r];
        let root = pieces.root[r] as usize;
        area[root] += f64::from(end - start);
        open[root] |= y == 0 || y + 1 == hu || start == 0 || end == w;
    }
    let luma = |x: usize, y: usize| gray::luma(photo.get_pixel(x as u32, y as u32).0);
    let candidate: Vec<bool> =
        (0..pieces.runs.len()).map(|r| !open[r] && (min_area_px..=max_area_px).contains(&area[r])).collect();
    if !candidate.contains(&true) {
        return mask;
    }
    // Each candidate hole's luminance, and that of the mask pixels 4-adjacent to it.
    let mut inside = vec![(0.0f64, 0usize); pieces.runs.len()];
    let mut ring = vec![(0.0f64, 0usize); pieces.runs.len()];
    for (y, r) in pieces.row_runs() {
        let root = pieces.root[r] as usize;
        if !candidate[root] {
            continue;
        }
        let (start, end) = pieces.runs[r];
        for x in start as usize..end as usize {
            inside[root].0 += luma(x, y);
            inside[root].1 += 1;
            for (nx, ny) in [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)] {
                if raw[ny * wu + nx] != 0 {
                    ring[root].0 += luma(nx, ny);
                    ring[root].1 += 1;
                }
            }
        }
    }
    let mut sampled: Vec<f64> =
        (0..hu).step_by(4).flat_map(|y| (0..wu).step_by(4).map(move |x| (x, y))).map(|(x, y)| luma(x, y)).collect();
    sampled.sort_by(f64::total_cmp);
    let median = sampled[sampled.len() / 2];
    let mean = |(sum, n): (f64, usize)| sum / n.max(1) as f64;
    let holes = pieces.mask(|root| {
        candidate[root] && {
            let (hole, edge) = (mean(inside[root]), mean(ring[root]));
            (hole - edge).abs() * 2.0 <= (edge - median).abs()
        }
    });
    let filled = raw.iter().zip(holes.as_raw()).map(|(&m, &hole)| m.max(hole)).collect();
    Mask::from_raw(w, h, filled).expect("one value per pixel")
}

/// [`hysteresis_mask`] from [`label_components`], pixel by pixel: the reference.
pub fn hysteresis_mask_reference(vesselness: &GrayF32, level: f32, options: &CentrelineOptions) -> Mask {
    let (w, h) = vesselness.dimensions();
    let weak = weak_mask(vesselness, level * options.low_ratio);
    let (labels, sizes) = label_components(&weak, Connectivity::Eight);
    let mut strong = vec![false; sizes.len()];
    for (&label, &v) in labels.iter().zip(vesselness.as_raw()) {
        if label != 0 && v > level {
            strong[label as usize] = true;
        }
    }
    let raw = labels.iter().map(|&l| if l != 0 && strong[l as usize] { 255 } else { 0 }).collect();
    Mask::from_raw(w, h, raw).expect("one value per pixel")
}

/// The pixels of `vesselness` above `low` (the image's `width × height` of its buffer).
fn weak_mask(vesselness: &GrayF32, low: f32) -> Mask {
    let (w, h) = vesselness.dimensions();
    let v = &vesselness.as_raw()[..w as usize * h as usize];
    Mask::from_raw(w, h, v.iter().map(|&v| if v > low { 255 } else { 0 }).collect()).expect("one value per pixel")
}

/// `mask` as a `(w + 2) × (h + 2)` row-major copy, each pixel through `value`, with a border of
/// `T::default()` (the background), so that every pixel of the image has 8 neighbours to read.
fn padded_copy<T: Copy + Default>(mask: &Mask, value: impl Fn(u8) -> T) -> Vec<T> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let mut padded = vec![T::default(); (w + 2) * (h + 2)];
    for (row, out) in mask.as_raw().chunks_exact(w.max(1)).zip(padded.chunks_exact_mut(w + 2).skip(1)).take(h) {
        for (p, &v) in out[1..=w].iter_mut().zip(row) {
            *p = value(v);
        }
    }
    padded
}

/// The `w × h` image inside a [`padded_copy`], row-major, each value through `value`.
fn unpadded<T: Copy, U>(padded: &[T], w: usize, h: usize, value: impl Fn(T) -> U) -> Vec<U> {
    let mut out = Vec::with_capacity(w * h);
    for row in padded.chunks_exact(w + 2).skip(1).take(h) {
        out.extend(row[1..=w].iter().map(|&v| value(v)));
    }
    out
}

/// A `(w + 2) × (h + 2)` copy of `mask` as 0/1 with a background border ([`padded_copy`]).
struct Padded {
    w: usize,
    px: Vec<u8>,
}

impl Padded {
    fn new(mask: &Mask) -> Padded {
        Padded { w: mask.width() as usize + 2, px: padded_copy(mask, |v| u8::from(v != 0)) }
    }

    /// The 8 neighbours of padded index `i` as bits, ring order from bit 0 (N) to bit 7 (NW).
    #[inline]
    fn ring(&self, i: usize) -> u8 {
        let w = self.w;
        let n = [i - w, i - w + 1, i + 1, i + w + 1, i + w, i + w - 1, i - 1, i - w - 1];
        n.iter().enumerate().fold(0u8, |bits, (k, &j)| bits | (self.px[j] << k))
    }

    fn into_mask(self, width: u32, height: u32) -> Mask {
        let raw = unpadded(&self.px, width as usize, height as usize, |v| 255 * v);
        Mask::from_raw(width, height, raw).expect("one value per pixel")
    }
}

/// Number of 8-connected groups among the set neighbours of `ring` (bits in [`RING`] order).
fn neighbour_groups(ring: u8) -> u32 {
    let mut parent: [usize; 8] = std::array::from_fn(|k| k);
    fn find(p: &mut [usize; 8], mut k: usize) -> usize {
        while p[k] != k {
            k = p[k];
        }
        k
    }
    for (a, da) in RING.iter().enumerate() {
        for (b, db) in RING.iter().enumerate().skip(a + 1) {
            if ring >> a & 1 == 1 && ring >> b & 1 == 1 && (da.0 - db.0).abs() <= 1 && (da.1 - db.1).abs() <= 1 {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                parent[ra] = rb;
            }
        }
    }
    (0..8).filter(|&k| ring >> k & 1 == 1 && find(&mut parent, k) == k).count() as u32
}

/// Zhang–Suen thinning, then the staircase corners removed: a one-pixel, 8-connected centreline
/// with the topology of `mask`.
///
/// A pixel's fate in a sub-iteration depends only on its ring and on the sub-iteration's parity,
/// so after the first two only the pixels whose ring changed since the last sub-iteration of the
/// same parity (the neighbours of the pixels removed in the two before) are looked at again. The
/// result is Zhang–Suen's (tested against the every-pixel form), at a cost of the mask's area in
/// all instead of its area per iteration: a solid blob n pixels across costs n², not n³, and a
/// mesh that thins a pixel at a time does not cost its size per pixel.
pub fn thin(mask: &Mask) -> Mask {
    let (width, height) = mask.dimensions();
    let mut p = Padded::new(mask);
    let w = p.w;
    let removable = |p: &Padded, i: usize, pass: usize| {
        let r = p.ring(i);
        if !(3..=6).contains(&r.count_ones()) {
            return false;
        }
        // A(P1): 0 → 1 transitions around the ring.
        if (0..8).filter(|&k| r >> k & 1 == 0 && r >> ((k + 1) % 8) & 1 == 1).count() != 1 {
            return false;
        }
        let bit = |k: usize| r >> k & 1 == 1;
        let (n, e, s, wst) = (bit(0), bit(2), bit(4), bit(6));
        if pass == 0 { !(e && s && (n || wst)) } else { !(n && wst && (e || s)) }
    };
    let everything: Vec<usize> = nonzero_indices(&p.px).collect();
    // The pixels removed in the last two sub-iterations, and a stamp per pixel against listing
    // one twice.
    let (mut last, mut before): (Vec<usize>, Vec<usize>) = (Vec::new(), Vec::new());
    let mut stamp = vec![0u32; p.px.len()];
    let mut candidates = Vec::new();
    for t in 0u32.. {
        let pass = (t % 2) as usize;
        candidates.clear();
        if t < 2 {
            candidates.extend_from_slice(&everything);
        } else {
            for &i in last.iter().chain(&before) {
                for j in [i - w - 1, i - w, i - w + 1, i - 1, i + 1, i + w - 1, i + w, i + w + 1] {
                    if p.px[j] != 0 && stamp[j] != t + 1 {
                        stamp[j] = t + 1;
                        candidates.push(j);
                    }
                }
            }
        }
        let doomed: Vec<usize> =
            candidates.iter().copied().filter(|&i| p.px[i] != 0 && removable(&p, i, pass)).collect();
        for &i in &doomed {
            p.px[i] = 0;
        }
        if t >= 1 && doomed.is_empty() && last.is_empty() {
            break;
        }
        before = std::mem::replace(&mut last, doomed);
    }
    let live: Vec<usize> = nonzero_indices(&p.px).collect();
    remove_corners_padded(&mut p, &live);
    p.into_mask(width, height)
}

/// Removes, in one raster-order pass, every pixel whose neighbours are connected to each other
/// without it and that is an L's corner or has three or more neighbours: the corners of 4-connected staircases, the doubled last pixel of a line
/// end, the knob a pruned spur leaves on its junction. Connectivity is kept.
pub fn remove_corners(mask: &Mask) -> Mask {
    let (width, height) = mask.dimensions();
    let mut p = Padded::new(mask);
    let live: Vec<usize> = nonzero_indices(&p.px).collect();
    remove_corners_padded(&mut p, &live);
    p.into_mask(width, height)
}

fn remove_corners_padded(p: &mut Padded, live: &[usize]) {
    let groups: [u32; 256] = std::array::from_fn(|r| neighbour_groups(r as u8));
    // Two edge neighbours at a right angle (N–E, E–S, S–W, W–N): the pixel is an L's corner.
    let corner = |r: u8| (0..4).any(|k| r >> (2 * k) & 1 == 1 && r >> ((2 * k + 2) % 8) & 1 == 1);
    for &i in live {
        let r = p.ring(i);
        // With two neighbours only an L's corner goes: a line's end pixel with two touching
        // neighbours would go too, then the next, and the line would unravel.
        let redundant = groups[r as usize] == 1 && (r.count_ones() >= 3 || (r.count_ones() == 2 && corner(r)));
        if redundant {
            p.px[i] = 0;
        }
    }
}

/// The 3-4 chamfer distance of every pixel to the nearest background pixel (outside the image
/// counts as background), in pixels (≈ Euclidean within 8 %); 0 on the background.
pub fn distance_to_background(mask: &Mask) -> Vec<f32> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let big = u32::MAX / 2;
    // One pixel of background around the image, so that every pixel has its neighbours to read.
    let pw = w + 2;
    let mut d = padded_copy(mask, |v| if v != 0 { big } else { 0u32 });
    for y in 1..=h {
        for x in 1..=w {
            let i = y * pw + x;
            if d[i] == 0 {
                continue;
            }
            let m = (d[i - 1] + 3).min(d[i - pw] + 3).min(d[i - pw - 1] + 4).min(d[i - pw + 1] + 4);
            d[i] = d[i].min(m);
        }
    }
    for y in (1..=h).rev() {
        for x in (1..=w).rev() {
            let i = y * pw + x;
            if d[i] == 0 {
                continue;
            }
            let m = (d[i + 1] + 3).min(d[i + pw] + 3).min(d[i + pw + 1] + 4).min(d[i + pw - 1] + 4);
            d[i] = d[i].min(m);
        }
    }
    unpadded(&d, w, h, |v| v as f32 / 3.0)
}

/// The indices of the non-zero bytes of `raw`, in order. Eight bytes are tested at once and a run
/// of zero words skipped: a centreline is a few percent of the image, and the graph's scan alone
/// (five graphs an analysis) ran byte by byte at ~4 % of a 384×512 skeleton request (`perf`).
pub(super) fn nonzero_indices(raw: &[u8]) -> impl Iterator<Item = usize> + '_ {
    const WORD: usize = 8;
    let words = raw.len() / WORD;
    let word = move |k: usize| u64::from_ne_bytes(raw[k * WORD..(k + 1) * WORD].try_into().expect("8 bytes"));
    (0..words)
        .filter(move |&k| word(k) != 0)
        .flat_map(move |k| (k * WORD..(k + 1) * WORD).filter(move |&i| raw[i] != 0))
        .chain((words * WORD..raw.len()).filter(move |&i| raw[i] != 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_non_zero_indices_are_those_of_a_byte_by_byte_scan() {
        for len in [0usize, 1, 7, 8, 9, 63, 64, 65, 1000] {
            for density in [0u64, 3, 40, 255] {
                let raw: Vec<u8> = (0..len as u64)
                    .map(|i| if (i * 2_654_435_761 + 17) % 256 < density { ((i % 254) + 1) as u8 } else { 0 })
                    .collect();
                let expected: Vec<usize> = raw.iter().enumerate().filter(|(_, v)| **v != 0).map(|(i, _)| i).collect();
                assert_eq!(nonzero_indices(&raw).collect::<Vec<_>>(), expected, "{len} bytes, density {density}");
            }
        }
    }

    fn mask(rows: &[&str]) -> Mask {
        Mask::from_fn(rows[0].len() as u32, rows.len() as u32, |x, y| {
            image::Luma([if rows[y as usize].as_bytes()[x as usize] == b'#' { 255 } else { 0 }])
        })
    }

    fn count(m: &Mask) -> usize {
        m.pixels().filter(|p| p[0] != 0).count()
    }

    #[test]
    fn a_leaf_s_ring_is_filled_the_sky_between_twigs_is_not() {
        // A pale wall (200); two rings of mask, 3 px thick round a 10 × 8 hole (80 px): the first
        // round a dark leaf (60 inside and under the ring), the second round the wall seen between
        // dark twigs (the ring 60, inside 200). A ring round a 2 × 2 hole, and a U open to the
        // bottom border, both over the leaf's colour.
        let (w, h) = (80u32, 40u32);
        let ring = |x0: u32, y0: u32, iw: u32, ih: u32, x: u32, y: u32| {
            (x0..x0 + iw + 6).contains(&x)
                && (y0..y0 + ih + 6).contains(&y)
                && !((x0 + 3..x0 + 3 + iw).contains(&x) && (y0 + 3..y0 + 3 + ih).contains(&y))
        };
        let inside = |x0: u32, y0: u32, iw: u32, ih: u32, x: u32, y: u32| {
            (x0 + 3..x0 + 3 + iw).contains(&x) && (y0 + 3..y0 + 3 + ih).contains(&y)
        };
        let u = |x: u32, y: u32| (60..76).contains(&x) && (25..40).contains(&y) && !((63..73).contains(&x) && y >= 28);
        let in_mask = |x, y| ring(2, 2, 10, 8, x, y) || ring(22, 2, 10, 8, x, y) || ring(44, 2, 2, 2, x, y) || u(x, y);
        let mask = Mask::from_fn(w, h, |x, y| image::Luma([if in_mask(x, y) { 255 } else { 0 }]));
        let photo = RgbImage::from_fn(w, h, |x, y| {
            let dark = in_mask(x, y)
                || inside(2, 2, 10, 8, x, y)
                || inside(44, 2, 2, 2, x, y)
                || (63..73).contains(&x) && y >= 28;
            image::Rgb(if dark { [50, 70, 40] } else { [200, 200, 200] })
        });
        let filled = fill_small_holes(mask.clone(), &photo, [30.0, 150.0]);
        let at = |m: &Mask, x, y| m.get_pixel(x, y)[0] != 0;
        assert!(at(&filled, 9, 8), "the leaf's inside is filled");
        assert!(!at(&filled, 29, 8), "the wall between the twigs stays a hole");
        assert!(!at(&filled, 47, 5), "a 4-px sliver is below min_hole_px");
        assert!(!at(&filled, 67, 35), "open to the border: not a hole");
        assert_eq!(count(&filled), count(&mask) + 80);
        assert_eq!(fill_small_holes(mask.clone(), &photo, [30.0, 79.0]), mask, "80 px is above max_hole_px");
        assert_eq!(fill_small_holes(mask.clone(), &photo, [30.0, 0.0]), mask, "0 fills none");
    }

    #[test]
    fn a_thick_bar_thins_to_one_pixel_line() {
        let bar = Mask::from_fn(40, 11, |x, y| {
            image::Luma([if (3..8).contains(&y) && (2..38).contains(&x) { 255 } else { 0 }])
        });
        let t = thin(&bar);
        for x in 6..34 {
            let column: Vec<u32> = (0..11).filter(|&y| t.get_pixel(x, y).0[0] != 0).collect();
            assert_eq!(column, vec![5], "column {x}");
        }
        // Every centreline pixel but the two ends has exactly two neighbours.
        let p = Padded::new(&t);
        let degrees: Vec<u32> = (0..p.px.len()).filter(|&i| p.px[i] != 0).map(|i| p.ring(i).count_ones()).collect();
        assert_eq!(degrees.iter().filter(|&&d| d == 1).count(), 2, "{degrees:?}");
        assert!(degrees.iter().all(|&d| d <= 2), "{degrees:?}");
    }

    /// Zhang–Suen as published (T. Y. Zhang, C. Y. Suen, *A fast parallel algorithm for thinning
    /// digital patterns*, CACM 27(3), 1984): every foreground pixel examined in every sub-iteration.
    fn zhang_suen_every_pixel(mask: &Mask) -> Mask {
        let (width, height) = mask.dimensions();
        let mut p = Padded::new(mask);
        loop {
            let mut changed = false;
            for pass in 0..2 {
                let doomed: Vec<usize> = (0..p.px.len())
                    .filter(|&i| p.px[i] != 0)
                    .filter(|&i| {
                        let r = p.ring(i);
                        let a = (0..8).filter(|&k| r >> k & 1 == 0 && r >> ((k + 1) % 8) & 1 == 1).count();
                        let bit = |k: usize| r >> k & 1 == 1;
                        let (n, e, s, w) = (bit(0), bit(2), bit(4), bit(6));
                        let keep = if pass == 0 { e && s && (n || w) } else { n && w && (e || s) };
                        (3..=6).contains(&r.count_ones()) && a == 1 && !keep
                    })
                    .collect();
                for &i in &doomed {
                    p.px[i] = 0;
                }
                changed |= !doomed.is_empty();
            }
            if !changed {
                break;
            }
        }
        let live: Vec<usize> = (0..p.px.len()).filter(|&i| p.px[i] != 0).collect();
        remove_corners_padded(&mut p, &live);
        p.into_mask(width, height)
    }

    #[test]
    fn thinning_by_the_boundary_gives_zhang_suen_on_blobs_meshes_and_noise() {
        let mut noise = crate::test_noise::SplitMix64::new(7);
        let shapes: Vec<Mask> = vec![
            Mask::from_fn(90, 70, |x, y| {
                image::Luma([255 * u8::from((x as i32 - 45).pow(2) + (y as i32 - 35).pow(2) < 900)])
            }),
            Mask::from_fn(90, 70, |x, y| image::Luma([255 * u8::from(x % 5 < 3 || y % 7 < 4)])),
            Mask::from_fn(90, 70, |_, _| image::Luma([255 * u8::from(noise.next_u64() % 3 != 0)])),
            Mask::from_pixel(64, 48, image::Luma([255])),
        ];
        for (k, m) in shapes.iter().enumerate() {
            assert_eq!(thin(m), zhang_suen_every_pixel(m), "shape {k}");
        }
    }

    #[test]
    fn staircase_corners_go_and_the_line_stays_connected() {
        let stairs = mask(&["##.....", ".##....", "..##...", "...##..", "....##."]);
        let t = thin(&stairs);
        assert_eq!(count(&t), 6, "a diagonal of five pixels and the last one is left");
        let (_, sizes) = label_components(&t, Connectivity::Eight);
        assert_eq!(sizes.len(), 2, "one piece");
    }

    #[test]
    fn hysteresis_by_runs_equals_the_pixel_reference() {
        let mut noise = crate::test_noise::SplitMix64::new(0x5eed);
        let mut weak_pieces_dropped = 0;
        for (w, h) in [(1, 1), (1, 30), (30, 1), (64, 48), (97, 61)] {
            // Smooth-ish random fields: a few pseudo-random bumps of several heights, plus noise,
            // so that some weak pieces have no strong pixel.
            let bumps: Vec<(f32, f32, f32, f32)> = (0..6)
                .map(|_| {
                    let (x, y) = (noise.below(u64::from(w)) as f32, noise.below(u64::from(h)) as f32);
                    (x, y, 1.0 + noise.below(8) as f32, 0.2 + 0.1 * noise.below(10) as f32)
                })
                .collect();
            let v = GrayF32::from_fn(w, h, |x, y| {
                let bump: f32 = bumps
                    .iter()
                    .map(|&(bx, by, r, a)| a * (-((x as f32 - bx).powi(2) + (y as f32 - by).powi(2)) / (r * r)).exp())
                    .sum();
                image::Luma([bump + 0.05 * noise.below(100) as f32 / 100.0])
            });
            for (level, low_ratio) in [(0.5, 0.5), (0.9, 0.3), (0.2, 1.0)] {
                let o = CentrelineOptions { low_ratio, min_hole_px: 0.0, max_hole_px: 0.0 };
                let want = hysteresis_mask_reference(&v, level, &o);
                assert_eq!(hysteresis_mask(&v, level, &o), want, "{w}×{h}");
                let weak = v.as_raw().iter().filter(|&&v| v > level * low_ratio).count();
                weak_pieces_dropped += usize::from(want.as_raw().iter().filter(|&&m| m != 0).count() < weak);
            }
        }
        assert!(weak_pieces_dropped > 0, "no case drops a weak piece: a mask kept whole would pass");
    }

    #[test]
    fn hysteresis_keeps_weak_pixels_touching_strong_ones() {
        let v = GrayF32::from_fn(10, 3, |x, y| {
            image::Luma([match (x, y) {
                (0..=4, 1) => 0.6,
                (5..=7, 1) => 0.3,
                (9, 1) => 0.3,
                _ => 0.0,
            }])
        });
        let m = hysteresis_mask(&v, 0.5, &CentrelineOptions { low_ratio: 0.5, min_hole_px: 0.0, max_hole_px: 0.0 });
        let row: Vec<bool> = (0..10).map(|x| m.get_pixel(x, 1).0[0] != 0).collect();
        assert_eq!(row, [true, true, true, true, true, true, true, true, false, false]);
    }

    #[test]
    fn chamfer_distance_of_a_bar_peaks_at_its_centre() {
        let bar = Mask::from_fn(20, 9, |_, y| image::Luma([if (2..7).contains(&y) { 255 } else { 0 }]));
        let d = distance_to_background(&bar);
        assert_eq!(d[4 * 20 + 10], 3.0);
        assert_eq!(d[2 * 20 + 10], 1.0);
        assert_eq!(d[0], 0.0);
    }

    #[test]
    fn chamfer_distance_is_the_3_4_distance_to_the_nearest_background_pixel() {
        // Brute force: 3·(max − min) + 4·min of |dx|, |dy| to every background pixel, the ring
        // outside the image included; the two passes give it exactly.
        let mut noise = crate::test_noise::SplitMix64::new(0xd157);
        for (w, h, density) in [(1u32, 1u32, 90u64), (1, 12, 90), (12, 1, 90), (23, 17, 85), (31, 29, 95)] {
            let m = Mask::from_fn(w, h, |_, _| image::Luma([if noise.below(100) < density { 255 } else { 0 }]));
            let d = distance_to_background(&m);
            let background: Vec<(i64, i64)> = (-1..=i64::from(h))
                .flat_map(|y| (-1..=i64::from(w)).map(move |x| (x, y)))
                .filter(|&(x, y)| {
                    x < 0 || y < 0 || x >= i64::from(w) || y >= i64::from(h) || m.get_pixel(x as u32, y as u32)[0] == 0
                })
                .collect();
            for y in 0..i64::from(h) {
                for x in 0..i64::from(w) {
                    let chamfer = |&(bx, by): &(i64, i64)| {
                        let (a, b) = ((bx - x).abs(), (by - y).abs());
                        3 * (a.max(b) - a.min(b)) + 4 * a.min(b)
                    };
                    let want = background.iter().map(chamfer).min().unwrap() as f32 / 3.0;
                    let want = if m.get_pixel(x as u32, y as u32)[0] == 0 { 0.0 } else { want };
                    assert_eq!(d[(y * i64::from(w) + x) as usize], want, "{w}×{h} at ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn neighbour_groups_counts_8_connected_runs() {
        assert_eq!(neighbour_groups(0), 0);
        assert_eq!(neighbour_groups(0b0000_0101), 1, "N and E touch diagonally");
        assert_eq!(neighbour_groups(0b0001_0001), 2, "N and S do not");
        assert_eq!(neighbour_groups(0b0101_0100), 1, "E, S, W: S touches both");
        assert_eq!(neighbour_groups(0b0010_1001), 3, "N, SE, SW: a Y");
    }
}
