//! Inverse kinematics: analytic two-bone with a pole vector and soft reach; longer chains by a
//! one-angle curl of their current pose, FABRIK beyond its reach. Both write joint local
//! rotations and refresh the chain's model transforms.

use glam::{DAffine3, DMat3, DQuat, DVec2, DVec3};
#[cfg(not(feature = "std"))]
use num_traits::Float;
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
    /// length: 1e-6 analytic, [`FabrikOptions::tolerance`] for longer chains).
    pub reached: bool,
    /// Distance from the end joint to the target, model units.
    pub error: f64,
    /// FABRIK passes used (0 for the two-bone solver and for a chain that curled).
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
pub(crate) const TWO_BONE_TOLERANCE: f64 = 1e-6;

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

/// Solves a chain of any length, allocating nothing; inputs and outputs as for
/// [`solve_two_bone`]. A target inside the current pose's reach is met by curling the pose
/// (every joint turned by one extra angle about an axis fixed in the pose: exact, smooth, a
/// function of the target); one beyond it (or too close to the root for a curl) by FABRIK
/// from the current pose (≤ `options.max_iterations` passes).
/// `points` is working space, one per chain joint; it receives the solved joint positions,
/// model space.
pub fn solve_chain(
    skeleton: &Skeleton,
    chain: &[JointId],
    goal: &IkGoal,
    options: &FabrikOptions,
    points: &mut [DVec3],
    locals: &mut [Transform],
    model_from_joint: &mut [DAffine3],
) -> IkReport {
    assert_eq!(points.len(), chain.len(), "one point per chain joint");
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
    let root = position(0, model_from_joint);
    let to_target = goal.target - root;
    let mut iterations = 0;
    if to_target.length() >= total {
        let aim = to_target.try_normalize().unwrap_or(DVec3::X);
        points[0] = root;
        for i in 0..n - 1 {
            points[i + 1] = points[i] + length(i) * aim;
        }
    } else if !curl(points, |i| position(i, model_from_joint), total, goal) {
        (0..n).for_each(|i| points[i] = position(i, model_from_joint));
        iterations = fabrik(points, length, total, goal.target, options);
    }
    let end_parent =
        aim_chain(skeleton, chain, points, goal.parent_rotation, locals, model_from_joint);
    let reach = Reach { length: total, tolerance: options.tolerance, iterations };
    finish(chain[n - 1], end_parent, goal, reach, locals, model_from_joint)
}

