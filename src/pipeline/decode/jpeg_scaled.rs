//! A baseline JPEG decoded at 1/2 or 1/4 scale in the DCT domain: each 8×8 block's 2×2 (4×4) means
//! computed straight from its coefficients, so that the result is the full decode's block means up
//! to rounding, for a quarter (a sixteenth) of the inverse-DCT, colour conversion and memory.
//!
//! Reference: ITU-T T.81 (JPEG) — markers and frame/scan headers B.2, Huffman tables annex C and
//! decoding F.2.2 (DECODE, RECEIVE, EXTEND), restart intervals B.2.4.4, the inverse DCT A.3.3;
//! JFIF 1.02 for YCbCr → RGB; Adobe's APP14 transform flag (Technical Note 5116) for RGB-coded
//! files. The scaled transform: the mean of output pixels `2j` and `2j + 1` of the 8-point inverse
//! DCT is itself a linear function of the eight coefficients, whose weights are the means of two
//! rows of the IDCT matrix; applied down the columns and along the rows it gives the 2×2 means
//! ([`scaled_line`]).
//!
//! What it decodes: 8-bit Huffman-coded sequential frames (SOF0, SOF1) of one component (grey) or
//! three (YCbCr, or RGB by the Adobe flag or the component ids `R`,`G`,`B`) in one interleaved scan,
//! with restart intervals, and sampling factors that divide the largest (4:4:4, 4:2:2, 4:2:0, 4:4:0,
//! 4:1:1): a subsampled component is decoded at the same scale of its own resolution and each of
//! its samples repeated (the general decoder interpolates them). Anything else — progressive,
//! arithmetic-coded, 12-bit, CMYK, several scans — is answered `Ok(None)` and left to the general
//! decoder.

use image::RgbImage;

/// Zig-zag order (T.81 figure A.6): `ZIGZAG[k]` is the natural (row-major) index of coefficient `k`.
const ZIGZAG: [usize; 64] = [
    0, 1, 8, 16, 9, 2, 3, 10, 17, 24, 32, 25, 18, 11, 4, 5, 12, 19, 26, 33, 40, 48, 41, 34, 27, 20, 13, 6, 7, 14, 21,
    28, 35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23, 30, 37, 44, 51, 58, 59, 52, 45, 38, 31, 39, 46, 53, 60, 61, 54,
    47, 55, 62, 63,
];

/// Code lengths up to this many bits are decoded with one table look-up.
const FAST_BITS: u32 = 9;

/// The run an AC look-up gives for the end-of-block code (a real run is at most 15).
const END_OF_BLOCK: u8 = 0xFF;

/// Why a JPEG could not be decoded: its bytes break the format.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Corrupt(pub &'static str);

type Result<T> = std::result::Result<T, Corrupt>;

/// Decodes `bytes` (a whole JPEG, `width` × `height` as its frame header says) at `eighths`/8 scale
/// (2 or 4), sides rounded up; `Ok(None)` for a coding this decoder leaves to the general one.
pub fn decode(bytes: &[u8], width: u32, height: u32, eighths: u32) -> Result<Option<RgbImage>> {
    assert!(matches!(eighths, 2 | 4), "eighths must be 2 or 4, was {eighths}");
    let Some(parsed) = parse(bytes)? else { return Ok(None) };
    let frame = &parsed.frame;
    if (u32::from(frame.width), u32::from(frame.height)) != (width, height) {
        return Err(Corrupt("the frame header's size differs from the first one's"));
    }
    let Some(layout) = Layout::new(frame, eighths) else { return Ok(None) };
    decode_scan(bytes, &parsed, &layout).map(Some)
}

/// A frame component (T.81 B.2.2) and the tables its scan selects (B.2.3).
#[derive(Debug, Clone, Copy)]
struct Component {
    id: u8,
    h: usize,
    v: usize,
    quant: usize,
    dc: usize,
    ac: usize,
}

#[derive(Debug, Clone)]
struct Frame {
    width: u16,
    height: u16,
    components: Vec<Component>,
}

/// How the samples become RGB.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Colour {
    Grey,
    YCbCr,
    Rgb,
}

/// The headers up to the scan, and where its entropy-coded data starts.
struct Parsed {
    frame: Frame,
    colour: Colour,
    quant: [[i32; 64]; 4],
    dc: [Option<Huffman>; 4],
    ac: [Option<Huffman>; 4],
    restart_interval: usize,
    scan_start: usize,
}

/// The big-endian `u16` at `at` ([`super::u16_be`]), or the error of a segment cut short.
fn u16_at(bytes: &[u8], at: usize) -> Result<u16> {
    super::u16_be(bytes, at).ok_or(Corrupt("a marker segment runs past the end"))
}

