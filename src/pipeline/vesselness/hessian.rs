//! The σ²-scaled Hessian of an image at one scale by separable convolution (or, for
//! [`Derivatives::SmoothedDifferences`], one separable smoothing and finite differences), and the
//! closed-form eigenvalues of a symmetric 2×2 matrix.
//!
//! Axes follow [`crate::pipeline::definitions`]: `x` is the column, `y` the row, so `xx` is
//! ∂²/∂col², `yy` is ∂²/∂row² and `xy` the cross term. Kroon's `Hessian2D` names them the other way
//! round (his `Dxx` differentiates along rows, i.e. our `yy`); scikit-image's `order='rc'` gives
//! `[Hrr, Hrc, Hcc] = [yy, xy, xx]`.
//!
//! # Layout of the fast path
//! Two passes per scale, streamed row by row. The horizontal pass filters an image row with the
//! three 1-D kernels at once (smooth, first, second) into a ring of `2·radius + 1` rows; the
//! vertical pass combines, for one output row, the ring's rows `y ± j` into `xx`, `xy`, `yy`, which
//! the caller consumes at once (`for_each_row`), so no full-size intermediate plane exists (the
//! three planes of the horizontal pass were 12 bytes a pixel, half the peak of a large `paper`
//! analysis, and read back from memory rather than cache). Both passes go block by block along the
//! row — two vectors of columns, each block's three sums held in registers over all taps
//! (even/odd kernel symmetry halves the multiplies) and stored once — in `pulp`'s explicit
//! vectors, 16 lanes wide with AVX-512 and 8 with AVX2 under [`super::simd::dispatch_simd`]. With
//! [`Execution::Parallel`] rayon splits the bands of [`ROWS_PER_TASK`] rows among its jobs, each
//! job with its own ring, which refilters the `2·radius` rows above its first row; every row is
//! computed by the same code in both modes, so the parallel output is bit-identical to the serial
//! one.
//!
//! [`Derivatives::SmoothedDifferences`] streams the same way through a `DifferenceWindow`: a ring
//! of rows smoothed along the row, a ring of `2·d + 1` rows of the smoothed image (each smoothed
//! down the column from the first ring), and the output row from their differences; a job's first
//! band redoes `2·(radius + d)` rows of the first ring and `2·d` of the second. Its one-kernel
//! passes run tap by tap over the whole row, auto-vectorised under [`super::simd::dispatch`]
//! (`smooth_row`).

use image::ImageBuffer;
use pulp::Simd;
use rayon::prelude::*;

use super::kernels::{Border, Derivatives, ScaleKernels, full_kernel};
use super::simd::{dispatch, dispatch_simd};
use crate::pipeline::definitions::GrayF32;

/// Images with at least this many pixels (256 × 256) use rayon in [`Execution::for_size`] (when
/// not already inside a rayon pool).
pub const PARALLEL_MIN_PIXELS: usize = 256 * 256;

/// Rows per band of the parallel row loops: the unit rayon's adaptive splitting hands out (a job
/// streams its bands in order through one ring of rows, see `for_each_row`).
pub const ROWS_PER_TASK: usize = 16;

/// Whether the row loops run on the current thread or on rayon's pool.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Execution {
    /// Everything on the calling thread.
    Serial,
    /// Rows split across rayon's pool, at least [`ROWS_PER_TASK`] rows per task.
    Parallel,
}

impl Execution {
    /// [`Execution::Parallel`] for images of at least [`PARALLEL_MIN_PIXELS`] pixels, called from
    /// outside any rayon pool; else serial.
    ///
    /// Inside a pool job — the HTTP service runs each analysis as one job on its pool of one thread
    /// per core, and the evaluation harness runs one image per job — the other threads are busy
    /// with other analyses: splitting rows only adds scheduling, and while this thread waits for a
    /// stolen half, rayon's work stealing may start a whole other queued request on it, which then
    /// finishes first (the tail latency measured in docs/performance.md).
    pub fn for_size(width: usize, height: usize) -> Self {
        let nested = rayon::current_thread_index().is_some();
        if !nested && width.saturating_mul(height) >= PARALLEL_MIN_PIXELS {
            Execution::Parallel
        } else {
            Execution::Serial
        }
    }
}

/// The three σ²-scaled Hessian components of an image, each the size of the image.
#[derive(Debug, Clone, PartialEq)]
pub struct Hessian {
    /// ∂²/∂x² (along columns; scikit-image `Hcc`, Kroon `Dyy`).
    pub xx: GrayF32,
    /// ∂²/∂x∂y (scikit-image `Hrc`, Kroon `Dxy`).
    pub xy: GrayF32,
    /// ∂²/∂y² (along rows; scikit-image `Hrr`, Kroon `Dxx`).
    pub yy: GrayF32,
}

/// One output row of the Hessian: `xx[x]`, `xy[x]`, `yy[x]` for every column `x`.
#[derive(Debug, Clone, Copy)]
pub struct HessianRow<'a> {
    /// ∂²/∂x² along the row.
    pub xx: &'a [f32],
    /// ∂²/∂x∂y along the row.
    pub xy: &'a [f32],
    /// ∂²/∂y² along the row.
    pub yy: &'a [f32],
}

