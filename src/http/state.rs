//! Shared state of the service: limits, the CPU pool and its bounded admission, metrics, and the
//! draining flag readiness reports.
//!
//! CPU work never runs on a tokio worker (DESIGN.md §6): a request first takes an admission
//! [`Permit`] (at most `workers + queue` exist; none free within the admission wait → 503), then
//! its job runs on a dedicated rayon pool of `workers` threads and answers through a oneshot
//! channel. The job keeps its permit until it really finishes, even when the client has gone or the
//! request timed out.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use tokio::sync::{OwnedSemaphorePermit, Semaphore, oneshot};

use crate::config::{Config, MemoryPlan, full_resolution_weight};
use crate::pipeline::Options;
use crate::pipeline::decode::ImageHeader;
use crate::telemetry::Metrics;

/// Everything handlers share; cheap to clone.
#[derive(Debug, Clone)]
pub struct AppState {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    config: Config,
    admission: Admission,
    pixels: PixelBudget,
    plan: MemoryPlan,
    pool: rayon::ThreadPool,
    metrics: Arc<Metrics>,
    draining: AtomicBool,
}

impl AppState {
    /// Builds the state and starts the CPU pool of `config.pool.workers` threads.
    pub fn new(config: Config) -> std::io::Result<AppState> {
        let workers = config.pool.workers.max(1);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .thread_name(|i| format!("plantbranch-cpu-{i}"))
            .build()
            .map_err(std::io::Error::other)?;
        let metrics = Arc::new(Metrics::new());
        // The slots are `workers + queue` unless the memory affords fewer bodies.
        let plan = MemoryPlan::derive(&config);
        let admission = Admission::new(plan.slots, workers, config.pool.admission_wait, metrics.clone());
        let pixels = PixelBudget::new(plan.pixel_budget, metrics.clone());
        let draining = AtomicBool::new(false);
        Ok(AppState { inner: Arc::new(Inner { config, admission, pixels, plan, pool, metrics, draining }) })
    }

    /// The bounds derived from the memory the process may use.
    pub fn memory_plan(&self) -> &MemoryPlan {
        &self.inner.plan
    }

    /// The pixel budget of the analyses in flight.
    pub fn pixel_budget(&self) -> &PixelBudget {
        &self.inner.pixels
    }

    /// The configuration the service runs with.
    pub fn config(&self) -> &Config {
        &self.inner.config
    }

    /// The bounded admission in front of the CPU pool.
    pub fn admission(&self) -> &Admission {
        &self.inner.admission
    }

    /// The metrics registry.
    pub fn metrics(&self) -> &Metrics {
        &self.inner.metrics
    }

    /// The metrics registry, shared (for tasks that outlive a borrow of the state).
    pub fn metrics_handle(&self) -> Arc<Metrics> {
        self.inner.metrics.clone()
    }

    /// Marks the service as shutting down: readiness answers 503 from now on.
    pub fn start_draining(&self) {
        self.inner.draining.store(true, Ordering::SeqCst);
    }

    /// Whether the service is shutting down.
    pub fn is_draining(&self) -> bool {
        self.inner.draining.load(Ordering::SeqCst)
    }

    /// Runs `job` on the CPU pool under `permit` and waits at most `timeout` for its result.
    ///
    /// The job gets a cancel flag, set when the wait times out or the caller's future is dropped
    /// (the client went away); the pipeline checks it between stages. A panic in the job is caught
    /// and reported as [`JobError::Panicked`]; the permit is released only once the job has ended.
    pub async fn run_job<T, F>(&self, permit: Permit, timeout: Duration, job: F) -> Result<T, JobError>
    where
        T: Send + 'static,
        F: FnOnce(&AtomicBool) -> T + Send + 'static,
    {
        let cancel = Arc::new(AtomicBool::new(false));
        let guard = CancelOnDrop(cancel.clone());
        let (tx, rx) = oneshot::channel();
        let admission_queue = self.inner.admission.queued.clone();
        let metrics = self.inner.metrics.clone();
        admission_queue.fetch_add(1, Ordering::SeqCst);
        metrics.queue_entered();
        self.inner.pool.spawn(move || {
            admission_queue.fetch_sub(1, Ordering::SeqCst);
            metrics.queue_left();
            let result = catch_unwind(AssertUnwindSafe(|| job(&cancel)));
            // Free the permit before answering, so a client that got its answer sees capacity back.
            drop(permit);
            // The receiver is gone when the request timed out or the client left: nothing to do.
            let _ = tx.send(result.map_err(|payload| panic_message(payload.as_ref())));
        });
        let outcome = match tokio::time::timeout(timeout, rx).await {
            Ok(Ok(Ok(value))) => Ok(value),
            Ok(Ok(Err(message))) => Err(JobError::Panicked(message)),
            Ok(Err(_)) => Err(JobError::Panicked("the job ended without an answer".into())),
            Err(_) => Err(JobError::TimedOut),
        };
        if outcome.is_ok() {
            guard.disarm();
        }
        outcome
    }
}

