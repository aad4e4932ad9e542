//! Every error status from a real request, each an `application/problem+json` with a stable type.

use std::time::{Duration, Instant};

use serde_json::json;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

use crate::helpers::*;

#[tokio::test]
async fn bad_parameters_are_400_naming_the_parameter_and_range() {
    let app = spawn_app().await;
    let png = fixture("setaria_small_plant_rgb.png");
    let detail = problem(app.post_raw(&png, "image/png", "?beta=-1").await, 400, "invalid-parameter").await;
    assert!(detail.contains("`beta`") && detail.contains("> 0"), "{detail}");
    let detail =
        problem(app.post_raw(&png, "image/png", "?overlay_max_side_px=10").await, 400, "invalid-parameter").await;
    assert!(detail.contains("`overlay_max_side_px`") && detail.contains("[64, 8192]"), "{detail}");
    let detail = problem(app.post_raw(&png, "image/png", "?bogus=1").await, 400, "invalid-parameter").await;
    assert!(detail.contains("`bogus`") && detail.contains("unknown"), "{detail}");
    let params = json!({"sigmas": [0.5, 64]});
    let detail = problem(app.post_multipart(&png, "s.png", Some(&params)).await, 400, "invalid-parameter").await;
    assert!(detail.contains("`sigmas`") && detail.contains("(0, 32]"), "{detail}");
    let params = json!({"min_area_px": "many"});
    let detail = problem(app.post_multipart(&png, "s.png", Some(&params)).await, 400, "invalid-parameter").await;
    assert!(detail.contains("`min_area_px`"), "{detail}");
    let params = json!(["not", "an", "object"]);
    let detail = problem(app.post_multipart(&png, "s.png", Some(&params)).await, 400, "invalid-parameter").await;
    assert!(detail.contains("`params`"), "{detail}");
    // The same key in the query and the `params` part.
    let form = reqwest::multipart::Form::new()
        .part("image", reqwest::multipart::Part::bytes(png.clone()))
        .text("params", json!({"beta": 1}).to_string());
    let response = app.client.post(app.url("/v1/analyze?beta=2")).multipart(form).send().await.unwrap();
    let detail = problem(response, 400, "invalid-parameter").await;
    assert!(detail.contains("`beta`") && detail.contains("twice"), "{detail}");
}

#[tokio::test]
async fn too_many_multipart_parts_is_400() {
    let app = spawn_app().await;
    let mut form = reqwest::multipart::Form::new()
        .part("image", reqwest::multipart::Part::bytes(fixture("setaria_small_plant_rgb.png")));
    for k in 0..8 {
        form = form.text(format!("extra{k}"), "x");
    }
    let response = app.client.post(app.url("/v1/analyze")).multipart(form).send().await.unwrap();
    let detail = problem(response, 400, "invalid-request").await;
    assert!(detail.contains("parts"), "{detail}");
}

#[tokio::test]
async fn oversized_bodies_are_413() {
    let app = spawn_app_with(|c| c.limits.max_body_bytes = 10_000).await;
    let png = fixture("setaria_small_plant_rgb.png");
    assert!(png.len() > 10_000);
    // Announced by Content-Length: refused before reading.
    let detail = problem(app.post_raw(&png, "image/png", "").await, 413, "body-too-large").await;
    assert!(detail.contains("10000"), "{detail}");
    problem(app.post_multipart(&png, "s.png", None).await, 413, "body-too-large").await;

    // Chunked, no Content-Length: the streaming limit (axum's DefaultBodyLimit) refuses it.
    let mut stream = tokio::net::TcpStream::connect(app.base.trim_start_matches("http://")).await.unwrap();
    let head = "POST /v1/analyze HTTP/1.1\r\nHost: localhost\r\nContent-Type: image/png\r\n\
                Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n";
    stream.write_all(head.as_bytes()).await.unwrap();
    for chunk in png.chunks(4096) {
        let sent = stream.write_all(format!("{:x}\r\n", chunk.len()).as_bytes()).await;
        if sent.is_err() || stream.write_all(chunk).await.is_err() || stream.write_all(b"\r\n").await.is_err() {
            break; // the server answered and closed early
        }
    }
    let _ = stream.write_all(b"0\r\n\r\n").await;
    let mut answer = Vec::new();
    let _ = stream.read_to_end(&mut answer).await;
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");
    assert!(answer.to_ascii_lowercase().contains("content-type: application/problem+json"), "{answer}");
    assert!(answer.contains("https://plantbranch.dev/problems/body-too-large"), "{answer}");
    assert!(app.metric("plantbranch_rejected_total{reason=\"body_too_large\"}").await >= 3.0);
}

#[tokio::test]
async fn non_images_are_415() {
    let app = spawn_app().await;
    let detail = problem(app.post_raw(b"hello", "text/plain", "").await, 415, "unsupported-media-type").await;
    assert!(detail.contains("text/plain"), "{detail}");
    problem(app.post_raw(b"not really a jpeg", "image/jpeg", "").await, 415, "unsupported-media-type").await;
    let heic = b"\x00\x00\x00\x18ftypheic\x00\x00\x00\x00mif1heic\x00\x00\x00\x00";
    let detail = problem(app.post_raw(heic, "image/heic", "").await, 415, "unsupported-media-type").await;
    assert!(detail.contains("HEIC"), "{detail}");
    let response = app.client.post(app.url("/v1/analyze")).body("x").send().await.unwrap();
    problem(response, 415, "unsupported-media-type").await;
}

