//! Spline IK: a chain laid along a curve whose control points are animated. The curve is a
//! clamped uniform B-spline of degree min(3, K − 1) over K control points: it starts at the
//! first point and ends at the last, leaves along the first leg and arrives along the last, is
//! C² for cubic, and stays in the control polygon's convex hull, so a few points shape a smooth
//! bend (an S where the polygon zigzags) that a single end target cannot. `docs/curves.md` has
//! the reasons.
//!
//! Placement keeps bone lengths: the first joint sits at the curve's start, and each next joint
//! at the first curve point past the previous joint (in curve order) whose straight distance
//! from it is the bone length. Where the curve runs out, the rest of the chain continues
//! straight along the curve's end tangent. With `stretch` every bone is scaled by one factor, the
//! largest that keeps the chain on the curve, so that its end reaches the curve's end.

use glam::{DAffine3, DQuat, DVec3};
#[cfg(not(feature = "std"))]
use num_traits::Float;

use crate::math::{Transform, rotation_of};
use crate::skeleton::{JointId, Skeleton};

/// Most control points a curve takes (the placement keeps no table, so this is only a sanity
/// bound for the sampling step).
pub const MAX_CURVE_POINTS: usize = 64;

/// Degree of the clamped B-spline over `k` control points.
fn degree(k: usize) -> usize {
    3.min(k - 1)
}

/// Knot `i` of the clamped uniform knot vector for `k` points and degree `p`: `p + 1` zeros,
/// the interior knots evenly spaced, `p + 1` ones.
fn knot(i: usize, k: usize, p: usize) -> f64 {
    let spans = (k - p) as f64;
    ((i as f64 - p as f64) / spans).clamp(0.0, 1.0)
}

/// The curve's point at parameter `u` in [0, 1] (de Boor's algorithm). Needs at least two
/// control points.
pub fn curve_point(points: &[DVec3], u: f64) -> DVec3 {
    let k = points.len();
    let p = degree(k);
    let u = u.clamp(0.0, 1.0);
    let spans = k - p;
    let span = ((u * spans as f64).floor() as usize).min(spans - 1) + p;
    let mut d = [DVec3::ZERO; 4];
    for (j, slot) in d.iter_mut().enumerate().take(p + 1) {
        *slot = points[j + span - p];
    }
    for r in 1..=p {
        for j in (r..=p).rev() {
            let left = knot(j + span - p, k, p);
            let right = knot(j + 1 + span - r, k, p);
            let alpha = if right > left { (u - left) / (right - left) } else { 0.0 };
            d[j] = d[j - 1] * (1.0 - alpha) + d[j] * alpha;
        }
    }
    d[p]
}

/// The curve's direction at its end: its last leg (the clamped curve arrives along it), or the
/// last leg of distinct points before it; `None` when every point coincides.
fn end_tangent(points: &[DVec3]) -> Option<DVec3> {
    let last = *points.last()?;
    points.iter().rev().skip(1).find_map(|p| (last - *p).try_normalize())
}

/// What a curve manipulator asks of its chain, in model space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveGoal<'a> {
    /// Control points, model space (2 to [`MAX_CURVE_POINTS`]).
    pub points: &'a [DVec3],
    /// Twist about each bone at the chain's start and end, radians, interpolated along the
    /// chain by arc length.
    pub roll: [f64; 2],
    /// Scale the bones so the chain spans the curve (else bone lengths are kept).
    pub stretch: bool,
    /// The rotation of the chain parent's model transform, when the caller has it.
    pub parent_rotation: Option<DQuat>,
}

/// How a curve solve went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveReport {
    /// Joints placed on the curve itself (the others continue along its end tangent).
    pub on_curve: usize,
    /// The factor every bone was scaled by (1 without stretch).
    pub stretch: f64,
    /// True when the goal could not shape the chain (too few, coincident or non-finite points,
    /// or a chain with no length) and the chain was left in its current pose.
    pub fallback: bool,
}

/// Samples per curve span when marching to the next joint: fine enough that a bone shorter
/// than a span's wiggle still finds the first crossing.
const SAMPLES_PER_SPAN: usize = 64;

