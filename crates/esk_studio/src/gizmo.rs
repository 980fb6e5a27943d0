//! Handles on the active manipulator (design mode): rotation rings about three axes, a
//! view-facing ring and a free trackball inside for joints; move arrows, plane squares and a
//! free centre for IK targets, locators and roots. Geometry, hit tests and drag maths; the
//! viewport owns the drag and turns its result into a held value.

use egui::{Color32, Pos2, Rect, Stroke};
use esk_core::{Camera, ManipulatorId, ManipulatorKind, ManipulatorValue, Session, locator_frame};
use esk_rig::rotation_of;
use glam::{DAffine3, DQuat, DVec2, DVec3};

use crate::view;

/// The rings' radius on screen (points); arrows reach past it.
pub const RADIUS_PX: f64 = 70.0;
/// How near (points) the pointer must be to a ring or an arrow to grab it.
pub const GRAB_PX: f32 = 7.0;
/// Ctrl snaps a turn to multiples of this (degrees)…
pub const SNAP_DEG: f64 = 15.0;
/// …and a move to multiples of this share of the character's size.
pub const SNAP_SIZE: f64 = 0.01;

/// Which axes the handles follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Axes {
    /// A joint's own axes for its rings; a handle's space axes for its arrows.
    #[default]
    Local,
    /// The parent joint's axes (for arrows: the same as Local, the space a value lives in).
    Parent,
    World,
}

/// One grabbable part of a handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// A rotation ring about axis 0, 1 or 2.
    Ring(usize),
    /// The ring facing the camera: a turn about the view direction.
    ViewRing,
    /// Inside the rings: a free turn, as if rolling a ball.
    Trackball,
    /// A move arrow along axis 0, 1 or 2.
    Arrow(usize),
    /// A plane square: a move in the plane across axis 0, 1 or 2.
    Plane(usize),
    /// The free centre: a move on the view plane.
    Centre,
}

/// The handles of one manipulator where it is now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gizmo {
    pub manipulator: ManipulatorId,
    /// The point the handles turn about or move.
    pub pivot: DVec3,
    /// The rings' axes and the arrows' axes (world, unit).
    pub ring_axes: [DVec3; 3],
    pub move_axes: [DVec3; 3],
    pub rotates: bool,
    pub moves: bool,
    /// The rings' radius in world units at the pivot's depth (a fixed size on screen).
    pub radius: f64,
    /// The rotation the manipulator's value is relative to (world from its parent's axes) and
    /// the frame its translation lives in (world from its space).
    pub parent_rotation: DQuat,
    pub space: DAffine3,
}

/// The three columns of a rotation.
fn columns(rotation: DQuat) -> [DVec3; 3] {
    [rotation * DVec3::X, rotation * DVec3::Y, rotation * DVec3::Z]
}

/// Why a manipulator's handles cannot show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Unshown {
    #[error("the manipulator is gone")]
    Gone,
    #[error("its joint is behind the camera")]
    BehindCamera,
    #[error("its pose is not finite")]
    NotFinite,
    #[error("it drives no channel")]
    NoChannel,
}

