//! A small reader and writer for numpy's `.npy` format (version 1.0), for the arrays `--dump` writes
//! and the reference arrays the parity tests read.
//!
//! Reference: <https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html>. Only
//! little-endian `float32` (`<f4`) and `uint32` (`<u4`) C-order arrays are supported.

use std::io::{self, Write};

/// The element types this module reads and writes.
pub trait NpyElement: Copy {
    /// The numpy `descr` string, e.g. `<f4`.
    const DESCR: &'static str;
    /// Little-endian bytes of one element.
    fn to_le(self) -> [u8; 4];
    /// One element from its little-endian bytes.
    fn from_le(bytes: [u8; 4]) -> Self;
}

impl NpyElement for f32 {
    const DESCR: &'static str = "<f4";
    fn to_le(self) -> [u8; 4] {
        self.to_le_bytes()
    }
    fn from_le(bytes: [u8; 4]) -> Self {
        f32::from_le_bytes(bytes)
    }
}

impl NpyElement for u32 {
    const DESCR: &'static str = "<u4";
    fn to_le(self) -> [u8; 4] {
        self.to_le_bytes()
    }
    fn from_le(bytes: [u8; 4]) -> Self {
        u32::from_le_bytes(bytes)
    }
}

const MAGIC: &[u8] = b"\x93NUMPY";

/// Writes a C-order array of `shape` (e.g. `[rows, cols]`) holding `data`.
///
/// # Panics
/// If `data.len()` is not the product of `shape` (a caller's broken invariant).
pub fn write_npy<T: NpyElement, W: Write>(mut out: W, shape: &[usize], data: &[T]) -> io::Result<()> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "npy shape and data disagree");
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if dims.len() == 1 { format!("({},)", dims[0]) } else { format!("({})", dims.join(", ")) };
    let mut header = format!("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", T::DESCR, shape_text);
    // Magic (6) + version (2) + header length (2) + header + '\n' is padded to a multiple of 64.
    let unpadded = MAGIC.len() + 2 + 2 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    out.write_all(MAGIC)?;
    out.write_all(&[1, 0])?;
    let header_len = u16::try_from(header.len()).map_err(|_| io::Error::other("npy header too long"))?;
    out.write_all(&header_len.to_le_bytes())?;
    out.write_all(header.as_bytes())?;
    let mut bytes = Vec::with_capacity(data.len() * 4);
    for &v in data {
        bytes.extend_from_slice(&v.to_le());
    }
    out.write_all(&bytes)
}

/// Reads a C-order array written by numpy or [`write_npy`]: its shape and its elements.
pub fn read_npy<T: NpyElement>(bytes: &[u8]) -> Result<(Vec<usize>, Vec<T>), String> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not an .npy file".into());
    }
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let header = std::str::from_utf8(bytes.get(start..start + header_len).ok_or("truncated header")?)
        .map_err(|e| e.to_string())?;
    if !header.contains(&format!("'descr': '{}'", T::DESCR)) {
        return Err(format!("expected dtype {} in header {header}", T::DESCR));
    }
    if header.contains("'fortran_order': True") {
        return Err("Fortran-order arrays are not supported".into());
    }
    let shape_text = header.split("'shape': (").nth(1).and_then(|s| s.split(')').next()).ok_or("no shape in header")?;
    let shape: Vec<usize> = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let count: usize = shape.iter().product();
    let body = &bytes[start + header_len..];
    if body.len() != count * 4 {
        return Err(format!("expected {} data bytes, found {}", count * 4, body.len()));
    }
    let data = body.chunks_exact(4).map(|c| T::from_le([c[0], c[1], c[2], c[3]])).collect();
    Ok((shape, data))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_pads_header_to_64_bytes() {
        let data: Vec<f32> = (0..6).map(|v| v as f32 * 0.5).collect();
        let mut bytes = Vec::new();
        write_npy(&mut bytes, &[2, 3], &data).unwrap();
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let (shape, back) = read_npy::<f32>(&bytes).unwrap();
        assert_eq!(shape, vec![2, 3]);
        assert_eq!(back, data);
        assert!(read_npy::<u32>(&bytes).is_err(), "dtype is checked");
    }

    #[test]
    fn rejects_garbage() {
        assert!(read_npy::<f32>(b"hello world").is_err());
    }
}
