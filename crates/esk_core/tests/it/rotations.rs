//! Rotation blending (DESIGN §3): the branch at 180°, the quaternion fallback, and the
//! extrapolation figures.

use esk_core::rotation::{chordal_mean, from_log, to_log};
use esk_core::{
    Character, Evaluator, Manipulator, ManipulatorValue, Marker, MarkerOutputs, RotationMode,
    SetOptions, Setup,
};
use esk_rig::{SkeletonBuilder, Transform, polar_rotation, rotation_angle_between};
use glam::{DMat3, DQuat, DVec3};

/// A root with one child joint "arm", and a set over the arm's rotation with one marker per
/// rotation at x = 0, 1, 2, …
fn one_joint_set(rotations: &[DQuat], mode: RotationMode) -> (Evaluator, Setup, usize) {
    let mut b = SkeletonBuilder::new();
    b.joint("root", None, Transform::IDENTITY);
    b.joint("arm", Some("root"), Transform::from_translation(DVec3::Y));
    let character = Character::new("test", b.build().expect("skeleton"));
    let mut setup = Setup::new();
    let arm = Manipulator::joint(&character.skeleton, character.skeleton.find("arm").expect("arm"));
    let id = setup.manipulator_add(&character.skeleton, arm).expect("manipulator");
    let set = setup.set_add_individual(&character, "arm", vec![id], DVec3::ZERO).expect("set");
    let options = SetOptions { rotation: mode, ..SetOptions::default() };
    setup.set_options(set, options).expect("options");
    for (i, q) in rotations.iter().enumerate() {
        let value = ManipulatorValue { translation: DVec3::Y, rotation: *q };
        let marker =
            Marker { position: DVec3::X * i as f64, outputs: MarkerOutputs::Pose(vec![value]) };
        setup.marker_add(set, marker).expect("marker");
    }
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    let slot = evaluator.slot(set).expect("slot");
    (evaluator, setup, slot)
}

fn rotation_at(evaluator: &Evaluator, slot: usize, x: DVec3) -> DQuat {
    let mut input = evaluator.rest_input();
    input[slot] = x;
    let mut buffers = evaluator.buffers();
    evaluator.evaluate(&input, &mut buffers);
    buffers.values[0].rotation
}

#[test]
fn plus_and_minus_170_blend_through_180_in_both_modes() {
    let keys =
        [DQuat::from_rotation_x(170f64.to_radians()), DQuat::from_rotation_x(-170f64.to_radians())];
    for mode in [RotationMode::LogMap, RotationMode::Euler] {
        let (evaluator, _, slot) = one_joint_set(&keys, mode);
        for (x, degrees) in [(0.5, 180.0), (0.25, 175.0), (0.75, 185.0)] {
            let q = rotation_at(&evaluator, slot, DVec3::X * x);
            let expected = DQuat::from_rotation_x(f64::to_radians(degrees));
            let error = rotation_angle_between(q, expected).to_degrees();
            assert!(error < 1e-7, "{mode:?} at {x}: {error}° from {degrees}°");
        }
    }
}

#[test]
fn a_marker_past_the_branch_cut_takes_the_quaternion_fallback_and_says_so() {
    let near = [
        DQuat::IDENTITY,
        DQuat::IDENTITY,
        DQuat::IDENTITY,
        DQuat::from_rotation_x(120f64.to_radians()),
    ];
    let (evaluator, _, slot) = one_joint_set(&near, RotationMode::LogMap);
    assert!(evaluator.report(slot).quaternion_fallback.is_empty());
    let far = [
        DQuat::IDENTITY,
        DQuat::IDENTITY,
        DQuat::IDENTITY,
        DQuat::from_rotation_x(178f64.to_radians()),
    ];
    let (evaluator, _, slot) = one_joint_set(&far, RotationMode::LogMap);
    assert_eq!(evaluator.report(slot).quaternion_fallback, vec!["arm".to_owned()]);
    for (i, key) in far.iter().enumerate() {
        let q = rotation_at(&evaluator, slot, DVec3::X * i as f64);
        assert!(rotation_angle_between(q, *key) < 1e-9, "fallback must still hit marker {i}");
    }
}

#[test]
fn extrapolation_figures() {
    let axis = DVec3::new(0.0, 1.0, 1.0).normalize();
    let keys = [
        DQuat::IDENTITY,
        DQuat::from_rotation_x(100f64.to_radians()),
        DQuat::from_axis_angle(axis, 100f64.to_radians()),
    ];
    let cases = [([0.0, 1.5, -0.5], 149.3, 158.1, 106.6), ([-0.5, 1.5, 0.0], 149.8, 150.0, 117.2)];
    let blend = |reference: DQuat, c: &[f64; 3]| {
        let v: DVec3 = keys.iter().zip(c).map(|(k, w)| to_log(reference, *k) * *w).sum();
        from_log(reference, v)
    };
    for (c, log_mean, log_first, polar) in cases {
        let mean = chordal_mean(&keys);
        assert!(!mean.medoid);
        let angle = |q: DQuat| rotation_angle_between(DQuat::IDENTITY, q).to_degrees();
        let about_mean = angle(blend(mean.rotation, &c));
        let about_first = angle(blend(keys[0], &c));
        let sum =
            keys.iter().zip(c).fold(DMat3::ZERO, |acc, (k, w)| acc + DMat3::from_quat(*k) * w);
        let polar_angle = angle(polar_rotation(sum).expect("polar"));
        assert!((about_mean - log_mean).abs() < 0.05, "log map about the mean: {about_mean}");
        assert!(
            (about_first - log_first).abs() < 0.05,
            "log map about the first key: {about_first}"
        );
        assert!((polar_angle - polar).abs() < 0.05, "polar: {polar_angle}");
    }
}
