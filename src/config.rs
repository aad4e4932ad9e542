//! Service configuration: `plantbranch serve` flags, each also read from a `PLANTBRANCH_*`
//! environment variable (DESIGN.md §2 limits).
//!
//! [`ServeArgs`] is what the command line says; [`Config`] is the resolved settings, grouped by
//! concern (server, limits, pool, log, CORS, API keys).

use std::fmt;
use std::net::SocketAddr;
use std::num::NonZeroUsize;
use std::time::Duration;

use clap::{Args, ValueEnum};

use crate::pipeline::Model;

/// Flags of `plantbranch serve` (also the binary's default with no subcommand).
#[derive(Debug, Clone, Args)]
pub struct ServeArgs {
    /// Address to listen on; port 0 picks a free port (the bound address is logged).
    #[arg(long, env = "PLANTBRANCH_ADDR", default_value = "0.0.0.0:8080")]
    pub addr: SocketAddr,
    /// Largest request body accepted, bytes (larger bodies get 413).
    #[arg(long, env = "PLANTBRANCH_MAX_BODY_BYTES", default_value_t = 20 * 1024 * 1024)]
    pub max_body_bytes: usize,
    /// Most pixels (width × height) an upload may declare, checked before decoding (larger gets 422).
    #[arg(long, env = "PLANTBRANCH_MAX_PIXELS", default_value_t = 40_000_000)]
    pub max_pixels: u64,
    /// Analyses running at once, each on its own CPU worker thread [default: the number of cores].
    #[arg(long, env = "PLANTBRANCH_WORKERS", value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub workers: Option<u32>,
    /// Analyses admitted to wait for a worker beyond those running; more get 503 [default: 2 × workers].
    #[arg(long, env = "PLANTBRANCH_QUEUE", value_parser = clap::value_parser!(u32).range(0..=65536))]
    pub queue: Option<u32>,
    /// Longest a request that finds every analysis slot taken waits for one to free before its 503,
    /// milliseconds (0: refuse at once). Nothing of its body is read while it waits. The wait lets
    /// a request in when a slot frees meanwhile, and paces clients that retry the moment they are
    /// refused, whose refusals would otherwise take the CPU from the analyses.
    #[arg(long, env = "PLANTBRANCH_ADMISSION_WAIT_MS", default_value_t = 50,
          value_parser = clap::value_parser!(u64).range(0..=60_000))]
    pub admission_wait_ms: u64,
    /// Longest an analysis may take, queueing included, milliseconds (then 504).
    #[arg(long, env = "PLANTBRANCH_TIMEOUT_MS", default_value_t = 30_000,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub timeout_ms: u64,
    /// Longest the upload of one request body may take, milliseconds (then 408 and the connection is
    /// closed): a client trickling bytes holds no memory or analysis slot beyond it. The default
    /// leaves a 12 MP photo (~5 MB) a minute on a ~1 Mbit/s field uplink.
    #[arg(long, env = "PLANTBRANCH_BODY_TIMEOUT_MS", default_value_t = 60_000,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub body_timeout_ms: u64,
    /// Longest a connection may take to send a request's headers, milliseconds, counted from the
    /// moment the server waits for them (so an idle keep-alive connection is closed after it too):
    /// a client trickling its headers holds a connection no longer than this. Headers are well under
    /// a kilobyte: milliseconds even on a slow field uplink.
    #[arg(long, env = "PLANTBRANCH_HEADER_TIMEOUT_MS", default_value_t = 10_000,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub header_timeout_ms: u64,
    /// Most connections served at once. A connection beyond it is refused: closed as soon as it is
    /// accepted, before anything of it is read (a load balancer retries it elsewhere; the page's
    /// queue retries with backoff). Each open connection may hold up to ~400 KiB of hyper's read
    /// buffer, so this bounds that memory too.
    #[arg(long, env = "PLANTBRANCH_MAX_CONNECTIONS", default_value_t = 256,
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub max_connections: u32,
    /// The memory the process may use, bytes: the pixel budget and the admitted bodies are derived
    /// from it (README, Deployment) [default: the cgroup's memory limit, else the machine's memory].
    #[arg(long, env = "PLANTBRANCH_MEMORY_BYTES", value_parser = clap::value_parser!(u64).range(1..))]
    pub memory_bytes: Option<u64>,
    /// Most pixels the analyses in flight may hold together, whatever `--workers` says; an analysis
    /// of an upload at full resolution counts its pixels 3 times (it holds about 3 times the bytes of
    /// one analysed on a downscaled copy). Read from each upload's header before it is decoded; an
    /// upload waits for its pixels, within `--timeout-ms`, then gets 503
    /// [default: derived from --memory-bytes].
    #[arg(long, env = "PLANTBRANCH_PIXEL_BUDGET", value_parser = clap::value_parser!(u64).range(1..))]
    pub pixel_budget: Option<u64>,
    /// Log line format: `text` for people, `json` for log collectors. Filter with `RUST_LOG`.
    #[arg(long, env = "PLANTBRANCH_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    /// Browser origins allowed to call the API from other sites (CORS): comma-separated exact
    /// origins such as `https://dash.example.org`, or `*` for any. Empty (the default): no CORS headers.
    #[arg(long, env = "PLANTBRANCH_CORS_ORIGINS", default_value = "", hide_default_value = true,
          value_parser = parse_cors_origins)]
    pub cors_origins: CorsOrigins,
    /// API keys, comma-separated: when set, `/v1/*` requires `Authorization: Bearer <key>` (else 401).
    /// Empty (the default): the API is open. Health, metrics, docs and the page are always open.
    #[arg(long, env = "PLANTBRANCH_API_KEYS", default_value = "", hide_default_value = true,
          hide_env_values = true, value_parser = parse_api_keys)]
    pub api_keys: ApiKeys,
}

