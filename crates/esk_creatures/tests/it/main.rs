//! Integration tests of the built-in creatures: the paper's demos on their baked clips (the
//! README's demo figures), the iguana's Table 3 setup, the generated bodies, and snapshots of
//! every demo's bake.

mod demos;
mod iguana;
mod meshes;
mod snapshots;
mod story;

/// The session's whole timeline baked every `interval` frames.
pub fn bake_session(session: &esk_core::Session, interval: usize) -> esk_core::bake::Bake {
    let project = session.project();
    let (setup, timeline) = (&project.setup, &project.performance.timeline);
    esk_core::bake::bake(session.evaluator(), session.playback(), setup, timeline, interval, |_| {})
}
