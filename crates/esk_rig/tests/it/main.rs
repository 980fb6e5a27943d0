//! Integration tests of esk_rig: IK invariants on generic chains (the built-in creatures' legs
//! and tail are tested in esk_core, which owns them).

mod curve;

use esk_rig::{
    FabrikOptions, IkGoal, IkReport, Skeleton, SkeletonBuilder, Transform, local_to_model,
    solve_chain, solve_two_bone,
};
use glam::{DAffine3, DQuat, DVec3};
use proptest::prelude::*;

/// A root, then one bone per length, each bent 0.2 rad about x from its parent.
fn chain(lengths: &[f64]) -> Skeleton {
    let mut b = SkeletonBuilder::new();
    b.joint("root", None, Transform::from_translation(DVec3::new(0.0, 1.0, 0.0)));
    let mut parent = "root".to_owned();
    for i in 0..lengths.len() {
        let name = format!("j{i}");
        let rest = Transform::from_translation_rotation(
            if i == 0 { DVec3::ZERO } else { DVec3::new(0.0, -lengths[i - 1], 0.0) },
            DQuat::from_rotation_x(0.2),
        );
        b.joint(&name, Some(&parent), rest);
        parent = name;
    }
    b.joint(
        "end",
        Some(&parent),
        Transform::from_translation(DVec3::new(0.0, -lengths[lengths.len() - 1], 0.0)),
    );
    b.build().expect("chain")
}

fn pose(s: &Skeleton) -> (Vec<Transform>, Vec<DAffine3>) {
    let locals = s.rest().to_vec();
    let mut model = vec![DAffine3::IDENTITY; s.len()];
    local_to_model(s, &locals, &mut model);
    (locals, model)
}

/// Solves `ids` of `s` toward `goal` from the rest pose with default options.
fn solve_from_rest(
    s: &Skeleton,
    ids: &[esk_rig::JointId],
    goal: &IkGoal,
) -> (IkReport, Vec<DAffine3>) {
    let (mut locals, mut model) = pose(s);
    let mut points = vec![DVec3::ZERO; ids.len()];
    let options = FabrikOptions::default();
    let report = solve_chain(s, ids, goal, &options, &mut points, &mut locals, &mut model);
    (report, model)
}

fn lengths_of(model: &[DAffine3], chain: &[usize]) -> Vec<f64> {
    chain.windows(2).map(|w| model[w[0]].translation.distance(model[w[1]].translation)).collect()
}

proptest! {
    #[test]
    fn two_bone_reaches_reachable_targets_in_the_pole_plane(
        upper in 0.3f64..1.5, lower in 0.3f64..1.5,
        direction in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
        fraction in 0.05f64..0.98,
        pole in (-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0),
    ) {
        let s = chain(&[upper, lower]);
        let (mut locals, mut model) = pose(&s);
        let ids = [1u32, 2, 3].map(esk_rig::JointId);
        let hip = model[1].translation;
        let dir = DVec3::from(direction).try_normalize().unwrap_or(DVec3::X);
        let min = (upper - lower).abs();
        let target = hip + dir * (min + fraction * (upper + lower - min)).max(min + 1e-3);
        let pole = DVec3::from(pole);
        prop_assume!((pole - hip).cross(target - hip).length() > 1e-3);
        let goal = IkGoal { pole: Some(pole), ..IkGoal::at(target) };
        let before = lengths_of(&model, &[1, 2, 3]);
        let report = solve_two_bone(&s, ids, &goal, &mut locals, &mut model);
        prop_assert!(report.reached, "{report:?}");
        let knee = model[2].translation;
        let normal = (target - hip).cross(pole - hip).normalize();
        prop_assert!((knee - hip).dot(normal).abs() < 1e-6);
        // The knee bends toward the pole's side of the hip–target line.
        prop_assert!((knee - hip).dot(pole - hip - (target - hip).normalize() * (pole - hip).dot((target - hip).normalize())) >= -1e-9);
        for (a, b) in before.iter().zip(lengths_of(&model, &[1, 2, 3])) {
            prop_assert!((a - b).abs() < 1e-6 * a);
        }
        // The locals reproduce the model transforms the solver wrote.
        let mut check = vec![DAffine3::IDENTITY; s.len()];
        local_to_model(&s, &locals, &mut check);
        prop_assert!(check[3].translation.distance(target) < 1e-6);
    }

    #[test]
    fn long_chains_reach_reachable_targets_and_keep_lengths(
        lengths in proptest::collection::vec(0.2f64..1.0, 3..7),
        direction in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
        fraction in 0.5f64..0.95,
    ) {
        let s = chain(&lengths);
        let (mut locals, mut model) = pose(&s);
        let ids: Vec<_> = (1..=lengths.len() + 1).map(|i| esk_rig::JointId(i as u32)).collect();
        let total: f64 = lengths.iter().sum();
        let longest = lengths.iter().copied().fold(0.0, f64::max);
        // Past the rest pose's reach FABRIK solves; it crawls where a chain must fold back
        // into a zig-zag (targets close to the root): this covers the outer half of the shell.
        prop_assume!(fraction * total > (2.0 * longest - total).max(0.0) + 0.1 * total);
        let dir = DVec3::from(direction).try_normalize().unwrap_or(DVec3::X);
        let target = model[1].translation + dir * fraction * total;
        let before = lengths_of(&model, &(1..=lengths.len() + 1).collect::<Vec<_>>());
        let mut points = vec![DVec3::ZERO; ids.len()];
        let options = FabrikOptions { max_iterations: 200, ..FabrikOptions::default() };
        let report = solve_chain(&s, &ids, &IkGoal::at(target), &options, &mut points, &mut locals, &mut model);
        prop_assert!(report.reached, "{report:?}");
        let after = lengths_of(&model, &(1..=lengths.len() + 1).collect::<Vec<_>>());
        for (a, b) in before.iter().zip(&after) {
            prop_assert!((a - b).abs() < 1e-6 * a);
        }
    }
}