/// The Hessian of `image` at the scale of `kernels` (the fast, streamed path).
pub fn hessian(image: &GrayF32, kernels: &ScaleKernels, execution: Execution) -> Hessian {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let mut planes = [vec![0.0f32; w * h], vec![0.0f32; w * h], vec![0.0f32; w * h]];
    let [xx, xy, yy] = &mut planes;
    for_each_row(
        image.as_raw(),
        w,
        kernels,
        execution,
        [xx, xy, yy],
        #[inline(always)]
        |row, [xx, xy, yy]| {
            xx.copy_from_slice(row.xx);
            xy.copy_from_slice(row.xy);
            yy.copy_from_slice(row.yy);
        },
    );
    let [xx, xy, yy] = planes.map(|p| to_image(w, h, p));
    Hessian { xx, xy, yy }
}

/// Calls `visit` with the Hessian of every row `y` of `image` (row-major, `width` columns) and the
/// rows `y` of the `N` planes of `outs` (each the size of the image), in the widest vectors the CPU
/// has: on this thread, or under [`Execution::Parallel`] in bands of rows across rayon's pool.
///
/// The rows go in bands of [`ROWS_PER_TASK`], in order through one [`Window`] per rayon job (one
/// in all when serial): the whole pass holds a few rows per task instead of three full planes,
/// and only a job's first band filters the rows above it a second time.
pub(super) fn for_each_row<const N: usize, F>(
    image: &[f32],
    width: usize,
    kernels: &ScaleKernels,
    execution: Execution,
    outs: [&mut [f32]; N],
    visit: F,
) where
    F: Fn(HessianRow<'_>, [&mut [f32]; N]) + Sync,
{
    if width == 0 || image.is_empty() {
        return;
    }
    let height = image.len() / width;
    assert_eq!(image.len(), width * height, "the image is not a whole number of rows");
    assert!(outs.iter().all(|p| p.len() == image.len()), "every output plane is the size of the image");
    let job = |window: &mut Window<'_>, (band, planes): (usize, [&mut [f32]; N])| {
        dispatch(
            #[inline(always)]
            || {
                let mut rows = planes.map(|plane| plane.chunks_mut(width));
                for y in band * ROWS_PER_TASK..((band + 1) * ROWS_PER_TASK).min(height) {
                    let out = rows.each_mut().map(|rows| rows.next().expect("one output row per image row"));
                    visit(window.row(image, y), out);
                }
            },
        )
    };
    let mut chunks = outs.map(|plane| plane.chunks_mut(ROWS_PER_TASK * width));
    let bands: Vec<[&mut [f32]; N]> = (0..height.div_ceil(ROWS_PER_TASK))
        .map(|_| chunks.each_mut().map(|chunks| chunks.next().expect("one chunk per band")))
        .collect();
    match execution {
        Execution::Serial => {
            let mut window = Window::new(width, height, kernels);
            bands.into_iter().enumerate().for_each(|band| job(&mut window, band));
        }
        Execution::Parallel => {
            bands.into_par_iter().enumerate().for_each_init(|| Window::new(width, height, kernels), job)
        }
    }
}

/// The Hessian by direct 2-D correlation with the outer products of the kernels, accumulated in
/// f64: the scalar reference the fast path is tested against. O((2r + 1)²) per pixel. Under
/// [`Derivatives::SmoothedDifferences`] the smoothed image is computed so first, in f64, and the
/// differences correlate with it, the border rule applied to each.
pub fn hessian_reference(image: &GrayF32, kernels: &ScaleKernels) -> Hessian {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let smooth = full_kernel(&kernels.smooth, false);
    let first = full_kernel(&kernels.first, true);
    let second = full_kernel(&kernels.second, false);
    let border = kernels.border;
    // Σ ky(i)·kx(j)·plane(y + i, x + j) over the kernels' offsets, outside pixels by the border rule.
    let correlate = |plane: &[f64], ky: &[f32], kx: &[f32], y: usize, x: usize| -> f64 {
        let (ry, rx) = ((ky.len() / 2) as isize, (kx.len() / 2) as isize);
        let mut acc = 0.0f64;
        for i in -ry..=ry {
            for j in -rx..=rx {
                let k = f64::from(ky[(i + ry) as usize]) * f64::from(kx[(j + rx) as usize]);
                if let (Some(y), Some(x)) =
                    (source_index(y as isize + i, h, border), source_index(x as isize + j, w, border))
                {
                    acc += k * plane[y * w + x];
                }
            }
        }
        acc
    };
    let plane = |source: &[f64], ky: &[f32], kx: &[f32]| -> Vec<f64> {
        (0..h).flat_map(|y| (0..w).map(move |x| (y, x))).map(|(y, x)| correlate(source, ky, kx, y, x)).collect()
    };
    let narrow = |data: Vec<f64>| to_image(w, h, data.into_iter().map(|v| v as f32).collect());
    let pixels: Vec<f64> = image.as_raw().iter().map(|&v| f64::from(v)).collect();
    match kernels.derivatives {
        Derivatives::Separable => Hessian {
            xx: narrow(plane(&pixels, &smooth, &second)),
            xy: narrow(plane(&pixels, &first, &first)),
            yy: narrow(plane(&pixels, &second, &smooth)),
        },
        Derivatives::SmoothedDifferences => {
            let smoothed = plane(&pixels, &smooth, &smooth);
            Hessian {
                xx: narrow(plane(&smoothed, &[1.0], &second)),
                xy: narrow(plane(&smoothed, &first, &first)),
                yy: narrow(plane(&smoothed, &second, &[1.0])),
            }
        }
    }
}

