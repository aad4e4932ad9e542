//! The skeleton model (DESIGN.md §5.4): curved branches and their hierarchy, traced along the
//! vesselness's centrelines instead of fitted as straight Hough lines.
//!
//! Steps, one module each: [`background`] (the grey it filters: a green background lifted away
//! from the wood in front of it, before the vesselness), [`centreline`] (hysteresis mask, its
//! small holes filled if asked, thinning, local width) → [`graph`] (tips, junctions and paths;
//! spurs pruned, gaps bridged) → [`hierarchy`] (a base per piece, the continuation rule at forks,
//! order and parent, paths cut where they fold back) → [`simplify`] (polylines) → [`evidence`]
//! (what is straight and man-made, or too small, is not a branch; a path that is a ridge over a
//! stretch and a step edge before or after it is cut at the stretch's ends; a path cut at a
//! corner is judged whole too).
//! [`trace_branches`] runs them in order.

pub mod background;
pub mod centreline;
pub mod evidence;
pub mod graph;
pub mod hierarchy;
pub mod simplify;

use std::collections::HashMap;

use image::RgbImage;

use super::branches::{Branch, normal_form};
use super::components::{SizeFilterOptions, remove_small_components};
use super::definitions::{GrayF32, Mask, Point};
use super::error::PipelineError;
use background::BackgroundOptions;
use centreline::CentrelineOptions;
use evidence::EvidenceOptions;
use graph::{GraphOptions, NodeKind, SkeletonGraph};
use hierarchy::HierarchyOptions;

/// Every tunable of the skeleton model; lengths are pixels of the analysed image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkeletonOptions {
    /// The photo the vesselness and the evidence read: its green background lifted.
    pub background: BackgroundOptions,
    /// Hysteresis binarisation.
    pub centreline: CentrelineOptions,
    /// Spur pruning and gap bridging.
    pub graph: GraphOptions,
    /// Continuation at forks.
    pub hierarchy: HierarchyOptions,
    /// What is not a branch.
    pub evidence: EvidenceOptions,
}

impl SkeletonOptions {
    /// The same options with every length in pixels multiplied by `factor` (widths and shares are
    /// relative already): for an analysed image `factor` times the size the values were chosen at.
    pub fn scaled(&self, factor: f64) -> SkeletonOptions {
        let mut o = *self;
        let px = |v: f64| (v * factor).max(1.0);
        o.background.radius_px = px(o.background.radius_px);
        o.centreline.min_hole_px *= factor * factor;
        o.centreline.max_hole_px *= factor * factor;
        o.graph.spur_min_px = px(o.graph.spur_min_px);
        o.graph.bridge_px = px(o.graph.bridge_px);
        o.hierarchy.max_junction_px = px(o.hierarchy.max_junction_px);
        let pixels = |v: usize| (v as f64 * factor).round().max(3.0) as usize;
        o.hierarchy.tangent_px = pixels(o.hierarchy.tangent_px);
        o.hierarchy.direction_px = pixels(o.hierarchy.direction_px);
        o.evidence.man_made_px = px(o.evidence.man_made_px);
        o.evidence.border_px = px(o.evidence.border_px);
        o.evidence.min_branch_px = px(o.evidence.min_branch_px);
        o.evidence.min_tree_px = px(o.evidence.min_tree_px);
        o.evidence.leaf_width_px = px(o.evidence.leaf_width_px);
        o.evidence.lone_pole_px = px(o.evidence.lone_pole_px);
        o.evidence.ridge_prefix_px = px(o.evidence.ridge_prefix_px);
        o.evidence.wire_width_px = px(o.evidence.wire_width_px);
        o
    }
}

