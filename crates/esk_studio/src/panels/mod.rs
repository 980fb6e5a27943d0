//! The panels around the viewport. Each draws over the frame's read-only [`StudioCtx`] and its
//! own state, and writes [`Action`]s; none names the studio.

pub(crate) mod banks;
pub(crate) mod bindings;
pub(crate) mod curves;
pub(crate) mod design;
pub(crate) mod dialogs;

use std::f64::consts::FRAC_PI_2;
use std::path::Path;

use egui::{Color32, RichText, Sense};
use esk_core::recorder::RecorderState;
use esk_core::{Command, LayerSource, SetId, SetKind};

use crate::action::Action;
use crate::ctx::StudioCtx;
use crate::export::ExportDialog;
use crate::open::OpenDialog;
use crate::state::{BottomPanel, Mode};
use crate::view;
use crate::viewport::ViewportState;

/// Every panel's own state (what is typed or open and not part of the document yet).
#[derive(Debug)]
pub(crate) struct Panels {
    pub banks: banks::BanksState,
    pub bindings: bindings::BindingsState,
    pub design: design::DesignState,
    pub curves: curves::CurvesState,
    pub export: ExportDialog,
    pub open: OpenDialog,
    /// The Save as window's path, while it is open.
    pub save_as: Option<String>,
    pub viewport: ViewportState,
}

impl Panels {
    pub fn new(path: Option<&Path>, body: Option<crate::Body>) -> Self {
        Self {
            banks: Default::default(),
            bindings: Default::default(),
            design: Default::default(),
            curves: Default::default(),
            export: ExportDialog::new(path),
            open: Default::default(),
            save_as: None,
            viewport: ViewportState::new(body),
        }
    }
}

/// Undo and redo, files, the mode, view toggles, the document's name and the status line.
pub(crate) fn top_bar(ctx: &StudioCtx<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    egui::Panel::top("top").show(ui, |ui| {
        ui.horizontal(|ui| {
            let history = ctx.session.history();
            let undo = history.undo_labels().last();
            let redo = history.redo_labels().next();
            if ui
                .add_enabled(undo.is_some(), egui::Button::new("Undo"))
                .on_hover_text(undo.unwrap_or_default())
                .clicked()
            {
                actions.push(Action::Undo);
            }
            if ui
                .add_enabled(redo.is_some(), egui::Button::new("Redo"))
                .on_hover_text(redo.unwrap_or_default())
                .clicked()
            {
                actions.push(Action::Redo);
            }
            for (label, action) in [
                ("Open...", Action::ShowOpen),
                ("Save", Action::Save),
                ("Save as...", Action::ShowSaveAs),
                ("Export...", Action::ShowExport),
            ] {
                if ui.button(label).clicked() {
                    actions.push(action);
                }
            }
            ui.separator();
            let mut mode = ctx.mode;
            ui.selectable_value(&mut mode, Mode::Perform, "Perform");
            ui.selectable_value(&mut mode, Mode::Design, "Design");
            if mode != ctx.mode {
                actions.push(Action::Mode(mode));
            }
            let mut skeleton = ctx.view.show_skeleton;
            if ui.checkbox(&mut skeleton, "Skeleton").changed() {
                actions.push(Action::ShowSkeleton(skeleton));
            }
            let mut follow = ctx.view.follow;
            if ui
                .checkbox(&mut follow, "Follow")
                .on_hover_text("In Perform mode the camera travels with the character")
                .changed()
            {
                actions.push(Action::Follow(follow));
            }
            let mut trail = ctx.view.trail_frames > 0;
            if ui
                .checkbox(&mut trail, "Trail")
                .on_hover_text("The selected controller's path around the playhead")
                .changed()
            {
                actions.push(Action::Trail(if trail { 30 } else { 0 }));
            }
            if trail {
                let mut frames = ctx.view.trail_frames;
                let field = egui::DragValue::new(&mut frames).range(1..=500).prefix("±");
                if ui.add(field).on_hover_text("Frames either side").changed() {
                    actions.push(Action::Trail(frames));
                }
            }
            if ui.button("Frame").on_hover_text("Frame the selected controller").clicked() {
                actions.push(Action::FrameSelection);
            }
            // Characters face +Z: the front from +Z, the side from their left (+X).
            for (label, yaw, pitch) in
                [("Front", 0.0, 0.0), ("Side", FRAC_PI_2, 0.0), ("Top", 0.0, 1.45)]
            {
                if ui
                    .button(label)
                    .on_hover_text(format!("Look from the {}", label.to_lowercase()))
                    .clicked()
                {
                    actions.push(Action::ViewFrom { yaw, pitch });
                }
            }
            ui.separator();
            let unsaved = if ctx.unsaved() { " (unsaved)" } else { "" };
            match &ctx.document.path {
                Some(path) => ui.label(format!("{}{unsaved}", path.display())),
                None => ui.label(format!("not saved to a file{unsaved}")),
            };
            ui.separator();
            ui.label(RichText::new(ctx.status).color(Color32::from_gray(170)));
        });
    });
}

