//! Key reduction (DESIGN §6): one algorithm, two uses, the error measured on exactly the curve
//! that is written (linear or slerp between the kept keys).
//!
//! Bottom-up: every frame starts as a key; the key whose removal costs least (the largest
//! error of the merged segment) goes first, until the cheapest removal would exceed the
//! tolerance. DESIGN §6 describes insert-at-worst-then-remove; that greedy is not monotone in the
//! tolerance (a property test found 3 keys at τ and 4 at 1.05 τ). Here the removal order does not
//! depend on the tolerance, which only decides where to stop, so a larger tolerance always
//! removes at least as many keys.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use esk_rig::{Transform, rotation_angle_between};
use glam::{DQuat, DVec3};

/// A sampled curve the reducer can thin out: the error at `frame` when it is reconstructed by
/// interpolating between the keys at frames `a` and `b` (`a < frame < b`).
pub trait Track {
    /// Number of frames.
    fn frames(&self) -> usize;
    /// Error at `frame` between the original and the interpolation from `a` to `b`.
    fn error(&self, a: usize, b: usize, frame: usize) -> f64;

    /// The largest error over the frames strictly between `a` and `b`, or infinity as soon as
    /// one exceeds `tolerance`. Tracks override it to set up the interpolation once.
    fn segment_error(&self, a: usize, b: usize, tolerance: f64) -> f64 {
        let mut worst: f64 = 0.0;
        for f in (a + 1)..b {
            let e = self.error(a, b, f);
            if e > tolerance || e.is_nan() {
                return f64::INFINITY;
            }
            worst = worst.max(e);
        }
        worst
    }
}

/// What a reduction kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// Kept frames, ascending; always the first and the last.
    pub keys: Vec<usize>,
    /// The largest error over all frames of the reconstructed curve.
    pub max_error: f64,
}

/// The merged segment's largest error, or `f64::INFINITY` as soon as one frame exceeds
/// `tolerance`: such a key is never removed at this tolerance, so its exact cost cannot change
/// the removal order of the keys that are (the result equals the uncapped one).
fn segment_error(track: &impl Track, a: usize, b: usize, tolerance: f64) -> f64 {
    track.segment_error(a, b, tolerance)
}

/// Total order on finite costs for the heap (NaN sorts last: never removed first).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cost(f64);
impl Eq for Cost {}
impl PartialOrd for Cost {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cost {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// Reduces `track` to keys within `tolerance` (in the track's error unit).
pub fn reduce(track: &impl Track, tolerance: f64) -> Reduced {
    reduce_keeping(track, tolerance, &[])
}

/// [`reduce`] that never removes the frames in `keep` (a contact's edges, where the motion
/// changes character).
pub fn reduce_keeping(track: &impl Track, tolerance: f64, keep: &[usize]) -> Reduced {
    let n = track.frames();
    if n <= 2 {
        return Reduced { keys: (0..n).collect(), max_error: 0.0 };
    }
    let kept: Vec<bool> = (0..n).map(|i| keep.contains(&i)).collect();
    // A track within tolerance of its end-to-end chord needs no more keys. (Bottom-up alone can
    // stall above two keys on such a track; the shortcut keeps the count monotone: a larger
    // tolerance only widens the cases it takes.)
    let chord = segment_error(track, 0, n - 1, tolerance);
    if chord <= tolerance && !kept[1..n - 1].contains(&true) {
        return Reduced { keys: vec![0, n - 1], max_error: chord };
    }
    let mut prev: Vec<usize> = (0..n).map(|i| i.saturating_sub(1)).collect();
    let mut next: Vec<usize> = (0..n).map(|i| (i + 1).min(n - 1)).collect();
    let mut alive = vec![true; n];
    // Each interior key's removal cost with its current neighbours; `stamp` invalidates stale
    // heap entries after a neighbour changed.
    let mut stamp = vec![0u32; n];
    let mut heap = BinaryHeap::with_capacity(n);
    for i in (1..n - 1).filter(|&i| !kept[i]) {
        heap.push(Reverse((Cost(segment_error(track, i - 1, i + 1, tolerance)), i, 0u32)));
    }
    let mut segment_max = vec![0.0f64; n];
    while let Some(Reverse((Cost(cost), i, version))) = heap.pop() {
        if !alive[i] || version != stamp[i] {
            continue;
        }
        if cost.is_nan() || cost > tolerance {
            break;
        }
        alive[i] = false;
        let (a, b) = (prev[i], next[i]);
        next[a] = b;
        prev[b] = a;
        segment_max[a] = cost;
        for neighbour in [a, b] {
            if neighbour != 0 && neighbour != n - 1 && !kept[neighbour] {
                stamp[neighbour] += 1;
                let c = segment_error(track, prev[neighbour], next[neighbour], tolerance);
                heap.push(Reverse((Cost(c), neighbour, stamp[neighbour])));
            }
        }
    }
    let keys: Vec<usize> = (0..n).filter(|&i| alive[i]).collect();
    let max_error = keys.iter().map(|&k| segment_max[k]).fold(0.0, f64::max);
    Reduced { keys, max_error }
}

/// A group of channels sharing key times (a manipulator's translate xyz or rotate xyz),
/// interpolated linearly; error = the largest absolute difference of any channel divided by
/// that channel's scale (1 for channel units, its range for a fraction of the range).
#[derive(Debug)]
pub struct ChannelGroup<'a> {
    /// The channels' values, one per frame each, all the same length.
    pub channels: Vec<&'a [f64]>,
    /// What each channel's error is divided by, > 0.
    pub scales: Vec<f64>,
}

impl Track for ChannelGroup<'_> {
    fn frames(&self) -> usize {
        self.channels.first().map_or(0, |c| c.len())
    }

