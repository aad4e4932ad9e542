//! Service configuration: `plantbranch serve` flags, each also read from a `PLANTBRANCH_*`
//! environment variable (DESIGN.md §2 limits).
//!
//! [`ServeArgs`] is what the command line says; [`Config`] is the resolved settings, grouped by
//! concern so later groups (CORS origins, API keys) slot in beside the others.

use std::net::SocketAddr;
use std::num::NonZeroUsize;
use std::time::Duration;

use clap::{Args, ValueEnum};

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
    /// Longest an analysis may take, queueing included, milliseconds (then 504).
    #[arg(long, env = "PLANTBRANCH_TIMEOUT_MS", default_value_t = 30_000,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub timeout_ms: u64,
    /// Log line format: `text` for people, `json` for log collectors. Filter with `RUST_LOG`.
    #[arg(long, env = "PLANTBRANCH_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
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
}

/// Where to listen.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServerConfig {
    /// Listening address; port 0 picks a free port.
    pub addr: SocketAddr,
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
}

/// The CPU pool and its admission queue.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PoolConfig {
    /// Analyses running at once (worker threads), ≥ 1.
    pub workers: usize,
    /// Analyses waiting for a worker beyond `workers`; more are refused with 503.
    pub queue: usize,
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
            server: ServerConfig { addr: args.addr },
            limits: LimitsConfig {
                max_body_bytes: args.max_body_bytes,
                max_pixels: args.max_pixels,
                timeout: Duration::from_millis(args.timeout_ms),
            },
            pool: PoolConfig { workers, queue },
            log: LogConfig { format: args.log_format },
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
            timeout_ms: 30_000,
            log_format: LogFormat::Text,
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
        assert_eq!(default.limits.max_body_bytes, 20 << 20);
        assert_eq!(default.limits.max_pixels, 40_000_000);
        assert_eq!(default.limits.timeout, Duration::from_secs(30));
        assert_eq!(default.pool.queue, 2 * default.pool.workers);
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
            "--timeout-ms",
            "5",
            "--log-format",
            "json",
        ]);
        let c = Config::from(args.serve);
        assert_eq!(c.pool, PoolConfig { workers: 3, queue: 0 });
        assert_eq!(c.limits.timeout, Duration::from_millis(5));
        assert_eq!(c.log.format, LogFormat::Json);
        assert!(Probe::try_parse_from(["plantbranch", "--workers", "0"]).is_err());
    }
}
