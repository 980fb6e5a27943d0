//! The viewport: camera moves, presses that grab controllers, handles and markers, drags that
//! span frames (live, recorded, or held in pose mode), and what is painted — ground, the
//! skinned body through wgpu, the onion skin, skeleton, controllers and design handles.

use std::sync::Arc;

use egui::{Color32, Pos2, Rect, Stroke};
use esk_core::{
    Camera, Command, EvalBuffers, ManipulatorId, ManipulatorKind, ManipulatorValue, SetId, SetKind,
    locator_frame,
};
use esk_rig::{JointId, rigid, rotation_of};
use glam::{DAffine3, DQuat, DVec2, DVec3};

use crate::action::Action;
use crate::body::Body;
use crate::ctx::StudioCtx;
use crate::gizmo::{self, Drag, Gizmo, Part, Readout};
use crate::panels::design::Pending;
use crate::state::{Mode, SelectHow};
use crate::view;

/// What a press in the viewport grabbed. One lives in the viewport at a time, so its size
/// (a handle drag carries the handles it measures against) costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub(crate) enum Grab {
    /// A controller; the drag stays on the view plane through where it was grabbed. `record`:
    /// a take was asked for at the press (if it did not start, the drag poses live).
    Controller { set: SetId, grab_world: DVec3, local: Option<DVec3>, record: bool },
    /// A manipulator handle in design mode: its value when grabbed, and the handle's point.
    Manipulator { id: ManipulatorId, grab_world: DVec3, base: ManipulatorValue },
    /// A marker of the selected set (design mode): moved on release.
    Marker { set: SetId, index: usize, grab_world: DVec3, local: Option<DVec3> },
    /// A press on no handle (design mode): a click picks the joint under it, a drag draws a
    /// box around joints. `how`: shift adds (a box) or toggles (a click).
    Joints { from: Pos2, to: Pos2, how: SelectHow },
    /// A ring, arrow, square or centre of the active manipulator's handles (design mode).
    Gizmo(Drag),
}

/// Depth while dragging: the wheel moves what is dragged along the view, a notch a step of
/// [`DEPTH_NOTCH`] (shift: [`DEPTH_NOTCH_FINE`]) of the camera's distance when it was grabbed.
#[derive(Debug, Clone, Copy, Default)]
struct Depth {
    /// The camera's distance to its target when the drag began (world units).
    distance: f64,
    /// How far the drag plane has moved along the view direction (world units, away from
    /// the camera positive).
    offset: f64,
}

/// A wheel notch moves a dragged controller or handle by this share of the camera distance.
pub(crate) const DEPTH_NOTCH: f64 = 0.05;
/// With shift held.
pub(crate) const DEPTH_NOTCH_FINE: f64 = 0.01;

/// Wheel notches this frame from the raw wheel events (not egui's smoothed scroll): a line is a
/// notch, points count by egui's points per line, a page as three notches. Rolled away from the
/// person is positive. Shift makes each notch fine (some systems turn a shifted wheel sideways).
fn wheel_notches(ui: &egui::Ui) -> (f64, f64) {
    let per_line = f64::from(ui.ctx().options(|o| o.input_options.line_scroll_speed).max(1.0));
    ui.input(|i| {
        i.raw.events.iter().fold((0.0, 0.0), |(coarse, fine), event| match event {
            egui::Event::MouseWheel { unit, delta, modifiers, .. } => {
                let along = if delta.y == 0.0 { delta.x } else { delta.y };
                let notches = match unit {
                    egui::MouseWheelUnit::Line => f64::from(along),
                    egui::MouseWheelUnit::Point => f64::from(along) / per_line,
                    egui::MouseWheelUnit::Page => 3.0 * f64::from(along),
                };
                if modifiers.shift { (coarse, fine + notches) } else { (coarse + notches, fine) }
            }
            _ => (coarse, fine),
        })
    })
}

/// Pixels a press may move and still be a click, not a box.
const CLICK_SLOP_PX: f32 = 4.0;

/// How near (pixels) the pointer must be to a joint's projection to pick it.
pub(crate) const JOINT_PICK_PX: f32 = 8.0;

/// The viewport's own state: the drag in progress and what it renders with.
#[derive(Debug)]
pub(crate) struct ViewportState {
    pub grab: Option<Grab>,
    /// The joint under the pointer (design mode, nothing grabbed).
    pub hovered: Option<JointId>,
    /// The wheel's push along the view while a controller or handle is dragged.
    depth: Depth,
    /// Where the dragged controller or handle is (world), for its drop line.
    dragged_world: Option<DVec3>,
    /// The handle part under the pointer, and what a handle drag shows beside it.
    gizmo_hot: Option<Part>,
    readout: Option<(Readout, Pos2)>,
    pub body: Option<Body>,
    /// Whether egui's wgpu renderer carries our pipelines (else the skeleton is drawn alone).
    pub gpu: bool,
    vertices: Arc<Vec<crate::gpu::Vertex>>,
    indices: Arc<Vec<u32>>,
    /// The onion skin's evaluated poses, nearest first, and their input buffer.
    ghost_poses: Vec<EvalBuffers>,
    ghost_input: Vec<DVec3>,
    /// The session revision the ghost buffers were made for.
    ghost_revision: Option<u64>,
    trail: Trail,
}