/// The evidence's verdict on traced paths ([`evidence`]), with what it read.
struct Judged {
    /// Each path's simplified polyline.
    polylines: Vec<Vec<Point>>,
    /// Each path's length along its pixels.
    length: Vec<f64>,
    /// Each path's mean width.
    mean_width: Vec<f64>,
    /// Whether a traced path of branch length that is not a wire ([`evidence::is_wire`]) grows
    /// from each path (kept or not: a stem's leaves may all go).
    has_child: Vec<bool>,
    /// Whether each path is long enough, not man-made, not an edge, not a wire (judged when the
    /// `centreline` the paths were traced on is given), not a leaf, and `allowed`.
    keep: Vec<bool>,
    /// Whether each path passes all of those but the step-edge rule ([`evidence::is_edge`]).
    edge_only: Vec<bool>,
}

impl Judged {
    // The traced paths, what they were traced on (photo, widths, centreline) and what is known of
    // them already (tails, `allowed`): one verdict's inputs, used together at three call sites.
    #[allow(clippy::too_many_arguments)]
    fn new(
        traced: &[hierarchy::TracedBranch],
        photo: &RgbImage,
        width: &[f32],
        stride: usize,
        ev: &EvidenceOptions,
        centreline: Option<&Mask>,
        tails: &[bool],
        allowed: impl Fn(usize) -> bool,
    ) -> Judged {
        let polylines: Vec<Vec<Point>> = traced.iter().map(|t| simplify::polyline(&t.pixels)).collect();
        let length: Vec<f64> = traced.iter().map(|t| graph::path_length(&t.pixels)).collect();
        let mean_width: Vec<f64> = traced.iter().map(|t| hierarchy::mean_width(&t.pixels, width, stride)).collect();
        let wire: Vec<bool> = (0..traced.len())
            .map(|k| {
                // A shorter path goes by the length rule and is no branch of its parent either.
                length[k] >= ev.min_branch_px
                    && centreline.is_some_and(|c| evidence::is_wire(&polylines[k], c, mean_width[k], ev))
            })
            .collect();
        let mut has_child = vec![false; traced.len()];
        // A wire is no branch of the pole it leaves, nor the outline cut off a ridge
        // ([`trim_edge_tails`]: `tails`) of the ridge.
        for k in (0..traced.len())
            .filter(|&k| length[k] >= ev.min_branch_px && !wire[k] && !tails.get(k).is_some_and(|&t| t))
        {
            if let Some(q) = traced[k].parent {
                has_child[q] = true;
            }
        }
        // A branch is narrower than the one it grows from; a blade on its petiole is not
        // (`EvidenceOptions::leaf_width_px`).
        let is_leaf = |k: usize| {
            !has_child[k]
                && mean_width[k] >= ev.leaf_width_px
                && length[k] < ev.leaf_aspect * mean_width[k]
                && traced[k].parent.is_some_and(|q| mean_width[k] > mean_width[q])
        };
        let (keep, edge_only) = (0..traced.len())
            .map(|k| {
                let passes = allowed(k)
                    && !wire[k]
                    && length[k] >= ev.min_branch_px.max(ev.min_aspect * mean_width[k])
                    && !evidence::is_man_made(&polylines[k], photo, mean_width[k], has_child[k], ev)
                    && !is_leaf(k);
                let edge = passes && evidence::is_edge(&polylines[k], photo, mean_width[k], ev);
                (passes && !edge, edge)
            })
            .unzip();
        Judged { polylines, length, mean_width, has_child, keep, edge_only }
    }
}

