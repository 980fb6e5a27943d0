//! Design mode: sets made from picked manipulators, poses made by dragging handles, markers
//! registered with "Add marker", synchronizing sets over two sets.

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use esk_core::{MarkerOutputs, SetId, SpaceAxes};
use esk_creatures::Creature;
use esk_studio::{Mode, Studio, studio_for_creature};
use glam::{DQuat, DVec3};

use crate::{drag, rendering, save_shot, with_studio};

fn blank_iguana(render: bool) -> Harness<'static, Studio> {
    let studio = studio_for_creature(Creature::Iguana).expect("iguana");
    let mut harness = if render { rendering(studio) } else { with_studio(studio) };
    harness.run_steps(2);
    harness.get_by_label("Design").click();
    harness.run_steps(2);
    assert_eq!(harness.state().mode(), Mode::Design);
    harness
}

fn value_of(harness: &Harness<'_, Studio>, name: &str) -> (DVec3, DQuat) {
    let session = harness.state().session();
    let id = session.project().setup.manipulator_by_name(name).expect("manipulator");
    let slot = session.evaluator().manipulator_slot(id).expect("slot");
    let value = session.buffers().values[slot];
    (value.translation, value.rotation)
}

fn controller_local(harness: &Harness<'_, Studio>, set: SetId) -> DVec3 {
    let session = harness.state().session();
    session.buffers().controllers[session.evaluator().slot(set).expect("slot")]
}

/// Makes a one-manipulator set and registers one marker per (handle drag, controller drag).
fn design_set(
    harness: &mut Harness<'static, Studio>,
    manipulator: &str,
    name: &str,
    moves: &[(egui::Vec2, egui::Vec2)],
) -> SetId {
    harness.get_by_label(manipulator).click();
    harness.run_steps(1);
    harness.state_mut().design_set_name(name);
    harness.get_by_label("Create set").click();
    harness.run_steps(2);
    let set = harness.state().session().project().setup.set_by_name(name);
    let set = set.unwrap_or_else(|| panic!("set made: {}", harness.state().status()));
    assert_eq!(harness.state().selected(), Some(set), "the new set is selected");
    let id = harness.state().session().project().setup.manipulator_by_name(manipulator);
    let id = id.expect("manipulator");
    for (handle_move, controller_move) in moves {
        let handle = harness.state().handle_screen(id).expect("handle on screen");
        drag(harness, handle, handle + *handle_move, 8);
        harness.get_by_label("Posing: the set's output is overridden");
        let controller = harness.state().controller_screen(set).expect("controller on screen");
        drag(harness, controller, controller + *controller_move, 8);
        harness.get_by_label("Add marker").click();
        harness.run_steps(2);
    }
    set
}

#[test]
fn a_set_made_in_pose_mode_reproduces_its_three_poses_at_its_markers() {
    let mut harness = blank_iguana(true);
    let moves = [
        (egui::vec2(0.0, 0.0), egui::vec2(0.0, 0.0)),
        (egui::vec2(0.0, -40.0), egui::vec2(90.0, 0.0)),
        (egui::vec2(35.0, 20.0), egui::vec2(0.0, 80.0)),
    ];
    let set = design_set(&mut harness, "head", "Head set", &moves);
    let markers = harness.state().session().project().setup.set(set).expect("set").markers.clone();
    assert_eq!(markers.len(), 3, "three markers: {}", harness.state().status());
    let poses: Vec<DQuat> = markers
        .iter()
        .map(|m| match &m.outputs {
            MarkerOutputs::Pose(values) => values[0].rotation,
            MarkerOutputs::Controllers(_) => panic!("an individual set"),
        })
        .collect();
    // The three registered poses differ (the handle drags turned the head).
    assert!(poses[0].angle_between(poses[1]) > 0.05 && poses[1].angle_between(poses[2]) > 0.05);
    save_shot_if_rendering(&mut harness);

    // Dragging the controller from marker 3 to marker 1 changes the pose on the way and
    // arrives at marker 1's pose.
    let at_three = value_of(&harness, "head").1;
    let from = harness.state().marker_screen(set, 2).expect("marker 3");
    let to = harness.state().marker_screen(set, 0).expect("marker 1");
    let controller = harness.state().controller_screen(set).expect("controller");
    assert!(controller.distance(from) < 1.0, "the controller sits on the last marker");
    harness.hover_at(from);
    harness.step();
    harness.drag_at(from);
    harness.step();
    for k in 1..=8 {
        harness.hover_at(from + (to - from) * (k as f32 / 8.0));
        harness.step();
        if k == 4 {
            let midway = value_of(&harness, "head").1;
            assert!(midway.angle_between(at_three) > 0.01, "the pose changes during the drag");
        }
    }
    harness.drop_at(to);
    harness.run_steps(2);
    let arrived = value_of(&harness, "head").1;
    assert!(
        arrived.angle_between(poses[0]) < 1e-3,
        "at marker 1: {}",
        arrived.angle_between(poses[0])
    );
    // Exactly at each marker ("Go to"), the registered pose.
    for (index, pose) in poses.iter().enumerate() {
        harness.get_by_label(&format!("Go to {}", index + 1)).click();
        harness.run_steps(2);
        let (_, rotation) = value_of(&harness, "head");
        assert!(rotation.angle_between(*pose) < 1e-6, "marker {}", index + 1);
        let local = controller_local(&harness, set);
        assert!(local.distance(markers[index].position) < 1e-12);
    }
}

