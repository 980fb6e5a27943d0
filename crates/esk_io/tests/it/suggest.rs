//! Symmetry on real rigs: the Fox and RobotExpressive pair by name (the pairs written by hand
//! from the files' node names), CesiumMan's `nodeN` joints by geometry (its pairs by node index,
//! read off its bind pose by hand); renamed to `n0…nK`, the named rigs give the same pairs and a
//! plane within 1° and 1 % of their size from geometry alone. Measured on the skins' bind pose.

use crate::proposals::{proposed, sorted};
use esk_core::Character;
use esk_core::suggest::symmetry::pose_size;
use esk_core::suggest::{Rig, mirror_plane, pairs_by_name, plane_of_pairs};
use esk_io::GltfScene;
use esk_rig::{JointId, Skeleton, SkeletonBuilder, rigid};

/// A data file's node tree, its bind pose and which nodes are skin joints.
fn rig(file: &str) -> Option<(Skeleton, Vec<glam::DAffine3>, Vec<bool>)> {
    let data = crate::testdata::data_dir("suggestions on real rigs")?;
    let scene = GltfScene::read(&data.join("gltf").join(file)).expect("reads");
    let character = Character::new(file, scene.skeleton());
    let (pose, joints) =
        scene.bind_pose(&character.skeleton, &character.rest_model).expect("skinned");
    Some((character.skeleton, pose, joints))
}

fn named(skeleton: &Skeleton, pairs: &[(JointId, JointId)]) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = pairs
        .iter()
        .map(|(a, b)| {
            let (a, b) = (skeleton.name(*a).to_owned(), skeleton.name(*b).to_owned());
            if a < b { (a, b) } else { (b, a) }
        })
        .collect();
    out.sort();
    out
}

/// The skeleton with its nodes named `n<index>`, and the map back to the old names.
fn anonymous(skeleton: &Skeleton) -> Skeleton {
    let mut builder = SkeletonBuilder::new();
    let name = |j: JointId| format!("n{}", j.0);
    for j in skeleton.joints() {
        let parent = skeleton.parent(j).map(name);
        builder.joint(&name(j), parent.as_deref(), skeleton.rest()[j.index()]);
    }
    builder.build().expect("renamed")
}

/// Pairs as sorted (lower, higher) joint indices.
fn by_index(pairs: &[(JointId, JointId)]) -> Vec<(u32, u32)> {
    let mut out: Vec<(u32, u32)> =
        pairs.iter().map(|(x, y)| (x.0.min(y.0), x.0.max(y.0))).collect();
    out.sort_unstable();
    out
}

fn pairs_of(list: &[(&str, &str)]) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> =
        list.iter()
            .map(|(a, b)| {
                if a < b { (a.to_string(), b.to_string()) } else { (b.to_string(), a.to_string()) }
            })
            .collect();
    out.sort();
    out
}

fn check_named(file: &str, expected: &[(&str, &str)]) {
    let Some((skeleton, pose, joints)) = rig(file) else { return };
    let rig = Rig { skeleton: &skeleton, pose: &pose, joints: joints.clone() };
    let by_name = pairs_by_name(&rig);
    assert_eq!(named(&skeleton, &by_name), pairs_of(expected), "{file}: pairs by name");
    let size = pose_size(&pose);
    let named_plane = plane_of_pairs(&rig, &by_name).expect("a plane");
    // Renamed: the same pairs and plane from geometry.
    let renamed = anonymous(&skeleton);
    let anonymous_rig = Rig { skeleton: &renamed, pose: &pose, joints };
    assert!(pairs_by_name(&anonymous_rig).is_empty());
    let mirror = mirror_plane(&anonymous_rig).expect("a mirror plane");
    let (a, b) = (by_index(&mirror.pairs), by_index(&by_name));
    assert_eq!(a, b, "{file}: geometry pairs what the names pair");
    let angle = mirror.plane.angle_to(&named_plane.plane).to_degrees();
    let offset = (mirror.plane.point - named_plane.plane.point).dot(named_plane.plane.normal).abs();
    println!(
        "{file}: {} pairs; plane {:.3}° and {:.4} of size from the names'; residual {:.4} of size",
        a.len(),
        angle,
        offset / size,
        mirror.residual / size
    );
    assert!(angle < 1.0, "{file}: planes {angle}° apart");
    assert!(offset < 0.01 * size, "{file}: planes {offset} apart");
}

