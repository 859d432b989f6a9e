//! A per-thread pool of `f32` buffers, so that the image-sized buffers of [`crate::saddle::ResponseMap`] are reused
//! from one frame to the next instead of being allocated (and page-faulted in) on every call.
//!
//! A map takes its buffers with [`take`] and gives them back when dropped ([`give`]); nothing else is shared, so
//! the pool only changes where memory comes from, never a result. The pool holds at most [`MAX_POOLED`] buffers.

use std::cell::RefCell;

/// Buffers kept per thread: two maps (half and full resolution) of two buffers each.
pub(crate) const MAX_POOLED: usize = 4;

thread_local! {
    static POOL: RefCell<Vec<Vec<f32>>> = const { RefCell::new(Vec::new()) };
}

/// A buffer of exactly `len` elements with **unspecified contents** (the caller writes every element it reads).
pub(crate) fn take(len: usize) -> Vec<f32> {
    let reused = POOL.with(|p| {
        let mut p = p.borrow_mut();
        // The smallest pooled buffer that is large enough, else the largest one (it grows once).
        let best = p
            .iter()
            .enumerate()
            .filter(|(_, v)| v.capacity() >= len)
            .min_by_key(|(_, v)| v.capacity())
            .map(|(k, _)| k)
            .or_else(|| {
                p.iter()
                    .enumerate()
                    .max_by_key(|(_, v)| v.capacity())
                    .map(|(k, _)| k)
            });
        best.map(|k| p.swap_remove(k))
    });
    let mut v = reused.unwrap_or_default();
    if v.len() > len {
        v.truncate(len);
    } else {
        v.resize(len, 0.0);
    }
    v
}

/// Returns a buffer to this thread's pool (dropped if the pool is full).
pub(crate) fn give(v: Vec<f32>) {
    if v.capacity() == 0 {
        return;
    }
    POOL.with(|p| {
        let mut p = p.borrow_mut();
        if p.len() < MAX_POOLED {
            p.push(v);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_have_the_asked_length_and_are_reused() {
        let a = take(100);
        assert_eq!(a.len(), 100);
        let ptr = a.as_ptr();
        give(a);
        let b = take(50);
        assert_eq!(b.len(), 50);
        assert_eq!(b.as_ptr(), ptr);
        let c = take(1000);
        assert_eq!(c.len(), 1000);
    }
}
