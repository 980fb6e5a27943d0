//! `esk new`, `esk record`, `esk layers` and `esk recover` end to end, including SIGKILL
//! mid-take and mid-save: every journaled sample comes back and the previous save is intact.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use esk_core::LayerSource;
use esk_io::project::{self, journal_path, read_journal};

use crate::{esk, run};

fn scratch(test: &str) -> PathBuf {
    crate::scratch("record", test)
}

fn new_iguana(dir: &Path, name: &str) -> PathBuf {
    let path = dir.join(name);
    run(esk().args(["new", "--builtin", "iguana"]).arg(&path));
    path
}

/// A script with one take per `(controller, seconds, speed)`, 60 pointer events a second on a
/// Lissajous drag.
fn script(dir: &Path, takes: &[(&str, f64, f64)]) -> PathBuf {
    let takes: Vec<serde_json::Value> = takes
        .iter()
        .map(|(controller, seconds, speed)| {
            let events: Vec<[f64; 3]> = (0..=(seconds * 60.0) as usize)
                .map(|k| {
                    let t = k as f64 / 60.0;
                    [t, 60.0 * (2.0 * t).sin(), 30.0 * (3.0 * t).sin()]
                })
                .collect();
            serde_json::json!({ "controller": controller, "speed": speed, "drag_px": events })
        })
        .collect();
    let script = serde_json::json!({
        "camera": {
            "eye": [1.2, 0.8, 1.5], "target": [0.0, 0.2, 0.0], "up": [0.0, 1.0, 0.0],
            "fov_y_deg": 40.0, "viewport_px": [1280.0, 720.0]
        },
        "takes": takes,
    });
    let path = dir.join("drags.json");
    std::fs::write(&path, serde_json::to_string(&script).expect("json")).expect("write script");
    path
}

fn journaled_samples(project: &Path) -> usize {
    match read_journal(&journal_path(project)) {
        Ok(Some(journal)) => journal.takes.iter().map(|t| t.samples.len()).sum(),
        _ => 0,
    }
}

fn wait_for(what: &str, timeout: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The recorded positions of every layer, from the saved file.
fn layer_paths(project: &Path) -> Vec<Vec<glam::DVec3>> {
    let opened = project::open(project).expect("open");
    opened
        .project
        .performance
        .layers()
        .map(|(_, l)| match &l.source {
            LayerSource::Path(path) => path.positions.clone(),
            LayerSource::Keys(_) => Vec::new(),
        })
        .collect()
}

#[test]
fn a_scripted_performance_records_layers_and_the_cli_edits_them_through_the_history() {
    let dir = scratch("basic");
    let project = new_iguana(&dir, "p.esk.json");
    let drags = script(&dir, &[("Crawling", 2.0, 1.0), ("Head", 2.0, 0.5)]);
    let out = run(esk().arg("record").arg(&project).arg("--script").arg(&drags));
    assert!(out.contains("Crawling take 1") && out.contains("saved, 2 layers"), "{out}");
    assert!(!journal_path(&project).exists(), "a completed save retires the journal");
    let listing: serde_json::Value =
        serde_json::from_str(&run(esk().arg("layers").arg(&project).arg("--json"))).unwrap();
    let layers = listing["layers"].as_array().unwrap();
    assert_eq!(layers.len(), 2);
    // 2 s at 1× is 60 frames at 30 fps; 2 s at 0.5× is 30 frames.
    assert_eq!(layers[0]["end_frame"], 60.0);
    assert_eq!(layers[1]["end_frame"], 30.0);
    assert_eq!(layers[1]["mode"], "replace", "first take on the Head controller is absolute");
    run(esk().arg("layers").arg(&project).args(["weight", "1", "0.5"]));
    run(esk().arg("layers").arg(&project).args(["mute", "0"]));
    run(esk().arg("layers").arg(&project).args(["to-keys", "1", "--tolerance", "0.002"]));
    let listing: serde_json::Value =
        serde_json::from_str(&run(esk().arg("layers").arg(&project).arg("--json"))).unwrap();
    let layers = listing["layers"].as_array().unwrap();
    assert_eq!(
        (layers[0]["muted"].as_bool(), layers[1]["weight"].as_f64()),
        (Some(true), Some(0.5))
    );
    assert_eq!(layers[1]["source"], "keys");
    assert!(layers[1]["count"].as_u64().unwrap() < 30, "fewer keys than frames");
    // A refused edit names the problem and leaves the file alone.
    let before = std::fs::read(&project).unwrap();
    let output = esk().arg("layers").arg(&project).args(["delete", "7"]).output().unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("no layer"));
    assert_eq!(std::fs::read(&project).unwrap(), before);
}

