//! The scene families in CI: their ground truth keeps its rules, the generator is deterministic,
//! `tune` refuses the reporting seeds, and the `default` preset of both models stays above floors
//! on a small fixed set of every family: the first [`SCENES`] scenes of the reporting seed at the
//! three light levels, 384×512.
//!
//! Floors are set ≈ 0.05 under the figures measured when they were set (in the comments), count
//! errors 20 % + 1 over; `cargo test --profile test -p plantbranch-eval --test families --
//! --nocapture` prints the table. Raise them when the detector improves, never above the measured
//! value. `cargo run --profile test -p plantbranch-eval --bin families` prints the reporting table.

use plantbranch::pipeline::definitions::polyline_length;
use plantbranch::pipeline::{Model, Options, Preset};
use plantbranch_eval::families::{
    FAMILY_SIZE, FAMILY_TABLE_HEADER, Family, FamilyScene, MIN_LENGTH_FRACTION, MIN_VISIBLE_FRACTION, all_family_specs,
    evaluate_families, family_specs, markdown_family_row,
};
use plantbranch_eval::{LIGHT_LEVELS, REPORTING_SEEDS, TUNING_SEEDS, check_tuning_seed};

const SCENES: usize = 2;

/// Floors of one family and model: length recall, length precision, branch recall (all ≥) and
/// mean absolute count error (≤); the skeleton model's order agreement (≥) separately.
#[derive(Debug, Clone, Copy)]
struct Floors {
    length_recall: f64,
    length_precision: f64,
    branch_recall: f64,
    max_mean_abs_count_error: f64,
}

const fn floors(length_recall: f64, length_precision: f64, branch_recall: f64, max_err: f64) -> Floors {
    Floors { length_recall, length_precision, branch_recall, max_mean_abs_count_error: max_err }
}

/// The skeleton model's order agreement (matched branches whose order is the true one), per
/// family: measured 0.739 / 0.566 / 0.277 / 0.583 / 0.299 with the base chosen where the side
/// branches point away from it (0.435 / 0.333 / 0.217 / 0.583 / 0.356 with the widest tip as the
/// base: a leaf at a twig's tip made the stem a side branch of that twig). The line model gives
/// no orders. Orchard-row 0.277 → 0.208 with a path's ridge kept before it runs onto a step edge
/// (`EvidenceOptions::ridge_prefix_px`; README, Accuracy: *Wood before an outline*): on these two
/// scenes (six photos) a few more matched twigs hang from a kept prefix one order deeper; over
/// the reporting seed's 12 orchard-row scenes 0.438 → 0.425, on the tuning seeds all-family
/// order agreement moved −0.018 to +0.010. Orchard-sky 0.566 → 0.453 with the green background
/// lifted (`skeleton::background`): trunks and scaffolds over grass are found in more pieces, whose
/// bases are not the tree's (reporting seed orchard-sky 0.542 → 0.497, all families 0.539 → 0.516;
/// README, Accuracy: *Wood over grass*).
const SKELETON_ORDER_FLOORS: [f64; 5] = [0.69, 0.40, 0.16, 0.53, 0.24];

