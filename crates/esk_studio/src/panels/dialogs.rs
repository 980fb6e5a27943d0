//! The windows: Export, Open, Save as, and the offers of an autosave or of recovery copies.

use std::path::PathBuf;

use esk_creatures::{Creature, Demo};

use crate::action::Action;
use crate::ctx::StudioCtx;
use crate::export::ExportDialog;
use crate::open::{OpenDialog, Request};

/// The export dialog: file, sampling, reduction, and the running job's progress.
pub(crate) fn export_window(
    _ctx: &StudioCtx<'_>,
    dialog: &mut ExportDialog,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let mut open = dialog.open;
    egui::Window::new("Export").open(&mut open).resizable(false).show(ui.ctx(), |ui| {
        ui.horizontal(|ui| {
            ui.label("File (.glb or .bvh)");
            ui.text_edit_singleline(&mut dialog.path);
        });
        ui.add(egui::DragValue::new(&mut dialog.sample).range(1..=30).prefix("sample every "));
        ui.checkbox(&mut dialog.options.reduce, "Reduce keys");
        if dialog.options.reduce {
            ui.add(
                egui::DragValue::new(&mut dialog.options.rotation_tol_deg)
                    .range(0.001..=45.0)
                    .speed(0.05)
                    .prefix("rotation tolerance ")
                    .suffix(" deg"),
            );
            let mut visual = dialog.options.visual_tol.is_some();
            ui.checkbox(&mut visual, "Visual tolerance (world displacement)");
            let extent = 1e-3;
            match (visual, &mut dialog.options.visual_tol) {
                (true, Some(tol)) => {
                    ui.add(egui::DragValue::new(tol).range(1e-6..=10.0).speed(1e-4));
                }
                (true, none) => *none = Some(extent),
                (false, tol) => *tol = None,
            }
        }
        ui.checkbox(&mut dialog.runtime, "Live sets (runtime extension)").on_hover_text(
            "Also write the fitted sets into the .glb (ESK_spatial_keyframes), so a game or a \
             web page can pose the character from its controllers; the baked clip stays",
        );
        if ui.add_enabled(!dialog.running(), egui::Button::new("Bake and export")).clicked() {
            actions.push(Action::Export);
        }
        if let Some((done, total)) = dialog.progress() {
            let fraction = done as f32 / total.max(1) as f32;
            ui.add(egui::ProgressBar::new(fraction).text(format!("{done}/{total} frames")));
        }
        match &dialog.last {
            Some(Ok(summary)) => {
                ui.label(summary);
            }
            Some(Err(e)) => {
                ui.colored_label(egui::Color32::from_rgb(240, 120, 90), e);
            }
            None => {}
        }
    });
    dialog.open = open;
}

/// The Open window: a file by path, a blank creature, a demo; unsaved edits are never dropped
/// without a second click.
pub(crate) fn open_window(
    ctx: &StudioCtx<'_>,
    dialog: &mut OpenDialog,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let mut open = dialog.open;
    let mut chosen = None;
    egui::Window::new("Open").open(&mut open).resizable(false).show(ui.ctx(), |ui| {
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
                if ui.button("Discard edits and open").clicked()
                    && let Some(request) = dialog.pending.take()
                {
                    actions.push(Action::Open { request, force: true });
                }
                if ui.button("Keep editing").clicked() {
                    dialog.pending = None;
                }
            });
        }
    });
    dialog.open = open;
    if let Some(request) = chosen {
        if ctx.unsaved() {
            // Asked again in this window before anything is dropped.
            dialog.pending = Some(request);
        } else {
            actions.push(Action::Open { request, force: false });
        }
    }
}

/// The Save as window: a path for the project file.
pub(crate) fn save_as_window(
    _ctx: &StudioCtx<'_>,
    path: &mut Option<String>,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let Some(text) = path else { return };
    let mut open = true;
    let mut chosen = false;
    egui::Window::new("Save as").open(&mut open).resizable(false).show(ui.ctx(), |ui| {
        ui.horizontal(|ui| {
            ui.label("Project file (.esk.json)");
            let field = ui.add(egui::TextEdit::singleline(text).desired_width(260.0));
            chosen = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            chosen |= ui.button("Save to file").clicked();
        });
    });
    let chosen_path = PathBuf::from(text.trim());
    if chosen && !chosen_path.as_os_str().is_empty() {
        actions.push(Action::SaveTo(chosen_path));
    } else if !open {
        *path = None;
    }
}

/// Offers an autosave newer than the project file, and the recovery copies earlier runs left.
pub(crate) fn recovery_prompt(ctx: &StudioCtx<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let autosave = ctx.autosave();
    if let Some(path) = &autosave.offer {
        egui::Window::new("Recover autosave?").collapsible(false).show(ui.ctx(), |ui| {
            ui.label(format!("{} holds edits newer than the project file.", path.display()));
            ui.horizontal(|ui| {
                if ui.button("Recover autosave").clicked() {
                    actions.push(Action::RecoverAutosave);
                }
                if ui.button("Discard autosave").clicked() {
                    actions.push(Action::DiscardAutosave);
                }
            });
        });
    }
    if autosave.found.is_empty() {
        return;
    }
    egui::Window::new("Unsaved work from an earlier run").collapsible(false).show(ui.ctx(), |ui| {
        ui.label("Projects never saved to a file, kept in the recovery folder:");
        for (k, (copy, label)) in autosave.found.iter().enumerate() {
            let name = copy.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            ui.horizontal(|ui| {
                ui.label(label);
                if ui.button(format!("Open {name}")).clicked() {
                    actions.push(Action::OpenRecovery(k));
                }
                if ui.button(format!("Discard {name}")).clicked() {
                    actions.push(Action::DiscardRecovery(k));
                }
            });
        }
        if ui.button("Later").on_hover_text("Keep them for the next start").clicked() {
            actions.push(Action::RecoveryLater);
        }
    });
}
