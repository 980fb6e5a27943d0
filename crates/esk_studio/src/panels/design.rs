//! The design panel: the selected set (held pose, typed values, markers with their blend
//! weights) and the rig (manipulators to pick, new joints, locators and IK handles, presets).
//! Pose mode's held values and controllers are registered as a marker by "Add marker".

use egui::{Color32, RichText};
use esk_core::{
    ChannelMask, Command, Manipulator, ManipulatorId, ManipulatorKind, Pole, SetId, SetKind, Setup,
    SpaceAxes,
};
use esk_rig::{EulerOrder, JointId, Transform};

use crate::action::Action;
use crate::ctx::StudioCtx;
use crate::gizmo::Axes;
use crate::keymap::{self, Shortcut};
use crate::state::{Mode, NewManipulator, SelectHow};

/// Design-panel inputs that are not part of the document yet.
#[derive(Debug, Default)]
pub(crate) struct DesignState {
    pub set_name: String,
    pub sync_name: String,
    /// Joint for a new joint manipulator or locator; IK chain ends.
    pub joint: Option<usize>,
    pub ik_start: Option<usize>,
    pub ik_end: Option<usize>,
    /// Manipulator to add to the selected set.
    pub add_to_set: Option<ManipulatorId>,
    /// Channels a new joint manipulator drives: translation, rotation (`None` = the default:
    /// rotation, translation too for a root).
    pub joint_mask: Option<(bool, bool)>,
    /// A locator to aim the knee or elbow of a new IK handle at.
    pub ik_pole: Option<ManipulatorId>,
    /// A new IK handle's target along model axes (it follows the space joint's position, not
    /// its turn: feet that stay planted while the hips turn).
    pub ik_model_axes: bool,
    /// Control points of a new curve manipulator (`None`: 4).
    pub curve_points: Option<usize>,
    /// The selected set's cardinal functions and the revision and set they were fitted for.
    pub weights: Option<(u64, SetId, esk_rbf::Rbf)>,
    /// Its weights at the controller, recomputed each frame into this buffer.
    pub weights_now: Vec<f64>,
    /// A clip to take a pose from, and its frame.
    pub clip_path: String,
    pub clip_frame: usize,
    /// A joint picked in the viewport: the joint list opens and scrolls to it once.
    pub scroll_to: Option<JointId>,
    /// A proposed setup waiting for Apply, with a tick per item.
    pub suggestion: Option<Pending>,
    /// Markers from children keep mirrored sides in step (a hop) rather than alternating.
    pub phases_in_step: bool,
    /// The selected set's name field: the set, the name it was filled from, the text.
    pub rename: Option<(SetId, String, String)>,
}

/// A proposal on show: the items and whether each is ticked.
#[derive(Debug, Clone)]
pub(crate) struct Pending {
    pub suggestion: esk_core::suggest::Suggestion,
    pub manipulators: Vec<bool>,
    pub sets: Vec<bool>,
}

/// The right-hand design panel.
pub(crate) fn design_panel(
    ctx: &StudioCtx<'_>,
    state: &mut DesignState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    egui::Panel::right("design").resizable(true).default_size(380.0).show(ui, |ui| {
        handle_axes(ctx, ui, actions);
        // The selected set and the rig scroll apart: a pick that scrolls the joint list to
        // its row never scrolls the set's buttons out of view.
        let half = 0.5 * ui.available_height();
        egui::ScrollArea::vertical().id_salt("selected set").max_height(half).show(ui, |ui| {
            selected_set(ctx, state, ui, actions);
        });
        ui.separator();
        egui::ScrollArea::vertical().id_salt("rig").show(ui, |ui| {
            egui::CollapsingHeader::new("Rig").default_open(true).show(ui, |ui| {
                rig(ctx, state, ui, actions);
            });
        });
    });
}

/// Which axes the handles follow, with Ctrl's snapping said.
fn handle_axes(ctx: &StudioCtx<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    ui.horizontal_wrapped(|ui| {
        ui.label("Handle axes").on_hover_text(
            "Rings turn about these axes; arrows move along the value's own space unless World. \
             Ctrl snaps turns to 15° and moves to 1 % of the character's size",
        );
        let mut axes = ctx.view.gizmo_axes;
        ui.selectable_value(&mut axes, Axes::Local, "Local");
        ui.selectable_value(&mut axes, Axes::Parent, "Parent");
        ui.selectable_value(&mut axes, Axes::World, "World");
        if axes != ctx.view.gizmo_axes {
            actions.push(Action::GizmoAxes(axes));
        }
    });
}