#[test]
fn sigkill_mid_take_recovers_every_journaled_sample_and_keeps_the_previous_save() {
    let dir = scratch("kill-take");
    let reference = new_iguana(&dir, "reference.esk.json");
    let killed = new_iguana(&dir, "killed.esk.json");
    let drags = script(&dir, &[("Head", 4.0, 1.0)]);
    // The same performance run to completion, for comparison.
    run(esk().arg("record").arg(&reference).arg("--script").arg(&drags));
    let full = layer_paths(&reference).remove(0);

    let previous_save = std::fs::read(&killed).unwrap();
    let mut child = esk()
        .arg("record")
        .arg(&killed)
        .arg("--script")
        .arg(&drags)
        .arg("--realtime")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn esk record");
    // Kill once more than a second of the take is on disk (the journal flushes every 0.5 s).
    wait_for("the journal", Duration::from_secs(30), || journaled_samples(&killed) >= 70);
    let seen = journaled_samples(&killed);
    child.kill().expect("SIGKILL");
    child.wait().unwrap();
    assert!(seen < 241, "killed before the take ended ({seen} samples)");

    assert_eq!(std::fs::read(&killed).unwrap(), previous_save, "the previous save is intact");
    let opened = project::open(&killed).expect("open after the crash");
    assert_eq!(opened.recovered.len(), 1);
    let recovered = opened.recovered[0].samples.len();
    assert!(recovered >= seen, "recovered {recovered} of {seen} journaled samples");
    let out = run(esk().arg("recover").arg(&killed));
    assert!(out.contains("saved 1 recovered take"), "{out}");
    let path = layer_paths(&killed).remove(0);
    // Every recovered frame is the uninterrupted run's frame (60 events/s → 30 frames/s).
    assert!(path.len() >= (seen - 1) / 2, "{} frames from {seen} samples", path.len());
    assert!(path.len() < full.len());
    for (frame, (a, b)) in path.iter().zip(&full).enumerate() {
        assert!(a.distance(*b) < 1e-12, "frame {frame}: {a} vs {b}");
    }
}

#[test]
fn sigkill_mid_save_leaves_the_previous_save_and_the_journal() {
    let dir = scratch("kill-save");
    let project_path = new_iguana(&dir, "saving.esk.json");
    let drags = script(&dir, &[("Tail", 1.0, 1.0), ("Mouth", 1.0, 0.5)]);
    let previous_save = std::fs::read(&project_path).unwrap();
    let mut child = esk()
        .arg("record")
        .arg(&project_path)
        .arg("--script")
        .arg(&drags)
        .env(project::SAVE_PAUSE_ENV, "20000")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn esk record");
    let temporary = || {
        std::fs::read_dir(&dir).unwrap().flatten().any(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.starts_with(".saving.esk.json.") && name.ends_with(".tmp")
        })
    };
    // The new file is written and synced, the rename has not happened: kill now.
    wait_for("the save's temporary file", Duration::from_secs(30), temporary);
    child.kill().expect("SIGKILL");
    child.wait().unwrap();
    assert_eq!(std::fs::read(&project_path).unwrap(), previous_save, "the previous save is intact");
    assert_eq!(journaled_samples(&project_path), 61 + 61, "both takes are in the journal");
    run(esk().arg("recover").arg(&project_path));
    assert_eq!(layer_paths(&project_path).len(), 2);
    assert!(!temporary(), "the half-written save was cleaned up");
    assert!(!journal_path(&project_path).exists());
}

#[test]
fn record_refuses_a_corrupt_project_and_leaves_it_alone() {
    let dir = scratch("corrupt");
    let project_path = dir.join("broken.esk.json");
    std::fs::write(&project_path, "{\"format\": \"esk-project\", \"version\": 2, \"setup\": ")
        .unwrap();
    let drags = script(&dir, &[("Head", 0.5, 1.0)]);
    let before = std::fs::read(&project_path).unwrap();
    let output =
        esk().arg("record").arg(&project_path).arg("--script").arg(&drags).output().unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("broken.esk.json:1:"), "names file and place: {stderr}");
    assert_eq!(std::fs::read(&project_path).unwrap(), before);
    assert!(!journal_path(&project_path).exists());
}

