//! IK on the built-in iguana's legs (analytic two-bone) and tail (FABRIK), through the core's
//! handle values: targets and orientations in the space joint, poles, reach, bone lengths.

use esk_core::{
    Character, EvalBuffers, Evaluator, Manipulator, ManipulatorKind, ManipulatorValue, Pole, Setup,
};
use esk_creatures::Creature;
use esk_rig::{JointId, Transform, rigid, rotation_angle_between};
use glam::{DQuat, DVec3};

const LEGS: [&str; 4] = ["l_front_leg_ik", "r_front_leg_ik", "l_rear_leg_ik", "r_rear_leg_ik"];

struct Rig {
    character: Character,
    setup: Setup,
}

/// The iguana's default manipulators; with `locator_poles`, each leg's pole is a locator placed
/// by the test (so the pole is known independently of the solver).
fn rig(locator_poles: bool) -> Rig {
    let built = Creature::Iguana.build();
    let character = built.character;
    let mut setup = Setup::new();
    for mut m in built.manipulators {
        if locator_poles && LEGS.contains(&m.name.as_str()) {
            let pole = setup
                .manipulator_add(
                    &character.skeleton,
                    Manipulator {
                        name: format!("{}_pole", m.name),
                        kind: ManipulatorKind::Locator {
                            parent: None,
                            rest: Transform::IDENTITY,
                            axes: esk_core::SpaceAxes::Joint,
                        },
                        mask: esk_core::ChannelMask::ALL,
                    },
                )
                .expect("locator");
            if let ManipulatorKind::Ik(ik) = &mut m.kind {
                ik.pole = Pole::Locator(pole);
            }
        }
        setup.manipulator_add(&character.skeleton, m).expect("manipulator");
    }
    Rig { character, setup }
}

fn chain(rig: &Rig, handle: &str) -> (Vec<JointId>, Option<JointId>) {
    let m =
        rig.setup.manipulator(rig.setup.manipulator_by_name(handle).expect("handle")).expect("m");
    match m.kind {
        ManipulatorKind::Ik(ik) => {
            (rig.character.skeleton.chain(ik.start, ik.end).expect("chain"), ik.space)
        }
        _ => panic!("{handle} is not an IK handle"),
    }
}

fn bone_lengths(buffers: &EvalBuffers, chain: &[JointId]) -> Vec<f64> {
    let p = |j: JointId| buffers.model_from_joint[j.index()].translation;
    chain.windows(2).map(|w| p(w[0]).distance(p(w[1]))).collect()
}

fn slot(evaluator: &Evaluator, rig: &Rig, name: &str) -> usize {
    evaluator.manipulator_slot(rig.setup.manipulator_by_name(name).expect("name")).expect("slot")
}

#[test]
fn rest_handles_reproduce_the_rest_pose() {
    let rig = rig(false);
    let evaluator = Evaluator::new(&rig.character, &rig.setup).expect("compile");
    let buffers = crate::at_rest(&evaluator);
    for (j, (got, rest)) in
        buffers.model_from_joint.iter().zip(&rig.character.rest_model).enumerate()
    {
        assert!(
            crate::affine_error(got, rest) < 1e-9,
            "joint {}",
            rig.character.skeleton.name(JointId(j as u32))
        );
    }
}

