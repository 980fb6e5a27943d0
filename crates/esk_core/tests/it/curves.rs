//! Curve manipulators in a setup: made from a chain in one undo step, driven by a set like any
//! manipulator (a 3-marker set reproduces each marker's curve at its marker and blends
//! between), evaluated as `esk_rig::solve_curve` places the chain, lane by lane as the scalar
//! path, and every edit undone to the same bytes.

use esk_core::spline::{CurveError, add_curve, fit_control_points};
use esk_core::{
    BankId, Character, CharacterSource, Command, Evaluator, History, LANES, ManipulatorId,
    ManipulatorKind, ManipulatorValue, Marker, MarkerOutputs, Project, Setup, SpaceAxes, Timeline,
};
use esk_rig::{CurveGoal, JointId, SkeletonBuilder, Transform, curve_point, solve_curve};
use glam::{DAffine3, DQuat, DVec3};

/// A body with a seven-bone tail bending gently down along +x.
fn tailed() -> Character {
    let mut b = SkeletonBuilder::new();
    b.joint("body", None, Transform::from_translation(DVec3::new(0.0, 0.5, 0.0)));
    b.joint("tail0", Some("body"), Transform::from_translation(DVec3::new(0.2, 0.0, 0.0)));
    for i in 1..=7 {
        let rest = Transform::from_translation_rotation(
            DVec3::new(0.1, 0.0, 0.0),
            DQuat::from_rotation_z(-0.05),
        );
        b.joint(&format!("tail{i}"), Some(&format!("tail{}", i - 1)), rest);
    }
    Character::new("tailed", b.build().expect("skeleton"))
}

fn project(character: &Character) -> Project {
    let source = CharacterSource::Builtin { builtin: "tailed".into(), generator_version: 1 };
    let _ = character;
    Project::new(source, Setup::new(), Timeline::default()).expect("project")
}

fn bytes(project: &Project) -> Vec<u8> {
    serde_json::to_vec(project).expect("serialise")
}

const CONTROLLERS: [DVec3; 3] = [DVec3::ZERO, DVec3::new(0.2, 0.0, 0.0), DVec3::new(0.1, 0.2, 0.0)];

/// Each marker's control points (model space) and rolls: a straight tail, an S, a hook.
fn marker_curves() -> [([DVec3; 4], [f64; 2]); 3] {
    let at = |y: [f64; 4]| [0, 1, 2, 3].map(|i| DVec3::new(0.2 + 0.25 * i as f64, 0.5 + y[i], 0.0));
    [
        (at([0.0, 0.0, 0.0, 0.0]), [0.0, 0.0]),
        (at([0.0, 0.15, -0.15, 0.0]), [0.0, 0.8]),
        (at([0.0, -0.05, -0.2, -0.1]), [0.3, -0.4]),
    ]
}

