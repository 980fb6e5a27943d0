//! Seeds for each target, made at run time (nothing from the data folder is copied into the
//! repository): real files from `../shared/data` cut to at most [`SEED_MAX_BYTES`] where they
//! stay well formed (BVH and AMC keep their first frames, the frame count patched), rest-pose
//! `.glb` files of the BVH skeletons written by esk's own exporter, the built-in demos'
//! project files and live sets, a journal written by [`esk_io::project::Journal`] and a record
//! script.
use std::path::Path;

use esk_core::recorder::{Take, TakeSample, TakeSettings};
use esk_core::{Performance, SetId};
use esk_creatures::Demo;
use esk_io::{Bvh, Motion};
use glam::DVec3;

use crate::targets::{AMC_SPLIT, Target};

/// The largest seed, bytes: small inputs keep AFL++ fast and its mutations meaningful.
pub const SEED_MAX_BYTES: usize = 16 * 1024;

/// The seeds of `target`, named; the real files come from `data` (`None` or missing files
/// leave only the generated seeds).
pub fn seeds(target: Target, data: Option<&Path>) -> Vec<(String, Vec<u8>)> {
    let read = |relative: &str| data.and_then(|d| std::fs::read(d.join(relative)).ok());
    let mut out: Vec<(String, Vec<u8>)> = Vec::new();
    match target {
        Target::GltfJson => {
            out.extend(read("gltf/SimpleSkin.gltf").map(|b| ("SimpleSkin.gltf".into(), b)));
            for name in GLB_FILES {
                if let Some(json) = read(&format!("gltf/{name}")).as_deref().and_then(glb_json) {
                    out.push((format!("{name}.json"), json.to_vec()));
                }
            }
        }
        Target::Glb => {
            for name in GLB_FILES {
                out.extend(read(&format!("gltf/{name}")).map(|b| (name.to_string(), b)));
            }
            // esk's own exporter: each BVH skeleton at rest (with frames they pass 16 kB).
            for name in BVH_FILES {
                let Some(cut) = read(&format!("bvh/{name}")).as_deref().and_then(|b| cut_bvh(b, 1))
                else {
                    continue;
                };
                let Ok(bvh) = Bvh::parse(&cut) else { continue };
                let mut motion = Motion::from_bvh(&bvh);
                motion.locals.clear();
                out.push((format!("{name}-rest.glb"), esk_io::write_glb(&motion, "clip")));
            }
        }
        Target::Bvh => {
            for name in BVH_FILES {
                if let Some(cut) =
                    read(&format!("bvh/{name}")).as_deref().and_then(|b| cut_bvh(b, 64))
                {
                    out.push((name.to_string(), cut));
                }
            }
        }
        Target::AsfAmc => {
            if let Some(asf) = read("cmu_asfamc/02.asf") {
                out.push(("02.asf".into(), asf.clone()));
                for name in ["02_01.amc", "02_03.amc"] {
                    let Some(amc) = read(&format!("cmu_asfamc/{name}")) else { continue };
                    let room = SEED_MAX_BYTES.saturating_sub(asf.len() + AMC_SPLIT.len());
                    let mut joined = asf.clone();
                    joined.extend_from_slice(AMC_SPLIT);
                    joined.extend_from_slice(cut_amc(&amc, room));
                    out.push((format!("02.asf+{name}"), joined));
                }
            }
        }
        Target::Project => {
            // The demos, and their setups alone (the recorded takes make most too big).
            for demo in Demo::ALL {
                let (_, mut project) = demo.build();
                let json = esk_io::project::to_json(&project).into_bytes();
                out.push((format!("{}.esk.json", demo.name()), json));
                if let Ok(empty) = Performance::new(project.performance.timeline) {
                    project.performance = empty;
                    let json = esk_io::project::to_json(&project).into_bytes();
                    out.push((format!("{}-setup.esk.json", demo.name()), json));
                }
            }
        }
        Target::Journal => out.push(("take.journal".into(), journal())),
        Target::Script => out.push(("drags.json".into(), SCRIPT.as_bytes().to_vec())),
        Target::Events => out.push(("sticks.json".into(), EVENTS.as_bytes().to_vec())),
        Target::Runtime => {
            // The demos' live sets, in a document whose nodes are their joints.
            for demo in Demo::ALL {
                let (character, project) = demo.build();
                let Ok(evaluator) = esk_core::Evaluator::new(&character, &project.setup) else {
                    continue;
                };
                let mut program = evaluator.program().clone();
                let joints = character.skeleton.len();
                program.set_nodes((0..joints).map(Some).collect());
                let document = serde_json::json!({
                    "asset": { "version": "2.0" },
                    "nodes": vec![serde_json::json!({}); joints],
                    "extensions": { esk_runtime::EXTENSION_NAME: program.data() },
                });
                let json = serde_json::to_vec(&document).expect("JSON");
                out.push((format!("{}.gltf", demo.name()), json));
            }
        }
    }
    out.retain(|(_, bytes)| bytes.len() <= SEED_MAX_BYTES);
    out
}

const GLB_FILES: [&str; 4] =
    ["RiggedSimple.glb", "Fox.glb", "CesiumMan.glb", "RobotExpressive.glb"];
const BVH_FILES: [&str; 3] = ["cmu_02_01_walk.bvh", "cmu_02_03_run.bvh", "pirouette.bvh"];

/// The JSON chunk of a `.glb`.
fn glb_json(glb: &[u8]) -> Option<&[u8]> {
    let length = u32::from_le_bytes(glb.get(12..16)?.try_into().ok()?) as usize;
    (glb.get(16..20)? == b"JSON").then_some(())?;
    glb.get(20..20 + length)
}

