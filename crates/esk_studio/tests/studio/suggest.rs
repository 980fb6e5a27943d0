//! Suggest setup on a glTF character: the proposal drawn on it, an item unticked, applied as
//! one Undo step; Mirror set on a blank humanoid.

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use esk_studio::{Studio, studio_for, studio_for_creature};

use crate::{rendering, save_shot, with_studio};

/// The Fox copied to a folder of its own and opened as a character file, in Design mode.
fn fox(render: bool) -> Option<Harness<'static, Studio>> {
    let data = crate::testdata::data_dir("studio suggest")?;
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("suggest-fox");
    std::fs::create_dir_all(&dir).expect("folder");
    std::fs::copy(data.join("gltf/Fox.glb"), dir.join("Fox.glb")).expect("copied");
    let studio = studio_for(Some(&dir.join("Fox.glb"))).expect("opens");
    let mut harness = if render { rendering(studio) } else { with_studio(studio) };
    harness.state_mut().set_autosave_interval(1e9);
    harness.run_steps(2);
    harness.get_by_label("Design").click();
    harness.run_steps(3);
    Some(harness)
}

/// Rings of the proposal overlay (9-point circles) drawn in the last frame.
fn proposal_rings(harness: &Harness<'_, Studio>) -> usize {
    fn count(shape: &egui::Shape) -> usize {
        match shape {
            egui::Shape::Circle(c)
                if (c.radius - 9.0).abs() < 1e-3 && c.fill == egui::Color32::TRANSPARENT =>
            {
                1
            }
            egui::Shape::Vec(shapes) => shapes.iter().map(count).sum(),
            _ => 0,
        }
    }
    harness.output().shapes.iter().map(|c| count(&c.shape)).sum()
}

#[test]
fn a_suggested_setup_shows_on_the_fox_applies_what_is_ticked_and_undoes_in_one_step() {
    let Some(mut harness) = fox(false) else { return };
    let before = esk_io::project::to_json(harness.state().session().project());
    harness.get_by_label("Suggest setup").click();
    harness.run_steps(2);
    // Ten proposed manipulators, each ringed on the character.
    assert_eq!(proposal_rings(&harness), 10, "{}", harness.state().status());
    harness.get_by_label("b_Tail03_014_ik").click();
    harness.run_steps(2);
    assert_eq!(proposal_rings(&harness), 9, "the unticked one is not drawn");
    harness.get_by_label("Apply suggestion").click();
    harness.run_steps(2);
    let setup = &harness.state().session().project().setup;
    let names: Vec<&str> = setup.sets().map(|(_, s)| s.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "Global",
            "Left Hand",
            "Right Hand",
            "Hand pair",
            "Left Foot",
            "Right Foot",
            "Foot pair",
            "Spine",
            "Head",
            "Body"
        ],
        "the tail's set went with its handle: {}",
        harness.state().status()
    );
    assert_eq!(setup.manipulators().count(), 9);
    assert_eq!(harness.state().session().history().undo_labels().count(), 1, "one Undo step");
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(esk_io::project::to_json(harness.state().session().project()), before);
}

#[test]
fn the_suggestion_screenshot() {
    let Some(mut harness) = fox(true) else { return };
    harness.get_by_label("Suggest setup").click();
    harness.run_steps(3);
    if harness.state().renders_body() {
        save_shot(&mut harness, "suggest");
    }
}

/// A blank humanoid in Design mode with a set `name` over its manipulators `members`.
fn humanoid_set(members: &[&str], name: &str) -> Harness<'static, Studio> {
    let mut harness =
        with_studio(studio_for_creature(esk_creatures::Creature::Humanoid).expect("humanoid"));
    harness.run_steps(2);
    harness.get_by_label("Design").click();
    harness.run_steps(2);
    for member in members {
        harness.get_by_label(member).click();
    }
    harness.run_steps(1);
    harness.state_mut().design_set_name(name);
    harness.get_by_label("Create set").click();
    harness.run_steps(2);
    harness
}

/// A blank humanoid in Design mode with a "Left leg" set over `l_leg_ik` and one marker.
fn left_leg_set() -> Harness<'static, Studio> {
    let mut harness = humanoid_set(&["l_leg_ik"], "Left leg");
    harness.get_by_label("Add marker").click();
    harness.run_steps(2);
    harness
}

