//! Bad rigs and interrupted drags: joints that coincide or lie on a line, zero-length bones, a
//! camera inside the character; a drag ended by the pointer leaving, by focus loss, by Undo.
//! Picking and handles degrade with a message; no panic, no NaN pose; a drag ends in one
//! command or none.

use egui::{Event, Key, Modifiers, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use esk_core::{Character, CharacterSource, Performance, Project, Session, Setup, Timeline};
use esk_rig::{SkeletonBuilder, Transform};
use esk_studio::view::OrbitCamera;
use esk_studio::{Studio, studio_for_creature};
use glam::DVec3;

use crate::with_studio;

/// A studio in Design mode on a rig of `joints` (name, parent, rest offset), no sets.
fn rig(joints: &[(&str, Option<&str>, DVec3)]) -> Harness<'static, Studio> {
    let mut builder = SkeletonBuilder::new();
    for (name, parent, offset) in joints {
        builder.joint(name, *parent, Transform::from_translation(*offset));
    }
    let character = Character::new("odd", builder.build().expect("a valid skeleton"));
    let project = Project {
        character: CharacterSource::File { file: "odd.glb".into(), sha256: String::new() },
        setup: Setup::new(),
        performance: Performance::new(Timeline::default()).expect("a timeline"),
        bindings: Default::default(),
    };
    let studio = Studio::new(Session::new(project, character).expect("compiles"), None, None);
    let mut harness = with_studio(studio);
    harness.run_steps(2);
    harness.get_by_label("Design").click();
    harness.run_steps(3);
    harness
}

fn click(harness: &mut Harness<'_, Studio>, at: Pos2) {
    harness.hover_at(at);
    harness.step();
    harness.drag_at(at);
    harness.step();
    harness.drop_at(at);
    harness.run_steps(2);
}

fn finite_pose(harness: &Harness<'_, Studio>) -> bool {
    let buffers = harness.state().session().buffers();
    buffers.model_from_joint.iter().all(|m| m.is_finite())
        && buffers.values.iter().all(|v| v.translation.is_finite() && v.rotation.is_finite())
}

fn joint_screen(harness: &Harness<'_, Studio>, name: &str) -> Pos2 {
    let studio = harness.state();
    let joint = studio.session().character().skeleton.find(name).expect(name);
    let world = studio.session().buffers().model_from_joint[joint.index()].translation;
    studio.world_to_screen(world).expect("on screen")
}

#[test]
fn coincident_joints_pick_one_say_so_and_the_joint_list_has_them_all() {
    let here = DVec3::ZERO;
    let mut harness = rig(&[
        ("a", None, here),
        ("b", Some("a"), here),
        ("c", Some("b"), here),
        ("d", Some("c"), here),
    ]);
    let at = joint_screen(&harness, "c");
    click(&mut harness, at + egui::vec2(2.0, 0.0));
    assert_eq!(harness.state().selected_joints().len(), 1);
    let status = harness.state().status().to_owned();
    assert!(status.starts_with("4 joints lie under the pointer"), "{status}");
    // The pick opened the joint list, which picks any of them; R makes it a manipulator; its
    // handles turn it without NaN.
    harness.get_by_label("c").click();
    harness.run_steps(1);
    let c = harness.state().session().character().skeleton.find("c").expect("c");
    assert_eq!(harness.state().selected_joints(), &[c]);
    harness.key_press(Key::R);
    harness.run_steps(2);
    assert!(harness.state().session().project().setup.manipulator_by_name("c").is_some());
    // Zero-length bones everywhere: the rings still show about the joint, and a drag turns it.
    let g = harness.state().gizmo().expect("handles on c");
    let from = harness.state().world_to_screen(g.ring_point(2, 0.3)).expect("ring");
    let to = harness.state().world_to_screen(g.ring_point(2, 1.2)).expect("ring");
    crate::drag(&mut harness, from, to, 8);
    let c_id = harness.state().session().project().setup.manipulator_by_name("c").expect("c");
    assert!(harness.state().held().1.contains_key(&c_id), "the ring drag turned c");
    assert!(finite_pose(&harness), "no NaN after turning a zero-length bone");
}

