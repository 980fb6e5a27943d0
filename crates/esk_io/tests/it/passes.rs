//! Bindings in project files (version 3), journals of multi-controller passes (version 2,
//! version 1 still recovered), the byte-identical undo of a pass, and event scripts' errors.

use std::path::{Path, PathBuf};

use esk_core::bindings::{
    Axis, Binding, BindingTable, ControllerRelease, InputEvent, Mode, OnRelease, RestPoint,
    ScreenAxis, Shape, Target, pass_schedule,
};
use esk_core::performance::Smoothing;
use esk_core::recorder::{Take, TakeSample, TakeSettings};
use esk_core::{Project, Session, SetId};
use esk_io::project::{self, Journal, ProjectFileError, journal_path, parse_journal};
use esk_io::{EventScript, EventsError};

use crate::project::iguana_project;
use glam::DVec3;

fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("passes-{test}"));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn two_sticks(project: &Project) -> BindingTable {
    let setup = &project.setup;
    let (crawling, head) = (
        setup.set_by_controller("Crawling").expect("crawl"),
        setup.set_by_controller("Head").expect("head"),
    );
    let shape = Shape { dead_zone: 0.15, exponent: 1.5, scale: 0.25, invert: true };
    BindingTable {
        bindings: vec![
            Binding {
                source: "gamepad:left_x".parse().expect("a source"),
                target: Target::Axis { controller: crawling, axis: Axis::Z },
                mode: Mode::Absolute,
                shape,
            },
            Binding {
                source: "key:w".parse().expect("a source"),
                target: Target::ViewPlane { controller: head, direction: ScreenAxis::Up },
                mode: Mode::Rate,
                shape: Shape::default(),
            },
        ],
        release: vec![ControllerRelease {
            controller: head,
            on_release: OnRelease::Return { to: RestPoint::Marker(2), duration_s: 0.25 },
        }],
    }
}

#[test]
fn a_binding_table_survives_a_save_and_a_bad_one_is_named() {
    let dir = scratch("table");
    let path = dir.join("bound.esk.json");
    let mut project = iguana_project();
    project.bindings = two_sticks(&project);
    project::save(&path, &project).expect("save");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("\"version\": 5") && text.contains("\"gamepad:left_x\""), "{text}");
    let opened = project::open(&path).expect("open");
    assert_eq!(opened.project.bindings, project.bindings);
    assert!(opened.warnings.is_empty(), "{:?}", opened.warnings);

    // A row bound to a set the setup does not have: the error names the row.
    let broken = text.replacen("\"controller\": 4", "\"controller\": 77", 1);
    assert_ne!(broken, text);
    let orphan = dir.join("orphan.esk.json");
    std::fs::write(&orphan, broken).unwrap();
    let error = project::open(&orphan).expect_err("refused");
    assert!(matches!(error, ProjectFileError::Invalid { .. }), "{error}");
    assert!(error.to_string().contains("bindings[0]: no set 77"), "{error}");
    // An unknown source names its line.
    let typo = dir.join("typo.esk.json");
    std::fs::write(&typo, text.replacen("gamepad:left_x", "gamepad:left_z", 1)).unwrap();
    let error = project::open(&typo).expect_err("refused");
    let message = error.to_string();
    assert!(matches!(error, ProjectFileError::Json { line, .. } if line > 1), "{message}");
    assert!(message.contains("\"gamepad:left_z\": unknown input"), "{message}");

    // Deleting a bound set drops its rows, and undo brings them back.
    let character = esk_creatures::Creature::Iguana.build().character;
    let mut session = Session::new(project.clone(), character).unwrap();
    let head = project.setup.set_by_controller("Head").unwrap();
    session.execute(esk_core::Command::SetRemove(head)).unwrap();
    assert_eq!(session.project().bindings.bindings.len(), 1);
    assert!(session.project().bindings.release.is_empty());
    session.undo().unwrap();
    assert_eq!(session.project(), &project);
}

fn settings(controller: SetId, name: &str) -> TakeSettings {
    TakeSettings {
        controller,
        speed: 1.0,
        start_frame: 0.0,
        loop_range: None,
        punch: None,
        mode: None,
        smoothing: Smoothing::None,
        fps: 30,
        name: name.into(),
    }
}