/// Drags manipulator `name`'s handle by `by` points (pose mode holds the new value).
fn drag_handle(harness: &mut Harness<'static, Studio>, name: &str, by: egui::Vec2) {
    let id = harness.state().session().project().setup.manipulator_by_name(name).expect(name);
    let at = harness.state().handle_screen(id).expect("its handle on screen");
    crate::drag(harness, at, at + by, 6);
}

#[test]
fn mirror_set_makes_the_right_leg_from_the_left_in_one_undo_step() {
    let mut harness = left_leg_set();
    let edits = harness.state().session().history().undo_labels().count();
    harness.get_by_label("Mirror set").click();
    harness.run_steps(2);
    let setup = &harness.state().session().project().setup;
    let right =
        setup.set_by_name("Right leg").unwrap_or_else(|| panic!("{}", harness.state().status()));
    assert_eq!(setup.set(right).expect("set").markers.len(), 1);
    assert_eq!(harness.state().selected(), Some(right), "the new set is selected");
    assert_eq!(harness.state().session().history().undo_labels().count(), edits + 1);
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert!(harness.state().session().project().setup.set_by_name("Right leg").is_none());
}

/// (−x, y, z) and (x, −y, −z, w): the humanoid's mirror across x = 0 with identity rest
/// rotations, by hand.
fn reflected(v: esk_core::ManipulatorValue) -> (glam::DVec3, glam::DQuat) {
    let (t, q) = (v.translation, v.rotation);
    (glam::DVec3::new(-t.x, t.y, t.z), glam::DQuat::from_xyzw(q.x, -q.y, -q.z, q.w))
}

fn pose_of(
    harness: &Harness<'_, Studio>,
    set: &str,
    marker: usize,
) -> Vec<esk_core::ManipulatorValue> {
    let setup = &harness.state().session().project().setup;
    let set = setup.set(setup.set_by_name(set).expect("set")).expect("set");
    match &set.markers[marker].outputs {
        esk_core::MarkerOutputs::Pose(values) => values.clone(),
        esk_core::MarkerOutputs::Controllers(_) => panic!("an individual set"),
    }
}

#[test]
fn symmetric_editing_re_poses_the_mirror_sets_marker_in_the_same_edit() {
    let mut harness = left_leg_set();
    harness.get_by_label("Mirror set").click();
    harness.run_steps(2);
    harness.get_by_label("Left leg").click();
    harness.run_steps(2);
    harness.get_by_label("Symmetric editing").click();
    harness.run_steps(1);
    // A new pose for the left leg: its target dragged, then Re-pose 1.
    drag_handle(&mut harness, "l_leg_ik", egui::vec2(30.0, -25.0));
    let edits = harness.state().session().history().undo_labels().count();
    harness.get_by_label("Re-pose 1").click();
    harness.run_steps(2);
    assert_eq!(harness.state().session().history().undo_labels().count(), edits + 1, "one edit");
    let (left, right) = (pose_of(&harness, "Left leg", 0), pose_of(&harness, "Right leg", 0));
    let size = harness.state().session().character().rest_extent();
    let (t, q) = reflected(left[0]);
    assert!(right[0].translation.distance(t) < 1e-9 * size, "{} vs {t}", right[0].translation);
    assert!(right[0].rotation.dot(q).abs() > 1.0 - 1e-12);
    assert!(left[0].translation.distance(t) > 1e-3, "the pose moved off the plane");
}

#[test]
fn mirror_pose_holds_a_legs_sets_pose_with_the_sides_swapped() {
    let mut harness = humanoid_set(&["l_leg_ik", "r_leg_ik"], "Legs");
    drag_handle(&mut harness, "l_leg_ik", egui::vec2(25.0, -30.0));
    harness.get_by_label("Add marker").click();
    harness.run_steps(2);
    let marker = pose_of(&harness, "Legs", 0);
    harness.get_by_label("Mirror pose 1").click();
    harness.run_steps(2);
    let setup = &harness.state().session().project().setup;
    let (l, r) = (
        setup.manipulator_by_name("l_leg_ik").expect("l"),
        setup.manipulator_by_name("r_leg_ik").expect("r"),
    );
    let held = harness.state().held().1.clone();
    let size = harness.state().session().character().rest_extent();
    for (id, from) in [(l, marker[1]), (r, marker[0])] {
        let (t, q) = reflected(from);
        let value = held.get(&id).expect("held");
        assert!(value.translation.distance(t) < 1e-9 * size, "{} vs {t}", value.translation);
        assert!(value.rotation.dot(q).abs() > 1.0 - 1e-12);
    }
}