/// Lays `chain` along the goal's curve. `model_from_joint` must be current for the chain's
/// parent (the chain's own entries are rewritten); `positions` is working space, one per chain
/// joint, and receives the placed joint positions. Writes the chain joints' locals (the first
/// joint's translation too: it moves to the curve's start); descendants off the chain are the
/// caller's to recompose. Allocates nothing.
pub fn solve_curve(
    skeleton: &Skeleton,
    chain: &[JointId],
    goal: &CurveGoal<'_>,
    positions: &mut [DVec3],
    locals: &mut [Transform],
    model_from_joint: &mut [DAffine3],
) -> CurveReport {
    assert_eq!(positions.len(), chain.len(), "one position per chain joint");
    let n = chain.len();
    let parent =
        skeleton.parent(chain[0]).map_or(DAffine3::IDENTITY, |p| model_from_joint[p.index()]);
    let bone = |i: usize| locals[chain[i + 1].index()].translation.length();
    let chain_length: f64 = (0..n - 1).map(bone).sum();
    let usable = (2..=MAX_CURVE_POINTS).contains(&goal.points.len())
        && goal.points.iter().all(|p| p.is_finite())
        && goal.roll.iter().all(|r| r.is_finite())
        && chain_length > 0.0
        && chain_length.is_finite();
    let tangent = if usable { end_tangent(goal.points) } else { None };
    let Some(tangent) = tangent else {
        compose_chain(chain, parent, locals, model_from_joint);
        return CurveReport { on_curve: 0, stretch: 1.0, fallback: true };
    };
    let stretch = if goal.stretch {
        // The largest scale whose chain still ends on the curve: chords are shorter than the
        // arcs they cut, so the arc length over the chain's is an upper bound.
        let (mut low, mut high) = (0.0, 1.000_001 * arc_length(goal.points) / chain_length);
        for _ in 0..60 {
            let mid = 0.5 * (low + high);
            if place(goal.points, tangent, n, |i| mid * bone(i), positions) == n {
                low = mid;
            } else {
                high = mid;
            }
        }
        if low > 0.0 { low } else { 1.0 }
    } else {
        1.0
    };
    let on_curve = place(goal.points, tangent, n, |i| stretch * bone(i), positions);
    aim(chain, positions, goal, parent, stretch, locals, model_from_joint);
    CurveReport { on_curve, stretch, fallback: false }
}

/// The curve's arc length, by chords at four times the placement's sampling (a slight
/// underestimate, raised a little where it bounds the stretch).
fn arc_length(points: &[DVec3]) -> f64 {
    let samples = SAMPLES_PER_SPAN * (points.len() - degree(points.len())) * 4;
    let mut previous = curve_point(points, 0.0);
    let mut total = 0.0;
    for s in 1..=samples {
        let next = curve_point(points, s as f64 / samples as f64);
        total += previous.distance(next);
        previous = next;
    }
    total
}

/// Places joint 0 at the curve's start and each next joint `length(i)` from the one before,
/// at the first crossing along the curve (bisected to the parameter's resolution), then along
/// the end tangent. Returns how many joints are on the curve.
fn place(
    points: &[DVec3],
    tangent: DVec3,
    n: usize,
    length: impl Fn(usize) -> f64,
    positions: &mut [DVec3],
) -> usize {
    let step = 1.0 / (SAMPLES_PER_SPAN * (points.len() - degree(points.len()))) as f64;
    let end = *points.last().expect("two points at least");
    positions[0] = curve_point(points, 0.0);
    let mut u = 0.0;
    let mut on_curve = 1;
    let mut beyond = false;
    for i in 1..n {
        let (from, l) = (positions[i - 1], length(i - 1));
        if !beyond {
            // March to the first sample at least `l` away, then bisect the crossing.
            let mut low = u;
            let mut high = None;
            while low < 1.0 {
                let next = (low + step).min(1.0);
                if curve_point(points, next).distance(from) >= l {
                    high = Some(next);
                    break;
                }
                low = next;
            }
            if let Some(mut high) = high {
                for _ in 0..64 {
                    let mid = 0.5 * (low + high);
                    if mid <= low || mid >= high {
                        break;
                    }
                    if curve_point(points, mid).distance(from) >= l {
                        high = mid;
                    } else {
                        low = mid;
                    }
                }
                // Of the bracket's ends, the one whose distance is nearer the bone length.
                let (a, b) = (curve_point(points, low), curve_point(points, high));
                let pick_low = (a.distance(from) - l).abs() < (b.distance(from) - l).abs();
                (u, positions[i]) = if pick_low { (low, a) } else { (high, b) };
                on_curve += 1;
                continue;
            }
            beyond = true;
        }
        // Along the end tangent: the point of end + t·tangent (t ≥ 0) at distance l.
        let offset = end - from;
        let b = tangent.dot(offset);
        let c = offset.length_squared() - l * l;
        let t = (-b + (b * b - c).max(0.0).sqrt()).max(0.0);
        positions[i] = end + tangent * t;
    }
    on_curve
}

