//! `POST /v1/analyze` successes: the same answer as the library, in every input and output form.

use base64::Engine;
use serde_json::{Value, json};

use crate::helpers::*;

fn decode_png(bytes: &[u8]) -> image::RgbImage {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "a PNG signature");
    image::load_from_memory_with_format(bytes, image::ImageFormat::Png).expect("a decodable PNG").to_rgb8()
}

/// Checks an analysis JSON against the library's analysis of the same file and parameters.
fn assert_matches_library(body: &Value, bytes: &[u8], pairs: &[(&str, &str)], overlay_max_side: Option<u32>) {
    let expected = library_analysis(bytes, pairs);
    assert_eq!(body["count"], json!(expected.branches.len()), "count as the library's");
    let votes: Vec<u64> = body["branches"].as_array().unwrap().iter().map(|b| b["votes"].as_u64().unwrap()).collect();
    let expected_votes: Vec<u64> = expected.branches.iter().map(|b| u64::from(b.votes)).collect();
    assert_eq!(votes, expected_votes, "branches as the library's");
    assert_eq!(body["image"]["width"], json!(expected.width));
    assert_eq!(body["image"]["height"], json!(expected.height));
    assert_eq!(body["image"]["orientation_applied"], json!(1));
    for key in ["decode", "vesselness", "threshold", "size_filter", "hough", "branches", "overlay", "total"] {
        assert!(body["timings_ms"][key].as_f64().is_some_and(|t| t >= 0.0), "timings_ms.{key}");
    }
    match overlay_max_side {
        None => assert!(body.get("overlay_png").is_none(), "no overlay with overlay=none"),
        Some(side) => {
            let b64 = body["overlay_png"].as_str().expect("overlay_png");
            let png = base64::engine::general_purpose::STANDARD.decode(b64).expect("base64");
            let overlay = decode_png(&png);
            assert_eq!(overlay.dimensions(), overlay_size(expected.width, expected.height, side));
        }
    }
}

#[tokio::test]
async fn each_photo_as_multipart_matches_the_library() {
    let app = spawn_app().await;
    for (name, _) in PHOTOS {
        let bytes = fixture(name);
        for side in [200u32, 1600] {
            let params = json!({"min_area_px": 60, "overlay_max_side_px": side});
            let response = app.post_multipart(&bytes, name, Some(&params)).await;
            assert_eq!(response.status(), 200, "{name}");
            assert_eq!(response.headers()["content-type"], "application/json");
            let body: Value = response.json().await.unwrap();
            let side_text = side.to_string();
            let pairs = [("min_area_px", "60"), ("overlay_max_side_px", side_text.as_str())];
            assert_matches_library(&body, &bytes, &pairs, Some(side));
            assert_eq!(body["params"]["min_area_px"], json!(60), "params echoed");
            assert_eq!(body["params"]["overlay_max_side_px"], json!(side));
            assert_eq!(body["params"]["preset"], json!("default"));
        }
    }
}

#[tokio::test]
async fn each_photo_as_raw_body_matches_the_library() {
    let app = spawn_app().await;
    for (name, content_type) in PHOTOS {
        let bytes = fixture(name);
        let response = app.post_raw(&bytes, content_type, "?preset=paper&min_area_px=40&overlay_max_side_px=200").await;
        assert_eq!(response.status(), 200, "{name}");
        let body: Value = response.json().await.unwrap();
        let pairs = [("preset", "paper"), ("min_area_px", "40"), ("overlay_max_side_px", "200")];
        assert_matches_library(&body, &bytes, &pairs, Some(200));
        assert_eq!(body["params"]["preset"], json!("paper"));
        assert_eq!(body["params"]["min_area_px"], json!(40));

        let response = app.post_raw(&bytes, content_type, "?overlay=none&sigmas=0.55,1,2").await;
        assert_eq!(response.status(), 200, "{name}");
        let body: Value = response.json().await.unwrap();
        assert_matches_library(&body, &bytes, &[("overlay", "none"), ("sigmas", "0.55,1,2")], None);
        assert_eq!(body["params"]["sigmas"], json!([0.55, 1.0, 2.0]));
    }
}

#[tokio::test]
async fn multipart_and_query_parameters_combine() {
    let app = spawn_app().await;
    let bytes = fixture("setaria_small_plant_rgb.png");
    let form = reqwest::multipart::Form::new()
        .part("image", reqwest::multipart::Part::bytes(bytes.clone()).file_name("s.png"))
        .text("params", json!({"num_peaks": 7}).to_string())
        .text("submit", "Analyse");
    let response = app.client.post(app.url("/v1/analyze?overlay=none")).multipart(form).send().await.unwrap();
    assert_eq!(response.status(), 200);
    let body: Value = response.json().await.unwrap();
    assert_matches_library(&body, &bytes, &[("overlay", "none"), ("num_peaks", "7")], None);
    assert_eq!(body["params"]["num_peaks"], json!(7));
}

#[tokio::test]
async fn accept_png_answers_the_overlay_and_the_count_header() {
    let app = spawn_app().await;
    for (name, content_type) in PHOTOS {
        let bytes = fixture(name);
        // `overlay=none` only concerns the JSON: the PNG answer always has the overlay.
        let response = app
            .client
            .post(app.url("/v1/analyze?overlay_max_side_px=300&overlay=none"))
            .header("content-type", content_type)
            .header("accept", "image/png")
            .body(bytes.clone())
            .send()
            .await
            .unwrap();
        assert_eq!(response.status(), 200, "{name}");
        assert_eq!(response.headers()["content-type"], "image/png");
        let expected = library_analysis(&bytes, &[("overlay_max_side_px", "300")]);
        let count: usize = response.headers()["x-branch-count"].to_str().unwrap().parse().unwrap();
        assert_eq!(count, expected.branches.len());
        let overlay = decode_png(&response.bytes().await.unwrap());
        assert_eq!(overlay.dimensions(), overlay_size(expected.width, expected.height, 300));
    }
}

#[tokio::test]
async fn exif_orientation_is_applied() {
    let app = spawn_app().await;
    let jpeg = with_exif_orientation(&jpeg_bytes(&synthetic_photo(120, 80), 90), 6);
    let response = app.post_raw(&jpeg, "image/jpeg", "?overlay_max_side_px=64").await;
    assert_eq!(response.status(), 200);
    let body: Value = response.json().await.unwrap();
    assert_eq!(body["image"]["width"], json!(80), "rotated by 90°: the sides swap");
    assert_eq!(body["image"]["height"], json!(120));
    assert_eq!(body["image"]["orientation_applied"], json!(6));
    let png = base64::engine::general_purpose::STANDARD.decode(body["overlay_png"].as_str().unwrap()).unwrap();
    assert_eq!(decode_png(&png).dimensions(), overlay_size(80, 120, 64));
    let expected = library_analysis(&jpeg, &[("overlay_max_side_px", "64")]);
    assert_eq!(body["count"], json!(expected.branches.len()));
}