/// Eigenvalues `(λa, λb)` of the symmetric matrix `[[xx, xy], [xy, yy]]` with `|λa| ≤ |λb|`.
///
/// Closed form as Kroon's `eig2image`: `μ = (xx + yy ± √((xx − yy)² + 4·xy²)) / 2`; when
/// `|μ₊| = |μ₋|` it returns `λb = μ₋`, as his sort does.
#[inline(always)]
pub fn eigenvalues(xx: f32, xy: f32, yy: f32) -> (f32, f32) {
    let diff = xx - yy;
    let root = (diff * diff + 4.0 * xy * xy).sqrt();
    let plus = 0.5 * (xx + yy + root);
    let minus = 0.5 * (xx + yy - root);
    if plus.abs() > minus.abs() { (minus, plus) } else { (plus, minus) }
}

/// Which image row each slot of a ring of row buffers holds: image row `s` in slot `s mod slots`,
/// and after the slots one row of zeros for positions outside the image under [`Border::Zero`].
#[derive(Debug, Clone)]
struct RowRing {
    height: usize,
    border: Border,
    held: Vec<Option<usize>>,
}

impl RowRing {
    fn new(slots: usize, height: usize, border: Border) -> Self {
        RowRing { height, border, held: vec![None; slots] }
    }

    /// The slot holding position `i` of the column axis (the zero row's, `slots`, outside the
    /// image under [`Border::Zero`]), and the image row the caller must write into it first when
    /// the slot did not hold it (the slot is marked as holding it).
    fn slot(&mut self, i: isize) -> (usize, Option<usize>) {
        let slots = self.held.len();
        let Some(s) = source_index(i, self.height, self.border) else {
            return (slots, None);
        };
        let slot = s % slots;
        if self.held[slot] == Some(s) {
            return (slot, None);
        }
        self.held[slot] = Some(s);
        (slot, Some(s))
    }
}

/// The rows one task holds to give Hessian rows, by the kernels' [`Derivatives`].
#[derive(Debug, Clone)]
enum Window<'k> {
    Separable(RowWindow<'k>),
    SmoothedDifferences(DifferenceWindow<'k>),
}

impl<'k> Window<'k> {
    /// An empty window over an image of `width × height` (both non-zero) for `kernels`.
    fn new(width: usize, height: usize, kernels: &'k ScaleKernels) -> Self {
        match kernels.derivatives {
            Derivatives::Separable => Window::Separable(RowWindow::new(width, height, kernels)),
            Derivatives::SmoothedDifferences => {
                // Zero padding would put a step at the border of the smoothed image: another
                // operator than the zero-padded separable one, so not offered.
                assert_eq!(kernels.border, Border::Reflect, "smoothed differences reflect at the border");
                assert_eq!(kernels.first.len(), kernels.second.len(), "first and second differences of one half-width");
                Window::SmoothedDifferences(DifferenceWindow::new(width, height, kernels))
            }
        }
    }

    /// The Hessian of row `y` of `image`.
    #[inline(always)]
    fn row(&mut self, image: &[f32], y: usize) -> HessianRow<'_> {
        match self {
            Window::Separable(window) => window.row(image, y),
            Window::SmoothedDifferences(window) => window.row(image, y),
        }
    }
}

/// [`RowWindow`]'s counterpart for [`Derivatives::SmoothedDifferences`]: a ring of
/// `slots = min(2·radius + 1, height)` image rows smoothed along the row (and a row of zeros),
/// filled as in [`RowWindow`]; a ring of `2·d + 1` rows of the smoothed image S (`d` the
/// differences' half-width; and a row of zeros), each padded by `d` columns by the border rule,
/// image row `s` in slot `s mod (2·d + 1)`, made from the first ring when first needed; and the
/// output row, the differences of S's rows `y − d ..= y + d`. Those are asked for in that order
/// and each needs only its own `2·radius + 1` rows of the first ring, so rows visited in order
/// smooth each image row once along the row and once down the column.
#[derive(Debug, Clone)]
struct DifferenceWindow<'k> {
    width: usize,
    kernels: &'k ScaleKernels,
    /// The differences' half-width.
    d: usize,
    /// The image row in each slot of `across`.
    held: RowRing,
    /// `slots + 1` rows smoothed along the row, the last one 0.
    across: Vec<f32>,
    /// One image row with `radius` border values on each side.
    padded: Vec<f32>,
    /// For each tap j = 0..=radius, the offsets in `padded` of the columns x + j and x − j.
    columns: Vec<(usize, usize)>,
    /// The image row in each slot of `smoothed`.
    smoothed_held: RowRing,
    /// `2·d + 1` rows of S and a row of zeros, each `width + 2·d` long.
    smoothed: Vec<f32>,
    /// The offsets in `smoothed` of S's rows `y − d ..= y + d`.
    smoothed_rows: Vec<usize>,
    /// For each tap j, the offsets in `across` of the rows s + j and s − j.
    rows: Vec<(usize, usize)>,
    /// One row of S's first differences along the row (for xy).
    along: Vec<f32>,
    /// The xx, xy, yy output row.
    out: [Vec<f32>; 3],
}

