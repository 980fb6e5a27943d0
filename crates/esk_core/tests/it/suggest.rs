//! Symmetry from a skeleton: pairs by name on the built-in creatures (the expected pairs written
//! by hand from their builders), and the same pairs from geometry alone once every joint is
//! renamed `n0…nK`.

use crate::proposals::{proposed, sorted};
use esk_core::suggest::{Rig, mirror_plane, pairs_by_name};
use esk_creatures::Creature;
use esk_rig::{Skeleton, SkeletonBuilder};

fn names(
    skeleton: &Skeleton,
    pairs: &[(esk_rig::JointId, esk_rig::JointId)],
) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = pairs
        .iter()
        .map(|(a, b)| (skeleton.name(*a).to_owned(), skeleton.name(*b).to_owned()))
        .collect();
    out.sort();
    out
}

fn sides(parts: &[&str]) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> =
        parts.iter().map(|p| (format!("l_{p}"), format!("r_{p}"))).collect();
    out.sort();
    out
}

/// The same skeleton with every joint named `n<index>`.
fn anonymous(skeleton: &Skeleton) -> Skeleton {
    let mut builder = SkeletonBuilder::new();
    let name = |j: esk_rig::JointId| format!("n{}", j.0);
    for j in skeleton.joints() {
        let parent = skeleton.parent(j).map(name);
        builder.joint(&name(j), parent.as_deref(), skeleton.rest()[j.index()]);
    }
    builder.build().expect("renamed")
}

#[test]
fn the_built_in_creatures_pair_by_name_and_by_geometry_alike() {
    let expected = [
        (
            Creature::Humanoid,
            sides(&["clavicle", "upperarm", "forearm", "hand", "thigh", "shin", "foot", "toe"]),
        ),
        (
            Creature::Iguana,
            sides(&["upperarm", "forearm", "hand", "finger", "thigh", "shin", "foot", "toe"]),
        ),
        (Creature::Fish, sides(&["pectoral_fin"])),
        (
            Creature::Mouse,
            sides(&["ear", "upperarm", "forearm", "hand", "thigh", "shin", "foot", "toe"]),
        ),
    ];
    for (creature, wanted) in expected {
        let character = creature.build().character;
        let by_name = pairs_by_name(&Rig::new(&character.skeleton, &character.rest_model));
        assert_eq!(names(&character.skeleton, &by_name), wanted, "{creature:?} by name");
        // Renamed: the geometry finds the same joints (lower index first in both).
        let renamed = anonymous(&character.skeleton);
        let rig = Rig::new(&renamed, &character.rest_model);
        assert!(pairs_by_name(&rig).is_empty(), "{creature:?}: no side words left");
        let mirror = mirror_plane(&rig).expect("a mirror plane");
        let mut by_geometry: Vec<(u32, u32)> =
            mirror.pairs.iter().map(|(a, b)| (a.0.min(b.0), a.0.max(b.0))).collect();
        by_geometry.sort_unstable();
        let mut by_name: Vec<(u32, u32)> =
            by_name.iter().map(|(a, b)| (a.0.min(b.0), a.0.max(b.0))).collect();
        by_name.sort_unstable();
        assert_eq!(by_geometry, by_name, "{creature:?} by geometry");
        // Built symmetric about x = 0: the plane is that, to rounding.
        let size = esk_core::suggest::symmetry::pose_size(&character.rest_model);
        assert!(mirror.plane.normal.x > 1.0 - 1e-9, "{creature:?} normal {}", mirror.plane.normal);
        assert!(
            mirror.plane.point.x.abs() < 1e-9 * size,
            "{creature:?} point {}",
            mirror.plane.point
        );
        assert!(mirror.residual < 1e-9 * size, "{creature:?} residual {}", mirror.residual);
        assert_eq!(mirror.mapped, character.skeleton.len(), "{creature:?}: every joint maps");
    }
}

