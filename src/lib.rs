//! plantbranch finds, counts and draws the branches of a plant in a photo.
//!
//! The method is Amean, Low, McCarthy & Hancock, *Automatic Plant Branch Segmentation and
//! Classification Using Vesselness Measure*, ACRA 2013: grey → Frangi vesselness → binarise → size
//! filter → Hough lines → lines grouped into branches → overlay. Preset `paper` reproduces it with
//! MATLAB semantics; preset `default` is our own, tuned by measurement.
//!
//! # Layout
//! - [`pipeline`]: the numeric core (std, image, rayon, thiserror only), one module per stage.
//! - [`params`]: the parameter keys shared by the CLI, the query string and the `params` JSON.
//! - [`report`]: the analysis JSON.
//! - [`cli`]: `plantbranch analyze`.
//! - [`npy`]: numpy `.npy` reading and writing for stage dumps and reference arrays.
//! - [`config`]: `plantbranch serve` flags and environment variables, resolved into settings.
//! - [`http`]: the HTTP service — router, layers, problem+json errors, DTOs, OpenAPI, handlers.
//! - [`startup`]: `Application::build` → `port` → `run_until_stopped`; graceful shutdown.
//! - [`telemetry`]: request logs (`tracing`, text or JSON) and Prometheus metrics.
//!
//! The last six are feature `service` (default); without it (`default-features = false`, as the
//! fuzz targets build it) the library is `pipeline`, `params` and `npy`, and none of the service's
//! dependencies (tokio, axum, tower, hyper, utoipa, clap, tracing, metrics, serde's derive) is
//! compiled.
//!
//! The evaluation harness (synthetic scenes, scorers, real roots) is the workspace crate
//! `plantbranch-eval` (`eval/`), not part of this library.

/// The allocator of every binary built with this crate (service, CLI, examples, tests, benches):
/// mimalloc reuses freed pages, where glibc's malloc returned the request-sized buffers (the
/// decoded photo, grey and vesselness planes, accumulator, overlay, PNG: ≥ 128 KiB each) to the
/// kernel and faulted them in again on the next request — 800 page faults per 384×512 request.
/// Feature `mimalloc` (default); the fuzz targets build without it, so that AddressSanitizer and
/// libFuzzer's `-malloc_limit_mb` see every allocation.
#[cfg(feature = "mimalloc")]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[cfg(feature = "service")]
pub mod cli;
#[cfg(feature = "service")]
pub mod config;
#[cfg(feature = "service")]
pub mod http;
pub mod npy;
pub mod params;
pub mod pipeline;
#[cfg(feature = "service")]
pub mod report;
#[cfg(feature = "service")]
pub mod startup;
#[cfg(feature = "service")]
pub mod telemetry;
#[doc(hidden)]
pub mod test_noise;