/// Walks the markers from SOI to the first scan (T.81 B.2).
fn parse(bytes: &[u8]) -> Result<Option<Parsed>> {
    if bytes.get(..2) != Some(&[0xFF, 0xD8]) {
        return Err(Corrupt("no start-of-image marker"));
    }
    let mut frame: Option<Frame> = None;
    let mut quant = [[0i32; 64]; 4];
    let mut quant_seen = [false; 4];
    let mut dc: [Option<Huffman>; 4] = Default::default();
    let mut ac: [Option<Huffman>; 4] = Default::default();
    let mut restart_interval = 0;
    let mut adobe_transform: Option<u8> = None;
    let mut pos = 2;
    loop {
        // Fill bytes (runs of 0xFF) may precede a marker.
        while bytes.get(pos) == Some(&0xFF) && bytes.get(pos + 1) == Some(&0xFF) {
            pos += 1;
        }
        if bytes.get(pos) != Some(&0xFF) {
            return Err(Corrupt("a marker was expected"));
        }
        let marker = *bytes.get(pos + 1).ok_or(Corrupt("a marker was expected"))?;
        pos += 2;
        if matches!(marker, 0xD0..=0xD7 | 0x01) {
            continue;
        }
        if marker == 0xD9 {
            return Err(Corrupt("the image ends before a scan"));
        }
        let len = usize::from(u16_at(bytes, pos)?);
        if len < 2 {
            return Err(Corrupt("a marker segment is shorter than its length field"));
        }
        let segment = bytes.get(pos + 2..pos + len).ok_or(Corrupt("a marker segment runs past the end"))?;
        match marker {
            // Baseline and extended sequential, Huffman-coded.
            0xC0 | 0xC1 => {
                if frame.is_some() {
                    return Err(Corrupt("two frame headers"));
                }
                match parse_frame(segment)? {
                    Some(f) => frame = Some(f),
                    None => return Ok(None),
                }
            }
            // Progressive, lossless, hierarchical, arithmetic-coded: the general decoder's.
            0xC2 | 0xC3 | 0xC5..=0xC7 | 0xC9..=0xCB | 0xCD..=0xCF => return Ok(None),
            0xC4 => parse_huffman(segment, &mut dc, &mut ac)?,
            0xDB => parse_quant(segment, &mut quant, &mut quant_seen)?,
            0xDD => restart_interval = usize::from(u16_at(segment, 0)?),
            0xEE if segment.starts_with(b"Adobe") => adobe_transform = segment.get(11).copied(),
            0xDA => {
                let Some(mut frame) = frame else { return Err(Corrupt("a scan before the frame header")) };
                let Some(colour) = colour_of(&frame, adobe_transform) else { return Ok(None) };
                if !parse_scan(segment, &mut frame)? {
                    return Ok(None);
                }
                for c in &frame.components {
                    if !quant_seen[c.quant] {
                        return Err(Corrupt("a component's quantisation table is missing"));
                    }
                    if dc[c.dc].is_none() || ac[c.ac].is_none() {
                        return Err(Corrupt("a component's Huffman table is missing"));
                    }
                }
                return Ok(Some(Parsed { frame, colour, quant, dc, ac, restart_interval, scan_start: pos + len }));
            }
            _ => {}
        }
        pos += len;
    }
}

/// SOF0/SOF1 (B.2.2); `None` for a precision other than 8 bits or a component count other than 1 or 3.
fn parse_frame(s: &[u8]) -> Result<Option<Frame>> {
    let (&precision, rest) = s.split_first().ok_or(Corrupt("a short frame header"))?;
    let height = u16_at(rest, 0)?;
    let width = u16_at(rest, 2)?;
    let count = usize::from(*rest.get(4).ok_or(Corrupt("a short frame header"))?);
    if precision != 8 || !matches!(count, 1 | 3) {
        return Ok(None);
    }
    if width == 0 || height == 0 {
        return Err(Corrupt("a frame of zero width or height"));
    }
    let specs = rest.get(5..5 + 3 * count).ok_or(Corrupt("a short frame header"))?;
    let mut components = Vec::with_capacity(count);
    for spec in specs.chunks_exact(3) {
        let (h, v) = (usize::from(spec[1] >> 4), usize::from(spec[1] & 15));
        if !(1..=4).contains(&h) || !(1..=4).contains(&v) || spec[2] > 3 {
            return Err(Corrupt("a frame component's sampling factor or table is out of range"));
        }
        components.push(Component { id: spec[0], h, v, quant: usize::from(spec[2]), dc: 0, ac: 0 });
    }
    Ok(Some(Frame { width, height, components }))
}

/// How the components become RGB (as libjpeg decides): one is grey; three are YCbCr unless the
/// Adobe marker says they are not transformed or their ids spell `RGB`.
fn colour_of(frame: &Frame, adobe_transform: Option<u8>) -> Option<Colour> {
    match frame.components.len() {
        1 => Some(Colour::Grey),
        3 => {
            let ids: Vec<u8> = frame.components.iter().map(|c| c.id).collect();
            Some(match adobe_transform {
                Some(0) => Colour::Rgb,
                Some(_) => Colour::YCbCr,
                None if ids == b"RGB" => Colour::Rgb,
                None => Colour::YCbCr,
            })
        }
        _ => None,
    }
}

/// SOS (B.2.3): the tables of each component; `false` when the scan is not one scan of all the
/// frame's components in their frame order with the sequential spectral parameters.
fn parse_scan(s: &[u8], frame: &mut Frame) -> Result<bool> {
    let count = usize::from(*s.first().ok_or(Corrupt("a short scan header"))?);
    let specs = s.get(1..1 + 2 * count).ok_or(Corrupt("a short scan header"))?;
    let spectral = s.get(1 + 2 * count..4 + 2 * count).ok_or(Corrupt("a short scan header"))?;
    if count != frame.components.len() || spectral != [0, 63, 0] {
        return Ok(false);
    }
    for (spec, component) in specs.chunks_exact(2).zip(&mut frame.components) {
        if spec[0] != component.id {
            return Ok(false);
        }
        let (dc, ac) = (usize::from(spec[1] >> 4), usize::from(spec[1] & 15));
        if dc > 3 || ac > 3 {
            return Err(Corrupt("a scan selects a Huffman table beyond the fourth"));
        }
        (component.dc, component.ac) = (dc, ac);
    }
    Ok(true)
}