#[test]
fn a_lopsided_rig_has_no_mirror_plane_that_pairs_everything() {
    // A chain of bones of different lengths bending one way: nothing is like anything.
    let mut builder = SkeletonBuilder::new();
    builder.joint("a", None, esk_rig::Transform::IDENTITY);
    let mut parent = "a".to_owned();
    for k in 1..6 {
        let name = format!("j{k}");
        let offset = glam::DVec3::new(0.1 * k as f64, 0.05 * (k * k) as f64, 0.0);
        builder.joint(&name, Some(&parent), esk_rig::Transform::from_translation(offset));
        parent = name;
    }
    let skeleton = builder.build().expect("a chain");
    let character = esk_core::Character::new("lopsided", skeleton);
    let mirror = mirror_plane(&Rig::new(&character.skeleton, &character.rest_model));
    assert!(mirror.as_ref().is_none_or(|m| m.pairs.is_empty()), "{mirror:?}");
}

fn both(list: &[(&str, &str)]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (a, b) in list {
        out.push((format!("l_{a}"), format!("l_{b}")));
        out.push((format!("r_{a}"), format!("r_{b}")));
    }
    out.sort();
    out
}

#[test]
fn the_creatures_proposals_are_what_their_builders_made_by_hand() {
    // (creature, limb IK (start, end) per side, tails' IK, joint manipulators, sets)
    let humanoid = (
        Creature::Humanoid,
        both(&[("upperarm", "hand"), ("thigh", "foot")]),
        vec![],
        sorted(&["hips", "l_clavicle", "r_clavicle", "spine", "chest", "neck", "head"]),
        sorted(&[
            "Global",
            "L hand",
            "R hand",
            "Hand pair",
            "L foot",
            "R foot",
            "Foot pair",
            "Spine",
            "Head",
            "Body",
        ]),
    );
    let iguana = (
        Creature::Iguana,
        both(&[("upperarm", "hand"), ("thigh", "foot")]),
        vec![("tail1".to_owned(), "tail7".to_owned())],
        sorted(&["pelvis", "spine2", "spine3", "spine4", "head", "jaw", "dewlap"]),
        sorted(&[
            "Global",
            "L hand",
            "R hand",
            "Hand pair",
            "L foot",
            "R foot",
            "Foot pair",
            "Spine",
            "Head",
            "Body",
            "Tail",
            "Jaw",
            "Dewlap",
        ]),
    );
    let fish = (
        Creature::Fish,
        vec![],
        vec![("spine1".to_owned(), "tail_fin".to_owned())],
        sorted(&["body", "l_pectoral_fin", "r_pectoral_fin", "head", "dorsal_fin"]),
        sorted(&[
            "Global",
            "L pectoral fin",
            "R pectoral fin",
            "Pectoral fin pair",
            "Head",
            "Tail",
            "Dorsal fin",
        ]),
    );
    for (creature, limbs, tails, joints, sets) in [humanoid, iguana, fish] {
        let character = creature.build().character;
        let rig = Rig::new(&character.skeleton, &character.rest_model);
        let suggestion = esk_core::suggest::suggest(&rig, &esk_core::Setup::new());
        let (iks, got_joints) = proposed(&character.skeleton, &suggestion);
        let mut wanted = limbs.clone();
        wanted.extend(tails.clone());
        wanted.sort();
        assert_eq!(iks, wanted, "{creature:?}: IK handles ({:?})", suggestion.reasons);
        assert_eq!(got_joints, joints, "{creature:?}: joint manipulators");
        let mut names: Vec<String> = suggestion.sets.iter().map(|s| s.name.clone()).collect();
        names.sort();
        assert_eq!(names, sets, "{creature:?}: sets");
        // A body with limbs has a top set over the limb pairs and the spine.
        let name = |k: &usize| suggestion.sets[*k].name.as_str();
        match suggestion.sets.iter().find(|s| s.name == "Body").map(|s| &s.members) {
            Some(esk_core::suggest::ProposedMembers::Sets(children)) => {
                let children: Vec<&str> = children.iter().map(name).collect();
                assert_eq!(children, ["Hand pair", "Foot pair", "Spine"], "{creature:?}");
            }
            Some(members) => panic!("{creature:?}: Body holds {members:?}"),
            None => assert_eq!(creature, Creature::Fish, "only the fish has no limbs"),
        }
        // Legs end on the ground: their targets are planted.
        for p in &suggestion.manipulators {
            if let esk_core::ManipulatorKind::Ik(ik) = p.manipulator.kind
                && character.skeleton.name(ik.end).ends_with("foot")
            {
                assert_eq!(ik.axes, esk_core::SpaceAxes::Model, "{}: planted", p.manipulator.name);
            }
        }
        // Every item says why.
        assert!(suggestion.manipulators.iter().all(|p| !p.reason.is_empty()));
        assert!(suggestion.sets.iter().all(|s| !s.reason.is_empty()));
    }
}

