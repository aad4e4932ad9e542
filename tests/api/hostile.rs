//! Hostile clients and inputs: trickled and abandoned uploads, degenerate and lying image headers,
//! parameter abuse. Every answer is the documented problem, and the service stays up.

use std::time::{Duration, Instant};

use image::{Rgb, RgbImage};
use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::helpers::*;

/// A raw connection to `app`.
async fn connect(app: &TestApp) -> TcpStream {
    TcpStream::connect(app.base.trim_start_matches("http://")).await.expect("the service accepts")
}

/// The head of a raw-image `POST /v1/analyze` declaring `length` body bytes.
fn raw_head(content_type: &str, length: usize) -> String {
    format!(
        "POST /v1/analyze?overlay=none HTTP/1.1\r\nHost: localhost\r\nContent-Type: {content_type}\r\n\
         Content-Length: {length}\r\n\r\n"
    )
}

/// Sends `head` and `body` on a raw connection while reading the answer, so that an answer sent
/// before the whole body was read still arrives; the answer's text.
async fn raw_exchange(app: &TestApp, head: String, body: Vec<u8>) -> String {
    let (mut reader, mut writer) = connect(app).await.into_split();
    let send = tokio::spawn(async move {
        if writer.write_all(head.as_bytes()).await.is_ok() {
            let _ = writer.write_all(&body).await;
        }
        writer
    });
    let mut answer = Vec::new();
    let _ = reader.read_to_end(&mut answer).await;
    send.abort();
    String::from_utf8_lossy(&answer).into_owned()
}

/// Reads one response with a `content-length` from a kept-alive connection; its text.
async fn read_one_response(stream: &mut TcpStream) -> String {
    let mut data = Vec::new();
    let mut chunk = [0u8; 1024];
    loop {
        let text = String::from_utf8_lossy(&data).into_owned();
        if let Some(end) = text.find("\r\n\r\n") {
            let length = text[..end]
                .lines()
                .find_map(|l| l.to_ascii_lowercase().strip_prefix("content-length:").map(|v| v.trim().to_owned()))
                .and_then(|v| v.parse::<usize>().ok())
                .expect("a content-length");
            if data.len() >= end + 4 + length {
                return text;
            }
        }
        let n = stream.read(&mut chunk).await.expect("the connection stays open");
        assert!(n > 0, "closed mid-response: {}", String::from_utf8_lossy(&data));
        data.extend_from_slice(&chunk[..n]);
    }
}

/// Asserts the service answers its probes and analyses a photo normally.
async fn assert_healthy(app: &TestApp) {
    assert_eq!(app.client.get(app.url("/healthz")).send().await.unwrap().status(), 200);
    let png = fixture("setaria_small_plant_rgb.png");
    let response = app.post_raw(&png, "image/png", "?overlay=none").await;
    assert_eq!(response.status(), 200);
    assert!(response.json::<Value>().await.unwrap()["count"].as_u64().is_some());
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 200);
    assert_eq!(app.state.admission().available(), app.state.admission().capacity(), "no permit leaked");
}

