//! Commands and history: 20 mixed edits undo to a byte-identical document and redo to the
//! final one; refused edits change nothing; history memory scales with the edits.

use esk_core::keys::{ControllerKey, Interpolation, KeyCurve};
use esk_core::performance::RecordedPath;
use esk_core::{
    ChannelMask, CharacterSource, Command, History, Layer, LayerId, LayerMode, LayerSource,
    Manipulator, ManipulatorId, ManipulatorKind, ManipulatorValue, Marker, MarkerOutputs, Project,
    RotationMode, SetId, SetOptions, Timeline,
};
use esk_creatures::{GENERATOR_VERSION, iguana_setup};
use esk_rig::Transform;
use glam::{DQuat, DVec3};

fn project() -> (esk_core::Character, Project) {
    let (character, setup) = iguana_setup();
    let source =
        CharacterSource::Builtin { builtin: "iguana".into(), generator_version: GENERATOR_VERSION };
    (character, Project::new(source, setup, Timeline::default()).expect("project"))
}

fn bytes(project: &Project) -> Vec<u8> {
    serde_json::to_vec(project).expect("serialise")
}

fn locator(name: &str) -> Manipulator {
    let rest = Transform {
        translation: DVec3::new(0.1, 0.2, 0.3),
        rotation: DQuat::IDENTITY,
        scale: DVec3::ONE,
    };
    Manipulator {
        name: name.into(),
        kind: ManipulatorKind::Locator { parent: None, rest, axes: esk_core::SpaceAxes::Joint },
        mask: ChannelMask::ALL,
    }
}

fn pose(x: f64) -> MarkerOutputs {
    MarkerOutputs::Pose(vec![ManipulatorValue {
        translation: DVec3::new(x, 0.0, 0.0),
        rotation: DQuat::from_rotation_y(x),
    }])
}

fn path_layer(controller: SetId, frames: usize) -> Layer {
    let positions = (0..frames)
        .map(|i| DVec3::new(0.0, 0.06, 0.2) + DVec3::X * (i as f64 * 0.01).sin())
        .collect();
    let source = LayerSource::Path(RecordedPath { start_frame: 0.0, positions });
    Layer::new("take", controller, source, LayerMode::Replace)
}

