//! The studio's state and its immediate-mode UI. Every edit goes through the session's
//! history; the viewport drags controllers live or, armed, records a layer through the same
//! recorder and journal as `esk record`. Design mode holds poses and controllers until they
//! are registered as markers (`design.rs`); the curves and export panels live beside it.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use egui::{Color32, RichText, Sense};
use esk_core::performance::Smoothing;
use esk_core::recorder::{RecorderState, TakeSettings};
use esk_core::{Command, LayerSource, ManipulatorId, ManipulatorValue, Session, SetId, SetKind};
use esk_io::project::{self, Journal};
use glam::{DVec2, DVec3};

use crate::body::Body;
use crate::export::ExportDialog;
use crate::view::{self, OrbitCamera};

/// What a press in the viewport grabbed.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Grab {
    /// A controller; the drag stays on the view plane through where it was grabbed.
    Controller { set: SetId, grab_world: DVec3, local: Option<DVec3>, recording: bool },
    /// A manipulator handle in design mode: its value when grabbed, and the handle's point.
    Manipulator { id: ManipulatorId, grab_world: DVec3, base: ManipulatorValue },
    /// A marker of the selected set (design mode): moved on release.
    Marker { set: SetId, index: usize, grab_world: DVec3, local: Option<DVec3> },
}

/// Perform plays and records; Design builds manipulators, sets and markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Perform,
    Design,
}

/// Design mode's held state: controllers left where they were dropped and manipulator values
/// typed or dragged, overriding what the sets compute until a marker registers them.
#[derive(Debug, Clone, Default)]
pub(crate) struct Posing {
    /// Absolute controller positions in their set frames.
    pub controllers: BTreeMap<SetId, DVec3>,
    pub values: BTreeMap<ManipulatorId, ManipulatorValue>,
}

/// Which bottom panel shows beside the timeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum BottomPanel {
    Layers,
    Curves,
}

/// The studio: one project being animated.
#[derive(Debug)]
pub struct Studio {
    pub(crate) session: Session,
    pub(crate) path: Option<PathBuf>,
    saved_revision: u64,
    /// Playhead, scene frames.
    pub(crate) frame: f64,
    playing: bool,
    /// Playback and recording speed, 0.25–1×.
    speed: f64,
    camera: OrbitCamera,
    /// The person moved the camera: the view no longer re-frames when panels open or close.
    camera_touched: bool,
    /// Frame everything in the next frame (on opening and after a mode switch).
    reframe: bool,
    pub(crate) selected: Option<SetId>,
    pub(crate) mode: Mode,
    pub(crate) posing: Posing,
    armed: bool,
    pub(crate) grab: Option<Grab>,
    pub(crate) status: String,
    journal: Option<Journal>,
    last_time: Option<f64>,
    /// The viewport's rectangle in the last frame (points), for tests and picking.
    viewport: egui::Rect,
    /// Controllers (driven ones too) outside the region their markers cover, last frame.
    outside: Vec<SetId>,
    body: Option<Body>,
    /// Whether egui's wgpu renderer carries our pipelines (else the skeleton is drawn alone).
    pub(crate) gpu: bool,
    show_skeleton: bool,
    vertices: Arc<Vec<crate::gpu::Vertex>>,
    indices: Arc<Vec<u32>>,
    pub(crate) design: crate::design::DesignState,
    pub(crate) bottom: BottomPanel,
    pub(crate) export: ExportDialog,
    pub(crate) open_dialog: crate::open::OpenDialog,
    /// Onion skin: how many earlier poses to draw (0 = off), and their evaluated states.
    ghosts: usize,
    ghost_poses: Vec<esk_core::EvalBuffers>,
    ghost_input: Vec<DVec3>,
    /// A layer being re-recorded: removed when the new take lands.
    rerecord: Option<esk_core::LayerId>,
    /// The setup as of a session revision, shared by panels that read it while they edit.
    setup_snapshot: Option<(u64, std::rc::Rc<esk_core::Setup>)>,
    pub(crate) curves_state: crate::curves::CurvesState,
    pub(crate) autosave: crate::autosave::Autosave,
    /// The Save as window's path, while it is open.
    save_as: Option<String>,
}