/// In the outliner: make a synchronizing set over the picked top controllers.
pub(crate) fn sync_controls(
    ctx: &StudioCtx<'_>,
    state: &mut DesignState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let setup = &ctx.session.project().setup;
    let names: Vec<&str> = ctx
        .selection
        .sync_children
        .iter()
        .filter_map(|c| setup.set(*c).ok().map(|s| s.controller_name.as_str()))
        .collect();
    ui.label(if names.is_empty() {
        "Tick top controllers to synchronize them.".to_owned()
    } else {
        format!("Picked: {}", names.join(", "))
    });
    ui.horizontal_wrapped(|ui| {
        let label = ui.label("Synchronizing set name");
        ui.add(egui::TextEdit::singleline(&mut state.sync_name).desired_width(120.0))
            .labelled_by(label.id);
    });
    if ui.add_enabled(!names.is_empty(), egui::Button::new("Create synchronizing set")).clicked() {
        actions.push(Action::CreateSync);
    }
}

fn selected_set(
    ctx: &StudioCtx<'_>,
    state: &mut DesignState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let Some(id) = ctx.selected() else {
        ui.label("Select or create a set to pose it.");
        return;
    };
    let setup = &ctx.session.project().setup;
    let Ok(set) = setup.set(id) else { return };
    ui.horizontal_wrapped(|ui| {
        let label = ui.heading("Set");
        // The name, editable in place: filled again when another set is selected or the name
        // changes elsewhere (Undo); Enter renames.
        if !state.rename.as_ref().is_some_and(|(s, from, _)| *s == id && *from == set.name) {
            state.rename = Some((id, set.name.clone(), set.name.clone()));
        }
        if let Some((_, _, text)) = state.rename.as_mut() {
            let field = ui
                .add(egui::TextEdit::singleline(text).desired_width(120.0))
                .labelled_by(label.id)
                .on_hover_text(
                    "Enter renames the set (and its controller, if it bore the set's name)",
                );
            if field.lost_focus()
                && ui.input(|i| i.key_pressed(egui::Key::Enter))
                && *text != set.name
            {
                actions.push(Action::Edit(Command::SetRename { set: id, name: text.clone() }));
            }
        }
        if ui.button("Delete set").on_hover_text(format!("Delete set {}", set.name)).clicked() {
            actions.push(Action::DeleteSet(id));
        }
        if matches!(set.kind, SetKind::Individual { .. })
            && ui
                .button("Mirror set")
                .on_hover_text("Make this set's mirror image on the other side, markers and all")
                .clicked()
        {
            actions.push(Action::MirrorSet(id));
        }
    });
    let held = held_for(ctx, setup, id);
    if held {
        ui.label(
            RichText::new("Posing: the set's output is overridden")
                .color(Color32::from_rgb(240, 200, 80)),
        );
    }
    ui.horizontal_wrapped(|ui| {
        if ui.button("Add marker").clicked() {
            actions.push(Action::AddMarker);
        }
        if ui.add_enabled(held, egui::Button::new("Cancel pose")).clicked() {
            actions.push(Action::CancelPose);
        }
        if setup.is_top(id)
            && ui
                .add_enabled(set.markers.len() >= 2, egui::Button::new("Key a cycle"))
                .on_hover_text(
                    "A new layer keying the controller at each marker in turn over the \
                     timeline, looping",
                )
                .clicked()
        {
            actions.push(Action::KeyCycle(id));
        }
    });
    match &set.kind {
        SetKind::Individual { manipulators } => {
            for manipulator in manipulators {
                value_editor(ctx, ui, *manipulator, actions);
            }
            clip_pose(state, ui, actions);
            add_manipulator_to_set(ctx, state, ui, id, actions);
        }
        SetKind::Synchronizing { children } => {
            ui.label("Drag the children's controllers to make a pose.");
            ui.horizontal_wrapped(|ui| {
                let mut alternate = !state.phases_in_step;
                ui.checkbox(&mut alternate, "Alternate sides").on_hover_text(
                    "A mirrored child (R after L) takes the marker half a cycle later: a walk, \
                     not a hop",
                );
                state.phases_in_step = !alternate;
                let button = egui::Button::new("Markers from children");
                if ui
                    .add_enabled(set.markers.is_empty(), button)
                    .on_hover_text(
                        "One marker per phase: each child at its own marker of that number",
                    )
                    .clicked()
                {
                    actions.push(Action::PhaseMarkers { set: id, alternate });
                }
            });
            for child in children {
                if let Ok(c) = setup.set(*child) {
                    let at = ctx.posing.controllers.contains_key(child);
                    ui.label(format!("{}{}", c.controller_name, if at { " (held)" } else { "" }));
                }
            }
        }
    }
    ui.separator();
    marker_list(ctx, state, ui, id, actions);
}

