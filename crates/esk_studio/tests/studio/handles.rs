//! Handles in pose mode: rotation rings, the view ring and trackball on joints; move arrows,
//! plane squares and the free centre on IK targets; ctrl snapping, parent and world axes; a
//! handle drag as a pose-undo step. Screen positions come from `Camera::project`.

use egui::{Event, Modifiers, PointerButton, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use esk_core::{ManipulatorId, ManipulatorValue, SetId};
use esk_creatures::Creature;
use esk_rig::rotation_of;
use esk_studio::gizmo::{Gizmo, Part};
use esk_studio::{Mode, Studio, studio_for_creature};
use glam::{DQuat, DVec3};

use crate::with_studio;

/// The blank iguana in Design mode with a one-manipulator set over `manipulator`, selected
/// (its handles show).
fn posing(manipulator: &str) -> (Harness<'static, Studio>, SetId, ManipulatorId) {
    let mut harness = with_studio(studio_for_creature(Creature::Iguana).expect("iguana"));
    harness.run_steps(2);
    harness.get_by_label("Design").click();
    harness.run_steps(2);
    harness.get_by_label(manipulator).click();
    harness.run_steps(1);
    harness.state_mut().design_set_name("Posed");
    harness.get_by_label("Create set").click();
    harness.run_steps(3);
    assert_eq!(harness.state().mode(), Mode::Design);
    let setup = &harness.state().session().project().setup;
    let set = setup.set_by_name("Posed").expect("the set");
    let id = setup.manipulator_by_name(manipulator).expect("the manipulator");
    (harness, set, id)
}

fn screen(harness: &Harness<'_, Studio>, world: DVec3) -> Pos2 {
    let studio = harness.state();
    let p = studio.camera().project(world).expect("in front of the camera");
    studio.viewport_rect().min + egui::vec2(p.x as f32, p.y as f32)
}

fn value(harness: &Harness<'_, Studio>, id: ManipulatorId) -> ManipulatorValue {
    let session = harness.state().session();
    session.buffers().values[session.evaluator().manipulator_slot(id).expect("slot")]
}

fn gizmo(harness: &Harness<'_, Studio>) -> Gizmo {
    harness.state().gizmo().expect("handles on the active manipulator")
}

/// A press at the first point, moves through the others one frame each, a release at the
/// last, with `modifiers` held throughout.
fn drag_through(harness: &mut Harness<'_, Studio>, points: &[Pos2], modifiers: Modifiers) {
    let (first, last) = (points[0], *points.last().expect("points"));
    harness.hover_at(first);
    harness.step();
    harness.event(Event::ModifiersChanged(modifiers));
    let button = PointerButton::Primary;
    harness.event(Event::PointerButton { pos: first, button, pressed: true, modifiers });
    harness.step();
    for p in &points[1..] {
        harness.hover_at(*p);
        harness.step();
    }
    harness.event(Event::PointerButton { pos: last, button, pressed: false, modifiers });
    harness.step();
    harness.event(Event::ModifiersChanged(Modifiers::NONE));
    harness.run_steps(2);
}

/// Screen points where a press could grab something else first: controllers, the diamond
/// handles, markers.
fn other_targets(harness: &Harness<'_, Studio>, set: SetId, id: ManipulatorId) -> Vec<Pos2> {
    let studio = harness.state();
    let mut targets: Vec<Pos2> = studio
        .session()
        .project()
        .setup
        .sets()
        .filter_map(|(s, _)| studio.controller_screen(s))
        .collect();
    targets.extend(studio.handle_screen(id));
    let markers = studio.session().project().setup.set(set).map_or(0, |s| s.markers.len());
    targets.extend((0..markers).filter_map(|k| studio.marker_screen(set, k)));
    targets
}

/// The arc of ring `axis` from `start` through `sweep` degrees, in 5° steps, on screen.
fn arc(harness: &Harness<'_, Studio>, g: &Gizmo, axis: usize, start: f64, sweep: f64) -> Vec<Pos2> {
    let steps = (sweep.abs() / 5.0).round() as usize;
    (0..=steps)
        .map(|k| {
            let angle = (start + sweep * k as f64 / steps as f64).to_radians();
            screen(harness, g.ring_point(axis, angle))
        })
        .collect()
}

/// The start angle (10° steps) whose arc of `sweep` keeps farthest from `avoid`.
fn clear_start(
    harness: &Harness<'_, Studio>,
    g: &Gizmo,
    axis: usize,
    sweep: f64,
    avoid: &[Pos2],
) -> f64 {
    (0..36)
        .map(|k| f64::from(k) * 10.0)
        .max_by(|a, b| {
            let room = |start: f64| {
                arc(harness, g, axis, start, sweep)
                    .iter()
                    .flat_map(|p| avoid.iter().map(move |q| p.distance(*q)))
                    .fold(f32::MAX, f32::min)
            };
            room(*a).total_cmp(&room(*b))
        })
        .expect("36 starts")
}

/// The angle (degrees) and unit axis of a rotation.
fn angle_axis(q: DQuat) -> (f64, DVec3) {
    let (axis, angle) = q.to_axis_angle();
    (angle.to_degrees(), axis)
}

#[test]
fn the_local_x_ring_turns_the_joint_about_its_own_x_axis_and_ctrl_snaps_to_15_degrees() {
    let (mut harness, set, id) = posing("head");
    let g = gizmo(&harness);
    assert!(g.rotates, "a joint's handles turn it");
    let avoid = other_targets(&harness, set, id);
    let start = clear_start(&harness, &g, 0, 90.0, &avoid);
    let before = value(&harness, id).rotation;
    let path = arc(&harness, &g, 0, start, 90.0);
    // Halfway round, the turn so far shows beside the pointer.
    harness.hover_at(path[0]);
    harness.step();
    harness.drag_at(path[0]);
    harness.step();
    for p in &path[1..=9] {
        harness.hover_at(*p);
        harness.step();
    }
    let shown = harness.get_by_label_contains("turn ").value().unwrap_or_default();
    let degrees: f64 =
        shown.trim_start_matches("turn ").trim_end_matches('°').parse().expect("degrees");
    assert!((degrees - 45.0).abs() <= 1.0, "halfway the readout says {shown}");
    for p in &path[10..] {
        harness.hover_at(*p);
        harness.step();
    }
    harness.drop_at(*path.last().expect("points"));
    harness.run_steps(2);
    let after = value(&harness, id).rotation;
    assert!(harness.state().held().1.contains_key(&id), "the turn is held");
    // Local X, in the parent's frame, stays where it was; the turn is 90° about it.
    let moved = (before * DVec3::X).distance(after * DVec3::X);
    assert!(moved < 1e-9, "local X moved by {moved}");
    let (degrees, axis) = angle_axis(before.inverse() * after);
    assert!((degrees - 90.0).abs() <= 1.0, "turned {degrees}°");
    assert!(axis.dot(DVec3::X) > 0.999_999, "about local X: {axis}");
    // With ctrl, a sweep of about 50° lands on a multiple of 15°.
    let g = gizmo(&harness);
    let start = clear_start(&harness, &g, 0, 50.0, &other_targets(&harness, set, id));
    let path = arc(&harness, &g, 0, start, 50.0);
    drag_through(&mut harness, &path, Modifiers::CTRL);
    let snapped = value(&harness, id).rotation;
    let (degrees, _) = angle_axis(after.inverse() * snapped);
    let off = (degrees / 15.0 - (degrees / 15.0).round()).abs() * 15.0;
    assert!(off < 1e-6 && degrees > 1.0, "a ctrl turn of {degrees}° is a multiple of 15°");
}

#[test]
fn a_ring_drag_then_add_marker_undoes_in_two_steps_to_the_document_and_pose_before() {
    let (mut harness, set, id) = posing("head");
    let document = esk_io::project::to_json(harness.state().session().project());
    let held = {
        let (controllers, values) = harness.state().held();
        (controllers.clone(), values.clone())
    };
    let g = gizmo(&harness);
    let start = clear_start(&harness, &g, 1, 45.0, &other_targets(&harness, set, id));
    let path = arc(&harness, &g, 1, start, 45.0);
    drag_through(&mut harness, &path, Modifiers::NONE);
    assert!(harness.state().held().1.contains_key(&id), "the ring drag holds a turn");
    harness.get_by_label("Add marker").click();
    harness.run_steps(2);
    assert_eq!(harness.state().session().project().setup.set(set).expect("set").markers.len(), 1);
    for _ in 0..2 {
        harness.get_by_label("Undo").click();
        harness.run_steps(2);
    }
    let now = esk_io::project::to_json(harness.state().session().project());
    assert_eq!(now, document, "the document is byte-identical to before the drag");
    let (controllers, values) = harness.state().held();
    assert_eq!((controllers, values), (&held.0, &held.1), "the held pose is as before the drag");
}

#[test]
fn the_view_ring_turns_about_the_view_and_the_trackball_about_the_screen_axes() {
    let (mut harness, set, id) = posing("head");
    let world_rotation = |h: &Harness<'_, Studio>| {
        let session = h.state().session();
        let joint = session.character().skeleton.find("head").expect("head joint");
        rotation_of(&session.buffers().model_from_joint[joint.index()])
    };
    let camera = harness.state().camera();
    let g = gizmo(&harness);
    let centre = screen(&harness, g.pivot);
    let avoid = other_targets(&harness, set, id);
    // The view ring: 84 points round the pivot on screen.
    let ring = |start: f32| -> Vec<Pos2> {
        (0..=18)
            .map(|k| {
                let a = (start + 5.0 * k as f32).to_radians();
                centre + 84.0 * egui::vec2(a.cos(), -a.sin())
            })
            .collect()
    };
    let start = (0..36)
        .map(|k| k as f32 * 10.0)
        .max_by(|a, b| {
            let room = |s: f32| {
                ring(s)
                    .iter()
                    .flat_map(|p| avoid.iter().map(move |q| p.distance(*q)))
                    .fold(f32::MAX, f32::min)
            };
            room(*a).total_cmp(&room(*b))
        })
        .expect("starts");
    let before = world_rotation(&harness);
    drag_through(&mut harness, &ring(start), Modifiers::NONE);
    let after = world_rotation(&harness);
    let (degrees, axis) = angle_axis(after * before.inverse());
    assert!((degrees - 90.0).abs() <= 1.0, "the view ring turned {degrees}°");
    assert!(axis.dot(camera.forward()).abs() > 0.9999, "about the view direction: {axis}");
    // The trackball: a press inside the rings, 35 points to the right.
    let g = gizmo(&harness);
    let centre = screen(&harness, g.pivot);
    let avoid = other_targets(&harness, set, id);
    let (camera_now, rect) = (harness.state().camera(), harness.state().viewport_rect());
    let press = (0..16)
        .map(|k| {
            let a = k as f32 * std::f32::consts::TAU / 16.0;
            centre + 25.0 * egui::vec2(a.cos(), a.sin())
        })
        .filter(|p| g.hit(&camera_now, rect, *p) == Some(Part::Trackball))
        .max_by(|a, b| {
            let room = |p: &Pos2| avoid.iter().map(|q| p.distance(*q)).fold(f32::MAX, f32::min);
            room(a).total_cmp(&room(b))
        })
        .expect("a point inside the rings on none of them");
    let path: Vec<Pos2> = (0..=7).map(|k| press + egui::vec2(5.0 * k as f32, 0.0)).collect();
    drag_through(&mut harness, &path, Modifiers::NONE);
    let rolled = world_rotation(&harness);
    let (degrees, axis) = angle_axis(rolled * after.inverse());
    let wanted = (35.0_f64 / 70.0).to_degrees();
    assert!((degrees - wanted).abs() < 0.01, "the trackball turned {degrees}°, wanted {wanted}°");
    let forward = camera.forward();
    let up = forward.cross(camera.up).normalize().cross(forward);
    assert!(axis.dot(up) > 0.9999, "a drag to the right turns about the screen's up: {axis}");
}

