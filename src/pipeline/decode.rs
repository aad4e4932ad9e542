//! Decoding uploads: format sniffing, a pixel limit enforced from the header before any image buffer
//! is allocated, JPEG/TIFF/WebP EXIF orientation applied, and — when the caller needs less than the
//! full resolution — JPEG decoding at 1/4 scale in the DCT domain.
//!
//! References: the `image` crate's `ImageDecoder::orientation` and `DynamicImage::apply_orientation`
//! (`decode()` alone ignores EXIF orientation); EXIF 2.32 §4.6.4 tag 0x0112; scaled IDCT as in
//! libjpeg's `jidctred.c` (the `jpeg-decoder` crate's `Decoder::scale`).

use std::io::Cursor;

use image::metadata::Orientation;
use image::{DynamicImage, GrayImage, ImageDecoder, ImageFormat, ImageReader, Limits, RgbImage};

use super::error::PipelineError;
use super::{Options, OverlayMode};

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
    /// The photo, EXIF orientation applied; smaller than `width × height` when decoded at reduced
    /// scale ([`decode_image_scaled`]).
    pub rgb: RgbImage,
    /// The upload's width after EXIF orientation, pixels: the frame every coordinate refers to.
    pub width: u32,
    /// The upload's height after EXIF orientation, pixels.
    pub height: u32,
    /// The EXIF orientation value that was applied (1 = none), 1–8.
    pub orientation: u8,
    /// The sniffed format.
    pub format: ImageFormat,
}

impl DecodedImage {
    /// Whether `rgb` is a reduced-scale decode (smaller than the upload).
    pub fn is_reduced(&self) -> bool {
        self.rgb.dimensions() != (self.width, self.height)
    }
}

/// The longest side, pixels, a decoded photo needs for an analysis with `options`: the analysis
/// copy's (`max_side_px`) and, when an overlay is drawn, the overlay's; 0 when the full resolution
/// is needed (`max_side_px = 0`). Pass it to [`decode_image_scaled`].
pub fn required_long_side_px(options: &Options) -> u32 {
    match (options.max_side_px, options.overlay_mode) {
        (0, _) => 0,
        (side, OverlayMode::Inline) => side.max(options.overlay.max_side_px),
        (side, OverlayMode::None) => side,
    }
}

/// Decodes `bytes` to an RGB image, refusing unsupported formats, images declaring more than
/// `limits.max_pixels` pixels (before allocating them) and images smaller than [`MIN_SIDE_PX`].
pub fn decode_image(bytes: &[u8], limits: &DecodeLimits) -> Result<DecodedImage, PipelineError> {
    decode_image_scaled(bytes, limits, 0)
}