/// Whether pose mode holds anything this set registers.
fn held_for(ctx: &StudioCtx<'_>, setup: &Setup, id: SetId) -> bool {
    match setup.set(id).map(|s| &s.kind) {
        Ok(SetKind::Individual { manipulators }) => {
            manipulators.iter().any(|m| ctx.posing.values.contains_key(m))
        }
        Ok(SetKind::Synchronizing { children }) => {
            children.iter().any(|c| ctx.posing.controllers.contains_key(c))
        }
        Err(_) => false,
    }
}

/// Typed values of one manipulator: translation and Euler degrees, as held or as currently
/// evaluated; which channel groups the set drives; an IK target's planted axes.
fn value_editor(
    ctx: &StudioCtx<'_>,
    ui: &mut egui::Ui,
    id: ManipulatorId,
    actions: &mut Vec<Action>,
) {
    let Ok(manipulator) = ctx.session.project().setup.manipulator(id) else { return };
    let Some(slot) = ctx.session.evaluator().manipulator_slot(id) else { return };
    let mut value = ctx.session.buffers().values[slot];
    let held = ctx.posing.values.contains_key(&id);
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        let name = RichText::new(&manipulator.name);
        ui.label(if held { name.color(Color32::from_rgb(240, 200, 80)) } else { name });
        // Which channels the set drives: toggling one group keeps the other as it is.
        let mask = manipulator.mask;
        let (mut t, mut r) = (mask.any_translation(), mask.any_rotation());
        let toggled_t =
            ui.checkbox(&mut t, "T").on_hover_text("The set drives translation").changed();
        let toggled_r = ui.checkbox(&mut r, "R").on_hover_text("The set drives rotation").changed();
        if toggled_t || toggled_r {
            let group = |on: bool, bits: u8, current: u8| {
                if on { current | bits } else { current & !bits }
            };
            let mut bits = mask.0;
            if toggled_t {
                bits = group(t, ChannelMask::T.0, bits);
            }
            if toggled_r {
                bits = group(r, ChannelMask::R.0, bits);
            }
            let mask = ChannelMask(bits);
            actions.push(Action::Edit(Command::ManipulatorMask { manipulator: id, mask }));
        }
        if let ManipulatorKind::Ik(ik) = manipulator.kind {
            let mut planted = ik.axes == SpaceAxes::Model;
            if ui
                .checkbox(&mut planted, "planted")
                .on_hover_text(
                    "Target along model axes: it follows the space joint's position, not its \
                     turn. Markers keep their values, read along the new axes",
                )
                .changed()
            {
                let axes = if planted { SpaceAxes::Model } else { SpaceAxes::Joint };
                actions.push(Action::Edit(Command::IkAxes { manipulator: id, axes }));
            }
        }
        if let ManipulatorKind::Curve(_) = manipulator.kind {
            // A curve's translation x and y are its twists at the chain's ends, radians.
            for (label, v) in
                [("roll start", &mut value.translation.x), ("roll end", &mut value.translation.y)]
            {
                let mut degrees = v.to_degrees();
                let field = egui::DragValue::new(&mut degrees)
                    .speed(0.5)
                    .suffix(" deg")
                    .prefix(format!("{label} "));
                if ui.add(field).changed() {
                    *v = degrees.to_radians();
                    changed = true;
                }
            }
        } else if manipulator.mask.any_translation() {
            for (axis, v) in ["x", "y", "z"].iter().zip(value.translation.as_mut()) {
                changed |= ui
                    .add(egui::DragValue::new(v).speed(0.002).prefix(format!("{axis} ")))
                    .changed();
            }
        }
    });
    if manipulator.mask.any_rotation() {
        ui.horizontal_wrapped(|ui| {
            ui.add_space(12.0);
            let order = match manipulator.kind {
                ManipulatorKind::Joint { rotate_order, .. } => rotate_order,
                _ => EulerOrder::Xyz,
            };
            let mut degrees = order.from_quat(value.rotation) * (180.0 / std::f64::consts::PI);
            let mut turned = false;
            for (axis, v) in ["rx", "ry", "rz"].iter().zip(degrees.as_mut()) {
                turned |= ui
                    .add(
                        egui::DragValue::new(v)
                            .speed(0.5)
                            .suffix(" deg")
                            .prefix(format!("{axis} ")),
                    )
                    .changed();
            }
            if turned {
                value.rotation = order.to_quat(degrees * (std::f64::consts::PI / 180.0));
                changed = true;
            }
        });
    }
    if changed {
        actions.push(Action::Hold(id, value));
    }
}

