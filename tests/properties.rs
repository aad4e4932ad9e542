//! Property tests over random images and random valid parameters: the pipeline never panics, its
//! output stays inside the image, and it is deterministic whatever the thread-pool size.

use image::{Rgb, RgbImage};
use plantbranch::params::{RawValue, options_from_pairs};
use plantbranch::pipeline::{Analysis, Options, analyze};
use proptest::prelude::*;

/// A random photo: a noisy background with a few random dark bars.
fn photo_strategy() -> impl Strategy<Value = RgbImage> {
    (16u32..96, 16u32..96, any::<u64>(), 0usize..5).prop_map(|(w, h, seed, bars)| {
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let lines: Vec<(f64, f64, f64, f64)> = (0..bars)
            .map(|_| {
                let mut r = |n: u32| (next() % u64::from(n)) as f64;
                (r(w), r(h), r(w), r(h))
            })
            .collect();
        RgbImage::from_fn(w, h, |x, y| {
            let (px, py) = (f64::from(x), f64::from(y));
            let on = lines.iter().any(|&(ax, ay, bx, by)| {
                let (dx, dy) = (bx - ax, by - ay);
                let len = dx.hypot(dy).max(1.0);
                ((px - ax) * dy - (py - ay) * dx).abs() / len < 1.5
            });
            let noise = (x.wrapping_mul(31) ^ y.wrapping_mul(17)) % 23;
            let v = if on { 40 + noise as u8 } else { 200 + noise as u8 };
            Rgb([v, v.saturating_sub(10), v.saturating_sub(30)])
        })
    })
}

/// Random valid parameter sets, as text pairs (the way `--set` and query strings arrive).
fn options_strategy() -> impl Strategy<Value = Options> {
    (
        prop::sample::select(vec!["paper", "default"]),
        prop::collection::vec(0.3f64..6.0, 1..4),
        0.1f64..2.0,
        prop::option::of(1.0f64..40.0),
        prop::option::of(0.0f64..1.0),
        0u32..120,
        (0.5f64..4.0, 0.5f64..4.0),
        1usize..60,
        (0.05f64..1.0, 0.0f64..30.0, 0.0f64..60.0),
        (0.0f64..1.0, 0.0f64..15.0, 0.0f64..1.0),
    )
        .prop_map(|(preset, sigmas, beta, c, threshold, min_area, steps, peaks, seg, extra)| {
            let values: Vec<(&'static str, String)> = vec![
                ("preset", preset.to_string()),
                ("sigmas", sigmas.iter().map(|s| format!("{s:.3}")).collect::<Vec<_>>().join(",")),
                ("beta", format!("{beta:.3}")),
                ("c", c.map_or("auto".to_string(), |c| format!("{c:.3}"))),
                ("threshold", threshold.map_or("otsu".to_string(), |t| format!("{t:.3}"))),
                ("min_area_px", min_area.to_string()),
                ("theta_step_deg", format!("{:.2}", steps.0)),
                ("rho_step_px", format!("{:.2}", steps.1)),
                ("num_peaks", peaks.to_string()),
                ("peak_threshold", format!("{:.3}", seg.0)),
                ("fill_gap_px", format!("{:.2}", seg.1)),
                ("min_length_px", format!("{:.2}", seg.2)),
                ("min_coverage", format!("{:.3}", extra.0)),
                ("collinear_px", format!("{:.2}", extra.1)),
                ("min_plant_colour", format!("{:.3}", extra.2)),
            ];
            let pairs: Vec<(&str, RawValue)> = values.iter().map(|(k, v)| (*k, RawValue::Text(v))).collect();
            options_from_pairs(pairs).expect("the strategy only makes valid parameters")
        })
}

fn summary(a: &Analysis) -> Vec<String> {
    a.branches.iter().map(|b| format!("{:?}", b)).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn never_panics_stays_inside_and_is_deterministic_across_pool_sizes(
        photo in photo_strategy(),
        options in options_strategy(),
    ) {
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| analyze(&photo, &options)).expect("valid input analyses");
        let b = two.install(|| analyze(&photo, &options)).expect("valid input analyses");
        prop_assert_eq!(summary(&a), summary(&b));
        prop_assert_eq!(a.overlay.as_ref().map(|o| o.as_raw().clone()), b.overlay.as_ref().map(|o| o.as_raw().clone()));
        let (w, h) = (f64::from(photo.width()), f64::from(photo.height()));
        for br in &a.branches {
            for p in [br.start, br.end] {
                prop_assert!(p.x.is_finite() && p.y.is_finite());
                prop_assert!(p.x >= -1.0 && p.x <= w && p.y >= -1.0 && p.y <= h, "{:?} outside {}×{}", p, w, h);
            }
            prop_assert!((-90.0..90.0).contains(&br.theta_deg));
        }
    }
}
