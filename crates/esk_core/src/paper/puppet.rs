//! Cycle puppets from clips (issue #19 §3): the clip's cycle, found as the imitation finds it,
//! sampled at N phases into a ring of markers ([`crate::cycle::ring_markers`]), so circling
//! one controller plays the cycle. Measured like the imitation's variants: the controller
//! going once round the inner ring at constant speed, compared with the clip halfway between
//! markers, where interpolation is weakest.

use std::f64::consts::TAU;

use esk_rig::{Transform, local_to_model};
use glam::{DAffine3, DVec3};
use serde::Serialize;

use super::imitate::{
    ImitateError, ImitateOptions, KeyChoice, KeyPoses, RoleMap, build_rig, channels_of,
    clip_signal, find_cycle, leg_length, order_of, values_at,
};
use crate::character::Character;
use crate::cycle::ring_markers;
use crate::evaluator::Evaluator;
use crate::history::Command;
use crate::manipulator::{ManipulatorId, ManipulatorValue};
use crate::setup::Setup;

/// Phases a cycle puppet has by default (markers on its inner ring).
pub const DEFAULT_PHASES: usize = 8;

/// A clip's cycle sampled for a puppet.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipCycle {
    /// The cycle's first frame in the clip.
    pub start: usize,
    /// Its length, frames.
    pub period: usize,
    /// `poses[k]`: the manipulators' values at phase k/N (one per manipulator asked for).
    pub poses: Vec<Vec<ManipulatorValue>>,
}

/// The clip's value of every manipulator at fractional cycle position `u` (frames from the
/// cycle's start, wrapping at its period): translation lerped, rotation slerped.
fn value_at(
    values: &[Vec<ManipulatorValue>],
    start: usize,
    period: usize,
    u: f64,
) -> Vec<ManipulatorValue> {
    let u = u.rem_euclid(period as f64);
    let (i, s) = (u.floor() as usize, u.fract());
    let (a, b) = (&values[start + i], &values[start + (i + 1) % period]);
    a.iter()
        .zip(b)
        .map(|(a, b)| ManipulatorValue {
            translation: a.translation.lerp(b.translation, s),
            rotation: a.rotation.slerp(b.rotation, s),
        })
        .collect()
}

/// Every manipulator of `ids` (in `setup`) per clip frame.
fn clip_values(
    character: &Character,
    setup: &Setup,
    ids: &[ManipulatorId],
    locals: &[Vec<Transform>],
) -> Vec<Vec<ManipulatorValue>> {
    let mut model = vec![DAffine3::IDENTITY; character.skeleton.len()];
    locals
        .iter()
        .map(|frame| {
            local_to_model(&character.skeleton, frame, &mut model);
            values_at(setup, ids, &model, frame)
        })
        .collect()
}

/// The cycle of `locals` (a clip on `character`'s skeleton at `fps`) — found from the legs as
/// [`super::imitate::imitate`] finds it — sampled at `phases` phases for `ids`, manipulators
/// of `setup` on that skeleton.
pub fn clip_cycle(
    character: &Character,
    setup: &Setup,
    ids: &[ManipulatorId],
    locals: &[Vec<Transform>],
    fps: f64,
    roles: &RoleMap,
    phases: usize,
) -> Result<ClipCycle, ImitateError> {
    // The imitation's own rig finds the cycle, so both measure the same one.
    let options = ImitateOptions {
        key_poses: KeyPoses::PAPER,
        sides: false,
        key_choice: KeyChoice::Simplify,
    };
    let (rig, groups) = build_rig(character, roles, options)?;
    let rig_ids: Vec<ManipulatorId> = rig.manipulators().map(|(id, _)| id).collect();
    let rig_values = clip_values(character, &rig, &rig_ids, locals);
    let signal = clip_signal(&groups, &rig_ids, &rig_values, leg_length(character, roles));
    let (start, period) = find_cycle(&signal, fps)?;
    let values = clip_values(character, setup, ids, locals);
    let poses = (0..phases.max(3))
        .map(|k| value_at(&values, start, period, period as f64 * k as f64 / phases.max(3) as f64))
        .collect();
    Ok(ClipCycle { start, period, poses })
}

/// How a cycle puppet plays its clip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PuppetResult {
    /// Markers on the inner ring.
    pub phases: usize,
    /// Range-normalised mean absolute error halfway between markers, percent, over the
    /// channels the clip moves (each channel's range from the whole cycle).
    pub mae_percent: f64,
    /// The largest change across the phase seam (half a frame either side of phase 0), as a
    /// share of the clip's largest frame-to-frame change in the same channel.
    pub seam_ratio: f64,
}

