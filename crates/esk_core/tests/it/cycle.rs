//! Cycles from markers: a synchronizing set's phase markers from its children's, sides
//! alternating, and a looping key curve through a set's markers.

use esk_core::cycle::{CycleError, marker_cycle, phase_markers};
use esk_core::{Command, Marker, MarkerOutputs, SetId, Setup};
use esk_creatures::Creature;
use glam::DVec3;

/// The humanoid's leg handles in "L foot" and "R foot" sets of four markers each (left marker
/// k at (0.1k, 0, 0) from its controller, right at (0, 0.1k, 0)), and "Foot pair" over them.
fn feet() -> (Setup, [SetId; 3]) {
    let built = Creature::Humanoid.build();
    let character = &built.character;
    let mut setup = Setup::new();
    for m in built.manipulators {
        setup.manipulator_add(&character.skeleton, m).expect("defaults");
    }
    let mut side = |name: &str, handle: &str, at: DVec3, step: DVec3| {
        let id = setup.manipulator_by_name(handle).expect(handle);
        let set = setup.set_add_individual(character, name, vec![id], at).expect("set");
        let rest = setup
            .manipulator(id)
            .expect("m")
            .rest_value(&character.skeleton, &character.rest_model);
        for k in 0..4 {
            let mut value = rest;
            value.translation.z += 0.05 * k as f64;
            let marker = Marker {
                position: at + step * k as f64,
                outputs: MarkerOutputs::Pose(vec![value]),
            };
            setup.marker_add(set, marker).expect("marker");
        }
        set
    };
    let l = side("L foot", "l_leg_ik", DVec3::new(0.2, 0.3, 0.4), DVec3::X * 0.1);
    let r = side("R foot", "r_leg_ik", DVec3::new(-0.2, 0.3, 0.4), DVec3::Y * 0.1);
    let pair = setup
        .set_add_synchronizing(character, "Foot pair", vec![l, r], DVec3::new(0.0, 1.0, 0.5))
        .expect("pair");
    (setup, [l, r, pair])
}

fn children_at(command: &Command) -> Vec<(DVec3, Vec<DVec3>)> {
    let Command::Batch(commands) = command else { panic!("a batch") };
    commands
        .iter()
        .map(|c| match c {
            Command::MarkerAdd {
                marker: Marker { position, outputs: MarkerOutputs::Controllers(at) },
                ..
            } => (*position, at.clone()),
            other => panic!("marker additions only: {other:?}"),
        })
        .collect()
}

#[test]
fn phase_markers_put_each_child_at_its_marker_and_alternate_the_mirrored_side() {
    let (setup, [l, r, pair]) = feet();
    let left = |k: usize| setup.set(l).unwrap().markers[k].position;
    let right = |k: usize| setup.set(r).unwrap().markers[k].position;
    let in_step = children_at(&phase_markers(&setup, pair, false).expect("in step"));
    let alternating = children_at(&phase_markers(&setup, pair, true).expect("alternating"));
    assert_eq!(in_step.len(), 4);
    for k in 0..4 {
        // Laid out as the left foot's markers about the pair's controller (1 m up, 0.5 forward).
        let at = DVec3::new(0.1 * k as f64, 1.0, 0.5);
        assert!(in_step[k].0.distance(at) < 1e-12, "{k}: {}", in_step[k].0);
        assert_eq!(in_step[k].1, vec![left(k), right(k)]);
        assert_eq!(alternating[k].0, in_step[k].0);
        assert_eq!(alternating[k].1, vec![left(k), right((k + 2) % 4)], "half a cycle apart");
    }
}

