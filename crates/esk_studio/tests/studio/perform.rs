//! Perform mode: playback, live drags, recording layers, journaling and saving.

use egui_kittest::Harness;
use egui_kittest::kittest::{By, Queryable};
use esk_core::LayerSource;
use esk_studio::{Studio, studio_for};

use crate::{FPS_STEP, harness};

#[test]
fn opens_on_the_crawling_iguana_with_its_controllers() {
    let mut harness = harness();
    harness.run_steps(2);
    for controller in ["Crawling", "Head", "Mouth", "Tail", "Spine"] {
        harness.get_by_label(controller);
    }
    harness.get_by_label("Play");
    assert_eq!(harness.state().session().project().performance.layers().count(), 5);
}

#[test]
fn play_advances_the_playhead_by_the_clock() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Play").click();
    harness.run_steps(31);
    // 30 steps of 1/30 s at 1× and 30 fps: 30 frames (the click's own step adds up to one).
    let frame = harness.state().frame();
    assert!((29.0..=32.0).contains(&frame), "frame {frame}");
    harness.get_by_label("Pause").click();
    harness.run_steps(2);
    let paused = harness.state().frame();
    harness.run_steps(10);
    assert!((harness.state().frame() - paused).abs() < 1e-9, "paused");
}

#[test]
fn recording_a_drag_at_half_speed_while_layer_1_plays_makes_a_one_second_take() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Head").click();
    harness.run_steps(1);
    harness.state_mut().set_speed(0.5);
    harness.get_by_label("Record").click();
    harness.run_steps(1);
    let head = harness.state().session().project().setup.set_by_controller("Head").expect("head");
    let start = harness.state_mut().controller_screen(head).expect("on screen");
    let layers_before = harness.state().session().project().performance.layers_of(head).count();
    // 2 s of simulated clock, the pointer sweeping right and up.
    harness.hover_at(start);
    harness.step();
    harness.drag_at(start);
    harness.step();
    for k in 1..=60 {
        let t = k as f32 * FPS_STEP;
        harness.hover_at(start + egui::vec2(60.0 * t, -25.0 * t));
        harness.step();
    }
    harness.drop_at(start + egui::vec2(120.0, -50.0));
    harness.run_steps(2);
    let performance = &harness.state().session().project().performance;
    let takes: Vec<_> = performance.layers_of(head).collect();
    assert_eq!(takes.len(), layers_before + 1, "a new layer on Head");
    let (_, take) = takes.last().expect("the take");
    let LayerSource::Path(path) = &take.source else { panic!("a recorded path") };
    let span = take.span().len();
    // 2 s at 0.5× is 1 s of scene time: 30 frames ± 1.
    assert!(
        (span - 30.0).abs() <= 1.0,
        "take spans {span} frames ({} samples)",
        path.positions.len()
    );
    // After stop, playback shows both layers: the crawl still plays under the new take.
    harness.get_by_label(&format!("Mute {}", take.name));
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    assert_eq!(
        harness.state().session().project().performance.layers_of(head).count(),
        layers_before
    );
}

#[test]
fn dragging_without_recording_poses_live_and_leaves_the_document_alone() {
    let mut harness = harness();
    harness.run_steps(2);
    let tail = harness.state().session().project().setup.set_by_controller("Tail").expect("tail");
    let before = harness.state().session().project().clone();
    let start = harness.state_mut().controller_screen(tail).expect("on screen");
    let pose = |h: &Harness<'_, Studio>| -> Vec<glam::DVec3> {
        h.state().session().buffers().model_from_joint.iter().map(|m| m.translation).collect()
    };
    let rest = pose(&harness);
    harness.hover_at(start);
    harness.step();
    harness.drag_at(start);
    harness.step();
    for k in 1..=10 {
        harness.hover_at(start + egui::vec2(8.0 * k as f32, 0.0));
        harness.step();
    }
    let moved = pose(&harness).iter().zip(&rest).map(|(a, b)| a.distance(*b)).fold(0.0, f64::max);
    assert!(moved > 0.01, "the live drag moves the tail: {moved}");
    // Dragged 80 px away, the tail controller has left its markers: the studio says so.
    assert!(harness.state().outside().contains(&tail));
    harness.get_by_label("Tail is outside its markers");
    harness.drop_at(start + egui::vec2(80.0, 0.0));
    harness.run_steps(2);
    assert_eq!(harness.state().session().project(), &before, "no edit without recording");
    assert!(!harness.state().outside().contains(&tail), "released, it is back on its take");
}

