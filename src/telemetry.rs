//! Logs and metrics: the `tracing` subscriber (text or JSON lines) and the Prometheus registry
//! behind `GET /metrics`.
//!
//! Each [`Metrics`] owns its own recorder (no global one), so several services in one process —
//! the integration tests — count separately.

use std::time::Duration;

use metrics::{Unit, counter, describe_counter, describe_gauge, describe_histogram, gauge, histogram};
use metrics_exporter_prometheus::{PrometheusBuilder, PrometheusRecorder};
use tracing_subscriber::EnvFilter;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;

use crate::config::LogFormat;
use crate::pipeline::StageTimings;

/// Installs the global `tracing` subscriber writing to stdout; the level comes from `RUST_LOG`
/// (default `info`). A second call is a no-op.
pub fn init_tracing(format: LogFormat) {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let registry = tracing_subscriber::registry().with(filter);
    let result = match format {
        LogFormat::Text => registry.with(tracing_subscriber::fmt::layer()).try_init(),
        LogFormat::Json => registry
            .with(tracing_subscriber::fmt::layer().json().flatten_event(true).with_current_span(false))
            .try_init(),
    };
    // Already initialised (tests build many services in one process): keep the first.
    drop(result);
}

/// Histogram buckets for durations, seconds: 1 ms to 30 s.
const DURATION_BUCKETS_S: [f64; 14] =
    [0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0];

/// Why a request was refused before or instead of being analysed (`plantbranch_rejected_total`'s
/// `reason` label).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// No admission permit free.
    Overloaded,
    /// The analysis outlived the timeout.
    Timeout,
    /// The body exceeded the limit.
    BodyTooLarge,
    /// The body did not arrive within the body timeout.
    BodyTimeout,
}

impl Rejection {
    fn as_str(self) -> &'static str {
        match self {
            Rejection::Overloaded => "overloaded",
            Rejection::Timeout => "timeout",
            Rejection::BodyTooLarge => "body_too_large",
            Rejection::BodyTimeout => "body_timeout",
        }
    }
}

/// The service's metrics, rendered in the Prometheus text format.
#[derive(Debug)]
pub struct Metrics {
    recorder: PrometheusRecorder,
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics::new()
    }
}

impl Metrics {
    /// A fresh registry with every metric described.
    pub fn new() -> Metrics {
        let recorder = PrometheusBuilder::new()
            .set_buckets(&DURATION_BUCKETS_S)
            .expect("the bucket list is not empty")
            .build_recorder();
        metrics::with_local_recorder(&recorder, || {
            describe_counter!("plantbranch_http_requests_total", "HTTP requests answered, by route, method and status");
            describe_histogram!(
                "plantbranch_http_request_duration_seconds",
                Unit::Seconds,
                "HTTP request latency, by route"
            );
            describe_histogram!(
                "plantbranch_stage_duration_seconds",
                Unit::Seconds,
                "Pipeline stage durations, by stage"
            );
            describe_gauge!("plantbranch_queue_depth", "Analyses admitted and waiting for a CPU worker");
            describe_gauge!(
                "plantbranch_admission_waiting",
                "Requests waiting for an analysis slot (up to the admission wait)"
            );
            describe_counter!("plantbranch_rejected_total", "Requests refused, by reason");
            describe_gauge!("plantbranch_connections_open", "Connections being served");
            describe_counter!(
                "plantbranch_connections_refused_total",
                "Connections closed unread because --max-connections were open"
            );
            gauge!("plantbranch_connections_open").set(0.0);
            describe_gauge!("plantbranch_pixels_in_flight", "Budget pixels held by the analyses in flight");
            describe_gauge!("plantbranch_pixel_budget", "The pixel budget of the analyses in flight (--pixel-budget)");
            gauge!("plantbranch_pixels_in_flight").set(0.0);
            counter!("plantbranch_connections_refused_total").increment(0);
            gauge!("plantbranch_queue_depth").set(0.0);
            gauge!("plantbranch_admission_waiting").set(0.0);
            // Every reason from the start, so rates work before the first refusal.
            for reason in [Rejection::Overloaded, Rejection::Timeout, Rejection::BodyTooLarge, Rejection::BodyTimeout] {
                counter!("plantbranch_rejected_total", "reason" => reason.as_str()).increment(0);
            }
        });
        Metrics { recorder }
    }

