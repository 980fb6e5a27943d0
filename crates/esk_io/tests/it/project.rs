//! Project files: the v1 fixture through the migration, lossless floats, clear errors that
//! never overwrite, character files checked by SHA-256, and the take journal.

use std::path::{Path, PathBuf};

use esk_core::performance::{RecordedPath, Smoothing};
use esk_core::recorder::{Take, TakeSample, TakeSettings};
use esk_core::{
    CharacterSource, Layer, LayerMode, LayerSource, ManipulatorKind, Project, SetId, Timeline,
};
use esk_creatures::{GENERATOR_VERSION, iguana_setup};
use esk_io::project::{
    self, Journal, PROJECT_VERSION, ProjectFileError, journal_path, read_journal,
};
use glam::DVec3;

const V1_FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/project_v1.esk.json");

/// A fresh directory under the target dir for one test.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("project-{test}"));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

pub(crate) fn iguana_project() -> Project {
    let (_, setup) = iguana_setup();
    let source =
        CharacterSource::Builtin { builtin: "iguana".into(), generator_version: GENERATOR_VERSION };
    Project::new(source, setup, Timeline::default()).expect("project")
}

#[test]
fn the_v1_fixture_loads_through_the_migration_and_saves_as_the_current_version() {
    let dir = scratch("v1");
    let path = dir.join("old.esk.json");
    std::fs::copy(V1_FIXTURE, &path).expect("copy fixture");
    let text = std::fs::read_to_string(&path).expect("read");
    assert!(text.contains("\"version\": 1"), "the fixture is a version-1 file");
    let opened = project::open(&path).expect("a v1 file opens");
    assert_eq!(opened.file_version, 1);
    assert!(opened.warnings.iter().any(|w| w.contains("migrated from project version 1")));
    // What the v1 file held (written by esk new + record + layers weight, v1 code): two takes
    // stacked in id order, the second re-weighted to 0.8 and smoothed.
    let layers: Vec<_> = opened.project.performance.layers().collect();
    assert_eq!(layers.len(), 2);
    assert_eq!((layers[0].0.0, layers[0].1.name.as_str()), (0, "nod"));
    assert_eq!((layers[1].0.0, layers[1].1.name.as_str()), (1, "wag"));
    assert_eq!(layers[1].1.weight.to_bits(), 0.8_f64.to_bits());
    assert_eq!(layers[1].1.smoothing, Smoothing::Gaussian { sigma_frames: 1.0 });
    assert_eq!(opened.project.performance.timeline.fps, 24);
    let LayerSource::Path(path0) = &layers[0].1.source else { panic!("a take") };
    assert_eq!(path0.positions.len(), 13);
    // Values cross the migration bit for bit: the first sample as written in the v1 text.
    assert_eq!(path0.positions[1].x.to_bits(), 0.005290452270171709_f64.to_bits());

    project::save(&path, &opened.project).expect("save");
    let again = project::open(&path).expect("reopen");
    assert_eq!(again.file_version, PROJECT_VERSION);
    assert!(again.warnings.is_empty(), "{:?}", again.warnings);
    assert_eq!(again.project, opened.project);
}

const V2_FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/project_v2.esk.json");

#[test]
fn the_v2_fixture_written_by_session_10s_code_opens_as_the_running_man_demo() {
    // Written by `esk demo running-man --project` at project version 2, before the bindings
    // (issue #18) raise the version: the file the next migration starts from.
    let text = std::fs::read_to_string(V2_FIXTURE).expect("fixture");
    assert!(text.contains("\"version\": 2"), "a version-2 file");
    let opened = project::open(Path::new(V2_FIXTURE)).expect("a v2 file opens");
    assert_eq!(opened.file_version, 2);
    let project = &opened.project;
    // What the file holds, read off it by hand: five sets, the synchronizing Run over three,
    // a 25-frame cycle at 25 fps keyed on Run (4 keys), Head (4) and Arms (4).
    let sets: Vec<&str> = project.setup.sets().map(|(_, s)| s.name.as_str()).collect();
    assert_eq!(sets, ["Legs", "Arms", "Spine", "Head", "Run"]);
    let timeline = project.performance.timeline;
    assert_eq!((timeline.frames, timeline.fps), (25, 25));
    let keys: Vec<usize> = project
        .performance
        .layers()
        .map(|(_, l)| match &l.source {
            LayerSource::Keys(curve) => curve.keys.len(),
            LayerSource::Path(_) => 0,
        })
        .collect();
    assert_eq!(keys, [4, 4, 4]);
    assert_eq!(opened.warnings, ["migrated from project version 2 to 5; saving writes version 5"]);
    assert_eq!(project.bindings, esk_core::bindings::BindingTable::default(), "none before v3");
}

