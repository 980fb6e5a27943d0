//! Evaluation of the iguana setup (top controllers in → model-space joint matrices out): one
//! character at a time, four at a time over lanes, and a crowd of 10,000 at 1 and 2 threads
//! (over lanes; on 2 threads one at a time too, the baseline). Run with `benches/run.sh`.
//! Inputs are the scripted crawl, computed before timing. Each crowd member keeps its model
//! matrices; the working buffers are one per thread (an evaluation keeps no state).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use esk_core::{EvalBuffers, Evaluator, LANES, LaneBuffers};
use esk_creatures::{IguanaScript, iguana_setup};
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
    lanes: Vec<LaneBuffers>,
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
        let lanes = vec![evaluator.lane_buffers(); 2];
        let poses = vec![scratch[0].model_from_joint.clone(); size];
        let mut crowd = Self { evaluator, inputs, sets, poses, scratch, lanes };
        crowd.frame(0, 1, Mode::Lanes);
        crowd
    }

    fn input(&self, frame: usize, member: usize) -> &[DVec3] {
        let f = (frame + Self::phase(member)) % INPUT_FRAMES;
        &self.inputs[f * self.sets..(f + 1) * self.sets]
    }

    /// Members walk the same crawl at different phases.
    fn phase(member: usize) -> usize {
        member * 7
    }

    /// Frame `frame` for every member, split over `threads` scoped threads.
    fn frame(&mut self, frame: usize, threads: usize, mode: Mode) {
        assert!(threads <= self.scratch.len(), "working buffers for {threads} threads");
        // Whole groups of lanes per thread.
        let chunk = self.poses.len().div_ceil(threads).next_multiple_of(LANES);
        let mut poses = std::mem::take(&mut self.poses);
        let mut scratch = std::mem::take(&mut self.scratch);
        let mut lanes = std::mem::take(&mut self.lanes);
        let crowd = &*self;
        std::thread::scope(|scope| {
            let parts = poses.chunks_mut(chunk).zip(scratch.iter_mut().zip(&mut lanes));
            for (t, (part, (buffers, lanes))) in parts.enumerate() {
                let first = t * chunk;
                scope.spawn(move || match mode {
                    Mode::OneAtATime => {
                        for (i, pose) in part.iter_mut().enumerate() {
                            crowd.evaluator.evaluate(crowd.input(frame, first + i), buffers);
                            pose.copy_from_slice(&buffers.model_from_joint);
                        }
                    }
                    Mode::Lanes => {
                        for (g, group) in part.chunks_mut(LANES).enumerate() {
                            let member = |i: usize| first + g * LANES + i.min(group.len() - 1);
                            let inputs = std::array::from_fn(|i| crowd.input(frame, member(i)));
                            crowd.evaluator.evaluate_lanes(inputs, lanes);
                            for (i, pose) in group.iter_mut().enumerate() {
                                lanes.model_from_joint_into(i, pose);
                            }
                        }
                    }
                });
            }
        });
        (self.poses, self.scratch, self.lanes) = (poses, scratch, lanes);
    }
}

#[derive(Clone, Copy)]
enum Mode {
    OneAtATime,
    Lanes,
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
    // The same setup as a game gets it: the extension's JSON read back by esk_runtime.
    let json = serde_json::to_vec(&crowd.evaluator.program().data()).expect("program JSON");
    let data = serde_json::from_slice(&json).expect("program JSON reads");
    let program = esk_runtime::Program::from_data(&data).expect("program loads");
    let mut buffers = program.buffers();
    group.bench_function("runtime_one", |b| {
        b.iter(|| {
            frame += 1;
            let start = (frame % INPUT_FRAMES) * crowd.sets;
            let input = &crowd.inputs[start..start + crowd.sets];
            program.evaluate_bank(0, black_box(input), &mut buffers);
            black_box(&buffers.model_from_joint);
        })
    });
    group.throughput(Throughput::Elements(LANES as u64));
    let mut lanes = crowd.evaluator.lane_buffers();
    group.bench_function("evaluate_lanes", |b| {
        b.iter(|| {
            frame += LANES;
            let inputs = std::array::from_fn(|i| crowd.input(frame + i, 0));
            crowd.evaluator.evaluate_lanes(black_box(inputs), &mut lanes);
            black_box(&lanes.model_from_joint);
        })
    });
    group.finish();
}

fn crowd(c: &mut Criterion) {
    let mut crowd = Crowd::new(CROWD);
    let mut group = c.benchmark_group("iguana_crowd");
    group.sample_size(20).measurement_time(Duration::from_secs(8));
    group.throughput(Throughput::Elements(CROWD as u64));
    for (name, threads, mode) in [
        ("lanes", 1, Mode::Lanes),
        ("lanes", 2, Mode::Lanes),
        ("one_at_a_time", 2, Mode::OneAtATime),
    ] {
        let mut frame = 0;
        group.bench_with_input(
            BenchmarkId::new(format!("frame_10000_{name}"), threads),
            &threads,
            |b, &threads| {
                b.iter(|| {
                    frame += 1;
                    crowd.frame(frame, threads, mode);
                })
            },
        );
    }
    group.finish();
}