/// `model=skeleton`, `default` preset, per family in [`Family::ALL`] order (measured with the stem-stretch exemption of the colour rule, after 7ea2d02).
const SKELETON_FLOORS: [Floors; 5] = [
    // potted: measured 0.892 / 0.848 / 0.958 / 1.50 with the ridge prefixes (orchard-sky 0.844 /
    // 1.000 / 0.711 / 3.50, orchard-row 0.546 / 0.662 / 0.390 / 5.83 with the wire rule (0.646 /
    // 5.50 before it), vine 0.718 / 0.859 / 0.481 / 3.50, shrub 0.900 / 0.955 / 0.733 / 2.00;
    // README, Accuracy: *Wood before an outline*, *Wires*);
    // the same with the base rule but orchard-row 0.531 / 0.655 / 0.382 / 5.33 and vine 0.682 /
    // 0.852 / 0.444 / 3.00 (README, Accuracy: *Where a plant starts*);
    // 0.895 / 0.839 / 0.958 / 1.83 with the leaf rule (README), 0.897 / 0.806 /
    // 0.958 / 2.67 before it and since directions at junctions are measured
    // beyond the fork and upright inner stems with branches are not judged by colour (0.771 /
    // 0.889 / 0.750 / 0.17 before: on scene 0 the stem is found whole now, but the piece's base
    // is a leaf's tip and two pieces of the pot's rim stay, 10 found for 6; on the reporting
    // seed's 12 scenes potted |count error| 1.97 → 2.03, on the tuning seeds 2.42 → 1.92 / 1.83)
    floors(0.84, 0.75, 0.90, 4.2),
    floors(0.79, 0.95, 0.57, 6.8), // orchard-sky: 0.845 / 1.000 / 0.623 / 4.83
    floors(0.47, 0.58, 0.31, 6.0), // orchard-row: 0.529 / 0.622 / 0.374 / 4.50
    floors(0.50, 0.72, 0.33, 5.8), // vine: 0.550 / 0.766 / 0.352 / 3.67
    floors(0.82, 0.88, 0.57, 2.8), // shrub: 0.876 / 0.953 / 0.695 / 2.00 (0.898 / 0.935 / 0.629 / 1.50 before)
];
// Before the step-edge rule of the skeleton's evidence (1aee7ee) they were measured at
// potted 0.753 / 0.527 / 0.750 / 9.83, orchard-sky 0.863 / 0.855 / 0.642 / 1.33, orchard-row
// 0.561 / 0.562 / 0.382 / 3.00, vine 0.899 / 0.158 / 0.519 / 61.00 (the bricks' mortar), shrub
// 0.985 / 0.665 / 0.648 / 7.50: the rule trades recall for precision.

/// `model=lines`, `default` preset (on the trees it finds under a quarter of the length, so the
/// floors there guard little more than its precision).
const LINE_FLOORS: [Floors; 5] = [
    floors(0.07, 0.50, 0.07, 3.6),  // potted: 0.124 / 0.549 / 0.125 / 2.17
    floors(0.19, 0.95, 0.05, 25.8), // orchard-sky: 0.240 / 0.997 / 0.101 / 20.67
    floors(0.14, 0.85, 0.00, 23.2), // orchard-row: 0.188 / 0.898 / 0.024 / 18.50
    floors(0.23, 0.10, 0.08, 3.6),  // vine: 0.284 / 0.151 / 0.130 / 2.17
    floors(0.43, 0.70, 0.20, 15.0), // shrub: 0.481 / 0.750 / 0.248 / 11.67
];

#[test]
fn both_models_stay_above_their_floors_on_every_family() {
    let specs = all_family_specs(SCENES, REPORTING_SEEDS[0], FAMILY_SIZE);
    let models = [Model::Skeleton, Model::Lines];
    let options: Vec<Options> = models.iter().map(|&m| Options::preset_for(Preset::Default, m)).collect();
    let results = evaluate_families(&specs, &options, &LIGHT_LEVELS);
    print!("{FAMILY_TABLE_HEADER}");
    let mut below = Vec::new();
    for (f, family) in Family::ALL.into_iter().enumerate() {
        for (o, (model, table)) in models.iter().zip([&SKELETON_FLOORS, &LINE_FLOORS]).enumerate() {
            let s = results.summary(o, Some(family));
            print!("{}", markdown_family_row(family.as_str(), model.as_str(), &s));
            assert_eq!(s.images, SCENES * LIGHT_LEVELS.len());
            let floor = table[f];
            let what = format!("{} {}", family.as_str(), model.as_str());
            let checks = [
                ("length recall", s.length_recall >= floor.length_recall, s.length_recall),
                ("length precision", s.length_precision >= floor.length_precision, s.length_precision),
                ("branch recall", s.branch_recall >= floor.branch_recall, s.branch_recall),
                (
                    "mean abs count error",
                    s.mean_abs_count_error <= floor.max_mean_abs_count_error,
                    s.mean_abs_count_error,
                ),
            ];
            below.extend(checks.iter().filter(|c| !c.1).map(|(name, _, v)| format!("{what}: {name} {v:.3}")));
            if *model == Model::Skeleton && s.order_agreement < SKELETON_ORDER_FLOORS[f] {
                below.push(format!("{what}: order agreement {:.3}", s.order_agreement));
            }
        }
    }
    assert!(below.is_empty(), "past the floors: {below:?}");
    assert_eq!(results.failures, vec![0, 0], "some analyses failed");
}

