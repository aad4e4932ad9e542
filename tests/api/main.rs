//! Integration tests of the HTTP service: real servers on 127.0.0.1:0, real HTTP requests.
//!
//! Counts are never hard-coded: each response is compared with the library's own analysis of the
//! same file with the same parameters.

mod analyze;
mod auth;
mod clients;
mod connections;
mod cors;
mod errors;
#[path = "../common/exif.rs"]
mod exif;
mod helpers;
mod hostile;
mod memory;
mod operations;
mod overload;
mod page;
mod shutdown;
mod truncated;