    fn error(&self, a: usize, b: usize, frame: usize) -> f64 {
        let s = (frame - a) as f64 / (b - a) as f64;
        self.channels
            .iter()
            .zip(&self.scales)
            .map(|(c, scale)| (c[a] + (c[b] - c[a]) * s - c[frame]).abs() / scale)
            .fold(0.0, f64::max)
    }
}

/// Like [`ChannelGroup`] but reconstructed as cubic Hermite segments whose key tangents are
/// the original curve's slope at the key frame (central difference, one-sided at the ends):
/// what a key with stored tangents plays back.
#[derive(Debug)]
pub struct HermiteGroup<'a> {
    /// The channels' values, one per frame each, all the same length.
    pub channels: Vec<&'a [f64]>,
    /// What each channel's error is divided by, > 0.
    pub scales: Vec<f64>,
}

/// The slope (per frame) of `c` at frame `f`.
pub fn slope(c: &[f64], f: usize) -> f64 {
    let n = c.len();
    match (f.checked_sub(1), (f + 1 < n).then_some(f + 1)) {
        (Some(a), Some(b)) => (c[b] - c[a]) / 2.0,
        (None, Some(b)) => c[b] - c[f],
        (Some(a), None) => c[f] - c[a],
        (None, None) => 0.0,
    }
}

/// Cubic Hermite between `(a, c[a], slope)` and `(b, c[b], slope)` at `frame`.
pub fn hermite(c: &[f64], a: usize, b: usize, frame: usize) -> f64 {
    let h = (b - a) as f64;
    let s = (frame - a) as f64 / h;
    let (s2, s3) = (s * s, s * s * s);
    c[a] * (2.0 * s3 - 3.0 * s2 + 1.0)
        + slope(c, a) * h * (s3 - 2.0 * s2 + s)
        + c[b] * (-2.0 * s3 + 3.0 * s2)
        + slope(c, b) * h * (s3 - s2)
}

impl Track for HermiteGroup<'_> {
    fn frames(&self) -> usize {
        self.channels.first().map_or(0, |c| c.len())
    }

    fn error(&self, a: usize, b: usize, frame: usize) -> f64 {
        self.channels
            .iter()
            .zip(&self.scales)
            .map(|(c, scale)| (hermite(c, a, b, frame) - c[frame]).abs() / scale)
            .fold(0.0, f64::max)
    }
}