/// Reaches a target no farther than the current pose's end by curling the current pose: every
/// bone turns by the same extra angle θ per joint about one axis fixed in the pose (so the
/// chain bends further toward the pole, else the way it already bends, else some fixed way),
/// θ solving |chord(θ)| = d by safeguarded Newton, then the whole chain turns about its root
/// onto the target. With a pole the pose is turned toward the target first, so the final bend
/// lies in the target–pole plane. The result depends on the target and the current (rest)
/// pose alone, keeps the pose's own shape (θ = 0 at its own reach), and is smooth along the
/// chain. FABRIK from a nearly straight start, by contrast, buckles a chain it compresses into
/// a zigzag (on the crawl's tail: bends of 20–60° alternating in direction at every joint) and
/// depends on where it starts. Writes `points` and returns true, or false when the target is
/// farther than the current end, too close to reach by less than a full turn of curl, or the
/// chain has more than `MAX_CACHED_BONES` bones.
fn curl(points: &mut [DVec3], current: impl Fn(usize) -> DVec3, total: f64, goal: &IkGoal) -> bool {
    let n = points.len();
    let root = current(0);
    let to_target = goal.target - root;
    let distance = to_target.length();
    let current_chord = current(n - 1) - root;
    let pre_turn = goal
        .pole
        .and_then(|_| {
            let length_product =
                (current_chord.length_squared() * to_target.length_squared()).sqrt();
            arc_unnormalized(current_chord, to_target, length_product)
        })
        .map_or(DQuat::IDENTITY, DQuat::normalize);
    let current = |k: usize| root + pre_turn * (current(k) - root);
    let chord = current(n - 1) - root;
    let Some(along) = chord.try_normalize() else {
        return false;
    };
    if distance > chord.length() {
        return false;
    }
    let interior = (1..n - 1).map(|k| current(k) - root).sum::<DVec3>();
    let side = goal
        .pole
        .and_then(|pole| perpendicular_part(pole - root, along))
        .or_else(|| perpendicular_part(interior, along))
        .unwrap_or_else(|| along.any_orthonormal_vector());
    // Turning about `axis` by φ multiplies a bone's part in the (along, across) plane by e^{iφ}.
    let axis = side.cross(along);
    let across = axis.cross(along);
    let bones = n - 1;
    // Each bone's part along the axis (unchanged by the curl) and in the plane.
    if bones > MAX_CACHED_BONES {
        return false;
    }
    let (mut normal, mut planar) = ([0.0; MAX_CACHED_BONES], [DVec2::ZERO; MAX_CACHED_BONES]);
    for k in 0..bones {
        let v = current(k + 1) - current(k);
        normal[k] = v.dot(axis);
        planar[k] = DVec2::new(v.dot(along), v.dot(across));
    }
    let planar = &planar[..bones];
    let out_of_plane: f64 = normal[..bones].iter().sum();
    // f(θ) = |chord(θ)|² − d² and its slope.
    let residual = |theta: f64| {
        let (sine, cosine) = theta.sin_cos();
        let step = DVec2::new(cosine, sine);
        let (mut turn, mut sum, mut slope) = (DVec2::X, DVec2::ZERO, DVec2::ZERO);
        for (k, part) in planar.iter().enumerate() {
            let turned = complex_mul(turn, *part);
            sum += turned;
            slope += k as f64 * DVec2::new(-turned.y, turned.x);
            turn = complex_mul(turn, step);
        }
        let f = out_of_plane * out_of_plane + sum.length_squared() - distance * distance;
        (f, 2.0 * sum.dot(slope))
    };
    let tolerance = 2.0 * distance.max(1e-300) * 1e-12 * total;
    let (mut low, mut high) = (0.0, core::f64::consts::TAU / bones as f64);
    // Whether a full turn of curl brings the end inside the target's distance, asked only when
    // Newton strays (it seldom does from the guess below).
    let mut bracketed = None;
    // First guess: the root of f's second-order expansion at θ = 0, where e^{ikθ} = 1.
    let (mut sum, mut first, mut second) = (DVec2::ZERO, DVec2::ZERO, DVec2::ZERO);
    for (k, part) in planar.iter().enumerate() {
        let k = k as f64;
        sum += *part;
        first += k * DVec2::new(-part.y, part.x);
        second -= k * k * *part;
    }
    let f0 = out_of_plane * out_of_plane + sum.length_squared() - distance * distance;
    let slope0 = 2.0 * sum.dot(first);
    let curvature0 = 2.0 * (first.length_squared() + sum.dot(second));
    let discriminant = slope0 * slope0 - 2.0 * curvature0 * f0;
    let guess = if curvature0 < 0.0 && discriminant >= 0.0 {
        (-slope0 - discriminant.sqrt()) / curvature0
    } else {
        -f0 / slope0.min(-1e-300)
    };
    let mut theta = if guess.is_finite() { guess.clamp(0.0, 0.5 * high) } else { 0.0 };
    let mut solved = false;
    for _ in 0..100 {
        let (f, slope) = residual(theta);
        if f.abs() <= tolerance {
            solved = true;
            break;
        }
        if f > 0.0 {
            low = theta
        } else {
            high = theta
        }
        let newton = theta - f / slope;
        theta = if newton > low && newton < high {
            newton
        } else if *bracketed.get_or_insert_with(|| residual(high).0 <= 0.0) {
            0.5 * (low + high)
        } else {
            break;
        };
    }
    if !solved {
        return false;
    }
    let (sine, cosine) = theta.sin_cos();
    let step = DVec2::new(cosine, sine);
    let mut turn = DVec2::X;
    points[0] = root;
    for (k, part) in planar.iter().enumerate() {
        let turned = complex_mul(turn, *part);
        points[k + 1] = points[k] + normal[k] * axis + turned.x * along + turned.y * across;
        turn = complex_mul(turn, step);
    }
    let end = points[n - 1] - root;
    let length_product = (end.length_squared() * to_target.length_squared()).sqrt();
    if let Some(arc) = arc_unnormalized(end, to_target, length_product) {
        let onto_target = arc.normalize();
        points.iter_mut().for_each(|p| *p = root + onto_target * (*p - root));
    }
    true
}

/// FABRIK from the current pose `points` (model space, root first), turned about its root so
/// its end points at the target (it need not fold the chain back through its root, where
/// FABRIK crawls). Returns the passes made.
pub(crate) fn fabrik(
    points: &mut [DVec3],
    length: impl Fn(usize) -> f64,
    total: f64,
    target: DVec3,
    options: &FabrikOptions,
) -> usize {
    let n = points.len();
    let root = points[0];
    let to_target = target - root;
    let end = points[n - 1] - root;
    let length_product = (end.length_squared() * to_target.length_squared()).sqrt();
    if let Some(arc) = arc_unnormalized(end, to_target, length_product) {
        let turn = arc.normalize();
        points.iter_mut().for_each(|p| *p = root + turn * (*p - root));
    }
    points[0] = root;
    // A reshaped start has its end on the target but its bones off length: one pass at least.
    let reshaped = reshape_to_chord(points, total, target);
    let tolerance = options.tolerance * total;
    let mut iterations = 0;
    for _ in 0..options.max_iterations {
        if (iterations > 0 || !reshaped) && points[n - 1].distance(target) <= tolerance {
            break;
        }
        iterations += 1;
        points[n - 1] = target;
        for i in (0..n - 1).rev() {
            points[i] = place(points[i + 1], points[i], length(i));
        }
        points[0] = root;
        for i in 0..n - 1 {
            points[i + 1] = place(points[i], points[i + 1], length(i));
        }
    }
    iterations
}

#[inline]
fn complex_mul(a: DVec2, b: DVec2) -> DVec2 {
    DVec2::new(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x)
}

/// Near full extension FABRIK converges slowly, because the chord of a bent chain changes with
/// the square of its bend. A start (already turned toward the target) whose end is between half
/// and nearly all of the reach is therefore stretched along the root–target axis onto the new
/// chord and its bend scaled by √((L − d_new) / (L − d_start)), the shallow-bend law, clamped
/// to 1.25× either way so a nearly straight start is not blown up. Stretching the iguana's tail
/// past its rest reach, ten passes leave 1.5e-4 of its length instead of 7.9e-4. Returns
/// whether it reshaped.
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
pub(crate) const MAX_CACHED_BONES: usize = 32;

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
pub(crate) fn soft_reach(distance: f64, min_reach: f64, max_reach: f64, softness: f64) -> f64 {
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