/// The iguana demo saved to `<tmp>/<folder>/crawl.esk.json` and opened in the studio;
/// `after_open` runs on the path once the studio has read the project.
fn saved_demo(
    folder: &str,
    after_open: impl FnOnce(&std::path::Path),
) -> (std::path::PathBuf, Harness<'static, Studio>) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(folder);
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("crawl.esk.json");
    let (_, project) = esk_creatures::Demo::Iguana.build();
    esk_io::project::save(&path, &project).expect("save the demo");
    let studio = studio_for(Some(&path)).expect("opens");
    after_open(&path);
    let mut harness = Harness::builder()
        .with_size([1280.0, 800.0])
        .with_step_dt(FPS_STEP)
        .build_eframe(|_cc| studio);
    harness.run_steps(2);
    (path, harness)
}

/// Selects Mouth, arms Record and grabs its controller; returns where it was grabbed.
fn arm_and_grab_mouth(harness: &mut Harness<'_, Studio>) -> egui::Pos2 {
    harness.get_by_label("Mouth").click();
    harness.get_by_label("Record").click();
    harness.run_steps(1);
    let mouth =
        harness.state().session().project().setup.set_by_controller("Mouth").expect("mouth");
    let start = harness.state_mut().controller_screen(mouth).expect("on screen");
    harness.hover_at(start);
    harness.step();
    harness.drag_at(start);
    harness.step();
    start
}

#[test]
fn a_take_recorded_on_a_project_is_journaled_then_saved() {
    let (path, mut harness) = saved_demo("studio-journal", |_| {});
    let start = arm_and_grab_mouth(&mut harness);
    for k in 1..=45 {
        harness.hover_at(start + egui::vec2(0.0, 1.5 * k as f32));
        harness.step();
        if k == 40 {
            // Mid-take, more than a second in: at least the first second is on disk.
            let journal = esk_io::project::read_journal(&esk_io::project::journal_path(&path))
                .expect("readable")
                .expect("a journal while recording");
            let samples = journal.takes.last().map_or(0, |t| t.samples.len());
            assert!(samples >= 30, "{samples} samples journaled after 40 frames");
        }
    }
    harness.drop_at(start + egui::vec2(0.0, 70.0));
    harness.run_steps(2);
    assert!(harness.state().unsaved());
    harness.get_by_label("Save").click();
    harness.run_steps(1);
    assert!(!harness.state().unsaved());
    assert!(!esk_io::project::journal_path(&path).exists(), "saved: the journal is retired");
    let reopened = esk_io::project::open(&path).expect("reopen");
    assert_eq!(reopened.project.performance.layers().count(), 6, "the demo's five and the take");
}

#[test]
fn ghosts_show_the_poses_behind_the_playhead() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Ghosts").click();
    harness.get_by_label("Play").click();
    harness.run_steps(40);
    let studio = harness.state();
    let now: Vec<glam::DVec3> =
        studio.session().buffers().model_from_joint.iter().map(|m| m.translation).collect();
    let ghosts: Vec<Vec<glam::DVec3>> =
        studio.ghost_poses().map(|g| g.iter().map(|m| m.translation).collect()).collect();
    assert_eq!(ghosts.len(), 3);
    for ghost in &ghosts {
        let apart = ghost.iter().zip(&now).map(|(a, b)| a.distance(*b)).fold(0.0, f64::max);
        assert!(apart > 1e-3, "a ghost 4+ frames back differs from now: {apart}");
    }
}

/// Re-recording a layer replaces it in one undoable step.
#[test]
fn re_recording_a_layer_replaces_it_and_undoes_in_one_step() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Crawling").click();
    harness.run_steps(1);
    let crawling =
        harness.state().session().project().setup.set_by_controller("Crawling").expect("set");
    let start_json = esk_io::project::to_json(harness.state().session().project());
    let (old, old_layer) =
        harness.state().session().project().performance.layers_of(crawling).next().expect("gait");
    let name = old_layer.name.clone();
    harness.get_by_label(&format!("Re-record {name}")).click();
    harness.run_steps(1);
    let start = harness.state_mut().controller_screen(crawling).expect("on screen");
    harness.hover_at(start);
    harness.step();
    harness.drag_at(start);
    harness.step();
    for k in 1..=20 {
        harness.hover_at(start + egui::vec2(2.0 * k as f32, 0.0));
        harness.step();
    }
    harness.drop_at(start + egui::vec2(40.0, 0.0));
    harness.run_steps(2);
    let performance = &harness.state().session().project().performance;
    assert!(performance.layer(old).is_err(), "the old layer is gone");
    assert_eq!(performance.layers_of(crawling).count(), 1, "one new take in its place");
    assert_eq!(
        harness.state().session().history().undo_labels().last(),
        Some(format!("Re-record {name}").as_str())
    );
    harness.get_by_label("Undo").click();
    harness.run_steps(2);
    let back = esk_io::project::to_json(harness.state().session().project());
    assert!(back == start_json, "one undo restores the document exactly");
}

