//! Edits are validated, and marker edits refresh the solve.

use esk_core::{
    Evaluator, Manipulator, ManipulatorKind, Marker, MarkerAdded, MarkerOutputs, SetupError,
};
use esk_creatures::{Creature, iguana_setup};
use glam::DVec3;

#[test]
fn a_joint_is_never_driven_twice() {
    let (character, mut setup) = iguana_setup();
    let s = &character.skeleton;
    let knee = Manipulator::joint(s, s.find("l_shin").expect("joint"));
    assert!(matches!(setup.manipulator_add(s, knee), Err(SetupError::JointConflict { .. })));
    let head_again = Manipulator {
        name: "head2".into(),
        ..Manipulator::joint(s, s.find("head").expect("head"))
    };
    assert!(matches!(setup.manipulator_add(s, head_again), Err(SetupError::JointConflict { .. })));
}

#[test]
fn cycles_and_double_parents_are_rejected_with_a_reason() {
    let built = Creature::Iguana.build();
    let character = built.character;
    let s = &character.skeleton;
    let mut setup = esk_core::Setup::new();
    // An IK handle whose space joint is inside its own chain moves its own frame.
    let mut handle =
        Manipulator::ik(s, "spine_ik", s.find("spine1").expect("j"), s.find("spine4").expect("j"));
    if let ManipulatorKind::Ik(ik) = &mut handle.kind {
        ik.space = s.find("spine2");
    }
    let id = setup.manipulator_add(s, handle).expect("manipulator");
    let error =
        setup.set_add_individual(&character, "loop", vec![id], DVec3::ZERO).expect_err("cycle");
    assert!(matches!(error, SetupError::Cycle(_)), "{error}");
    assert!(error.to_string().contains("loop"));
    assert_eq!(setup.sets().count(), 0, "a rejected set leaves nothing behind");

    let (character, mut setup) = iguana_setup();
    let left = setup.set_by_name("Left legs").expect("set");
    let again = setup.set_add_synchronizing(&character, "again", vec![left], DVec3::ZERO);
    assert!(matches!(again, Err(SetupError::AlreadyDriven(..))));
}

#[test]
fn marker_edits_refresh_the_solve() {
    let (character, mut setup) = iguana_setup();
    let head = setup.set_by_name("Head").expect("Head");
    let mut evaluator = Evaluator::new(&character, &setup).expect("compile");
    let slot = evaluator.slot(head).expect("slot");
    let head_manipulator =
        evaluator.manipulator_slot(setup.manipulator_by_name("head").expect("m")).expect("slot");
    let pose_at = |evaluator: &Evaluator, x: DVec3| {
        let mut input = evaluator.rest_input();
        input[slot] = x;
        let mut buffers = evaluator.buffers();
        evaluator.evaluate(&input, &mut buffers);
        buffers.values[head_manipulator]
    };
    let registered = match &setup.set(head).expect("set").markers[1].outputs {
        MarkerOutputs::Pose(p) => p[0],
        MarkerOutputs::Controllers(_) => panic!("individual"),
    };
    // Move marker 1 far out: the pose now appears there.
    let moved_to = DVec3::new(0.3, 0.2, 0.4);
    setup.marker_move(head, 1, moved_to).expect("move");
    evaluator.refit_set(&setup, head).expect("refit");
    assert!(crate::value_error(&pose_at(&evaluator, moved_to), &registered) < 1e-9);
    // Re-pose it.
    let mut new_pose = registered;
    new_pose.rotation = glam::DQuat::from_rotation_z(0.4);
    setup.marker_repose(head, 1, MarkerOutputs::Pose(vec![new_pose])).expect("repose");
    evaluator.refit_set(&setup, head).expect("refit");
    assert!(crate::value_error(&pose_at(&evaluator, moved_to), &new_pose) < 1e-9);
    // Registering at (almost) the same place replaces instead of duplicating.
    let near = Marker {
        position: moved_to + DVec3::splat(1e-9),
        outputs: MarkerOutputs::Pose(vec![registered]),
    };
    assert_eq!(setup.marker_add(head, near).expect("add"), MarkerAdded::Replaced(1));
    // Deleting leaves four markers, still solvable.
    setup.marker_remove(head, 1).expect("remove");
    evaluator.refit_set(&setup, head).expect("refit");
    assert_eq!(setup.set(head).expect("set").markers.len(), 4);
    // Bad input is an error, not a panic.
    assert!(setup.marker_move(head, 0, DVec3::NAN).is_err());
    assert!(setup.marker_remove(head, 99).is_err());
    let wrong = Marker { position: DVec3::ONE, outputs: MarkerOutputs::Controllers(vec![]) };
    assert!(matches!(setup.marker_add(head, wrong), Err(SetupError::OutputsMismatch { .. })));
}

