//! Size filter: removes connected components with fewer than `min_area_px` pixels.
//!
//! Reference: MATLAB `bwareaopen(BW, P)` — keeps components with **at least** `P` pixels, 8-connected
//! in 2-D by default (unlike scikit-image's `remove_small_objects`, which removes those `≤ max_size`
//! with 4-connectivity by default).

use super::definitions::{Connectivity, Mask};

/// Tunables of [`remove_small_components`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SizeFilterOptions {
    /// Components with at least this many pixels are kept (inclusive bound).
    pub min_area_px: u32,
    /// Pixel adjacency.
    pub connectivity: Connectivity,
}

/// Labels the foreground of `mask`: `0` for background, `1..=n` for components in raster order of
/// their first pixel. Returns the labels and each component's pixel count (index 0 unused).
pub fn label_components(mask: &Mask, connectivity: Connectivity) -> (Vec<u32>, Vec<u32>) {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let fg = mask.as_raw();
    let mut labels = vec![0u32; w * h];
    let mut sizes = vec![0u32];
    let mut stack: Vec<usize> = Vec::new();
    let offsets: &[(isize, isize)] = match connectivity {
        Connectivity::Four => &[(-1, 0), (1, 0), (0, -1), (0, 1)],
        Connectivity::Eight => &[(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)],
    };
    for start in 0..w * h {
        if fg[start] == 0 || labels[start] != 0 {
            continue;
        }
        let label = sizes.len() as u32;
        let mut size = 0u32;
        labels[start] = label;
        stack.push(start);
        while let Some(i) = stack.pop() {
            size += 1;
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            for &(dx, dy) in offsets {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                    continue;
                }
                let j = ny as usize * w + nx as usize;
                if fg[j] != 0 && labels[j] == 0 {
                    labels[j] = label;
                    stack.push(j);
                }
            }
        }
        sizes.push(size);
    }
    (labels, sizes)
}

/// MATLAB `bwareaopen`: the mask with only the components of at least `min_area_px` pixels.
///
/// Works on runs ([`RunComponents`]) rather than pixels: each component's size is the sum of its
/// runs' lengths, and the runs of the components kept are written back. Masks are sparse, so this
/// touches each foreground run a few times instead of every pixel's neighbours; the components,
/// hence the result, are those of [`label_components`] (tested against
/// [`remove_small_components_reference`]).
pub fn remove_small_components(mask: &Mask, options: &SizeFilterOptions) -> Mask {
    let components = RunComponents::new(mask, options.connectivity);
    let mut size = vec![0u32; components.runs.len()];
    for (r, &(start, end)) in components.runs.iter().enumerate() {
        size[components.root[r] as usize] += end - start;
    }
    components.mask(|root| size[root] >= options.min_area_px)
}

/// The foreground of a mask as runs (maximal horizontal stretches) joined into its connected
/// components: each run is joined (union–find) with the runs of the row above it touches under
/// the connectivity. The components are those of [`label_components`].
#[derive(Debug, Clone)]
pub struct RunComponents {
    /// The mask's width and height.
    pub dimensions: (u32, u32),
    /// Runs `[start, end)` of the whole mask in raster order.
    pub runs: Vec<(u32, u32)>,
    /// `row_first[y]..row_first[y + 1]` are row y's runs.
    pub row_first: Vec<usize>,
    /// Each run's component, named by the index of its first run.
    pub root: Vec<u32>,
}

impl RunComponents {
    /// The runs and components of `mask`'s foreground (non-zero pixels).
    pub fn new(mask: &Mask, connectivity: Connectivity) -> RunComponents {
        let (w, h) = (mask.width() as usize, mask.height() as usize);
        let mut runs: Vec<(u32, u32)> = Vec::new();
        let mut row_first = Vec::with_capacity(h + 1);
        if w > 0 {
            // `as_raw` may hold more than the image (`from_raw` accepts a longer buffer).
            for row in mask.as_raw()[..w * h].chunks_exact(w) {
                row_first.push(runs.len());
                push_runs(row, &mut runs);
            }
        }
        row_first.resize(h, runs.len());
        row_first.push(runs.len());
        // Under 8-connectivity a run touches those of the row above that overlap it widened by one.
        let reach = u32::from(connectivity == Connectivity::Eight);
        let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
        for y in 1..h {
            let (above, here) = (row_first[y - 1]..row_first[y], row_first[y]..row_first[y + 1]);
            let mut a = above.start;
            for r in here {
                let (start, end) = runs[r];
                // Runs above that end before this one starts (less the reach) touch no later run either.
                while a < above.end && runs[a].1 + reach <= start {
                    a += 1;
                }
                let mut k = a;
                while k < above.end && runs[k].0 < end + reach {
                    union(&mut parent, r, k);
                    k += 1;
                }
            }
        }
        let root = (0..runs.len()).map(|r| find(&mut parent, r) as u32).collect();
        RunComponents { dimensions: mask.dimensions(), runs, row_first, root }
    }

