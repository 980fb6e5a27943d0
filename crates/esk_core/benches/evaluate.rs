//! Evaluation of the iguana setup (top controllers in → model-space joint matrices out), for
//! one character and for a crowd of 10,000 at 1 and 2 threads. Run with `benches/run.sh`.
//! Inputs are the scripted crawl, computed before timing. Each crowd member keeps its model
//! matrices; the working buffers are one per thread (an evaluation keeps no state).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use esk_core::creatures::{IguanaScript, iguana_setup};
use esk_core::{EvalBuffers, Evaluator};
use glam::{DAffine3, DVec3};

const CROWD: usize = 10_000;
/// Frames of scripted input computed before timing (24 s at 30 fps): the benches time the
/// evaluation alone, not the script that stands in for a performer.
const INPUT_FRAMES: usize = 720;

struct Crowd {
    evaluator: Evaluator,
    /// `INPUT_FRAMES` inputs of `sets` positions each, frame after frame.
    inputs: Vec<DVec3>,
    sets: usize,
    /// What each member keeps: its model-space joint matrices. An evaluation carries nothing
    /// over from the frame before, so the working buffers are one per thread.
    poses: Vec<Vec<DAffine3>>,
    scratch: Vec<EvalBuffers>,
}

impl Crowd {
    fn new(size: usize) -> Self {
        let (character, setup) = iguana_setup();
        let evaluator = Evaluator::new(&character, &setup).expect("compile");
        let script = IguanaScript::new(&setup, &evaluator).expect("script");
        let mut input = evaluator.rest_input();
        let sets = input.len();
        let mut inputs = Vec::with_capacity(INPUT_FRAMES * sets);
        for frame in 0..INPUT_FRAMES {
            script.input_at(frame as f64 / 30.0, &mut input);
            inputs.extend_from_slice(&input);
        }
        let scratch = vec![evaluator.buffers(); 2];
        let poses = vec![scratch[0].model_from_joint.clone(); size];
        let mut crowd = Self { evaluator, inputs, sets, poses, scratch };
        crowd.frame(0, 1);
        crowd
    }

    /// Members walk the same crawl at different phases.
    fn phase(member: usize) -> usize {
        member * 7
    }

    /// Frame `frame` for every member, split over `threads` scoped threads.
    fn frame(&mut self, frame: usize, threads: usize) {
        assert!(threads <= self.scratch.len(), "working buffers for {threads} threads");
        let chunk = self.poses.len().div_ceil(threads);
        let (evaluator, inputs, sets) = (&self.evaluator, &self.inputs, self.sets);
        std::thread::scope(|scope| {
            let parts = self.poses.chunks_mut(chunk).zip(&mut self.scratch);
            for (t, (part, buffers)) in parts.enumerate() {
                scope.spawn(move || {
                    for (i, pose) in part.iter_mut().enumerate() {
                        let f = (frame + Self::phase(t * chunk + i)) % INPUT_FRAMES;
                        evaluator.evaluate(&inputs[f * sets..(f + 1) * sets], buffers);
                        pose.copy_from_slice(&buffers.model_from_joint);
                    }
                });
            }
        });
    }
}

fn single(c: &mut Criterion) {
    let mut crowd = Crowd::new(1);
    let mut frame = 0;
    let mut group = c.benchmark_group("iguana");
    group.throughput(Throughput::Elements(1));
    group.bench_function("evaluate_one", |b| {
        b.iter(|| {
            frame += 1;
            let start = (frame % INPUT_FRAMES) * crowd.sets;
            let input = &crowd.inputs[start..start + crowd.sets];
            crowd.evaluator.evaluate(black_box(input), &mut crowd.scratch[0]);
            black_box(&crowd.scratch[0].model_from_joint);
        })
    });
    group.finish();
}

fn crowd(c: &mut Criterion) {
    let mut crowd = Crowd::new(CROWD);
    let mut group = c.benchmark_group("iguana_crowd");
    group.sample_size(20).measurement_time(Duration::from_secs(8));
    group.throughput(Throughput::Elements(CROWD as u64));
    for threads in [1, 2] {
        let mut frame = 0;
        group.bench_with_input(
            BenchmarkId::new("frame_10000", threads),
            &threads,
            |b, &threads| {
                b.iter(|| {
                    frame += 1;
                    crowd.frame(frame, threads);
                })
            },
        );
    }
    group.finish();
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    single(&mut criterion);
    crowd(&mut criterion);
    criterion.final_summary();
    report();
}

/// Prints the derived figures from criterion's own estimates of this run.
fn report() {
    let Some(one) = estimate_ns("iguana/evaluate_one") else { return };
    let t1 = estimate_ns("iguana_crowd/frame_10000/1");
    let t2 = estimate_ns("iguana_crowd/frame_10000/2");
    println!("\n== esk_core evaluation summary ==");
    println!(
        "one iguana, top controllers → model matrices: {:.3} µs per character-frame (budget 2 µs: {:.2}× of budget)",
        one / 1e3,
        one / 2e3
    );
    if let (Some(t1), Some(t2)) = (t1, t2) {
        let per_second = |ns: f64| CROWD as f64 / (ns * 1e-9);
        println!(
            "crowd of {CROWD}: {:.2} ms per frame on 1 thread ({:.0} characters/s)",
            t1 / 1e6,
            per_second(t1)
        );
        println!(
            "crowd of {CROWD}: {:.2} ms per frame on 2 threads ({:.0} characters/s; budget 16.7 ms: {:.2}× of budget)",
            t2 / 1e6,
            per_second(t2),
            t2 / 16.7e6
        );
        println!(
            "2-thread speed-up over 1 thread: {:.2}×; crowd member vs single character: {:.2}×",
            t1 / t2,
            t1 / CROWD as f64 / one
        );
    }
}

fn estimate_ns(id: &str) -> Option<f64> {
    let dir =
        std::env::var_os("CARGO_TARGET_DIR").map(std::path::PathBuf::from).unwrap_or_else(|| {
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target")
        });
    let path = dir.join("criterion").join(id).join("new/estimates.json");
    let text = std::fs::read_to_string(path).ok()?;
    let start = text.find("\"median\"")?;
    let point = text[start..].find("\"point_estimate\":")? + start + "\"point_estimate\":".len();
    let end = text[point..].find([',', '}'])? + point;
    text[point..end].trim().parse().ok()
}
