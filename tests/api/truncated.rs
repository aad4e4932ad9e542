//! Images cut off on their way (DESIGN.md §2): every format, cut anywhere from just after its
//! header to one byte short of its end, sent raw or as a multipart part, is a 415
//! `…/problems/truncated-image` — never an analysis of rows the decoder filled in.

use std::io::Cursor;

use image::{DynamicImage, ImageFormat};

use crate::helpers::*;

/// The formats of the matrix: a name, the content type, the whole file.
fn whole_files() -> Vec<(&'static str, &'static str, Vec<u8>)> {
    let photo = image::load_from_memory(&fixture("setaria_small_plant_rgb.png")).unwrap().to_rgb8();
    let encode = |format: ImageFormat| {
        let mut out = Vec::new();
        match format {
            ImageFormat::WebP => DynamicImage::ImageRgb8(photo.clone())
                .write_with_encoder(image::codecs::webp::WebPEncoder::new_lossless(&mut out))
                .unwrap(),
            _ => photo.write_to(&mut Cursor::new(&mut out), format).unwrap(),
        }
        out
    };
    vec![
        ("baseline JPEG", "image/jpeg", fixture("original_img.jpg")),
        ("progressive JPEG", "image/jpeg", fixture("original_image.jpg")),
        ("PNG", "image/png", fixture("setaria_small_plant_rgb.png")),
        ("WebP", "image/webp", encode(ImageFormat::WebP)),
        ("TIFF", "image/tiff", encode(ImageFormat::Tiff)),
        ("BMP", "image/bmp", encode(ImageFormat::Bmp)),
    ]
}

/// The first byte after the part of the header that gives the image's size.
fn header_end(name: &str, bytes: &[u8]) -> usize {
    match name {
        n if n.ends_with("JPEG") => {
            let sof = bytes.windows(2).position(|w| w[0] == 0xFF && matches!(w[1], 0xC0 | 0xC2)).unwrap();
            sof + 2 + usize::from(u16::from_be_bytes([bytes[sof + 2], bytes[sof + 3]]))
        }
        "PNG" => 33,
        "WebP" => 30,
        "TIFF" => 8,
        "BMP" => 54,
        _ => unreachable!(),
    }
}

/// Just after the header, 10 %, 30 % (the cut of the field report), half, 90 %, and one byte short.
fn cut_points(name: &str, bytes: &[u8]) -> Vec<usize> {
    let n = bytes.len();
    vec![header_end(name, bytes), n / 10, n * 3 / 10, n / 2, n * 9 / 10, n - 1]
}

#[tokio::test]
async fn truncated_uploads_are_415_truncated_image_raw_and_multipart() {
    let app = spawn_app().await;
    let mut checked = 0;
    for (name, content_type, bytes) in whole_files() {
        // The whole file is analysed: the check refuses cut files only.
        let whole = app.post_raw(&bytes, content_type, "?overlay=none").await;
        assert_eq!(whole.status(), 200, "{name} whole: {}", whole.text().await.unwrap());
        for cut in cut_points(name, &bytes) {
            let part = &bytes[..cut];
            let context = format!("{name} cut at {cut} of {} bytes", bytes.len());
            let detail = problem(app.post_raw(part, content_type, "?overlay=none").await, 415, "truncated-image").await;
            assert!(detail.contains("cut off"), "{context}, raw: {detail}");
            let file_name = format!("cut.{}", content_type.trim_start_matches("image/"));
            let detail = problem(app.post_multipart(part, &file_name, None).await, 415, "truncated-image").await;
            assert!(detail.contains("cut off"), "{context}, multipart: {detail}");
            checked += 2;
        }
    }
    assert_eq!(checked, 6 * 6 * 2);
}

#[tokio::test]
async fn a_truncated_png_answer_to_accept_png_is_the_problem_too() {
    let app = spawn_app().await;
    let png = fixture("setaria_small_plant_rgb.png");
    let response = app
        .client
        .post(app.url("/v1/analyze"))
        .header("content-type", "image/png")
        .header("accept", "image/png")
        .body(png[..png.len() - 1].to_vec())
        .send()
        .await
        .unwrap();
    problem(response, 415, "truncated-image").await;
}