impl Gizmo {
    /// The handles of manipulator `id` in the session's evaluated state, seen by `camera`, or
    /// why it cannot have any.
    pub fn of(
        session: &Session,
        id: ManipulatorId,
        camera: &Camera,
        axes: Axes,
    ) -> Result<Self, Unshown> {
        let manipulator = session.project().setup.manipulator(id).map_err(|_| Unshown::Gone)?;
        let model = &session.buffers().model_from_joint;
        let skeleton = session.evaluator().skeleton();
        let parent_of =
            |joint| skeleton.parent(joint).map_or(DAffine3::IDENTITY, |p| model[p.index()]);
        let (pivot, own, parent, space, rotates, moves) = match manipulator.kind {
            ManipulatorKind::Joint { joint, .. } => {
                let parent = parent_of(joint);
                let own = rotation_of(&model[joint.index()]);
                let (t, r) = (manipulator.mask.any_translation(), manipulator.mask.any_rotation());
                (model[joint.index()].translation, own, rotation_of(&parent), parent, r, t)
            }
            ManipulatorKind::Ik(ik) => {
                let space = ik.space_frame(model);
                let slot = session.evaluator().manipulator_slot(id).ok_or(Unshown::Gone)?;
                let at = space.transform_point3(session.buffers().values[slot].translation);
                let rotation = rotation_of(&space);
                (at, rotation, rotation, space, false, true)
            }
            // A curve's value is its two rolls: no handle moves them.
            ManipulatorKind::Curve(_) => return Err(Unshown::NoChannel),
            ManipulatorKind::Locator { parent, axes, .. } => {
                let space = locator_frame(parent.map(|p| &model[p.index()]), axes);
                let slot = session.evaluator().manipulator_slot(id).ok_or(Unshown::Gone)?;
                let at = space.transform_point3(session.buffers().values[slot].translation);
                let rotation = rotation_of(&space);
                (at, rotation, rotation, space, false, true)
            }
        };
        let depth = (pivot - camera.eye).dot(camera.forward());
        let finite =
            pivot.is_finite() && space.is_finite() && own.is_finite() && parent.is_finite();
        if !finite {
            return Err(Unshown::NotFinite);
        }
        if !(rotates || moves) {
            return Err(Unshown::NoChannel);
        }
        // A pivot at (or behind) the eye has no size on screen.
        if depth <= 1e-6 * (camera.eye - camera.target).length() {
            return Err(Unshown::BehindCamera);
        }
        let per_px =
            depth * 2.0 * (0.5 * camera.fov_y_deg.to_radians()).tan() / camera.viewport_px.y;
        let (ring_axes, move_axes) = match axes {
            Axes::Local => (columns(own), columns(rotation_of(&space))),
            Axes::Parent => (columns(parent), columns(rotation_of(&space))),
            Axes::World => (columns(DQuat::IDENTITY), columns(DQuat::IDENTITY)),
        };
        let unit = |a: [DVec3; 3]| a.map(|v| v.normalize_or(DVec3::ZERO));
        Ok(Self {
            manipulator: id,
            pivot,
            ring_axes: unit(ring_axes),
            move_axes: unit(move_axes),
            rotates,
            moves,
            radius: RADIUS_PX * per_px,
            parent_rotation: parent,
            space,
        })
    }

    /// A point of ring `axis` at `angle` (radians), measured from the ring's first in-plane
    /// axis toward its second (axis 0: from Y toward Z; 1: Z toward X; 2: X toward Y).
    pub fn ring_point(&self, axis: usize, angle: f64) -> DVec3 {
        let (u, v) = (self.ring_axes[(axis + 1) % 3], self.ring_axes[(axis + 2) % 3]);
        self.pivot + self.radius * (angle.cos() * u + angle.sin() * v)
    }

    /// The view ring's radius: a little outside the axis rings.
    fn view_radius(&self) -> f64 {
        1.2 * self.radius
    }

    /// How far the move arrows reach (from, to) in world units: from the centre for a pure
    /// move handle, outside the rings when the handle also turns.
    fn arrow_span(&self) -> (f64, f64) {
        if self.rotates {
            (1.3 * self.radius, 1.9 * self.radius)
        } else {
            (0.25 * self.radius, 1.2 * self.radius)
        }
    }

    /// The corner of plane square `normal` nearest the pivot, and its size (world units).
    fn plane_square(&self, normal: usize) -> (DVec3, f64) {
        let (a, b) = (self.move_axes[(normal + 1) % 3], self.move_axes[(normal + 2) % 3]);
        (self.pivot + 0.35 * self.radius * (a + b), 0.25 * self.radius)
    }