/// The selected controller's path around the playhead, in world space: evaluated again only
/// when the document, the controller, the playhead's frame or the window changes.
#[derive(Debug, Default)]
struct Trail {
    /// Revision, set, first frame, last frame the points are for.
    key: Option<(u64, SetId, i64, i64)>,
    /// (frame, world position) for every frame of the window.
    points: Vec<(i64, DVec3)>,
    input: Vec<DVec3>,
    buffers: Option<(u64, EvalBuffers)>,
}

impl Trail {
    fn update(&mut self, ctx: &StudioCtx<'_>) {
        let (Some(set), true) = (ctx.selected(), ctx.view.trail_frames > 0) else {
            self.points.clear();
            self.key = None;
            return;
        };
        let window = i64::from(ctx.view.trail_frames);
        let at = ctx.clock.frame.floor() as i64;
        let last = ctx.frames() as i64 - 1;
        let (first, end) = ((at - window).max(0), (at + window).min(last));
        let key = (ctx.session.revision(), set, first, end);
        if self.key == Some(key) {
            return;
        }
        self.key = Some(key);
        self.points.clear();
        let evaluator = ctx.session.evaluator();
        let Some(slot) = evaluator.slot(set) else { return };
        let buffers = crate::ctx::own_buffers(&mut self.buffers, ctx.session);
        self.input.resize(evaluator.set_ids().len(), DVec3::ZERO);
        for frame in first..=end {
            ctx.session.evaluate_into(frame as f64, &mut self.input, buffers);
            let world = evaluator
                .world_from_frame(slot, &buffers.model_from_joint)
                .transform_point3(buffers.controllers[slot]);
            self.points.push((frame, world));
        }
    }
}

/// Trail ticks fall on frames that are multiples of this.
pub(crate) const TRAIL_TICK_FRAMES: i64 = 5;

impl ViewportState {
    pub fn new(body: Option<Body>) -> Self {
        let indices = Arc::new(body.as_ref().map(|b| b.indices.clone()).unwrap_or_default());
        Self {
            grab: None,
            hovered: None,
            depth: Depth::default(),
            dragged_world: None,
            gizmo_hot: None,
            readout: None,
            body,
            gpu: false,
            vertices: Arc::new(Vec::new()),
            indices,
            ghost_poses: Vec::new(),
            ghost_input: Vec::new(),
            ghost_revision: None,
            trail: Trail::default(),
        }
    }

    /// A controller dragged live (not recording): it overrides what the layers say.
    pub fn live(&self) -> Option<(SetId, DVec3)> {
        match self.grab {
            Some(Grab::Controller { set, local: Some(local), .. }) => Some((set, local)),
            _ => None,
        }
    }

    pub fn dragging(&self) -> bool {
        self.grab.is_some()
    }

    /// Forgets what a drag showed (the grab itself is taken by whoever ends it).
    pub fn end_drag(&mut self) {
        self.dragged_world = None;
        self.readout = None;
        self.depth = Depth::default();
    }

    pub fn renders_body(&self) -> bool {
        self.gpu && self.body.is_some()
    }

    pub fn ghost_poses(&self) -> impl Iterator<Item = &[DAffine3]> {
        self.ghost_poses.iter().map(|b| b.model_from_joint.as_slice())
    }

    /// Evaluates the onion-skin poses behind the playhead into their own buffers.
    fn update_ghosts(&mut self, ctx: &StudioCtx<'_>) {
        let count = ctx.view.ghosts;
        let evaluator = ctx.session.evaluator();
        self.ghost_poses.truncate(count);
        if count == 0 {
            return;
        }
        // Buffers made again after an edit: a setup edit recompiles the evaluator, and the
        // buffers' shape (IK scratch included) goes with it.
        let revision = ctx.session.revision();
        if self.ghost_revision != Some(revision) {
            self.ghost_poses.clear();
            self.ghost_revision = Some(revision);
        }
        self.ghost_poses.resize_with(count, || evaluator.buffers());
        self.ghost_input.resize(evaluator.set_ids().len(), DVec3::ZERO);
        for (k, buffers) in self.ghost_poses.iter_mut().enumerate() {
            let frame = (ctx.clock.frame - 4.0 * (k + 1) as f64).max(0.0);
            ctx.session.evaluate_into(frame, &mut self.ghost_input, buffers);
        }
    }
}

/// A viewport rectangle's size in pixels (at least one).
pub(crate) fn rect_size(rect: Rect) -> DVec2 {
    DVec2::new(f64::from(rect.width().max(1.0)), f64::from(rect.height().max(1.0)))
}

