//! `plantbranch analyze`: one photo from disk, the analysis JSON on stdout (DESIGN.md §3).

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;

use crate::npy::write_npy;
use crate::params::{self, RawValue};
use crate::pipeline::decode::{DecodeLimits, decode_image_scaled, required_long_side_px};
use crate::pipeline::overlay::draw_segments;
use crate::pipeline::skeleton::graph::{NodeKind, SkeletonGraph};
use crate::pipeline::{Control, OverlayMode, StageCapture, Stages, analyze_decoded};
use crate::report::{build_report, encode_png};

/// Arguments of `plantbranch analyze`.
#[derive(Debug, Clone, Args)]
pub struct AnalyzeArgs {
    /// The photo (JPEG, PNG, WebP, TIFF or BMP).
    pub image: PathBuf,
    /// Base parameter set: `paper` (the published method) or `default` (ours).
    #[arg(long, value_name = "paper|default")]
    pub preset: Option<String>,
    /// Override one parameter, e.g. `--set sigmas=1,2,4 --set min_area_px=80` (keys as in the API).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Write the overlay PNG here.
    #[arg(long, value_name = "OUT.png")]
    pub overlay: Option<PathBuf>,
    /// Write every stage into this directory: gray.npy, vesselness.npy, mask.png, filtered.png,
    /// overlay.png, and accumulator.npy, lines.png (model `lines`) or centreline.png, graph.json
    /// (model `skeleton`).
    #[arg(long, value_name = "DIR")]
    pub dump: Option<PathBuf>,
    /// Most pixels an image may have.
    #[arg(long, default_value_t = 40_000_000, env = "PLANTBRANCH_MAX_PIXELS")]
    pub max_pixels: u64,
}