#[test]
fn deleting_a_synchronizing_set_frees_its_children() {
    let (character, mut setup) = iguana_setup();
    let legs = setup.set_by_name("Left & right legs").expect("set");
    let left = setup.set_by_name("Left legs").expect("set");
    assert!(!setup.is_top(left));
    setup.set_remove(legs).expect("remove");
    assert!(setup.is_top(left));
    // The crawling set lost that child and its column in every marker.
    let crawling = setup.set_by_controller("Crawling").expect("set");
    for m in &setup.set(crawling).expect("set").markers {
        assert!(matches!(&m.outputs, MarkerOutputs::Controllers(p) if p.len() == 1));
    }
    Evaluator::new(&character, &setup).expect("still compiles");
}

#[test]
fn a_marker_registered_from_the_current_pose_reproduces_it() {
    let (character, mut setup) = iguana_setup();
    let head = setup.set_by_name("Head").expect("Head");
    let mut evaluator = Evaluator::new(&character, &setup).expect("compile");
    let slot = evaluator.slot(head).expect("slot");
    let head_manipulator =
        evaluator.manipulator_slot(setup.manipulator_by_name("head").expect("m")).expect("slot");
    // Pose mode: the animator turns the head by hand, then registers at a new controller spot.
    let mut buffers = crate::at_rest(&evaluator);
    buffers.values[head_manipulator].rotation =
        glam::DQuat::from_rotation_z(0.3) * glam::DQuat::from_rotation_y(-0.2);
    let posed = buffers.values[head_manipulator];
    let outputs = evaluator.capture(&setup, head, &buffers).expect("capture");
    let spot = DVec3::new(-0.08, 0.12, 0.25);
    assert_eq!(
        setup.marker_add(head, Marker { position: spot, outputs }).expect("add"),
        MarkerAdded::New(5)
    );
    evaluator.refit_set(&setup, head).expect("refit");
    let mut input = evaluator.rest_input();
    input[slot] = spot;
    evaluator.evaluate(&input, &mut buffers);
    assert!(crate::value_error(&buffers.values[head_manipulator], &posed) < 1e-9);
    // A synchronizing set captures its children's controller positions.
    let crawling = setup.set_by_controller("Crawling").expect("Crawling");
    match evaluator.capture(&setup, crawling, &buffers).expect("capture") {
        MarkerOutputs::Controllers(positions) => assert_eq!(positions.len(), 2),
        MarkerOutputs::Pose(_) => panic!("synchronizing sets capture controllers"),
    }
}

#[test]
fn a_driven_controller_under_an_empty_set_stays_put_frame_after_frame() {
    let (character, mut setup) = iguana_setup();
    let head = setup.set_by_name("Head").expect("Head");
    let rest = setup.set(head).expect("set").controller;
    // A synchronizing set without markers drives nothing yet: its child rests plus its offset.
    setup.set_add_synchronizing(&character, "empty", vec![head], DVec3::ZERO).expect("sync");
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    let slot = evaluator.slot(head).expect("slot");
    let mut input = evaluator.rest_input();
    input[slot] = DVec3::new(0.01, 0.0, 0.0);
    let mut buffers = evaluator.buffers();
    for _ in 0..3 {
        evaluator.evaluate(&input, &mut buffers);
        assert!(
            buffers.controllers[slot].distance(rest + input[slot]) < 1e-12,
            "offset accumulated"
        );
    }
}