#[test]
fn one_undo_of_a_pass_gives_the_byte_identical_document() {
    let mut project = iguana_project();
    project.bindings = two_sticks(&project);
    let character = esk_creatures::Creature::Iguana.build().character;
    let mut session = Session::new(project, character).unwrap();
    let before = project::to_json(session.project());
    let table = session.project().bindings.clone();
    let camera = esk_core::Camera {
        eye: DVec3::new(1.2, 0.8, 1.5),
        target: DVec3::new(0.0, 0.2, 0.0),
        up: DVec3::Y,
        fov_y_deg: 40.0,
        viewport_px: glam::DVec2::new(1280.0, 720.0),
    };
    let settings = esk_core::PassSettings::at(0.0, 1.0);
    let mut drive =
        session.start_bindings_pass(&table, &settings, Some(&camera), 0.0).unwrap().drive;
    let events: Vec<InputEvent> = (0..=40)
        .map(|k| InputEvent {
            t: k as f64 / 40.0,
            source: if k % 2 == 0 { "gamepad:left_x" } else { "key:w" }.parse().unwrap(),
            value: if k < 30 { 0.8 } else { 0.0 },
        })
        .collect();
    for (t, event) in pass_schedule(&events, 1.5, 30.0) {
        for event in &events[event] {
            drive.event(event).unwrap();
        }
        session.drive(t, &drive).unwrap();
    }
    let (_, layers) = session.stop_pass(1.5).unwrap();
    assert_eq!(layers.len(), 2);
    assert_ne!(project::to_json(session.project()), before);
    session.undo().unwrap();
    assert_eq!(project::to_json(session.project()), before, "byte-identical after one undo");
}

#[test]
fn a_pass_journal_recovers_every_take_as_one_pass_and_old_journals_still_read() {
    let dir = scratch("journal");
    let path = dir.join("j.esk.json");
    let project = iguana_project();
    let sha = project::save(&path, &project).expect("save");
    let setup = &project.setup;
    let (head, tail) =
        (setup.set_by_controller("Head").unwrap(), setup.set_by_controller("Tail").unwrap());
    let mut journal = Journal::open(&path, &sha).expect("journal");
    // A single take first, then a pass of two.
    let mut single = Take { settings: settings(head, "single"), samples: Vec::new() };
    journal.begin(&single.settings, 0.0).unwrap();
    single.samples.push(TakeSample { cycle: 0, frame: 0.0, local: DVec3::X });
    journal.record(&single, 0.1, true).unwrap();
    let mut pass = [head, tail].map(|c| Take { settings: settings(c, "pass"), samples: vec![] });
    let settings_of: Vec<TakeSettings> = pass.iter().map(|t| t.settings.clone()).collect();
    journal.begin_pass(&settings_of, &[], 1.0).unwrap();
    for k in 0..90 {
        let wall = 1.0 + k as f64 / 60.0;
        for (i, take) in pass.iter_mut().enumerate() {
            let local = DVec3::new(k as f64, i as f64, 0.5);
            take.samples.push(TakeSample { cycle: 0, frame: k as f64 * 0.5, local });
        }
        journal.record_pass(&pass, &[], wall, false).unwrap();
    }
    journal.record_pass(&pass, &[], 2.5, true).unwrap();
    drop(journal);
    let text = std::fs::read_to_string(journal_path(&path)).unwrap();
    assert!(text.starts_with("{\"journal\":{\"format\":\"esk-journal\",\"version\":3,"), "{text}");
    assert!(text.contains("{\"take_samples\":{\"take\":2,"), "take ids count on: {text}");

    let opened = project::open(&path).expect("open");
    assert_eq!(opened.recovered_passes, [0..1, 1..3]);
    assert_eq!(opened.recovered[0], single);
    assert_eq!(opened.recovered[1..], pass);
    let character = esk_creatures::Creature::Iguana.build().character;
    let mut session = Session::new(opened.project, character).unwrap();
    for range in opened.recovered_passes {
        session.add_pass(&opened.recovered[range], &[], &[]).unwrap();
    }
    assert_eq!(session.project().performance.layers().count(), 3);
    assert_eq!(session.history().undo_labels().count(), 2, "one undo step per pass");

    // A version-1 journal (no version, `take` and bare `samples` lines) recovers as before.
    let v1 = format!(
        "{{\"journal\":{{\"format\":\"esk-journal\",\"base_sha256\":\"{sha}\"}}}}\n\
         {{\"take\":{}}}\n{{\"samples\":[{{\"cycle\":0,\"frame\":0.0,\"local\":[1.0,0.0,0.0]}}]}}\n",
        serde_json::to_string(&single.settings).unwrap()
    );
    std::fs::write(journal_path(&path), v1).unwrap();
    let opened = project::open(&path).expect("open a v1 journal");
    assert_eq!(opened.recovered_passes.len(), 1, "one pass");
    assert_eq!((opened.recovered_passes[0].clone(), &opened.recovered[..]), (0..1, &[single][..]));
    // New passes continue the old journal with fresh take ids.
    let mut journal = Journal::open(&path, &sha).unwrap();
    journal.begin_pass(&settings_of, &[], 0.0).unwrap();
    drop(journal);
    let text = std::fs::read_to_string(journal_path(&path)).unwrap();
    assert!(text.contains("{\"pass\":[{\"id\":1,"), "{text}");
}

