//! What every fuzz target checks of an analysis it got back.

use plantbranch::pipeline::definitions::Point;
use plantbranch::pipeline::{Analysis, Options, OverlayMode};

/// Panics unless `analysis` describes a `width × height` photo analysed with `options`: the sizes
/// as documented and every branch end inside the photo.
pub fn check_analysis(analysis: &Analysis, width: u32, height: u32, options: &Options) {
    let preset = options.preset.as_str();
    assert_eq!((analysis.width, analysis.height), (width, height), "{preset}: reported size");
    let (aw, ah) = (analysis.analysed_width, analysis.analysed_height);
    assert!(aw >= 1 && ah >= 1 && aw <= width && ah <= height, "{preset}: analysed {aw}×{ah} of {width}×{height}");
    if options.max_side_px != 0 {
        assert!(aw.max(ah) <= options.max_side_px, "{preset}: analysed {aw}×{ah}, max_side_px {}", options.max_side_px);
    }
    for (i, b) in analysis.branches.iter().enumerate() {
        for p in [b.start, b.end] {
            assert!(inside(p, width, height), "{preset}: branch {i} leaves the {width}×{height} photo: {b:?}");
        }
        assert!((-90.0..90.0).contains(&b.theta_deg) && b.rho_px.is_finite(), "{preset}: branch {i}: {b:?}");
        assert!((0.0..180.0).contains(&b.angle_deg()), "{preset}: branch {i}: {b:?}");
    }
    match (options.overlay_mode, &analysis.overlay) {
        (OverlayMode::Inline, Some(overlay)) => {
            let (ow, oh) = overlay.dimensions();
            let max = options.overlay.max_side_px;
            assert!(ow >= 1 && oh >= 1 && ow.max(oh) <= max.max(width.max(height)), "{preset}: overlay {ow}×{oh}");
        }
        (OverlayMode::None, None) => {}
        (mode, overlay) => panic!("{preset}: overlay {mode:?} gave {:?}", overlay.as_ref().map(|o| o.dimensions())),
    }
}

/// Whether `p` lies on the photo: pixel centres run `0..=width − 1` (`definitions.rs`), and a point
/// mapped back from a downscaled copy may reach the outer edge of the border pixels, half a pixel out.
fn inside(p: Point, width: u32, height: u32) -> bool {
    const EDGE: f64 = 0.5 + 1e-6;
    (-EDGE..=f64::from(width) - 1.0 + EDGE).contains(&p.x) && (-EDGE..=f64::from(height) - 1.0 + EDGE).contains(&p.y)
}