#[test]
fn the_ground_truth_keeps_its_rules() {
    let (w, h) = (f64::from(FAMILY_SIZE.0), f64::from(FAMILY_SIZE.1));
    for family in Family::ALL {
        let (mut curved, mut deepest) = (0usize, 0u32);
        for spec in family_specs(family, 6, TUNING_SEEDS[1], FAMILY_SIZE) {
            let t = FamilyScene::generate(&spec).truth;
            let what = format!("{} {}", family.as_str(), spec.index);
            assert!(t.count >= 1, "{what}: nothing to score");
            assert_eq!(t.count, t.branches.iter().filter(|b| b.scored).count());
            assert_eq!(t.branches[0].order, 0, "{what}: the stem or trunk comes first");
            for (k, b) in t.branches.iter().enumerate() {
                assert_eq!(b.polyline.len(), b.width_px.len(), "{what} #{k}");
                assert!(b.width_px.iter().all(|&v| v > 0.0), "{what} #{k}: widths");
                assert!((0.0..=1.0).contains(&b.visible_fraction), "{what} #{k}");
                match b.parent {
                    None => assert_eq!(b.order, 0, "{what} #{k}"),
                    Some(p) => {
                        assert!(p < k, "{what} #{k}: parents come first");
                        assert_eq!(t.branches[p].order + 1, b.order, "{what} #{k}: order = parent's + 1");
                    }
                }
                let points = b.points();
                assert!(points.iter().all(|p| (0.0..w).contains(&p.x) && (0.0..h).contains(&p.y)), "{what} #{k}");
                if b.scored {
                    assert!(b.visible_fraction >= MIN_VISIBLE_FRACTION);
                    let length = polyline_length(&points);
                    assert!(length >= MIN_LENGTH_FRACTION * h - 1e-9, "{what} #{k}: {length}");
                    let (a, z) = (points[0], points[points.len() - 1]);
                    let bow = points.iter().map(|p| p.distance_to_segment(a, z)).fold(0.0, f64::max);
                    curved += usize::from(bow > 2.0);
                    deepest = deepest.max(b.order);
                }
            }
        }
        assert!(curved > 0, "{}: no curved branch", family.as_str());
        assert!(deepest >= 1, "{}: no side branch", family.as_str());
        if matches!(family, Family::OrchardSky | Family::OrchardRow | Family::Shrub | Family::Vine) {
            assert!(deepest >= 2, "{}: no second order", family.as_str());
        }
    }
}

#[test]
fn the_families_are_deterministic_and_thread_count_independent() {
    for family in Family::ALL {
        let first = || {
            let spec = family_specs(family, 1, TUNING_SEEDS[0], FAMILY_SIZE)[0];
            FamilyScene::generate(&spec).photographs(&[0.6]).remove(0)
        };
        let a = first();
        assert_eq!(a.jpeg, first().jpeg, "{}: same seed, different bytes", family.as_str());
        let single = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(first);
        assert_eq!(a.jpeg, single.jpeg, "{}: bytes depend on the thread count", family.as_str());
        let other = family_specs(family, 2, TUNING_SEEDS[0], FAMILY_SIZE)[1];
        assert_ne!(a.jpeg, FamilyScene::generate(&other).photographs(&[0.6]).remove(0).jpeg);
    }
    // A longer set starts with the shorter one.
    assert_eq!(family_specs(Family::Vine, 3, 5, FAMILY_SIZE)[..], family_specs(Family::Vine, 7, 5, FAMILY_SIZE)[..3]);
}

#[test]
fn tuning_refuses_the_reporting_seeds() {
    for seed in REPORTING_SEEDS {
        assert!(check_tuning_seed(seed).is_err());
        assert!(!TUNING_SEEDS.contains(&seed));
    }
    for seed in TUNING_SEEDS {
        assert!(check_tuning_seed(seed).is_ok());
    }
}
