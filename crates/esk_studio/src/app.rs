//! The studio: the document, the studio's state, and one frame of UI. A frame advances the
//! clock and evaluates; panels draw over a read-only [`StudioCtx`] and write [`Action`]s;
//! [`Studio::apply`] runs them after drawing and is the only code that changes the document
//! or the studio's state. The viewport is laid out, takes its input (applied), evaluates again
//! and paints, so a drag shows in the frame it happens.

use std::path::PathBuf;

use esk_core::performance::Smoothing;
use esk_core::recorder::TakeSettings;
use esk_core::{Command, ManipulatorId, ManipulatorValue, Marker, Session, SetId, SetKind};
use esk_io::project::{self, Journal};
use glam::DVec3;

use crate::action::Action;
use crate::autosave::Autosave;
use crate::ctx::{self, StudioCtx};
use crate::export::ExportDialog;
use crate::panels::{self, Panels};
pub use crate::state::Mode;
use crate::state::{
    BottomPanel, Clock, Document, HeldPose, Posing, Recording, SelectHow, Selection, View,
};
use crate::view::{self, OrbitCamera};
use crate::viewport;

/// The context over a studio's fields, borrowed field by field (so the panels' state can be
/// borrowed mutably beside it).
macro_rules! studio_ctx {
    ($studio:expr, $now:expr) => {
        StudioCtx {
            session: &$studio.session,
            document: &$studio.document,
            mode: $studio.mode,
            selection: &$studio.selection,
            clock: &$studio.clock,
            view: &$studio.view,
            recording: &$studio.recording,
            posing: &$studio.posing,
            outside: &$studio.outside,
            status: &$studio.status,
            devices: &$studio.devices,
            now: $now,
        }
    };
}

/// Follow's time constant: the camera closes 63 % of the gap to the character in this long.
const FOLLOW_SMOOTHING_S: f64 = 0.25;

/// The studio: one project being animated.
#[derive(Debug)]
pub struct Studio {
    pub(crate) session: Session,
    pub(crate) document: Document,
    pub(crate) mode: Mode,
    pub(crate) selection: Selection,
    pub(crate) clock: Clock,
    pub(crate) view: View,
    pub(crate) recording: Recording,
    pub(crate) posing: Posing,
    /// Controllers (driven ones too) outside the region their markers cover, as evaluated.
    outside: Vec<SetId>,
    /// The status line (what the last action did, or why it failed): written by `apply` only.
    pub(crate) status: String,
    pub(crate) panels: Panels,
    /// Gamepads and keys for bindings.
    pub(crate) devices: crate::devices::Devices,
}

impl Studio {
    /// A studio on `session`, saved to `path` if given, wearing `body` if the character has one.
    pub fn new(mut session: Session, path: Option<PathBuf>, body: Option<crate::Body>) -> Self {
        session.evaluate_at(0.0);
        let selected = session
            .project()
            .setup
            .sets()
            .find(|(id, _)| session.project().setup.is_top(*id))
            .map(|(id, _)| id);
        let panels = Panels::new(path.as_deref(), body);
        let autosave = Autosave::new(path.as_deref());
        Self {
            document: Document {
                saved_revision: session.revision(),
                path,
                autosave,
                rig: (
                    session.character().rest_model.clone(),
                    vec![true; session.character().skeleton.len()],
                ),
            },
            session,
            mode: Mode::Perform,
            selection: Selection { set: selected, ..Selection::default() },
            clock: Clock {
                frame: 0.0,
                playing: false,
                speed: 1.0,
                last_time: None,
                last_frame_time: None,
            },
            view: View {
                camera: OrbitCamera::framing(DVec3::ZERO, 1.0),
                camera_touched: false,
                reframe: true,
                direction: OrbitCamera::THREE_QUARTER,
                rect: egui::Rect::NOTHING,
                show_skeleton: true,
                ghosts: 0,
                bottom: BottomPanel::Layers,
                follow: true,
                follow_offset: None,
                trail_frames: 30,
                gizmo_axes: Default::default(),
            },
            recording: Recording::default(),
            posing: Posing::default(),
            outside: Vec::new(),
            status: String::from("Drag a controller to pose; arm Record to perform a layer."),
            panels,
            devices: crate::devices::Devices::new(),
        }
    }