const V4_FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/project_v4.esk.json");

#[test]
fn the_v4_fixture_written_by_session_13s_code_keeps_its_locators_in_their_joint_frames() {
    // Written by `esk new --character RobotExpressive.glb --suggest` at project version 4 (its
    // legs' poles are two locators): the file the curve manipulators' bump migrates
    // from. It opens beside a copy of the character, which stays in ../shared/data.
    let test = "the_v4_fixture_keeps_its_locators";
    let Some(data) = crate::testdata::data_dir(test) else { return };
    let dir = scratch("v4-fixture");
    std::fs::copy(V4_FIXTURE, dir.join("robot.esk.json")).expect("fixture");
    std::fs::copy(data.join("gltf/RobotExpressive.glb"), dir.join("RobotExpressive.glb"))
        .expect("character");
    let text = std::fs::read_to_string(V4_FIXTURE).expect("fixture");
    assert!(text.contains("\"version\": 4"), "a version-4 file");
    let opened = project::open(&dir.join("robot.esk.json")).expect("a v4 file opens");
    assert_eq!(opened.file_version, 4);
    assert_eq!(opened.warnings, ["migrated from project version 4 to 5; saving writes version 5"]);
    let setup = &opened.project.setup;
    let locators: Vec<(&str, esk_core::SpaceAxes)> = setup
        .manipulators()
        .filter_map(|(_, m)| match m.kind {
            ManipulatorKind::Locator { axes, .. } => Some((m.name.as_str(), axes)),
            _ => None,
        })
        .collect();
    let joint = esk_core::SpaceAxes::Joint;
    assert_eq!(locators, [("PoleTarget.L_pole", joint), ("PoleTarget.R_pole", joint)]);
    assert_eq!(setup.sets().count(), 9);
    // Saved again, it is version 5 and reads back the same.
    let saved = dir.join("saved.esk.json");
    project::save(&saved, &opened.project).expect("save");
    let text = std::fs::read_to_string(&saved).expect("saved");
    assert!(text.contains("\"version\": 5") && text.contains("\"axes\": \"Joint\""));
}

const V3_FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/project_v3.esk.json");

#[test]
fn the_v3_fixture_written_by_session_11s_code_holds_the_running_man_and_its_bindings() {
    // Written by `esk demo running-man --project`, then `esk bindings P two-sticks` and
    // `esk bindings P release Head --return-s 0.3`, at project version 3: the file the banks'
    // version bump migrates from.
    let text = std::fs::read_to_string(V3_FIXTURE).expect("fixture");
    assert!(text.contains("\"version\": 3"), "a version-3 file");
    let opened = project::open(Path::new(V3_FIXTURE)).expect("a v3 file opens");
    assert_eq!(opened.file_version, 3);
    let project = &opened.project;
    let sets: Vec<&str> = project.setup.sets().map(|(_, s)| s.name.as_str()).collect();
    assert_eq!(sets, ["Legs", "Arms", "Spine", "Head", "Run"]);
    let table = &project.bindings;
    let sources: Vec<String> = table.bindings.iter().map(|b| b.source.to_string()).collect();
    assert_eq!(
        sources,
        ["left_x", "left_y", "left_trigger", "right_x", "right_y", "right_trigger"]
            .map(|s| format!("gamepad:{s}"))
    );
    let head = project.setup.set_by_controller("Head").expect("head");
    let run = project.setup.set_by_controller("Run").expect("run");
    assert_eq!(table.controllers(), [head, run], "the first two top controllers");
    assert_eq!(table.release.len(), 1);
    assert_eq!(table.release[0].controller, head);
    assert!(matches!(
        table.release[0].on_release,
        esk_core::bindings::OnRelease::Return { duration_s, .. } if (duration_s - 0.3).abs() < 1e-15
    ));
    assert_eq!(opened.warnings, ["migrated from project version 3 to 5; saving writes version 5"]);
    // Version 4 puts every set of an older file in one bank and leaves the bank lane empty.
    let banks: Vec<&str> = project.setup.banks().map(|(_, b)| b.name.as_str()).collect();
    assert_eq!(banks, [esk_core::FIRST_BANK_NAME]);
    assert!(project.setup.sets().all(|(_, s)| s.bank == esk_core::BankId(0)));
    assert!(project.performance.bank_switches().is_empty());
}

