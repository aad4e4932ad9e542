//! Parity of `pipeline::hough` with MATLAB `hough` / `houghpeaks` / `houghlines` (emulated; see
//! `tests/fixtures/reference/`), and a property test on synthetic lines.

use std::path::PathBuf;

use image::GrayImage;
use plantbranch::npy::read_npy;
use plantbranch::pipeline::hough::*;
use serde_json::Value;

const STEMS: [&str; 3] = ["original_image", "original_img", "setaria_small_plant_rgb"];
const PAPER: HoughOptions = HoughOptions { theta_step_deg: 1.0, rho_step_px: 1.0 };

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/reference").join(name)
}

fn json(name: &str) -> Value {
    serde_json::from_slice(&std::fs::read(fixture(name)).unwrap()).unwrap()
}

fn golden(key: &str) -> Value {
    json("golden_values.json")[key].clone()
}

/// `[a, b]` of a JSON array of two integers.
fn pair(v: &Value) -> [u64; 2] {
    [v[0].as_u64().unwrap(), v[1].as_u64().unwrap()]
}

/// A mask from a `row → column → bool` function.
fn mask(width: u32, height: u32, on: impl Fn(u32, u32) -> bool) -> GrayImage {
    GrayImage::from_fn(width, height, |x, y| image::Luma([if on(x, y) { 255 } else { 0 }]))
}

/// MATLAB-style `(point1, point2, theta, rho)` of a segment, 1-based.
fn matlab_line(s: &HoughSegment) -> ([u64; 2], [u64; 2], f64, f64) {
    let one = |p: [u32; 2]| [u64::from(p[0]) + 1, u64::from(p[1]) + 1];
    (one(s.start), one(s.end), s.theta_deg, s.rho_px)
}

fn expected_lines(lines: &Value) -> Vec<([u64; 2], [u64; 2], f64, f64)> {
    lines
        .as_array()
        .unwrap()
        .iter()
        .map(|l| (pair(&l["point1"]), pair(&l["point2"]), l["theta"].as_f64().unwrap(), l["rho"].as_f64().unwrap()))
        .collect()
}

/// Peaks from MATLAB's 1-based `[ρ row, θ column]` pairs, with their votes in `acc`.
fn peaks_from_1based(acc: &Accumulator, pairs: &Value) -> Vec<Peak> {
    pairs
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let [r, t] = pair(p).map(|v| v as usize - 1);
            Peak { rho_index: r, theta_index: t, votes: acc.get(r, t) }
        })
        .collect()
}

/// An accumulator shape (θ = −90…89, ρ = `rhos`) with no votes, for passing given peaks to
/// `extract_segments` as MATLAB's houghlines(BW, theta, rho, peaks) does.
fn axes(rhos: std::ops::RangeInclusive<i32>) -> Accumulator {
    let rhos_px: Vec<f64> = rhos.map(f64::from).collect();
    let thetas_deg: Vec<f64> = (-90..90).map(f64::from).collect();
    Accumulator {
        votes: vec![0; rhos_px.len() * thetas_deg.len()],
        n_rho: rhos_px.len(),
        n_theta: thetas_deg.len(),
        thetas_deg,
        rhos_px,
    }
}

