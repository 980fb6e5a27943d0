//! One target per reader. Each takes arbitrary bytes, runs the reader the way `esk` and the
//! studio do (and what they do next with a success: skeleton, motion, validation, compile),
//! and panics only for a bug: a reader's own panic, or a glTF panic its guard caught.

use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;

use esk_core::{Character, CharacterSource, PassSettings, Session};
use esk_creatures::Creature;
use esk_io::{Asf, Bvh, EventScript, GltfScene, Motion, Script};

/// Between the ASF and the AMC part of an [`Target::AsfAmc`] input.
pub const AMC_SPLIT: &[u8] = b"\n%%esk-amc%%\n";

/// A reader under test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Target {
    /// A `.gltf` (JSON) file: scene, skeleton, skin.
    GltfJson,
    /// A `.glb` file: the same through the binary container.
    Glb,
    /// A BVH file, and the motion made from it.
    Bvh,
    /// An ASF skeleton, then (after [`AMC_SPLIT`]) an AMC motion on it.
    AsfAmc,
    /// A project file: parsed, migrated, validated against its built-in character, compiled.
    Project,
    /// A take journal.
    Journal,
    /// A record script (`esk record --script`).
    Script,
    /// An event script (`esk record --events`): parsed, resolved against the iguana demo,
    /// driven event by event.
    Events,
    /// A glTF document's JSON carrying the live sets (`ESK_spatial_keyframes`): loaded by
    /// `esk_runtime`, then evaluated in every bank at rest and with its controllers moved.
    Runtime,
}

impl Target {
    /// Every target.
    pub const ALL: [Self; 9] = [
        Self::GltfJson,
        Self::Glb,
        Self::Bvh,
        Self::AsfAmc,
        Self::Project,
        Self::Journal,
        Self::Script,
        Self::Events,
        Self::Runtime,
    ];

    /// The name on the command line and of its corpus folder.
    pub fn name(self) -> &'static str {
        match self {
            Self::GltfJson => "gltf",
            Self::Glb => "glb",
            Self::Bvh => "bvh",
            Self::AsfAmc => "asf_amc",
            Self::Project => "project",
            Self::Journal => "journal",
            Self::Script => "script",
            Self::Events => "events",
            Self::Runtime => "runtime",
        }
    }

    /// The target called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Runs one input. Returns whether the reader accepted it; panics on a bug.
    pub fn run(self, data: &[u8]) -> bool {
        match self {
            Self::GltfJson => gltf(data, Path::new("fuzz.gltf")),
            Self::Glb => gltf(data, Path::new("fuzz.glb")),
            Self::Bvh => match Bvh::parse(data) {
                Ok(bvh) => {
                    let motion = Motion::from_bvh(&bvh);
                    let _ = (bvh.skeleton(), motion.frames());
                    true
                }
                Err(error) => said(&error),
            },
            Self::AsfAmc => asf_amc(data),
            Self::Project => project(data),
            Self::Journal => {
                match esk_io::project::parse_journal(data, Path::new("fuzz.journal")) {
                    Ok(_) => true,
                    Err(error) => said(&error),
                }
            }
            Self::Script => match Script::parse(data, Path::new("fuzz.json")) {
                Ok(_) => true,
                Err(error) => said(&error),
            },
            Self::Events => events(data),
            Self::Runtime => runtime(data),
        }
    }
}

/// A refusal must say something (and formatting it must not panic).
fn said(error: &dyn std::error::Error) -> bool {
    assert!(!error.to_string().trim().is_empty(), "an error without a message: {error:?}");
    false
}

