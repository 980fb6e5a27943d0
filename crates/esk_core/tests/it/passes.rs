//! Passes of bindings: timed device events drive several controllers at once through the same
//! recorder as the mouse. Every expected path is the binding maths written out here by hand.

use esk_core::bindings::{
    Axis, Binding, BindingTable, ControllerRelease, Drive, DriveError, InputEvent, Mode, OnRelease,
    RestPoint, Shape, Source, Target, pass_schedule,
};
use esk_core::keys::{ControllerKey, Interpolation, KeyCurve};
use esk_core::performance::FrameRange;
use esk_core::{
    Camera, CharacterSource, Command, Layer, LayerId, LayerMode, LayerSource, Pass, PassSettings,
    Project, Session, SetId, Timeline,
};
use esk_creatures::{GENERATOR_VERSION, iguana_setup};
use glam::{DVec2, DVec3};

const FPS: f64 = 30.0;

fn iguana() -> Session {
    let (character, setup) = iguana_setup();
    let source =
        CharacterSource::Builtin { builtin: "iguana".into(), generator_version: GENERATOR_VERSION };
    let project =
        Project::new(source, setup, Timeline::default()).expect("the iguana demo performs");
    Session::new(project, character).expect("the iguana demo performs")
}

/// The character's size as the bindings read it, by hand: the diagonal of the box around
/// its rest joints.
fn size(session: &Session) -> f64 {
    let points = session.character().rest_model.iter().map(|m| m.translation);
    let lo = points.clone().fold(DVec3::splat(f64::INFINITY), DVec3::min);
    let hi = points.fold(DVec3::splat(f64::NEG_INFINITY), DVec3::max);
    (hi - lo).length()
}

fn set(session: &Session, name: &str) -> SetId {
    session.project().setup.set_by_controller(name).expect(name)
}

fn source(text: &str) -> Source {
    text.parse().expect("a source")
}

fn row(from: &str, target: Target, mode: Mode, shape: Shape) -> Binding {
    Binding { source: source(from), target, mode, shape }
}

/// Performs one pass as `esk record --events` does; returns the drive, what the pass recorded
/// and the new layers.
fn perform(
    session: &mut Session,
    table: &BindingTable,
    camera: Option<&Camera>,
    events: &[InputEvent],
    end_s: f64,
    settings: &PassSettings,
) -> (Drive, Pass, Vec<LayerId>) {
    let started = session.start_bindings_pass(table, settings, camera, 0.0);
    let mut drive = started.expect("the iguana demo performs").drive;
    for (t, event) in pass_schedule(events, end_s, FPS * settings.speed) {
        for event in &events[event] {
            drive.event(event).expect("the iguana demo performs");
        }
        session.drive(t, &drive).expect("the iguana demo performs");
    }
    let (pass, layers) = session.stop_pass(end_s).expect("the iguana demo performs");
    (drive, pass, layers)
}

fn path_of(session: &Session, layer: LayerId) -> (f64, Vec<DVec3>) {
    match &session.project().performance.layer(layer).expect("the iguana demo performs").source {
        LayerSource::Path(path) => (path.start_frame, path.positions.clone()),
        LayerSource::Keys(_) => panic!("a take"),
    }
}

/// The value a source last took at or before `t` (0 before its first event).
fn held(events: &[InputEvent], from: &str, t: f64) -> f64 {
    let from = source(from);
    events.iter().rev().find(|e| e.source == from && e.t <= t).map_or(0.0, |e| e.value)
}