    /// The part under `at`, if any: arrows and squares first (drawn over the rings), then the
    /// nearest ring, the view ring, then inside (the trackball or the free centre).
    pub fn hit(&self, camera: &Camera, rect: Rect, at: Pos2) -> Option<Part> {
        let screen = |w: DVec3| view::to_screen(camera, rect, w);
        let centre = screen(self.pivot)?;
        if self.moves {
            let (from, to) = self.arrow_span();
            for axis in 0..3 {
                let a = self.move_axes[axis];
                if let (Some(p), Some(q)) =
                    (screen(self.pivot + a * from), screen(self.pivot + a * to))
                    && distance_to_segment(at, p, q) <= GRAB_PX
                {
                    return Some(Part::Arrow(axis));
                }
            }
            if !self.rotates {
                for normal in 0..3 {
                    if self.square_screen(camera, rect, normal).is_some_and(|s| contains(&s, at)) {
                        return Some(Part::Plane(normal));
                    }
                }
            }
        }
        if self.rotates {
            let nearest = (0..3)
                .map(|axis| (axis, self.ring_distance(camera, rect, axis, at)))
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            if nearest.1 <= GRAB_PX {
                return Some(Part::Ring(nearest.0));
            }
            let view_px = self.view_radius() / self.radius * RADIUS_PX;
            let from_centre = f64::from(at.distance(centre));
            if (from_centre - view_px).abs() <= f64::from(GRAB_PX) {
                return Some(Part::ViewRing);
            }
            if from_centre < RADIUS_PX {
                return Some(Part::Trackball);
            }
            return None;
        }
        (f64::from(at.distance(centre)) <= 0.2 * RADIUS_PX).then_some(Part::Centre)
    }

    /// The screen distance from `at` to ring `axis` (its projected polyline).
    fn ring_distance(&self, camera: &Camera, rect: Rect, axis: usize, at: Pos2) -> f32 {
        let points = self.ring_screen(camera, rect, axis);
        points.windows(2).map(|w| distance_to_segment(at, w[0], w[1])).fold(f32::INFINITY, f32::min)
    }

    fn ring_screen(&self, camera: &Camera, rect: Rect, axis: usize) -> Vec<Pos2> {
        (0..=64)
            .filter_map(|k| {
                let angle = f64::from(k) * std::f64::consts::TAU / 64.0;
                view::to_screen(camera, rect, self.ring_point(axis, angle))
            })
            .collect()
    }

    fn square_screen(&self, camera: &Camera, rect: Rect, normal: usize) -> Option<[Pos2; 4]> {
        let (corner, size) = self.plane_square(normal);
        let (a, b) =
            (self.move_axes[(normal + 1) % 3] * size, self.move_axes[(normal + 2) % 3] * size);
        let s = |w| view::to_screen(camera, rect, w);
        Some([s(corner)?, s(corner + a)?, s(corner + a + b)?, s(corner + b)?])
    }

    /// Draws the handles, the grabbed or hovered part brighter.
    pub fn paint(&self, painter: &egui::Painter, camera: &Camera, rect: Rect, hot: Option<Part>) {
        let stroke = |part: Part, colour: Color32| {
            let lit = hot == Some(part);
            Stroke::new(
                if lit { 3.5 } else { 2.0 },
                if lit { colour.gamma_multiply(1.4) } else { colour },
            )
        };
        let Some(centre) = view::to_screen(camera, rect, self.pivot) else { return };
        if self.rotates {
            for (axis, colour) in AXIS_COLOURS.into_iter().enumerate() {
                let line = self.ring_screen(camera, rect, axis);
                painter.add(egui::Shape::line(line, stroke(Part::Ring(axis), colour)));
            }
            let view_px = (self.view_radius() / self.radius * RADIUS_PX) as f32;
            painter.circle_stroke(centre, view_px, stroke(Part::ViewRing, Color32::from_gray(220)));
            if hot == Some(Part::Trackball) {
                painter.circle_filled(centre, RADIUS_PX as f32, Color32::from_white_alpha(18));
            }
        }
        if self.moves {
            let (from, to) = self.arrow_span();
            for (axis, colour) in AXIS_COLOURS.into_iter().enumerate() {
                let a = self.move_axes[axis];
                let ends = (
                    view::to_screen(camera, rect, self.pivot + a * from),
                    view::to_screen(camera, rect, self.pivot + a * to),
                );
                if let (Some(p), Some(q)) = ends {
                    let s = stroke(Part::Arrow(axis), colour);
                    painter.line_segment([p, q], s);
                    painter.circle_filled(q, 4.5, s.color);
                }
            }
            if !self.rotates {
                for (normal, colour) in AXIS_COLOURS.into_iter().enumerate() {
                    if let Some(square) = self.square_screen(camera, rect, normal) {
                        let colour = colour.gamma_multiply(0.6);
                        painter.add(egui::Shape::convex_polygon(
                            square.to_vec(),
                            colour.gamma_multiply(0.35),
                            stroke(Part::Plane(normal), colour),
                        ));
                    }
                }
                painter.circle_stroke(
                    centre,
                    (0.2 * RADIUS_PX) as f32,
                    stroke(Part::Centre, Color32::WHITE),
                );
            }
        }
    }
}

