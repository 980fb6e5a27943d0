//! Perform mode's bindings panel: the connected gamepads, the binding table with each
//! source's live value, learn mode (move a stick to bind it), the two-stick preset, what the
//! selected controller does on release, and Record pass (every bound controller at once).

use egui::{Color32, RichText};
use esk_core::bindings::{
    Axis, BindingTable, ControllerRelease, Mode, OnRelease, RestPoint, ScreenAxis, Shape, Target,
};
use esk_core::{Command, SetId};

use crate::action::Action;
use crate::ctx::StudioCtx;
use crate::state::LearnRow;

/// What a new binding's target is, before a controller is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Aim {
    X,
    Y,
    Z,
    #[default]
    ViewRight,
    ViewUp,
    ViewRay,
    /// The weight of the selected controller's top layer (a performed fade).
    Weight,
    /// A switch to the bank edited (each press).
    Bank,
}

impl Aim {
    const ALL: [Aim; 8] =
        [Aim::X, Aim::Y, Aim::Z, Aim::ViewRight, Aim::ViewUp, Aim::ViewRay, Aim::Weight, Aim::Bank];

    fn label(self) -> &'static str {
        match self {
            Aim::X => "set x",
            Aim::Y => "set y",
            Aim::Z => "set z",
            Aim::ViewRight => "view right",
            Aim::ViewUp => "view up",
            Aim::ViewRay => "view ray",
            Aim::Weight => "layer weight",
            Aim::Bank => "bank switch",
        }
    }

    /// The target on `controller` (`top_layer`: its top layer, for a weight; `bank`: the bank
    /// edited, for a switch); `None` for a weight of a controller without layers.
    fn target(
        self,
        controller: SetId,
        top_layer: Option<esk_core::LayerId>,
        bank: esk_core::BankId,
    ) -> Option<Target> {
        let axis = |axis| Target::Axis { controller, axis };
        let plane = |direction| Target::ViewPlane { controller, direction };
        Some(match self {
            Aim::X => axis(Axis::X),
            Aim::Y => axis(Axis::Y),
            Aim::Z => axis(Axis::Z),
            Aim::ViewRight => plane(ScreenAxis::Right),
            Aim::ViewUp => plane(ScreenAxis::Up),
            Aim::ViewRay => Target::ViewRay { controller },
            Aim::Weight => Target::LayerWeight { layer: top_layer? },
            Aim::Bank => Target::Bank { bank },
        })
    }
}

/// The new-binding form.
#[derive(Debug, Clone)]
pub(crate) struct BindingsState {
    pub aim: Aim,
    pub mode: Mode,
    pub scale: f64,
    pub dead_zone: f64,
    /// Seconds a return takes, for the release setting.
    pub return_s: f64,
}

impl Default for BindingsState {
    fn default() -> Self {
        Self {
            aim: Aim::default(),
            mode: Mode::Absolute,
            scale: 0.25,
            dead_zone: 0.1,
            return_s: 0.3,
        }
    }
}

/// The panel, on the right in Perform mode.
pub(crate) fn bindings_panel(
    ctx: &StudioCtx<'_>,
    state: &mut BindingsState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    egui::Panel::right("bindings").resizable(true).default_size(280.0).show(ui, |ui| {
        ui.heading("Bindings");
        let devices = ctx.devices;
        if devices.pads().is_empty() {
            let why = devices.unavailable().map_or(String::new(), |w| format!(" ({w})"));
            ui.label(RichText::new(format!("No gamepad{why}")).color(Color32::from_gray(170)))
                .on_hover_text("Keys still drive bindings; connect a pad to use its sticks");
        } else {
            for pad in devices.pads() {
                ui.label(format!("Gamepad: {pad}"));
            }
        }
        let table = &ctx.session.project().bindings;
        let recording = ctx.take_live();
        ui.horizontal(|ui| {
            if ctx.pass_live() {
                if ui.button("Stop pass").clicked() {
                    actions.push(Action::StopPass { now: ctx.now });
                }
            } else if ui
                .add_enabled(
                    !table.bindings.is_empty() && !recording,
                    egui::Button::new("Record pass"),
                )
                .on_hover_text("Records every bound controller at once from the playhead")
                .clicked()
            {
                actions.push(Action::StartPass { now: ctx.now });
            }
            preset(ui, recording, actions);
        });
        egui::ScrollArea::vertical().show(ui, |ui| rows(ctx, state, table, ui, actions));
    });
}

fn preset(ui: &mut egui::Ui, recording: bool, actions: &mut Vec<Action>) {
    if ui
        .add_enabled(!recording, egui::Button::new("Two sticks"))
        .on_hover_text(
            "Preset: left stick and left trigger (depth) on the selected controller, right \
                 stick and right trigger on the next one",
        )
        .clicked()
    {
        actions.push(Action::BindPreset);
    }
}

