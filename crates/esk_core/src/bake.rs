//! Bake (DESIGN §6): a performance evaluated every frame or every N frames into joint TRS
//! tracks and manipulator channel curves, with the in-between frames of a sparse bake
//! reconstructed linearly for error figures.

use std::f64::consts::PI;

use esk_rig::{EulerOrder, Transform};
use glam::DVec3;

use crate::evaluator::{Evaluator, LANES};
use crate::manipulator::{ManipulatorKind, ManipulatorValue};
use crate::performance::{Playback, Timeline};
use crate::rotation::unwrap_near;
use crate::setup::Setup;

/// One manipulator's six channels over the baked frames: translation in scene units and
/// rotation as Euler angles in degrees (the joint's rotate order, XYZ for IK handles and
/// locators), unwrapped frame to frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelCurves {
    /// The manipulator's name.
    pub name: String,
    /// The order the rotation channels compose in.
    pub order: EulerOrder,
    /// `[tx, ty, tz, rx, ry, rz]` per baked frame.
    pub values: Vec<[f64; 6]>,
}

/// A baked performance.
#[derive(Debug, Clone, PartialEq)]
pub struct Bake {
    /// Frame rate, fps.
    pub fps: u32,
    /// Frames of the dense timeline (`0..frames`).
    pub frames: usize,
    /// Frames between evaluated frames (1: every frame).
    pub sample_interval: usize,
    /// The frames actually evaluated: every `sample_interval`-th, and always the last.
    pub sampled: Vec<usize>,
    /// Joint locals per sampled frame (`joints[k][joint]`).
    pub joints: Vec<Vec<Transform>>,
    /// Per manipulator, in the setup's order.
    pub channels: Vec<ChannelCurves>,
    /// Frames a key reduction keeps (each contact's edges and the ends of its blends).
    pub keep: Vec<usize>,
}

/// The frames a bake of `frames` frames every `interval` evaluates.
pub fn sample_frames(frames: usize, interval: usize) -> Vec<usize> {
    let interval = interval.max(1);
    let mut sampled: Vec<usize> = (0..frames).step_by(interval).collect();
    if frames > 0 && sampled.last() != Some(&(frames - 1)) {
        sampled.push(frames - 1);
    }
    sampled
}

/// Bakes the timeline's frames (`0..timeline.frames`) every `interval` frames: `playback`
/// fills the input of `evaluator`, compiled from `setup`, which names the channels. `progress`
/// is called with the number of frames done.
pub fn bake(
    evaluator: &Evaluator,
    playback: &Playback,
    setup: &Setup,
    timeline: &Timeline,
    interval: usize,
    mut progress: impl FnMut(usize),
) -> Bake {
    let frames = timeline.frames as usize;
    let sampled = sample_frames(frames, interval);
    let manipulators: Vec<(String, usize, EulerOrder)> = setup
        .manipulators()
        .filter_map(|(id, m)| {
            let order = match m.kind {
                ManipulatorKind::Joint { rotate_order, .. } => rotate_order,
                _ => EulerOrder::Xyz,
            };
            Some((m.name.clone(), evaluator.manipulator_slot(id)?, order))
        })
        .collect();
    let mut channels: Vec<ChannelCurves> = manipulators
        .iter()
        .map(|(name, _, order)| ChannelCurves {
            name: name.clone(),
            order: *order,
            values: Vec::with_capacity(sampled.len()),
        })
        .collect();
    let mut joints = Vec::with_capacity(sampled.len());
    if playback.frame_by_frame() {
        // Banks switch or feet are pinned: frame by frame through the playback.
        let mut input = evaluator.rest_input();
        let mut buffers = evaluator.buffers();
        for (done, &frame) in sampled.iter().enumerate() {
            playback.evaluate(evaluator, frame as f64, &mut input, &mut buffers);
            joints.push(buffers.locals.clone());
            for ((_, slot, order), curves) in manipulators.iter().zip(&mut channels) {
                push_channels(curves, *order, buffers.values[*slot]);
            }
            progress(done + 1);
        }
        let interval = interval.max(1);
        let keep = playback.key_frames(frames);
        return Bake {
            fps: timeline.fps,
            frames,
            sample_interval: interval,
            sampled,
            joints,
            channels,
            keep,
        };
    }
    // Frames are independent (an evaluation keeps no state): LANES of them at a time.
    let mut lanes = evaluator.lane_buffers();
    let mut inputs = [(); LANES].map(|_| evaluator.rest_input());
    for (first, group) in (0..).step_by(LANES).zip(sampled.chunks(LANES)) {
        // A short last group repeats its last frame in the spare lanes.
        for (i, input) in inputs.iter_mut().enumerate() {
            playback.input_at(group[i.min(group.len() - 1)] as f64, input);
        }
        evaluator.evaluate_lanes(std::array::from_fn(|i| inputs[i].as_slice()), &mut lanes);
        for lane in 0..group.len() {
            joints.push(lanes.locals.iter().map(|l| l.lane(lane)).collect());
            for ((_, slot, order), curves) in manipulators.iter().zip(&mut channels) {
                push_channels(curves, *order, lanes.values[*slot].lane(lane));
            }
            progress(first + lane + 1);
        }
    }
    let sample_interval = interval.max(1);
    Bake { fps: timeline.fps, frames, sample_interval, sampled, joints, channels, keep: Vec::new() }
}

