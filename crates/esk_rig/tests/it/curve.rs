//! Spline IK against the curve's own definition: the test evaluates the clamped B-spline by the
//! Cox–de Boor basis recursion (not the solver's de Boor evaluation) and measures distances to
//! it by dense sampling refined by golden-section search.

use esk_rig::{
    CurveGoal, CurveReport, JointId, Skeleton, SkeletonBuilder, Transform, local_to_model,
    solve_curve,
};
use glam::{DAffine3, DQuat, DVec3};

/// A root at the origin, then one joint per bone length along +x (rest straight), then the tip.
fn chain(lengths: &[f64]) -> Skeleton {
    let mut b = SkeletonBuilder::new();
    b.joint("root", None, Transform::IDENTITY);
    b.joint("j0", Some("root"), Transform::IDENTITY);
    for (i, l) in lengths.iter().enumerate() {
        let rest = Transform::from_translation(DVec3::new(*l, 0.0, 0.0));
        b.joint(&format!("j{}", i + 1), Some(&format!("j{i}")), rest);
    }
    b.build().expect("chain")
}

/// Cox–de Boor: basis function `i` of degree `p` on `knots` at `u` (the last span closed).
fn basis(i: usize, p: usize, u: f64, knots: &[f64]) -> f64 {
    if p == 0 {
        let last = knots[knots.len() - 1];
        let inside = knots[i] <= u && u < knots[i + 1];
        let at_end = u >= last && knots[i] < last && knots[i + 1] >= last;
        return f64::from(u8::from(inside || at_end));
    }
    let mut value = 0.0;
    if knots[i + p] > knots[i] {
        value += (u - knots[i]) / (knots[i + p] - knots[i]) * basis(i, p - 1, u, knots);
    }
    if knots[i + p + 1] > knots[i + 1] {
        value += (knots[i + p + 1] - u) / (knots[i + p + 1] - knots[i + 1])
            * basis(i + 1, p - 1, u, knots);
    }
    value
}

/// The clamped uniform B-spline of degree min(3, K − 1), from its definition.
fn reference_curve(points: &[DVec3], u: f64) -> DVec3 {
    let k = points.len();
    let p = 3.min(k - 1);
    let spans = (k - p) as f64;
    let knots: Vec<f64> =
        (0..k + p + 1).map(|i| ((i as f64 - p as f64) / spans).clamp(0.0, 1.0)).collect();
    (0..k).map(|i| points[i] * basis(i, p, u, &knots)).sum()
}

/// Distance from `x` to the curve and the parameter of the nearest point.
fn distance_to_curve(points: &[DVec3], x: DVec3) -> (f64, f64) {
    let samples = 4000;
    let (mut best, mut best_u) = (f64::INFINITY, 0.0);
    for s in 0..=samples {
        let u = s as f64 / samples as f64;
        let d = reference_curve(points, u).distance(x);
        if d < best {
            (best, best_u) = (d, u);
        }
    }
    let (mut a, mut b) =
        ((best_u - 1.0 / samples as f64).max(0.0), (best_u + 1.0 / samples as f64).min(1.0));
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..200 {
        let (c, d) = (b - golden * (b - a), a + golden * (b - a));
        if reference_curve(points, c).distance(x) < reference_curve(points, d).distance(x) {
            b = d;
        } else {
            a = c;
        }
    }
    let u = 0.5 * (a + b);
    (reference_curve(points, u).distance(x), u)
}

struct Solved {
    report: CurveReport,
    positions: Vec<DVec3>,
    model: Vec<DAffine3>,
}

fn solve(skeleton: &Skeleton, goal: &CurveGoal<'_>) -> Solved {
    let chain: Vec<JointId> = skeleton.joints().skip(1).collect();
    let mut locals = skeleton.rest().to_vec();
    let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
    local_to_model(skeleton, &locals, &mut model);
    let mut positions = vec![DVec3::ZERO; chain.len()];
    let report = solve_curve(skeleton, &chain, goal, &mut positions, &mut locals, &mut model);
    // What the locals say must be what the solver composed.
    let mut composed = vec![DAffine3::IDENTITY; skeleton.len()];
    local_to_model(skeleton, &locals, &mut composed);
    for (a, b) in model.iter().zip(&composed) {
        assert!(a.translation.distance(b.translation) < 1e-12, "locals and model agree");
    }
    Solved { report, positions, model }
}

