//! Depth while performing: the wheel moves a held controller along the view, a notch 5 % of
//! the camera distance at grab time (shift: 1 %), read from raw wheel events.

use egui::{Event, Modifiers, MouseWheelSource, MouseWheelUnit, TouchPhase};
use egui_kittest::kittest::Queryable;
use esk_core::{Frame, LayerSource, Session};

use crate::harness;

fn notch(harness: &egui_kittest::Harness<'_, esk_studio::Studio>, modifiers: Modifiers) {
    harness.event(Event::MouseWheel {
        unit: MouseWheelUnit::Line,
        delta: egui::vec2(0.0, 1.0),
        phase: TouchPhase::Move,
        source: MouseWheelSource::Unknown,
        modifiers,
    });
}

#[test]
fn five_wheel_notches_during_a_take_push_it_25_percent_of_the_camera_distance_deeper() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Follow").click();
    harness.get_by_label("Crawling").click();
    harness.run_steps(1);
    harness.state_mut().set_speed(0.5);
    harness.get_by_label("Record").click();
    harness.run_steps(1);
    let studio = harness.state();
    let setup = &studio.session().project().setup;
    let set = setup.set_by_controller("Crawling").expect("Crawling");
    let skeleton = &studio.session().character().skeleton;
    assert_eq!(setup.frame(skeleton, set).expect("a frame"), Frame::World, "a world controller");
    let camera = studio.camera();
    let (forward, distance) = (camera.forward(), (camera.eye - camera.target).length());
    let layers_before = studio.session().project().performance.layers_of(set).count();
    let at = studio.controller_screen(set).expect("on screen");
    // 2 s of clock at 0.5×, the pointer still; a notch at steps 10, 20, …, 50.
    harness.hover_at(at);
    harness.step();
    harness.drag_at(at);
    harness.step();
    for k in 1..=60 {
        if k % 10 == 0 && k <= 50 {
            notch(&harness, Modifiers::NONE);
        }
        harness.hover_at(at);
        harness.step();
    }
    harness.drop_at(at);
    harness.run_steps(2);
    let studio = harness.state();
    let now = studio.camera();
    assert_eq!((now.eye, now.target), (camera.eye, camera.target), "the camera held still");
    let performance = &studio.session().project().performance;
    assert_eq!(performance.layers_of(set).count(), layers_before + 1, "{}", studio.status());
    let (_, take) = performance.layers_of(set).last().expect("the take");
    let LayerSource::Path(path) = &take.source else { panic!("a recorded path") };
    let span = take.span().len();
    assert!((span - 31.0).abs() <= 1.5, "2 s of clock at 0.5×: {span} frames");
    // A world controller: the path is in world space. Along the view it moved 5 × 5 %.
    let along = |p: glam::DVec3| p.dot(forward);
    let (first, last) = (path.positions[0], *path.positions.last().expect("samples"));
    let moved = along(last) - along(first);
    let wanted = 5.0 * 0.05 * distance;
    assert!((moved - wanted).abs() < 1e-9, "moved {moved} along the view, wanted {wanted}");
    // Replayed, the take plays back what was recorded: over the layers below it (an offset
    // layer from its first frame, as Crawling already plays keys), inside the fades at its ends.
    let project = studio.session().project();
    let character = studio.session().character();
    let mut with = Session::new(project.clone(), character.clone()).expect("compiles");
    let mut without = Session::new(project.clone(), character.clone()).expect("compiles");
    let (id, _) = project.performance.layers_of(set).last().expect("the take");
    without.execute(esk_core::Command::LayerMute { layer: id, muted: true }).expect("mutes");
    let fade = take.fade_frames.ceil() as usize;
    let inside = fade..path.positions.len() - fade;
    assert!(inside.len() >= 20, "{} frames inside the fades", inside.len());
    for k in inside {
        let frame = path.start_frame + k as f64;
        let played = with.controller_world_at(set, frame).expect("evaluates")
            - without.controller_world_at(set, frame).expect("evaluates");
        let recorded = path.positions[k] - path.positions[0];
        assert!(played.distance(recorded) < 1e-9, "frame {frame}: {played} vs {recorded}");
    }
}

#[test]
fn shift_wheel_moves_a_held_pose_handle_one_percent_and_the_wheel_does_not_zoom() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Follow").click();
    harness.run_steps(1);
    let studio = harness.state();
    let set = studio.session().project().setup.set_by_controller("Tail").expect("Tail");
    let camera = studio.camera();
    let (forward, distance) = (camera.forward(), (camera.eye - camera.target).length());
    let at = studio.controller_screen(set).expect("on screen");
    let world_of = |h: &egui_kittest::Harness<'_, esk_studio::Studio>| {
        let studio = h.state();
        let slot = studio.session().evaluator().slot(set).expect("slot");
        let buffers = studio.session().buffers();
        studio
            .session()
            .evaluator()
            .world_from_frame(slot, &buffers.model_from_joint)
            .transform_point3(buffers.controllers[slot])
    };
    harness.hover_at(at);
    harness.step();
    harness.drag_at(at);
    harness.run_steps(2);
    let before = world_of(&harness);
    for _ in 0..3 {
        notch(&harness, Modifiers::SHIFT);
        harness.hover_at(at);
        harness.step();
    }
    harness.step();
    let after = world_of(&harness);
    let moved = (after - before).dot(forward);
    let wanted = 3.0 * 0.01 * distance;
    assert!((moved - wanted).abs() < 1e-9, "moved {moved}, wanted {wanted}");
    let now = harness.state().camera();
    assert_eq!((now.eye, now.target), (camera.eye, camera.target), "the wheel did not zoom");
    harness.drop_at(at);
    harness.run_steps(2);
}
