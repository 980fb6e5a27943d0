//! What design and curve actions do to the document: sets made from what is picked, with their
//! controller placed near what they drive; limb presets; controller keys at the playhead.

use esk_core::keys::{ControllerKey, Interpolation, KeyCurve};
use esk_core::{
    ChannelMask, Command, Layer, LayerMode, LayerSource, Manipulator, ManipulatorId,
    ManipulatorKind, MarkerOutputs, SetId, SetKind, SpaceAxes,
};
use esk_rig::{JointId, rigid};
use glam::DVec3;

use crate::app::Studio;
use crate::ctx;
use crate::state::NewManipulator;
use crate::view;

/// Names of limb chains' first joints, for the IK presets (ASF, Mixamo, cgspeed, ours).
const LIMB_STARTS: [&str; 8] =
    ["upperarm", "upper_arm", "humerus", "thigh", "femur", "upleg", "shoulder", "hip"];

/// The legs among them, whose presets measure the foot target along model axes.
const LEG_STARTS: [&str; 4] = ["thigh", "femur", "upleg", "hip"];

impl Studio {
    /// Types the name of the next individual set (the design panel's text field).
    pub fn design_set_name(&mut self, name: &str) {
        self.panels.design.set_name = name.to_owned();
    }

    /// Types the name of the next synchronizing set.
    pub fn design_sync_name(&mut self, name: &str) {
        self.panels.design.sync_name = name.to_owned();
    }

