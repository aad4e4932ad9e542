//! Decoding uploads: format sniffing, a pixel limit enforced from the header before any image buffer
//! is allocated, JPEG/TIFF/WebP EXIF orientation applied, and — when the caller needs less than the
//! full resolution — JPEG decoding at 1/2 or 1/4 scale in the DCT domain (module `jpeg_scaled`).
//!
//! References: the `image` crate's `ImageDecoder::orientation` and `DynamicImage::apply_orientation`
//! (`decode()` alone ignores EXIF orientation); EXIF 2.32 §4.6.4 tag 0x0112; ITU-T T.81 for the
//! scaled decode; for a progressive JPEG at 1/4, libjpeg's `jidctred.c` (the `jpeg-decoder`
//! crate's `Decoder::scale`).

use std::io::Cursor;

use image::metadata::Orientation;
use image::{DynamicImage, GrayImage, ImageDecoder, ImageFormat, ImageReader, Limits, RgbImage};

use super::error::PipelineError;
use super::{Options, OverlayMode, resize};

mod jpeg_scaled;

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

/// [`decode_image`], but a JPEG is decoded at reduced scale when its longest side stays at least
/// `min_long_side_px` (0 = always full size), so that an area downscale of the result to a size ≤
/// `min_long_side_px` matches an area downscale of the full decode up to rounding, for less work
/// and memory:
///
/// - 1/4 when the longest side is at least four times `min_long_side_px`, a sixteenth of the pixels;
/// - 1/2 when it is at least twice (a 12 MP photo for the 1600-px overlay), a quarter.
///
/// A baseline JPEG is decoded in the DCT domain (module `jpeg_scaled`): each block's 2×2 (4×4) means
/// straight from its coefficients, the full-size image never made; a progressive one at 1/4 by
/// `jpeg-decoder`'s scaled IDCT, and otherwise (progressive at 1/2, CMYK, 12-bit …) the full-size
/// decode (`image`'s zune-jpeg) is halved by 2×2 means ([`resize::halve_area`]), the reference the
/// DCT-domain decode is tested against. EXIF orientation is applied after the reduction (turning
/// a quarter or a sixteenth of the pixels). A further area downscale differs from the full
/// decode's where an output window splits a block, and where the DCT-domain decode repeats
/// subsampled chroma that the full decode interpolates (a few tenths of a grey level on average;
/// docs/performance.md).
///
/// 1/8 is not used: with 4:2:0 chroma its colours come from 16×16 blocks (mean difference 1.2 grey
/// levels when no downscale follows). The result keeps the upload's size in `width`/`height`;
/// other formats decode at full size.
pub fn decode_image_scaled(
    bytes: &[u8],
    limits: &DecodeLimits,
    min_long_side_px: u32,
) -> Result<DecodedImage, PipelineError> {
    let (reader, format) = open_whole(bytes)?;
    let mut decoder = reader.into_decoder().map_err(decode_error)?;
    let (width, height) = decoder.dimensions();
    check_size(width, height, limits)?;
    let pixels = u64::from(width) * u64::from(height);
    let eighths = (format == ImageFormat::Jpeg).then(|| jpeg_scale_eighths(width, height, min_long_side_px)).flatten();
    if let Some(eighths) = eighths {
        match jpeg_scaled::decode(bytes, width, height, eighths) {
            Ok(Some(rgb)) => {
                let orientation = decoder.orientation().map_err(decode_error)?;
                return Ok(oriented(rgb, (width, height), orientation));
            }
            Ok(None) => {}
            Err(jpeg_scaled::Corrupt(why)) => return Err(PipelineError::Undecodable(format!("corrupt JPEG: {why}"))),
        }
        if eighths == QUARTER
            && let Some(decoded) = decode_jpeg_scaled(bytes, pixels, QUARTER)?
        {
            return Ok(decoded);
        }
    }
    let mut decoder_limits = Limits::default();
    decoder_limits.max_image_width = Some(width);
    decoder_limits.max_image_height = Some(height);
    // 16 bytes a pixel covers 16-bit RGBA plus the RGB copy; decoders must not allocate beyond it.
    decoder_limits.max_alloc = Some(pixels.saturating_mul(16).max(1 << 20));
    decoder.set_limits(decoder_limits).map_err(decode_error)?;
    let orientation = decoder.orientation().map_err(decode_error)?;
    let mut image = DynamicImage::from_decoder(decoder).map_err(decode_error)?;
    let exif = orientation.to_exif();
    if eighths.is_some() {
        // A JPEG the DCT-domain decoder leaves (progressive, CMYK, …) at 1/2, or at 1/4 where
        // `jpeg-decoder` left it too: the 2×2 means of the full decode, then the orientation.
        return Ok(oriented(resize::halve_area(&image.into_rgb8()), (width, height), orientation));
    }
    image.apply_orientation(orientation);
    let rgb = image.into_rgb8();
    Ok(DecodedImage { width: rgb.width(), height: rgb.height(), rgb, orientation: exif, format })
}