/// The branches that stay of `traced` (parents before children, `length` along each), given the
/// evidence's verdict `keep` on each and whether a traced path of branch length grows from each
/// (`has_child`): with each kept branch's nearest kept ancestor and its order among the kept. Trees of kept branches
/// shorter than `min_tree_px` in all go (clutter), and so does a path standing alone that
/// `is_lone_pole` says is a pole: no kept parent, and nothing of branch length growing from it,
/// directly or through paths that were dropped. A kept branch's parent is always kept.
fn kept_hierarchy(
    traced: &[hierarchy::TracedBranch],
    length: &[f64],
    mut keep: Vec<bool>,
    has_child: &[bool],
    min_tree_px: f64,
    is_lone_pole: impl Fn(usize) -> bool,
) -> (Vec<bool>, Vec<Option<usize>>, Vec<u32>) {
    let mut parent: Vec<Option<usize>> = vec![None; traced.len()];
    let mut order = vec![0u32; traced.len()];
    let mut root: Vec<usize> = (0..traced.len()).collect();
    for k in 0..traced.len() {
        let mut p = traced[k].parent;
        while let Some(q) = p {
            if keep[q] {
                break;
            }
            p = traced[q].parent;
        }
        parent[k] = p;
        order[k] = p.map_or(0, |q| order[q] + 1);
        root[k] = p.map_or(k, |q| root[q]);
    }
    let mut tree_length: HashMap<usize, f64> = HashMap::new();
    for k in (0..traced.len()).filter(|&k| keep[k]) {
        *tree_length.entry(root[k]).or_default() += length[k];
    }
    for k in 0..traced.len() {
        keep[k] = keep[k] && tree_length[&root[k]] >= min_tree_px;
    }
    let mut kept_below = vec![false; traced.len()];
    for k in (0..traced.len()).filter(|&k| keep[k]) {
        if let Some(q) = parent[k] {
            kept_below[q] = true;
        }
    }
    for k in 0..traced.len() {
        if keep[k] && parent[k].is_none() && !has_child[k] && !kept_below[k] && is_lone_pole(k) {
            keep[k] = false;
        }
    }
    (keep, parent, order)
}

/// The kept paths (`keep`, with each one's nearest kept ancestor `parent`; parents before children)
/// that are the ground a tree stands on ([`evidence::is_ground_line`], read over `reach_px`): each
/// passes under the foot of a kept tree's stem, of its own tree or of one no shorter in all (a
/// twig broken off a scaffold by a gap does not take the scaffold it stands on with it), and
/// nothing else of that tree, nor of what grows from the path, lies lower than the foot (by more
/// than the stem's width): a plant does not reach below the ground it stands on, while scaffolds
/// leaving a trunk level to both sides, where the trunk below them was not traced (painted white
/// on a dark-ridge pass), have the tree's lower branches hanging below them.
fn ground_lines(
    traced: &[hierarchy::TracedBranch],
    length: &[f64],
    mean_width: &[f64],
    keep: &[bool],
    parent: &[Option<usize>],
    reach_px: usize,
    ev: &EvidenceOptions,
) -> Vec<usize> {
    if !(0.0..).contains(&ev.ground_tilt_deg) {
        return Vec::new();
    }
    let mut root: Vec<usize> = (0..traced.len()).collect();
    for k in 0..traced.len() {
        root[k] = parent[k].map_or(k, |q| root[q]);
    }
    let mut tree_length = vec![0.0; traced.len()];
    for k in (0..traced.len()).filter(|&k| keep[k]) {
        tree_length[root[k]] += length[k];
    }
    let lowest: Vec<u32> = traced.iter().map(|t| t.pixels.iter().map(|p| p[1]).max().unwrap_or(0)).collect();
    let grows_from = |j: usize, k: usize| {
        let mut p = parent[j];
        while let Some(q) = p {
            if q == k {
                return true;
            }
            p = parent[q];
        }
        false
    };
    // Only a tree's stem: a cane rising from a cordon that the hierarchy walked first (the vine's
    // trunk below it not traced) is a branch of what it stands on, and so is a stem whose base
    // is at one end of a pot's rim (what was asked at first: vine length recall −0.013..−0.030
    // on three tuning seeds).
    (0..traced.len())
        .filter(|&k| {
            keep[k]
                && (0..traced.len()).any(|q| {
                    let foot = f64::from(traced[q].pixels[0][1]) + mean_width[q].max(2.0);
                    q != k
                        && keep[q]
                        && parent[q].is_none()
                        && (root[k] == root[q] || tree_length[root[q]] >= tree_length[root[k]])
                        && evidence::is_ground_line(&traced[k].pixels, &traced[q].pixels, mean_width[q], reach_px, ev)
                        && (0..traced.len()).all(|j| {
                            j == k
                                || !keep[j]
                                || !(root[j] == root[q] || grows_from(j, k))
                                || f64::from(lowest[j]) <= foot
                        })
                })
        })
        .collect()
}