#[test]
fn a_blank_creature_is_proposed_only_what_its_manipulators_do_not_drive() {
    let built = Creature::Iguana.build();
    let mut setup = esk_core::Setup::new();
    for m in built.manipulators {
        setup.manipulator_add(&built.character.skeleton, m).expect("default manipulators");
    }
    let rig = Rig::new(&built.character.skeleton, &built.character.rest_model);
    let suggestion = esk_core::suggest::suggest(&rig, &setup);
    let skeleton = &built.character.skeleton;
    for p in &suggestion.manipulators {
        for joint in p.manipulator.driven_joints(skeleton) {
            let driven =
                setup.manipulators().any(|(_, m)| m.driven_joints(skeleton).contains(&joint));
            assert!(
                !driven,
                "{} proposes {}, driven already",
                p.manipulator.name,
                skeleton.name(joint)
            );
        }
    }
    assert!(
        suggestion.reasons.iter().any(|r| r.contains("driven already")),
        "{:?}",
        suggestion.reasons
    );
}

#[test]
fn odd_rigs_get_what_can_be_found_and_say_what_cannot() {
    let here = esk_rig::Transform::IDENTITY;
    let build = |joints: &[(&str, Option<&str>, esk_rig::Transform)]| {
        let mut builder = SkeletonBuilder::new();
        for (name, parent, rest) in joints {
            builder.joint(name, *parent, *rest);
        }
        esk_core::Character::new("odd", builder.build().expect("valid"))
    };
    let single = build(&[("only", None, here)]);
    let at_origin = build(&[
        ("a", None, here),
        ("b", Some("a"), here),
        ("c", Some("a"), here),
        ("d", Some("b"), here),
    ]);
    for character in [single, at_origin] {
        let rig = Rig::new(&character.skeleton, &character.rest_model);
        let suggestion = esk_core::suggest::suggest(&rig, &esk_core::Setup::new());
        assert!(suggestion.sets.iter().any(|s| s.name == "Global"), "at least the global set");
        assert!(suggestion.pairs.is_empty());
        assert!(
            suggestion
                .reasons
                .iter()
                .any(|r| r.contains("no mirror plane") || r.contains("no joint pairs")),
            "{:?}",
            suggestion.reasons
        );
        let mut session = esk_core::Session::new(
            esk_core::Project {
                character: esk_core::CharacterSource::File {
                    file: "odd.glb".into(),
                    sha256: String::new(),
                },
                setup: esk_core::Setup::new(),
                performance: esk_core::Performance::new(esk_core::Timeline::default())
                    .expect("timeline"),
                bindings: Default::default(),
            },
            character,
        )
        .expect("compiles");
        let batch = suggestion
            .commands(session.character(), &session.project().setup, None)
            .expect("commands");
        session.execute(batch).expect("applies");
        assert!(session.evaluate_at(0.0).model_from_joint.iter().all(|m| m.is_finite()));
    }
}

/// A session on the blank humanoid with the default manipulators `keep` says yes to, no sets.
fn humanoid_session(keep: impl Fn(&esk_core::Manipulator) -> bool) -> esk_core::Session {
    let built = Creature::Humanoid.build();
    let mut setup = esk_core::Setup::new();
    for m in built.manipulators.into_iter().filter(|m| keep(m)) {
        setup.manipulator_add(&built.character.skeleton, m).expect("defaults");
    }
    let source = esk_core::CharacterSource::Builtin {
        builtin: "humanoid".into(),
        generator_version: esk_creatures::GENERATOR_VERSION,
    };
    let project =
        esk_core::Project::new(source, setup, esk_core::Timeline::default()).expect("project");
    esk_core::Session::new(project, built.character).expect("compiles")
}