fn runtime(data: &[u8]) -> bool {
    let document: serde_json::Value = match serde_json::from_slice(data) {
        Ok(document) => document,
        Err(error) => return said(&error),
    };
    let program = match esk_runtime::load_gltf_json(&document) {
        Ok(program) => program,
        Err(error) => return said(&error),
    };
    let mut buffers = program.buffers();
    for bank in 0..program.banks() {
        for step in [0.0, 0.1, -0.3] {
            let input: Vec<glam::DVec3> =
                program.rest_input().into_iter().map(|x| x + glam::DVec3::splat(step)).collect();
            program.evaluate_bank(bank, &input, &mut buffers);
        }
    }
    true
}

fn gltf(data: &[u8], path: &Path) -> bool {
    match GltfScene::parse(data, path) {
        Ok(scene) => {
            let _ = scene.skeleton();
            true
        }
        Err(error) => {
            let message = error.to_string();
            // The guard turned a panic inside the reader into this error: still a bug.
            assert!(
                !message.contains("could not validate"),
                "glTF guard caught a panic: {message}"
            );
            said(&error)
        }
    }
}

fn asf_amc(data: &[u8]) -> bool {
    let split = data.windows(AMC_SPLIT.len()).position(|w| w == AMC_SPLIT);
    let (asf, amc) = match split {
        Some(at) => (&data[..at], Some(&data[at + AMC_SPLIT.len()..])),
        None => (data, None),
    };
    let asf = match Asf::parse(asf) {
        Ok(asf) => asf,
        Err(error) => return said(&error),
    };
    let _ = asf.skeleton();
    let Some(amc) = amc else { return true };
    match asf.parse_amc(amc) {
        Ok(amc) => {
            let motion = Motion::from_asf_amc(&asf, &amc, 1.0 / 120.0);
            let _ = motion.frames();
            true
        }
        Err(error) => said(&error),
    }
}

/// The built-in characters, generated once.
fn builtin(name: &str) -> Option<&'static Character> {
    static CHARACTERS: OnceLock<HashMap<&'static str, Character>> = OnceLock::new();
    CHARACTERS
        .get_or_init(|| {
            Creature::ALL.into_iter().map(|c| (c.name(), c.build().character)).collect()
        })
        .get(name)
}

fn project(data: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(data) else { return false };
    let path = Path::new("fuzz.esk.json");
    let project = match esk_io::project::parse(text, path) {
        Ok((project, _, _)) => project,
        Err(error) => return said(&error),
    };
    // A character file would be read from disk; the built-in ones are the same every run.
    let CharacterSource::Builtin { builtin: name, .. } = &project.character else { return true };
    let Some(character) = builtin(name) else { return false };
    if let Err(error) = project.validate(character) {
        return said(&error);
    }
    match Session::new(project, character.clone()) {
        Ok(mut session) => {
            session.evaluate_at(0.0);
            true
        }
        Err(error) => said(&error),
    }
}

/// The iguana demo's session, made once (a pass starts from where its controllers are).
fn iguana() -> &'static Session {
    static SESSION: OnceLock<Session> = OnceLock::new();
    SESSION.get_or_init(|| {
        let (character, project) = esk_creatures::Demo::Iguana.build();
        Session::new(project, character).expect("the demo compiles")
    })
}

fn events(data: &[u8]) -> bool {
    let path = Path::new("fuzz.events.json");
    let script = match EventScript::parse(data, path) {
        Ok(script) => script,
        Err(error) => return said(&error),
    };
    let mut session = iguana().clone();
    let project = session.project();
    let table = match script.binding_table(&project.setup, &project.performance, path) {
        Ok(Some(table)) => table,
        Ok(None) => return true,
        Err(error) => return said(&error),
    };
    let settings = PassSettings::at(script.start_frame, script.speed);
    let mut drive =
        match session.start_bindings_pass(&table, &settings, script.camera.as_ref(), 0.0) {
            Ok(pass) => pass.drive,
            Err(error) => return said(&error),
        };
    for event in &script.events {
        if let Err(error) = drive.event(event) {
            return said(&error);
        }
        if let Err(error) = session.drive(event.t, &drive) {
            return said(&error);
        }
    }
    true
}
