//! Evaluation over lanes returns, in every lane, exactly the bits the scalar evaluation writes
//! for that lane's input: on every demo's performance, on scattered inputs that stretch the
//! tail past its reach (FABRIK, straight chains), and next to a non-finite lane.

use esk_core::creatures::Demo;
use esk_core::{EvalBuffers, Evaluator, LANES, LaneBuffers, Playback, Session};
use glam::DVec3;

/// Asserts that lane by lane the lanes' results equal scalar evaluations of the same inputs,
/// bit for bit (NaN equal to NaN). Returns the FABRIK passes seen, per lane.
fn assert_lanes_match(
    evaluator: &Evaluator,
    inputs: [&[DVec3]; LANES],
    lanes: &mut LaneBuffers,
    context: &str,
) -> usize {
    evaluator.evaluate_lanes(inputs, lanes);
    let mut passes = 0;
    for (i, input) in inputs.iter().enumerate() {
        let mut expected = evaluator.buffers();
        evaluator.evaluate(input, &mut expected);
        let mut got = evaluator.buffers();
        lanes.lane_into(i, &mut got);
        let bits = |b: &EvalBuffers| {
            let mut v: Vec<u64> = Vec::new();
            b.controllers.iter().for_each(|c| v.extend(c.to_array().map(f64::to_bits)));
            for value in &b.values {
                v.extend(value.translation.to_array().map(f64::to_bits));
                v.extend(value.rotation.to_array().map(f64::to_bits));
            }
            for l in &b.locals {
                v.extend(l.translation.to_array().map(f64::to_bits));
                v.extend(l.rotation.to_array().map(f64::to_bits));
                v.extend(l.scale.to_array().map(f64::to_bits));
            }
            b.model_from_joint.iter().for_each(|m| v.extend(m.to_cols_array().map(f64::to_bits)));
            for r in &b.ik {
                v.extend([u64::from(r.reached), r.error.to_bits(), r.iterations as u64]);
            }
            v
        };
        let (want, have) = (bits(&expected), bits(&got));
        let first = want.iter().zip(&have).position(|(a, b)| a != b);
        assert!(first.is_none(), "{context}, lane {i}: first differing word {first:?}");
        passes += expected.ik.iter().map(|r| r.iterations).sum::<usize>();
    }
    passes
}

#[test]
fn lanes_match_scalar_evaluation_on_every_demo() {
    for demo in
        [Demo::Iguana, Demo::RunningMan, Demo::RunningManExaggerated, Demo::Fish, Demo::Mouse]
    {
        let (character, project) = demo.build();
        let frames = project.performance.timeline.frames as usize;
        let session = Session::new(project, character).expect("demo compiles");
        let evaluator = session.evaluator();
        let playback = Playback::new(&session.project().performance, evaluator);
        let mut lanes = evaluator.lane_buffers();
        let mut inputs = [(); LANES].map(|_| evaluator.rest_input());
        // Consecutive frames in one pass, and frames a quarter of the take apart.
        for start in 0..frames {
            for (i, input) in inputs.iter_mut().enumerate() {
                let spread = if start % 2 == 0 { i } else { i * frames / LANES };
                playback.input_at(((start + spread) % frames) as f64, input);
            }
            let views = std::array::from_fn(|i| inputs[i].as_slice());
            assert_lanes_match(evaluator, views, &mut lanes, &format!("{demo:?} frame {start}"));
        }
    }
}

#[test]
fn lanes_match_scalar_evaluation_far_from_the_performance() {
    let (character, project) = Demo::Iguana.build();
    let session = Session::new(project, character).expect("demo compiles");
    let evaluator = session.evaluator();
    let rest = evaluator.rest_input();
    let extent = session.character().rest_extent();
    let mut lanes = evaluator.lane_buffers();
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut passes = 0;
    for group in 0..3_000 {
        let scale = [0.05, 0.3, 1.0, 3.0][group % 4] * extent;
        let inputs: [Vec<DVec3>; LANES] = std::array::from_fn(|_| {
            rest.iter().map(|r| *r + DVec3::new(uniform(), uniform(), uniform()) * scale).collect()
        });
        let views = std::array::from_fn(|i| inputs[i].as_slice());
        passes += assert_lanes_match(evaluator, views, &mut lanes, &format!("group {group}"));
    }
    // The tail was stretched past its rest reach often enough to take FABRIK.
    assert!(passes > 100, "FABRIK passes over 12,000 scattered inputs: {passes}");
}

#[test]
fn a_non_finite_lane_leaves_the_others_exact() {
    let (character, project) = Demo::Iguana.build();
    let session = Session::new(project, character).expect("demo compiles");
    let evaluator = session.evaluator();
    let playback = Playback::new(&session.project().performance, evaluator);
    let mut lanes = evaluator.lane_buffers();
    let mut inputs = [(); LANES].map(|_| evaluator.rest_input());
    for (i, input) in inputs.iter_mut().enumerate() {
        playback.input_at(100.0 + i as f64, input);
    }
    inputs[1][0].x = f64::NAN;
    inputs[2][0].y = f64::INFINITY;
    let views = std::array::from_fn(|i| inputs[i].as_slice());
    assert_lanes_match(evaluator, views, &mut lanes, "non-finite lanes");
}