impl<'k> DifferenceWindow<'k> {
    fn new(width: usize, height: usize, kernels: &'k ScaleKernels) -> Self {
        debug_assert!(width > 0 && height > 0);
        let d = kernels.first.len() - 1;
        let (r, slots) = (kernels.radius, (2 * kernels.radius + 1).min(height));
        DifferenceWindow {
            width,
            kernels,
            d,
            held: RowRing::new(slots, height, kernels.border),
            across: vec![0.0; (slots + 1) * width],
            padded: vec![0.0; width + 2 * r],
            columns: (0..=r).map(|j| (r + j, r - j)).collect(),
            smoothed_held: RowRing::new(2 * d + 1, height, kernels.border),
            smoothed: vec![0.0; (2 * d + 2) * (width + 2 * d)],
            smoothed_rows: Vec::with_capacity(2 * d + 1),
            rows: Vec::with_capacity(r + 1),
            along: vec![0.0; width],
            out: std::array::from_fn(|_| vec![0.0; width]),
        }
    }

    /// The Hessian of row `y` of `image`.
    #[inline(always)]
    fn row(&mut self, image: &[f32], y: usize) -> HessianRow<'_> {
        let d = self.d;
        let mut rows = std::mem::take(&mut self.smoothed_rows);
        rows.clear();
        rows.extend((-(d as isize)..=d as isize).map(|i| self.smoothed_offset(image, y as isize + i)));
        self.smoothed_rows = rows;
        let (w, stride, rows) = (self.width, self.width + 2 * d, &self.smoothed_rows);
        let smoothed = &self.smoothed;
        let row = |i: usize| &smoothed[rows[i]..rows[i] + stride];
        let (first, second) = (&self.kernels.first, &self.kernels.second);
        let [xx, xy, yy] = &mut self.out;
        // xx: `second` along the middle row; yy: `second` down the column.
        let centre = &row(d)[d..d + w];
        for (o, &c) in xx.iter_mut().zip(centre) {
            *o = second[0] * c;
        }
        yy.copy_from_slice(xx);
        for j in 1..=d {
            let (k, mid) = (second[j], row(d));
            for ((o, &a), &b) in xx.iter_mut().zip(&mid[d + j..]).zip(&mid[d - j..]) {
                *o += k * (a + b);
            }
            for ((o, &a), &b) in yy.iter_mut().zip(&row(d + j)[d..]).zip(&row(d - j)[d..]) {
                *o += k * (a + b);
            }
        }
        // xy: `first` down the column of `first` along the rows.
        xy.fill(0.0);
        let along = &mut self.along;
        for i in 1..=d {
            for (k, r) in [(first[i], row(d + i)), (-first[i], row(d - i))] {
                along.fill(0.0);
                for (j, &kj) in first.iter().enumerate().skip(1) {
                    for ((o, &a), &b) in along.iter_mut().zip(&r[d + j..]).zip(&r[d - j..]) {
                        *o += kj * (a - b);
                    }
                }
                for (o, &g) in xy.iter_mut().zip(along.iter()) {
                    *o += k * g;
                }
            }
        }
        HessianRow { xx, xy, yy }
    }

    /// The offset in `smoothed` of S's row at position `i` of the column axis (padded by `d`
    /// columns), after computing the image row it maps to if its slot does not hold it yet.
    fn smoothed_offset(&mut self, image: &[f32], i: isize) -> usize {
        let (w, d) = (self.width, self.d);
        let stride = w + 2 * d;
        let (slot, fill) = self.smoothed_held.slot(i);
        if let Some(s) = fill {
            self.rows.clear();
            for j in 0..=self.kernels.radius as isize {
                let (down, up) = (self.across_offset(image, s as isize + j), self.across_offset(image, s as isize - j));
                self.rows.push((down, up));
            }
            let out = &mut self.smoothed[slot * stride..(slot + 1) * stride];
            let (taps, offsets) = (&self.kernels.smooth, &self.rows);
            smooth_row(&self.across, taps, offsets, &mut out[d..d + w]);
            pad_sides(out, d, self.kernels.border);
        }
        slot * stride
    }

    /// The offset in `across` of the row at position `i` of the column axis smoothed along the
    /// row, after smoothing the image row it maps to if its slot does not hold it yet.
    fn across_offset(&mut self, image: &[f32], i: isize) -> usize {
        let w = self.width;
        let (slot, fill) = self.held.slot(i);
        if let Some(s) = fill {
            pad_row(&image[s * w..(s + 1) * w], self.kernels, &mut self.padded);
            let out = &mut self.across[slot * w..(slot + 1) * w];
            smooth_row(&self.padded, &self.kernels.smooth, &self.columns, out);
        }
        slot * w
    }
}

