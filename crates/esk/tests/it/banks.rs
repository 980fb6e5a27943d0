//! `esk banks` edits banks and the bank lane through the history; `bank_switches` in an event
//! script joins the pass's undo step; `esk bake` and `esk stats` play a banked performance.

use std::path::{Path, PathBuf};
use std::process::Command;

use esk_io::project;

use crate::{esk, run};

fn scratch(test: &str) -> PathBuf {
    crate::scratch("banks", test)
}

fn refused(command: &mut Command) -> String {
    let output = command.output().expect("run esk");
    assert!(!output.status.success(), "{command:?} must be refused");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The running-man demo saved as a project, with a second bank "still" holding the Head.
fn running_man(dir: &Path) -> PathBuf {
    let path = dir.join("run.esk.json");
    run(esk().args(["demo", "running-man", "--project"]).arg(&path));
    run(esk().arg("banks").arg(&path).args(["add", "still"]));
    run(esk().arg("banks").arg(&path).args(["move", "Head", "still"]));
    path
}

#[test]
fn esk_banks_adds_moves_switches_and_refuses_by_name() {
    let dir = scratch("cli");
    let path = running_man(&dir);
    let listing = run(esk().arg("banks").arg(&path));
    assert!(listing.contains("\"main\"       Legs, Arms, Spine, Run"), "{listing}");
    assert!(listing.contains("\"still\"      Head"), "{listing}");
    run(esk().arg("banks").arg(&path).args(["switch", "10", "still", "--half-life", "0.2"]));
    run(esk().arg("banks").arg(&path).args(["switch", "20", "main"]));
    let json: serde_json::Value =
        serde_json::from_str(&run(esk().arg("banks").arg(&path).arg("--json"))).expect("json");
    let lane = json["bank_switches"].as_array().expect("lane");
    let read: Vec<(f64, u64, f64)> = lane
        .iter()
        .map(|s| {
            let f = |k: &str| s[k].as_f64().expect("number");
            (f("frame"), s["bank"].as_u64().expect("id"), f("half_life_s"))
        })
        .collect();
    assert_eq!(read, [(10.0, 1, 0.2), (20.0, 0, 0.15)]);

    let before = std::fs::read(&path).expect("read");
    for (args, says) in [
        (vec!["switch", "5", "walk"], "no bank \"walk\" (banks: main, still)"),
        (vec!["switch", "5", "still", "--half-life", "9"], "half-life 9 s is outside 0–5 s"),
        (vec!["remove", "still"], "switches in the bank lane play it"),
        (vec!["move", "Legs", "still"], "move the top of its hierarchy"),
        (vec!["unswitch", "11"], "no switch at frame 11 (switches at: 10, 20)"),
        (vec!["add", "main"], "a bank is already called \"main\""),
    ] {
        let stderr = refused(esk().arg("banks").arg(&path).args(&args));
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert_eq!(std::fs::read(&path).expect("read"), before, "{args:?}: unchanged");
    }
    run(esk().arg("banks").arg(&path).args(["unswitch", "10"]));
    let opened = project::open(&path).expect("opens");
    let frames: Vec<f64> =
        opened.project.performance.bank_switches().iter().map(|s| s.frame).collect();
    assert_eq!(frames, [20.0]);
}

#[test]
fn an_event_script_puts_its_switches_in_the_lane_with_the_pass() {
    let dir = scratch("events");
    let path = running_man(&dir);
    let script = |switches: serde_json::Value| {
        let events: Vec<serde_json::Value> = (0..=60)
            .map(|k| {
                let t = f64::from(k) / 60.0;
                serde_json::json!({ "t": t, "source": "gamepad:left_x", "value": (3.0 * t).sin() })
            })
            .collect();
        let script = serde_json::json!({
            "bindings": [ { "source": "gamepad:left_x", "controller": "Run", "axis": "x", "scale": 0.1 } ],
            "bank_switches": switches,
            "events": events,
        });
        let file = dir.join("events.json");
        std::fs::write(&file, serde_json::to_string(&script).expect("json")).expect("write");
        file
    };
    let before = std::fs::read(&path).expect("read");
    let bad = script(serde_json::json!([[4, "still"], [8, "nope"]]));
    let stderr = refused(esk().arg("record").arg(&path).arg("--events").arg(&bad));
    assert!(stderr.contains("events.json: bank_switches[1]: no bank \"nope\""), "{stderr}");
    assert_eq!(std::fs::read(&path).expect("read"), before, "nothing recorded");

    let good = script(
        serde_json::json!([[4, "still"], { "frame": 8, "bank": "main", "half_life_s": 0.3 }]),
    );
    let out = run(esk().arg("record").arg(&path).arg("--events").arg(&good));
    assert!(out.contains("2 bank switches"), "{out}");
    let opened = project::open(&path).expect("opens");
    let lane: Vec<(f64, u32, f64)> = opened
        .project
        .performance
        .bank_switches()
        .iter()
        .map(|s| (s.frame, s.bank.0, s.half_life_s))
        .collect();
    assert_eq!(lane, [(4.0, 1, 0.15), (8.0, 0, 0.3)]);

    // A banked performance bakes and its statistics read.
    let bvh = dir.join("run.bvh");
    run(esk().arg("bake").arg(&path).arg("--out").arg(&bvh));
    let motion = esk_io::Bvh::read(&bvh, &esk_io::BvhImportOptions::default()).expect("a BVH");
    assert_eq!(motion.frames, opened.project.performance.timeline.frames as usize);
    let stats = run(esk().arg("stats").arg(&path));
    assert!(stats.contains("keyframes"), "{stats}");
}

#[test]
fn esk_contacts_lists_clears_and_finds_the_storys_contacts_again() {
    let dir = scratch("contacts");
    let path = dir.join("story.esk.json");
    run(esk().args(["demo", "story", "--project"]).arg(&path));
    let json = |path: &Path| -> serde_json::Value {
        serde_json::from_str(&run(esk().arg("contacts").arg(path).arg("--json"))).expect("json")
    };
    let found = json(&path);
    let tracks = found["tracks"].as_array().expect("tracks").len();
    assert_eq!(tracks, 2, "both planted legs");
    let listing = run(esk().arg("contacts").arg(&path));
    assert!(listing.contains("l_leg_ik") && listing.contains("r_leg_ik"), "{listing}");
    run(esk().arg("contacts").arg(&path).arg("clear"));
    assert!(json(&path)["tracks"].as_array().expect("tracks").is_empty());
    run(esk().arg("contacts").arg(&path).arg("detect"));
    assert_eq!(json(&path), found, "found again as the demo found them");
    let before = std::fs::read(&path).expect("read");
    let stderr = refused(esk().arg("contacts").arg(&path).args(["detect", "--hysteresis", "0.5"]));
    assert!(stderr.contains("hysteresis ≥ 1"), "{stderr}");
    assert_eq!(std::fs::read(&path).expect("read"), before);
}

#[test]
fn esk_setup_cycle_set_from_a_layer_fills_a_bank_and_refuses_the_layers_own() {
    let dir = scratch("layer-cycle");
    let path = dir.join("run.esk.json");
    run(esk().args(["demo", "running-man", "--project"]).arg(&path));
    let args = ["cycle-set", "--layer", "0", "--name", "Puppet", "--bank", "puppet"];
    run(esk().arg("setup").arg(&path).args(args));
    let listing = run(esk().arg("banks").arg(&path));
    assert!(listing.contains("\"puppet\"     Puppet"), "{listing}");
    let before = std::fs::read(&path).expect("read");
    let args = ["cycle-set", "--layer", "0", "--name", "Again", "--bank", "main"];
    let stderr = refused(esk().arg("setup").arg(&path).args(args));
    assert!(stderr.contains("is used by \"Legs\""), "{stderr}");
    assert_eq!(std::fs::read(&path).expect("read"), before);
    let stderr =
        refused(esk().arg("setup").arg(&path).args(["cycle-set", "--layer", "9", "--name", "X"]));
    assert!(stderr.contains("no layer"), "{stderr}");
}

#[test]
fn a_bound_button_switches_banks_during_a_pass_and_the_lane_keeps_it() {
    let dir = scratch("button");
    let path = running_man(&dir);
    let mut events: Vec<serde_json::Value> = (0..=60)
        .map(|k| {
            let t = f64::from(k) / 60.0;
            serde_json::json!({ "t": t, "source": "gamepad:left_x", "value": (3.0 * t).sin() })
        })
        .collect();
    // The south button pressed at 0.5 s (and held), released at 0.7 s: one press.
    events.push(serde_json::json!({ "t": 0.5, "source": "gamepad:south", "value": 1.0 }));
    events.push(serde_json::json!({ "t": 0.7, "source": "gamepad:south", "value": 0.0 }));
    events.sort_by(|a, b| a["t"].as_f64().unwrap().total_cmp(&b["t"].as_f64().unwrap()));
    let script = serde_json::json!({
        "speed": 0.5,
        "bindings": [
            { "source": "gamepad:left_x", "controller": "Run", "axis": "x", "scale": 0.1 },
            { "source": "gamepad:south", "axis": "bank", "bank": "still" }
        ],
        "events": events,
    });
    let file = dir.join("button.json");
    std::fs::write(&file, serde_json::to_string(&script).expect("json")).expect("write");
    run(esk().arg("record").arg(&path).arg("--events").arg(&file));
    let opened = project::open(&path).expect("opens");
    let lane = opened.project.performance.bank_switches();
    // 0.5 s at 0.5× and 25 fps is scene frame 6.25.
    assert_eq!(lane.len(), 1, "{lane:?}");
    assert!((lane[0].frame - 6.25).abs() < 1e-9, "{lane:?}");
    assert_eq!(lane[0].bank, opened.project.setup.bank_by_name("still").unwrap());
    // A bank row needs a bank the project has.
    let bad =
        serde_json::to_string(&script).unwrap().replace("\"bank\":\"still\"", "\"bank\":\"nope\"");
    std::fs::write(&file, bad).expect("write");
    let stderr = refused(esk().arg("record").arg(&path).arg("--events").arg(&file));
    assert!(stderr.contains("bindings[1]: no bank \"nope\""), "{stderr}");
}

#[test]
fn a_drag_script_puts_its_switches_in_the_lane_with_its_takes() {
    let dir = scratch("drag-script");
    let path = running_man(&dir);
    let drags: Vec<[f64; 3]> = (0..=30).map(|k| [f64::from(k) / 30.0, f64::from(k), 0.0]).collect();
    let script = |switches: serde_json::Value| {
        let script = serde_json::json!({
            "camera": { "eye": [0.0, 1.2, 4.0], "target": [0.0, 1.0, 0.0], "up": [0.0, 1.0, 0.0],
                        "fov_y_deg": 40.0, "viewport_px": [1280.0, 720.0] },
            "takes": [ { "controller": "Run", "drag_px": drags } ],
            "bank_switches": switches,
        });
        let file = dir.join("drags.json");
        std::fs::write(&file, serde_json::to_string(&script).expect("json")).expect("write");
        file
    };
    let before = std::fs::read(&path).expect("read");
    let bad = script(serde_json::json!([[10, "nope"]]));
    let stderr = refused(esk().arg("record").arg(&path).arg("--script").arg(&bad));
    assert!(stderr.contains("drags.json: bank_switches[0]: no bank \"nope\""), "{stderr}");
    assert_eq!(std::fs::read(&path).expect("read"), before, "nothing recorded");
    let good = script(serde_json::json!([[10, "still"]]));
    let out = run(esk().arg("record").arg(&path).arg("--script").arg(&good));
    assert!(out.contains("1 bank switches"), "{out}");
    let opened = project::open(&path).expect("opens");
    let lane: Vec<(f64, u32)> =
        opened.project.performance.bank_switches().iter().map(|s| (s.frame, s.bank.0)).collect();
    assert_eq!(lane, [(10.0, 1)]);
    assert_eq!(opened.project.performance.layers().count(), 4, "three keyed + the take");
}

#[test]
fn esk_setup_add_curve_lays_a_chain_free_of_other_manipulators_and_lists_it() {
    let dir = scratch("add-curve");
    let path = dir.join("mouse.esk.json");
    run(esk().args(["new", "--builtin", "mouse", "--empty"]).arg(&path));
    // The tail is the tail IK handle's: refused, naming it, and the file is unchanged.
    let before = std::fs::read(&path).expect("project");
    let stderr = refused(esk().arg("setup").arg(&path).args(["add-curve", "tail1", "tail6"]));
    assert!(stderr.contains("already driven by manipulator \"tail_ik\""), "{stderr}");
    assert_eq!(std::fs::read(&path).expect("project"), before);
    let stderr = refused(esk().arg("setup").arg(&path).args([
        "add-curve",
        "tail1",
        "tail6",
        "--points",
        "9",
    ]));
    assert!(stderr.contains("2 to 8 control points, not 9"), "{stderr}");
    run(esk().arg("setup").arg(&path).args(["remove-manipulator", "tail_ik"]));
    let listing = run(esk().arg("setup").arg(&path).args([
        "add-curve",
        "tail1",
        "tail6",
        "--name",
        "tail",
        "--planted",
    ]));
    assert!(
        listing.contains(
            "curve \"tail\": tail1…tail6, 4 control points (tail_p0, tail_p1, tail_p2, tail_p3)"
        ),
        "{listing}"
    );
    let opened = project::open(&path).expect("saved and valid");
    let setup = &opened.project.setup;
    let point = setup.manipulator(setup.manipulator_by_name("tail_p1").unwrap()).unwrap();
    assert!(matches!(
        point.kind,
        esk_core::ManipulatorKind::Locator { axes: esk_core::SpaceAxes::Model, .. }
    ));
}
