//! Perform mode's bindings: the two-stick preset recording two layers in one pass from
//! injected gamepad events (the type the gilrs adapter produces), learn mode, keys as rate
//! axes, and the "no gamepad" state.

use egui_kittest::kittest::Queryable;
use esk_core::bindings::{Axis, Mode, Target};
use esk_core::{LayerSource, SetId};

use crate::harness;

fn controller(harness: &egui_kittest::Harness<'_, esk_studio::Studio>, name: &str) -> SetId {
    harness.state().session().project().setup.set_by_controller(name).expect(name)
}

#[test]
fn the_two_stick_preset_records_two_controllers_in_one_pass_from_gamepad_events() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Head").click();
    harness.run_steps(1);
    harness.get_by_label("Two sticks").click();
    harness.run_steps(1);
    let table = harness.state().session().project().bindings.clone();
    assert_eq!(table.bindings.len(), 6, "two sticks and two triggers");
    let bound = table.controllers();
    assert_eq!(bound[0], controller(&harness, "Head"), "the left stick on the selected one");
    let layers_before = harness.state().session().project().performance.layers().count();
    let undo_before = harness.state().session().history().undo_labels().count();

    harness.get_by_label("Record pass").click();
    harness.run_steps(1);
    let status = harness.state().status().to_owned();
    assert!(harness.state().session().recorder().take().is_some(), "recording: {status}");
    for k in 0..45 {
        let t = k as f64 / 30.0;
        let studio = harness.state_mut();
        studio.inject_input("gamepad:left_x", 0.6 * (3.0 * t).sin()).unwrap();
        studio.inject_input("gamepad:right_y", 0.5).unwrap();
        harness.step();
    }
    // The panel shows each source's live value beside its row.
    harness.get_by_label("+0.50");
    harness.get_by_label("Stop pass").click();
    harness.run_steps(2);

    let project = harness.state().session().project();
    let performance = &project.performance;
    assert_eq!(performance.layers().count(), layers_before + 2, "one layer per moved controller");
    for set in &bound {
        let (_, layer) = performance.layers_of(*set).last().expect("a layer");
        let LayerSource::Path(path) = &layer.source else { panic!("a recorded path") };
        let first = path.positions[0];
        let travel = path.positions.iter().map(|p| p.distance(first)).fold(0.0, f64::max);
        assert!(travel > 0.01, "{} moved {travel}", layer.name);
    }
    let history = harness.state().session().history();
    assert_eq!(history.undo_labels().count(), undo_before + 1, "the pass is one undo step");
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    let count = harness.state().session().project().performance.layers().count();
    assert_eq!(count, layers_before, "one Undo takes the whole pass back");
}

#[test]
fn learn_mode_binds_the_source_that_moves() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Tail").click();
    harness.run_steps(1);
    harness.get_by_label("Rate").click();
    harness.get_by_label("Learn").click();
    harness.run_steps(1);
    // A stick resting a little off centre is not a choice; the one pushed is.
    harness.state_mut().inject_input("gamepad:left_y", 0.2).unwrap();
    harness.run_steps(1);
    assert!(harness.state().session().project().bindings.bindings.is_empty());
    harness.state_mut().inject_input("gamepad:right_x", 0.8).unwrap();
    harness.run_steps(2);
    let table = &harness.state().session().project().bindings;
    assert_eq!(table.bindings.len(), 1);
    let row = &table.bindings[0];
    assert_eq!(row.source.to_string(), "gamepad:right_x");
    assert_eq!(row.mode, Mode::Rate);
    let tail = controller(&harness, "Tail");
    assert_eq!(
        row.target,
        Target::ViewPlane { controller: tail, direction: esk_core::bindings::ScreenAxis::Right }
    );
    harness.get_by_label("Unbind 0");
    assert!(
        harness.state().status().contains("Bound gamepad:right_x"),
        "{}",
        harness.state().status()
    );
}

#[test]
fn a_held_key_is_a_rate_axis_in_a_pass() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Mouth").click();
    harness.run_steps(1);
    // Bind key D to the Mouth's x at 0.5 sizes a second, by learn mode and a key press.
    harness.get_by_label("set x").click();
    harness.run_steps(1);
    harness.get_by_label("Rate").click();
    harness.get_by_label("Learn").click();
    harness.run_steps(1);
    harness.key_press(egui::Key::D);
    harness.run_steps(2);
    let table = harness.state().session().project().bindings.clone();
    let mouth = controller(&harness, "Mouth");
    assert_eq!(table.bindings.len(), 1, "{:?}", table);
    assert_eq!(table.bindings[0].target, Target::Axis { controller: mouth, axis: Axis::X });
    assert_eq!(table.bindings[0].source.to_string(), "key:d");

    harness.get_by_label("Record pass").click();
    harness.run_steps(1);
    harness.key_down(egui::Key::D);
    harness.run_steps(30);
    harness.key_up(egui::Key::D);
    harness.run_steps(10);
    harness.get_by_label("Stop pass").click();
    harness.run_steps(2);
    let performance = &harness.state().session().project().performance;
    let (_, layer) = performance.layers_of(mouth).last().expect("the pass");
    let LayerSource::Path(path) = &layer.source else { panic!("a recorded path") };
    let (first, last) = (path.positions[0], *path.positions.last().unwrap());
    let size = harness.state().session().character().rest_extent();
    // About a second held at 0.25 sizes a second (the form's scale), along x only; it stays
    // where it was let go.
    let moved = (last - first) / size;
    assert!((0.2..0.3).contains(&moved.x), "{moved}");
    assert!(moved.y.abs() < 1e-9 && moved.z.abs() < 1e-9, "{moved}");
}

