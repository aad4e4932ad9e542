//! The OpenAPI 3.1 document (utoipa), served at `GET /openapi.json` and committed as
//! `openapi/openapi.json` (a test keeps the two equal; `REGENERATE=1 cargo test --test api openapi`
//! rewrites the file).

use std::sync::OnceLock;

use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::{Modify, OpenApi};

use super::dto::{AnalyzeForm, AnalyzeParams, KeywordOrNumber};
use super::error::Problem;
use super::routes::{analyze, docs, health, metrics, page};
use crate::report::{AnalysisReport, BranchReport, ImageReport, TimingsReport};

/// The API description.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "plantbranch",
        description = "Finds, counts and draws the branches of a plant in a photo (Frangi vesselness + Hough lines). \
Errors are `application/problem+json` (RFC 9457) with a stable `type` per cause under `https://plantbranch.dev/problems/`. \
When the service runs with API keys (`--api-keys`), `/v1/*` needs `Authorization: Bearer <key>`; everything else stays open."
    ),
    modifiers(&BearerScheme),
    paths(
        analyze::analyze,
        health::healthz,
        health::readyz,
        metrics::metrics,
        docs::openapi_json,
        docs::docs,
        page::index
    ),
    components(schemas(
        AnalysisReport,
        BranchReport,
        ImageReport,
        TimingsReport,
        AnalyzeParams,
        AnalyzeForm,
        KeywordOrNumber,
        Problem,
        health::Health
    )),
    tags(
        (name = "analysis", description = "Branch detection"),
        (name = "operations", description = "Health, readiness, metrics"),
        (name = "documentation", description = "This document and its HTML rendering"),
        (name = "pages", description = "Pages for people")
    )
)]
pub struct ApiDoc;

/// Declares the `bearer` security scheme that `/v1/*` operations name.
struct BearerScheme;

impl Modify for BearerScheme {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "One of the service's API keys (`--api-keys`); required only when keys are configured",
                    ))
                    .build(),
            ),
        );
    }
}

/// The document as pretty-printed JSON with a final newline, byte for byte what
/// `GET /openapi.json` serves and `openapi/openapi.json` holds.
pub fn document_json() -> &'static str {
    static JSON: OnceLock<String> = OnceLock::new();
    JSON.get_or_init(|| {
        let mut json = ApiDoc::openapi().to_pretty_json().expect("the OpenAPI document always serialises");
        json.push('\n');
        json
    })
}