#[test]
fn a_two_stick_pass_at_half_speed_follows_the_binding_maths() {
    let mut session = iguana();
    let (crawling, head) = (set(&session, "Crawling"), set(&session, "Head"));
    let size = size(&session);
    let stick = Shape { dead_zone: 0.1, exponent: 2.0, scale: 0.2, invert: false };
    let rate = Shape { dead_zone: 0.1, exponent: 1.0, scale: 0.5, invert: true };
    let table = BindingTable {
        bindings: vec![
            row(
                "gamepad:left_x",
                Target::Axis { controller: crawling, axis: Axis::X },
                Mode::Absolute,
                stick,
            ),
            row(
                "gamepad:right_y",
                Target::Axis { controller: head, axis: Axis::Y },
                Mode::Rate,
                rate,
            ),
        ],
        release: vec![ControllerRelease {
            controller: head,
            on_release: OnRelease::Return { to: RestPoint::PassStart, duration_s: 0.5 },
        }],
    };
    // The left stick sweeps at 60 events a second; the right stick is pushed, pulled, let go.
    let mut events = Vec::new();
    for k in 0..=150 {
        let t = k as f64 / 60.0;
        let value = 0.9 * (2.5 * t).sin();
        events.push(InputEvent { t, source: source("gamepad:left_x"), value });
    }
    for (t, value) in [(0.1, 0.6), (1.2, -0.4), (2.0, 0.05)] {
        events.push(InputEvent { t, source: source("gamepad:right_y"), value });
    }
    events.sort_by(|a, b| a.t.total_cmp(&b.t));
    let end_s = 3.0;
    let (_, _, layers) =
        perform(&mut session, &table, None, &events, end_s, &PassSettings::at(0.0, 0.5));
    assert_eq!(layers.len(), 2, "one layer per bound controller");
    let rest = |s: SetId| session.project().setup.set(s).unwrap().controller;

    // Crawling: grab + x · size · sign(v) · ((|v| − 0.1) / 0.9)² · 0.2.
    // The layer starts where the stick first left its dead zone (t = 0.05 s, frame 0.75):
    // 3 s at 0.5× ends at frame 45.
    let (start, crawl) = path_of(&session, layers[0]);
    assert_eq!((start, crawl.len()), (1.0, 45));
    for (i, local) in crawl.iter().enumerate() {
        let f = start + i as f64;
        let v: f64 = held(&events, "gamepad:left_x", f / (FPS * 0.5));
        let shaped =
            if v.abs() <= 0.1 { 0.0 } else { ((v.abs() - 0.1) / 0.9).powi(2) * 0.2 * v.signum() };
        let expected = rest(crawling) + DVec3::X * size * shaped;
        assert!(local.distance(expected) < 1e-9, "frame {f}: {local} vs {expected}");
    }

    // Head: inverted rate, −(|v| − 0.1)/0.9 · 0.5 · sign(v) sizes a second, each value held from
    // its event; let go at 2 s, back to the grab point along the spring in 0.5 s.
    // Pushed at 0.1 s (frame 1.5): from frame 2.
    let (start, nod) = path_of(&session, layers[1]);
    assert_eq!((start, nod.len()), (2.0, 44));
    let speed = |v: f64| -((v.abs() - 0.1) / 0.9) * 0.5 * v.signum();
    let integral = |t: f64| {
        let (a, b) = (speed(0.6), speed(-0.4));
        a * (t.min(1.2) - 0.1).max(0.0) + b * (t.min(2.0) - 1.2).max(0.0)
    };
    let from = integral(2.0);
    let omega = crate::inertialize::spring_omega_t(1e-3) / 0.5;
    for (i, local) in nod.iter().enumerate() {
        let f = start + i as f64;
        let t = f / (FPS * 0.5);
        let offset = if t < 2.0 {
            integral(t)
        } else {
            let tau = t - 2.0;
            from * (1.0 + omega * tau) * (-omega * tau).exp()
        };
        let expected = rest(head) + DVec3::Y * size * offset;
        assert!(local.distance(expected) < 1e-9, "frame {f}: {local} vs {expected}");
    }
    assert!(from.abs() * size > 0.01, "the head moved ({} m)", from * size);
}