#[test]
fn floats_survive_a_save_bit_for_bit() {
    let dir = scratch("floats");
    let path = dir.join("floats.esk.json");
    let mut project = iguana_project();
    let awkward =
        [0.1 + 0.2, 1e-300, 5e-324, std::f64::consts::PI, -1.0 / 3.0, 123_456_789.123_456_79];
    let positions: Vec<DVec3> = awkward.windows(3).map(|w| DVec3::new(w[0], w[1], w[2])).collect();
    let head = project.setup.set_by_controller("Head").expect("head");
    let source = LayerSource::Path(RecordedPath { start_frame: 0.0, positions: positions.clone() });
    project.performance.layer_add(Layer::new("awkward", head, source, LayerMode::Replace)).unwrap();
    project::save(&path, &project).expect("save");
    let opened = project::open(&path).expect("open");
    let (_, layer) = opened.project.performance.layers().next().expect("layer");
    let LayerSource::Path(read) = &layer.source else { panic!("a take") };
    for (a, b) in read.positions.iter().zip(&positions) {
        for (x, y) in a.to_array().iter().zip(b.to_array()) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
    assert_eq!(opened.project, project);
    // Number arrays sit on one line each.
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("[0.30000000000000004, 1e-300, 5e-324]"), "inline arrays");
}

fn assert_refused_and_untouched(path: &Path, expect: impl Fn(&ProjectFileError) -> bool) {
    let before = std::fs::read(path).expect("read");
    let error = project::open(path).expect_err("must not open");
    assert!(expect(&error), "unexpected error: {error}");
    assert!(error.to_string().contains(&path.display().to_string()), "names the file: {error}");
    let save = project::save(path, &iguana_project());
    assert!(save.is_err(), "saving over {} must be refused", path.display());
    assert_eq!(std::fs::read(path).expect("read"), before, "never overwritten");
}