/// Camera moves, and presses, drags and releases of what the pointer grabs.
pub(crate) fn input(
    ctx: &StudioCtx<'_>,
    state: &mut ViewportState,
    ui: &egui::Ui,
    response: &egui::Response,
    actions: &mut Vec<Action>,
) {
    let rect = ctx.view.rect;
    let camera = ctx.camera();
    let mut orbit = ctx.view.camera;
    let secondary = response.dragged_by(egui::PointerButton::Secondary);
    if secondary {
        if ui.input(|i| i.modifiers.shift) {
            orbit.pan(response.drag_delta(), rect.height());
        } else {
            orbit.orbit(response.drag_delta());
        }
    }
    let middle = response.dragged_by(egui::PointerButton::Middle);
    if middle {
        orbit.pan(response.drag_delta(), rect.height());
    }
    let scroll = ui.input(|i| i.smooth_scroll_delta.y);
    let holding = matches!(
        state.grab,
        Some(Grab::Controller { .. } | Grab::Manipulator { .. } | Grab::Gizmo(_))
    );
    // While a controller or handle is held the wheel is its depth, not the camera's zoom.
    let zoom = response.hovered() && scroll != 0.0 && !holding;
    if zoom {
        orbit.zoom(scroll);
    }
    if secondary || middle || zoom {
        actions.push(Action::Camera(orbit));
    }
    // A performance starts at the press and samples every frame while the button is held,
    // moving or not (egui's drag detection would start late, after a threshold).
    let (pressed, down, released, pointer) = ui.input(|i| {
        (
            i.pointer.primary_pressed(),
            i.pointer.primary_down(),
            i.pointer.primary_released(),
            i.pointer.interact_pos(),
        )
    });
    let gizmo = active_gizmo(ctx, &camera);
    let mut just_grabbed = false;
    if let Some(at) = pointer
        && pressed
        && state.grab.is_none()
        && rect.contains(at)
    {
        let shift = ui.input(|i| i.modifiers.shift);
        state.grab = begin_grab(ctx, &camera, gizmo.as_ref(), at, shift, actions);
        state.depth = Depth { distance: (camera.eye - camera.target).length(), offset: 0.0 };
        just_grabbed = true;
    }
    if state.grab.is_some() {
        let (coarse, fine) = wheel_notches(ui);
        let distance = state.depth.distance;
        state.depth.offset += distance * (DEPTH_NOTCH * coarse + DEPTH_NOTCH_FINE * fine);
    }
    let hover = ui.input(|i| i.pointer.hover_pos()).filter(|p| rect.contains(*p));
    let over_gizmo = gizmo.zip(hover).and_then(|(g, at)| g.hit(&camera, rect, at));
    state.gizmo_hot = match state.grab {
        Some(Grab::Gizmo(drag)) => Some(drag.part),
        None => over_gizmo,
        Some(_) => None,
    };
    state.hovered = match (ctx.mode, state.grab, hover, over_gizmo) {
        (Mode::Design, None, Some(at), None) => {
            let model = &ctx.session.buffers().model_from_joint;
            view::pick_joint(&camera, rect, model, at, JOINT_PICK_PX).map(|p| p.joint)
        }
        _ => None,
    };
    let snap = ui.input(|i| i.modifiers.ctrl || i.modifiers.command);
    let snap_step = snap.then(|| gizmo::SNAP_SIZE * ctx.session.character().rest_extent());
    if let (Some(grab), Some(at), true) = (state.grab, pointer, down) {
        let px = DVec2::new(f64::from(at.x - rect.min.x), f64::from(at.y - rect.min.y));
        let push = camera.forward() * state.depth.offset;
        let moved = Move { px, push, snap_step, just_grabbed };
        let dragged = drag_to(ctx, grab, &camera, moved, actions);
        state.grab = Some(dragged.grab);
        state.dragged_world = dragged.world;
        state.readout = dragged.readout.map(|r| (r, at));
    }
    // Focus lost or the pointer gone from the window end a drag as a release would.
    let gone = ui.input(|i| {
        i.raw
            .events
            .iter()
            .any(|e| matches!(e, egui::Event::WindowFocused(false) | egui::Event::PointerGone))
    });
    if released || gone || (state.grab.is_some() && !down) {
        end_grab(ctx, state.grab.take(), actions);
        state.end_drag();
    }
    // Shortcuts last: an Undo mid-drag comes after this frame's drag and ends it.
    crate::keymap::pressed(ctx, ui, actions);
}