/// Appends a manipulator value as translation and Euler degrees, unwrapped near the last.
fn push_channels(curves: &mut ChannelCurves, order: EulerOrder, value: ManipulatorValue) {
    let mut angles = order.from_quat(value.rotation);
    if let Some(previous) = curves.values.last() {
        let near = DVec3::new(previous[3], previous[4], previous[5]) * (PI / 180.0);
        angles = DVec3::new(
            unwrap_near(angles.x, near.x),
            unwrap_near(angles.y, near.y),
            unwrap_near(angles.z, near.z),
        );
    }
    let t = value.translation;
    let r = angles * (180.0 / PI);
    curves.values.push([t.x, t.y, t.z, r.x, r.y, r.z]);
}

impl Bake {
    /// Channel `c` of manipulator `m` at every dense frame, linear between sampled frames.
    pub fn dense_channel(&self, m: usize, c: usize) -> Vec<f64> {
        let values = &self.channels[m].values;
        dense(&self.sampled, self.frames, |k| values[k][c], |a, b, s| a + (b - a) * s)
    }

    /// Joint locals at every dense frame: translations and scales linear, rotations slerped.
    pub fn dense_joints(&self) -> Vec<Vec<Transform>> {
        let joints = &self.joints;
        dense(
            &self.sampled,
            self.frames,
            |k| joints[k].clone(),
            |a, b, s| {
                a.iter()
                    .zip(&b)
                    .map(|(x, y)| Transform {
                        translation: x.translation.lerp(y.translation, s),
                        rotation: x.rotation.slerp(y.rotation, s),
                        scale: x.scale.lerp(y.scale, s),
                    })
                    .collect()
            },
        )
    }

    /// The number of channels that change over the bake (more than `epsilon`).
    pub fn animated_channels(&self, epsilon: f64) -> usize {
        self.channels
            .iter()
            .map(|curves| {
                (0..6)
                    .filter(|&c| {
                        let (lo, hi) = curves
                            .values
                            .iter()
                            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                                (lo.min(v[c]), hi.max(v[c]))
                            });
                        hi - lo > epsilon
                    })
                    .count()
            })
            .sum()
    }
}

fn dense<T>(
    sampled: &[usize],
    frames: usize,
    at: impl Fn(usize) -> T,
    lerp: impl Fn(T, T, f64) -> T,
) -> Vec<T> {
    let mut out = Vec::with_capacity(frames);
    for frame in 0..frames {
        let k = sampled.partition_point(|&f| f <= frame).saturating_sub(1);
        let (a, b) = (sampled[k], sampled.get(k + 1).copied().unwrap_or(sampled[k]));
        if frame == a || b == a {
            out.push(at(k));
        } else {
            out.push(lerp(at(k), at(k + 1), (frame - a) as f64 / (b - a) as f64));
        }
    }
    out
}

/// DESIGN §6, Eq. 11: the approximate keyframe count of a bake as the paper counts it,
/// `frames × dofs × manipulators / (3 × sample interval)`.
pub fn eq11_keyframes(frames: usize, dofs: usize, manipulators: usize, interval: usize) -> usize {
    frames * dofs * manipulators / (3 * interval.max(1))
}
