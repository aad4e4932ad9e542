//! The 12 MP ↔ 384×512 equivalence on a harness scene: sizes in pixels follow the image, so a
//! 3000×4000 photo and its 384×512 copy give the same branches (moved here from the library's
//! tests/pipeline.rs with the generator).

use plantbranch::pipeline::definitions::Point;
use plantbranch::pipeline::resize::downscale_area;
use plantbranch::pipeline::{Model, Options, Preset, analyze};
use plantbranch_eval::scene::{Scene, SizeSet, scene_specs};

#[test]
fn a_12_mp_scene_and_its_384x512_copy_give_the_same_branches() {
    let spec = scene_specs(40, 2013, SizeSet::All)
        .into_iter()
        .find(|s| (s.width, s.height) == (3000, 4000))
        .expect("the set has a 12 MP scene");
    let photo = Scene::generate(&spec).photographs(&[1.0]).remove(0).image;
    let small = downscale_area(&photo, 384, 512);
    let options = Options::preset_for(Preset::Default, Model::Lines);
    let (big, little) = (analyze(&photo, &options).unwrap(), analyze(&small, &options).unwrap());
    assert!(big.branches.len() >= 2, "a plant is found: {:?}", big.branches);
    assert_eq!(big.branches.len(), little.branches.len(), "{:?}\nvs\n{:?}", big.branches, little.branches);
    // End points within 2 % of the 12 MP diagonal, the small copy's mapped to 12 MP pixels.
    let tolerance = 0.02 * 3000f64.hypot(4000.0);
    let scale = 3000.0 / 384.0;
    let up = |p: Point| Point::new((p.x + 0.5) * scale - 0.5, (p.y + 0.5) * scale - 0.5);
    for (a, b) in big.branches.iter().zip(&little.branches) {
        let (s, e) = (up(b.start), up(b.end));
        let direct = a.start.distance(s).max(a.end.distance(e));
        let swapped = a.start.distance(e).max(a.end.distance(s));
        assert!(direct.min(swapped) <= tolerance, "{a:?} vs {b:?} ({} px)", direct.min(swapped));
    }
}