#[test]
fn a_damaged_pass_journal_names_its_line() {
    let header = r#"{"journal":{"format":"esk-journal","version":2,"base_sha256":"00"}}"#;
    let settings = serde_json::to_string(&settings(SetId(0), "t")).unwrap();
    let pass = format!("{{\"pass\":[{{\"id\":0,\"settings\":{settings}}}]}}");
    let samples = |take: u32| format!("{{\"take_samples\":{{\"take\":{take},\"samples\":[]}}}}");
    let read = |text: String| parse_journal(text.as_bytes(), Path::new("p.journal"));
    read(format!("{header}\n{pass}\n{}\n", samples(0))).expect("a good journal");
    let message = |text: String| read(text).expect_err("refused").to_string();
    assert_eq!(
        message(format!("{header}\n{pass}\n{}\n{pass}\n", samples(3))),
        "p.journal:3:1: samples of take 3, which has not begun"
    );
    assert_eq!(
        message(format!("{header}\n{pass}\n{pass}\n{}\n", samples(0))),
        "p.journal:3:1: take 0 begins twice"
    );
}

fn events_error(json: &serde_json::Value) -> String {
    let bytes = serde_json::to_vec(json).expect("json");
    let path = Path::new("sticks.json");
    match EventScript::parse(&bytes, path) {
        Err(error) => error.to_string(),
        Ok(script) => {
            let project = iguana_project();
            let (setup, performance) = (&project.setup, &project.performance);
            let refused = script.binding_table(setup, performance, path);
            let error: EventsError = refused.expect_err("refused");
            error.to_string()
        }
    }
}

#[test]
fn bad_event_scripts_name_the_place() {
    let good = serde_json::json!({
        "speed": 0.5,
        "bindings": [
            { "source": "gamepad:left_x", "controller": "Crawling", "axis": "x", "scale": 0.2 },
            { "source": "gamepad:right_y", "controller": "Head", "axis": "y", "mode": "rate",
              "scale": 0.5, "dead_zone": 0.1 }
        ],
        "events": [
            { "t": 0.0, "source": "gamepad:left_x", "value": 0.0 },
            { "t": 0.016, "source": "gamepad:left_x", "value": 0.5 },
            { "t": 0.02, "source": "gamepad:right_y", "value": -1.0 }
        ]
    });
    let script = EventScript::parse(&serde_json::to_vec(&good).unwrap(), Path::new("s")).unwrap();
    let project = iguana_project();
    let table = script.binding_table(&project.setup, &project.performance, Path::new("s"));
    let table = table.unwrap().unwrap();
    assert_eq!(table.bindings.len(), 2);
    let with = |pointer: &str, value: serde_json::Value| {
        let mut json = good.clone();
        *json.pointer_mut(pointer).expect(pointer) = value;
        json
    };
    let cases = [
        (
            with("/events/1/source", "gamepad:left_z".into()),
            "sticks.json:1:",
            "source \"gamepad:left_z\": unknown input",
        ),
        (with("/events/2/t", 0.01.into()), "sticks.json: events[2]:", "earlier than the event"),
        (
            with("/bindings/0/controller", "Crawl".into()),
            "sticks.json: bindings[0]:",
            "no controller \"Crawl\" (controllers: Left legs,",
        ),
        (with("/events/1/value", 3.0.into()), "sticks.json: events[1]:", "outside −1…1"),
        (
            with("/bindings/1/axis", "view_ray".into()),
            "sticks.json: bindings[1]:",
            "the script has no camera",
        ),
        (
            with("/bindings/0/axis", "view_plane".into()),
            "sticks.json: bindings[0]:",
            "view_plane takes source_x and source_y",
        ),
        (
            with("/events/0/source", "gamepad:south".into()),
            "sticks.json: events[0]:",
            "no binding listens to gamepad:south",
        ),
        (with("/bindings/1/dead_zone", 1.5.into()), "sticks.json: bindings[1]:", "dead zone"),
        (with("/speed", 3.0.into()), "sticks.json: speed:", "outside 0.25–1×"),
        (with("/events/2/t", 1e9.into()), "sticks.json: events:", "longer than 3600 s"),
    ];
    for (json, place, says) in cases {
        let message = events_error(&json);
        assert!(message.starts_with(place) && message.contains(says), "{message}");
    }
    // JSON has no NaN: a script with one names its line and column.
    let text = serde_json::to_string_pretty(&good).unwrap().replacen("0.5\n", "NaN\n", 1);
    let error = EventScript::parse(text.as_bytes(), Path::new("sticks.json")).unwrap_err();
    assert!(matches!(error, EventsError::Json { line, .. } if line > 1), "{error}");
}

