//! Health, readiness, metrics, the OpenAPI document and the pages.

use std::path::PathBuf;

use serde_json::{Value, json};

use crate::helpers::*;

#[tokio::test]
async fn healthz_and_readyz() {
    let app = spawn_app().await;
    let response = app.client.get(app.url("/healthz")).send().await.unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(response.json::<Value>().await.unwrap(), json!({"status": "ok"}));
    let response = app.client.get(app.url("/readyz")).send().await.unwrap();
    assert_eq!(response.status(), 200);
    app.state.start_draining();
    let response = app.client.get(app.url("/readyz")).send().await.unwrap();
    assert_eq!(response.status(), 503);
    assert_eq!(response.headers()["content-type"], "application/problem+json");
    let body: Value = response.json().await.unwrap();
    assert_eq!(body["type"], "https://plantbranch.dev/problems/not-ready");
    assert_eq!(app.client.get(app.url("/healthz")).send().await.unwrap().status(), 200, "still alive");
}

#[tokio::test]
async fn metrics_move_after_requests() {
    let app = spawn_app().await;
    let series = "plantbranch_http_requests_total{route=\"/v1/analyze\",method=\"POST\",status=\"200\"}";
    let before = app.metric(series).await;
    let png = fixture("setaria_small_plant_rgb.png");
    assert_eq!(app.post_raw(&png, "image/png", "?overlay=none").await.status(), 200);
    assert_eq!(app.metric(series).await, before + 1.0);
    let response = app.client.get(app.url("/metrics")).send().await.unwrap();
    assert!(response.headers()["content-type"].to_str().unwrap().starts_with("text/plain"));
    let text = response.text().await.unwrap();
    for expected in [
        "plantbranch_http_request_duration_seconds_bucket{route=\"/v1/analyze\",le=",
        "plantbranch_stage_duration_seconds_count{stage=\"vesselness\"} 1",
        "plantbranch_stage_duration_seconds_count{stage=\"decode\"} 1",
        "plantbranch_queue_depth 0",
        "plantbranch_admission_waiting 0",
        "# TYPE plantbranch_rejected_total counter",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in\n{text}");
    }
}

#[tokio::test]
async fn openapi_json_equals_the_committed_file() {
    let app = spawn_app().await;
    let response = app.client.get(app.url("/openapi.json")).send().await.unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(response.headers()["content-type"], "application/json");
    let served = response.text().await.unwrap();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("openapi/openapi.json");
    if std::env::var("REGENERATE").as_deref() == Ok("1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &served).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        served == committed,
        "openapi/openapi.json differs from GET /openapi.json; run `REGENERATE=1 cargo test --test api openapi`"
    );
}

#[tokio::test]
async fn openapi_describes_every_parameter_status_and_schema() {
    let doc: Value = serde_json::from_str(plantbranch::http::openapi::document_json()).unwrap();
    assert_eq!(doc["openapi"], "3.1.0");
    let op = &doc["paths"]["/v1/analyze"]["post"];
    let query: Vec<&str> = op["parameters"].as_array().unwrap().iter().map(|p| p["name"].as_str().unwrap()).collect();
    let params_schema = doc["components"]["schemas"]["AnalyzeParams"]["properties"].as_object().unwrap();
    for key in plantbranch::params::KEYS {
        assert!(query.contains(&key), "query parameter `{key}` documented");
        assert!(params_schema.contains_key(key), "`params` field `{key}` documented");
    }
    assert_eq!(query.len(), plantbranch::params::KEYS.len());
    let bodies = op["requestBody"]["content"].as_object().unwrap();
    for media in ["multipart/form-data", "image/jpeg", "image/png"] {
        assert!(bodies.contains_key(media), "request body {media}");
    }
    for status in ["200", "400", "413", "415", "422", "503", "504"] {
        assert!(op["responses"].get(status).is_some(), "response {status} documented");
    }
    for media in ["application/json", "image/png"] {
        assert!(op["responses"]["200"]["content"].get(media).is_some(), "200 as {media}");
    }
    for schema in ["AnalysisReport", "BranchReport", "ImageReport", "TimingsReport", "Problem", "AnalyzeForm"] {
        assert!(doc["components"]["schemas"].get(schema).is_some(), "schema {schema}");
    }
    for path in ["/healthz", "/readyz", "/metrics", "/openapi.json", "/docs", "/"] {
        assert!(doc["paths"].get(path).is_some(), "path {path}");
    }
}