/// Turns each chain joint so its child lands on the next position (the shortest arc from where
/// it points now, found in the joint's parent frame), then twists every joint about its bone by
/// the roll interpolated at its arc length, and composes the chain. Twisting a joint about the
/// bone to its child leaves the child where it was, so the positions stay. The first joint moves
/// to the first position.
fn aim(
    chain: &[JointId],
    positions: &[DVec3],
    goal: &CurveGoal<'_>,
    parent: DAffine3,
    stretch: f64,
    locals: &mut [Transform],
    model_from_joint: &mut [DAffine3],
) {
    let n = chain.len();
    let parent_rotation = goal.parent_rotation.unwrap_or_else(|| rotation_of(&parent));
    locals[chain[0].index()].translation = parent.inverse().transform_point3(positions[0]);
    let mut frame = parent;
    for i in 0..n - 1 {
        let (joint, child) = (chain[i].index(), chain[i + 1].index());
        locals[child].translation *= stretch;
        let local = locals[joint];
        let from = local.rotation * (local.scale * locals[child].translation);
        let to =
            transpose_mul(&frame, positions[i + 1] - frame.transform_point3(local.translation));
        if let (Some(from), Some(to)) = (from.try_normalize(), to.try_normalize()) {
            locals[joint].rotation =
                (DQuat::from_rotation_arc(from, to) * local.rotation).normalize();
        }
        frame *= locals[joint].to_affine();
    }
    let total: f64 = positions.windows(2).map(|w| w[0].distance(w[1])).sum();
    let (mut untwisted, mut twisted) = (parent_rotation, parent_rotation);
    let mut arc = 0.0;
    for i in 0..n {
        let joint = chain[i].index();
        let model_rotation = untwisted * locals[joint].rotation;
        let bone = if i + 1 < n {
            positions[i + 1] - positions[i]
        } else {
            positions[i] - positions[i - 1]
        };
        let fraction = if total > 0.0 { arc / total } else { 0.0 };
        let roll = goal.roll[0] + (goal.roll[1] - goal.roll[0]) * fraction;
        let turned = match bone.try_normalize() {
            Some(axis) => DQuat::from_axis_angle(axis, roll) * model_rotation,
            None => model_rotation,
        };
        locals[joint].rotation = (twisted.conjugate() * turned).normalize();
        (untwisted, twisted) = (model_rotation, turned);
        if i + 1 < n {
            arc += bone.length();
        }
    }
    compose_chain(chain, parent, locals, model_from_joint);
}

/// Recomposes the chain from its locals (the fallback leaves the pose as it is).
fn compose_chain(
    chain: &[JointId],
    parent: DAffine3,
    locals: &[Transform],
    model_from_joint: &mut [DAffine3],
) {
    let mut frame = parent;
    for joint in chain {
        frame *= locals[joint.index()].to_affine();
        model_from_joint[joint.index()] = frame;
    }
}

/// `mᵀ · v` of the linear part, which for a conformal frame points where its inverse does.
fn transpose_mul(m: &DAffine3, v: DVec3) -> DVec3 {
    DVec3::new(m.matrix3.x_axis.dot(v), m.matrix3.y_axis.dot(v), m.matrix3.z_axis.dot(v))
}
