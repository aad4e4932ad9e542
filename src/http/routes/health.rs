//! `GET /healthz` (liveness) and `GET /readyz` (readiness).

use axum::Json;
use axum::extract::State;
use serde::Serialize;
use utoipa::ToSchema;

use crate::http::error::{ApiError, Problem};
use crate::http::state::AppState;

/// The body of a healthy answer.
#[derive(Debug, Serialize, ToSchema)]
#[schema(example = json!({"status": "ok"}))]
pub struct Health {
    /// Always `ok`.
    pub status: &'static str,
}

/// Liveness: the process answers.
#[utoipa::path(get, path = "/healthz", tag = "operations",
    responses((status = 200, description = "The process is alive", body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health { status: "ok" })
}

/// Readiness: 503 while shutting down or while every analysis slot is taken.
#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses(
        (status = 200, description = "Ready for analyses", body = Health),
        (status = 503, description = "Shutting down or saturated", body = Problem, content_type = "application/problem+json",
            example = json!({"type": "https://plantbranch.dev/problems/not-ready", "title": "Service not ready",
                             "status": 503, "detail": "every analysis slot is taken"})),
    ))]
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    if state.is_draining() {
        return Err(ApiError::NotReady("the service is shutting down".into()));
    }
    if state.admission().available() == 0 {
        return Err(ApiError::NotReady("every analysis slot is taken".into()));
    }
    Ok(Json(Health { status: "ok" }))
}