/// Which browser origins may call the API (CORS).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum CorsOrigins {
    /// No CORS headers at all: only same-origin pages (such as `GET /`) can read answers.
    #[default]
    Disabled,
    /// Any origin (`Access-Control-Allow-Origin: *`).
    Any,
    /// These exact origins (`scheme://host[:port]`, no path).
    List(Vec<String>),
}

/// Parses `--cors-origins`: empty, `*`, or comma-separated `scheme://host[:port]` origins.
pub fn parse_cors_origins(text: &str) -> Result<CorsOrigins, String> {
    let items: Vec<&str> = text.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    if items.is_empty() {
        return Ok(CorsOrigins::Disabled);
    }
    if items == ["*"] {
        return Ok(CorsOrigins::Any);
    }
    let mut origins = Vec::with_capacity(items.len());
    for item in items {
        let rest = item.strip_prefix("https://").or_else(|| item.strip_prefix("http://"));
        let valid = rest.is_some_and(|host| {
            !host.is_empty() && host.bytes().all(|b| b.is_ascii_alphanumeric() || b"-.:[]".contains(&b))
        });
        if !valid {
            return Err(format!(
                "`{item}` is not an origin: expected `*` or `http(s)://host[:port]` without a path, comma-separated"
            ));
        }
        origins.push(item.to_string());
    }
    Ok(CorsOrigins::List(origins))
}

/// The accepted API keys; empty means the API is open. `Debug` never shows the keys.
#[derive(Clone, Default, PartialEq, Eq)]
pub struct ApiKeys(Vec<String>);

impl ApiKeys {
    /// Keys from a list; blank entries are dropped.
    pub fn new<S: Into<String>>(keys: impl IntoIterator<Item = S>) -> ApiKeys {
        ApiKeys(keys.into_iter().map(Into::into).filter(|k: &String| !k.trim().is_empty()).collect())
    }

    /// Whether keys are required.
    pub fn is_enabled(&self) -> bool {
        !self.0.is_empty()
    }

    /// Whether `candidate` is one of the keys. Every key is compared in full, in time that depends
    /// only on the lengths, so the answer's timing does not tell how much of a guess was right.
    pub fn accepts(&self, candidate: &str) -> bool {
        let mut found = false;
        for key in &self.0 {
            found |= constant_time_eq(key.as_bytes(), candidate.as_bytes());
        }
        found
    }
}

impl fmt::Debug for ApiKeys {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ApiKeys({} redacted)", self.0.len())
    }
}

