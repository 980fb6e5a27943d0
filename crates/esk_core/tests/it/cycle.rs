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