/// DQT (B.2.4.1): tables stored in zig-zag order, as the coefficients arrive.
fn parse_quant(mut s: &[u8], quant: &mut [[i32; 64]; 4], seen: &mut [bool; 4]) -> Result<()> {
    while let Some((&pq_tq, rest)) = s.split_first() {
        let (sixteen, id) = (pq_tq >> 4, usize::from(pq_tq & 15));
        if sixteen > 1 || id > 3 {
            return Err(Corrupt("a quantisation table's precision or id is out of range"));
        }
        let size = if sixteen == 1 { 128 } else { 64 };
        let values = rest.get(..size).ok_or(Corrupt("a short quantisation table"))?;
        for (k, q) in quant[id].iter_mut().enumerate() {
            *q = i32::from(if sixteen == 1 {
                u16::from_be_bytes([values[2 * k], values[2 * k + 1]])
            } else {
                u16::from(values[k])
            });
        }
        seen[id] = true;
        s = &rest[size..];
    }
    Ok(())
}

/// DHT (B.2.4.2).
fn parse_huffman(mut s: &[u8], dc: &mut [Option<Huffman>; 4], ac: &mut [Option<Huffman>; 4]) -> Result<()> {
    while let Some((&tc_th, rest)) = s.split_first() {
        let (class, id) = (tc_th >> 4, usize::from(tc_th & 15));
        if class > 1 || id > 3 {
            return Err(Corrupt("a Huffman table's class or id is out of range"));
        }
        let counts: [u8; 16] = rest.get(..16).ok_or(Corrupt("a short Huffman table"))?.try_into().expect("16 bytes");
        let total: usize = counts.iter().map(|&c| usize::from(c)).sum();
        let symbols = rest.get(16..16 + total).ok_or(Corrupt("a short Huffman table"))?;
        let table = Huffman::new(&counts, symbols, class == 1)?;
        if class == 0 {
            dc[id] = Some(table)
        } else {
            ac[id] = Some(table)
        }
        s = &rest[16 + total..];
    }
    Ok(())
}

/// A Huffman table (T.81 annex C, decoding as F.2.2.3) with look-ups for codes of up to
/// [`FAST_BITS`] bits, and for an AC table the coefficient itself when code and value fit in them.
#[derive(Debug, Clone)]
struct Huffman {
    /// By the next `FAST_BITS` bits: `length << 8 | symbol`, or 0 when the code is longer.
    fast: Box<[u16; 1 << FAST_BITS]>,
    /// AC tables: `value << 16 | run << 8 | bits used` when code and value fit in `FAST_BITS`
    /// (`run` = [`END_OF_BLOCK`] for that code), else 0.
    fast_ac: Box<[i32; 1 << FAST_BITS]>,
    /// The largest code of each length (index 1–16), −1 when there are none.
    max_code: [i32; 17],
    /// Index in `symbols` of a code of each length minus the code: `symbols[code + offset]`.
    offset: [i32; 17],
    symbols: Vec<u8>,
}

impl Huffman {
    fn new(counts: &[u8; 16], symbols: &[u8], ac: bool) -> Result<Self> {
        let mut fast = Box::new([0u16; 1 << FAST_BITS]);
        let mut fast_ac = Box::new([0i32; 1 << FAST_BITS]);
        let mut max_code = [-1i32; 17];
        let mut offset = [0i32; 17];
        let (mut code, mut k) = (0u32, 0usize);
        for len in 1..=16u32 {
            let count = usize::from(counts[len as usize - 1]);
            offset[len as usize] = k as i32 - code as i32;
            for &symbol in &symbols[k..k + count] {
                if code >= 1 << len {
                    return Err(Corrupt("a Huffman table has more codes than its lengths allow"));
                }
                if len <= FAST_BITS {
                    let spare = FAST_BITS - len;
                    for low in 0..1u32 << spare {
                        let index = ((code << spare) | low) as usize;
                        fast[index] = ((len as u16) << 8) | u16::from(symbol);
                        let (run, size) = (u32::from(symbol >> 4), u32::from(symbol & 15));
                        if ac && size != 0 && len + size <= FAST_BITS {
                            let value = extend((low >> (spare - size)) & ((1 << size) - 1), size);
                            fast_ac[index] = (value << 16) | ((run as i32) << 8) | (len + size) as i32;
                        } else if ac && symbol == 0 {
                            fast_ac[index] = (i32::from(END_OF_BLOCK) << 8) | len as i32;
                        }
                    }
                }
                code += 1;
            }
            k += count;
            if count > 0 {
                max_code[len as usize] = code as i32 - 1;
            }
            code <<= 1;
        }
        Ok(Self { fast, fast_ac, max_code, offset, symbols: symbols.to_vec() })
    }
}

/// T.81 F.2.2.1 EXTEND: the `size`-bit `bits` as a signed coefficient difference.
#[inline]
fn extend(bits: u32, size: u32) -> i32 {
    if size == 0 {
        0
    } else if bits < 1 << (size - 1) {
        bits as i32 - (1 << size) + 1
    } else {
        bits as i32
    }
}

/// The entropy-coded bits, most significant first, with 0xFF00 unstuffed; at a marker it feeds
/// zeros and counts them, so that a block read past the data is caught ([`BitReader::overrun`]).
struct BitReader<'a> {
    data: &'a [u8],
    pos: usize,
    /// The next bits, left-aligned.
    acc: u64,
    /// Bits in `acc`.
    n: u32,
    /// How many of the last bits in `acc` are zeros fed after the data ended.
    fed: u32,
    at_marker: bool,
}

