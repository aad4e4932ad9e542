//! CORS (`--cors-origins`): preflights and simple requests from allowed and other origins.

use plantbranch::config::CorsOrigins;
use reqwest::Method;

use crate::helpers::*;

const DASHBOARD: &str = "https://dash.example.org";

async fn preflight(app: &TestApp, origin: &str) -> reqwest::Response {
    app.client
        .request(Method::OPTIONS, app.url("/v1/analyze"))
        .header("origin", origin)
        .header("access-control-request-method", "POST")
        .header("access-control-request-headers", "authorization, content-type")
        .send()
        .await
        .unwrap()
}

#[tokio::test]
async fn a_preflight_from_an_allowed_origin_is_allowed() {
    let app =
        spawn_app_with(|c| c.cors = CorsOrigins::List(vec![DASHBOARD.into(), "http://localhost:3000".into()])).await;
    let response = preflight(&app, DASHBOARD).await;
    assert_eq!(response.status(), 200);
    let h = response.headers();
    assert_eq!(h["access-control-allow-origin"], DASHBOARD);
    let methods = h["access-control-allow-methods"].to_str().unwrap();
    for m in ["GET", "POST", "OPTIONS"] {
        assert!(methods.contains(m), "{methods}");
    }
    let headers = h["access-control-allow-headers"].to_str().unwrap().to_ascii_lowercase();
    for name in ["content-type", "authorization", "accept"] {
        assert!(headers.contains(name), "{headers}");
    }
}

#[tokio::test]
async fn a_preflight_from_another_origin_is_not() {
    let app = spawn_app_with(|c| c.cors = CorsOrigins::List(vec![DASHBOARD.into()])).await;
    for other in ["https://evil.example", "https://dash.example.org.evil.example", "http://dash.example.org"] {
        let response = preflight(&app, other).await;
        assert!(response.headers().get("access-control-allow-origin").is_none(), "{other}");
    }
}

#[tokio::test]
async fn answers_carry_the_exposed_headers_for_an_allowed_origin() {
    let app = spawn_app_with(|c| c.cors = CorsOrigins::List(vec![DASHBOARD.into()])).await;
    let png = fixture("setaria_small_plant_rgb.png");
    let response = app
        .client
        .post(app.url("/v1/analyze"))
        .header("origin", DASHBOARD)
        .header("content-type", "image/png")
        .header("accept", "image/png")
        .body(png)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 200);
    let h = response.headers();
    assert_eq!(h["access-control-allow-origin"], DASHBOARD);
    let exposed = h["access-control-expose-headers"].to_str().unwrap().to_ascii_lowercase();
    for name in ["x-branch-count", "x-request-id", "retry-after"] {
        assert!(exposed.contains(name), "{exposed}");
    }
    assert!(h.contains_key("x-branch-count"));
}

#[tokio::test]
async fn any_origin_with_a_star() {
    let app = spawn_app_with(|c| c.cors = CorsOrigins::Any).await;
    let response = preflight(&app, "https://anywhere.example").await;
    assert_eq!(response.headers()["access-control-allow-origin"], "*");
}

#[tokio::test]
async fn no_cors_headers_by_default() {
    let app = spawn_app().await;
    let response = preflight(&app, DASHBOARD).await;
    assert!(response.headers().keys().all(|k| !k.as_str().starts_with("access-control-")), "{:?}", response.headers());
    let response = app.client.get(app.url("/healthz")).header("origin", DASHBOARD).send().await.unwrap();
    assert!(response.headers().keys().all(|k| !k.as_str().starts_with("access-control-")));
}
