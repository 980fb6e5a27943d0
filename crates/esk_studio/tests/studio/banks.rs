//! Banks in the studio, on the story demo: the Banks tab's lane edits (add, retarget, delete a
//! switch) each one Undo step; number keys previewing a switch while playing without writing,
//! and a switch made while recording joining the take's Undo step.

use egui_kittest::kittest::Queryable;
use esk_core::banks::BankSwitch;
use esk_creatures::Demo;

use crate::{FPS_STEP, with_studio};

fn story() -> egui_kittest::Harness<'static, esk_studio::Studio> {
    let mut harness = with_studio(esk_studio::studio_for_demo(Demo::Story).expect("the story"));
    harness.run_steps(2);
    harness
}

fn lane(harness: &egui_kittest::Harness<'_, esk_studio::Studio>) -> Vec<BankSwitch> {
    harness.state().session().project().performance.bank_switches().to_vec()
}

fn bank(harness: &egui_kittest::Harness<'_, esk_studio::Studio>, name: &str) -> esk_core::BankId {
    harness.state().session().project().setup.bank_by_name(name).expect(name)
}

#[test]
fn the_banks_tab_adds_retargets_and_deletes_switches_each_one_undo_step() {
    let mut harness = story();
    harness.get_by_label("Banks").click();
    // The tab's first frame lays it out (egui discards that pass): let it settle.
    harness.run_steps(3);
    for label in ["1 stand (2)", "2 walk (2)", "3 run (2)", "4 stop (2)"] {
        harness.get_by_label(label);
    }
    let before = lane(&harness);
    assert_eq!(before.len(), 3);
    harness.state_mut().set_frame(100.0);
    harness.get_by_label("2 walk (2)").click();
    harness.run_steps(2);
    harness.get_by_label("Switch to walk at the playhead").click();
    harness.run_steps(2);
    let added = lane(&harness);
    assert_eq!(added.len(), 4);
    assert_eq!(added[1], BankSwitch::new(100.0, bank(&harness, "walk")));
    // The new switch is selected: retarget it to "stop", then delete it.
    harness.get_by_label("Switch at frame 100 to");
    for n in harness.query_all_by_label_contains("walk") {
        eprintln!("N {n:?}");
    }
    harness.get_by_label("walk").click();
    harness.run_steps(1);
    harness.get_by_label("stop").click();
    harness.run_steps(1);
    assert_eq!(lane(&harness)[1].bank, bank(&harness, "stop"));
    harness.get_by_label("Delete switch").click();
    harness.run_steps(2);
    assert_eq!(lane(&harness), before);
    for expected in [
        vec![
            before[0],
            BankSwitch { bank: bank(&harness, "stop"), ..added[1] },
            before[1],
            before[2],
        ],
        added.clone(),
        before.clone(),
    ] {
        harness.get_by_label("Undo").click();
        harness.run_steps(2);
        assert_eq!(lane(&harness), expected);
    }
    // Dragging the first switch's flag to the right moves it later, one Undo step.
    let flag =
        harness.get_by_label("frame 45: switch to walk (half-life 0.2 s); drag to move").rect();
    crate::drag(&mut harness, flag.center(), flag.center() + egui::vec2(60.0, 0.0), 6);
    let moved = lane(&harness);
    assert!(moved[0].frame > 50.0 && moved[0].frame < 100.0, "{:?}", moved[0]);
    assert_eq!((moved[0].bank, moved[1..].to_vec()), (before[0].bank, before[1..].to_vec()));
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(lane(&harness), before);
}

#[test]
fn a_number_key_previews_while_playing_and_records_with_a_take() {
    let mut harness = story();
    let before = harness.state().session().project().clone();
    // Playing the walk, key 3: the run shows from here, nothing is written; pausing ends it.
    harness.state_mut().set_frame(80.0);
    harness.get_by_label("Play").click();
    harness.run_steps(2);
    harness.key_press(egui::Key::Num3);
    harness.run_steps(2);
    let session = harness.state().session();
    assert!(session.previewing(), "{}", harness.state().status());
    let at = harness.state().frame();
    assert_eq!(session.bank_at(at), bank(&harness, "run"));
    assert_eq!(*session.project(), before, "a preview writes nothing");
    harness.get_by_label("Pause").click();
    harness.run_steps(1);
    assert!(!harness.state().session().previewing());

    // Recording the Walk controller, key 4 mid-take: the switch lands in the lane with the
    // take, and one Undo takes both back. (The camera stops following, so the controller
    // stays where the drag grabs it.)
    harness.get_by_label("Follow").click();
    harness.state_mut().set_frame(60.0);
    harness.get_by_label("Walk").click();
    harness.run_steps(1);
    harness.get_by_label("Record").click();
    harness.run_steps(2);
    let walk = harness.state().session().project().setup.set_by_controller("Walk").expect("walk");
    let start = harness.state_mut().controller_screen(walk).expect("on screen");
    harness.hover_at(start);
    harness.step();
    harness.drag_at(start);
    harness.step();
    for k in 1..=30 {
        let t = k as f32 * FPS_STEP;
        harness.hover_at(start + egui::vec2(40.0 * t, -10.0 * t));
        if k == 15 {
            harness.key_press(egui::Key::Num4);
        }
        harness.step();
    }
    harness.drop_at(start + egui::vec2(40.0, -10.0));
    harness.run_steps(2);
    let switches = lane(&harness);
    assert_eq!(switches.len(), 4, "{}", harness.state().status());
    let live = switches.iter().find(|s| s.frame > 60.0 && s.frame < 90.0).expect("the live switch");
    assert_eq!(live.bank, bank(&harness, "stop"));
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(*harness.state().session().project(), before, "one Undo: the take and the switch");
}