#[test]
fn a_returning_controller_never_overshoots_and_arrives_by_its_duration() {
    let mut session = iguana();
    let tail = set(&session, "Tail");
    let size = size(&session);
    let duration_s = 0.4;
    let table = BindingTable {
        bindings: vec![
            row(
                "gamepad:left_x",
                Target::Axis { controller: tail, axis: Axis::X },
                Mode::Absolute,
                Shape { scale: 0.3, ..Shape::default() },
            ),
            row(
                "gamepad:left_y",
                Target::Axis { controller: tail, axis: Axis::Y },
                Mode::Rate,
                Shape { scale: 0.4, ..Shape::default() },
            ),
        ],
        release: vec![ControllerRelease {
            controller: tail,
            on_release: OnRelease::Return { to: RestPoint::Marker(1), duration_s },
        }],
    };
    let grab = session.grab(tail, 0.0).unwrap();
    let mut drive = Drive::new(&table, &session.project().setup, &[grab], None, size).unwrap();
    let at = |x: f64| InputEvent { t: x, source: source("gamepad:left_x"), value: 0.7 };
    drive.event(&at(0.2)).unwrap();
    drive.event(&InputEvent { t: 0.2, source: source("gamepad:left_y"), value: -0.5 }).unwrap();
    let local = |d: &Drive, t: f64| d.local(tail, t, &grab.world_from_frame).unwrap();
    let held = local(&drive, 1.0);
    let expected = grab.local + DVec3::new(0.7 * 0.3, -0.5 * 0.4 * 0.8, 0.0) * size;
    assert!(held.distance(expected) < 1e-12, "{held} vs {expected}");
    // Both sticks back to the centre at 1 s: a release.
    drive.event(&InputEvent { t: 1.0, source: source("gamepad:left_x"), value: 0.0 }).unwrap();
    drive.event(&InputEvent { t: 1.0, source: source("gamepad:left_y"), value: 0.0 }).unwrap();
    let rest = session.project().setup.set(tail).unwrap().markers[1].position;
    let mut previous = held.distance(rest);
    assert!(previous > 0.05 * size, "a real distance to go back ({previous})");
    for k in 0..=800 {
        let t = 1.0 + 2.0 * duration_s * k as f64 / 800.0;
        let p = local(&drive, t);
        let d = p.distance(rest);
        assert!(d <= previous + 1e-15, "step {k}: the distance grew, {d} > {previous}");
        assert!((p - rest).dot(held - rest) >= 0.0, "step {k}: past the rest point");
        previous = d;
    }
    let arrived = local(&drive, 1.0 + duration_s).distance(rest);
    assert!(arrived <= 1e-3 * size, "{arrived} after the duration, size {size}");
}

#[test]
fn a_trigger_on_the_view_ray_moves_the_controller_in_depth_only() {
    let mut session = iguana();
    let (crawling, head) = (set(&session, "Crawling"), set(&session, "Head"));
    // Layer 1 moves the Head's frame (the neck) meanwhile: the trigger must not follow it.
    let rest = session.project().setup.set(crawling).unwrap().controller;
    let keys = (0..=4)
        .map(|i| ControllerKey::new(i as f64 * 10.0, rest + DVec3::new(0.04 * i as f64, 0.0, 0.0)))
        .collect();
    let crawl = LayerSource::Keys(KeyCurve::new(keys, Interpolation::CatmullRom));
    session
        .execute(Command::LayerAdd(Layer::new("crawl", crawling, crawl, LayerMode::Replace)))
        .unwrap();
    let camera = Camera {
        eye: DVec3::new(1.2, 0.8, 1.5),
        target: DVec3::new(0.0, 0.2, 0.0),
        up: DVec3::Y,
        fov_y_deg: 40.0,
        viewport_px: DVec2::new(1280.0, 720.0),
    };
    let table = BindingTable {
        bindings: vec![row(
            "gamepad:right_trigger",
            Target::ViewRay { controller: head },
            Mode::Absolute,
            Shape { scale: -0.3, ..Shape::default() },
        )],
        release: Vec::new(),
    };
    let grab_world = session.controller_world_at(head, 0.0).unwrap();
    let events: Vec<InputEvent> = (0..=60)
        .map(|k| InputEvent {
            t: k as f64 / 60.0,
            source: source("gamepad:right_trigger"),
            value: k as f64 / 60.0,
        })
        .collect();
    let (_, _, layers) =
        perform(&mut session, &table, Some(&camera), &events, 1.0, &PassSettings::at(0.0, 1.0));
    assert_eq!(layers.len(), 1);
    let forward = camera.forward();
    let mut depth: f64 = 0.0;
    for frame in 0..=30 {
        let moved = session.controller_world_at(head, frame as f64).unwrap() - grab_world;
        let across = moved - forward * moved.dot(forward);
        assert!(across.length() < 1e-9, "frame {frame}: {across} off the view ray");
        depth = depth.max(-moved.dot(forward));
    }
    assert!(depth > 0.1 * size(&session), "pulled toward the camera by {depth}");
}

