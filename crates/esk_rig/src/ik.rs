//! Inverse kinematics: analytic two-bone with a pole vector and soft reach, FABRIK for longer
//! chains. Both write joint local rotations and refresh the chain's model transforms.

use glam::{DAffine3, DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::math::{Transform, rotation_of};
use crate::skeleton::{JointId, Skeleton};

/// What a chain should reach, in model space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkGoal {
    /// Where the end joint should be, model space.
    pub target: DVec3,
    /// The end joint's model-space orientation, or `None` to keep it riding on its parent.
    pub end_rotation: Option<DQuat>,
    /// A point the chain bends toward (the knee's side), model space; `None` keeps the current
    /// bend plane.
    pub pole: Option<DVec3>,
    /// Soft reach in [0, 1): the last fraction of the reach over which the chain eases into full
    /// extension instead of snapping straight. 0 = hard reach.
    pub softness: f64,
    /// The rotation of the chain parent's model transform ([`crate::rotation_of`]), when the
    /// caller already has it (several chains often hang from one joint); `None` decomposes it.
    pub parent_rotation: Option<DQuat>,
}

impl IkGoal {
    /// A goal with only a target: no pole, no end orientation, hard reach.
    pub fn at(target: DVec3) -> Self {
        Self { target, end_rotation: None, pole: None, softness: 0.0, parent_rotation: None }
    }
}

/// How a solve went. An unreachable target is not an error: the chain points straight at it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IkReport {
    /// Whether the end joint is on the target (within the solver's tolerance of the chain
    /// length: 1e-6 analytic, [`FabrikOptions::tolerance`] for FABRIK).
    pub reached: bool,
    /// Distance from the end joint to the target, model units.
    pub error: f64,
    /// FABRIK iterations used (0 for the analytic solver).
    pub iterations: usize,
}

/// FABRIK settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FabrikOptions {
    /// Upper bound on forward–backward passes; default 10.
    pub max_iterations: usize,
    /// Stop, and count as reached, when the end is this close to the target, relative to the
    /// chain length; default 1e-5 (6 µm on a 60 cm tail).
    pub tolerance: f64,
}

impl Default for FabrikOptions {
    fn default() -> Self {
        Self { max_iterations: 10, tolerance: 1e-5 }
    }
}

/// The analytic solver's reach tolerance, relative to the chain length.
const TWO_BONE_TOLERANCE: f64 = 1e-6;

/// Solves a hip–knee–ankle chain analytically. `model_from_joint` must be current for the
/// chain's parent and its ancestors; of the chain joints only the translations are read (their
/// positions for the current locals). On return the three chain joints are updated (their
/// descendants are not: refresh with [`crate::local_to_model_range`]).
pub fn solve_two_bone(
    skeleton: &Skeleton,
    chain: [JointId; 3],
    goal: &IkGoal,
    locals: &mut [Transform],
    model_from_joint: &mut [DAffine3],
) -> IkReport {
    let [a, b, c] = chain.map(|j| model_from_joint[j.index()].translation);
    let (upper, lower) = (a.distance(b), b.distance(c));
    let to_target = goal.target - a;
    let distance = to_target.length();
    if upper <= 0.0 || lower <= 0.0 {
        return IkReport { reached: false, error: c.distance(goal.target), iterations: 0 };
    }
    let reach = soft_reach(distance, (upper - lower).abs(), upper + lower, goal.softness);
    let aim = to_target.try_normalize().or((c - a).try_normalize()).unwrap_or(DVec3::X);
    let bend_hint = goal.pole.map_or(b - a, |pole| pole - a);
    let bend = perpendicular_part(bend_hint, aim)
        .or_else(|| perpendicular_part(b - a, aim))
        .unwrap_or_else(|| aim.any_orthonormal_vector());
    // 1 ∓ cos from factored differences: accurate at full extension and full fold, where
    // sqrt(1 − cos²) would amplify rounding into a 1e-8 rad kink.
    let denominator = 2.0 * upper * reach;
    let one_minus_cos = ((lower - upper + reach) * (lower + upper - reach) / denominator).max(0.0);
    let one_plus_cos = ((reach + upper - lower) * (reach + upper + lower) / denominator).max(0.0);
    let cos_upper = (1.0 - one_minus_cos).clamp(-1.0, 1.0);
    let sin_upper = (one_minus_cos * one_plus_cos).sqrt().min(1.0);
    let knee = a + upper * (cos_upper * aim + sin_upper * bend);
    let end = a + reach * aim;
    let end_parent = aim_chain(
        skeleton,
        &chain,
        &[a, knee, end],
        goal.parent_rotation,
        locals,
        model_from_joint,
    );
    let reach = Reach { length: upper + lower, tolerance: TWO_BONE_TOLERANCE, iterations: 0 };
    finish(chain[2], end_parent, goal, reach, locals, model_from_joint)
}