/// The end slopes (per frame: out of `a`, into `b`) of the cubic Hermite segment from
/// `(a, c[a])` to `(b, c[b])` that fits the frames between by least squares. Key values stay
/// the curve's; each segment has its own tangents (broken at the keys, as glTF's CUBICSPLINE
/// keys store an in- and an out-tangent). One frame between: the smallest slopes through it;
/// none: the chord's slope.
pub fn fitted_slopes(c: &[f64], a: usize, b: usize) -> (f64, f64) {
    let h = (b - a) as f64;
    let (va, vb) = (c[a], c[b]);
    // Normal equations in (p, q) = h·(slope a, slope b) for the basis H10 = s³ − 2s² + s and
    // H11 = s³ − s² against what H00·c[a] + H01·c[b] leaves.
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (k, value) in c[a + 1..b].iter().enumerate() {
        let s = (k + 1) as f64 / h;
        let (s2, s3) = (s * s, s * s * s);
        let rest = value - va * (2.0 * s3 - 3.0 * s2 + 1.0) - vb * (3.0 * s2 - 2.0 * s3);
        let (h10, h11) = (s3 - 2.0 * s2 + s, s3 - s2);
        s11 += h10 * h10;
        s12 += h10 * h11;
        s22 += h11 * h11;
        r1 += h10 * rest;
        r2 += h11 * rest;
    }
    let det = s11 * s22 - s12 * s12;
    let (p, q) = if det > 1e-12 * (s11 * s22).max(f64::MIN_POSITIVE) {
        ((r1 * s22 - r2 * s12) / det, (r2 * s11 - r1 * s12) / det)
    } else if s11 + s22 > 0.0 {
        // One frame between (rank one, (r1, r2) = rest · (H10, H11)): the least-norm slopes
        // through it.
        (r1 / (s11 + s22), r2 / (s11 + s22))
    } else {
        (vb - va, vb - va)
    };
    (p / h, q / h)
}

/// The fitted segment's value at `frame` (`a ≤ frame ≤ b`), slopes from [`fitted_slopes`].
pub fn fitted_hermite(c: &[f64], a: usize, b: usize, slopes: (f64, f64), frame: usize) -> f64 {
    let h = (b - a) as f64;
    let s = (frame - a) as f64 / h;
    let (s2, s3) = (s * s, s * s * s);
    c[a] * (2.0 * s3 - 3.0 * s2 + 1.0)
        + slopes.0 * h * (s3 - 2.0 * s2 + s)
        + c[b] * (-2.0 * s3 + 3.0 * s2)
        + slopes.1 * h * (s3 - s2)
}

/// Like [`HermiteGroup`] but each segment's tangents fitted to the frames it spans
/// ([`fitted_slopes`]), per channel: what keys with broken tangents play back.
#[derive(Debug)]
pub struct FittedHermiteGroup<'a> {
    /// The channels' values, one per frame each, all the same length.
    pub channels: Vec<&'a [f64]>,
    /// What each channel's error is divided by, > 0.
    pub scales: Vec<f64>,
}

impl Track for FittedHermiteGroup<'_> {
    fn frames(&self) -> usize {
        self.channels.first().map_or(0, |c| c.len())
    }

    fn segment_error(&self, a: usize, b: usize, tolerance: f64) -> f64 {
        let mut worst: f64 = 0.0;
        for (c, scale) in self.channels.iter().zip(&self.scales) {
            let slopes = fitted_slopes(c, a, b);
            for f in (a + 1)..b {
                let e = (fitted_hermite(c, a, b, slopes, f) - c[f]).abs() / scale;
                if e > tolerance || e.is_nan() {
                    return f64::INFINITY;
                }
                worst = worst.max(e);
            }
        }
        worst
    }

    fn error(&self, a: usize, b: usize, frame: usize) -> f64 {
        self.channels
            .iter()
            .zip(&self.scales)
            .map(|(c, scale)| {
                (fitted_hermite(c, a, b, fitted_slopes(c, a, b), frame) - c[frame]).abs() / scale
            })
            .fold(0.0, f64::max)
    }
}