#[test]
fn phase_markers_refuse_uneven_children_posed_sets_and_individual_sets() {
    let (mut setup, [l, _, pair]) = feet();
    assert_eq!(
        phase_markers(&setup, l, true).expect_err("individual").to_string(),
        "L foot is not a synchronizing set: its markers are poses, made by posing"
    );
    let batch = phase_markers(&setup, pair, true).expect("made");
    let mut posed = setup.clone();
    let Command::Batch(commands) = batch else { panic!() };
    let Command::MarkerAdd { marker, .. } = commands[0].clone() else { panic!() };
    posed.marker_add(pair, marker).expect("adds");
    assert!(matches!(phase_markers(&posed, pair, true), Err(CycleError::HasMarkers(_))));
    setup.marker_remove(l, 3).expect("removes");
    assert_eq!(
        phase_markers(&setup, pair, true).expect_err("uneven").to_string(),
        "Foot pair's children have different numbers of markers (L foot 3, R foot 4): phases \
         need one each"
    );
}

#[test]
fn a_marker_cycle_keys_each_marker_in_turn_and_comes_back_to_the_first() {
    let (setup, [l, _, _]) = feet();
    let curve = marker_cycle(&setup, l, 25.0).expect("a cycle");
    let frames: Vec<f64> = curve.keys.iter().map(|k| k.frame).collect();
    assert_eq!(frames, [0.0, 6.25, 12.5, 18.75]);
    let markers = &setup.set(l).unwrap().markers;
    for (key, marker) in curve.keys.iter().zip(markers) {
        assert_eq!(key.position, marker.position);
        assert!(curve.eval(key.frame).distance(marker.position) < 1e-12);
    }
    assert!(curve.eval(25.0).distance(markers[0].position) < 1e-12, "the loop closes");
    assert!(curve.eval(50.0 + 6.25).distance(markers[1].position) < 1e-12);
    assert!(matches!(marker_cycle(&setup, l, 3.0), Err(CycleError::Short { .. })));
}

/// The humanoid's leg handles under one "Walk" set whose markers are a cycle ring of `n`
/// phases: each foot steps forward and up and tips, the right half a cycle behind.
fn walk_ring(
    n: usize,
) -> (esk_core::Evaluator, Setup, SetId, Vec<Vec<esk_core::ManipulatorValue>>) {
    use esk_core::ManipulatorValue;
    use glam::DQuat;
    let built = Creature::Humanoid.build();
    let character = &built.character;
    let mut setup = Setup::new();
    for m in built.manipulators {
        setup.manipulator_add(&character.skeleton, m).expect("defaults");
    }
    let legs = ["l_leg_ik", "r_leg_ik"].map(|h| setup.manipulator_by_name(h).expect(h));
    let rest = legs.map(|id| {
        setup.manipulator(id).expect("m").rest_value(&character.skeleton, &character.rest_model)
    });
    let foot = |rest: ManipulatorValue, phase: f64| {
        let a = std::f64::consts::TAU * phase;
        ManipulatorValue {
            // A second harmonic in the lift, which no affine map of the ring reproduces.
            translation: rest.translation
                + DVec3::new(0.0, 0.04 * (1.0 + a.sin()) + 0.03 * (2.0 * a).sin(), 0.15 * a.cos()),
            rotation: rest.rotation * DQuat::from_rotation_x(0.3 * a.sin()),
        }
    };
    let pose = |phase: f64| vec![foot(rest[0], phase), foot(rest[1], phase + 0.5)];
    let poses: Vec<_> = (0..n).map(|k| pose(k as f64 / n as f64)).collect();
    let centre = DVec3::new(0.0, 1.2, 0.3);
    let set = setup.set_add_individual(character, "Walk", legs.to_vec(), centre).expect("set");
    for marker in esk_core::cycle::ring_markers(&poses, centre, 0.2).expect("a ring") {
        setup.marker_add(set, marker).expect("marker");
    }
    let evaluator = esk_core::Evaluator::new(character, &setup).expect("compiles");
    (evaluator, setup, set, poses)
}

