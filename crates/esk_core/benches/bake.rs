//! Baking and reducing the 700-frame crawling iguana (the demo project), and a crowd of 1,000
//! iguanas baked at 1 and 2 threads (frames over lanes). Run with `benches/run.sh`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use esk_core::bake::bake;
use esk_core::paper::stats::{GroupTolerance, KeyShape, reduce_channels};
use esk_core::reduce::{JointTolerance, reduce_joints};
use esk_core::{Evaluator, LANES, Playback, Session};
use esk_creatures::Demo;
use esk_rig::Transform;

const FRAMES: usize = 700;
const CROWD: usize = 1_000;

fn iguana() -> Session {
    let (character, project) = Demo::Iguana.build();
    Session::new(project, character).expect("the demo compiles")
}

fn single(c: &mut Criterion) {
    let session = iguana();
    let mut group = c.benchmark_group("iguana_bake");
    group.sample_size(30);
    group.throughput(Throughput::Elements(FRAMES as u64));
    let (evaluator, playback) = (session.evaluator(), session.playback());
    let (setup, timeline) = (&session.project().setup, &session.project().performance.timeline);
    assert_eq!(timeline.frames as usize, FRAMES, "the demo's length");
    let bake_all = || bake(evaluator, playback, setup, timeline, 1, |_| {});
    group.bench_function("bake_700_frames", |b| {
        b.iter(|| black_box(bake_all()));
    });
    let dense = bake_all();
    let joints = dense.dense_joints();
    let extent = session.character().rest_extent();
    group.bench_function("reduce_joints_value", |b| {
        let tolerance = JointTolerance::Value { translation: 1e-3 * extent, rotation_deg: 0.5 };
        b.iter(|| black_box(reduce_joints(&joints, tolerance, None)));
    });
    let parents: Vec<Vec<f64>> = joints.iter().map(|f| vec![1.0; f.len()]).collect();
    group.bench_function("reduce_joints_visual", |b| {
        let tolerance = JointTolerance::Visual { displacement: 0.002, reach: 0.1 * extent };
        b.iter(|| black_box(reduce_joints(&joints, tolerance, Some(&parents))));
    });
    group.bench_function("reduce_channel_groups_hermite", |b| {
        b.iter(|| {
            black_box(reduce_channels(
                &dense,
                GroupTolerance::RangeFraction(0.01),
                KeyShape::FittedHermite,
            ))
        });
    });
    group.finish();
}

/// Every member bakes the same performance, offset in time, into its own joint tracks, four
/// frames at a time over lanes.
fn crowd_bake(
    evaluator: &Evaluator,
    playback: &Playback,
    threads: usize,
    tracks: &mut [Vec<Transform>],
) {
    let chunk = tracks.len().div_ceil(threads);
    std::thread::scope(|scope| {
        for (t, part) in tracks.chunks_mut(chunk).enumerate() {
            scope.spawn(move || {
                let mut inputs = [(); LANES].map(|_| evaluator.rest_input());
                let mut lanes = evaluator.lane_buffers();
                let joints = evaluator.skeleton().len();
                for (i, track) in part.iter_mut().enumerate() {
                    let offset = ((t * chunk + i) % 36) as f64;
                    for (g, frames) in track.chunks_mut(LANES * joints).enumerate() {
                        for (lane, input) in inputs.iter_mut().enumerate() {
                            playback.input_at((g * LANES + lane) as f64 + offset, input);
                        }
                        let views = std::array::from_fn(|i| inputs[i].as_slice());
                        evaluator.evaluate_lanes(views, &mut lanes);
                        for (lane, frame) in frames.chunks_mut(joints).enumerate() {
                            lanes.locals_into(lane, frame);
                        }
                    }
                }
            });
        }
    });
}

fn crowd(c: &mut Criterion) {
    let session = iguana();
    let evaluator = session.evaluator().clone();
    let playback = session.playback().clone();
    let joints = session.character().skeleton.len();
    let mut tracks = vec![vec![Transform::IDENTITY; FRAMES * joints]; CROWD];
    let mut group = c.benchmark_group("iguana_crowd_bake");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.throughput(Throughput::Elements((CROWD * FRAMES) as u64));
    for threads in [1, 2] {
        group.bench_with_input(
            BenchmarkId::new("bake_1000x700", threads),
            &threads,
            |b, &threads| {
                b.iter(|| crowd_bake(&evaluator, &playback, threads, &mut tracks));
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
}