#[test]
fn held_keys_are_rate_axes_and_hold_keeps_the_place_let_go() {
    let mut session = iguana();
    let mouth = set(&session, "Mouth");
    let size = size(&session);
    let key = |k: &str, axis, scale| {
        row(
            k,
            Target::Axis { controller: mouth, axis },
            Mode::Rate,
            Shape { scale, ..Shape::default() },
        )
    };
    let table = BindingTable {
        bindings: vec![
            key("key:d", Axis::X, 0.1),
            key("key:a", Axis::X, -0.1),
            key("key:w", Axis::Z, 0.1),
        ],
        release: Vec::new(),
    };
    let press = |t: f64, k: &str, value: f64| InputEvent { t, source: source(k), value };
    // d held 0.5 s, then w held 1 s with a overlapping its last 0.25 s, then nothing.
    let events = [
        press(0.0, "key:d", 1.0),
        press(0.5, "key:d", 0.0),
        press(1.0, "key:w", 1.0),
        press(1.75, "key:a", 1.0),
        press(2.0, "key:w", 0.0),
        press(2.0, "key:a", 0.0),
    ];
    let (_, _, layers) =
        perform(&mut session, &table, None, &events, 3.0, &PassSettings::at(0.0, 1.0));
    let (_, path) = path_of(&session, layers[0]);
    let rest = session.project().setup.set(mouth).unwrap().controller;
    let at = |t: f64| path[(t * FPS).round() as usize];
    let expect = |t: f64, x: f64, z: f64| {
        let e = rest + DVec3::new(x, 0.0, z) * size;
        assert!(at(t).distance(e) < 1e-9, "{t} s: {} vs {e}", at(t));
    };
    expect(0.5, 0.05, 0.0);
    expect(0.8, 0.05, 0.0);
    expect(1.5, 0.05, 0.05);
    expect(2.0, 0.05 - 0.025, 0.1);
    expect(3.0, 0.05 - 0.025, 0.1);
}

#[test]
fn loop_and_punch_apply_to_the_whole_pass() {
    let table_for = |s: &Session| BindingTable {
        bindings: vec![
            row(
                "gamepad:left_x",
                Target::Axis { controller: set(s, "Crawling"), axis: Axis::X },
                Mode::Absolute,
                Shape { scale: 0.1, ..Shape::default() },
            ),
            row(
                "gamepad:right_x",
                Target::Axis { controller: set(s, "Tail"), axis: Axis::X },
                Mode::Absolute,
                Shape { scale: 0.1, ..Shape::default() },
            ),
        ],
        release: Vec::new(),
    };
    // 90 events a stick over 3 s; the pass ends just before frame 90 would start a seventh
    // cycle of one frame.
    let events: Vec<InputEvent> = (0..90)
        .flat_map(|k| {
            let t = k as f64 / 30.0;
            ["gamepad:left_x", "gamepad:right_x"].map(|s| InputEvent {
                t,
                source: source(s),
                value: 0.5 + 0.4 * (3.0 * t).sin(),
            })
        })
        .collect();

    // Loop [10, 25) for 3 s at 1×: 90 frames, six cycles of 15 for each controller.
    let mut session = iguana();
    let table = table_for(&session);
    let looped = PassSettings {
        loop_range: Some(FrameRange::new(10.0, 25.0)),
        ..PassSettings::at(10.0, 1.0)
    };
    let (_, _, layers) = perform(&mut session, &table, None, &events, 2.99, &looped);
    assert_eq!(layers.len(), 12, "six cycles × two controllers");
    let performance = &session.project().performance;
    for controller in [set(&session, "Crawling"), set(&session, "Tail")] {
        let cycles: Vec<_> = performance.layers_of(controller).collect();
        assert_eq!(cycles.len(), 6);
        for (_, layer) in cycles {
            assert_eq!(layer.range, Some(FrameRange::new(10.0, 25.0)));
        }
    }
    session.undo().unwrap();
    assert_eq!(session.project().performance.layers().count(), 0, "one undo step");

    // Punch [20, 40): both layers keep that range only.
    let punched =
        PassSettings { punch: Some(FrameRange::new(20.0, 40.0)), ..PassSettings::at(0.0, 1.0) };
    let (_, _, layers) = perform(&mut session, &table, None, &events, 2.99, &punched);
    assert_eq!(layers.len(), 2);
    for id in layers {
        let layer = session.project().performance.layer(id).unwrap();
        assert_eq!(layer.range, Some(FrameRange::new(20.0, 40.0)));
        let (start, path) = path_of(&session, id);
        assert_eq!((start, path.len()), (20.0, 20));
    }
}