/// The horizontal-pass rows one task holds, and its vertical-pass output row.
///
/// A ring of `slots = min(2·radius + 1, height)` rows per factor (smooth, first, second) and a
/// row of zeros (rows outside the image under [`Border::Zero`]); image row `s` is filtered into
/// slot `s mod slots` when first needed. The rows that output row `y` reads, `y ± j` mapped by the
/// border rule, form an interval of at most `slots` rows (neighbouring positions map to the same
/// or neighbouring rows), so they sit in distinct slots, and rows visited in order filter each
/// image row once, plus `2·radius` rows when a band starts inside the image.
#[derive(Debug, Clone)]
struct RowWindow<'k> {
    width: usize,
    kernels: &'k ScaleKernels,
    /// The image row in each slot.
    held: RowRing,
    /// Smooth, first, second: `slots + 1` rows each, the last one 0.
    planes: [Vec<f32>; 3],
    /// One image row with `radius` border values on each side.
    padded: Vec<f32>,
    /// The xx, xy, yy output row.
    out: [Vec<f32>; 3],
    /// For each tap j = 0..=radius, the offsets in `planes` of the rows y + j and y − j.
    rows: Vec<(usize, usize)>,
}

impl<'k> RowWindow<'k> {
    /// An empty window over an image of `width × height` (both non-zero) for `kernels`.
    fn new(width: usize, height: usize, kernels: &'k ScaleKernels) -> Self {
        debug_assert!(width > 0 && height > 0);
        let slots = (2 * kernels.radius + 1).min(height);
        RowWindow {
            width,
            kernels,
            held: RowRing::new(slots, height, kernels.border),
            planes: std::array::from_fn(|_| vec![0.0; (slots + 1) * width]),
            padded: vec![0.0; width + 2 * kernels.radius],
            out: std::array::from_fn(|_| vec![0.0; width]),
            rows: Vec::with_capacity(kernels.radius + 1),
        }
    }

    /// The Hessian of row `y` of `image` (see the module doc for the layout).
    #[inline(always)]
    fn row(&mut self, image: &[f32], y: usize) -> HessianRow<'_> {
        self.rows.clear();
        for j in 0..=self.kernels.radius as isize {
            let (down, up) = (self.offset(image, y as isize + j), self.offset(image, y as isize - j));
            self.rows.push((down, up));
        }
        let [smooth, first, second] = &self.planes;
        let [xx, xy, yy] = &mut self.out;
        let (planes, kernels, rows) = ([&smooth[..], &first[..], &second[..]], self.kernels, &self.rows[..]);
        dispatch_simd(VerticalRow { planes, kernels, rows, out: [&mut xx[..], &mut xy[..], &mut yy[..]] });
        HessianRow { xx, xy, yy }
    }

    /// The offset in `planes` of the horizontal-pass row at position `i` of the row axis, after
    /// filtering the image row it maps to if its slot does not hold it yet.
    fn offset(&mut self, image: &[f32], i: isize) -> usize {
        let w = self.width;
        let (slot, fill) = self.held.slot(i);
        if let Some(s) = fill {
            let at = slot * w..(slot + 1) * w;
            let [smooth, first, second] = &mut self.planes;
            let out = [&mut smooth[at.clone()], &mut first[at.clone()], &mut second[at]];
            filter_row(&image[s * w..(s + 1) * w], self.kernels, &mut self.padded, out);
        }
        slot * w
    }
}

/// Filters one row with the three kernels of `kernels` at once (the horizontal pass): pads it by
/// the border rule into `padded`, then runs [`HorizontalRow`].
fn filter_row(row: &[f32], kernels: &ScaleKernels, padded: &mut [f32], out: [&mut [f32]; 3]) {
    pad_row(row, kernels, padded);
    dispatch_simd(HorizontalRow { padded, kernels, out });
}

/// `row` with `kernels.radius` values on each side by the border rule, into `padded`.
fn pad_row(row: &[f32], kernels: &ScaleKernels, padded: &mut [f32]) {
    let r = kernels.radius;
    padded[r..r + row.len()].copy_from_slice(row);
    pad_sides(padded, r, kernels.border);
}

/// Fills the `pad` values on each side of `padded` from the row between them by the border rule.
fn pad_sides(padded: &mut [f32], pad: usize, border: Border) {
    let w = padded.len() - 2 * pad;
    for i in (0..pad).chain(pad + w..w + 2 * pad) {
        padded[i] = source_index(i as isize - pad as isize, w, border).map_or(0.0, |x| padded[pad + x]);
    }
}

/// `S::F32_LANES` values of `slice` from `at` as one vector (any alignment).
#[inline(always)]
fn load<S: Simd>(slice: &[f32], at: usize) -> S::f32s {
    S::as_simd_f32s(&slice[at..at + S::F32_LANES]).0[0]
}

/// Writes one vector into `slice` from `at`.
#[inline(always)]
fn store<S: Simd>(slice: &mut [f32], at: usize, value: S::f32s) {
    S::as_mut_simd_f32s(&mut slice[at..at + S::F32_LANES]).0[0] = value;
}

/// Tap `j` of the smooth, first- and second-derivative kernels, each in every lane.
#[inline(always)]
fn taps<S: Simd>(simd: S, kernels: &ScaleKernels, j: usize) -> [S::f32s; 3] {
    [kernels.smooth[j], kernels.first[j], kernels.second[j]].map(|k| simd.splat_f32s(k))
}

/// Writes three blocks of `N` vectors from column `x` into the three `out` rows.
#[inline(always)]
fn store_blocks<S: Simd, const N: usize>(out: &mut [&mut [f32]; 3], x: usize, blocks: [[S::f32s; N]; 3]) {
    for (row, block) in out.iter_mut().zip(blocks) {
        for (n, vector) in block.into_iter().enumerate() {
            store::<S>(row, x + n * S::F32_LANES, vector);
        }
    }
}

