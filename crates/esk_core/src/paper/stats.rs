//! The paper's statistics (Tables 3–5) for a project: what it is made of, how many keyframes a
//! bake would have by Eq. 11, how many key groups the reducer keeps, and what sparse baking and
//! reduction cost in accuracy against the dense bake.

use serde::Serialize;

use crate::bake::{Bake, bake, eq11_keyframes};
use crate::evaluator::Evaluator;
use crate::paper::metrics::range;
use crate::performance::{Playback, Timeline};
use crate::reduce::{
    ChannelGroup, FittedHermiteGroup, HermiteGroup, fitted_hermite, fitted_slopes, hermite, reduce,
};
use crate::setup::{SetKind, Setup};

/// Table 4's key-group count for the paper's iguana, the figure to beat.
pub const PAPER_IGUANA_KEY_GROUPS: usize = 1314;

/// Default reduction tolerance: a fraction of each channel's range.
pub const DEFAULT_RANGE_FRACTION: f64 = 0.01;

/// Maya's simplify value tolerance of Table 4 (0.5) in our units: 0.5° on rotation channels,
/// 0.5 cm on translations (Maya's default unit is the centimetre; our scenes are in metres).
/// Its time tolerance (4.0) has no counterpart: our keys stay on frames.
pub const MAYA_LIKE: GroupTolerance =
    GroupTolerance::Absolute { translation: 0.005, rotation_deg: 0.5 };

/// Channel names in bake order.
pub const CHANNELS: [&str; 6] = ["tx", "ty", "tz", "rx", "ry", "rz"];

/// Errors of one channel against the dense bake.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelError {
    /// The manipulator's name.
    pub manipulator: String,
    /// The channel (`tx` … `rz`).
    pub channel: &'static str,
    /// Range of the dense channel (scene units or degrees).
    pub range: f64,
    /// Largest error of the reduced keys, the channel's unit.
    pub reduced_max: f64,
    /// RMS error of the reduced keys.
    pub reduced_rmse: f64,
    /// Largest error of the sparse bake (every `interval`-th frame, linear between).
    pub sampled_max: f64,
    /// RMS error of the sparse bake.
    pub sampled_rmse: f64,
}

/// Everything `esk stats` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Stats {
    /// Sets in the setup.
    pub sets: usize,
    /// Of them, synchronizing.
    pub synchronizing_sets: usize,
    /// Markers over all sets.
    pub markers: usize,
    /// Manipulators.
    pub manipulators: usize,
    /// Frames baked.
    pub frames: usize,
    /// Frame rate, fps.
    pub fps: u32,
    /// Eq. 11 as the paper counts (6 DOF per manipulator), sample intervals 1 and `interval`.
    pub eq11_paper: [(usize, usize); 2],
    /// Eq. 11 with the channels actually animated.
    pub eq11_animated: [(usize, usize); 2],
    /// Channels that change over the clip.
    pub animated_channels: usize,
    /// Reduction: key groups kept (translate and rotate of each manipulator), tolerance.
    pub key_groups: usize,
    /// Groups whose channels never change (one key each, included in `key_groups`).
    pub constant_groups: usize,
    /// The reduction's tolerance as a fraction of each channel's range.
    pub range_fraction: f64,
    /// How the reduced keys play back.
    pub key_shape: KeyShape,
    /// The same reduction with linear keys, for comparison.
    pub key_groups_linear: usize,
    /// With Hermite keys whose tangents are the curve's slope at the key (no fitting).
    pub key_groups_slope_tangents: usize,
    /// At [`MAYA_LIKE`] absolute tolerances instead of the range fraction, fitted keys.
    pub key_groups_maya_like: usize,
    /// Largest reduced error of any channel as a fraction of its range.
    pub reduced_max_fraction: f64,
    /// Per channel: the errors of reduction and sparse baking.
    pub channels: Vec<ChannelError>,
}

fn rmse(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len().max(1) as f64).sqrt()
}

fn max_abs(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// How reduced channel keys play back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum KeyShape {
    /// Straight lines between keys.
    Linear,
    /// Cubic Hermite with each key's tangent the dense curve's slope there.
    Hermite,
    /// Cubic Hermite with each segment's tangents fitted to the frames it spans by least
    /// squares (broken at the keys).
    FittedHermite,
}

/// Reconstruction of `values` from the kept key frames.
pub fn reconstruct(values: &[f64], keys: &[usize], shape: KeyShape) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    for pair in keys.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        // A fitted segment's slopes, once per segment.
        let slopes = (shape == KeyShape::FittedHermite).then(|| fitted_slopes(values, a, b));
        for f in a..b {
            out.push(match (shape, slopes) {
                (KeyShape::FittedHermite, Some(slopes)) => fitted_hermite(values, a, b, slopes, f),
                (KeyShape::Hermite, _) => hermite(values, a, b, f),
                _ => values[a] + (values[b] - values[a]) * (f - a) as f64 / (b - a) as f64,
            });
        }
    }
    if let Some(&last) = keys.last() {
        out.push(values[last]);
    }
    out
}

/// What one key group's error is measured against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GroupTolerance {
    /// A share of each channel's range over the clip.
    RangeFraction(f64),
    /// Absolute: scene units for translations, degrees for rotations (Maya's simplify value
    /// tolerance, one number for both).
    Absolute {
        /// Largest translation error, scene units.
        translation: f64,
        /// Largest rotation error, degrees (of an Euler channel).
        rotation_deg: f64,
    },
}