/// The design screenshot comes from the render test harness (painter-only runs skip it): the
/// head joint picked in the joint list, its rotation rings out.
fn save_shot_if_rendering(harness: &mut Harness<'static, Studio>) {
    if harness.state().renders_body() {
        let joints = harness.state().session().character().skeleton.len();
        harness.get_by_label(&format!("Joints ({joints})")).click();
        harness.run_steps(2);
        // The joint's row, not the manipulator's checkbox or value label of the same name.
        let row = harness
            .get_all_by_label("head")
            .find(|n| {
                let role = n.accesskit_node().role();
                role != egui::accesskit::Role::CheckBox && role != egui::accesskit::Role::Label
            })
            .expect("the head joint's row");
        row.click();
        harness.run_steps(3);
        let head = harness.state().session().character().skeleton.find("head").expect("head");
        assert_eq!(harness.state().selected_joints(), &[head]);
        harness.hover_at(egui::pos2(900.0, 150.0));
        harness.run_steps(2);
        assert!(harness.state().gizmo().is_some_and(|g| g.rotates), "rings on the head");
        save_shot(harness, "design");
    }
}

#[test]
fn a_synchronizing_set_over_two_sets_drives_both_controllers() {
    let mut harness = blank_iguana(false);
    let two = [
        (egui::vec2(0.0, 0.0), egui::vec2(0.0, 0.0)),
        (egui::vec2(0.0, -40.0), egui::vec2(0.0, -70.0)),
    ];
    let head = design_set(&mut harness, "head", "Head set", &two);
    let tail = design_set(&mut harness, "tail_ik", "Tail set", &two);
    harness.get_by_label("Sync Head set").click();
    harness.get_by_label("Sync Tail set").click();
    harness.run_steps(1);
    harness.state_mut().design_sync_name("Body");
    harness.get_by_label("Create synchronizing set").click();
    harness.run_steps(2);
    let setup = &harness.state().session().project().setup;
    let body = setup.set_by_name("Body").expect("synchronizing set");
    assert_eq!(setup.parent(head), Some(body));
    assert_eq!(setup.parent(tail), Some(body));
    // Pose 1: the children where they are. Pose 2: the sync controller up, both children moved.
    harness.get_by_label("Add marker").click();
    harness.run_steps(2);
    let first = (controller_local(&harness, head), controller_local(&harness, tail));
    let sync = harness.state().controller_screen(body).expect("sync controller");
    drag(&mut harness, sync, sync + egui::vec2(100.0, -30.0), 8);
    for child in [head, tail] {
        let at = harness.state().controller_screen(child).expect("child");
        drag(&mut harness, at, at + egui::vec2(-60.0, -20.0), 8);
    }
    harness.get_by_label("Add marker").click();
    harness.run_steps(2);
    let second = (controller_local(&harness, head), controller_local(&harness, tail));
    assert!(first.0.distance(second.0) > 1e-3 && first.1.distance(second.1) > 1e-3);
    let markers = harness.state().session().project().setup.set(body).expect("body").markers.len();
    assert_eq!(markers, 2, "{}", harness.state().status());
    // Dragging the sync controller back to marker 1 carries both children back.
    let from = harness.state().controller_screen(body).expect("sync");
    let to = harness.state().marker_screen(body, 0).expect("marker 1");
    drag(&mut harness, from, to, 10);
    let back = (controller_local(&harness, head), controller_local(&harness, tail));
    assert!(back.0.distance(first.0) < 1e-3, "head back: {}", back.0.distance(first.0));
    assert!(back.1.distance(first.1) < 1e-3, "tail back: {}", back.1.distance(first.1));
}

