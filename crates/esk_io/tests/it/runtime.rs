//! The runtime extension end to end: every demo written with its live sets
//! (`ESK_spatial_keyframes`), validator-clean, read back by `esk_runtime` from the file's bytes
//! alone and evaluating as esk's evaluator does; a damaged extension refused with its JSON path
//! while the baked clip still reads; and the conformance set in `docs/runtime/conformance/`.

use std::path::{Path, PathBuf};

use esk_core::bake::bake;
use esk_core::{Evaluator, Session};
use esk_creatures::Demo;
use esk_creatures::demos::{Tail, crawling_iguana_with};
use esk_io::GltfScene;
use esk_io::export::{ExportOptions, Format, encode};
use esk_runtime::{LoadError, Program, load_glb};
use glam::{DAffine3, DVec3};
use serde_json::{Value, json};

use crate::testdata;

fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("runtime-{test}"));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// What the runtime tests cover: every demo, and the iguana with its curve tail (#21).
#[derive(Debug, Clone, Copy)]
enum Subject {
    Demo(Demo),
    CurveTail,
}

impl Subject {
    fn all() -> Vec<Self> {
        Demo::ALL.into_iter().map(Self::Demo).chain([Self::CurveTail]).collect()
    }

    fn name(self) -> &'static str {
        match self {
            Self::Demo(demo) => demo.name(),
            Self::CurveTail => "iguana-curve-tail",
        }
    }

    fn build(self) -> (esk_core::Character, esk_core::Project) {
        match self {
            Self::Demo(demo) => demo.build(),
            Self::CurveTail => crawling_iguana_with(Tail::Curve),
        }
    }

    fn seed(self) -> u64 {
        match self {
            Self::Demo(demo) => demo as u64,
            Self::CurveTail => 64,
        }
    }
}

/// A demo baked over a few frames (the clip is the fallback; the extension is under test) and
/// written as a `.glb` with its live sets.
fn written(demo: Subject) -> (Session, Vec<u8>) {
    let (character, project) = demo.build();
    let session = Session::new(project, character).expect("session");
    let project = session.project();
    let mut timeline = project.performance.timeline;
    timeline.frames = timeline.frames.min(3);
    let baked = bake(session.evaluator(), session.playback(), &project.setup, &timeline, 1, |_| {});
    let exported = encode(
        session.character(),
        &project.character,
        &baked,
        &ExportOptions::default(),
        Format::Glb,
        demo.name(),
        None,
        Some(session.evaluator().program()),
    )
    .expect("encode");
    (session, exported.bytes)
}

/// A small deterministic generator (xorshift), uniform in [−1, 1).
struct Scatter(u64);

impl Scatter {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn vec3(&mut self, half_width: f64) -> DVec3 {
        DVec3::new(self.next(), self.next(), self.next()) * half_width
    }
}

/// Scattered inputs: top controllers within ±half the character's size of rest on each axis,
/// driven ones offset by up to a tenth of it.
fn scattered(program: &Program, size: f64, count: usize, seed: u64) -> Vec<Vec<DVec3>> {
    let mut scatter = Scatter(seed);
    let rest = program.rest_input();
    (0..count)
        .map(|_| {
            rest.iter()
                .enumerate()
                .map(|(slot, r)| {
                    let half = if program.is_top(slot) { 0.5 * size } else { 0.1 * size };
                    *r + scatter.vec3(half)
                })
                .collect()
        })
        .collect()
}

