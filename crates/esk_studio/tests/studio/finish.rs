//! Finishing: export and re-import, undo of many mixed edits, autosave and recovery, keys.

use std::path::{Path, PathBuf};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use esk_core::{LayerSource, Session};
use esk_creatures::{Creature, Demo};
use esk_io::{GltfScene, Path3};
use esk_studio::{Mode, Studio, autosave_path, studio_for, studio_for_creature};
use glam::{DAffine3, DQuat, DVec3};

use crate::{FPS_STEP, drag, harness, with_studio};

fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Steps (with real time passing for worker threads) until `done`, at most ~20 s.
fn step_until(harness: &mut Harness<'_, Studio>, done: impl Fn(&Studio) -> bool) {
    for _ in 0..2000 {
        if done(harness.state()) {
            return;
        }
        harness.step();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("timed out: {}", harness.state().status());
}

/// Model-space joint matrices of a glTF clip at `t_s`: rest TRS, animated channels applied,
/// composed down the node tree (parents come first in esk's exports).
fn clip_model(scene: &GltfScene, t_s: f32) -> Vec<DAffine3> {
    let mut locals: Vec<(DVec3, DQuat, DVec3)> =
        scene.nodes.iter().map(|n| (n.rest.translation, n.rest.rotation, n.rest.scale)).collect();
    let mut value = [0.0f32; 4];
    for channel in &scene.clips[0].channels {
        channel.sample_into(t_s, &mut value);
        let v = value.map(f64::from);
        let local = &mut locals[channel.node];
        match channel.path {
            Path3::Translation => local.0 = DVec3::new(v[0], v[1], v[2]),
            Path3::Rotation => local.1 = DQuat::from_xyzw(v[0], v[1], v[2], v[3]).normalize(),
            Path3::Scale => local.2 = DVec3::new(v[0], v[1], v[2]),
            Path3::Weights => {}
        }
    }
    let mut model: Vec<DAffine3> = Vec::with_capacity(locals.len());
    for (i, node) in scene.nodes.iter().enumerate() {
        let (t, r, s) = locals[i];
        let local = DAffine3::from_scale_rotation_translation(s, r, t);
        let parent = node.parent.map_or(DAffine3::IDENTITY, |p| {
            assert!(p < i, "parents first");
            model[p]
        });
        model.push(parent * local);
    }
    model
}

#[test]
fn export_writes_a_glb_whose_joints_match_the_performance() {
    let dir = temp_dir("studio-export");
    let out = dir.join("crawl.glb");
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Export...").click();
    harness.run_steps(2);
    harness.state_mut().set_export_path(&out);
    harness.get_by_label("Live sets (runtime extension)").click();
    harness.run_steps(1);
    harness.get_by_label("Bake and export").click();
    harness.run_steps(1);
    step_until(&mut harness, |s| matches!(s.export_result(), (false, Some(_))));
    let (_, result) = harness.state().export_result();
    let summary = result.expect("finished").as_ref().expect("exported");
    assert!(summary.contains("700 frames"), "{summary}");
    let scene = GltfScene::read(&out).expect("re-import the export");
    assert_eq!(scene.clips.len(), 1);
    // The box wrote the live sets too: they load and name the document's controllers.
    let program = esk_runtime::load_glb(&std::fs::read(&out).expect("read")).expect("live sets");
    let setup = &harness.state().session().project().setup;
    let names: Vec<&str> = (0..program.sets()).map(|s| program.set_name(s)).collect();
    let expected: Vec<&str> = setup.sets().map(|(_, s)| s.name.as_str()).collect();
    assert_eq!(names, expected);
    let character = harness.state().session().character().clone();
    let extent = character.rest_extent();
    let names = character.skeleton.joints().map(|j| character.skeleton.name(j).to_owned());
    let names: Vec<String> = names.collect();
    let fps = f64::from(harness.state().session().project().performance.timeline.fps);
    // The expectation from an independent session on the same document, played through every
    // frame as a bake does.
    let mut session = Session::new(harness.state().session().project().clone(), character.clone())
        .expect("session");
    let mut worst = 0.0f64;
    for frame in 0..700 {
        let expected = session.evaluate_at(frame as f64).model_from_joint.clone();
        if frame % 35 != 0 {
            continue;
        }
        let imported = clip_model(&scene, (frame as f64 / fps) as f32);
        for (j, name) in names.iter().enumerate() {
            let node = scene.nodes.iter().position(|n| &n.name == name).expect("joint node");
            let (a, b) = (imported[node], expected[j]);
            let error =
                (a.matrix3 - b.matrix3).abs().to_cols_array().into_iter().fold(0.0, f64::max)
                    * extent
                    + (a.translation - b.translation).abs().max_element();
            worst = worst.max(error);
        }
    }
    assert!(worst < 1e-5 * extent, "worst joint matrix error {worst} (extent {extent})");
}

#[test]
fn twenty_mixed_edits_undo_to_a_byte_identical_start() {
    let mut harness = harness();
    harness.run_steps(2);
    let start = esk_io::project::to_json(harness.state().session().project());
    let head = harness.state().session().project().setup.set_by_controller("Head").expect("head");
    // Layer edits on Crawling (selected on opening).
    for label in ["Mute gait", "Solo gait", "Mute gait", "Solo gait"] {
        harness.get_by_label(label).click();
        harness.run_steps(1);
    }
    harness.get_by_label("Loop").click();
    harness.run_steps(1);
    harness.get_by_label("Loop").click();
    harness.run_steps(1);
    // A recorded take on Head, then turned into keys.
    harness.get_by_label("Head").click();
    harness.run_steps(1);
    harness.get_by_label("Record").click();
    harness.run_steps(1);
    let at = harness.state().controller_screen(head).expect("head");
    drag(&mut harness, at, at + egui::vec2(40.0, -20.0), 20);
    let take = harness.state().session().project().performance.layers_of(head).last();
    let take = take.expect("a take").1.name.clone();
    harness.get_by_label(&format!("Keys {take}")).click();
    harness.run_steps(1);
    harness.get_by_label(&format!("Delete {take}")).click();
    harness.run_steps(1);
    // Design: markers added, moved, re-posed and deleted on Head.
    harness.get_by_label("Design").click();
    harness.run_steps(2);
    for k in 0..6 {
        let at = harness.state().controller_screen(head).expect("head");
        drag(&mut harness, at, at + egui::vec2(30.0 + 10.0 * k as f32, 25.0), 6);
        harness.get_by_label("Add marker").click();
        harness.run_steps(1);
    }
    let markers = harness.state().session().project().setup.set(head).expect("head").markers.len();
    let marker = harness.state().marker_screen(head, markers - 3).expect("a marker");
    drag(&mut harness, marker, marker + egui::vec2(0.0, -15.0), 5);
    harness.get_by_label("Re-pose 2").click();
    harness.run_steps(1);
    harness.get_by_label("Delete marker 1").click();
    harness.run_steps(1);
    // A key on Crawling's keyed gait, then the Head set deleted.
    harness.get_by_label("Crawling").click();
    harness.state_mut().set_frame(10.0);
    harness.get_by_label("Curves").click();
    harness.run_steps(2);
    harness.get_by_label("Add key").click();
    harness.run_steps(1);
    harness.get_by_label("Head").click();
    harness.run_steps(1);
    harness.get_by_label("Delete set").click();
    harness.run_steps(1);
    let edits = harness.state().session().history().undo_labels().count();
    assert!(
        edits >= 20,
        "{edits} edits: {:?}",
        harness.state().session().history().undo_labels().collect::<Vec<_>>()
    );
    assert_ne!(esk_io::project::to_json(harness.state().session().project()), start);
    for _ in 0..edits {
        harness.get_by_label("Undo").click();
        harness.run_steps(1);
    }
    assert_eq!(esk_io::project::to_json(harness.state().session().project()), start);
}

#[test]
fn autosave_writes_unsaved_edits_and_offers_them_back() {
    let dir = temp_dir("studio-autosave");
    let path = dir.join("crawl.esk.json");
    let (_, project) = Demo::Iguana.build();
    esk_io::project::save(&path, &project).expect("save");
    let mut studio = studio_for(Some(&path)).expect("opens");
    studio.set_autosave_interval(0.5);
    let mut harness = with_studio(studio);
    harness.run_steps(2);
    harness.get_by_label("Mute gait").click();
    harness.run_steps((1.0 / FPS_STEP) as usize);
    let autosave = autosave_path(&path);
    assert!(autosave.exists(), "autosaved: {}", harness.state().status());
    drop(harness);
    // The crash: the project file never saw the edit. Opening offers the autosave back.
    let mut harness = with_studio(studio_for(Some(&path)).expect("reopens"));
    harness.run_steps(2);
    assert!(harness.state().autosave_offered());
    harness.get_by_label("Recover autosave").click();
    harness.run_steps(2);
    let performance = &harness.state().session().project().performance;
    assert!(
        performance.layers().any(|(_, l)| l.name == "gait" && l.muted),
        "the muted gait is back"
    );
    assert!(harness.state().unsaved());
    harness.get_by_label("Save").click();
    harness.run_steps(1);
    assert!(!autosave.exists(), "saved: the autosave is retired");
    let reopened = esk_io::project::open(&path).expect("reopen");
    assert!(reopened.project.performance.layers().any(|(_, l)| l.name == "gait" && l.muted));
}

/// Closing an edited demo keeps it in the recovery folder for the next start (the autosave
/// writes it while editing too); discarding it there removes it.
#[test]
fn closing_an_edited_demo_keeps_a_recovery_copy_the_next_start_offers() {
    let recovery = temp_dir("studio-recovery-close");
    let mut studio = studio_for(None).expect("the demo opens").with_recovery_dir(recovery.clone());
    studio.set_autosave_interval(0.5);
    let mut harness = with_studio(studio);
    harness.run_steps(2);
    assert!(esk_studio::recovery_copies(&recovery).is_empty(), "an untouched demo writes nothing");
    harness.get_by_label("Mute gait").click();
    harness.run_steps((1.0 / FPS_STEP) as usize);
    let copies = esk_studio::recovery_copies(&recovery);
    assert_eq!(copies.len(), 1, "autosaved: {}", harness.state().status());
    let muted = |path: &Path| {
        let opened = esk_io::project::open(path).expect("the copy opens as a project");
        opened.project.performance.layers().any(|(_, l)| l.name == "gait" && l.muted)
    };
    assert!(muted(&copies[0]));
    harness.get_by_label("Mute gait").click();
    harness.run_steps(1);
    eframe::App::on_exit(harness.state_mut());
    drop(harness);
    assert!(!muted(&copies[0]), "closing wrote the last edit");

    let mut harness =
        with_studio(studio_for(None).expect("the demo opens").with_recovery_dir(recovery.clone()));
    harness.run_steps(2);
    let name = copies[0].file_name().and_then(|n| n.to_str()).expect("name").to_owned();
    harness.get_by_label(&format!("Discard {name}")).click();
    harness.run_steps(1);
    assert!(esk_studio::recovery_copies(&recovery).is_empty());
    assert!(harness.state().recovery_offered().is_empty());
}

#[test]
fn keys_added_in_the_curves_panel_make_a_keyed_layer() {
    let mut harness = with_studio(studio_for_creature(Creature::Iguana).expect("iguana"));
    harness.run_steps(2);
    harness.get_by_label("Design").click();
    harness.run_steps(2);
    harness.get_by_label("tail_ik").click();
    harness.run_steps(1);
    harness.get_by_label("Create set").click();
    harness.run_steps(2);
    let set = harness.state().selected().expect("the new set");
    harness.get_by_label("Add marker").click();
    harness.run_steps(1);
    harness.get_by_label("Curves").click();
    harness.run_steps(2);
    let mut placed = Vec::new();
    for (frame, offset) in [(0.0, egui::vec2(0.0, 0.0)), (40.0, egui::vec2(60.0, -30.0))] {
        harness.state_mut().set_frame(frame);
        let at = harness.state().controller_screen(set).expect("controller");
        drag(&mut harness, at, at + offset, 6);
        let session = harness.state().session();
        placed.push(session.buffers().controllers[session.evaluator().slot(set).expect("slot")]);
        harness.get_by_label("Add key").click();
        harness.run_steps(2);
    }
    let performance = &harness.state().session().project().performance;
    let (_, layer) = performance.layers_of(set).next().expect("a keyed layer");
    let LayerSource::Keys(curve) = &layer.source else { panic!("keys") };
    assert_eq!(curve.keys.len(), 2, "{}", harness.state().status());
    assert!((curve.keys[1].frame - 40.0).abs() < 1e-12);
    assert!(curve.keys[1].position.distance(placed[1]) < 1e-12);
    // Back in Perform mode the controller follows the keys.
    harness.get_by_label("Perform").click();
    harness.state_mut().set_frame(40.0);
    harness.run_steps(2);
    let session = harness.state().session();
    let at = session.buffers().controllers[session.evaluator().slot(set).expect("slot")];
    assert!(at.distance(placed[1]) < 1e-9, "at the key: {}", at.distance(placed[1]));
    assert_eq!(harness.state().mode(), Mode::Perform);
    // Dragging key 2's y dot up in the curves panel moves the key (one undoable edit).
    let layer = harness.state().session().project().performance.layers_of(set).next();
    let layer = layer.expect("the keyed layer").0;
    let dot = harness.state().key_screen(layer, 1, 1).expect("key 2 drawn");
    drag(&mut harness, dot, dot + egui::vec2(0.0, -30.0), 6);
    let performance = &harness.state().session().project().performance;
    let LayerSource::Keys(curve) = &performance.layer(layer).expect("layer").source else {
        panic!("keys")
    };
    assert!(curve.keys[1].position.y > placed[1].y + 1e-4, "{}", harness.state().status());
    assert!((curve.keys[1].frame - 40.0).abs() < 1.0 + 1e-9, "kept near its frame");
    let last = harness.state().session().history().undo_labels().last().map(str::to_owned);
    assert_eq!(last.as_deref(), Some("Move key"));
}

#[test]
fn open_switches_documents_and_asks_before_dropping_edits() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Open...").click();
    harness.run_steps(2);
    harness.get_by_label("New fish").click();
    harness.run_steps(2);
    assert_eq!(harness.state().session().character().name, "fish");
    assert!(harness.state().session().project().setup.sets().next().is_none(), "blank");
    // An edit, then a demo: the window asks first.
    harness.get_by_label("Loop").click();
    harness.run_steps(1);
    assert!(harness.state().unsaved(), "the loop range is an edit");
    harness.get_by_label("Open...").click();
    harness.run_steps(2);
    harness.get_by_label("Demo running-man").click();
    harness.run_steps(2);
    assert_eq!(harness.state().session().character().name, "fish", "not dropped unasked");
    harness.get_by_label("Discard edits and open").click();
    harness.run_steps(2);
    assert_eq!(harness.state().session().project().performance.timeline.frames, 25);
}