/// The story demo through its playback across the walk → run switch (frames 160–190: the
/// inertialized offsets and the contact pins at work) against the same frames of its first
/// bank with the lane and contacts cleared: what banks and contacts cost an evaluation.
fn banks(c: &mut Criterion) {
    let (character, project) = esk_creatures::Demo::Story.build();
    let evaluator = Evaluator::new(&character, &project.setup).expect("compile");
    let story = esk_core::Playback::new(&project.performance, &evaluator);
    let mut plain = project.performance;
    plain.bank_switches_set(Vec::new(), |_| true).expect("empty lane");
    let contacts = esk_core::contacts::Contacts { tracks: Vec::new(), ..plain.contacts().clone() };
    plain.contacts_set(contacts).expect("no contacts");
    let plain = esk_core::Playback::new(&plain, &evaluator);
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    let mut group = c.benchmark_group("story");
    group.throughput(Throughput::Elements(1));
    for (name, playback) in [("plain_first_bank", &plain), ("switch_and_contacts", &story)] {
        let mut frame = 0usize;
        group.bench_function(name, |b| {
            b.iter(|| {
                frame = (frame + 1) % 30;
                let at = 160.0 + frame as f64;
                playback.evaluate(&evaluator, black_box(at), &mut input, &mut buffers);
                black_box(&buffers.model_from_joint);
            })
        });
    }
    group.finish();
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    single(&mut criterion);
    crowd(&mut criterion);
    banks(&mut criterion);
    criterion.final_summary();
    report();
}

/// Prints the derived figures from criterion's own estimates of this run.
fn report() {
    if let (Some(plain), Some(story)) =
        (estimate_ns("story/plain_first_bank"), estimate_ns("story/switch_and_contacts"))
    {
        println!(
            "story across a switch with contacts: {:.3} µs per frame, {:.2}× its first bank \
             without lane or contacts ({:.3} µs)",
            story / 1e3,
            story / plain,
            plain / 1e3
        );
    }
    let Some(one) = estimate_ns("iguana/evaluate_one") else { return };
    println!("\n== esk_core evaluation summary ==");
    println!(
        "one iguana at a time, top controllers → model matrices: {:.3} µs per character-frame (budget 2 µs: {:.2}× of budget)",
        one / 1e3,
        one / 2e3
    );
    if let Some(runtime) = estimate_ns("iguana/runtime_one") {
        println!(
            "one iguana at a time through esk_runtime, loaded from the extension's JSON: {:.3} µs ({:.3}× esk_core's)",
            runtime / 1e3,
            runtime / one
        );
    }
    if let Some(lanes) = estimate_ns("iguana/evaluate_lanes") {
        let per = lanes / LANES as f64;
        println!(
            "{LANES} iguanas at a time over lanes, one core: {:.3} µs per character-frame (budget 2 µs: {:.2}× of budget; {:.2}× faster than one at a time)",
            per / 1e3,
            per / 2e3,
            one / per
        );
    }
    let t1 = estimate_ns("iguana_crowd/frame_10000_lanes/1");
    let t2 = estimate_ns("iguana_crowd/frame_10000_lanes/2");
    let t2_one = estimate_ns("iguana_crowd/frame_10000_one_at_a_time/2");
    if let (Some(t1), Some(t2)) = (t1, t2) {
        let per_second = |ns: f64| CROWD as f64 / (ns * 1e-9);
        println!(
            "crowd of {CROWD} over lanes: {:.2} ms per frame on 1 thread ({:.0} characters/s)",
            t1 / 1e6,
            per_second(t1)
        );
        println!(
            "crowd of {CROWD} over lanes: {:.2} ms per frame on 2 threads ({:.0} characters/s; budget 16.7 ms: {:.2}× of budget)",
            t2 / 1e6,
            per_second(t2),
            t2 / 16.7e6
        );
        println!(
            "2-thread speed-up over 1 thread: {:.2}×; crowd member vs single character over lanes: {:.2}×",
            t1 / t2,
            t1 / CROWD as f64
                / (estimate_ns("iguana/evaluate_lanes").unwrap_or(f64::NAN) / LANES as f64)
        );
        if let Some(t2_one) = t2_one {
            println!(
                "crowd of {CROWD} one at a time on 2 threads (baseline): {:.2} ms per frame; lanes {:.2}× faster",
                t2_one / 1e6,
                t2_one / t2
            );
        }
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
