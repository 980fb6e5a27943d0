//! Evaluation of the iguana setup (top controllers in → model-space joint matrices out), for
//! one character and for a crowd of 10,000 at 1 and 2 threads. Run with `benches/run.sh`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use esk_core::creatures::{IguanaScript, iguana_setup};
use esk_core::{EvalBuffers, Evaluator};
use glam::DVec3;

const CROWD: usize = 10_000;

struct Crowd {
    evaluator: Evaluator,
    script: IguanaScript,
    members: Vec<(Vec<DVec3>, EvalBuffers)>,
}

impl Crowd {
    fn new(size: usize) -> Self {
        let (character, setup) = iguana_setup();
        let evaluator = Evaluator::new(&character, &setup).expect("compile");
        let script = IguanaScript::new(&setup, &evaluator).expect("script");
        let members = (0..size)
            .map(|i| {
                let mut input = evaluator.rest_input();
                script.input_at(i as f64 * 0.037, &mut input);
                let mut buffers = evaluator.buffers();
                evaluator.evaluate(&input, &mut buffers);
                (input, buffers)
            })
            .collect();
        Self { evaluator, script, members }
    }

    /// One frame for every member, split over `threads` scoped threads.
    fn frame(&mut self, time_s: f64, threads: usize) {
        let chunk = self.members.len().div_ceil(threads);
        let (evaluator, script) = (&self.evaluator, &self.script);
        std::thread::scope(|scope| {
            for (t, part) in self.members.chunks_mut(chunk).enumerate() {
                scope.spawn(move || {
                    for (i, (input, buffers)) in part.iter_mut().enumerate() {
                        let phase = (t * chunk + i) as f64 * 0.037;
                        script.input_at(time_s + phase, input);
                        evaluator.evaluate(input, buffers);
                    }
                });
            }
        });
    }
}

fn single(c: &mut Criterion) {
    let mut crowd = Crowd::new(1);
    let mut time_s = 0.0;
    let mut group = c.benchmark_group("iguana");
    group.throughput(Throughput::Elements(1));
    group.bench_function("evaluate_one", |b| {
        b.iter(|| {
            time_s += 1.0 / 30.0;
            let (input, buffers) = &mut crowd.members[0];
            crowd.script.input_at(time_s, input);
            crowd.evaluator.evaluate(black_box(input), buffers);
            black_box(&buffers.model_from_joint);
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
        let mut time_s = 0.0;
        group.bench_with_input(
            BenchmarkId::new("frame_10000", threads),
            &threads,
            |b, &threads| {
                b.iter(|| {
                    time_s += 1.0 / 30.0;
                    crowd.frame(time_s, threads);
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