#[test]
fn the_design_panel_makes_a_cycle_set_from_a_clip_of_the_character_in_the_edited_bank() {
    let Some(data) = crate::testdata::data_dir("studio-cycle-set") else { return };
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("studio-cycle-set");
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("dir");
    // The character is the walk's own skeleton, opened from a copy (the studio saves beside it).
    let clip = dir.join("walk.bvh");
    std::fs::copy(data.join("bvh/cmu_02_01_walk.bvh"), &clip).expect("copy");
    let mut harness = with_studio(esk_studio::studio_for(Some(&clip)).expect("opens"));
    harness.run_steps(2);
    harness.state_mut().set_mode(esk_studio::Mode::Design);
    harness.run_steps(2);
    harness.state_mut().set_clip(&clip, 0);
    harness.get_by_label("Banks").click();
    harness.run_steps(3);
    harness.get_by_label("Cycle set in main").click();
    harness.run_steps(2);
    let status = harness.state().status().to_owned();
    assert!(status.starts_with("Cycle set Walk in main"), "{status}");
    let setup = &harness.state().session().project().setup;
    let set = setup.set(setup.set_by_name("Walk").expect("made")).expect("set");
    assert_eq!(set.markers.len(), 16);
    assert_eq!(harness.state().selected(), setup.set_by_name("Walk"));
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert!(harness.state().session().project().setup.set_by_name("Walk").is_none(), "one step");
}

#[test]
fn the_banks_tab_clears_and_finds_the_contacts_again_each_one_undo_step() {
    let mut harness = story();
    harness.get_by_label("Banks").click();
    harness.run_steps(3);
    let found = harness.state().session().project().performance.contacts().clone();
    let spans: usize = found.tracks.iter().map(|t| t.spans.len()).sum();
    harness.get_by_label(&format!("Contacts: {spans} spans"));
    harness.get_by_label("Clear contacts").click();
    harness.run_steps(2);
    assert!(harness.state().session().project().performance.contacts().tracks.is_empty());
    harness.get_by_label("Find contacts").click();
    harness.run_steps(2);
    assert_eq!(*harness.state().session().project().performance.contacts(), found);
    for expected in [0, spans] {
        harness.get_by_label("Undo").click();
        harness.run_steps(2);
        let contacts = harness.state().session().project().performance.contacts().clone();
        assert_eq!(contacts.tracks.iter().map(|t| t.spans.len()).sum::<usize>(), expected);
    }
    // Dragging a span's start later edits that span alone, one Undo step.
    let leg = harness.state().session().project().setup.manipulator_by_name("l_leg_ik").unwrap();
    let track = found.tracks.iter().position(|t| t.manipulator == leg).expect("left foot");
    let span = found.tracks[track].spans[1];
    let label = format!("l_leg_ik: drag the span's start (frame {})", span.start);
    let grip = harness.get_by_label(&label).rect().center();
    crate::drag(&mut harness, grip, grip + egui::vec2(12.0, 0.0), 6);
    let edited = harness.state().session().project().performance.contacts().clone();
    let moved = edited.tracks[track].spans[1];
    assert!(
        moved.start > span.start && moved.start <= span.end && (moved.end - span.end).abs() < 1e-12,
        "{moved:?}"
    );
    let mut expected = found.clone();
    expected.tracks[track].spans[1].start = moved.start;
    assert_eq!(edited, expected, "only that span's start");
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(*harness.state().session().project().performance.contacts(), found);
}

#[test]
fn a_learned_button_switches_banks_during_a_pass_one_undo_step_with_it() {
    let mut harness = story();
    harness.state_mut().set_frame(60.0);
    harness.get_by_label("Walk").click();
    harness.run_steps(2);
    harness.get_by_label("Two sticks").click();
    harness.run_steps(3);
    // Learn the south button as a switch to the bank edited (the first, "stand").
    harness.get_by_label("bank switch").click();
    harness.run_steps(3);
    harness.get_by_label("Learn").click();
    harness.run_steps(2);
    harness.state_mut().inject_input("gamepad:south", 1.0).unwrap();
    harness.run_steps(2);
    harness.state_mut().inject_input("gamepad:south", 0.0).unwrap();
    harness.run_steps(2);
    let table = &harness.state().session().project().bindings;
    let stand = bank(&harness, "stand");
    assert!(
        table.bindings.iter().any(|b| b.target == esk_core::bindings::Target::Bank { bank: stand }),
        "{}: {:?}",
        harness.state().status(),
        table.bindings.last()
    );
    let lane_before = lane(&harness);
    harness.get_by_label("Record pass").click();
    harness.run_steps(2);
    for k in 0..30 {
        let studio = harness.state_mut();
        studio.inject_input("gamepad:left_x", 0.5 * (f64::from(k) / 5.0).sin()).unwrap();
        if k == 10 {
            studio.inject_input("gamepad:south", 1.0).unwrap();
        }
        if k == 14 {
            studio.inject_input("gamepad:south", 0.0).unwrap();
        }
        harness.step();
    }
    harness.get_by_label("Stop pass").click();
    harness.run_steps(2);
    let switches = lane(&harness);
    assert_eq!(switches.len(), lane_before.len() + 1, "{}", harness.state().status());
    assert!(switches.iter().any(|s| s.bank == stand && s.frame > 60.0 && s.frame < 90.0));
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(lane(&harness), lane_before, "one Undo: the pass and its switch");
}
