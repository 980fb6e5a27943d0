//! Autosave and recovery: unsaved edits are written beside the project every half minute
//! (atomically, never over the project itself); on opening, an autosave newer than the file
//! is offered back. Takes in progress have their own journal (`esk_io::project::Journal`).

use std::path::{Path, PathBuf};

use esk_core::{Project, Session};

use crate::app::Studio;

/// Seconds of unsaved edits between autosaves.
pub const AUTOSAVE_INTERVAL_S: f64 = 30.0;

/// Where a project's autosave lives: `walk.esk.json` → `walk.esk.json.autosave`.
pub fn autosave_path(project: &Path) -> PathBuf {
    let name = project.file_name().and_then(|n| n.to_str()).unwrap_or("project");
    project.with_file_name(format!("{name}.autosave"))
}

/// The autosave timer of one project file.
#[derive(Debug)]
pub struct Autosave {
    path: Option<PathBuf>,
    /// Clock time of the last autosave (or of the first unsaved edit seen).
    since: Option<f64>,
    pub interval_s: f64,
    /// An autosave newer than the project, found on opening and not yet answered.
    pub offer: Option<PathBuf>,
}

impl Autosave {
    pub fn new(project: Option<&Path>) -> Self {
        let path = project.map(autosave_path);
        let offer = project.zip(path.as_ref()).and_then(|(project, autosave)| {
            let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
            let newer = match (modified(autosave), modified(project)) {
                (Some(a), Some(p)) => a >= p,
                (Some(_), None) => true,
                _ => false,
            };
            newer.then(|| autosave.clone())
        });
        Self { path, since: None, interval_s: AUTOSAVE_INTERVAL_S, offer }
    }

    /// Writes the project if it has been unsaved for the interval; says so when it did.
    pub fn tick(&mut self, now: f64, unsaved: bool, project: &Project) -> Option<String> {
        self.path.as_ref()?;
        if !unsaved || self.offer.is_some() {
            self.since = None;
            return None;
        }
        let since = *self.since.get_or_insert(now);
        if now - since < self.interval_s {
            return None;
        }
        self.since = Some(now);
        Some(match self.write(project) {
            Ok(path) => format!("Autosaved to {}", path.display()),
            Err(e) => format!("Autosave failed, save soon: {e}"),
        })
    }

    /// Writes the autosave now (atomically); `None` when the project has no file.
    pub fn write(&self, project: &Project) -> Result<&Path, String> {
        let path = self.path.as_deref().ok_or("no project file to autosave beside")?;
        let json = esk_io::project::to_json(project);
        esk_io::project::write_atomically(path, json.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(path)
    }

    /// The project was saved: the autosave is stale.
    pub fn saved(&mut self) {
        if let Some(path) = &self.path {
            let _ = std::fs::remove_file(path);
        }
        self.since = None;
    }
}

impl Studio {
    /// Seconds between autosaves of unsaved edits (tests shorten it).
    pub fn set_autosave_interval(&mut self, seconds: f64) {
        self.autosave.interval_s = seconds.max(0.0);
    }

    /// Whether an autosave newer than the project is waiting for an answer.
    pub fn autosave_offered(&self) -> bool {
        self.autosave.offer.is_some()
    }

    /// Replaces the document with the autosave (one undoable step is not possible across a
    /// document swap, so the history starts again; the file on disk is untouched until Save).
    fn recover(&mut self, path: &Path) -> Result<(), String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let (project, _, _) = esk_io::project::parse(&text, path).map_err(|e| e.to_string())?;
        let character = self.session.character().clone();
        project.validate(&character).map_err(|e| format!("{}: {e}", path.display()))?;
        self.session = Session::new(project, character).map_err(|e| e.to_string())?;
        self.forget_setup_snapshot();
        self.mark_unsaved();
        Ok(())
    }

    pub(crate) fn recovery_prompt(&mut self, ui: &mut egui::Ui) {
        let Some(path) = self.autosave.offer.clone() else { return };
        egui::Window::new("Recover autosave?").collapsible(false).show(ui.ctx(), |ui| {
            ui.label(format!("{} holds edits newer than the project file.", path.display()));
            ui.horizontal(|ui| {
                if ui.button("Recover autosave").clicked() {
                    self.status = match self.recover(&path) {
                        Ok(()) => format!("Recovered {}; Save to keep it", path.display()),
                        Err(e) => format!("Not recovered: {e}"),
                    };
                    self.autosave.offer = None;
                }
                if ui.button("Discard autosave").clicked() {
                    let _ = std::fs::remove_file(&path);
                    self.autosave.offer = None;
                    self.status = "Autosave discarded".into();
                }
            });
        });
    }
}