/// Runs `block(simd, x)` over a row of `width` columns: `N = 2` vectors of columns at a time while
/// they last, then one vector, then single columns. A block's sums stay in registers over all taps
/// and are stored once. (The tap-by-tap loops over whole rows this replaced re-read and re-wrote
/// the three output rows at every tap and were load/store-bound; blocked code left to the
/// auto-vectoriser compiled well in one binary and badly in another, hence `pulp`'s explicit
/// vectors. With one kernel and one output row, [`smooth_row`]'s tap-by-tap loops are the cheaper:
/// callgrind counted the σ = 4 smoothing at 19.6 M instructions a 384×512 request in blocks of
/// explicit vectors, whose indexed loads outweighed one multiply-add, and 8.7 M tap by tap.)
/// Every column gets the same operations in the same order whatever its block, and
/// lane-wise IEEE arithmetic does not depend on the width, so the blocking does not change a bit.
macro_rules! by_blocks {
    ($simd:ident, $width:expr, $block:ident($($arg:expr),*)) => {{
        let (width, lanes) = ($width, S::F32_LANES);
        let mut x = 0;
        while x + 2 * lanes <= width {
            $block::<S, 2>($simd, x, $($arg),*);
            x += 2 * lanes;
        }
        while x + lanes <= width {
            $block::<S, 1>($simd, x, $($arg),*);
            x += lanes;
        }
        let scalar = pulp::Scalar::new();
        while x < width {
            $block::<pulp::Scalar, 1>(scalar, x, $($arg),*);
            x += 1;
        }
    }};
}

/// The horizontal pass of one row (see [`filter_row`]) as a `pulp` operation.
struct HorizontalRow<'a> {
    padded: &'a [f32],
    kernels: &'a ScaleKernels,
    /// The smooth, first- and second-derivative outputs.
    out: [&'a mut [f32]; 3],
}

impl pulp::WithSimd for HorizontalRow<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let HorizontalRow { padded, kernels, mut out } = self;
        by_blocks!(simd, out[0].len(), horizontal_block(padded, kernels, &mut out));
    }
}

/// Columns `x ..` of `N` vectors of the horizontal pass: `Σ k(j)·(in(x + j) ± in(x − j))` for
/// j = 0, 1, …, radius, `padded` the row with `radius` border values on each side.
#[inline(always)]
fn horizontal_block<S: Simd, const N: usize>(
    simd: S,
    x: usize,
    padded: &[f32],
    kernels: &ScaleKernels,
    out: &mut [&mut [f32]; 3],
) {
    let (r, lanes) = (kernels.radius, S::F32_LANES);
    let at = |offset: usize, n: usize| load::<S>(padded, offset + x + n * lanes);
    let zero = simd.splat_f32s(0.0);
    let (mut smooth, mut first, mut second) = ([zero; N], [zero; N], [zero; N]);
    let (ks0, kd0) = (simd.splat_f32s(kernels.smooth[0]), simd.splat_f32s(kernels.second[0]));
    for n in 0..N {
        let centre = at(r, n);
        smooth[n] = simd.mul_f32s(ks0, centre);
        second[n] = simd.mul_f32s(kd0, centre);
    }
    for j in 1..=r {
        let [ks, kf, kd] = taps(simd, kernels, j);
        for n in 0..N {
            let (plus, minus) = (at(r + j, n), at(r - j, n));
            let (sum, diff) = (simd.add_f32s(plus, minus), simd.sub_f32s(plus, minus));
            smooth[n] = simd.add_f32s(smooth[n], simd.mul_f32s(ks, sum));
            first[n] = simd.add_f32s(first[n], simd.mul_f32s(kf, diff));
            second[n] = simd.add_f32s(second[n], simd.mul_f32s(kd, sum));
        }
    }
    store_blocks::<S, N>(out, x, [smooth, first, second]);
}

/// One even smoothing pass: `out[x] = Σ_j taps[j]·(plane[a_j + x] + plane[b_j + x])` with
/// `(a_j, b_j) = offsets[j]` (`a_0` the centre, counted once) — along a padded row (offsets
/// `radius ± j`) or down the rows of a ring (their offsets). Tap by tap over the whole row, left
/// to the auto-vectoriser under [`dispatch`]: with one kernel, the blocked explicit vectors of
/// the separable passes spend more on their indexed loads than on the arithmetic, while a row of
/// output stays in L1 between taps.
fn smooth_row(plane: &[f32], taps: &[f32], offsets: &[(usize, usize)], out: &mut [f32]) {
    dispatch(
        #[inline(always)]
        || {
            let w = out.len();
            let centre = &plane[offsets[0].0..offsets[0].0 + w];
            for (o, &c) in out.iter_mut().zip(centre) {
                *o = taps[0] * c;
            }
            for (&k, &(down, up)) in taps.iter().zip(offsets).skip(1) {
                let (down, up) = (&plane[down..down + w], &plane[up..up + w]);
                for ((o, &a), &b) in out.iter_mut().zip(down).zip(up) {
                    *o += k * (a + b);
                }
            }
        },
    )
}

