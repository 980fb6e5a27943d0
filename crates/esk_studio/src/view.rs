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
    /// The three-quarter view the studio opens with: (yaw, pitch) in radians.
    pub const THREE_QUARTER: (f64, f64) = (1.1, 0.5);

    /// A three-quarter view framing a character of `size` around `centre`.
    pub fn framing(centre: DVec3, size: f64) -> Self {
        Self {
            target: centre,
            yaw: Self::THREE_QUARTER.0,
            pitch: Self::THREE_QUARTER.1,
            distance: 0.8 * size.max(1e-3),
            fov_y_deg: 40.0,
        }
    }

    /// A view from `(yaw, pitch)` as close as it can be with every finite point of `points`
    /// in the middle 94 % of a viewport `aspect` times as wide as it is tall.
    pub fn framing_points(points: &[DVec3], aspect: f64, (yaw, pitch): (f64, f64)) -> Self {
        let finite: Vec<DVec3> = points.iter().copied().filter(|p| p.is_finite()).collect();
        let (lo, hi) = finite
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        if finite.is_empty() {
            return Self::framing(DVec3::ZERO, 1.0);
        }
        let mut camera = Self { yaw, pitch, ..Self::framing(0.5 * (lo + hi), (hi - lo).length()) };
        let view = camera.camera(DVec2::ONE);
        let forward = view.forward();
        let right = forward.cross(DVec3::Y).normalize();
        let up = right.cross(forward);
        let tan_y = 0.94 * (0.5 * camera.fov_y_deg.to_radians()).tan();
        let tan_x = aspect.max(0.1) * tan_y;
        // A point at depth d − z (z toward the camera) is inside when |x|, |y| fit the cone;
        // a few rounds of "fit, then centre the projected extent" make the framing tight.
        for _ in 0..4 {
            let relative = |p: &DVec3| {
                let v = *p - camera.target;
                (v.dot(right), v.dot(up), -v.dot(forward))
            };
            let needed = finite
                .iter()
                .map(|p| {
                    let (x, y, z) = relative(p);
                    z + (x.abs() / tan_x).max(y.abs() / tan_y)
                })
                .fold(0.0, f64::max);
            camera.distance = needed.max(1e-3);
            let (mut x_range, mut y_range) = ((f64::MAX, f64::MIN), (f64::MAX, f64::MIN));
            for p in &finite {
                let (x, y, z) = relative(p);
                let depth = (camera.distance - z).max(1e-9);
                let (sx, sy) = (x / depth, y / depth);
                x_range = (x_range.0.min(sx), x_range.1.max(sx));
                y_range = (y_range.0.min(sy), y_range.1.max(sy));
            }
            let shift = right * 0.5 * (x_range.0 + x_range.1) + up * 0.5 * (y_range.0 + y_range.1);
            camera.target += shift * camera.distance;
        }
        camera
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

    /// Moves the target across the view by a pointer delta in a viewport `height_px` tall.
    pub fn pan(&mut self, delta_px: egui::Vec2, height_px: f32) {
        let camera = self.camera(DVec2::new(1.0, f64::from(height_px.max(1.0))));
        let forward = camera.forward();
        let right = forward.cross(DVec3::Y).normalize_or_zero();
        let up = right.cross(forward);
        let per_px = 2.0 * self.distance * (0.5 * self.fov_y_deg.to_radians()).tan()
            / f64::from(height_px.max(1.0));
        self.target += (-right * f64::from(delta_px.x) + up * f64::from(delta_px.y)) * per_px;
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

/// World positions of the controllers of bank index `bank` (the one evaluated) in an
/// evaluated state; the other banks' controllers are not in play.
pub fn controller_worlds(
    evaluator: &Evaluator,
    buffers: &EvalBuffers,
    bank: usize,
) -> Vec<(SetId, DVec3)> {
    evaluator
        .set_ids()
        .iter()
        .enumerate()
        .filter(|(slot, _)| evaluator.bank_of(*slot) == bank)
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
    /// Draw the bones over the body.
    pub skeleton: bool,
    /// The bank index evaluated: only its controllers are drawn.
    pub bank: usize,
}

/// Draws the background and a ground grid at y = 0 around `centre`, beneath the body.
pub fn paint_ground(painter: &egui::Painter, rect: Rect, camera: &Camera, centre: DVec3) {
    painter.rect_filled(rect, 0.0, BACKGROUND);
    let size = (camera.eye - camera.target).length() * 0.6;
    let step = 10f64.powf((size / 5.0).log10().round());
    let grid = Stroke::new(1.0, GRID);
    let (x0, z0) = ((centre.x / step).round() * step, (centre.z / step).round() * step);
    for k in -10..=10 {
        let o = k as f64 * step;
        for (a, b) in [
            (DVec3::new(x0 + o, 0.0, z0 - 10.0 * step), DVec3::new(x0 + o, 0.0, z0 + 10.0 * step)),
            (DVec3::new(x0 - 10.0 * step, 0.0, z0 + o), DVec3::new(x0 + 10.0 * step, 0.0, z0 + o)),
        ] {
            if let (Some(a), Some(b)) = (to_screen(camera, rect, a), to_screen(camera, rect, b)) {
                painter.line_segment([a, b], grid);
            }
        }
    }
}

/// Draws a skeleton's bones in one colour (the onion skin's ghosts).
pub fn paint_bones(
    painter: &egui::Painter,
    rect: Rect,
    camera: &Camera,
    skeleton: &esk_rig::Skeleton,
    model: &[DAffine3],
    colour: Color32,
) {
    let stroke = Stroke::new(2.0, colour);
    for joint in skeleton.joints() {
        let Some(parent) = skeleton.parent(joint) else { continue };
        let (a, b) = (model[parent.index()].translation, model[joint.index()].translation);
        if let (Some(a), Some(b)) = (to_screen(camera, rect, a), to_screen(camera, rect, b)) {
            painter.line_segment([a, b], stroke);
        }
    }
}

/// The viewport's background colour.
pub const BACKGROUND: Color32 = Color32::from_rgb(38, 40, 44);

/// The ground grid's line colour.
pub const GRID: Color32 = Color32::from_gray(62);

/// Draws the skeleton (when `skeleton` is set) and the controllers over the body.
pub fn paint_overlay(
    painter: &egui::Painter,
    rect: Rect,
    camera: &Camera,
    setup: &Setup,
    (evaluator, buffers): (&Evaluator, &EvalBuffers),
    highlight: Highlight<'_>,
) {
    let Highlight { selected, outside, skeleton: show_skeleton, bank } = highlight;
    let skeleton = evaluator.skeleton();
    let model = &buffers.model_from_joint;
    let bone = Stroke::new(2.0, Color32::from_rgba_unmultiplied(230, 230, 220, 200));
    for joint in skeleton.joints().filter(|_| show_skeleton) {
        let Some(parent) = skeleton.parent(joint) else { continue };
        let (a, b) = (model[parent.index()].translation, model[joint.index()].translation);
        if let (Some(a), Some(b)) = (to_screen(camera, rect, a), to_screen(camera, rect, b)) {
            painter.line_segment([a, b], bone);
            painter.circle_filled(b, 2.5, Color32::from_rgb(200, 200, 190));
        }
    }
    for (id, world) in controller_worlds(evaluator, buffers, bank) {
        let Some(p) = to_screen(camera, rect, world) else { continue };
        let colour = set_colour(evaluator.slot(id).unwrap_or(0));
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

/// How much farther on screen (pixels) a joint nearer the camera may be and still win a pick:
/// a joint drawn in front of another hides it.
pub const OCCLUSION_PX: f32 = 2.0;

/// A joint picked under the pointer, and how many joints project onto the same pixel as it
/// (more than one: a coincident rig, to be picked in the joint list).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointPick {
    pub joint: esk_rig::JointId,
    pub coincident: usize,
}

/// The joint under `pointer`: of the joints projecting within `radius` pixels, the nearest on
/// screen, unless one at most [`OCCLUSION_PX`] farther is nearer the camera. Joints behind the
/// camera are not pickable.
pub fn pick_joint(
    camera: &Camera,
    rect: Rect,
    model: &[DAffine3],
    pointer: Pos2,
    radius: f32,
) -> Option<JointPick> {
    let forward = camera.forward();
    let candidates: Vec<(usize, f32, f64, Pos2)> = model
        .iter()
        .enumerate()
        .filter_map(|(index, m)| {
            let p = to_screen(camera, rect, m.translation)?;
            let d = p.distance(pointer);
            let depth = (m.translation - camera.eye).dot(forward);
            (d <= radius && d.is_finite() && depth.is_finite()).then_some((index, d, depth, p))
        })
        .collect();
    let nearest = candidates.iter().map(|c| c.1).fold(f32::INFINITY, f32::min);
    let (index, _, _, at) = candidates
        .iter()
        .filter(|c| c.1 <= nearest + OCCLUSION_PX)
        .min_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)))?;
    let coincident = candidates.iter().filter(|c| c.3.distance(*at) < 1.0).count();
    Some(JointPick { joint: esk_rig::JointId(*index as u32), coincident })
}

/// The joints whose projections lie inside `area` (a box drawn in the viewport).
pub fn joints_in(
    camera: &Camera,
    rect: Rect,
    model: &[DAffine3],
    area: Rect,
) -> Vec<esk_rig::JointId> {
    model
        .iter()
        .enumerate()
        .filter(|(_, m)| to_screen(camera, rect, m.translation).is_some_and(|p| area.contains(p)))
        .map(|(index, _)| esk_rig::JointId(index as u32))
        .collect()
}
