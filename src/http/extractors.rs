//! Reading `POST /v1/analyze` requests: content negotiation, the multipart or raw image body
//! (bounded in bytes and in parts), the query string — every failure a problem, never a 500.

use axum::body::Bytes;
use axum::extract::{FromRequest, Multipart, Query, Request};
use axum::http::{HeaderMap, header};
use serde_json::Value;

use super::dto::{AnalyzeRequest, RawParams, Representation};
use super::error::ApiError;
use crate::pipeline::Options;

/// Most parts a multipart upload may have: `image`, `params` and some slack for the fields clients
/// add of their own (skipped); more is a 400.
pub const MAX_PARTS: usize = 8;

/// What an analysis request's headers and query string say, checked before its body is read.
#[derive(Debug, Clone)]
pub struct AnalyzeHead {
    /// The answer's form, from `Accept`.
    pub representation: Representation,
    /// `key=value` pairs of the query string, in order (validated with the body's `params`).
    pub query: Vec<(String, String)>,
    /// How the body carries the image.
    pub body: BodyKind,
}

/// How the body of `POST /v1/analyze` carries the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyKind {
    /// `multipart/form-data`: an `image` part and an optional `params` part.
    Multipart,
    /// The image itself, with an `image/*` content type.
    Raw,
}

/// Checks what can be checked without reading the body: `Accept` (406), a declared
/// `Content-Length` over `max_body_bytes` (413), the query string's syntax (400) and the
/// content type (415).
pub fn read_analyze_head(req: &Request, max_body_bytes: usize) -> Result<AnalyzeHead, ApiError> {
    let representation = negotiate(req.headers())?;
    if content_length(req.headers()).is_some_and(|n| n > max_body_bytes as u64) {
        return Err(ApiError::BodyTooLarge { limit: max_body_bytes });
    }
    let query = match req.uri().query() {
        None => Vec::new(),
        Some(_) => {
            let Query(pairs) = Query::<Vec<(String, String)>>::try_from_uri(req.uri())
                .map_err(|e| ApiError::InvalidRequest(format!("the query string is malformed: {}", e.body_text())))?;
            pairs
        }
    };
    let body = match media_type(req.headers()).as_deref() {
        Some("multipart/form-data") => BodyKind::Multipart,
        Some(m) if m.starts_with("image/") => BodyKind::Raw,
        Some(other) => {
            return Err(ApiError::UnsupportedMediaType(format!(
                "`Content-Type: {other}` is not accepted; send multipart/form-data with an `image` part, or the image itself with an image/* type"
            )));
        }
        None => {
            return Err(ApiError::UnsupportedMediaType(
                "no Content-Type; send multipart/form-data with an `image` part, or the image itself with an image/* type"
                    .into(),
            ));
        }
    };
    Ok(AnalyzeHead { representation, query, body })
}

/// Reads the body `head` describes (at most `max_body_bytes`, also enforced while streaming by
/// axum's `DefaultBodyLimit`) and validates every parameter, query and `params` part together.
pub async fn read_analyze_body(
    req: Request,
    head: AnalyzeHead,
    max_body_bytes: usize,
) -> Result<AnalyzeRequest, ApiError> {
    let (image, json) = match head.body {
        BodyKind::Multipart => read_multipart(req, max_body_bytes).await?,
        BodyKind::Raw => (read_raw(req, max_body_bytes).await?, None),
    };
    let options = Options::try_from(&RawParams { query: head.query, json })?;
    Ok(AnalyzeRequest { image, options, representation: head.representation })
}

/// The media type of `Content-Type`, lower case, without parameters.
fn media_type(headers: &HeaderMap) -> Option<String> {
    let value = headers.get(header::CONTENT_TYPE)?.to_str().ok()?;
    let essence = value.split(';').next().unwrap_or_default().trim().to_ascii_lowercase();
    (!essence.is_empty()).then_some(essence)
}

fn content_length(headers: &HeaderMap) -> Option<u64> {
    headers.get(header::CONTENT_LENGTH)?.to_str().ok()?.trim().parse().ok()
}

/// Picks the answer's form from `Accept`: the JSON unless `image/png` is preferred (by quality,
/// then order); `*/*` or no header means JSON.
pub fn negotiate(headers: &HeaderMap) -> Result<Representation, ApiError> {
    let accept: Vec<&str> = headers.get_all(header::ACCEPT).iter().filter_map(|v| v.to_str().ok()).collect();
    if accept.is_empty() {
        return Ok(Representation::Json);
    }
    let (mut json, mut png) = (None::<(u8, f32)>, None::<(u8, f32)>);
    for range in accept.iter().flat_map(|v| v.split(',')) {
        let mut parts = range.split(';');
        let media = parts.next().unwrap_or_default().trim().to_ascii_lowercase();
        let q = parts
            .filter_map(|p| p.trim().strip_prefix("q=").and_then(|q| q.trim().parse::<f32>().ok()))
            .next()
            .unwrap_or(1.0);
        // Specificity: an exact type beats `type/*`, which beats `*/*`.
        let (for_json, for_png) = match media.as_str() {
            "application/json" | "application/problem+json" => (Some(2), None),
            "image/png" => (None, Some(2)),
            "application/*" => (Some(1), None),
            "image/*" => (None, Some(1)),
            "*/*" => (Some(0), Some(0)),
            _ => (None, None),
        };
        for (slot, specificity) in [(&mut json, for_json), (&mut png, for_png)] {
            if let Some(s) = specificity
                && slot.is_none_or(|(old, _)| s > old)
            {
                *slot = Some((s, q));
            }
        }
    }
    let q_json = json.map_or(0.0, |(_, q)| q);
    let q_png = png.map_or(0.0, |(_, q)| q);
    if q_json <= 0.0 && q_png <= 0.0 {
        return Err(ApiError::NotAcceptable(
            "this endpoint answers application/json (the analysis) or image/png (the overlay)".into(),
        ));
    }
    Ok(if q_png > q_json { Representation::Png } else { Representation::Json })
}

