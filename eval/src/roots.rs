//! Real root photos with human tracings (TILLMore-CDC: barley roots on paper, RSML files) and the
//! polyline scorer that compares found branches with the traced roots.
//!
//! The data set and how its tracings read: `shared/real/tillmore-cdc/README.md` (a copy of a few
//! photos is in `eval/fixtures/tillmore/`). Each `<root>` of an RSML file is one root, one traced
//! polyline of `<point x=".." y=".."/>` in the photo's pixels (x right, y down, origin top-left);
//! the points are spline control points about 50 px apart, joined here by straight lines (within a
//! few pixels of RootNav's Catmull–Rom spline).
//!
//! # Definitions (per photo)
//! - **tolerance**: [`tolerance_px`] = max(6 px, 0.6 % of the photo's diagonal), at the photo's
//!   resolution.
//! - **length recall**: the share of the traced root length whose points lie within the tolerance
//!   of some found polyline (inclusive). Polylines are sampled every ≤ 1 px, each sample standing
//!   for its piece of length.
//! - **length precision**: the share of the found polylines' length whose points lie within the
//!   tolerance of some traced root; 0 when nothing is found.
//! - **count error**: `|found − traced|`, the traced count being the number of `<root>` elements.
//!
//! Over a split every figure is the mean over its photos.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plantbranch::pipeline::definitions::Point;

pub use crate::polyline::{length_within, tolerance_px};

/// Why an RSML file could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RsmlError(pub String);

impl std::fmt::Display for RsmlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RSML: {}", self.0)
    }
}

impl std::error::Error for RsmlError {}

/// The value of attribute `name` in the text of one start tag (`point x="1" y="2" /`).
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = tag;
    while let Some(at) = rest.find(name) {
        let before_ok = at == 0 || rest.as_bytes()[at - 1].is_ascii_whitespace();
        let after = rest[at + name.len()..].trim_start();
        if before_ok && let Some(value) = after.strip_prefix('=') {
            let value = value.trim_start();
            let quote = value.chars().next()?;
            if quote == '"' || quote == '\'' {
                let body = &value[1..];
                return body.find(quote).map(|end| &body[..end]);
            }
        }
        rest = &rest[at + name.len()..];
    }
    None
}

/// The traced roots of an RSML document: one polyline per `<root>` element, in document order.
/// A `<point>` belongs to the innermost open `<root>` (a nested root is a root of its own); points
/// outside any root are ignored. This reads the subset of XML that RSML files use (elements,
/// attributes, comments, the XML declaration), not arbitrary XML.
pub fn parse_rsml(text: &str) -> Result<Vec<Vec<Point>>, RsmlError> {
    let mut roots: Vec<Vec<Point>> = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    let mut rest = text;
    while let Some(lt) = rest.find('<') {
        rest = &rest[lt + 1..];
        if let Some(comment) = rest.strip_prefix("!--") {
            let end = comment.find("-->").ok_or_else(|| RsmlError("unterminated comment".into()))?;
            rest = &comment[end + 3..];
            continue;
        }
        let gt = rest.find('>').ok_or_else(|| RsmlError("unterminated tag".into()))?;
        let tag = &rest[..gt];
        rest = &rest[gt + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            if name.trim() == "root" {
                open.pop().ok_or_else(|| RsmlError("`</root>` without `<root>`".into()))?;
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name = body.split(|c: char| c.is_ascii_whitespace()).next().unwrap_or("");
        match name {
            "root" if !self_closing => {
                roots.push(Vec::new());
                open.push(roots.len() - 1);
            }
            "point" => {
                let Some(&root) = open.last() else { continue };
                let coordinate = |axis: &str| -> Result<f64, RsmlError> {
                    let v = attribute(body, axis).ok_or_else(|| RsmlError(format!("<point> without `{axis}`")))?;
                    v.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| RsmlError(format!("<point> {axis}=\"{v}\" is not a number")))
                };
                roots[root].push(Point::new(coordinate("x")?, coordinate("y")?));
            }
            _ => {}
        }
    }
    if !open.is_empty() {
        return Err(RsmlError("`<root>` not closed".into()));
    }
    Ok(roots)
}

/// The scores of one photo.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoScore {
    /// The photo's name (file stem).
    pub name: String,
    /// Number of traced roots.
    pub traced_count: usize,
    /// Number of branches found.
    pub found_count: usize,
    /// Total traced length, pixels.
    pub traced_length_px: f64,
    /// Total found length, pixels.
    pub found_length_px: f64,
    /// Share of the traced length near a found polyline, 0–1.
    pub length_recall: f64,
    /// Share of the found length near a traced root, 0–1 (0 when nothing was found).
    pub length_precision: f64,
    /// The tolerance used, pixels.
    pub tolerance_px: f64,
}

impl PhotoScore {
    /// `|found − traced|`.
    pub fn count_error(&self) -> usize {
        self.found_count.abs_diff(self.traced_count)
    }
}

