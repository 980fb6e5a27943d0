//! Evaluation over lanes returns, in every lane, exactly the bits the scalar evaluation writes
//! for that lane's input: on every demo's performance, on scattered inputs that stretch the
//! tail past its reach (FABRIK, straight chains), next to a non-finite lane, and on ropes with
//! poles and Euler channels, short enough for the lanes' chain solver and too long for it.

use esk_core::{
    ChannelMask, Character, EvalBuffers, Evaluator, LANES, LaneBuffers, Manipulator,
    ManipulatorKind, ManipulatorValue, Marker, MarkerOutputs, Playback, Pole, RotationMode,
    Session, SetOptions, Setup,
};
use esk_creatures::Demo;
use esk_rig::{SkeletonBuilder, Transform};
use glam::{DQuat, DVec3};

/// Asserts that lane by lane the lanes' results equal scalar evaluations of the same inputs,
/// bit for bit (NaN equal to NaN), through both entry points (the one the CPU picks, AVX here,
/// and the baseline build). Returns the FABRIK passes seen over the lanes.
fn assert_lanes_match(
    evaluator: &Evaluator,
    inputs: [&[DVec3]; LANES],
    lanes: &mut LaneBuffers,
    context: &str,
) -> usize {
    let mut passes = 0;
    for (entry, baseline) in [("evaluate_lanes", false), ("evaluate_lanes_baseline", true)] {
        if baseline {
            evaluator.evaluate_lanes_baseline(inputs, lanes);
        } else {
            evaluator.evaluate_lanes(inputs, lanes);
        }
        passes = check_lanes(evaluator, inputs, lanes, &format!("{context} ({entry})"));
    }
    passes
}

/// A value's bits, every NaN the same: which NaN an operation returns depends on operand
/// order, which the compiler may swap.
fn bits_of(v: f64) -> u64 {
    if v.is_nan() { f64::NAN.to_bits() } else { v.to_bits() }
}