#[test]
fn record_is_refused_with_the_reason_when_the_journal_cannot_be_written() {
    // CI runs as root, so a read-only folder would not stop the write: the journal's path is a
    // directory instead (made once the project is open, which reads any journal there).
    let (_, mut harness) = saved_demo("studio-no-journal", |path| {
        std::fs::create_dir_all(esk_io::project::journal_path(path)).expect("journal dir");
    });
    let layers = harness.state().session().project().performance.layers().count();
    let start = arm_and_grab_mouth(&mut harness);
    for k in 1..=10 {
        harness.hover_at(start + egui::vec2(0.0, 2.0 * k as f32));
        harness.step();
    }
    harness.drop_at(start + egui::vec2(0.0, 20.0));
    harness.run_steps(2);
    let status = harness.state().status().to_owned();
    assert!(status.starts_with("Cannot record: the take journal cannot be written"), "{status}");
    assert!(status.contains("crawl.esk.json.journal") && status.ends_with("nothing was recorded"));
    assert_eq!(harness.state().session().project().performance.layers().count(), layers);
}

/// A document without a file (the demo) journals its takes beside a recovery copy: a crash
/// mid-take loses nothing, the next start offers the copy back, and Save as retires it.
#[test]
fn a_take_on_the_unsaved_demo_survives_a_crash_and_save_as_retires_the_copy() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("studio-recovery-take");
    std::fs::remove_dir_all(&dir).ok();
    let recovery = dir.join("recovery");
    let studio = studio_for(None).expect("the demo opens").with_recovery_dir(recovery.clone());
    assert!(studio.recovery_offered().is_empty(), "nothing left from earlier runs");
    let mut harness = crate::with_studio(studio);
    harness.run_steps(2);
    let start = arm_and_grab_mouth(&mut harness);
    for k in 1..=40 {
        harness.hover_at(start + egui::vec2(0.0, 1.5 * k as f32));
        harness.step();
    }
    let copies = esk_studio::recovery_copies(&recovery);
    assert_eq!(copies.len(), 1, "one recovery copy: {copies:?}");
    let journal = esk_io::project::read_journal(&esk_io::project::journal_path(&copies[0]))
        .expect("readable")
        .expect("a journal beside the copy while recording");
    let journaled = journal.takes.last().map_or(0, |t| t.samples.len());
    assert!(journaled >= 30, "{journaled} samples journaled after 40 frames");
    // The crash: mid-take, no save, no exit handler.
    drop(harness);

    let studio = studio_for(None).expect("the demo opens").with_recovery_dir(recovery.clone());
    let offered: Vec<&std::path::Path> = copies.iter().map(std::path::PathBuf::as_path).collect();
    assert_eq!(studio.recovery_offered(), offered);
    let mut harness = crate::with_studio(studio);
    harness.run_steps(2);
    let name = copies[0].file_name().and_then(|n| n.to_str()).expect("name").to_owned();
    harness.get_by_label(&format!("Open {name}")).click();
    harness.run_steps(2);
    let performance = &harness.state().session().project().performance;
    assert_eq!(performance.layers().count(), 6, "the demo's five and the recovered take");
    let status = harness.state().status().to_owned();
    assert!(status.contains("not saved to a file yet"), "{status}");
    assert!(harness.state().unsaved() && harness.state().recovery_offered().is_empty());

    let path = dir.join("mine.esk.json");
    harness.get_by_label("Save").click();
    harness.run_steps(2);
    let field = || By::new().role(egui::accesskit::Role::TextInput).value("iguana.esk.json");
    harness.get(field()).focus();
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness.get(field()).type_text(&path.display().to_string());
    harness.run_steps(1);
    harness.get_by_label("Save to file").click();
    harness.run_steps(2);
    assert_eq!(harness.state().status(), format!("Saved {}", path.display()));
    assert!(!harness.state().unsaved());
    assert!(esk_studio::recovery_copies(&recovery).is_empty(), "the copy is retired");
    assert!(!esk_io::project::journal_path(&copies[0]).exists(), "and its journal");
    let reopened = esk_io::project::open(&path).expect("the saved file opens");
    assert_eq!(reopened.project.performance.layers().count(), 6);
    assert!(reopened.recovered.is_empty());
}