/// What a press grabs: in design mode a handle first, then a controller (drawn over the
/// marker it sits on), then a marker; in perform mode a controller.
fn begin_grab(
    ctx: &StudioCtx<'_>,
    camera: &Camera,
    gizmo: Option<&Gizmo>,
    at: Pos2,
    shift: bool,
    actions: &mut Vec<Action>,
) -> Option<Grab> {
    let design = ctx.mode == Mode::Design;
    let rect = ctx.view.rect;
    let part = gizmo.and_then(|g| g.hit(camera, rect, at));
    let grab_gizmo = |part: Part, actions: &mut Vec<Action>| {
        let gizmo = gizmo?;
        let slot = ctx.session.evaluator().manipulator_slot(gizmo.manipulator)?;
        let base = ctx.session.buffers().values[slot];
        let px = DVec2::new(f64::from(at.x - rect.min.x), f64::from(at.y - rect.min.y));
        actions.push(Action::BeginPoseEdit);
        Some(Grab::Gizmo(Drag::new(part, *gizmo, base, px)))
    };
    // The small targets first: a manipulator's diamond, a controller, a marker; then the
    // handles (their rings pass through much of the view); then joints.
    if design && let Some(grab) = pick_handle(ctx, camera, at) {
        if let Grab::Manipulator { id, .. } = grab {
            actions.push(Action::Activate(id));
        }
        actions.push(Action::BeginPoseEdit);
        return Some(grab);
    }
    let bank = ctx.session.bank_index_at(ctx.clock.frame);
    let worlds = view::controller_worlds(ctx.session.evaluator(), ctx.session.buffers(), bank);
    let setup = &ctx.session.project().setup;
    let Some((set, grab_world)) = view::pick(camera, rect, &worlds, setup, at, 14.0) else {
        if !design {
            return None;
        }
        if let Some(grab) = pick_marker(ctx, camera, at) {
            return Some(grab);
        }
        if let Some(part) = part {
            return grab_gizmo(part, actions);
        }
        let how = if shift { SelectHow::Toggle } else { SelectHow::Replace };
        return Some(Grab::Joints { from: at, to: at, how });
    };
    // Posing a synchronizing set moves its children: the selection stays on the parent.
    let posing_parent = design && setup.parent(set) == ctx.selected();
    if !posing_parent {
        actions.push(Action::Select(Some(set)));
    }
    let record = !design && ctx.recording.armed;
    if record {
        actions.push(Action::StartTake { set, now: ctx.now });
    }
    if design {
        actions.push(Action::BeginPoseEdit);
    }
    Some(Grab::Controller { set, grab_world, local: None, record })
}

/// Where the pointer is in a frame of a drag.
#[derive(Debug, Clone, Copy)]
struct Move {
    /// Viewport pixels.
    px: DVec2,
    /// Moves the drag plane along the view (the wheel's depth): the point stays under the
    /// pointer.
    push: DVec3,
    /// Ctrl held: a move snaps to multiples of this (world units), a turn to 15°.
    snap_step: Option<f64>,
    just_grabbed: bool,
}

/// A grab after one frame of dragging: the grab, the world point a controller or handle is
/// dragged to (its drop line), and what a handle drag reads.
struct Dragged {
    grab: Grab,
    world: Option<DVec3>,
    readout: Option<Readout>,
}

fn drag_to(
    ctx: &StudioCtx<'_>,
    grab: Grab,
    camera: &Camera,
    moved: Move,
    actions: &mut Vec<Action>,
) -> Dragged {
    let Move { px, push, snap_step, just_grabbed } = moved;
    let done = |grab, world| Dragged { grab, world, readout: None };
    match grab {
        Grab::Gizmo(mut drag) => {
            let value = drag.value_at(camera, px, snap_step);
            let readout = value.map(|(value, readout)| {
                actions.push(Action::Hold(drag.gizmo.manipulator, value));
                readout
            });
            Dragged { grab: Grab::Gizmo(drag), world: None, readout }
        }
        Grab::Controller { set, grab_world, record, .. } => {
            let world = camera.unproject_on_view_plane(px, grab_world + push);
            // The press frame asks for the take: its first sample follows the request.
            if record && (just_grabbed || ctx.take_live()) {
                actions.push(Action::RecordPointer { now: ctx.now, world });
                return done(grab, Some(world));
            }
            // No take after all (it could not start, or it ended): the drag poses live.
            let local = ctx.world_to_set_frame(set, world);
            done(Grab::Controller { set, grab_world, local, record: false }, Some(world))
        }
        Grab::Manipulator { id, grab_world, base } => {
            let world = camera.unproject_on_view_plane(px, grab_world + push);
            if let Some(value) = dragged_value(ctx, id, base, grab_world, world) {
                actions.push(Action::Hold(id, value));
            }
            done(grab, Some(world))
        }
        Grab::Marker { set, index, grab_world, .. } => {
            let world = camera.unproject_on_view_plane(px, grab_world);
            let local = ctx.world_to_set_frame(set, world);
            done(Grab::Marker { set, index, grab_world, local }, None)
        }
        Grab::Joints { from, how, .. } => {
            let to = ctx.view.rect.min + egui::vec2(px.x as f32, px.y as f32);
            done(Grab::Joints { from, to, how }, None)
        }
    }
}