/// `traced` with each path that only the step-edge rule drops ([`evidence::is_edge`]) cut at the
/// ends of its stretch along a ridge ([`evidence::ridge_run`]) when that is at least
/// `ridge_prefix_px` long (and the length rules' minimum): each part grows from the one before it,
/// and all are judged on their own; returned with whether each path is such a later part (no
/// branch of the part before: a pole running onto a frame's edge does not gain a branch by the
/// cut), and, when nothing was cut, the verdict it read on them (every path allowed). A cane
/// running up into a vine's leaves and round a leaf's outline, a side branch ending in a blade's
/// edge, a twig traced from the outline of a leaf at its base, a root along a case's edge: judged
/// whole, the wood went with the outline.
fn trim_edge_tails(
    traced: Vec<hierarchy::TracedBranch>,
    photo: &RgbImage,
    centreline: &Mask,
    width: &[f32],
    stride: usize,
    ev: &EvidenceOptions,
) -> (Vec<hierarchy::TracedBranch>, Vec<bool>, Option<Judged>) {
    if ev.ridge_prefix_px.is_infinite() || ev.max_edge_share >= 1.0 {
        let n = traced.len();
        return (traced, vec![false; n], None);
    }
    let judged = Judged::new(&traced, photo, width, stride, ev, Some(centreline), &[], |_| true);
    // Each path's cuts, pixel indices from its base: before and after its ridge stretch.
    let cuts: Vec<Vec<usize>> = (0..traced.len())
        .map(|k| {
            let w = judged.mean_width[k];
            let min_px = ev.ridge_prefix_px.max(ev.min_branch_px).max(ev.min_aspect * w);
            let n = traced[k].pixels.len();
            judged.edge_only[k]
                .then(|| evidence::ridge_run(&traced[k].pixels, photo, w, min_px, ev))
                .flatten()
                .map_or_else(Vec::new, |(start, end)| [start, end].into_iter().filter(|&c| c > 0 && c < n).collect())
        })
        .collect();
    if cuts.iter().all(Vec::is_empty) {
        let n = traced.len();
        return (traced, vec![false; n], Some(judged));
    }
    // `split_paths` asks again of what is left beyond each cut.
    let (pieces, origin) = hierarchy::split_paths(&traced, |k, rest| {
        let done = traced[k].pixels.len() - rest.len();
        cuts[k].iter().find(|&&c| c > done).map(|&c| c - done)
    });
    // Only a cut path has several pieces, from its base on: each after the first is a later part.
    let tails = (0..pieces.len()).map(|i| i > 0 && origin[i - 1] == origin[i]).collect();
    (pieces, tails, None)
}

/// Counts over the traced structure (DESIGN.md §4a `structure`, less what the branches give).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StructureCounts {
    /// Free ends of the kept branches.
    pub tips: usize,
    /// Forks the kept branches meet at.
    pub junctions: usize,
}

/// What [`trace_branches`] finds, in the analysed image's pixels.
#[derive(Debug, Clone)]
pub struct Traced {
    /// The branches, parents before children; by order, then length along the path, descending.
    pub branches: Vec<Branch>,
    /// Tips and junctions of the kept branches.
    pub counts: StructureCounts,
    /// The one-pixel centreline after pruning and bridging.
    pub centreline: Mask,
    /// Its graph.
    pub graph: SkeletonGraph,
}

