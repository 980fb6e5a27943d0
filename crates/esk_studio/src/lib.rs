//! `esk studio`: the interactive editor, a thin egui layer over [`esk_core::Session`] (DESIGN
//! §5, §8). Every edit goes through the session's history; the viewport drags controllers live
//! or, armed, records a layer through the same recorder and journal as `esk record`.
//!
//! This first slice draws the skeleton, controllers and markers with egui's painter; the
//! skinned wgpu viewport, pose mode, set design and the curves panel follow.

mod app;
pub mod view;

use std::path::Path;

pub use app::Studio;
use esk_core::Session;
use esk_core::creatures::Demo;

/// Why the studio could not start.
#[derive(Debug, thiserror::Error)]
pub enum StudioError {
    #[error(transparent)]
    Project(#[from] esk_io::project::ProjectFileError),
    #[error(transparent)]
    Session(#[from] esk_core::SessionError),
    #[error("the window could not open: {0}")]
    Window(String),
}

/// The studio on a project file (journaled takes folded in), or on the crawling-iguana demo.
pub fn studio_for(path: Option<&Path>) -> Result<Studio, StudioError> {
    match path {
        Some(path) => {
            let opened = esk_io::project::open(path)?;
            let mut session = Session::new(opened.project, opened.character)?;
            for take in &opened.recovered {
                session.add_take(take)?;
            }
            Ok(Studio::new(session, Some(path.to_owned())))
        }
        None => {
            let (character, project) = Demo::Iguana.build();
            Ok(Studio::new(Session::new(project, character)?, None))
        }
    }
}

/// Opens the studio window (blocking until it closes).
pub fn run(path: Option<&Path>) -> Result<(), StudioError> {
    let studio = studio_for(path)?;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title("esk studio"),
        ..Default::default()
    };
    eframe::run_native("esk studio", options, Box::new(|_cc| Ok(Box::new(studio))))
        .map_err(|e| StudioError::Window(e.to_string()))
}
