//! Decoding uploads: format sniffing, a pixel limit enforced from the header before any image buffer
//! is allocated, and JPEG/TIFF/WebP EXIF orientation applied.
//!
//! Reference: the `image` crate's `ImageDecoder::orientation` and `DynamicImage::apply_orientation`
//! (`decode()` alone ignores EXIF orientation); EXIF 2.32 §4.6.4 tag 0x0112.

use std::io::Cursor;

use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader, Limits, RgbImage};

use super::error::PipelineError;

/// The formats analysed; others are refused with [`PipelineError::UnsupportedFormat`].
pub const SUPPORTED_FORMATS: [ImageFormat; 5] =
    [ImageFormat::Jpeg, ImageFormat::Png, ImageFormat::WebP, ImageFormat::Tiff, ImageFormat::Bmp];

/// The smallest side an image may have, pixels (a Hough line needs room; the paper's 50-pixel size
/// filter alone would erase anything smaller).
pub const MIN_SIDE_PX: u32 = 16;

/// Limits applied while decoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeLimits {
    /// Most pixels (width × height) an image may declare.
    pub max_pixels: u64,
}

/// A decoded upload.
#[derive(Debug, Clone)]
pub struct DecodedImage {
    /// The photo, EXIF orientation applied.
    pub rgb: RgbImage,
    /// The EXIF orientation value that was applied (1 = none), 1–8.
    pub orientation: u8,
    /// The sniffed format.
    pub format: ImageFormat,
}

/// Decodes `bytes` to an RGB image, refusing unsupported formats, images declaring more than
/// `limits.max_pixels` pixels (before allocating them) and images smaller than [`MIN_SIDE_PX`].
pub fn decode_image(bytes: &[u8], limits: &DecodeLimits) -> Result<DecodedImage, PipelineError> {
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| PipelineError::Undecodable(e.to_string()))?;
    let format = match reader.format() {
        Some(f) if SUPPORTED_FORMATS.contains(&f) => f,
        Some(f) => {
            return Err(PipelineError::UnsupportedFormat(format!(
                "{f:?} is not supported; send JPEG, PNG, WebP, TIFF or BMP"
            )));
        }
        None => return Err(PipelineError::UnsupportedFormat(unknown_format_hint(bytes))),
    };
    let mut decoder = reader.into_decoder().map_err(|e| PipelineError::Undecodable(e.to_string()))?;
    let (width, height) = decoder.dimensions();
    let pixels = u64::from(width) * u64::from(height);
    if pixels > limits.max_pixels {
        return Err(PipelineError::TooLarge {
            width: width.into(),
            height: height.into(),
            max_pixels: limits.max_pixels,
        });
    }
    if width < MIN_SIDE_PX || height < MIN_SIDE_PX {
        return Err(PipelineError::TooSmall { width, height, min_side: MIN_SIDE_PX });
    }
    let mut decoder_limits = Limits::default();
    decoder_limits.max_image_width = Some(width);
    decoder_limits.max_image_height = Some(height);
    // 16 bytes a pixel covers 16-bit RGBA plus the RGB copy; decoders must not allocate beyond it.
    decoder_limits.max_alloc = Some(pixels.saturating_mul(16).max(1 << 20));
    decoder.set_limits(decoder_limits).map_err(|e| PipelineError::Undecodable(e.to_string()))?;
    let orientation = decoder.orientation().map_err(|e| PipelineError::Undecodable(e.to_string()))?;
    let mut image = DynamicImage::from_decoder(decoder).map_err(|e| PipelineError::Undecodable(e.to_string()))?;
    image.apply_orientation(orientation);
    Ok(DecodedImage { rgb: image.into_rgb8(), orientation: orientation.to_exif(), format })
}

fn unknown_format_hint(bytes: &[u8]) -> String {
    let head = &bytes[..bytes.len().min(64)];
    if bytes.is_empty() {
        "the body is empty".into()
    } else if head.windows(4).any(|w| w == b"ftyp") {
        "HEIC/HEIF/AVIF photos are not supported; export as JPEG (on iOS: Settings → Camera → Formats → Most Compatible)".into()
    } else if head.windows(4).any(|w| w == b"<svg" || w == b"<?xm") {
        "SVG is not supported; send a raster photo (JPEG, PNG, WebP, TIFF or BMP)".into()
    } else {
        "not a recognised image; send JPEG, PNG, WebP, TIFF or BMP".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: DecodeLimits = DecodeLimits { max_pixels: 40_000_000 };

    fn png_bytes(w: u32, h: u32) -> Vec<u8> {
        let img = RgbImage::from_pixel(w, h, image::Rgb([10, 20, 30]));
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png).unwrap();
        out
    }

    #[test]
    fn decodes_png() {
        let d = decode_image(&png_bytes(20, 30), &LIMITS).unwrap();
        assert_eq!(d.rgb.dimensions(), (20, 30));
        assert_eq!(d.orientation, 1);
    }

    #[test]
    fn refuses_too_small_too_large_and_garbage() {
        assert!(matches!(decode_image(&png_bytes(8, 30), &LIMITS), Err(PipelineError::TooSmall { .. })));
        let tight = DecodeLimits { max_pixels: 100 };
        assert!(matches!(decode_image(&png_bytes(20, 30), &tight), Err(PipelineError::TooLarge { .. })));
        assert!(matches!(decode_image(b"hello", &LIMITS), Err(PipelineError::UnsupportedFormat(_))));
        assert!(matches!(decode_image(b"", &LIMITS), Err(PipelineError::UnsupportedFormat(_))));
        let mut truncated = png_bytes(20, 30);
        truncated.truncate(60);
        assert!(matches!(decode_image(&truncated, &LIMITS), Err(PipelineError::Undecodable(_))));
    }

    /// CRC-32 (ISO-HDLC) as PNG chunks use it.
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
            }
        }
        !crc
    }

    #[test]
    fn header_bomb_is_refused_without_allocating() {
        // A valid PNG whose IHDR (with a correct CRC) declares 100000×100000 pixels.
        let mut png = png_bytes(20, 20);
        png[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        png[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        let crc = crc32(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
        let err = decode_image(&png, &LIMITS).unwrap_err();
        assert!(matches!(err, PipelineError::TooLarge { width: 100_000, height: 100_000, .. }), "{err:?}");
    }
}