/// How joint-track error is measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointTolerance {
    /// Translation distance (scene units) and rotation geodesic angle (degrees) of the local
    /// transform.
    Value {
        /// Largest translation distance, scene units.
        translation: f64,
        /// Largest rotation angle, degrees.
        rotation_deg: f64,
    },
    /// World-space displacement (scene units) of the joint and of points `reach` out along its
    /// axes, with the parent's world transform taken from the original (the ACL measure, per
    /// bone).
    Visual {
        /// Largest displacement in the world, scene units.
        displacement: f64,
        /// How far out along the joint's axes the measured points lie, scene units.
        reach: f64,
    },
}

/// A joint's translation track (LINEAR).
#[derive(Debug)]
pub struct TranslationTrack<'a> {
    /// The local translation, one per frame.
    pub values: &'a [DVec3],
    /// For the visual measure: the parent's world scale per frame, by which a local
    /// translation error shows in the world (its rotation keeps lengths); `None` for value.
    pub parent_scale: Option<&'a [f64]>,
}

impl Track for TranslationTrack<'_> {
    fn frames(&self) -> usize {
        self.values.len()
    }

    fn segment_error(&self, a: usize, b: usize, tolerance: f64) -> f64 {
        // Squared distances compared, one square root for the worst.
        let limit = tolerance * tolerance;
        let (va, vb) = (self.values[a], self.values[b]);
        let step = 1.0 / (b - a) as f64;
        let mut worst: f64 = 0.0;
        for f in (a + 1)..b {
            let delta = va.lerp(vb, (f - a) as f64 * step) - self.values[f];
            let e =
                delta.length_squared() * self.parent_scale.map_or(1.0, |scale| scale[f].powi(2));
            if e > limit || e.is_nan() {
                return f64::INFINITY;
            }
            worst = worst.max(e);
        }
        worst.sqrt()
    }

    fn error(&self, a: usize, b: usize, frame: usize) -> f64 {
        let s = (frame - a) as f64 / (b - a) as f64;
        let delta = self.values[a].lerp(self.values[b], s) - self.values[frame];
        delta.length() * self.parent_scale.map_or(1.0, |scale| scale[frame])
    }
}

/// A joint's rotation track (slerp). Value: geodesic angle in degrees. Visual: displacement of
/// points `reach` out along the joint's axes (parent rotation preserves lengths, so only the
/// local rotation error matters): `2 · reach · sin(θ/2)`.
#[derive(Debug)]
pub struct RotationTrack<'a> {
    /// The local rotation, one per frame.
    pub values: &'a [DQuat],
    /// For the visual measure: how far out the measured points lie; `None` for value.
    pub visual_reach: Option<f64>,
}