#[test]
fn legs_bend_in_the_pole_plane_and_end_at_the_handle_orientation() {
    let rig = rig(true);
    let evaluator = Evaluator::new(&rig.character, &rig.setup).expect("compile");
    let mut checked = 0;
    for (n, handle) in LEGS.iter().enumerate() {
        let (chain, space) = chain(&rig, handle);
        for step in 0..40 {
            let mut buffers = crate::at_rest(&evaluator);
            let lengths = bone_lengths(&buffers, &chain);
            let s = step as f64;
            let offset =
                DVec3::new((s * 0.7).sin() * 0.05, (s * 0.3).cos() * 0.04, (s * 1.3).sin() * 0.06);
            let handle_slot = slot(&evaluator, &rig, handle);
            let rest_value = buffers.values[handle_slot];
            let rotation = DQuat::from_euler(
                glam::EulerRot::XYZEx,
                0.3 * (s * 0.5).sin(),
                0.2 * s.cos(),
                0.1 * n as f64,
            );
            buffers.values[handle_slot] =
                ManipulatorValue { translation: rest_value.translation + offset, rotation };
            let pole_model = DVec3::new(
                if handle.starts_with('l') { 0.6 } else { -0.6 },
                0.3 + 0.01 * s,
                0.2 * (s * 0.2).cos(),
            );
            buffers.values[slot(&evaluator, &rig, &format!("{handle}_pole"))].translation =
                pole_model;
            evaluator.pose_from_values(&mut buffers);
            let space_model = rigid(
                &space.map_or(glam::DAffine3::IDENTITY, |s| buffers.model_from_joint[s.index()]),
            );
            let target = space_model.transform_point3(rest_value.translation + offset);
            let p = |j: JointId| buffers.model_from_joint[j.index()].translation;
            let (hip, knee, end) = (p(chain[0]), p(chain[1]), p(chain[2]));
            if hip.distance(target) > 0.97 * (lengths[0] + lengths[1]) {
                continue; // unreachable targets are the next test's
            }
            assert!(
                end.distance(target) < 1e-9,
                "{handle} step {step}: end misses the target by {:e}; reach {} of {:?}",
                end.distance(target),
                hip.distance(target),
                lengths
            );
            let normal = (target - hip).cross(pole_model - hip).normalize();
            assert!(
                (knee - hip).dot(normal).abs() < 1e-6,
                "{handle} step {step}: knee off the pole plane"
            );
            let end_rotation =
                DQuat::from_mat3(&rigid(&buffers.model_from_joint[chain[2].index()]).matrix3);
            let wanted = DQuat::from_mat3(&space_model.matrix3) * rotation;
            assert!(
                rotation_angle_between(end_rotation, wanted) < 1e-4,
                "{handle}: end orientation"
            );
            for (a, b) in lengths.iter().zip(bone_lengths(&buffers, &chain)) {
                assert!((a - b).abs() < 1e-6 * a, "{handle}: bone length {a} became {b}");
            }
            checked += 1;
        }
    }
    assert!(checked >= 120, "only {checked} reachable targets");
}

#[test]
fn unreachable_targets_straighten_legs_and_tail_toward_them() {
    let rig = rig(false);
    let evaluator = Evaluator::new(&rig.character, &rig.setup).expect("compile");
    for handle in LEGS.into_iter().chain(["tail_ik"]) {
        let (chain, _) = chain(&rig, handle);
        let mut buffers = crate::at_rest(&evaluator);
        let lengths = bone_lengths(&buffers, &chain);
        let handle_slot = slot(&evaluator, &rig, handle);
        buffers.values[handle_slot].translation += DVec3::new(3.0, -1.0, 2.0);
        evaluator.pose_from_values(&mut buffers);
        let report_index = evaluator.ik_handles().position(|s| s == handle_slot).expect("handle");
        assert!(!buffers.ik[report_index].reached, "{handle} claims to reach 3 m away");
        let p = |j: JointId| buffers.model_from_joint[j.index()].translation;
        let pelvis = rigid(&buffers.model_from_joint[0]);
        let target = pelvis.transform_point3(buffers.values[handle_slot].translation);
        let aim = (target - p(chain[0])).normalize();
        for j in &chain[1..] {
            let along = (p(*j) - p(chain[0])).normalize();
            assert!(
                along.distance(aim) < 1e-6,
                "{handle}: joint off the straight line to the target"
            );
        }
        for (a, b) in lengths.iter().zip(bone_lengths(&buffers, &chain)) {
            assert!((a - b).abs() < 1e-6 * a, "{handle}: bone length {a} became {b}");
        }
    }
}