    /// Every run as `(row, run index)`, in raster order.
    pub fn row_runs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.row_first.windows(2).enumerate().flat_map(|(y, w)| (w[0]..w[1]).map(move |r| (y, r)))
    }

    /// Per pixel of the source mask, its component's root plus one, 0 on the background: labels
    /// like [`label_components`]'s, numbered otherwise.
    pub fn labels(&self) -> Vec<u32> {
        let (w, h) = (self.dimensions.0 as usize, self.dimensions.1 as usize);
        let mut labels = vec![0u32; w * h];
        for (y, r) in self.row_runs() {
            let (start, end) = self.runs[r];
            labels[y * w + start as usize..y * w + end as usize].fill(self.root[r] + 1);
        }
        labels
    }

    /// A mask of the source mask's size holding the runs of the components whose root `keep`
    /// accepts, 255, else 0.
    pub fn mask(&self, keep: impl Fn(usize) -> bool) -> Mask {
        let (width, height) = self.dimensions;
        let (w, h) = (width as usize, height as usize);
        let mut out = vec![0u8; w * h];
        for (y, r) in self.row_runs().filter(|&(_, r)| keep(self.root[r] as usize)) {
            let (start, end) = self.runs[r];
            out[y * w + start as usize..y * w + end as usize].fill(255);
        }
        Mask::from_raw(width, height, out).expect("one value per pixel")
    }
}

/// The runs `[start, end)` of non-zero values in `row`, appended to `runs`. All-zero stretches are
/// skipped 16 bytes at a time (a vectorised test).
pub(super) fn push_runs(row: &[u8], runs: &mut Vec<(u32, u32)>) {
    const SKIP: usize = 16;
    let mut x = 0;
    while x < row.len() {
        if row[x] == 0 {
            if x % SKIP == 0 && row.len() - x >= SKIP && row[x..x + SKIP].iter().all(|&v| v == 0) {
                x += SKIP;
            } else {
                x += 1;
            }
            continue;
        }
        let start = x;
        while x < row.len() && row[x] != 0 {
            x += 1;
        }
        runs.push((start as u32, x as u32));
    }
}

/// The root of `i`'s set, halving the path on the way.
pub(super) fn find(parent: &mut [u32], mut i: usize) -> usize {
    while parent[i] as usize != i {
        let grand = parent[parent[i] as usize];
        parent[i] = grand;
        i = grand as usize;
    }
    i
}

/// Joins the sets of `a` and `b` (the smaller root index becomes the root).
pub(super) fn union(parent: &mut [u32], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi] = lo as u32;
}

