//! Frames and the hierarchy (DESIGN §4) on the iguana setup.

use esk_core::creatures::iguana_setup;
use esk_core::{EvalBuffers, Evaluator, Frame, MarkerOutputs, SetId, SetKind, Setup};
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

#[test]
fn moving_the_root_through_the_global_set_carries_everything_rigidly() {
    let (character, mut setup) = iguana_setup();
    let mut evaluator = Evaluator::new(&character, &setup).expect("compile");
    let input = nudged_input(&evaluator);
    let before = evaluate(&evaluator, &input);
    let spine = setup.set_by_name("Spine").expect("global set");
    assert_eq!(setup.frame(&character.skeleton, spine).expect("frame"), Frame::World);
    // 5 m and 90° about two axes, applied to the pelvis pose of every global-set marker.
    let moved = DAffine3::from_translation(DVec3::new(5.0, 0.0, 0.0))
        * DAffine3::from_quat(
            DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)
                * DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2),
        );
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
    for (j, (a, b)) in before.model_from_joint.iter().zip(&after.model_from_joint).enumerate() {
        assert!(
            affine_error(&(moved * *a), b) < 1e-9,
            "joint {j} did not move rigidly: {:e}",
            affine_error(&(moved * *a), b)
        );
    }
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
