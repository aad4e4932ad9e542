//! Plant structure: a plant's branches form a tree that grows from its stem, so a straight line
//! that is not attached to that tree is not a branch of it.
//!
//! A branch *grows from* another when one of its ends (its base) lies within
//! [`TreeOptions::attach_px`] of the other's segment (or the branch, extended beyond its base by
//! up to six times that, comes within half that of it), its other end (its tip) does not, and the tip is
//! not below the base by more than a quarter of the branch's length (stems and branches grow up or
//! sideways; a line hanging from a pot rim is the pot's side). The stem is the branch that most
//! others grow from (ties: the longer), and the plant is every branch reached from it by growing
//! from a branch already in it. Shelves, table edges and door frames are crossed by branches or
//! touch them with their middles, not with their ends, and pot rims and sides grow from nothing of
//! the plant, so they fall outside; so do lines along a leaf that cross a branch.
//!
//! When no branch grows from any other (one straight stem, or nothing plant-like found), there is
//! no structure to judge by and every branch is kept.
//!
//! Reference: the tree (skeleton graph) model of plant architecture used by plant phenotyping
//! pipelines, e.g. Bucksch et al., *Image-based high-throughput field phenotyping of crop roots*,
//! Plant Physiology 166(2), 470–486, 2014, and Prusinkiewicz & Lindenmayer, *The Algorithmic Beauty
//! of Plants*, Springer, 1990, ch. 1 (branching structures).

use super::branches::Branch;
use super::definitions::Point;

/// Tunables of [`plant_tree`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreeOptions {
    /// A branch's base must lie within this distance (pixels) of the branch it grows from;
    /// 0 switches the structure test off (the paper keeps every line).
    pub attach_px: f64,
}

/// Largest drop of a tip below its base, as a share of the branch's length.
const MAX_DROOP: f64 = 0.25;

/// How far a base may stop short of its parent along the branch's own direction, as a multiple of
/// `attach_px`: near a junction the vesselness is low (the Hessian there is not line-like), and a
/// leaf lying across a branch near the stem breaks its pixels, so a branch's segment often starts
/// away from the stem, pointing at it. Harness (`examples/tune.rs`, seeds 1, 3, 7, 11 × 40 scenes
/// × 3 lights, mean exact-count rate): 2 → 0.812, 4 → 0.869, 5 → 0.881, 6 → 0.887, 7 → 0.881,
/// unlimited → 0.842 (a stem then reaches down to the pot's bottom edge, and the pot joins the plant).
const REACH: f64 = 6.0;

/// Whether `child` grows from `parent` (module doc).
fn grows_from(child: &Branch, parent: &Branch, attach_px: f64) -> bool {
    let d_start = child.start.distance_to_segment(parent.start, parent.end);
    let d_end = child.end.distance_to_segment(parent.start, parent.end);
    let ((base, d_base), (tip, d_tip)) = if d_start <= d_end {
        ((child.start, d_start), (child.end, d_end))
    } else {
        ((child.end, d_end), (child.start, d_start))
    };
    // Image y grows downwards: a tip below the base has the larger y.
    if d_tip <= attach_px || tip.y - base.y > MAX_DROOP * child.length_px() {
        return false;
    }
    if d_base <= attach_px {
        return true;
    }
    // Does the branch, extended beyond its base, run into the parent (within half the distance)?
    let length = child.length_px();
    if length == 0.0 {
        return false;
    }
    let (ux, uy) = ((base.x - tip.x) / length, (base.y - tip.y) / length);
    let steps = (REACH * attach_px).ceil() as usize;
    (1..=steps).any(|k| {
        let p = Point::new(base.x + ux * k as f64, base.y + uy * k as f64);
        p.distance_to_segment(parent.start, parent.end) <= attach_px / 2.0
    })
}