/// Solves a chain of any length with FABRIK (≤ `options.max_iterations` passes), allocating
/// nothing. Inputs and outputs as for [`solve_two_bone`].
///
/// `warm_start` holds the previous solution's joint positions in the space of the chain root's
/// parent (one per chain joint; any NaN means "start from the current pose") and receives this
/// solution, so consecutive frames converge in fewer passes and stay continuous.
pub fn solve_fabrik(
    skeleton: &Skeleton,
    chain: &[JointId],
    goal: &IkGoal,
    options: &FabrikOptions,
    warm_start: &mut [DVec3],
    locals: &mut [Transform],
    model_from_joint: &mut [DAffine3],
) -> IkReport {
    assert_eq!(warm_start.len(), chain.len(), "warm start length");
    let n = chain.len();
    let position = |i: usize, model: &[DAffine3]| model[chain[i].index()].translation;
    // Bone lengths on the stack for chains up to MAX_CACHED_BONES, recomputed beyond.
    let mut cached = [0.0; MAX_CACHED_BONES];
    for (i, slot) in cached.iter_mut().enumerate().take(n - 1) {
        *slot = position(i, model_from_joint).distance(position(i + 1, model_from_joint));
    }
    let length = |i: usize| match cached.get(i) {
        Some(l) => *l,
        None => position(i, model_from_joint).distance(position(i + 1, model_from_joint)),
    };
    let total: f64 = (0..n - 1).map(length).sum();
    let root_space = parent_model(skeleton, chain[0], model_from_joint);
    // The warm start buffer is the working buffer, in model space until the end.
    let points = warm_start;
    let root = position(0, model_from_joint);
    if points.iter().all(|p| p.is_finite()) {
        points.iter_mut().for_each(|p| *p = root_space.transform_point3(*p));
    } else {
        (0..n).for_each(|i| points[i] = position(i, model_from_joint));
    }
    // Turn the starting pose about its root so its end points at the target: a swinging
    // target then needs only the change of shape solved, and a cold start need not fold the
    // chain back through its root, where FABRIK crawls.
    let to_target = goal.target - root;
    let end = points[n - 1] - root;
    let length_product = (end.length_squared() * to_target.length_squared()).sqrt();
    if let Some(arc) = arc_unnormalized(end, to_target, length_product) {
        let turn = arc.normalize();
        points.iter_mut().for_each(|p| *p = root + turn * (*p - root));
    }
    points[0] = root;
    let mut iterations = 0;
    let distance = to_target.length();
    if distance >= total {
        let aim = (goal.target - root).try_normalize().unwrap_or(DVec3::X);
        for i in 0..n - 1 {
            points[i + 1] = points[i] + length(i) * aim;
        }
    } else {
        bend_if_straight(points, &cached[..(n - 1).min(MAX_CACHED_BONES)], total, distance, goal);
        // A reshaped start has its end on the target but bones off length: pass at least once.
        let reshaped = reshape_to_chord(points, total, goal.target);
        let tolerance = options.tolerance * total;
        for _ in 0..options.max_iterations {
            if (iterations > 0 || !reshaped) && points[n - 1].distance(goal.target) <= tolerance {
                break;
            }
            iterations += 1;
            points[n - 1] = goal.target;
            for i in (0..n - 1).rev() {
                points[i] = place(points[i + 1], points[i], length(i));
            }
            points[0] = root;
            for i in 0..n - 1 {
                points[i + 1] = place(points[i], points[i + 1], length(i));
            }
        }
    }
    let end_parent =
        aim_chain(skeleton, chain, points, goal.parent_rotation, locals, model_from_joint);
    let space_from_model = root_space.inverse();
    points.iter_mut().for_each(|p| *p = space_from_model.transform_point3(*p));
    let reach = Reach { length: total, tolerance: options.tolerance, iterations };
    finish(chain[n - 1], end_parent, goal, reach, locals, model_from_joint)
}