/// Play, the playhead, speed, loop range, ghosts, Record and the bottom panel's tabs.
pub(crate) fn timeline(ctx: &StudioCtx<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    egui::Panel::bottom("timeline").show(ui, |ui| {
        ui.horizontal(|ui| {
            let recording =
                matches!(ctx.session.recorder().state(), RecorderState::Recording { .. });
            let playing = ctx.clock.playing;
            if ui.button(if playing { "Pause" } else { "Play" }).clicked() {
                actions.push(Action::Play(!playing));
            }
            let mut frame = ctx.clock.frame;
            let last = ctx.frames() - 1.0;
            let slider = egui::Slider::new(&mut frame, 0.0..=last).text("frame");
            if ui.add_enabled(!recording, slider).changed() {
                actions.push(Action::Seek(frame));
            }
            let mut speed = ctx.clock.speed;
            if ui.add(egui::Slider::new(&mut speed, 0.25..=1.0).text("Speed")).changed() {
                actions.push(Action::Speed(speed));
            }
            timeline_fields(ctx, ui, actions);
            let mut ghosts = ctx.view.ghosts > 0;
            if ui
                .checkbox(&mut ghosts, "Ghosts")
                .on_hover_text("The pose 4, 8 and 12 frames back")
                .changed()
            {
                actions.push(Action::Ghosts(if ghosts { 3 } else { 0 }));
            }
            let armed = ctx.recording.armed;
            let label = if armed { "Armed: drag the controller" } else { "Record" };
            let can_arm = ctx.selected().is_some() && !recording && ctx.mode == Mode::Perform;
            if ui.add_enabled(can_arm, egui::Button::selectable(armed, label)).clicked() {
                actions.push(Action::Arm(!armed));
            }
            ui.label(format!("{:.1} / {} at {} fps", ctx.clock.frame, ctx.frames(), ctx.fps()));
            ui.separator();
            let mut bottom = ctx.view.bottom;
            ui.selectable_value(&mut bottom, BottomPanel::Layers, "Layers");
            ui.selectable_value(&mut bottom, BottomPanel::Curves, "Curves");
            ui.selectable_value(&mut bottom, BottomPanel::Banks, "Banks");
            if bottom != ctx.view.bottom {
                actions.push(Action::Bottom(bottom));
            }
        });
    });
}

/// The timeline's length, whether it is cyclic, and the loop range: one timeline command.
fn timeline_fields(ctx: &StudioCtx<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let timeline = ctx.session.project().performance.timeline;
    let mut looping = timeline.loop_range.is_some();
    let last = ctx.frames();
    let (mut start, mut end) = timeline.loop_range.map_or((0.0, last), |r| (r.start, r.end));
    let mut frames = timeline.frames;
    let length = ui.label("Length");
    let mut changed = ui
        .add(egui::DragValue::new(&mut frames).range(2..=1_000_000).suffix(" frames"))
        .labelled_by(length.id)
        .on_hover_text("The timeline's length")
        .changed();
    let mut cyclic = timeline.cyclic;
    changed |= ui
        .checkbox(&mut cyclic, "Cyclic")
        .on_hover_text(
            "The clip loops: recorded takes are made periodic so the last frame meets the first",
        )
        .changed();
    changed |= ui.checkbox(&mut looping, "Loop").changed();
    if looping {
        changed |=
            ui.add(egui::DragValue::new(&mut start).range(0.0..=last).prefix("from ")).changed();
        changed |= ui.add(egui::DragValue::new(&mut end).range(0.0..=last).prefix("to ")).changed();
    }
    if changed {
        let mut next = esk_core::Timeline { frames, cyclic, ..timeline };
        next.loop_range =
            looping.then(|| esk_core::performance::FrameRange::new(start.min(end), start.max(end)));
        actions.push(Action::Edit(Command::Timeline(next)));
    }
}