#[test]
fn one_undo_takes_the_whole_pass_back_and_an_untouched_controller_gets_no_layer() {
    let mut session = iguana();
    let before = session.project().clone();
    let (head, tail, mouth) =
        (set(&session, "Head"), set(&session, "Tail"), set(&session, "Mouth"));
    let bind = |from: &str, controller| {
        row(from, Target::Axis { controller, axis: Axis::Y }, Mode::Absolute, Shape::default())
    };
    let table = BindingTable {
        bindings: vec![
            bind("gamepad:left_y", head),
            bind("gamepad:right_y", tail),
            bind("gamepad:south", mouth),
        ],
        release: Vec::new(),
    };
    let events: Vec<InputEvent> = (0..=30)
        .flat_map(|k| {
            let t = k as f64 / 30.0;
            [("gamepad:left_y", 0.3), ("gamepad:right_y", -0.2)].map(|(s, v)| InputEvent {
                t,
                source: source(s),
                value: v * (t * 4.0).sin(),
            })
        })
        .collect();
    let (drive, _, layers) =
        perform(&mut session, &table, None, &events, 1.0, &PassSettings::at(0.0, 1.0));
    assert!(drive.moved(head) && drive.moved(tail) && !drive.moved(mouth));
    assert_eq!(layers.len(), 2, "the button never pressed records nothing");
    assert_eq!(session.history().undo_labels().count(), 1, "one undo step");
    session.undo().unwrap();
    assert_eq!(session.project(), &before);
}

#[test]
fn a_drive_refuses_what_it_cannot_perform() {
    let mut session = iguana();
    let nothing = BindingTable::default();
    let started = session.start_bindings_pass(&nothing, &PassSettings::at(0.0, 1.0), None, 0.0);
    assert!(matches!(started, Err(esk_core::SessionError::NothingBound)));
    assert!(session.recorder().take().is_none(), "nothing armed");
    let head = set(&session, "Head");
    let table = BindingTable {
        bindings: vec![row(
            "gamepad:left_x",
            Target::ViewRay { controller: head },
            Mode::Absolute,
            Shape::default(),
        )],
        release: Vec::new(),
    };
    let setup = &session.project().setup;
    assert_eq!(Drive::new(&table, setup, &[], None, 1.0).unwrap_err(), DriveError::NoCamera(0));
    let axis = BindingTable {
        bindings: vec![row(
            "gamepad:left_x",
            Target::Axis { controller: head, axis: Axis::X },
            Mode::Absolute,
            Shape::default(),
        )],
        release: vec![ControllerRelease {
            controller: head,
            on_release: OnRelease::Return { to: RestPoint::Marker(99), duration_s: 1.0 },
        }],
    };
    let grab = session.grab(head, 0.0).unwrap();
    let setup = &session.project().setup;
    assert!(matches!(
        Drive::new(&axis, setup, &[], None, 1.0),
        Err(DriveError::NotGrabbed { binding: 0, .. })
    ));
    assert!(matches!(
        Drive::new(&axis, setup, &[grab], None, 1.0),
        Err(DriveError::NoMarker { marker: 99, .. })
    ));
    let mut drive =
        Drive::new(&BindingTable { release: Vec::new(), ..axis }, setup, &[grab], None, 1.0)
            .unwrap();
    let event = |t: f64, value: f64| InputEvent { t, source: source("gamepad:left_x"), value };
    drive.event(&event(1.0, 0.5)).unwrap();
    assert!(matches!(drive.event(&event(0.5, 0.5)), Err(DriveError::TimeBackwards { .. })));
    assert_eq!(drive.event(&event(2.0, f64::NAN)), Err(DriveError::NonFinite));
    let p = drive.local(head, 2.0, &grab.world_from_frame).unwrap();
    assert!(p.distance(grab.local + DVec3::X * 0.5) < 1e-12, "refused events change nothing");
}