proptest! {
    /// Inside the rest pose's reach a long chain curls: exactly onto the target, bones kept,
    /// bending one way all along (the rest bends 0.2 rad per joint about x, so every bend stays
    /// about one axis, no zigzag), and the same pose whatever the joints held before.
    #[test]
    fn long_chains_curl_onto_targets_inside_their_reach(
        lengths in proptest::collection::vec(0.2f64..1.0, 3..7),
        direction in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
        fraction in 0.02f64..1.0,
    ) {
        let s = chain(&lengths);
        let joints: Vec<usize> = (1..=lengths.len() + 1).collect();
        let ids: Vec<_> = joints.iter().map(|&i| esk_rig::JointId(i as u32)).collect();
        let (rest_locals, rest_model) = pose(&s);
        let total: f64 = lengths.iter().sum();
        let root = rest_model[1].translation;
        let reach = rest_model[joints[joints.len() - 1]].translation.distance(root);
        let dir = DVec3::from(direction).try_normalize().unwrap_or(DVec3::X);
        let target = root + dir * fraction * reach;
        let options = FabrikOptions::default();
        let mut points = vec![DVec3::ZERO; ids.len()];
        let solve = |locals: &mut Vec<Transform>, model: &mut Vec<DAffine3>, points: &mut Vec<DVec3>| {
            solve_chain(&s, &ids, &IkGoal::at(target), &options, points, locals, model)
        };
        let (mut locals, mut model) = (rest_locals.clone(), rest_model.clone());
        let report = solve(&mut locals, &mut model, &mut points);
        let curled = model[joints[joints.len() - 1]].translation.distance(target) / total;
        // A full turn of curl is the limit: bones too unequal to close a circle may not get
        // that close to the root (then FABRIK tries).
        prop_assume!(report.iterations == 0);
        prop_assert!(curled < 1e-9, "{curled:e} of the length off, {report:?}");
        for (a, b) in lengths_of(&rest_model, &joints).iter().zip(lengths_of(&model, &joints)) {
            prop_assert!((a - b).abs() < 1e-9 * a);
        }
        let bones: Vec<DVec3> = joints
            .windows(2)
            .map(|w| (model[w[1]].translation - model[w[0]].translation).normalize())
            .collect();
        let bends: Vec<DVec3> = bones.windows(2).map(|b| b[0].cross(b[1])).collect();
        for pair in bends.windows(2) {
            prop_assert!(pair[0].normalize().dot(pair[1].normalize()) > 1.0 - 1e-9, "bends {pair:?}");
        }
        // Solving again from the rest pose with garbage in the working points gives the same
        // pose: nothing carries over from an earlier solve.
        let (mut again_locals, mut again_model) = (rest_locals, rest_model);
        points.fill(DVec3::splat(9.0));
        solve(&mut again_locals, &mut again_model, &mut points);
        for j in &joints {
            prop_assert!(again_model[*j].translation.distance(model[*j].translation) < 1e-12 * total);
        }
    }
}