impl<'a> BitReader<'a> {
    fn new(data: &'a [u8], pos: usize) -> Self {
        Self { data, pos, acc: 0, n: 0, fed: 0, at_marker: false }
    }

    /// At least 57 bits in `acc` (a code and its value take at most 32).
    #[inline]
    fn fill(&mut self) {
        if self.n >= 32 {
            return;
        }
        if !self.at_marker
            && let Some(word) = self.data.get(self.pos..self.pos + 8)
        {
            let word = u64::from_be_bytes(word.try_into().expect("8 bytes"));
            // No 0xFF byte among the eight: take as many whole bytes as fit.
            let inverted = !word;
            if inverted.wrapping_sub(0x0101_0101_0101_0101) & !inverted & 0x8080_8080_8080_8080 == 0 {
                let bytes = (64 - self.n) / 8;
                let bits = 8 * bytes;
                self.acc |= (word >> (64 - bits)) << (64 - bits - self.n);
                self.n += bits;
                self.pos += bytes as usize;
                return;
            }
        }
        while self.n <= 56 {
            let byte = if self.at_marker {
                self.fed += 8;
                0
            } else {
                match (self.data.get(self.pos), self.data.get(self.pos + 1)) {
                    (Some(0xFF), Some(0x00)) => {
                        self.pos += 2;
                        0xFF
                    }
                    (Some(0xFF), _) | (None, _) => {
                        self.at_marker = true;
                        self.fed += 8;
                        0
                    }
                    (Some(&b), _) => {
                        self.pos += 1;
                        b
                    }
                }
            };
            self.acc |= u64::from(byte) << (56 - self.n);
            self.n += 8;
        }
    }

    #[inline]
    fn peek(&self, bits: u32) -> u32 {
        (self.acc >> (64 - bits)) as u32
    }

    #[inline]
    fn consume(&mut self, bits: u32) {
        self.acc <<= bits;
        self.n -= bits;
    }

    /// RECEIVE (F.2.2.4), `size` ≤ 16.
    #[inline]
    fn receive(&mut self, size: u32) -> u32 {
        if size == 0 {
            return 0;
        }
        let bits = self.peek(size);
        self.consume(size);
        bits
    }

    /// DECODE (F.2.2.3): the next symbol of `table`.
    #[inline]
    fn decode(&mut self, table: &Huffman) -> Result<u8> {
        let entry = table.fast[self.peek(FAST_BITS) as usize];
        if entry != 0 {
            self.consume(u32::from(entry >> 8));
            return Ok(entry as u8);
        }
        for len in FAST_BITS + 1..=16 {
            let code = self.peek(len) as i32;
            if code <= table.max_code[len as usize] {
                self.consume(len);
                let index =
                    usize::try_from(code + table.offset[len as usize]).map_err(|_| Corrupt("a bad Huffman code"))?;
                return table.symbols.get(index).copied().ok_or(Corrupt("a bad Huffman code"));
            }
        }
        Err(Corrupt("a bad Huffman code"))
    }

    /// Whether a decoded block used zeros fed after the data.
    fn overrun(&self) -> bool {
        self.n < self.fed
    }

    /// At a restart interval's end: drops the padding bits and steps over the RSTn marker.
    fn restart(&mut self) -> Result<()> {
        let rest = self.data.get(self.pos..).unwrap_or_default();
        let marker = rest
            .windows(2)
            .position(|w| w[0] == 0xFF && w[1] != 0x00 && w[1] != 0xFF)
            .ok_or(Corrupt("a restart marker is missing"))?;
        if !(0xD0..=0xD7).contains(&rest[marker + 1]) {
            return Err(Corrupt("a restart interval ends early"));
        }
        *self = Self::new(self.data, self.pos + marker + 2);
        Ok(())
    }
}

/// One block's coefficients (natural order, dequantised) and how far into them any is non-zero.
struct Block {
    coef: [i32; 64],
    /// 1, 2, 4 or 8: the coefficients outside the top-left `extent` × `extent` are zero.
    extent: usize,
}

impl Block {
    /// The smallest extent holding the zig-zag coefficients up to `k`.
    fn extent_of(k: usize) -> usize {
        match k {
            0 => 1,
            1 | 2 => 2,
            3..=9 => 4,
            _ => 8,
        }
    }

    /// Zeros again after a write (fixed-size stores: a fill of a run-time length is a memset call).
    fn clear(&mut self) {
        match self.extent {
            1 => self.coef[0] = 0,
            2 => {
                self.coef[..2].fill(0);
                self.coef[8..10].fill(0);
            }
            4 => {
                for row in self.coef.chunks_exact_mut(8).take(4) {
                    row[..4].fill(0);
                }
            }
            _ => self.coef = [0; 64],
        }
    }
}

/// A coefficient times its quantiser (T.81 A.3.4), within ±[`COEFFICIENT_LIMIT`].
#[inline(always)]
fn dequantise(value: i32, quant: i32) -> i32 {
    value.saturating_mul(quant).clamp(-COEFFICIENT_LIMIT, COEFFICIENT_LIMIT)
}

