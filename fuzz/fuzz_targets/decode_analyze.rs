//! Bytes → `decode_image` → `analyze` with both presets and the skeleton model: never a panic, never an error on an image
//! that decoded, and every branch inside the photo.
//!
//! The pixel limit is tight (256 × 256) so that one run stays in milliseconds; strips such as
//! 16 × 4096 still reach the downscaling paths (`max_side_px` of preset `default`, the overlay's).

#![no_main]

use libfuzzer_sys::fuzz_target;
use plantbranch::pipeline::decode::{DecodeLimits, MIN_SIDE_PX, decode_image};
use plantbranch::pipeline::definitions::RidgePolarity;
use plantbranch::pipeline::{Model, Options, Preset, analyze};
use plantbranch_fuzz::check_analysis;

const LIMITS: DecodeLimits = DecodeLimits { max_pixels: 256 * 256 };

fuzz_target!(|data: &[u8]| {
    let Ok(decoded) = decode_image(data, &LIMITS) else { return };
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
