//! Parity of the vesselness stage with Kroon's `FrangiFilter2D` (the `paper` preset) and with
//! scikit-image's Hessian, plus the properties a scale-normalised Frangi must have.
//!
//! Fixtures are in `tests/fixtures/reference/`, copied from the shared reference set (see the README
//! there): `STEM.gray.npy`, `STEM.paper_frangi_{dark,bright}.npy`, `golden_values.json`, and
//! `STEM.skimage_hessian_s{1,4}_crop160.npy`, which are rows 0..160 × columns 0..160 (the top-left
//! corner, two true image borders) of `STEM.skimage_hessian_s{1,4}.npy`, 3×160×160
//! `[Hrr, Hrc, Hcc]`, cropped from the full-image result.

use std::path::PathBuf;

use image::{ImageBuffer, Luma};
use plantbranch::npy::read_npy;
use plantbranch::pipeline::definitions::{GrayF32, RidgePolarity};
use plantbranch::pipeline::vesselness::hessian::{Execution, PARALLEL_MIN_PIXELS, hessian};
use plantbranch::pipeline::vesselness::kernels::{Border, Derivatives, ScaleKernels};
use plantbranch::pipeline::vesselness::{FrangiOptions, KernelStyle, StructureConstant, frangi, frangi::frangi_with};
use serde_json::Value;

const STEMS: [&str; 3] = ["original_image", "original_img", "setaria_small_plant_rgb"];

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/reference").join(name)
}