/// Scores `found` polylines against `traced` roots with distance tolerance `tolerance_px`.
pub fn score_photo(name: &str, found: &[Vec<Point>], traced: &[Vec<Point>], tolerance_px: f64) -> PhotoScore {
    let (length_recall, traced_length_px) = length_within(traced, found, tolerance_px);
    let (length_precision, found_length_px) = length_within(found, traced, tolerance_px);
    PhotoScore {
        name: name.to_string(),
        traced_count: traced.len(),
        found_count: found.len(),
        traced_length_px,
        found_length_px,
        length_recall,
        length_precision,
        tolerance_px,
    }
}

/// Means over the photos of a split.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Number of photos.
    pub photos: usize,
    /// Mean length recall.
    pub length_recall: f64,
    /// Mean length precision.
    pub length_precision: f64,
    /// Mean `|found − traced|`.
    pub mean_abs_count_error: f64,
    /// Mean found count.
    pub mean_found: f64,
    /// Mean traced count.
    pub mean_traced: f64,
}

/// Means of `scores` (zeros for none).
pub fn summarize(scores: &[PhotoScore]) -> Summary {
    let n = scores.len();
    let mean = |f: &dyn Fn(&PhotoScore) -> f64| if n == 0 { 0.0 } else { scores.iter().map(f).sum::<f64>() / n as f64 };
    Summary {
        photos: n,
        length_recall: mean(&|s| s.length_recall),
        length_precision: mean(&|s| s.length_precision),
        mean_abs_count_error: mean(&|s| s.count_error() as f64),
        mean_found: mean(&|s| s.found_count as f64),
        mean_traced: mean(&|s| s.traced_count as f64),
    }
}

/// The splits of the data set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Split {
    /// 89 photos: tune on these.
    Train,
    /// 10 photos: report only.
    Test,
    /// 11 photos of simpler root systems: report only.
    Test2,
}

impl Split {
    /// The folder name.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
            Split::Test2 => "test2",
        }
    }
}

/// One photo and its tracing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pair {
    /// The file stem shared by the photo and its tracing.
    pub name: String,
    /// `imgs/NAME.jpg`.
    pub image: PathBuf,
    /// `rsml/NAME.rsml`.
    pub rsml: PathBuf,
}

/// The photo/tracing pairs of `dir` (holding `imgs/` and `rsml/`), sorted by name; a photo without
/// a tracing is an error.
pub fn list_pairs(dir: &Path) -> std::io::Result<Vec<Pair>> {
    let mut pairs = Vec::new();
    for entry in std::fs::read_dir(dir.join("imgs"))? {
        let image = entry?.path();
        let is_jpeg = image.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("jpg"));
        if !is_jpeg {
            continue;
        }
        let name = image.file_stem().and_then(|s| s.to_str()).unwrap_or_default().to_string();
        let rsml = dir.join("rsml").join(format!("{name}.rsml"));
        if !rsml.is_file() {
            return Err(std::io::Error::other(format!("{} has no tracing {}", image.display(), rsml.display())));
        }
        pairs.push(Pair { name, image, rsml });
    }
    pairs.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(pairs)
}

/// Reads a pair's tracing.
pub fn read_tracing(pair: &Pair) -> Result<Vec<Vec<Point>>, String> {
    let text = std::fs::read_to_string(&pair.rsml).map_err(|e| format!("{}: {e}", pair.rsml.display()))?;
    parse_rsml(&text).map_err(|e| format!("{}: {e}", pair.rsml.display()))
}