/// A reduced-scale decode of a JPEG of `full` size (as stored) with `orientation` applied.
fn oriented(rgb: RgbImage, full: (u32, u32), orientation: Orientation) -> DecodedImage {
    let mut image = DynamicImage::ImageRgb8(rgb);
    image.apply_orientation(orientation);
    let exif = orientation.to_exif();
    let (width, height) = if (5..=8).contains(&exif) { (full.1, full.0) } else { full };
    DecodedImage { rgb: image.into_rgb8(), width, height, orientation: exif, format: ImageFormat::Jpeg }
}

/// What an upload's header says, read without decoding a pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageHeader {
    /// The sniffed format.
    pub format: ImageFormat,
    /// Width as stored (before EXIF orientation), pixels.
    pub width: u32,
    /// Height as stored, pixels.
    pub height: u32,
    /// Whether the samples are 16-bit (the decoder's buffer is twice the size of an 8-bit one's).
    pub sixteen_bit: bool,
}

impl ImageHeader {
    /// Width × height.
    pub fn pixels(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }
}

/// Reads the format and size of `bytes` from the header, with the checks [`decode_image`] makes
/// before it allocates (format, truncation, the pixel limit, the smallest side), so that a caller
/// can weigh the decode before running it.
pub fn read_header(bytes: &[u8], limits: &DecodeLimits) -> Result<ImageHeader, PipelineError> {
    let (reader, format) = open_whole(bytes)?;
    let decoder = reader.into_decoder().map_err(decode_error)?;
    let (width, height) = decoder.dimensions();
    check_size(width, height, limits)?;
    let sixteen_bit = decoder.color_type().bytes_per_pixel() > decoder.color_type().channel_count();
    Ok(ImageHeader { format, width, height, sixteen_bit })
}

/// A reader of an upload held in memory.
type Reader<'a> = ImageReader<Cursor<&'a [u8]>>;

/// A reader of `bytes` and their format, when it is a supported one and the bytes are whole.
fn open_whole(bytes: &[u8]) -> Result<(Reader<'_>, ImageFormat), PipelineError> {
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
    check_complete(bytes, format)?;
    Ok((reader, format))
}

/// The pixel limit and the smallest side.
fn check_size(width: u32, height: u32, limits: &DecodeLimits) -> Result<(), PipelineError> {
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
    Ok(())
}

/// The output side of a JPEG side `len` decoded at `eighths`/8 scale (libjpeg's rounding up).
fn scaled_side(len: u32, eighths: u32) -> u32 {
    (len * eighths).div_ceil(8)
}

/// 1/4 scale, in eighths.
const QUARTER: u32 = 2;
/// 1/2 scale, in eighths.
const HALF: u32 = 4;

/// The smallest scale in eighths ([`QUARTER`] or [`HALF`]) whose longest side stays ≥
/// `min_long_side_px`, or `None` for full size (see [`decode_image_scaled`] for why these two).
fn jpeg_scale_eighths(width: u32, height: u32, min_long_side_px: u32) -> Option<u32> {
    let long = width.max(height);
    [QUARTER, HALF].into_iter().find(|&eighths| min_long_side_px > 0 && scaled_side(long, eighths) >= min_long_side_px)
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
    let image = image.ok_or_else(|| PipelineError::Undecodable("truncated JPEG scan".into()))?;
    let orientation = decoder.exif_data().and_then(Orientation::from_exif_chunk).unwrap_or(Orientation::NoTransforms);
    Ok(Some(oriented(image.into_rgb8(), (full_w, full_h), orientation)))
}