#[test]
fn the_fox_pairs_its_legs_by_name_and_by_geometry() {
    check_named(
        "Fox.glb",
        &[
            ("b_LeftUpperArm_09", "b_RightUpperArm_06"),
            ("b_LeftForeArm_010", "b_RightForeArm_07"),
            ("b_LeftHand_011", "b_RightHand_08"),
            ("b_LeftLeg01_015", "b_RightLeg01_019"),
            ("b_LeftLeg02_016", "b_RightLeg02_020"),
            ("b_LeftFoot01_017", "b_RightFoot01_021"),
            ("b_LeftFoot02_018", "b_RightFoot02_022"),
        ],
    );
}

#[test]
fn robot_expressive_pairs_its_limbs_fingers_and_ik_bones() {
    let sides = [
        "Foot",
        "PoleTarget",
        "Shoulder",
        "UpperArm",
        "LowerArm",
        "Palm1",
        "Palm2",
        "Palm3",
        "Index",
        "Index2",
        "Middle1",
        "Middle2",
        "Ring1",
        "Ring2",
        "Thumb",
        "Thumb2",
        "UpperLeg",
        "LowerLeg",
    ];
    let names: Vec<(String, String)> =
        sides.iter().map(|s| (format!("{s}.L"), format!("{s}.R"))).collect();
    let pairs: Vec<(&str, &str)> = names.iter().map(|(l, r)| (l.as_str(), r.as_str())).collect();
    check_named("RobotExpressive.glb", &pairs);
}

#[test]
fn cesium_mans_unnamed_joints_pair_by_geometry() {
    let Some((skeleton, pose, joints)) = rig("CesiumMan.glb") else { return };
    let rig = Rig { skeleton: &skeleton, pose: &pose, joints };
    assert!(pairs_by_name(&rig).is_empty(), "its nodes have no names");
    let mirror = mirror_plane(&rig).expect("a plane");
    // Read off the bind pose by hand: the legs (file nodes 3–6 and 7–10) and arms (13–15 and
    // 16–18) mirror across y ≈ 0.005 in the mesh's z-up space.
    let expected = pairs_of(&[
        ("node3", "node7"),
        ("node4", "node8"),
        ("node5", "node9"),
        ("node6", "node10"),
        ("node13", "node16"),
        ("node14", "node17"),
        ("node15", "node18"),
    ]);
    assert_eq!(named(&skeleton, &mirror.pairs), expected);
    let size = pose_size(&pose);
    println!(
        "CesiumMan: residual {:.4} of size, normal {}",
        mirror.residual / size,
        mirror.plane.normal
    );
    assert!(mirror.residual < 0.02 * size);
}

/// Applies the whole proposal to a new project: one undoable edit; it compiles and evaluates
/// to a finite pose; Undo gives the byte-identical project back.
fn applies(character: Character, suggestion: &esk_core::suggest::Suggestion) {
    let project = esk_core::Project {
        character: esk_core::CharacterSource::File { file: "x.glb".into(), sha256: String::new() },
        setup: esk_core::Setup::new(),
        performance: esk_core::Performance::new(esk_core::Timeline::default()).expect("timeline"),
        bindings: Default::default(),
    };
    let before = esk_io::project::to_json(&project);
    let mut session = esk_core::Session::new(project, character).expect("compiles");
    let batch = suggestion
        .commands(session.character(), &session.project().setup, None)
        .expect("the proposal's commands");
    session.execute(batch).expect("applies");
    assert_eq!(session.history().undo_labels().count(), 1, "one undoable edit");
    let buffers = session.evaluate_at(0.0);
    assert!(buffers.model_from_joint.iter().all(|m| m.is_finite()), "a finite pose");
    session.undo().expect("undoes");
    assert_eq!(esk_io::project::to_json(session.project()), before);
}

