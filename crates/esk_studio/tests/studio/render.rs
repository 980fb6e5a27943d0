//! The wgpu viewport: the skinned body really renders, and a drag changes what it shows.

use egui_kittest::kittest::Queryable;
use esk_studio::studio_for;

use crate::{rendering, save_shot};

/// The viewport's pixels (RGB) cut out of a full-window render.
fn viewport_pixels(harness: &mut egui_kittest::Harness<'_, esk_studio::Studio>) -> Vec<[u8; 3]> {
    let image = harness.render().expect("kittest renders through wgpu");
    let ppp = harness.ctx.pixels_per_point();
    let rect = harness.state().viewport_rect();
    let (x0, y0) = ((rect.min.x * ppp).ceil() as u32, (rect.min.y * ppp).ceil() as u32);
    let x1 = ((rect.max.x * ppp).floor() as u32).min(image.width());
    let y1 = ((rect.max.y * ppp).floor() as u32).min(image.height());
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .map(|(x, y)| {
            let [r, g, b, _] = image.get_pixel(x, y).0;
            [r, g, b]
        })
        .collect()
}

/// Whether a pixel is a lit or shaded tone of `colour` (same hue ratios) brighter than anything
/// the ground draws, so the grey background and grid never pass for a grey body.
fn is_tone_of(pixel: [u8; 3], colour: [u8; 3]) -> bool {
    let ground = [esk_studio::view::BACKGROUND, esk_studio::view::GRID]
        .iter()
        .flat_map(|c| [c.r(), c.g(), c.b()])
        .max()
        .unwrap_or(0);
    let [r, g, b] = pixel.map(f32::from);
    let [cr, cg, cb] = colour.map(|c| f32::from(c.max(1)));
    pixel.iter().any(|c| *c > ground)
        && g > 20.0
        && (r / g - cr / cg).abs() < 0.08
        && (b / g - cb / cg).abs() < 0.08
}

/// Whether a pixel is a tone of any of the body's colours.
fn is_body(pixel: [u8; 3], colours: &[[u8; 3]]) -> bool {
    colours.iter().any(|c| is_tone_of(pixel, *c))
}

#[test]
fn the_viewport_renders_the_skinned_body_and_a_drag_changes_it() {
    let mut harness = rendering(studio_for(None).expect("demo"));
    harness.run_steps(3);
    assert!(harness.state().renders_body(), "the wgpu viewport is installed");
    let colours = harness.state().body_colours().expect("a body");
    assert_eq!(colours, [esk_creatures::Creature::Iguana.colour()], "the creature's colour");
    let before = viewport_pixels(&mut harness);
    let body = before.iter().filter(|p| is_body(**p, &colours)).count();
    save_shot(&mut harness, "perform");
    assert!(body * 20 >= before.len(), "{body} of {} viewport pixels are the body", before.len());

    // Hold the top controller 120 px to the left: the whole body moves.
    let crawling =
        harness.state().session().project().setup.set_by_controller("Crawling").expect("set");
    let from = harness.state().controller_screen(crawling).expect("on screen");
    harness.hover_at(from);
    harness.step();
    harness.drag_at(from);
    harness.step();
    for k in 1..=12 {
        harness.hover_at(from + egui::vec2(-10.0 * k as f32, 0.0));
        harness.step();
    }
    let during = viewport_pixels(&mut harness);
    let changed = before
        .iter()
        .zip(&during)
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 24))
        .count();
    assert!(changed * 100 >= before.len(), "the drag changed {changed} of {} pixels", before.len());
    harness.drop_at(from + egui::vec2(-120.0, 0.0));
    harness.run_steps(2);
    harness.get_by_label("Curves").click();
    harness.run_steps(3);
    save_shot(&mut harness, "curves");
}

#[test]
fn a_gltf_character_opens_with_its_skinned_and_rigid_meshes() {
    let Some(data) = crate::testdata::data_dir("studio gltf character") else { return };
    let path = data.join("gltf/RobotExpressive.glb");
    let mut harness = rendering(studio_for(Some(&path)).expect("opens the character"));
    harness.run_steps(3);
    assert!(harness.state().renders_body(), "the robot's meshes are drawn");
    let colours = harness.state().body_colours().expect("a body");
    let pixels = viewport_pixels(&mut harness);
    let body = pixels.iter().filter(|p| is_body(**p, &colours)).count();
    assert!(body * 20 >= pixels.len(), "{body} of {} pixels are the robot", pixels.len());
    // Its materials show: the orange body and the grey limbs each cover part of the view.
    assert!(colours.len() >= 2, "one colour per material: {colours:?}");
    let shown = colours
        .iter()
        .filter(|c| pixels.iter().filter(|p| is_tone_of(**p, **c)).count() * 200 >= pixels.len())
        .count();
    assert!(shown >= 2, "{shown} of the colours {colours:?} cover 0.5 % of the view each");
    save_shot(&mut harness, "robot");
    assert!(!harness.state().unsaved(), "opening a character is not an edit");
}

/// A textured character shows its texture: colours sampled per vertex, not one flat grey.
#[test]
fn a_textured_character_shows_its_texture_colours() {
    let Some(data) = crate::testdata::data_dir("studio textured character") else { return };
    let path = data.join("gltf/CesiumMan.glb");
    let mut harness = rendering(studio_for(Some(&path)).expect("opens the character"));
    harness.run_steps(3);
    let colours = harness.state().body_colours().expect("a body");
    // CesiumMan's one material is white with a JPEG texture: every vertex takes its texel.
    assert!(colours.len() > 50, "{} distinct vertex colours", colours.len());
    // The texture's logo shows: saturated blue (its sky) and green (its land), colours neither
    // the grey ground nor an untextured body has. Measured 2.7 % and 0.27 % of the view.
    let pixels = viewport_pixels(&mut harness);
    let blue = pixels.iter().filter(|[r, g, b]| *b > r.saturating_add(40) && b > g).count();
    let green = pixels.iter().filter(|[r, g, b]| *g > r.saturating_add(30) && g > b).count();
    assert!(blue * 100 >= pixels.len(), "{blue} of {} pixels blue", pixels.len());
    assert!(green * 1000 >= pixels.len(), "{green} of {} pixels green", pixels.len());
    save_shot(&mut harness, "cesium");
}
