//! The Open window: a project or character file by path, a blank built-in creature, or one of
//! the paper's demos. Unsaved edits are never dropped without a second click.

use std::path::PathBuf;

use esk_creatures::{Creature, Demo};

use crate::StudioError;
use crate::app::Studio;

/// What the Open window asks.
#[derive(Debug, Default)]
pub struct OpenDialog {
    pub open: bool,
    pub path: String,
    /// A request waiting for "Discard edits" because the document is unsaved.
    pending: Option<Request>,
}

#[derive(Debug, Clone)]
enum Request {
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
                studio.gpu = self.gpu;
                // The recovery folder and what is still offered from it carry over; the copy
                // of the document given up goes (it was saved, discarded or never edited).
                if let Some(dir) = self.autosave.recovery_dir()
                    && studio.autosave.recovery_dir().is_none()
                {
                    studio.autosave.recover_into(dir.to_owned(), None);
                }
                studio.autosave.found = std::mem::take(&mut self.autosave.found);
                if self.autosave.copy() != studio.autosave.copy() {
                    self.autosave.discard_copy();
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

    /// Opens a recovery copy an earlier run left, asking first if the document is unsaved.
    pub(crate) fn open_recovery_copy(&mut self, copy: PathBuf) {
        self.request(Request::Recovery(copy));
    }

    fn request(&mut self, request: Request) {
        if self.unsaved() {
            self.open_dialog.pending = Some(request);
            self.open_dialog.open = true;
        } else {
            self.fulfil(request);
        }
    }

    pub(crate) fn open_window(&mut self, ui: &mut egui::Ui) {
        let mut open = self.open_dialog.open;
        let mut chosen = None;
        let mut discard = false;
        egui::Window::new("Open").open(&mut open).resizable(false).show(ui.ctx(), |ui| {
            let dialog = &mut self.open_dialog;
            ui.horizontal(|ui| {
                ui.label("File (.esk.json, .glb, .gltf, .bvh)");
                ui.add(egui::TextEdit::singleline(&mut dialog.path).desired_width(220.0));
                if ui.button("Open file").clicked() {
                    chosen = Some(Request::File(PathBuf::from(dialog.path.trim())));
                }
            });
            ui.horizontal_wrapped(|ui| {
                ui.label("Blank:");
                for creature in Creature::ALL {
                    if ui.button(format!("New {}", creature.name())).clicked() {
                        chosen = Some(Request::Creature(creature));
                    }
                }
            });
            ui.horizontal_wrapped(|ui| {
                ui.label("Demos:");
                for demo in Demo::ALL {
                    if ui.button(format!("Demo {}", demo.name())).clicked() {
                        chosen = Some(Request::Demo(demo));
                    }
                }
            });
            if dialog.pending.is_some() {
                ui.colored_label(
                    egui::Color32::from_rgb(240, 180, 80),
                    "The document has unsaved edits.",
                );
                ui.horizontal(|ui| {
                    discard = ui.button("Discard edits and open").clicked();
                    if ui.button("Keep editing").clicked() {
                        dialog.pending = None;
                    }
                });
            }
        });
        self.open_dialog.open = open;
        if let Some(request) = chosen {
            self.request(request);
        }
        if discard && let Some(request) = self.open_dialog.pending.take() {
            self.fulfil(request);
        }
    }
}