#[test]
fn a_straight_chain_takes_an_ik_handle_and_its_arrows_keep_the_pose_finite() {
    let step = DVec3::new(0.0, -0.3, 0.0);
    let mut harness = rig(&[
        ("root", None, DVec3::new(0.0, 1.0, 0.0)),
        ("upper", Some("root"), step),
        ("lower", Some("upper"), step),
        ("end", Some("lower"), step),
    ]);
    harness.get_by_label("Joints (4)").click();
    harness.run_steps(2);
    harness.get_by_label("end").click();
    harness.run_steps(1);
    harness.key_press(Key::I);
    harness.run_steps(2);
    let setup = &harness.state().session().project().setup;
    assert!(setup.manipulator_by_name("end_ik").is_some(), "{}", harness.state().status());
    // Pull the target up the line (toward the chain's root, through the straight knee) and
    // sideways: the solver bends or reaches, never NaN.
    for (axis, sign) in [(1, 1.0), (0, 1.0), (1, -1.0)] {
        // The handles where the target is now.
        let g = harness.state().gizmo().expect("arrows on the target");
        let a = harness.state().world_to_screen(g.pivot + g.move_axes[axis] * 0.6 * g.radius);
        let b = harness.state().world_to_screen(g.pivot + g.move_axes[axis] * 0.9 * g.radius);
        let (a, b) = (a.expect("arrow"), b.expect("arrow"));
        let before = harness.state().held().1.clone();
        crate::drag(&mut harness, a, a + (b - a).normalized() * 60.0 * sign, 10);
        assert_ne!(harness.state().held().1, &before, "axis {axis}: the arrow moved the target");
        assert!(finite_pose(&harness), "axis {axis}: the pose stays finite");
    }
}

#[test]
fn a_camera_inside_the_character_says_where_its_handles_went() {
    let mut harness = head_set();
    assert!(harness.state().gizmo().is_some(), "handles on head");
    // The eye inside the head, looking back along the body.
    let head = {
        let session = harness.state().session();
        let joint = session.character().skeleton.find("head").expect("head");
        session.buffers().model_from_joint[joint.index()].translation
    };
    let mut camera = OrbitCamera::framing(head, 1.0);
    camera.distance = 0.05;
    camera.target = head + DVec3::new(0.0, 0.0, -0.05);
    camera.yaw = 0.0;
    camera.pitch = 0.0;
    harness.state_mut().set_camera(camera);
    harness.run_steps(2);
    assert!(harness.state().gizmo().is_none(), "the head is behind the eye");
    harness.get_by_label_contains("No handles on head: its joint is behind the camera");
    // A click where nothing is: nothing picked, the status says joints are behind.
    let corner = harness.state().viewport_rect().left_top() + egui::vec2(30.0, 200.0);
    click(&mut harness, corner);
    assert!(finite_pose(&harness));
    let status = harness.state().status();
    assert!(status.contains("behind the camera"), "{status}");
}

/// The blank iguana in Design mode with a set over its head joint (its handles show).
fn head_set() -> Harness<'static, Studio> {
    let mut harness =
        with_studio(studio_for_creature(esk_creatures::Creature::Iguana).expect("iguana"));
    harness.run_steps(2);
    harness.get_by_label("Design").click();
    harness.run_steps(2);
    harness.get_by_label("head").click();
    harness.run_steps(1);
    harness.get_by_label("Create set").click();
    harness.run_steps(3);
    harness
}