/// A decoder's error as the caller's: a read past the end of the bytes is [`PipelineError::Truncated`]
/// (a second line of defence behind [`check_complete`]), anything else undecodable.
fn decode_error(e: image::ImageError) -> PipelineError {
    match e {
        image::ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            PipelineError::Truncated(format!("the data ends early ({io}); the upload was cut off, send the whole file"))
        }
        e => PipelineError::Undecodable(e.to_string()),
    }
}

/// Refuses an upload whose bytes end before the structure its header announces does: the check runs
/// on the container, before any decoder, because the decoders do not all fail on a short read —
/// `image`'s JPEG decoder fills the missing rows of a baseline JPEG with grey and decodes a cut
/// progressive JPEG to a blur of the scans that arrived, both without an error (DESIGN.md §2).
///
/// - JPEG: the markers are walked (segments by their lengths, entropy-coded data to the next
///   marker) up to the end-of-image marker EOI (ITU-T T.81 §B.2.1); none before the bytes end is
///   truncation. Bytes after EOI (camera trailers) are allowed.
/// - PNG: the chunks are walked by their lengths up to `IEND` (PNG spec §5.6, the last chunk).
/// - WebP: the file is at least as long as its RIFF header's size says (RIFF: 8 + size bytes).
/// - BMP: the pixel array (offset + rows padded to 4 bytes, or the declared size of an RLE array)
///   fits in the bytes.
/// - TIFF: the first IFD and every strip or tile it points to (offsets + byte counts) fit.
fn check_complete(bytes: &[u8], format: ImageFormat) -> Result<(), PipelineError> {
    let missing = match format {
        ImageFormat::Jpeg => jpeg_missing(bytes),
        ImageFormat::Png => png_missing(bytes),
        ImageFormat::WebP => webp_missing(bytes),
        ImageFormat::Bmp => bmp_missing(bytes),
        ImageFormat::Tiff => tiff_missing(bytes),
        _ => None,
    };
    match missing {
        None => Ok(()),
        Some(what) => Err(PipelineError::Truncated(format!(
            "the {format:?} data ends after {} bytes, before {what}; the upload was cut off, send the whole file",
            bytes.len()
        ))),
    }
}