    /// Counts one answered request and its latency. `route` is the matched route template.
    pub fn record_request(&self, route: &str, method: &str, status: u16, latency: Duration) {
        metrics::with_local_recorder(&self.recorder, || {
            let (route, method, status) = (route.to_string(), method.to_string(), status.to_string());
            counter!("plantbranch_http_requests_total", "route" => route.clone(), "method" => method, "status" => status)
                .increment(1);
            histogram!("plantbranch_http_request_duration_seconds", "route" => route).record(latency.as_secs_f64());
        });
    }

    /// Records the stage durations of one analysis (`decode` and `encode` are the service's own).
    pub fn record_stages(&self, decode: Duration, timings: &StageTimings, encode: Duration) {
        let stages = [
            ("decode", decode),
            ("vesselness", timings.vesselness),
            ("threshold", timings.threshold),
            ("size_filter", timings.size_filter),
            ("hough", timings.hough),
            ("branches", timings.branches),
            ("overlay", timings.overlay),
            ("encode", encode),
        ];
        metrics::with_local_recorder(&self.recorder, || {
            for (stage, d) in stages {
                histogram!("plantbranch_stage_duration_seconds", "stage" => stage).record(d.as_secs_f64());
            }
        });
    }

    /// One more analysis waits for a worker. (Increments and decrements, not `set`: they come from
    /// different threads, and only these commute.)
    pub fn queue_entered(&self) {
        metrics::with_local_recorder(&self.recorder, || gauge!("plantbranch_queue_depth").increment(1.0));
    }

    /// One analysis stopped waiting: a worker took it.
    pub fn queue_left(&self) {
        metrics::with_local_recorder(&self.recorder, || gauge!("plantbranch_queue_depth").decrement(1.0));
    }

    /// One more request waits for an admission slot.
    pub fn admission_wait_started(&self) {
        metrics::with_local_recorder(&self.recorder, || gauge!("plantbranch_admission_waiting").increment(1.0));
    }

    /// One request stopped waiting for a slot: it got one, its wait ran out, or its client left.
    pub fn admission_wait_ended(&self) {
        metrics::with_local_recorder(&self.recorder, || gauge!("plantbranch_admission_waiting").decrement(1.0));
    }

    /// One more connection is served.
    pub fn connection_opened(&self) {
        metrics::with_local_recorder(&self.recorder, || gauge!("plantbranch_connections_open").increment(1.0));
    }

    /// One served connection has closed.
    pub fn connection_closed(&self) {
        metrics::with_local_recorder(&self.recorder, || gauge!("plantbranch_connections_open").decrement(1.0));
    }

    /// Counts one connection refused at the connection bound.
    pub fn connection_refused(&self) {
        metrics::with_local_recorder(&self.recorder, || counter!("plantbranch_connections_refused_total").increment(1));
    }

    /// Records the pixel budget.
    pub fn set_pixel_budget(&self, pixels: u64) {
        metrics::with_local_recorder(&self.recorder, || gauge!("plantbranch_pixel_budget").set(pixels as f64));
    }

    /// An analysis reserved `pixels` of the budget.
    pub fn pixels_reserved(&self, pixels: u64) {
        metrics::with_local_recorder(&self.recorder, || {
            gauge!("plantbranch_pixels_in_flight").increment(pixels as f64)
        });
    }

    /// An analysis gave `pixels` of the budget back.
    pub fn pixels_released(&self, pixels: u64) {
        metrics::with_local_recorder(&self.recorder, || {
            gauge!("plantbranch_pixels_in_flight").decrement(pixels as f64)
        });
    }

    /// Counts one refused request.
    pub fn record_rejection(&self, reason: Rejection) {
        metrics::with_local_recorder(&self.recorder, || {
            counter!("plantbranch_rejected_total", "reason" => reason.as_str()).increment(1);
        });
    }

    /// The Prometheus text exposition of every metric.
    pub fn render(&self) -> String {
        self.recorder.handle().render()
    }

    /// Drains histogram samples into their buckets; call periodically.
    pub fn run_upkeep(&self) {
        self.recorder.handle().run_upkeep();
    }
}