    /// Two-bone IK handles on every chain whose first joint is named like a limb's.
    pub(crate) fn add_limb_presets(&mut self) {
        let skeleton = &self.session.character().skeleton;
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
                let mut manipulator = Manipulator::ik(skeleton, &handle, start, end);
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

    /// A curve manipulator on `start`…`end` (its points in the chain root's frame), in one
    /// undoable step; the curve and its points are picked for a set. A refusal (a driven chain,
    /// a bad count) is said on the status line.
    pub(crate) fn add_curve(&mut self, start: JointId, end: JointId, points: usize, planted: bool) {
        let character = self.session.character();
        let skeleton = &character.skeleton;
        let name = format!("{}_curve", skeleton.name(start));
        let space = skeleton.ancestry(start).last();
        let axes = if planted { SpaceAxes::Model } else { SpaceAxes::Joint };
        let setup = &self.session.project().setup;
        let first = setup.next_manipulator_id().0;
        match esk_core::spline::add_curve(
            setup,
            character,
            &name,
            (start, end),
            points,
            (space, axes),
        ) {
            Ok(batch) => {
                if self.execute(batch) {
                    let ids = (first..=first + points as u32).map(ManipulatorId);
                    self.selection.picked.extend(ids);
                    self.status = format!("Added the curve {name} with {points} control points");
                }
            }
            Err(e) => self.status = format!("No curve: {e}"),
        }
    }

    /// A manipulator on each selected joint, in one undoable step; the new ones are picked for
    /// a set. A joint that already has one of that name, or an IK end without two bones above
    /// it, is skipped and named on the status line.
    pub(crate) fn make_manipulators(&mut self, kind: NewManipulator) {
        let skeleton = &self.session.character().skeleton;
        let setup = &self.session.project().setup;
        if self.selection.joints.is_empty() {
            self.status =
                "Select joints first: click them in the viewport or the joint list".into();
            return;
        }
        let chain_start = self.panels.design.ik_start.map(|j| JointId(j as u32));
        let mut made = Vec::new();
        let mut skipped = Vec::new();
        for &joint in &self.selection.joints {
            let name = skeleton.name(joint);
            let manipulator = match kind {
                NewManipulator::Rotate => {
                    Manipulator { mask: ChannelMask::R, ..Manipulator::joint(skeleton, joint) }
                }
                NewManipulator::RotateMove => {
                    Manipulator { mask: ChannelMask::ALL, ..Manipulator::joint(skeleton, joint) }
                }
                NewManipulator::Ik => {
                    let mut above = skeleton.ancestry(joint).skip(1);
                    let grandparent = above.nth(1);
                    // A chain back to the panel's IK start when it lies two or more bones up.
                    let start = chain_start
                        .filter(|s| skeleton.ancestry(joint).skip(2).any(|a| a == *s))
                        .or(grandparent);
                    let Some(start) = start else {
                        skipped.push(format!("{name} has no two bones above it for IK"));
                        continue;
                    };
                    Manipulator::ik(skeleton, &format!("{name}_ik"), start, joint)
                }
            };
            if setup.manipulator_by_name(&manipulator.name).is_some() {
                skipped.push(format!("{} exists", manipulator.name));
                continue;
            }
            made.push(manipulator);
        }
        let names: Vec<String> = made.iter().map(|m| m.name.clone()).collect();
        let done = !made.is_empty()
            && self
                .execute(Command::Batch(made.into_iter().map(Command::ManipulatorAdd).collect()));
        if done {
            let setup = &self.session.project().setup;
            let made: Vec<ManipulatorId> =
                names.iter().filter_map(|n| setup.manipulator_by_name(n)).collect();
            // The last one made shows its handles.
            self.selection.manipulator = made.last().copied();
            self.selection.picked.extend(made);
            self.status = format!("Made {}", names.join(", "));
        } else if names.is_empty() {
            self.status = "No manipulator made".into();
        }
        if !skipped.is_empty() {
            self.status = format!("{}; {}", self.status, skipped.join("; "));
        }
    }

    /// An individual set over the free manipulators on the selected joints and the picked ones.
    pub(crate) fn set_from_selection(&mut self) {
        let setup = &self.session.project().setup;
        let bank = self.selection.bank(setup);
        let on_selected = |m: &Manipulator| {
            let joint = match m.kind {
                ManipulatorKind::Joint { joint, .. } => Some(joint),
                ManipulatorKind::Ik(ik) => Some(ik.end),
                ManipulatorKind::Curve(curve) => Some(curve.end),
                ManipulatorKind::Locator { parent, .. } => parent,
            };
            joint.is_some_and(|j| self.selection.joints.contains(&j))
        };
        let free: Vec<ManipulatorId> = setup
            .manipulators()
            .filter(|(id, m)| setup.set_of_manipulator(bank, *id).is_none() && on_selected(m))
            .map(|(id, _)| id)
            .collect();
        self.selection.picked.extend(free);
        if self.selection.picked.is_empty() {
            self.status =
                "No free manipulator on the selected joints: press R, T or I first".into();
            return;
        }
        self.create_individual_set();
    }

    /// Proposes a setup from the skeleton (what the document drives already left out), shown
    /// on the character with every item ticked.
    pub(crate) fn propose(&mut self) {
        let (pose, joints) = &self.document.rig;
        let character = self.session.character();
        let rig =
            esk_core::suggest::Rig { skeleton: &character.skeleton, pose, joints: joints.clone() };
        let suggestion = esk_core::suggest::suggest(&rig, &self.session.project().setup);
        self.status = format!(
            "Suggested {} manipulators and {} sets: {}",
            suggestion.manipulators.len(),
            suggestion.sets.len(),
            suggestion.reasons.join("; ")
        );
        let (m, s) = (suggestion.manipulators.len(), suggestion.sets.len());
        self.panels.design.suggestion = Some(crate::panels::design::Pending {
            suggestion,
            manipulators: vec![true; m],
            sets: vec![true; s],
        });
    }

    /// Applies the proposal's ticked items as one undoable edit.
    pub(crate) fn apply_suggestion(&mut self) {
        let Some(pending) = self.panels.design.suggestion.take() else { return };
        let ticked = Some((pending.manipulators.as_slice(), pending.sets.as_slice()));
        let character = self.session.character();
        let batch = pending.suggestion.commands(character, &self.session.project().setup, ticked);
        match batch {
            Ok(Command::Batch(commands)) if commands.is_empty() => {
                self.status = "Nothing ticked: nothing applied".into();
            }
            Ok(batch) => {
                if self.execute(batch) {
                    self.status = "Applied the suggested setup (one Undo takes it back)".into();
                    self.request_reframe();
                }
            }
            Err(e) => {
                self.status = format!("Not applied: {e}");
                self.panels.design.suggestion = Some(pending);
            }
        }
    }

    /// Makes `set`'s mirror image on the other side, as one undoable edit.
    pub(crate) fn mirror(&mut self, set: SetId) {
        let (pose, joints) = &self.document.rig;
        let character = self.session.character();
        let rig =
            esk_core::suggest::Rig { skeleton: &character.skeleton, pose, joints: joints.clone() };
        let setup = &self.session.project().setup;
        let name = setup.set(set).map(|s| esk_core::suggest::mirrored_name(&s.name));
        let mirrored = esk_core::suggest::MirrorMap::new(&rig)
            .and_then(|map| esk_core::suggest::mirror_set(setup, character, &map, set));
        match (mirrored, name) {
            (Ok(batch), Ok(name)) => {
                if self.execute(batch) {
                    self.selection.set = self.session.project().setup.set_by_name(&name);
                    self.status = format!("Mirrored as {name}");
                }
            }
            (Err(e), _) => self.status = format!("Not mirrored: {e}"),
            (_, Err(e)) => self.status = format!("Not mirrored: {e}"),
        }
    }

    /// Synchronizing set `set`'s markers from its children's, one per phase.
    pub(crate) fn phase_markers(&mut self, set: SetId, alternate: bool) {
        match esk_core::cycle::phase_markers(&self.session.project().setup, set, alternate) {
            Ok(batch) => {
                let count = match &batch {
                    Command::Batch(commands) => commands.len(),
                    _ => 1,
                };
                // The children's held places give way to the new markers.
                self.clear_held(set);
                if self.execute(batch) {
                    self.status = format!("{count} markers from the children's");
                }
            }
            Err(e) => self.status = format!("No markers made: {e}"),
        }
    }

    /// A new looping key layer on top set `set` through its markers over the timeline.
    pub(crate) fn key_cycle(&mut self, set: SetId) {
        let project = self.session.project();
        let frames = f64::from(project.performance.timeline.frames);
        let Ok(source) = project.setup.set(set) else { return };
        if !project.setup.is_top(set) {
            self.status = format!(
                "{} is driven by a synchronizing set: key a cycle on the top controller",
                source.controller_name
            );
            return;
        }
        match esk_core::cycle::marker_cycle(&project.setup, set, frames) {
            Ok(curve) => {
                let name = format!("{} cycle", source.controller_name);
                let layer = Layer::new(&name, set, LayerSource::Keys(curve), LayerMode::Replace);
                self.posing.controllers.remove(&set);
                self.execute(Command::LayerAdd(layer));
            }
            Err(e) => self.status = format!("No cycle keyed: {e}"),
        }
    }

    /// The character's mirror map, measured in the rig's pose.
    fn mirror_map(&self) -> Result<esk_core::suggest::MirrorMap, esk_core::suggest::MirrorError> {
        let (pose, joints) = &self.document.rig;
        let skeleton = &self.session.character().skeleton;
        let rig = esk_core::suggest::Rig { skeleton, pose, joints: joints.clone() };
        esk_core::suggest::MirrorMap::new(&rig)
    }

    /// Pose mode holds the mirror of marker `index`'s pose: its manipulators' values (or its
    /// children's controllers), sides swapped, ready for Add marker or Re-pose.
    pub(crate) fn hold_mirrored_pose(&mut self, set: SetId, index: usize) {
        let outputs = self.mirror_map().and_then(|map| {
            let (setup, character) = (&self.session.project().setup, self.session.character());
            esk_core::suggest::mirrored_outputs(setup, character, &map, set, index)
        });
        let setup = &self.session.project().setup;
        match (outputs, setup.set(set).map(|s| &s.kind)) {
            (Ok(MarkerOutputs::Pose(values)), Ok(SetKind::Individual { manipulators })) => {
                self.posing.values.extend(manipulators.iter().copied().zip(values));
                self.status = format!("Holding the mirror of marker {}", index + 1);
            }
            (Ok(MarkerOutputs::Controllers(at)), Ok(SetKind::Synchronizing { children })) => {
                self.posing.controllers.extend(children.iter().copied().zip(at));
                self.status = format!("Holding the mirror of marker {}", index + 1);
            }
            (Err(e), _) => self.status = format!("No mirror pose: {e}"),
            _ => self.status = "No mirror pose: the set changed".into(),
        }
    }

    /// Re-poses marker `index` with the pose as it is now; with symmetric editing on, the
    /// mirror set's marker of the same number takes the mirrored pose in the same edit.
    pub(crate) fn repose(&mut self, set: SetId, index: usize) {
        let setup = &self.session.project().setup;
        let captured = self.session.evaluator().capture(setup, set, self.session.buffers());
        let outputs = match captured {
            Ok(outputs) => outputs,
            Err(e) => {
                self.status = format!("Re-pose: {e}");
                return;
            }
        };
        let mut commands = Vec::new();
        let mirror = setup
            .set(set)
            .ok()
            .and_then(|s| setup.set_by_name(&esk_core::suggest::mirrored_name(&s.name)))
            .filter(|m| {
                self.selection.symmetric && setup.set(*m).is_ok_and(|s| s.markers.len() > index)
            });
        if let Some(other) = mirror {
            let mirrored = self.mirror_map().and_then(|map| {
                let character = self.session.character();
                esk_core::suggest::mirror_outputs_onto(
                    setup,
                    character,
                    &map,
                    (set, other),
                    &outputs,
                )
            });
            match mirrored {
                Ok(outputs) => commands.push(Command::MarkerRepose { set: other, index, outputs }),
                Err(e) => {
                    self.status = format!("Re-pose not mirrored: {e}");
                    return;
                }
            }
        }
        commands.insert(0, Command::MarkerRepose { set, index, outputs });
        let done = if commands.len() == 1 {
            self.execute(commands.remove(0))
        } else {
            self.execute(Command::Batch(commands))
        };
        if done {
            self.clear_held(set);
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

    /// An individual set over the picked manipulators, its controller a little above their
    /// handles; selected, and the picks cleared.
    pub(crate) fn create_individual_set(&mut self) {
        let manipulators: Vec<ManipulatorId> = self.selection.picked.iter().copied().collect();
        let handles: Vec<DVec3> =
            manipulators.iter().filter_map(|m| ctx::handle_world(&self.session, *m)).collect();
        let centre = handles.iter().sum::<DVec3>() / handles.len().max(1) as f64;
        let lift = DVec3::Y * 0.1 * self.session.character().rest_extent();
        let kind = SetKind::Individual { manipulators: manipulators.clone() };
        let controller = self.new_controller(&kind, centre + lift);
        let name = self.next_set_name(&self.panels.design.set_name);
        let bank = self.selection.bank(&self.session.project().setup);
        let add = Command::SetAddIndividual { bank, name: name.clone(), manipulators, controller };
        if self.execute(add) {
            self.selection.set = self.session.project().setup.set_by_name(&name);
            self.reframe_if_hidden();
            self.selection.picked.clear();
            self.panels.design.set_name.clear();
        }
    }

    /// A synchronizing set over the picked top controllers, its controller above theirs.
    pub(crate) fn create_synchronizing_set(&mut self) {
        let children = self.selection.sync_children.clone();
        let bank = self.session.bank_index_at(self.clock.frame);
        let worlds: Vec<DVec3> =
            view::controller_worlds(self.session.evaluator(), self.session.buffers(), bank)
                .into_iter()
                .filter(|(id, _)| children.contains(id))
                .map(|(_, w)| w)
                .collect();
        let centre = worlds.iter().sum::<DVec3>() / worlds.len().max(1) as f64;
        let lift = DVec3::Y * 0.12 * self.session.character().rest_extent();
        let kind = SetKind::Synchronizing { children: children.clone() };
        let controller = self.new_controller(&kind, centre + lift);
        let name = self.next_set_name(&self.panels.design.sync_name);
        if self.execute(Command::SetAddSynchronizing { name: name.clone(), children, controller }) {
            self.selection.set = self.session.project().setup.set_by_name(&name);
            self.reframe_if_hidden();
            self.selection.sync_children.clear();
            self.panels.design.sync_name.clear();
        }
    }

    /// A new controller off screen: frame everything again (unless the person has placed the
    /// camera, then it is theirs; "Frame" still finds the controller).
    fn reframe_if_hidden(&mut self) {
        let Some(set) = self.selection.set else { return };
        // The evaluated state predates the new set; evaluate so it has a position.
        self.session.evaluate_at(self.clock.frame);
        let visible = self
            .controller_screen(set)
            .is_some_and(|p| self.viewport_rect().shrink(8.0).contains(p));
        if !visible {
            self.request_reframe();
        }
    }

    /// The typed name, else the first free "Set N".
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

    /// A key at the playhead with the selected controller where it is now: on its keyed first
    /// layer, or on a new keyed layer when it has none.
    pub(crate) fn add_key(&mut self) {
        let Some(set) = self.selection.set else { return };
        let Some(slot) = self.session.evaluator().slot(set) else { return };
        let position = self.session.buffers().controllers[slot];
        let key = ControllerKey { frame: self.clock.frame.round(), position, tangent: None };
        let performance = &self.session.project().performance;
        let first = performance.layers_of(set).next();
        let keyed = first.filter(|(_, l)| matches!(l.source, LayerSource::Keys(_)));
        // A key replaces what design mode holds: the controller follows its curve again.
        self.posing.controllers.remove(&set);
        match (keyed.map(|(id, _)| id), first.is_some()) {
            (Some(layer), _) => {
                self.execute(Command::KeyAdd { layer, key });
            }
            (None, false) => {
                let setup = &self.session.project().setup;
                let name = setup
                    .set(set)
                    .map_or("keys".to_owned(), |s| format!("{} keys", s.controller_name));
                let curve = KeyCurve::new(vec![key], Interpolation::CatmullRom);
                let mode = if setup.is_top(set) { LayerMode::Replace } else { LayerMode::Additive };
                let layer = Layer::new(&name, set, LayerSource::Keys(curve), mode);
                self.execute(Command::LayerAdd(layer));
            }
            (None, true) => {
                self.status =
                    "The first layer is a take: turn it into keys (Layers panel) to key it.".into();
            }
        }
    }
}
