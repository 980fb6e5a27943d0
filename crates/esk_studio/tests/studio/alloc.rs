//! A UI frame reads the document in place: a 20,000-frame take on the selected controller
//! costs a frame no more than a 10-frame take does (no panel clones a layer or the setup), and
//! no single allocation of a frame reaches 64 kB. Counted on the UI thread by a counting
//! allocator around the studio's `ui` (egui's tessellation and rendering come after it).
//! egui's AccessKit tree is left out of the largest allocation: the harness needs it to find
//! widgets (a window without a screen reader builds none), and egui rebuilds its node map each
//! pass, growing with the number of widgets drawn. Its bytes still count in the totals.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use esk_core::performance::RecordedPath;
use esk_core::{Command, Layer, LayerMode, LayerSource, Session};
use esk_creatures::Demo;
use esk_studio::{Mode, Studio};
use glam::DVec3;

use crate::{FPS_STEP, SIZE};

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static REQUESTED: Cell<usize> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

/// Counts a request of `bytes` on this thread, if counting is on. `try_with`: a thread being
/// torn down has no counters left, and then nothing is counted.
fn count(bytes: usize) {
    let on = COUNTING.try_with(Cell::get).unwrap_or(false);
    if !on {
        return;
    }
    let _ = REQUESTED.try_with(|r| r.set(r.get() + bytes));
    if bytes >= 64 * 1024 {
        // Rare: find out whose it is, with counting off (the backtrace allocates).
        let _ = COUNTING.try_with(|c| c.set(false));
        let trace = std::backtrace::Backtrace::force_capture().to_string();
        let _ = COUNTING.try_with(|c| c.set(true));
        if trace.contains("accesskit") {
            return;
        }
        eprintln!("{bytes} B requested at:\n{trace}");
    }
    let _ = LARGEST.try_with(|l| l.set(l.get().max(bytes)));
}

// SAFETY: forwards to the system allocator unchanged; only counts requests on this thread.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(new_size);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The iguana demo with an extra take of `frames` frames on Head, Head selected.
fn studio_with_take(frames: usize) -> Studio {
    let (character, project) = Demo::Iguana.build();
    let mut session = Session::new(project, character).expect("the demo compiles");
    let setup = &session.project().setup;
    let head = setup.set_by_controller("Head").expect("Head");
    let positions = (0..frames).map(|k| DVec3::new(0.0, 1e-4 * k as f64, 0.0)).collect();
    let path = RecordedPath { start_frame: 0.0, positions };
    let layer = Layer::new("long take", head, LayerSource::Path(path), LayerMode::Additive);
    session.execute(Command::LayerAdd(layer)).expect("the take is a layer");
    let mut studio = Studio::new(session, None, None);
    studio.select(head);
    studio
}

/// Bytes the studio's `ui` requests in its cheapest of three frames after warm-up, and the
/// largest single request over those frames.
fn frame_cost(frames: usize, mode: Mode, tab: &str) -> (usize, usize) {
    let mut harness = Harness::builder().with_size(SIZE).with_step_dt(FPS_STEP).build_ui_state(
        |ui, studio: &mut Studio| {
            COUNTING.set(true);
            studio.ui(ui);
            COUNTING.set(false);
        },
        studio_with_take(frames),
    );
    harness.state_mut().set_mode(mode);
    harness.run_steps(2);
    harness.get_by_label(tab).click();
    // Warm-up: layout, fonts and galleys settle.
    harness.run_steps(6);
    let mut cheapest = usize::MAX;
    let mut largest = 0;
    for _ in 0..3 {
        REQUESTED.set(0);
        LARGEST.set(0);
        harness.step();
        cheapest = cheapest.min(REQUESTED.get());
        largest = largest.max(LARGEST.get());
    }
    (cheapest, largest)
}

#[test]
fn a_long_take_on_the_selected_controller_costs_a_frame_nothing_more() {
    for (mode, tab) in
        [(Mode::Perform, "Layers"), (Mode::Perform, "Curves"), (Mode::Design, "Layers")]
    {
        let (short, short_largest) = frame_cost(10, mode, tab);
        let (long, long_largest) = frame_cost(20_000, mode, tab);
        println!("{mode:?} {tab}: 10 frames {short} B, 20,000 frames {long} B a frame");
        assert!(
            long <= short + 16 * 1024,
            "{mode:?} {tab}: a 20,000-frame take costs {long} B a frame, a 10-frame one {short} B"
        );
        let largest = short_largest.max(long_largest);
        assert!(largest < 64 * 1024, "{mode:?} {tab}: one allocation of {largest} B in a frame");
    }
}