/// Decodes one block (F.2.2.1, F.2.2.2) into `block`, which holds zeros on entry.
#[inline(always)]
fn decode_block(
    bits: &mut BitReader,
    dc: &Huffman,
    ac: &Huffman,
    quant: &[i32; 64],
    predictor: &mut i32,
    block: &mut Block,
) -> Result<()> {
    bits.fill();
    let size = u32::from(bits.decode(dc)?);
    if size > 16 {
        return Err(Corrupt("a DC difference of more than 16 bits"));
    }
    let diff = extend(bits.receive(size), size);
    *predictor = predictor.wrapping_add(diff);
    block.coef[0] = dequantise(*predictor, quant[0]);
    let mut last = 0;
    let mut k = 1;
    while k < 64 {
        bits.fill();
        let fast = ac.fast_ac[bits.peek(FAST_BITS) as usize];
        let (run, value) = if fast != 0 {
            bits.consume((fast & 0xFF) as u32);
            let run = ((fast >> 8) & 0xFF) as u8;
            if run == END_OF_BLOCK {
                break;
            }
            (usize::from(run), fast >> 16)
        } else {
            let symbol = bits.decode(ac)?;
            let (run, size) = (usize::from(symbol >> 4), u32::from(symbol & 15));
            if size == 0 {
                if run == 15 {
                    k += 16;
                    continue;
                }
                break;
            }
            (run, extend(bits.receive(size), size))
        };
        k += run;
        let Some(&natural) = ZIGZAG.get(k) else { return Err(Corrupt("a block has more than 64 coefficients")) };
        block.coef[natural] = dequantise(value, quant[k]);
        last = k;
        k += 1;
    }
    block.extent = Block::extent_of(last);
    if bits.overrun() {
        return Err(Corrupt("the scan ends inside a block"));
    }
    Ok(())
}

/// Fractional bits of the fixed-point weights below.
const WEIGHT_BITS: u32 = 13;
/// Fractional bits kept between the two passes.
const PASS_BITS: u32 = 2;
/// Dequantised coefficients are clamped to ±this: a real 8-bit JPEG's stay within about ±2200
/// (T.81's FDCT of samples in −128…127 is at most 2048, plus half a quantiser), and the
/// fixed-point sums within `i32` (the weights of a line sum to under 2 in magnitude:
/// 2 · 2¹³ · 2¹³ in the first pass, 2 · 2¹³ · 2¹⁶ in the second).
const COEFFICIENT_LIMIT: i32 = 1 << 13;

/// `W[j][u]` · 2¹³ for the pair means, `j` = 0 and 1 (outputs 3 and 2 mirror them: `W[3−j][u] =
/// (−1)ᵘ W[j][u]`); `W[j][4]` is zero.
const PAIR_WEIGHTS: [[i32; 8]; 2] =
    [[2896, 3711, 2676, 1303, 0, -871, -1108, -738], [2896, 1537, -2676, -3146, 0, 2102, 1108, -306]];
/// `W[0][u]` · 2¹³ for the means of four (`W[1][u] = (−1)ᵘ W[0][u]`); the even frequencies but 0
/// cancel.
const FOUR_WEIGHTS: [i32; 8] = [2896, 2624, 0, -922, 0, 616, 0, -522];

/// The means of the 8-point IDCT's output pairs (`N` = 4) or fours (`N` = 2) along one line `f`, in
/// fixed point (`f` · 2¹³).
///
/// The 8-point IDCT (T.81 A.3.3) is `f(i) = Σᵤ C(u)/2 · F(u) · cos((2i+1)uπ/16)`, `C(0) = 1/√2`,
/// else 1. It is linear in `F`, so the mean of `f` over the pixels of output `j` is
/// `Σᵤ W[j][u] · F(u)` with `W[j][u]` the mean of the IDCT weights of those pixels (the n×n means
/// of the 8×8 block are `W · F · Wᵀ`, a line transform down the columns and then along the rows).
/// The outputs come in mirrored pairs, `j` and `N − 1 − j`, sharing their even and odd sums. Only
/// the frequencies below `E` are read (the block's others are zero).
#[inline(always)]
fn scaled_line<const N: usize, const E: usize>(f: &[i32; 8]) -> [i32; N] {
    let mut out = [0; N];
    if N == 4 {
        for (j, w) in PAIR_WEIGHTS.iter().enumerate() {
            let (mut even, mut odd) = (w[0] * f[0], w[1] * f[1]);
            if E > 2 {
                even += w[2] * f[2];
                odd += w[3] * f[3];
            }
            if E > 4 {
                even += w[6] * f[6];
                odd += w[5] * f[5] + w[7] * f[7];
            }
            out[j] = even + odd;
            out[N - 1 - j] = even - odd;
        }
    } else {
        let w = &FOUR_WEIGHTS;
        let (even, mut odd) = (w[0] * f[0], w[1] * f[1]);
        if E > 2 {
            odd += w[3] * f[3];
        }
        if E > 4 {
            odd += w[5] * f[5] + w[7] * f[7];
        }
        out[0] = even + odd;
        out[N - 1] = even - odd;
    }
    out
}

/// Writes `block`'s `N`×`N` output samples (`N` = 2 or 4) at `at` in `plane` rows of `stride`,
/// level-shifted by 128, rounded and clamped to 0–255.
#[inline(always)]
fn write_block<const N: usize>(block: &Block, plane: &mut [u8], at: usize, stride: usize) {
    match block.extent {
        1 => {
            // DC only: W[j][0] is 1/(2√2) for every j, the sample F(0)/8.
            let value = sample(block.coef[0] << (WEIGHT_BITS + PASS_BITS - 3));
            for y in 0..N {
                plane[at + y * stride..][..N].fill(value);
            }
        }
        2 => write_extent::<N, 2>(block, plane, at, stride),
        4 => write_extent::<N, 4>(block, plane, at, stride),
        _ => write_extent::<N, 8>(block, plane, at, stride),
    }
}

