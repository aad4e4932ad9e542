//! Optional API keys (`--api-keys`): when configured, every `/v1/*` request needs
//! `Authorization: Bearer <key>` (RFC 6750), else 401 problem+json with `WWW-Authenticate: Bearer`.
//!
//! Health, readiness, metrics, the documentation and the upload page stay open, and so do CORS
//! preflights (`OPTIONS`), which browsers send without credentials. Keys are compared in constant
//! time ([`crate::config::ApiKeys::accepts`]) and never logged.

use axum::extract::{Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use super::state::AppState;

/// The path prefix that needs a key.
pub const PROTECTED_PREFIX: &str = "/v1/";

/// Middleware: lets the request through when keys are off, the route is exempt, or the bearer
/// token is one of the keys; answers 401 otherwise.
pub async fn require_api_key(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let keys = &state.config().api_keys;
    let protected = req.uri().path().starts_with(PROTECTED_PREFIX) && req.method() != Method::OPTIONS;
    if !keys.is_enabled() || !protected {
        return next.run(req).await;
    }
    let token = req.headers().get(header::AUTHORIZATION).and_then(|v| v.to_str().ok()).and_then(bearer_token);
    match token {
        Some(token) if keys.accepts(token) => next.run(req).await,
        Some(_) => ApiError::Unauthorized("the API key is not valid".into()).into_response(),
        None => ApiError::Unauthorized("this service requires an API key: send `Authorization: Bearer <key>`".into())
            .into_response(),
    }
}

/// The token of an `Authorization: Bearer <token>` value (the scheme is case-insensitive).
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.trim().split_once(' ')?;
    let token = token.trim();
    (scheme.eq_ignore_ascii_case("bearer") && !token.is_empty()).then_some(token)
}

#[cfg(test)]
mod tests {
    use super::bearer_token;

    #[test]
    fn bearer_tokens_are_read_from_the_header() {
        assert_eq!(bearer_token("Bearer abc"), Some("abc"));
        assert_eq!(bearer_token("bearer  abc "), Some("abc"));
        assert_eq!(bearer_token("Basic abc"), None);
        assert_eq!(bearer_token("Bearer"), None);
        assert_eq!(bearer_token("Bearer "), None);
    }
}