/// The puppet of the imitation's manipulators (`setup`, `ids`: every one, `values` per clip
/// frame) over the cycle `start..start + period`, measured as [`PuppetResult`] says.
pub(super) fn measure(
    character: &Character,
    setup: &Setup,
    ids: &[ManipulatorId],
    values: &[Vec<ManipulatorValue>],
    (start, period): (usize, usize),
    leg_length: f64,
) -> Result<PuppetResult, ImitateError> {
    let phases = DEFAULT_PHASES;
    let poses: Vec<Vec<ManipulatorValue>> = (0..phases)
        .map(|k| value_at(values, start, period, period as f64 * k as f64 / phases as f64))
        .collect();
    let centre = DVec3::new(0.0, leg_length, 0.0);
    let mut puppet = setup.clone();
    let set = puppet.set_add_individual(character, "Cycle", ids.to_vec(), centre)?;
    for marker in ring_markers(&poses, centre, leg_length)? {
        puppet.marker_add(set, marker)?;
    }
    let evaluator = Evaluator::new(character, &puppet)?;
    let slot = evaluator.slot(set).expect("compiled");
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    // The controller at cycle position u (frames), once round the inner ring per period.
    let mut played = |u: f64| {
        let angle = TAU * u / period as f64;
        input[slot] = centre + leg_length * DVec3::new(angle.cos(), 0.0, angle.sin());
        evaluator.evaluate(&input, &mut buffers);
        ids.iter()
            .map(|id| buffers.values[evaluator.manipulator_slot(*id).expect("compiled")])
            .collect::<Vec<_>>()
    };
    let manipulators: Vec<_> =
        ids.iter().map(|id| puppet.manipulator(*id).expect("listed").clone()).collect();
    // Channels as six numbers, angles unwrapped near the clip's own at the same place.
    let channels = |pose: &[ManipulatorValue], near: Option<&[[f64; 6]]>| -> Vec<[f64; 6]> {
        pose.iter()
            .zip(&manipulators)
            .enumerate()
            .map(|(i, (v, m))| channels_of(v, order_of(m), near.map(|n| n[i])))
            .collect()
    };
    let mut clip: Vec<Vec<[f64; 6]>> = Vec::with_capacity(period + 1);
    for f in 0..=period {
        let pose = value_at(values, start, period, f as f64);
        let near = clip.last().map(Vec::as_slice);
        clip.push(channels(&pose, near));
    }
    let before = channels(&played(-0.5), None);
    let after = channels(&played(0.5), Some(&before));
    // Halfway between markers: the clip's channels and the puppet's, once each.
    let halfway: Vec<_> = (0..phases)
        .map(|k| {
            let u = period as f64 * (k as f64 + 0.5) / phases as f64;
            let reference = channels(&value_at(values, start, period, u), None);
            let puppet_pose = channels(&played(u), Some(&reference));
            (reference, puppet_pose)
        })
        .collect();
    let mut sum = 0.0;
    let mut count = 0usize;
    let mut seam_ratio = 0.0_f64;
    for (i, m) in manipulators.iter().enumerate() {
        for c in (0..6).filter(|c| m.mask.has(*c)) {
            let series: Vec<f64> = clip[..period].iter().map(|v| v[i][c]).collect();
            let (lo, hi) = series
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
            if hi - lo < 1e-9 {
                continue; // the clip never moves it
            }
            let error: f64 = halfway.iter().map(|(r, p)| (p[i][c] - r[i][c]).abs()).sum();
            sum += 100.0 * error / (phases as f64 * (hi - lo));
            count += 1;
            let step =
                (1..=period).map(|f| (clip[f][i][c] - clip[f - 1][i][c]).abs()).fold(0.0, f64::max);
            seam_ratio = seam_ratio.max((after[i][c] - before[i][c]).abs() / step.max(1e-12));
        }
    }
    Ok(PuppetResult { phases, mae_percent: sum / count.max(1) as f64, seam_ratio })
}

/// What [`cycle_set`] made: the edit and the cycle it sampled.
#[derive(Debug, Clone)]
pub struct CycleSet {
    /// One undoable edit: a bank and manipulators where missing, the set, its markers.
    pub command: Command,
    /// The clip's cycle and its phase poses.
    pub cycle: ClipCycle,
    /// Manipulators the edit adds (the imitation's, where the setup drives none of their
    /// joints), by name.
    pub added: Vec<String>,
}

/// A cycle puppet of a clip on `character`'s own skeleton, as an edit of `setup`: the
/// imitation's manipulators (reusing any of `setup`'s that drive the same joints), an
/// individual set `name` over them in bank `bank` (made when `setup` has none by that name),
/// its inner ring registered with the cycle's poses at `phases` phases and its outer ring with
/// them exaggerated. Circling the controller plays the cycle; at the ring's centre it rests on
/// the cycle's mean pose.
pub fn cycle_set(
    character: &Character,
    setup: &Setup,
    clip: (&[Vec<Transform>], f64),
    roles: &RoleMap,
    name: &str,
    bank: &str,
    phases: usize,
) -> Result<CycleSet, ImitateError> {
    let (locals, fps) = clip;
    let skeleton = &character.skeleton;
    let options = ImitateOptions {
        key_poses: KeyPoses::PAPER,
        sides: false,
        key_choice: KeyChoice::Simplify,
    };
    let (rig, _) = build_rig(character, roles, options)?;
    let mut scratch = setup.clone();
    let mut commands = Vec::new();
    let bank_id = crate::cycle::bank_named(&mut scratch, &mut commands, bank)?;
    let mut ids = Vec::new();
    let mut added = Vec::new();
    for (_, wanted) in rig.manipulators() {
        let joints = wanted.driven_joints(skeleton);
        let same = scratch.manipulators().find(|(_, m)| m.driven_joints(skeleton) == joints);
        let id = match same {
            Some((id, _)) => id,
            None => {
                commands.push(Command::ManipulatorAdd(wanted.clone()));
                added.push(wanted.name.clone());
                scratch.manipulator_add(skeleton, wanted.clone())?
            }
        };
        ids.push(id);
    }
    let cycle = clip_cycle(character, &scratch, &ids, locals, fps, roles, phases)?;
    let leg = leg_length(character, roles);
    let hips = character.rest_model[roles[&super::imitate::Role::Hips].index()].translation;
    let rings = (hips + DVec3::Y * 1.2 * leg, 0.5 * leg);
    crate::cycle::ring_set(
        character,
        &mut scratch,
        &mut commands,
        bank_id,
        name,
        ids,
        &cycle.poses,
        rings,
    )?;
    Ok(CycleSet { command: Command::Batch(commands), cycle, added })
}
