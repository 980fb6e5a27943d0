//! Frames and the hierarchy (DESIGN §4) on the iguana setup.

use esk_core::{
    EvalBuffers, Evaluator, Frame, ManipulatorKind, MarkerOutputs, SetId, SetKind, Setup, SpaceAxes,
};
use esk_creatures::iguana_setup;
use glam::{DAffine3, DQuat, DVec3};

use crate::{affine_error, value_error};

/// An input away from rest: every top controller nudged.
fn nudged_input(evaluator: &Evaluator) -> Vec<DVec3> {
    let mut input = evaluator.rest_input();
    for (slot, x) in input.iter_mut().enumerate() {
        if evaluator.is_top(slot) {
            *x += DVec3::new(0.013, -0.021, 0.017) * (1.0 + slot as f64);
        }
    }
    input
}

fn evaluate(evaluator: &Evaluator, input: &[DVec3]) -> EvalBuffers {
    let mut buffers = evaluator.buffers();
    evaluator.evaluate(input, &mut buffers);
    buffers
}

/// 5 m and 90° about two axes.
fn five_metres_and_two_right_angles() -> DAffine3 {
    DAffine3::from_translation(DVec3::new(5.0, 0.0, 0.0))
        * DAffine3::from_quat(
            DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)
                * DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2),
        )
}

/// Applies `moved` to the pelvis pose of every global-set marker of the iguana setup, its leg
/// handles' targets along `legs` axes, and checks that every other set's local channels stay,
/// and their controllers and markers ride rigidly with the root in world. Returns the joints
/// that did not move rigidly.
fn move_the_root(legs: SpaceAxes, moved: DAffine3) -> Vec<String> {
    let (character, mut setup) = iguana_setup();
    let legs_ik: Vec<_> = setup
        .manipulators()
        .filter(|(_, m)| matches!(m.kind, ManipulatorKind::Ik(_)) && m.name.contains("leg"))
        .map(|(id, _)| id)
        .collect();
    assert_eq!(legs_ik.len(), 4);
    for id in legs_ik {
        setup.ik_set_axes(id, legs).expect("an IK handle");
    }
    let mut evaluator = Evaluator::new(&character, &setup).expect("compile");
    let input = nudged_input(&evaluator);
    let before = evaluate(&evaluator, &input);
    let spine = setup.set_by_name("Spine").expect("global set");
    assert_eq!(setup.frame(&character.skeleton, spine).expect("frame"), Frame::World);
    let moved_rotation = DQuat::from_mat3(&moved.matrix3);
    for i in 0..setup.set(spine).expect("set").markers.len() {
        let MarkerOutputs::Pose(mut pose) =
            setup.set(spine).expect("set").markers[i].outputs.clone()
        else {
            panic!("individual set")
        };
        pose[0].translation = moved.transform_point3(pose[0].translation);
        pose[0].rotation = moved_rotation * pose[0].rotation;
        setup.marker_repose(spine, i, MarkerOutputs::Pose(pose)).expect("repose");
    }
    evaluator.refit_set(&setup, spine).expect("refit");
    let after = evaluate(&evaluator, &input);

    let pelvis = setup
        .manipulator_by_name("pelvis")
        .and_then(|id| evaluator.manipulator_slot(id))
        .expect("pelvis");
    for (slot, (a, b)) in before.values.iter().zip(&after.values).enumerate() {
        if slot != pelvis {
            assert!(value_error(a, b) < 1e-9, "manipulator slot {slot} changed locally");
        }
    }
    let not_rigid = before
        .model_from_joint
        .iter()
        .zip(&after.model_from_joint)
        .enumerate()
        .filter(|(_, (a, b))| affine_error(&(moved * **a), b) >= 1e-9)
        .map(|(j, _)| character.skeleton.name(esk_rig::JointId(j as u32)).to_owned())
        .collect();
    let mut carried = 0;
    for (slot, id) in evaluator.set_ids().iter().enumerate() {
        let world_before = evaluator.world_from_frame(slot, &before.model_from_joint);
        let world_after = evaluator.world_from_frame(slot, &after.model_from_joint);
        if evaluator.frame(slot) == Frame::World {
            continue;
        }
        carried += 1;
        assert!(
            before.controllers[slot].distance(after.controllers[slot]) < 1e-9,
            "controller moved locally"
        );
        let points = std::iter::once(before.controllers[slot])
            .chain(setup.set(*id).expect("set").markers.iter().map(|m| m.position));
        for p in points {
            let expected = moved.transform_point3(world_before.transform_point3(p));
            assert!(
                world_after.transform_point3(p).distance(expected) < 1e-9,
                "set {id:?} point not carried"
            );
        }
    }
    assert_eq!(carried, 6, "every set but the two world-frame ones rides on the root");
    not_rigid
}