/// `a == b` without an early exit on the first differing byte.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    let mut diff = u8::from(a.len() != b.len());
    for i in 0..a.len().max(b.len()) {
        let x = a.get(i).copied().unwrap_or(0);
        let y = b.get(i).copied().unwrap_or(0);
        diff |= std::hint::black_box(x ^ y);
    }
    diff == 0
}

/// Parses `--api-keys`: comma-separated keys (surrounding spaces dropped); empty means open.
///
/// Never fails: clap would print the rejected value, and a key must not appear in any message.
pub fn parse_api_keys(text: &str) -> Result<ApiKeys, std::convert::Infallible> {
    Ok(ApiKeys::new(text.split(',').map(str::trim)))
}

/// How log lines are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object a line.
    Json,
}

/// The resolved service settings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Config {
    /// Where to listen.
    pub server: ServerConfig,
    /// Per-request limits.
    pub limits: LimitsConfig,
    /// The CPU pool and its admission queue.
    pub pool: PoolConfig,
    /// Logging.
    pub log: LogConfig,
    /// Browser origins allowed to call the API.
    pub cors: CorsOrigins,
    /// API keys required on `/v1/*` (empty: open).
    pub api_keys: ApiKeys,
    /// The memory the process may use and the pixel budget, as configured.
    pub memory: MemoryConfig,
}

/// The memory settings as configured; [`MemoryPlan::derive`] turns them into bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryConfig {
    /// The memory the process may use, bytes (`None`: [`process_memory_limit`]).
    pub memory_bytes: Option<u64>,
    /// The pixel budget (`None`: derived from the memory).
    pub pixel_budget: Option<u64>,
}

const MIB: u64 = 1 << 20;

/// Memory for what does not scale with the requests: the runtime, code and data pages, thread stacks,
/// allocator slack (the idle service is ~20 MiB resident; the rest is margin).
pub const RESERVE_BYTES: u64 = 96 * MIB;

/// The most of hyper's read buffer one connection may hold (its default `max_buf_size`).
pub const CONNECTION_BYTES: u64 = 8192 + 4096 * 100;

/// Copies of a body held while it is read (the chunks, then one contiguous buffer).
pub const BODY_COPIES: u64 = 2;

/// Bytes one budget pixel stands for at the peak of an analysis: the decoder's buffer (up to 4 bytes
/// a pixel for 8-bit RGBA, 3 for RGB), the RGB copy when the decoder's differs, and the grey and
/// downscaled copies (measured: README, Deployment). 16-bit images count their pixels twice.
pub const BYTES_PER_BUDGET_PIXEL: u64 = 8;

/// How many times its pixels an analysis at full resolution (`max_side_px = 0`, or an upload already
/// within it) counts, by model: the peak of one is (measured, `plantbranch analyze --preset paper`
/// on 40 MP under `/usr/bin/time -v`) 464 MB for a PNG and 557 MB for a progressive JPEG with the
/// line model — 11.6 and 13.9 MB a megapixel, under 2 × 8 — and 913 MB (22.8 MB a megapixel,
/// under 3 × 8) with the skeleton model, whose graph and width maps are full size too (955 MB,
/// 23.9 MB a megapixel, for a 4590×8700 PNG upscale of `original_image.jpg`, 2026-12-23).
pub fn full_resolution_weight(model: Model) -> u64 {
    match model {
        Model::Lines => 2,
        Model::Skeleton => 3,
    }
}

/// The heaviest [`full_resolution_weight`]: what the largest upload allowed may weigh.
pub const MAX_FULL_RESOLUTION_WEIGHT: u64 = 3;

/// The bounds derived from the memory the process may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryPlan {
    /// The memory the process may use, bytes.
    pub memory_bytes: u64,
    /// Requests admitted at once (running and queued), each buffering at most
    /// [`BODY_COPIES`] × the body limit: `workers + queue`, fewer when their bodies would take more
    /// than half the memory left after the reserve and the connections.
    pub slots: usize,
    /// Most budget pixels the analyses in flight hold together.
    pub pixel_budget: u64,
}

