//! `esk suggest`: the JSON fields, the same answer twice, and a plain reading.

use crate::esk;

fn suggest_json(what: &str) -> serde_json::Value {
    let output = esk().args(["suggest", what, "--json"]).output().expect("run esk");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).expect("JSON")
}

#[test]
fn suggest_json_names_the_foxs_pairs_plane_manipulators_and_sets_and_repeats_itself() {
    let Some(data) = crate::testdata::data_dir("esk suggest") else { return };
    let fox = data.join("gltf/Fox.glb");
    let fox = fox.to_str().expect("a path");
    let json = suggest_json(fox);
    let pairs = json["pairs"].as_array().expect("pairs");
    assert_eq!(pairs.len(), 7);
    assert!(pairs.contains(&serde_json::json!(["b_LeftHand_011", "b_RightHand_08"])));
    let normal: Vec<f64> = json["plane"]["normal"]
        .as_array()
        .expect("normal")
        .iter()
        .filter_map(|v| v.as_f64())
        .collect();
    assert!(normal[0] > 0.9999, "the Fox mirrors across x: {normal:?}");
    assert_eq!(json["plane"]["point"].as_array().map(Vec::len), Some(3));
    assert_eq!(json["plane"]["from"], "names");
    let manipulators = json["manipulators"].as_array().expect("manipulators");
    let leg = manipulators.iter().find(|m| m["name"] == "b_LeftHand_011_ik").expect("a front leg");
    assert_eq!(leg["kind"]["ik"]["start"], "b_LeftUpperArm_09");
    assert_eq!(leg["kind"]["ik"]["planted"], true);
    let sets = json["sets"].as_array().expect("sets");
    let pair = sets.iter().find(|s| s["name"] == "Hand pair").expect("a synchronizing set");
    assert_eq!(pair["kind"], "synchronizing");
    assert_eq!(pair["members"], serde_json::json!(["Left Hand", "Right Hand"]));
    assert!(
        manipulators
            .iter()
            .chain(sets)
            .all(|item| item["reason"].as_str().is_some_and(|r| !r.is_empty()))
    );
    // Deterministic: the same text again.
    assert_eq!(suggest_json(fox), json);
}

#[test]
fn suggest_reads_a_built_in_creature_and_prints_why() {
    let output = esk().args(["suggest", "humanoid"]).output().expect("run esk");
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("8 joint pairs by their side words"), "{text}");
    assert!(text.contains("two-bone IK over l_upperarm → l_hand"), "{text}");
    assert!(text.contains("Hand pair"), "{text}");
}

#[test]
fn new_with_suggest_sets_the_fox_up_in_one_go() {
    let Some(data) = crate::testdata::data_dir("esk new --suggest") else { return };
    let dir = std::env::temp_dir().join(format!("esk-suggest-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::copy(data.join("gltf/Fox.glb"), dir.join("Fox.glb")).expect("copied");
    let project = dir.join("fox.esk.json");
    let output = esk()
        .args(["new"])
        .arg(&project)
        .arg("--character")
        .arg(dir.join("Fox.glb"))
        .arg("--suggest")
        .output()
        .expect("run esk");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let opened = esk_io::project::open(&project).expect("opens");
    let setup = &opened.project.setup;
    let names: Vec<&str> = setup.sets().map(|(_, s)| s.name.as_str()).collect();
    let proposed = suggest_json(dir.join("Fox.glb").to_str().expect("a path"));
    let wanted: Vec<&str> = proposed["sets"]
        .as_array()
        .expect("sets")
        .iter()
        .filter_map(|s| s["name"].as_str())
        .collect();
    assert_eq!(names, wanted, "the project holds the proposal's sets");
    let pair = setup.set_by_name("Foot pair").expect("the hind legs' pair");
    let body = setup.set_by_name("Body").expect("the top set");
    assert!(setup.is_top(body) && setup.parent(pair) == Some(body));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn setup_mirror_makes_the_right_leg_from_the_left_and_saves() {
    let dir = std::env::temp_dir().join(format!("esk-mirror-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("legs.esk.json");
    // A humanoid project with a left-leg set of two markers.
    let built = esk_creatures::Creature::Humanoid.build();
    let mut setup = esk_core::Setup::new();
    for m in built.manipulators {
        setup.manipulator_add(&built.character.skeleton, m).expect("defaults");
    }
    let leg = setup.manipulator_by_name("l_leg_ik").expect("left leg");
    let at = glam::DVec3::new(0.3, 0.5, 0.2);
    let set = setup.set_add_individual(&built.character, "Left leg", vec![leg], at).expect("set");
    let rest = setup
        .manipulator(leg)
        .expect("leg")
        .rest_value(&built.character.skeleton, &built.character.rest_model);
    for k in 0..2 {
        let mut value = rest;
        value.translation.z += 0.1 * k as f64;
        let marker = esk_core::Marker {
            position: at + glam::DVec3::X * 0.1 * k as f64,
            outputs: esk_core::MarkerOutputs::Pose(vec![value]),
        };
        setup.marker_add(set, marker).expect("marker");
    }
    let project = esk_core::Project::new(
        esk_core::CharacterSource::Builtin {
            builtin: "humanoid".into(),
            generator_version: esk_creatures::GENERATOR_VERSION,
        },
        setup,
        esk_core::Timeline::default(),
    )
    .expect("project");
    esk_io::project::save(&path, &project).expect("saved");
    let output =
        esk().args(["setup"]).arg(&path).args(["mirror", "Left leg"]).output().expect("run esk");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("mirrored \"Left leg\" as \"Right leg\"; saved"), "{stderr}");
    let opened = esk_io::project::open(&path).expect("opens");
    let right = opened.project.setup.set_by_name("Right leg").expect("the mirrored set");
    assert_eq!(opened.project.setup.set(right).expect("set").markers.len(), 2);
    // A set that is not there is refused by name, and the file stays as it was.
    let saved = std::fs::read(&path).expect("read");
    let output =
        esk().args(["setup"]).arg(&path).args(["mirror", "No such set"]).output().expect("run esk");
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("no set \"No such set\""));
    assert_eq!(std::fs::read(&path).expect("read"), saved);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn setup_rename_set_renames_the_suggested_top_set_and_refuses_a_taken_name() {
    let dir = std::env::temp_dir().join(format!("esk-rename-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let project = dir.join("run.esk.json");
    let run = |args: &[&str]| esk().arg("setup").arg(&project).args(args).output().expect("esk");
    let made = esk()
        .arg("new")
        .arg(&project)
        .args(["--builtin", "humanoid", "--suggest"])
        .output()
        .expect("run esk");
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let renamed = run(&["rename-set", "Body", "Run"]);
    assert!(renamed.status.success(), "{}", String::from_utf8_lossy(&renamed.stderr));
    let setup = esk_io::project::open(&project).expect("opens").project.setup;
    let top = setup.set_by_name("Run").expect("renamed");
    assert_eq!(setup.set(top).expect("set").controller_name, "Run", "the controller follows");
    assert!(setup.set_by_name("Body").is_none());
    // A taken name is refused, naming it, and the file is left as it was.
    let before = std::fs::read(&project).expect("read");
    let taken = run(&["rename-set", "Run", "Head"]);
    assert!(!taken.status.success());
    let message = String::from_utf8_lossy(&taken.stderr);
    assert!(message.contains("already called \"Head\""), "{message}");
    assert_eq!(std::fs::read(&project).expect("read"), before);
    let missing = run(&["rename-set", "Nope", "X"]);
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no set \"Nope\""));
    std::fs::remove_dir_all(&dir).ok();
}
