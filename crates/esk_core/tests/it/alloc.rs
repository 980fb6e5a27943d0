//! A counting allocator: evaluation allocates nothing after warm-up.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use esk_core::Evaluator;
use esk_creatures::iguana_setup;
use glam::DVec3;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    static LIVE_BYTES: Cell<isize> = const { Cell::new(0) };
}

fn count(allocated: usize, freed: usize) {
    LIVE_BYTES.with(|b| b.set(b.get() + allocated as isize - freed as isize));
}

// SAFETY: forwards to the system allocator unchanged; only counts calls on this thread.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        count(layout.size(), 0);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count(0, layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        count(new_size, layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// Bytes allocated and not yet freed by this thread.
pub fn live_bytes() -> isize {
    LIVE_BYTES.with(Cell::get)
}

#[test]
fn evaluating_the_iguana_allocates_nothing_after_warm_up() {
    let (character, setup) = iguana_setup();
    evaluates_without_allocating(&character, &setup);
}

#[test]
fn evaluating_the_iguana_with_its_curve_tail_allocates_nothing_after_warm_up() {
    let (character, mut setup) = iguana_setup();
    esk_creatures::curve_tail(&character, &mut setup);
    evaluates_without_allocating(&character, &setup);
}

fn evaluates_without_allocating(character: &esk_core::Character, setup: &esk_core::Setup) {
    let evaluator = Evaluator::new(character, setup).expect("compile");
    let mut buffers = evaluator.buffers();
    let mut input = evaluator.rest_input();
    evaluator.evaluate(&input, &mut buffers);
    let before = allocations();
    for frame in 0..200 {
        let t = frame as f64 * 0.05;
        for (slot, x) in input.iter_mut().enumerate() {
            if evaluator.is_top(slot) {
                *x += DVec3::new(t.sin(), t.cos(), (2.0 * t).sin()) * 0.01;
            }
        }
        evaluator.evaluate(&input, &mut buffers);
    }
    assert_eq!(allocations() - before, 0, "allocations during 200 evaluations");
}

#[test]
fn evaluating_four_iguanas_over_lanes_allocates_nothing_after_warm_up() {
    let (character, setup) = iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    let mut buffers = evaluator.lane_buffers();
    let mut inputs = [(); esk_core::LANES].map(|_| evaluator.rest_input());
    evaluator.evaluate_lanes(crate::lane_views(&inputs), &mut buffers);
    let before = allocations();
    for frame in 0..200 {
        for (lane, input) in inputs.iter_mut().enumerate() {
            let t = (frame + 7 * lane) as f64 * 0.05;
            for (slot, x) in input.iter_mut().enumerate() {
                if evaluator.is_top(slot) {
                    *x += DVec3::new(t.sin(), t.cos(), (2.0 * t).sin()) * 0.01;
                }
            }
        }
        evaluator.evaluate_lanes(crate::lane_views(&inputs), &mut buffers);
    }
    assert_eq!(allocations() - before, 0, "allocations during 200 lane evaluations");
}