#[test]
fn twenty_mixed_edits_undo_byte_identically_and_redo_to_the_end() {
    let (character, mut project) = project();
    let setup = project.setup.clone();
    let head = setup.set_by_controller("Head").unwrap();
    let mouth = setup.set_by_controller("Mouth").unwrap();
    let tail = setup.set_by_controller("Tail").unwrap();
    let crawling = setup.set_by_controller("Crawling").unwrap();
    let next_manipulator =
        ManipulatorId(setup.manipulators().map(|(id, _)| id.0).max().unwrap() + 1);
    let next_set = SetId(setup.sets().map(|(id, _)| id.0).max().unwrap() + 1);
    let (path_id, keys_id) = (LayerId(0), LayerId(1));
    let keys = KeyCurve::new(
        vec![
            ControllerKey::new(0.0, DVec3::new(0.0, 0.6, 0.08)),
            ControllerKey::new(30.0, DVec3::new(0.1, 0.6, 0.3)),
        ],
        Interpolation::CatmullRom,
    );
    let commands = vec![
        Command::ManipulatorAdd(locator("helper")),
        Command::SetAddIndividual {
            bank: esk_core::BankId(0),
            name: "Extra".into(),
            manipulators: vec![next_manipulator],
            controller: DVec3::new(0.0, 1.0, 0.0),
        },
        Command::MarkerAdd {
            set: next_set,
            marker: Marker { position: DVec3::new(0.0, 1.0, 0.0), outputs: pose(0.0) },
        },
        Command::MarkerAdd {
            set: next_set,
            marker: Marker { position: DVec3::new(0.5, 1.0, 0.0), outputs: pose(0.4) },
        },
        Command::MarkerMove { set: next_set, index: 0, position: DVec3::new(-0.2, 1.0, 0.1) },
        Command::MarkerRepose { set: next_set, index: 1, outputs: pose(0.7) },
        Command::MarkerRemove { set: head, index: 0 },
        Command::SetOptions {
            set: tail,
            options: SetOptions { rotation: RotationMode::Euler, ..SetOptions::default() },
        },
        Command::SetController { set: mouth, position: DVec3::new(0.0, -0.05, 0.12) },
        Command::ControllerRename { set: tail, name: "Tail wag".into() },
        Command::LayerAdd(path_layer(head, 40)),
        Command::LayerAdd(Layer::new(
            "keys",
            crawling,
            LayerSource::Keys(keys),
            LayerMode::Replace,
        )),
        Command::LayerMute { layer: path_id, muted: true },
        Command::LayerWeight { layer: keys_id, weight: 0.75 },
        Command::KeyAdd {
            layer: keys_id,
            key: ControllerKey::new(12.0, DVec3::new(0.05, 0.65, 0.2)),
        },
        Command::KeyMove {
            layer: keys_id,
            index: 1,
            key: ControllerKey::new(14.0, DVec3::new(0.06, 0.62, 0.2)),
        },
        Command::LayerToKeys { layer: path_id, tolerance: 1e-3 },
        Command::SetAddSynchronizing {
            name: "Head & mouth".into(),
            children: vec![head, mouth],
            controller: DVec3::new(0.0, 0.9, 0.3),
        },
        Command::SetRemove(tail),
        Command::LayerRemove(keys_id),
    ];
    assert_eq!(commands.len(), 20);
    let mut history = History::new();
    let mut states = vec![bytes(&project)];
    for command in commands {
        let label = command.label();
        history
            .execute(&mut project, &character, command)
            .unwrap_or_else(|e| panic!("{label}: {e}"));
        states.push(bytes(&project));
    }
    // Each edit changed the document.
    assert!(states.windows(2).all(|w| w[0] != w[1]));
    for expected in states.iter().rev().skip(1) {
        history.undo(&mut project, &character).unwrap().expect("an edit to undo");
        assert!(bytes(&project) == *expected, "undo mismatch");
    }
    assert!(history.undo(&mut project, &character).unwrap().is_none());
    assert_eq!(bytes(&project), states[0]);
    for expected in states.iter().skip(1) {
        history.redo(&mut project, &character).unwrap().expect("an edit to redo");
        assert!(bytes(&project) == *expected, "redo mismatch");
    }
    assert!(history.redo(&mut project, &character).unwrap().is_none());
}

#[test]
fn a_renamed_set_takes_its_controller_along_unless_the_controller_has_its_own_name() {
    let (character, mut project) = project();
    let head = project.setup.set_by_controller("Head").unwrap();
    let mouth = project.setup.set_by_controller("Mouth").unwrap();
    let before = bytes(&project);
    let mut history = History::new();
    let rename = |set, name: &str| Command::SetRename { set, name: name.into() };
    history.execute(&mut project, &character, rename(head, "Look")).expect("renamed");
    let set = project.setup.set(head).unwrap();
    assert_eq!((set.name.as_str(), set.controller_name.as_str()), ("Look", "Look"));
    let own = Command::ControllerRename { set: mouth, name: "Chomp".into() };
    history.execute(&mut project, &character, own).expect("controller renamed");
    history.execute(&mut project, &character, rename(mouth, "Jaw")).expect("renamed");
    let set = project.setup.set(mouth).unwrap();
    assert_eq!((set.name.as_str(), set.controller_name.as_str()), ("Jaw", "Chomp"));
    assert_eq!(history.undo_labels().last(), Some("Rename set to Jaw"));
    for _ in 0..3 {
        history.undo(&mut project, &character).expect("undone");
    }
    assert_eq!(bytes(&project), before, "three undos give the document back");
}