/// FABRIK cannot bend a straight chain whose target lies on its line (every pass keeps the
/// points collinear), as when a target comes back in from beyond reach. Such a chain starts
/// instead from a shallow arc of its length over the root–target chord, bent toward the pole
/// (or any side).
fn bend_if_straight(
    points: &mut [DVec3],
    bone_lengths: &[f64],
    total: f64,
    distance: f64,
    goal: &IkGoal,
) {
    let n = points.len();
    let root = points[0];
    let Some(axis) = (goal.target - root).try_normalize() else {
        return;
    };
    let off_line = |p: DVec3| {
        let v = p - root;
        (v - axis * v.dot(axis)).length_squared()
    };
    let straight_tolerance = (1e-6 * total).powi(2);
    if points[1..n - 1].iter().any(|p| off_line(*p) > straight_tolerance) {
        return;
    }
    let hint = goal.pole.map_or(axis.any_orthonormal_vector(), |pole| pole - root);
    let side = perpendicular_part(hint, axis).unwrap_or_else(|| axis.any_orthonormal_vector());
    // A circular arc of length L over a chord d has sagitta ≈ √(3L(L − d)/8).
    let sagitta = (3.0 * total * (total - distance) / 8.0).sqrt();
    let mut along = 0.0;
    for (bone, point) in points[1..n - 1].iter_mut().enumerate() {
        along += bone_lengths.get(bone).copied().unwrap_or(total / (n - 1) as f64);
        let s = along / total;
        *point = root + axis * (s * distance) + side * (sagitta * (std::f64::consts::PI * s).sin());
    }
}

/// Near full extension FABRIK converges slowly (on the crawl's tail, targets at 0.98 of reach
/// used all 10 passes from the previous frame's solution), because the chord of a bent chain
/// changes with the square of its bend. A start (already turned toward the target) whose end
/// is between half and nearly all of the reach is therefore stretched along the root–target
/// axis onto the new chord and its bend scaled by √((L − d_new) / (L − d_start)), the
/// shallow-bend law, clamped to 1.25× either way so a nearly straight start is not blown up.
/// Returns whether it reshaped.
fn reshape_to_chord(points: &mut [DVec3], total: f64, target: DVec3) -> bool {
    let n = points.len();
    let root = points[0];
    let to_target = target - root;
    let distance = to_target.length();
    let axis = to_target / distance;
    let along = (points[n - 1] - root).dot(axis);
    if !(along > 0.5 * total && along < (1.0 - 1e-3) * total && distance.is_finite()) {
        return false;
    }
    const MAX_BEND_CHANGE: f64 = 1.25;
    let stretch = distance / along;
    let bend =
        ((total - distance) / (total - along)).sqrt().clamp(1.0 / MAX_BEND_CHANGE, MAX_BEND_CHANGE);
    for point in points.iter_mut() {
        let offset = *point - root;
        let axial = offset.dot(axis);
        *point = root + axis * (axial * stretch) + (offset - axis * axial) * bend;
    }
    true
}

/// Bones whose lengths FABRIK keeps on the stack.
const MAX_CACHED_BONES: usize = 32;

/// The point `length` from `anchor` toward `toward` (or along x if they coincide).
#[inline]
fn place(anchor: DVec3, toward: DVec3, length: f64) -> DVec3 {
    let d = toward - anchor;
    let distance_squared = d.length_squared();
    if distance_squared > 0.0 {
        anchor + d * (length / distance_squared.sqrt())
    } else {
        anchor + DVec3::X * length
    }
}

/// Distance the chain reaches toward a target `distance` away.
fn soft_reach(distance: f64, min_reach: f64, max_reach: f64, softness: f64) -> f64 {
    let softness = softness.clamp(0.0, 0.99);
    let soft_start = max_reach * (1.0 - softness);
    let reach = if softness > 0.0 && distance > soft_start {
        let band = max_reach - soft_start;
        soft_start + band * (1.0 - (-(distance - soft_start) / band).exp())
    } else {
        distance.min(max_reach)
    };
    reach.max(min_reach + 1e-12 * max_reach)
}

fn perpendicular_part(v: DVec3, unit_axis: DVec3) -> Option<DVec3> {
    let perpendicular = v - unit_axis * v.dot(unit_axis);
    (perpendicular.length() > 1e-9 * v.length().max(1e-300)).then(|| perpendicular.normalize())
}

