//! [`crate::solve_two_bone`] and [`crate::solve_chain`] over lanes: each lane takes the branch
//! the scalar solver would and rounds as it does. Rare branches (a degenerate aim, an
//! antiparallel arc, FABRIK beyond the current pose's reach) run the scalar code for just the
//! lanes that take them.

use core::f64::consts::TAU;

use glam::DVec3;
#[cfg(not(feature = "std"))]
use num_traits::Float;

use super::{LAffine, LQuat, LTransform, LVec3, Lanes, Mask};
use crate::ik::{MAX_CACHED_BONES, TWO_BONE_TOLERANCE, fabrik, soft_reach};
use crate::{FabrikOptions, IkReport, JointId, Skeleton, rotation_of};

/// An [`crate::IkGoal`] per lane; the options shared by all lanes.
#[derive(Debug, Clone, Copy)]
pub struct LIkGoal {
    /// Where each lane's end joint should be, model space.
    pub target: LVec3,
    /// Each lane's end orientation, model space, or `None` to keep it riding on its parent.
    pub end_rotation: Option<LQuat>,
    /// Each lane's bend point (the knee's side), model space; `None` keeps the current bend plane.
    pub pole: Option<LVec3>,
    /// Soft reach in [0, 1), shared by the lanes (see [`crate::IkGoal::softness`]).
    pub softness: f64,
    /// Each lane's chain-parent rotation when the caller has it; `None` decomposes it.
    pub parent_rotation: Option<LQuat>,
}

#[inline(always)]
fn any(mask: Mask) -> bool {
    mask.iter().any(|m| *m)
}

#[inline(always)]
fn not(mask: Mask) -> Mask {
    mask.map(|m| !m)
}

#[inline(always)]
fn and(a: Mask, b: Mask) -> Mask {
    core::array::from_fn(|i| a[i] && b[i])
}

/// glam's `try_normalize`: the unit vector and where it exists.
#[inline(always)]
fn try_normalize(v: LVec3) -> (LVec3, Mask) {
    let rcp = Lanes::ONE / v.length();
    (v * rcp, rcp.0.map(|r| r.is_finite() && r > 0.0))
}

/// glam's `any_orthonormal_vector`, for the lanes in `mask` (others keep `out`).
fn any_orthonormal_into(v: LVec3, mask: Mask, out: &mut LVec3) {
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        out.set_lane(i, v.lane(i).any_orthonormal_vector());
    }
}

/// The scalar `perpendicular_part`: the unit part of `v` across `unit_axis` and where it is
/// not negligible.
#[inline(always)]
fn perpendicular_part(v: LVec3, unit_axis: LVec3) -> (LVec3, Mask) {
    let perpendicular = v - unit_axis * v.dot(unit_axis);
    let threshold = Lanes::splat(1e-9) * v.length().max(Lanes::splat(1e-300));
    (perpendicular.normalize(), perpendicular.length().gt(threshold))
}

/// The scalar `arc_unnormalized` and where it is `Some`.
#[inline(always)]
fn arc_unnormalized(from: LVec3, to: LVec3, length_product: Lanes) -> (LQuat, Mask) {
    let valid = length_product.0.map(|l| l > 0.0 && l.is_finite());
    let dot = from.dot(to);
    let c = from.cross(to);
    let mut arc = LQuat { x: c.x, y: c.y, z: c.z, w: length_product + dot };
    let antiparallel = and(valid, dot.lt(Lanes::splat(-1.0 + 1e-12) * length_product));
    for (i, _) in antiparallel.iter().enumerate().filter(|(_, m)| **m) {
        let axis = from.lane(i).any_orthonormal_vector();
        arc.set_lane(i, glam::DQuat::from_xyzw(axis.x, axis.y, axis.z, 0.0));
    }
    (arc, valid)
}

#[inline(always)]
fn sin_cos(v: Lanes) -> (Lanes, Lanes) {
    let pairs = v.0.map(f64::sin_cos);
    (Lanes(pairs.map(|p| p.0)), Lanes(pairs.map(|p| p.1)))
}