fn largest_difference(a: &[DAffine3], b: &[DAffine3]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(a, b)| {
            let (a, b) = (a.to_cols_array(), b.to_cols_array());
            (0..12).map(move |i| (a[i] - b[i]).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn every_demo_runs_from_its_file_as_esk_evaluates_it() {
    let dir = scratch("demos");
    for demo in Subject::all() {
        let (session, bytes) = written(demo);
        let glb = dir.join(format!("{}.glb", demo.name()));
        std::fs::write(&glb, &bytes).expect("write");
        if let Some(report) = testdata::validate_gltf("runtime", &glb) {
            let report: Value = serde_json::from_str(&report).expect("json");
            assert_eq!(
                (report["errors"].as_u64(), report["warnings"].as_u64()),
                (Some(0), Some(0)),
                "{}: {report}",
                demo.name()
            );
        }
        let scene = GltfScene::parse(&bytes, &glb).expect("the file reads as glTF");
        assert_eq!(scene.clips.len(), 1, "{}: the baked clip stays", demo.name());
        let document = esk_runtime::read_glb_json(&bytes).expect("json chunk");
        assert!(
            document["extensionsUsed"]
                .as_array()
                .unwrap()
                .contains(&json!("ESK_spatial_keyframes"))
        );
        assert!(document.get("extensionsRequired").is_none(), "{}: never required", demo.name());

        let program = load_glb(&bytes).expect("the extension loads");
        let evaluator: &Evaluator = session.evaluator();
        let size = session.character().rest_extent();
        let nodes: Vec<&str> = document["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n["name"].as_str().unwrap_or(""))
            .collect();
        for joint in program.skeleton().joints() {
            let node = program.nodes()[joint.index()].expect("bound");
            assert_eq!(
                nodes[node],
                program.skeleton().name(joint),
                "{}: node binding",
                demo.name()
            );
        }
        let (mut ours, mut theirs) = (program.buffers(), evaluator.buffers());
        let mut worst: f64 = 0.0;
        let mut identical = 0;
        let inputs = scattered(&program, size, 10_000, 0x5eed + demo.seed());
        for (n, input) in inputs.iter().enumerate() {
            let bank = n % program.banks();
            program.evaluate_bank(bank, input, &mut ours);
            evaluator.evaluate_bank(bank, input, &mut theirs);
            let difference = largest_difference(&ours.model_from_joint, &theirs.model_from_joint);
            worst = worst.max(difference);
            identical += usize::from(difference == 0.0);
            assert!(ours.model_from_joint.iter().all(|m| m.is_finite()), "{}", demo.name());
        }
        assert!(worst <= 1e-12 * size, "{}: {worst:e} from esk at size {size}", demo.name());
        eprintln!(
            "{}: {} of {} scattered inputs bit for bit, largest difference {worst:e}",
            demo.name(),
            identical,
            inputs.len()
        );
    }
}

/// The JSON chunk of `bytes` replaced by `document`, the binary chunk kept.
fn with_json(bytes: &[u8], document: &Value) -> Vec<u8> {
    let length = u32::from_le_bytes(bytes[12..16].try_into().expect("a glb header")) as usize;
    let bin = &bytes[20 + length..];
    let mut json = serde_json::to_vec(document).expect("JSON");
    json.resize(json.len().next_multiple_of(4), b' ');
    let total = 12 + 8 + json.len() + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(bin);
    out
}

#[test]
fn a_damaged_extension_is_refused_by_path_and_the_clip_still_plays() {
    let (_, bytes) = written(Subject::Demo(Demo::Iguana));
    let document = esk_runtime::read_glb_json(&bytes).unwrap();
    let root = "extensions.ESK_spatial_keyframes";
    let damage = |edit: &dyn Fn(&mut Value)| {
        let mut damaged = document.clone();
        edit(&mut damaged["extensions"]["ESK_spatial_keyframes"]);
        let file = with_json(&bytes, &damaged);
        let scene = GltfScene::parse(&file, Path::new("damaged.glb")).expect("still glTF");
        assert_eq!(scene.clips.len(), 1, "the baked clip is the fallback");
        match load_glb(&file) {
            Err(LoadError::Format(error)) => error.to_string(),
            other => panic!("expected a format error, got {other:?}"),
        }
    };
    let message = damage(&|e| e["version"] = json!("2.0"));
    assert!(message.starts_with(&format!("{root}.version: major version 2")), "{message}");
    let message = damage(&|e| {
        e["sets"][0]["rbf"]["coefficients"].as_array_mut().unwrap().pop();
    });
    // The iguana's "Left legs": 4 markers, the constant and 2 tail axes, 6 channels.
    assert_eq!(
        message,
        format!("{root}.sets[0].rbf.coefficients: 41 coefficients for 7 rows of 6 channels")
    );
    let message = damage(&|e| e["sets"][1]["rbf"]["widths"][0] = json!(-1.0));
    assert!(message.starts_with(&format!("{root}.sets[1].rbf.widths: ")), "{message}");
    let message = damage(&|e| e["joints"][3]["node"] = json!(10_000));
    assert!(message.starts_with(&format!("{root}.joints[3].node: node 10000")), "{message}");
    let message = damage(&|e| e["banks"][0]["order"].as_array_mut().unwrap().truncate(2));
    assert!(message.contains("is in no bank's order"), "{message}");
    let message = damage(&|e| e["manipulators"][2]["rest"]["rotation"] = json!("no"));
    assert!(message.starts_with(&format!("{root}.manipulators[2].rest.rotation")), "{message}");
    let message = damage(&|e| {
        let pose = &mut e["sets"][0]["outputs"]["pose"][0];
        pose["translation"][1] = json!({ "interpolated": 99 });
    });
    assert!(
        message.starts_with(&format!("{root}.sets[0].outputs.pose[0].translation[1]: column 99")),
        "{message}"
    );
    let mut without = document.clone();
    without.as_object_mut().unwrap().remove("extensions");
    assert_eq!(load_glb(&with_json(&bytes, &without)).unwrap_err(), LoadError::NoExtension);
    assert!(matches!(load_glb(b"not a glb"), Err(LoadError::Container(_))));
}

/// `docs/runtime/conformance/`: per demo, its skeleton with the extension (`DEMO.glb`: nodes
/// are the joints in order) and cases (`DEMO.json`: bank, input, every joint's expected model
/// matrix as 12 numbers, columns x, y, z then translation). A third-party player loads the glb,
/// evaluates each case and compares within the file's tolerance. Rewritten with
/// `ESK_UPDATE_CONFORMANCE=1`; otherwise both the committed files and esk itself must agree
/// with them.
#[test]
fn the_conformance_set_is_current_and_the_runtime_passes_it() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/runtime/conformance");
    let update = std::env::var_os("ESK_UPDATE_CONFORMANCE").is_some();
    for demo in Subject::all() {
        let (character, project) = demo.build();
        let session = Session::new(project, character).expect("session");
        let evaluator = session.evaluator();
        let size = session.character().rest_extent();
        let glb = dir.join(format!("{}.glb", demo.name()));
        let cases_path = dir.join(format!("{}.json", demo.name()));
        if update {
            std::fs::create_dir_all(&dir).expect("conformance dir");
            let skeleton = &session.character().skeleton;
            let mut program = evaluator.program().clone();
            program.set_nodes(skeleton.joints().map(|j| Some(j.index())).collect());
            let mut root_extensions = serde_json::Map::new();
            root_extensions.insert(
                esk_runtime::EXTENSION_NAME.to_owned(),
                serde_json::to_value(program.data()).expect("data"),
            );
            let scene = GltfScene {
                file: format!("{}.glb", demo.name()),
                generator: None,
                version: "2.0".into(),
                extensions_used: Vec::new(),
                root_extensions,
                nodes: esk_io::GltfNode::from_skeleton(skeleton),
                skins: Vec::new(),
                meshes: Vec::new(),
                clips: Vec::new(),
                look: esk_io::GltfLook::default(),
            };
            std::fs::write(&glb, esk_io::write_scene_glb(&scene).0).expect("write glb");
            let mut inputs = vec![evaluator.rest_input()];
            inputs.extend(scattered(evaluator.program(), size, 3, 0xc0f + demo.seed()));
            let cases = cases(evaluator, &inputs, "model_from_joint", |m| json!(m.to_cols_array()));
            let file = json!({
                "demo": demo.name(),
                "size": size,
                "tolerance": 1e-6 * size,
                "cases": cases,
            });
            std::fs::write(&cases_path, serde_json::to_string(&file).expect("json") + "\n")
                .expect("write cases");
        }
        let program = load_glb(&std::fs::read(&glb).expect("committed glb")).expect("loads");
        let file: Value =
            serde_json::from_slice(&std::fs::read(&cases_path).expect("committed cases"))
                .expect("json");
        let (mut ours, mut esk) = (program.buffers(), evaluator.buffers());
        for (n, case) in file["cases"].as_array().expect("cases").iter().enumerate() {
            let bank = case["bank"].as_u64().expect("bank") as usize;
            let input: Vec<DVec3> = serde_json::from_value(case["input"].clone()).expect("input");
            let expected: Vec<[f64; 12]> =
                serde_json::from_value(case["model_from_joint"].clone()).expect("matrices");
            let expected: Vec<DAffine3> = expected.iter().map(DAffine3::from_cols_array).collect();
            program.evaluate_bank(bank, &input, &mut ours);
            evaluator.evaluate_bank(bank, &input, &mut esk);
            let stale = largest_difference(&esk.model_from_joint, &expected);
            assert!(
                stale <= 1e-12 * size,
                "{} case {n}: esk now differs by {stale:e}; rerun with ESK_UPDATE_CONFORMANCE=1",
                demo.name()
            );
            let off = largest_difference(&ours.model_from_joint, &expected);
            assert!(off <= 1e-12 * size, "{} case {n}: the runtime is off by {off:e}", demo.name());
        }
    }
}

/// Each input evaluated by esk, banks in turn: `{ bank, input, KEY: [joint(m) per joint] }`.
fn cases(
    evaluator: &Evaluator,
    inputs: &[Vec<DVec3>],
    key: &str,
    joint: impl Fn(&DAffine3) -> Value,
) -> Vec<Value> {
    let mut buffers = evaluator.buffers();
    let mut cases = Vec::with_capacity(inputs.len());
    for (n, input) in inputs.iter().enumerate() {
        let bank = n % evaluator.banks();
        evaluator.evaluate_bank(bank, input, &mut buffers);
        let joints: Vec<Value> = buffers.model_from_joint.iter().map(&joint).collect();
        cases.push(json!({ "bank": bank, "input": input, key: joints }));
    }
    cases
}

/// Writes, per demo, the `.glb` esk writes with its live sets and 1,000 scattered inputs with
/// every joint's model-space position as esk evaluates them: the three.js player's expected
/// values (not committed).
fn write_expected_values(dir: &Path) {
    std::fs::create_dir_all(dir).expect("expected-values dir");
    for demo in Subject::all() {
        let (session, bytes) = written(demo);
        std::fs::write(dir.join(format!("{}.glb", demo.name())), &bytes).expect("write glb");
        let evaluator = session.evaluator();
        let size = session.character().rest_extent();
        let inputs = scattered(evaluator.program(), size, 1_000, 0xbeef + demo.seed());
        let cases = cases(evaluator, &inputs, "positions", |m| json!(m.translation));
        let file =
            json!({ "demo": demo.name(), "size": size, "tolerance": 1e-6 * size, "cases": cases });
        std::fs::write(dir.join(format!("{}.json", demo.name())), file.to_string())
            .expect("write cases");
    }
}

/// The story's live sets switching banks mid-motion as a player does it (the output's last
/// two frames against the new bank's at the same inputs, `esk_runtime::inertialize`), frame
/// by frame: the three.js player's expected values for `setBank(…, { halfLife })`.
fn write_switch_values(dir: &Path) {
    use esk_runtime::inertialize::Inertialization;
    let (character, project) = Demo::Story.build();
    let session = Session::new(project, character).expect("story");
    let program = session.evaluator().program();
    let size = session.character().rest_extent();
    let (dt, half_life, switch_frame, from, to) = (1.0 / 30.0, 0.15, 20usize, 1usize, 2usize);
    let rest = program.rest_input();
    let input_at = |f: usize| -> Vec<DVec3> {
        let t = f as f64 * dt;
        rest.iter()
            .enumerate()
            .map(|(slot, r)| {
                if program.is_top(slot) {
                    *r + 0.1 * size * DVec3::new((3.0 * t).sin(), 0.0, (2.0 * t).cos() - 1.0)
                } else {
                    *r
                }
            })
            .collect()
    };
    let mut buffers = program.buffers();
    let mut shown: Vec<(Vec<DVec3>, Vec<esk_runtime::ManipulatorValue>)> = Vec::new();
    let mut blend: Option<Inertialization> = None;
    let mut frames = Vec::new();
    for f in 0..40 {
        let input = input_at(f);
        if f == switch_frame {
            let (before, last) = (&shown[f - 2], &shown[f - 1]);
            let mut scratch = program.buffers();
            program.evaluate_values(to, &last.0, &mut scratch);
            let new_last = scratch.values.clone();
            program.evaluate_values(to, &before.0, &mut scratch);
            let old = [last.1.as_slice(), before.1.as_slice()];
            blend = Some(Inertialization::begin(old, [&new_last, &scratch.values], dt, half_life));
        }
        let bank = if f < switch_frame { from } else { to };
        program.evaluate_values(bank, &input, &mut buffers);
        if let Some(blend) = &blend {
            blend.apply((f + 1 - switch_frame) as f64 * dt, &mut buffers.values);
        }
        program.pose_from_values(&mut buffers);
        let positions: Vec<DVec3> =
            buffers.model_from_joint.iter().map(|m| m.translation).collect();
        frames.push(json!({ "input": input, "positions": positions }));
        shown.push((input, buffers.values.clone()));
    }
    let file = json!({
        "size": size, "tolerance": 1e-6 * size, "dt": dt, "half_life": half_life,
        "switch_frame": switch_frame, "from": from, "to": to, "frames": frames,
    });
    std::fs::write(dir.join("story-switch.json"), file.to_string()).expect("write switch");
}

/// The three.js player (`runtime/three`, its packages installed by `.ci/run` with npm) run by
/// Node's test runner against the values esk writes here: every demo within 1e-6 × size on
/// 1,000 inputs, the conformance set, the schema, the fallback, and the example page in
/// headless Chromium. Skipped (a failure with `ESK_REQUIRE_RUNTIME_PLAYER=1`) without node or
/// the packages.
#[test]
fn the_three_js_player_matches_esk_in_node_and_a_browser() {
    let player = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../runtime/three");
    if !player.join("node_modules/three").is_dir() {
        let why = "no three.js packages (cd runtime/three && npm ci)";
        testdata::skip("the_three_js_player", why, "ESK_REQUIRE_RUNTIME_PLAYER");
        return;
    }
    let dir = scratch("expected");
    write_expected_values(&dir);
    write_switch_values(&dir);
    let tests: Vec<PathBuf> = std::fs::read_dir(player.join("test"))
        .expect("runtime/three/test")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".test.mjs"))
        .collect();
    let output = std::process::Command::new("node")
        .current_dir(&player)
        .args(["--test", "--test-concurrency=1"])
        .args(&tests)
        .env("ESK_RUNTIME_EXPECTED_DIR", &dir)
        .env("ESK_REQUIRE_RUNTIME_EXPECTED", "1")
        .output()
        .expect("node runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    for line in stdout.lines().filter(|l| l.starts_with("# ") && !l.starts_with("# Subtest")) {
        eprintln!("{line}");
    }
    assert!(
        output.status.success(),
        "node --test failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
