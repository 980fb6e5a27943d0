//! The studio's state and its immediate-mode UI. Every edit goes through the session's
//! history; the viewport drags controllers live or, armed, records a layer through the same
//! recorder and journal as `esk record`.

use std::path::PathBuf;

use egui::{Color32, RichText, Sense};
use esk_core::performance::Smoothing;
use esk_core::recorder::{RecorderState, TakeSettings};
use esk_core::{Command, LayerSource, Session, SetId, SetKind};
use esk_io::project::{self, Journal};
use glam::{DVec2, DVec3};

use crate::view::{self, OrbitCamera};

/// A drag in progress on a controller.
#[derive(Debug, Clone, Copy)]
struct Drag {
    set: SetId,
    /// Where the controller was when grabbed; the drag stays on its view plane.
    grab_world: DVec3,
    /// The live position in the set's frame (shown while not recording).
    local: Option<DVec3>,
    recording: bool,
}

/// The studio: one project being animated.
#[derive(Debug)]
pub struct Studio {
    session: Session,
    path: Option<PathBuf>,
    saved_revision: u64,
    /// Playhead, scene frames.
    frame: f64,
    playing: bool,
    /// Playback and recording speed, 0.25–1×.
    speed: f64,
    camera: OrbitCamera,
    selected: Option<SetId>,
    armed: bool,
    drag: Option<Drag>,
    status: String,
    journal: Option<Journal>,
    last_time: Option<f64>,
    /// The viewport's rectangle in the last frame (points), for tests and picking.
    viewport: egui::Rect,
    /// Controllers (driven ones too) outside the region their markers cover, last frame.
    outside: Vec<SetId>,
}

