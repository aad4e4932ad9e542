//! Building and running the service: [`Application::build`] binds the listener,
//! [`Application::port`] tells which port it got, [`Application::run_until_stopped`] serves until
//! SIGTERM or SIGINT; [`run`] takes the listener and the shutdown signal injected.
//!
//! Shutdown is graceful: readiness flips to 503 at once, no new connections are accepted,
//! in-flight requests finish, then `run` returns.
//!
//! Connections are served by hyper's HTTP/1 server directly rather than through `axum::serve`,
//! which gives hyper no timer, so hyper's header read timeout was not in force: a client
//! trickling its request headers (slowloris) held its connection and task for as long as it
//! liked. Here every connection has [`crate::config::LimitsConfig::header_timeout`] to send each
//! request's headers (the wait for the next request on a kept-alive connection included).

use std::future::Future;
use std::net::SocketAddr;
use std::pin::pin;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::body::Body;
use axum::serve::Listener;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};
use tower::ServiceExt;

use crate::config::Config;
use crate::http::{self, state::AppState};
use crate::telemetry::Metrics;

/// A bound, not yet running service.
#[derive(Debug)]
pub struct Application {
    listener: TcpListener,
    addr: SocketAddr,
    state: AppState,
}

impl Application {
    /// Binds `config.server.addr` (port 0 picks a free port) and starts the CPU pool.
    pub async fn build(config: Config) -> std::io::Result<Application> {
        let listener = TcpListener::bind(config.server.addr).await?;
        let addr = listener.local_addr()?;
        let state = AppState::new(config)?;
        Ok(Application { listener, addr, state })
    }

    /// The bound port.
    pub fn port(&self) -> u16 {
        self.addr.port()
    }

    /// The bound address.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The shared state (limits, admission, metrics).
    pub fn state(&self) -> &AppState {
        &self.state
    }

    /// Serves until SIGTERM or SIGINT, then drains.
    pub async fn run_until_stopped(self) -> std::io::Result<()> {
        self.run_until(shutdown_signal()).await
    }

    /// Serves until `shutdown` completes, then drains.
    pub async fn run_until(self, shutdown: impl Future<Output = ()> + Send + 'static) -> std::io::Result<()> {
        run(self.listener, self.state, shutdown).await
    }
}

/// Serves [`http::app`] on `listener` until `shutdown` completes; then readiness answers 503,
/// in-flight requests finish and the function returns.
pub async fn run(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let addr = listener.local_addr()?;
    let config = state.config();
    tracing::info!(
        %addr,
        workers = config.pool.workers,
        queue = config.pool.queue,
        admission_wait_ms = config.pool.admission_wait.as_millis() as u64,
        max_body_bytes = config.limits.max_body_bytes,
        max_pixels = config.limits.max_pixels,
        timeout_ms = config.limits.timeout.as_millis() as u64,
        body_timeout_ms = config.limits.body_timeout.as_millis() as u64,
        header_timeout_ms = config.limits.header_timeout.as_millis() as u64,
        max_connections = config.server.max_connections,
        api_keys = if config.api_keys.is_enabled() { "required" } else { "off" },
        cors = ?config.cors,
        "listening"
    );
    let plan = state.memory_plan();
    tracing::info!(
        memory_bytes = plan.memory_bytes,
        slots = plan.slots,
        pixel_budget = plan.pixel_budget,
        bound_bytes = plan.bound_bytes(config),
        "memory plan"
    );
    if plan.slots < config.pool.workers + config.pool.queue {
        tracing::warn!(
            slots = plan.slots,
            workers = config.pool.workers,
            queue = config.pool.queue,
            "the memory affords fewer admitted bodies than workers + queue: admission is capped"
        );
    }
    let largest = config.limits.max_pixels.saturating_mul(crate::config::MAX_FULL_RESOLUTION_WEIGHT);
    if plan.pixel_budget < largest {
        tracing::warn!(
            pixel_budget = plan.pixel_budget,
            largest_weight = largest,
            "a full-resolution analysis of the largest upload allowed outweighs the pixel budget: it runs alone \
             and may exceed the memory plan; lower --max-pixels or raise --memory-bytes"
        );
    }
    let upkeep = tokio::spawn({
        let state = state.clone();
        async move {
            let mut tick = tokio::time::interval(Duration::from_secs(5));
            loop {
                tick.tick().await;
                state.metrics().run_upkeep();
            }
        }
    });
    let draining = state.clone();
    let bounds = ConnectionBounds {
        header_timeout: config.limits.header_timeout,
        max_connections: config.server.max_connections,
        metrics: state.metrics_handle(),
    };
    serve_connections(listener, http::app(state), bounds, async move {
        shutdown.await;
        draining.start_draining();
        tracing::info!("shutting down: finishing in-flight requests");
    })
    .await;
    upkeep.abort();
    tracing::info!("stopped");
    Ok(())
}