/// The vertical pass of one output row (see [`RowWindow::row`]) as a `pulp` operation.
struct VerticalRow<'a> {
    /// The horizontal-pass buffers: smooth, first, second.
    planes: [&'a [f32]; 3],
    kernels: &'a ScaleKernels,
    /// For each tap j, the buffer offsets of the source rows y + j and y − j.
    rows: &'a [(usize, usize)],
    /// The xx, xy and yy outputs.
    out: [&'a mut [f32]; 3],
}

impl pulp::WithSimd for VerticalRow<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let VerticalRow { planes, kernels, rows, mut out } = self;
        by_blocks!(simd, out[0].len(), vertical_block(planes, kernels, rows, &mut out));
    }
}

/// Columns `x ..` of `N` vectors of the vertical pass: xx, xy, yy from the buffered rows y ± j.
#[inline(always)]
fn vertical_block<S: Simd, const N: usize>(
    simd: S,
    x: usize,
    planes: [&[f32]; 3],
    kernels: &ScaleKernels,
    rows: &[(usize, usize)],
    out: &mut [&mut [f32]; 3],
) {
    let [smooth, first, second] = planes;
    let lanes = S::F32_LANES;
    let at = |plane: &[f32], offset: usize, n: usize| load::<S>(plane, offset + x + n * lanes);
    let zero = simd.splat_f32s(0.0);
    let (mut xx, mut xy, mut yy) = ([zero; N], [zero; N], [zero; N]);
    let (ks0, kd0) = (simd.splat_f32s(kernels.smooth[0]), simd.splat_f32s(kernels.second[0]));
    let centre = rows[0].0;
    for n in 0..N {
        xx[n] = simd.mul_f32s(ks0, at(second, centre, n));
        yy[n] = simd.mul_f32s(kd0, at(smooth, centre, n));
    }
    for (j, &(dn, up)) in rows.iter().enumerate().skip(1) {
        let [ks, kf, kd] = taps(simd, kernels, j);
        for n in 0..N {
            let d = simd.add_f32s(at(second, dn, n), at(second, up, n));
            let f = simd.sub_f32s(at(first, dn, n), at(first, up, n));
            let s = simd.add_f32s(at(smooth, dn, n), at(smooth, up, n));
            xx[n] = simd.add_f32s(xx[n], simd.mul_f32s(ks, d));
            xy[n] = simd.add_f32s(xy[n], simd.mul_f32s(kf, f));
            yy[n] = simd.add_f32s(yy[n], simd.mul_f32s(kd, s));
        }
    }
    store_blocks::<S, N>(out, x, [xx, xy, yy]);
}

/// The in-image index read for position `i` of an axis of length `n` (> 0), `None` for a zero.
fn source_index(i: isize, n: usize, border: Border) -> Option<usize> {
    if (0..n as isize).contains(&i) {
        return Some(i as usize);
    }
    match border {
        Border::Zero => None,
        Border::Reflect => {
            // Period 2n: a b c d | d c b a | a b c d …
            let m = i.rem_euclid(2 * n as isize) as usize;
            Some(if m < n { m } else { 2 * n - 1 - m })
        }
    }
}