#[test]
fn tail_follows_its_curls() {
    let (character, setup) = esk_creatures::iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    let rig = Rig { character, setup };
    let (chain, space) = chain(&rig, "tail_ik");
    let handle_slot = slot(&evaluator, &rig, "tail_ik");
    let report_index = evaluator.ik_handles().position(|s| s == handle_slot).expect("handle");
    let tail = rig.setup.set_by_name("Tail").expect("Tail");
    let tail_slot = evaluator.slot(tail).expect("slot");
    let markers: Vec<DVec3> =
        rig.setup.set(tail).expect("set").markers.iter().map(|m| m.position).collect();
    let mut buffers = crate::at_rest(&evaluator);
    let lengths = bone_lengths(&buffers, &chain);
    let total: f64 = lengths.iter().sum();
    let at = |j: JointId| buffers.model_from_joint[j.index()].translation;
    // The curl reaches as far as the rest pose's tip (FABRIK beyond).
    let rest_reach = at(chain[chain.len() - 1]).distance(at(chain[0])) / total;
    let mut input = evaluator.rest_input();
    let (mut worst_inside, mut worst_near_full) = (0.0f64, 0.0f64);
    // Sweep the controller from the neutral marker to each curl, hold 12 frames, sweep back.
    let mut frame = |input: &mut Vec<DVec3>, target: DVec3, step: usize| {
        input[tail_slot] = markers[0].lerp(target, step as f64 / 24.0);
        evaluator.evaluate(input, &mut buffers);
        let report = buffers.ik[report_index];
        assert!(report.iterations <= 10);
        let model = &buffers.model_from_joint;
        let handle = buffers.values[handle_slot].translation;
        let goal = space.map_or(handle, |s| rigid(&model[s.index()]).transform_point3(handle));
        let tip = model[chain[chain.len() - 1].index()].translation;
        let reach = goal.distance(model[chain[0].index()].translation) / total;
        let error = tip.distance(goal) / total;
        if reach < rest_reach {
            worst_inside = worst_inside.max(error);
        } else if reach < 1.0 {
            worst_near_full = worst_near_full.max(error);
        }
        for (a, b) in lengths.iter().zip(bone_lengths(&buffers, &chain)) {
            assert!((a - b).abs() < 1e-6 * a, "tail bone length {a} became {b}");
        }
        report
    };
    for target in &markers[1..] {
        (0..=24)
            .chain(std::iter::repeat_n(24, 12))
            .for_each(|step| _ = frame(&mut input, *target, step));
        let settled = frame(&mut input, *target, 24);
        assert!(settled.reached, "{target}: {settled:?}");
        (0..=24).rev().for_each(|step| _ = frame(&mut input, *target, step));
    }
    // Inside the rest pose's reach the curl is exact; beyond it (0.2 % short of straight),
    // FABRIK's ten passes near full extension leave up to 1.5e-4 of the length (measured).
    assert!(worst_inside < 1e-9, "worst tip error {worst_inside:e} of the tail's length");
    assert!(worst_near_full < 2e-4, "near full reach {worst_near_full:e} of the tail's length");
}

/// A long chain's pose is a function of its target, not of what was shown before: a scrub,
/// a jump and playing through give the same tail.
#[test]
fn scrubbing_shows_the_same_pose_whatever_came_before() {
    let (character, project) = esk_creatures::Demo::Iguana.build();
    let tip = character.skeleton.find("tail7").expect("tail tip").index();
    let session = || esk_core::Session::new(project.clone(), character.clone()).expect("session");
    let mut direct = session();
    let jumped = direct.evaluate_at(300.0).model_from_joint[tip].translation;
    let mut scrubbed = session();
    for frame in [10.0, 250.0, 420.0, 100.0] {
        scrubbed.evaluate_at(frame);
    }
    let after_scrub = scrubbed.evaluate_at(300.0).model_from_joint[tip].translation;
    assert!(after_scrub.distance(jumped) < 1e-12, "{}", after_scrub.distance(jumped));
    let mut played = session();
    for frame in 0..=300 {
        played.evaluate_at(f64::from(frame));
    }
    let through = played.buffers().model_from_joint[tip].translation;
    // Before the curl solve, FABRIK warm-started from the frame before: 9 mm apart here.
    assert!(through.distance(jumped) < 1e-12, "{}", through.distance(jumped));
}

/// FABRIK compressing a nearly straight chain buckles it into a zigzag (before the curl: bends
/// of 20–60° alternating in direction at every tail joint, 2,800 opposite pairs over the
/// crawl's 700 frames). The tail must bend one way along its length: consecutive bends (both
/// over 2°) never turn about opposite axes, and no joint bends much more than the others.
#[test]
fn the_crawling_tail_bends_smoothly_without_zigzag() {
    let (character, project) = esk_creatures::Demo::Iguana.build();
    let tail: Vec<usize> = (1..=7)
        .map(|i| character.skeleton.find(&format!("tail{i}")).expect("tail joint").index())
        .collect();
    let frames = project.performance.timeline.frames;
    let mut session = esk_core::Session::new(project, character).expect("session");
    let mut zigzags = 0;
    let mut worst_spread = 0.0f64;
    for frame in 0..frames {
        let model = &session.evaluate_at(f64::from(frame)).model_from_joint;
        let bones: Vec<DVec3> = tail
            .windows(2)
            .map(|w| (model[w[1]].translation - model[w[0]].translation).normalize())
            .collect();
        let bends: Vec<DVec3> = bones.windows(2).map(|b| b[0].cross(b[1])).collect();
        let angles: Vec<f64> = bends.iter().map(|b| b.length().asin().to_degrees()).collect();
        for (pair, angle) in bends.windows(2).zip(angles.windows(2)) {
            if angle[0] > 2.0 && angle[1] > 2.0 && pair[0].dot(pair[1]) < 0.0 {
                zigzags += 1;
            }
        }
        let (low, high) =
            angles.iter().fold((f64::MAX, 0.0f64), |(l, h), a| (l.min(*a), h.max(*a)));
        worst_spread = worst_spread.max(high - low);
    }
    assert_eq!(zigzags, 0, "opposite consecutive tail bends over {frames} frames");
    // Measured: 1.3° at most between the tail's most and least bent joints.
    assert!(worst_spread < 5.0, "tail bends spread over {worst_spread:.1}°");
}