/// "Pose from clip": a file and frame whose joints the set's manipulators take.
fn clip_pose(state: &mut DesignState, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    ui.horizontal_wrapped(|ui| {
        ui.label("Clip");
        ui.add(egui::TextEdit::singleline(&mut state.clip_path).desired_width(150.0));
        ui.add(egui::DragValue::new(&mut state.clip_frame).prefix("frame "));
        if ui
            .button("Pose from clip")
            .on_hover_text("Hold the set's manipulators at this frame of a .bvh, .glb or .amc clip")
            .clicked()
        {
            let path = std::path::PathBuf::from(state.clip_path.trim());
            actions.push(Action::PoseFromClip { path, frame: state.clip_frame });
        }
    });
}

fn add_manipulator_to_set(
    ctx: &StudioCtx<'_>,
    state: &mut DesignState,
    ui: &mut egui::Ui,
    set: SetId,
    actions: &mut Vec<Action>,
) {
    let setup = &ctx.session.project().setup;
    let Ok(bank) = setup.set(set).map(|s| s.bank) else { return };
    let free =
        || setup.manipulators().filter(move |(m, _)| setup.set_of_manipulator(bank, *m).is_none());
    if free().next().is_none() {
        return;
    }
    ui.horizontal_wrapped(|ui| {
        let text = state
            .add_to_set
            .and_then(|m| free().find(|(f, _)| *f == m))
            .map_or("(manipulator)", |(_, man)| man.name.as_str());
        egui::ComboBox::from_id_salt("add to set").selected_text(text).show_ui(ui, |ui| {
            for (m, man) in free() {
                ui.selectable_value(&mut state.add_to_set, Some(m), &man.name);
            }
        });
        if let Some(manipulator) = state.add_to_set
            && ui
                .button("Add to set")
                .on_hover_text("Earlier markers take its current value")
                .clicked()
            && let Some(slot) = ctx.session.evaluator().manipulator_slot(manipulator)
        {
            let value = ctx.session.buffers().values[slot];
            actions.push(Action::Edit(Command::SetAddManipulator { set, manipulator, value }));
            state.add_to_set = None;
        }
    });
}