async fn read_raw(req: Request, max_body_bytes: usize) -> Result<Bytes, ApiError> {
    Bytes::from_request(req, &()).await.map_err(|e| match e.status().as_u16() {
        413 => ApiError::BodyTooLarge { limit: max_body_bytes },
        _ => ApiError::InvalidRequest(format!("the body could not be read: {}", e.body_text())),
    })
}

async fn read_multipart(req: Request, max_body_bytes: usize) -> Result<(Bytes, Option<Value>), ApiError> {
    let multipart_error = |e: axum::extract::multipart::MultipartError| match e.status().as_u16() {
        413 => ApiError::BodyTooLarge { limit: max_body_bytes },
        _ => ApiError::InvalidRequest(format!("the multipart body is malformed: {}", e.body_text())),
    };
    let mut multipart = Multipart::from_request(req, &())
        .await
        .map_err(|e| ApiError::InvalidRequest(format!("the multipart body is malformed: {}", e.body_text())))?;
    let (mut image, mut params) = (None, None);
    // The names of the parts, as sent, for the error that there is no `image` among them.
    let mut names: Vec<String> = Vec::new();
    while let Some(field) = multipart.next_field().await.map_err(multipart_error)? {
        if names.len() == MAX_PARTS {
            return Err(ApiError::InvalidRequest(format!("more than {MAX_PARTS} multipart parts")));
        }
        let name = field.name().unwrap_or_default().to_string();
        names.push(name.clone());
        match name.as_str() {
            "image" if image.is_some() => return Err(ApiError::InvalidRequest("more than one `image` part".into())),
            "params" if params.is_some() => return Err(ApiError::InvalidRequest("more than one `params` part".into())),
            "image" => image = Some(field.bytes().await.map_err(multipart_error)?),
            "params" => {
                let bytes = field.bytes().await.map_err(multipart_error)?;
                let value: Value = serde_json::from_slice(&bytes).map_err(|e| {
                    ApiError::InvalidParameter(format!(
                        "the `params` part is not JSON ({e}): allowed a JSON object of parameters"
                    ))
                })?;
                params = Some(value);
            }
            // Other parts (a form's submit button, a client's metadata) are skipped unread.
            _ => {}
        }
    }
    let image = image.ok_or_else(|| ApiError::InvalidRequest(missing_image_detail(&names)))?;
    Ok((image, params))
}

/// The detail of a multipart body without an `image` part: the parts it had, by name.
fn missing_image_detail(names: &[String]) -> String {
    let sent = if names.is_empty() {
        "it has no parts".to_string()
    } else {
        let listed: Vec<String> = names
            .iter()
            .map(|n| match n.chars().count() {
                0 => "one without a name".to_string(),
                // A name is the client's text: escaped, and cut to a readable length.
                1..=64 => format!("`{}`", n.escape_debug()),
                _ => format!("`{}…`", n.chars().take(64).collect::<String>().escape_debug()),
            })
            .collect();
        format!("it has {} part{}: {}", names.len(), if names.len() == 1 { "" } else { "s" }, listed.join(", "))
    };
    format!("the multipart body has no `image` part ({sent}); send the photo in a part named `image`")
}

#[cfg(test)]
mod tests {
    use axum::http::HeaderValue;

    use super::*;

    fn accept(v: &str) -> Result<Representation, ApiError> {
        let mut h = HeaderMap::new();
        h.insert(header::ACCEPT, HeaderValue::from_str(v).unwrap());
        negotiate(&h)
    }

    #[test]
    fn missing_image_names_the_parts_sent() {
        let names = |v: &[&str]| missing_image_detail(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        assert!(names(&["file"]).contains("1 part: `file`"), "{}", names(&["file"]));
        assert!(names(&["file", "params", ""]).contains("3 parts: `file`, `params`, one without a name"));
        assert!(names(&[]).contains("no parts"));
    }

    #[test]
    fn negotiation() {
        assert_eq!(negotiate(&HeaderMap::new()).unwrap(), Representation::Json);
        assert_eq!(accept("application/json").unwrap(), Representation::Json);
        assert_eq!(accept("image/png").unwrap(), Representation::Png);
        assert_eq!(accept("image/*").unwrap(), Representation::Png);
        assert_eq!(accept("*/*").unwrap(), Representation::Json);
        assert_eq!(accept("text/html,application/xhtml+xml,*/*;q=0.8").unwrap(), Representation::Json);
        assert_eq!(accept("application/json;q=0.5, image/png").unwrap(), Representation::Png);
        assert_eq!(accept("image/png;q=0.5, application/json").unwrap(), Representation::Json);
        assert_eq!(accept("image/png, */*;q=0.1").unwrap(), Representation::Png);
        assert!(matches!(accept("text/html"), Err(ApiError::NotAcceptable(_))));
        assert!(matches!(accept("application/json;q=0"), Err(ApiError::NotAcceptable(_))));
    }
}