/// X red, Y green, Z blue.
pub const AXIS_COLOURS: [Color32; 3] = [
    Color32::from_rgb(230, 80, 80),
    Color32::from_rgb(110, 210, 90),
    Color32::from_rgb(80, 140, 240),
];

fn distance_to_segment(p: Pos2, a: Pos2, b: Pos2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_sq().max(1e-12)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// Whether a convex quadrilateral (either winding) contains `p`.
fn contains(quad: &[Pos2; 4], p: Pos2) -> bool {
    let sides: Vec<f32> = (0..4)
        .map(|k| {
            let (a, b) = (quad[k], quad[(k + 1) % 4]);
            (b - a).x * (p - a).y - (b - a).y * (p - a).x
        })
        .collect();
    sides.iter().all(|s| *s >= 0.0) || sides.iter().all(|s| *s <= 0.0)
}

/// A drag of one part in progress: what it had at the press, and how far it has gone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drag {
    pub part: Part,
    /// The handles as they were at the press (the drag is measured against them).
    pub gizmo: Gizmo,
    pub base: ManipulatorValue,
    pub press_px: DVec2,
    /// A ring's turn so far (radians), unwrapped across frames, and the last in-plane vector.
    pub angle: f64,
    pub last: Option<DVec3>,
}

/// What a drag shows beside the pointer: a turn or a move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Readout {
    Degrees(f64),
    Distance(f64),
}

impl Drag {
    pub fn new(part: Part, gizmo: Gizmo, base: ManipulatorValue, press_px: DVec2) -> Self {
        Self { part, gizmo, base, press_px, angle: 0.0, last: None }
    }

    /// The value at pointer pixel `px`; `snap` rounds to [`SNAP_DEG`] or `snap_step` world
    /// units. `None` for a degenerate view (a ring seen edge-on far from its rim).
    pub fn value_at(
        &mut self,
        camera: &Camera,
        px: DVec2,
        snap: Option<f64>,
    ) -> Option<(ManipulatorValue, Readout)> {
        let (g, base) = (self.gizmo, self.base);
        let mut value = base;
        // A turn about a world axis through the pivot, as the value's local rotation.
        let turn = move |value: &mut ManipulatorValue, world: DQuat| {
            let p = g.parent_rotation;
            value.rotation = (p.inverse() * world * p * base.rotation).normalize();
        };
        match self.part {
            Part::Ring(_) | Part::ViewRing => {
                let axis = match self.part {
                    Part::Ring(a) => g.ring_axes[a],
                    _ => -camera.forward(),
                };
                let now = in_plane(camera, px, g.pivot, axis)?;
                match self.last {
                    Some(last) => self.angle += signed_angle(last, now, axis),
                    None => self.angle = 0.0,
                }
                self.last = Some(now);
                let mut angle = self.angle;
                if snap.is_some() {
                    let step = SNAP_DEG.to_radians();
                    angle = (angle / step).round() * step;
                }
                turn(&mut value, DQuat::from_axis_angle(axis, angle));
                Some((value, Readout::Degrees(angle.to_degrees())))
            }
            Part::Trackball => {
                let drag = px - self.press_px;
                let (right, up) = screen_axes(camera);
                let d = right * drag.x - up * drag.y;
                let axis = d.cross(camera.forward()).normalize_or_zero();
                let mut angle = drag.length() / RADIUS_PX;
                if axis == DVec3::ZERO {
                    return Some((value, Readout::Degrees(0.0)));
                }
                if snap.is_some() {
                    let step = SNAP_DEG.to_radians();
                    angle = (angle / step).round() * step;
                }
                turn(&mut value, DQuat::from_axis_angle(axis, angle));
                Some((value, Readout::Degrees(angle.to_degrees())))
            }
            Part::Arrow(axis) => {
                let a = g.move_axes[axis];
                let along = |px| closest_on_line(camera, px, g.pivot, a);
                let mut t = along(px)? - along(self.press_px)?;
                if let Some(step) = snap {
                    t = (t / step).round() * step;
                }
                value.translation = self.moved(a * t);
                Some((value, Readout::Distance(t)))
            }
            Part::Plane(normal) => {
                let n = g.move_axes[normal];
                let hit = |px| on_plane(camera, px, g.pivot, n);
                let mut offset = hit(px)? - hit(self.press_px)?;
                if let Some(step) = snap {
                    offset = snap_along(offset, &g.move_axes, step);
                }
                value.translation = self.moved(offset);
                Some((value, Readout::Distance(offset.length())))
            }
            Part::Centre => {
                let hit = |px| camera.unproject_on_view_plane(px, g.pivot);
                let mut offset = hit(px) - hit(self.press_px);
                if let Some(step) = snap {
                    offset = snap_along(offset, &g.move_axes, step);
                }
                value.translation = self.moved(offset);
                Some((value, Readout::Distance(offset.length())))
            }
        }
    }