impl Studio {
    /// A studio on `session`, saved to `path` if given, wearing `body` if the character has one.
    pub fn new(mut session: Session, path: Option<PathBuf>, body: Option<Body>) -> Self {
        session.evaluate_at(0.0);
        let selected = session
            .project()
            .setup
            .sets()
            .find(|(id, _)| session.project().setup.is_top(*id))
            .map(|(id, _)| id);
        let indices = Arc::new(body.as_ref().map(|b| b.indices.clone()).unwrap_or_default());
        let export = ExportDialog::new(path.as_deref());
        let autosave = crate::autosave::Autosave::new(path.as_deref());
        Self {
            saved_revision: session.revision(),
            session,
            path,
            frame: 0.0,
            playing: false,
            speed: 1.0,
            camera: OrbitCamera::framing(DVec3::ZERO, 1.0),
            camera_touched: false,
            reframe: true,
            selected,
            mode: Mode::Perform,
            posing: Posing::default(),
            armed: false,
            grab: None,
            status: String::from("Drag a controller to pose; arm Record to perform a layer."),
            journal: None,
            last_time: None,
            viewport: egui::Rect::NOTHING,
            outside: Vec::new(),
            body,
            gpu: false,
            show_skeleton: true,
            vertices: Arc::new(Vec::new()),
            indices,
            design: crate::design::DesignState::default(),
            bottom: BottomPanel::Layers,
            export,
            curves_state: Default::default(),
            open_dialog: Default::default(),
            ghosts: 0,
            ghost_poses: Vec::new(),
            ghost_input: Vec::new(),
            rerecord: None,
            setup_snapshot: None,
            autosave,
            save_as: None,
        }
    }