#[test]
fn an_event_script_binds_a_layers_weight_by_id() {
    let mut project = iguana_project();
    let head = project.setup.set_by_controller("Head").expect("head");
    let source = esk_core::LayerSource::Path(esk_core::performance::RecordedPath {
        start_frame: 0.0,
        positions: vec![DVec3::ZERO],
    });
    let layer = esk_core::Layer::new("nod", head, source, esk_core::LayerMode::Replace);
    let id = project.performance.layer_add(layer).expect("a layer");
    let script = |binding: serde_json::Value| {
        let json = serde_json::json!({
            "bindings": [binding],
            "events": [{ "t": 0.0, "source": "gamepad:left_trigger", "value": 0.5 }]
        });
        let path = Path::new("fade.json");
        EventScript::parse(&serde_json::to_vec(&json).expect("json"), path)
            .and_then(|s| s.binding_table(&project.setup, &project.performance, path))
    };
    let fade = serde_json::json!({ "source": "gamepad:left_trigger", "axis": "weight",
                                   "layer": id.0, "scale": -1.0 });
    let table = script(fade.clone()).expect("a weight binding").expect("its own table");
    assert_eq!(table.bindings[0].target, Target::LayerWeight { layer: id });
    assert_eq!(table.weight_layers(), [id]);
    let mut missing = fade.clone();
    missing["layer"] = 9.into();
    let error = script(missing).expect_err("no layer 9").to_string();
    assert!(error.contains("bindings[0]: no layer 9"), "{error}");
    let mut both = fade;
    both["controller"] = "Head".into();
    let error = script(both).expect_err("both").to_string();
    assert!(
        error.contains("fade.json: bindings[0]: takes a controller, for axis weight a layer, for axis bank a bank"),
        "{error}"
    );
}