    /// The value's translation with the pivot moved by `offset` (world).
    fn moved(&self, offset: DVec3) -> DVec3 {
        let g = &self.gizmo;
        g.space.inverse().transform_point3(g.space.transform_point3(self.base.translation) + offset)
    }
}

fn screen_axes(camera: &Camera) -> (DVec3, DVec3) {
    let forward = camera.forward();
    let right = forward.cross(camera.up).normalize();
    (right, right.cross(forward))
}

/// Where the ray through `px` meets the plane through `pivot` across `axis`, as a unit vector
/// from the pivot in that plane. A plane seen nearly edge-on gives `None`.
fn in_plane(camera: &Camera, px: DVec2, pivot: DVec3, axis: DVec3) -> Option<DVec3> {
    let hit = on_plane(camera, px, pivot, axis)?;
    let v = hit - pivot;
    let v = v - axis * v.dot(axis);
    (v.length() > 1e-12).then(|| v.normalize())
}

fn on_plane(camera: &Camera, px: DVec2, pivot: DVec3, normal: DVec3) -> Option<DVec3> {
    let (origin, direction) = camera.ray(px);
    let facing = direction.dot(normal);
    if facing.abs() < 0.05 {
        return None;
    }
    let t = (pivot - origin).dot(normal) / facing;
    (t > 0.0).then(|| origin + direction * t)
}

/// The signed angle from `a` to `b` about `axis` (all in the plane across it).
fn signed_angle(a: DVec3, b: DVec3, axis: DVec3) -> f64 {
    a.cross(b).dot(axis).atan2(a.dot(b))
}

/// The parameter along the line `pivot + t·axis` nearest the ray through `px`.
fn closest_on_line(camera: &Camera, px: DVec2, pivot: DVec3, axis: DVec3) -> Option<f64> {
    let (origin, d) = camera.ray(px);
    let w = pivot - origin;
    let (b, dd, aw, dw) = (axis.dot(d), d.dot(d), axis.dot(w), d.dot(w));
    let denominator = dd - b * b;
    // The line seen end-on: no parameter to follow.
    (denominator > 1e-6).then(|| (b * dw - dd * aw) / denominator)
}

/// `offset` with its components along `axes` rounded to multiples of `step`.
fn snap_along(offset: DVec3, axes: &[DVec3; 3], step: f64) -> DVec3 {
    axes.iter().map(|a| a * ((offset.dot(*a) / step).round() * step)).sum()
}
