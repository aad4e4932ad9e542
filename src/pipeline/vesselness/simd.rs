//! Run-time choice of the instruction set for the hot loops: the same safe Rust compiled once for the
//! build's baseline target (SSE2 on x86-64, 4 lanes) and once for x86-64-v3 (AVX2 + FMA, 8 lanes),
//! picked per call from the CPU's features, so a portable release binary still runs 8-wide.
//!
//! LLVM auto-vectorises the loops in both versions. Rust never contracts `a * b + c` into a fused
//! multiply-add, and lane-wise IEEE arithmetic does not depend on the vector width, so both versions
//! give bit-identical results (tested in [`super::frangi`]). The dispatch is `pulp`'s safe
//! `Arch::dispatch` (this crate forbids `unsafe`). Only code inlined into it gets the wider
//! instructions: callers pass `#[inline(always)] || …` closures, and the row kernels those call are
//! `#[inline(always)]` too (checked in the disassembly: `vmulps`/`vaddps` on `ymm` registers).
//!
//! [`dispatch_simd`] runs loops written in `pulp`'s explicit vectors (the Hessian row passes) the
//! same way: `f32s` is 8 lanes under x86-64-v3 and one `f32` in the baseline build.

use std::cell::Cell;

thread_local! {
    static PORTABLE_ONLY: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` compiled for the best instruction set the CPU has (see the module doc).
#[inline(always)]
pub fn dispatch<R>(f: impl FnOnce() -> R) -> R {
    dispatch_simd(Op(f))
}

/// Runs `op` with the best instruction set's vector type (see the module doc): for loops written
/// with `pulp`'s explicit vectors, where the auto-vectoriser's choices proved fragile.
#[inline(always)]
pub fn dispatch_simd<Op: pulp::WithSimd>(op: Op) -> Op::Output {
    if PORTABLE_ONLY.with(Cell::get) { pulp::Arch::Scalar.dispatch(op) } else { pulp::Arch::new().dispatch(op) }
}

/// Runs `f` with every [`dispatch`] and [`dispatch_simd`] on this thread using the baseline build:
/// the reference the wide version is tested against.
pub fn with_portable_code<R>(f: impl FnOnce() -> R) -> R {
    let previous = PORTABLE_ONLY.with(|p| p.replace(true));
    let result = f();
    PORTABLE_ONLY.with(|p| p.set(previous));
    result
}

struct Op<F>(F);

impl<R, F: FnOnce() -> R> pulp::WithSimd for Op<F> {
    type Output = R;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> R {
        (self.0)()
    }
}