#[test]
fn corrupt_foreign_and_newer_files_give_clear_errors_and_are_never_overwritten() {
    let dir = scratch("corrupt");
    let good = project::to_json(&iguana_project());

    let truncated = dir.join("truncated.esk.json");
    std::fs::write(&truncated, &good[..good.len() / 2]).unwrap();
    assert_refused_and_untouched(
        &truncated,
        |e| matches!(e, ProjectFileError::Json { line, .. } if *line > 1),
    );

    let foreign = dir.join("foreign.esk.json");
    std::fs::write(&foreign, r#"{"asset": {"version": "2.0"}}"#).unwrap();
    assert_refused_and_untouched(&foreign, |e| matches!(e, ProjectFileError::NotAProject { .. }));

    let newer = dir.join("newer.esk.json");
    let current = format!("\"version\": {}", PROJECT_VERSION);
    assert!(good.contains(&current));
    std::fs::write(&newer, good.replacen(&current, "\"version\": 99", 1)).unwrap();
    assert_refused_and_untouched(&newer, |e| {
        matches!(e, ProjectFileError::Newer { version: 99, .. })
    });

    // Well-formed JSON that does not fit the character: a manipulator on joint 999.
    let bad_joint = dir.join("bad_joint.esk.json");
    let broken = good.replacen("\"joint\": 0,", "\"joint\": 999,", 1);
    assert_ne!(broken, good);
    std::fs::write(&bad_joint, broken).unwrap();
    let error = project::open(&bad_joint).expect_err("invalid");
    assert!(error.to_string().contains("manipulator 0 (\"pelvis\")"), "{error}");

    // A type error names line and column.
    let wrong_type = dir.join("wrong_type.esk.json");
    std::fs::write(&wrong_type, good.replacen("\"fps\": 30", "\"fps\": \"thirty\"", 1)).unwrap();
    let error = project::open(&wrong_type).expect_err("wrong type");
    assert!(
        matches!(error, ProjectFileError::Json { line, column, .. } if line > 1 && column > 1),
        "{error}"
    );
}

#[test]
fn layers_of_missing_sets_are_reported() {
    let dir = scratch("orphan");
    let path = dir.join("orphan.esk.json");
    let mut project = iguana_project();
    let source = LayerSource::Path(RecordedPath { start_frame: 0.0, positions: vec![DVec3::ZERO] });
    project
        .performance
        .layer_add(Layer::new("lost", SetId(42), source, LayerMode::Replace))
        .unwrap();
    std::fs::write(&path, project::to_json(&project)).unwrap();
    let error = project::open(&path).expect_err("orphan layer");
    assert!(error.to_string().contains("layer 0 moves set 42"), "{error}");
}

#[test]
fn a_character_file_is_checked_by_sha256() {
    let test = "a_character_file_is_checked_by_sha256";
    let Some(data) = crate::testdata::data_dir(test) else { return };
    let dir = scratch("sha");
    let character = dir.join("RiggedSimple.glb");
    std::fs::copy(data.join("gltf/RiggedSimple.glb"), &character).expect("copy");
    let bytes = std::fs::read(&character).unwrap();
    // The manifest's own SHA-256 and node count, computed by whoever packed the data.
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data.join("manifest.json")).unwrap()).unwrap();
    let facts = &manifest["files"]["gltf/RiggedSimple.glb"];
    assert_eq!(project::sha256_hex(&bytes), facts["sha256"].as_str().unwrap());
    let source = CharacterSource::File {
        file: "RiggedSimple.glb".into(),
        sha256: project::sha256_hex(&bytes),
    };
    let project = Project::new(source, esk_core::Setup::new(), Timeline::default()).unwrap();
    let path = dir.join("rigged.esk.json");
    project::save(&path, &project).expect("save");
    let opened = project::open(&path).expect("open");
    let nodes = facts["inspection"]["nodes"].as_u64().unwrap() as usize;
    assert_eq!(opened.character.skeleton.len(), nodes, "the whole node tree");
    // The character changes behind the project's back.
    let mut changed = bytes;
    let last = changed.len() - 1;
    changed[last] ^= 0x20;
    std::fs::write(&character, changed).unwrap();
    let error = project::open(&path).expect_err("changed character");
    assert!(matches!(error, ProjectFileError::CharacterChanged { .. }), "{error}");
}

fn settings(controller: SetId) -> TakeSettings {
    TakeSettings {
        controller,
        speed: 1.0,
        start_frame: 0.0,
        loop_range: None,
        punch: None,
        mode: None,
        smoothing: Smoothing::None,
        fps: 30,
        name: "journaled".into(),
    }
}

#[test]
fn the_journal_keeps_flushed_samples_skips_a_torn_tail_and_retires_on_save() {
    let dir = scratch("journal");
    let path = dir.join("j.esk.json");
    let project = iguana_project();
    let sha = project::save(&path, &project).expect("save");
    let head = project.setup.set_by_controller("Head").unwrap();
    let mut journal = Journal::open(&path, &sha).expect("journal");
    let mut take = Take { settings: settings(head), samples: Vec::new() };
    journal.begin(&take.settings, 0.0).unwrap();
    // 100 samples at 60 Hz of event time: flushed every 0.5 s, so after sample k the journal
    // holds every sample up to the last flush.
    let mut flushed = 0;
    for k in 0..100 {
        let wall = k as f64 / 60.0;
        take.samples.push(TakeSample {
            cycle: 0,
            frame: wall * 30.0,
            local: DVec3::splat(k as f64),
        });
        if journal.record(&take, wall, false).unwrap() {
            flushed = take.samples.len();
        }
        let on_disk = read_journal(&journal_path(&path)).unwrap().expect("journal exists");
        assert_eq!(on_disk.takes[0].samples.len(), flushed);
        let lag_s = wall - (flushed as f64 - 1.0) / 60.0;
        assert!(lag_s <= 0.5 + 1e-9, "{lag_s} s unflushed at sample {k}");
    }
    // A torn last line (killed mid-write) is skipped, not an error.
    let journal_file = journal_path(&path);
    let mut text = std::fs::read_to_string(&journal_file).unwrap();
    text.push_str("{\"samples\":[{\"cycle\":0,\"fra");
    std::fs::write(&journal_file, text).unwrap();
    let opened = project::open(&path).expect("open with journal");
    assert_eq!(opened.recovered.len(), 1);
    assert_eq!(opened.recovered[0].samples, take.samples[..flushed]);
    // Saving retires the journal.
    project::save(&path, &opened.project).unwrap();
    assert!(!journal_file.exists());
    // A journal whose base is an older save is ignored with a warning.
    Journal::open(&path, "0000").unwrap();
    let opened = project::open(&path).expect("open");
    assert!(opened.recovered.is_empty());
    assert!(opened.warnings.iter().any(|w| w.contains("earlier save")), "{:?}", opened.warnings);
}