fn u16_be(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_be_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

fn u32_be(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_be_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

fn u16_le(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

fn u32_le(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// What a JPEG lacks (`None` when its EOI marker is reached).
fn jpeg_missing(b: &[u8]) -> Option<&'static str> {
    const EOI: &str = "its end-of-image marker";
    let mut pos = 2; // after SOI
    loop {
        // Fill bytes (0xFF runs) and stray bytes between segments are skipped, as decoders do.
        let Some(ff) = b.get(pos..).and_then(|rest| rest.iter().position(|&x| x == 0xFF)) else { return Some(EOI) };
        pos += ff;
        while b.get(pos + 1) == Some(&0xFF) {
            pos += 1;
        }
        let Some(&marker) = b.get(pos + 1) else { return Some(EOI) };
        pos += 2;
        match marker {
            0xD9 => return None,
            // Markers without a length: RSTn, TEM, and a stuffed 0x00 met outside a scan.
            0xD0..=0xD7 | 0x01 | 0x00 => continue,
            _ => {}
        }
        let Some(len) = u16_be(b, pos) else { return Some("the end of a marker segment") };
        pos += usize::from(len);
        if pos > b.len() {
            return Some("the end of a marker segment");
        }
        if marker == 0xDA {
            // The entropy-coded scan runs to the next marker other than a stuffed 0xFF00 or RSTn.
            loop {
                let Some(ff) = b[pos..].iter().position(|&x| x == 0xFF) else { return Some("the end of a scan") };
                pos += ff;
                match b.get(pos + 1) {
                    None => return Some("the end of a scan"),
                    Some(0x00 | 0xD0..=0xD7 | 0xFF) => pos += 1,
                    Some(_) => break,
                }
            }
        }
    }
}

/// What a PNG lacks (`None` when its `IEND` chunk is whole).
fn png_missing(b: &[u8]) -> Option<&'static str> {
    let mut pos = 8; // after the signature
    loop {
        let (Some(len), Some(kind)) = (u32_be(b, pos), b.get(pos + 4..pos + 8)) else { return Some("its IEND chunk") };
        // Length, type, data, CRC.
        let end = pos as u64 + 12 + u64::from(len);
        if end > b.len() as u64 {
            return Some(if kind == b"IEND" { "the end of its IEND chunk" } else { "the end of a chunk" });
        }
        if kind == b"IEND" {
            return None;
        }
        pos = end as usize;
    }
}

/// What a WebP lacks (`None` when the RIFF container is whole).
fn webp_missing(b: &[u8]) -> Option<&'static str> {
    const RIFF: &str = "the end of its RIFF container";
    let Some(size) = u32_le(b, 4) else { return Some(RIFF) };
    ((b.len() as u64) < 8 + u64::from(size)).then_some(RIFF)
}

/// What a BMP lacks (`None` when its pixel array fits).
fn bmp_missing(b: &[u8]) -> Option<&'static str> {
    const PIXELS: &str = "the end of its pixel array";
    let (Some(offset), Some(header_len)) = (u32_le(b, 10), u32_le(b, 14)) else { return Some(PIXELS) };
    let (width, height, bits, compression, declared) = if header_len == 12 {
        // BITMAPCOREHEADER: 16-bit sides, no compression.
        let (Some(w), Some(h), Some(bits)) = (u16_le(b, 18), u16_le(b, 20), u16_le(b, 24)) else { return Some(PIXELS) };
        (u64::from(w), u64::from(h), u64::from(bits), 0, 0)
    } else {
        let (Some(w), Some(h), Some(bits), Some(c), Some(size)) =
            (u32_le(b, 18), u32_le(b, 22), u16_le(b, 28), u32_le(b, 30), u32_le(b, 34))
        else {
            return Some(PIXELS);
        };
        // Signed sides: a negative height is a top-down bitmap.
        let side = |v: u32| u64::from((v as i32).unsigned_abs());
        (side(w), side(h), u64::from(bits), c, u64::from(size))
    };
    let array = match compression {
        // BI_RGB, BI_BITFIELDS, BI_ALPHABITFIELDS: rows of `bits × width` padded to 4 bytes.
        // Saturating: the header's sides and depth are the upload's, up to 2³¹ × 2³¹ × 65535 bits.
        0 | 3 | 6 => bits.saturating_mul(width).div_ceil(32).saturating_mul(4).saturating_mul(height),
        // RLE and the rest: the size the header declares (0 when it declares none).
        _ => declared,
    };
    ((b.len() as u64) < u64::from(offset).saturating_add(array)).then_some(PIXELS)
}

