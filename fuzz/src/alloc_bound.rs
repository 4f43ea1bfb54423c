//! The allocation bound: a global allocator that counts, per thread, the bytes an input being opened
//! holds, and refuses the allocation that would take it past its door's bound.
//!
//! A refused allocation aborts the process ("memory allocation of N bytes failed"): a length field
//! trusted from the input is a crash, found here before a lab finds it. The input is saved first, so
//! the crash can be replayed and committed as a regression input.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The allocator of the fuzz test binary: the system's, with the bound of [`armed`].
pub struct Bounded;

#[global_allocator]
static GLOBAL: Bounded = Bounded;

thread_local! {
    /// The bound of the input being opened on this thread, in live bytes; 0: disarmed.
    static BOUND: Cell<usize> = const { Cell::new(0) };
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
    /// Called once, disarmed, before a refused allocation aborts.
    static ON_REFUSAL: Cell<Option<fn(usize)>> = const { Cell::new(None) };
}

/// Counts this thread's allocations against `bound` bytes until the guard drops. `on_refusal` runs
/// (with the allocator disarmed) before the allocation that would pass the bound is refused.
pub fn armed(bound: usize, on_refusal: fn(usize)) -> Armed {
    LIVE.set(0);
    PEAK.set(0);
    ON_REFUSAL.set(Some(on_refusal));
    BOUND.set(bound.max(1));
    Armed(())
}

/// Disarms the bound when dropped; [`Armed::peak`] is the most the input held at once.
pub struct Armed(());

impl Armed {
    /// The most bytes held at once since the guard was made (allocations made before and freed after
    /// count against it, so it can be below zero).
    pub fn peak(&self) -> isize {
        PEAK.get()
    }
}

impl Drop for Armed {
    fn drop(&mut self) {
        BOUND.set(0);
    }
}

/// Charges `bytes` (negative: freed) to the thread's input; false: refuse the allocation.
fn charge(bytes: isize) -> bool {
    let Ok(bound) = BOUND.try_with(Cell::get) else {
        return true;
    };
    if bound == 0 {
        return true;
    }
    let live = LIVE.get() + bytes;
    LIVE.set(live);
    PEAK.set(PEAK.get().max(live));
    if live <= bound as isize {
        return true;
    }
    BOUND.set(0);
    if let Some(report) = ON_REFUSAL.get() {
        report(live as usize);
    }
    false
}

// SAFETY: every call is forwarded to `System` unchanged, or refused with a null pointer, which the
// `GlobalAlloc` contract allows for an allocation that cannot be satisfied.
unsafe impl GlobalAlloc for Bounded {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if charge(layout.size() as isize) {
            unsafe { System.alloc(layout) }
        } else {
            std::ptr::null_mut()
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if charge(layout.size() as isize) {
            unsafe { System.alloc_zeroed(layout) }
        } else {
            std::ptr::null_mut()
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        charge(-(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if charge(new_size as isize - layout.size() as isize) {
            unsafe { System.realloc(ptr, layout, new_size) }
        } else {
            std::ptr::null_mut()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peak_counts_what_the_armed_thread_holds() {
        let guard = armed(1 << 20, |_| {});
        let a = vec![0u8; 1000];
        let b = vec![0u8; 3000];
        drop(a);
        let peak = guard.peak();
        drop(b);
        assert!((4000..4100).contains(&peak), "{peak}");
        drop(guard);
        // disarmed: nothing more is counted
        let _c = vec![0u8; 1 << 21];
    }
}
