//! The recorder: its state machine, and a scripted drag recorded through a camera while
//! layer 1 plays back.

use esk_core::keys::{ControllerKey, Interpolation, KeyCurve};
use esk_core::performance::Smoothing;
use esk_core::recorder::{RecorderError, TakeSettings};
use esk_core::{
    Camera, CharacterSource, Command, Layer, LayerMode, LayerSource, Project, Recorder, Session,
    SetId, Timeline,
};
use esk_creatures::{GENERATOR_VERSION, iguana_setup};
use glam::{DAffine3, DVec2, DVec3};

fn settings(controller: SetId, speed: f64) -> TakeSettings {
    TakeSettings {
        controller,
        speed,
        start_frame: 0.0,
        loop_range: None,
        punch: None,
        mode: None,
        smoothing: Smoothing::None,
        fps: 30,
        name: "take".into(),
    }
}

#[test]
fn the_state_machine_refuses_events_out_of_turn() {
    let mut r = Recorder::new();
    let world = DVec3::ONE;
    assert!(matches!(r.start(0.0), Err(RecorderError::WrongState("idle"))));
    assert!(matches!(
        r.pointer(0.0, world, |_| DAffine3::IDENTITY),
        Err(RecorderError::WrongState(_))
    ));
    assert!(matches!(r.stop(0.0), Err(RecorderError::WrongState(_))));
    assert!(matches!(r.arm(settings(SetId(0), 2.0)), Err(RecorderError::Speed(_))));
    assert!(matches!(r.arm(settings(SetId(0), 0.1)), Err(RecorderError::Speed(_))));
    let mut bad_fps = settings(SetId(0), 1.0);
    bad_fps.fps = 29;
    assert!(matches!(r.arm(bad_fps), Err(RecorderError::FrameRate(29))));
    r.arm(settings(SetId(0), 0.25)).unwrap();
    r.disarm().unwrap();
    r.arm(settings(SetId(0), 0.25)).unwrap();
    r.start(10.0).unwrap();
    assert!(matches!(r.arm(settings(SetId(0), 1.0)), Err(RecorderError::WrongState("recording"))));
    let s = r.pointer(12.0, world, |_| DAffine3::IDENTITY).unwrap();
    // 2 s of wall time at 0.25× and 30 fps: 15 scene frames.
    assert!((s.frame - 15.0).abs() < 1e-12);
    assert!(matches!(
        r.pointer(11.0, world, |_| DAffine3::IDENTITY),
        Err(RecorderError::OutOfOrder { .. })
    ));
    assert!(matches!(
        r.pointer(f64::NAN, world, |_| DAffine3::IDENTITY),
        Err(RecorderError::NonFinite)
    ));
    assert_eq!(r.take().unwrap().samples.len(), 1, "refused events store nothing");
    let take = r.stop(12.5).unwrap();
    assert_eq!(take.samples.len(), 1);
    assert!(matches!(r.state(), esk_core::recorder::RecorderState::Idle));
}

/// The Crawling controller's layer 1: a keyed stride that moves the spine (and with it the
/// Head controller's frame, the neck).
fn crawl_layer(setup: &esk_core::Setup, crawling: SetId) -> Layer {
    let rest = setup.set(crawling).expect("crawling").controller;
    let keys = (0..=4)
        .map(|i| {
            let phase = i as f64 * std::f64::consts::FRAC_PI_2;
            let offset = DVec3::new(0.05 * phase.cos(), 0.0, 0.05 * phase.sin());
            ControllerKey::new(i as f64 * 9.0, rest + offset)
        })
        .collect();
    let curve = KeyCurve::new(keys, Interpolation::CatmullRom);
    Layer::new("crawl", crawling, LayerSource::Keys(curve), LayerMode::Replace)
}

#[test]
fn a_drag_at_half_speed_while_layer_1_plays_is_one_second_on_the_drag_path() {
    let (character, setup) = iguana_setup();
    let crawling = setup.set_by_controller("Crawling").unwrap();
    let head = setup.set_by_controller("Head").unwrap();
    let source =
        CharacterSource::Builtin { builtin: "iguana".into(), generator_version: GENERATOR_VERSION };
    let project = Project::new(source, setup.clone(), Timeline::default()).unwrap();
    let mut session = Session::new(project, character).unwrap();
    session.execute(Command::LayerAdd(crawl_layer(&setup, crawling))).unwrap();

    let camera = Camera {
        eye: DVec3::new(1.2, 0.8, 1.5),
        target: DVec3::new(0.0, 0.2, 0.0),
        up: DVec3::Y,
        fov_y_deg: 40.0,
        viewport_px: DVec2::new(1280.0, 720.0),
    };
    // The drag: 2 s of wall time, 60 events a second, the pointer sweeping an arc on screen
    // starting where the Head controller is at scene frame 0.
    let grab_world = session.controller_world_at(head, 0.0).unwrap();
    let grab_px = camera.project(grab_world).unwrap();
    let drag_px = |wall: f64| grab_px + DVec2::new(120.0 * wall, -40.0 * (3.0 * wall).sin());
    let drag_world = |wall: f64| camera.unproject_on_view_plane(drag_px(wall), grab_world);

    let (wall0, speed) = (1000.0, 0.5);
    session.arm(settings(head, speed)).unwrap();
    session.start(wall0).unwrap();
    let mut frames_seen = Vec::new();
    for k in 0..=120 {
        let wall = k as f64 / 60.0;
        let sample = session.pointer(wall0 + wall, drag_world(wall)).unwrap();
        frames_seen.push(sample.frame);
    }
    let (_, ids) = session.stop(wall0 + 2.0).unwrap();
    assert_eq!(ids.len(), 1);

    let layer = session.project().performance.layer(ids[0]).unwrap().clone();
    assert_eq!(layer.mode, LayerMode::Replace, "first layer of a top controller is absolute");
    let span = layer.span();
    let fps = 30.0;
    // 2 s at 0.5× is 1 s of scene time: 30 frames ± 1.
    assert!((span.len() - fps).abs() <= 1.0, "take spans {} frames", span.len());

    // Played back, the controller's world position at every frame is the unprojected drag at
    // the wall time that frame was performed, although its frame (the neck) moved meanwhile.
    let mut frame_travel: f64 = 0.0;
    let neck_at_0 = session.world_from_frame_at(head, 0.0).unwrap().translation;
    for frame in 0..=span.end as usize {
        let frame = frame as f64;
        let world = session.controller_world_at(head, frame).unwrap();
        let wall = frame / (fps * speed);
        let expected = drag_world(wall);
        assert!(world.distance(expected) < 1e-9, "frame {frame}: {world} vs {expected}");
        let on_screen = camera.project(world).unwrap();
        assert!(on_screen.distance(drag_px(wall)) < 1e-6);
        let neck = session.world_from_frame_at(head, frame).unwrap().translation;
        frame_travel = frame_travel.max(neck.distance(neck_at_0));
    }
    assert!(frame_travel > 0.01, "layer 1 must move the Head's frame ({frame_travel})");

    // Undo removes the take; redo brings it back exactly.
    let with_take = session.project().clone();
    assert_eq!(session.undo().unwrap().as_deref(), Some("Record take"));
    assert!(session.project().performance.layer(ids[0]).is_err());
    session.redo().unwrap();
    assert_eq!(session.project(), &with_take);
}