impl Track for RotationTrack<'_> {
    fn frames(&self) -> usize {
        self.values.len()
    }

    fn segment_error(&self, a: usize, b: usize, tolerance: f64) -> f64 {
        // Errors are compared as sin²(θ/2) of the relative rotation (its vector part squared),
        // monotone in the angle θ ∈ [0, π], so no frame needs trigonometry: the slerp weights
        // sin((1 − s)Θ) and sin(sΘ) at equal steps of s come from the Chebyshev recurrence
        // sin((k + 1)φ) = 2·cos φ·sin(kφ) − sin((k − 1)φ), and the worst is converted once.
        let half_limit = match self.visual_reach {
            Some(reach) => tolerance / (2.0 * reach),
            None => (0.5 * tolerance.to_radians()).min(std::f64::consts::FRAC_PI_2).sin(),
        };
        let limit = if half_limit >= 1.0 { f64::INFINITY } else { half_limit * half_limit };
        let (qa, mut qb) = (self.values[a], self.values[b]);
        let mut dot = qa.dot(qb);
        if dot < 0.0 {
            qb = -qb;
            dot = -dot;
        }
        let theta = dot.min(1.0).acos();
        let sin_theta = theta.sin();
        let steps = (b - a) as f64;
        let (sin_step, cos_step) = (theta / steps).sin_cos();
        // sin(kφ) and sin((m − k)φ) for k = 0, 1, with φ = Θ/m.
        let (mut rising, mut rising_before) = (sin_step, 0.0);
        let (mut falling, mut falling_before) = ((theta - theta / steps).sin(), sin_theta);
        let mut worst: f64 = 0.0;
        for f in (a + 1)..b {
            let q = if sin_theta < 1e-9 {
                qa.lerp(qb, (f - a) as f64 / steps).normalize()
            } else {
                (qa * falling + qb * rising) / sin_theta
            };
            let relative = q.conjugate() * self.values[f];
            let e = relative.x * relative.x + relative.y * relative.y + relative.z * relative.z;
            if e > limit || e.is_nan() {
                return f64::INFINITY;
            }
            worst = worst.max(e);
            (rising, rising_before) = (2.0 * cos_step * rising - rising_before, rising);
            (falling, falling_before) = (2.0 * cos_step * falling - falling_before, falling);
        }
        let half_angle = worst.sqrt().min(1.0);
        match self.visual_reach {
            Some(reach) => 2.0 * reach * half_angle,
            None => (2.0 * half_angle.asin()).to_degrees(),
        }
    }

    fn error(&self, a: usize, b: usize, frame: usize) -> f64 {
        let s = (frame - a) as f64 / (b - a) as f64;
        let angle =
            rotation_angle_between(self.values[a].slerp(self.values[b], s), self.values[frame]);
        match self.visual_reach {
            Some(reach) => 2.0 * reach * (0.5 * angle).sin(),
            None => angle.to_degrees(),
        }
    }
}

/// A reduced joint: kept key frames of its translation and rotation tracks.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedJoint {
    /// The translation track's kept keys.
    pub translation: Reduced,
    /// The rotation track's kept keys.
    pub rotation: Reduced,
}

/// Reduces every joint's translation and rotation track of dense locals `frames[f][joint]`
/// (rotations made hemisphere-continuous first). `parent_world_scale[f][joint]` (the largest
/// scale of the parent's world transform) is needed for the visual measure.
pub fn reduce_joints(
    frames: &[Vec<Transform>],
    tolerance: JointTolerance,
    parent_world_scale: Option<&[Vec<f64>]>,
) -> Vec<ReducedJoint> {
    reduce_joints_keeping(frames, tolerance, parent_world_scale, &[])
}

/// [`reduce_joints`] keeping a key at every frame of `keep` on every joint.
pub fn reduce_joints_keeping(
    frames: &[Vec<Transform>],
    tolerance: JointTolerance,
    parent_world_scale: Option<&[Vec<f64>]>,
    keep: &[usize],
) -> Vec<ReducedJoint> {
    let joints = frames.first().map_or(0, Vec::len);
    (0..joints)
        .map(|j| {
            let translations: Vec<DVec3> = frames.iter().map(|f| f[j].translation).collect();
            let mut rotations: Vec<DQuat> = frames.iter().map(|f| f[j].rotation).collect();
            for k in 1..rotations.len() {
                if rotations[k].dot(rotations[k - 1]) < 0.0 {
                    rotations[k] = -rotations[k];
                }
            }
            let parent_scale: Option<Vec<f64>> =
                parent_world_scale.map(|p| p.iter().map(|f| f[j]).collect());
            match tolerance {
                JointTolerance::Value { translation, rotation_deg } => ReducedJoint {
                    translation: reduce_keeping(
                        &TranslationTrack { values: &translations, parent_scale: None },
                        translation,
                        keep,
                    ),
                    rotation: reduce_keeping(
                        &RotationTrack { values: &rotations, visual_reach: None },
                        rotation_deg,
                        keep,
                    ),
                },
                JointTolerance::Visual { displacement, reach } => ReducedJoint {
                    translation: reduce_keeping(
                        &TranslationTrack {
                            values: &translations,
                            parent_scale: parent_scale.as_deref(),
                        },
                        displacement,
                        keep,
                    ),
                    rotation: reduce_keeping(
                        &RotationTrack { values: &rotations, visual_reach: Some(reach) },
                        displacement,
                        keep,
                    ),
                },
            }
        })
        .collect()
}
