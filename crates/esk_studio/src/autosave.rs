//! Autosave and recovery, so closing, a crash or a power cut never loses more than half a
//! minute of edits and no part of a take:
//! - a project with a file autosaves beside it (`walk.esk.json.autosave`, never over the file
//!   itself); on opening, an autosave newer than the file is offered back;
//! - a project without one (a demo, a blank creature) keeps a *recovery copy* in the recovery
//!   folder instead: the project itself, rewritten at each autosave, with its take journal
//!   beside it. The next start of the studio offers the copies back; Save as retires one.
//!
//! Takes in progress are journaled (`esk_io::project::Journal`) beside the file or the copy.
//! Every write is atomic.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use esk_core::{Project, Session};
use esk_io::project;

use crate::app::Studio;

/// Seconds of unsaved edits between autosaves.
pub const AUTOSAVE_INTERVAL_S: f64 = 30.0;

/// Environment variable naming the recovery folder (overrides [`default_recovery_dir`]).
pub const RECOVERY_DIR_ENV: &str = "ESK_RECOVERY_DIR";

/// Where a project's autosave lives: `walk.esk.json` → `walk.esk.json.autosave`.
pub fn autosave_path(project: &Path) -> PathBuf {
    let name = project.file_name().and_then(|n| n.to_str()).unwrap_or("project");
    project.with_file_name(format!("{name}.autosave"))
}

/// The folder for recovery copies of projects without a file: `$ESK_RECOVERY_DIR`, else the
/// platform's per-user state folder (`$XDG_STATE_HOME/esk/recovery`, else
/// `~/.local/state/esk/recovery`; `%LOCALAPPDATA%\esk\recovery` on Windows). `None` when the
/// environment names no home at all.
pub fn default_recovery_dir() -> Option<PathBuf> {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(dir) = var(RECOVERY_DIR_ENV) {
        return Some(dir);
    }
    let state = if cfg!(windows) {
        var("LOCALAPPDATA")
    } else {
        var("XDG_STATE_HOME").or_else(|| var("HOME").map(|home| home.join(".local/state")))
    };
    state.map(|dir| dir.join("esk").join("recovery"))
}

/// The recovery copies in `dir`, newest first (none if the folder does not exist).
pub fn recovery_copies(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut copies: Vec<(SystemTime, PathBuf)> = entries
        .flatten()
        .filter(|e| {
            let name = e.file_name();
            let name = name.to_str().unwrap_or_default();
            name.ends_with(".esk.json") && !name.starts_with('.')
        })
        .map(|e| {
            (e.metadata().and_then(|m| m.modified()).unwrap_or(SystemTime::UNIX_EPOCH), e.path())
        })
        .collect();
    copies.sort_by(|a, b| b.cmp(a));
    copies.into_iter().map(|(_, path)| path).collect()
}

/// Removes a recovery copy and its journal.
pub(crate) fn remove_copy(copy: &Path) {
    std::fs::remove_file(copy).ok();
    std::fs::remove_file(project::journal_path(copy)).ok();
}

/// Where unsaved work goes.
#[derive(Debug)]
enum Target {
    /// `<project>.autosave` beside the project file.
    Beside(PathBuf),
    /// A recovery copy in `dir`, named on first write.
    Recovery { dir: PathBuf, copy: Option<PathBuf> },
    /// Nowhere (an embedding without a recovery folder).
    Nowhere,
}