/// [`crate::solve_two_bone`] per lane.
#[inline(always)]
pub fn solve_two_bone_lanes(
    skeleton: &Skeleton,
    chain: [JointId; 3],
    goal: &LIkGoal,
    locals: &mut [LTransform],
    model_from_joint: &mut [LAffine],
) -> [IkReport; super::LANES] {
    let [a, b, c] = chain.map(|j| model_from_joint[j.index()].translation);
    let (upper, lower) = (a.distance(b), b.distance(c));
    // The scalar solver leaves a chain with a zero-length bone as it is: so do its lanes.
    let degenerate: Mask = core::array::from_fn(|i| upper.0[i] <= 0.0 || lower.0[i] <= 0.0);
    let kept = any(degenerate).then(|| {
        let j = chain.map(|j| j.index());
        (j.map(|j| locals[j]), j.map(|j| model_from_joint[j]))
    });
    let to_target = goal.target - a;
    let distance = to_target.length();
    let min_reach = (upper - lower).abs();
    let max_reach = upper + lower;
    let reach = Lanes(core::array::from_fn(|i| {
        soft_reach(distance.0[i], min_reach.0[i], max_reach.0[i], goal.softness)
    }));
    let (aim_target, target_ok) = try_normalize(to_target);
    let (aim_end, end_ok) = try_normalize(c - a);
    let mut aim = LVec3::select(target_ok, aim_target, aim_end);
    let fallback = and(not(target_ok), not(end_ok));
    if any(fallback) {
        aim = LVec3::select(fallback, LVec3::splat(DVec3::X), aim);
    }
    let bend_hint = goal.pole.map_or(b - a, |pole| pole - a);
    let (hinted, hint_ok) = perpendicular_part(bend_hint, aim);
    let (rest_bend, rest_ok) = perpendicular_part(b - a, aim);
    let mut bend = LVec3::select(hint_ok, hinted, rest_bend);
    any_orthonormal_into(aim, and(not(hint_ok), not(rest_ok)), &mut bend);
    let two = Lanes::splat(2.0);
    let denominator = two * upper * reach;
    let one_minus_cos =
        ((lower - upper + reach) * (lower + upper - reach) / denominator).max(Lanes::ZERO);
    let one_plus_cos =
        ((reach + upper - lower) * (reach + upper + lower) / denominator).max(Lanes::ZERO);
    let cos_upper = (Lanes::ONE - one_minus_cos).map(|c| c.clamp(-1.0, 1.0));
    let sin_upper = (one_minus_cos * one_plus_cos).sqrt().min(Lanes::ONE);
    let knee = a + upper * (cos_upper * aim + sin_upper * bend);
    let end = a + reach * aim;
    let end_parent = aim_chain_lanes(
        skeleton,
        &chain,
        &[a, knee, end],
        goal.parent_rotation,
        locals,
        model_from_joint,
    );
    let iterations = [0; super::LANES];
    let reach = (max_reach, TWO_BONE_TOLERANCE, iterations);
    let mut reports = finish_lanes(chain[2], end_parent, goal, reach, locals, model_from_joint);
    if let Some((kept_locals, kept_model)) = kept {
        for lane in (0..super::LANES).filter(|i| degenerate[*i]) {
            for (k, j) in chain.iter().enumerate() {
                let (local, model) = (kept_locals[k].lane(lane), kept_model[k].lane(lane));
                locals[j.index()].set_lane(lane, &local);
                model_from_joint[j.index()].set_lane(lane, &model);
            }
            let error = c.lane(lane).distance(goal.target.lane(lane));
            reports[lane] = IkReport { reached: false, error, iterations: 0 };
        }
    }
    reports
}

