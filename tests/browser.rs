//! The upload page (`GET /`) end to end in a real browser: Debian's headless Chromium driven by
//! playwright-core (`tests/browser/upload.spec.mjs`) against a real server on 127.0.0.1:0.
//!
//! Needs `/usr/bin/chromium`, `node` and `tests/browser/node_modules`; `./scripts/test.sh` installs
//! all three. Without them these tests fail, they do not skip. The screenshot the script takes is
//! `target/browser/upload.png` (the CI artefact; `upload-with-key.png` from the run with API keys).

use std::path::{Path, PathBuf};
use std::process::Command;

use image::{Rgb, RgbImage};
use plantbranch::config::{ApiKeys, Config};
use plantbranch::startup::Application;

#[path = "common/exif.rs"]
mod exif;

const CHROMIUM: &str = "/usr/bin/chromium";
const SETUP: &str = "run ./scripts/test.sh once: it installs Debian's chromium and `npm ci --prefix tests/browser`";

fn on_path(program: &str) -> bool {
    Command::new(program).arg("--version").output().is_ok_and(|o| o.status.success())
}

/// Starts a service with `api_keys`, runs the script against it (with `key`), returns its stdout.
async fn run_spec(api_keys: ApiKeys, key: Option<&str>) -> String {
    let mut config = Config::default();
    config.server.addr = "127.0.0.1:0".parse().unwrap();
    config.api_keys = api_keys;
    let app = Application::build(config).await.expect("the service binds");
    let base = format!("http://127.0.0.1:{}", app.port());
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(app.run_until(async {
        let _ = stopped.await;
    }));

    let mut command = Command::new("node");
    command.arg(root().join("tests/browser/upload.spec.mjs")).env("PLANTBRANCH_URL", &base).env("CHROMIUM", CHROMIUM);
    // The field checks (downscaling, the offline queue) run in the open run only.
    match key {
        Some(key) => command.env("PLANTBRANCH_API_KEY", key).env_remove("PLANTBRANCH_BIG_PHOTO"),
        None => command.env_remove("PLANTBRANCH_API_KEY").env("PLANTBRANCH_BIG_PHOTO", big_photo()),
    };
    let output = tokio::task::spawn_blocking(move || command.output()).await.unwrap().expect("node runs");
    let _ = stop.send(());
    server.await.unwrap().unwrap();

    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "the browser test failed ({}):\n{stdout}\n{stderr}", output.status);
    stdout
}

/// A 12 MP phone photo: 4000 × 3000 stored, EXIF orientation 6 (shown 3000 × 4000), a few MB.
fn big_photo() -> PathBuf {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("browser-12mp-orient6.jpg");
    let photo = RgbImage::from_fn(4000, 3000, |x, y| {
        // Texture that JPEG cannot squeeze to nothing, and a dark stem.
        let noise = ((x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503)) >> 7) as u8 % 48;
        if (1900..1960).contains(&x) { Rgb([70, 50, 30]) } else { Rgb([150 + noise, 170 + noise / 2, 120 + noise]) }
    });
    let mut jpeg = Vec::new();
    photo.write_with_encoder(image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)).unwrap();
    std::fs::write(&path, exif::with_exif_orientation(&jpeg, 6)).unwrap();
    path
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn assert_setup() {
    assert!(Path::new(CHROMIUM).exists(), "{CHROMIUM} is missing: {SETUP}");
    assert!(on_path("node"), "node is missing: install Node.js 20+, then {SETUP}");
    assert!(
        root().join("tests/browser/node_modules/playwright-core").is_dir(),
        "tests/browser/node_modules is missing: {SETUP}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_upload_page_counts_branches_in_chromium() {
    assert_setup();
    let stdout = run_spec(ApiKeys::default(), None).await;
    assert!(stdout.contains("upload page OK: "), "{stdout}");
    assert!(root().join("target/browser/upload.png").is_file(), "the screenshot was saved");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_api_keys_the_page_asks_for_a_key_and_sends_it() {
    assert_setup();
    let stdout = run_spec(ApiKeys::new(["tablet-key-1"]), Some("tablet-key-1")).await;
    assert!(stdout.contains("upload page OK (with an API key): "), "{stdout}");
}
