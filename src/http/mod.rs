//! The HTTP service (DESIGN.md §2): the router and the tower layer stack, in one place.
//!
//! Layers, outermost first: request id (`X-Request-Id`, set and propagated) → request log and
//! metrics → CORS (only when `--cors-origins` is set; it answers preflights itself) →
//! problem+json for every error answer that is not one yet (framework rejections, 404, 405) →
//! API keys on `/v1/*` (only when `--api-keys` is set) → panic catcher (a 500 problem; the process
//! lives on) → the body limit.

pub mod auth;
pub mod dto;
pub mod error;
pub mod extractors;
pub mod openapi;
pub mod routes;
pub mod state;

use std::any::Any;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use axum::Router;
use axum::body::Body;
use axum::extract::{DefaultBodyLimit, MatchedPath, Request, State};
use axum::http::{HeaderName, HeaderValue, Method, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer};

use crate::config::CorsOrigins;
use error::{ApiError, PROBLEM_JSON};
use routes::analyze::{BRANCH_COUNT_HEADER, BranchCount};
use routes::{analyze, docs, health, metrics, page};
use state::{AppState, panic_message};

/// The routes, without state or layers (tests add their own before [`with_layers`]).
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/", get(page::index))
        .route("/v1/analyze", post(analyze::analyze))
        .route("/healthz", get(health::healthz))
        .route("/readyz", get(health::readyz))
        .route("/metrics", get(metrics::metrics))
        .route("/openapi.json", get(docs::openapi_json))
        .route("/docs", get(docs::docs))
}

/// The whole service: [`routes()`] with the layer stack and `state`.
pub fn app(state: AppState) -> Router {
    with_layers(routes(), state)
}

/// Adds the 404 fallback and the layer stack to `router`, then the state.
pub fn with_layers(router: Router<AppState>, state: AppState) -> Router {
    let body_limit = state.config().limits.max_body_bytes;
    let router = router.fallback(not_found).layer(
        ServiceBuilder::new()
            .layer(middleware::from_fn_with_state(state.clone(), problem_for_every_error))
            .layer(middleware::from_fn_with_state(state.clone(), auth::require_api_key))
            .layer(CatchPanicLayer::custom(panic_response))
            .layer(DefaultBodyLimit::max(body_limit)),
    );
    // A later `layer` wraps the earlier ones: CORS sits outside the error mapping and the key check.
    let router = match cors_layer(&state.config().cors) {
        Some(cors) => router.layer(cors),
        None => router,
    };
    router
        .layer(
            ServiceBuilder::new()
                .layer(SetRequestIdLayer::x_request_id(RequestIds::default()))
                .layer(PropagateRequestIdLayer::x_request_id())
                .layer(middleware::from_fn_with_state(state.clone(), track)),
        )
        .with_state(state)
}

/// The CORS layer for `origins`, `None` when CORS is off (then no CORS header is ever sent).
///
/// Browsers may send `GET`, `POST` and `OPTIONS` with `Content-Type`, `Authorization` and `Accept`,
/// and may read the count, request id and retry hint headers. No cookies are used, so credentials
/// stay disallowed (which also makes `*` valid).
pub fn cors_layer(origins: &CorsOrigins) -> Option<CorsLayer> {
    let allow_origin = match origins {
        CorsOrigins::Disabled => return None,
        CorsOrigins::Any => AllowOrigin::any(),
        CorsOrigins::List(list) => {
            AllowOrigin::list(list.iter().map(|o| HeaderValue::from_str(o).expect("origins are validated when parsed")))
        }
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow_origin)
            .allow_methods([Method::GET, Method::POST, Method::OPTIONS])
            .allow_headers([header::CONTENT_TYPE, header::AUTHORIZATION, header::ACCEPT])
            .expose_headers([
                HeaderName::from_static(BRANCH_COUNT_HEADER),
                HeaderName::from_static("x-request-id"),
                header::RETRY_AFTER,
            ]),
    )
}

/// Request ids: a per-process counter, `X-Request-Id` unless the client sent one.
#[derive(Debug, Clone, Default)]
struct RequestIds(Arc<AtomicU64>);

impl MakeRequestId for RequestIds {
    fn make_request_id<B>(&mut self, _request: &axum::http::Request<B>) -> Option<RequestId> {
        let n = self.0.fetch_add(1, Ordering::Relaxed) + 1;
        Some(RequestId::new(HeaderValue::from(n)))
    }
}

async fn not_found(req: Request) -> ApiError {
    ApiError::NotFound(format!("no route for {} {}", req.method(), req.uri().path()))
}

fn panic_response(payload: Box<dyn Any + Send + 'static>) -> Response<Body> {
    ApiError::Internal(format!("a handler panicked: {}", panic_message(payload.as_ref()))).into_response()
}

/// One log line and the metrics of every request.
async fn track(State(state): State<AppState>, matched: Option<MatchedPath>, req: Request, next: Next) -> Response {
    let started = Instant::now();
    let method = req.method().clone();
    let route = matched.map_or_else(|| "unmatched".to_string(), |m| m.as_str().to_string());
    let request_id = req.headers().get("x-request-id").and_then(|v| v.to_str().ok()).unwrap_or_default().to_string();
    let response = next.run(req).await;
    let latency = started.elapsed();
    let status = response.status().as_u16();
    let count = response.extensions().get::<BranchCount>().map(|c| c.0);
    state.metrics().record_request(&route, method.as_str(), status, latency);
    let latency_ms = (latency.as_secs_f64() * 1e6).round() / 1e3;
    tracing::info!(method = %method, route = %route, status, latency_ms, count, request_id = %request_id, "request");
    response
}

/// Turns an error answer that is not problem+json (an axum rejection, a 405, a layer's plain text)
/// into one, keeping its status and headers; a short plain-text body becomes the `detail`.
async fn problem_for_every_error(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let (method, path) = (req.method().clone(), req.uri().path().to_string());
    let response = next.run(req).await;
    let status = response.status();
    let is_problem = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with(PROBLEM_JSON));
    if !(status.is_client_error() || status.is_server_error()) || is_problem {
        return response;
    }
    let (mut parts, body) = response.into_parts();
    let text = axum::body::to_bytes(body, 4096).await.map(|b| String::from_utf8_lossy(&b).trim().to_string());
    let detail = match (status, text) {
        // The `Allow` header is added outside this layer, and stays.
        (StatusCode::METHOD_NOT_ALLOWED, _) => format!("{method} is not allowed on {path}; see the Allow header"),
        (_, Ok(text)) if !text.is_empty() => text,
        _ => status.canonical_reason().unwrap_or("error").to_string(),
    };
    let mut problem = ApiError::from_status(status, detail, state.config().limits.max_body_bytes).problem();
    // Keep the answer's own status (a 408 stays a 408) even where the cause is a broader one.
    problem.status = status.as_u16();
    parts.headers.remove(header::CONTENT_LENGTH);
    parts.headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    let problem_body = Body::from(serde_json::to_vec(&problem).expect("a problem always serialises"));
    Response::from_parts(parts, problem_body)
}