#[tokio::test]
async fn multipart_without_an_image_part_is_400_naming_the_parts_sent() {
    let app = spawn_app().await;
    // The report from the field: the photo in a part named `file`.
    let form = reqwest::multipart::Form::new()
        .part("file", reqwest::multipart::Part::bytes(fixture("original_img.jpg")).file_name("IMG_0001.jpg"));
    let response = app.client.post(app.url("/v1/analyze")).multipart(form).send().await.unwrap();
    let detail = problem(response, 400, "invalid-request").await;
    assert!(detail.contains("no `image` part") && detail.contains("1 part: `file`"), "{detail}");
    let form = reqwest::multipart::Form::new().text("params", "{}").text("photo", "x");
    let response = app.client.post(app.url("/v1/analyze")).multipart(form).send().await.unwrap();
    let detail = problem(response, 400, "invalid-request").await;
    assert!(detail.contains("2 parts: `params`, `photo`"), "{detail}");
}

#[tokio::test]
async fn unacceptable_accept_is_406() {
    let app = spawn_app().await;
    let response = app
        .client
        .post(app.url("/v1/analyze"))
        .header("content-type", "image/png")
        .header("accept", "text/html")
        .body(fixture("setaria_small_plant_rgb.png"))
        .send()
        .await
        .unwrap();
    problem(response, 406, "not-acceptable").await;
}

#[tokio::test]
async fn a_pixel_bomb_is_422_without_allocating() {
    let app = spawn_app().await;
    let bomb = png_declaring(100_000, 100_000);
    let started = Instant::now();
    let detail = problem(app.post_raw(&bomb, "image/png", "").await, 422, "image-too-large").await;
    assert!(detail.contains("100000×100000"), "{detail}");
    // 10^10 pixels could not even be allocated; a quick answer shows nothing was.
    assert!(started.elapsed() < Duration::from_secs(5));
}

#[tokio::test]
async fn a_tiny_image_is_422() {
    let app = spawn_app().await;
    let tiny = png_bytes(&image::RgbImage::from_pixel(8, 8, image::Rgb([1, 2, 3])));
    let detail = problem(app.post_raw(&tiny, "image/png", "").await, 422, "image-too-small").await;
    assert!(detail.contains("8×8"), "{detail}");
}

#[tokio::test]
async fn a_saturated_queue_is_503_with_retry_after() {
    let app = spawn_app_with(|c| {
        c.pool.workers = 1;
        c.pool.queue = 0;
    })
    .await;
    let png = fixture("setaria_small_plant_rgb.png");
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 200);
    let held = app.state.admission().try_admit().expect("the only permit");
    let response = app.post_raw(&png, "image/png", "?overlay=none").await;
    let retry_after: u64 = response.headers()["retry-after"].to_str().unwrap().parse().unwrap();
    assert!(retry_after >= 1);
    problem(response, 503, "overloaded").await;
    problem(app.client.get(app.url("/readyz")).send().await.unwrap(), 503, "not-ready").await;
    assert_eq!(app.metric("plantbranch_rejected_total{reason=\"overloaded\"}").await, 1.0);
    drop(held);
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 200);
    assert_eq!(app.post_raw(&png, "image/png", "?overlay=none").await.status(), 200);
}

#[tokio::test]
async fn a_slow_analysis_is_504_and_its_permit_comes_back() {
    let app = spawn_app_with(|c| {
        c.limits.timeout = Duration::from_millis(1);
        c.pool.workers = 1;
        c.pool.queue = 0;
    })
    .await;
    let big = png_bytes(&synthetic_photo(2000, 1500));
    let detail = problem(app.post_raw(&big, "image/png", "?max_side_px=0").await, 504, "timeout").await;
    assert!(detail.contains("1 ms"), "{detail}");
    assert_eq!(app.metric("plantbranch_rejected_total{reason=\"timeout\"}").await, 1.0);
    // The job was told to stop; it releases its permit when it really ends.
    let deadline = Instant::now() + Duration::from_secs(20);
    while app.state.admission().available() == 0 {
        assert!(Instant::now() < deadline, "the cancelled job never released its permit");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 200);
}

#[tokio::test]
async fn unknown_routes_and_methods_are_problems() {
    let app = spawn_app().await;
    let detail = problem(app.client.get(app.url("/nope")).send().await.unwrap(), 404, "not-found").await;
    assert!(detail.contains("/nope"), "{detail}");
    let response = app.client.get(app.url("/v1/analyze")).send().await.unwrap();
    assert_eq!(response.headers()["allow"], "POST");
    problem(response, 405, "method-not-allowed").await;
}

#[tokio::test]
async fn panics_are_500_problems_and_the_service_lives_on() {
    use axum::routing::get;
    use plantbranch::http::state::JobError;

    async fn boom() -> &'static str {
        panic!("boom in a handler")
    }

    // A handler panic, through the real layer stack.
    let app = spawn_app().await;
    let router =
        plantbranch::http::with_layers(plantbranch::http::routes().route("/panic", get(boom)), app.state.clone());
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    tokio::spawn(async move { axum::serve(listener, router).await });
    let response = app.client.get(format!("{base}/panic")).send().await.unwrap();
    let detail = problem(response, 500, "internal").await;
    assert!(!detail.contains("boom"), "internal details are logged, not leaked: {detail}");
    assert_eq!(app.client.get(format!("{base}/healthz")).send().await.unwrap().status(), 200);

    // A panic inside a CPU job (uncaught, it would abort the whole process).
    let permit = app.state.admission().try_admit().unwrap();
    let outcome = app.state.run_job(permit, Duration::from_secs(10), |_| -> u32 { panic!("boom in a job") }).await;
    assert!(matches!(outcome, Err(JobError::Panicked(ref m)) if m.contains("boom in a job")), "{outcome:?}");
    let png = fixture("setaria_small_plant_rgb.png");
    assert_eq!(app.post_raw(&png, "image/png", "?overlay=none").await.status(), 200);
    assert_eq!(app.state.admission().available(), app.state.admission().capacity());
}