fn goal(points: &[DVec3]) -> CurveGoal<'_> {
    CurveGoal { points, roll: [0.0, 0.0], stretch: false, parent_rotation: None }
}

const BONES: [f64; 10] = [0.1, 0.08, 0.11, 0.09, 0.1, 0.07, 0.12, 0.1, 0.08, 0.1];

#[test]
fn joints_lie_on_the_curve_at_their_bone_lengths_in_curve_order() {
    let skeleton = chain(&BONES);
    let length: f64 = BONES.iter().sum();
    // An S in the xy plane with some depth, longer than the chain.
    let points = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.35, 0.35, 0.05),
        DVec3::new(0.7, -0.35, -0.05),
        DVec3::new(1.05, 0.0, 0.1),
        DVec3::new(1.3, 0.2, 0.0),
    ];
    let solved = solve(&skeleton, &goal(&points));
    assert!(!solved.report.fallback);
    assert_eq!(solved.report.on_curve, BONES.len() + 1, "the curve is longer than the chain");
    assert!(
        solved.positions[0].distance(reference_curve(&points, 0.0)) < 1e-12,
        "starts at the start"
    );
    let mut previous_u = -1.0;
    for (k, p) in solved.positions.iter().enumerate() {
        let (d, u) = distance_to_curve(&points, *p);
        assert!(d <= 1e-9 * length, "joint {k} is {d:e} off the curve");
        assert!(u > previous_u, "joint {k} out of curve order");
        // The first crossing: no curve point between the previous joint and this one is a
        // bone length or more from the previous joint.
        if k > 0 {
            let from = solved.positions[k - 1];
            let l = BONES[k - 1];
            let inside = (1..200).map(|s| previous_u + (u - previous_u) * s as f64 / 200.0);
            let farthest =
                inside.map(|v| reference_curve(&points, v).distance(from)).fold(0.0, f64::max);
            assert!(farthest <= l * (1.0 + 1e-9), "joint {k}: an earlier crossing at {farthest}");
        }
        previous_u = u;
        // The composed model puts each joint where the solver placed it.
        assert!(solved.model[k + 1].translation.distance(*p) < 1e-12);
    }
    for (k, l) in BONES.iter().enumerate() {
        let placed = solved.positions[k].distance(solved.positions[k + 1]);
        assert!((placed - l).abs() <= 1e-9 * l, "bone {k}: {placed} for {l}");
    }
    // The S: consecutive bones turn one way, then the other.
    let turns: Vec<f64> = solved
        .positions
        .windows(3)
        .map(|w| (w[1] - w[0]).cross(w[2] - w[1]).dot(DVec3::Z))
        .collect();
    assert!(turns.iter().any(|t| *t > 1e-4) && turns.iter().any(|t| *t < -1e-4), "{turns:?}");
}

#[test]
fn control_points_on_a_line_give_a_straight_chain_along_it() {
    let skeleton = chain(&BONES);
    let direction = DVec3::new(1.0, 2.0, -0.5).normalize();
    let start = DVec3::new(0.2, -0.1, 0.3);
    let points: Vec<DVec3> = [0.0, 0.3, 0.9, 1.4].iter().map(|t| start + direction * *t).collect();
    let solved = solve(&skeleton, &goal(&points));
    let mut along = 0.0;
    for (k, p) in solved.positions.iter().enumerate() {
        let offset = *p - start;
        assert!(offset.reject_from(direction).length() < 1e-12, "joint {k} off the line");
        assert!((offset.dot(direction) - along).abs() < 1e-9, "joint {k} at {along}");
        along += BONES.get(k).copied().unwrap_or(0.0);
    }
    // Each bone points along the line: joint k's x axis (the rest bone direction) is `direction`.
    for k in 0..BONES.len() {
        let x = solved.model[k + 1].matrix3.x_axis;
        assert!(x.distance(direction) < 1e-9, "bone {k} points {x}");
    }
}

