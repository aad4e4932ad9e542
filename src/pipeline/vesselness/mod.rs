//! Frangi vesselness: how much each pixel looks like the centre of a ridge (a branch), from the
//! eigenvalues of the scale-normalised Hessian.
//!
//! References: A. F. Frangi, W. J. Niessen, K. L. Vincken, M. A. Viergever, *Multiscale vessel
//! enhancement filtering*, MICCAI 1998, LNCS 1496, doi:10.1007/BFb0056195; D.-J. Kroon,
//! `FrangiFilter2D` / `Hessian2D`, MATLAB File Exchange 24409 (the code the paper preset follows).
//!
//! - [`kernels`]: the 1-D Gaussian-derivative kernels, Kroon's and our zero-sum ones.
//! - [`hessian`]: the σ²-scaled Hessian at one scale, and 2×2 eigenvalues.
//! - [`frangi`](mod@frangi): the multi-scale measure.
//! - [`simd`]: run-time choice of AVX-512, AVX2 + FMA or the portable build for the row loops.

pub mod frangi;
pub mod hessian;
pub mod kernels;
pub mod simd;
mod spare;

pub use frangi::{FrangiOptions, KernelStyle, StructureConstant, frangi};
