//! `POST /v1/analyze`: photo in, branches, count and overlay out (DESIGN.md §2).

use std::pin::Pin;
use std::time::{Duration, Instant};

use axum::body::{Bytes, HttpBody};
use axum::extract::{Request, State};
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};

use crate::config::LimitsConfig;
use crate::http::dto::{AnalyzeRequest, Representation};
use crate::http::error::{ApiError, Problem};
use crate::http::extractors::{read_analyze_body, read_analyze_head};
use crate::http::state::{AppState, JobError, analysis_weight_px};
use crate::pipeline::decode::{DecodeLimits, decode_image_scaled, read_header, required_long_side_px};
use crate::pipeline::{Control, OverlayMode, PipelineError, StageCapture, analyze_decoded};
use crate::report::{AnalysisReport, build_report, encode_png};
use crate::telemetry::Rejection;

/// The response header carrying the count with `Accept: image/png`.
pub const BRANCH_COUNT_HEADER: &str = "x-branch-count";

/// The count of a successful analysis, kept in the response's extensions for the request log.
#[derive(Debug, Clone, Copy)]
pub struct BranchCount(pub usize);

/// What a job hands back: the encoded body and the count.
struct Answer {
    body: Vec<u8>,
    count: usize,
}

/// Analyse a plant photo.
///
/// Send the photo either as `multipart/form-data` (part `image`, optional part `params` with a
/// JSON object of parameters) or as the raw body with an `image/*` content type and the parameters
/// in the query string. JPEG EXIF orientation is applied first. With `Accept: application/json`
/// (the default) the answer is the analysis JSON, the overlay inline as base64 unless
/// `overlay=none`; with `Accept: image/png` it is the overlay PNG, the count in `X-Branch-Count`.
#[utoipa::path(
    post,
    path = "/v1/analyze",
    tag = "analysis",
    // Keys are a deployment choice (`--api-keys`): open by default, a bearer key when configured.
    security((), ("bearer" = [])),
    params(crate::http::dto::AnalyzeQuery),
    request_body(
        description = "The photo: a multipart form, or the image itself",
        content(
            (crate::http::dto::AnalyzeForm = "multipart/form-data"),
            ("image/jpeg"),
            ("image/png"),
            ("image/webp"),
            ("image/tiff"),
            ("image/bmp"),
        ),
    ),
    responses(
        (status = 200, description = "The analysis (JSON) or the overlay (PNG)",
            headers(("X-Branch-Count" = usize, description = "The count, with `Accept: image/png`")),
            content(
                (AnalysisReport = "application/json"),
                ("image/png"),
            )),
        (status = 400, description = "A parameter is unknown, malformed or out of range, or the multipart body is malformed or has no `image` part (the detail names the parts sent)",
            body = Problem, content_type = "application/problem+json",
            example = json!({"type": "https://plantbranch.dev/problems/invalid-parameter", "title": "Invalid parameter",
                             "status": 400, "detail": "invalid parameter `beta` = -1: allowed a finite number > 0"})),
        (status = 401, description = "API keys are configured and `Authorization: Bearer <key>` is missing or wrong",
            headers(("WWW-Authenticate" = String, description = "`Bearer`")),
            body = Problem, content_type = "application/problem+json",
            example = json!({"type": "https://plantbranch.dev/problems/unauthorized", "title": "Unauthorized",
                             "status": 401, "detail": "the API key is not valid"})),
        (status = 406, description = "`Accept` allows neither JSON nor PNG", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body did not arrive within the body timeout (`--body-timeout-ms`); the connection is closed",
            body = Problem, content_type = "application/problem+json",
            example = json!({"type": "https://plantbranch.dev/problems/request-timeout", "title": "Request timeout",
                             "status": 408, "detail": "the request body did not arrive within 60000 ms"})),
        (status = 413, description = "The body exceeds the byte limit", body = Problem, content_type = "application/problem+json",
            example = json!({"type": "https://plantbranch.dev/problems/body-too-large", "title": "Request body too large",
                             "status": 413, "detail": "the request body exceeds the limit of 20971520 bytes"})),
        (status = 415, description = "Not an image content type, undecodable bytes or an unsupported format (HEIC): type `…/problems/unsupported-media-type`; \
            an image whose data ends early (an upload cut off: a JPEG without its end-of-image marker, a PNG without its last chunks): type `…/problems/truncated-image`, never analysed",
            body = Problem, content_type = "application/problem+json",
            examples(
                ("unsupported" = (value = json!({"type": "https://plantbranch.dev/problems/unsupported-media-type", "title": "Unsupported media type",
                    "status": 415, "detail": "unsupported image format: not a recognised image; send JPEG, PNG, WebP, TIFF or BMP"}))),
                ("truncated" = (value = json!({"type": "https://plantbranch.dev/problems/truncated-image", "title": "Truncated image",
                    "status": 415, "detail": "the image is truncated: the Jpeg data ends after 56680 bytes, before the end of a scan; the upload was cut off, send the whole file"}))),
            )),
        (status = 422, description = "More pixels than allowed (checked from the header) or too small to analyse",
            body = Problem, content_type = "application/problem+json",
            example = json!({"type": "https://plantbranch.dev/problems/image-too-large", "title": "Image too large", "status": 422,
                             "detail": "the image is too large: 100000×100000 pixels exceeds the limit of 40000000 pixels"})),
        (status = 503, description = "Every analysis slot is taken, and none freed within the admission wait (`--admission-wait-ms`), or the analyses in flight hold the pixel budget (`--pixel-budget`) and not enough of it freed within the timeout (`--timeout-ms`); retry later",
            headers(("Retry-After" = u64, description = "Seconds to wait")),
            body = Problem, content_type = "application/problem+json"),
        (status = 504, description = "The analysis outlived the timeout", body = Problem, content_type = "application/problem+json"),
        (status = 500, description = "A bug (logged)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn analyze(State(state): State<AppState>, req: Request) -> Result<Response, ApiError> {
    let started = Instant::now();
    let limits = state.config().limits.clone();
    let head = match read_analyze_head(&req, limits.max_body_bytes) {
        Ok(head) => head,
        Err(e) => {
            count_rejection(&state, &e);
            // A body declared too large is not worth receiving: the connection closes instead.
            if !matches!(e, ApiError::BodyTooLarge { .. }) {
                discard_body(req, &limits);
            }
            return Err(e);
        }
    };
    // Admitted before the body is read: buffered bodies are bounded by `workers + queue`, and an
    // overloaded service refuses within the short admission wait instead of after a 20 MB upload.
    // The wait is queueing, so it counts against the analysis timeout.
    let Some(permit) = state.admission().admit(limits.timeout).await else {
        state.metrics().record_rejection(Rejection::Overloaded);
        discard_body(req, &limits);
        return Err(ApiError::Overloaded { retry_after_s: state.admission().retry_after_s() });
    };
    let timeout = limits.timeout.saturating_sub(started.elapsed());
    let read = tokio::time::timeout(limits.body_timeout, read_analyze_body(req, head, limits.max_body_bytes));
    let AnalyzeRequest { image, mut options, representation } = match read.await {
        Ok(read) => read.inspect_err(|e| count_rejection(&state, e))?,
        Err(_) => {
            state.metrics().record_rejection(Rejection::BodyTimeout);
            return Err(ApiError::RequestTimeout(format!(
                "the request body did not arrive within {} ms",
                limits.body_timeout.as_millis()
            )));
        }
    };
    if representation == Representation::Png {
        options.overlay_mode = OverlayMode::Inline;
    }
    // The header, read off the async workers (it walks the whole file for truncation), weighs the
    // analysis before it may hold any pixel; the pixel budget bounds the analyses in flight.
    let limits_px = DecodeLimits { max_pixels: limits.max_pixels };
    let (header, image) = tokio::task::spawn_blocking(move || (read_header(&image, &limits_px), image))
        .await
        .map_err(|e| ApiError::Internal(format!("the header read failed: {e}")))?;
    let weight = analysis_weight_px(&header?, &options);
    // Waiting for pixels is queueing too: it counts against the analysis timeout.
    let waiting_since = Instant::now();
    let Some(pixels) = state.pixel_budget().reserve(weight, timeout).await else {
        state.metrics().record_rejection(Rejection::Overloaded);
        return Err(ApiError::Overloaded { retry_after_s: state.admission().retry_after_s() });
    };
    let timeout = timeout.saturating_sub(waiting_since.elapsed());
    let job_state = state.clone();
    let job = move |cancel: &std::sync::atomic::AtomicBool| -> Result<Answer, PipelineError> {
        // The pixels are held until the job ends, whatever its outcome.
        let _pixels = pixels;
        let t = Instant::now();
        // A large JPEG is decoded at reduced scale when the analysis and overlay sizes allow.
        let limits_px = DecodeLimits { max_pixels: limits.max_pixels };
        let decoded = decode_image_scaled(&image, &limits_px, required_long_side_px(&options))?;
        drop(image);
        let decode = t.elapsed();
        let control = Control { cancel: Some(cancel), capture: StageCapture::Discard };
        let analysis = analyze_decoded(&decoded, &options, &control)?;
        let t = Instant::now();
        let png = analysis.overlay.as_ref().map(encode_png);
        let encode = t.elapsed();
        job_state.metrics().record_stages(decode, &analysis.timings, encode);
        let count = analysis.branches.len();
        let body = match representation {
            Representation::Png => png.expect("the overlay is drawn for image/png"),
            Representation::Json => {
                let report =
                    build_report(&analysis, &options, decode, decoded.orientation, png.as_deref(), started.elapsed());
                serde_json::to_vec(&report).expect("the report always serialises")
            }
        };
        Ok(Answer { body, count })
    };
    let answer = match state.run_job(permit, timeout, job).await {
        Ok(Ok(answer)) => answer,
        Ok(Err(PipelineError::Cancelled)) | Err(JobError::TimedOut) => {
            state.metrics().record_rejection(Rejection::Timeout);
            return Err(ApiError::Timeout(timeout_detail(limits.timeout)));
        }
        Ok(Err(e)) => return Err(e.into()),
        Err(JobError::Panicked(message)) => {
            return Err(ApiError::Internal(format!("the analysis panicked: {message}")));
        }
    };
    let content_type = match representation {
        Representation::Json => "application/json",
        Representation::Png => "image/png",
    };
    let mut response = ([(header::CONTENT_TYPE, content_type)], answer.body).into_response();
    if representation == Representation::Png {
        response.headers_mut().insert(BRANCH_COUNT_HEADER, HeaderValue::from(answer.count));
    }
    response.extensions_mut().insert(BranchCount(answer.count));
    Ok(response)
}

/// Reads and drops the body of a request refused before its body was read, in the background and
/// within the body limits, so the client receives the refusal: a connection closed on unread
/// bytes is reset, and the reset can destroy the answer before the client reads it.
fn discard_body(req: Request, limits: &LimitsConfig) {
    let mut body = req.into_body();
    let (timeout, max_bytes) = (limits.body_timeout, limits.max_body_bytes);
    tokio::spawn(async move {
        let drain = async {
            let mut seen = 0;
            while let Some(Ok(frame)) = std::future::poll_fn(|cx| Pin::new(&mut body).poll_frame(cx)).await {
                seen += frame.data_ref().map_or(0, Bytes::len);
                if seen > max_bytes {
                    break;
                }
            }
        };
        let _ = tokio::time::timeout(timeout, drain).await;
    });
}

/// Counts the refusals `/metrics` reports by reason.
fn count_rejection(state: &AppState, error: &ApiError) {
    if let ApiError::BodyTooLarge { .. } = error {
        state.metrics().record_rejection(Rejection::BodyTooLarge);
    }
}

fn timeout_detail(timeout: Duration) -> String {
    format!("the analysis did not finish within {} ms", timeout.as_millis())
}