/// [`crate::solve_chain`] per lane. `points` is working space, one per chain joint; it
/// receives the solved joint positions, model space.
///
/// # Panics
/// If the chain has a bone of zero length or more than 32 bones (the evaluator checks both
/// before it evaluates lanes).
#[inline(always)]
pub fn solve_chain_lanes(
    skeleton: &Skeleton,
    chain: &[JointId],
    goal: &LIkGoal,
    options: &FabrikOptions,
    points: &mut [LVec3],
    locals: &mut [LTransform],
    model_from_joint: &mut [LAffine],
) -> [IkReport; super::LANES] {
    let n = chain.len();
    assert!(points.len() == n && n - 1 <= MAX_CACHED_BONES, "one point per joint, ≤ 32 bones");
    let mut current = [LVec3::ZERO; MAX_CACHED_BONES + 1];
    for (c, j) in current.iter_mut().zip(chain) {
        *c = model_from_joint[j.index()].translation;
    }
    let current = &current[..n];
    let mut lengths = [Lanes::ZERO; MAX_CACHED_BONES];
    let mut total = Lanes::splat(-0.0);
    for i in 0..n - 1 {
        lengths[i] = current[i].distance(current[i + 1]);
        total += lengths[i];
    }
    let root = current[0];
    let to_target = goal.target - root;
    let straight = to_target.length().ge(total);
    let solved = if straight.iter().all(|s| *s) {
        [false; super::LANES]
    } else {
        curl_lanes(points, current, total, goal)
    };
    if any(straight) {
        let (aim, ok) = try_normalize(to_target);
        let aim = LVec3::select(ok, aim, LVec3::splat(DVec3::X));
        let mut point = root;
        points[0] = LVec3::select(straight, root, points[0]);
        for i in 0..n - 1 {
            point += lengths[i] * aim;
            points[i + 1] = LVec3::select(straight, point, points[i + 1]);
        }
    }
    let mut iterations = [0; super::LANES];
    for lane in 0..super::LANES {
        if straight[lane] || solved[lane] {
            continue;
        }
        let mut scalar = [DVec3::ZERO; MAX_CACHED_BONES + 1];
        let scalar = &mut scalar[..n];
        scalar.iter_mut().zip(current).for_each(|(s, c)| *s = c.lane(lane));
        let length = |i: usize| lengths[i].0[lane];
        iterations[lane] = fabrik(scalar, length, total.0[lane], goal.target.lane(lane), options);
        points.iter_mut().zip(scalar.iter()).for_each(|(p, s)| p.set_lane(lane, *s));
    }
    let end_parent =
        aim_chain_lanes(skeleton, chain, points, goal.parent_rotation, locals, model_from_joint);
    let reach = (total, options.tolerance, iterations);
    finish_lanes(chain[n - 1], end_parent, goal, reach, locals, model_from_joint)
}

/// A 2-vector per lane (the curl's plane).
#[derive(Clone, Copy)]
struct LVec2 {
    x: Lanes,
    y: Lanes,
}

impl LVec2 {
    const ZERO: Self = Self { x: Lanes::ZERO, y: Lanes::ZERO };
    const X: Self = Self { x: Lanes::ONE, y: Lanes::ZERO };

    #[inline(always)]
    fn complex_mul(self, b: Self) -> Self {
        Self { x: self.x * b.x - self.y * b.y, y: self.x * b.y + self.y * b.x }
    }

    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Self { x: self.x + b.x, y: self.y + b.y }
    }

    #[inline(always)]
    fn scale(self, s: Lanes) -> Self {
        Self { x: s * self.x, y: s * self.y }
    }

    #[inline(always)]
    fn perp(self) -> Self {
        Self { x: -self.y, y: self.x }
    }

    #[inline(always)]
    fn dot(self, b: Self) -> Lanes {
        self.x * b.x + self.y * b.y
    }
}

