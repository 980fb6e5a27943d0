//! Design mode: manipulators (the rig), individual and synchronizing sets, and pose mode —
//! held manipulator values and controller positions that "Add marker" registers as a spatial
//! keyframe and "Cancel pose" drops. Every edit is a command through the history.

use std::collections::BTreeSet;

use egui::{Color32, Pos2, Rect, RichText, Stroke};
use esk_core::{
    Camera, ChannelMask, Command, Manipulator, ManipulatorId, ManipulatorKind, ManipulatorValue,
    Marker, Pole, SetId, SetKind, Setup, SpaceAxes,
};
use esk_rig::{EulerOrder, JointId, Transform, rigid, rotation_of};
use glam::{DAffine3, DQuat, DVec3};

use crate::app::{Grab, Studio};
use crate::view;

/// Design-panel inputs that are not part of the document yet.
#[derive(Debug, Default)]
pub struct DesignState {
    /// Manipulators picked for a new individual set.
    pub picked: BTreeSet<ManipulatorId>,
    pub set_name: String,
    /// Top controllers picked for a new synchronizing set, in pick order.
    pub sync_children: Vec<SetId>,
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
    /// The selected set's cardinal functions and the revision and set they were fitted for.
    pub weights: Option<(u64, SetId, esk_rbf::Rbf)>,
    /// A clip to take a pose from, and its frame.
    pub clip_path: String,
    pub clip_frame: usize,
}

/// Names of limb chains' first joints, for the IK presets (ASF, Mixamo, cgspeed, ours).
const LIMB_STARTS: [&str; 8] =
    ["upperarm", "upper_arm", "humerus", "thigh", "femur", "upleg", "shoulder", "hip"];

/// The legs among them, whose presets measure the foot target along model axes.
const LEG_STARTS: [&str; 4] = ["thigh", "femur", "upleg", "hip"];

impl Studio {
    /// Types the name of the next individual set (the panel's text field).
    pub fn design_set_name(&mut self, name: &str) {
        self.design.set_name = name.to_owned();
    }

    /// Types the name of the next synchronizing set.
    pub fn design_sync_name(&mut self, name: &str) {
        self.design.sync_name = name.to_owned();
    }