#[test]
fn fixture_accumulators_peaks_and_lines_match_matlab() {
    for stem in STEMS {
        let filtered = image::open(fixture(&format!("{stem}.paper_filtered_dark.png"))).unwrap().to_luma8();
        let reference = json(&format!("{stem}.paper_hough_dark.json"));
        let foreground = filtered.pixels().filter(|p| p[0] != 0).count();
        assert_eq!(foreground as u64, reference["filtered_px"].as_u64().unwrap(), "{stem}: mask");

        let acc = hough_transform(&filtered, &PAPER);
        let (shape, votes) =
            read_npy::<u32>(&std::fs::read(fixture(&format!("{stem}.paper_accumulator_dark.npy"))).unwrap()).unwrap();
        assert_eq!(shape, vec![acc.n_rho, acc.n_theta], "{stem}: accumulator shape");
        let q = (acc.n_rho - 1) / 2;
        let (w, h) = filtered.dimensions();
        assert_eq!(q as f64, f64::from((w - 1) * (w - 1) + (h - 1) * (h - 1)).sqrt().ceil());
        let differing = acc.votes.iter().zip(&votes).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "{stem}: {differing} of {} bins differ", votes.len());

        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 20, threshold_ratio: 0.5 });
        let found: Vec<[u64; 2]> = peaks.iter().map(|p| [p.rho_index as u64 + 1, p.theta_index as u64 + 1]).collect();
        let expected: Vec<[u64; 2]> =
            reference["peaks_1based_rho_theta"].as_array().unwrap().iter().map(pair).collect();
        assert_eq!(found, expected, "{stem}: peaks");

        let segments =
            extract_segments(&filtered, &acc, &peaks, &SegmentOptions { fill_gap_px: 20.0, min_length_px: 40.0 });
        let found: Vec<_> = segments.iter().map(matlab_line).collect();
        assert_eq!(found, expected_lines(&reference["lines_1based"]), "{stem}: lines");
        for s in &segments {
            assert_eq!((s.pixels.first(), s.pixels.last()), (Some(&s.start), Some(&s.end)));
        }
    }
}

#[test]
fn eye50_matches_golden() {
    let g = &golden("hough_eye50")["matlab_emul"];
    let eye = mask(50, 50, |x, y| x == y);
    let acc = hough_transform(&eye, &PAPER);
    assert_eq!([acc.n_rho as u64, acc.n_theta as u64], pair(&g["H_shape"]));
    assert_eq!(
        [acc.rhos_px[0], acc.rhos_px[acc.n_rho - 1]],
        [g["rho_first_last"][0].as_f64().unwrap(), g["rho_first_last"][1].as_f64().unwrap()]
    );
    let peaks = find_peaks(&acc, &PeakOptions { num_peaks: 1, threshold_ratio: 0.5 });
    assert_eq!(peaks.len(), 1);
    let p = peaks[0];
    assert_eq!([p.rho_index as u64 + 1, p.theta_index as u64 + 1], pair(&g["peak_1based"][0]));
    assert_eq!(acc.thetas_deg[p.theta_index], g["theta"].as_f64().unwrap());
    assert_eq!(acc.rhos_px[p.rho_index], g["rho"].as_f64().unwrap());
    assert_eq!(u64::from(p.votes), g["votes"].as_u64().unwrap());
    let segments = extract_segments(&eye, &acc, &peaks, &SegmentOptions { fill_gap_px: 20.0, min_length_px: 40.0 });
    assert_eq!(segments.iter().map(matlab_line).collect::<Vec<_>>(), expected_lines(&g["lines"]));
    assert_eq!(segments[0].pixels, (0..50).map(|i| [i, i]).collect::<Vec<_>>());
    assert_eq!(segments[0].votes, 50);
}