/// What bounds each connection and their number.
struct ConnectionBounds {
    /// Each request's headers within this (the idle wait between requests included).
    header_timeout: Duration,
    /// Most connections served at once.
    max_connections: usize,
    /// Where connections open and refused are counted.
    metrics: Arc<Metrics>,
}

/// Accepts connections on `listener` and serves `app` on each (HTTP/1.1, keep-alive, each
/// request's headers within `bounds.header_timeout`) until `shutdown` completes; then stops
/// accepting, lets every connection finish the request it is in, and returns once all have closed.
/// A connection accepted while `bounds.max_connections` are open is closed at once, unread, and
/// counted as refused (waiting for a slot instead would hold it, and its client, for as long as the
/// slowest open connection lasts). Accept errors are handled as `axum::serve` does (its `Listener`
/// impl: retried, after a pause when the process is out of file descriptors).
async fn serve_connections(
    mut listener: TcpListener,
    app: Router,
    bounds: ConnectionBounds,
    shutdown: impl Future<Output = ()> + Send + 'static,
) {
    let ConnectionBounds { header_timeout, max_connections, metrics } = bounds;
    let slots = Arc::new(Semaphore::new(max_connections));
    // Dropping `stop_rx` tells every connection to shut down; `closed_tx.closed()` completes when
    // the last connection has dropped its receiver.
    let (stop_tx, stop_rx) = watch::channel(());
    tokio::spawn(async move {
        shutdown.await;
        drop(stop_rx);
    });
    let (closed_tx, closed_rx) = watch::channel(());
    loop {
        let (stream, remote) = tokio::select! {
            accepted = Listener::accept(&mut listener) => accepted,
            () = stop_tx.closed() => break,
        };
        let Ok(slot) = slots.clone().try_acquire_owned() else {
            metrics.connection_refused();
            tracing::debug!(%remote, max_connections, "connection refused: every connection slot is taken");
            drop(stream);
            continue;
        };
        let open = OpenConnection::new(slot, metrics.clone());
        let service =
            TowerToHyperService::new(app.clone().map_request(|req: hyper::Request<Incoming>| req.map(Body::new)));
        let (stop_tx, closed_rx) = (stop_tx.clone(), closed_rx.clone());
        tokio::spawn(async move {
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder.timer(TokioTimer::new()).header_read_timeout(header_timeout);
            let mut connection = pin!(builder.serve_connection(TokioIo::new(stream), service));
            let mut stop = pin!(stop_tx.closed());
            let mut stopping = false;
            loop {
                tokio::select! {
                    result = connection.as_mut() => {
                        if let Err(e) = result {
                            tracing::debug!(%remote, error = %e, "connection ended with an error");
                        }
                        break;
                    }
                    () = &mut stop, if !stopping => {
                        stopping = true;
                        connection.as_mut().graceful_shutdown();
                    }
                }
            }
            drop(closed_rx);
            drop(open);
        });
    }
    drop(closed_rx);
    drop(listener);
    closed_tx.closed().await;
}

/// A served connection: its slot, and the `plantbranch_connections_open` gauge counting it until
/// dropped.
struct OpenConnection {
    _slot: OwnedSemaphorePermit,
    metrics: Arc<Metrics>,
}

impl OpenConnection {
    fn new(slot: OwnedSemaphorePermit, metrics: Arc<Metrics>) -> OpenConnection {
        metrics.connection_opened();
        OpenConnection { _slot: slot, metrics }
    }
}

impl Drop for OpenConnection {
    fn drop(&mut self) {
        self.metrics.connection_closed();
    }
}

/// Completes on SIGTERM (Kubernetes, `docker stop`) or SIGINT (Ctrl-C).
pub async fn shutdown_signal() {
    let interrupt = async {
        if let Err(e) = tokio::signal::ctrl_c().await {
            tracing::error!(error = %e, "cannot listen for SIGINT");
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(e) => {
                tracing::error!(error = %e, "cannot listen for SIGTERM");
                std::future::pending::<()>().await;
            }
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = interrupt => {}
        () = terminate => {}
    }
}

/// Runs the service on a new tokio runtime until stopped: what `plantbranch serve` does.
pub fn serve(config: Config) -> std::io::Result<()> {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    runtime.block_on(async {
        let app = Application::build(config).await?;
        app.run_until_stopped().await
    })
}
