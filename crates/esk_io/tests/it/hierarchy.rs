//! The foundation's frame tests on real skeletons: a two-level hierarchy of sets (a global set
//! on the root, two leg IK sets, one synchronizing set over the legs) on imported
//! RobotExpressive and CesiumMan node trees.

use esk_core::{
    Character, Evaluator, Frame, Manipulator, ManipulatorValue, Marker, MarkerOutputs, SetId, Setup,
};
use esk_io::GltfScene;
use esk_rig::{JointId, Skeleton, rotation_angle_between};
use glam::{DAffine3, DQuat, DVec3};

use crate::testdata;

/// Two disjoint two-bone chains ending at the deepest leaves under `root` (hands or feet).
fn two_chains(s: &Skeleton, root: JointId) -> [[JointId; 3]; 2] {
    let chain = |end: JointId| {
        let knee = s.parent(end)?;
        let hip = s.parent(knee)?;
        (hip != root && s.is_ancestor_or_self(root, hip)).then_some([hip, knee, end])
    };
    let mut leaves: Vec<[JointId; 3]> = s
        .subtree(root)
        .map(|i| JointId(i as u32))
        .filter(|j| s.children(*j).next().is_none())
        .filter_map(chain)
        .collect();
    leaves.sort_by_key(|c| std::cmp::Reverse(s.depth(c[2])));
    let first = leaves[0];
    let second =
        *leaves.iter().find(|c| c.iter().all(|j| !first.contains(j))).expect("two disjoint chains");
    [first, second]
}

struct Rig {
    character: Character,
    setup: Setup,
    global: SetId,
    legs: [SetId; 2],
    sync: SetId,
}

fn rig(scene: &GltfScene) -> Rig {
    let skeleton = scene.skeleton();
    let skin_root = scene.skins[0]
        .joints
        .iter()
        .map(|j| scene.unique_names()[*j].clone())
        .next()
        .expect("joint");
    let root = skeleton.find(&skin_root).expect("skin root");
    let chains = two_chains(&skeleton, root);
    let character = Character::new("imported", skeleton);
    let s = &character.skeleton;
    let mut setup = Setup::new();
    let mut root_joint = Manipulator::joint(s, root);
    root_joint.mask = esk_core::ChannelMask::ALL;
    let root_id = setup.manipulator_add(s, root_joint).expect("root");
    // Lifts scale with each chain's length, so every target stays comfortably reachable.
    let chain_length = |c: &[JointId; 3]| {
        let p = |j: JointId| character.rest_model[j.index()].translation;
        p(c[0]).distance(p(c[1])) + p(c[1]).distance(p(c[2]))
    };
    let lengths: Vec<f64> = chains.iter().map(chain_length).collect();
    let leg_ids: Vec<_> = chains
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let mut ik = Manipulator::ik(s, &format!("leg{i}"), c[0], c[2]);
            if let esk_core::ManipulatorKind::Ik(handle) = &mut ik.kind {
                handle.space = Some(root);
            }
            setup.manipulator_add(s, ik).expect("leg")
        })
        .collect();
    let size = character.rest_extent();
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    let rest = at_rest(&evaluator);
    let value = |id| rest.values[evaluator.manipulator_slot(id).expect("slot")];
    let global =
        setup.set_add_individual(&character, "global", vec![root_id], DVec3::ZERO).expect("global");
    for (i, turn) in [-0.2, 0.2].iter().enumerate() {
        let mut v = value(root_id);
        v.rotation = DQuat::from_rotation_y(*turn) * v.rotation;
        let marker = Marker {
            position: DVec3::X * (i as f64 - 0.5) * size,
            outputs: MarkerOutputs::Pose(vec![v]),
        };
        setup.marker_add(global, marker).expect("marker");
    }
    let mut legs = Vec::new();
    for (i, id) in leg_ids.iter().enumerate() {
        let set = setup
            .set_add_individual(&character, &format!("leg{i}"), vec![*id], DVec3::ZERO)
            .expect("leg set");
        assert_eq!(
            setup.frame(s, set).expect("frame"),
            Frame::Joint(root),
            "legs ride on the root"
        );
        for (k, lift) in [0.0, 0.06, 0.03].iter().enumerate() {
            let mut v: ManipulatorValue = value(*id);
            v.translation += DVec3::new(0.0, *lift, 0.5 * lift) * 3.0 * lengths[i];
            let position = DVec3::new(k as f64, (k % 2) as f64, 0.0) * 0.2 * size;
            setup
                .marker_add(set, Marker { position, outputs: MarkerOutputs::Pose(vec![v]) })
                .expect("marker");
        }
        legs.push(set);
    }
    let sync =
        setup.set_add_synchronizing(&character, "legs", legs.clone(), DVec3::ZERO).expect("sync");
    let leg_markers = |set: SetId| {
        setup.set(set).expect("set").markers.iter().map(|m| m.position).collect::<Vec<_>>()
    };
    let (a, b) = (leg_markers(legs[0]), leg_markers(legs[1]));
    for k in 0..3 {
        let outputs = MarkerOutputs::Controllers(vec![a[k], b[(k + 1) % 3]]);
        let marker = Marker { position: DVec3::new(0.0, k as f64, 1.0) * 0.3 * size, outputs };
        setup.marker_add(sync, marker).expect("sync marker");
    }
    Rig { character, setup, global, legs: [legs[0], legs[1]], sync }
}

