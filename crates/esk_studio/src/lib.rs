//! `esk studio`: the interactive editor, a thin egui layer over [`esk_core::Session`] (DESIGN
//! §5, §8). Every edit goes through the session's history. Panels (`panels/`) draw over a
//! read-only context and write actions that [`Studio`] applies after drawing. The viewport
//! (`viewport.rs`) renders the skinned body through egui-wgpu (offscreen colour + depth,
//! blitted into egui) under the painter's skeleton, controllers and handles; Perform mode
//! drags controllers live or records layers, Design mode builds manipulators, sets and
//! markers; curves, export and autosave sit beside.

mod action;
mod app;
mod autosave;
pub mod body;
mod clip_pose;
mod ctx;
mod devices;
mod edits;
mod export;
pub mod gizmo;
mod gpu;
mod keymap;
mod live;
mod look;
mod open;
mod panels;
mod state;
pub mod view;
mod viewport;

use std::path::{Path, PathBuf};

pub use app::{Mode, Studio};
pub use autosave::{
    AUTOSAVE_INTERVAL_S, RECOVERY_DIR_ENV, autosave_path, default_recovery_dir, recovery_copies,
};
pub use body::Body;
use esk_core::{CharacterSource, Performance, Project, Session, Setup, Timeline};
use esk_creatures::{Creature, Demo, GENERATOR_VERSION};
pub use gpu::clip_from_world;

/// Why the studio could not start.
#[derive(Debug, thiserror::Error)]
pub enum StudioError {
    #[error(transparent)]
    Project(#[from] esk_io::project::ProjectFileError),
    #[error(transparent)]
    Session(#[from] esk_core::SessionError),
    #[error(transparent)]
    Character(#[from] esk_io::project::CharacterFileError),
    #[error(transparent)]
    Setup(#[from] esk_core::SetupError),
    #[error(transparent)]
    Layer(#[from] esk_core::performance::LayerError),
    #[error("the window could not open: {0}")]
    Window(String),
}

fn is_character_file(path: &Path) -> bool {
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    matches!(extension.as_deref(), Some("glb" | "gltf" | "bvh"))
}

/// The studio on a project file (journaled takes folded in), on a character file (`.glb`,
/// `.gltf`, `.bvh`: a new project saved beside it as `<name>.esk.json`), or on the
/// crawling-iguana demo.
pub fn studio_for(path: Option<&Path>) -> Result<Studio, StudioError> {
    match path {
        Some(path) if is_character_file(path) => {
            let bytes = std::fs::read(path).map_err(|error| {
                esk_io::project::CharacterFileError::Io { path: path.to_owned(), error }
            })?;
            let character = esk_io::project::character_from_file(path, &bytes)?;
            let file = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_owned();
            let project = Project {
                character: CharacterSource::File {
                    file,
                    sha256: esk_io::project::sha256_hex(&bytes),
                },
                setup: Setup::new(),
                performance: Performance::new(Timeline::default())?,
                bindings: Default::default(),
            };
            let dir = project_dir(path);
            let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("character");
            let save_as: PathBuf = dir.join(format!("{stem}.esk.json"));
            let body =
                Body::for_project(&project, &dir, &character.skeleton, &character.rest_model);
            let rig = esk_io::project::rig_pose(Some(path), &character);
            let mut studio = Studio::new(Session::new(project, character)?, Some(save_as), body);
            studio.document.rig = rig;
            Ok(studio)
        }
        Some(path) => {
            let (session, body, rig) = open_project(path)?;
            let mut studio = Studio::new(session, Some(path.to_owned()), body);
            studio.document.rig = rig;
            Ok(studio)
        }
        None => Ok(studio_for_demo(Demo::Iguana)?),
    }
}

/// The studio on a built-in demo project (unsaved until given a path).
pub fn studio_for_demo(demo: Demo) -> Result<Studio, StudioError> {
    let (character, project) = demo.build();
    let body =
        Body::for_project(&project, Path::new("."), &character.skeleton, &character.rest_model);
    Ok(Studio::new(Session::new(project, character)?, None, body))
}

/// The studio on a recovery copy an earlier run left (its journaled takes folded in): still a
/// document without a file, kept in the same copy until it is saved.
pub fn studio_for_recovery(copy: &Path) -> Result<Studio, StudioError> {
    let (session, body, rig) = open_project(copy)?;
    let mut studio = Studio::new(session, None, body);
    studio.document.rig = rig;
    studio.document.autosave.recover_into(project_dir(copy), Some(copy.to_owned()));
    studio.mark_unsaved();
    Ok(studio)
}

/// The studio on a built-in creature with its default manipulators and no sets: a blank
/// page for rigging and set design.
pub fn studio_for_creature(creature: Creature) -> Result<Studio, StudioError> {
    let built = creature.build();
    let mut setup = Setup::new();
    for manipulator in built.manipulators {
        setup.manipulator_add(&built.character.skeleton, manipulator)?;
    }
    let project = Project {
        character: CharacterSource::Builtin {
            builtin: creature.name().to_owned(),
            generator_version: GENERATOR_VERSION,
        },
        setup,
        performance: Performance::new(Timeline::default())?,
        bindings: Default::default(),
    };
    let character = built.character;
    let body = Some(Body::builtin(creature, &character.rest_model));
    Ok(Studio::new(Session::new(project, character)?, None, body))
}

/// The pose a project's rig is measured in, and its joints.
type RigPose = (Vec<glam::DAffine3>, Vec<bool>);

/// A project file as a session (its journaled takes folded in), its character's body, and the
/// pose its rig is measured in (a character file's bind pose).
fn open_project(path: &Path) -> Result<(Session, Option<Body>, RigPose), StudioError> {
    let opened = esk_io::project::open(path)?;
    let body = Body::for_project(
        &opened.project,
        &project_dir(path),
        &opened.character.skeleton,
        &opened.character.rest_model,
    );
    let file = match &opened.project.character {
        CharacterSource::File { file, .. } => Some(project_dir(path).join(file)),
        CharacterSource::Builtin { .. } => None,
    };
    let rig = esk_io::project::rig_pose(file.as_deref(), &opened.character);
    let mut session = Session::new(opened.project, opened.character)?;
    let passes = opened.recovered_passes.into_iter().zip(&opened.recovered_weights);
    for ((pass, weights), switches) in passes.zip(&opened.recovered_switches) {
        session.add_pass(&opened.recovered[pass], weights, switches)?;
    }
    Ok((session, body, rig))
}

fn project_dir(path: &Path) -> PathBuf {
    path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_owned()
}

/// Opens the studio window (blocking until it closes). Unsaved work of a document without a
/// file is kept in [`default_recovery_dir`] and offered back on the next start.
pub fn run(path: Option<&Path>) -> Result<(), StudioError> {
    let mut studio = studio_for(path)?;
    if let Some(dir) = default_recovery_dir() {
        studio = studio.with_recovery_dir(dir);
    }
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 860.0])
            .with_title("esk studio"),
        ..Default::default()
    };
    eframe::run_native("esk studio", options, Box::new(|cc| Ok(Box::new(studio.with_renderer(cc)))))
        .map_err(|e| StudioError::Window(e.to_string()))
}
