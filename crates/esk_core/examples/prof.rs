use esk_core::Evaluator;
use esk_core::creatures::{IguanaScript, iguana_setup};
use std::time::Instant;
fn main() {
    let (character, setup) = iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).unwrap();
    let script = IguanaScript::new(&setup, &evaluator).unwrap();
    let mut buffers = evaluator.buffers();
    let mut input = evaluator.rest_input();
    let n: usize = std::env::var("N").ok().and_then(|v| v.parse().ok()).unwrap_or(200_000);
    let mut iters = 0usize;
    let t0 = Instant::now();
    for i in 0..n {
        script.input_at(i as f64 / 30.0, &mut input);
        evaluator.evaluate(&input, &mut buffers);
        iters += buffers.ik.iter().map(|r| r.iterations).sum::<usize>();
    }
    let full = t0.elapsed().as_secs_f64() / n as f64;
    let t0 = Instant::now();
    for _ in 0..n {
        evaluator.pose_from_values(&mut buffers);
    }
    let rig = t0.elapsed().as_secs_f64() / n as f64;
    let t0 = Instant::now();
    for i in 0..n {
        script.input_at(i as f64 / 30.0, &mut input);
    }
    let scr = t0.elapsed().as_secs_f64() / n as f64;
    println!(
        "full {:.3} µs, rig {:.3} µs, script {:.3} µs, mean fabrik iterations {:.2}",
        full * 1e6,
        rig * 1e6,
        scr * 1e6,
        iters as f64 / n as f64
    );
}