#[test]
fn a_short_curve_hands_the_rest_of_the_chain_to_its_end_tangent() {
    let skeleton = chain(&BONES);
    let points = [
        DVec3::ZERO,
        DVec3::new(0.2, 0.1, 0.0),
        DVec3::new(0.3, 0.3, 0.0),
        DVec3::new(0.35, 0.5, 0.0),
    ];
    let solved = solve(&skeleton, &goal(&points));
    let on = solved.report.on_curve;
    assert!(on > 1 && on <= BONES.len(), "{on} joints on the curve");
    let end = points[3];
    let tangent = (points[3] - points[2]).normalize();
    for k in on..solved.positions.len() {
        let offset = solved.positions[k] - end;
        assert!(offset.reject_from(tangent).length() < 1e-9, "joint {k} off the end tangent");
        assert!(offset.dot(tangent) >= 0.0);
        let placed = solved.positions[k - 1].distance(solved.positions[k]);
        assert!((placed - BONES[k - 1]).abs() < 1e-9, "bone {}: {placed}", k - 1);
    }
}

#[test]
fn rolls_twist_each_joint_by_its_arc_length_share() {
    let skeleton = chain(&BONES);
    let points = [
        DVec3::ZERO,
        DVec3::new(0.4, 0.3, 0.1),
        DVec3::new(0.8, -0.2, 0.2),
        DVec3::new(1.2, 0.1, 0.0),
    ];
    let plain = solve(&skeleton, &goal(&points));
    let rolled =
        solve(&skeleton, &CurveGoal { roll: [0.0, std::f64::consts::FRAC_PI_2], ..goal(&points) });
    let total: f64 = BONES.iter().sum();
    let mut arc = 0.0;
    for k in 0..=BONES.len() {
        let a = DQuat::from_mat3(&plain.model[k + 1].matrix3);
        let b = DQuat::from_mat3(&rolled.model[k + 1].matrix3);
        let (axis, angle) = (b * a.conjugate()).to_axis_angle();
        let expected = std::f64::consts::FRAC_PI_2 * arc / total;
        assert!((angle - expected).abs() < 1e-9, "joint {k}: twist {angle} for {expected}");
        let bone = if k < BONES.len() {
            plain.positions[k + 1] - plain.positions[k]
        } else {
            plain.positions[k] - plain.positions[k - 1]
        };
        if expected > 1e-6 {
            assert!(axis.distance(bone.normalize()) < 1e-9, "joint {k} twists about {axis}");
        }
        assert!(plain.positions[k].distance(rolled.positions[k]) < 1e-12, "twist moves nothing");
        arc += BONES.get(k).copied().unwrap_or(0.0);
    }
}

#[test]
fn stretch_spans_the_curve() {
    let skeleton = chain(&BONES);
    let points = [
        DVec3::ZERO,
        DVec3::new(0.6, 0.4, 0.0),
        DVec3::new(1.2, -0.3, 0.0),
        DVec3::new(1.8, 0.0, 0.0),
    ];
    let solved = solve(&skeleton, &CurveGoal { stretch: true, ..goal(&points) });
    assert!(solved.report.stretch > 1.0);
    let tip = *solved.positions.last().expect("tip");
    let length: f64 = BONES.iter().sum::<f64>() * solved.report.stretch;
    assert!(tip.distance(points[3]) < 1e-6 * length, "the tip reaches the curve's end: {tip}");
    for (k, l) in BONES.iter().enumerate() {
        let placed = solved.positions[k].distance(solved.positions[k + 1]);
        assert!((placed - l * solved.report.stretch).abs() < 1e-9, "bone {k}");
    }
}

#[test]
fn degenerate_curves_and_chains_fall_back_without_nan() {
    let skeleton = chain(&BONES);
    let same = [DVec3::ONE; 4];
    let nan = [DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::X, DVec3::Y];
    for points in [&same[..], &nan[..], &same[..1]] {
        let solved = solve(&skeleton, &goal(points));
        assert!(solved.report.fallback, "{points:?}");
        assert!(solved.model.iter().all(|m| m.is_finite()));
        // The chain stays in its rest pose.
        assert!(
            solved.model.last().expect("tip").translation.distance(DVec3::new(
                BONES.iter().sum(),
                0.0,
                0.0
            )) < 1e-12
        );
    }
    let zero_bone = chain(&[0.1, 0.0, 0.1]);
    let points = [DVec3::ZERO, DVec3::new(0.1, 0.1, 0.0), DVec3::new(0.3, 0.0, 0.0)];
    let solved = solve(&zero_bone, &goal(&points));
    assert!(!solved.report.fallback);
    assert!(
        solved.model.iter().all(|m| m.is_finite())
            && solved.positions.iter().all(|p| p.is_finite())
    );
    assert!(solved.positions[1].distance(solved.positions[2]) < 1e-12, "the zero bone stays zero");
}
