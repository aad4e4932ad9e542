//! `spawn_app()` and test images.

use std::io::Cursor;
use std::path::PathBuf;

use image::codecs::jpeg::JpegEncoder;
use image::{ImageFormat, Rgb, RgbImage};
use plantbranch::config::Config;
use plantbranch::http::state::AppState;
use plantbranch::params::{RawValue, options_from_pairs};
use plantbranch::pipeline::decode::{DecodeLimits, decode_image};
use plantbranch::pipeline::{Analysis, analyze};
use plantbranch::startup::Application;
use serde_json::{Value, json};
use tokio::sync::oneshot;

pub use crate::exif::with_exif_orientation;

/// A running service.
pub struct TestApp {
    /// `http://127.0.0.1:PORT`.
    pub base: String,
    pub client: reqwest::Client,
    pub state: AppState,
    _stop: oneshot::Sender<()>,
}

impl TestApp {
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// `POST /v1/analyze` with the raw image and `query` (e.g. `?overlay=none`).
    pub async fn post_raw(&self, bytes: &[u8], content_type: &str, query: &str) -> reqwest::Response {
        self.client
            .post(self.url(&format!("/v1/analyze{query}")))
            .header("content-type", content_type)
            .body(bytes.to_vec())
            .send()
            .await
            .expect("request sent")
    }

    /// `POST /v1/analyze` as multipart, with an optional `params` JSON part.
    pub async fn post_multipart(&self, bytes: &[u8], file_name: &str, params: Option<&Value>) -> reqwest::Response {
        let mut form = reqwest::multipart::Form::new()
            .part("image", reqwest::multipart::Part::bytes(bytes.to_vec()).file_name(file_name.to_string()));
        if let Some(p) = params {
            form = form.part(
                "params",
                reqwest::multipart::Part::text(p.to_string()).mime_str("application/json").expect("valid mime"),
            );
        }
        self.client.post(self.url("/v1/analyze")).multipart(form).send().await.expect("request sent")
    }

    /// The value of one sample line of `/metrics` (`name{labels}`), 0 if absent.
    pub async fn metric(&self, series: &str) -> f64 {
        let text = self.client.get(self.url("/metrics")).send().await.unwrap().text().await.unwrap();
        text.lines()
            .find_map(|l| l.strip_prefix(series).and_then(|rest| rest.trim().parse::<f64>().ok()))
            .unwrap_or(0.0)
    }
}

/// Asserts `response` is a problem with `status` and type `.../<slug>`; returns its detail.
pub async fn problem(response: reqwest::Response, status: u16, slug: &str) -> String {
    assert_eq!(response.status(), status, "status");
    assert_eq!(response.headers()["content-type"], "application/problem+json", "content type");
    let body: Value = response.json().await.expect("a JSON body");
    assert_eq!(body["type"], json!(format!("https://plantbranch.dev/problems/{slug}")), "{body}");
    assert_eq!(body["status"], json!(status), "{body}");
    assert!(body["title"].as_str().is_some_and(|t| !t.is_empty()), "{body}");
    body["detail"].as_str().expect("a detail").to_string()
}

/// A service with test-friendly defaults: 2 workers, queue 4.
pub async fn spawn_app() -> TestApp {
    spawn_app_with(|_| {}).await
}

/// A service whose configuration `adjust` changes first.
pub async fn spawn_app_with(adjust: impl FnOnce(&mut Config)) -> TestApp {
    let mut config = Config::default();
    config.server.addr = "127.0.0.1:0".parse().unwrap();
    config.pool.workers = 2;
    config.pool.queue = 4;
    adjust(&mut config);
    let app = Application::build(config).await.expect("the service binds");
    let state = app.state().clone();
    let base = format!("http://127.0.0.1:{}", app.port());
    let (stop, stopped) = oneshot::channel::<()>();
    tokio::spawn(app.run_until(async {
        let _ = stopped.await;
    }));
    TestApp { base, client: reqwest::Client::new(), state, _stop: stop }
}

pub fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

pub fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(fixture_path(name)).expect("fixture exists")
}

/// The photos posted by the tests, with their content types.
pub const PHOTOS: [(&str, &str); 2] =
    [("original_image.jpg", "image/jpeg"), ("setaria_small_plant_rgb.png", "image/png")];

/// The library's analysis of `bytes` with `pairs`, as the CLI runs it.
pub fn library_analysis(bytes: &[u8], pairs: &[(&str, &str)]) -> Analysis {
    let options = options_from_pairs(pairs.iter().map(|(k, v)| (*k, RawValue::Text(v)))).expect("valid parameters");
    let decoded = decode_image(bytes, &DecodeLimits { max_pixels: 40_000_000 }).expect("decodable");
    analyze(&decoded.rgb, &options).expect("analysable")
}

/// The overlay size of a `w`×`h` photo with `max_side` (scaled down to fit, never up).
pub fn overlay_size(w: u32, h: u32, max_side: u32) -> (u32, u32) {
    let longest = w.max(h);
    if longest <= max_side {
        return (w, h);
    }
    let scale = f64::from(max_side) / f64::from(longest);
    (((f64::from(w) * scale).round() as u32).max(1), ((f64::from(h) * scale).round() as u32).max(1))
}

/// A synthetic `w`×`h` photo: a light gradient with a few dark straight "branches".
pub fn synthetic_photo(w: u32, h: u32) -> RgbImage {
    let mut img = RgbImage::from_fn(w, h, |x, y| {
        let g = 180 + ((x + y) % 60) as u8;
        Rgb([g, g.saturating_add(10), g])
    });
    let (wf, hf) = (f64::from(w), f64::from(h));
    let lines = [((0.5, 0.95), (0.5, 0.1)), ((0.5, 0.6), (0.8, 0.3)), ((0.5, 0.5), (0.2, 0.25))];
    let thickness = (w.min(h) / 150).max(2) as i64;
    for ((x0, y0), (x1, y1)) in lines {
        let steps = (wf.max(hf) * 2.0) as usize;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (cx, cy) = ((x0 + (x1 - x0) * t) * wf, (y0 + (y1 - y0) * t) * hf);
            for dx in -thickness..=thickness {
                for dy in -thickness..=thickness {
                    let (px, py) = (cx as i64 + dx, cy as i64 + dy);
                    if px >= 0 && py >= 0 && (px as u32) < w && (py as u32) < h {
                        img.put_pixel(px as u32, py as u32, Rgb([70, 50, 30]));
                    }
                }
            }
        }
    }
    img
}

pub fn png_bytes(img: &RgbImage) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png).unwrap();
    out
}

pub fn jpeg_bytes(img: &RgbImage, quality: u8) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_with_encoder(JpegEncoder::new_with_quality(&mut out, quality)).unwrap();
    out
}

/// A valid small PNG whose IHDR (with a correct CRC) declares `w`×`h` pixels.
pub fn png_declaring(w: u32, h: u32) -> Vec<u8> {
    let mut png = png_bytes(&RgbImage::from_pixel(20, 20, Rgb([10, 20, 30])));
    png[16..20].copy_from_slice(&w.to_be_bytes());
    png[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32fast::hash(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    png
}
