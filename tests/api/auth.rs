//! Optional API keys (`--api-keys`): `/v1/*` needs `Authorization: Bearer <key>`; the rest is open.

use plantbranch::config::{ApiKeys, CorsOrigins};
use reqwest::Method;
use serde_json::Value;

use crate::helpers::*;

const KEYS: [&str; 2] = ["field-tablet-7f3a", "dashboard-91c2"];

async fn keyed_app() -> TestApp {
    spawn_app_with(|c| {
        c.api_keys = ApiKeys::new(KEYS);
        c.cors = CorsOrigins::Any;
    })
    .await
}

async fn post(app: &TestApp, authorization: Option<&str>) -> reqwest::Response {
    let png = fixture("setaria_small_plant_rgb.png");
    let mut request =
        app.client.post(app.url("/v1/analyze?overlay=none")).header("content-type", "image/png").body(png);
    if let Some(value) = authorization {
        request = request.header("authorization", value);
    }
    request.send().await.unwrap()
}

async fn assert_unauthorized(response: reqwest::Response) -> Value {
    assert_eq!(response.status(), 401);
    assert_eq!(response.headers()["content-type"], "application/problem+json");
    assert_eq!(response.headers()["www-authenticate"], "Bearer");
    let body: Value = response.json().await.unwrap();
    assert_eq!(body["type"], "https://plantbranch.dev/problems/unauthorized");
    assert_eq!(body["title"], "Unauthorized");
    assert_eq!(body["status"], 401);
    body
}

#[tokio::test]
async fn without_a_key_401() {
    let app = keyed_app().await;
    let body = assert_unauthorized(post(&app, None).await).await;
    assert!(body["detail"].as_str().unwrap().contains("Authorization: Bearer"), "{body}");
    assert_unauthorized(post(&app, Some("Basic Zm9vOmJhcg==")).await).await;
}

#[tokio::test]
async fn with_a_wrong_key_401() {
    let app = keyed_app().await;
    for wrong in ["Bearer nope", "Bearer field-tablet-7f3", "Bearer field-tablet-7f3a0", "Bearer dashboard-91C2"] {
        let body = assert_unauthorized(post(&app, Some(wrong)).await).await;
        assert!(!body.to_string().contains("7f3a") && !body.to_string().contains("91c2"), "no key echoed: {body}");
    }
}

#[tokio::test]
async fn with_a_key_200() {
    let app = keyed_app().await;
    for key in KEYS {
        let response = post(&app, Some(&format!("Bearer {key}"))).await;
        assert_eq!(response.status(), 200, "{key}");
        let body: Value = response.json().await.unwrap();
        assert!(body["count"].is_u64());
    }
    assert_eq!(post(&app, Some(&format!("bearer {}", KEYS[0]))).await.status(), 200, "the scheme is case-insensitive");
    let series = "plantbranch_http_requests_total{route=\"/v1/analyze\",method=\"POST\",status=\"401\"}";
    post(&app, None).await;
    assert!(app.metric(series).await >= 1.0, "401s are counted");
}

#[tokio::test]
async fn operations_docs_and_the_page_stay_open() {
    let app = keyed_app().await;
    for path in ["/healthz", "/readyz", "/metrics", "/", "/docs", "/openapi.json"] {
        let response = app.client.get(app.url(path)).send().await.unwrap();
        assert_eq!(response.status(), 200, "{path}");
    }
}

#[tokio::test]
async fn cors_preflights_are_not_blocked() {
    let app = keyed_app().await;
    let response = app
        .client
        .request(Method::OPTIONS, app.url("/v1/analyze"))
        .header("origin", "https://dash.example.org")
        .header("access-control-request-method", "POST")
        .header("access-control-request-headers", "authorization")
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(response.headers()["access-control-allow-origin"], "*");
    // A 401 is readable cross-origin too, so a dashboard can tell the user why.
    let response = app
        .client
        .post(app.url("/v1/analyze"))
        .header("origin", "https://dash.example.org")
        .header("content-type", "image/png")
        .body(fixture("setaria_small_plant_rgb.png"))
        .send()
        .await
        .unwrap();
    assert_eq!(response.headers()["access-control-allow-origin"], "*");
    assert_unauthorized(response).await;
}

#[tokio::test]
async fn without_keys_the_api_is_open() {
    let app = spawn_app().await;
    assert_eq!(post(&app, None).await.status(), 200);
}

#[tokio::test]
async fn the_openapi_document_declares_the_bearer_scheme() {
    let doc: Value = serde_json::from_str(plantbranch::http::openapi::document_json()).unwrap();
    let scheme = &doc["components"]["securitySchemes"]["bearer"];
    assert_eq!(scheme["type"], "http");
    assert_eq!(scheme["scheme"], "bearer");
    let op = &doc["paths"]["/v1/analyze"]["post"];
    assert_eq!(op["security"], serde_json::json!([{}, {"bearer": []}]), "optional: keys are a deployment choice");
    assert_eq!(
        op["responses"]["401"]["content"]["application/problem+json"]["schema"]["$ref"],
        "#/components/schemas/Problem"
    );
    assert!(doc["paths"]["/healthz"]["get"].get("security").is_none());
}
