//! The 3D view: an orbit camera and what the painter draws — skeleton, controllers coloured by
//! set, the selected set's markers — with picking of controllers by screen distance.

use egui::{Color32, Pos2, Rect, Stroke};
use esk_core::{Camera, EvalBuffers, Evaluator, SetId, Setup};
use glam::{DAffine3, DVec2, DVec3};

/// Orbit camera around a target: yaw and pitch in radians, distance in scene units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    pub target: DVec3,
    pub yaw: f64,
    pub pitch: f64,
    pub distance: f64,
    pub fov_y_deg: f64,
}

impl OrbitCamera {
    /// A three-quarter view framing a character of `size` around `centre`.
    pub fn framing(centre: DVec3, size: f64) -> Self {
        Self {
            target: centre,
            yaw: 0.7,
            pitch: 0.35,
            distance: 1.6 * size.max(1e-3),
            fov_y_deg: 40.0,
        }
    }

    /// The pinhole camera for a viewport of `size` pixels.
    pub fn camera(&self, size: DVec2) -> Camera {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let eye = self.target + self.distance * DVec3::new(sy * cp, sp, cy * cp);
        Camera {
            eye,
            target: self.target,
            up: DVec3::Y,
            fov_y_deg: self.fov_y_deg,
            viewport_px: size,
        }
    }

    pub fn orbit(&mut self, delta_px: egui::Vec2) {
        self.yaw -= f64::from(delta_px.x) * 0.01;
        self.pitch = (self.pitch + f64::from(delta_px.y) * 0.01).clamp(-1.45, 1.45);
    }

    pub fn zoom(&mut self, scroll: f32) {
        self.distance = (self.distance * (-f64::from(scroll) * 0.002).exp()).clamp(0.05, 1e4);
    }
}

/// The colour of set `index` (controllers and markers share it).
pub fn set_colour(index: usize) -> Color32 {
    const COLOURS: [Color32; 8] = [
        Color32::from_rgb(230, 120, 40),
        Color32::from_rgb(60, 150, 230),
        Color32::from_rgb(90, 190, 90),
        Color32::from_rgb(210, 80, 160),
        Color32::from_rgb(220, 200, 60),
        Color32::from_rgb(80, 200, 200),
        Color32::from_rgb(170, 120, 230),
        Color32::from_rgb(200, 90, 80),
    ];
    COLOURS[index % COLOURS.len()]
}

/// Screen position of a world point in a viewport `rect`, or `None` behind the camera.
pub fn to_screen(camera: &Camera, rect: Rect, world: DVec3) -> Option<Pos2> {
    camera.project(world).map(|p| rect.min + egui::vec2(p.x as f32, p.y as f32))
}

/// World positions of every set's controller in an evaluated state.
pub fn controller_worlds(evaluator: &Evaluator, buffers: &EvalBuffers) -> Vec<(SetId, DVec3)> {
    evaluator
        .set_ids()
        .iter()
        .enumerate()
        .map(|(slot, id)| {
            let frame = evaluator.world_from_frame(slot, &buffers.model_from_joint);
            (*id, frame.transform_point3(buffers.controllers[slot]))
        })
        .collect()
}

/// What the view marks besides the character: the selected set (with its markers) and the
/// controllers outside their markers' region (a warning ring).
#[derive(Debug, Clone, Copy)]
pub struct Highlight<'a> {
    pub selected: Option<SetId>,
    pub outside: &'a [SetId],
}

/// Draws the character and the controllers.
pub fn paint(
    painter: &egui::Painter,
    rect: Rect,
    camera: &Camera,
    setup: &Setup,
    (evaluator, buffers): (&Evaluator, &EvalBuffers),
    highlight: Highlight<'_>,
) {
    let Highlight { selected, outside } = highlight;
    painter.rect_filled(rect, 0.0, Color32::from_rgb(38, 40, 44));
    let skeleton = evaluator.skeleton();
    let model = &buffers.model_from_joint;
    // A ground grid at y = 0, one unit apart around the character.
    let centre = model.first().map_or(DVec3::ZERO, |m| m.translation);
    let size = (camera.eye - camera.target).length() * 0.6;
    let step = 10f64.powf((size / 5.0).log10().round());
    let grid = Stroke::new(1.0, Color32::from_gray(62));
    for k in -10..=10 {
        let o = k as f64 * step;
        let (x0, z0) = ((centre.x / step).round() * step, (centre.z / step).round() * step);
        for (a, b) in [
            (DVec3::new(x0 + o, 0.0, z0 - 10.0 * step), DVec3::new(x0 + o, 0.0, z0 + 10.0 * step)),
            (DVec3::new(x0 - 10.0 * step, 0.0, z0 + o), DVec3::new(x0 + 10.0 * step, 0.0, z0 + o)),
        ] {
            if let (Some(a), Some(b)) = (to_screen(camera, rect, a), to_screen(camera, rect, b)) {
                painter.line_segment([a, b], grid);
            }
        }
    }
    let bone = Stroke::new(2.5, Color32::from_rgb(225, 225, 215));
    for joint in skeleton.joints() {
        let Some(parent) = skeleton.parent(joint) else { continue };
        let (a, b) = (model[parent.index()].translation, model[joint.index()].translation);
        if let (Some(a), Some(b)) = (to_screen(camera, rect, a), to_screen(camera, rect, b)) {
            painter.line_segment([a, b], bone);
            painter.circle_filled(b, 2.5, Color32::from_rgb(200, 200, 190));
        }
    }
    for (index, (id, world)) in controller_worlds(evaluator, buffers).into_iter().enumerate() {
        let Some(p) = to_screen(camera, rect, world) else { continue };
        let colour = set_colour(index);
        let radius = if setup.is_top(id) { 7.0 } else { 4.5 };
        painter.circle_filled(p, radius, colour);
        if outside.contains(&id) {
            painter.circle_stroke(
                p,
                radius + 6.0,
                Stroke::new(1.5, Color32::from_rgb(240, 150, 60)),
            );
        }
        if Some(id) == selected {
            painter.circle_stroke(p, radius + 3.0, Stroke::new(2.0, Color32::WHITE));
            let frame: DAffine3 = evaluator
                .slot(id)
                .map_or(DAffine3::IDENTITY, |s| evaluator.world_from_frame(s, model));
            if let Ok(set) = setup.set(id) {
                for marker in &set.markers {
                    if let Some(m) =
                        to_screen(camera, rect, frame.transform_point3(marker.position))
                    {
                        painter.rect_stroke(
                            Rect::from_center_size(m, egui::vec2(7.0, 7.0)),
                            0.0,
                            Stroke::new(1.5, colour),
                            egui::StrokeKind::Middle,
                        );
                    }
                }
            }
        }
    }
}

/// The controller nearest to `pointer` within `radius` pixels (top controllers first).
pub fn pick(
    camera: &Camera,
    rect: Rect,
    worlds: &[(SetId, DVec3)],
    setup: &Setup,
    pointer: Pos2,
    radius: f32,
) -> Option<(SetId, DVec3)> {
    worlds
        .iter()
        .filter_map(|(id, world)| {
            let p = to_screen(camera, rect, *world)?;
            let d = p.distance(pointer) - if setup.is_top(*id) { 2.0 } else { 0.0 };
            (d <= radius).then_some((d, *id, *world))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, id, world)| (id, world))
}