/// IK handles written before `axes` existed keep turning with their space joint; the built-in
/// iguana's planted legs (model axes) save and reopen as such.
#[test]
fn ik_space_axes_default_for_old_files_and_round_trip() {
    use esk_core::{ManipulatorKind, SpaceAxes};
    let axes = |project: &Project| -> Vec<(String, SpaceAxes)> {
        project
            .setup
            .manipulators()
            .filter_map(|(_, m)| match m.kind {
                ManipulatorKind::Ik(ik) => Some((m.name.clone(), ik.axes)),
                _ => None,
            })
            .collect()
    };
    let text = std::fs::read_to_string(V1_FIXTURE).expect("fixture");
    assert!(!text.contains("\"axes\""), "the fixture predates the field");
    let old = project::open(Path::new(V1_FIXTURE)).expect("opens");
    let old_axes = axes(&old.project);
    assert_eq!(old_axes.len(), 5, "four legs and the tail");
    assert!(old_axes.iter().all(|(_, a)| *a == SpaceAxes::Joint), "{old_axes:?}");

    let dir = scratch("axes");
    let path = dir.join("iguana.esk.json");
    let fresh = iguana_project();
    project::save(&path, &fresh).expect("save");
    let reopened = project::open(&path).expect("reopen");
    let planted: Vec<String> = axes(&reopened.project)
        .into_iter()
        .filter(|(_, a)| *a == SpaceAxes::Model)
        .map(|(n, _)| n)
        .collect();
    assert_eq!(planted.len(), 4, "the four legs: {planted:?}");
    assert!(planted.iter().all(|n| n.contains("leg")));
    assert_eq!(reopened.project, fresh);
}

#[test]
fn a_banked_project_with_its_lane_and_contacts_round_trips_bit_exactly() {
    let dir = scratch("banked");
    let path = dir.join("story.esk.json");
    let (_, project) = esk_creatures::Demo::Story.build();
    assert_eq!(project.setup.banks().count(), 4);
    assert!(!project.performance.bank_switches().is_empty());
    assert!(!project.performance.contacts().tracks.is_empty());
    project::save(&path, &project).expect("save");
    let bytes = std::fs::read(&path).expect("read");
    let opened = project::open(&path).expect("open");
    assert!(opened.warnings.is_empty(), "{:?}", opened.warnings);
    assert_eq!(opened.project, project);
    project::save(&path, &opened.project).expect("save again");
    assert_eq!(std::fs::read(&path).expect("read"), bytes, "the same bytes");
    // A switch to a bank the file does not have is named.
    let text = String::from_utf8(bytes).expect("utf-8");
    let broken = text.replacen(
        "\"bank\": 1,\n        \"half_life_s\"",
        "\"bank\": 9,\n        \"half_life_s\"",
        1,
    );
    assert_ne!(broken, text, "the lane's first switch");
    std::fs::write(&path, broken).expect("write");
    let error = project::open(&path).expect_err("refused");
    assert!(error.to_string().contains("bank switch 0 names bank 9"), "{error}");
}