fn to_image(w: usize, h: usize, data: Vec<f32>) -> GrayF32 {
    ImageBuffer::from_raw(w as u32, h as u32, data).expect("buffer matches the image size")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_noise::SplitMix64;
    use image::Luma;

    fn pseudo_random_image(w: u32, h: u32, seed: u32) -> GrayF32 {
        let mut rng = SplitMix64::new(u64::from(seed));
        GrayF32::from_fn(w, h, |_, _| Luma([rng.below(256) as f32]))
    }

    fn max_abs_diff(a: &GrayF32, b: &GrayF32) -> f32 {
        a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
    }

    fn max_abs(a: &GrayF32) -> f32 {
        a.as_raw().iter().map(|x| x.abs()).fold(0.0, f32::max)
    }

    /// f32 rounding bound: a few ulps of the largest input times the kernel's L1 norm.
    fn assert_close(fast: &Hessian, reference: &Hessian, image: &GrayF32, k: &ScaleKernels, what: &str) {
        let l1 = |half: &[f32], odd: bool| full_kernel(half, odd).iter().map(|v| v.abs()).sum::<f32>();
        let (s, f, d) = (l1(&k.smooth, false), l1(&k.first, true), l1(&k.second, false));
        let scale = 4.0 * f32::EPSILON * max_abs(image);
        for (fa, r, name, norm) in [
            (&fast.xx, &reference.xx, "xx", s * d),
            (&fast.xy, &reference.xy, "xy", f * f),
            (&fast.yy, &reference.yy, "yy", s * d),
        ] {
            let tolerance = scale * norm;
            let diff = max_abs_diff(fa, r);
            assert!(diff <= tolerance, "{what} {name}: max |fast − reference| = {diff} > {tolerance}");
        }
    }

    #[test]
    fn fast_path_equals_direct_convolution() {
        // Sizes include images narrower and shorter than the kernels (repeated reflection).
        for (w, h) in [(1, 1), (2, 2), (1, 7), (9, 1), (3, 3), (17, 11), (40, 33)] {
            let image = pseudo_random_image(w, h, w * 31 + h);
            for sigma in [0.55f32, 1.0, 2.5, 4.0] {
                let separable = ScaleKernels::zero_sum_separable(sigma);
                for kernels in [ScaleKernels::kroon(sigma), separable, ScaleKernels::smoothed_differences(sigma)] {
                    let fast = hessian(&image, &kernels, Execution::Serial);
                    let reference = hessian_reference(&image, &kernels);
                    assert_close(
                        &fast,
                        &reference,
                        &image,
                        &kernels,
                        &format!("{w}×{h} σ={sigma} {:?} {:?}", kernels.border, kernels.derivatives),
                    );
                }
            }
        }
    }

    #[test]
    fn parallel_only_outside_a_pool_and_above_the_size() {
        assert_eq!(Execution::for_size(300, 260), Execution::Parallel);
        assert_eq!(Execution::for_size(100, 100), Execution::Serial);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        assert_eq!(pool.install(|| Execution::for_size(300, 260)), Execution::Serial);
    }

    #[test]
    fn parallel_equals_serial() {
        let image = pseudo_random_image(300, 260, 7);
        let kernels = [ScaleKernels::kroon(0.55), ScaleKernels::zero_sum_separable(3.0), ScaleKernels::zero_sum(3.0)];
        for kernels in kernels {
            assert_eq!(hessian(&image, &kernels, Execution::Serial), hessian(&image, &kernels, Execution::Parallel));
        }
    }

    #[test]
    fn the_ring_gives_every_row_whatever_order_the_rows_are_asked_in() {
        // Rows out of order evict and refilter slots (as a rayon job starting mid-image does);
        // each must still equal the in-order result. 30 rows: the σ = 2 ring (17 slots) and the
        // σ = 3 one (25 slots; smoothed differences) wrap.
        let image = pseudo_random_image(23, 30, 5);
        for kernels in [ScaleKernels::kroon(2.0), ScaleKernels::zero_sum(2.0), ScaleKernels::zero_sum(3.0)] {
            let in_order = hessian(&image, &kernels, Execution::Serial);
            let mut window = Window::new(23, 30, &kernels);
            for y in [29, 0, 15, 14, 3, 28, 16, 1, 29, 7, 22] {
                let row = window.row(image.as_raw(), y);
                let want = |plane: &GrayF32| plane.as_raw()[y * 23..(y + 1) * 23].to_vec();
                assert_eq!(row.xx, want(&in_order.xx), "row {y} xx {:?}", kernels.derivatives);
                assert_eq!(row.xy, want(&in_order.xy), "row {y} xy {:?}", kernels.derivatives);
                assert_eq!(row.yy, want(&in_order.yy), "row {y} yy {:?}", kernels.derivatives);
            }
        }
    }

    #[test]
    fn zero_sum_hessian_of_a_quadratic_is_exact_in_the_interior() {
        // f = 0.5·a·x² + b·x·y + 0.5·c·y²: Hessian [[a, b], [b, c]], × σ².
        // Both derivative styles: σ = 4 differentiates the smoothed image.
        let (a, b, c) = (0.3f32, -0.2f32, 0.7f32);
        let image = GrayF32::from_fn(81, 81, |x, y| {
            let (x, y) = (x as f32 - 40.0, y as f32 - 40.0);
            Luma([0.5 * a * x * x + b * x * y + 0.5 * c * y * y])
        });
        for sigma in [1.5f32, 4.0] {
            let kernels = ScaleKernels::zero_sum(sigma);
            let hess = hessian(&image, &kernels, Execution::Serial);
            let s2 = sigma * sigma;
            for (x, y) in [(40u32, 40u32), (32, 45), (47, 34)] {
                let what = format!("σ={sigma} {:?} at ({x}, {y})", kernels.derivatives);
                // f32 rounding of the smoothed quadratic (≈ 600 at these points), differenced.
                let tolerance = if sigma < 3.0 { 1e-3 } else { 2e-3 };
                assert!((hess.xx.get_pixel(x, y)[0] - a * s2).abs() < tolerance, "{what}");
                assert!((hess.xy.get_pixel(x, y)[0] - b * s2).abs() < tolerance, "{what}");
                assert!((hess.yy.get_pixel(x, y)[0] - c * s2).abs() < tolerance, "{what}");
            }
        }
    }

    #[test]
    fn eigenvalues_are_sorted_by_magnitude() {
        assert_eq!(eigenvalues(1.0, 0.0, -3.0), (1.0, -3.0));
        assert_eq!(eigenvalues(-3.0, 0.0, 1.0), (1.0, -3.0));
        let (la, lb) = eigenvalues(2.0, 1.0, 2.0);
        assert!((la - 1.0).abs() < 1e-6 && (lb - 3.0).abs() < 1e-6);
        // Kroon's tie: |μ₊| = |μ₋| keeps λb = μ₋.
        assert_eq!(eigenvalues(0.0, 2.0, 0.0), (2.0, -2.0));
        assert_eq!(eigenvalues(0.0, 0.0, 0.0), (0.0, 0.0));
    }

    #[test]
    fn reflect_index_repeats_with_period_2n() {
        let idx: Vec<_> = (-5..8).map(|i| source_index(i, 3, Border::Reflect).unwrap()).collect();
        assert_eq!(idx, vec![1, 2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0, 1]);
        assert_eq!(source_index(-1, 1, Border::Reflect), Some(0));
        assert_eq!(source_index(-1, 3, Border::Zero), None);
        assert_eq!(source_index(3, 3, Border::Zero), None);
    }
}