#[test]
fn an_ik_pole_must_be_an_existing_locator_and_stays_while_used() {
    let built = Creature::Iguana.build();
    let s = &built.character.skeleton;
    let mut setup = esk_core::Setup::new();
    let head = setup
        .manipulator_add(s, Manipulator::joint(s, s.find("head").expect("head")))
        .expect("head");
    let mut leg =
        Manipulator::ik(s, "leg", s.find("l_thigh").expect("j"), s.find("l_foot").expect("j"));
    if let ManipulatorKind::Ik(ik) = &mut leg.kind {
        ik.pole = esk_core::Pole::Locator(head);
    }
    assert!(matches!(setup.manipulator_add(s, leg.clone()), Err(SetupError::NotALocator(_))));
    let locator = Manipulator {
        name: "knee_target".into(),
        kind: ManipulatorKind::Locator {
            parent: None,
            rest: esk_rig::Transform::IDENTITY,
            axes: esk_core::SpaceAxes::Joint,
        },
        mask: esk_core::ChannelMask::ALL,
    };
    let pole = setup.manipulator_add(s, locator).expect("locator");
    if let ManipulatorKind::Ik(ik) = &mut leg.kind {
        ik.pole = esk_core::Pole::Locator(pole);
    }
    setup.manipulator_add(s, leg).expect("leg with a locator pole");
    assert!(matches!(setup.manipulator_remove(pole), Err(SetupError::ManipulatorInUse(..))));
    Evaluator::new(&built.character, &setup).expect("compiles");
}

#[test]
fn the_marker_region_covers_the_markers_and_flags_extrapolation() {
    let (_, setup) = iguana_setup();
    let head = setup.set_by_controller("Head").expect("head");
    let region = setup.marker_region(head).expect("five markers");
    for marker in &setup.set(head).unwrap().markers {
        assert!(region.contains(marker.position));
    }
    // The Head markers: a centre and four at ±0.05 in x and y, all at z = 0.2. Every nearest
    // neighbour is 0.05 away, so the box grows by 0.025: ±0.075 in x and y, ±0.025 in z.
    let centre = DVec3::new(0.0, 0.06, 0.2);
    let expected = DVec3::new(0.075, 0.075, 0.025);
    assert!((region.min - (centre - expected)).abs().max_element() < 1e-12, "{region:?}");
    assert!((region.max - (centre + expected)).abs().max_element() < 1e-12, "{region:?}");
    assert!(region.contains(centre + DVec3::Z * 0.02), "flat layouts have thickness");
    assert!(!region.contains(centre + DVec3::Z * 0.03));
    assert!(!region.contains(centre + DVec3::X * 0.08));
    let mouth = setup.set_by_controller("Mouth").expect("mouth");
    assert!(setup.marker_region(mouth).is_some());
}

#[test]
fn marker_weights_are_one_at_their_own_marker_and_sum_to_one() {
    let (_, setup) = iguana_setup();
    let tail = setup.set_by_name("Tail").expect("tail set");
    let markers: Vec<DVec3> =
        setup.set(tail).expect("set").markers.iter().map(|m| m.position).collect();
    let fit = setup.marker_weights(tail).expect("cardinal functions");
    for (i, at) in markers.iter().enumerate() {
        let w = fit.eval(*at);
        for (j, wj) in w.iter().enumerate() {
            let expected = if i == j { 1.0 } else { 0.0 };
            assert!((wj - expected).abs() < 1e-9, "marker {i}: weight {j} = {wj}");
        }
    }
    let between = 0.5 * (markers[0] + markers[1]) + DVec3::splat(0.01);
    let sum: f64 = fit.eval(between).iter().sum();
    assert!((sum - 1.0).abs() < 1e-9, "weights sum to {sum} between markers");
}