/// Why [`AppState::run_job`] has no result.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JobError {
    /// The timeout passed first; the job was told to cancel.
    TimedOut,
    /// The job panicked; the message, for the log.
    Panicked(String),
}

/// Sets the flag when dropped, unless disarmed: a dropped request cancels its job.
struct CancelOnDrop(Arc<AtomicBool>);

impl CancelOnDrop {
    fn disarm(self) {
        std::mem::forget(self);
    }
}

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// The text of a panic payload.
pub fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".into()
    }
}

/// The bounded admission in front of the CPU pool: `workers + queue` permits, and a short wait
/// for one before a request is refused.
///
/// The wait matters under a closed-loop overload (clients that send again the moment they are
/// refused): refusing at once let the refusals themselves, each a parsed request and a drained
/// body, take the CPU from the analyses. A waiting request is only a parked task: its body is not
/// read, so buffered bodies stay bounded by the permits.
#[derive(Debug)]
pub struct Admission {
    semaphore: Arc<Semaphore>,
    capacity: usize,
    workers: usize,
    wait: Duration,
    queued: Arc<AtomicUsize>,
    waiting: AtomicUsize,
    metrics: Arc<Metrics>,
}

/// The right to run one analysis; released when dropped.
#[derive(Debug)]
pub struct Permit {
    _permit: OwnedSemaphorePermit,
}

impl Admission {
    fn new(capacity: usize, workers: usize, wait: Duration, metrics: Arc<Metrics>) -> Admission {
        Admission {
            semaphore: Arc::new(Semaphore::new(capacity)),
            capacity,
            workers,
            wait,
            queued: Arc::new(AtomicUsize::new(0)),
            waiting: AtomicUsize::new(0),
            metrics,
        }
    }

    /// A permit if one is free, at once; `None` means overloaded.
    pub fn try_admit(&self) -> Option<Permit> {
        self.semaphore.clone().try_acquire_owned().ok().map(|p| Permit { _permit: p })
    }

    /// A permit if one is free now or frees within the admission wait, at most `budget`; `None`
    /// means overloaded. Waiters get freed permits first come, first served, before any later
    /// request; a waiter dropped (its client left) leaves the line.
    pub async fn admit(&self, budget: Duration) -> Option<Permit> {
        if let Some(permit) = self.try_admit() {
            return Some(permit);
        }
        let wait = self.wait.min(budget);
        if wait.is_zero() {
            return None;
        }
        let _waiting = Waiting::new(self);
        match tokio::time::timeout(wait, self.semaphore.clone().acquire_owned()).await {
            Ok(Ok(permit)) => Some(Permit { _permit: permit }),
            // Timed out, or the semaphore was closed (it never is).
            _ => None,
        }
    }

    /// Requests waiting for a permit right now (`/metrics`: `plantbranch_admission_waiting`).
    pub fn waiting(&self) -> usize {
        self.waiting.load(Ordering::SeqCst)
    }

    /// Permits not held right now.
    pub fn available(&self) -> usize {
        self.semaphore.available_permits()
    }

    /// All permits: workers plus queue.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Analyses admitted and waiting for a worker.
    pub fn queued(&self) -> usize {
        self.queued.load(Ordering::SeqCst)
    }

    /// A `Retry-After` hint, seconds: about one analysis time per queued job per worker.
    pub fn retry_after_s(&self) -> u64 {
        1 + (self.capacity / self.workers.max(1)) as u64
    }
}