#[test]
fn a_weight_take_is_journaled_and_recovers_as_the_layers_keyed_weight() {
    let dir = scratch("weight-journal");
    let path = dir.join("w.esk.json");
    let mut project = iguana_project();
    let head = project.setup.set_by_controller("Head").expect("head");
    let source = esk_core::LayerSource::Path(esk_core::performance::RecordedPath {
        start_frame: 0.0,
        positions: vec![DVec3::ZERO, DVec3::X],
    });
    let layer = esk_core::Layer::new("nod", head, source, esk_core::LayerMode::Replace);
    let id = project.performance.layer_add(layer).expect("a layer");
    let sha = project::save(&path, &project).expect("save");
    let clock = Take { settings: settings(head, "clock"), samples: Vec::new() };
    let mut fade = esk_core::WeightTake { layer: id, samples: Vec::new() };
    let mut journal = Journal::open(&path, &sha).expect("journal");
    journal.begin_pass(std::slice::from_ref(&clock.settings), &[id], 0.0).unwrap();
    for k in 0..=10 {
        let factor = 1.0 - k as f64 / 10.0;
        let sample = esk_core::recorder::WeightSample { cycle: 0, frame: k as f64, factor };
        fade.samples.push(sample);
        journal
            .record_pass(
                std::slice::from_ref(&clock),
                std::slice::from_ref(&fade),
                0.6 * k as f64,
                false,
            )
            .unwrap();
    }
    journal
        .record_pass(std::slice::from_ref(&clock), std::slice::from_ref(&fade), 9.0, true)
        .unwrap();
    drop(journal);
    // A second pass continuing the journal numbers on past the weight take.
    let mut journal = Journal::open(&path, &sha).expect("continued");
    journal.begin_pass(std::slice::from_ref(&clock.settings), &[], 10.0).unwrap();
    drop(journal);
    let text = std::fs::read_to_string(journal_path(&path)).unwrap();
    assert!(text.contains("{\"pass_weights\":[{\"id\":1,\"layer\":"), "{text}");
    assert!(text.contains("{\"pass\":[{\"id\":2,"), "{text}");
    let opened = project::open(&path).expect("open");
    assert_eq!(opened.recovered_weights, [vec![fade], vec![]]);
    let character = esk_creatures::Creature::Iguana.build().character;
    let mut session = Session::new(opened.project, character).unwrap();
    let (pass, weights) = (opened.recovered_passes[0].clone(), &opened.recovered_weights[0]);
    let layers = session.add_pass(&opened.recovered[pass], weights, &[]).unwrap();
    assert!(layers.is_empty(), "the clock take never moved");
    let keys = session.project().performance.layer(id).unwrap().weight_keys.clone().expect("keyed");
    // A straight fade from 1 at frame 0 to 0 at frame 10, a key a frame.
    assert_eq!(keys.keys.len(), 11);
    for k in 0..=10 {
        assert!((keys.at(k as f64) - (1.0 - k as f64 / 10.0)).abs() < 1e-12);
    }
}

#[test]
fn a_live_bank_switch_is_journaled_with_its_pass_and_recovers_into_the_lane() {
    let dir = scratch("switch-journal");
    let path = dir.join("s.esk.json");
    let mut project = iguana_project();
    let idle = project.setup.bank_add("idle").expect("a bank");
    let head = project.setup.set_by_controller("Head").expect("head");
    let sha = project::save(&path, &project).expect("save");
    let mut take = Take { settings: settings(head, "nod"), samples: Vec::new() };
    let mut journal = Journal::open(&path, &sha).expect("journal");
    journal.begin(&take.settings, 0.0).unwrap();
    let switch = esk_core::banks::BankSwitch::new(12.0, idle);
    for k in 0..30 {
        let t = k as f64 / 30.0;
        take.samples.push(TakeSample { frame: k as f64, cycle: 0, local: DVec3::Y * t });
        if k == 12 {
            journal.bank_switch(&switch).unwrap();
        }
        journal.record(&take, t, false).unwrap();
    }
    journal.record(&take, 1.0, true).unwrap();
    drop(journal); // the process dies here: no save
    let text = std::fs::read_to_string(journal_path(&path)).unwrap();
    assert!(text.contains("\"version\":3"), "{text}");
    assert!(text.contains("{\"bank_switch\":{\"frame\":12.0,\"bank\":1,\"half_life_s\":0.15}}"));
    let opened = project::open(&path).expect("open");
    assert_eq!(opened.recovered_switches, [vec![switch]]);
    let character = esk_creatures::Creature::Iguana.build().character;
    let mut session = Session::new(opened.project, character).unwrap();
    let pass = opened.recovered_passes[0].clone();
    let layers = session.add_pass(&opened.recovered[pass], &[], &opened.recovered_switches[0]);
    assert_eq!(layers.unwrap().len(), 1);
    assert_eq!(session.project().performance.bank_switches(), [switch]);
    // A switch line before any pass is out of order, named by line.
    let bad = format!(
        "{{\"journal\":{{\"format\":\"esk-journal\",\"version\":3,\"base_sha256\":\"{sha}\"}}}}\n\
         {{\"bank_switch\":{{\"frame\":1.0,\"bank\":1,\"half_life_s\":0.15}}}}\n{{\"pass\":[]}}\n"
    );
    let error = parse_journal(bad.as_bytes(), Path::new("s.journal")).expect_err("refused");
    assert!(error.to_string().contains("s.journal:2:1: journal lines out of order"), "{error}");
}