#[test]
fn a_pose_comes_from_a_frame_of_an_imported_clip() {
    // The clip: the crawling iguana baked and written as BVH through the export encoder.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("studio-clip");
    std::fs::create_dir_all(&dir).expect("dir");
    let clip = dir.join("crawl.bvh");
    let (character, project) = esk_creatures::Demo::Iguana.build();
    let session = esk_core::Session::new(project, character).expect("session");
    let project = session.project();
    let (setup, timeline) = (&project.setup, &project.performance.timeline);
    let baked =
        esk_core::bake::bake(session.evaluator(), session.playback(), setup, timeline, 1, |_| {});
    let options = esk_io::export::ExportOptions::default();
    let bvh = esk_io::export::encode(
        session.character(),
        &project.character,
        &baked,
        &options,
        esk_io::export::Format::Bvh,
        "crawl",
        None,
        None,
    )
    .expect("encode");
    std::fs::write(&clip, &bvh.bytes).expect("write");
    let head_joint = session.character().skeleton.find("head").expect("head joint");
    let expected = baked.dense_joints()[100][head_joint.index()].rotation;

    let mut harness = blank_iguana(false);
    harness.get_by_label("head").click();
    harness.run_steps(1);
    harness.get_by_label("Create set").click();
    harness.run_steps(2);
    harness.state_mut().set_clip(&clip, 100);
    harness.run_steps(1); // the row lays out with the typed path first
    harness.get_by_label("Pose from clip").click();
    harness.run_steps(2);
    assert!(harness.state().status().starts_with("Posed 1 of 1"), "{}", harness.state().status());
    harness.get_by_label("Posing: the set's output is overridden");
    let (_, rotation) = value_of(&harness, "head");
    // BVH stores Euler degrees at 6 decimals.
    assert!(rotation.angle_between(expected) < 1e-5, "{}", rotation.angle_between(expected));
}

/// The iguana's leg handles come planted (targets along model axes); the set panel's
/// "planted" box turns one back to its space joint's axes, and Undo plants it again.
#[test]
fn a_leg_handle_is_planted_and_the_set_panel_toggles_it() {
    let mut harness = blank_iguana(false);
    let one = [(egui::vec2(0.0, 0.0), egui::vec2(0.0, 0.0))];
    design_set(&mut harness, "l_front_leg_ik", "Front leg", &one);
    let axes = |harness: &Harness<'_, Studio>| {
        let setup = &harness.state().session().project().setup;
        let id = setup.manipulator_by_name("l_front_leg_ik").expect("leg");
        match setup.manipulator(id).expect("leg").kind {
            esk_core::ManipulatorKind::Ik(ik) => ik.axes,
            _ => panic!("an IK handle"),
        }
    };
    assert_eq!(axes(&harness), SpaceAxes::Model);
    harness.get_by_label("planted").click();
    harness.run_steps(2);
    assert_eq!(axes(&harness), SpaceAxes::Joint, "{}", harness.state().status());
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(axes(&harness), SpaceAxes::Model);
}

