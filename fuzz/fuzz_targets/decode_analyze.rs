//! Bytes → `decode_image` → `analyze` with both presets and the skeleton model: never a panic, never an error on an image
//! that decoded, and every branch inside the photo. The reduced-scale decodes (a JPEG at 1/2 and 1/4 in the DCT domain)
//! of the same bytes: never a panic, and the upload's size kept.
//!
//! The pixel limit is tight (256 × 256) so that one run stays in milliseconds; strips such as
//! 16 × 4096 still reach the downscaling paths (`max_side_px` of preset `default`, the overlay's).

#![no_main]

use libfuzzer_sys::fuzz_target;
use plantbranch::pipeline::decode::{DecodeLimits, MIN_SIDE_PX, decode_image, decode_image_scaled};
use plantbranch::pipeline::definitions::RidgePolarity;
use plantbranch::pipeline::{Model, Options, Preset, analyze};
use plantbranch_fuzz::check_analysis;

const LIMITS: DecodeLimits = DecodeLimits { max_pixels: 256 * 256 };

fuzz_target!(|data: &[u8]| {
    // A side of 16 takes JPEGs from 64 px to 1/4, of 64 those from 128 px to 1/2.
    let scaled = [16, 64].map(|side| decode_image_scaled(data, &LIMITS, side));
    let Ok(decoded) = decode_image(data, &LIMITS) else { return };
    for reduced in scaled.iter().flatten() {
        assert_eq!((reduced.width, reduced.height), (decoded.width, decoded.height), "a reduced decode's upload size");
        let (w, h) = reduced.rgb.dimensions();
        assert!(w <= decoded.width && h <= decoded.height && w > 0 && h > 0, "reduced to {w}×{h}");
    }
    let (w, h) = decoded.rgb.dimensions();
    assert!(w >= MIN_SIDE_PX && h >= MIN_SIDE_PX, "decoded {w}×{h}, below the minimum side");
    assert!(u64::from(w) * u64::from(h) <= LIMITS.max_pixels, "decoded {w}×{h}, above the pixel limit");
    assert!((1..=8).contains(&decoded.orientation), "orientation {}", decoded.orientation);
    // The skeleton model with both polarities: a mesh, a net or noise is where its graph is
    // densest (seeds `mesh_*`).
    let mut skeleton = Options::preset_for(Preset::Default, Model::Skeleton);
    skeleton.frangi.polarity = RidgePolarity::Both;
    for options in [Options::default_preset(), Options::paper(), skeleton] {
        match analyze(&decoded.rgb, &options) {
            Ok(analysis) => check_analysis(&analysis, w, h, &options),
            Err(e) => panic!("a decoded {w}×{h} image fails with preset {}: {e}", options.preset.as_str()),
        }
    }
});
