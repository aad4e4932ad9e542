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
pub fn remove_small_components(mask: &Mask, options: &SizeFilterOptions) -> Mask {
    let (labels, sizes) = label_components(mask, options.connectivity);
    let data =
        labels.iter().map(|&l| if l != 0 && sizes[l as usize] >= options.min_area_px { 255 } else { 0 }).collect();
    Mask::from_raw(mask.width(), mask.height(), data).expect("one value per pixel")
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn labels_count_sizes() {
        let m = mask_from_ascii(&["#.#", "#.#", "..#"]);
        let (labels, sizes) = label_components(&m, Connectivity::Eight);
        assert_eq!(sizes, vec![0, 2, 3]);
        assert_eq!(labels[0], 1);
        assert_eq!(labels[2], 2);
    }
}