#[test]
fn a_long_chain_at_its_rest_target_keeps_its_rest_pose() {
    let s = chain(&[0.5, 0.7, 0.4, 0.6]);
    let (_, rest) = pose(&s);
    let ids: Vec<_> = (1..=5).map(esk_rig::JointId).collect();
    let (report, model) = solve_from_rest(&s, &ids, &IkGoal::at(rest[5].translation));
    assert!(report.reached && report.iterations == 0, "{report:?}");
    for (j, (a, b)) in model.iter().zip(&rest).enumerate() {
        assert!(a.translation.distance(b.translation) < 1e-12, "joint {j}");
        assert!(a.matrix3.abs_diff_eq(b.matrix3, 1e-12), "joint {j}");
    }
}

#[test]
fn unreachable_target_straightens_the_chain_toward_it() {
    let s = chain(&[1.0, 1.0]);
    let (mut locals, mut model) = pose(&s);
    let target = DVec3::new(5.0, -2.0, 1.0);
    let ids = [1u32, 2, 3].map(esk_rig::JointId);
    let report = solve_two_bone(&s, ids, &IkGoal::at(target), &mut locals, &mut model);
    assert!(!report.reached);
    let aim = (target - model[1].translation).normalize();
    for j in [2, 3] {
        let along = (model[j].translation - model[1].translation).normalize();
        assert!(along.distance(aim) < 1e-9, "joint {j} off the line");
    }
}

#[test]
fn soft_reach_eases_in_without_a_snap() {
    let s = chain(&[1.0, 1.0]);
    let ids = [1u32, 2, 3].map(esk_rig::JointId);
    let mut previous = 0.0;
    let mut previous_step = f64::INFINITY;
    for i in 0..60 {
        let (mut locals, mut model) = pose(&s);
        let distance = 1.6 + i as f64 * 0.01;
        let target = model[1].translation + DVec3::new(distance, 0.0, 0.0);
        let goal = IkGoal { softness: 0.1, ..IkGoal::at(target) };
        solve_two_bone(&s, ids, &goal, &mut locals, &mut model);
        let reach = model[3].translation.distance(model[1].translation);
        assert!(reach < 2.0 && reach >= previous, "reach {reach} at {distance}");
        if distance > 1.85 {
            let step = reach - previous;
            assert!(step <= previous_step + 1e-12, "reach must decelerate into full extension");
            previous_step = step;
        }
        previous = reach;
    }
}

/// With a pole, a curled chain bulges toward it even when the target has swung far from the
/// rest direction (the bend plane is set after turning toward the target; without that turn
/// the first case bulged away from its pole).
#[test]
fn a_curled_chain_bends_toward_its_pole() {
    let s = chain(&[0.5, 0.5, 0.5, 0.5, 0.5]);
    let ids: Vec<_> = (1..=6).map(esk_rig::JointId).collect();
    let (_, rest) = pose(&s);
    let root = rest[1].translation;
    let reach = rest[6].translation.distance(root);
    for (direction, pole) in [
        (DVec3::X, DVec3::Z),
        (DVec3::X, -DVec3::Z),
        (DVec3::new(0.0, 0.6, 0.8), DVec3::X),
        (DVec3::NEG_Y, DVec3::new(-1.0, 0.0, 1.0)),
    ] {
        let target = root + direction * 0.6 * reach;
        let goal = IkGoal { pole: Some(root + pole), ..IkGoal::at(target) };
        let (report, model) = solve_from_rest(&s, &ids, &goal);
        assert!(report.reached && report.iterations == 0, "{report:?}");
        let side = (pole - direction * pole.dot(direction)).normalize();
        for (j, joint) in model.iter().enumerate().take(6).skip(2) {
            let offset = joint.translation - root;
            let off_line = offset - direction * offset.dot(direction);
            assert!(off_line.dot(side) > 0.0, "joint {j} bulges away from the pole {pole}");
            // The rest pose's own bends (0.2 rad a joint about x) tilt the chain out of the
            // target–pole plane: measured 23° at most (cosine 0.918).
            let in_plane = off_line.normalize().dot(side);
            assert!(in_plane > 0.9, "joint {j} {in_plane} off the target–pole plane");
        }
    }
}