#[test]
fn a_trigger_on_a_layers_weight_records_a_keyed_fade_in_one_undo_step() {
    let mut session = iguana();
    let crawling = set(&session, "Crawling");
    let rest = session.project().setup.set(crawling).expect("crawling").controller;
    let keys = (0..=4)
        .map(|i| ControllerKey::new(i as f64 * 10.0, rest + DVec3::new(0.05 * i as f64, 0.0, 0.0)))
        .collect();
    let crawl = LayerSource::Keys(KeyCurve::new(keys, Interpolation::CatmullRom));
    let layer = Layer::new("crawl", crawling, crawl, LayerMode::Replace);
    session.execute(Command::LayerAdd(layer)).expect("a layer");
    let crawl = session.project().performance.layers().next().expect("the layer").0;
    let before = session.project().clone();
    // Scale −1: the trigger pulled all the way fades the layer out.
    let fade = Shape { scale: -1.0, ..Shape::default() };
    let table = BindingTable {
        bindings: vec![row(
            "gamepad:left_trigger",
            Target::LayerWeight { layer: crawl },
            Mode::Absolute,
            fade,
        )],
        release: Vec::new(),
    };
    // Pulled from 0 to 1 over a second from 0.2 s (an event a frame), held, let go at 1.5 s.
    let mut events: Vec<InputEvent> = (0..=30)
        .map(|k| {
            let t = (6 + k) as f64 / FPS;
            InputEvent { t, source: source("gamepad:left_trigger"), value: k as f64 / 30.0 }
        })
        .collect();
    events.push(InputEvent { t: 45.0 / FPS, source: source("gamepad:left_trigger"), value: 0.0 });
    // A pass of the weight alone: its clock rides on the layer's controller, which nothing
    // moves.
    let (_, done, layers) =
        perform(&mut session, &table, None, &events, 2.0, &PassSettings::at(0.0, 1.0));
    assert_eq!(done.takes.len(), 1);
    assert_eq!(done.takes[0].settings.controller, crawling);
    assert!(layers.is_empty(), "nothing moved a controller");
    assert!(done.takes[0].samples.is_empty());
    let curve = session.project().performance.layer(crawl).expect("crawl").weight_keys.clone();
    let curve = curve.expect("a keyed weight");
    // From the first pull on (0.2 + 1/30 s, frame 7): 1 − the trigger's held value.
    assert!((curve.keys[0][0] - 7.0).abs() < 1e-12, "{:?}", curve.keys[0]);
    for frame in 7..=60 {
        let t = frame as f64 / FPS;
        let expected = 1.0 - held(&events, "gamepad:left_trigger", t);
        let at = curve.at(frame as f64);
        assert!((at - expected).abs() < 1e-9, "frame {frame}: {at} vs {expected}");
    }
    assert!(
        curve.keys.len() < 54,
        "held stretches keep their ends only ({} keys)",
        curve.keys.len()
    );
    session.undo().expect("undo");
    assert_eq!(session.project(), &before, "one undo takes the fade back");
}