/// Reduces a dense bake's manipulator channel groups within `tolerance`; returns per
/// manipulator the kept keys of its translate and rotate groups (`None` for a constant group).
pub fn reduce_channels(
    dense: &Bake,
    tolerance: GroupTolerance,
    shape: KeyShape,
) -> Vec<[Option<Vec<usize>>; 2]> {
    (0..dense.channels.len())
        .map(|m| {
            let columns: Vec<Vec<f64>> = (0..6).map(|c| dense.dense_channel(m, c)).collect();
            [0, 3].map(|first| {
                let animated: Vec<usize> =
                    (first..first + 3).filter(|&c| range(&columns[c]) > 1e-9).collect();
                if animated.is_empty() {
                    return None;
                }
                let channels = animated.iter().map(|&c| columns[c].as_slice()).collect();
                // Errors divided by these are compared with 1.
                let scales = animated
                    .iter()
                    .map(|&c| match tolerance {
                        GroupTolerance::RangeFraction(f) => f * range(&columns[c]),
                        GroupTolerance::Absolute { translation, .. } if c < 3 => translation,
                        // The bake keeps rotation channels in degrees.
                        GroupTolerance::Absolute { rotation_deg, .. } => rotation_deg,
                    })
                    .collect();
                Some(match shape {
                    KeyShape::Linear => reduce(&ChannelGroup { channels, scales }, 1.0).keys,
                    KeyShape::Hermite => reduce(&HermiteGroup { channels, scales }, 1.0).keys,
                    KeyShape::FittedHermite => {
                        reduce(&FittedHermiteGroup { channels, scales }, 1.0).keys
                    }
                })
            })
        })
        .collect()
}

/// Key groups of a reduction: its keys, and one for each constant group.
pub fn count_key_groups(reduced: &[[Option<Vec<usize>>; 2]]) -> usize {
    reduced.iter().flatten().map(|keys| keys.as_ref().map_or(1, Vec::len)).sum()
}

/// Computes the statistics of a performance over its timeline, from the same compiled inputs
/// as [`bake`]; `interval` is the sparse bake's sample interval (the paper's 4).
pub fn statistics(
    evaluator: &Evaluator,
    playback: &Playback,
    setup: &Setup,
    timeline: &Timeline,
    interval: usize,
    range_fraction: f64,
    mut progress: impl FnMut(&str, usize, usize),
) -> Stats {
    let frames = timeline.frames as usize;
    let fps = timeline.fps;
    let sets = setup.sets().count();
    let synchronizing_sets =
        setup.sets().filter(|(_, s)| matches!(s.kind, SetKind::Synchronizing { .. })).count();
    let markers = setup.sets().map(|(_, s)| s.markers.len()).sum();
    let manipulators = setup.manipulators().count();
    let dense =
        bake(evaluator, playback, setup, timeline, 1, |done| progress("dense bake", done, frames));
    let sampled_frames = crate::bake::sample_frames(frames, interval).len();
    let sampled = bake(evaluator, playback, setup, timeline, interval, |done| {
        progress("sample bake", done, sampled_frames)
    });
    let by_range = GroupTolerance::RangeFraction(range_fraction);
    let reduced = reduce_channels(&dense, by_range, KeyShape::FittedHermite);
    let key_groups_linear = count_key_groups(&reduce_channels(&dense, by_range, KeyShape::Linear));
    let key_groups_slope_tangents =
        count_key_groups(&reduce_channels(&dense, by_range, KeyShape::Hermite));
    let key_groups_maya_like =
        count_key_groups(&reduce_channels(&dense, MAYA_LIKE, KeyShape::FittedHermite));
    let animated_channels = dense.animated_channels(1e-9);
    let mut channels = Vec::new();
    let mut reduced_max_fraction: f64 = 0.0;
    let (mut key_groups, mut constant_groups) = (0, 0);
    for (m, groups) in reduced.iter().enumerate() {
        for (g, keys) in groups.iter().enumerate() {
            match keys {
                Some(keys) => key_groups += keys.len(),
                None => {
                    key_groups += 1;
                    constant_groups += 1;
                }
            }
            for (c, channel) in CHANNELS.iter().enumerate().skip(3 * g).take(3) {
                let original = dense.dense_channel(m, c);
                let reduced_curve = match keys {
                    Some(keys) => reconstruct(&original, keys, KeyShape::FittedHermite),
                    None => original.clone(),
                };
                let sparse = sampled.dense_channel(m, c);
                let r = range(&original);
                let reduced_max = max_abs(&original, &reduced_curve);
                if r > 1e-9 {
                    reduced_max_fraction = reduced_max_fraction.max(reduced_max / r);
                }
                channels.push(ChannelError {
                    manipulator: dense.channels[m].name.clone(),
                    channel,
                    range: r,
                    reduced_max,
                    reduced_rmse: rmse(&original, &reduced_curve),
                    sampled_max: max_abs(&original, &sparse),
                    sampled_rmse: rmse(&original, &sparse),
                });
            }
        }
    }
    Stats {
        sets,
        synchronizing_sets,
        markers,
        manipulators,
        frames,
        fps,
        eq11_paper: [1, interval].map(|i| (i, eq11_keyframes(frames, 6, manipulators, i))),
        eq11_animated: [1, interval].map(|i| (i, eq11_keyframes(frames, animated_channels, 1, i))),
        animated_channels,
        key_groups,
        constant_groups,
        range_fraction,
        key_shape: KeyShape::FittedHermite,
        key_groups_linear,
        key_groups_slope_tangents,
        key_groups_maya_like,
        reduced_max_fraction,
        channels,
    }
}