/// A session on the blank humanoid with a "Left leg" set over its left leg's IK handle and
/// three markers of different poses.
fn left_leg_session() -> (esk_core::Session, esk_core::SetId) {
    let mut session = humanoid_session(|_| true);
    let leg = session.project().setup.manipulator_by_name("l_leg_ik").expect("the left leg");
    let at = glam::DVec3::new(0.3, 0.5, 0.2);
    session
        .execute(esk_core::Command::SetAddIndividual {
            bank: esk_core::BankId(0),
            name: "Left leg".into(),
            manipulators: vec![leg],
            controller: at,
        })
        .expect("a set");
    let set = session.project().setup.set_by_name("Left leg").expect("made");
    let rest = {
        let setup = &session.project().setup;
        setup
            .manipulator(leg)
            .expect("leg")
            .rest_value(&session.character().skeleton, &session.character().rest_model)
    };
    for k in 0..3 {
        let f = k as f64;
        let value = esk_core::ManipulatorValue {
            translation: rest.translation
                + glam::DVec3::new(0.05 * f - 0.03, 0.1 * f, 0.08 - 0.06 * f),
            rotation: (glam::DQuat::from_euler(
                glam::EulerRot::XYZ,
                0.3 * f,
                -0.2 + 0.15 * f,
                0.1 * f,
            ) * rest.rotation)
                .normalize(),
        };
        let marker = esk_core::Marker {
            position: at + glam::DVec3::new(0.1 * f, -0.05 * f, 0.07 * f),
            outputs: esk_core::MarkerOutputs::Pose(vec![value]),
        };
        session.execute(esk_core::Command::MarkerAdd { set, marker }).expect("a marker");
    }
    (session, set)
}

#[test]
fn mirroring_the_humanoids_left_leg_set_reflects_every_marker_and_undoes() {
    use esk_core::suggest::{MirrorMap, mirror_set};
    let (mut session, left) = left_leg_session();
    let character = session.character().clone();
    let size = character.rest_extent();
    let map = MirrorMap::new(&Rig::new(&character.skeleton, &character.rest_model)).expect("pairs");
    let before = serde_json::to_string(session.project()).expect("json");
    let batch = mirror_set(&session.project().setup, &character, &map, left).expect("mirrors");
    session.execute(batch).expect("applies");
    let setup = &session.project().setup;
    let right = setup.set_by_name("Right leg").expect("the side word swapped");
    let r_leg = setup.manipulator_by_name("r_leg_ik").expect("the existing right leg handle");
    let (l_set, r_set) =
        (setup.set(left).expect("left").clone(), setup.set(right).expect("right").clone());
    assert_eq!(r_set.kind, esk_core::SetKind::Individual { manipulators: vec![r_leg] });
    assert_eq!(r_set.markers.len(), 3);
    // By hand: the humanoid is built symmetric about x = 0 with rest rotations of identity, and
    // its leg targets are planted (model axes at the hips, on the plane): a target at (x, y, z)
    // mirrors to (−x, y, z), a rotation (x, y, z, w) to (x, −y, −z, w).
    for (l, r) in l_set.markers.iter().zip(&r_set.markers) {
        let (esk_core::MarkerOutputs::Pose(lv), esk_core::MarkerOutputs::Pose(rv)) =
            (&l.outputs, &r.outputs)
        else {
            panic!("poses")
        };
        let (t, q) = (lv[0].translation, lv[0].rotation);
        let wanted_t = glam::DVec3::new(-t.x, t.y, t.z);
        let wanted_q = glam::DQuat::from_xyzw(q.x, -q.y, -q.z, q.w);
        assert!(
            rv[0].translation.distance(wanted_t) < 1e-9 * size,
            "{} vs {wanted_t}",
            rv[0].translation
        );
        assert!(
            rv[0].rotation.dot(wanted_q).abs() > 1.0 - 1e-12,
            "{} vs {wanted_q}",
            rv[0].rotation
        );
    }
    // Posed at each marker, the right leg's joints are the left leg's reflected.
    let joints = |side: &str| {
        ["thigh", "shin", "foot"]
            .map(|j| character.skeleton.find(&format!("{side}_{j}")).expect("joint"))
    };
    for (l, r) in l_set.markers.iter().zip(&r_set.markers) {
        let left_pose: Vec<glam::DVec3> = {
            let b = session.evaluate_with(0.0, &[(left, l.position)]);
            joints("l").iter().map(|j| b.model_from_joint[j.index()].translation).collect()
        };
        let b = session.evaluate_with(0.0, &[(right, r.position)]);
        for (lp, rj) in left_pose.iter().zip(joints("r")) {
            let rp = b.model_from_joint[rj.index()].translation;
            let reflected = glam::DVec3::new(-lp.x, lp.y, lp.z);
            assert!(rp.distance(reflected) < 1e-9 * size, "{rp} vs {reflected}");
        }
    }
    // With the left set gone, the right one mirrored gives its controller and markers back.
    let mut scratch = session.project().setup.clone();
    scratch.set_remove(left).expect("removes");
    let again = mirror_set(&scratch, &character, &map, right).expect("mirrors back");
    let esk_core::Command::Batch(commands) = again else { panic!("a batch") };
    let mut markers = Vec::new();
    for c in commands {
        match c {
            esk_core::Command::SetAddIndividual { controller, manipulators, .. } => {
                assert!(controller.distance(l_set.controller) < 1e-9 * size);
                assert_eq!(manipulators.len(), 1);
            }
            esk_core::Command::MarkerAdd { marker, .. } => markers.push(marker),
            other => panic!("nothing else to add: {other:?}"),
        }
    }
    for (back, original) in markers.iter().zip(&l_set.markers) {
        assert!(back.position.distance(original.position) < 1e-9 * size);
        let (esk_core::MarkerOutputs::Pose(b), esk_core::MarkerOutputs::Pose(o)) =
            (&back.outputs, &original.outputs)
        else {
            panic!()
        };
        assert!(b[0].translation.distance(o[0].translation) < 1e-9 * size);
        assert!(b[0].rotation.dot(o[0].rotation).abs() > 1.0 - 1e-12);
    }
    // One Undo: the document as it was, byte for byte.
    session.undo().expect("undoes");
    assert_eq!(serde_json::to_string(session.project()).expect("json"), before);
}