/// The table with live values, the new-binding form and the release setting.
fn rows(
    ctx: &StudioCtx<'_>,
    state: &mut BindingsState,
    table: &BindingTable,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let devices = ctx.devices;
    let recording = ctx.take_live();
    ui.separator();
    if table.bindings.is_empty() {
        ui.label("No bindings yet: pick a target below and Learn.");
    }
    for (i, row) in table.bindings.iter().enumerate() {
        ui.horizontal(|ui| {
            let live = devices.value(&row.source);
            ui.label(RichText::new(row.source.to_string()).monospace());
            let project = ctx.session.project();
            let target = row.target.describe(&project.setup, &project.performance);
            ui.label(format!("-> {target}"));
            let mode = match row.mode {
                Mode::Absolute => "abs",
                Mode::Rate => "rate",
            };
            ui.label(
                RichText::new(format!("{mode} ×{:.2}", row.shape.scale))
                    .color(Color32::from_gray(150)),
            );
            ui.label(RichText::new(format!("{live:+.2}")).monospace())
                .on_hover_text("The source's live value");
            if ui.add_enabled(!recording, egui::Button::new(format!("Unbind {i}"))).clicked() {
                let mut next = table.clone();
                next.bindings.remove(i);
                actions.push(Action::Edit(Command::Bindings(next)));
            }
        });
    }
    ui.separator();
    new_binding(ctx, state, ui, actions);
    ui.separator();
    release(ctx, state, table, ui, actions);
}

fn new_binding(
    ctx: &StudioCtx<'_>,
    state: &mut BindingsState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let Some(selected) = ctx.selected() else {
        ui.label("Select a controller to bind it.");
        return;
    };
    let name = ctx.session.project().setup.set(selected).map_or("", |s| &s.controller_name);
    ui.label(format!("New binding on {name}"));
    ui.horizontal_wrapped(|ui| {
        for aim in Aim::ALL {
            ui.selectable_value(&mut state.aim, aim, aim.label())
                .on_hover_text("What the source moves: a set-frame axis or a view direction");
        }
    });
    ui.horizontal(|ui| {
        ui.selectable_value(&mut state.mode, Mode::Absolute, "Absolute")
            .on_hover_text("The controller sits at the grab point plus scale × value");
        ui.selectable_value(&mut state.mode, Mode::Rate, "Rate")
            .on_hover_text("The value is a speed: held keys and sticks keep it moving");
    });
    ui.horizontal(|ui| {
        let scale = ui.label("Scale");
        ui.add(egui::DragValue::new(&mut state.scale).speed(0.01).range(-10.0..=10.0))
            .labelled_by(scale.id)
            .on_hover_text("Character sizes per unit of input (per second for rate)");
        let dead = ui.label("Dead zone");
        ui.add(egui::DragValue::new(&mut state.dead_zone).speed(0.01).range(0.0..=0.9))
            .labelled_by(dead.id);
    });
    let top_layer = ctx.session.project().performance.layers_of(selected).last().map(|(id, _)| id);
    let bank = ctx.selection.bank(&ctx.session.project().setup);
    let row = state.aim.target(selected, top_layer, bank).map(|target| LearnRow {
        target,
        mode: state.mode,
        shape: Shape { dead_zone: state.dead_zone, scale: state.scale, ..Shape::default() },
    });
    if ctx.recording.learn.is_some() {
        ui.horizontal(|ui| {
            ui.label(RichText::new("Move a stick, press a button or a key...").strong());
            if ui.button("Cancel learning").clicked() {
                actions.push(Action::Learn(None));
            }
        });
    } else if ui
        .add_enabled(!ctx.take_live() && row.is_some(), egui::Button::new("Learn"))
        .on_hover_text("Binds the next stick, trigger, button or key that moves")
        .clicked()
    {
        actions.push(Action::Learn(row));
    }
}

fn release(
    ctx: &StudioCtx<'_>,
    state: &mut BindingsState,
    table: &BindingTable,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let Some(selected) = ctx.selected() else { return };
    let now = table.on_release(selected);
    ui.horizontal(|ui| {
        ui.label("On release");
        let mut returns = matches!(now, OnRelease::Return { .. });
        let mut changed = ui.selectable_value(&mut returns, false, "Hold").changed();
        changed |= ui.selectable_value(&mut returns, true, "Return").changed();
        if let OnRelease::Return { duration_s, .. } = now {
            state.return_s = duration_s;
        }
        if returns {
            let field = egui::DragValue::new(&mut state.return_s).speed(0.01).range(0.0..=5.0);
            changed |= ui.add(field.suffix(" s")).changed();
        }
        if changed {
            let mut next = table.clone();
            next.release.retain(|r| r.controller != selected);
            if returns {
                let on_release =
                    OnRelease::Return { to: RestPoint::PassStart, duration_s: state.return_s };
                next.release.push(ControllerRelease { controller: selected, on_release });
            }
            actions.push(Action::Edit(Command::Bindings(next)));
        }
    });
}