/// [`remove_small_components`] from [`label_components`], pixel by pixel: the reference.
pub fn remove_small_components_reference(mask: &Mask, options: &SizeFilterOptions) -> Mask {
    let (labels, sizes) = label_components(mask, options.connectivity);
    let data =
        labels.iter().map(|&l| if l != 0 && sizes[l as usize] >= options.min_area_px { 255 } else { 0 }).collect();
    Mask::from_raw(mask.width(), mask.height(), data).expect("one value per pixel")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_noise::SplitMix64;

    fn mask_from_ascii(rows: &[&str]) -> Mask {
        let w = rows[0].len() as u32;
        let data = rows.iter().flat_map(|r| r.bytes().map(|b| if b == b'#' { 255 } else { 0 })).collect();
        Mask::from_raw(w, rows.len() as u32, data).unwrap()
    }

    fn ascii(mask: &Mask) -> Vec<String> {
        mask.rows().map(|r| r.map(|p| if p.0[0] != 0 { '#' } else { '.' }).collect()).collect()
    }

    #[test]
    fn diagonal_neighbours_join_with_eight_connectivity_only() {
        let m = mask_from_ascii(&["#...", ".#..", "..#.", "...."]);
        let eight = SizeFilterOptions { min_area_px: 3, connectivity: Connectivity::Eight };
        let four = SizeFilterOptions { min_area_px: 3, connectivity: Connectivity::Four };
        assert_eq!(ascii(&remove_small_components(&m, &eight)), vec!["#...", ".#..", "..#.", "...."]);
        assert_eq!(ascii(&remove_small_components(&m, &four)), vec!["....", "....", "....", "...."]);
    }

    #[test]
    fn bound_is_inclusive() {
        let m = mask_from_ascii(&["##..#", "#...#", "....."]);
        let keep3 = SizeFilterOptions { min_area_px: 3, connectivity: Connectivity::Eight };
        assert_eq!(ascii(&remove_small_components(&m, &keep3)), vec!["##...", "#....", "....."]);
        let keep0 = SizeFilterOptions { min_area_px: 0, connectivity: Connectivity::Eight };
        assert_eq!(remove_small_components(&m, &keep0), m);
    }

    #[test]
    fn runs_equal_the_pixel_reference() {
        // Pseudo-random masks of several densities and shapes, odd values as foreground too.
        let mut rng = SplitMix64::new(0x9E37_79B9);
        for (w, h, density) in
            [(1, 1, 50), (1, 40, 50), (40, 1, 50), (17, 5, 30), (64, 48, 10), (97, 61, 45), (200, 150, 20)]
        {
            let data = (0..w * h)
                .map(|_| {
                    let v = rng.next_u64();
                    if v % 100 < density { (v >> 8) as u8 | 1 } else { 0 }
                })
                .collect();
            let m = Mask::from_raw(w, h, data).unwrap();
            for connectivity in [Connectivity::Four, Connectivity::Eight] {
                for min_area_px in [0, 1, 2, 5, 50] {
                    let o = SizeFilterOptions { min_area_px, connectivity };
                    assert_eq!(
                        remove_small_components(&m, &o),
                        remove_small_components_reference(&m, &o),
                        "{w}×{h} {o:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_buffer_longer_than_the_image_is_read_as_the_image() {
        // `from_raw` accepts a longer buffer; the pixels past width × height are not the image's.
        let m = Mask::from_raw(2, 1, vec![0, 0, 255, 255]).unwrap();
        let o = SizeFilterOptions { min_area_px: 1, connectivity: Connectivity::Eight };
        assert_eq!(remove_small_components(&m, &o).as_raw(), &[0, 0]);
    }

    #[test]
    fn run_labels_name_the_same_components() {
        let mut rng = SplitMix64::new(0x1abe1);
        for (w, h, density) in [(1, 1, 50), (1, 40, 50), (40, 1, 50), (97, 61, 45), (200, 150, 8)] {
            let data = (0..w * h).map(|_| if rng.next_u64() % 100 < density { 255 } else { 0 }).collect();
            let m = Mask::from_raw(w, h, data).unwrap();
            let (want, _) = label_components(&m, Connectivity::Eight);
            let got = RunComponents::new(&m, Connectivity::Eight).labels();
            // One to one: the same pixels share a label in both, and background is 0 in both.
            let mut pairs = std::collections::HashMap::new();
            let mut back = std::collections::HashMap::new();
            for (&a, &b) in want.iter().zip(&got) {
                assert_eq!(a == 0, b == 0, "{w}×{h}");
                assert_eq!(*pairs.entry(a).or_insert(b), b, "{w}×{h}");
                assert_eq!(*back.entry(b).or_insert(a), a, "{w}×{h}");
            }
        }
    }

    #[test]
    fn labels_count_sizes() {
        let m = mask_from_ascii(&["#.#", "#.#", "..#"]);
        let (labels, sizes) = label_components(&m, Connectivity::Eight);
        assert_eq!(sizes, vec![0, 2, 3]);
        assert_eq!(labels[0], 1);
        assert_eq!(labels[2], 2);
    }
}
