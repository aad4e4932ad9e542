//! Run-time choice of the instruction set for the hot loops: the same safe Rust compiled for the
//! build's baseline target (SSE2 on x86-64, 4 lanes), for x86-64-v3 (AVX2 + FMA, 8 lanes) and for
//! x86-64-v4 (AVX-512, 16 lanes), picked per call from the CPU's features, so a portable release
//! binary still runs as wide as the CPU allows.
//!
//! LLVM auto-vectorises the loops in every version. Rust never contracts `a * b + c` into a fused
//! multiply-add, and lane-wise IEEE arithmetic does not depend on the vector width, so all versions
//! give bit-identical results (tested in the [`frangi`](mod@super::frangi) module). The dispatch
//! is `pulp`'s safe `Arch::dispatch` (this crate forbids `unsafe`). Only code inlined into it gets
//! the wider instructions: callers pass `#[inline(always)] || …` closures, and the row kernels those
//! call are `#[inline(always)]` too (checked in the disassembly: `vmulps`/`vaddps` on `ymm`
//! registers with AVX2, `zmm` with AVX-512).
//!
//! [`dispatch_simd`] runs loops written in `pulp`'s explicit vectors (the Hessian row passes) the
//! same way: `f32s` is 16 lanes under x86-64-v4, 8 under x86-64-v3 and one `f32` in the baseline
//! build. (`pulp`'s `x86-v4` feature builds on stable Rust since AVX-512 was stabilised in 1.89.)

use std::cell::Cell;

/// The widest instruction set [`dispatch`] and [`dispatch_simd`] may use on this thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The best the CPU has (the default).
    Best,
    /// At most AVX2 + FMA (x86-64-v3), as on a CPU without AVX-512; the baseline where the CPU
    /// lacks AVX2 or is not x86-64.
    Avx2,
    /// The baseline build (SSE2 on x86-64).
    Portable,
}

impl Isa {
    /// Every cap below [`Isa::Best`]: the builds the widest one is tested against.
    pub const NARROWER: [Isa; 2] = [Isa::Avx2, Isa::Portable];
}

thread_local! {
    static LIMIT: Cell<Isa> = const { Cell::new(Isa::Best) };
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
    match LIMIT.with(Cell::get) {
        Isa::Best => pulp::Arch::new().dispatch(op),
        Isa::Avx2 => avx2_or_baseline().dispatch(op),
        Isa::Portable => pulp::Arch::Scalar.dispatch(op),
    }
}

#[cfg(target_arch = "x86_64")]
fn avx2_or_baseline() -> pulp::Arch {
    pulp::x86::V3::try_new().map_or(pulp::Arch::Scalar, pulp::Arch::V3)
}

#[cfg(not(target_arch = "x86_64"))]
fn avx2_or_baseline() -> pulp::Arch {
    pulp::Arch::Scalar
}

/// Runs `f` with every [`dispatch`] and [`dispatch_simd`] on this thread using at most `isa`: the
/// narrower builds the widest one is tested against ([`Isa::NARROWER`]), and what
/// `bench_stages --portable` / `--avx2` measure.
pub fn with_isa<R>(isa: Isa, f: impl FnOnce() -> R) -> R {
    let previous = LIMIT.with(|limit| limit.replace(isa));
    let result = f();
    LIMIT.with(|limit| limit.set(previous));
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