/// Non-finite or absurd controller input (a corrupt take, a broken device) does not panic and
/// poisons nothing: the next finite frame solves as in a fresh evaluator.
#[test]
fn a_non_finite_frame_leaves_no_trace() {
    let (character, setup) = esk_creatures::iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    let tail = evaluator.slot(setup.set_by_name("Tail").expect("Tail")).expect("slot");
    let mut input = evaluator.rest_input();
    input[tail] += DVec3::new(0.05, 0.03, 0.02);
    let mut fresh = evaluator.buffers();
    evaluator.evaluate(&input, &mut fresh);
    let mut used = evaluator.buffers();
    for bad in [DVec3::NAN, DVec3::INFINITY, DVec3::new(1e300, -1e300, 0.0)] {
        let mut broken = input.clone();
        broken.iter_mut().for_each(|x| *x = bad);
        evaluator.evaluate(&broken, &mut used);
        evaluator.evaluate(&input, &mut used);
        for (a, b) in used.model_from_joint.iter().zip(&fresh.model_from_joint) {
            assert!(crate::affine_error(a, b) < 1e-12, "after {bad}: {a:?} vs {b:?}");
        }
    }
}

/// Turns and moves the pelvis (the legs' space joint) from rest and returns where the left
/// front foot ends up, model space, with the leg handle's target along `axes`.
fn foot_after_pelvis_moves(axes: esk_core::SpaceAxes, turn: DQuat, shift: DVec3) -> (DVec3, DQuat) {
    let mut rig = rig(false);
    let id = rig.setup.manipulator_by_name("l_front_leg_ik").expect("leg");
    rig.setup.ik_set_axes(id, axes).expect("an IK handle");
    let evaluator = Evaluator::new(&rig.character, &rig.setup).expect("compile");
    let mut buffers = crate::at_rest(&evaluator);
    let pelvis = &mut buffers.values[slot(&evaluator, &rig, "pelvis")];
    pelvis.rotation = turn * pelvis.rotation;
    pelvis.translation += shift;
    evaluator.pose_from_values(&mut buffers);
    let foot = rig.character.skeleton.find("l_hand").expect("front foot");
    let model = buffers.model_from_joint[foot.index()];
    (model.translation, esk_rig::rotation_of(&model))
}

#[test]
fn a_planted_leg_target_follows_the_pelvis_position_but_not_its_turn() {
    let rig = rig(false);
    let foot = rig.character.skeleton.find("l_hand").expect("front foot");
    let rest = rig.character.rest_model[foot.index()];
    let (rest_position, rest_rotation) = (rest.translation, esk_rig::rotation_of(&rest));
    let yaw = DQuat::from_rotation_y(0.12) * DQuat::from_rotation_z(0.05);
    let shift = DVec3::new(0.01, -0.005, 0.03);
    // Along model axes the foot stays put while the pelvis turns, and moves with its position.
    let (position, rotation) =
        foot_after_pelvis_moves(esk_core::SpaceAxes::Model, yaw, DVec3::ZERO);
    assert!(position.distance(rest_position) < 1e-12, "moved {}", position.distance(rest_position));
    assert!(rotation_angle_between(rotation, rest_rotation) < 1e-9);
    let (position, _) = foot_after_pelvis_moves(esk_core::SpaceAxes::Model, yaw, shift);
    assert!(position.distance(rest_position + shift) < 1e-12);
    // Along the pelvis's own axes the same turn swings the foot (the sliding it prevents).
    let (position, rotation) =
        foot_after_pelvis_moves(esk_core::SpaceAxes::Joint, yaw, DVec3::ZERO);
    let swing = position.distance(rest_position);
    assert!(swing > 0.01, "the turn swings a pelvis-space target by {swing} m");
    assert!(rotation_angle_between(rotation, rest_rotation) > 0.1);
}