/// The set's markers, each with its share of the blend at the controller: go to, re-pose,
/// delete.
fn marker_list(
    ctx: &StudioCtx<'_>,
    state: &mut DesignState,
    ui: &mut egui::Ui,
    id: SetId,
    actions: &mut Vec<Action>,
) {
    let setup = &ctx.session.project().setup;
    let Ok(set) = setup.set(id) else { return };
    ui.horizontal(|ui| {
        ui.label(format!("{} markers", set.markers.len()));
        let mut symmetric = ctx.selection.symmetric;
        if ui
            .checkbox(&mut symmetric, "Symmetric editing")
            .on_hover_text(
                "A re-pose also re-poses the mirror set's marker of the same number, mirrored",
            )
            .changed()
        {
            actions.push(Action::Symmetric(symmetric));
        }
    });
    let evaluator = ctx.session.evaluator();
    let controller = evaluator.slot(id).map(|slot| ctx.session.buffers().controllers[slot]);
    // The cardinal functions change only with the document: fitted once per revision.
    let revision = ctx.session.revision();
    if state.weights.as_ref().is_none_or(|(r, s, _)| (*r, *s) != (revision, id)) {
        state.weights = setup.marker_weights(id).map(|fit| (revision, id, fit));
    }
    state.weights_now.clear();
    if let (Some(x), Some((_, _, fit))) = (controller, &state.weights) {
        state.weights_now.resize(fit.channels(), 0.0);
        fit.eval_into(x, &mut state.weights_now);
    }
    for (index, marker) in set.markers.iter().enumerate() {
        ui.horizontal_wrapped(|ui| {
            let n = index + 1;
            ui.label(format!("Marker {n}"));
            let w = state.weights_now.get(index).copied().unwrap_or(0.0);
            ui.add(
                egui::ProgressBar::new(w.clamp(0.0, 1.0) as f32)
                    .desired_width(70.0)
                    .text(format!("{:.2}", if w.abs() < 5e-3 { 0.0 } else { w })),
            )
            .on_hover_text("This marker's share of the blend at the controller");
            if ui.small_button(format!("Go to {n}")).clicked() {
                actions.push(Action::HoldController(id, marker.position));
            }
            if ui.small_button(format!("Re-pose {n}")).clicked() {
                actions.push(Action::Repose { set: id, index });
            }
            if ui
                .small_button(format!("Mirror pose {n}"))
                .on_hover_text(
                    "Hold this marker's pose mirrored, sides swapped (then Add marker or Re-pose)",
                )
                .clicked()
            {
                actions.push(Action::MirrorPose { set: id, index });
            }
            if ui.small_button(format!("Delete marker {n}")).clicked() {
                actions.push(Action::Edit(Command::MarkerRemove { set: id, index }));
            }
        });
    }
}

/// "Suggest setup", and a proposal on show: a tick per manipulator and set, Apply, Dismiss.
fn suggestion(state: &mut DesignState, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let Some(pending) = &state.suggestion else {
        if ui
            .button("Suggest setup")
            .on_hover_text(
                "Propose manipulators and sets from the skeleton: limbs, spine, tails, fins",
            )
            .clicked()
        {
            actions.push(Action::Suggest);
        }
        return;
    };
    let suggestion = &pending.suggestion;
    ui.label(RichText::new("Suggested setup (untick what you do not want)").strong());
    for reason in &suggestion.reasons {
        ui.label(RichText::new(reason).color(Color32::from_gray(150)));
    }
    for (k, item) in suggestion.manipulators.iter().enumerate() {
        let mut on = pending.manipulators[k];
        if ui.checkbox(&mut on, &item.manipulator.name).on_hover_text(&item.reason).changed() {
            actions.push(Action::Tick { manipulator: true, set: k, on });
        }
    }
    for (k, set) in suggestion.sets.iter().enumerate() {
        let mut on = pending.sets[k];
        if ui.checkbox(&mut on, format!("Set {}", set.name)).on_hover_text(&set.reason).changed() {
            actions.push(Action::Tick { manipulator: false, set: k, on });
        }
    }
    ui.horizontal(|ui| {
        if ui.button("Apply suggestion").clicked() {
            actions.push(Action::ApplySuggestion);
        }
        if ui.button("Dismiss suggestion").clicked() {
            actions.push(Action::DismissSuggestion);
        }
    });
    ui.separator();
}

/// The selected joints and what one action makes of them.
fn selected_joints(ctx: &StudioCtx<'_>, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let skeleton = &ctx.session.character().skeleton;
    let joints = &ctx.selection.joints;
    if joints.is_empty() {
        ui.label("Click a joint in the viewport (shift adds, drag a box for several).");
    } else {
        let names: Vec<&str> = joints.iter().map(|j| skeleton.name(*j)).collect();
        ui.label(format!("Selected: {}", names.join(", ")));
    }
    ui.horizontal_wrapped(|ui| {
        for (label, shortcut) in [
            ("Rotate", Shortcut::Make(NewManipulator::Rotate)),
            ("Rotate + move", Shortcut::Make(NewManipulator::RotateMove)),
            ("IK to here", Shortcut::Make(NewManipulator::Ik)),
            ("Set from selected", Shortcut::SetFromSelection),
        ] {
            let key = keymap::key_of(shortcut, Mode::Design).map(|k| k.name()).unwrap_or_default();
            let button = egui::Button::new(format!("{label} ({key})"));
            if ui
                .add_enabled(!joints.is_empty(), button)
                .on_hover_text(keymap::what(shortcut))
                .clicked()
            {
                actions.push(shortcut.action());
            }
        }
    });
}