/// A curve manipulator from the design panel: on a chain the tail IK handle drives it is
/// refused on the status line; with the tail free it adds the curve and its four points in one
/// undo step, picked, so Create set makes their set.
#[test]
fn add_curve_lays_the_tail_along_a_curve_and_its_points_make_a_set() {
    use esk_core::{CharacterSource, Project, Session, Setup, Timeline};
    let build = |without_tail: bool, render: bool| {
        let creature = Creature::Mouse.build();
        let mut setup = Setup::new();
        for m in creature.manipulators.into_iter().filter(|m| !without_tail || m.name != "tail_ik")
        {
            setup.manipulator_add(&creature.character.skeleton, m).expect("manipulator");
        }
        let source = CharacterSource::Builtin {
            builtin: "mouse".into(),
            generator_version: esk_creatures::GENERATOR_VERSION,
        };
        let project = Project::new(source, setup, Timeline::default()).expect("project");
        let session = Session::new(project, creature.character).expect("session");
        let studio = Studio::new(session, None, None);
        let mut harness = if render { rendering(studio) } else { with_studio(studio) };
        harness.run_steps(2);
        harness.get_by_label("Design").click();
        harness.run_steps(2);
        harness
    };
    let chain = |harness: &mut Harness<'_, Studio>| {
        let skeleton = &harness.state().session().character().skeleton;
        let (start, end) = (skeleton.find("tail1").unwrap(), skeleton.find("tail6").unwrap());
        harness.state_mut().set_design_chain(start, end);
        harness.run_steps(2);
    };
    let mut refused = build(false, false);
    chain(&mut refused);
    refused.get_by_label("Add curve").click();
    refused.run_steps(2);
    assert!(
        refused.state().status().contains("already driven by manipulator \"tail_ik\""),
        "{}",
        refused.state().status()
    );

    let mut harness = build(true, true);
    chain(&mut harness);
    let before = harness.state().session().project().setup.manipulators().count();
    harness.get_by_label("Add curve").click();
    harness.run_steps(2);
    assert!(
        harness.state().status().starts_with("Added the curve tail1_curve"),
        "{}",
        harness.state().status()
    );
    let setup = &harness.state().session().project().setup;
    assert_eq!(setup.manipulators().count(), before + 5, "four points and the curve");
    assert!(setup.manipulator_by_name("tail1_curve_p3").is_some());
    // The tail now lies on the curve: its tip at the last control point's place.
    let tip = setup.manipulator_by_name("tail1_curve_p3").unwrap();
    let at = harness.state().handle_world(tip).expect("a handle");
    let skeleton = &harness.state().session().character().skeleton;
    let tail6 = skeleton.find("tail6").unwrap();
    let model = &harness.state().session().buffers().model_from_joint;
    assert!(
        model[tail6.index()].translation.distance(at) < 0.02,
        "tip {} vs point {at}",
        model[tail6.index()].translation
    );
    // A control point's handle moves it, and the tail follows the curve.
    let point = setup.manipulator_by_name("tail1_curve_p2").unwrap();
    let tail4 = skeleton.find("tail4").unwrap();
    let before = model[tail4.index()].translation;
    let at = harness.state().handle_screen(point).expect("on screen");
    crate::click_at(&mut harness, at, false);
    harness.run_steps(2);
    let g = harness.state().gizmo().expect("arrows on the control point");
    assert_eq!(g.manipulator, point);
    let a =
        harness.state().world_to_screen(g.pivot + g.move_axes[0] * 0.6 * g.radius).expect("arrow");
    let b =
        harness.state().world_to_screen(g.pivot + g.move_axes[0] * 0.9 * g.radius).expect("arrow");
    drag(&mut harness, a, a + (b - a).normalized() * 60.0, 10);
    let after = harness.state().session().buffers().model_from_joint[tail4.index()].translation;
    assert!(after.distance(before) > 1e-3, "the tail followed its point: {before} → {after}");
    // The README's picture: the curve and its control polygon drawn over the mouse.
    save_shot(&mut harness, "curve_manipulator");
    harness.get_by_label("Create set").click();
    harness.run_steps(2);
    let setup = &harness.state().session().project().setup;
    let set = setup.sets().next().expect("a set").1;
    match &set.kind {
        esk_core::SetKind::Individual { manipulators } => assert_eq!(manipulators.len(), 5),
        other => panic!("{other:?}"),
    }
    // The curve's own channels read as its rolls, in degrees, not as a translation.
    for roll in ["roll start", "roll end"] {
        let shown = harness.get_by_label_contains(roll).value().unwrap_or_default();
        assert_eq!(shown, format!("{roll} 0.0 deg"), "the rest roll");
    }
}

#[test]
fn a_set_is_renamed_in_its_name_field_and_undo_gives_the_field_its_old_name() {
    let mut harness = blank_iguana(false);
    let head = design_set(&mut harness, "head", "Head set", &[]);
    let rename = |harness: &mut Harness<'static, Studio>, text: &str| {
        harness.get_by_label("Set").focus();
        harness.run_steps(1);
        harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        harness.get_by_label("Set").type_text(text);
        harness.key_press(egui::Key::Enter);
        harness.run_steps(2);
    };
    let named = |harness: &Harness<'_, Studio>, set: SetId| {
        let set = harness.state().session().project().setup.set(set).expect("set").clone();
        (set.name, set.controller_name)
    };
    let field = |harness: &Harness<'_, Studio>| harness.get_by_label("Set").value();
    rename(&mut harness, "Look");
    assert_eq!(named(&harness, head), ("Look".into(), "Look".into()), "the controller too");
    assert_eq!(
        harness.state().session().history().undo_labels().last(),
        Some("Rename set to Look")
    );
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(named(&harness, head), ("Head set".into(), "Head set".into()));
    assert_eq!(field(&harness).as_deref(), Some("Head set"), "the field follows the Undo");
    // Another set may not take a name in use: refused, said, nothing changed.
    let tail = design_set(&mut harness, "tail_ik", "Tail set", &[]);
    let before = esk_io::project::to_json(harness.state().session().project());
    rename(&mut harness, "Head set");
    let status = harness.state().status().to_owned();
    assert!(status.contains("already called \"Head set\""), "{status}");
    assert_eq!(named(&harness, tail).0, "Tail set");
    assert_eq!(esk_io::project::to_json(harness.state().session().project()), before);
}