/// The weight, in budget pixels, of an analysis of the upload `header` describes with `options`: its
/// pixels (twice for 16-bit samples, whose decoder buffer is twice the size), [`full_resolution_weight`]
/// times (by the model) when the analysis runs on the upload itself rather than a downscaled copy.
/// A JPEG decoded at reduced DCT scale still counts its full pixels: a progressive one's decoder
/// holds every coefficient at full size (2 bytes a sample) whatever the output scale.
pub fn analysis_weight_px(header: &ImageHeader, options: &Options) -> u64 {
    let pixels = header.pixels() * if header.sixteen_bit { 2 } else { 1 };
    let long_side = header.width.max(header.height);
    let full_resolution = options.max_side_px == 0 || long_side <= options.max_side_px;
    if full_resolution { pixels * full_resolution_weight(options.model) } else { pixels }
}

/// Budget pixels are counted in units of this many pixels (tokio's semaphore takes at most
/// `u32::MAX` permits at once).
const PIXELS_PER_UNIT: u64 = 1024;

/// The pixels the analyses in flight may hold together (`--pixel-budget`): each analysis reserves
/// its weight ([`analysis_weight_px`]) after its body is read and before its job is queued, and
/// gives it back when its job ends. Reservations are served first come, first served; one heavier
/// than the whole budget waits for all of it and then runs alone.
#[derive(Debug)]
pub struct PixelBudget {
    semaphore: Arc<Semaphore>,
    units: u64,
    metrics: Arc<Metrics>,
}

/// Pixels of the budget held by one analysis; given back when dropped.
#[derive(Debug)]
pub struct PixelPermit {
    _permit: OwnedSemaphorePermit,
    pixels: u64,
    metrics: Arc<Metrics>,
}

impl PixelBudget {
    fn new(budget_px: u64, metrics: Arc<Metrics>) -> PixelBudget {
        let units = budget_px.div_ceil(PIXELS_PER_UNIT).clamp(1, u64::from(u32::MAX));
        let semaphore = Arc::new(Semaphore::new(units as usize));
        metrics.set_pixel_budget(units * PIXELS_PER_UNIT);
        PixelBudget { semaphore, units, metrics }
    }

    /// Reserves `weight_px` pixels, waiting at most `wait` for them; `None` means overloaded.
    pub async fn reserve(&self, weight_px: u64, wait: Duration) -> Option<PixelPermit> {
        let units = weight_px.div_ceil(PIXELS_PER_UNIT).clamp(1, self.units) as u32;
        let acquire = self.semaphore.clone().acquire_many_owned(units);
        let permit = match self.semaphore.clone().try_acquire_many_owned(units) {
            Ok(permit) => permit,
            Err(_) => tokio::time::timeout(wait, acquire).await.ok()?.ok()?,
        };
        let pixels = u64::from(units) * PIXELS_PER_UNIT;
        self.metrics.pixels_reserved(pixels);
        Some(PixelPermit { _permit: permit, pixels, metrics: self.metrics.clone() })
    }

    /// The whole budget, pixels.
    pub fn total_px(&self) -> u64 {
        self.units * PIXELS_PER_UNIT
    }

    /// The pixels not reserved right now.
    pub fn available_px(&self) -> u64 {
        self.semaphore.available_permits() as u64 * PIXELS_PER_UNIT
    }
}

impl Drop for PixelPermit {
    fn drop(&mut self) {
        self.metrics.pixels_released(self.pixels);
    }
}

/// One request waiting for a permit, counted in [`Admission::waiting`] and the
/// `plantbranch_admission_waiting` gauge from creation until dropped, however the wait ends (a
/// permit, the wait running out, the request's future dropped when its client leaves).
struct Waiting<'a>(&'a Admission);

impl<'a> Waiting<'a> {
    fn new(admission: &'a Admission) -> Waiting<'a> {
        admission.waiting.fetch_add(1, Ordering::SeqCst);
        admission.metrics.admission_wait_started();
        Waiting(admission)
    }
}

impl Drop for Waiting<'_> {
    fn drop(&mut self) {
        self.0.waiting.fetch_sub(1, Ordering::SeqCst);
        self.0.metrics.admission_wait_ended();
    }
}