fn check_lanes(
    evaluator: &Evaluator,
    inputs: [&[DVec3]; LANES],
    lanes: &LaneBuffers,
    context: &str,
) -> usize {
    let mut passes = 0;
    for (i, input) in inputs.iter().enumerate() {
        let mut expected = evaluator.buffers();
        evaluator.evaluate(input, &mut expected);
        let mut got = evaluator.buffers();
        lanes.lane_into(i, &mut got);
        let bits = |b: &EvalBuffers| {
            let mut v: Vec<u64> = Vec::new();
            b.controllers.iter().for_each(|c| v.extend(c.to_array().map(bits_of)));
            for value in &b.values {
                v.extend(value.translation.to_array().map(bits_of));
                v.extend(value.rotation.to_array().map(bits_of));
            }
            for l in &b.locals {
                v.extend(l.translation.to_array().map(bits_of));
                v.extend(l.rotation.to_array().map(bits_of));
                v.extend(l.scale.to_array().map(bits_of));
            }
            b.model_from_joint.iter().for_each(|m| v.extend(m.to_cols_array().map(bits_of)));
            for r in &b.ik {
                v.extend([u64::from(r.reached), bits_of(r.error), r.iterations as u64]);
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
            assert_lanes_match(
                evaluator,
                crate::lane_views(&inputs),
                &mut lanes,
                &format!("{demo:?} frame {start}"),
            );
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
        passes += assert_lanes_match(
            evaluator,
            crate::lane_views(&inputs),
            &mut lanes,
            &format!("group {group}"),
        );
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
    assert_lanes_match(evaluator, crate::lane_views(&inputs), &mut lanes, "non-finite lanes");
}

/// A rope of `bones` bones arcing along +z under a root, an IK handle from its first joint
/// to its tip with a locator pole, a joint manipulator on the root blended in Euler angles,
/// and one set over all three whose markers pull the tip in, push it out past its reach and
/// turn the root.
fn rope(bones: usize) -> Evaluator {
    let mut b = SkeletonBuilder::new();
    b.joint("root", None, Transform::IDENTITY);
    let mut parent = "root".to_owned();
    for k in 0..=bones {
        let name = format!("rope{k}");
        // Each joint turns a little: the rope rests as an arc, its chord 1.5 % short of its length.
        let offset = if k == 0 { DVec3::Y } else { DVec3::new(0.0, 0.0, 0.1) };
        let bend = DQuat::from_rotation_x(0.6 / bones as f64);
        b.joint(&name, Some(&parent), Transform::from_translation_rotation(offset, bend));
        parent = name;
    }
    let character = Character::new("rope", b.build().expect("skeleton"));
    let skeleton = &character.skeleton;
    let joint = |name: &str| skeleton.find(name).expect(name);
    let mut setup = Setup::new();
    let pole = Manipulator {
        name: "pole".into(),
        kind: ManipulatorKind::Locator {
            parent: None,
            rest: Transform::from_translation(DVec3::new(1.0, 1.0, 0.5)),
            axes: esk_core::SpaceAxes::Joint,
        },
        mask: ChannelMask::ALL,
    };
    let pole = setup.manipulator_add(skeleton, pole).expect("pole");
    let mut ik =
        Manipulator::ik(skeleton, "rope_ik", joint("rope0"), joint(&format!("rope{bones}")));
    if let ManipulatorKind::Ik(handle) = &mut ik.kind {
        handle.pole = Pole::Locator(pole);
    }
    let ik = setup.manipulator_add(skeleton, ik).expect("ik");
    let root =
        setup.manipulator_add(skeleton, Manipulator::joint(skeleton, joint("root"))).expect("root");
    let ids = vec![ik, pole, root];
    let set = setup.set_add_individual(&character, "rope", ids.clone(), DVec3::ZERO).expect("set");
    let options = SetOptions { rotation: RotationMode::Euler, ..SetOptions::default() };
    setup.set_options(set, options).expect("options");
    let rest: Vec<ManipulatorValue> = ids
        .iter()
        .map(|id| {
            setup.manipulator(*id).expect("listed").rest_value(skeleton, &character.rest_model)
        })
        .collect();
    let reach = 0.1 * bones as f64;
    let markers = [(0.0, 0.9, 0.0), (1.0, 0.4, 0.3), (-1.0, 1.3, -0.2), (0.0, 0.995, 1.0)];
    for (x, tip_scale, turn) in markers {
        let mut pose = rest.clone();
        pose[0].translation = DVec3::new(0.2 * x, 1.0, reach * tip_scale);
        pose[2].rotation = DQuat::from_rotation_y(turn);
        let position = DVec3::new(x, (turn * 3.0).round(), 0.0);
        setup
            .marker_add(set, Marker { position, outputs: MarkerOutputs::Pose(pose) })
            .expect("marker");
    }
    Evaluator::new(&character, &setup).expect("rope compiles")
}

/// Ropes the lanes' chain solver takes (20 bones) and one it leaves to the scalar path lane by
/// lane (40 bones, over its limit): both exact, across curls, FABRIK and straight chains.
#[test]
fn lanes_match_scalar_evaluation_on_ropes_with_poles_and_euler_channels() {
    for bones in [20, 40] {
        let evaluator = rope(bones);
        let mut lanes = evaluator.lane_buffers();
        let mut passes = 0;
        for group in 0..200 {
            let inputs: [Vec<DVec3>; LANES] = std::array::from_fn(|i| {
                let t = (group * LANES + i) as f64 * 0.013;
                vec![DVec3::new(2.5 * (3.0 * t).sin(), 1.5 * (2.0 * t).cos(), 0.0)]
            });
            passes += assert_lanes_match(
                &evaluator,
                crate::lane_views(&inputs),
                &mut lanes,
                &format!("{bones} bones, group {group}"),
            );
        }
        assert!(passes > 0, "{bones} bones: some frames take FABRIK");
    }
}
