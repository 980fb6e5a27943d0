//! Curve manipulators made from a chain: control points fitted to the chain's rest pose, and the
//! command batch that adds them (K locators and the curve) as one undo step.

use esk_rbf::faer::Mat;
use esk_rbf::faer::linalg::solvers::{PartialPivLu, Solve};
use esk_rig::{JointId, Transform, curve_point};
use glam::{DAffine3, DVec3};

use crate::character::Character;
use crate::history::Command;
use crate::manipulator::{
    CURVE_ROLL_MASK, ChannelMask, CurveHandle, CurvePoints, MAX_CURVE_POINTS, Manipulator,
    ManipulatorKind, SpaceAxes, locator_frame,
};
use crate::setup::{Setup, SetupError};

/// Why a curve could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurveError {
    /// The joints do not make a chain.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// Too few or too many control points.
    #[error("a curve takes 2 to {MAX_CURVE_POINTS} control points, not {0}")]
    Points(usize),
}

/// `k` control points whose curve runs through a chain's joint positions (its rest pose, or any
/// pose) as closely as least squares puts it: the ends on the first and last joint, the interior points
/// fitted at the joints' chord-length parameters (a little pull toward the chain's polyline
/// keeps the fit determined when the chain has fewer joints than points).
pub fn fit_control_points(joints: &[DVec3], k: usize) -> Vec<DVec3> {
    let n = joints.len();
    let lengths: Vec<f64> = joints.windows(2).map(|w| w[0].distance(w[1])).collect();
    let total: f64 = lengths.iter().sum();
    let mut u = Vec::with_capacity(n);
    let mut arc = 0.0;
    u.push(0.0);
    for l in &lengths {
        arc += l;
        u.push(if total > 0.0 { arc / total } else { 0.0 });
    }
    // The polyline at even arc length: the starting guess and the pull.
    let along = |t: f64| -> DVec3 {
        let target = t * total;
        let mut walked = 0.0;
        for (i, l) in lengths.iter().enumerate() {
            if walked + l >= target && *l > 0.0 {
                return joints[i].lerp(joints[i + 1], (target - walked) / l);
            }
            walked += l;
        }
        joints[n - 1]
    };
    let mut guess: Vec<DVec3> = (0..k).map(|j| along(j as f64 / (k - 1) as f64)).collect();
    (guess[0], guess[k - 1]) = (joints[0], joints[n - 1]);
    if k <= 2 {
        return guess;
    }
    // Basis values N_j(u_i): the curve is linear in its points.
    let basis = |j: usize, u: f64| -> f64 {
        let mut unit = vec![DVec3::ZERO; k];
        unit[j] = DVec3::X;
        curve_point(&unit, u).x
    };
    let m = k - 2;
    let pull = 1e-6;
    // The normal equations of the interior points, one right-hand column per axis.
    let mut normal = Mat::<f64>::zeros(m, m);
    let mut rhs = Mat::<f64>::zeros(m, 3);
    for (i, ui) in u.iter().enumerate() {
        let row: Vec<f64> = (0..k).map(|j| basis(j, *ui)).collect();
        let target = joints[i] - row[0] * joints[0] - row[k - 1] * joints[n - 1];
        for a in 0..m {
            for axis in 0..3 {
                rhs[(a, axis)] += row[a + 1] * target[axis];
            }
            for b in 0..m {
                normal[(a, b)] += row[a + 1] * row[b + 1];
            }
        }
    }
    for a in 0..m {
        normal[(a, a)] += pull;
        for axis in 0..3 {
            rhs[(a, axis)] += pull * guess[a + 1][axis];
        }
    }
    PartialPivLu::new(normal.as_ref()).solve_in_place(rhs.as_mut());
    let mut points = guess;
    for a in 0..m {
        points[a + 1] = DVec3::new(rhs[(a, 0)], rhs[(a, 1)], rhs[(a, 2)]);
    }
    points
}

/// The commands adding a curve manipulator `name` over the chain `start`..`end` with `k`
/// control points: `k` locators (`name_p0`…) in `space`'s frame along `axes`, fitted to the
/// rest pose, then the curve (its rolls exposed), as one batch.
pub fn add_curve(
    setup: &Setup,
    character: &Character,
    name: &str,
    chain: (JointId, JointId),
    k: usize,
    frame: (Option<JointId>, SpaceAxes),
) -> Result<Command, CurveError> {
    let manipulators = curve_manipulators(setup, character, name, chain, k, frame)?;
    Ok(Command::Batch(manipulators.into_iter().map(Command::ManipulatorAdd).collect()))
}

/// The manipulators [`add_curve`] adds, in order: the `k` locators, then the curve, which names
/// them by the ids `setup` gives next.
pub fn curve_manipulators(
    setup: &Setup,
    character: &Character,
    name: &str,
    (start, end): (JointId, JointId),
    k: usize,
    (space, axes): (Option<JointId>, SpaceAxes),
) -> Result<Vec<Manipulator>, CurveError> {
    if !(2..=MAX_CURVE_POINTS).contains(&k) {
        return Err(CurveError::Points(k));
    }
    let skeleton = &character.skeleton;
    let chain = skeleton.chain(start, end).filter(|c| c.len() >= 2).ok_or_else(|| {
        SetupError::BadChain {
            start: skeleton.name(start).to_owned(),
            end: skeleton.name(end).to_owned(),
        }
    })?;
    let rest = &character.rest_model;
    let joints: Vec<DVec3> = chain.iter().map(|j| rest[j.index()].translation).collect();
    let frame: DAffine3 = locator_frame(space.map(|s| &rest[s.index()]), axes);
    let first = setup.next_manipulator_id().0;
    let mut manipulators = Vec::with_capacity(k + 1);
    let mut ids = Vec::with_capacity(k);
    for (i, point) in fit_control_points(&joints, k).into_iter().enumerate() {
        let translation = frame.inverse().transform_point3(point);
        manipulators.push(Manipulator {
            name: format!("{name}_p{i}"),
            kind: ManipulatorKind::Locator {
                parent: space,
                rest: Transform::from_translation(translation),
                axes,
            },
            mask: ChannelMask::T,
        });
        ids.push(crate::manipulator::ManipulatorId(first + i as u32));
    }
    let points = CurvePoints::new(&ids).expect("2 to MAX points");
    manipulators.push(Manipulator {
        name: name.to_owned(),
        kind: ManipulatorKind::Curve(CurveHandle { start, end, points, stretch: false }),
        mask: CURVE_ROLL_MASK,
    });
    Ok(manipulators)
}