#[test]
fn mirroring_into_an_empty_set_of_the_mirrors_name_fills_it_and_a_posed_one_is_refused() {
    use esk_core::suggest::{MirrorError, MirrorMap, mirror_set};
    let (mut session, left) = left_leg_session();
    let character = session.character().clone();
    let size = character.rest_extent();
    let map = MirrorMap::new(&Rig::new(&character.skeleton, &character.rest_model)).expect("pairs");
    // What mirroring makes with no right set yet: the expected markers, checked by hand above.
    let made = {
        let mut scratch = session.clone();
        scratch
            .execute(mirror_set(&session.project().setup, &character, &map, left).unwrap())
            .unwrap();
        let setup = &scratch.project().setup;
        setup.set(setup.set_by_name("Right leg").expect("made")).expect("set").clone()
    };
    // A suggested "Right leg" waiting for its poses, its controller elsewhere.
    let r_leg = session.project().setup.manipulator_by_name("r_leg_ik").expect("r");
    session
        .execute(esk_core::Command::SetAddIndividual {
            bank: esk_core::BankId(0),
            name: "Right leg".into(),
            manipulators: vec![r_leg],
            controller: glam::DVec3::new(-1.0, 2.0, 0.0),
        })
        .expect("an empty right set");
    let right = session.project().setup.set_by_name("Right leg").expect("made");
    let sets = session.project().setup.sets().count();
    let before = serde_json::to_string(session.project()).expect("json");
    let batch = mirror_set(&session.project().setup, &character, &map, left).expect("fills it");
    session.execute(batch).expect("applies");
    let setup = &session.project().setup;
    assert_eq!(setup.sets().count(), sets, "no new set");
    let filled = setup.set(right).expect("right");
    assert!(filled.controller.distance(made.controller) < 1e-9 * size, "the mirrored place");
    assert_eq!(filled.markers.len(), 3);
    for (a, b) in filled.markers.iter().zip(&made.markers) {
        assert!(a.position.distance(b.position) < 1e-9 * size);
        assert_eq!(a.outputs, b.outputs);
    }
    // Now posed, it is no longer an empty mirror: refused, nothing changed.
    let error = mirror_set(setup, &character, &map, left).expect_err("taken");
    assert_eq!(
        error.to_string(),
        "a set named Right leg exists and is not an empty mirror of this one: rename or delete it"
    );
    assert!(matches!(error, MirrorError::Taken(_)));
    session.undo().expect("undoes");
    assert_eq!(serde_json::to_string(session.project()).expect("json"), before);
}

