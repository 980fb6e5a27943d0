//! Cycles from markers: a synchronizing set's markers made phase by phase from its children's
//! (a mirrored side half a cycle apart, for a walk rather than a hop), and a looping key curve
//! through a set's markers. Both are edits a person could make marker by marker; these make
//! them in one undoable command.

use glam::DVec3;

use crate::keys::{ControllerKey, Interpolation, KeyCurve};
use crate::suggest::symmetry::swap_side;
use crate::{Command, Marker, MarkerOutputs, SetId, SetKind, Setup, SetupError};

/// Why a cycle cannot be made from the markers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CycleError {
    /// Phase markers are made for synchronizing sets only.
    #[error("{0} is not a synchronizing set: its markers are poses, made by posing")]
    NotSynchronizing(String),
    /// The set has markers of its own already.
    #[error("{0} has markers already: delete them to make them from its children")]
    HasMarkers(String),
    /// The children's marker counts differ, so their phases do not line up.
    #[error("{set}'s children have different numbers of markers ({counts}): phases need one each")]
    Uneven {
        /// The synchronizing set.
        set: String,
        /// Each child's name and count.
        counts: String,
    },
    /// A set with fewer than two markers has no cycle.
    #[error("{0} has fewer than two markers: a cycle needs at least two")]
    TooFew(String),
    /// The timeline is too short for a key per marker.
    #[error("a cycle of {frames} frames is too short for {markers} keys")]
    Short {
        /// The cycle's length, frames.
        frames: f64,
        /// Markers to key.
        markers: usize,
    },
    /// The document refused an edit.
    #[error(transparent)]
    Setup(#[from] SetupError),
}

/// The markers of synchronizing set `set`, one per phase: marker k puts each child at its own
/// marker k. With `alternate`, a child named as an earlier child with the side word swapped
/// ("R foot" after "L foot") takes its marker k + n/2 instead (n markers each; half a cycle,
/// rounded down), so the sides alternate. The markers are laid out about the set's controller
/// as the first child's are about its own. One batch of marker additions.
pub fn phase_markers(setup: &Setup, set: SetId, alternate: bool) -> Result<Command, CycleError> {
    let sync = setup.set(set)?;
    let SetKind::Synchronizing { children } = &sync.kind else {
        return Err(CycleError::NotSynchronizing(sync.name.clone()));
    };
    if !sync.markers.is_empty() {
        return Err(CycleError::HasMarkers(sync.name.clone()));
    }
    let children = children.iter().map(|c| setup.set(*c)).collect::<Result<Vec<_>, _>>()?;
    let n = children.first().map_or(0, |c| c.markers.len());
    if children.iter().any(|c| c.markers.len() != n) {
        let counts =
            children.iter().map(|c| format!("{} {}", c.name, c.markers.len())).collect::<Vec<_>>();
        return Err(CycleError::Uneven { set: sync.name.clone(), counts: counts.join(", ") });
    }
    if n < 2 {
        return Err(CycleError::TooFew(sync.name.clone()));
    }
    let offsets: Vec<usize> = children
        .iter()
        .enumerate()
        .map(|(j, child)| {
            let mirrors_earlier = children[..j]
                .iter()
                .any(|earlier| swap_side(&earlier.name).is_some_and(|m| m == child.name));
            if alternate && mirrors_earlier { n / 2 } else { 0 }
        })
        .collect();
    let first = children[0];
    let commands = (0..n)
        .map(|k| {
            let positions: Vec<DVec3> = children
                .iter()
                .zip(&offsets)
                .map(|(child, offset)| child.markers[(k + offset) % n].position)
                .collect();
            let position = sync.controller + (first.markers[k].position - first.controller);
            let marker = Marker { position, outputs: MarkerOutputs::Controllers(positions) };
            Command::MarkerAdd { set, marker }
        })
        .collect();
    Ok(Command::Batch(commands))
}

/// A looping curve through `set`'s markers in order: marker k keyed at frame k·frames/n, the
/// curve repeating every `frames` frames from frame 0 (so it returns to the first marker).
pub fn marker_cycle(setup: &Setup, set: SetId, frames: f64) -> Result<KeyCurve, CycleError> {
    let source = setup.set(set)?;
    let n = source.markers.len();
    if n < 2 {
        return Err(CycleError::TooFew(source.name.clone()));
    }
    let step = frames / n as f64;
    // NaN fails too.
    if step.is_nan() || step < 1.0 {
        return Err(CycleError::Short { frames, markers: n });
    }
    let keys = source
        .markers
        .iter()
        .enumerate()
        .map(|(k, m)| ControllerKey::new(k as f64 * step, m.position))
        .collect();
    Ok(KeyCurve::new(keys, Interpolation::CatmullRom).cyclic(frames))
}