/// The autosave timer of one document, and where it writes.
#[derive(Debug)]
pub struct Autosave {
    target: Target,
    /// Clock time of the last autosave (or of the first unsaved edit seen).
    since: Option<f64>,
    pub interval_s: f64,
    /// An autosave newer than the project, found on opening and not yet answered.
    pub offer: Option<PathBuf>,
    /// Recovery copies left by earlier runs, found on start and not yet answered, each with
    /// its label (read from disk once, not every frame the offer is drawn).
    pub found: Vec<(PathBuf, String)>,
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
        let target = path.map_or(Target::Nowhere, Target::Beside);
        Self { target, since: None, interval_s: AUTOSAVE_INTERVAL_S, offer, found: Vec::new() }
    }

    /// Keeps a document without a file in a recovery copy in `dir` (`copy` to go on writing
    /// one found there). A document with a file keeps its autosave beside it.
    pub fn recover_into(&mut self, dir: PathBuf, copy: Option<PathBuf>) {
        if !matches!(self.target, Target::Beside(_)) {
            self.target = Target::Recovery { dir, copy };
        }
    }

    /// The recovery folder, if unsaved work goes to one.
    pub fn recovery_dir(&self) -> Option<&Path> {
        match &self.target {
            Target::Recovery { dir, .. } => Some(dir),
            _ => None,
        }
    }

    /// The recovery copy written so far, if any.
    pub fn copy(&self) -> Option<&Path> {
        match &self.target {
            Target::Recovery { copy, .. } => copy.as_deref(),
            _ => None,
        }
    }

    /// Whether unsaved work has somewhere to go.
    pub fn protects(&self) -> bool {
        !matches!(self.target, Target::Nowhere)
    }

    /// Writes the document if it has been unsaved for the interval; the path written, or why
    /// not. A recovery copy is not rewritten during a take (rewriting it retires the journal
    /// that holds the take).
    pub fn tick(
        &mut self,
        now: f64,
        unsaved: bool,
        recording: bool,
        project: &Project,
    ) -> Option<Result<PathBuf, String>> {
        if !self.protects() || !unsaved || self.offer.is_some() {
            self.since = None;
            return None;
        }
        let since = *self.since.get_or_insert(now);
        if now - since < self.interval_s || (recording && self.recovery_dir().is_some()) {
            return None;
        }
        self.since = Some(now);
        Some(self.write(project))
    }

    /// Writes the autosave or recovery copy now (atomically). Writing a recovery copy retires
    /// its journal: the takes in it are layers of the document by now.
    pub fn write(&mut self, project: &Project) -> Result<PathBuf, String> {
        match &mut self.target {
            Target::Beside(path) => {
                let json = project::to_json(project);
                project::write_atomically(path, json.as_bytes())
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                Ok(path.clone())
            }
            Target::Recovery { dir, copy } => {
                std::fs::create_dir_all(&*dir).map_err(|e| format!("{}: {e}", dir.display()))?;
                let path = copy.get_or_insert_with(|| new_copy_path(dir, project)).clone();
                project::save(&path, project).map_err(|e| e.to_string())?;
                Ok(path)
            }
            Target::Nowhere => Err("no file or recovery folder to autosave into".into()),
        }
    }

    /// The project was saved to a file: its autosave, or the recovery copy it replaces, is
    /// stale; from now on the autosave goes beside `path`.
    pub fn saved(&mut self, path: &Path) {
        match &self.target {
            Target::Beside(autosave) => {
                std::fs::remove_file(autosave).ok();
            }
            Target::Recovery { copy: Some(copy), .. } => remove_copy(copy),
            Target::Recovery { copy: None, .. } | Target::Nowhere => {}
        }
        self.target = Target::Beside(autosave_path(path));
        self.since = None;
    }

    /// The document is being dropped on purpose: its recovery copy goes with it.
    pub fn discard_copy(&mut self) {
        if let Target::Recovery { copy, .. } = &mut self.target
            && let Some(copy) = copy.take()
        {
            remove_copy(&copy);
        }
    }
}

/// `<dir>/<character>-<unix seconds>-<process id>.esk.json`: unique per run and document.
fn new_copy_path(dir: &Path, project: &Project) -> PathBuf {
    let what = match &project.character {
        esk_core::CharacterSource::Builtin { builtin, .. } => builtin.as_str(),
        esk_core::CharacterSource::File { .. } => "untitled",
    };
    let seconds =
        SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    dir.join(format!("{what}-{seconds}-{}.esk.json", std::process::id()))
}

/// How long ago `path` was written, for people: "12 s", "5 min", "3 h", "2 days".
fn age(path: &Path) -> String {
    let Some(elapsed) =
        std::fs::metadata(path).and_then(|m| m.modified()).ok().and_then(|t| t.elapsed().ok())
    else {
        return "unknown time".into();
    };
    let s = elapsed.as_secs();
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min", s / 60),
        3600..86_400 => format!("{} h", s / 3600),
        _ => format!("{} days", s / 86_400),
    }
}

impl Studio {
    /// Seconds between autosaves of unsaved edits (tests shorten it).
    pub fn set_autosave_interval(&mut self, seconds: f64) {
        self.document.autosave.interval_s = seconds.max(0.0);
    }

    /// Keeps unsaved work of a document without a file in `dir`, and offers back the copies
    /// earlier runs left there. `esk studio` uses [`default_recovery_dir`].
    pub fn with_recovery_dir(mut self, dir: PathBuf) -> Self {
        self.document.autosave.found = recovery_copies(&dir)
            .into_iter()
            .map(|copy| {
                let name = copy.file_name().and_then(|n| n.to_str()).unwrap_or_default();
                let journaled = project::journal_path(&copy).exists();
                let label = format!(
                    "{name} (written {} ago{})",
                    age(&copy),
                    if journaled { ", with a take journal" } else { "" }
                );
                (copy, label)
            })
            .collect();
        self.document.autosave.recover_into(dir, None);
        self
    }

    /// Whether an autosave newer than the project is waiting for an answer.
    pub fn autosave_offered(&self) -> bool {
        self.document.autosave.offer.is_some()
    }

    /// Recovery copies from earlier runs waiting for an answer, newest first.
    pub fn recovery_offered(&self) -> Vec<&Path> {
        self.document.autosave.found.iter().map(|(copy, _)| copy.as_path()).collect()
    }

    /// Replaces the document with the autosave (one undoable step is not possible across a
    /// document swap, so the history starts again; the file on disk is untouched until Save).
    pub(crate) fn recover(&mut self, path: &Path) -> Result<(), String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let (project, _, _) = project::parse(&text, path).map_err(|e| e.to_string())?;
        let character = self.session.character().clone();
        project.validate(&character).map_err(|e| format!("{}: {e}", path.display()))?;
        self.session = Session::new(project, character).map_err(|e| e.to_string())?;
        self.mark_unsaved();
        Ok(())
    }
}