fn end_grab(ctx: &StudioCtx<'_>, grab: Option<Grab>, actions: &mut Vec<Action>) {
    let Some(grab) = grab else { return };
    match grab {
        Grab::Controller { record: true, .. } => actions.push(Action::StopTake { now: ctx.now }),
        Grab::Controller { set, local: Some(local), .. } if ctx.mode == Mode::Design => {
            // Design mode keeps a dropped controller where it is, to register a marker.
            actions.push(Action::HoldController(set, local));
            actions.push(Action::EndPoseEdit);
        }
        Grab::Controller { .. } | Grab::Manipulator { .. } | Grab::Gizmo(_) => {
            if ctx.mode == Mode::Design {
                actions.push(Action::EndPoseEdit);
            }
        }
        Grab::Marker { set, index, local: Some(position), .. } => {
            actions.push(Action::Edit(Command::MarkerMove { set, index, position }));
        }
        Grab::Marker { .. } => {}
        Grab::Joints { from, to, how } => {
            let camera = ctx.camera();
            let (rect, model) = (ctx.view.rect, &ctx.session.buffers().model_from_joint);
            let joints = if from.distance(to) < CLICK_SLOP_PX {
                let pick = view::pick_joint(&camera, rect, model, from, JOINT_PICK_PX);
                if let Some(pick) = pick.filter(|p| p.coincident > 1) {
                    let name = ctx.session.character().skeleton.name(pick.joint);
                    actions.push(Action::Status(format!(
                        "{} joints lie under the pointer; picked {name} (the joint list has them all)",
                        pick.coincident
                    )));
                }
                let behind =
                    model.iter().filter(|m| camera.project(m.translation).is_none()).count();
                if pick.is_none() && behind > 0 {
                    actions.push(Action::Status(format!(
                        "{behind} joints are behind the camera: pick them in the joint list, or \
                         frame the view (F)"
                    )));
                }
                pick.map(|p| p.joint).into_iter().collect()
            } else {
                let how = if how == SelectHow::Replace { how } else { SelectHow::Add };
                let joints = view::joints_in(&camera, rect, model, Rect::from_two_pos(from, to));
                actions.push(Action::SelectJoints { joints, how, from_viewport: true });
                return;
            };
            // A click on nothing clears the selection (a shift-click on nothing keeps it).
            actions.push(Action::SelectJoints { joints, how, from_viewport: true });
        }
    }
}

/// The manipulators whose handles design mode shows: the selected individual set's, or the
/// picked ones while a set is being made.
fn shown_handles<'a>(ctx: &'a StudioCtx<'_>) -> Box<dyn Iterator<Item = ManipulatorId> + 'a> {
    let setup = &ctx.session.project().setup;
    let picked = &ctx.selection.picked;
    match ctx.selected().and_then(|s| setup.set(s).ok()).map(|s| &s.kind) {
        Some(SetKind::Individual { manipulators }) if picked.is_empty() => {
            Box::new(manipulators.iter().copied())
        }
        _ => Box::new(picked.iter().copied()),
    }
}

/// A manipulator handle under the pointer, in design mode.
fn pick_handle(ctx: &StudioCtx<'_>, camera: &Camera, at: Pos2) -> Option<Grab> {
    shown_handles(ctx).find_map(|id| {
        let world = ctx.handle_world(id)?;
        let p = view::to_screen(camera, ctx.view.rect, world)?;
        let slot = ctx.session.evaluator().manipulator_slot(id)?;
        let base = ctx.session.buffers().values[slot];
        (p.distance(at) <= 9.0).then_some(Grab::Manipulator { id, grab_world: world, base })
    })
}

/// A marker of the selected set under the pointer, in design mode.
fn pick_marker(ctx: &StudioCtx<'_>, camera: &Camera, at: Pos2) -> Option<Grab> {
    let set = ctx.selected()?;
    let evaluator = ctx.session.evaluator();
    let slot = evaluator.slot(set)?;
    let frame = evaluator.world_from_frame(slot, &ctx.session.buffers().model_from_joint);
    let markers = &ctx.session.project().setup.set(set).ok()?.markers;
    markers.iter().enumerate().find_map(|(index, m)| {
        let world = frame.transform_point3(m.position);
        let p = view::to_screen(camera, ctx.view.rect, world)?;
        (p.distance(at) <= 6.0).then_some(Grab::Marker {
            set,
            index,
            grab_world: world,
            local: None,
        })
    })
}