/// The header and at most `frames` frames that fit the seed size, `Frames:` patched.
fn cut_bvh(bvh: &[u8], frames: usize) -> Option<Vec<u8>> {
    let text = std::str::from_utf8(bvh).ok()?;
    let time = text.find("Frame Time:")?;
    let body = time + text[time..].find('\n')? + 1;
    let (header, lines) = text.split_at(body);
    let frames_at = header.find("Frames:")?;
    let frames_end = frames_at + header[frames_at..].find('\n')?;
    let mut kept = Vec::new();
    let mut size = header.len();
    for line in lines.lines().take(frames) {
        if size + line.len() + 1 > SEED_MAX_BYTES - 16 {
            break;
        }
        size += line.len() + 1;
        kept.push(line);
    }
    let header = format!("{}Frames: {}{}", &header[..frames_at], kept.len(), &header[frames_end..]);
    Some(format!("{header}{}\n", kept.join("\n")).into_bytes())
}

/// The AMC's header and as many whole frames as fit in `room` bytes.
fn cut_amc(amc: &[u8], room: usize) -> &[u8] {
    // A frame starts at a line holding only its number; cut before the first that does not fit.
    let mut end = 0;
    let mut at = 0;
    while at < amc.len() {
        let line_end = amc[at..].iter().position(|&b| b == b'\n').map_or(amc.len(), |p| at + p + 1);
        let line = amc[at..line_end].trim_ascii();
        if !line.is_empty() && line.iter().all(u8::is_ascii_digit) {
            if at > room {
                break;
            }
            end = at;
        }
        at = line_end;
    }
    if at >= amc.len() && amc.len() <= room {
        end = amc.len();
    }
    &amc[..end]
}

/// A journal with one take of a few samples, written by the studio's own journal writer.
fn journal() -> Vec<u8> {
    let dir = std::env::temp_dir().join(format!("esk-fuzz-seed-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let project = dir.join("seed.esk.json");
    let settings = TakeSettings {
        controller: SetId(2),
        speed: 0.5,
        start_frame: 12.0,
        loop_range: None,
        punch: None,
        mode: None,
        smoothing: Default::default(),
        fps: 30,
        name: "seed take".into(),
    };
    let samples = (0..12)
        .map(|k| TakeSample {
            cycle: 0,
            frame: 12.0 + 0.5 * k as f64,
            local: DVec3::new(0.01 * k as f64, 0.2, -0.03 * k as f64),
        })
        .collect();
    let take = Take { settings: settings.clone(), samples };
    let written = esk_io::project::Journal::open(&project, "00ff").and_then(|mut journal| {
        journal.begin(&settings, 0.0)?;
        journal.record(&take, 1.0, true)
    });
    let bytes =
        written.ok().and_then(|_| std::fs::read(esk_io::project::journal_path(&project)).ok());
    let _ = std::fs::remove_dir_all(&dir);
    bytes.unwrap_or_default()
}

const SCRIPT: &str = r#"{
  "camera": {
    "eye": [1.2, 0.8, 1.5], "target": [0.0, 0.2, 0.0], "up": [0.0, 1.0, 0.0],
    "fov_y_deg": 40.0, "viewport_px": [1280.0, 720.0]
  },
  "takes": [
    { "controller": "Crawling", "speed": 0.5, "drag_px": [[0.0, 0.0, 0.0], [0.5, 40.0, -10.0], [1.0, 80.0, 5.0]] },
    { "controller": "Head", "name": "nod", "speed": 1.0, "start_frame": 10, "loop_range": [10, 40],
      "punch": [12, 30], "mode": "Additive", "smoothing": { "kind": "gaussian", "sigma_frames": 2.0 },
      "drag_px": [[0.0, 0.0, 0.0], [0.25, 0.0, 20.0], [0.5, 0.0, -20.0]] }
  ]
}"#;

const EVENTS: &str = r#"{
  "speed": 0.5, "start_frame": 0,
  "camera": {
    "eye": [1.2, 0.8, 1.5], "target": [0.0, 0.2, 0.0], "up": [0.0, 1.0, 0.0],
    "fov_y_deg": 40.0, "viewport_px": [1280.0, 720.0]
  },
  "bindings": [
    { "source": "gamepad:left_x", "controller": "Crawling", "axis": "x", "scale": 0.2, "exponent": 2 },
    { "source": "gamepad:right_y", "controller": "Head", "axis": "y", "mode": "rate", "scale": 0.5,
      "dead_zone": 0.1, "invert": true },
    { "source_x": "gamepad:right_x", "source_y": "key:w", "controller": "Tail", "axis": "view_plane" },
    { "source": "gamepad:left_trigger", "controller": "Mouth", "axis": "view_ray", "scale": -0.25 },
    { "source": "gamepad:right_trigger", "axis": "weight", "layer": 0, "scale": -1 }
  ],
  "release": [ { "controller": "Head", "on_release": { "return": { "to": "pass_start", "duration_s": 0.3 } } },
               { "controller": "Tail", "on_release": { "return": { "to": { "marker": 1 }, "duration_s": 0.2 } } } ],
  "duration_s": 2.0,
  "events": [
    { "t": 0.0, "source": "gamepad:left_x", "value": 0.0 },
    { "t": 0.1, "source": "gamepad:right_y", "value": 0.6 },
    { "t": 0.2, "source": "gamepad:right_x", "value": -0.5 },
    { "t": 0.3, "source": "key:w", "value": 1 },
    { "t": 0.5, "source": "gamepad:left_trigger", "value": 0.8 },
    { "t": 0.6, "source": "gamepad:right_trigger", "value": 0.4 },
    { "t": 1.2, "source": "gamepad:right_y", "value": 0.0 },
    { "t": 1.5, "source": "key:w", "value": 0 }
  ]
}"#;
