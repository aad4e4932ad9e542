//! Errors as `application/problem+json` (RFC 9457), one stable `type` URI per cause.
//!
//! [`ApiError`] is the one error enum of the handlers: [`ApiError::status_code`] and
//! [`IntoResponse`]. Client causes never become a 500; internal details are logged, not leaked.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

use crate::pipeline::PipelineError;

/// The media type of every error body.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// The prefix of every problem `type`.
pub const PROBLEM_BASE: &str = "https://plantbranch.dev/problems/";

/// An RFC 9457 problem details object.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize, ToSchema)]
#[schema(example = json!({
    "type": "https://plantbranch.dev/problems/invalid-parameter",
    "title": "Invalid parameter",
    "status": 400,
    "detail": "invalid parameter `beta` = -1: allowed a finite number > 0"
}))]
pub struct Problem {
    /// A stable URI per cause, `https://plantbranch.dev/problems/<cause>`.
    #[serde(rename = "type")]
    pub kind: String,
    /// A short summary of the cause, the same for every occurrence.
    pub title: String,
    /// The HTTP status code.
    pub status: u16,
    /// What went wrong with this request.
    pub detail: String,
}

/// Everything a handler can answer besides success.
#[derive(Debug, Clone, PartialEq)]
pub enum ApiError {
    /// A parameter is unknown, malformed or out of range (the detail names it and the range).
    InvalidParameter(String),
    /// The request is malformed otherwise (multipart framing, too many parts, no `image` part).
    InvalidRequest(String),
    /// API keys are configured and the request has no valid `Authorization: Bearer <key>`.
    Unauthorized(String),
    /// The body exceeds the limit, bytes.
    BodyTooLarge {
        /// The limit, bytes.
        limit: usize,
    },
    /// The body did not arrive within the body timeout; the connection is closed.
    RequestTimeout(String),
    /// Not an image content type, or bytes that are no supported image.
    UnsupportedMediaType(String),
    /// The image's bytes end early (an upload cut off on its way): refused, never analysed.
    TruncatedImage(String),
    /// No representation the `Accept` header allows.
    NotAcceptable(String),
    /// More pixels than allowed, checked from the header.
    ImageTooLarge(String),
    /// Too small to analyse.
    ImageTooSmall(String),
    /// No admission permit free.
    Overloaded {
        /// The `Retry-After` hint, seconds.
        retry_after_s: u64,
    },
    /// The service is shutting down or saturated (readiness).
    NotReady(String),
    /// The analysis outlived the timeout.
    Timeout(String),
    /// No such route.
    NotFound(String),
    /// The route exists, the method does not.
    MethodNotAllowed(String),
    /// A bug; the detail is logged, the client sees a generic message.
    Internal(String),
}