    /// The right-hand design panel.
    pub(crate) fn design_panel(&mut self, ui: &mut egui::Ui) {
        egui::Panel::right("design").resizable(true).default_size(380.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                self.selected_set_controls(ui);
                ui.separator();
                egui::CollapsingHeader::new("Rig").default_open(true).show(ui, |ui| {
                    self.rig_controls(ui);
                });
            });
        });
    }

    fn rig_controls(&mut self, ui: &mut egui::Ui) {
        // Drawn over borrowed setup and skeleton; edits run after drawing.
        let mut commands = Vec::new();
        let (mut create_set, mut presets) = (false, false);
        let setup = &self.session.project().setup;
        let skeleton = &self.session.character().skeleton;
        let design = &mut self.design;
        ui.label("Manipulators (pick to make a set):");
        for (id, manipulator) in setup.manipulators() {
            let owner = setup.set_of_manipulator(id).and_then(|s| setup.set(s).ok());
            ui.horizontal_wrapped(|ui| {
                let mut picked = design.picked.contains(&id);
                let free = owner.is_none();
                if ui
                    .add_enabled(free, egui::Checkbox::new(&mut picked, &manipulator.name))
                    .changed()
                {
                    if picked {
                        design.picked.insert(id);
                    } else {
                        design.picked.remove(&id);
                    }
                }
                let kind = match manipulator.kind {
                    ManipulatorKind::Joint { .. } => "joint",
                    ManipulatorKind::Ik(_) => "IK",
                    ManipulatorKind::Locator { .. } => "locator",
                };
                let note = owner.map_or(kind.to_owned(), |s| format!("{kind}, in {}", s.name));
                ui.label(RichText::new(note).color(Color32::from_gray(150)));
            });
        }
        ui.horizontal_wrapped(|ui| {
            ui.label("Set name");
            ui.add(egui::TextEdit::singleline(&mut design.set_name).desired_width(160.0));
        });
        if ui.add_enabled(!design.picked.is_empty(), egui::Button::new("Create set")).clicked() {
            create_set = true;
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
            joint_combo(ui, "joint", &mut design.joint);
            if let Some(joint) = design.joint.map(|j| JointId(j as u32)) {
                let default = Manipulator::joint(skeleton, joint);
                let (mut t, mut r) = design
                    .joint_mask
                    .unwrap_or((default.mask.any_translation(), default.mask.any_rotation()));
                let changed =
                    ui.checkbox(&mut t, "T").changed() | ui.checkbox(&mut r, "R").changed();
                if changed {
                    design.joint_mask = Some((t, r));
                }
                if ui.add_enabled(t || r, egui::Button::new("Add joint")).clicked() {
                    let t_bits = if t { ChannelMask::T.0 } else { 0 };
                    let r_bits = if r { ChannelMask::R.0 } else { 0 };
                    let mask = ChannelMask(t_bits | r_bits);
                    commands.push(Command::ManipulatorAdd(Manipulator { mask, ..default }));
                }
                if ui.button("Add locator").clicked() {
                    let name = format!("{}_locator", skeleton.name(joint));
                    commands.push(Command::ManipulatorAdd(Manipulator {
                        name,
                        kind: ManipulatorKind::Locator {
                            parent: Some(joint),
                            rest: Transform::IDENTITY,
                        },
                        mask: ChannelMask::T,
                    }));
                }
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.label("IK");
            joint_combo(ui, "ik start", &mut design.ik_start);
            joint_combo(ui, "ik end", &mut design.ik_end);
            let locators: Vec<(ManipulatorId, String)> = setup
                .manipulators()
                .filter(|(_, m)| matches!(m.kind, ManipulatorKind::Locator { .. }))
                .map(|(id, m)| (id, m.name.clone()))
                .collect();
            let pole_name = design
                .ik_pole
                .and_then(|p| locators.iter().find(|(id, _)| *id == p))
                .map_or("rest pole".to_owned(), |(_, n)| format!("pole {n}"));
            egui::ComboBox::from_id_salt("ik pole").selected_text(pole_name).show_ui(ui, |ui| {
                ui.selectable_value(&mut design.ik_pole, None, "rest pole");
                for (id, name) in &locators {
                    ui.selectable_value(&mut design.ik_pole, Some(*id), format!("pole {name}"));
                }
            });
            ui.checkbox(&mut design.ik_model_axes, "planted target").on_hover_text(
                "Target along model axes: it follows the space joint's position but not its turn, \
                 so a planted foot stays put while the hips turn",
            );
            if let (Some(start), Some(end)) = (design.ik_start, design.ik_end)
                && ui.button("Add IK handle").clicked()
            {
                let (start, end) = (JointId(start as u32), JointId(end as u32));
                let name = format!("{}_ik", skeleton.name(end));
                let mut handle = Manipulator::ik(skeleton, &name, start, end);
                if let ManipulatorKind::Ik(ik) = &mut handle.kind {
                    if let Some(pole) = design.ik_pole {
                        ik.pole = Pole::Locator(pole);
                    }
                    if design.ik_model_axes {
                        ik.axes = SpaceAxes::Model;
                    }
                }
                commands.push(Command::ManipulatorAdd(handle));
            }
        });
        if ui
            .button("IK presets")
            .on_hover_text("An IK handle for every limb: upper arm or thigh to hand or foot")
            .clicked()
        {
            presets = true;
        }
        for command in commands {
            self.execute(command);
        }
        if create_set {
            self.create_individual_set();
        }
        if presets {
            self.add_limb_presets();
        }
    }

    /// Two-bone IK handles on every chain whose first joint is named like a limb's.
    fn add_limb_presets(&mut self) {
        let skeleton = self.session.character().skeleton.clone();
        let setup = &self.session.project().setup;
        let mut commands = Vec::new();
        for start in skeleton.joints() {
            let name = skeleton.name(start).to_ascii_lowercase();
            if !LIMB_STARTS.iter().any(|s| name.contains(s)) {
                continue;
            }
            let Some(middle) = skeleton.children(start).next() else { continue };
            let Some(end) = skeleton.children(middle).next() else { continue };
            let handle = format!("{}_ik", skeleton.name(end));
            let covered = setup.manipulators().any(|(_, m)| {
                matches!(m.kind, ManipulatorKind::Ik(ik) if ik.start == start && ik.end == end)
            });
            if !covered && setup.manipulator_by_name(&handle).is_none() {
                let mut manipulator = Manipulator::ik(&skeleton, &handle, start, end);
                if let ManipulatorKind::Ik(ik) = &mut manipulator.kind
                    && LEG_STARTS.iter().any(|s| name.contains(s))
                {
                    // Feet stay planted while the hips turn.
                    ik.axes = SpaceAxes::Model;
                }
                commands.push(Command::ManipulatorAdd(manipulator));
            }
        }
        if commands.is_empty() {
            self.status = "IK presets: no limb chain without a handle".into();
        } else {
            self.execute(Command::Batch(commands));
        }
    }

    /// The controller position, in the new set's frame, near `world`.
    fn new_controller(&self, kind: &SetKind, world: DVec3) -> DVec3 {
        let character = self.session.character();
        let mut scratch = self.session.project().setup.clone();
        let added = match kind {
            SetKind::Individual { manipulators } => {
                scratch.set_add_individual(character, "\u{0}new", manipulators.clone(), world)
            }
            SetKind::Synchronizing { children } => {
                scratch.set_add_synchronizing(character, "\u{0}new", children.clone(), world)
            }
        };
        let frame = added.and_then(|id| scratch.frame(&character.skeleton, id));
        match frame {
            Ok(esk_core::Frame::Joint(joint)) => {
                let model = &self.session.buffers().model_from_joint;
                rigid(&model[joint.index()]).inverse().transform_point3(world)
            }
            // World frame, or an error the real command will report.
            _ => world,
        }
    }

    pub(crate) fn create_individual_set(&mut self) {
        let manipulators: Vec<ManipulatorId> = self.design.picked.iter().copied().collect();
        let handles: Vec<DVec3> =
            manipulators.iter().filter_map(|m| self.handle_world(*m)).collect();
        let centre = handles.iter().sum::<DVec3>() / handles.len().max(1) as f64;
        let lift = DVec3::Y * 0.1 * self.session.character().rest_extent();
        let kind = SetKind::Individual { manipulators: manipulators.clone() };
        let controller = self.new_controller(&kind, centre + lift);
        let name = self.next_set_name(&self.design.set_name.clone());
        if self.execute(Command::SetAddIndividual { name: name.clone(), manipulators, controller })
        {
            self.selected = self.session.project().setup.set_by_name(&name);
            self.reframe_if_hidden();
            self.design.picked.clear();
            self.design.set_name.clear();
        }
    }

    pub(crate) fn create_synchronizing_set(&mut self) {
        let children = self.design.sync_children.clone();
        let worlds: Vec<DVec3> =
            view::controller_worlds(self.session.evaluator(), self.session.buffers())
                .into_iter()
                .filter(|(id, _)| children.contains(id))
                .map(|(_, w)| w)
                .collect();
        let centre = worlds.iter().sum::<DVec3>() / worlds.len().max(1) as f64;
        let lift = DVec3::Y * 0.12 * self.session.character().rest_extent();
        let kind = SetKind::Synchronizing { children: children.clone() };
        let controller = self.new_controller(&kind, centre + lift);
        let name = self.next_set_name(&self.design.sync_name.clone());
        if self.execute(Command::SetAddSynchronizing { name: name.clone(), children, controller }) {
            self.selected = self.session.project().setup.set_by_name(&name);
            self.reframe_if_hidden();
            self.design.sync_children.clear();
            self.design.sync_name.clear();
        }
    }

    /// A new controller off screen: frame everything again (unless the person has placed the
    /// camera, then it is theirs; "Frame" still finds the controller).
    fn reframe_if_hidden(&mut self) {
        let Some(set) = self.selected else { return };
        // The evaluated state predates the new set; evaluate so it has a position.
        self.session.evaluate_at(self.frame);
        let visible = self
            .controller_screen(set)
            .is_some_and(|p| self.viewport_rect().shrink(8.0).contains(p));
        if !visible {
            self.request_reframe();
        }
    }

    fn next_set_name(&self, typed: &str) -> String {
        let setup = &self.session.project().setup;
        if !typed.trim().is_empty() {
            return typed.trim().to_owned();
        }
        (1..)
            .map(|n| format!("Set {n}"))
            .find(|n| setup.set_by_name(n).is_none())
            .unwrap_or_default()
    }

    /// In the outliner: make a synchronizing set over the picked top controllers.
    pub(crate) fn sync_controls(&mut self, ui: &mut egui::Ui) {
        let setup = &self.session.project().setup;
        let names: Vec<String> = self
            .design
            .sync_children
            .iter()
            .filter_map(|c| setup.set(*c).ok().map(|s| s.controller_name.clone()))
            .collect();
        ui.label(if names.is_empty() {
            "Tick top controllers to synchronize them.".to_owned()
        } else {
            format!("Picked: {}", names.join(", "))
        });
        ui.horizontal_wrapped(|ui| {
            ui.label("Name");
            ui.add(egui::TextEdit::singleline(&mut self.design.sync_name).desired_width(120.0));
        });
        if ui
            .add_enabled(!names.is_empty(), egui::Button::new("Create synchronizing set"))
            .clicked()
        {
            self.create_synchronizing_set();
        }
    }

    fn selected_set_controls(&mut self, ui: &mut egui::Ui) {
        let Some(id) = self.selected else {
            ui.label("Select or create a set to pose it.");
            return;
        };
        let setup = self.setup_snapshot();
        let Ok(set) = setup.set(id) else { return };
        ui.horizontal_wrapped(|ui| {
            ui.heading(format!("Set {}", set.name));
            if ui.button(format!("Delete set {}", set.name)).clicked() {
                self.posing = Default::default();
                if self.execute(Command::SetRemove(id)) {
                    self.selected = None;
                }
            }
        });
        let held = self.held_for(&setup, id);
        if held {
            ui.label(
                RichText::new("Posing: the set's output is overridden")
                    .color(Color32::from_rgb(240, 200, 80)),
            );
        }
        ui.horizontal_wrapped(|ui| {
            if ui.button("Add marker").clicked() {
                self.add_marker();
            }
            if ui.add_enabled(held, egui::Button::new("Cancel pose")).clicked() {
                self.cancel_pose();
            }
        });
        match &set.kind {
            SetKind::Individual { manipulators } => {
                for manipulator in manipulators {
                    self.value_editor(ui, &setup, *manipulator);
                }
                self.clip_pose_controls(ui);
                self.add_manipulator_to_set(ui, &setup, id);
            }
            SetKind::Synchronizing { children } => {
                ui.label("Drag the children's controllers to make a pose.");
                for child in children {
                    if let Ok(c) = setup.set(*child) {
                        let at = self.posing.controllers.contains_key(child);
                        ui.label(format!(
                            "{}{}",
                            c.controller_name,
                            if at { " (held)" } else { "" }
                        ));
                    }
                }
            }
        }
        ui.separator();
        self.marker_list(ui, &setup, id);
    }

    /// Whether pose mode holds anything this set registers.
    fn held_for(&self, setup: &Setup, id: SetId) -> bool {
        match setup.set(id).map(|s| &s.kind) {
            Ok(SetKind::Individual { manipulators }) => {
                manipulators.iter().any(|m| self.posing.values.contains_key(m))
            }
            Ok(SetKind::Synchronizing { children }) => {
                children.iter().any(|c| self.posing.controllers.contains_key(c))
            }
            Err(_) => false,
        }
    }

    /// Typed values of one manipulator: translation and Euler XYZ degrees, as held or as
    /// currently evaluated.
    fn value_editor(&mut self, ui: &mut egui::Ui, setup: &Setup, id: ManipulatorId) {
        let Ok(manipulator) = setup.manipulator(id) else { return };
        let evaluator = self.session.evaluator();
        let Some(slot) = evaluator.manipulator_slot(id) else { return };
        let mut value = self.session.buffers().values[slot];
        let held = self.posing.values.contains_key(&id);
        let mut changed = false;
        let mut mask_change = None;
        let mut axes_change = None;
        ui.horizontal_wrapped(|ui| {
            let name = RichText::new(&manipulator.name);
            ui.label(if held { name.color(Color32::from_rgb(240, 200, 80)) } else { name });
            // Which channels the set drives: toggling one group keeps the other as it is.
            let mask = manipulator.mask;
            let (mut t, mut r) = (mask.any_translation(), mask.any_rotation());
            let toggled_t =
                ui.checkbox(&mut t, "T").on_hover_text("The set drives translation").changed();
            let toggled_r =
                ui.checkbox(&mut r, "R").on_hover_text("The set drives rotation").changed();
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
                mask_change = Some(ChannelMask(bits));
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
                    axes_change = Some(if planted { SpaceAxes::Model } else { SpaceAxes::Joint });
                }
            }
            if manipulator.mask.any_translation() {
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
            self.posing.values.insert(id, value);
        }
        if let Some(mask) = mask_change {
            self.execute(Command::ManipulatorMask { manipulator: id, mask });
        }
        if let Some(axes) = axes_change {
            self.execute(Command::IkAxes { manipulator: id, axes });
        }
    }

    fn add_manipulator_to_set(&mut self, ui: &mut egui::Ui, setup: &Setup, id: SetId) {
        let free: Vec<(ManipulatorId, String)> = setup
            .manipulators()
            .filter(|(m, _)| setup.set_of_manipulator(*m).is_none())
            .map(|(m, man)| (m, man.name.clone()))
            .collect();
        if free.is_empty() {
            return;
        }
        ui.horizontal_wrapped(|ui| {
            let text = self
                .design
                .add_to_set
                .and_then(|m| free.iter().find(|(f, _)| *f == m))
                .map_or("(manipulator)".to_owned(), |(_, n)| n.clone());
            egui::ComboBox::from_id_salt("add to set").selected_text(text).show_ui(ui, |ui| {
                for (m, name) in &free {
                    ui.selectable_value(&mut self.design.add_to_set, Some(*m), name);
                }
            });
            if let Some(manipulator) = self.design.add_to_set
                && ui
                    .button("Add to set")
                    .on_hover_text("Earlier markers take its current value")
                    .clicked()
                && let Some(slot) = self.session.evaluator().manipulator_slot(manipulator)
            {
                let value = self.session.buffers().values[slot];
                if self.execute(Command::SetAddManipulator { set: id, manipulator, value }) {
                    self.design.add_to_set = None;
                }
            }
        });
    }

    fn marker_list(&mut self, ui: &mut egui::Ui, setup: &Setup, id: SetId) {
        let Ok(set) = setup.set(id) else { return };
        ui.label(format!("{} markers", set.markers.len()));
        let controller =
            self.session.evaluator().slot(id).map(|slot| self.session.buffers().controllers[slot]);
        // The cardinal functions change only with the document: fitted once per revision.
        let revision = self.session.revision();
        if self.design.weights.as_ref().is_none_or(|(r, s, _)| (*r, *s) != (revision, id)) {
            self.design.weights = setup.marker_weights(id).map(|fit| (revision, id, fit));
        }
        let fit = self.design.weights.as_ref().map(|(_, _, fit)| fit);
        let weights = controller.zip(fit).map(|(x, fit)| fit.eval(x)).unwrap_or_default();
        for (index, marker) in set.markers.iter().enumerate() {
            ui.horizontal_wrapped(|ui| {
                let n = index + 1;
                ui.label(format!("Marker {n}"));
                let w = weights.get(index).copied().unwrap_or(0.0);
                ui.add(
                    egui::ProgressBar::new(w.clamp(0.0, 1.0) as f32)
                        .desired_width(70.0)
                        .text(format!("{:.2}", if w.abs() < 5e-3 { 0.0 } else { w })),
                )
                .on_hover_text("This marker's share of the blend at the controller");
                if ui.small_button(format!("Go to {n}")).clicked() {
                    self.posing.controllers.insert(id, marker.position);
                }
                if ui.small_button(format!("Re-pose {n}")).clicked()
                    && let Ok(outputs) =
                        self.session.evaluator().capture(setup, id, self.session.buffers())
                {
                    self.execute(Command::MarkerRepose { set: id, index, outputs });
                    self.clear_held(setup, id);
                }
                if ui.small_button(format!("Delete marker {n}")).clicked() {
                    self.execute(Command::MarkerRemove { set: id, index });
                }
            });
        }
    }

    /// Registers the pose as it is now (held values included) at the controller's position.
    pub fn add_marker(&mut self) {
        let Some(id) = self.selected else { return };
        let setup = self.session.project().setup.clone();
        let Some(slot) = self.session.evaluator().slot(id) else { return };
        let buffers = self.session.buffers();
        let position = buffers.controllers[slot];
        match self.session.evaluator().capture(&setup, id, buffers) {
            Ok(outputs) => {
                if self
                    .execute(Command::MarkerAdd { set: id, marker: Marker { position, outputs } })
                {
                    // The set now reproduces the pose at its controller: nothing to hold.
                    self.clear_held(&setup, id);
                    self.posing.controllers.insert(id, position);
                }
            }
            Err(e) => self.status = format!("Add marker: {e}"),
        }
    }

    /// Drops what pose mode holds for the selected set.
    pub fn cancel_pose(&mut self) {
        let Some(id) = self.selected else { return };
        let setup = self.session.project().setup.clone();
        self.clear_held(&setup, id);
        self.status = "Pose cancelled".into();
    }

    fn clear_held(&mut self, setup: &Setup, id: SetId) {
        match setup.set(id).map(|s| &s.kind) {
            Ok(SetKind::Individual { manipulators }) => {
                for m in manipulators {
                    self.posing.values.remove(m);
                }
            }
            Ok(SetKind::Synchronizing { children }) => {
                for c in children {
                    self.posing.controllers.remove(c);
                }
            }
            Err(_) => {}
        }
    }

    /// Where a manipulator's handle is: a rotating joint's bone tip (the mean of its
    /// children), else the joint, IK target or locator itself.
    pub fn handle_world(&self, id: ManipulatorId) -> Option<DVec3> {
        let setup = &self.session.project().setup;
        let manipulator = setup.manipulator(id).ok()?;
        let evaluator = self.session.evaluator();
        let buffers = self.session.buffers();
        let model = &buffers.model_from_joint;
        let value = buffers.values[evaluator.manipulator_slot(id)?];
        let skeleton = evaluator.skeleton();
        Some(match manipulator.kind {
            ManipulatorKind::Joint { joint, .. } => {
                let children: Vec<DVec3> =
                    skeleton.children(joint).map(|c| model[c.index()].translation).collect();
                let pivot = model[joint.index()].translation;
                if manipulator.mask.any_translation() || children.is_empty() {
                    pivot
                } else {
                    // Out along the bone, at least a lever long enough to turn it gently.
                    let tip = children.iter().sum::<DVec3>() / children.len() as f64;
                    let lever = 0.08 * self.session.character().rest_extent();
                    let along = tip - pivot;
                    pivot + along.normalize_or(DVec3::Y) * along.length().max(lever)
                }
            }
            ManipulatorKind::Ik(ik) => ik.space_frame(model).transform_point3(value.translation),
            ManipulatorKind::Locator { parent, .. } => parent
                .map_or(DAffine3::IDENTITY, |p| model[p.index()])
                .transform_point3(value.translation),
        })
    }

    /// Screen position of a manipulator's handle (points), for scripted drags.
    pub fn handle_screen(&self, id: ManipulatorId) -> Option<Pos2> {
        self.world_to_screen(self.handle_world(id)?)
    }

    /// Screen position of marker `index` of `set` (points).
    pub fn marker_screen(&self, set: SetId, index: usize) -> Option<Pos2> {
        let evaluator = self.session.evaluator();
        let slot = evaluator.slot(set)?;
        let marker = self.session.project().setup.set(set).ok()?.markers.get(index)?.position;
        let frame = evaluator.world_from_frame(slot, &self.session.buffers().model_from_joint);
        self.world_to_screen(frame.transform_point3(marker))
    }

    /// The manipulators whose handles design mode shows: the selected individual set's, or the
    /// picked ones while a set is being made.
    fn shown_handles(&self) -> Vec<ManipulatorId> {
        let setup = &self.session.project().setup;
        match self.selected.and_then(|s| setup.set(s).ok()).map(|s| &s.kind) {
            Some(SetKind::Individual { manipulators }) if self.design.picked.is_empty() => {
                manipulators.clone()
            }
            _ => self.design.picked.iter().copied().collect(),
        }
    }

    /// A manipulator handle under the pointer, in design mode.
    pub(crate) fn pick_handle(&self, camera: &Camera, rect: Rect, at: Pos2) -> Option<Grab> {
        self.shown_handles().into_iter().find_map(|id| {
            let world = self.handle_world(id)?;
            let near = view::to_screen(camera, rect, world).is_some_and(|p| p.distance(at) <= 9.0);
            let slot = self.session.evaluator().manipulator_slot(id)?;
            let base = self.session.buffers().values[slot];
            near.then_some(Grab::Manipulator { id, grab_world: world, base })
        })
    }

    /// A marker of the selected set under the pointer, in design mode.
    pub(crate) fn pick_marker(&self, camera: &Camera, rect: Rect, at: Pos2) -> Option<Grab> {
        let set = self.selected?;
        let slot = self.session.evaluator().slot(set)?;
        let frame = self
            .session
            .evaluator()
            .world_from_frame(slot, &self.session.buffers().model_from_joint);
        let markers = &self.session.project().setup.set(set).ok()?.markers;
        markers.iter().enumerate().find_map(|(index, m)| {
            let world = frame.transform_point3(m.position);
            let near = view::to_screen(camera, rect, world).is_some_and(|p| p.distance(at) <= 6.0);
            near.then_some(Grab::Marker { set, index, grab_world: world, local: None })
        })
    }

    /// The value a manipulator takes when its handle, grabbed at `grab_world` with value
    /// `base`, is dragged to `world`: translated there, or a joint turned to aim its bone.
    pub(crate) fn dragged_value(
        &self,
        id: ManipulatorId,
        base: ManipulatorValue,
        grab_world: DVec3,
        world: DVec3,
    ) -> Option<ManipulatorValue> {
        let manipulator = self.session.project().setup.manipulator(id).ok()?;
        let model = &self.session.buffers().model_from_joint;
        let skeleton = self.session.evaluator().skeleton();
        let parent_world = |parent: Option<JointId>, rigid_only: bool| {
            parent.map_or(DAffine3::IDENTITY, |p| {
                if rigid_only { rigid(&model[p.index()]) } else { model[p.index()] }
            })
        };
        let mut value = base;
        match manipulator.kind {
            ManipulatorKind::Ik(ik) => {
                value.translation = ik.space_frame(model).inverse().transform_point3(world);
            }
            ManipulatorKind::Locator { parent, .. } => {
                value.translation = parent_world(parent, false).inverse().transform_point3(world);
            }
            ManipulatorKind::Joint { joint, .. } => {
                let parent = parent_world(skeleton.parent(joint), false);
                if manipulator.mask.any_translation() {
                    // The root's handle is the joint: its translation follows the pointer.
                    let offset = world - grab_world;
                    let moved = parent.transform_point3(base.translation) + offset;
                    value.translation = parent.inverse().transform_point3(moved);
                } else {
                    // Aim the bone: turn it in world space from the grabbed tip to the pointer.
                    let pivot = model[joint.index()].translation;
                    let (from, to) = (
                        (grab_world - pivot).normalize_or_zero(),
                        (world - pivot).normalize_or_zero(),
                    );
                    if from == DVec3::ZERO || to == DVec3::ZERO {
                        return None;
                    }
                    let turn = DQuat::from_rotation_arc(from, to);
                    let parent_rotation = rotation_of(&parent);
                    value.rotation =
                        (parent_rotation.inverse() * turn * parent_rotation * base.rotation)
                            .normalize();
                }
            }
        }
        Some(value)
    }

    /// Handles (white, held ones amber) and marker numbers over the viewport.
    pub(crate) fn paint_design(&self, painter: &egui::Painter, rect: Rect, camera: &Camera) {
        let setup = &self.session.project().setup;
        for id in self.shown_handles() {
            let (Some(world), Ok(manipulator)) = (self.handle_world(id), setup.manipulator(id))
            else {
                continue;
            };
            let Some(p) = view::to_screen(camera, rect, world) else { continue };
            let held = self.posing.values.contains_key(&id);
            let colour = if held { Color32::from_rgb(240, 200, 80) } else { Color32::WHITE };
            let d = 6.0;
            let diamond = vec![
                p + egui::vec2(0.0, -d),
                p + egui::vec2(d, 0.0),
                p + egui::vec2(0.0, d),
                p + egui::vec2(-d, 0.0),
            ];
            painter.add(egui::Shape::convex_polygon(
                diamond,
                Color32::TRANSPARENT,
                Stroke::new(2.0, colour),
            ));
            painter.text(
                p + egui::vec2(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                &manipulator.name,
                egui::FontId::proportional(11.0),
                colour,
            );
        }
        let Some(set) = self.selected else { return };
        for index in 0..setup.set(set).map_or(0, |s| s.markers.len()) {
            if let Some(p) = self.marker_screen(set, index) {
                painter.text(
                    p + egui::vec2(6.0, 6.0),
                    egui::Align2::LEFT_TOP,
                    format!("{}", index + 1),
                    egui::FontId::proportional(11.0),
                    Color32::from_gray(220),
                );
            }
        }
    }
}