/// Runs `analyze`; the error is the one-line message for stderr.
pub fn run_analyze(args: &AnalyzeArgs) -> Result<(), String> {
    let started = Instant::now();
    let mut pairs: Vec<(&str, RawValue)> = Vec::new();
    if let Some(p) = &args.preset {
        pairs.push(("preset", RawValue::Text(p)));
    }
    for item in &args.set {
        let (k, v) = item.split_once('=').ok_or_else(|| format!("--set expects KEY=VALUE, got `{item}`"))?;
        pairs.push((k.trim(), RawValue::Text(v)));
    }
    let mut options = params::options_from_pairs(pairs).map_err(|e| e.to_string())?;
    let wants_overlay = args.overlay.is_some() || args.dump.is_some();
    if wants_overlay {
        options.overlay_mode = OverlayMode::Inline;
    }
    let bytes = fs::read(&args.image).map_err(|e| format!("cannot read {}: {e}", args.image.display()))?;
    let t = Instant::now();
    // As the service: a large JPEG is decoded at reduced scale when the analysis and overlay allow.
    let decoded =
        decode_image_scaled(&bytes, &DecodeLimits { max_pixels: args.max_pixels }, required_long_side_px(&options))
            .map_err(|e| format!("{}: {e}", args.image.display()))?;
    let decode_time = t.elapsed();
    let capture = if args.dump.is_some() { StageCapture::Keep } else { StageCapture::Discard };
    let analysis = analyze_decoded(&decoded, &options, &Control { cancel: None, capture })
        .map_err(|e| format!("{}: {e}", args.image.display()))?;
    let overlay_png = analysis.overlay.as_ref().filter(|_| wants_overlay).map(encode_png);
    if let (Some(path), Some(png)) = (&args.overlay, &overlay_png) {
        fs::write(path, png).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    if let (Some(dir), Some(stages)) = (&args.dump, &analysis.stages) {
        write_dump(dir, stages, overlay_png.as_deref().unwrap_or_default())
            .map_err(|e| format!("cannot write the stage dump into {}: {e}", dir.display()))?;
    }
    let report = build_report(&analysis, &options, decode_time, decoded.orientation, None, started.elapsed());
    let json = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    // Not `println!`, which panics when the reader has gone (`plantbranch analyze … | head`).
    writeln!(std::io::stdout().lock(), "{json}").map_err(|e| format!("cannot write the analysis to stdout: {e}"))
}

/// Writes the stage files of DESIGN.md §3 into `dir` (created if missing).
pub fn write_dump(dir: &Path, stages: &Stages, overlay_png: &[u8]) -> std::io::Result<()> {
    fs::create_dir_all(dir)?;
    let npy = |name: &str| fs::File::create(dir.join(name)).map(BufWriter::new);
    let (w, h) = (stages.gray.width() as usize, stages.gray.height() as usize);
    write_npy(npy("gray.npy")?, &[h, w], stages.gray.as_raw())?;
    write_npy(npy("vesselness.npy")?, &[h, w], stages.vesselness.as_raw())?;
    if let Some(acc) = &stages.accumulator {
        write_npy(npy("accumulator.npy")?, &[acc.n_rho, acc.n_theta], &acc.votes)?;
    }
    let png_err = |e: image::ImageError| std::io::Error::other(e.to_string());
    stages.mask.save(dir.join("mask.png")).map_err(png_err)?;
    stages.filtered.save(dir.join("filtered.png")).map_err(png_err)?;
    if stages.accumulator.is_some() {
        draw_segments(&stages.filtered, &stages.segments).save(dir.join("lines.png")).map_err(png_err)?;
    }
    if let Some(centreline) = &stages.centreline {
        centreline.save(dir.join("centreline.png")).map_err(png_err)?;
    }
    if let Some(graph) = &stages.graph {
        fs::write(dir.join("graph.json"), graph_json(graph).to_string())?;
    }
    fs::write(dir.join("overlay.png"), overlay_png)
}

/// Arguments of `plantbranch healthcheck`: the container's `HEALTHCHECK` (minimal images have no
/// curl).
#[derive(Debug, Clone, Args)]
pub struct HealthcheckArgs {
    /// The service's address; an unspecified host (0.0.0.0, `[::]`) means this machine.
    #[arg(long, env = "PLANTBRANCH_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: String,
    /// Give up after this many milliseconds.
    #[arg(long, default_value_t = 2000)]
    pub timeout_ms: u64,
}

/// `GET /healthz` over plain HTTP/1.1; `Ok` when the service answers 200.
pub fn run_healthcheck(args: &HealthcheckArgs) -> Result<(), String> {
    use std::io::{Read, Write};
    use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
    use std::time::Duration;

    let mut addr: SocketAddr = args
        .addr
        .to_socket_addrs()
        .map_err(|e| format!("bad address {}: {e}", args.addr))?
        .next()
        .ok_or_else(|| format!("bad address {}", args.addr))?;
    if addr.ip().is_unspecified() {
        addr.set_ip(if addr.is_ipv4() { [127, 0, 0, 1].into() } else { std::net::Ipv6Addr::LOCALHOST.into() });
    }
    let timeout = Duration::from_millis(args.timeout_ms.max(1));
    let mut stream =
        TcpStream::connect_timeout(&addr, timeout).map_err(|e| format!("cannot connect to {addr}: {e}"))?;
    stream
        .set_read_timeout(Some(timeout))
        .and_then(|()| stream.set_write_timeout(Some(timeout)))
        .map_err(|e| e.to_string())?;
    let request = format!("GET /healthz HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    stream.write_all(request.as_bytes()).map_err(|e| format!("cannot send to {addr}: {e}"))?;
    let mut head = [0u8; 64];
    let n = stream.read(&mut head).map_err(|e| format!("no answer from {addr}: {e}"))?;
    let status_line = String::from_utf8_lossy(&head[..n]);
    let status = status_line.split_whitespace().nth(1).unwrap_or("?");
    if status == "200" { Ok(()) } else { Err(format!("{addr}/healthz answered {status}")) }
}

/// The skeleton graph as JSON for `--dump` (`graph.json`): nodes with their kind, position and
/// pixels, edges with their end nodes, length and pixel path; analysed-image pixels.
fn graph_json(graph: &SkeletonGraph) -> serde_json::Value {
    let nodes: Vec<serde_json::Value> = graph
        .nodes
        .iter()
        .enumerate()
        .map(|(id, n)| {
            let kind = match n.kind {
                NodeKind::Tip => "tip",
                NodeKind::Junction => "junction",
                NodeKind::Loop => "loop",
            };
            serde_json::json!({"id": id, "kind": kind, "x": n.position.x, "y": n.position.y, "pixels": n.pixels})
        })
        .collect();
    let edges: Vec<serde_json::Value> = graph
        .edges
        .iter()
        .map(|e| serde_json::json!({"from": e.from, "to": e.to, "length_px": e.length_px(), "pixels": e.pixels}))
        .collect();
    serde_json::json!({"nodes": nodes, "edges": edges})
}