impl ApiError {
    /// The HTTP status of this error.
    pub fn status_code(&self) -> StatusCode {
        match self {
            ApiError::InvalidParameter(_) | ApiError::InvalidRequest(_) => StatusCode::BAD_REQUEST,
            ApiError::Unauthorized(_) => StatusCode::UNAUTHORIZED,
            ApiError::RequestTimeout(_) => StatusCode::REQUEST_TIMEOUT,
            ApiError::BodyTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType(_) | ApiError::TruncatedImage(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::NotAcceptable(_) => StatusCode::NOT_ACCEPTABLE,
            ApiError::ImageTooLarge(_) | ApiError::ImageTooSmall(_) => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::Overloaded { .. } | ApiError::NotReady(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Timeout(_) => StatusCode::GATEWAY_TIMEOUT,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed(_) => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// The last segment of the `type` URI and the title.
    fn cause(&self) -> (&'static str, &'static str) {
        match self {
            ApiError::InvalidParameter(_) => ("invalid-parameter", "Invalid parameter"),
            ApiError::InvalidRequest(_) => ("invalid-request", "Invalid request"),
            ApiError::Unauthorized(_) => ("unauthorized", "Unauthorized"),
            ApiError::RequestTimeout(_) => ("request-timeout", "Request timeout"),
            ApiError::BodyTooLarge { .. } => ("body-too-large", "Request body too large"),
            ApiError::UnsupportedMediaType(_) => ("unsupported-media-type", "Unsupported media type"),
            ApiError::TruncatedImage(_) => ("truncated-image", "Truncated image"),
            ApiError::NotAcceptable(_) => ("not-acceptable", "Not acceptable"),
            ApiError::ImageTooLarge(_) => ("image-too-large", "Image too large"),
            ApiError::ImageTooSmall(_) => ("image-too-small", "Image too small"),
            ApiError::Overloaded { .. } => ("overloaded", "Service overloaded"),
            ApiError::NotReady(_) => ("not-ready", "Service not ready"),
            ApiError::Timeout(_) => ("timeout", "Analysis timed out"),
            ApiError::NotFound(_) => ("not-found", "Not found"),
            ApiError::MethodNotAllowed(_) => ("method-not-allowed", "Method not allowed"),
            ApiError::Internal(_) => ("internal", "Internal error"),
        }
    }

    fn detail(&self) -> String {
        match self {
            ApiError::InvalidParameter(d)
            | ApiError::InvalidRequest(d)
            | ApiError::Unauthorized(d)
            | ApiError::RequestTimeout(d)
            | ApiError::UnsupportedMediaType(d)
            | ApiError::TruncatedImage(d)
            | ApiError::NotAcceptable(d)
            | ApiError::ImageTooLarge(d)
            | ApiError::ImageTooSmall(d)
            | ApiError::NotReady(d)
            | ApiError::Timeout(d)
            | ApiError::NotFound(d)
            | ApiError::MethodNotAllowed(d) => d.clone(),
            ApiError::BodyTooLarge { limit } => format!("the request body exceeds the limit of {limit} bytes"),
            ApiError::Overloaded { retry_after_s } => {
                format!("every analysis slot is taken; retry in about {retry_after_s} s")
            }
            ApiError::Internal(_) => "an internal error occurred; it has been logged".into(),
        }
    }

    /// The problem details object of this error.
    pub fn problem(&self) -> Problem {
        let (slug, title) = self.cause();
        Problem {
            kind: format!("{PROBLEM_BASE}{slug}"),
            title: title.into(),
            status: self.status_code().as_u16(),
            detail: self.detail(),
        }
    }

    /// The error for an otherwise unexplained error status (a framework rejection);
    /// `body_limit` is the configured body limit, bytes.
    pub fn from_status(status: StatusCode, detail: String, body_limit: usize) -> ApiError {
        match status {
            StatusCode::UNAUTHORIZED => ApiError::Unauthorized(detail),
            StatusCode::REQUEST_TIMEOUT => ApiError::RequestTimeout(detail),
            StatusCode::PAYLOAD_TOO_LARGE => ApiError::BodyTooLarge { limit: body_limit },
            StatusCode::UNSUPPORTED_MEDIA_TYPE => ApiError::UnsupportedMediaType(detail),
            StatusCode::NOT_FOUND => ApiError::NotFound(detail),
            StatusCode::METHOD_NOT_ALLOWED => ApiError::MethodNotAllowed(detail),
            StatusCode::NOT_ACCEPTABLE => ApiError::NotAcceptable(detail),
            s if s.is_client_error() => ApiError::InvalidRequest(detail),
            _ => ApiError::Internal(detail),
        }
    }
}

impl From<PipelineError> for ApiError {
    fn from(e: PipelineError) -> Self {
        let detail = e.to_string();
        match e {
            PipelineError::InvalidParameter { .. } => ApiError::InvalidParameter(detail),
            PipelineError::UnsupportedFormat(_) | PipelineError::Undecodable(_) => {
                ApiError::UnsupportedMediaType(detail)
            }
            PipelineError::Truncated(_) => ApiError::TruncatedImage(detail),
            PipelineError::TooLarge { .. } => ApiError::ImageTooLarge(detail),
            PipelineError::TooSmall { .. } => ApiError::ImageTooSmall(detail),
            // Only a timeout (or a client that left and reads no answer) cancels a job.
            PipelineError::Cancelled => ApiError::Timeout(detail),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        if let ApiError::Internal(detail) = &self {
            tracing::error!(%detail, "internal error");
        }
        let problem = self.problem();
        let body = serde_json::to_vec(&problem).expect("a problem always serialises");
        let mut response = (self.status_code(), [(header::CONTENT_TYPE, PROBLEM_JSON)], body).into_response();
        match self {
            ApiError::Overloaded { retry_after_s } => {
                response.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(retry_after_s));
            }
            // RFC 9110 §15.5.9: the rest of the body is not read, so the connection cannot be reused.
            ApiError::RequestTimeout(_) => {
                response.headers_mut().insert(header::CONNECTION, HeaderValue::from_static("close"));
            }
            // RFC 6750 §3: the scheme a client must use.
            ApiError::Unauthorized(_) => {
                response.headers_mut().insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            }
            _ => {}
        }
        response
    }
}