/// A press on arrow `axis` where nothing else is near, then `steps` moves of 5 points along it
/// on screen.
fn along_arrow(
    harness: &Harness<'_, Studio>,
    set: SetId,
    id: ManipulatorId,
    axis: usize,
    steps: usize,
) -> Vec<Pos2> {
    let g = gizmo(harness);
    let avoid = other_targets(harness, set, id);
    let along = |t: f64| g.pivot + g.move_axes[axis] * (t * g.radius);
    let room = |t: f64| {
        let p = screen(harness, along(t));
        avoid.iter().map(|q| p.distance(*q)).fold(f32::MAX, f32::min)
    };
    let t = [0.4, 0.55, 0.7, 0.85, 1.0]
        .into_iter()
        .max_by(|a, b| room(*a).total_cmp(&room(*b)))
        .expect("points");
    let (from, ahead) = (screen(harness, along(t)), screen(harness, along(t + 0.1)));
    let direction = (ahead - from).normalized();
    (0..=steps).map(|k| from + direction * (5.0 * k as f32)).collect()
}

#[test]
fn the_y_arrow_moves_an_ik_target_along_y_only_the_xz_square_keeps_y_and_ctrl_snaps_1_percent() {
    let (mut harness, set, id) = posing("l_front_leg_ik");
    let g = gizmo(&harness);
    assert!(g.moves && !g.rotates, "an IK target's handles move it");
    let path = along_arrow(&harness, set, id, 1, 6);
    let before = value(&harness, id).translation;
    drag_through(&mut harness, &path, Modifiers::NONE);
    let after = value(&harness, id).translation;
    assert!((after.y - before.y).abs() > 1e-3, "ty moved: {before} → {after}");
    assert!(
        (after.x - before.x).abs() < 1e-12 && (after.z - before.z).abs() < 1e-12,
        "only ty: {before} → {after}"
    );
    // The X arrow with ctrl: tx moves by whole hundredths of the iguana's size.
    let size = harness.state().session().character().rest_extent();
    let path = along_arrow(&harness, set, id, 0, 8);
    drag_through(&mut harness, &path, Modifiers::CTRL);
    let snapped = value(&harness, id).translation;
    let steps = (snapped.x - after.x) / (0.01 * size);
    assert!((steps - steps.round()).abs() < 1e-9 && steps.round() != 0.0, "{steps} hundredths");
    // The square across Y: a move in the XZ plane keeps ty.
    let g = gizmo(&harness);
    let corner = g.pivot + 0.35 * g.radius * (g.move_axes[2] + g.move_axes[0]);
    let inside = corner + 0.125 * g.radius * (g.move_axes[2] + g.move_axes[0]);
    let from = screen(&harness, inside);
    let path: Vec<Pos2> =
        (0..=6).map(|k| from + egui::vec2(4.0 * k as f32, 3.0 * k as f32)).collect();
    drag_through(&mut harness, &path, Modifiers::NONE);
    let planed = value(&harness, id).translation;
    assert!((planed.y - snapped.y).abs() < 1e-12, "the XZ square keeps ty: {snapped} → {planed}");
    assert!((planed - snapped).length() > 1e-3, "and moves in the plane");
}