/// The scalar `curl` per lane; returns where it solved (other lanes' points are garbage).
#[inline(always)]
fn curl_lanes(points: &mut [LVec3], current: &[LVec3], total: Lanes, goal: &LIkGoal) -> Mask {
    let n = points.len();
    let root = current[0];
    let to_target = goal.target - root;
    let distance = to_target.length();
    let current_chord = current[n - 1] - root;
    let pre_turn = match goal.pole {
        Some(_) => {
            let length_product =
                (current_chord.length_squared() * to_target.length_squared()).sqrt();
            let (arc, ok) = arc_unnormalized(current_chord, to_target, length_product);
            LQuat::select(ok, arc.normalize(), LQuat::IDENTITY)
        }
        None => LQuat::IDENTITY,
    };
    let mut turned = [LVec3::ZERO; MAX_CACHED_BONES + 1];
    for (t, c) in turned.iter_mut().zip(current) {
        *t = root + pre_turn * (*c - root);
    }
    let current = &turned[..n];
    let chord = current[n - 1] - root;
    let (along, along_ok) = try_normalize(chord);
    let mut failed = not(along_ok);
    failed = core::array::from_fn(|i| failed[i] || distance.0[i] > chord.length().0[i]);
    let mut interior = LVec3::ZERO;
    for c in &current[1..n - 1] {
        interior += *c - root;
    }
    let (interior_side, interior_ok) = perpendicular_part(interior, along);
    let mut side = interior_side;
    let mut have_side = interior_ok;
    if let Some(pole) = goal.pole {
        let (pole_side, pole_ok) = perpendicular_part(pole - root, along);
        side = LVec3::select(pole_ok, pole_side, side);
        have_side = core::array::from_fn(|i| pole_ok[i] || have_side[i]);
    }
    any_orthonormal_into(along, and(not(have_side), not(failed)), &mut side);
    let axis = side.cross(along);
    let across = axis.cross(along);
    let bones = n - 1;
    let mut normal = [Lanes::ZERO; MAX_CACHED_BONES];
    let mut planar = [LVec2::ZERO; MAX_CACHED_BONES];
    for k in 0..bones {
        let v = current[k + 1] - current[k];
        normal[k] = v.dot(axis);
        planar[k] = LVec2 { x: v.dot(along), y: v.dot(across) };
    }
    let planar = &planar[..bones];
    let mut out_of_plane = Lanes::splat(-0.0);
    normal[..bones].iter().for_each(|v| out_of_plane += *v);
    let offset = out_of_plane * out_of_plane;
    let distance_squared = distance * distance;
    let residual = |theta: Lanes| {
        let (sine, cosine) = sin_cos(theta);
        let step = LVec2 { x: cosine, y: sine };
        let (mut turn, mut sum, mut slope) = (LVec2::X, LVec2::ZERO, LVec2::ZERO);
        for (k, part) in planar.iter().enumerate() {
            let turned = turn.complex_mul(*part);
            sum = sum.add(turned);
            slope = slope.add(turned.perp().scale(Lanes::splat(k as f64)));
            turn = turn.complex_mul(step);
        }
        let f = offset + sum.dot(sum) - distance_squared;
        (f, Lanes::splat(2.0) * sum.dot(slope))
    };
    let tolerance =
        Lanes::splat(2.0) * distance.max(Lanes::splat(1e-300)) * Lanes::splat(1e-12) * total;
    let mut low = Lanes::ZERO;
    let mut high = Lanes::splat(TAU / bones as f64);
    let (mut sum, mut first, mut second) = (LVec2::ZERO, LVec2::ZERO, LVec2::ZERO);
    for (k, part) in planar.iter().enumerate() {
        let k = Lanes::splat(k as f64);
        sum = sum.add(*part);
        first = first.add(part.perp().scale(k));
        let term = part.scale(k * k);
        second = LVec2 { x: second.x - term.x, y: second.y - term.y };
    }
    let f0 = offset + sum.dot(sum) - distance_squared;
    let slope0 = Lanes::splat(2.0) * sum.dot(first);
    let curvature0 = Lanes::splat(2.0) * (first.dot(first) + sum.dot(second));
    let discriminant = slope0 * slope0 - Lanes::splat(2.0) * curvature0 * f0;
    let mut theta = Lanes(core::array::from_fn(|i| {
        let (slope0, curvature0, discriminant) = (slope0.0[i], curvature0.0[i], discriminant.0[i]);
        let guess = if curvature0 < 0.0 && discriminant >= 0.0 {
            (-slope0 - discriminant.sqrt()) / curvature0
        } else {
            -f0.0[i] / slope0.min(-1e-300)
        };
        if guess.is_finite() { guess.clamp(0.0, 0.5 * high.0[i]) } else { 0.0 }
    }));
    let mut active = not(failed);
    let mut solved = [false; super::LANES];
    // Whether a full turn of curl brings the end inside the target's distance, per lane,
    // asked (as the scalar solver does) only when Newton strays.
    let mut bracketed: [Option<bool>; super::LANES] = [None; super::LANES];
    for _ in 0..100 {
        if !any(active) {
            break;
        }
        let (f, slope) = residual(theta);
        let mut wants_bracket = [false; super::LANES];
        for i in 0..super::LANES {
            if !active[i] {
                continue;
            }
            let (f, theta_i) = (f.0[i], theta.0[i]);
            if f.abs() <= tolerance.0[i] {
                solved[i] = true;
                active[i] = false;
                continue;
            }
            if f > 0.0 {
                low.0[i] = theta_i
            } else {
                high.0[i] = theta_i
            }
            let newton = theta_i - f / slope.0[i];
            if newton > low.0[i] && newton < high.0[i] {
                theta.0[i] = newton;
            } else {
                wants_bracket[i] = bracketed[i].is_none();
                if !wants_bracket[i] {
                    step_or_stop(i, &bracketed, &mut theta, low, high, &mut active);
                }
            }
        }
        if any(wants_bracket) {
            let at_high = residual(high).0;
            for i in (0..super::LANES).filter(|i| wants_bracket[*i]) {
                bracketed[i] = Some(at_high.0[i] <= 0.0);
                step_or_stop(i, &bracketed, &mut theta, low, high, &mut active);
            }
        }
    }
    let (sine, cosine) = sin_cos(theta);
    let step = LVec2 { x: cosine, y: sine };
    let mut turn = LVec2::X;
    points[0] = root;
    for (k, part) in planar.iter().enumerate() {
        let turned = turn.complex_mul(*part);
        points[k + 1] = points[k] + normal[k] * axis + turned.x * along + turned.y * across;
        turn = turn.complex_mul(step);
    }
    let end = points[n - 1] - root;
    let length_product = (end.length_squared() * to_target.length_squared()).sqrt();
    let (arc, ok) = arc_unnormalized(end, to_target, length_product);
    let onto_target = arc.normalize();
    for p in points.iter_mut() {
        *p = LVec3::select(ok, root + onto_target * (*p - root), *p);
    }
    solved
}