impl MemoryPlan {
    /// Shares `config`'s memory out: [`RESERVE_BYTES`], then [`CONNECTION_BYTES`] a connection, then
    /// the admitted bodies (at most half of the rest), then the pixel budget (what is left, at
    /// [`BYTES_PER_BUDGET_PIXEL`] a pixel) unless `--pixel-budget` sets it.
    pub fn derive(config: &Config) -> MemoryPlan {
        let memory_bytes = config.memory.memory_bytes.unwrap_or_else(process_memory_limit);
        let connections = config.server.max_connections as u64 * CONNECTION_BYTES;
        let free = memory_bytes.saturating_sub(RESERVE_BYTES).saturating_sub(connections);
        let per_slot = (BODY_COPIES * config.limits.max_body_bytes as u64).max(1);
        let affordable = usize::try_from(free / 2 / per_slot).unwrap_or(usize::MAX);
        let slots = (config.pool.workers + config.pool.queue).min(affordable).max(1);
        let bodies = slots as u64 * per_slot;
        let pixel_budget =
            config.memory.pixel_budget.unwrap_or_else(|| (free.saturating_sub(bodies) / BYTES_PER_BUDGET_PIXEL).max(1));
        MemoryPlan { memory_bytes, slots, pixel_budget }
    }

    /// The peak resident memory this plan allows, bytes: the reserve, the connections, the admitted
    /// bodies and the pixel budget.
    pub fn bound_bytes(&self, config: &Config) -> u64 {
        RESERVE_BYTES
            + config.server.max_connections as u64 * CONNECTION_BYTES
            + self.slots as u64 * BODY_COPIES * config.limits.max_body_bytes as u64
            + self.pixel_budget * BYTES_PER_BUDGET_PIXEL
    }
}

/// The memory this process may use, bytes: the cgroup's limit (v2 `memory.max`, v1
/// `memory.limit_in_bytes`) when one is set, else the machine's memory (`MemTotal`), else 1 GiB.
pub fn process_memory_limit() -> u64 {
    let read = |path: &str| std::fs::read_to_string(path).ok();
    let cgroup = [read("/sys/fs/cgroup/memory.max"), read("/sys/fs/cgroup/memory/memory.limit_in_bytes")]
        .into_iter()
        .flatten()
        // "max" (v2) or a huge page-rounded number (v1) mean no limit.
        .filter_map(|text| text.trim().parse::<u64>().ok())
        .filter(|&limit| limit < 1 << 60)
        .min();
    let total = read("/proc/meminfo").and_then(|text| {
        let line = text.lines().find(|l| l.starts_with("MemTotal:"))?.to_string();
        line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kib| kib * 1024)
    });
    match (cgroup, total) {
        (Some(c), Some(t)) => c.min(t),
        (Some(c), None) => c,
        (None, Some(t)) => t,
        (None, None) => 1 << 30,
    }
}

/// Where to listen.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServerConfig {
    /// Listening address; port 0 picks a free port.
    pub addr: SocketAddr,
    /// Most connections served at once; more are refused (closed unread).
    pub max_connections: usize,
}

/// Per-request limits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LimitsConfig {
    /// Largest request body, bytes.
    pub max_body_bytes: usize,
    /// Most pixels an upload may declare.
    pub max_pixels: u64,
    /// Longest an analysis may take, queueing included.
    pub timeout: Duration,
    /// Longest the request body's upload may take.
    pub body_timeout: Duration,
    /// Longest a connection may take to send a request's headers (and stay idle between requests).
    pub header_timeout: Duration,
}

/// The CPU pool and its admission queue.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PoolConfig {
    /// Analyses running at once (worker threads), ≥ 1.
    pub workers: usize,
    /// Analyses waiting for a worker beyond `workers`; more are refused with 503.
    pub queue: usize,
    /// Longest a request waits for a free slot (`workers + queue`) before it is refused; zero
    /// refuses at once.
    pub admission_wait: Duration,
}

/// Logging.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogConfig {
    /// Line format.
    pub format: LogFormat,
}

impl From<ServeArgs> for Config {
    fn from(args: ServeArgs) -> Self {
        let workers = match args.workers {
            Some(n) => n as usize,
            None => std::thread::available_parallelism().map_or(1, NonZeroUsize::get),
        };
        let queue = args.queue.map_or(2 * workers, |q| q as usize);
        Config {
            server: ServerConfig { addr: args.addr, max_connections: args.max_connections as usize },
            limits: LimitsConfig {
                max_body_bytes: args.max_body_bytes,
                max_pixels: args.max_pixels,
                timeout: Duration::from_millis(args.timeout_ms),
                body_timeout: Duration::from_millis(args.body_timeout_ms),
                header_timeout: Duration::from_millis(args.header_timeout_ms),
            },
            pool: PoolConfig { workers, queue, admission_wait: Duration::from_millis(args.admission_wait_ms) },
            log: LogConfig { format: args.log_format },
            cors: args.cors_origins,
            api_keys: args.api_keys,
            memory: MemoryConfig { memory_bytes: args.memory_bytes, pixel_budget: args.pixel_budget },
        }
    }
}