#[test]
fn refused_edits_change_nothing_and_name_the_problem() {
    let (character, mut project) = project();
    let head = project.setup.set_by_controller("Head").unwrap();
    let before = bytes(&project);
    let mut history = History::new();
    let refused = [
        Command::MarkerMove { set: head, index: 99, position: DVec3::ZERO },
        Command::MarkerMove { set: head, index: 0, position: DVec3::NAN },
        Command::SetRemove(SetId(999)),
        Command::LayerMute { layer: LayerId(3), muted: true },
        Command::KeyAdd { layer: LayerId(0), key: ControllerKey::new(0.0, DVec3::ZERO) },
        Command::SetRename { set: head, name: " ".into() },
        Command::SetRename { set: head, name: "Mouth".into() },
        // The batch fails at step 1 after step 0 applied: step 0 is rolled back.
        Command::Batch(vec![
            Command::SetController { set: head, position: DVec3::ONE },
            Command::MarkerRemove { set: head, index: 77 },
        ]),
    ];
    for command in refused {
        let error = history.execute(&mut project, &character, command).unwrap_err();
        assert!(!error.to_string().is_empty());
        assert_eq!(bytes(&project), before, "{error}");
    }
    assert!(!history.can_undo());
}

#[test]
fn history_memory_grows_with_the_edits_not_with_the_take() {
    let (character, mut project) = project();
    let head = project.setup.set_by_controller("Head").unwrap();
    let mut history = History::new();
    // A long take: 20,000 frames.
    history.execute(&mut project, &character, Command::LayerAdd(path_layer(head, 20_000))).unwrap();
    let take_bytes = 20_000 * size_of::<DVec3>();
    let before = crate::alloc::live_bytes();
    for i in 0..20 {
        let edit = match i % 4 {
            0 => Command::LayerMute { layer: LayerId(0), muted: i % 8 == 0 },
            1 => Command::LayerWeight { layer: LayerId(0), weight: 0.5 + i as f64 * 0.01 },
            2 => Command::MarkerMove {
                set: head,
                index: 1,
                position: DVec3::new(0.0, 0.1, 0.2 + i as f64 * 0.001),
            },
            _ => Command::LayerRename { layer: LayerId(0), name: format!("take {i}") },
        };
        history.execute(&mut project, &character, edit).unwrap();
    }
    let grown = crate::alloc::live_bytes() - before;
    // 20 small edits: a few kB, far below one copy of the take (480 kB).
    assert!(grown < 16 * 1024, "history grew {grown} bytes over 20 edits");
    assert!((grown as usize) < take_bytes / 20);
}

#[test]
fn set_membership_edits_back_fill_markers_and_undo_exactly() {
    let (character, mut project) = project();
    let mouth = project.setup.set_by_controller("Mouth").unwrap();
    let head_set = project.setup.set_by_controller("Head").unwrap();
    let dewlap = project.setup.manipulator_by_name("dewlap").unwrap();
    let markers = project.setup.set(mouth).unwrap().markers.len();
    let before = bytes(&project);
    let mut history = History::new();
    // Out of Mouth (its column goes from every marker), into Head (back-filled with a value).
    history
        .execute(
            &mut project,
            &character,
            Command::SetRemoveManipulator { set: mouth, manipulator: dewlap },
        )
        .unwrap();
    let outputs = |p: &Project, set| match &p.setup.set(set).unwrap().markers[0].outputs {
        MarkerOutputs::Pose(values) => values.len(),
        MarkerOutputs::Controllers(_) => 0,
    };
    assert_eq!(outputs(&project, mouth), 1);
    let value = ManipulatorValue {
        translation: DVec3::new(0.0, -0.02, 0.05),
        rotation: DQuat::from_rotation_x(0.1),
    };
    history
        .execute(
            &mut project,
            &character,
            Command::SetAddManipulator { set: head_set, manipulator: dewlap, value },
        )
        .unwrap();
    let head = project.setup.set(head_set).unwrap();
    assert!(
        head.markers
            .iter()
            .all(|m| matches!(&m.outputs, MarkerOutputs::Pose(v) if v.len() == 2 && v[1] == value))
    );
    // The last manipulator of a set cannot leave it; a manipulator in a set cannot join another.
    let jaw = project.setup.manipulator_by_name("jaw").unwrap();
    assert!(
        history
            .execute(
                &mut project,
                &character,
                Command::SetRemoveManipulator { set: mouth, manipulator: jaw }
            )
            .is_err()
    );
    assert!(
        history
            .execute(
                &mut project,
                &character,
                Command::SetAddManipulator { set: head_set, manipulator: jaw, value }
            )
            .is_err()
    );
    history.undo(&mut project, &character).unwrap();
    history.undo(&mut project, &character).unwrap();
    assert_eq!(bytes(&project), before, "undo restores both sets byte for byte");
    assert_eq!(project.setup.set(mouth).unwrap().markers.len(), markers);
}

