//! Errors the numeric core reports for anything a caller can cause.

use thiserror::Error;

/// Why an analysis could not run. Every variant is the caller's input, never a broken invariant.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PipelineError {
    /// A parameter is outside its allowed range or has the wrong form.
    #[error("invalid parameter `{name}` = {value}: allowed {allowed}")]
    InvalidParameter {
        /// The parameter key, as in the API (`sigmas`, `beta`, …).
        name: String,
        /// The offending value as the caller wrote it.
        value: String,
        /// The allowed range or set, in words.
        allowed: String,
    },
    /// The bytes are not an image in a supported format.
    #[error("unsupported image format: {0}")]
    UnsupportedFormat(String),
    /// The bytes claim a supported format but do not decode.
    #[error("the image could not be decoded: {0}")]
    Undecodable(String),
    /// The bytes end before the image does (an upload cut off on its way): never analysed, since
    /// decoders fill the missing rows with grey or a blur of what arrived.
    #[error("the image is truncated: {0}")]
    Truncated(String),
    /// The image has more pixels than allowed (checked from the header, before allocation).
    #[error("the image is too large: {width}×{height} pixels exceeds the limit of {max_pixels} pixels")]
    TooLarge {
        /// Declared width in pixels.
        width: u64,
        /// Declared height in pixels.
        height: u64,
        /// The limit, in pixels.
        max_pixels: u64,
    },
    /// The image is too small to analyse.
    #[error("the image is too small: {width}×{height} pixels, at least {min_side}×{min_side} needed")]
    TooSmall {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// The smallest side accepted, in pixels.
        min_side: u32,
    },
    /// The caller asked the analysis to stop (a timeout or a client that went away).
    #[error("the analysis was cancelled")]
    Cancelled,
}

impl PipelineError {
    /// Shorthand for [`PipelineError::InvalidParameter`].
    pub fn invalid(name: &str, value: impl ToString, allowed: &str) -> Self {
        PipelineError::InvalidParameter {
            name: name.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
}