#[test]
fn a_set_with_a_midline_joint_cannot_be_mirrored_and_nothing_changes() {
    use esk_core::suggest::{MirrorError, MirrorMap, mirror_set};
    let (mut session, _) = left_leg_session();
    let character = session.character().clone();
    let spine = session.project().setup.manipulator_by_name("spine").expect("spine");
    session
        .execute(esk_core::Command::SetAddIndividual {
            bank: esk_core::BankId(0),
            name: "Spine".into(),
            manipulators: vec![spine],
            controller: glam::DVec3::ZERO,
        })
        .expect("a set");
    let set = session.project().setup.set_by_name("Spine").expect("made");
    let map = MirrorMap::new(&Rig::new(&character.skeleton, &character.rest_model)).expect("pairs");
    let error =
        mirror_set(&session.project().setup, &character, &map, set).expect_err("no partner");
    assert_eq!(error.to_string(), "spine has no mirror: spine has no partner on the other side");
    assert!(matches!(error, MirrorError::NoPartner { .. }));
}

#[test]
fn mirror_pose_swaps_the_sides_of_a_legs_set() {
    use esk_core::suggest::{MirrorMap, mirror_pose};
    let built = Creature::Humanoid.build();
    let character = built.character.clone();
    let mut setup = esk_core::Setup::new();
    for m in built.manipulators {
        setup.manipulator_add(&character.skeleton, m).expect("defaults");
    }
    let (l, r) = (
        setup.manipulator_by_name("l_leg_ik").expect("l"),
        setup.manipulator_by_name("r_leg_ik").expect("r"),
    );
    let hips = setup.manipulator_by_name("hips").expect("hips");
    let set = setup
        .set_add_individual(&character, "Legs", vec![l, r, hips], glam::DVec3::new(0.0, 0.6, 0.3))
        .expect("a legs set");
    let rest = |id| {
        setup.manipulator(id).expect("m").rest_value(&character.skeleton, &character.rest_model)
    };
    let (rl, rr, rh) = (rest(l), rest(r), rest(hips));
    let stride = |v: esk_core::ManipulatorValue, dz: f64, turn: f64| esk_core::ManipulatorValue {
        translation: v.translation + glam::DVec3::new(0.02, 0.05 * dz.abs(), dz),
        rotation: (glam::DQuat::from_rotation_y(turn) * v.rotation).normalize(),
    };
    let pose = vec![stride(rl, 0.2, 0.1), stride(rr, -0.15, -0.05), stride(rh, 0.03, 0.2)];
    for (k, x) in [0.0, 0.2].into_iter().enumerate() {
        let outputs = if k == 0 { pose.clone() } else { vec![rl, rr, rh] };
        let marker = esk_core::Marker {
            position: glam::DVec3::new(x, 0.6, 0.3),
            outputs: esk_core::MarkerOutputs::Pose(outputs),
        };
        setup.marker_add(set, marker).expect("marker");
    }
    let map = MirrorMap::new(&Rig::new(&character.skeleton, &character.rest_model)).expect("pairs");
    let command = mirror_pose(&setup, &character, &map, set, (0, 1)).expect("mirrors");
    let esk_core::Command::MarkerRepose {
        index: 1,
        outputs: esk_core::MarkerOutputs::Pose(values),
        ..
    } = command
    else {
        panic!("a re-pose of marker 2: {command:?}")
    };
    // By hand (x = 0 plane, identity rest rotations): the left leg takes the right's pose
    // reflected and the other way round; the hips (on the midline) its own, reflected.
    let reflect = |v: esk_core::ManipulatorValue| {
        let (t, q) = (v.translation, v.rotation);
        (glam::DVec3::new(-t.x, t.y, t.z), glam::DQuat::from_xyzw(q.x, -q.y, -q.z, q.w))
    };
    let size = character.rest_extent();
    for (got, from) in values.iter().zip([pose[1], pose[0], pose[2]]) {
        let (t, q) = reflect(from);
        assert!(got.translation.distance(t) < 1e-9 * size, "{} vs {t}", got.translation);
        assert!(got.rotation.dot(q).abs() > 1.0 - 1e-12, "{} vs {q}", got.rotation);
    }
}