/// Newton strayed in lane `i`: bisect if a full turn brackets the target, else give up.
#[inline(always)]
fn step_or_stop(
    i: usize,
    bracketed: &[Option<bool>; super::LANES],
    theta: &mut Lanes,
    low: Lanes,
    high: Lanes,
    active: &mut Mask,
) {
    if bracketed[i] == Some(true) {
        theta.0[i] = 0.5 * (low.0[i] + high.0[i]);
    } else {
        active[i] = false;
    }
}

/// The scalar `aim_chain` per lane.
#[inline(always)]
fn aim_chain_lanes(
    skeleton: &Skeleton,
    chain: &[JointId],
    points: &[LVec3],
    parent_rotation: Option<LQuat>,
    locals: &mut [LTransform],
    model_from_joint: &mut [LAffine],
) -> (LAffine, LQuat) {
    let mut parent =
        skeleton.parent(chain[0]).map_or(LAffine::IDENTITY, |p| model_from_joint[p.index()]);
    let mut parent_rotation = parent_rotation.unwrap_or_else(|| {
        LQuat::from_lanes(core::array::from_fn(|i| rotation_of(&parent.lane(i))))
    });
    for (i, pair) in chain.windows(2).enumerate() {
        let (joint, child) = (pair[0].index(), pair[1].index());
        let child_translation = locals[child].translation;
        let local = &mut locals[joint];
        let origin = parent.transform_point3(local.translation);
        let scaled = LVec3::new(
            local.scale.x * child_translation.x,
            local.scale.y * child_translation.y,
            local.scale.z * child_translation.z,
        );
        let from = local.rotation * scaled;
        let to = parent.matrix3.transpose_mul_vec3(points[i + 1] - origin);
        let length_product = (from.length_squared() * to.length_squared()).sqrt();
        let (arc, ok) = arc_unnormalized(from, to, length_product);
        local.rotation = LQuat::select(ok, (arc * local.rotation).normalize(), local.rotation);
        let joint_model = LAffine {
            matrix3: parent.matrix3.mul_mat3(&local.to_affine().matrix3),
            translation: origin,
        };
        model_from_joint[joint] = joint_model;
        parent = joint_model;
        parent_rotation = parent_rotation * local.rotation;
    }
    (parent, parent_rotation)
}

/// The scalar `finish` per lane; `reach` holds each lane's chain length, the relative
/// tolerance and each lane's FABRIK passes.
#[inline(always)]
fn finish_lanes(
    end: JointId,
    (parent, parent_rotation): (LAffine, LQuat),
    goal: &LIkGoal,
    (length, tolerance, iterations): (Lanes, f64, [usize; super::LANES]),
    locals: &mut [LTransform],
    model_from_joint: &mut [LAffine],
) -> [IkReport; super::LANES] {
    if let Some(rotation) = goal.end_rotation {
        locals[end.index()].rotation = (parent_rotation.conjugate() * rotation).normalize();
    }
    let model = parent.mul_affine(&locals[end.index()].to_affine());
    model_from_joint[end.index()] = model;
    let error = model.translation.distance(goal.target);
    core::array::from_fn(|i| {
        let error = error.0[i];
        let reached = error <= tolerance * length.0[i].max(1e-300);
        IkReport { reached, error, iterations: iterations[i] }
    })
}