#[tokio::test]
async fn docs_and_the_landing_page_are_html() {
    let app = spawn_app().await;
    let response = app.client.get(app.url("/docs")).send().await.unwrap();
    assert_eq!(response.status(), 200);
    assert!(response.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let html = response.text().await.unwrap();
    assert!(html.starts_with("<!doctype html>"));
    for expected in ["/v1/analyze", "sigmas", "overlay_max_side_px", "AnalysisReport", "Problem", "413"] {
        assert!(html.contains(expected), "the reference mentions {expected}");
    }
    assert!(!html.contains("<script src") && !html.contains("https://cdn"), "no external assets");
    let response = app.client.get(app.url("/")).send().await.unwrap();
    assert_eq!(response.status(), 200);
    assert!(response.text().await.unwrap().contains("href=\"/docs\""));
}

#[tokio::test]
async fn queue_depth_counts_analyses_waiting_for_a_worker() {
    let app = spawn_app_with(|c| {
        c.pool.workers = 1;
        c.pool.queue = 2;
    })
    .await;
    let admission = app.state.admission();
    assert_eq!(admission.capacity(), 3);
    // Occupy the only worker with a job that waits for our signal, then queue a second one.
    let (release, wait) = std::sync::mpsc::channel::<()>();
    let (started_tx, started_rx) = tokio::sync::oneshot::channel::<()>();
    let timeout = std::time::Duration::from_secs(20);
    let first = tokio::spawn({
        let state = app.state.clone();
        let permit = admission.try_admit().unwrap();
        async move {
            state
                .run_job(permit, timeout, move |_| {
                    let _ = started_tx.send(());
                    wait.recv().unwrap();
                })
                .await
        }
    });
    started_rx.await.unwrap();
    let second = tokio::spawn({
        let state = app.state.clone();
        let permit = admission.try_admit().unwrap();
        async move { state.run_job(permit, timeout, |_| 42).await }
    });
    while admission.queued() == 0 {
        tokio::task::yield_now().await;
    }
    assert_eq!(app.metric("plantbranch_queue_depth").await, 1.0);
    assert_eq!(admission.available(), 1, "one permit left");
    assert_eq!(app.client.get(app.url("/readyz")).send().await.unwrap().status(), 200);
    release.send(()).unwrap();
    first.await.unwrap().unwrap();
    assert_eq!(second.await.unwrap().unwrap(), 42);
    assert_eq!(app.metric("plantbranch_queue_depth").await, 0.0);
    assert_eq!(admission.available(), 3);
}

#[tokio::test]
async fn healthcheck_subcommand_exits_0_against_a_live_service_and_1_without_one() {
    let app = spawn_app().await;
    let addr = app.base.trim_start_matches("http://").to_string();
    let run = |addr: String| {
        tokio::task::spawn_blocking(move || {
            std::process::Command::new(env!("CARGO_BIN_EXE_plantbranch"))
                .args(["healthcheck", "--addr", &addr, "--timeout-ms", "2000"])
                .output()
                .unwrap()
        })
    };
    let up = run(addr.clone()).await.unwrap();
    assert!(up.status.success(), "{}", String::from_utf8_lossy(&up.stderr));
    // A port nobody listens on: bind one, then free it.
    let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let down = run(free.to_string()).await.unwrap();
    assert_eq!(down.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&down.stderr).contains("cannot connect"));
}