/// Every joint as a tree, to pick from where the viewport cannot (coincident joints, a camera
/// inside the character); it opens and scrolls to a joint picked in the viewport.
fn joint_list(
    ctx: &StudioCtx<'_>,
    state: &mut DesignState,
    ui: &mut egui::Ui,
    actions: &mut Vec<Action>,
) {
    let skeleton = &ctx.session.character().skeleton;
    let scroll_to = state.scroll_to.take();
    egui::CollapsingHeader::new(format!("Joints ({})", skeleton.len()))
        .open(scroll_to.map(|_| true))
        .show(ui, |ui| {
            for joint in skeleton.joints() {
                ui.horizontal(|ui| {
                    ui.add_space(10.0 * skeleton.depth(joint) as f32);
                    let selected = ctx.selection.joints.contains(&joint);
                    let row = ui.selectable_label(selected, skeleton.name(joint));
                    if row.clicked() {
                        let shift = ui.input(|i| i.modifiers.shift);
                        let how = if shift { SelectHow::Toggle } else { SelectHow::Replace };
                        let joints = vec![joint];
                        actions.push(Action::SelectJoints { joints, how, from_viewport: false });
                    }
                    if scroll_to == Some(joint) {
                        row.scroll_to_me(Some(egui::Align::Center));
                    }
                });
            }
        });
}

