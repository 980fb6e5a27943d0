//! A fixed bake loop for profilers (see `profile_evaluate.rs`): the 700-frame crawling iguana
//! demo baked `N` times.
//!
//! `cargo build --release -p esk_core --example profile_bake && \
//!  valgrind --tool=callgrind target/release/examples/profile_bake 20`

use std::time::Instant;

use esk_core::Session;
use esk_core::bake::bake;
use esk_creatures::Demo;

const FRAMES: usize = 700;

fn main() {
    let rounds: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(200);
    let (character, project) = Demo::Iguana.build();
    let session = Session::new(project, character).expect("the demo compiles");
    let (setup, timeline) = (&session.project().setup, &session.project().performance.timeline);
    assert_eq!(timeline.frames as usize, FRAMES, "the demo's length");
    let start = Instant::now();
    let mut keys = 0;
    for _ in 0..rounds {
        let baked = bake(session.evaluator(), session.playback(), setup, timeline, 1, |_| {});
        keys += std::hint::black_box(baked).joints.len();
    }
    let per_bake = start.elapsed().as_secs_f64() / rounds as f64;
    println!(
        "{rounds} bakes of {FRAMES} frames ({keys} frames in all): {:.3} ms per bake",
        per_bake * 1e3
    );
}
