//! How marker rotations become interpolable channels (DESIGN §3).

use std::f64::consts::{PI, TAU};

use esk_rig::{EulerOrder, polar_rotation, quat_exp, quat_log, rotation_angle_between};
use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// How a set blends its manipulators' rotations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum RotationMode {
    /// `v_j = log(R̄⁻¹ R_j)` about the chordal mean R̄, blended as 3 channels, `R̄ · exp(v)` out.
    /// Falls back to hemisphere-aligned quaternion blending near the branch cut.
    #[default]
    LogMap,
    /// The paper's Euler channels in the manipulator's rotate order, unwrapped against the first
    /// marker ("faithful").
    Euler,
}

/// A marker's log-map vector longer than this (radians) is too near the branch cut at π.
pub const BRANCH_CUT_MARGIN: f64 = PI - 0.1;

/// The reference rotation R̄ for a manipulator's marker rotations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// R̄ itself.
    pub rotation: DQuat,
    /// True when Σ R_j was too close to rank-deficient and the medoid was used instead.
    pub medoid: bool,
}

/// R̄ = polar(Σ_j R_j); if σ_min(Σ R_j) < 1e-6 σ_max, the marker rotation with the least summed
/// geodesic distance to the others.
pub fn chordal_mean(rotations: &[DQuat]) -> Reference {
    let sum = rotations.iter().fold(DMat3::ZERO, |acc, q| acc + DMat3::from_quat(*q));
    if let Some(rotation) = polar_rotation(sum) {
        return Reference { rotation, medoid: false };
    }
    let cost = |q: &DQuat| rotations.iter().map(|r| rotation_angle_between(*q, *r)).sum::<f64>();
    let medoid = rotations
        .iter()
        .min_by(|a, b| cost(a).total_cmp(&cost(b)))
        .copied()
        .unwrap_or(DQuat::IDENTITY);
    Reference { rotation: medoid, medoid: true }
}

/// The three log-map channels of `rotation` about `reference`.
pub fn to_log(reference: DQuat, rotation: DQuat) -> DVec3 {
    quat_log(reference.inverse() * rotation)
}

/// The rotation of log-map channels `v` about `reference`; `v` is not clamped, so
/// extrapolation keeps turning.
pub fn from_log(reference: DQuat, v: DVec3) -> DQuat {
    // Both factors are unit, so the product is unit to rounding: no normalisation needed.
    reference * quat_exp(v)
}

/// `angle + 2πk` closest to `near` (radians).
pub fn unwrap_near(angle: f64, near: f64) -> f64 {
    angle - TAU * ((angle - near) / TAU).round()
}

/// Euler angles of each rotation in `order`, every angle unwrapped against the first marker's.
pub fn unwrapped_euler(rotations: &[DQuat], order: EulerOrder) -> Vec<DVec3> {
    let mut angles: Vec<DVec3> = rotations.iter().map(|q| order.from_quat(*q)).collect();
    if let Some(&first) = angles.first() {
        for a in angles.iter_mut().skip(1) {
            *a = DVec3::new(
                unwrap_near(a.x, first.x),
                unwrap_near(a.y, first.y),
                unwrap_near(a.z, first.z),
            );
        }
    }
    angles
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_picks_the_nearest_turn() {
        assert!(
            (unwrap_near(-170f64.to_radians(), 170f64.to_radians()) - 190f64.to_radians()).abs()
                < 1e-12
        );
        assert!((unwrap_near(0.5, 0.4) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn chordal_mean_of_opposite_tilts_is_the_middle() {
        let mean = chordal_mean(&[DQuat::from_rotation_x(0.4), DQuat::from_rotation_x(-0.4)]);
        assert!(!mean.medoid && rotation_angle_between(mean.rotation, DQuat::IDENTITY) < 1e-12);
        let spread = [0.0, 120.0, 240.0].map(|d: f64| DQuat::from_rotation_x(d.to_radians()));
        assert!(chordal_mean(&spread).medoid, "Σ R is rank one: the medoid must be used");
    }
}
