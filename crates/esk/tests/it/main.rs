//! The `esk` binary end to end.

#[path = "../../../../support/testdata.rs"]
mod testdata;

mod bake;
mod banks;
mod corpus;
mod imitate;
mod record;
mod suggest;

use std::process::Command;

pub fn esk() -> Command {
    Command::new(env!("CARGO_BIN_EXE_esk"))
}

/// A fresh folder for `group`'s `test` under the target's test scratch space.
pub fn scratch(group: &str, test: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{group}-{test}"));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Runs `command`, which must succeed; its standard output.
pub fn run(command: &mut Command) -> String {
    let output = command.output().expect("run esk");
    assert!(
        output.status.success(),
        "{command:?} failed:\n{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// Built with `--no-default-features`, `esk studio` refuses with the way to get it back
/// (`.ci/run` runs this with `cargo test -p esk --no-default-features --test it`).
#[cfg(not(feature = "studio"))]
#[test]
fn studio_without_the_feature_says_how_to_rebuild() {
    let output = esk().arg("studio").output().expect("run esk");
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        stderr.trim_end(),
        "esk studio: this esk was built without the studio; rebuild with the default features \
         (`cargo install --path crates/esk`, or `--features studio`)"
    );
}

#[test]
fn demo_iguana_writes_every_manipulator_channel_for_700_frames() {
    let dir = std::env::temp_dir().join(format!("esk-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let csv = dir.join("iguana.csv");
    let glb = dir.join("iguana.glb");
    let output = esk()
        .args(["demo", "iguana", "--csv"])
        .arg(&csv)
        .arg("--out")
        .arg(&glb)
        .output()
        .expect("run esk");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header.len(), 2 + 13 * 6, "frame, time and 6 channels for each of 13 manipulators");
    assert!(header.contains(&"tail_ik.tx") && header.contains(&"l_front_leg_ik.rz_deg"));
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|v| v.parse::<f64>().expect("number")).collect()).collect();
    assert_eq!(rows.len(), 700);
    assert!(rows.iter().flatten().all(|v| v.is_finite()));
    // The performance moves things: the front-left foot's height varies over the take.
    let column = header.iter().position(|h| *h == "l_front_leg_ik.ty").expect("column");
    let (lo, hi) = rows.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
        (lo.min(r[column]), hi.max(r[column]))
    });
    assert!(hi - lo > 0.03, "foot height range {lo}..{hi}");
    // The character with its baked crawl: validator-clean, 700 frames at 30 fps on the
    // 32-joint iguana and its skinned body.
    if let Some(report) = testdata::validate_gltf("demo glb", &glb) {
        let report: serde_json::Value = serde_json::from_str(&report).expect("json");
        assert_eq!(
            (report["errors"].as_u64(), report["warnings"].as_u64()),
            (Some(0), Some(0)),
            "{report}"
        );
    }
    let scene = esk_io::GltfScene::read(&glb).expect("glb");
    assert_eq!((scene.nodes.len(), scene.meshes.len(), scene.skins.len()), (33, 1, 1));
    let last = scene.clips[0].channels[0].times.last().copied().expect("keys");
    assert!((f64::from(last) - 699.0 / 30.0).abs() < 1e-4);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn unknown_demo_and_bad_path_fail_with_a_message() {
    let output = esk().args(["demo", "dragon", "--csv", "/tmp/never.csv"]).output().expect("run");
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("unknown demo"));
    let output =
        esk().args(["demo", "iguana", "--csv", "/nonexistent-dir/x.csv"]).output().expect("run");
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("/nonexistent-dir/x.csv"));
}

#[cfg(feature = "studio")]
#[test]
fn studio_without_a_display_says_why_and_fails_cleanly() {
    // CI has no display: the studio reports it instead of panicking. (The UI itself is tested
    // headlessly with egui_kittest in esk_studio.)
    let output = esk()
        .arg("studio")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("run");
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("esk studio: the window could not open"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let output = esk().args(["studio", "/nonexistent/p.esk.json"]).output().expect("run");
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("/nonexistent/p.esk.json"));
}

#[test]
fn inspect_json_reports_the_manifest_facts_of_a_bvh() {
    let Some(dir) = testdata::data_dir("inspect_json_reports_the_manifest_facts_of_a_bvh") else {
        return;
    };
    let file = dir.join("bvh/cmu_02_01_walk.bvh");
    let output = esk().arg("inspect").arg(&file).arg("--json").output().expect("run");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let ours: serde_json::Value = serde_json::from_slice(&output.stdout).expect("json");
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("manifest.json")).expect("manifest"),
    )
    .expect("json");
    let expected = &manifest["files"]["bvh/cmu_02_01_walk.bvh"]["inspection"];
    for key in ["joints", "end_sites", "frames", "joint_names", "joint_parents", "root_channels"] {
        assert_eq!(ours[key], expected[key], "{key}");
    }
    let output = esk().arg("inspect").arg(dir.join("SOURCES.md")).output().expect("run");
    assert!(
        !output.status.success() && String::from_utf8_lossy(&output.stderr).contains("SOURCES.md")
    );
}