/// Per-photo rows, Markdown.
pub fn markdown_photo_rows(label: &str, scores: &[PhotoScore]) -> String {
    let mut out = String::from(
        "| options | photo | traced | found | length recall | length precision | traced px | found px |\n\
         |---|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for s in scores {
        writeln!(
            out,
            "| {label} | {} | {} | {} | {:.3} | {:.3} | {:.0} | {:.0} |",
            s.name,
            s.traced_count,
            s.found_count,
            s.length_recall,
            s.length_precision,
            s.traced_length_px,
            s.found_length_px
        )
        .expect("writing to a String cannot fail");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polyline::sample_polyline;

    fn line(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Point> {
        vec![Point::new(x0, y0), Point::new(x1, y1)]
    }

    #[test]
    fn parses_the_rsml_subset() {
        let text = r#"<?xml version="1.0" encoding="utf-8"?>
<rsml><!-- <root> in a comment is not a root --><scene><plant ID="1">
  <root ID="1.1" label="primary"><geometry><rootnavspline controlpointseparation="50" tension="0.5">
    <point x="10" y="20" /><point x='11.5' y="30"/>
  </rootnavspline></geometry>
    <root ID="1.1.1"><geometry><polyline><point y="5" x="7"/></polyline></geometry></root>
  </root>
  <root ID="1.2"><geometry><polyline><point x="1" y="2"/></polyline></geometry></root>
</plant></scene></rsml>"#;
        let roots = parse_rsml(text).unwrap();
        assert_eq!(roots.len(), 3);
        assert_eq!(roots[0], vec![Point::new(10.0, 20.0), Point::new(11.5, 30.0)]);
        assert_eq!(roots[1], vec![Point::new(7.0, 5.0)]);
        assert_eq!(roots[2], vec![Point::new(1.0, 2.0)]);
        assert!(parse_rsml("<root><point x=\"a\" y=\"1\"/></root>").is_err());
        assert!(parse_rsml("<root><point x=\"1\"/></root>").is_err());
        assert!(parse_rsml("<root>").is_err());
    }

    #[test]
    fn the_tolerance_is_6_px_or_0_6_percent_of_the_diagonal() {
        assert_eq!(tolerance_px(384, 512), 6.0);
        assert!((tolerance_px(1400, 1600) - 0.006 * 1400f64.hypot(1600.0)).abs() < 1e-12);
    }

    #[test]
    fn samples_cover_the_length() {
        let p = vec![Point::new(0.0, 0.0), Point::new(10.5, 0.0), Point::new(10.5, 3.0)];
        let s = sample_polyline(&p, 1.0);
        assert_eq!(s.len(), 11 + 3);
        assert!((s.iter().map(|(_, w)| w).sum::<f64>() - 13.5).abs() < 1e-12);
        assert!(s.iter().all(|(_, w)| *w <= 1.0));
    }

    #[test]
    fn a_perfect_answer_scores_one_one_zero() {
        let traced = vec![line(100.0, 100.0, 100.0, 400.0), line(100.0, 100.0, 300.0, 350.0)];
        let s = score_photo("p", &traced, &traced, 8.0);
        assert_eq!((s.length_recall, s.length_precision, s.count_error()), (1.0, 1.0, 0));
    }

    #[test]
    fn an_answer_shifted_beyond_the_tolerance_scores_zero() {
        let traced = vec![line(100.0, 100.0, 100.0, 400.0)];
        let shifted = vec![line(108.5, 100.0, 108.5, 400.0)];
        let s = score_photo("p", &shifted, &traced, 8.0);
        assert_eq!((s.length_recall, s.length_precision, s.count_error()), (0.0, 0.0, 0));
        // Within the tolerance (inclusive) it is all right.
        let close = vec![line(108.0, 100.0, 108.0, 400.0)];
        let s = score_photo("p", &close, &traced, 8.0);
        assert_eq!((s.length_recall, s.length_precision), (1.0, 1.0));
    }

    #[test]
    fn half_the_roots_give_half_the_recall_and_full_precision() {
        let traced: Vec<Vec<Point>> =
            (0..4).map(|k| line(100.0 + 100.0 * k as f64, 50.0, 100.0 + 100.0 * k as f64, 450.0)).collect();
        let s = score_photo("p", &traced[..2], &traced, 8.0);
        assert!((s.length_recall - 0.5).abs() < 1e-9, "{}", s.length_recall);
        assert_eq!(s.length_precision, 1.0);
        assert_eq!(s.count_error(), 2);
    }

    #[test]
    fn a_found_line_on_the_case_border_lowers_precision_only() {
        let traced = vec![line(100.0, 100.0, 100.0, 400.0)];
        let mut found = traced.clone();
        found.push(line(0.0, 500.0, 100.0, 500.0));
        let s = score_photo("p", &found, &traced, 8.0);
        assert_eq!(s.length_recall, 1.0);
        assert!((s.length_precision - 0.75).abs() < 1e-9);
        let nothing = score_photo("p", &[], &traced, 8.0);
        assert_eq!((nothing.length_recall, nothing.length_precision, nothing.count_error()), (0.0, 0.0, 1));
    }

    #[test]
    fn a_root_followed_part_way_is_recalled_in_proportion() {
        // The found polyline follows the first 3/4 of a bent root, then leaves it.
        let traced = vec![vec![Point::new(0.0, 0.0), Point::new(0.0, 200.0), Point::new(200.0, 200.0)]];
        let found = vec![vec![Point::new(0.0, 0.0), Point::new(0.0, 200.0), Point::new(100.0, 200.0)]];
        let s = score_photo("p", &found, &traced, 6.0);
        // 300 px of 400, and the 6 px of the rest within the tolerance of the found end.
        assert!((s.length_recall - 306.0 / 400.0).abs() < 1e-9, "{}", s.length_recall);
        assert_eq!(s.length_precision, 1.0);
        let summary = summarize(&[s.clone(), score_photo("q", &traced, &traced, 6.0)]);
        assert!((summary.length_recall - (306.0 / 400.0 + 1.0) / 2.0).abs() < 1e-9);
        assert_eq!((summary.photos, summary.mean_abs_count_error, summary.mean_traced), (2, 0.0, 1.0));
    }
}