/// The value a manipulator takes when its handle, grabbed at `grab_world` with value `base`,
/// is dragged to `world`: translated there, or a joint turned to aim its bone.
fn dragged_value(
    ctx: &StudioCtx<'_>,
    id: ManipulatorId,
    base: ManipulatorValue,
    grab_world: DVec3,
    world: DVec3,
) -> Option<ManipulatorValue> {
    let manipulator = ctx.session.project().setup.manipulator(id).ok()?;
    let model = &ctx.session.buffers().model_from_joint;
    let skeleton = ctx.session.evaluator().skeleton();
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
        ManipulatorKind::Locator { parent, axes, .. } => {
            let frame = locator_frame(parent.map(|p| &model[p.index()]), axes);
            value.translation = frame.inverse().transform_point3(world);
        }
        ManipulatorKind::Curve(_) => return None,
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
                let (from, to) =
                    ((grab_world - pivot).normalize_or_zero(), (world - pivot).normalize_or_zero());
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

/// Paints the viewport over the state evaluated this frame.
pub(crate) fn paint(
    ctx: &StudioCtx<'_>,
    state: &mut ViewportState,
    proposal: Option<&Pending>,
    ui: &egui::Ui,
) {
    let rect = ctx.view.rect;
    let camera = ctx.camera();
    state.update_ghosts(ctx);
    state.trail.update(ctx);
    let buffers = ctx.session.buffers();
    let centre = buffers.model_from_joint.first().map_or(DVec3::ZERO, |m| m.translation);
    let painter = ui.painter_at(rect);
    view::paint_ground(&painter, rect, &camera, centre);
    paint_body(ctx, state, &painter, &camera, ui.ctx().pixels_per_point());
    let skeleton = ctx.session.evaluator().skeleton();
    for (k, ghost) in state.ghost_poses.iter().enumerate() {
        let alpha = (160 / (k + 2)) as u8;
        let colour = Color32::from_rgba_unmultiplied(150, 190, 255, alpha);
        view::paint_bones(&painter, rect, &camera, skeleton, &ghost.model_from_joint, colour);
    }
    view::paint_overlay(
        &painter,
        rect,
        &camera,
        &ctx.session.project().setup,
        (ctx.session.evaluator(), buffers),
        view::Highlight {
            selected: ctx.selected(),
            outside: ctx.outside,
            skeleton: ctx.view.show_skeleton || !state.renders_body(),
            bank: ctx.session.bank_index_at(ctx.clock.frame),
        },
    );
    paint_trail(ctx, &state.trail, &painter, &camera);
    paint_curves(ctx, &painter, &camera);
    paint_handles(ctx, state.gizmo_hot, ui, &painter, &camera);
    if let Some((readout, at)) = state.readout {
        let text = match readout {
            Readout::Degrees(degrees) => format!("turn {degrees:.1}°"),
            Readout::Distance(distance) => format!("move {distance:.4}"),
        };
        label_at(ui, "handle readout", at + egui::vec2(16.0, -24.0), &text);
    }
    if let Some(world) = state.dragged_world {
        paint_drop_line(&painter, rect, &camera, world);
    }
    if let (Mode::Design, Some(proposal)) = (ctx.mode, proposal) {
        paint_proposal(ctx, proposal, &painter, &camera);
    }
    if ctx.mode == Mode::Design {
        paint_joints(ctx, state, ui, &painter, &camera);
        paint_design(ctx, &painter, &camera);
    }
}

/// Every curve manipulator: its control points joined by the control polygon (thin) and the
/// curve itself, as the solver lays the chain along it.
const CURVE_POLYGON: Color32 = Color32::from_rgba_premultiplied(150, 150, 160, 160);
const CURVE_LINE: Color32 = Color32::from_rgb(240, 170, 70);

fn paint_curves(ctx: &StudioCtx<'_>, painter: &egui::Painter, camera: &Camera) {
    let rect = ctx.view.rect;
    let setup = &ctx.session.project().setup;
    for (_, manipulator) in setup.manipulators() {
        let ManipulatorKind::Curve(curve) = manipulator.kind else { continue };
        let points: Option<Vec<DVec3>> =
            curve.points.as_slice().iter().map(|p| ctx.handle_world(*p)).collect();
        let Some(points) = points else { continue };
        let screen = |world: DVec3| view::to_screen(camera, rect, world);
        let polygon: Option<Vec<Pos2>> = points.iter().map(|p| screen(*p)).collect();
        if let Some(polygon) = polygon {
            painter.add(egui::Shape::line(polygon, Stroke::new(1.0, CURVE_POLYGON)));
        }
        let samples = 16 * points.len();
        let line: Option<Vec<Pos2>> = (0..=samples)
            .map(|s| screen(esk_rig::curve_point(&points, s as f64 / samples as f64)))
            .collect();
        if let Some(line) = line {
            painter.add(egui::Shape::line(line, Stroke::new(2.0, CURVE_LINE)));
        }
    }
}

/// Design mode's joints: manipulators as dots in their set's colour (grey when in no set),
/// the selection ringed, the joint under the pointer lit with its bone and named, and the
/// box being drawn.
fn paint_joints(
    ctx: &StudioCtx<'_>,
    state: &ViewportState,
    ui: &egui::Ui,
    painter: &egui::Painter,
    camera: &Camera,
) {
    let rect = ctx.view.rect;
    let setup = &ctx.session.project().setup;
    let skeleton = ctx.session.evaluator().skeleton();
    let model = &ctx.session.buffers().model_from_joint;
    let screen = |joint: JointId| view::to_screen(camera, rect, model[joint.index()].translation);
    for (id, manipulator) in setup.manipulators() {
        let world = match manipulator.kind {
            ManipulatorKind::Joint { joint, .. } => model[joint.index()].translation,
            ManipulatorKind::Ik(ik) => model[ik.end.index()].translation,
            ManipulatorKind::Curve(curve) => model[curve.end.index()].translation,
            ManipulatorKind::Locator { .. } => match ctx.handle_world(id) {
                Some(world) => world,
                None => continue,
            },
        };
        let Some(p) = view::to_screen(camera, rect, world) else { continue };
        let colour = setup
            .set_of_manipulator(ctx.selection.bank(setup), id)
            .and_then(|set| setup.sets().position(|(s, _)| s == set))
            .map_or(UNASSIGNED, view::set_colour);
        painter.circle(p, 4.5, colour, Stroke::new(1.0, Color32::from_gray(20)));
    }
    for &joint in &ctx.selection.joints {
        if let Some(p) = screen(joint) {
            painter.circle_stroke(p, 7.0, Stroke::new(2.0, SELECTED));
        }
    }
    if let Some(joint) = state.hovered
        && let Some(p) = screen(joint)
    {
        if let Some(parent) = skeleton.parent(joint).and_then(screen) {
            painter.line_segment([parent, p], Stroke::new(3.0, HOVERED));
        }
        painter.circle_stroke(p, 8.0, Stroke::new(2.0, HOVERED));
        label_at(
            ui,
            "hovered joint",
            p + egui::vec2(12.0, 10.0),
            &format!("Joint {}", skeleton.name(joint)),
        );
    }
    if let Some(Grab::Joints { from, to, .. }) = state.grab
        && from.distance(to) >= CLICK_SLOP_PX
    {
        let area = Rect::from_two_pos(from, to);
        painter.rect_filled(area, 0.0, SELECTED.gamma_multiply(0.12));
        painter.rect_stroke(area, 0.0, Stroke::new(1.0, SELECTED), egui::StrokeKind::Middle);
    }
}

/// A small label over the viewport at `at`: an area, not painted text, so people and the test
/// harness can read it.
fn label_at(ui: &egui::Ui, id: &str, at: Pos2, text: &str) {
    egui::Area::new(egui::Id::unique(id))
        .order(egui::Order::Tooltip)
        .interactable(false)
        .fixed_pos(at)
        .show(ui.ctx(), |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| ui.label(text));
        });
}