#[test]
fn a_set_over_a_curve_reproduces_its_markers_and_every_edit_undoes_to_the_same_bytes() {
    let character = tailed();
    let skeleton = &character.skeleton;
    let (tail0, tail7) = (skeleton.find("tail0").unwrap(), skeleton.find("tail7").unwrap());
    let mut project = project(&character);
    let start = bytes(&project);
    let mut history = History::new();
    let batch =
        add_curve(&project.setup, &character, "tail", (tail0, tail7), 4, (None, SpaceAxes::Joint))
            .expect("a curve");
    history.execute(&mut project, &character, batch).expect("added");
    let curve = project.setup.manipulator_by_name("tail").expect("the curve");
    let points: Vec<ManipulatorId> = match project.setup.manipulator(curve).unwrap().kind {
        ManipulatorKind::Curve(c) => c.points.as_slice().to_vec(),
        _ => panic!("a curve"),
    };
    assert_eq!(points.len(), 4);
    let mut members = points.clone();
    members.push(curve);
    history
        .execute(
            &mut project,
            &character,
            Command::SetAddIndividual {
                bank: BankId(0),
                name: "Tail".into(),
                manipulators: members,
                controller: DVec3::ZERO,
            },
        )
        .expect("set");
    let set = project.setup.set_by_controller("Tail").expect("set");
    for (position, (curve_points, roll)) in CONTROLLERS.iter().zip(marker_curves()) {
        let mut pose: Vec<ManipulatorValue> = curve_points
            .iter()
            .map(|p| ManipulatorValue { translation: *p, rotation: DQuat::IDENTITY })
            .collect();
        pose.push(ManipulatorValue {
            translation: DVec3::new(roll[0], roll[1], 0.0),
            rotation: DQuat::IDENTITY,
        });
        let marker = Marker { position: *position, outputs: MarkerOutputs::Pose(pose) };
        history
            .execute(&mut project, &character, Command::MarkerAdd { set, marker })
            .expect("marker");
    }
    let evaluator = Evaluator::new(&character, &project.setup).expect("compile");
    let slot = evaluator.slot(set).expect("slot");
    let mut buffers = evaluator.buffers();
    let mut input = evaluator.rest_input();
    let chain: Vec<JointId> = skeleton.chain(tail0, tail7).expect("chain");
    // At each marker the chain is the marker's curve, placed by the solver from scratch.
    for (position, (curve_points, roll)) in CONTROLLERS.iter().zip(marker_curves()) {
        input[slot] = *position;
        evaluator.evaluate(&input, &mut buffers);
        let mut locals = skeleton.rest().to_vec();
        let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
        esk_rig::local_to_model(skeleton, &locals, &mut model);
        let mut positions = vec![DVec3::ZERO; chain.len()];
        let goal = CurveGoal { points: &curve_points, roll, stretch: false, parent_rotation: None };
        solve_curve(skeleton, &chain, &goal, &mut positions, &mut locals, &mut model);
        for j in &chain {
            let (a, b) = (buffers.model_from_joint[j.index()], model[j.index()]);
            assert!(a.translation.distance(b.translation) < 1e-9, "{position}: joint {j:?}");
            assert!((a.matrix3 - b.matrix3).abs().to_cols_array().iter().all(|d| *d < 1e-9));
        }
        let rolls = buffers.values[evaluator.manipulator_slot(curve).unwrap()].translation;
        assert!((rolls.x - roll[0]).abs() < 1e-12 && (rolls.y - roll[1]).abs() < 1e-12);
    }
    // Between markers the control points blend: halfway from the first marker to the second,
    // the chain lies on the curve of the blended points, off both markers' curves.
    input[slot] = 0.5 * (CONTROLLERS[0] + CONTROLLERS[1]);
    evaluator.evaluate(&input, &mut buffers);
    let blended: Vec<DVec3> = points
        .iter()
        .map(|p| buffers.values[evaluator.manipulator_slot(*p).unwrap()].translation)
        .collect();
    let [(first, _), (second, _), _] = marker_curves();
    assert!(
        blended
            .iter()
            .zip(first.iter().zip(&second))
            .any(|(b, (f, s))| b.distance(*f) > 1e-3 && b.distance(*s) > 1e-3)
    );
    let tip = buffers.model_from_joint[tail7.index()].translation;
    let on_curve = (0..=2000)
        .map(|s| curve_point(&blended, s as f64 / 2000.0).distance(tip))
        .fold(f64::INFINITY, f64::min);
    assert!(on_curve < 1e-3, "the tip is {on_curve} from the blended curve");
    // Lanes: a rig with a curve runs lane by lane through the scalar path, bit for bit, on
    // 10,000 scattered controller positions (each blends the control points differently).
    let mut lanes = evaluator.lane_buffers();
    let mut lane = vec![DAffine3::IDENTITY; skeleton.len()];
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..10_000 / LANES {
        let inputs: Vec<Vec<DVec3>> = (0..LANES)
            .map(|_| {
                let mut x = evaluator.rest_input();
                x[slot] = DVec3::new(0.4 * next() - 0.1, 0.4 * next() - 0.1, 0.2 * next() - 0.1);
                x
            })
            .collect();
        evaluator.evaluate_lanes(std::array::from_fn(|i| inputs[i].as_slice()), &mut lanes);
        for (i, x) in inputs.iter().enumerate() {
            evaluator.evaluate(x, &mut buffers);
            lanes.model_from_joint_into(i, &mut lane);
            assert_eq!(lane, buffers.model_from_joint, "lane {i} at {}", x[slot]);
        }
    }
    // Every edit undoes to the same bytes.
    while history.undo(&mut project, &character).expect("undo").is_some() {}
    assert_eq!(bytes(&project), start);
}

#[test]
fn a_curve_is_refused_on_a_driven_chain_or_with_bad_points_and_fits_its_rest_chain() {
    let character = tailed();
    let skeleton = &character.skeleton;
    let (tail0, tail7) = (skeleton.find("tail0").unwrap(), skeleton.find("tail7").unwrap());
    let setup = Setup::new();
    assert_eq!(
        add_curve(&setup, &character, "c", (tail0, tail7), 1, (None, SpaceAxes::Joint)),
        Err(CurveError::Points(1))
    );
    assert!(
        add_curve(&setup, &character, "c", (tail7, tail0), 4, (None, SpaceAxes::Joint)).is_err()
    );
    // A second curve on a chain the first drives is refused, and nothing of it stays.
    let mut project = project(&character);
    let mut history = History::new();
    let curve = |setup: &Setup| {
        add_curve(setup, &character, "tail", (tail0, tail7), 4, (None, SpaceAxes::Model)).unwrap()
    };
    let first = curve(&project.setup);
    history.execute(&mut project, &character, first).expect("the first");
    let before = bytes(&project);
    let again =
        add_curve(&project.setup, &character, "again", (tail0, tail7), 3, (None, SpaceAxes::Joint))
            .unwrap();
    assert!(history.execute(&mut project, &character, again).is_err());
    assert_eq!(bytes(&project), before);
    // The rest chain's fit: the curve passes within 2 mm of every rest joint of a 0.7 m tail.
    let joints: Vec<DVec3> = skeleton
        .chain(tail0, tail7)
        .unwrap()
        .iter()
        .map(|j| character.rest_model[j.index()].translation)
        .collect();
    let points = fit_control_points(&joints, 4);
    assert_eq!((points[0], points[3]), (joints[0], joints[7]));
    for joint in &joints {
        let d = (0..=4000)
            .map(|s| curve_point(&points, s as f64 / 4000.0).distance(*joint))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 2e-3, "a rest joint {d} from the fitted curve");
    }
}
