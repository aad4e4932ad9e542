//! The handlers, one module per concern.

pub mod analyze;
pub mod docs;
pub mod health;
pub mod metrics;
pub mod page;