/// An event script: the left stick on Crawling's x (absolute), the right stick on the Head's
/// y (rate, returning when let go), `seconds` of events at 60 a second per stick.
fn events_script(dir: &Path, seconds: f64) -> PathBuf {
    let mut events = Vec::new();
    for k in 0..=(seconds * 60.0) as usize {
        let t = k as f64 / 60.0;
        events.push(serde_json::json!({ "t": t, "source": "gamepad:left_x", "value": 0.8 * (2.0 * t).sin() }));
        let push = if t < 0.75 * seconds { 0.5 * (1.0 + (3.0 * t).cos()) } else { 0.0 };
        events.push(serde_json::json!({ "t": t, "source": "gamepad:right_y", "value": push }));
    }
    let script = serde_json::json!({
        "speed": 0.5,
        "bindings": [
            { "source": "gamepad:left_x", "controller": "Crawling", "axis": "x", "scale": 0.2 },
            { "source": "gamepad:right_y", "controller": "Head", "axis": "y", "mode": "rate",
              "scale": 0.1, "dead_zone": 0.1 }
        ],
        "release": [ { "controller": "Head",
                       "on_release": { "return": { "to": "pass_start", "duration_s": 0.3 } } } ],
        "events": events,
    });
    let path = dir.join("events.json");
    std::fs::write(&path, serde_json::to_string(&script).expect("json")).expect("write script");
    path
}

#[test]
fn an_event_script_records_every_bound_controller_in_one_pass() {
    let dir = scratch("events");
    let project = new_iguana(&dir, "p.esk.json");
    let events = events_script(&dir, 2.0);
    let out = run(esk().arg("record").arg(&project).arg("--events").arg(&events));
    assert!(out.contains("Crawling pass") && out.contains("Head pass"), "{out}");
    assert!(out.contains("saved, 2 layers (2 from this pass, one undo step)"), "{out}");
    let listing: serde_json::Value =
        serde_json::from_str(&run(esk().arg("layers").arg(&project).arg("--json"))).unwrap();
    let layers = listing["layers"].as_array().unwrap();
    // 2 s at 0.5× is 30 frames; the left stick starts at rest, so Crawling's layer starts
    // where it first moved (1/60 s: frame 0.25).
    let spans: Vec<(f64, f64)> = layers
        .iter()
        .map(|l| (l["start_frame"].as_f64().unwrap(), l["end_frame"].as_f64().unwrap()))
        .collect();
    assert_eq!(spans, [(1.0, 30.0), (0.0, 30.0)]);
    assert!(!journal_path(&project).exists(), "a completed save retires the journal");
}

#[test]
fn bad_event_scripts_are_refused_by_place_and_change_nothing() {
    let dir = scratch("bad-events");
    let project = new_iguana(&dir, "p.esk.json");
    let good = std::fs::read_to_string(events_script(&dir, 0.5)).unwrap();
    let before = std::fs::read(&project).unwrap();
    let cases = [
        (
            "unknown source",
            good.replacen("gamepad:right_y", "gamepad:right_q", 1),
            "events.json:1:",
        ),
        (
            "time going backwards",
            good.replacen("\"t\":0.016666666666666666", "\"t\":0.5", 1),
            "events.json: events[",
        ),
        ("NaN", good.replacen("\"value\":0.0", "\"value\":NaN", 1), "events.json:1:"),
        (
            "a missing controller",
            good.replacen(
                "\"controller\":\"Head\",\"dead_zone\"",
                "\"controller\":\"Neck\",\"dead_zone\"",
                1,
            ),
            "events.json: bindings[1]: no controller \"Neck\"",
        ),
    ];
    for (what, text, says) in cases {
        assert_ne!(text, good, "{what}: the case changes the script");
        let path = dir.join("events.json");
        std::fs::write(&path, &text).unwrap();
        let output = esk().arg("record").arg(&project).arg("--events").arg(&path).output().unwrap();
        assert!(!output.status.success(), "{what}: refused");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains(says), "{what}: {stderr}");
        assert_eq!(std::fs::read(&project).unwrap(), before, "{what}: the project is unchanged");
        assert!(!journal_path(&project).exists(), "{what}: nothing recorded");
    }
}