#[test]
fn without_a_gamepad_the_panel_says_so_and_keys_still_bind() {
    let mut harness = harness();
    harness.run_steps(2);
    if harness.state().gamepads().is_empty() {
        let label = harness.query_by_label_contains("No gamepad");
        assert!(label.is_some(), "the panel says there is no gamepad");
    } else {
        let pad = harness.state().gamepads()[0].clone();
        harness.get_by_label(&format!("Gamepad: {pad}"));
    }
    harness.get_by_label("No bindings yet: pick a target below and Learn.");
    assert!(harness.query_by_label("Record pass").is_some(), "the button is there, disabled");
}

#[test]
fn learning_takes_a_key_that_is_also_a_shortcut() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Head").click();
    harness.run_steps(1);
    harness.get_by_label("Learn").click();
    harness.run_steps(1);
    // F frames the selection in Perform mode; while learning it is a source. (Follow off, so
    // only framing would move the camera.)
    harness.get_by_label("Follow").click();
    harness.run_steps(2);
    let camera = harness.state().camera();
    harness.key_press(egui::Key::F);
    harness.run_steps(2);
    let table = &harness.state().session().project().bindings;
    assert_eq!(table.bindings.len(), 1);
    assert_eq!(table.bindings[0].source.to_string(), "key:f");
    let now = harness.state().camera();
    assert_eq!((now.eye, now.target), (camera.eye, camera.target), "not framed");
}

#[test]
fn undo_during_a_pass_ends_it_and_keeps_what_it_recorded() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Head").click();
    harness.run_steps(1);
    harness.get_by_label("Two sticks").click();
    harness.run_steps(1);
    let layers = harness.state().session().project().performance.layers().count();
    harness.get_by_label("Record pass").click();
    harness.run_steps(1);
    for k in 0..10 {
        harness.state_mut().inject_input("gamepad:left_x", 0.05 * k as f64).unwrap();
        harness.step();
    }
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run_steps(2);
    assert!(harness.state().session().recorder().take().is_none(), "the pass ended");
    let now = harness.state().session().project().performance.layers().count();
    assert_eq!(now, layers + 1, "the Head's layer was kept, nothing was undone");
}

#[test]
fn a_trigger_learned_on_a_layers_weight_records_a_keyed_fade() {
    let mut harness = harness();
    harness.run_steps(2);
    // Crawling is selected on opening; its top layer is the keyed gait.
    let crawling = controller(&harness, "Crawling");
    let performance = &harness.state().session().project().performance;
    let (gait, _) = performance.layers_of(crawling).last().expect("the gait layer");
    harness.get_by_label("layer weight").click();
    harness.run_steps(1);
    harness.get_by_label("Learn").click();
    harness.run_steps(1);
    harness.state_mut().inject_input("gamepad:right_trigger", 1.0).unwrap();
    harness.run_steps(2);
    let table = &harness.state().session().project().bindings;
    assert_eq!(table.bindings[0].target, Target::LayerWeight { layer: gait });
    harness.state_mut().inject_input("gamepad:right_trigger", 0.0).unwrap();
    harness.run_steps(1);
    let layers = harness.state().session().project().performance.layers().count();
    harness.get_by_label("Record pass").click();
    harness.run_steps(1);
    for k in 1..=20 {
        harness.state_mut().inject_input("gamepad:right_trigger", k as f64 / 20.0).unwrap();
        harness.step();
    }
    harness.run_steps(5);
    harness.get_by_label("Stop pass").click();
    harness.run_steps(2);
    let performance = &harness.state().session().project().performance;
    assert_eq!(performance.layers().count(), layers, "a weight alone adds no layer");
    let keys = performance.layer(gait).expect("gait").weight_keys.clone().expect("a keyed fade");
    // The form's scale 0.25: the trigger held full ends the fade at 1.25.
    let last = keys.keys.last().expect("keys")[1];
    assert!((last - 1.25).abs() < 1e-9, "{:?}", keys.keys);
    assert!(keys.keys.len() > 5, "the pull is keyed: {:?}", keys.keys);
}