#[test]
fn a_manipulators_channels_change_and_undo_exactly() {
    let (character, project) = esk_creatures::Demo::Iguana.build();
    let start = serde_json::to_string(&project).expect("json");
    let mut session = esk_core::Session::new(project, character).expect("session");
    let head = session.project().setup.manipulator_by_name("head").expect("head");
    let before = session.project().setup.manipulator(head).expect("head").mask;
    session
        .execute(Command::ManipulatorMask { manipulator: head, mask: ChannelMask::ALL })
        .expect("mask change compiles");
    assert_eq!(session.project().setup.manipulator(head).expect("head").mask, ChannelMask::ALL);
    session.evaluate_at(10.0);
    let refused =
        session.execute(Command::ManipulatorMask { manipulator: head, mask: ChannelMask::NONE });
    assert!(refused.is_err(), "a manipulator must drive a channel");
    session.undo().expect("undo");
    assert_eq!(session.project().setup.manipulator(head).expect("head").mask, before);
    assert_eq!(serde_json::to_string(session.project()).expect("json"), start);
}

#[test]
fn two_edits_joined_undo_and_redo_as_one() {
    let (character, project) = esk_creatures::Demo::Iguana.build();
    let start = serde_json::to_string(&project).expect("json");
    let mut session = esk_core::Session::new(project, character).expect("session");
    let (old, layer) = session.project().performance.layers().next().expect("a layer");
    let controller = layer.controller;
    // A re-record: the new take lands, then the layer it replaces goes.
    session.execute(Command::LayerAdd(path_layer(controller, 40))).expect("take");
    session.execute(Command::LayerRemove(old)).expect("remove");
    let after = serde_json::to_string(session.project()).expect("json");
    let undo_steps = session.history().undo_labels().count();
    assert!(session.join_last_edits("Re-record gait"));
    assert_eq!(session.history().undo_labels().count(), undo_steps - 1);
    assert_eq!(session.undo().expect("undo").as_deref(), Some("Re-record gait"));
    assert_eq!(serde_json::to_string(session.project()).expect("json"), start);
    assert_eq!(session.redo().expect("redo").as_deref(), Some("Re-record gait"));
    assert_eq!(serde_json::to_string(session.project()).expect("json"), after);
    // Nothing to join with: refused, history unchanged.
    let mut fresh = History::new();
    assert!(!fresh.join_last("nothing"));
}

#[test]
fn an_ik_handles_axes_change_and_undo_exactly() {
    let (character, project) = esk_creatures::Demo::Iguana.build();
    let start = serde_json::to_string(&project).expect("json");
    let mut session = esk_core::Session::new(project, character).expect("session");
    let leg = session.project().setup.manipulator_by_name("l_rear_leg_ik").expect("leg");
    let foot = session.character().skeleton.find("l_foot").expect("foot").index();
    let planted = session.evaluate_at(30.0).model_from_joint[foot].translation;
    session
        .execute(Command::IkAxes { manipulator: leg, axes: esk_core::SpaceAxes::Joint })
        .expect("an IK handle");
    let turned = session.evaluate_at(30.0).model_from_joint[foot].translation;
    assert!(planted.distance(turned) > 1e-4, "the foot moves with the pelvis's turn");
    let head = session.project().setup.manipulator_by_name("head").expect("head");
    let refused =
        session.execute(Command::IkAxes { manipulator: head, axes: esk_core::SpaceAxes::Model });
    assert!(refused.is_err(), "a joint manipulator has no IK axes");
    session.undo().expect("undo");
    assert_eq!(session.evaluate_at(30.0).model_from_joint[foot].translation, planted);
    assert_eq!(serde_json::to_string(session.project()).expect("json"), start);
}