/// A float32 array from the fixtures: its shape and data.
fn load_npy(name: &str) -> (Vec<usize>, Vec<f32>) {
    let bytes = std::fs::read(fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    read_npy::<f32>(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A rows × cols float32 array as an image.
fn load_image(name: &str) -> GrayF32 {
    let (shape, data) = load_npy(name);
    assert_eq!(shape.len(), 2, "{name}: {shape:?}");
    ImageBuffer::from_raw(shape[1] as u32, shape[0] as u32, data).expect("shape matches data")
}

fn golden() -> Value {
    let text = std::fs::read_to_string(fixture("golden_values.json")).expect("golden_values.json");
    serde_json::from_str(&text).expect("valid JSON")
}

fn numbers(value: &Value) -> Vec<f32> {
    value.as_array().expect("an array").iter().map(|v| v.as_f64().expect("a number") as f32).collect()
}

fn image_from_rows(rows: &Value) -> GrayF32 {
    let rows: Vec<Vec<f32>> = rows.as_array().expect("rows").iter().map(numbers).collect();
    GrayF32::from_fn(rows[0].len() as u32, rows.len() as u32, |x, y| Luma([rows[y as usize][x as usize]]))
}

fn row(image: &GrayF32, y: u32) -> Vec<f32> {
    (0..image.width()).map(|x| image.get_pixel(x, y)[0]).collect()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

fn paper(polarity: RidgePolarity) -> FrangiOptions {
    FrangiOptions {
        sigmas: vec![0.55],
        beta: 0.5,
        c: StructureConstant::Fixed(7.0),
        polarity,
        kernels: KernelStyle::Kroon,
    }
}

fn ours(sigmas: &[f32], polarity: RidgePolarity) -> FrangiOptions {
    FrangiOptions {
        sigmas: sigmas.to_vec(),
        beta: 0.5,
        c: StructureConstant::Auto,
        polarity,
        kernels: KernelStyle::ZeroSum,
    }
}

fn map(image: &GrayF32, f: impl Fn(f32) -> f32) -> GrayF32 {
    GrayF32::from_fn(image.width(), image.height(), |x, y| Luma([f(image.get_pixel(x, y)[0])]))
}

#[test]
fn paper_frangi_matches_kroon_on_the_fixture_photos() {
    for stem in STEMS {
        let gray = load_image(&format!("{stem}.gray.npy"));
        let (shape, want_dark) = load_npy(&format!("{stem}.paper_frangi_dark.npy"));
        assert_eq!(shape, [gray.height() as usize, gray.width() as usize]);
        let (_, want_bright) = load_npy(&format!("{stem}.paper_frangi_bright.npy"));
        for (polarity, want) in [(RidgePolarity::Dark, &want_dark), (RidgePolarity::Bright, &want_bright)] {
            let got = frangi(&gray, &paper(polarity));
            let diff = max_abs_diff(got.as_raw(), want);
            println!("{stem} {polarity:?}: max |V − Kroon| = {diff:.3e} over {} pixels", want.len());
            assert!(diff <= 1e-4, "{stem} {polarity:?}: {diff}");
        }
    }
}

#[test]
fn kroon_golden_rows_on_a_dark_line() {
    let g1 = &golden()["G1"];
    let image = image_from_rows(&g1["image"]);
    assert_eq!(image.dimensions(), (15, 15));

    let v = frangi(&image, &paper(RidgePolarity::Dark));
    for (y, key) in [(7, "kroon_s055_b1_05_b2_7_BWtrue_row7"), (0, "kroon_s055_b1_05_b2_7_BWtrue_row0")] {
        let diff = max_abs_diff(&row(&v, y), &numbers(&g1[key]));
        println!("{key}: max diff {diff:.2e}");
        assert!(diff <= 1e-5, "{key}: {diff}");
    }

    // Kroon's defaults: FrangiScaleRange [1 10], ratio 2 → σ = 1, 3, 5, 7, 9; β = 0.5, c = 15.
    let defaults = FrangiOptions {
        sigmas: vec![1.0, 3.0, 5.0, 7.0, 9.0],
        c: StructureConstant::Fixed(15.0),
        ..paper(RidgePolarity::Dark)
    };
    let key = "kroon_defaults_1to9step2_b1_05_b2_15_BWtrue_row7";
    let diff = max_abs_diff(&row(&frangi(&image, &defaults), 7), &numbers(&g1[key]));
    println!("{key}: max diff {diff:.2e}");
    assert!(diff <= 1e-5, "{key}: {diff}");

    // Kroon's Hessian2D at σ = 1 (σ² = 1, so scaled = unscaled); his Dxx is along rows = our yy.
    let want = &g1["kroon_Hessian2D_sigma1_unscaled_row7"];
    let h = hessian(&image, &ScaleKernels::kroon(1.0), Execution::Serial);
    for (got, key) in [(&h.yy, "Dxx(rows)"), (&h.xy, "Dxy"), (&h.xx, "Dyy(cols)")] {
        let diff = max_abs_diff(&row(got, 7), &numbers(&want[key]));
        println!("Hessian2D {key}: max diff {diff:.2e}");
        assert!(diff <= 1e-4, "{key}: {diff}");
    }
}

/// scikit-image's σ = 1 Hessian kernels as one separable correlation per axis: it applies a
/// first-order Gaussian derivative filter twice at σ/√2 (scipy `gaussian_filter`, truncate = 100 for
/// σ ≤ 1, kernels normalised to sum 1 before differentiating), so per axis the composite kernel is
/// `d₁ ∗ d₁` (second), `d₁ ∗ g` (first) or `g ∗ g` (smooth).
fn skimage_sigma1_kernels() -> ScaleKernels {
    let s = 1.0f64 / 2f64.sqrt();
    let r = (100.0 * s + 0.5) as i64;
    let gauss: Vec<f64> = (-r..=r).map(|x| (-0.5 * (x * x) as f64 / (s * s)).exp()).collect();
    let total: f64 = gauss.iter().sum();
    let g: Vec<f64> = gauss.iter().map(|v| v / total).collect();
    let d1: Vec<f64> = (-r..=r).zip(&g).map(|(x, v)| x as f64 / (s * s) * v).collect();
    let compose = |a: &[f64], b: &[f64]| {
        let mut out = vec![0.0f64; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                out[i + j] += x * y;
            }
        }
        // Keep the half on offsets 0..=2r.
        out[2 * r as usize..].iter().map(|&v| v as f32).collect::<Vec<f32>>()
    };
    ScaleKernels {
        sigma: 1.0,
        radius: 2 * r as usize,
        smooth: compose(&g, &g),
        first: compose(&d1, &g),
        second: compose(&d1, &d1),
        border: Border::Reflect,
        derivatives: Derivatives::Separable,
    }
}

/// Compares `got` with a plane of the skimage crop: (max |diff|, max |diff| ≥ `band` px from the
/// image border, max |want|).
fn compare_crop(got: &GrayF32, want: &[f32], n: usize, band: usize) -> (f32, f32, f32) {
    let (mut all, mut interior, mut scale) = (0.0f32, 0.0f32, 0.0f32);
    for y in 0..n {
        for x in 0..n {
            let w = want[y * n + x];
            let d = (got.get_pixel(x as u32, y as u32)[0] - w).abs();
            all = all.max(d);
            scale = scale.max(w.abs());
            if x >= band && y >= band {
                interior = interior.max(d);
            }
        }
    }
    (all, interior, scale)
}

#[test]
fn hessian_agrees_with_scikit_image() {
    // skimage hessian_matrix(gray, sigma=1, mode='reflect', order='rc', use_gaussian_derivatives=True)
    // → [Hrr, Hrc, Hcc] = our [yy, xy, xx]; top-left 160 × 160 crop (two true image borders) of the
    // Hessian of the whole image, so the crop's inner edges need no margin.
    let skimage_kernels = skimage_sigma1_kernels();
    for stem in STEMS {
        let gray = load_image(&format!("{stem}.gray.npy"));
        let ours = hessian(&gray, &ScaleKernels::zero_sum(1.0), Execution::Serial);
        let emulated = hessian(&gray, &skimage_kernels, Execution::Serial);
        let (shape, skimage) = load_npy(&format!("{stem}.skimage_hessian_s1_crop160.npy"));
        let n = shape[1];
        let planes =
            [(&ours.yy, &emulated.yy, "Hrr"), (&ours.xy, &emulated.xy, "Hrc"), (&ours.xx, &emulated.xx, "Hcc")];
        for (plane, (ours, emulated, name)) in planes.into_iter().enumerate() {
            let want = &skimage[plane * n * n..(plane + 1) * n * n];
            // 1. Our convolution with skimage's kernels reproduces skimage away from the border.
            //    (At the border skimage reflects its intermediate odd derivative as if it were even,
            //    which a single separable filter does not do.)
            let (_, interior, scale) = compare_crop(emulated, want, n, 8);
            println!(
                "{stem} {name}: skimage kernels, max diff ≥ 8 px from the border {interior:.2e} (max|H| {scale:.2})"
            );
            assert!(interior <= 1e-4 * scale.max(1.0), "{stem} {name}: {interior}");
            // 2. Our zero-sum kernels are a different discretisation of the same operator (sampled
            //    2nd derivative at σ = 1, radius 4, instead of two sampled 1st derivatives at σ/√2):
            //    measured up to 8.8 % of max|H| on these photos' sharpest edges.
            let (all, interior, scale) = compare_crop(ours, want, n, 8);
            println!(
                "{stem} {name}: zero-sum kernels, max diff {all:.3} ({:.1}% of max|H|), ≥ 8 px from the border {interior:.3} ({:.1}%)",
                100.0 * all / scale,
                100.0 * interior / scale
            );
            assert!(interior <= 0.10 * scale, "{stem} {name}: {interior} vs max {scale}");
        }
    }
}

#[test]
fn large_scale_hessian_agrees_with_scikit_image() {
    // skimage hessian_matrix(gray, sigma=4, …) (no σ² factor: ours ÷ 16). At σ = 4 our zero-sum
    // Hessian differentiates the smoothed image (central differences); the separable zero-sum
    // kernels at σ = 4 are the other discretisation of the same operator. Both are compared
    // ≥ 16 px (4σ) from the border, in % of max|H|: measured ≤ 0.26 % (differences) and ≤ 0.52 %
    // (separable) on these photos; three-point differences were 3.9 % off on the cross term.
    for stem in STEMS {
        let gray = load_image(&format!("{stem}.gray.npy"));
        let differences = ScaleKernels::zero_sum(4.0);
        assert_eq!(differences.derivatives, Derivatives::SmoothedDifferences);
        let unscale = |h: &GrayF32| map(h, |v| v / 16.0);
        let ours = hessian(&gray, &differences, Execution::Serial);
        let separable = hessian(&gray, &ScaleKernels::zero_sum_separable(4.0), Execution::Serial);
        let (shape, skimage) = load_npy(&format!("{stem}.skimage_hessian_s4_crop160.npy"));
        let n = shape[1];
        let planes =
            [(&ours.yy, &separable.yy, "Hrr"), (&ours.xy, &separable.xy, "Hrc"), (&ours.xx, &separable.xx, "Hcc")];
        for (plane, (ours, separable, name)) in planes.into_iter().enumerate() {
            let want = &skimage[plane * n * n..(plane + 1) * n * n];
            let (_, differences, scale) = compare_crop(&unscale(ours), want, n, 16);
            let (_, kernels, _) = compare_crop(&unscale(separable), want, n, 16);
            let (differences, kernels) = (100.0 * differences / scale, 100.0 * kernels / scale);
            println!(
                "{stem} {name}: max diff ≥ 16 px from the border, smoothed differences {differences:.2}%, separable kernels {kernels:.2}% of max|H| {scale:.2}"
            );
            assert!(differences <= 0.5, "{stem} {name}: {differences}% (separable {kernels}%)");
            assert!(kernels <= 1.0, "{stem} {name}: separable {kernels}%");
        }
    }
}

#[test]
fn bar_widths_score_alike_with_scale_normalised_kernels() {
    // golden_values.json "bars": 1 − Σ_k exp(−(col − c_k)²/(2 w_k²)), × 255 for our grey scale (with
    // c Auto the scale does not matter); scikit-image 0.26 scores 0.86/0.41/0.05/0.004.
    let (widths, centres) = ([1.0f32, 2.0, 4.0, 8.0], [28u32, 75, 122, 172]);
    let image = GrayF32::from_fn(200, 200, |x, _| {
        let dip: f32 =
            widths.iter().zip(centres).map(|(w, c)| (-((x as f32 - c as f32).powi(2)) / (2.0 * w * w)).exp()).sum();
        Luma([255.0 * (1.0 - dip)])
    });
    let v = frangi(&image, &ours(&[1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0], RidgePolarity::Dark));
    let scores: Vec<f32> = centres.iter().map(|&c| v.get_pixel(c, 100)[0]).collect();
    let (lo, hi) = scores.iter().fold((f32::INFINITY, 0.0f32), |(lo, hi), &s| (lo.min(s), hi.max(s)));
    println!("bar scores (w = 1, 2, 4, 8): {scores:?}, max/min = {:.3}", hi / lo);
    assert!(lo > 0.5 && hi / lo <= 1.10, "{scores:?}");
}

#[test]
fn flat_images_have_no_vesselness() {
    for value in [0.0f32, 137.0, 255.0] {
        let flat = GrayF32::from_pixel(37, 23, Luma([value]));
        let zero_sum = frangi(&flat, &ours(&[1.0, 2.0, 4.0], RidgePolarity::Dark));
        assert!(zero_sum.as_raw().iter().all(|&v| v == 0.0), "ZeroSum on {value}");
        let fixed = FrangiOptions { c: StructureConstant::Fixed(7.0), ..ours(&[1.0, 2.0], RidgePolarity::Bright) };
        assert!(frangi(&flat, &fixed).as_raw().iter().all(|&v| v == 0.0), "ZeroSum fixed c on {value}");
    }
    // Kroon's kernels do not sum to zero (DESIGN.md §5.2): only a zero image is exactly flat for them.
    let zero = GrayF32::new(20, 20);
    for polarity in [RidgePolarity::Dark, RidgePolarity::Bright] {
        assert!(frangi(&zero, &paper(polarity)).as_raw().iter().all(|&v| v == 0.0));
    }
}

#[test]
fn polarity_is_symmetric() {
    let gray = load_image("original_img.gray.npy");
    // Zero-sum kernels ignore the offset, so inverting the grey scale swaps the polarities, up to
    // rounding: 255 − I is rounded in f32 (the grey levels are fractional), and at σ = 4 the
    // smoothed image (|S| ≤ 128 once centred) is differenced, which keeps its rounding — 1.6e-5
    // of V measured (σ = 1, 2 alone: below 1e-6).
    let dark = frangi(&gray, &ours(&[1.0, 2.0], RidgePolarity::Dark));
    let bright = frangi(&map(&gray, |v| 255.0 - v), &ours(&[1.0, 2.0], RidgePolarity::Bright));
    let diff = max_abs_diff(dark.as_raw(), bright.as_raw());
    println!("ZeroSum σ = 1, 2: max |Dark(I) − Bright(255 − I)| = {diff:.2e}");
    assert!(diff <= 1e-6, "{diff}");
    let dark = frangi(&gray, &ours(&[1.0, 2.0, 4.0], RidgePolarity::Dark));
    let bright = frangi(&map(&gray, |v| 255.0 - v), &ours(&[1.0, 2.0, 4.0], RidgePolarity::Bright));
    let diff = max_abs_diff(dark.as_raw(), bright.as_raw());
    println!("ZeroSum σ = 1, 2, 4: max |Dark(I) − Bright(255 − I)| = {diff:.2e}");
    assert!(diff <= 5e-5, "{diff}");
    // Kroon's kernels respond to the offset, so the symmetry is with −I.
    let dark = frangi(&gray, &paper(RidgePolarity::Dark));
    let bright = frangi(&map(&gray, |v| -v), &paper(RidgePolarity::Bright));
    let diff = max_abs_diff(dark.as_raw(), bright.as_raw());
    println!("Kroon: max |Dark(I) − Bright(−I)| = {diff:.2e}");
    assert!(diff <= 1e-6, "{diff}");
}

#[test]
fn auto_structure_constant_makes_the_output_contrast_invariant() {
    let gray = load_image("setaria_small_plant_rgb.gray.npy");
    let options = ours(&[1.0, 2.0, 3.0, 4.0], RidgePolarity::Dark);
    let reference = frangi(&gray, &options);
    for k in [0.05f32, 0.4, 3.0] {
        let scaled = frangi(&map(&gray, |v| k * v), &options);
        let diff = max_abs_diff(reference.as_raw(), scaled.as_raw());
        println!("max |V(I) − V({k}·I)| = {diff:.2e}");
        assert!(diff <= 1e-4, "k = {k}: {diff}");
    }
}

#[test]
fn output_has_the_input_shape_and_stays_in_unit_range() {
    let sizes = [(0, 0), (0, 5), (1, 1), (2, 2), (3, 3), (1, 9), (9, 1), (1, 300), (300, 1), (6, 4)];
    let options = [
        paper(RidgePolarity::Dark),
        paper(RidgePolarity::Bright),
        FrangiOptions { sigmas: vec![0.55, 4.0, 32.0], ..paper(RidgePolarity::Dark) },
        ours(&[0.55, 1.0, 8.0, 32.0], RidgePolarity::Dark),
        ours(&[2.0], RidgePolarity::Bright),
    ];
    for (w, h) in sizes {
        let image = GrayF32::from_fn(w, h, |x, y| Luma([((x * 37 + y * 101) % 256) as f32]));
        for o in &options {
            let v = frangi(&image, o);
            assert_eq!(v.dimensions(), (w, h), "{o:?}");
            assert!(v.as_raw().iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)), "{w}×{h} {o:?}");
        }
    }
    let gray = load_image("original_img.gray.npy");
    for o in &options {
        let v = frangi(&gray, o);
        assert!(v.as_raw().iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)), "{o:?}");
    }
}

#[test]
fn parallel_path_equals_serial_path() {
    let gray = load_image("original_image.gray.npy");
    assert!((gray.width() * gray.height()) as usize >= PARALLEL_MIN_PIXELS);
    for options in [paper(RidgePolarity::Dark), ours(&[1.0, 3.0, 6.0], RidgePolarity::Dark)] {
        let serial = frangi_with(&gray, &options, Execution::Serial);
        let parallel = frangi_with(&gray, &options, Execution::Parallel);
        assert_eq!(serial, parallel, "{options:?}");
    }
}