/// [`decode_image`], but a JPEG whose longest side is at least four times `min_long_side_px` is
/// decoded at 1/4 scale in the DCT domain (0 = always full size). The scaled inverse DCT averages
/// each 4×4 block as it decodes, so an area downscale of the result to a size ≤
/// `min_long_side_px` matches an area downscale of the full decode up to rounding (mean difference
/// 0.26 grey levels on a 12 MP photo, see docs/performance.md), for less decoding work and a
/// sixteenth of the memory. 1/2 is not used: `jpeg-decoder`'s scalar 4×4 IDCT costs more than
/// `image`'s full-size AVX2 decode (zune-jpeg), which the cheaper downscale does not repay. 1/8 is
/// not used either: with 4:2:0 chroma its colours come from 16×16 blocks (mean difference 1.2
/// grey levels when no downscale follows). The result keeps the upload's size in
/// `width`/`height`; other formats, CMYK and 16-bit JPEGs decode at full size.
pub fn decode_image_scaled(
    bytes: &[u8],
    limits: &DecodeLimits,
    min_long_side_px: u32,
) -> Result<DecodedImage, PipelineError> {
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
    if format == ImageFormat::Jpeg
        && let Some(eighths) = jpeg_scale_eighths(width, height, min_long_side_px)
        && let Some(decoded) = decode_jpeg_scaled(bytes, pixels, eighths)?
    {
        return Ok(decoded);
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
    let rgb = image.into_rgb8();
    Ok(DecodedImage { width: rgb.width(), height: rgb.height(), rgb, orientation: orientation.to_exif(), format })
}

/// The output side of a JPEG side `len` decoded at `eighths`/8 scale (libjpeg's rounding up).
fn scaled_side(len: u32, eighths: u32) -> u32 {
    (len * eighths).div_ceil(8)
}

/// The DCT scale in eighths (2, i.e. 1/4) when its longest side stays ≥ `min_long_side_px`, or
/// `None` for full size (see [`decode_image_scaled`] for why only 1/4).
fn jpeg_scale_eighths(width: u32, height: u32, min_long_side_px: u32) -> Option<u32> {
    let quarter = 2;
    (min_long_side_px > 0 && scaled_side(width.max(height), quarter) >= min_long_side_px).then_some(quarter)
}

/// Decodes a JPEG at `eighths`/8 scale with EXIF orientation applied; `None` for pixel formats
/// left to the full-size path (CMYK, 16-bit).
fn decode_jpeg_scaled(bytes: &[u8], pixels: u64, eighths: u32) -> Result<Option<DecodedImage>, PipelineError> {
    let undecodable = |e: jpeg_decoder::Error| PipelineError::Undecodable(e.to_string());
    let mut decoder = jpeg_decoder::Decoder::new(Cursor::new(bytes));
    decoder.read_info().map_err(undecodable)?;
    let info = decoder.info().ok_or_else(|| PipelineError::Undecodable("no JPEG frame header".into()))?;
    if !matches!(info.pixel_format, jpeg_decoder::PixelFormat::RGB24 | jpeg_decoder::PixelFormat::L8) {
        return Ok(None);
    }
    let (full_w, full_h) = (u32::from(info.width), u32::from(info.height));
    let request = |len: u32| u16::try_from(scaled_side(len, eighths)).unwrap_or(u16::MAX);
    let (w, h) = decoder.scale(request(full_w), request(full_h)).map_err(undecodable)?;
    // The same bound as the full-size path: the decoder must not allocate beyond 16 bytes a pixel.
    decoder.set_max_decoding_buffer_size(usize::try_from(pixels.saturating_mul(16).max(1 << 20)).unwrap_or(usize::MAX));
    let data = decoder.decode().map_err(undecodable)?;
    let (w, h) = (u32::from(w), u32::from(h));
    let image = match info.pixel_format {
        jpeg_decoder::PixelFormat::L8 => GrayImage::from_raw(w, h, data).map(DynamicImage::ImageLuma8),
        _ => RgbImage::from_raw(w, h, data).map(DynamicImage::ImageRgb8),
    };
    let mut image = image.ok_or_else(|| PipelineError::Undecodable("truncated JPEG scan".into()))?;
    let orientation = decoder.exif_data().and_then(Orientation::from_exif_chunk).unwrap_or(Orientation::NoTransforms);
    image.apply_orientation(orientation);
    let exif = orientation.to_exif();
    let (width, height) = if (5..=8).contains(&exif) { (full_h, full_w) } else { (full_w, full_h) };
    Ok(Some(DecodedImage { rgb: image.into_rgb8(), width, height, orientation: exif, format: ImageFormat::Jpeg }))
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

    #[test]
    fn header_bomb_is_refused_without_allocating() {
        // A valid PNG whose IHDR (with a correct CRC) declares 100000×100000 pixels.
        let mut png = png_bytes(20, 20);
        png[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        png[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        let crc = crc32fast::hash(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
        let err = decode_image(&png, &LIMITS).unwrap_err();
        assert!(matches!(err, PipelineError::TooLarge { width: 100_000, height: 100_000, .. }), "{err:?}");
    }
}