#[test]
fn the_proposals_for_real_rigs_name_their_limbs_and_apply_in_one_step() {
    // Written by hand from the files' node trees: the Fox's front legs end at its "hands", its
    // hind legs have three bones (the IK's turn sets the foot); RobotExpressive's arms run from
    // the upper arm to the palms (its shoulders turn on their own), its legs to the end nodes,
    // following its own Foot bones with the knees aimed at its PoleTarget bones.
    type Case<'a> = (&'a str, &'a [(&'a str, &'a str)], &'a [&'a str]);
    let cases: [Case<'_>; 3] = [
        (
            "Fox.glb",
            &[
                ("b_LeftLeg01_015", "b_LeftFoot01_017"),
                ("b_LeftUpperArm_09", "b_LeftHand_011"),
                ("b_RightLeg01_019", "b_RightFoot01_021"),
                ("b_RightUpperArm_06", "b_RightHand_08"),
                // Its three-joint tail curls to one target.
                ("b_Tail01_012", "b_Tail03_014"),
            ],
            &["_rootJoint", "b_Spine01_02", "b_Spine02_03", "b_Neck_04", "b_Head_05"],
        ),
        (
            "RobotExpressive.glb",
            &[
                ("UpperArm.L", "Palm2.L"),
                ("UpperArm.R", "Palm2.R"),
                ("UpperLeg.L", "LowerLeg.L_end"),
                ("UpperLeg.R", "LowerLeg.R_end"),
            ],
            &[
                "Bone",
                "Shoulder.L",
                "Shoulder.R",
                "Foot.L",
                "Foot.R",
                "PoleTarget.L",
                "PoleTarget.R",
                "Hips",
                "Abdomen",
                "Torso#10",
                "Head",
            ],
        ),
        (
            "CesiumMan.glb",
            &[("node13", "node15"), ("node16", "node18"), ("node3", "node5"), ("node7", "node9")],
            &["node2", "node11", "node12", "node19", "node20"],
        ),
    ];
    for (file, iks, joints) in cases {
        let Some((skeleton, pose, mask)) = rig(file) else { return };
        let rig = Rig { skeleton: &skeleton, pose: &pose, joints: mask };
        let suggestion = esk_core::suggest::suggest(&rig, &esk_core::Setup::new());
        let (got_iks, got_joints) = proposed(&skeleton, &suggestion);
        let mut want: Vec<(String, String)> =
            iks.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect();
        want.sort();
        assert_eq!(got_iks, want, "{file}: IK handles ({:?})", suggestion.reasons);
        assert_eq!(got_joints, sorted(joints), "{file}: joint manipulators");
        let again = esk_core::suggest::suggest(&rig, &esk_core::Setup::new());
        assert_eq!(again, suggestion, "{file}: deterministic");
        let character = Character::new(file, skeleton.clone());
        applies(character, &suggestion);
    }
    // RobotExpressive's legs follow its own bones.
    let Some((skeleton, pose, mask)) = rig("RobotExpressive.glb") else { return };
    let rig = Rig { skeleton: &skeleton, pose: &pose, joints: mask };
    let suggestion = esk_core::suggest::suggest(&rig, &esk_core::Setup::new());
    let leg = suggestion
        .manipulators
        .iter()
        .find(|p| p.manipulator.name == "LowerLeg.L_end_ik")
        .expect("left leg");
    let esk_core::ManipulatorKind::Ik(ik) = leg.manipulator.kind else { panic!() };
    assert_eq!(ik.space, skeleton.find("Foot.L"), "the target follows Foot.L");
    let pole = &suggestion.manipulators[leg.pole.expect("a pole locator")];
    assert!(
        matches!(pole.manipulator.kind, esk_core::ManipulatorKind::Locator { parent, .. } if parent == skeleton.find("PoleTarget.L"))
    );
}

#[test]
fn the_foxs_left_hind_leg_set_mirrors_onto_its_right_within_its_own_asymmetry() {
    use esk_core::suggest::{MirrorMap, mirror_set};
    let Some((skeleton, pose, mask)) = rig("Fox.glb") else { return };
    let character = Character::new("Fox", skeleton.clone());
    let rig = Rig { skeleton: &skeleton, pose: &pose, joints: mask };
    let map = MirrorMap::new(&rig).expect("pairs");
    let find = |n: &str| skeleton.find(n).expect(n);
    let (start, end) = (find("b_LeftLeg01_015"), find("b_LeftFoot01_017"));
    let mut setup = esk_core::Setup::new();
    let handle = esk_core::Manipulator::ik(&skeleton, "left_hind_ik", start, end);
    let rest = handle.rest_value(&skeleton, &character.rest_model);
    let leg = setup.manipulator_add(&skeleton, handle).expect("a handle");
    let size = character.rest_extent();
    let at = glam::DVec3::new(10.0, 20.0, -30.0);
    let set = setup.set_add_individual(&character, "Left hind", vec![leg], at).expect("a set");
    for k in 0..3 {
        let f = k as f64;
        let value = esk_core::ManipulatorValue {
            translation: rest.translation + glam::DVec3::new(0.02 * f, 0.05 * f, -0.04 * f) * size,
            rotation: (glam::DQuat::from_rotation_x(0.2 * f) * rest.rotation).normalize(),
        };
        let marker = esk_core::Marker {
            position: at + glam::DVec3::X * 5.0 * f,
            outputs: esk_core::MarkerOutputs::Pose(vec![value]),
        };
        setup.marker_add(set, marker).expect("a marker");
    }
    let project = esk_core::Project {
        character: esk_core::CharacterSource::File {
            file: "Fox.glb".into(),
            sha256: String::new(),
        },
        setup,
        performance: esk_core::Performance::new(esk_core::Timeline::default()).expect("timeline"),
        bindings: Default::default(),
    };
    let mut session = esk_core::Session::new(project, character.clone()).expect("compiles");
    let batch = mirror_set(&session.project().setup, &character, &map, set).expect("mirrors");
    session.execute(batch).expect("applies");
    let right = session.project().setup.set_by_name("Right hind").expect("the side word swapped");
    // The rig's own rest asymmetry: how far each left leg joint's mirror is from its partner.
    let legs = ["Leg01_015", "Leg02_016", "Foot01_017", "Foot02_018"];
    let pairs: Vec<(JointId, JointId)> = legs
        .iter()
        .map(|j| {
            (
                find(&format!("b_Left{j}")),
                map.partner[find(&format!("b_Left{j}")).index()].expect("a partner"),
            )
        })
        .collect();
    let reflect = |p: glam::DVec3| map.plane.reflect(p);
    let rest_model = &character.rest_model;
    let asymmetry = pairs
        .iter()
        .map(|(l, r)| {
            reflect(rest_model[l.index()].translation).distance(rest_model[r.index()].translation)
        })
        .fold(0.0, f64::max);
    println!("Fox hind legs: rest asymmetry {:.2e} of its size", asymmetry / size);
    let (l_markers, r_markers) = {
        let setup = &session.project().setup;
        (
            setup.set(set).expect("left").markers.clone(),
            setup.set(right).expect("right").markers.clone(),
        )
    };
    // By hand, each target place: into the world through the space joint (the root, on the
    // midline, at rest), across the plane, and back.
    let root = rigid(&rest_model[skeleton.ancestry(start).last().expect("a root").index()]);
    for (l, r) in l_markers.iter().zip(&r_markers) {
        let (esk_core::MarkerOutputs::Pose(lv), esk_core::MarkerOutputs::Pose(rv)) =
            (&l.outputs, &r.outputs)
        else {
            panic!("poses")
        };
        let wanted =
            root.inverse().transform_point3(reflect(root.transform_point3(lv[0].translation)));
        assert!(
            rv[0].translation.distance(wanted) < 1e-9 * size,
            "{} vs {wanted}",
            rv[0].translation
        );
    }
    let mut worst = 0.0_f64;
    for (l, r) in l_markers.iter().zip(&r_markers) {
        let left_pose: Vec<glam::DVec3> = {
            let b = session.evaluate_with(0.0, &[(set, l.position)]);
            pairs.iter().map(|(j, _)| b.model_from_joint[j.index()].translation).collect()
        };
        let b = session.evaluate_with(0.0, &[(right, r.position)]);
        for (lp, (_, rj)) in left_pose.iter().zip(&pairs) {
            worst = worst.max(reflect(*lp).distance(b.model_from_joint[rj.index()].translation));
        }
    }
    println!("Fox hind legs: mirrored pose off by {:.2e} of its size", worst / size);
    assert!(worst <= asymmetry + 1e-9 * size, "{worst} vs the rig's own {asymmetry}");
}