/// The controllers as a tree (synchronizing sets over their children), their warnings, and in
/// design mode the synchronizing set maker.
pub(crate) fn outliner(
    ctx: &StudioCtx<'_>,
    design: &mut design::DesignState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    egui::Panel::left("outliner").resizable(true).default_size(240.0).show(ui, |ui| {
        ui.heading("Controllers");
        let setup = &ctx.session.project().setup;
        let banked = setup.banks().nth(1).is_some();
        let playing = ctx.session.bank_at(ctx.clock.frame);
        for (k, (bank, about)) in setup.banks().enumerate() {
            if banked {
                let mut header = RichText::new(format!("{} {}", k + 1, about.name)).strong();
                if bank == playing {
                    header = header.color(Color32::from_rgb(140, 200, 255));
                }
                ui.label(header).on_hover_text(if bank == playing {
                    "The bank playing at the playhead"
                } else {
                    "A bank: its controllers play while it does (number keys switch)"
                });
            }
            let mut stack: Vec<(SetId, usize)> = setup
                .sets_in(bank)
                .filter(|(id, _)| setup.is_top(*id))
                .map(|(id, _)| (id, usize::from(banked)))
                .collect();
            stack.reverse();
            while let Some((id, depth)) = stack.pop() {
                let Ok(set) = setup.set(id) else { continue };
                let index = setup.sets().position(|(i, _)| i == id).unwrap_or(0);
                ui.horizontal(|ui| {
                    ui.add_space(14.0 * depth as f32);
                    let (swatch, _) =
                        ui.allocate_exact_size(egui::vec2(10.0, 10.0), Sense::hover());
                    ui.painter().circle_filled(swatch.center(), 4.5, view::set_colour(index));
                    if ui
                        .selectable_label(ctx.selected() == Some(id), &set.controller_name)
                        .clicked()
                    {
                        actions.push(Action::Select(Some(id)));
                    }
                    if ctx.mode == Mode::Design && setup.is_top(id) {
                        let mut picked = ctx.selection.sync_children.contains(&id);
                        if ui
                            .checkbox(&mut picked, format!("Sync {}", set.controller_name))
                            .on_hover_text("Pick for a synchronizing set")
                            .changed()
                        {
                            actions.push(Action::PickChild(id, picked));
                        }
                    }
                });
                if let SetKind::Synchronizing { children } = &set.kind {
                    stack.extend(children.iter().rev().map(|c| (*c, depth + 1)));
                }
            }
        }
        if setup.sets().next().is_none() {
            ui.label("No sets yet: switch to Design to make one.");
        }
        for id in ctx.outside {
            if let Ok(set) = setup.set(*id) {
                let text = format!("{} is outside its markers", set.controller_name);
                ui.label(RichText::new(text).color(Color32::from_rgb(240, 150, 60))).on_hover_text(
                    "Its set extrapolates here: the pose follows the markers' trend, not a marker.",
                );
            }
        }
        if ctx.mode == Mode::Design {
            ui.separator();
            design::sync_controls(ctx, design, ui, actions);
        }
    });
}

/// The layers or the curves of the selected controller, below the viewport.
pub(crate) fn bottom_panel(
    ctx: &StudioCtx<'_>,
    panels: &mut Panels,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    egui::Panel::bottom("bottom").resizable(true).default_size(190.0).show(ui, |ui| {
        match ctx.view.bottom {
            BottomPanel::Layers => {
                egui::ScrollArea::vertical().show(ui, |ui| layers(ctx, ui, actions));
            }
            BottomPanel::Curves => curves::curves(ctx, &mut panels.curves, ui, actions),
            BottomPanel::Banks => {
                // Room for the banks, the switch's fields, the lane, the contacts, the cycle row.
                ui.set_min_height(190.0);
                egui::ScrollArea::vertical()
                    .show(ui, |ui| banks::banks(ctx, &mut panels.banks, ui, actions));
            }
        }
    });
}

/// One row per layer of the selected controller, bottom of the stack first: mute, solo,
/// weight, delete, re-record, and a take's conversion to keys. Reads the layers in place.
fn layers(ctx: &StudioCtx<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let Some(selected) = ctx.selected() else {
        ui.label("Select a controller to see its layers.");
        return;
    };
    let setup = &ctx.session.project().setup;
    let name = setup.set(selected).map_or("", |s| s.controller_name.as_str());
    ui.heading(format!("Layers of {name}"));
    let performance = &ctx.session.project().performance;
    if performance.layers_of(selected).next().is_none() {
        ui.label("No layers: arm Record and drag the controller.");
    }
    for (id, layer) in performance.layers_of(selected) {
        ui.horizontal(|ui| {
            let kind = match &layer.source {
                LayerSource::Path(p) => format!("take, {} frames", p.positions.len()),
                LayerSource::Keys(k) => format!("{} keys", k.keys.len()),
            };
            ui.label(RichText::new(&layer.name).strong());
            ui.label(
                RichText::new(format!("{:?}, {kind}", layer.mode)).color(Color32::from_gray(150)),
            );
            let mut muted = layer.muted;
            if ui.checkbox(&mut muted, format!("Mute {}", layer.name)).changed() {
                actions.push(Action::Edit(Command::LayerMute { layer: id, muted }));
            }
            let mut solo = layer.solo;
            if ui.checkbox(&mut solo, format!("Solo {}", layer.name)).changed() {
                actions.push(Action::Edit(Command::LayerSolo { layer: id, solo }));
            }
            let mut weight = layer.weight;
            let slider = ui.add(egui::Slider::new(&mut weight, 0.0..=2.0).text("weight"));
            if slider.drag_stopped() || (slider.changed() && !slider.dragged()) {
                actions.push(Action::Edit(Command::LayerWeight { layer: id, weight }));
            }
            if ui.button(format!("Delete {}", layer.name)).clicked() {
                actions.push(Action::Edit(Command::LayerRemove(id)));
            }
            if ui
                .button(format!("Re-record {}", layer.name))
                .on_hover_text("Arm Record from the layer's start; the new take replaces it")
                .clicked()
            {
                actions.push(Action::Rerecord(id));
            }
            if matches!(layer.source, LayerSource::Path(_))
                && ui
                    .button(format!("Keys {}", layer.name))
                    .on_hover_text("Turn the take into editable controller keys")
                    .clicked()
            {
                let tolerance = 0.01 * ctx.session.character().rest_extent();
                actions.push(Action::Edit(Command::LayerToKeys { layer: id, tolerance }));
            }
        });
    }
}