#[test]
fn convert_amc_to_bvh_agrees_with_cmus_own_conversion() {
    use esk_io::{Bvh, BvhImportOptions};
    use esk_rig::{Transform, local_to_model, rotation_angle_between};
    let Some(dir) = testdata::data_dir("convert_amc_to_bvh_agrees_with_cmus_own_conversion") else {
        return;
    };
    let out = std::env::temp_dir().join(format!("esk-convert-{}.bvh", std::process::id()));
    let output = esk()
        .arg("convert")
        .arg(dir.join("cmu_asfamc/02_03.amc"))
        .arg(&out)
        .args(["--rotation-order", "zxy", "--precision", "8"])
        .output()
        .expect("run");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let ours = Bvh::read(&out, &BvhImportOptions::default()).expect("ours");
    let cmu =
        Bvh::read(&dir.join("bvh/cmu_02_03_run.bvh"), &BvhImportOptions::default()).expect("cmu");
    assert_eq!(ours.frames, cmu.frames);
    let pose = |bvh: &Bvh, frame: usize| {
        let skeleton = bvh.skeleton();
        let mut locals = vec![Transform::IDENTITY; skeleton.len()];
        bvh.local_pose(frame, &mut locals);
        let mut model = vec![glam::DAffine3::IDENTITY; skeleton.len()];
        local_to_model(&skeleton, &locals, &mut model);
        (skeleton, model)
    };
    let mut worst = 0.0f64;
    for frame in (0..cmu.frames).step_by(7) {
        let (ours_skeleton, ours_model) = pose(&ours, frame);
        let (cmu_skeleton, cmu_model) = pose(&cmu, frame);
        for joint in cmu_skeleton.joints() {
            let name = cmu_skeleton.name(joint);
            let mine = ours_skeleton.find(if name == "hip" { "root" } else { name }).expect(name);
            let rotation = |m: &glam::DAffine3| glam::DQuat::from_mat3(&esk_rig::rigid(m).matrix3);
            let angle = rotation_angle_between(
                rotation(&ours_model[mine.index()]),
                rotation(&cmu_model[joint.index()]),
            );
            worst = worst.max(angle.to_degrees());
        }
        let foot = |s: &esk_rig::Skeleton, m: &[glam::DAffine3]| {
            m[s.find("lfoot").expect("foot").index()].translation
        };
        assert!(foot(&ours_skeleton, &ours_model).distance(foot(&cmu_skeleton, &cmu_model)) < 1e-3);
    }
    assert!(worst < 1e-3, "global rotations differ by {worst}°");
    std::fs::remove_file(&out).ok();
}

#[test]
fn inspect_reads_gltf_and_asf_amc() {
    let Some(dir) = testdata::data_dir("inspect_reads_gltf_and_asf_amc") else { return };
    let output =
        esk().arg("inspect").arg(dir.join("gltf/Fox.glb")).arg("--json").output().expect("run");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let ours: serde_json::Value = serde_json::from_slice(&output.stdout).expect("json");
    assert_eq!(ours["nodes"], 26);
    assert_eq!(ours["animations"][2]["name"], "Run");
    assert_eq!(ours["animations"][2]["keyframe_counts"][0], 25);
    let output = esk()
        .arg("inspect")
        .arg(dir.join("cmu_asfamc/02_01.amc"))
        .arg("--json")
        .output()
        .expect("run");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let ours: serde_json::Value = serde_json::from_slice(&output.stdout).expect("json");
    assert_eq!((ours["bones"].as_u64(), ours["frames"].as_u64()), (Some(30), Some(343)));
}

#[test]
fn convert_bvh_to_a_validator_clean_glb() {
    let Some(dir) = testdata::data_dir("convert_bvh_to_a_validator_clean_glb") else { return };
    let out = std::env::temp_dir().join(format!("esk-convert-{}.glb", std::process::id()));
    let output = esk()
        .arg("convert")
        .arg(dir.join("bvh/cmu_02_03_run.bvh"))
        .arg(&out)
        .args(["--frame-time", "0.0083333333"])
        .output()
        .expect("run");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    if let Some(report) = testdata::validate_gltf("convert_bvh_to_a_validator_clean_glb", &out) {
        let report: serde_json::Value = serde_json::from_str(&report).expect("json");
        assert_eq!(
            (report["errors"].as_u64(), report["warnings"].as_u64()),
            (Some(0), Some(0)),
            "{report}"
        );
    }
    let scene = esk_io::GltfScene::read(&out).expect("reads back");
    assert_eq!(scene.nodes.len(), 31);
    let end = scene.clips[0].channels[0].times.last().copied().expect("keys");
    assert!((f64::from(end) - 172.0 / 120.0).abs() < 1e-4, "120 fps timing kept: {end}");
    std::fs::remove_file(&out).ok();
}

#[test]
fn characters_lists_and_exports_the_built_ins() {
    let output = esk().arg("characters").output().expect("run");
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    for name in ["humanoid", "iguana", "fish", "mouse"] {
        assert!(text.contains(name), "{text}");
    }
    let out = std::env::temp_dir().join(format!("esk-fish-{}.glb", std::process::id()));
    let output = esk().args(["characters", "export", "fish"]).arg(&out).output().expect("run");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    if let Some(report) = testdata::validate_gltf("characters export", &out) {
        let report: serde_json::Value = serde_json::from_str(&report).expect("json");
        assert_eq!(
            (report["errors"].as_u64(), report["warnings"].as_u64()),
            (Some(0), Some(0)),
            "{report}"
        );
    }
    let scene = esk_io::GltfScene::read(&out).expect("glb");
    assert!(scene.nodes.iter().any(|n| n.name == "tail_fin"));
    // The skinned body came along: 3-10k vertices bound to the fish's 11 joints.
    let body = &scene.meshes[0].primitives[0];
    assert!((3000..=10_000).contains(&body.positions.len()));
    assert_eq!(scene.skins[0].joints.len(), 11);
    assert!(body.influences.as_ref().is_some_and(|i| i.len() == body.positions.len()));
    std::fs::remove_file(&out).ok();
    let output = esk().args(["characters", "export", "dragon", "x.glb"]).output().expect("run");
    assert!(!output.status.success() && String::from_utf8_lossy(&output.stderr).contains("dragon"));
}