/// The handles of the active manipulator in design mode, or why it has none (`None`: no
/// active manipulator, or not design mode).
pub(crate) fn active_handles(
    ctx: &StudioCtx<'_>,
    camera: &Camera,
) -> Option<(ManipulatorId, Result<Gizmo, gizmo::Unshown>)> {
    let id = ctx.active_manipulator().filter(|_| ctx.mode == Mode::Design)?;
    Some((id, Gizmo::of(ctx.session, id, camera, ctx.view.gizmo_axes)))
}

/// The handles of the active manipulator, when it shows them.
pub(crate) fn active_gizmo(ctx: &StudioCtx<'_>, camera: &Camera) -> Option<Gizmo> {
    active_handles(ctx, camera)?.1.ok()
}

/// Draws the active manipulator's handles, or says why it has none and where to edit it
/// instead.
fn paint_handles(
    ctx: &StudioCtx<'_>,
    hot: Option<Part>,
    ui: &egui::Ui,
    painter: &egui::Painter,
    camera: &Camera,
) {
    match active_handles(ctx, camera) {
        Some((_, Ok(gizmo))) => gizmo.paint(painter, camera, ctx.view.rect, hot),
        Some((id, Err(why))) => {
            let Ok(manipulator) = ctx.session.project().setup.manipulator(id) else { return };
            let text = format!(
                "No handles on {}: {why}. Type its values in the set panel, or pick joints in \
                 the joint list.",
                manipulator.name
            );
            let at = ctx.view.rect.left_top() + egui::vec2(10.0, 10.0);
            label_at(ui, "unshown handles", at, &text);
        }
        None => {}
    }
}

/// The selected controller's trail: its path as a line, a tick every
/// [`TRAIL_TICK_FRAMES`] frames, and a ring where the controller is now.
fn paint_trail(ctx: &StudioCtx<'_>, trail: &Trail, painter: &egui::Painter, camera: &Camera) {
    let rect = ctx.view.rect;
    let Some(set) = ctx.selected().filter(|_| !trail.points.is_empty()) else { return };
    let colour = ctx
        .session
        .project()
        .setup
        .sets()
        .position(|(s, _)| s == set)
        .map_or(UNASSIGNED, view::set_colour);
    let line: Vec<Pos2> =
        trail.points.iter().filter_map(|(_, w)| view::to_screen(camera, rect, *w)).collect();
    painter.add(egui::Shape::line(line, Stroke::new(1.5, colour.gamma_multiply(0.8))));
    for (frame, world) in &trail.points {
        if frame % TRAIL_TICK_FRAMES == 0
            && let Some(p) = view::to_screen(camera, rect, *world)
        {
            painter.circle_filled(p, TRAIL_TICK_RADIUS, colour);
        }
    }
    if let Some(p) = crate::ctx::controller_world(ctx.session, set)
        .and_then(|w| view::to_screen(camera, rect, w))
    {
        painter.circle_stroke(p, TRAIL_NOW_RADIUS, Stroke::new(1.5, Color32::WHITE));
    }
}

/// Where a dragged point is in depth: a line down to the ground plane and a ring at its foot.
fn paint_drop_line(painter: &egui::Painter, rect: Rect, camera: &Camera, world: DVec3) {
    let foot = DVec3::new(world.x, 0.0, world.z);
    let stroke = Stroke::new(1.0, DROP_LINE);
    if let (Some(a), Some(b)) =
        (view::to_screen(camera, rect, world), view::to_screen(camera, rect, foot))
    {
        painter.line_segment([a, b], stroke);
    }
    let radius = DROP_RING * (camera.eye - camera.target).length();
    let ring: Vec<Pos2> = (0..=32)
        .filter_map(|k| {
            let angle = f64::from(k) * std::f64::consts::TAU / 32.0;
            let (s, c) = angle.sin_cos();
            view::to_screen(camera, rect, foot + radius * DVec3::new(c, 0.0, s))
        })
        .collect();
    painter.add(egui::Shape::line(ring, stroke));
}

