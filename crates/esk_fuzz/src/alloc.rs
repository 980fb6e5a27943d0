//! The allocator targets run under: the system allocator with a cap on live bytes, so that an
//! input declaring a huge count is caught whether the reader trusts it or not. Past the cap it
//! writes the input being run (see [`watch_input`]) to standard error and aborts, which AFL++
//! saves as a crash and a test run reports as a failed process.

#![allow(unsafe_code)] // A global allocator is an `unsafe impl`; it only forwards and counts.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write as _;
use std::sync::atomic::{AtomicPtr, AtomicUsize, Ordering};

/// Live bytes allowed at once: 1 GiB.
pub const CAP_BYTES: usize = 1 << 30;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static INPUT: AtomicPtr<u8> = AtomicPtr::new(std::ptr::null_mut());
static INPUT_LEN: AtomicUsize = AtomicUsize::new(0);

/// The system allocator, counting live bytes and aborting past [`CAP_BYTES`]. Install it with
/// `#[global_allocator] static A: CappedAlloc = CappedAlloc;`.
#[derive(Debug)]
pub struct CappedAlloc;

/// Bytes allocated and not yet freed, all threads.
pub fn live_bytes() -> usize {
    LIVE.load(Ordering::Relaxed)
}

/// Names the input about to run, so an abort past the cap can print it. The slice must stay
/// alive until the next call (the runners keep it for the input's whole run).
pub fn watch_input(input: &[u8]) {
    INPUT_LEN.store(input.len(), Ordering::Relaxed);
    INPUT.store(input.as_ptr().cast_mut(), Ordering::Relaxed);
}

/// Writes the watched input as escaped bytes to standard error without allocating, then aborts.
fn over_cap(size: usize) -> ! {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "esk_fuzz: an allocation of {size} bytes would pass the 1 GiB cap");
    let (ptr, len) = (INPUT.load(Ordering::Relaxed), INPUT_LEN.load(Ordering::Relaxed));
    if !ptr.is_null() {
        // SAFETY: `watch_input`'s caller keeps the slice alive while its input runs.
        let input = unsafe { std::slice::from_raw_parts(ptr, len) };
        let _ = write!(err, "input ({len} bytes): b\"");
        for &byte in input {
            let _ = write!(err, "{}", std::ascii::escape_default(byte));
        }
        let _ = writeln!(err, "\"");
    }
    std::process::abort()
}

fn reserve(size: usize) {
    let before = LIVE.fetch_add(size, Ordering::Relaxed);
    if before.saturating_add(size) > CAP_BYTES {
        over_cap(size);
    }
}

// SAFETY: every call forwards to the system allocator with the caller's arguments; the counter
// is only arithmetic beside it.
unsafe impl GlobalAlloc for CappedAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        reserve(layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        reserve(layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() {
            reserve(new_size - layout.size());
        } else {
            LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