/// What a TIFF lacks (`None` when its first IFD and the strips or tiles it lists fit). BigTIFF
/// (version 43) is left to the decoder.
fn tiff_missing(b: &[u8]) -> Option<&'static str> {
    const IFD: &str = "the end of its first IFD";
    const DATA: &str = "the end of its image data";
    let little = b.starts_with(b"II");
    let u16_at = |at: usize| if little { u16_le(b, at) } else { u16_be(b, at) };
    let u32_at = |at: usize| if little { u32_le(b, at) } else { u32_be(b, at) };
    if u16_at(2) != Some(42) {
        return None;
    }
    let Some(ifd) = u32_at(4).and_then(|o| usize::try_from(o).ok()) else { return Some(IFD) };
    let Some(entries) = u16_at(ifd).map(usize::from) else { return Some(IFD) };
    if ifd + 2 + 12 * entries > b.len() {
        return Some(IFD);
    }
    // The i-th value of an entry of SHORTs or LONGs (inline when they fit in its 4 value bytes).
    let value = |entry: usize, i: u64| -> Option<u64> {
        let (kind, count) = (u16_at(entry + 2)?, u64::from(u32_at(entry + 4)?));
        let size = match kind {
            3 => 2,
            4 => 4,
            _ => return None,
        };
        let base = if count * size <= 4 { entry as u64 + 8 } else { u64::from(u32_at(entry + 8)?) };
        let at = usize::try_from(base + i * size).ok()?;
        if size == 2 { u16_at(at).map(u64::from) } else { u32_at(at).map(u64::from) }
    };
    let entry_of = |tag: u16| (0..entries).map(|k| ifd + 2 + 12 * k).find(|&e| u16_at(e) == Some(tag));
    // StripOffsets/StripByteCounts, TileOffsets/TileByteCounts (TIFF 6.0 §3, §15).
    for (offsets_tag, counts_tag) in [(273, 279), (324, 325)] {
        let (Some(offsets), Some(counts)) = (entry_of(offsets_tag), entry_of(counts_tag)) else { continue };
        let n = u32_at(offsets + 4).map_or(0, u64::from);
        for i in 0..n {
            let (Some(offset), Some(count)) = (value(offsets, i), value(counts, i)) else { return Some(DATA) };
            if offset + count > b.len() as u64 {
                return Some(DATA);
            }
        }
    }
    None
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
        assert!(matches!(decode_image(&truncated, &LIMITS), Err(PipelineError::Truncated(_))));
    }

    /// A 64×48 photo-like image (gradients and a bar) in `format`.
    fn encoded(format: ImageFormat) -> Vec<u8> {
        let img = RgbImage::from_fn(64, 48, |x, y| {
            let bar = if (30..34).contains(&x) { 60 } else { 0 };
            image::Rgb([(x * 4) as u8, (y * 5) as u8, 200 - bar])
        });
        let mut out = Vec::new();
        match format {
            ImageFormat::WebP => {
                img.write_with_encoder(image::codecs::webp::WebPEncoder::new_lossless(&mut out)).unwrap()
            }
            _ => img.write_to(&mut Cursor::new(&mut out), format).unwrap(),
        }
        out
    }

    /// Where each format's header ends: the first byte after what tells the decoder the size.
    fn header_end(format: ImageFormat, bytes: &[u8]) -> usize {
        match format {
            // After the frame header (SOFn): dimensions known, no scan yet.
            ImageFormat::Jpeg => {
                let sof = bytes.windows(2).position(|w| w[0] == 0xFF && matches!(w[1], 0xC0 | 0xC2)).unwrap();
                sof + 2 + usize::from(u16::from_be_bytes([bytes[sof + 2], bytes[sof + 3]]))
            }
            ImageFormat::Png => 33,  // signature + IHDR
            ImageFormat::WebP => 30, // RIFF + the VP8L/VP8 chunk header and its size fields
            ImageFormat::Bmp => 54,  // file header + BITMAPINFOHEADER
            ImageFormat::Tiff => 8,  // byte order, version, first IFD offset
            _ => unreachable!(),
        }
    }

    /// Cut points from just after the header to one byte short of the end.
    fn cut_points(format: ImageFormat, bytes: &[u8]) -> Vec<usize> {
        let n = bytes.len();
        vec![header_end(format, bytes), n / 10, n * 3 / 10, n / 2, n * 9 / 10, n - 2, n - 1]
    }

    #[test]
    fn truncated_images_are_refused_in_every_format() {
        let progressive = include_bytes!("../../tests/fixtures/original_image.jpg").to_vec();
        let baseline = include_bytes!("../../tests/fixtures/original_img.jpg").to_vec();
        let mut cases: Vec<(&str, ImageFormat, Vec<u8>)> =
            vec![("progressive JPEG", ImageFormat::Jpeg, progressive), ("baseline JPEG", ImageFormat::Jpeg, baseline)];
        for format in [ImageFormat::Jpeg, ImageFormat::Png, ImageFormat::WebP, ImageFormat::Tiff, ImageFormat::Bmp] {
            cases.push(("encoded", format, encoded(format)));
        }
        for (what, format, bytes) in cases {
            let whole = decode_image(&bytes, &LIMITS);
            assert!(whole.is_ok(), "{what} {format:?} whole: {whole:?}");
            for cut in cut_points(format, &bytes) {
                let result = decode_image(&bytes[..cut], &LIMITS);
                assert!(
                    matches!(result, Err(PipelineError::Truncated(_))),
                    "{what} {format:?} cut at {cut} of {}: {result:?}",
                    bytes.len()
                );
                // The reduced-scale JPEG paths check the same: 1/4 (in the DCT domain) and 1/2.
                let long = whole.as_ref().map_or(0, |d| d.width.max(d.height));
                for side in [16, long / 2] {
                    let scaled = decode_image_scaled(&bytes[..cut], &LIMITS, side);
                    assert!(
                        matches!(scaled, Err(PipelineError::Truncated(_))),
                        "{what} {format:?} scaled for {side}, cut at {cut}"
                    );
                }
            }
        }
    }

    #[test]
    fn jpegs_decode_at_the_smallest_scale_that_covers_the_request() {
        let jpeg = encoded(ImageFormat::Jpeg);
        let full = decode_image(&jpeg, &LIMITS).unwrap();
        for (side, size) in [(0, (64, 48)), (33, (64, 48)), (32, (32, 24)), (17, (32, 24)), (16, (16, 12))] {
            let d = decode_image_scaled(&jpeg, &LIMITS, side).unwrap();
            assert_eq!((d.rgb.dimensions(), d.width, d.height), (size, 64, 48), "for {side}");
        }
        // 1/2 is the full decode's 2×2 means, up to rounding (the DCT-domain decode's own test
        // checks every sampling; this image is 4:4:4).
        let half = decode_image_scaled(&jpeg, &LIMITS, 32).unwrap();
        let reference = resize::halve_area(&full.rgb);
        let largest = half.rgb.as_raw().iter().zip(reference.as_raw()).map(|(a, b)| a.abs_diff(*b)).max();
        assert!(largest <= Some(4), "largest difference {largest:?}");
        // Odd sides round up, as a DCT-scaled decode's do.
        let odd = RgbImage::from_fn(65, 49, |x, y| image::Rgb([(x * 3) as u8, (y * 5) as u8, 90]));
        let mut bytes = Vec::new();
        odd.write_to(&mut Cursor::new(&mut bytes), ImageFormat::Jpeg).unwrap();
        let d = decode_image_scaled(&bytes, &LIMITS, 33).unwrap();
        assert_eq!((d.rgb.dimensions(), d.width, d.height), ((33, 25), 65, 49));
    }

    #[test]
    fn a_bmp_header_declaring_huge_sides_is_truncated_not_an_overflow() {
        // Found by the fuzzer: 2³¹-px sides at 65535 bits a pixel overflowed the pixel array's size.
        let mut bmp = vec![0u8; 64];
        bmp[..2].copy_from_slice(b"BM");
        bmp[10..14].copy_from_slice(&54u32.to_le_bytes());
        bmp[14..18].copy_from_slice(&40u32.to_le_bytes());
        bmp[18..22].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
        bmp[22..26].copy_from_slice(&0x8000_0001u32.to_le_bytes());
        bmp[28..30].copy_from_slice(&u16::MAX.to_le_bytes());
        assert_eq!(bmp_missing(&bmp), Some("the end of its pixel array"));
        assert!(decode_image(&bmp, &LIMITS).is_err());
        // The fuzzer's input itself, kept as a seed.
        let found = include_bytes!("../../fuzz/seeds/decode_analyze/bmp_huge_sides_overflow.bmp");
        assert!(decode_image(found, &LIMITS).is_err());
    }

    #[test]
    fn bytes_after_the_jpeg_end_are_allowed() {
        // Cameras append trailers (previews, maker data) after EOI.
        let mut jpeg = encoded(ImageFormat::Jpeg);
        jpeg.extend_from_slice(b"\xFF\xD8 trailer bytes of a camera");
        assert!(decode_image(&jpeg, &LIMITS).is_ok());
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
