//! Cycles from markers: a synchronizing set's markers made phase by phase from its children's
//! (a mirrored side half a cycle apart, for a walk rather than a hop), and a looping key curve
//! through a set's markers. Both are edits a person could make marker by marker; these make
//! them in one undoable command.

use glam::DVec3;

use crate::character::Character;
use crate::keys::{ControllerKey, Interpolation, KeyCurve};
use crate::manipulator::ManipulatorValue;
use crate::performance::LayerId;
use crate::rotation::{chordal_mean, from_log, to_log};
use crate::suggest::symmetry::swap_side;
use crate::{
    BankId, Command, ManipulatorId, Marker, MarkerOutputs, SetId, SetKind, Setup, SetupError,
};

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
    /// A cycle puppet's poses: fewer than three phases, or phases of different sizes.
    #[error("a cycle ring needs three or more poses of one size each ({0})")]
    Poses(String),
    /// A ring radius that is not finite and positive.
    #[error("the ring's radius {0} is not finite and positive")]
    Radius(f64),
    /// The document refused an edit.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The layer to make a cycle of is not there or has no cycle.
    #[error("{0}")]
    Layer(String),
    /// The setup does not compile.
    #[error(transparent)]
    Compile(#[from] crate::CompileError),
}

/// The outer ring's radius, as a multiple of the inner ring's.
pub const OUTER_RING: f64 = 1.5;
/// How far the outer ring's poses are pushed from the cycle's mean pose.
pub const EXAGGERATION: f64 = 1.5;