/// The demo with Tail's controller grabbed and moved, recording when `record`.
fn grabbed_tail(record: bool) -> (Harness<'static, Studio>, Pos2) {
    let mut harness = crate::harness();
    harness.run_steps(2);
    harness.get_by_label("Tail").click();
    harness.run_steps(1);
    if record {
        harness.get_by_label("Record").click();
        harness.run_steps(1);
    }
    let tail = harness.state().session().project().setup.set_by_controller("Tail").expect("tail");
    let at = harness.state().controller_screen(tail).expect("on screen");
    harness.hover_at(at);
    harness.step();
    harness.drag_at(at);
    harness.step();
    for k in 1..=10 {
        harness.hover_at(at + egui::vec2(4.0 * k as f32, 0.0));
        harness.step();
    }
    (harness, at + egui::vec2(40.0, 0.0))
}

#[test]
fn a_take_ends_in_one_layer_when_the_pointer_leaves_or_the_window_loses_focus() {
    for event in [Event::PointerGone, Event::WindowFocused(false)] {
        let (mut harness, at) = grabbed_tail(true);
        let edits = harness.state().session().history().undo_labels().count();
        harness.event(event.clone());
        harness.run_steps(2);
        // Back in the window, moving with the button still down records nothing more.
        for k in 1..=5 {
            harness.hover_at(at + egui::vec2(0.0, 5.0 * k as f32));
            harness.step();
        }
        let history = harness.state().session().history();
        assert_eq!(history.undo_labels().count(), edits + 1, "{event:?}: the take is one edit");
        assert!(harness.state().session().recorder().take().is_none(), "{event:?}: stopped");
    }
}

#[test]
fn undo_mid_drag_ends_the_drag_a_take_kept_a_pose_drag_dropped() {
    // Recording: ctrl+Z stops the take, which lands; it does not undo anything else.
    let (mut harness, _) = grabbed_tail(true);
    let edits = harness.state().session().history().undo_labels().count();
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.run_steps(2);
    assert!(harness.state().session().recorder().take().is_none());
    assert_eq!(harness.state().session().history().undo_labels().count(), edits + 1);
    // Pose mode: ctrl+Z mid-drag puts the held pose back as it was; no edit.
    let mut harness = head_set();
    let head = harness.state().session().project().setup.manipulator_by_name("head").expect("head");
    let document = esk_io::project::to_json(harness.state().session().project());
    let at = harness.state().handle_screen(head).expect("the head's handle");
    harness.hover_at(at);
    harness.step();
    harness.drag_at(at);
    harness.step();
    for k in 1..=6 {
        harness.hover_at(at + egui::vec2(0.0, -6.0 * k as f32));
        harness.step();
    }
    assert!(harness.state().held().1.contains_key(&head), "the drag holds a pose");
    harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    harness.run_steps(2);
    assert!(harness.state().held().1.is_empty(), "the pose before the drag");
    for k in 1..=4 {
        harness.hover_at(at + egui::vec2(6.0 * k as f32, 0.0));
        harness.step();
    }
    harness.drop_at(at + egui::vec2(24.0, 0.0));
    harness.run_steps(2);
    assert!(harness.state().held().1.is_empty(), "the ended drag moves nothing");
    assert_eq!(esk_io::project::to_json(harness.state().session().project()), document);
}

#[test]
fn shortening_the_timeline_keeps_the_playhead_inside_it_and_undo_brings_the_length_back() {
    let mut harness = crate::harness();
    harness.run_steps(2);
    harness.state_mut().set_frame(500.0);
    harness.run_steps(1);
    let before = harness.state().session().project().performance.timeline.frames;
    harness.get_by_label("Length").focus();
    harness.run_steps(1);
    harness.key_press_modifiers(Modifiers::COMMAND, Key::A);
    harness.get_by_label("Length").type_text("25");
    harness.key_press(Key::Enter);
    harness.run_steps(3);
    let timeline = harness.state().session().project().performance.timeline;
    assert_eq!(timeline.frames, 25, "{}", harness.state().status());
    let frame = harness.state().frame();
    assert!((0.0..=24.0).contains(&frame), "the playhead at {frame}");
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(harness.state().session().project().performance.timeline.frames, before);
}