#[test]
fn a_cycle_ring_plays_its_poses_round_the_circle_and_is_continuous_at_the_seam() {
    let (evaluator, setup, set, poses) = walk_ring(8);
    let centre = setup.set(set).expect("walk").controller;
    let slot = evaluator.slot(set).expect("slot");
    let legs: Vec<usize> = ["l_leg_ik", "r_leg_ik"]
        .map(|h| evaluator.manipulator_slot(setup.manipulator_by_name(h).expect(h)).expect("slot"))
        .to_vec();
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    let mut play = |angle: f64, radius: f64| {
        input[slot] = centre + DVec3::new(angle.cos(), 0.0, angle.sin()) * radius;
        evaluator.evaluate(&input, &mut buffers);
        legs.iter().map(|&m| buffers.values[m]).collect::<Vec<_>>()
    };
    let apart = |a: &[esk_core::ManipulatorValue], b: &[esk_core::ManipulatorValue]| {
        a.iter().zip(b).map(|(x, y)| x.translation.distance(y.translation)).fold(0.0, f64::max)
    };
    let tau = std::f64::consts::TAU;
    // On the inner ring's markers: the cycle's poses.
    for (k, pose) in poses.iter().enumerate() {
        let got = play(tau * k as f64 / 8.0, 0.2);
        assert!(apart(&got, pose) < 1e-9, "phase {k}/8");
    }
    // On the outer ring: 1.5× as far from the mean of the poses (translations, by hand).
    let mean: Vec<DVec3> =
        (0..2).map(|m| poses.iter().map(|p| p[m].translation).sum::<DVec3>() / 8.0).collect();
    for (k, pose) in poses.iter().enumerate() {
        let got = play(tau * k as f64 / 8.0, 0.3);
        for m in 0..2 {
            let want = mean[m] + (pose[m].translation - mean[m]) * 1.5;
            assert!(got[m].translation.distance(want) < 1e-9, "outer phase {k}/8");
        }
    }
    // The seam (phase 1 → 0) is like any other place on the ring: the gap across it shrinks
    // with the step, as it does across phase 1/2.
    for at in [0.0, tau / 2.0] {
        let gaps: Vec<f64> =
            [1e-3, 1e-4].map(|e: f64| apart(&play(at - e, 0.2), &play(at + e, 0.2))).to_vec();
        assert!(gaps[1] < 0.2 * gaps[0] && gaps[0] < 1e-3, "at {at}: {gaps:?}");
    }
    // Between markers: the cycle's own pose at that phase (foot m's rest plus its step at
    // phase + m/2, written out) within 1 % of the feet's 0.3 m travel (measured: 0.77 mm, the
    // second harmonic; the first is reproduced exactly by the affine tail).
    let step = |phase: f64| {
        let a = tau * phase;
        DVec3::new(0.0, 0.04 * (1.0 + a.sin()) + 0.03 * (2.0 * a).sin(), 0.15 * a.cos())
    };
    let rest: Vec<DVec3> = (0..2).map(|m| poses[0][m].translation - step(0.5 * m as f64)).collect();
    let mut worst: f64 = 0.0;
    for k in 0..8 {
        let phase = (k as f64 + 0.5) / 8.0;
        let got = play(tau * phase, 0.2);
        for m in 0..2 {
            let want = rest[m] + step(phase + 0.5 * m as f64);
            worst = worst.max(got[m].translation.distance(want));
        }
    }
    assert!(worst < 0.01 * 0.3, "between markers the feet are {worst} m off the cycle");
}

#[test]
fn a_cycle_ring_refuses_too_few_or_uneven_poses_and_a_bad_radius() {
    use esk_core::ManipulatorValue;
    let v = ManipulatorValue { translation: DVec3::ZERO, rotation: glam::DQuat::IDENTITY };
    let ring = esk_core::cycle::ring_markers;
    assert!(matches!(ring(&[vec![v], vec![v]], DVec3::ZERO, 1.0), Err(CycleError::Poses(_))));
    assert!(matches!(
        ring(&[vec![v], vec![v, v], vec![v]], DVec3::ZERO, 1.0),
        Err(CycleError::Poses(_))
    ));
    for radius in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            ring(&[vec![v], vec![v], vec![v]], DVec3::ZERO, radius),
            Err(CycleError::Radius(_))
        ));
    }
    assert_eq!(ring(&[vec![v], vec![v], vec![v]], DVec3::ZERO, 1.0).expect("ring").len(), 6);
}