/// The shortest rotation taking the direction of `from` to that of `to`, unnormalised (its
/// length is `2·|from|·|to|·cos(θ/2)`; callers fold the normalisation into their own), given
/// `length_product = |from|·|to|`: one square root instead of normalising both vectors. `None`
/// when either vector is zero or not finite. Unlike glam's `from_rotation_arc`, tiny arcs are
/// kept (not snapped to identity), so solves stay equivariant to 1e-15 under rigid motion.
#[inline]
fn arc_unnormalized(from: DVec3, to: DVec3, length_product: f64) -> Option<DQuat> {
    if !(length_product > 0.0 && length_product.is_finite()) {
        return None;
    }
    let dot = from.dot(to);
    if dot < (-1.0 + 1e-12) * length_product {
        let axis = from.any_orthonormal_vector();
        return Some(DQuat::from_xyzw(axis.x, axis.y, axis.z, 0.0));
    }
    let c = from.cross(to);
    Some(DQuat::from_xyzw(c.x, c.y, c.z, length_product + dot))
}

fn parent_model(skeleton: &Skeleton, joint: JointId, model_from_joint: &[DAffine3]) -> DAffine3 {
    skeleton.parent(joint).map_or(DAffine3::IDENTITY, |p| model_from_joint[p.index()])
}

/// Rotates each chain joint (parent first) so its child lands on the next of `points`, and
/// returns the end joint's parent transform and model rotation. Each turn is found in the
/// joint's parent frame, where the local rotation it changes lives: the point to reach is
/// mapped there by the parent's transposed linear part, which for a conformal parent (rotation
/// × uniform scale) points where its inverse does. Model rotations are tracked as quaternions
/// down the chain (exact for uniform scale), so only the chain's parent is decomposed.
fn aim_chain(
    skeleton: &Skeleton,
    chain: &[JointId],
    points: &[DVec3],
    parent_rotation: Option<DQuat>,
    locals: &mut [Transform],
    model_from_joint: &mut [DAffine3],
) -> (DAffine3, DQuat) {
    let mut parent = parent_model(skeleton, chain[0], model_from_joint);
    let mut parent_rotation = parent_rotation.unwrap_or_else(|| rotation_of(&parent));
    for (i, pair) in chain.windows(2).enumerate() {
        let (joint, child) = (pair[0].index(), pair[1].index());
        let child_translation = locals[child].translation;
        let local = &mut locals[joint];
        let origin = parent.transform_point3(local.translation);
        let from = local.rotation * (local.scale * child_translation);
        let to = transpose_mul(&parent.matrix3, points[i + 1] - origin);
        let length_product = (from.length_squared() * to.length_squared()).sqrt();
        if let Some(arc) = arc_unnormalized(from, to, length_product) {
            // Unit quaternions' products stay unit to rounding: one normalisation suffices.
            local.rotation = (arc * local.rotation).normalize();
        }
        // The joint's origin is already known: compose the linear parts only.
        let joint_model =
            DAffine3 { matrix3: parent.matrix3 * local.to_affine().matrix3, translation: origin };
        model_from_joint[joint] = joint_model;
        parent = joint_model;
        parent_rotation *= local.rotation;
    }
    (parent, parent_rotation)
}

/// `mᵀ · v`, without building the transpose.
#[inline]
fn transpose_mul(m: &DMat3, v: DVec3) -> DVec3 {
    DVec3::new(m.x_axis.dot(v), m.y_axis.dot(v), m.z_axis.dot(v))
}

/// What a solver hands to [`finish`] for its report.
#[derive(Clone, Copy)]
struct Reach {
    length: f64,
    tolerance: f64,
    iterations: usize,
}

/// Orients and places the end joint, then reports.
fn finish(
    end: JointId,
    (parent, parent_rotation): (DAffine3, DQuat),
    goal: &IkGoal,
    reach: Reach,
    locals: &mut [Transform],
    model_from_joint: &mut [DAffine3],
) -> IkReport {
    if let Some(rotation) = goal.end_rotation {
        locals[end.index()].rotation = (parent_rotation.conjugate() * rotation).normalize();
    }
    model_from_joint[end.index()] = parent * locals[end.index()].to_affine();
    let error = model_from_joint[end.index()].translation.distance(goal.target);
    let reached = error <= reach.tolerance * reach.length.max(1e-300);
    IkReport { reached, error, iterations: reach.iterations }
}
