//! Integration tests of esk_core: the iguana's IK, rotations, frames and the hierarchy,
//! zero-allocation evaluation, and setup edits.

mod alloc;
mod banks;
mod bindings;
mod curves;
mod cycle;
mod hierarchy;
mod history;
mod ik;
mod inertialize;
mod lanes;
mod layers;
mod passes;
#[path = "../../../../support/proposals.rs"]
mod proposals;
mod recorder;
mod reduce;
mod rotations;
mod setup_edits;
mod suggest;
mod table2;

use esk_core::{EvalBuffers, Evaluator};
use esk_rig::rotation_angle_between;
use glam::DAffine3;

/// The session's whole timeline baked every `interval` frames.
pub fn bake_session(session: &esk_core::Session, interval: usize) -> esk_core::bake::Bake {
    let project = session.project();
    let (setup, timeline) = (&project.setup, &project.performance.timeline);
    esk_core::bake::bake(session.evaluator(), session.playback(), setup, timeline, interval, |_| {})
}

/// Largest difference between two affine maps, by entry.
pub fn affine_error(a: &DAffine3, b: &DAffine3) -> f64 {
    a.to_cols_array().iter().zip(b.to_cols_array()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Largest difference between two evaluated manipulator states (translation units, radians).
pub fn value_error(a: &esk_core::ManipulatorValue, b: &esk_core::ManipulatorValue) -> f64 {
    a.translation.distance(b.translation).max(rotation_angle_between(a.rotation, b.rotation))
}

/// Evaluates `evaluator` at its rest input into fresh buffers.
pub fn at_rest(evaluator: &Evaluator) -> EvalBuffers {
    let mut buffers = evaluator.buffers();
    evaluator.evaluate(&evaluator.rest_input(), &mut buffers);
    buffers
}

/// The lanes' inputs as [`Evaluator::evaluate_lanes`] takes them.
pub fn lane_views(
    inputs: &[Vec<glam::DVec3>; esk_core::LANES],
) -> [&[glam::DVec3]; esk_core::LANES] {
    std::array::from_fn(|i| inputs[i].as_slice())
}