#[test]
fn parent_and_world_axes_turn_the_rings() {
    let (mut harness, _, _) = posing("head");
    let session = harness.state().session();
    let skeleton = &session.character().skeleton;
    let head = skeleton.find("head").expect("head");
    let parent = skeleton.parent(head).expect("a parent");
    let model = &session.buffers().model_from_joint;
    let (own, above) = (rotation_of(&model[head.index()]), rotation_of(&model[parent.index()]));
    let columns = |q: DQuat| [q * DVec3::X, q * DVec3::Y, q * DVec3::Z];
    let close =
        |a: [DVec3; 3], b: [DVec3; 3]| a.iter().zip(&b).all(|(a, b)| a.distance(*b) < 1e-12);
    assert!(close(gizmo(&harness).ring_axes, columns(own)), "Local: the joint's axes");
    harness.get_by_label("Parent").click();
    harness.run_steps(2);
    assert!(close(gizmo(&harness).ring_axes, columns(above)), "Parent: the parent's axes");
    harness.get_by_label("World").click();
    harness.run_steps(2);
    assert!(close(gizmo(&harness).ring_axes, columns(DQuat::IDENTITY)), "World axes");
}

#[test]
fn a_dragged_controller_drops_a_line_to_the_ground() {
    let mut harness = crate::harness();
    harness.run_steps(2);
    let tail = harness.state().session().project().setup.set_by_controller("Tail").expect("tail");
    let at = harness.state().controller_screen(tail).expect("on screen");
    harness.hover_at(at);
    harness.step();
    harness.drag_at(at);
    harness.run_steps(2);
    for k in 1..=4 {
        harness.hover_at(at + egui::vec2(5.0 * k as f32, 0.0));
        harness.step();
    }
    let studio = harness.state();
    let slot = studio.session().evaluator().slot(tail).expect("slot");
    let buffers = studio.session().buffers();
    let world = studio
        .session()
        .evaluator()
        .world_from_frame(slot, &buffers.model_from_joint)
        .transform_point3(buffers.controllers[slot]);
    let (top, foot) =
        (screen(&harness, world), screen(&harness, world * DVec3::new(1.0, 0.0, 1.0)));
    let drawn = harness.output().shapes.iter().any(|clipped| match &clipped.shape {
        egui::Shape::LineSegment { points, .. } => {
            points[0].distance(top) < 0.5 && points[1].distance(foot) < 0.5
        }
        _ => false,
    });
    assert!(drawn, "a line from the controller ({top:?}) to the ground below it ({foot:?})");
    harness.drop_at(at + egui::vec2(20.0, 0.0));
    harness.run_steps(2);
}