#[test]
fn a_plane_that_bisects_one_pair_of_a_lopsided_rig_does_not_fit_and_is_said_so() {
    use esk_core::suggest::{MirrorError, MirrorMap};
    let mut builder = SkeletonBuilder::new();
    let at =
        |x: f64, y: f64, z: f64| esk_rig::Transform::from_translation(glam::DVec3::new(x, y, z));
    builder.joint("root", None, esk_rig::Transform::IDENTITY);
    builder.joint("a", Some("root"), at(0.1, 0.0, 0.0));
    builder.joint("b", Some("root"), at(-0.1, 0.0, 0.0));
    let mut parent = "root".to_owned();
    for k in 1..9 {
        let name = format!("c{k}");
        builder.joint(
            &name,
            Some(&parent),
            at(0.03 * k as f64, 0.07 * (k % 3) as f64 + 0.02, 0.05 * k as f64),
        );
        parent = name;
    }
    let character = esk_core::Character::new("lopsided", builder.build().expect("valid"));
    let rig = Rig::new(&character.skeleton, &character.rest_model);
    let suggestion = esk_core::suggest::suggest(&rig, &esk_core::Setup::new());
    assert!(suggestion.pairs.is_empty(), "no pairs from a plane that does not fit");
    let said =
        suggestion.reasons.iter().find(|r| r.starts_with("no mirror plane fits")).expect("said");
    assert!(said.contains("of 11 joints map onto a joint"), "{said}");
    assert_eq!(suggestion.mirror.as_ref().map(|m| m.fits), Some(false), "reported, not used");
    let error = MirrorMap::new(&rig).expect_err("refused");
    assert!(matches!(error, MirrorError::DoesNotFit { joints: 11, .. }), "{error}");
}