impl Default for Config {
    /// The values of `plantbranch serve` with no flags and no environment variables.
    fn default() -> Self {
        Config::from(ServeArgs {
            addr: SocketAddr::from(([0, 0, 0, 0], 8080)),
            max_body_bytes: 20 * 1024 * 1024,
            max_pixels: 40_000_000,
            workers: None,
            queue: None,
            admission_wait_ms: 50,
            timeout_ms: 30_000,
            body_timeout_ms: 60_000,
            header_timeout_ms: 10_000,
            max_connections: 256,
            memory_bytes: None,
            pixel_budget: None,
            log_format: LogFormat::Text,
            cors_origins: CorsOrigins::Disabled,
            api_keys: ApiKeys::default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Debug, Parser)]
    struct Probe {
        #[command(flatten)]
        serve: ServeArgs,
    }

    #[test]
    fn defaults_match_the_design() {
        let parsed = Config::from(Probe::parse_from(["plantbranch"]).serve);
        let default = Config::default();
        // The environment of the test run may set PLANTBRANCH_*; compare only when it does not.
        if std::env::vars().all(|(k, _)| !k.starts_with("PLANTBRANCH_")) {
            assert_eq!(parsed, default);
        }
        assert_eq!(default.server.addr.to_string(), "0.0.0.0:8080");
        assert_eq!(default.server.max_connections, 256);
        assert_eq!(default.limits.max_body_bytes, 20 << 20);
        assert_eq!(default.limits.max_pixels, 40_000_000);
        assert_eq!(default.limits.timeout, Duration::from_secs(30));
        assert_eq!(default.limits.body_timeout, Duration::from_secs(60));
        assert_eq!(default.limits.header_timeout, Duration::from_secs(10));
        assert_eq!(default.pool.queue, 2 * default.pool.workers);
        assert_eq!(default.pool.admission_wait, Duration::from_millis(50));
    }

    #[test]
    fn flags_override() {
        let args = Probe::parse_from([
            "plantbranch",
            "--addr",
            "127.0.0.1:0",
            "--workers",
            "3",
            "--queue",
            "0",
            "--admission-wait-ms",
            "0",
            "--timeout-ms",
            "5",
            "--body-timeout-ms",
            "250",
            "--header-timeout-ms",
            "300",
            "--log-format",
            "json",
            "--max-connections",
            "7",
        ]);
        let c = Config::from(args.serve);
        assert_eq!(c.pool, PoolConfig { workers: 3, queue: 0, admission_wait: Duration::ZERO });
        assert_eq!(c.limits.timeout, Duration::from_millis(5));
        assert_eq!(c.limits.body_timeout, Duration::from_millis(250));
        assert_eq!(c.limits.header_timeout, Duration::from_millis(300));
        assert_eq!(c.log.format, LogFormat::Json);
        assert_eq!(c.server.max_connections, 7);
        assert!(Probe::try_parse_from(["plantbranch", "--max-connections", "0"]).is_err());
        assert!(Probe::try_parse_from(["plantbranch", "--workers", "0"]).is_err());
        assert!(Probe::try_parse_from(["plantbranch", "--body-timeout-ms", "0"]).is_err());
        assert!(Probe::try_parse_from(["plantbranch", "--header-timeout-ms", "0"]).is_err());
        assert!(Probe::try_parse_from(["plantbranch", "--admission-wait-ms", "60001"]).is_err());
    }

    #[test]
    fn the_memory_plan_bounds_bodies_and_pixels_whatever_the_workers() {
        let mut config = Config::default();
        config.memory.memory_bytes = Some(1536 * MIB);
        config.pool.workers = 2;
        config.pool.queue = 4;
        let plan = MemoryPlan::derive(&config);
        // The manifests: 1536 MiB, 2 workers + 4 queued, 20 MiB bodies, 256 connections.
        assert_eq!(plan.slots, 6);
        assert!(plan.bound_bytes(&config) <= 1536 * MIB, "{plan:?}");
        assert!(plan.pixel_budget >= 2 * 40_000_000, "two 40 MP analyses fit: {plan:?}");
        config.pool.workers = 16;
        config.pool.queue = 32;
        let many = MemoryPlan::derive(&config);
        assert!(many.slots < 48 && many.slots >= 1, "{many:?}");
        assert!(many.bound_bytes(&config) <= 1536 * MIB, "{many:?}");
        // An explicit budget is kept; the slots still fit the memory.
        config.memory.pixel_budget = Some(1000);
        assert_eq!(MemoryPlan::derive(&config).pixel_budget, 1000);
        assert!(process_memory_limit() > 0);
        let args = Probe::parse_from(["plantbranch", "--memory-bytes", "1000000", "--pixel-budget", "5"]);
        let c = Config::from(args.serve);
        assert_eq!(c.memory, MemoryConfig { memory_bytes: Some(1_000_000), pixel_budget: Some(5) });
    }

    #[test]
    fn a_full_resolution_analysis_weighs_by_its_model() {
        use crate::http::state::analysis_weight_px;
        use crate::pipeline::decode::ImageHeader;
        use crate::pipeline::{Options, Preset};
        let header = ImageHeader { format: image::ImageFormat::Png, width: 8000, height: 5000, sixteen_bit: false };
        let weight = |preset, model| analysis_weight_px(&header, &Options::preset_for(preset, model));
        assert_eq!(weight(Preset::Default, Model::Lines), 40_000_000);
        assert_eq!(weight(Preset::Default, Model::Skeleton), 40_000_000);
        assert_eq!(weight(Preset::Paper, Model::Lines), 80_000_000);
        assert_eq!(weight(Preset::Paper, Model::Skeleton), 120_000_000);
        let heaviest = [Model::Lines, Model::Skeleton].map(full_resolution_weight).into_iter().max();
        assert_eq!(heaviest, Some(MAX_FULL_RESOLUTION_WEIGHT));
        // The manifests' budget (1536 MiB) holds a `paper` line analysis of 40 MP beside a `default` one.
        let mut config = Config::default();
        config.memory.memory_bytes = Some(1536 * MIB);
        config.pool.workers = 2;
        config.pool.queue = 4;
        let plan = MemoryPlan::derive(&config);
        assert!(plan.pixel_budget >= 80_000_000 + 40_000_000, "{plan:?}");
    }

    #[test]
    fn cors_origins_parse() {
        assert_eq!(parse_cors_origins(""), Ok(CorsOrigins::Disabled));
        assert_eq!(parse_cors_origins(" , "), Ok(CorsOrigins::Disabled));
        assert_eq!(parse_cors_origins("*"), Ok(CorsOrigins::Any));
        assert_eq!(
            parse_cors_origins("https://a.example, http://localhost:3000"),
            Ok(CorsOrigins::List(vec!["https://a.example".into(), "http://localhost:3000".into()]))
        );
        for bad in ["a.example", "https://a.example/", "https://a.example/path", "*,https://a.example", "ftp://x"] {
            assert!(parse_cors_origins(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn api_keys_parse_compare_and_stay_secret() {
        let keys = parse_api_keys(" k1 ,k2,, ").unwrap();
        assert!(keys.is_enabled());
        assert!(keys.accepts("k1") && keys.accepts("k2"));
        for wrong in ["", "k", "k1 ", "k3", "k1k2"] {
            assert!(!keys.accepts(wrong), "{wrong:?}");
        }
        assert_eq!(format!("{keys:?}"), "ApiKeys(2 redacted)");
        assert!(!format!("{:?}", Config { api_keys: keys, ..Config::default() }).contains("k1"));
        assert!(!parse_api_keys("").unwrap().is_enabled());
        let args = Probe::parse_from(["plantbranch", "--api-keys", "a,b", "--cors-origins", "*"]);
        let c = Config::from(args.serve);
        assert!(c.api_keys.accepts("b"));
        assert_eq!(c.cors, CorsOrigins::Any);
    }
}