#[test]
fn houghlines_octave_vectors() {
    let g = golden("houghlines_octave_vectors");
    let default = SegmentOptions { fill_gap_px: 20.0, min_length_px: 40.0 };

    // BW0 with Octave's ρ = −7…7 and the given peaks, MinLength 1.
    let rows = g["BW0"].as_array().unwrap();
    let bw0 = mask(5, 5, |x, y| rows[y as usize][x as usize].as_u64() == Some(1));
    let acc0 = axes(-7..=7);
    let peaks0 = peaks_from_1based(&acc0, &g["peaks0"]);
    let lines0 = extract_segments(&bw0, &acc0, &peaks0, &SegmentOptions { fill_gap_px: 20.0, min_length_px: 1.0 });
    assert_eq!(lines0.iter().map(matlab_line).collect::<Vec<_>>(), expected_lines(&g["matlab_emul"]));

    // eye(50), ρ = −70…70.
    let eye = mask(50, 50, |x, y| x == y);
    let acc1 = axes(-70..=70);
    let peaks1 = peaks_from_1based(&acc1, &g["peaks1"]);
    let lines1 = extract_segments(&eye, &acc1, &peaks1, &default);
    assert_eq!(lines1.iter().map(matlab_line).collect::<Vec<_>>(), expected_lines(&g["octave_expected_1"]));

    // The slope-1/3 image: for 1-based column c with c % 3 == 0, row 50 − c/3 holds columns c and
    // c + 1. The largest such c is 99, so c + 1 ≤ 100 always stays inside the image.
    let slope = mask(100, 100, |x, y| {
        let on = |c: u32| c % 3 == 0 && y + 1 == 50 - c / 3;
        on(x + 1) || (x >= 1 && on(x))
    });
    assert_eq!(slope.pixels().filter(|p| p[0] != 0).count(), 66);
    let acc_s = axes(-141..=141);
    let peaks_s = peaks_from_1based(&acc_s, &g["slope_peaks"]);
    let lines_s = extract_segments(&slope, &acc_s, &peaks_s, &default);
    assert_eq!(lines_s.iter().map(matlab_line).collect::<Vec<_>>(), expected_lines(&g["matlab_emul_slope_default"]));

    let fine = extract_segments(&slope, &acc_s, &peaks_s, &SegmentOptions { fill_gap_px: 1.0, min_length_px: 1.0 });
    assert_eq!(fine.len() as u64, g["matlab_emul_slope_FillGap1_MinLength1_count"].as_u64().unwrap());
    let none = extract_segments(&slope, &acc_s, &peaks_s, &SegmentOptions { fill_gap_px: 1.0, min_length_px: 5.0 });
    assert_eq!(g["octave_expected_slope_FillGap1_MinLength5"], "empty");
    assert!(none.is_empty());
}

/// Draws the pixels of the line (θ, ρ) inside a `width × height` mask: for a steep normal (|θ| ≤ 45°)
/// one pixel per row, otherwise one per column, at the rounded position.
fn draw_line(m: &mut GrayImage, theta_deg: f64, rho: f64) {
    let (c, s) = (theta_deg.to_radians().cos(), theta_deg.to_radians().sin());
    let (w, h) = m.dimensions();
    if c.abs() >= s.abs() {
        for y in 0..h {
            let x = ((rho - f64::from(y) * s) / c).round();
            if (0.0..f64::from(w)).contains(&x) {
                m.put_pixel(x as u32, y, image::Luma([255]));
            }
        }
    } else {
        for x in 0..w {
            let y = ((rho - f64::from(x) * c) / s).round();
            if (0.0..f64::from(h)).contains(&y) {
                m.put_pixel(x, y as u32, image::Luma([255]));
            }
        }
    }
}

#[test]
fn separated_lines_give_peaks_at_their_bins() {
    let cases: [&[(f64, f64)]; 3] = [
        &[(0.0, 40.0), (-90.0, -120.0), (45.0, 200.0)],
        &[(-60.0, -50.0), (30.0, 150.0), (75.0, 100.0), (-20.0, 30.0)],
        &[(10.0, 250.0), (-45.0, -80.0)],
    ];
    for lines in cases {
        let mut m = GrayImage::new(320, 240);
        for &(theta, rho) in lines {
            draw_line(&mut m, theta, rho);
        }
        let acc = hough_transform(&m, &PAPER);
        let peaks = find_peaks(&acc, &PeakOptions { num_peaks: lines.len(), threshold_ratio: 0.3 });
        let mut found: Vec<(f64, f64)> =
            peaks.iter().map(|p| (acc.thetas_deg[p.theta_index], acc.rhos_px[p.rho_index])).collect();
        let mut wanted = lines.to_vec();
        found.sort_by(|a, b| a.partial_cmp(b).unwrap());
        wanted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(found, wanted, "{lines:?}");
    }
}