#[test]
fn moving_the_root_through_the_global_set_carries_everything_rigidly() {
    // Leg targets in the pelvis's own axes: every joint rides with the root.
    let not_rigid = move_the_root(SpaceAxes::Joint, five_metres_and_two_right_angles());
    assert!(not_rigid.is_empty(), "joints that did not move rigidly: {not_rigid:?}");
}

#[test]
fn planted_legs_ride_with_the_root_position_and_keep_their_model_axes() {
    // The built-in iguana's leg targets lie along model axes (planted feet): they follow the
    // root's 5 m but not its turn, like IK feet under a rig's master control, not its hips.
    let shift = DAffine3::from_translation(DVec3::new(5.0, 0.0, 0.0));
    let not_rigid = move_the_root(SpaceAxes::Model, shift);
    assert!(not_rigid.is_empty(), "joints that did not ride the 5 m: {not_rigid:?}");
    let mut not_rigid = move_the_root(SpaceAxes::Model, five_metres_and_two_right_angles());
    not_rigid.sort();
    let mut legs: Vec<String> =
        ["upperarm", "forearm", "hand", "finger", "thigh", "shin", "foot", "toe"]
            .iter()
            .flat_map(|j| ["l", "r"].map(|side| format!("{side}_{j}")))
            .collect();
    legs.sort();
    assert_eq!(not_rigid, legs, "under the turn only the legs keep their model axes");
}

/// Checks that `set`, whose controller is at `position`, reproduces what is registered there
/// when `position` is one of its markers; returns the number of poses checked.
fn reproduces(
    setup: &Setup,
    evaluator: &Evaluator,
    buffers: &EvalBuffers,
    set: SetId,
    position: DVec3,
) -> usize {
    let slot = evaluator.slot(set).expect("slot");
    assert!(
        buffers.controllers[slot].distance(position) < 1e-9,
        "controller of {set:?} not where its parent put it"
    );
    let spatial = setup.set(set).expect("set");
    let Some(marker) = spatial.markers.iter().find(|m| m.position.distance(position) < 1e-12)
    else {
        return 0;
    };
    match (&spatial.kind, &marker.outputs) {
        (SetKind::Individual { manipulators }, MarkerOutputs::Pose(pose)) => {
            for (m, registered) in manipulators.iter().zip(pose) {
                let got = &buffers.values[evaluator.manipulator_slot(*m).expect("slot")];
                assert!(
                    value_error(got, registered) < 1e-9,
                    "{}: pose not reproduced",
                    spatial.name
                );
            }
            1
        }
        (SetKind::Synchronizing { children }, MarkerOutputs::Controllers(positions)) => children
            .iter()
            .zip(positions)
            .map(|(child, p)| reproduces(setup, evaluator, buffers, *child, *p))
            .sum(),
        _ => panic!("marker kind mismatch"),
    }
}

#[test]
fn at_each_synchronizing_marker_descendants_reproduce_their_registered_poses() {
    let (character, setup) = iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    let crawling = setup.set_by_controller("Crawling").expect("Crawling");
    let slot = evaluator.slot(crawling).expect("slot");
    let mut poses = 0;
    for marker in &setup.set(crawling).expect("set").markers {
        let mut input = evaluator.rest_input();
        input[slot] = marker.position;
        let buffers = evaluate(&evaluator, &input);
        poses += reproduces(&setup, &evaluator, &buffers, crawling, marker.position);
    }
    // Four markers × (left legs + right legs) + the two spine bends.
    assert_eq!(poses, 10);
}