    /// Registers the skinned viewport with egui's wgpu renderer, when there is one.
    pub fn with_renderer(mut self, cc: &eframe::CreationContext<'_>) -> Self {
        if let Some(render_state) = &cc.wgpu_render_state {
            crate::gpu::install(render_state);
            self.panels.viewport.gpu = true;
        }
        self
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    pub fn frame(&self) -> f64 {
        self.clock.frame
    }

    /// Moves the playhead (clamped to the timeline).
    pub fn set_frame(&mut self, frame: f64) {
        self.apply(Action::Seek(frame));
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub fn set_mode(&mut self, mode: Mode) {
        self.apply(Action::Mode(mode));
    }

    /// The viewport's rectangle in points, as of the last frame drawn.
    pub fn viewport_rect(&self) -> egui::Rect {
        self.view.rect
    }

    /// The onion-skin poses drawn in the last frame (model-space joint matrices), nearest first.
    pub fn ghost_poses(&self) -> impl Iterator<Item = &[glam::DAffine3]> {
        self.panels.viewport.ghost_poses()
    }

    /// Whether the skinned body is drawn through wgpu.
    pub fn renders_body(&self) -> bool {
        self.panels.viewport.renders_body()
    }

    /// The body's display colours (sRGB, one per material), if it has a body.
    pub fn body_colours(&self) -> Option<Vec<[u8; 3]>> {
        self.panels.viewport.body.as_ref().map(crate::Body::palette)
    }

    /// Controllers outside the region their markers cover, as of the last frame drawn.
    pub fn outside(&self) -> &[SetId] {
        &self.outside
    }

    /// The status line (what the last action did, or why it failed).
    pub fn status(&self) -> &str {
        &self.status
    }

    pub fn set_speed(&mut self, speed: f64) {
        self.apply(Action::Speed(speed));
    }

    pub fn selected(&self) -> Option<SetId> {
        self.selection.set
    }

    pub fn select(&mut self, set: SetId) {
        self.apply(Action::Select(Some(set)));
    }

    /// Registers the pose as it is now (held values included) at the selected controller.
    pub fn add_marker(&mut self) {
        self.apply(Action::AddMarker);
    }

    /// Drops what pose mode holds for the selected set.
    pub fn cancel_pose(&mut self) {
        self.apply(Action::CancelPose);
    }

    /// Adds a key at the playhead with the selected controller where it is now.
    pub fn add_key_at_playhead(&mut self) {
        self.apply(Action::AddKey);
    }

    /// The viewport's camera as last laid out (its pixels are the viewport's points, from
    /// [`Self::viewport_rect`]'s corner).
    pub fn camera(&self) -> esk_core::Camera {
        self.view.camera()
    }

    /// The handles shown on the active manipulator (design mode), where they are now.
    pub fn gizmo(&self) -> Option<crate::gizmo::Gizmo> {
        viewport::active_gizmo(&self.ctx(), &self.view.camera())
    }

    /// Places the camera, as an orbit or pan would.
    pub fn set_camera(&mut self, camera: OrbitCamera) {
        self.apply(Action::Camera(camera));
    }

    /// What pose mode holds: controllers (set frames) and manipulator values.
    pub fn held(
        &self,
    ) -> (
        &std::collections::BTreeMap<SetId, DVec3>,
        &std::collections::BTreeMap<ManipulatorId, ManipulatorValue>,
    ) {
        (&self.posing.controllers, &self.posing.values)
    }

    /// The joints selected in the viewport or the joint list, the active one last.
    pub fn selected_joints(&self) -> &[esk_rig::JointId] {
        &self.selection.joints
    }

    /// Where a world point appears on screen now (points), for scripted drags.
    pub fn world_to_screen(&self, world: DVec3) -> Option<egui::Pos2> {
        view::to_screen(&self.view.camera(), self.view.rect, world)
    }

    /// Where `set`'s controller appears on screen in the last frame drawn (points).
    pub fn controller_screen(&self, set: SetId) -> Option<egui::Pos2> {
        self.world_to_screen(ctx::controller_world(&self.session, set)?)
    }

    /// Where a manipulator's handle is (see the design panel): a rotating joint's bone tip,
    /// else the joint, IK target or locator itself.
    pub fn handle_world(&self, id: ManipulatorId) -> Option<DVec3> {
        ctx::handle_world(&self.session, id)
    }

    /// Screen position of a manipulator's handle (points), for scripted drags.
    pub fn handle_screen(&self, id: ManipulatorId) -> Option<egui::Pos2> {
        self.world_to_screen(self.handle_world(id)?)
    }

    /// Screen position of marker `index` of `set` (points).
    pub fn marker_screen(&self, set: SetId, index: usize) -> Option<egui::Pos2> {
        let evaluator = self.session.evaluator();
        let slot = evaluator.slot(set)?;
        let marker = self.session.project().setup.set(set).ok()?.markers.get(index)?.position;
        let frame = evaluator.world_from_frame(slot, &self.session.buffers().model_from_joint);
        self.world_to_screen(frame.transform_point3(marker))
    }

    /// Picks the design panel's chain (its IK start and end lists; tests and scripts).
    pub fn set_design_chain(&mut self, start: esk_rig::JointId, end: esk_rig::JointId) {
        self.panels.design.ik_start = Some(start.index());
        self.panels.design.ik_end = Some(end.index());
    }

    /// Points the export dialog at a file (tests and scripts; the dialog has a text field).
    pub fn set_export_path(&mut self, path: &std::path::Path) {
        self.panels.export.path = path.display().to_string();
    }

    /// Whether an export is running, and the last one's summary or error.
    pub fn export_result(&self) -> (bool, Option<&Result<String, String>>) {
        (self.panels.export.running(), self.panels.export.last.as_ref())
    }

    /// Where key `index` of `layer` was drawn on `axis`'s curve in the curves panel last
    /// frame (points), for scripted drags.
    pub fn key_screen(
        &self,
        layer: esk_core::LayerId,
        index: usize,
        axis: usize,
    ) -> Option<egui::Pos2> {
        self.panels
            .curves
            .key_dots
            .iter()
            .find(|(l, i, a, _)| *l == layer && *i == index && *a == axis)
            .map(|d| d.3)
    }

    /// Whether there are edits since the last save.
    pub fn unsaved(&self) -> bool {
        self.session.revision() != self.document.saved_revision
    }

    /// The document no longer matches the file (a recovered autosave).
    pub(crate) fn mark_unsaved(&mut self) {
        self.document.saved_revision = u64::MAX;
    }

    fn frames(&self) -> f64 {
        ctx::frames(&self.session)
    }

    /// The frame's read-only context and the panels' own state, borrowed apart.
    fn split(&mut self, now: f64) -> (StudioCtx<'_>, &mut Panels) {
        (studio_ctx!(self, now), &mut self.panels)
    }

    /// The read-only context alone (the test API reads through it too).
    fn ctx(&self) -> StudioCtx<'_> {
        studio_ctx!(self, self.clock.last_time.unwrap_or(0.0))
    }

    /// The whole UI, one frame.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let now = ui.input(|i| i.time);
        self.tick(now);
        self.devices_frame(now, ui);
        if let Some(result) = self.panels.export.poll() {
            let status = match result {
                Ok(summary) => summary.clone(),
                Err(e) => format!("Export failed: {e}"),
            };
            self.apply(Action::Status(status));
        }
        self.evaluate();
        self.follow(now);
        // Each panel sees what the ones before it asked for (a click shows in its frame).
        let mut actions = Vec::new();
        self.draw(now, &mut actions, |ctx, _, ui, actions| panels::top_bar(ctx, ui, actions), ui);
        self.draw(now, &mut actions, |ctx, _, ui, actions| panels::timeline(ctx, ui, actions), ui);
        self.draw(
            now,
            &mut actions,
            |ctx, panels, ui, actions| panels::outliner(ctx, &mut panels.design, ui, actions),
            ui,
        );
        if self.mode == Mode::Design {
            self.draw(
                now,
                &mut actions,
                |ctx, panels, ui, actions| {
                    panels::design::design_panel(ctx, &mut panels.design, ui, actions);
                },
                ui,
            );
        }
        self.draw(now, &mut actions, panels::bottom_panel, ui);
        // After the bottom panel, so the layer rows keep the window's width.
        if self.mode == Mode::Perform {
            self.draw(
                now,
                &mut actions,
                |ctx, panels, ui, actions| {
                    panels::bindings::bindings_panel(ctx, &mut panels.bindings, ui, actions);
                },
                ui,
            );
        }
        self.draw(
            now,
            &mut actions,
            |ctx, panels, ui, actions| {
                panels::dialogs::export_window(ctx, &mut panels.export, ui, actions);
                panels::dialogs::open_window(ctx, &mut panels.open, ui, actions);
                panels::dialogs::save_as_window(ctx, &mut panels.save_as, ui, actions);
                panels::dialogs::recovery_prompt(ctx, ui, actions);
            },
            ui,
        );
        egui::CentralPanel::default().show(ui, |ui| {
            let (rect, response) =
                ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
            self.lay_out_viewport(rect);
            {
                let (ctx, panels) = self.split(now);
                viewport::input(&ctx, &mut panels.viewport, ui, &response, &mut actions);
            }
            self.apply_all(&mut actions);
            self.evaluate();
            let (ctx, panels) = self.split(now);
            let proposal = panels.design.suggestion.as_ref();
            viewport::paint(&ctx, &mut panels.viewport, proposal, ui);
        });
        let recording = self.session.recorder().take().is_some();
        let autosave =
            self.document.autosave.tick(now, self.unsaved(), recording, self.session.project());
        match autosave {
            Some(Ok(path)) => {
                if self.document.path.is_none() {
                    // The recovery copy was rewritten and its journal retired with it.
                    self.recording.journal = None;
                }
                self.status = format!("Autosaved to {}", path.display());
            }
            Some(Err(e)) => self.status = format!("Autosave failed, save soon: {e}"),
            None => {}
        }
        let busy = self.clock.playing
            || self.panels.viewport.dragging()
            || self.recording.pass.is_some()
            || self.recording.learn.is_some();
        if busy || self.panels.export.running() {
            ui.ctx().request_repaint();
        } else if !self.devices.pads().is_empty() && self.mode == Mode::Perform {
            // Poll the pads for the bindings panel's live values.
            ui.ctx().request_repaint_after(std::time::Duration::from_millis(50));
        } else if self.unsaved() {
            // Wake up for the autosave even when nobody touches the window.
            let interval = self.document.autosave.interval_s.max(0.1);
            ui.ctx().request_repaint_after(std::time::Duration::from_secs_f64(interval));
        }
    }