pub fn at_rest(evaluator: &Evaluator) -> esk_core::EvalBuffers {
    let mut buffers = evaluator.buffers();
    evaluator.evaluate(&evaluator.rest_input(), &mut buffers);
    buffers
}

fn affine_error(a: &DAffine3, b: &DAffine3) -> f64 {
    a.to_cols_array().iter().zip(b.to_cols_array()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn frames_and_synchronizing_markers_on_imported_skeletons() {
    let Some(dir) = testdata::data_dir("frames_and_synchronizing_markers_on_imported_skeletons")
    else {
        return;
    };
    for file in ["gltf/RobotExpressive.glb", "gltf/CesiumMan.glb"] {
        let scene = GltfScene::read(&dir.join(file)).expect(file);
        let mut rig = rig(&scene);
        let mut evaluator = Evaluator::new(&rig.character, &rig.setup).expect("compile");
        let size = rig.character.rest_extent();
        // At each synchronizing marker both legs take exactly the poses registered there.
        let sync_slot = evaluator.slot(rig.sync).expect("slot");
        for marker in rig.setup.set(rig.sync).expect("sync").markers.clone() {
            let mut input = evaluator.rest_input();
            input[sync_slot] = marker.position;
            let mut buffers = evaluator.buffers();
            evaluator.evaluate(&input, &mut buffers);
            let MarkerOutputs::Controllers(children) = &marker.outputs else { panic!("sync") };
            for (leg, position) in rig.legs.iter().zip(children) {
                let spatial = rig.setup.set(*leg).expect("leg");
                let registered = spatial
                    .markers
                    .iter()
                    .find(|m| m.position.distance(*position) < 1e-12)
                    .expect("child marker");
                let MarkerOutputs::Pose(pose) = &registered.outputs else { panic!("pose") };
                let esk_core::SetKind::Individual { manipulators } = &spatial.kind else {
                    panic!("individual")
                };
                let got =
                    buffers.values[evaluator.manipulator_slot(manipulators[0]).expect("slot")];
                assert!(
                    got.translation.distance(pose[0].translation) < 1e-9 * size,
                    "{file}: leg pose"
                );
                assert!(
                    rotation_angle_between(got.rotation, pose[0].rotation) < 1e-9,
                    "{file}: leg rotation"
                );
            }
        }
        // Moving and turning the root through the global set carries everything rigidly.
        let mut input = evaluator.rest_input();
        input[sync_slot] += DVec3::new(0.1, 0.4, 0.2) * size;
        let mut before = evaluator.buffers();
        evaluator.evaluate(&input, &mut before);
        let moved = DAffine3::from_translation(DVec3::new(5.0, 0.0, 0.0))
            * DAffine3::from_quat(
                DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)
                    * DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2),
            );
        let root_frame = rig.character.skeleton.parent(
            rig.character
                .skeleton
                .find(&scene.unique_names()[scene.skins[0].joints[0]])
                .expect("root"),
        );
        let parent_model =
            root_frame.map_or(DAffine3::IDENTITY, |p| rig.character.rest_model[p.index()]);
        for i in 0..2 {
            let MarkerOutputs::Pose(mut pose) =
                rig.setup.set(rig.global).expect("global").markers[i].outputs.clone()
            else {
                panic!()
            };
            // The move is in world: express it in the root's parent frame.
            let local = DAffine3::from_rotation_translation(pose[0].rotation, pose[0].translation);
            let world = parent_model * local;
            let new_local = parent_model.inverse() * moved * world;
            let (_, rotation, translation) = new_local.to_scale_rotation_translation();
            pose[0] = ManipulatorValue { translation, rotation: rotation.normalize() };
            rig.setup.marker_repose(rig.global, i, MarkerOutputs::Pose(pose)).expect("repose");
        }
        evaluator.refit_set(&rig.setup, rig.global).expect("refit");
        let mut after = evaluator.buffers();
        evaluator.evaluate(&input, &mut after);
        let root_slot = evaluator
            .manipulator_slot(rig.setup.manipulators().next().expect("root").0)
            .expect("slot");
        for (slot, (a, b)) in before.values.iter().zip(&after.values).enumerate() {
            if slot != root_slot {
                assert!(
                    a.translation.distance(b.translation) < 1e-9 * size
                        && rotation_angle_between(a.rotation, b.rotation) < 1e-9,
                    "{file}: local channels changed"
                );
            }
        }
        let root = rig
            .character
            .skeleton
            .find(&scene.unique_names()[scene.skins[0].joints[0]])
            .expect("root");
        for j in rig.character.skeleton.subtree(root) {
            let expected = moved * before.model_from_joint[j];
            let error = affine_error(&expected, &after.model_from_joint[j]);
            assert!(
                error < 1e-9 * size.max(1.0),
                "{file}: joint {j} ({}) not carried rigidly: {error:e}",
                rig.character.skeleton.name(JointId(j as u32))
            );
        }
        for set in rig.legs {
            let slot = evaluator.slot(set).expect("slot");
            let (w0, w1) = (
                evaluator.world_from_frame(slot, &before.model_from_joint),
                evaluator.world_from_frame(slot, &after.model_from_joint),
            );
            let p = after.controllers[slot];
            assert!(before.controllers[slot].distance(p) < 1e-9 * size);
            let expected = moved.transform_point3(w0.transform_point3(p));
            assert!(
                w1.transform_point3(p).distance(expected) < 1e-9 * size.max(1.0),
                "{file}: controller not carried"
            );
        }
    }
}