/// Traces the branches of `photo` (the analysed image) from its `vesselness`, binarised at `level`
/// (the strong threshold of the hysteresis), whose pieces smaller than `size_filter` allows are
/// dropped first. [`PipelineError::Cancelled`] when `stop` returns `true` (it is asked between the
/// steps and during the hierarchy's walks).
pub fn trace_branches(
    photo: &RgbImage,
    vesselness: &GrayF32,
    level: f32,
    size_filter: &SizeFilterOptions,
    options: &SkeletonOptions,
    stop: &dyn Fn() -> bool,
) -> Result<Traced, PipelineError> {
    let check = || if stop() { Err(PipelineError::Cancelled) } else { Ok(()) };
    let stride = vesselness.width() as usize;
    let mask = centreline::fill_small_holes(
        remove_small_components(&centreline::hysteresis_mask(vesselness, level, &options.centreline), size_filter),
        photo,
        [options.centreline.min_hole_px, options.centreline.max_hole_px],
    );
    let mut width = centreline::distance_to_background(&mask);
    for w in &mut width {
        *w = (2.0 * *w - 1.0).max(1.0);
    }
    let thin = centreline::thin(&mask);
    check()?;
    let pruned = graph::prune_spurs(&thin, &width, &options.graph);
    let bridged = graph::bridge_gaps(&pruned, &options.graph);
    let graph = graph::build_graph(&bridged);
    let (bridged, graph) = match evidence::cut_step_edges(&bridged, &graph, photo, &width, stride, &options.evidence) {
        Some(cut) => {
            let graph = graph::build_graph(&cut);
            (cut, graph)
        }
        None => (bridged, graph),
    };
    check()?;
    let traced = hierarchy::assemble_branches(&graph, &width, stride, &options.hierarchy, stop)
        .ok_or(PipelineError::Cancelled)?;
    let ev = &options.evidence;
    // `judged`: the verdict on `traced` as it stands, every path allowed, when already read.
    let (traced, tails, judged) = trim_edge_tails(traced, photo, &bridged, &width, stride, ev);
    let judge = |traced: &[hierarchy::TracedBranch], tails: &[bool], allowed: &dyn Fn(usize) -> bool| {
        Judged::new(traced, photo, &width, stride, ev, Some(&bridged), tails, allowed)
    };
    // Cutting a path at a corner changes what it counts as, not whether it is wood: a frame's U or
    // a rail bent round a corner, judged as a whole, goes with all its pieces.
    let (traced, whole_kept, tails, judged) = match hierarchy::split_at_corners(&traced, &options.hierarchy) {
        None => (traced, None, tails, judged),
        Some((pieces, origin)) => {
            let whole = judged.unwrap_or_else(|| judge(&traced, &tails, &|_| true)).keep;
            let tails = origin.iter().map(|&o| tails[o]).collect();
            (pieces, Some(origin.into_iter().map(|o| whole[o]).collect::<Vec<bool>>()), tails, None)
        }
    };
    let Judged { polylines, length, mean_width, has_child, keep, .. } =
        judged.unwrap_or_else(|| judge(&traced, &tails, &|k| whole_kept.as_ref().is_none_or(|w| w[k])));

    let lone_pole = |k: usize| evidence::is_lone_pole(&polylines[k], photo, ev);
    let (mut kept_now, mut parent, mut order) =
        kept_hierarchy(&traced, &length, keep.clone(), &has_child, ev.min_tree_px, lone_pole);
    // The ground a tree stands on is known once the trees are: judged again without it.
    let ground = ground_lines(&traced, &length, &mean_width, &kept_now, &parent, options.hierarchy.direction_px, ev);
    if !ground.is_empty() {
        let mut keep = keep;
        for k in ground {
            keep[k] = false;
        }
        (kept_now, parent, order) = kept_hierarchy(&traced, &length, keep, &has_child, ev.min_tree_px, lone_pole);
    }
    let keep = kept_now;
    let mut kept: Vec<usize> = (0..traced.len()).filter(|&k| keep[k]).collect();
    kept.sort_by(|&a, &b| order[a].cmp(&order[b]).then(length[b].total_cmp(&length[a])).then(a.cmp(&b)));
    let position: HashMap<usize, usize> = kept.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    let branches = kept
        .iter()
        .map(|&k| {
            let polyline = polylines[k].clone();
            let (start, end) = (polyline[0], polyline[polyline.len() - 1]);
            let (theta_deg, rho_px) = normal_form(start, end).unwrap_or((0.0, 0.0));
            let pixels = &traced[k].pixels;
            Branch {
                theta_deg,
                rho_px,
                start,
                end,
                votes: pixels.len() as u32,
                polyline,
                width_px: Some(mean_width[k]),
                order: Some(order[k]),
                parent: parent[k].map(|q| position[&q]),
            }
        })
        .collect();

    let node_at: HashMap<[u32; 2], usize> =
        graph.nodes.iter().enumerate().flat_map(|(n, node)| node.pixels.iter().map(move |&p| (p, n))).collect();
    let mut tips = std::collections::HashSet::new();
    let mut junctions = std::collections::HashSet::new();
    for &k in &kept {
        let pixels = &traced[k].pixels;
        for p in [pixels[0], pixels[pixels.len() - 1]] {
            match node_at.get(&p).map(|&n| (n, graph.nodes[n].kind)) {
                Some((n, NodeKind::Tip)) => tips.insert(n),
                Some((n, NodeKind::Junction)) => junctions.insert(n),
                _ => false,
            };
        }
    }
    let counts = StructureCounts { tips: tips.len(), junctions: junctions.len() };
    Ok(Traced { branches, counts, centreline: bridged, graph })
}

