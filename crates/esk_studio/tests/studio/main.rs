//! The studio driven headlessly with egui_kittest: by label, and by drags at the projected
//! screen positions of controllers, handles and markers, on a simulated clock. The render
//! tests run the real wgpu viewport on a software adapter (llvmpipe).

#[path = "../../../../support/testdata.rs"]
#[allow(dead_code)] // the studio tests use its data lookup, not its validator
mod testdata;

mod alloc;
mod banks;
mod bindings;
mod depth;
mod design;
mod edges;
mod finish;
mod follow;
mod handles;
mod novice;
mod perform;
mod pick;
mod render;
mod suggest;

use egui_kittest::Harness;
use esk_studio::{Studio, studio_for};

pub const FPS_STEP: f32 = 1.0 / 30.0;
pub const SIZE: [f32; 2] = [1400.0, 860.0];

/// The studio on the crawling-iguana demo, painter-only (no GPU).
pub fn harness() -> Harness<'static, Studio> {
    let studio = studio_for(None).expect("the demo opens");
    with_studio(studio)
}

pub fn with_studio(studio: Studio) -> Harness<'static, Studio> {
    Harness::builder().with_size(SIZE).with_step_dt(FPS_STEP).build_eframe(|_cc| studio)
}

/// The studio with the wgpu viewport on whatever adapter wgpu finds (llvmpipe in CI).
pub fn rendering(studio: Studio) -> Harness<'static, Studio> {
    Harness::builder()
        .with_size(SIZE)
        .with_step_dt(FPS_STEP)
        .wgpu()
        .build_eframe(|cc| studio.with_renderer(cc))
}

/// A press at `from`, `steps` moves to `to` one frame each, and a release there.
pub fn drag(harness: &mut Harness<'_, Studio>, from: egui::Pos2, to: egui::Pos2, steps: usize) {
    harness.hover_at(from);
    harness.step();
    harness.drag_at(from);
    harness.step();
    for k in 1..=steps {
        harness.hover_at(from + (to - from) * (k as f32 / steps as f32));
        harness.step();
    }
    harness.drop_at(to);
    harness.run_steps(2);
}

/// A press and release at `at` (with shift held when `shift`), then a frame.
pub fn click_at(harness: &mut Harness<'_, Studio>, at: egui::Pos2, shift: bool) {
    let modifiers = if shift { egui::Modifiers::SHIFT } else { egui::Modifiers::NONE };
    harness.hover_at(at);
    harness.step();
    harness.event(egui::Event::ModifiersChanged(modifiers));
    for pressed in [true, false] {
        let button = egui::PointerButton::Primary;
        harness.event(egui::Event::PointerButton { pos: at, button, pressed, modifiers });
        harness.step();
    }
    harness.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    harness.step();
}

/// Saves a full-window render for the README (`docs/studio/NAME.png`).
pub fn save_shot(harness: &mut Harness<'_, Studio>, name: &str) {
    let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/studio");
    std::fs::create_dir_all(&docs).expect("docs/studio");
    let image = harness.render().expect("renders");
    image.save(docs.join(format!("{name}.png"))).expect("png written");
}