/// Indices (ascending) of the branches that form the plant (module doc). With `attach_px` = 0, or
/// when no branch grows from another, every index.
pub fn plant_tree(branches: &[Branch], options: &TreeOptions) -> Vec<usize> {
    let all: Vec<usize> = (0..branches.len()).collect();
    if options.attach_px <= 0.0 || branches.len() < 2 {
        return all;
    }
    let n = branches.len();
    let edge: Vec<Vec<bool>> = (0..n)
        .map(|c| (0..n).map(|p| c != p && grows_from(&branches[c], &branches[p], options.attach_px)).collect())
        .collect();
    let children = |p: usize| (0..n).filter(|&c| edge[c][p]).count();
    let root = (0..n)
        .max_by(|&a, &b| {
            children(a)
                .cmp(&children(b))
                .then(branches[a].length_px().total_cmp(&branches[b].length_px()))
                .then(b.cmp(&a))
        })
        .expect("at least two branches");
    if children(root) == 0 {
        return all;
    }
    let mut inside = vec![false; n];
    inside[root] = true;
    loop {
        let grown: Vec<usize> = (0..n).filter(|&c| !inside[c] && (0..n).any(|p| inside[p] && edge[c][p])).collect();
        if grown.is_empty() {
            break;
        }
        for c in grown {
            inside[c] = true;
        }
    }
    (0..n).filter(|&i| inside[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::branches::normal_form;

    fn branch(a: (f64, f64), b: (f64, f64)) -> Branch {
        let (start, end) = (Point::new(a.0, a.1), Point::new(b.0, b.1));
        let (theta_deg, rho_px) = normal_form(start, end).unwrap();
        Branch::line(theta_deg, rho_px, start, end, start.distance(end) as u32)
    }

    const ON: TreeOptions = TreeOptions { attach_px: 8.0 };

    #[test]
    fn keeps_the_stem_and_what_grows_from_it() {
        let stem = branch((100.0, 400.0), (105.0, 100.0));
        let left = branch((102.0, 300.0), (40.0, 220.0));
        let right = branch((104.0, 200.0), (180.0, 150.0));
        // A branch of a branch.
        let twig = branch((70.0, 260.0), (60.0, 200.0));
        let shelf = branch((0.0, 250.0), (300.0, 250.0));
        let rim = branch((60.0, 402.0), (150.0, 402.0));
        let pot_side = branch((60.0, 404.0), (70.0, 480.0));
        let leaf_across = branch((90.0, 120.0), (125.0, 110.0));
        let all = [shelf, stem, left, rim, right, pot_side, twig, leaf_across];
        assert_eq!(plant_tree(&all, &ON), vec![1, 2, 4, 6]);
    }

    #[test]
    fn off_or_without_structure_keeps_everything() {
        let a = branch((0.0, 0.0), (100.0, 0.0));
        let b = branch((0.0, 50.0), (100.0, 50.0));
        assert_eq!(plant_tree(&[a.clone(), b.clone()], &ON), vec![0, 1]);
        let stem = branch((100.0, 400.0), (105.0, 100.0));
        let side = branch((102.0, 300.0), (40.0, 220.0));
        assert_eq!(plant_tree(&[a, stem, side], &TreeOptions { attach_px: 0.0 }), vec![0, 1, 2]);
        assert_eq!(plant_tree(&[], &ON), Vec::<usize>::new());
    }

    #[test]
    fn a_branch_pointing_at_the_stem_may_stop_short_of_it() {
        // attach 8 → reach 6 × 8 = 48 px along the branch's own direction.
        let stem = branch((100.0, 400.0), (100.0, 100.0));
        let near = branch((140.0, 300.0), (240.0, 250.0)); // base ≈ 40 px short, pointing at the stem
        let far = branch((160.0, 200.0), (260.0, 150.0)); // ≈ 60 px short
        let parallel = branch((130.0, 150.0), (130.0, 110.0)); // beside the stem, pointing along it
        assert_eq!(plant_tree(&[stem, near, far, parallel], &ON), vec![0, 1]);
    }

    #[test]
    fn a_hanging_line_does_not_grow_from_its_top() {
        let stem = branch((100.0, 400.0), (100.0, 100.0));
        let up = branch((100.0, 300.0), (160.0, 250.0));
        let down = branch((100.0, 250.0), (150.0, 330.0));
        assert_eq!(plant_tree(&[stem, up, down], &ON), vec![0, 1]);
    }
}