/// The rig: the selected joints, manipulators to pick for a new set, and new joints,
/// locators and IK handles.
fn rig(ctx: &StudioCtx<'_>, state: &mut DesignState, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
    let setup = &ctx.session.project().setup;
    let skeleton = &ctx.session.character().skeleton;
    suggestion(state, ui, actions);
    selected_joints(ctx, ui, actions);
    joint_list(ctx, state, ui, actions);
    ui.separator();
    ui.label("Manipulators (pick to make a set):");
    for (id, manipulator) in setup.manipulators() {
        let bank = ctx.selection.bank(setup);
        let owner = setup.set_of_manipulator(bank, id).and_then(|s| setup.set(s).ok());
        ui.horizontal_wrapped(|ui| {
            let mut picked = ctx.selection.picked.contains(&id);
            if ui
                .add_enabled(owner.is_none(), egui::Checkbox::new(&mut picked, &manipulator.name))
                .changed()
            {
                actions.push(Action::Pick(id, picked));
            }
            let kind = match manipulator.kind {
                ManipulatorKind::Joint { .. } => "joint",
                ManipulatorKind::Ik(_) => "IK",
                ManipulatorKind::Locator { .. } => "locator",
                ManipulatorKind::Curve(_) => "curve",
            };
            let note = owner.map_or(kind.to_owned(), |s| format!("{kind}, in {}", s.name));
            ui.label(RichText::new(note).color(Color32::from_gray(150)));
        });
    }
    ui.horizontal_wrapped(|ui| {
        let label = ui.label("Set name");
        ui.add(egui::TextEdit::singleline(&mut state.set_name).desired_width(160.0))
            .labelled_by(label.id);
    });
    let picked = !ctx.selection.picked.is_empty();
    if ui.add_enabled(picked, egui::Button::new("Create set")).clicked() {
        actions.push(Action::CreateSet);
    }
    ui.separator();
    let joint_name = |j: Option<usize>| {
        j.map_or("(joint)".to_owned(), |j| skeleton.name(JointId(j as u32)).to_owned())
    };
    let joint_combo = |ui: &mut egui::Ui, id: &str, value: &mut Option<usize>| {
        egui::ComboBox::from_id_salt(id).selected_text(joint_name(*value)).show_ui(ui, |ui| {
            for joint in skeleton.joints() {
                ui.selectable_value(value, Some(joint.index()), skeleton.name(joint));
            }
        });
    };
    ui.horizontal_wrapped(|ui| {
        joint_combo(ui, "joint", &mut state.joint);
        if let Some(joint) = state.joint.map(|j| JointId(j as u32)) {
            let default = Manipulator::joint(skeleton, joint);
            let (mut t, mut r) = state
                .joint_mask
                .unwrap_or((default.mask.any_translation(), default.mask.any_rotation()));
            let changed = ui.checkbox(&mut t, "T").changed() | ui.checkbox(&mut r, "R").changed();
            if changed {
                state.joint_mask = Some((t, r));
            }
            if ui.add_enabled(t || r, egui::Button::new("Add joint")).clicked() {
                let t_bits = if t { ChannelMask::T.0 } else { 0 };
                let r_bits = if r { ChannelMask::R.0 } else { 0 };
                let mask = ChannelMask(t_bits | r_bits);
                let manipulator = Manipulator { mask, ..default };
                actions.push(Action::Edit(Command::ManipulatorAdd(manipulator)));
            }
            if ui.button("Add locator").clicked() {
                let name = format!("{}_locator", skeleton.name(joint));
                actions.push(Action::Edit(Command::ManipulatorAdd(Manipulator {
                    name,
                    kind: ManipulatorKind::Locator {
                        parent: Some(joint),
                        rest: Transform::IDENTITY,
                        axes: SpaceAxes::Joint,
                    },
                    mask: ChannelMask::T,
                })));
            }
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("IK");
        joint_combo(ui, "ik start", &mut state.ik_start);
        joint_combo(ui, "ik end", &mut state.ik_end);
        let locators = || {
            setup.manipulators().filter(|(_, m)| matches!(m.kind, ManipulatorKind::Locator { .. }))
        };
        let pole_name = state
            .ik_pole
            .and_then(|p| locators().find(|(id, _)| *id == p))
            .map_or("rest pole".to_owned(), |(_, m)| format!("pole {}", m.name));
        egui::ComboBox::from_id_salt("ik pole").selected_text(pole_name).show_ui(ui, |ui| {
            ui.selectable_value(&mut state.ik_pole, None, "rest pole");
            for (id, m) in locators() {
                ui.selectable_value(&mut state.ik_pole, Some(id), format!("pole {}", m.name));
            }
        });
        ui.checkbox(&mut state.ik_model_axes, "planted target").on_hover_text(
            "Target along model axes: it follows the space joint's position but not its turn, \
             so a planted foot stays put while the hips turn",
        );
        if let (Some(start), Some(end)) = (state.ik_start, state.ik_end)
            && ui.button("Add IK handle").clicked()
        {
            let (start, end) = (JointId(start as u32), JointId(end as u32));
            let name = format!("{}_ik", skeleton.name(end));
            let mut handle = Manipulator::ik(skeleton, &name, start, end);
            if let ManipulatorKind::Ik(ik) = &mut handle.kind {
                if let Some(pole) = state.ik_pole {
                    ik.pole = Pole::Locator(pole);
                }
                if state.ik_model_axes {
                    ik.axes = SpaceAxes::Model;
                }
            }
            actions.push(Action::Edit(Command::ManipulatorAdd(handle)));
        }
    });
    ui.horizontal_wrapped(|ui| {
        let mut points = state.curve_points.unwrap_or(4);
        let label = ui.label("Curve on the chain above,");
        if ui
            .add(
                egui::DragValue::new(&mut points)
                    .range(2..=esk_core::MAX_CURVE_POINTS)
                    .suffix(" points"),
            )
            .labelled_by(label.id)
            .changed()
        {
            state.curve_points = Some(points);
        }
        let chain = state.ik_start.zip(state.ik_end);
        let add = ui.add_enabled(chain.is_some(), egui::Button::new("Add curve")).on_hover_text(
            "A curve manipulator (spline IK) on the chain from the IK start to the IK end: its \
             control points are locators fitted to the rest pose, which sets move like any \
             channel; planted as the IK target box says",
        );
        if let Some((start, end)) = chain
            && add.clicked()
        {
            actions.push(Action::AddCurve {
                start: JointId(start as u32),
                end: JointId(end as u32),
                points,
                planted: state.ik_model_axes,
            });
        }
    });
    if ui
        .button("IK presets")
        .on_hover_text("An IK handle for every limb: upper arm or thigh to hand or foot")
        .clicked()
    {
        actions.push(Action::LimbPresets);
    }
}