/// [`write_block`] for a block whose coefficients lie in the top-left `E` × `E`.
#[inline(always)]
fn write_extent<const N: usize, const E: usize>(block: &Block, plane: &mut [u8], at: usize, stride: usize) {
    // Down the columns: vertical[j][u], output row j, with PASS_BITS fractional bits (columns from
    // E on are zero).
    let mut vertical = [[0i32; 8]; N];
    for u in 0..E {
        let column = scaled_line::<N, E>(&std::array::from_fn(|v| block.coef[v * 8 + u]));
        for (row, value) in vertical.iter_mut().zip(column) {
            row[u] = (value + (1 << (WEIGHT_BITS - PASS_BITS - 1))) >> (WEIGHT_BITS - PASS_BITS);
        }
    }
    // Then along each output row.
    for (j, row) in vertical.iter().enumerate() {
        let values = scaled_line::<N, E>(row);
        for (dst, &value) in plane[at + j * stride..][..N].iter_mut().zip(&values) {
            *dst = sample(value);
        }
    }
}

/// A level-shifted value with `WEIGHT_BITS + PASS_BITS` fractional bits as a sample (T.81 A.3.1),
/// rounded to nearest and clamped to 0–255.
#[inline(always)]
fn sample(value: i32) -> u8 {
    const SHIFT: u32 = WEIGHT_BITS + PASS_BITS;
    ((value + (1 << (SHIFT - 1)) + (128 << SHIFT)) >> SHIFT).clamp(0, 255) as u8
}

/// Where one component's blocks go: its blocks an MCU, and how many output samples each of its
/// samples covers (its subsampling; a subsampled component is decoded at the same scale of its own
/// resolution and repeated).
#[derive(Debug, Clone, Copy)]
struct ComponentLayout {
    blocks_h: usize,
    blocks_v: usize,
    repeat_h: usize,
    repeat_v: usize,
    /// Samples a row of its plane.
    stride: usize,
}

/// The scan's MCUs and their place in the output at the chosen scale.
struct Layout {
    /// Output samples a block side: 2 or 4.
    n: usize,
    components: Vec<ComponentLayout>,
    mcus_x: usize,
    mcus_y: usize,
    /// Output rows an MCU row covers.
    mcu_h: usize,
    out_w: usize,
    out_h: usize,
}

impl Layout {
    /// `None` when a component's sampling factor does not divide the largest (a ratio of 3:2).
    fn new(frame: &Frame, eighths: u32) -> Option<Self> {
        let (w, h) = (usize::from(frame.width), usize::from(frame.height));
        let n = eighths as usize;
        let single = frame.components.len() == 1;
        // A lone component is coded block by block, whatever its sampling factors (A.2.2).
        let factors = |c: &Component| if single { (1, 1) } else { (c.h, c.v) };
        let h_max = frame.components.iter().map(|c| factors(c).0).max()?;
        let v_max = frame.components.iter().map(|c| factors(c).1).max()?;
        let mcus_x = w.div_ceil(8 * h_max);
        let mut components = Vec::new();
        for c in &frame.components {
            let (ch, cv) = factors(c);
            if h_max % ch != 0 || v_max % cv != 0 {
                return None;
            }
            components.push(ComponentLayout {
                blocks_h: ch,
                blocks_v: cv,
                repeat_h: h_max / ch,
                repeat_v: v_max / cv,
                stride: mcus_x * ch * n,
            });
        }
        Some(Self {
            n,
            components,
            mcus_x,
            mcus_y: h.div_ceil(8 * v_max),
            mcu_h: n * v_max,
            out_w: super::scaled_side(u32::from(frame.width), eighths) as usize,
            out_h: super::scaled_side(u32::from(frame.height), eighths) as usize,
        })
    }
}

/// Decodes the scan MCU row by MCU row into one row of planes, then converts it to RGB.
fn decode_scan(bytes: &[u8], parsed: &Parsed, layout: &Layout) -> Result<RgbImage> {
    let n = layout.n;
    let mut planes: Vec<Vec<u8>> = layout.components.iter().map(|c| vec![0u8; c.stride * c.blocks_v * n]).collect();
    let mut rgb = vec![0u8; layout.out_w * layout.out_h * 3];
    let mut predictors = vec![0i32; planes.len()];
    // Per component: its tables, and where its blocks go.
    let coding: Vec<_> = parsed
        .frame
        .components
        .iter()
        .zip(&layout.components)
        .map(|(c, place)| {
            let dc = parsed.dc[c.dc].as_ref().expect("checked when parsed");
            let ac = parsed.ac[c.ac].as_ref().expect("checked when parsed");
            (dc, ac, &parsed.quant[c.quant], place)
        })
        .collect();
    let mut bits = BitReader::new(bytes, parsed.scan_start);
    let mut block = Block { coef: [0; 64], extent: 1 };
    let mut rows = RowBuffers::new(layout.out_w);
    for mcu_y in 0..layout.mcus_y {
        for mcu_x in 0..layout.mcus_x {
            let mcu = mcu_y * layout.mcus_x + mcu_x;
            if parsed.restart_interval > 0 && mcu > 0 && mcu % parsed.restart_interval == 0 {
                bits.restart()?;
                predictors.fill(0);
            }
            for (((dc, ac, quant, place), plane), predictor) in coding.iter().zip(&mut planes).zip(&mut predictors) {
                for by in 0..place.blocks_v {
                    for bx in 0..place.blocks_h {
                        decode_block(&mut bits, dc, ac, quant, predictor, &mut block)?;
                        let at = by * n * place.stride + (mcu_x * place.blocks_h + bx) * n;
                        if n == 4 {
                            write_block::<4>(&block, plane, at, place.stride);
                        } else {
                            write_block::<2>(&block, plane, at, place.stride);
                        }
                        block.clear();
                    }
                }
            }
        }
        let first = mcu_y * layout.mcu_h;
        let count = layout.mcu_h.min(layout.out_h - first);
        for y in 0..count {
            let out = &mut rgb[(first + y) * layout.out_w * 3..][..layout.out_w * 3];
            rows.convert(&planes, &layout.components, y, parsed.colour, out);
        }
    }
    Ok(RgbImage::from_raw(layout.out_w as u32, layout.out_h as u32, rgb).expect("sized to the output"))
}

