//! The Open window: a project or character file by path, a blank built-in creature, or one of
//! the paper's demos. Unsaved edits are never dropped without a second click.

use std::path::PathBuf;

use esk_core::creatures::{Creature, Demo};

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
}

impl Studio {
    /// Replaces the document with `next`, keeping the window's renderer.
    fn adopt(&mut self, next: Result<Studio, StudioError>, what: &str) {
        match next {
            Ok(mut studio) => {
                studio.gpu = self.gpu;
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
        }
    }

    fn request(&mut self, request: Request) {
        if self.unsaved() {
            self.open_dialog.pending = Some(request);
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