/// A cycle puppet's markers: `poses[k]` is the cycle's pose at phase k/N (one value per
/// manipulator of the set, in its order). The inner ring — radius `radius` about `centre` in
/// the set frame's x–z plane, marker k at angle 2πk/N from +x toward +z — is registered with
/// the poses; the outer ring, [`OUTER_RING`] × the radius at the same angles, with the poses
/// [`EXAGGERATION`] × as far from the cycle's mean (translations from their mean, rotations in
/// the log map about their chordal mean). Circling the controller plays the cycle: angle is
/// phase, angular speed is playback speed, radius is amplitude. The ring closes on itself, so
/// the phase seam blends like any other pair of neighbours.
pub fn ring_markers(
    poses: &[Vec<ManipulatorValue>],
    centre: DVec3,
    radius: f64,
) -> Result<Vec<Marker>, CycleError> {
    let n = poses.len();
    let width = poses.first().map_or(0, Vec::len);
    if n < 3 || width == 0 || poses.iter().any(|p| p.len() != width) {
        let sizes: Vec<String> = poses.iter().map(|p| p.len().to_string()).collect();
        return Err(CycleError::Poses(format!("{n} poses of {}", sizes.join(", "))));
    }
    if !(radius.is_finite() && radius > 0.0) {
        return Err(CycleError::Radius(radius));
    }
    // The cycle's mean pose, manipulator by manipulator.
    let means: Vec<ManipulatorValue> = (0..width)
        .map(|m| {
            let translation = poses.iter().map(|p| p[m].translation).sum::<DVec3>() / n as f64;
            let rotations: Vec<_> = poses.iter().map(|p| p[m].rotation).collect();
            ManipulatorValue { translation, rotation: chordal_mean(&rotations).rotation }
        })
        .collect();
    let exaggerated = |pose: &[ManipulatorValue]| -> Vec<ManipulatorValue> {
        pose.iter()
            .zip(&means)
            .map(|(v, mean)| ManipulatorValue {
                translation: mean.translation + (v.translation - mean.translation) * EXAGGERATION,
                rotation: from_log(mean.rotation, to_log(mean.rotation, v.rotation) * EXAGGERATION),
            })
            .collect()
    };
    let at = |k: usize, r: f64| {
        let angle = std::f64::consts::TAU * k as f64 / n as f64;
        centre + DVec3::new(angle.cos(), 0.0, angle.sin()) * r
    };
    let inner = poses.iter().enumerate().map(|(k, pose)| Marker {
        position: at(k, radius),
        outputs: MarkerOutputs::Pose(pose.clone()),
    });
    let outer = poses.iter().enumerate().map(|(k, pose)| Marker {
        position: at(k, radius * OUTER_RING),
        outputs: MarkerOutputs::Pose(exaggerated(pose)),
    });
    Ok(inner.chain(outer).collect())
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

/// The bank called `name`, added to `scratch` (and the add to `commands`) when missing.
pub(crate) fn bank_named(
    scratch: &mut Setup,
    commands: &mut Vec<Command>,
    name: &str,
) -> Result<BankId, SetupError> {
    if let Some(id) = scratch.bank_by_name(name) {
        return Ok(id);
    }
    commands.push(Command::BankAdd { name: name.to_owned() });
    scratch.bank_add(name)
}

/// A cycle puppet of `poses` (one per phase, over `ids`) as edits appended to `commands`: an
/// individual set `name` in `bank` with its controller resting at `centre_world` (the rings'
/// centre) and [`ring_markers`] of `radius` about it. `scratch` is the setup as the commands
/// so far leave it; the new set is made there too. Returns its id.
#[allow(clippy::too_many_arguments)] // the edit's every part, named
pub(crate) fn ring_set(
    character: &Character,
    scratch: &mut Setup,
    commands: &mut Vec<Command>,
    bank: BankId,
    name: &str,
    ids: Vec<ManipulatorId>,
    poses: &[Vec<ManipulatorValue>],
    (centre_world, radius): (DVec3, f64),
) -> Result<SetId, CycleError> {
    let set = scratch.set_add_individual_in(character, bank, name, ids.clone(), centre_world)?;
    let centre = match scratch.frame(&character.skeleton, set)? {
        crate::Frame::World => centre_world,
        crate::Frame::Joint(j) => esk_rig::rigid(&character.rest_model[j.index()])
            .inverse()
            .transform_point3(centre_world),
    };
    commands.push(Command::SetAddIndividual {
        bank,
        name: name.to_owned(),
        manipulators: ids,
        controller: centre,
    });
    for marker in ring_markers(poses, centre, radius)? {
        commands.push(Command::MarkerAdd { set, marker });
    }
    Ok(set)
}

/// A cycle puppet of a layer's cycle — a looped take or a keyed layer — as one edit: the
/// manipulators its controller's hierarchy drives, sampled at `phases` phases over the
/// layer's span as the performance plays, made a set `name` in bank `bank` (made when
/// missing; it cannot be the layer's own bank, where those manipulators are taken). Returns
/// the edit and the cycle's length in frames.
pub fn layer_cycle_set(
    character: &Character,
    project: &crate::Project,
    layer: LayerId,
    (name, bank): (&str, &str),
    phases: usize,
) -> Result<(Command, f64), CycleError> {
    let performance = &project.performance;
    let found = performance.layer(layer).map_err(|e| CycleError::Layer(e.to_string()))?;
    let span = found.span();
    if span.len().is_nan() || span.len() < 2.0 {
        return Err(CycleError::Layer(format!("layer {} spans {} frames", layer.0, span.len())));
    }
    let setup = &project.setup;
    let mut ids: Vec<ManipulatorId> = Vec::new();
    for set in setup.hierarchy(found.controller) {
        if let Ok(crate::SpatialSet { kind: SetKind::Individual { manipulators }, .. }) =
            setup.set(set)
        {
            for m in manipulators {
                if !ids.contains(m) {
                    ids.push(*m);
                }
            }
        }
    }
    if ids.is_empty() {
        return Err(CycleError::Layer(format!(
            "layer {}'s controller drives no manipulator",
            layer.0
        )));
    }
    let evaluator = crate::Evaluator::new(character, setup)?;
    let playback = crate::Playback::new(performance, &evaluator);
    let slots: Vec<usize> = ids.iter().filter_map(|m| evaluator.manipulator_slot(*m)).collect();
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    let n = phases.max(3);
    let poses: Vec<Vec<ManipulatorValue>> = (0..n)
        .map(|k| {
            let frame = span.start + span.len() * k as f64 / n as f64;
            playback.evaluate(&evaluator, frame, &mut input, &mut buffers);
            slots.iter().map(|s| buffers.values[*s]).collect()
        })
        .collect();
    let mut scratch = setup.clone();
    let mut commands = Vec::new();
    let bank = bank_named(&mut scratch, &mut commands, bank)?;
    let extent = character.rest_extent();
    let root = character.rest_model.first().map_or(DVec3::ZERO, |m| m.translation);
    let rings = (root + DVec3::Y * 0.6 * extent, 0.15 * extent);
    ring_set(character, &mut scratch, &mut commands, bank, name, ids, &poses, rings)?;
    Ok((Command::Batch(commands), span.len()))
}