#[cfg(test)]
mod tests {
    use super::*;
    use hierarchy::TracedBranch;

    /// A vertical run of pixels at `x` from `y0` down to `y1`.
    fn run(x: u32, y0: u32, y1: u32, order: u32, parent: Option<usize>) -> TracedBranch {
        TracedBranch { pixels: (y0..=y1).map(|y| [x, y]).collect(), order, parent }
    }

    #[test]
    fn a_path_dropped_as_an_edge_keeps_the_ridge_it_starts_with() {
        // A dark shoot up a light wall into a leaf, its path running on up the leaf's edge.
        let (photo, pixels) = evidence::tests::shoot_into_a_leaf();
        let width = vec![3.0f32; 200 * 160];
        let ev = crate::pipeline::SKELETON_OPTIONS.evidence;
        let traced = vec![TracedBranch { pixels, order: 0, parent: None }];
        let whole = Judged::new(&traced, &photo, &width, 200, &ev, None, &[], |_| true);
        assert_eq!(whole.keep, [false]);
        let (cut, tails, judged) = trim_edge_tails(traced.clone(), &photo, &Mask::new(200, 160), &width, 200, &ev);
        assert!(judged.is_none(), "the verdict read before the cut is not the pieces'");
        assert_eq!(tails, [false, true]);
        assert_eq!(cut.len(), 2);
        assert_eq!((cut[1].parent, cut[1].order), (Some(0), 1));
        assert!((96..=104).contains(&cut[0].pixels.last().expect("pixels")[1]));
        assert_eq!(Judged::new(&cut, &photo, &width, 200, &ev, None, &tails, |_| true).keep, [true, false]);
        let off = EvidenceOptions { ridge_prefix_px: f64::INFINITY, ..ev };
        assert_eq!(trim_edge_tails(traced, &photo, &Mask::new(200, 160), &width, 200, &off).0.len(), 1);
    }

    #[test]
    fn a_path_dropped_as_an_edge_keeps_the_ridge_between_its_outlines() {
        // A dark twig up a light wall between two leaves, its path traced from the lower leaf's edge
        // to the upper one's: three parts, each growing from the one before, the twig kept alone.
        let (photo, pixels) = evidence::tests::twig_between_two_leaves();
        let width = vec![3.0f32; 200 * 220];
        let ev = crate::pipeline::SKELETON_OPTIONS.evidence;
        let traced = vec![TracedBranch { pixels, order: 0, parent: None }];
        assert_eq!(Judged::new(&traced, &photo, &width, 200, &ev, None, &[], |_| true).keep, [false]);
        let (cut, tails, _) = trim_edge_tails(traced, &photo, &Mask::new(200, 220), &width, 200, &ev);
        assert_eq!(tails, [false, true, true]);
        assert_eq!(
            cut.iter().map(|c| (c.parent, c.order)).collect::<Vec<_>>(),
            [(None, 0), (Some(0), 1), (Some(1), 2)]
        );
        assert_eq!(Judged::new(&cut, &photo, &width, 200, &ev, None, &tails, |_| true).keep, [false, true, false]);
        let twig = &cut[1].pixels;
        assert!((146..=154).contains(&twig[0][1]) && (116..=124).contains(&twig[twig.len() - 1][1]));
    }

