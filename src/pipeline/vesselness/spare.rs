//! Per-thread spare `f32` buffers, so that consecutive analyses on one thread (the service's
//! workers) reuse the working planes of the Frangi filter (the cached factors of
//! [`StructureConstant::Auto`](super::StructureConstant::Auto), 1.5 MB per 384×512 `default`
//! request) instead of allocating and zeroing them each time; the clearing, when the three
//! horizontal-pass planes still came from here too, was a tenth of a request's instructions.
//!
//! A buffer from [`take`] has unspecified contents — whatever the last user left — so only
//! buffers that are overwritten in full before they are read may come from here.

use std::cell::RefCell;

/// Most spare buffers kept per thread.
const MAX_SPARES: usize = 8;
/// The largest buffer kept, in floats (4 MiB: a plane of a 1024 × 1024 analysis); larger ones
/// (an automatic c on a big photo analysed at full size) are freed, so that idle threads hold
/// ≤ 32 MiB.
const MAX_SPARE_LEN: usize = 1 << 20;

thread_local! {
    static SPARES: RefCell<Vec<Vec<f32>>> = const { RefCell::new(Vec::new()) };
}

/// A buffer of `len` floats with unspecified contents: one of this thread's spares if one is
/// large enough, else a new one.
pub(super) fn take(len: usize) -> Vec<f32> {
    let spare = SPARES.with(|spares| {
        let mut spares = spares.borrow_mut();
        let i = spares.iter().position(|b| b.capacity() >= len)?;
        Some(spares.swap_remove(i))
    });
    match spare {
        Some(mut buffer) => {
            // Within the capacity: no reallocation; only a grown length is written.
            buffer.resize(len, 0.0);
            buffer
        }
        None => vec![0.0; len],
    }
}

/// Keeps `buffer` as one of this thread's spares (or frees it: too large, or enough kept).
pub(super) fn give_back(buffer: Vec<f32>) {
    if buffer.capacity() == 0 || buffer.capacity() > MAX_SPARE_LEN {
        return;
    }
    SPARES.with(|spares| {
        let mut spares = spares.borrow_mut();
        if spares.len() < MAX_SPARES {
            spares.push(buffer);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_reused_with_the_length_asked() {
        let a = take(1000);
        let ptr = a.as_ptr();
        give_back(a);
        let b = take(800);
        assert_eq!((b.len(), b.as_ptr()), (800, ptr), "the spare is reused");
        give_back(b);
        let c = take(1000);
        assert_eq!(c.len(), 1000);
        give_back(vec![0.0; MAX_SPARE_LEN + 1]);
        assert!(SPARES.with(|s| s.borrow().iter().all(|b| b.capacity() <= MAX_SPARE_LEN)));
    }
}
