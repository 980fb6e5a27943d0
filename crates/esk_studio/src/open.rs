//! Opening another document: a project or character file by path, a blank built-in creature,
//! one of the paper's demos, or a recovery copy. Unsaved edits are never dropped without a
//! second click (the Open window is in `panels::dialogs`).

use std::path::PathBuf;

use esk_creatures::{Creature, Demo};

use crate::StudioError;
use crate::app::Studio;

/// What the Open window asks.
#[derive(Debug, Default)]
pub(crate) struct OpenDialog {
    pub open: bool,
    pub path: String,
    /// A request waiting for "Discard edits" because the document is unsaved.
    pub pending: Option<Request>,
}

/// A document to open.
#[derive(Debug, Clone)]
pub(crate) enum Request {
    File(PathBuf),
    Creature(Creature),
    Demo(Demo),
    /// A recovery copy an earlier run left.
    Recovery(PathBuf),
}

impl Studio {
    /// Replaces the document with `next`, keeping the window's renderer.
    fn adopt(&mut self, next: Result<Studio, StudioError>, what: &str) {
        match next {
            Ok(mut studio) => {
                studio.panels.viewport.gpu = self.panels.viewport.gpu;
                // The recovery folder and what is still offered from it carry over; the copy
                // of the document given up goes (it was saved, discarded or never edited).
                if let Some(dir) = self.document.autosave.recovery_dir()
                    && studio.document.autosave.recovery_dir().is_none()
                {
                    studio.document.autosave.recover_into(dir.to_owned(), None);
                }
                studio.document.autosave.found = std::mem::take(&mut self.document.autosave.found);
                if self.document.autosave.copy() != studio.document.autosave.copy() {
                    self.document.autosave.discard_copy();
                }
                studio.status = format!("Opened {what}");
                *self = studio;
            }
            Err(e) => self.status = format!("Not opened: {e}"),
        }
    }

    fn fulfil(&mut self, request: Request) {
        match request {
            Request::File(path) => {
                let what = path.display().to_string();
                self.adopt(crate::studio_for(Some(&path)), &what);
            }
            Request::Creature(creature) => {
                self.adopt(
                    crate::studio_for_creature(creature),
                    &format!("a blank {}", creature.name()),
                );
            }
            Request::Demo(demo) => {
                self.adopt(crate::studio_for_demo(demo), &format!("the {} demo", demo.name()));
            }
            Request::Recovery(copy) => {
                let what = format!("{} (not saved to a file yet)", copy.display());
                self.adopt(crate::studio_for_recovery(&copy), &what);
            }
        }
    }

    /// Opens what `request` names; over unsaved edits only when `force`d, else the Open
    /// window asks first.
    pub(crate) fn open(&mut self, request: Request, force: bool) {
        if self.unsaved() && !force {
            self.panels.open.pending = Some(request);
            self.panels.open.open = true;
        } else {
            self.panels.open.pending = None;
            self.fulfil(request);
        }
    }
}
