//! The camera that follows the character while it plays, and the selected controller's trail.

use egui::Pos2;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use esk_core::Session;
use esk_studio::Studio;

use crate::harness;

/// Plays the iguana demo's 700 frames at 1×; for each frame, whether the pelvis is inside the
/// central 50 % of the viewport, and the camera's distance to its target.
fn play_the_crawl(follow: bool) -> (usize, f64, f64) {
    let mut harness = harness();
    harness.run_steps(2);
    if !follow {
        harness.get_by_label("Follow").click();
        harness.run_steps(1);
    }
    let pelvis = harness.state().session().character().skeleton.find("pelvis").expect("pelvis");
    let distance = |h: &Harness<'_, Studio>| {
        let camera = h.state().camera();
        (camera.eye - camera.target).length()
    };
    let start = distance(&harness);
    harness.get_by_label("Play").click();
    let mut outside = 0;
    let mut farthest = 0.0_f64;
    let mut last_frame = 0.0_f64;
    for _ in 0..700 {
        harness.step();
        let studio = harness.state();
        last_frame = last_frame.max(studio.frame());
        let rect = studio.viewport_rect();
        let centre = egui::Rect::from_center_size(rect.center(), rect.size() * 0.5);
        let world = studio.session().buffers().model_from_joint[pelvis.index()].translation;
        let seen =
            studio.camera().project(world).map(|p| rect.min + egui::vec2(p.x as f32, p.y as f32));
        if !seen.is_some_and(|p| centre.contains(p)) {
            outside += 1;
        }
        farthest = farthest.max((distance(&harness) / start - 1.0).abs());
    }
    (outside, farthest, last_frame)
}

#[test]
fn follow_keeps_the_crawling_iguana_in_the_middle_of_the_view() {
    let (outside, distance_change, frame) = play_the_crawl(true);
    println!(
        "Follow on: pelvis outside the central half in {outside} of 700 frames, distance ±{:.1} %",
        100.0 * distance_change
    );
    assert!(frame >= 690.0, "the crawl played through (to frame {frame})");
    assert_eq!(outside, 0, "with Follow the pelvis stays in the central half of the view");
    assert!(distance_change <= 0.10, "camera distance changed {:.1} %", 100.0 * distance_change);
    // The same crawl without Follow leaves the middle of the view.
    let (outside, _, _) = play_the_crawl(false);
    println!("Follow off: pelvis outside the central half in {outside} of 700 frames");
    assert!(outside > 0, "without Follow the iguana crawls out of the middle");
}

/// Shapes of the last frame, flattened.
fn drawn(harness: &Harness<'_, Studio>) -> Vec<egui::Shape> {
    fn flatten(shape: &egui::Shape, out: &mut Vec<egui::Shape>) {
        match shape {
            egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| flatten(s, out)),
            other => out.push(other.clone()),
        }
    }
    let mut out = Vec::new();
    for clipped in &harness.output().shapes {
        flatten(&clipped.shape, &mut out);
    }
    out
}

#[test]
fn the_selected_controllers_trail_spans_30_frames_either_side_with_ticks_every_5() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Follow").click();
    harness.get_by_label("Head").click();
    harness.run_steps(1);
    harness.state_mut().set_frame(100.0);
    harness.run_steps(2);
    let studio = harness.state();
    let head = studio.session().project().setup.set_by_controller("Head").expect("Head");
    // Where Head's controller is at frames 70..=130, from a session of its own.
    let mut session =
        Session::new(studio.session().project().clone(), studio.session().character().clone())
            .expect("compiles");
    let camera = studio.camera();
    let corner = studio.viewport_rect().min;
    let screen = |world: glam::DVec3| -> Pos2 {
        let p = camera.project(world).expect("in front of the camera");
        corner + egui::vec2(p.x as f32, p.y as f32)
    };
    let expected: Vec<Pos2> = (70..=130)
        .map(|f| screen(session.controller_world_at(head, f64::from(f)).expect("evaluates")))
        .collect();
    let shapes = drawn(&harness);
    let line = shapes
        .iter()
        .find_map(|s| match s {
            egui::Shape::Path(path) if path.points.len() == expected.len() => Some(&path.points),
            _ => None,
        })
        .expect("a 61-point trail");
    for (drawn, wanted) in line.iter().zip(&expected) {
        assert!(drawn.distance(*wanted) < 0.05, "trail point {drawn:?}, expected {wanted:?}");
    }
    // Ticks at 70, 75, …, 130: 13 dots on the trail.
    let ticks = (0..expected.len()).step_by(5).filter(|k| {
        shapes.iter().any(|s| {
            matches!(s, egui::Shape::Circle(c)
                if (c.radius - 2.5).abs() < 1e-3 && c.center.distance(expected[*k]) < 0.05)
        })
    });
    assert_eq!(ticks.count(), 13, "a tick every 5 frames");
    // The current frame is ringed.
    let now = expected[30];
    assert!(
        shapes.iter().any(|s| matches!(s, egui::Shape::Circle(c)
            if (c.radius - 11.0).abs() < 1e-3 && c.center.distance(now) < 0.05)),
        "a ring at frame 100"
    );
    // Trail off: no trail.
    harness.get_by_label("Trail").click();
    harness.run_steps(2);
    let count = drawn(&harness)
        .iter()
        .filter(|s| matches!(s, egui::Shape::Path(p) if p.points.len() == 61))
        .count();
    assert_eq!(count, 0, "no trail when it is off");
}

#[test]
fn follow_holds_still_while_a_take_is_dragged_and_catches_up_after() {
    let mut harness = harness();
    harness.run_steps(2);
    harness.get_by_label("Head").click();
    harness.run_steps(1);
    harness.get_by_label("Record").click();
    harness.run_steps(1);
    let ground = |h: &Harness<'_, Studio>| {
        let model = &h.state().session().buffers().model_from_joint;
        let mean = model.iter().map(|m| m.translation).sum::<glam::DVec3>() / model.len() as f64;
        mean * glam::DVec3::new(1.0, 0.0, 1.0)
    };
    // Where a point is in the view, in half-heights from its centre (the viewport's size can
    // change when the new layer's row appears below it).
    let on_screen = |h: &Harness<'_, Studio>, world| {
        let rect = h.state().viewport_rect();
        let p = h.state().world_to_screen(world).expect("seen");
        ((p - rect.center()) / (0.5 * rect.height())).to_pos2()
    };
    let head = harness.state().session().project().setup.set_by_controller("Head").expect("Head");
    let at = harness.state().controller_screen(head).expect("on screen");
    let start = on_screen(&harness, ground(&harness));
    harness.hover_at(at);
    harness.step();
    harness.drag_at(at);
    harness.step();
    let held = harness.state().camera();
    for k in 1..=45 {
        harness.hover_at(at + egui::vec2(k as f32, 0.0));
        harness.step();
        let camera = harness.state().camera();
        assert_eq!((camera.eye, camera.target), (held.eye, held.target), "still during the take");
    }
    let moved = on_screen(&harness, ground(&harness)).distance(start);
    assert!(moved > 0.01, "the iguana crawled during the take ({moved} half-heights)");
    harness.drop_at(at + egui::vec2(45.0, 0.0));
    // Smoothed over a quarter second: three seconds bring it back.
    harness.run_steps(90);
    let back = on_screen(&harness, ground(&harness)).distance(start);
    assert!(back < 1e-3, "after the take the view caught up: {back} half-heights off");
}