/// Waits until every permit is back (a dropped connection is noticed asynchronously).
async fn wait_for_free_permits(app: &TestApp) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while app.state.admission().available() != app.state.admission().capacity() {
        assert!(Instant::now() < deadline, "permits never came back");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

#[tokio::test]
async fn a_trickled_body_gets_408_and_gives_its_slot_back() {
    let app = spawn_app_with(|c| {
        c.limits.body_timeout = Duration::from_millis(400);
        c.pool.workers = 1;
        c.pool.queue = 0;
    })
    .await;
    let (mut reader, mut writer) = connect(&app).await.into_split();
    writer.write_all(raw_head("image/png", 100_000).as_bytes()).await.unwrap();
    writer.write_all(&fixture("setaria_small_plant_rgb.png")[..64]).await.unwrap();
    // One byte every 50 ms would take 80 s; the server must not wait for it.
    let drip = tokio::spawn(async move {
        for _ in 0..1600 {
            if writer.write_all(b"x").await.is_err() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    });
    // While the upload lasts it holds the only slot (bodies are admitted before they are read).
    let deadline = Instant::now() + Duration::from_secs(20);
    while app.state.admission().available() != 0 {
        assert!(Instant::now() < deadline, "the upload never took its slot");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 503);
    let mut answer = Vec::new();
    // The server closes the connection after the answer, so this ends.
    let _ = reader.read_to_end(&mut answer).await;
    drip.abort();
    let answer = String::from_utf8_lossy(&answer).to_ascii_lowercase();
    assert!(answer.starts_with("http/1.1 408"), "{answer}");
    assert!(answer.contains("content-type: application/problem+json"), "{answer}");
    assert!(answer.contains("connection: close"), "{answer}");
    assert!(answer.contains("https://plantbranch.dev/problems/request-timeout"), "{answer}");
    assert!(answer.contains("400 ms"), "{answer}");
    assert_eq!(app.metric("plantbranch_rejected_total{reason=\"body_timeout\"}").await, 1.0);
    assert_healthy(&app).await;

    // A multipart upload that stalls after its first part is cut off the same way.
    let (mut reader, mut writer) = connect(&app).await.into_split();
    let boundary = "trickle";
    let head = format!(
        "POST /v1/analyze HTTP/1.1\r\nHost: localhost\r\nContent-Type: multipart/form-data; boundary={boundary}\r\n\
         Content-Length: 100000\r\n\r\n--{boundary}\r\nContent-Disposition: form-data; name=\"params\"\r\n\r\n{{}}\r\n"
    );
    writer.write_all(head.as_bytes()).await.unwrap();
    let mut answer = Vec::new();
    let _ = reader.read_to_end(&mut answer).await;
    drop(writer);
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert_eq!(app.metric("plantbranch_rejected_total{reason=\"body_timeout\"}").await, 2.0);
    assert_healthy(&app).await;
}

#[tokio::test]
async fn trickled_headers_and_idle_connections_are_closed_after_the_header_timeout() {
    let app = spawn_app_with(|c| c.limits.header_timeout = Duration::from_millis(400)).await;
    // Slowloris: a request line, then one more header line every 100 ms, never the blank line.
    let (mut reader, mut writer) = connect(&app).await.into_split();
    writer.write_all(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\n").await.unwrap();
    let started = Instant::now();
    let drip = tokio::spawn(async move {
        for i in 0..600 {
            if writer.write_all(format!("X-Drip-{i}: 1\r\n").as_bytes()).await.is_err() {
                break;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    });
    let mut answer = Vec::new();
    // The drip would last a minute; the server must close the connection long before.
    let read = tokio::time::timeout(Duration::from_secs(20), reader.read_to_end(&mut answer)).await;
    drip.abort();
    assert!(read.is_ok(), "the connection stayed open for 20 s of trickled headers");
    let held = started.elapsed();
    assert!(held >= Duration::from_millis(300), "closed after {held:?}, before the timeout");
    assert!(!String::from_utf8_lossy(&answer).contains("200 OK"), "{}", String::from_utf8_lossy(&answer));

    // A kept-alive connection is served while it is busy, and closed once idle for the timeout.
    let mut stream = connect(&app).await;
    for _ in 0..3 {
        stream.write_all(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n").await.unwrap();
        let answer = read_one_response(&mut stream).await;
        assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
        tokio::time::sleep(Duration::from_millis(150)).await;
    }
    let mut rest = Vec::new();
    let idle = tokio::time::timeout(Duration::from_secs(20), stream.read_to_end(&mut rest)).await;
    assert!(idle.is_ok(), "an idle connection stayed open for 20 s");

    // The timeout is for the headers only: a body that pauses longer is still read and analysed.
    let png = fixture("setaria_small_plant_rgb.png");
    let mut stream = connect(&app).await;
    stream.write_all(raw_head("image/png", png.len()).as_bytes()).await.unwrap();
    let (first, second) = png.split_at(png.len() / 2);
    stream.write_all(first).await.unwrap();
    tokio::time::sleep(Duration::from_millis(900)).await;
    stream.write_all(second).await.unwrap();
    let answer = read_one_response(&mut stream).await;
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    assert_healthy(&app).await;
}

#[tokio::test]
async fn clients_that_leave_mid_upload_leak_nothing() {
    let app = spawn_app_with(|c| {
        c.pool.workers = 1;
        c.pool.queue = 1;
    })
    .await;
    let png = fixture("setaria_small_plant_rgb.png");
    let half = &png[..png.len() / 2];
    const RAW: usize = 60;
    const MULTIPART: usize = 40;
    for _ in 0..RAW {
        let mut stream = connect(&app).await;
        stream.write_all(raw_head("image/png", png.len()).as_bytes()).await.unwrap();
        stream.write_all(half).await.unwrap();
        drop(stream);
    }
    for k in 0..MULTIPART {
        let mut stream = connect(&app).await;
        let head = format!(
            "POST /v1/analyze HTTP/1.1\r\nHost: localhost\r\nContent-Type: multipart/form-data; boundary=b{k}\r\n\
             Content-Length: {}\r\n\r\n--b{k}\r\nContent-Disposition: form-data; name=\"image\"; filename=\"p.png\"\r\n\r\n",
            png.len() + 200
        );
        stream.write_all(head.as_bytes()).await.unwrap();
        stream.write_all(half).await.unwrap();
        drop(stream);
    }
    // Every abandoned request is answered (to nobody) and counted: a client error, or 503 when
    // earlier abandoned uploads still held both slots; never a 5xx of the service's own.
    let series = |status: u16| {
        format!("plantbranch_http_requests_total{{route=\"/v1/analyze\",method=\"POST\",status=\"{status}\"}}")
    };
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let (bad, busy) = (app.metric(&series(400)).await, app.metric(&series(503)).await);
        if bad + busy == (RAW + MULTIPART) as f64 {
            break;
        }
        assert!(bad + busy < (RAW + MULTIPART) as f64, "more answers than requests: {bad} + {busy}");
        assert!(Instant::now() < deadline, "only {bad} + {busy} of {} abandoned uploads answered", RAW + MULTIPART);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    for status in [408, 413, 500, 504] {
        assert_eq!(app.metric(&series(status)).await, 0.0, "status {status}");
    }
    wait_for_free_permits(&app).await;
    assert_eq!(app.metric("plantbranch_queue_depth").await, 0.0);
    assert_healthy(&app).await;
}

/// A real, valid baseline JPEG whose SOF0 header is rewritten to declare `w`×`h`.
fn jpeg_declaring(w: u16, h: u16) -> Vec<u8> {
    let mut jpeg = jpeg_bytes(&synthetic_photo(64, 48), 90);
    let sof = jpeg.windows(2).position(|m| m == [0xFF, 0xC0]).expect("a baseline JPEG has SOF0");
    // FF C0, length (2), precision (1), height (2), width (2).
    jpeg[sof + 5..sof + 7].copy_from_slice(&h.to_be_bytes());
    jpeg[sof + 7..sof + 9].copy_from_slice(&w.to_be_bytes());
    jpeg
}

fn webp_bytes(img: &RgbImage) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_with_encoder(image::codecs::webp::WebPEncoder::new_lossless(&mut out)).unwrap();
    out
}

#[tokio::test]
async fn degenerate_and_lying_images_are_documented_problems() {
    let app = spawn_app().await;

    // A line of pixels is within the pixel limit but too thin to analyse: 422, decoded from the header.
    for (w, h) in [(1, 100_000), (100_000, 1)] {
        let png = png_bytes(&RgbImage::from_pixel(w, h, Rgb([90, 120, 60])));
        let detail = problem(app.post_raw(&png, "image/png", "").await, 422, "image-too-small").await;
        assert!(detail.contains(&format!("{w}×{h}")), "{detail}");
    }
    // A PNG header declaring 0×0: the PNG decoder rejects the header itself.
    let detail =
        problem(app.post_raw(&png_declaring(0, 0), "image/png", "").await, 415, "unsupported-media-type").await;
    assert!(!detail.is_empty());
    // JPEG's largest frame, 65000×65000 (4.2 GP): refused from SOF0 before any pixel is allocated.
    let detail =
        problem(app.post_raw(&jpeg_declaring(65_000, 65_000), "image/jpeg", "").await, 422, "image-too-large").await;
    assert!(detail.contains("65000×65000") && detail.contains("40000000"), "{detail}");
    // The same lie through multipart.
    problem(app.post_multipart(&jpeg_declaring(65_000, 65_000), "bomb.jpg", None).await, 422, "image-too-large").await;

    // WebP is supported: a real one is analysed, a broken or truncated one is 415.
    let webp = webp_bytes(&synthetic_photo(96, 80));
    assert_eq!(app.post_raw(&webp, "image/webp", "?overlay=none").await.status(), 200);
    let mut truncated = webp.clone();
    truncated.truncate(webp.len() / 2);
    problem(app.post_raw(&truncated, "image/webp", "").await, 415, "truncated-image").await;
    let mut corrupted = webp.clone();
    // The VP8L signature byte and the stream behind it.
    for byte in &mut corrupted[20..60] {
        *byte ^= 0x5A;
    }
    problem(app.post_raw(&corrupted, "image/webp", "").await, 415, "unsupported-media-type").await;
    // A RIFF header declaring far more data than sent.
    let mut lying = webp.clone();
    lying[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    problem(app.post_raw(&lying, "image/webp", "?overlay=none").await, 415, "truncated-image").await;

    // SVG is not a raster photo: 415 with a hint.
    let svg = br#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100"><line x1="0" y1="0" x2="99" y2="99" stroke="black"/></svg>"#;
    let detail = problem(app.post_raw(svg, "image/svg+xml", "").await, 415, "unsupported-media-type").await;
    assert!(detail.contains("SVG"), "{detail}");
    let detail = problem(app.post_multipart(svg, "drawing.svg", None).await, 415, "unsupported-media-type").await;
    assert!(detail.contains("SVG"), "{detail}");

    // A multipart body of 1000 parts: refused once the limit of parts is passed. Sent raw, because
    // the answer comes before the rest of the body is read (and a client still writing may see
    // the connection reset instead).
    let mut body = b"--many\r\nContent-Disposition: form-data; name=\"image\"; filename=\"p.png\"\r\n\r\n".to_vec();
    body.extend_from_slice(&fixture("setaria_small_plant_rgb.png"));
    for k in 0..999 {
        body.extend_from_slice(
            format!("\r\n--many\r\nContent-Disposition: form-data; name=\"f{k}\"\r\n\r\nx").as_bytes(),
        );
    }
    body.extend_from_slice(b"\r\n--many--\r\n");
    let head = format!(
        "POST /v1/analyze HTTP/1.1\r\nHost: localhost\r\nContent-Type: multipart/form-data; boundary=many\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let answer = raw_exchange(&app, head, body).await;
    assert!(answer.starts_with("HTTP/1.1 400"), "{answer}");
    assert!(answer.to_ascii_lowercase().contains("content-type: application/problem+json"), "{answer}");
    assert!(answer.contains("https://plantbranch.dev/problems/invalid-request"), "{answer}");
    assert!(answer.contains("more than 8 multipart parts"), "{answer}");

    assert_healthy(&app).await;
}

#[tokio::test]
async fn abusive_parameters_are_400_naming_the_key() {
    let app = spawn_app().await;
    let png = fixture("setaria_small_plant_rgb.png");
    // σ = 1e6 would mean a kernel of 6 million taps per side: refused before any kernel is built.
    let query_cases = [
        ("beta=NaN", "beta"),
        ("beta=nan", "beta"),
        ("beta=inf", "beta"),
        ("beta=Infinity", "beta"),
        ("c=-Infinity", "c"),
        ("beta=-1", "beta"),
        ("min_area_px=-1", "min_area_px"),
        ("fill_gap_px=-1", "fill_gap_px"),
        ("sigmas=1e6", "sigmas"),
        ("sigmas=1,NaN", "sigmas"),
        ("sigmas=", "sigmas"),
        ("num_peaks=1e9", "num_peaks"),
        ("num_peaks=0", "num_peaks"),
        ("num_peaks=2.5", "num_peaks"),
        ("num_peaks=ten", "num_peaks"),
        ("max_side_px=1e12", "max_side_px"),
        ("overlay_max_side_px=1e9", "overlay_max_side_px"),
        ("theta_step_deg=0", "theta_step_deg"),
        ("threshold=2", "threshold"),
        ("ridges=sideways", "ridges"),
        ("preset=matlab", "preset"),
        ("overlay=3", "overlay"),
        ("bogus=1", "bogus"),
        ("BETA=1", "BETA"),
    ];
    for (query, key) in query_cases {
        let response = app.post_raw(&png, "image/png", &format!("?{query}")).await;
        let detail = problem(response, 400, "invalid-parameter").await;
        assert!(detail.contains(&format!("`{key}`")), "?{query}: {detail}");
    }
    let json_cases = [
        (json!({"beta": "NaN"}), "beta"),
        (json!({"beta": "Infinity"}), "beta"),
        (json!({"beta": -1}), "beta"),
        (json!({"beta": true}), "beta"),
        (json!({"beta": null}), "beta"),
        (json!({"beta": [1]}), "beta"),
        (json!({"sigmas": [1e6]}), "sigmas"),
        (json!({"sigmas": 1e6}), "sigmas"),
        (json!({"sigmas": []}), "sigmas"),
        (json!({"sigmas": ["1"]}), "sigmas"),
        (json!({"sigmas": vec![1.0; 17]}), "sigmas"),
        (json!({"num_peaks": 1e9}), "num_peaks"),
        (json!({"num_peaks": 1_000_000_000u64}), "num_peaks"),
        (json!({"num_peaks": "20"}), "num_peaks"),
        (json!({"min_area_px": -1}), "min_area_px"),
        (json!({"min_area_px": 1e300}), "min_area_px"),
        (json!({"ridges": 1}), "ridges"),
        (json!({"preset": {"name": "paper"}}), "preset"),
        (json!({"overlay": false}), "overlay"),
        (json!({"bogus": 1}), "bogus"),
        (json!({"": 1}), ""),
    ];
    for (params, key) in json_cases {
        let detail = problem(app.post_multipart(&png, "p.png", Some(&params)).await, 400, "invalid-parameter").await;
        assert!(detail.contains(&format!("`{key}`")), "{params}: {detail}");
    }
    // JSON itself has no NaN or Infinity, and 1e400 is no f64: not JSON, naming the part.
    for text in [r#"{"beta": NaN}"#, r#"{"beta": Infinity}"#, r#"{"beta": 1e400}"#, r#"{"beta": 1"#, ""] {
        let form = reqwest::multipart::Form::new()
            .part("image", reqwest::multipart::Part::bytes(png.clone()).file_name("p.png"))
            .part("params", reqwest::multipart::Part::text(text).mime_str("application/json").unwrap());
        let response = app.client.post(app.url("/v1/analyze")).multipart(form).send().await.unwrap();
        let detail = problem(response, 400, "invalid-parameter").await;
        assert!(detail.contains("`params`"), "{text}: {detail}");
    }
    // A malformed query string (invalid percent-encoding of UTF-8) is a 400 too.
    let response = app.post_raw(&png, "image/png", "?beta=%FF").await;
    assert_eq!(response.status(), 400);
    assert_eq!(response.headers()["content-type"], "application/problem+json");
    assert_healthy(&app).await;
}