impl Studio {
    /// A studio on `session`, saved to `path` if given.
    pub fn new(session: Session, path: Option<PathBuf>) -> Self {
        let character = session.character();
        let extent = character.rest_extent();
        let centre = character.rest_model.iter().map(|m| m.translation).sum::<DVec3>()
            / character.rest_model.len().max(1) as f64;
        let selected = session
            .project()
            .setup
            .sets()
            .find(|(id, _)| session.project().setup.is_top(*id))
            .map(|(id, _)| id);
        Self {
            saved_revision: session.revision(),
            session,
            path,
            frame: 0.0,
            playing: false,
            speed: 1.0,
            camera: OrbitCamera::framing(centre, extent),
            selected,
            armed: false,
            drag: None,
            status: String::from("Drag a controller to pose; arm Record to perform a layer."),
            journal: None,
            last_time: None,
            viewport: egui::Rect::NOTHING,
            outside: Vec::new(),
        }
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    pub fn frame(&self) -> f64 {
        self.frame
    }

    /// Controllers outside the region their markers cover, as of the last frame drawn.
    pub fn outside(&self) -> &[SetId] {
        &self.outside
    }

    pub fn set_speed(&mut self, speed: f64) {
        self.speed = speed.clamp(0.25, 1.0);
    }

    pub fn select(&mut self, set: SetId) {
        self.selected = Some(set);
    }

    /// Where `set`'s controller appears on screen now (points), for scripted drags.
    pub fn controller_screen(&mut self, set: SetId) -> Option<egui::Pos2> {
        let world = self.session.controller_world_at(set, self.frame).ok()?;
        let camera = self.camera.camera(rect_size(self.viewport));
        view::to_screen(&camera, self.viewport, world)
    }

    /// Whether there are edits since the last save.
    pub fn unsaved(&self) -> bool {
        self.session.revision() != self.saved_revision
    }

    fn frames(&self) -> f64 {
        f64::from(self.session.project().performance.timeline.frames.max(1))
    }

    fn fps(&self) -> f64 {
        f64::from(self.session.project().performance.timeline.fps)
    }

    /// Advances the clock: the recorder's scene time while recording, else playback.
    fn tick(&mut self, now: f64) {
        let dt = self.last_time.map_or(0.0, |t| (now - t).max(0.0));
        self.last_time = Some(now);
        if let Some((frame, _)) = self.session.recorder().scene_time(now) {
            self.frame = frame.min(self.frames() - 1.0);
        } else if self.playing {
            self.frame = (self.frame + dt * self.fps() * self.speed).rem_euclid(self.frames());
        }
    }

    fn execute(&mut self, command: Command) {
        let label = command.label();
        match self.session.execute(command) {
            Ok(()) => self.status = label,
            Err(e) => self.status = format!("{label}: {e}"),
        }
    }

    fn save(&mut self) {
        let Some(path) = self.path.clone() else {
            self.status = "No file: start the studio with a project path to save.".into();
            return;
        };
        match project::save(&path, self.session.project()) {
            Ok(_) => {
                self.saved_revision = self.session.revision();
                self.journal = None;
                self.status = format!("Saved {}", path.display());
            }
            Err(e) => self.status = format!("Not saved: {e}"),
        }
    }

    /// The whole UI, one frame.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let now = ui.input(|i| i.time);
        self.tick(now);
        self.top_bar(ui);
        self.timeline(ui);
        self.outliner(ui);
        self.viewport(ui, now);
        if self.playing || self.drag.is_some() {
            ui.ctx().request_repaint();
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
                if ui.button("Save").clicked() {
                    self.save();
                }
                let name = self
                    .path
                    .as_ref()
                    .map_or("unsaved demo".to_owned(), |p| p.display().to_string());
                ui.label(format!("{name}{}", if self.unsaved() { " (unsaved)" } else { "" }));
                ui.separator();
                ui.label(RichText::new(&self.status).color(Color32::from_gray(170)));
            });
        });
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
                let top = self.selected.is_some_and(|s| self.session.project().setup.is_top(s));
                let label = if self.armed { "Armed: drag the controller" } else { "Record" };
                if ui
                    .add_enabled(
                        self.selected.is_some() && !recording,
                        egui::Button::selectable(self.armed, label),
                    )
                    .clicked()
                {
                    self.armed = !self.armed;
                    if self.armed && !top {
                        self.status =
                            "Armed on a driven controller: the take is an offset layer.".into();
                    }
                }
                ui.label(format!("{:.1} / {} at {} fps", self.frame, self.frames(), self.fps()));
            });
        });
    }

    fn outliner(&mut self, ui: &mut egui::Ui) {
        egui::Panel::left("outliner").resizable(true).default_size(240.0).show(ui, |ui| {
            ui.heading("Controllers");
            let setup = self.session.project().setup.clone();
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
                });
                if let SetKind::Synchronizing { children } = &set.kind {
                    stack.extend(children.iter().rev().map(|c| (*c, depth + 1)));
                }
            }
            for id in &self.outside {
                if let Ok(set) = setup.set(*id) {
                    let text = format!("{} is outside its markers", set.controller_name);
                    ui.label(RichText::new(text).color(Color32::from_rgb(240, 150, 60)))
                        .on_hover_text("Its set extrapolates here: the pose follows the markers' trend, not a marker.");
                }
            }
            ui.separator();
            self.layers(ui);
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

    fn layers(&mut self, ui: &mut egui::Ui) {
        let Some(selected) = self.selected else { return };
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
        for (id, layer) in layers {
            ui.group(|ui| {
                let kind = match &layer.source {
                    LayerSource::Path(p) => format!("take, {} frames", p.positions.len()),
                    LayerSource::Keys(k) => format!("{} keys", k.keys.len()),
                };
                ui.label(format!("{} - {:?} - {kind}", layer.name, layer.mode));
                ui.horizontal(|ui| {
                    let mut muted = layer.muted;
                    if ui.checkbox(&mut muted, format!("Mute {}", layer.name)).changed() {
                        self.execute(Command::LayerMute { layer: id, muted });
                    }
                    let mut solo = layer.solo;
                    if ui.checkbox(&mut solo, format!("Solo {}", layer.name)).changed() {
                        self.execute(Command::LayerSolo { layer: id, solo });
                    }
                });
                let mut weight = layer.weight;
                let slider = ui.add(egui::Slider::new(&mut weight, 0.0..=2.0).text("weight"));
                if slider.drag_stopped() || (slider.changed() && !slider.dragged()) {
                    self.execute(Command::LayerWeight { layer: id, weight });
                }
                if ui.button(format!("Delete {}", layer.name)).clicked() {
                    self.execute(Command::LayerRemove(id));
                }
            });
        }
    }

    fn viewport(&mut self, ui: &mut egui::Ui, now: f64) {
        egui::CentralPanel::default().show(ui, |ui| {
            let (rect, response) =
                ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
            self.viewport = rect;
            let camera = self.camera.camera(rect_size(rect));
            if response.dragged_by(egui::PointerButton::Secondary) {
                self.camera.orbit(response.drag_delta());
            }
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if response.hovered() && scroll != 0.0 {
                self.camera.zoom(scroll);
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
                && self.drag.is_none()
                && rect.contains(at)
            {
                self.begin_drag(&camera, rect, at, now);
            }
            if let (Some(drag), Some(at), true) = (self.drag, pointer, down) {
                let px = DVec2::new(f64::from(at.x - rect.min.x), f64::from(at.y - rect.min.y));
                let world = camera.unproject_on_view_plane(px, drag.grab_world);
                self.drag_to(drag, world, now);
            }
            if released || (self.drag.is_some() && !down) {
                self.end_drag(now);
            }
            let overrides: Vec<(SetId, DVec3)> =
                self.drag.and_then(|d| d.local.map(|l| (d.set, l))).into_iter().collect();
            let frame = self.frame;
            self.session.evaluate_with(frame, &overrides);
            self.update_outside();
            view::paint(
                ui.painter(),
                rect,
                &camera,
                &self.session.project().setup,
                (self.session.evaluator(), self.session.buffers()),
                view::Highlight { selected: self.selected, outside: &self.outside },
            );
        });
    }

    fn begin_drag(
        &mut self,
        camera: &esk_core::Camera,
        rect: egui::Rect,
        at: egui::Pos2,
        now: f64,
    ) {
        let frame = self.frame;
        let buffers = self.session.evaluate_at(frame).clone();
        let worlds = view::controller_worlds(self.session.evaluator(), &buffers);
        let Some((set, grab_world)) =
            view::pick(camera, rect, &worlds, &self.session.project().setup, at, 14.0)
        else {
            return;
        };
        self.selected = Some(set);
        let recording = self.armed && self.start_take(set, now);
        self.drag = Some(Drag { set, grab_world, local: None, recording });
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
        if let Err(e) = self.session.arm(settings.clone()).and_then(|()| self.session.start(now)) {
            self.status = format!("Cannot record: {e}");
            return false;
        }
        if let Some(path) = &self.path
            && self.journal.is_none()
        {
            let base = std::fs::read(path).map(|b| project::sha256_hex(&b)).unwrap_or_default();
            self.journal = Journal::open(path, &base).ok();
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

    fn drag_to(&mut self, mut drag: Drag, world: DVec3, now: f64) {
        if drag.recording {
            if let Err(e) = self.session.pointer(now, world) {
                self.status = format!("Recording: {e}");
            }
            if let (Some(journal), Some(take)) = (&mut self.journal, self.session.recorder().take())
                && let Err(e) = journal.record(take, now, false)
            {
                self.status = format!("Journal not written, save soon: {e}");
            }
        } else if let Ok(frame) = self.session.world_from_frame_at(drag.set, self.frame) {
            drag.local = Some(frame.inverse().transform_point3(world));
        }
        self.drag = Some(drag);
    }

    fn end_drag(&mut self, now: f64) {
        let Some(drag) = self.drag.take() else { return };
        if !drag.recording {
            return;
        }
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
}