/// The drop line's colour, and its ring's radius as a share of the camera distance.
const DROP_LINE: Color32 = Color32::from_rgb(255, 230, 120);
pub(crate) const DROP_RING: f64 = 0.02;

/// The radius of a trail tick and of the ring at the current frame (points).
pub(crate) const TRAIL_TICK_RADIUS: f32 = 2.5;
pub(crate) const TRAIL_NOW_RADIUS: f32 = 11.0;

/// A proposed setup on the character: each pair joined across the mirror plane, each ticked
/// manipulator a ring in the colour its proposed set will have (grey when in none).
fn paint_proposal(
    ctx: &StudioCtx<'_>,
    proposal: &Pending,
    painter: &egui::Painter,
    camera: &Camera,
) {
    let rect = ctx.view.rect;
    let model = &ctx.session.buffers().model_from_joint;
    let at = |j: JointId| view::to_screen(camera, rect, model[j.index()].translation);
    let suggestion = &proposal.suggestion;
    for (l, r) in &suggestion.pairs {
        if let (Some(a), Some(b)) = (at(*l), at(*r)) {
            painter.line_segment([a, b], Stroke::new(1.0, PAIR_LINE));
        }
    }
    let existing = ctx.session.project().setup.sets().count();
    for (k, item) in suggestion.manipulators.iter().enumerate() {
        if !proposal.manipulators[k] {
            continue;
        }
        let set = suggestion.sets.iter().position(|s| {
            matches!(&s.members, esk_core::suggest::ProposedMembers::Manipulators(m) if m.contains(&k))
        });
        let colour = set.map_or(UNASSIGNED, |s| view::set_colour(existing + s));
        let joint = match item.manipulator.kind {
            ManipulatorKind::Joint { joint, .. } => Some(joint),
            ManipulatorKind::Ik(ik) => Some(ik.end),
            ManipulatorKind::Curve(curve) => Some(curve.end),
            ManipulatorKind::Locator { parent, .. } => parent,
        };
        if let Some(p) = joint.and_then(at) {
            painter.circle_stroke(p, PROPOSED_RADIUS, Stroke::new(2.5, colour));
        }
    }
}

/// Lines joining proposed pairs, and the rings on proposed manipulators (points).
const PAIR_LINE: Color32 = Color32::from_rgba_premultiplied(120, 200, 255, 150);
pub(crate) const PROPOSED_RADIUS: f32 = 9.0;

/// A manipulator in no set yet.
const UNASSIGNED: Color32 = Color32::from_gray(140);
/// Selected joints' rings and the selection box.
const SELECTED: Color32 = Color32::from_rgb(90, 210, 255);
/// The joint under the pointer.
const HOVERED: Color32 = Color32::from_rgb(255, 230, 120);

fn paint_body(
    ctx: &StudioCtx<'_>,
    state: &mut ViewportState,
    painter: &egui::Painter,
    camera: &Camera,
    pixels_per_point: f32,
) {
    let (Some(body), true) = (&mut state.body, state.gpu) else { return };
    let rect = ctx.view.rect;
    body.pose(&ctx.session.buffers().model_from_joint);
    body.write_vertices(Arc::make_mut(&mut state.vertices));
    let size_px = [
        (rect.width() * pixels_per_point).round().max(1.0) as u32,
        (rect.height() * pixels_per_point).round().max(1.0) as u32,
    ];
    painter.add(egui_wgpu::Callback::new_paint_callback(
        rect,
        crate::gpu::SceneCallback {
            vertices: Arc::clone(&state.vertices),
            indices: Arc::clone(&state.indices),
            clip_from_world: crate::gpu::clip_from_world(camera),
            size_px,
        },
    ));
}

/// Handles (white, held ones amber) and marker numbers over the viewport.
fn paint_design(ctx: &StudioCtx<'_>, painter: &egui::Painter, camera: &Camera) {
    let rect = ctx.view.rect;
    let setup = &ctx.session.project().setup;
    for id in shown_handles(ctx) {
        let (Some(world), Ok(manipulator)) = (ctx.handle_world(id), setup.manipulator(id)) else {
            continue;
        };
        let Some(p) = view::to_screen(camera, rect, world) else { continue };
        let held = ctx.posing.values.contains_key(&id);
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
    let Some(set) = ctx.selected() else { return };
    let evaluator = ctx.session.evaluator();
    let (Some(slot), Ok(set)) = (evaluator.slot(set), setup.set(set)) else { return };
    let frame = evaluator.world_from_frame(slot, &ctx.session.buffers().model_from_joint);
    for (index, marker) in set.markers.iter().enumerate() {
        if let Some(p) = view::to_screen(camera, rect, frame.transform_point3(marker.position)) {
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