/// One output row's samples of each component, repeated out to the output's width where the
/// component is subsampled.
struct RowBuffers {
    width: usize,
    repeated: [Vec<u8>; 3],
}

impl RowBuffers {
    fn new(width: usize) -> Self {
        Self { width, repeated: std::array::from_fn(|_| vec![0; width]) }
    }

    /// Row `y` of the MCU row in `planes` as RGB into `out`.
    #[inline(always)]
    fn convert(&mut self, planes: &[Vec<u8>], places: &[ComponentLayout], y: usize, colour: Colour, out: &mut [u8]) {
        let width = self.width;
        let mut samples: [&[u8]; 3] = [&[]; 3];
        for (((plane, place), buffer), samples) in planes.iter().zip(places).zip(&mut self.repeated).zip(&mut samples) {
            let row = &plane[(y / place.repeat_v) * place.stride..][..place.stride];
            *samples = match place.repeat_h {
                1 => &row[..width],
                2 => {
                    let mut pairs = buffer.chunks_exact_mut(2);
                    for (pair, &sample) in (&mut pairs).zip(row) {
                        pair[0] = sample;
                        pair[1] = sample;
                    }
                    if let Some(last) = pairs.into_remainder().first_mut() {
                        *last = row[width / 2];
                    }
                    buffer
                }
                repeat => {
                    for (x, dst) in buffer.iter_mut().enumerate() {
                        *dst = row[x / repeat];
                    }
                    buffer
                }
            };
        }
        match colour {
            Colour::Grey => {
                for (px, &l) in out.chunks_exact_mut(3).zip(samples[0]) {
                    px.fill(l);
                }
            }
            Colour::Rgb => {
                for (((px, &r), &g), &b) in out.chunks_exact_mut(3).zip(samples[0]).zip(samples[1]).zip(samples[2]) {
                    px.copy_from_slice(&[r, g, b]);
                }
            }
            Colour::YCbCr => ycbcr_row(samples[0], samples[1], samples[2], out),
        }
    }
}