#[test]
fn mirroring_a_curve_set_makes_the_partner_points_and_the_right_arm_follows_the_reflection() {
    use esk_core::suggest::{MirrorMap, mirror_set};
    use esk_core::{Command, ManipulatorKind, Marker, MarkerOutputs, SpaceAxes};
    // The humanoid without its arm handles; a curve along the left arm, points in the chest's
    // frame (on the midline: the partner points share it, their rest places reflected).
    let mut session = humanoid_session(|m| !m.name.ends_with("arm_ik"));
    let character = session.character().clone();
    let skeleton = &character.skeleton;
    let find = |name: &str| skeleton.find(name).expect("joint");
    let chain = (find("l_clavicle"), find("l_hand"));
    let frame = (Some(find("chest")), SpaceAxes::Joint);
    let add = esk_core::spline::add_curve(
        &session.project().setup,
        &character,
        "l_arm_curve",
        chain,
        4,
        frame,
    )
    .expect("a curve");
    session.execute(add).expect("added");
    let setup = &session.project().setup;
    let curve = setup.manipulator_by_name("l_arm_curve").expect("the curve");
    let ManipulatorKind::Curve(handle) = setup.manipulator(curve).expect("curve").kind else {
        panic!("a curve")
    };
    let mut members = handle.points.as_slice().to_vec();
    members.push(curve);
    let at = glam::DVec3::new(0.4, 1.3, 0.1);
    session
        .execute(Command::SetAddIndividual {
            bank: esk_core::BankId(0),
            name: "Left arm".into(),
            manipulators: members.clone(),
            controller: at,
        })
        .expect("a set");
    let left = session.project().setup.set_by_name("Left arm").expect("made");
    // Two markers: at rest, and the points swung forward and up with the rolls turned.
    for k in 0..2 {
        let setup = &session.project().setup;
        let values = members
            .iter()
            .enumerate()
            .map(|(i, id)| {
                let mut v =
                    setup.manipulator(*id).expect("m").rest_value(skeleton, &character.rest_model);
                if k == 1 && i < 4 {
                    v.translation += glam::DVec3::new(0.0, 0.03, 0.05) * i as f64;
                }
                if k == 1 && i == 4 {
                    v.translation = glam::DVec3::new(0.3, -0.2, 0.0);
                }
                v
            })
            .collect();
        let marker = Marker {
            position: at + glam::DVec3::Y * 0.2 * k as f64,
            outputs: MarkerOutputs::Pose(values),
        };
        session.execute(Command::MarkerAdd { set: left, marker }).expect("a marker");
    }
    let map = MirrorMap::new(&Rig::new(skeleton, &character.rest_model)).expect("pairs");
    let before = serde_json::to_string(session.project()).expect("json");
    let batch = mirror_set(&session.project().setup, &character, &map, left).expect("mirrors");
    session.execute(batch).expect("applies");
    let setup = &session.project().setup;
    let right = setup.set_by_name("Right arm").expect("the side word swapped");
    let r_curve = setup.manipulator_by_name("r_arm_curve").expect("the partner curve");
    let ManipulatorKind::Curve(r_handle) = setup.manipulator(r_curve).expect("curve").kind else {
        panic!("a curve")
    };
    assert_eq!((r_handle.start, r_handle.end), (find("r_clavicle"), find("r_hand")));
    // Each partner point is new, in the chest's frame, resting at its left point's place
    // reflected (the chest's rest frame is the model's axes, on the midline).
    for (k, (l, r)) in handle.points.as_slice().iter().zip(r_handle.points.as_slice()).enumerate() {
        let (l, r) = (setup.manipulator(*l).expect("point"), setup.manipulator(*r).expect("point"));
        assert_eq!(r.name, format!("r_arm_curve_p{k}"));
        let (
            ManipulatorKind::Locator { parent: lp, rest: lr, .. },
            ManipulatorKind::Locator { parent: rp, rest: rr, .. },
        ) = (l.kind, r.kind)
        else {
            panic!("locators")
        };
        assert_eq!((lp, rp), (Some(find("chest")), Some(find("chest"))));
        let t = lr.translation;
        assert!(rr.translation.distance(glam::DVec3::new(-t.x, t.y, t.z)) < 1e-12, "{k}");
    }
    // By hand: the humanoid is symmetric about x = 0, so at each marker every right arm joint
    // is its left partner with x negated, and the rolls are turned the other way.
    let size = character.rest_extent();
    let arm = |side: &str| {
        ["clavicle", "upperarm", "forearm", "hand"].map(|j| find(&format!("{side}_{j}")))
    };
    let (l_set, r_set) =
        (setup.set(left).expect("left").clone(), setup.set(right).expect("right").clone());
    for (l, r) in l_set.markers.iter().zip(&r_set.markers) {
        let b = session.evaluate_with(0.0, &[(left, l.position)]);
        let left_pose: Vec<glam::DVec3> =
            arm("l").iter().map(|j| b.model_from_joint[j.index()].translation).collect();
        let b = session.evaluate_with(0.0, &[(right, r.position)]);
        for (lp, rj) in left_pose.iter().zip(arm("r")) {
            let rp = b.model_from_joint[rj.index()].translation;
            let reflected = glam::DVec3::new(-lp.x, lp.y, lp.z);
            assert!(rp.distance(reflected) < 1e-9 * size, "{rp} vs {reflected}");
        }
        let (MarkerOutputs::Pose(lv), MarkerOutputs::Pose(rv)) = (&l.outputs, &r.outputs) else {
            panic!("poses")
        };
        let (lr, rr) = (lv[4].translation, rv[4].translation);
        assert!((rr.x + lr.x).abs() < 1e-12 && (rr.y + lr.y).abs() < 1e-12, "{lr} → {rr}");
    }
    // One Undo takes the points, the curve, the set and its markers back.
    session.undo().expect("undoes");
    assert_eq!(serde_json::to_string(session.project()).expect("json"), before);
}
