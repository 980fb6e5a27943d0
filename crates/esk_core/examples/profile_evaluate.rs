//! A fixed evaluation loop for profilers: deterministic, so `valgrind --tool=callgrind` gives the
//! same instruction counts run after run (criterion's wall-clock numbers are in `benches/`).
//!
//! `cargo build --release -p esk_core --example profile_evaluate && \
//!  valgrind --tool=callgrind target/release/examples/profile_evaluate 20000`

use std::time::Instant;

use esk_core::Evaluator;
use esk_creatures::{IguanaScript, iguana_setup};

fn main() {
    let frames: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(200_000);
    let (character, setup) = iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).expect("the iguana setup compiles");
    let script = IguanaScript::new(&setup, &evaluator).expect("the iguana has its controllers");
    let mut buffers = evaluator.buffers();
    let mut input = evaluator.rest_input();
    let mut fabrik_passes = 0;
    let start = Instant::now();
    for frame in 0..frames {
        script.input_at(frame as f64 / 30.0, &mut input);
        evaluator.evaluate(&input, &mut buffers);
        fabrik_passes += buffers.ik.iter().map(|r| r.iterations).sum::<usize>();
    }
    let per_frame = start.elapsed().as_secs_f64() / frames as f64;
    println!(
        "{frames} frames: {:.3} µs per character-frame, {:.2} FABRIK passes per frame",
        per_frame * 1e6,
        fabrik_passes as f64 / frames as f64
    );
}