    #[test]
    fn a_wire_is_not_a_branch_and_a_pole_with_wires_on_it_has_no_branches() {
        // A grey wall; a pole up from the bottom border (x = 50, y 20..=159) and, growing from it,
        // a wire's piece at y = 60 out to the right border, the wire drawn across the centreline.
        let photo = RgbImage::from_pixel(200, 160, image::Rgb([200, 200, 200]));
        let centreline = hierarchy::tests::centreline_of(200, 160, &[[[50, 20], [50, 159]], [[0, 60], [199, 60]]]);
        let width = vec![2.0f32; 200 * 160];
        let ev = crate::pipeline::SKELETON_OPTIONS.evidence;
        let traced = vec![
            run(50, 20, 159, 0, None),
            TracedBranch { pixels: (51..200).map(|x| [x, 60]).collect(), order: 1, parent: Some(0) },
        ];
        let judged = Judged::new(&traced, &photo, &width, 200, &ev, Some(&centreline), &[], |_| true);
        assert!(!judged.keep[1], "the wire's piece");
        assert!(!judged.has_child[0], "the pole stands alone: the lone-pole rule may judge it");
        let blind = Judged::new(&traced, &photo, &width, 200, &ev, None, &[], |_| true);
        assert!(blind.has_child[0]);
    }

    #[test]
    fn a_short_child_wider_than_its_stem_is_a_leaf_a_narrower_or_long_one_a_branch() {
        // On a brown photo (plant-coloured, no step edges): a 3-px stem; from it a 2-px twig, a
        // 6-px blade 40 px long, a 6-px child 90 px long, and a 4-px blade (under leaf_width_px).
        let photo = RgbImage::from_pixel(160, 160, image::Rgb([110, 80, 50]));
        let traced = [
            run(60, 10, 130, 0, None),
            run(70, 40, 100, 1, Some(0)),
            run(80, 40, 79, 1, Some(0)),
            run(90, 20, 110, 1, Some(0)),
            run(100, 40, 69, 1, Some(0)),
        ];
        let mut width = vec![1.0f32; 160 * 160];
        for (t, w) in traced.iter().zip([3.0, 2.0, 6.0, 6.0, 4.0]) {
            for p in &t.pixels {
                width[p[1] as usize * 160 + p[0] as usize] = w;
            }
        }
        let ev = crate::pipeline::SKELETON_OPTIONS.evidence;
        let judged = Judged::new(&traced, &photo, &width, 160, &ev, None, &[], |_| true);
        assert_eq!(judged.keep, [true, true, false, true, true]);
        let off = EvidenceOptions { leaf_width_px: f64::INFINITY, ..ev };
        assert_eq!(Judged::new(&traced, &photo, &width, 160, &off, None, &[], |_| true).keep, [true; 5]);
    }