/// Each refused edit names its own cause, in words about that cause, and changes nothing.
#[test]
fn each_refusal_says_its_own_cause() {
    use esk_core::performance::{FrameRange, Smoothing};
    let (character, mut project) = project();
    let head = project.setup.set_by_controller("Head").unwrap();
    let crawling = project.setup.set_by_controller("Crawling").unwrap();
    let jaw = project.setup.manipulator_by_name("jaw").unwrap();
    let head_joint = project.setup.manipulator_by_name("head").unwrap();
    let mut history = History::new();
    history.execute(&mut project, &character, Command::LayerAdd(path_layer(head, 30))).unwrap();
    let keys = KeyCurve::new(vec![ControllerKey::new(0.0, DVec3::ZERO)], Interpolation::Linear);
    let keyed = Layer::new("keys", head, LayerSource::Keys(keys), LayerMode::Additive);
    history.execute(&mut project, &character, Command::LayerAdd(keyed)).unwrap();
    let (take, keyed) = (LayerId(0), LayerId(1));
    let value = ManipulatorValue { translation: DVec3::ZERO, rotation: DQuat::IDENTITY };
    let before = bytes(&project);
    let cases = [
        (
            Command::SetAddManipulator { set: crawling, manipulator: jaw, value },
            "manipulator \"jaw\" is used by \"Mouth\"; remove it there first",
        ),
        (
            Command::SetRemoveManipulator { set: crawling, manipulator: jaw },
            "set \"Spine & legs\" synchronizes other sets' controllers; manipulators go in individual sets",
        ),
        (
            Command::SetRemoveManipulator { set: head, manipulator: jaw },
            "manipulator \"jaw\" is not in set \"Head\"",
        ),
        (
            Command::SetController { set: head, position: DVec3::new(0.0, f64::NAN, 0.0) },
            "the controller position is not finite",
        ),
        (Command::LayerWeight { layer: take, weight: f64::INFINITY }, "the weight is not finite"),
        (
            Command::LayerRange {
                layer: take,
                range: Some(FrameRange::new(5.0, 5.0)),
                fade_frames: 3.0,
            },
            "the range 5..5 holds no frames (it needs a finite end > start)",
        ),
        (
            Command::LayerRange { layer: take, range: None, fade_frames: -1.0 },
            "the fade is -1 frames; it must be ≥ 0",
        ),
        (
            Command::LayerSmoothing {
                layer: take,
                smoothing: Smoothing::Gaussian { sigma_frames: 0.0 },
            },
            "the Gaussian σ (frames) must be positive, got 0",
        ),
        (
            Command::LayerMove { layer: take, index: 2 },
            "stack position 2 is beyond the top of 2 layers",
        ),
        (
            Command::LayerToKeys { layer: keyed, tolerance: 0.01 },
            "the layer is not a recorded path",
        ),
        (
            Command::LayerToKeys { layer: take, tolerance: 0.0 },
            "the key tolerance must be positive, got 0",
        ),
        (Command::KeyRemove { layer: keyed, index: 0 }, "a keyed curve keeps at least one key"),
        (
            Command::KeyAdd { layer: take, key: ControllerKey::new(1.0, DVec3::ZERO) },
            "the layer is not a keyed curve",
        ),
        (
            Command::Timeline(Timeline { fps: 29, ..Timeline::default() }),
            "frame rate 29 fps is not one of 24, 25, 30, 60",
        ),
        (
            Command::Timeline(Timeline {
                loop_range: Some(FrameRange::new(9.0, 2.0)),
                ..Timeline::default()
            }),
            "the range 9..2 holds no frames (it needs a finite end > start)",
        ),
        (
            Command::Batch(vec![
                Command::LayerMute { layer: take, muted: true },
                Command::SetRemoveManipulator { set: head, manipulator: head_joint },
            ]),
            "step 1 of the batch: a set needs at least one manipulator or child",
        ),
    ];
    for (command, expected) in cases {
        let error = history.execute(&mut project, &character, command).unwrap_err();
        assert_eq!(error.to_string(), expected);
        assert!(std::error::Error::source(&error).is_none(), "{error}: said once, no source");
        assert_eq!(bytes(&project), before, "{error}");
    }
}