#[test]
fn sigkill_mid_pass_recovers_both_controllers_as_one_pass() {
    let dir = scratch("kill-pass");
    let reference = new_iguana(&dir, "reference.esk.json");
    let killed = new_iguana(&dir, "killed.esk.json");
    let events = events_script(&dir, 4.0);
    run(esk().arg("record").arg(&reference).arg("--events").arg(&events));
    let full = layer_paths(&reference);
    assert_eq!(full.len(), 2);

    let previous_save = std::fs::read(&killed).unwrap();
    let mut child = esk()
        .arg("record")
        .arg(&killed)
        .arg("--events")
        .arg(&events)
        .arg("--realtime")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn esk record");
    // Both takes get a sample at every instant, so half the journaled samples are each's.
    wait_for("the journal", Duration::from_secs(30), || journaled_samples(&killed) >= 2 * 100);
    let seen = journaled_samples(&killed) / 2;
    child.kill().expect("SIGKILL");
    child.wait().unwrap();

    assert_eq!(std::fs::read(&killed).unwrap(), previous_save, "the previous save is intact");
    let opened = project::open(&killed).expect("open after the crash");
    assert_eq!(opened.recovered_passes.len(), 1, "one pass");
    assert_eq!(opened.recovered_passes[0], 0..2, "of two takes");
    for take in &opened.recovered {
        assert!(take.samples.len() >= seen, "{} of {seen} samples", take.samples.len());
    }
    let out = run(esk().arg("recover").arg(&killed));
    assert!(out.contains("saved 2 recovered takes"), "{out}");
    let paths = layer_paths(&killed);
    assert_eq!(paths.len(), 2);
    for (path, reference) in paths.iter().zip(&full) {
        assert!(path.len() > 5 && path.len() < reference.len(), "{} frames", path.len());
        for (frame, (a, b)) in path.iter().zip(reference).enumerate() {
            assert!(a.distance(*b) < 1e-12, "frame {frame}: {a} vs {b}");
        }
    }
}

#[test]
fn the_readme_event_script_performs() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md"))
        .expect("README");
    let at = readme.find("--events EVENTS.json` performs").expect("the section");
    let start = readme[at..].find("```json").expect("its example") + at + "```json".len();
    let end = readme[start..].find("```").expect("closed") + start;
    let dir = scratch("readme-events");
    let project = new_iguana(&dir, "p.esk.json");
    let events = dir.join("events.json");
    std::fs::write(&events, &readme[start..end]).unwrap();
    let out = run(esk().arg("record").arg(&project).arg("--events").arg(&events));
    assert!(out.contains("Crawling pass") && out.contains("one undo step"), "{out}");
}

#[test]
fn esk_bindings_sets_the_preset_and_a_release_through_the_history() {
    let dir = scratch("bindings-cli");
    let project = new_iguana(&dir, "p.esk.json");
    let out = run(esk().arg("bindings").arg(&project));
    assert!(out.contains("no bindings"), "{out}");
    let out = run(esk().arg("bindings").arg(&project).args(["two-sticks", "Head", "Tail"]));
    assert!(out.contains("gamepad:left_x") && out.contains("-> Head view right"), "{out}");
    assert!(out.contains("gamepad:right_trigger") && out.contains("-> Tail view ray"), "{out}");
    run(esk().arg("bindings").arg(&project).args(["release", "Tail", "--return-s", "0.4"]));
    let json: serde_json::Value =
        serde_json::from_str(&run(esk().arg("bindings").arg(&project).arg("--json"))).unwrap();
    assert_eq!(json["bindings"].as_array().map(Vec::len), Some(6));
    assert_eq!(json["release"][0]["on_release"]["return"]["duration_s"], 0.4);
    // The saved table drives a scripted pass without bindings of its own.
    let events = dir.join("events.json");
    let script = serde_json::json!({
        "camera": { "eye": [1.2, 0.8, 1.5], "target": [0.0, 0.2, 0.0], "up": [0.0, 1.0, 0.0],
                    "fov_y_deg": 40.0, "viewport_px": [1280.0, 720.0] },
        "events": [ { "t": 0.0, "source": "gamepad:right_x", "value": 0.5 },
                    { "t": 0.5, "source": "gamepad:right_x", "value": 0.0 } ],
        "duration_s": 1.0
    });
    std::fs::write(&events, script.to_string()).unwrap();
    let out = run(esk().arg("record").arg(&project).arg("--events").arg(&events));
    assert!(out.contains("Tail pass") && out.contains("1 from this pass"), "{out}");
    // A name that is no controller is refused by name, the file unchanged.
    let before = std::fs::read(&project).unwrap();
    let output = esk().arg("bindings").arg(&project).args(["release", "Neck"]).output().unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("no controller \"Neck\""));
    assert_eq!(std::fs::read(&project).unwrap(), before);
}
