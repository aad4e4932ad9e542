//! `GET /`: the upload page (`page.html`): take or choose a photo, pick a preset, watch the upload,
//! then see the overlay, the count and a table of the branches.
//!
//! One self-contained file (inline CSS and script, no build step, no external assets), made for a
//! tablet in the field. When API keys are configured the page asks for one, keeps it in the
//! browser's `localStorage` and sends it as `Authorization: Bearer <key>`.

use std::sync::LazyLock;

use axum::extract::State;
use axum::response::Html;

use crate::http::state::AppState;

const PAGE: &str = include_str!("page.html");

/// The page when API keys are required: the script reads `data-auth` and shows the key field.
static PAGE_WITH_KEY: LazyLock<String> =
    LazyLock::new(|| PAGE.replacen(r#"<body data-auth="open">"#, r#"<body data-auth="bearer">"#, 1));

/// The upload page.
#[utoipa::path(get, path = "/", tag = "pages",
    responses((status = 200, description = "The upload page: HTML with inline CSS and script", body = String, content_type = "text/html")))]
pub async fn index(State(state): State<AppState>) -> Html<&'static str> {
    if state.config().api_keys.is_enabled() { Html(PAGE_WITH_KEY.as_str()) } else { Html(PAGE) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_variant_differs_only_in_the_auth_marker() {
        assert!(PAGE.contains(r#"<body data-auth="open">"#));
        assert!(PAGE_WITH_KEY.contains(r#"<body data-auth="bearer">"#));
        assert_eq!(PAGE.len() + 2, PAGE_WITH_KEY.len());
    }
}