    /// Registers the skinned viewport with egui's wgpu renderer, when there is one.
    pub fn with_renderer(mut self, cc: &eframe::CreationContext<'_>) -> Self {
        if let Some(render_state) = &cc.wgpu_render_state {
            crate::gpu::install(render_state);
            self.gpu = true;
        }
        self
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    pub fn frame(&self) -> f64 {
        self.frame
    }

    /// Moves the playhead (clamped to the timeline).
    pub fn set_frame(&mut self, frame: f64) {
        self.frame = frame.clamp(0.0, self.frames() - 1.0);
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub fn set_mode(&mut self, mode: Mode) {
        if mode != self.mode {
            self.posing = Posing::default();
            self.armed = false;
            self.reframe = true;
        }
        self.mode = mode;
    }

    /// The viewport's rectangle in points, as of the last frame drawn.
    pub fn viewport_rect(&self) -> egui::Rect {
        self.viewport
    }

    /// The onion-skin poses drawn in the last frame (model-space joint matrices), nearest first.
    pub fn ghost_poses(&self) -> impl Iterator<Item = &[glam::DAffine3]> {
        self.ghost_poses.iter().map(|b| b.model_from_joint.as_slice())
    }

    /// Evaluates the onion-skin poses behind the playhead into their own buffers.
    fn update_ghosts(&mut self) {
        let evaluator = self.session.evaluator();
        self.ghost_poses.truncate(self.ghosts);
        if self.ghosts == 0 {
            return;
        }
        // Buffers and input sized for this evaluator (a setup edit recompiles it).
        let sized = |b: &esk_core::EvalBuffers| {
            b.controllers.len() == evaluator.set_ids().len()
                && b.model_from_joint.len() == evaluator.skeleton().len()
        };
        self.ghost_poses.retain(sized);
        self.ghost_poses.resize_with(self.ghosts, || evaluator.buffers());
        self.ghost_input.resize(evaluator.set_ids().len(), DVec3::ZERO);
        for (k, buffers) in self.ghost_poses.iter_mut().enumerate() {
            let frame = (self.frame - 4.0 * (k + 1) as f64).max(0.0);
            self.session.evaluate_into(frame, &mut self.ghost_input, buffers);
        }
    }

    /// Whether the skinned body is drawn through wgpu.
    pub fn renders_body(&self) -> bool {
        self.gpu && self.body.is_some()
    }

    /// The body's display colours (sRGB, one per material), if it has a body.
    pub fn body_colours(&self) -> Option<Vec<[u8; 3]>> {
        self.body.as_ref().map(Body::palette)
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
        self.speed = speed.clamp(0.25, 1.0);
    }

    pub fn selected(&self) -> Option<SetId> {
        self.selected
    }

    pub fn select(&mut self, set: SetId) {
        self.selected = Some(set);
    }

    /// Scene frames per second and frame count of the timeline.
    pub(crate) fn frames(&self) -> f64 {
        f64::from(self.session.project().performance.timeline.frames.max(1))
    }

    pub(crate) fn fps(&self) -> f64 {
        f64::from(self.session.project().performance.timeline.fps)
    }

    /// The camera of the viewport as last drawn.
    pub(crate) fn camera(&self) -> esk_core::Camera {
        self.camera.camera(rect_size(self.viewport))
    }

    /// Where a world point appears on screen now (points), for scripted drags.
    pub fn world_to_screen(&self, world: DVec3) -> Option<egui::Pos2> {
        view::to_screen(&self.camera(), self.viewport, world)
    }

    /// Where `set`'s controller appears on screen in the last frame drawn (points).
    pub fn controller_screen(&self, set: SetId) -> Option<egui::Pos2> {
        let evaluator = self.session.evaluator();
        let slot = evaluator.slot(set)?;
        let buffers = self.session.buffers();
        let world = evaluator
            .world_from_frame(slot, &buffers.model_from_joint)
            .transform_point3(buffers.controllers[slot]);
        self.world_to_screen(world)
    }

    /// Frames everything in the next frame, unless the person has placed the camera.
    pub(crate) fn request_reframe(&mut self) {
        self.reframe = !self.camera_touched;
    }

    /// The document no longer matches the file (a recovered autosave).
    pub(crate) fn mark_unsaved(&mut self) {
        self.saved_revision = u64::MAX;
    }

    /// Whether there are edits since the last save.
    pub fn unsaved(&self) -> bool {
        self.session.revision() != self.saved_revision
    }

    /// Advances the clock: the recorder's scene time while recording, else playback.
    fn tick(&mut self, now: f64) {
        let dt = self.last_time.map_or(0.0, |t| (now - t).max(0.0));
        self.last_time = Some(now);
        if let Some((frame, _)) = self.session.recorder().scene_time(now) {
            self.frame = frame.min(self.frames() - 1.0);
        } else if self.playing {
            let timeline = &self.session.project().performance.timeline;
            let (start, end) = timeline
                .loop_range
                .map_or((0.0, self.frames()), |r| (r.start, r.end.max(r.start + 1.0)));
            let advanced = self.frame + dt * self.fps() * self.speed;
            self.frame = if advanced >= end || advanced < start {
                start + (advanced - start).rem_euclid(end - start)
            } else {
                advanced
            };
        }
    }

    /// The setup at the current revision, copied only when an edit, undo or redo changed it:
    /// panels that draw from it while issuing commands hold this instead of a fresh clone.
    pub(crate) fn setup_snapshot(&mut self) -> std::rc::Rc<esk_core::Setup> {
        let revision = self.session.revision();
        match &self.setup_snapshot {
            Some((at, setup)) if *at == revision => std::rc::Rc::clone(setup),
            _ => {
                let setup = std::rc::Rc::new(self.session.project().setup.clone());
                self.setup_snapshot = Some((revision, std::rc::Rc::clone(&setup)));
                setup
            }
        }
    }

    /// Forgets the setup snapshot: the session was replaced (its revisions start again).
    pub(crate) fn forget_setup_snapshot(&mut self) {
        self.setup_snapshot = None;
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

    fn save(&mut self) {
        match self.path.clone() {
            Some(path) => self.save_to(path),
            None => self.open_save_as(),
        }
    }

    fn open_save_as(&mut self) {
        let suggested = match &self.path {
            Some(path) => path.display().to_string(),
            None => match &self.session.project().character {
                esk_core::CharacterSource::Builtin { builtin, .. } => format!("{builtin}.esk.json"),
                esk_core::CharacterSource::File { .. } => "untitled.esk.json".to_owned(),
            },
        };
        self.save_as = Some(suggested);
    }

    /// Saves to `path`, which becomes the document's file (its journal and autosave go beside
    /// it from now on; a recovery copy is retired).
    fn save_to(&mut self, path: PathBuf) {
        // A character file is named relative to the project: the project cannot move away.
        if let esk_core::CharacterSource::File { file, .. } = &self.session.project().character {
            let dir = |p: &std::path::Path| crate::project_dir(p).canonicalize().ok();
            if let Some(current) = &self.path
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
                self.saved_revision = self.session.revision();
                self.journal = None;
                self.autosave.saved(&path);
                if self.path.as_ref() != Some(&path) && !self.export.running() {
                    self.export = ExportDialog::new(Some(&path));
                }
                self.status = format!("Saved {}", path.display());
                self.path = Some(path);
            }
            Err(e) => self.status = format!("Not saved: {e}"),
        }
    }

    fn save_as_window(&mut self, ui: &mut egui::Ui) {
        let Some(mut text) = self.save_as.take() else { return };
        let mut open = true;
        let mut chosen = false;
        egui::Window::new("Save as").open(&mut open).resizable(false).show(ui.ctx(), |ui| {
            ui.horizontal(|ui| {
                ui.label("Project file (.esk.json)");
                let field = ui.add(egui::TextEdit::singleline(&mut text).desired_width(260.0));
                chosen = field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                chosen |= ui.button("Save to file").clicked();
            });
        });
        let path = PathBuf::from(text.trim());
        if chosen && !path.as_os_str().is_empty() {
            self.save_to(path);
        } else if open {
            self.save_as = Some(text);
        }
    }

    /// The whole UI, one frame.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let now = ui.input(|i| i.time);
        self.tick(now);
        self.top_bar(ui);
        self.timeline(ui);
        self.outliner(ui);
        if self.mode == Mode::Design {
            self.design_panel(ui);
        }
        self.bottom_panel(ui);
        self.export_window(ui);
        self.open_window(ui);
        self.save_as_window(ui);
        self.recovery_prompt(ui);
        self.viewport(ui, now);
        let recording = self.session.recorder().take().is_some();
        match self.autosave.tick(now, self.unsaved(), recording, self.session.project()) {
            Some(Ok(path)) => {
                if self.path.is_none() {
                    // The recovery copy was rewritten and its journal retired with it.
                    self.journal = None;
                }
                self.status = format!("Autosaved to {}", path.display());
            }
            Some(Err(e)) => self.status = format!("Autosave failed, save soon: {e}"),
            None => {}
        }
        if self.playing || self.grab.is_some() || self.export.running() {
            ui.ctx().request_repaint();
        } else if self.unsaved() {
            // Wake up for the autosave even when nobody touches the window.
            let wait = std::time::Duration::from_secs_f64(self.autosave.interval_s.max(0.1));
            ui.ctx().request_repaint_after(wait);
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        egui::Panel::top("top").show(ui, |ui| {
            ui.horizontal(|ui| {
                let undo = self.session.history().undo_labels().last().map(str::to_owned);
                let redo = self.session.history().redo_labels().next().map(str::to_owned);
                if ui
                    .add_enabled(undo.is_some(), egui::Button::new("Undo"))
                    .on_hover_text(undo.unwrap_or_default())
                    .clicked()
                {
                    match self.session.undo() {
                        Ok(Some(label)) => self.status = format!("Undid {label}"),
                        Ok(None) => {}
                        Err(e) => self.status = format!("Undo failed: {e}"),
                    }
                }
                if ui
                    .add_enabled(redo.is_some(), egui::Button::new("Redo"))
                    .on_hover_text(redo.unwrap_or_default())
                    .clicked()
                {
                    match self.session.redo() {
                        Ok(Some(label)) => self.status = format!("Redid {label}"),
                        Ok(None) => {}
                        Err(e) => self.status = format!("Redo failed: {e}"),
                    }
                }
                if ui.button("Open...").clicked() {
                    self.open_dialog.open = true;
                }
                if ui.button("Save").clicked() {
                    self.save();
                }
                if ui.button("Save as...").clicked() {
                    self.open_save_as();
                }
                if ui.button("Export...").clicked() {
                    self.export.open = true;
                }
                ui.separator();
                let mut mode = self.mode;
                ui.selectable_value(&mut mode, Mode::Perform, "Perform");
                ui.selectable_value(&mut mode, Mode::Design, "Design");
                self.set_mode(mode);
                ui.checkbox(&mut self.show_skeleton, "Skeleton");
                if ui.button("Frame").on_hover_text("Frame the selected controller").clicked() {
                    self.frame_selection();
                }
                ui.separator();
                let name = self
                    .path
                    .as_ref()
                    .map_or("not saved to a file".to_owned(), |p| p.display().to_string());
                ui.label(format!("{name}{}", if self.unsaved() { " (unsaved)" } else { "" }));
                ui.separator();
                ui.label(RichText::new(&self.status).color(Color32::from_gray(170)));
            });
        });
    }

    /// Frames the posed body (or skeleton) and every controller in a viewport of `aspect`.
    fn frame_all(&mut self, aspect: f64) {
        let buffers = self.session.buffers();
        let mut points: Vec<DVec3> = match &self.body {
            Some(body) => body.positions.iter().map(|p| p.as_dvec3()).collect(),
            None => Vec::new(),
        };
        points.extend(buffers.model_from_joint.iter().map(|m| m.translation));
        points.extend(
            view::controller_worlds(self.session.evaluator(), buffers).into_iter().map(|c| c.1),
        );
        self.camera = OrbitCamera::framing_points(&points, aspect);
    }

    /// Centres the camera on the selected controller (or the character).
    fn frame_selection(&mut self) {
        let buffers = self.session.buffers();
        let evaluator = self.session.evaluator();
        let target = self
            .selected
            .and_then(|s| evaluator.slot(s))
            .map(|slot| {
                evaluator
                    .world_from_frame(slot, &buffers.model_from_joint)
                    .transform_point3(buffers.controllers[slot])
            })
            .unwrap_or_else(|| {
                buffers.model_from_joint.iter().map(|m| m.translation).sum::<DVec3>()
                    / buffers.model_from_joint.len().max(1) as f64
            });
        if target.is_finite() {
            self.camera.target = target;
        }
    }

    fn timeline(&mut self, ui: &mut egui::Ui) {
        egui::Panel::bottom("timeline").show(ui, |ui| {
            ui.horizontal(|ui| {
                let recording =
                    matches!(self.session.recorder().state(), RecorderState::Recording { .. });
                if ui.button(if self.playing { "Pause" } else { "Play" }).clicked() {
                    self.playing = !self.playing;
                }
                let mut frame = self.frame;
                let last = self.frames() - 1.0;
                if ui
                    .add_enabled(
                        !recording,
                        egui::Slider::new(&mut frame, 0.0..=last).text("frame"),
                    )
                    .changed()
                {
                    self.frame = frame;
                }
                ui.add(egui::Slider::new(&mut self.speed, 0.25..=1.0).text("Speed"));
                self.loop_range(ui);
                let mut ghosts = self.ghosts > 0;
                if ui
                    .checkbox(&mut ghosts, "Ghosts")
                    .on_hover_text("The pose 4, 8 and 12 frames back")
                    .changed()
                {
                    self.ghosts = if ghosts { 3 } else { 0 };
                }
                let top = self.selected.is_some_and(|s| self.session.project().setup.is_top(s));
                let label = if self.armed { "Armed: drag the controller" } else { "Record" };
                if ui
                    .add_enabled(
                        self.selected.is_some() && !recording && self.mode == Mode::Perform,
                        egui::Button::selectable(self.armed, label),
                    )
                    .clicked()
                {
                    self.armed = !self.armed;
                    if !self.armed {
                        self.rerecord = None;
                    }
                    if self.armed && !top {
                        self.status =
                            "Armed on a driven controller: the take is an offset layer.".into();
                    }
                }
                ui.label(format!("{:.1} / {} at {} fps", self.frame, self.frames(), self.fps()));
                ui.separator();
                ui.selectable_value(&mut self.bottom, BottomPanel::Layers, "Layers");
                ui.selectable_value(&mut self.bottom, BottomPanel::Curves, "Curves");
            });
        });
    }

    /// Loop range: on/off and its ends, a timeline command.
    fn loop_range(&mut self, ui: &mut egui::Ui) {
        let timeline = self.session.project().performance.timeline;
        let mut looping = timeline.loop_range.is_some();
        let last = self.frames();
        let (mut start, mut end) = timeline.loop_range.map_or((0.0, last), |r| (r.start, r.end));
        let mut changed = ui.checkbox(&mut looping, "Loop").changed();
        if looping {
            changed |= ui
                .add(egui::DragValue::new(&mut start).range(0.0..=last).prefix("from "))
                .changed();
            changed |=
                ui.add(egui::DragValue::new(&mut end).range(0.0..=last).prefix("to ")).changed();
        }
        if changed {
            let mut next = timeline;
            next.loop_range = looping
                .then(|| esk_core::performance::FrameRange::new(start.min(end), start.max(end)));
            self.execute(Command::Timeline(next));
        }
    }

    fn outliner(&mut self, ui: &mut egui::Ui) {
        egui::Panel::left("outliner").resizable(true).default_size(240.0).show(ui, |ui| {
            ui.heading("Controllers");
            let setup = &self.session.project().setup;
            let ids: Vec<SetId> = setup.sets().map(|(id, _)| id).collect();
            let roots: Vec<SetId> = ids.iter().copied().filter(|id| setup.is_top(*id)).collect();
            let mut stack: Vec<(SetId, usize)> =
                roots.into_iter().rev().map(|id| (id, 0)).collect();
            while let Some((id, depth)) = stack.pop() {
                let Ok(set) = setup.set(id) else { continue };
                let index = ids.iter().position(|i| *i == id).unwrap_or(0);
                ui.horizontal(|ui| {
                    ui.add_space(14.0 * depth as f32);
                    let (swatch, _) =
                        ui.allocate_exact_size(egui::vec2(10.0, 10.0), Sense::hover());
                    ui.painter().circle_filled(swatch.center(), 4.5, view::set_colour(index));
                    if ui
                        .selectable_label(self.selected == Some(id), &set.controller_name)
                        .clicked()
                    {
                        self.selected = Some(id);
                    }
                    if self.mode == Mode::Design && setup.is_top(id) {
                        let mut picked = self.design.sync_children.contains(&id);
                        if ui
                            .checkbox(&mut picked, format!("Sync {}", set.controller_name))
                            .on_hover_text("Pick for a synchronizing set")
                            .changed()
                        {
                            if picked {
                                self.design.sync_children.push(id);
                            } else {
                                self.design.sync_children.retain(|c| *c != id);
                            }
                        }
                    }
                });
                if let SetKind::Synchronizing { children } = &set.kind {
                    stack.extend(children.iter().rev().map(|c| (*c, depth + 1)));
                }
            }
            if ids.is_empty() {
                ui.label("No sets yet: switch to Design to make one.");
            }
            for id in &self.outside {
                if let Ok(set) = setup.set(*id) {
                    let text = format!("{} is outside its markers", set.controller_name);
                    ui.label(RichText::new(text).color(Color32::from_rgb(240, 150, 60)))
                        .on_hover_text("Its set extrapolates here: the pose follows the markers' trend, not a marker.");
                }
            }
            if self.mode == Mode::Design {
                ui.separator();
                self.sync_controls(ui);
            }
        });
    }

    /// Which controllers sit outside the region their markers cover in the evaluated state.
    fn update_outside(&mut self) {
        let setup = &self.session.project().setup;
        let evaluator = self.session.evaluator();
        let controllers = &self.session.buffers().controllers;
        self.outside = evaluator
            .set_ids()
            .iter()
            .enumerate()
            .filter(|(slot, id)| {
                setup.marker_region(**id).is_some_and(|r| !r.contains(controllers[*slot]))
            })
            .map(|(_, id)| *id)
            .collect();
    }

    fn bottom_panel(&mut self, ui: &mut egui::Ui) {
        egui::Panel::bottom("bottom").resizable(true).default_size(190.0).show(ui, |ui| match self
            .bottom
        {
            BottomPanel::Layers => {
                egui::ScrollArea::vertical().show(ui, |ui| self.layers(ui));
            }
            BottomPanel::Curves => self.curves(ui),
        });
    }

    fn layers(&mut self, ui: &mut egui::Ui) {
        let Some(selected) = self.selected else {
            ui.label("Select a controller to see its layers.");
            return;
        };
        let name = self
            .session
            .project()
            .setup
            .set(selected)
            .map_or(String::new(), |s| s.controller_name.clone());
        ui.heading(format!("Layers of {name}"));
        let layers: Vec<_> = self
            .session
            .project()
            .performance
            .layers_of(selected)
            .map(|(id, l)| (id, l.clone()))
            .collect();
        if layers.is_empty() {
            ui.label("No layers: arm Record and drag the controller.");
        }
        // One row per layer, bottom of the stack first.
        for (id, layer) in layers {
            ui.horizontal(|ui| {
                let kind = match &layer.source {
                    LayerSource::Path(p) => format!("take, {} frames", p.positions.len()),
                    LayerSource::Keys(k) => format!("{} keys", k.keys.len()),
                };
                ui.label(RichText::new(&layer.name).strong());
                ui.label(
                    RichText::new(format!("{:?}, {kind}", layer.mode))
                        .color(Color32::from_gray(150)),
                );
                let mut muted = layer.muted;
                if ui.checkbox(&mut muted, format!("Mute {}", layer.name)).changed() {
                    self.execute(Command::LayerMute { layer: id, muted });
                }
                let mut solo = layer.solo;
                if ui.checkbox(&mut solo, format!("Solo {}", layer.name)).changed() {
                    self.execute(Command::LayerSolo { layer: id, solo });
                }
                let mut weight = layer.weight;
                let slider = ui.add(egui::Slider::new(&mut weight, 0.0..=2.0).text("weight"));
                if slider.drag_stopped() || (slider.changed() && !slider.dragged()) {
                    self.execute(Command::LayerWeight { layer: id, weight });
                }
                if ui.button(format!("Delete {}", layer.name)).clicked() {
                    self.execute(Command::LayerRemove(id));
                }
                if ui
                    .button(format!("Re-record {}", layer.name))
                    .on_hover_text("Arm Record from the layer's start; the new take replaces it")
                    .clicked()
                {
                    self.rerecord = Some(id);
                    self.armed = true;
                    self.set_mode(Mode::Perform);
                    self.frame = layer.span().start.max(0.0);
                    self.status = format!("Re-recording {}: drag the controller", layer.name);
                }
                if matches!(layer.source, LayerSource::Path(_))
                    && ui
                        .button(format!("Keys {}", layer.name))
                        .on_hover_text("Turn the take into editable controller keys")
                        .clicked()
                {
                    let tolerance = 0.01 * self.session.character().rest_extent();
                    self.execute(Command::LayerToKeys { layer: id, tolerance });
                }
            });
        }
    }

    fn viewport(&mut self, ui: &mut egui::Ui, now: f64) {
        egui::CentralPanel::default().show(ui, |ui| {
            let (rect, response) =
                ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
            if self.reframe && !self.camera_touched {
                // The first frame, or the mode's panels just opened or closed.
                if let Some(body) = &mut self.body {
                    body.pose(&self.session.buffers().model_from_joint);
                }
                self.frame_all(f64::from(rect.aspect_ratio()));
            }
            self.reframe = false;
            self.viewport = rect;
            let camera = self.camera.camera(rect_size(rect));
            if response.dragged_by(egui::PointerButton::Secondary)
                || response.dragged_by(egui::PointerButton::Middle)
                || (response.hovered() && ui.input(|i| i.smooth_scroll_delta.y != 0.0))
            {
                self.camera_touched = true;
            }
            if response.dragged_by(egui::PointerButton::Secondary) {
                if ui.input(|i| i.modifiers.shift) {
                    self.camera.pan(response.drag_delta(), rect.height());
                } else {
                    self.camera.orbit(response.drag_delta());
                }
            }
            if response.dragged_by(egui::PointerButton::Middle) {
                self.camera.pan(response.drag_delta(), rect.height());
            }
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if response.hovered() && scroll != 0.0 {
                self.camera.zoom(scroll);
            }
            if response.hovered() && ui.input(|i| i.key_pressed(egui::Key::F)) {
                self.frame_selection();
            }
            // A performance starts at the press and samples every frame while the button is
            // held, moving or not (egui's drag detection would start late, after a threshold).
            let (pressed, down, released, pointer) = ui.input(|i| {
                (
                    i.pointer.primary_pressed(),
                    i.pointer.primary_down(),
                    i.pointer.primary_released(),
                    i.pointer.interact_pos(),
                )
            });
            if let Some(at) = pointer
                && pressed
                && self.grab.is_none()
                && rect.contains(at)
            {
                self.begin_grab(&camera, rect, at, now);
            }
            if let (Some(grab), Some(at), true) = (self.grab, pointer, down) {
                let px = DVec2::new(f64::from(at.x - rect.min.x), f64::from(at.y - rect.min.y));
                self.drag_to(grab, &camera, px, now);
            }
            if released || (self.grab.is_some() && !down) {
                self.end_grab(now);
            }
            self.evaluate();
            self.update_outside();
            self.update_ghosts();
            let centre = self
                .session
                .buffers()
                .model_from_joint
                .first()
                .map_or(DVec3::ZERO, |m| m.translation);
            let painter = ui.painter_at(rect);
            view::paint_ground(&painter, rect, &camera, centre);

            self.paint_body(&painter, rect, &camera, ui.ctx().pixels_per_point());
            for (k, ghost) in self.ghost_poses.iter().enumerate() {
                let alpha = (160 / (k + 2)) as u8;
                let colour = Color32::from_rgba_unmultiplied(150, 190, 255, alpha);
                let skeleton = self.session.evaluator().skeleton();
                view::paint_bones(
                    &painter,
                    rect,
                    &camera,
                    skeleton,
                    &ghost.model_from_joint,
                    colour,
                );
            }
            view::paint_overlay(
                &painter,
                rect,
                &camera,
                &self.session.project().setup,
                (self.session.evaluator(), self.session.buffers()),
                view::Highlight {
                    selected: self.selected,
                    outside: &self.outside,
                    skeleton: self.show_skeleton || !self.renders_body(),
                },
            );
            if self.mode == Mode::Design {
                self.paint_design(&painter, rect, &camera);
            }
        });
    }

    /// Evaluates what the viewport shows: the performance at the playhead, with the live
    /// drag in Perform mode, or with design mode's held controllers and values.
    fn evaluate(&mut self) {
        let frame = self.frame;
        let live = match self.grab {
            Some(Grab::Controller { set, local: Some(local), recording: false, .. }) => {
                Some((set, local))
            }
            _ => None,
        };
        match self.mode {
            Mode::Perform => {
                let overrides: Vec<(SetId, DVec3)> = live.into_iter().collect();
                self.session.evaluate_with(frame, &overrides);
            }
            Mode::Design => {
                let mut controllers = self.posing.controllers.clone();
                if let Some((set, local)) = live {
                    controllers.insert(set, local);
                }
                let controllers: Vec<(SetId, DVec3)> = controllers.into_iter().collect();
                let values: Vec<(ManipulatorId, ManipulatorValue)> =
                    self.posing.values.iter().map(|(k, v)| (*k, *v)).collect();
                self.session.evaluate_posed(frame, &controllers, &values);
            }
        }
    }

    fn paint_body(
        &mut self,
        painter: &egui::Painter,
        rect: egui::Rect,
        camera: &esk_core::Camera,
        pixels_per_point: f32,
    ) {
        let (Some(body), true) = (&mut self.body, self.gpu) else { return };
        body.pose(&self.session.buffers().model_from_joint);
        body.write_vertices(Arc::make_mut(&mut self.vertices));
        let size_px = [
            (rect.width() * pixels_per_point).round().max(1.0) as u32,
            (rect.height() * pixels_per_point).round().max(1.0) as u32,
        ];
        painter.add(egui_wgpu::Callback::new_paint_callback(
            rect,
            crate::gpu::SceneCallback {
                vertices: Arc::clone(&self.vertices),
                indices: Arc::clone(&self.indices),
                clip_from_world: crate::gpu::clip_from_world(camera),
                size_px,
            },
        ));
    }

    /// What a press grabs: in design mode a handle first, then a controller (drawn over the
    /// marker it sits on), then a marker; in perform mode a controller.
    fn begin_grab(
        &mut self,
        camera: &esk_core::Camera,
        rect: egui::Rect,
        at: egui::Pos2,
        now: f64,
    ) {
        let design = self.mode == Mode::Design;
        if design && let Some(grab) = self.pick_handle(camera, rect, at) {
            self.grab = Some(grab);
            return;
        }
        let worlds = view::controller_worlds(self.session.evaluator(), self.session.buffers());
        let picked = view::pick(camera, rect, &worlds, &self.session.project().setup, at, 14.0);
        let Some((set, grab_world)) = picked else {
            if design {
                self.grab = self.pick_marker(camera, rect, at);
            }
            return;
        };
        // Posing a synchronizing set moves its children: the selection stays on the parent.
        let posing_parent = design && self.session.project().setup.parent(set) == self.selected;
        if !posing_parent {
            self.selected = Some(set);
        }
        let recording = !design && self.armed && self.start_take(set, now);
        self.grab = Some(Grab::Controller { set, grab_world, local: None, recording });
    }

    fn start_take(&mut self, set: SetId, now: f64) -> bool {
        let layers = self.session.project().performance.layers().count();
        let name = self
            .session
            .project()
            .setup
            .set(set)
            .map_or("take".into(), |s| format!("{} take {}", s.controller_name, layers + 1));
        let settings = TakeSettings {
            controller: set,
            speed: self.speed,
            start_frame: self.frame.floor(),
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
            return false;
        }
        if let Err(e) = self.session.arm(settings.clone()).and_then(|()| self.session.start(now)) {
            self.status = format!("Cannot record: {e}");
            return false;
        }
        if let Some(journal) = &mut self.journal
            && let Err(e) = journal.begin(&settings, now)
        {
            self.status = format!("Journal: {e}");
        }
        self.playing = false;
        self.status = format!("Recording at {:.2}x speed", self.speed);
        true
    }

    /// Opens the take journal if it is not open yet: beside the project file, or for a
    /// document without one beside a fresh recovery copy. Only an embedding without a recovery
    /// folder records unjournaled (its takes live in the document until it is saved).
    fn open_journal(&mut self) -> Result<(), String> {
        if self.journal.is_some() {
            return Ok(());
        }
        let path = match &self.path {
            Some(path) => path.clone(),
            None if self.autosave.protects() => self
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
        self.journal = Some(journal);
        Ok(())
    }

    fn drag_to(&mut self, grab: Grab, camera: &esk_core::Camera, px: DVec2, now: f64) {
        match grab {
            Grab::Controller { set, grab_world, recording, .. } => {
                let world = camera.unproject_on_view_plane(px, grab_world);
                if recording {
                    if let Err(e) = self.session.pointer(now, world) {
                        self.status = format!("Recording: {e}");
                    }
                    if let (Some(journal), Some(take)) =
                        (&mut self.journal, self.session.recorder().take())
                        && let Err(e) = journal.record(take, now, false)
                    {
                        self.status = format!("Journal not written, save soon: {e}");
                    }
                } else if let Some(local) = self.world_to_set_frame(set, world) {
                    self.grab =
                        Some(Grab::Controller { set, grab_world, local: Some(local), recording });
                }
            }
            Grab::Manipulator { id, grab_world, base } => {
                let world = camera.unproject_on_view_plane(px, grab_world);
                if let Some(value) = self.dragged_value(id, base, grab_world, world) {
                    self.posing.values.insert(id, value);
                }
            }
            Grab::Marker { set, index, grab_world, .. } => {
                let world = camera.unproject_on_view_plane(px, grab_world);
                let local = self.world_to_set_frame(set, world);
                self.grab = Some(Grab::Marker { set, index, grab_world, local });
            }
        }
    }

    /// A world point in `set`'s frame, from the state last drawn.
    pub(crate) fn world_to_set_frame(&self, set: SetId, world: DVec3) -> Option<DVec3> {
        let evaluator = self.session.evaluator();
        let slot = evaluator.slot(set)?;
        let frame = evaluator.world_from_frame(slot, &self.session.buffers().model_from_joint);
        Some(frame.inverse().transform_point3(world))
    }

    fn end_grab(&mut self, now: f64) {
        let Some(grab) = self.grab.take() else { return };
        match grab {
            Grab::Controller { recording: true, .. } => self.stop_take(now),
            Grab::Controller { set, local: Some(local), .. } if self.mode == Mode::Design => {
                // Design mode keeps a dropped controller where it is, to register a marker.
                self.posing.controllers.insert(set, local);
            }
            Grab::Controller { .. } | Grab::Manipulator { .. } => {}
            Grab::Marker { set, index, local: Some(position), .. } => {
                self.execute(Command::MarkerMove { set, index, position });
            }
            Grab::Marker { .. } => {}
        }
    }

    fn stop_take(&mut self, now: f64) {
        if let (Some(journal), Some(take)) = (&mut self.journal, self.session.recorder().take())
            && let Err(e) = journal.record(take, now, true)
        {
            self.status = format!("Journal not written, save soon: {e}");
        }
        match self.session.stop(now) {
            Ok((take, layers)) => {
                self.armed = false;
                self.status = format!(
                    "Recorded {} samples into {} layer(s)",
                    take.samples.len(),
                    layers.len()
                );
                if let Some(old) = self.rerecord.take()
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

fn rect_size(rect: egui::Rect) -> DVec2 {
    DVec2::new(f64::from(rect.width().max(1.0)), f64::from(rect.height().max(1.0)))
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
        if let Some(now) = self.last_time
            && self.session.recorder().take().is_some()
        {
            self.stop_take(now);
        }
        if self.unsaved()
            && self.autosave.protects()
            && let Err(e) = self.autosave.write(self.session.project())
        {
            eprintln!(
                "esk studio: the autosave on closing failed, edits since the last one are lost: {e}"
            );
        }
    }
}