/// JFIF 1.02 YCbCr → RGB in 16-bit fixed point: R = Y + 1.402 Cr', G = Y − 0.344136 Cb' −
/// 0.714136 Cr', B = Y + 1.772 Cb' (Cb' = Cb − 128, Cr' = Cr − 128).
#[inline(always)]
fn ycbcr_row(y: &[u8], cb: &[u8], cr: &[u8], out: &mut [u8]) {
    const HALF: i32 = 1 << 15;
    for (((px, &y), &cb), &cr) in out.chunks_exact_mut(3).zip(y).zip(cb).zip(cr) {
        let (y, cb, cr) = (i32::from(y), i32::from(cb) - 128, i32::from(cr) - 128);
        let r = y + ((91_881 * cr + HALF) >> 16);
        let g = y - ((22_554 * cb + 46_802 * cr - HALF) >> 16);
        let b = y + ((116_130 * cb + HALF) >> 16);
        px[0] = r.clamp(0, 255) as u8;
        px[1] = g.clamp(0, 255) as u8;
        px[2] = b.clamp(0, 255) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::resize::halve_area;

    fn fixture(name: &str) -> Vec<u8> {
        std::fs::read(format!("{}/tests/fixtures/jpeg/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    /// The 8-point IDCT of `coef` (natural order) by its definition (T.81 A.3.3), level-shifted.
    fn idct_by_definition(coef: &[i32; 64]) -> [[f64; 8]; 8] {
        let c = |u: usize| if u == 0 { std::f64::consts::FRAC_1_SQRT_2 } else { 1.0 };
        let cos = |i: usize, u: usize| ((2 * i + 1) as f64 * u as f64 * std::f64::consts::PI / 16.0).cos();
        let mut out = [[0.0; 8]; 8];
        for (y, row) in out.iter_mut().enumerate() {
            for (x, px) in row.iter_mut().enumerate() {
                let mut sum = 0.0;
                for v in 0..8 {
                    for u in 0..8 {
                        sum += c(u) * c(v) / 4.0 * f64::from(coef[v * 8 + u]) * cos(x, u) * cos(y, v);
                    }
                }
                *px = sum + 128.0;
            }
        }
        out
    }

    /// A block with coefficients up to `rows` × `cols`, from a small deterministic generator.
    fn block(rows: usize, cols: usize, seed: u32) -> Block {
        let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
        let mut coef = [0i32; 64];
        for v in 0..rows {
            for u in 0..cols {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let scale = if (v, u) == (0, 0) { 600.0 } else { 240.0 / (1 + u + v) as f32 };
                coef[v * 8 + u] = (((state >> 8) as f32 / (1 << 24) as f32 - 0.5) * scale) as i32;
            }
        }
        let extent = [1, 2, 4, 8].into_iter().find(|&e| e >= rows.max(cols)).unwrap();
        Block { coef, extent }
    }

    #[test]
    fn a_scaled_block_is_the_means_of_the_full_inverse_dct() {
        // Every extent (1, 2, 4, 8) and its shortcuts.
        for (rows, cols) in [(1, 1), (1, 2), (2, 2), (2, 3), (3, 1), (4, 4), (8, 8), (8, 2)] {
            for seed in 0..20 {
                let b = block(rows, cols, seed);
                let full = idct_by_definition(&b.coef);
                for n in [2, 4] {
                    let mut plane = vec![0u8; n * n];
                    if n == 4 {
                        write_block::<4>(&b, &mut plane, 0, n);
                    } else {
                        write_block::<2>(&b, &mut plane, 0, n);
                    }
                    let (nh, nv) = (n, n);
                    for j in 0..nv {
                        for i in 0..nh {
                            // Output (i, j) covers these full-size pixels.
                            let xs: Vec<usize> = (i * 8 / nh..(i + 1) * 8 / nh).collect();
                            let ys: Vec<usize> = (j * 8 / nv..(j + 1) * 8 / nv).collect();
                            let mean = ys.iter().flat_map(|&y| xs.iter().map(move |&x| full[y][x])).sum::<f64>()
                                / (xs.len() * ys.len()) as f64;
                            let expected = mean.round().clamp(0.0, 255.0);
                            let got = f64::from(plane[j * nh + i]);
                            assert!(
                                (got - expected).abs() <= 1.0 && (got - mean.clamp(0.0, 255.0)).abs() < 0.75,
                                "{rows}×{cols} coefficients, {n}×{n}, seed {seed}, at ({i}, {j}): {got} for {mean}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// Mean and largest absolute difference of two images' bytes.
    fn difference(a: &RgbImage, b: &RgbImage) -> (f64, u8) {
        assert_eq!(a.dimensions(), b.dimensions());
        let (sum, max) = a
            .as_raw()
            .iter()
            .zip(b.as_raw())
            .fold((0u64, 0u8), |(sum, max), (&x, &y)| (sum + u64::from(x.abs_diff(y)), max.max(x.abs_diff(y))));
        (sum as f64 / a.as_raw().len() as f64, max)
    }

    #[test]
    fn every_sampling_decodes_to_the_full_decodes_block_means() {
        // A crop of original_img.jpg (203×141: no side a whole number of MCUs) written by Pillow
        // (4:4:4, 4:2:2, 4:2:0, grey) and libjpeg-turbo's cjpeg (4:1:1, 4:4:0, RGB-coded); three
        // with restart intervals (of 5 blocks, one MCU row, 3 MCUs).
        for name in
            ["s444_restart.jpg", "s422.jpg", "s420_restart.jpg", "s411.jpg", "s440_restart.jpg", "grey.jpg", "rgb.jpg"]
        {
            let bytes = fixture(name);
            let full = image::load_from_memory(&bytes).unwrap().into_rgb8();
            let half = halve_area(&full);
            let quarter = halve_area(&half);
            for (eighths, reference) in [(4, &half), (2, &quarter)] {
                let scaled = decode(&bytes, 203, 141, eighths).unwrap().unwrap_or_else(|| panic!("{name}"));
                let (mean, max) = difference(&scaled, reference);
                // Seen: means 0.06–0.32; largest 2–5 without chroma subsampling, 9–20 with: the
                // reference's decoder upsamples subsampled chroma with a triangle filter before the
                // means are taken, this one repeats the chroma block's own means.
                let max_bound = if name.starts_with("s4") && !name.starts_with("s444") { 24 } else { 8 };
                assert!(mean <= 0.4 && max <= max_bound, "{name} at {eighths}/8: mean {mean:.3}, max {max}");
            }
        }
    }

    #[test]
    fn progressive_and_cmyk_are_left_to_the_general_decoder() {
        let progressive =
            std::fs::read(format!("{}/tests/fixtures/original_image.jpg", env!("CARGO_MANIFEST_DIR"))).unwrap();
        assert_eq!(decode(&progressive, 400, 713, 4), Ok(None));
        assert_eq!(decode(&fixture("cmyk.jpg"), 203, 141, 4), Ok(None));
    }

    #[test]
    fn a_damaged_scan_is_an_error_never_a_panic_or_grey_rows() {
        let bytes = fixture("s444_restart.jpg");
        let scan = parse(&bytes).unwrap().unwrap().scan_start;
        // The scan's second half removed, the end-of-image marker kept.
        let mut cut = bytes[..scan + (bytes.len() - scan) / 2].to_vec();
        cut.extend_from_slice(&[0xFF, 0xD9]);
        assert!(decode(&cut, 203, 141, 4).is_err());
        // Without restart markers the same cut runs into the end-of-image marker inside a block.
        let bytes = fixture("s422.jpg");
        let scan = parse(&bytes).unwrap().unwrap().scan_start;
        let mut cut = bytes[..scan + (bytes.len() - scan) / 2].to_vec();
        cut.extend_from_slice(&[0xFF, 0xD9]);
        assert_eq!(decode(&cut, 203, 141, 4), Err(Corrupt("the scan ends inside a block")));
        // Every byte of the headers and the scan's start changed in turn, and every fourth of the
        // rest: an image or an error, never a panic.
        for name in ["s420_restart.jpg", "s411.jpg", "grey.jpg"] {
            let bytes = fixture(name);
            for at in (2..bytes.len()).filter(|&at| at < 700 || at % 4 == 0) {
                for value in [0x00, 0xFF, bytes[at] ^ 0x5A] {
                    let mut damaged = bytes.clone();
                    damaged[at] = value;
                    let _ = decode(&damaged, 203, 141, 4);
                }
            }
        }
        // A different size than the caller read from the header is refused.
        assert!(decode(&bytes, 204, 141, 4).is_err());
    }
}