    /// Draws one panel over this frame's context, then applies what it asked for.
    fn draw(
        &mut self,
        now: f64,
        actions: &mut Vec<Action>,
        panel: impl FnOnce(&StudioCtx<'_>, &mut Panels, &mut egui::Ui, &mut Vec<Action>),
        ui: &mut egui::Ui,
    ) {
        let (ctx, panels) = self.split(now);
        panel(&ctx, panels, ui, actions);
        self.apply_all(actions);
    }

    fn apply_all(&mut self, actions: &mut Vec<Action>) {
        for action in actions.drain(..) {
            self.apply(action);
        }
    }

    /// Follow: the camera target moves with the character's ground position (the mean of its
    /// joints on the ground plane: a root node can stay at the origin while the hips travel),
    /// smoothed over about a quarter second. Perform mode only, and never while a controller
    /// is dragged: the pointer is unprojected through the camera, so a moving camera would
    /// feed back into the take. It catches up on release.
    fn follow(&mut self, now: f64) {
        let view = &mut self.view;
        let dragging = self.panels.viewport.dragging() || self.session.recorder().take().is_some();
        if !view.follow || self.mode != Mode::Perform || view.reframe {
            view.follow_offset = None;
            return;
        }
        let model = &self.session.buffers().model_from_joint;
        let sum = model.iter().map(|m| m.translation).sum::<DVec3>();
        let ground = sum / model.len().max(1) as f64 * DVec3::new(1.0, 0.0, 1.0);
        if !ground.is_finite() {
            return;
        }
        let Some(offset) = view.follow_offset else {
            view.follow_offset = Some(view.camera.target - ground);
            return;
        };
        if dragging {
            return;
        }
        let dt = (now - self.clock.last_frame_time.unwrap_or(now)).clamp(0.0, 0.25);
        let keep = (-dt / FOLLOW_SMOOTHING_S).exp();
        let wanted = ground + offset;
        view.camera.target = wanted + (view.camera.target - wanted) * keep;
    }

    /// Advances the clock: the recorder's scene time while recording, else playback.
    fn tick(&mut self, now: f64) {
        let clock = &mut self.clock;
        let dt = clock.last_time.map_or(0.0, |t| (now - t).max(0.0));
        clock.last_frame_time = clock.last_time;
        clock.last_time = Some(now);
        let frames = ctx::frames(&self.session);
        if let Some((frame, _)) = self.session.recorder().scene_time(now) {
            clock.frame = frame.min(frames - 1.0);
        } else if clock.playing {
            let timeline = &self.session.project().performance.timeline;
            let (start, end) =
                timeline.loop_range.map_or((0.0, frames), |r| (r.start, r.end.max(r.start + 1.0)));
            let fps = f64::from(timeline.fps);
            let advanced = clock.frame + dt * fps * clock.speed;
            clock.frame = if advanced >= end || advanced < start {
                start + (advanced - start).rem_euclid(end - start)
            } else {
                advanced
            };
        }
        // A shortened timeline (or its Undo) leaves no playhead past its end.
        clock.frame = clock.frame.clamp(0.0, frames - 1.0);
    }

    /// Evaluates what the viewport shows: the performance at the playhead, with the live
    /// drag in Perform mode, or with design mode's held controllers and values; then which
    /// controllers left their markers.
    fn evaluate(&mut self) {
        let frame = self.clock.frame;
        let live = self.panels.viewport.live();
        match self.mode {
            Mode::Perform => {
                let overrides: Vec<(SetId, DVec3)> = live.into_iter().collect();
                self.session.evaluate_with(frame, &overrides);
            }
            Mode::Design => {
                // The design mode shows the bank it edits.
                let setup = &self.session.project().setup;
                if setup.banks().nth(1).is_some() || self.session.previewing() {
                    let bank = self.selection.bank(setup);
                    self.session.show_bank(bank);
                }
                let mut controllers: Vec<(SetId, DVec3)> = self
                    .posing
                    .controllers
                    .iter()
                    .filter(|(set, _)| live.is_none_or(|(s, _)| s != **set))
                    .map(|(set, at)| (*set, *at))
                    .collect();
                controllers.extend(live);
                let values: Vec<(ManipulatorId, ManipulatorValue)> =
                    self.posing.values.iter().map(|(k, v)| (*k, *v)).collect();
                self.session.evaluate_posed(frame, &controllers, &values);
            }
        }
        let setup = &self.session.project().setup;
        let evaluator = self.session.evaluator();
        let controllers = &self.session.buffers().controllers;
        self.outside.clear();
        self.outside.extend(
            evaluator
                .set_ids()
                .iter()
                .enumerate()
                .filter(|(slot, id)| {
                    setup.marker_region(**id).is_some_and(|r| !r.contains(controllers[*slot]))
                })
                .map(|(_, id)| *id),
        );
    }

    /// Records the viewport's rectangle and frames everything when asked to (the first
    /// frame, or the mode's panels just opened or closed), unless the person placed the camera.
    fn lay_out_viewport(&mut self, rect: egui::Rect) {
        self.view.rect = rect;
        if self.view.reframe && !self.view.camera_touched {
            let buffers = self.session.buffers();
            let mut points: Vec<DVec3> = match &mut self.panels.viewport.body {
                Some(body) => {
                    body.pose(&buffers.model_from_joint);
                    body.positions.iter().map(|p| p.as_dvec3()).collect()
                }
                None => Vec::new(),
            };
            points.extend(buffers.model_from_joint.iter().map(|m| m.translation));
            let bank = self.session.bank_index_at(self.clock.frame);
            points.extend(
                view::controller_worlds(self.session.evaluator(), buffers, bank)
                    .into_iter()
                    .map(|c| c.1),
            );
            let aspect = f64::from(rect.aspect_ratio());
            self.view.camera = OrbitCamera::framing_points(&points, aspect, self.view.direction);
        }
        self.view.reframe = false;
    }

    /// Runs one action: the only place the document or the studio's state changes.
    pub(crate) fn apply(&mut self, action: Action) {
        match action {
            Action::Edit(command) => {
                self.execute(command);
            }
            Action::Undo => self.undo_or_redo(true),
            Action::Redo => self.undo_or_redo(false),
            Action::Activate(id) => self.selection.manipulator = Some(id),
            Action::GizmoAxes(axes) => self.view.gizmo_axes = axes,
            Action::BeginPoseEdit => {
                let now = self.posing.held(self.edits());
                self.posing.undo.push(now);
                self.posing.redo.clear();
            }
            Action::EndPoseEdit => {
                if self.posing.undo.last() == Some(&self.posing.held(self.edits())) {
                    self.posing.undo.pop();
                }
            }
            Action::Select(set) => self.selection.set = set,
            Action::Pick(id, picked) => {
                if picked {
                    self.selection.picked.insert(id);
                } else {
                    self.selection.picked.remove(&id);
                }
            }
            Action::SelectJoints { joints, how, from_viewport } => {
                let selected = &mut self.selection.joints;
                match how {
                    SelectHow::Replace => *selected = joints,
                    SelectHow::Add => {
                        selected.retain(|j| !joints.contains(j));
                        selected.extend(joints);
                    }
                    SelectHow::Toggle => {
                        for joint in joints {
                            if selected.contains(&joint) {
                                selected.retain(|j| *j != joint);
                            } else {
                                selected.push(joint);
                            }
                        }
                    }
                }
                if from_viewport {
                    self.panels.design.scroll_to = self.selection.joints.last().copied();
                }
                // A joint that carries a manipulator shows its handles.
                if let Some(&joint) = self.selection.joints.last()
                    && let Some(id) = ctx::manipulator_on(&self.session, joint)
                {
                    self.selection.manipulator = Some(id);
                }
            }
            Action::MakeManipulators(kind) => self.make_manipulators(kind),
            Action::Suggest => self.propose(),
            Action::Tick { manipulator, set, on } => {
                if let Some(pending) = &mut self.panels.design.suggestion {
                    let list =
                        if manipulator { &mut pending.manipulators } else { &mut pending.sets };
                    if let Some(tick) = list.get_mut(set) {
                        *tick = on;
                    }
                }
            }
            Action::ApplySuggestion => self.apply_suggestion(),
            Action::DismissSuggestion => self.panels.design.suggestion = None,
            Action::MirrorSet(set) => self.mirror(set),
            Action::PhaseMarkers { set, alternate } => self.phase_markers(set, alternate),
            Action::KeyCycle(set) => self.key_cycle(set),
            Action::ViewFrom { yaw, pitch } => {
                // Everything framed from there, as on opening; an orbit later takes over.
                self.view.direction = (yaw, pitch);
                self.view.camera_touched = false;
                self.view.reframe = true;
                self.view.follow_offset = None;
            }
            Action::MirrorPose { set, index } => self.hold_mirrored_pose(set, index),
            Action::Repose { set, index } => self.repose(set, index),
            Action::Symmetric(on) => self.selection.symmetric = on,
            Action::SetFromSelection => self.set_from_selection(),
            Action::PickChild(set, picked) => {
                let children = &mut self.selection.sync_children;
                children.retain(|c| *c != set);
                if picked {
                    children.push(set);
                }
            }
            Action::Mode(mode) => {
                if mode != self.mode {
                    // Leaving Perform ends a pass of bindings; its layers are kept.
                    if self.recording.pass.is_some() {
                        self.stop_pass(self.clock.last_time.unwrap_or(0.0));
                    }
                    self.posing = Posing::default();
                    self.recording.armed = false;
                    self.view.reframe = true;
                    self.session.end_preview();
                }
                self.mode = mode;
            }
            Action::Seek(frame) => {
                self.clock.frame = frame.clamp(0.0, self.frames() - 1.0);
                self.end_bank_preview();
            }
            Action::Play(playing) => {
                self.clock.playing = playing;
                if !playing {
                    self.end_bank_preview();
                }
            }
            Action::SwitchBank(index) => self.switch_bank(index),
            Action::EditBank(bank) => {
                self.selection.bank = Some(bank);
                let name = self.session.project().setup.bank(bank).map(|b| b.name.clone());
                self.status = format!("Editing bank {}", name.unwrap_or_default());
                if self.mode == Mode::Design {
                    self.session.show_bank(bank);
                }
            }
            Action::Speed(speed) => self.clock.speed = speed.clamp(0.25, 1.0),
            Action::Arm(armed) => {
                self.recording.armed = armed;
                if !armed {
                    self.recording.rerecord = None;
                }
                let top =
                    self.selection.set.is_some_and(|s| self.session.project().setup.is_top(s));
                if armed && !top {
                    self.status =
                        "Armed on a driven controller: the take is an offset layer.".into();
                }
            }
            Action::Rerecord(layer) => {
                let Ok(found) = self.session.project().performance.layer(layer) else { return };
                let (name, start) = (found.name.clone(), found.span().start.max(0.0));
                self.apply(Action::Mode(Mode::Perform));
                self.recording.rerecord = Some(layer);
                self.recording.armed = true;
                self.clock.frame = start;
                self.status = format!("Re-recording {name}: drag the controller");
            }
            Action::ShowSkeleton(show) => self.view.show_skeleton = show,
            Action::Follow(follow) => {
                self.view.follow = follow;
                self.view.follow_offset = None;
            }
            Action::Trail(frames) => self.view.trail_frames = frames.min(500),
            Action::Ghosts(count) => self.view.ghosts = count,
            Action::Bottom(panel) => self.view.bottom = panel,
            Action::Camera(camera) => {
                self.view.camera = camera;
                self.view.camera_touched = true;
                // Follow keeps the camera where the person put it, relative to the character.
                self.view.follow_offset = None;
            }
            Action::FrameSelection => {
                self.frame_selection();
                self.view.follow_offset = None;
            }
            Action::Open { request, force } => self.open(request, force),
            Action::ShowOpen => self.panels.open.open = true,
            Action::Save => match self.document.path.clone() {
                Some(path) => self.save_to(path),
                None => self.show_save_as(),
            },
            Action::ShowSaveAs => self.show_save_as(),
            Action::SaveTo(path) => {
                self.panels.save_as = None;
                self.save_to(path);
            }
            Action::ShowExport => self.panels.export.open = true,
            Action::Export => {
                let dir = self.document.path.as_deref().map(crate::project_dir);
                self.panels.export.start(&self.session, dir);
            }
            Action::Hold(id, value) => {
                self.posing.values.insert(id, value);
            }
            Action::HoldController(set, position) => {
                self.posing.controllers.insert(set, position);
            }
            Action::AddMarker => self.add_marker_now(),
            Action::CancelPose => {
                let Some(id) = self.selection.set else { return };
                self.clear_held(id);
                self.status = "Pose cancelled".into();
            }
            Action::DeleteSet(set) => {
                self.posing = Posing::default();
                if self.execute(Command::SetRemove(set)) {
                    self.selection.set = None;
                }
            }
            Action::CreateSet => self.create_individual_set(),
            Action::CreateSync => self.create_synchronizing_set(),
            Action::LimbPresets => self.add_limb_presets(),
            Action::AddCurve { start, end, points, planted } => {
                self.add_curve(start, end, points, planted);
            }
            Action::PoseFromClip { path, frame } => {
                self.status = match self.pose_from_clip(&path, frame) {
                    Ok(message) | Err(message) => message,
                };
            }
            Action::DetectContacts => self.detect_contacts(),
            Action::CycleSet { path, name } => {
                self.status = match self.cycle_set_from_clip(&path, &name) {
                    Ok(message) | Err(message) => message,
                };
            }
            Action::AddKey => self.add_key(),
            Action::StartTake { set, now } => self.start_take(set, now),
            Action::RecordPointer { now, world } => self.record_pointer(now, world),
            Action::StopTake { now } => self.stop_take(now),
            Action::Learn(row) => {
                self.status = if row.is_some() {
                    "Learning: move a stick, press a button or a key".to_owned()
                } else {
                    "Stopped learning".to_owned()
                };
                self.recording.learn = row;
            }
            Action::BindPreset => self.bind_preset(),
            Action::StartPass { now } => self.start_pass(now),
            Action::StopPass { now } => self.stop_pass(now),
            Action::RecoverAutosave => {
                let Some(path) = self.document.autosave.offer.take() else { return };
                self.status = match self.recover(&path) {
                    Ok(()) => format!("Recovered {}; Save to keep it", path.display()),
                    Err(e) => format!("Not recovered: {e}"),
                };
            }
            Action::DiscardAutosave => {
                if let Some(path) = self.document.autosave.offer.take() {
                    std::fs::remove_file(&path).ok();
                    self.status = "Autosave discarded".into();
                }
            }
            Action::OpenRecovery(k) => {
                if k < self.document.autosave.found.len() {
                    let (copy, _) = self.document.autosave.found.remove(k);
                    self.open(crate::open::Request::Recovery(copy), false);
                }
            }
            Action::DiscardRecovery(k) => {
                if k < self.document.autosave.found.len() {
                    let (copy, _) = self.document.autosave.found.remove(k);
                    crate::autosave::remove_copy(&copy);
                    self.status = format!("Discarded {}", copy.display());
                }
            }
            Action::RecoveryLater => self.document.autosave.found.clear(),
            Action::Status(status) => self.status = status,
        }
    }

    /// Undo (or Redo): mid-drag it ends the drag; else a pose edit newer than the document's
    /// last edit goes first, then the document's history.
    fn undo_or_redo(&mut self, undo: bool) {
        if self.end_drag() {
            return;
        }
        // As mid-drag: an Undo during a pass ends the pass (its layers kept, one step).
        if self.recording.pass.is_some() {
            self.stop_pass(self.clock.last_time.unwrap_or(0.0));
            return;
        }
        let edits = self.edits();
        let (from, to) = if undo {
            (&mut self.posing.undo, &mut self.posing.redo)
        } else {
            (&mut self.posing.redo, &mut self.posing.undo)
        };
        // An undone pose edit is redone only where it was made, in the document's history.
        let newer =
            from.last().is_some_and(|p| if undo { p.edits >= edits } else { p.edits == edits });
        if newer && let Some(pose) = from.pop() {
            let now = HeldPose {
                controllers: std::mem::replace(&mut self.posing.controllers, pose.controllers),
                values: std::mem::replace(&mut self.posing.values, pose.values),
                edits,
            };
            to.push(now);
            self.status = if undo { "Undid a pose edit" } else { "Redid a pose edit" }.into();
            return;
        }
        let (done, result) =
            if undo { ("Undid", self.session.undo()) } else { ("Redid", self.session.redo()) };
        match result {
            Ok(Some(label)) => self.status = format!("{done} {label}"),
            Ok(None) => {}
            Err(e) => self.status = format!("{} failed: {e}", if undo { "Undo" } else { "Redo" }),
        }
    }

    /// How deep the document's undo history is.
    fn edits(&self) -> usize {
        self.session.history().undo_labels().count()
    }

    /// Ends a drag in progress (Undo or Redo pressed mid-drag): a pose drag goes back to the
    /// pose before it, a take stops and is kept, anything else is dropped. Whether there was
    /// one.
    fn end_drag(&mut self) -> bool {
        let Some(grab) = self.panels.viewport.grab.take() else { return false };
        self.panels.viewport.end_drag();
        match grab {
            viewport::Grab::Controller { record: true, .. } => {
                if let Some(now) = self.clock.last_time {
                    self.stop_take(now);
                }
            }
            viewport::Grab::Controller { .. }
            | viewport::Grab::Manipulator { .. }
            | viewport::Grab::Gizmo(_)
                if self.mode == Mode::Design =>
            {
                if let Some(before) = self.posing.undo.pop() {
                    self.posing.restore(before);
                }
                self.status = "The drag was undone".into();
            }
            _ => self.status = "The drag was dropped".into(),
        }
        true
    }

    pub(crate) fn execute(&mut self, command: Command) -> bool {
        let label = command.label();
        match self.session.execute(command) {
            Ok(()) => {
                self.status = format!("{label}: done");
                true
            }
            Err(e) => {
                self.status = format!("{label}: {e}");
                false
            }
        }
    }

    /// Centres the camera on the selected controller (or the character).
    fn frame_selection(&mut self) {
        let target = self.selection.set.and_then(|s| ctx::controller_world(&self.session, s));
        let target = target.unwrap_or_else(|| {
            let model = &self.session.buffers().model_from_joint;
            model.iter().map(|m| m.translation).sum::<DVec3>() / model.len().max(1) as f64
        });
        if target.is_finite() {
            self.view.camera.target = target;
        }
    }

    /// Frames everything in the next frame, unless the person has placed the camera.
    pub(crate) fn request_reframe(&mut self) {
        self.view.reframe = !self.view.camera_touched;
    }

    fn show_save_as(&mut self) {
        let suggested = match &self.document.path {
            Some(path) => path.display().to_string(),
            None => match &self.session.project().character {
                esk_core::CharacterSource::Builtin { builtin, .. } => format!("{builtin}.esk.json"),
                esk_core::CharacterSource::File { .. } => "untitled.esk.json".to_owned(),
            },
        };
        self.panels.save_as = Some(suggested);
    }

    /// Saves to `path`, which becomes the document's file (its journal and autosave go beside
    /// it from now on; a recovery copy is retired).
    fn save_to(&mut self, path: PathBuf) {
        // A character file is named relative to the project: the project cannot move away.
        if let esk_core::CharacterSource::File { file, .. } = &self.session.project().character {
            let dir = |p: &std::path::Path| crate::project_dir(p).canonicalize().ok();
            if let Some(current) = &self.document.path
                && dir(current) != dir(&path)
            {
                self.status = format!(
                    "Not saved: the project names its character file {file} relative to {}; \
                     save it in that folder",
                    crate::project_dir(current).display()
                );
                return;
            }
        }
        match project::save(&path, self.session.project()) {
            Ok(_) => {
                self.document.saved_revision = self.session.revision();
                self.recording.journal = None;
                self.document.autosave.saved(&path);
                if self.document.path.as_ref() != Some(&path) && !self.panels.export.running() {
                    self.panels.export = ExportDialog::new(Some(&path));
                }
                self.status = format!("Saved {}", path.display());
                self.document.path = Some(path);
            }
            Err(e) => self.status = format!("Not saved: {e}"),
        }
    }

    /// Registers the pose as it is now (held values included) at the controller's position.
    fn add_marker_now(&mut self) {
        let Some(id) = self.selection.set else { return };
        let Some(slot) = self.session.evaluator().slot(id) else { return };
        let buffers = self.session.buffers();
        let position = buffers.controllers[slot];
        let captured = self.session.evaluator().capture(&self.session.project().setup, id, buffers);
        match captured {
            Ok(outputs) => {
                let marker = Marker { position, outputs };
                if self.execute(Command::MarkerAdd { set: id, marker }) {
                    // The set now reproduces the pose at its controller: nothing to hold.
                    self.clear_held(id);
                    self.posing.controllers.insert(id, position);
                }
            }
            Err(e) => self.status = format!("Add marker: {e}"),
        }
    }

    /// Drops what pose mode holds for `id`: its manipulators' values, or its children's
    /// controllers.
    pub(crate) fn clear_held(&mut self, id: SetId) {
        let setup = &self.session.project().setup;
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

    fn start_take(&mut self, set: SetId, now: f64) {
        let layers = self.session.project().performance.layers().count();
        let name = self
            .session
            .project()
            .setup
            .set(set)
            .map_or("take".into(), |s| format!("{} take {}", s.controller_name, layers + 1));
        let settings = TakeSettings {
            controller: set,
            speed: self.clock.speed,
            start_frame: self.clock.frame.floor(),
            loop_range: None,
            punch: None,
            mode: None,
            smoothing: Smoothing::None,
            fps: self.session.project().performance.timeline.fps,
            name,
        };
        // A take is journaled while it runs, so a crash cannot lose it: no journal, no take.
        if let Err(why) = self.open_journal() {
            self.status = format!("Cannot record: {why}; nothing was recorded");
            return;
        }
        if let Err(e) = self.session.arm(settings.clone()).and_then(|()| self.session.start(now)) {
            self.status = format!("Cannot record: {e}");
            return;
        }
        self.recording.switches_journaled = 0;
        if let Some(journal) = &mut self.recording.journal
            && let Err(e) = journal.begin(&settings, now)
        {
            self.status = format!("Journal: {e}");
        }
        self.clock.playing = false;
        self.status = format!("Recording at {:.2}x speed", self.clock.speed);
    }

    /// A number key: in Design the bank edited; in Perform a switch at the playhead, kept
    /// with the take or pass being recorded (and journaled with it), else a preview.
    fn switch_bank(&mut self, index: usize) {
        let setup = &self.session.project().setup;
        let Some((bank, name)) = setup.banks().nth(index).map(|(id, b)| (id, b.name.clone()))
        else {
            self.status = format!("There is no bank {}", index + 1);
            return;
        };
        self.selection.bank = Some(bank);
        if self.mode == Mode::Design {
            self.session.show_bank(bank);
            self.status = format!("Editing bank {} {name}", index + 1);
            return;
        }
        let recording = matches!(
            self.session.recorder().state(),
            esk_core::recorder::RecorderState::Recording { .. }
        );
        match self.session.switch_bank(self.clock.frame.max(0.0), bank) {
            Ok(switch) if recording => {
                self.status =
                    format!("{name} from frame {:.0}, recorded with the take", switch.frame);
                self.journal_switches();
            }
            Ok(switch) => {
                self.status =
                    format!("{name} from frame {:.0}: a preview, nothing written", switch.frame);
            }
            Err(e) => self.status = format!("{e}"),
        }
    }

    /// Finds the contacts again from the motion without the ones there (one Undo step).
    fn detect_contacts(&mut self) {
        let project = self.session.project();
        let mut bare = project.clone();
        let contacts = project.performance.contacts();
        // A project that never looked for contacts gets settings for its character's size.
        let untouched = contacts.tracks.is_empty()
            && contacts.settings == esk_core::contacts::ContactSettings::default();
        let settings = if untouched {
            esk_core::contacts::ContactSettings::for_size(self.session.character().rest_extent())
        } else {
            contacts.settings
        };
        let none = esk_core::contacts::Contacts { settings, tracks: Vec::new() };
        bare.performance.contacts_set(none).expect("the project's own settings are valid");
        match esk_core::contacts::detect(self.session.character(), &bare, settings) {
            Ok(found) => {
                let spans: usize = found.tracks.iter().map(|t| t.spans.len()).sum();
                if self.execute(Command::Contacts(found)) {
                    self.status = format!("Found {spans} contact spans: the feet are pinned there");
                }
            }
            Err(e) => self.status = format!("Contacts: {e}"),
        }
    }

    /// Journals the bank switches the take or pass made since the last call (a number key's,
    /// a bound button's).
    pub(crate) fn journal_switches(&mut self) {
        let switches = self.session.recorded_switches();
        let fresh = &switches[self.recording.switches_journaled.min(switches.len())..];
        if let Some(journal) = &mut self.recording.journal {
            for switch in fresh {
                if let Err(e) = journal.bank_switch(switch) {
                    self.status = format!("Journal not written, save soon: {e}");
                    return;
                }
            }
        }
        self.recording.switches_journaled = switches.len();
    }

    /// Ends a preview of live bank switches, unless a take is recording them.
    fn end_bank_preview(&mut self) {
        let recording = matches!(
            self.session.recorder().state(),
            esk_core::recorder::RecorderState::Recording { .. }
        );
        if self.session.previewing() && !recording && self.mode == Mode::Perform {
            self.session.end_preview();
        }
    }

    /// Opens the take journal if it is not open yet: beside the project file, or for a
    /// document without one beside a fresh recovery copy. Only an embedding without a recovery
    /// folder records unjournaled (its takes live in the document until it is saved).
    pub(crate) fn open_journal(&mut self) -> Result<(), String> {
        if self.recording.journal.is_some() {
            return Ok(());
        }
        let path = match &self.document.path {
            Some(path) => path.clone(),
            None if self.document.autosave.protects() => self
                .document
                .autosave
                .write(self.session.project())
                .map_err(|e| format!("the recovery copy cannot be written ({e})"))?,
            None => return Ok(()),
        };
        // The journal names the save it continues; a project not written yet continues none.
        let base = match std::fs::read(&path) {
            Ok(bytes) => project::sha256_hex(&bytes),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(format!("{} cannot be read: {e}", path.display())),
        };
        let journal = Journal::open(&path, &base)
            .map_err(|e| format!("the take journal cannot be written ({e})"))?;
        self.recording.journal = Some(journal);
        Ok(())
    }

    fn record_pointer(&mut self, now: f64, world: DVec3) {
        // A pass of bindings owns the recorder: the mouse does not write into it.
        if self.session.recorder().take().is_none() || self.recording.pass.is_some() {
            return;
        }
        if let Err(e) = self.session.pointer(now, world) {
            self.status = format!("Recording: {e}");
        }
        if let (Some(journal), Some(take)) =
            (&mut self.recording.journal, self.session.recorder().take())
            && let Err(e) = journal.record(take, now, false)
        {
            self.status = format!("Journal not written, save soon: {e}");
        }
    }

    pub(crate) fn stop_take(&mut self, now: f64) {
        if self.session.recorder().take().is_none() || self.recording.pass.is_some() {
            return;
        }
        if let (Some(journal), Some(take)) =
            (&mut self.recording.journal, self.session.recorder().take())
            && let Err(e) = journal.record(take, now, true)
        {
            self.status = format!("Journal not written, save soon: {e}");
        }
        match self.session.stop(now) {
            Ok((take, layers)) => {
                self.recording.armed = false;
                self.status = format!(
                    "Recorded {} samples into {} layer(s)",
                    take.samples.len(),
                    layers.len()
                );
                if let Some(old) = self.recording.rerecord.take()
                    && !layers.is_empty()
                {
                    let name =
                        self.session.project().performance.layer(old).map(|l| l.name.clone());
                    if self.execute(Command::LayerRemove(old)) {
                        // One undo brings the old layer back and takes the new take away.
                        let label = format!("Re-record {}", name.unwrap_or_default());
                        self.session.join_last_edits(&label);
                    }
                }
            }
            Err(e) => self.status = format!("Recording: {e}"),
        }
    }
}

impl eframe::App for Studio {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        Studio::ui(self, ui);
    }

    /// Closing with unsaved edits leaves them in the autosave or recovery copy, offered back
    /// on the next start. A failed write leaves the previous one in place (writes are atomic);
    /// the window is gone, so the error goes to standard error.
    fn on_exit(&mut self) {
        // A take in progress is kept: it becomes a layer before the document is written.
        if let Some(now) = self.clock.last_time {
            self.stop_take(now);
        }
        if self.unsaved()
            && self.document.autosave.protects()
            && let Err(e) = self.document.autosave.write(self.session.project())
        {
            eprintln!(
                "esk studio: the autosave on closing failed, edits since the last one are lost: {e}"
            );
        }
    }
}
