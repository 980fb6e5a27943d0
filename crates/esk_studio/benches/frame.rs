//! Engine work per studio frame: the crawling iguana evaluated and its body skinned on the
//! CPU (the budget: ≤ 1 ms for one, ≤ 16 ms for 100 on 2 cores). Evaluation alone runs
//! in the same process as the baseline. Run with `benches/run.sh`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use esk_core::{EvalBuffers, Evaluator};
use esk_creatures::{Creature, IguanaScript, iguana_setup};
use esk_studio::Body;
use glam::DVec3;

struct Member {
    input: Vec<DVec3>,
    buffers: EvalBuffers,
    body: Body,
}

struct Crowd {
    evaluator: Evaluator,
    script: IguanaScript,
    members: Vec<Member>,
}

impl Crowd {
    fn new(size: usize) -> Self {
        let (character, setup) = iguana_setup();
        let evaluator = Evaluator::new(&character, &setup).expect("compile");
        let script = IguanaScript::new(&setup, &evaluator).expect("script");
        let body = Body::builtin(Creature::Iguana, &character.rest_model);
        let members = (0..size)
            .map(|_| Member {
                input: evaluator.rest_input(),
                buffers: evaluator.buffers(),
                body: body.clone(),
            })
            .collect();
        Self { evaluator, script, members }
    }

    /// One frame for every member on `threads` scoped threads; `skin` adds the body.
    fn frame(&mut self, time_s: f64, threads: usize, skin: bool) {
        let chunk = self.members.len().div_ceil(threads);
        let (evaluator, script) = (&self.evaluator, &self.script);
        std::thread::scope(|scope| {
            for (t, part) in self.members.chunks_mut(chunk).enumerate() {
                scope.spawn(move || {
                    for (i, member) in part.iter_mut().enumerate() {
                        let phase = (t * chunk + i) as f64 * 0.037;
                        script.input_at(time_s + phase, &mut member.input);
                        evaluator.evaluate(&member.input, &mut member.buffers);
                        if skin {
                            member.body.pose(&member.buffers.model_from_joint);
                        }
                        black_box(&member.body.positions);
                    }
                });
            }
        });
    }
}

fn one(c: &mut Criterion) {
    let mut crowd = Crowd::new(1);
    let vertices = crowd.members[0].body.vertex_count();
    let mut group = c.benchmark_group(format!("studio_frame_iguana_{vertices}_vertices"));
    for (name, skin) in [("evaluate", false), ("evaluate_and_skin", true)] {
        let mut time_s = 0.0;
        group.bench_function(name, |b| {
            b.iter(|| {
                time_s += 1.0 / 60.0;
                let member = &mut crowd.members[0];
                crowd.script.input_at(time_s, &mut member.input);
                crowd.evaluator.evaluate(black_box(&member.input), &mut member.buffers);
                if skin {
                    member.body.pose(&member.buffers.model_from_joint);
                }
                black_box(&member.body.positions);
            })
        });
    }
    group.finish();
}

fn hundred(c: &mut Criterion) {
    let mut crowd = Crowd::new(100);
    let mut group = c.benchmark_group("studio_frame_100_iguanas");
    group.sample_size(20).measurement_time(Duration::from_secs(6));
    group.throughput(Throughput::Elements(100));
    for (name, skin, threads) in
        [("evaluate", false, 2), ("evaluate_and_skin", true, 1), ("evaluate_and_skin", true, 2)]
    {
        let mut time_s = 0.0;
        group.bench_with_input(
            BenchmarkId::new(name, format!("{threads}_threads")),
            &threads,
            |b, &threads| {
                b.iter(|| {
                    time_s += 1.0 / 60.0;
                    crowd.frame(time_s, threads, skin);
                })
            },
        );
    }
    group.finish();
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    one(&mut criterion);
    hundred(&mut criterion);
    criterion.final_summary();
}