    #[test]
    fn the_line_under_a_trees_foot_is_the_ground_unless_the_tree_reaches_below_it() {
        // A stem rising from (100, 150) to (100, 40), a twig leaving it at y = 100, and the pot's
        // rim through its foot at y = 151 from x = 40 to 160 (a branch of the stem, as the
        // crossing rule pairs it).
        let path = |pts: &[[u32; 2]], parent: Option<usize>| {
            let mut pixels = vec![pts[0]];
            for w in pts.windows(2) {
                let (a, b) = (w[0], w[1]);
                let n = a[0].abs_diff(b[0]).max(a[1].abs_diff(b[1]));
                for i in 1..=n {
                    let at = |u: u32, v: u32| {
                        (f64::from(u) + (f64::from(v) - f64::from(u)) * f64::from(i) / f64::from(n)).round() as u32
                    };
                    pixels.push([at(a[0], b[0]), at(a[1], b[1])]);
                }
            }
            TracedBranch { pixels, order: u32::from(parent.is_some()), parent }
        };
        let stem = path(&[[100, 150], [100, 40]], None);
        let twig = path(&[[100, 100], [140, 60]], Some(0));
        let rim = path(&[[40, 151], [160, 151]], Some(0));
        let ev = crate::pipeline::SKELETON_OPTIONS.evidence;
        let ground = |traced: &[TracedBranch]| {
            let length: Vec<f64> = traced.iter().map(|t| graph::path_length(&t.pixels)).collect();
            let parent: Vec<Option<usize>> = traced.iter().map(|t| t.parent).collect();
            ground_lines(traced, &length, &vec![3.0; traced.len()], &vec![true; traced.len()], &parent, 12, &ev)
        };
        assert_eq!(ground(&[stem.clone(), twig.clone(), rim.clone()]), [2]);
        // A branch of the tree hanging below the line: scaffolds leaving a trunk that was not traced.
        let hanging = path(&[[100, 110], [130, 200]], Some(0));
        assert!(ground(&[stem.clone(), twig.clone(), rim.clone(), hanging]).is_empty());
        // The line a tree of its own and longer in all than the stem standing on it: a scaffold
        // with a twig broken off it by a gap.
        let scaffold = path(&[[0, 151], [199, 151]], None);
        let piece = path(&[[100, 150], [100, 110]], None);
        assert!(ground(&[scaffold.clone(), piece.clone()]).is_empty());
        let line = path(&[[40, 151], [160, 151]], None);
        assert_eq!(
            ground(&[path(&[[100, 150], [100, 0]], None), line]),
            [1],
            "a tree longer than the line stands on it"
        );
        let off = EvidenceOptions { ground_tilt_deg: -1.0, ..ev };
        let traced = [stem, twig, rim];
        let length: Vec<f64> = traced.iter().map(|t| graph::path_length(&t.pixels)).collect();
        let parent: Vec<Option<usize>> = traced.iter().map(|t| t.parent).collect();
        assert!(ground_lines(&traced, &length, &[3.0; 3], &[true; 3], &parent, 12, &off).is_empty());
    }

    #[test]
    fn a_pole_keeps_its_kept_grandchild_and_the_grandchild_keeps_its_parent() {
        // A straight stem; a 4-px stub from it that the evidence dropped; a 60-px branch beyond the
        // stub. The stem has no child of branch length, but a kept branch grows from it through
        // the stub: it is not a lone pole, and the branch's parent is the stem.
        let traced = [run(10, 0, 120, 0, None), run(11, 60, 64, 1, Some(0)), run(12, 64, 124, 2, Some(1))];
        let has_child = [false, true, false];
        let length: Vec<f64> = traced.iter().map(|t| graph::path_length(&t.pixels)).collect();
        let (keep, parent, order) =
            kept_hierarchy(&traced, &length, vec![true, false, true], &has_child, 20.0, |_| true);
        assert_eq!(keep, [true, false, true]);
        assert_eq!(parent[2], Some(0));
        assert_eq!(order[2], 1);
        for k in (0..traced.len()).filter(|&k| keep[k]) {
            assert!(parent[k].is_none_or(|q| keep[q]), "branch {k}'s parent is kept");
        }
        // Nothing kept below it: the pole goes.
        let (keep, _, _) = kept_hierarchy(&traced, &length, vec![true, false, false], &has_child, 20.0, |_| true);
        assert_eq!(keep, [false, false, false]);
        let (keep, _, _) = kept_hierarchy(&traced, &length, vec![true, false, false], &has_child, 20.0, |_| false);
        assert_eq!(keep, [true, false, false], "not a pole: it stays");
    }
}
