//! Transforms and rotation maps: TRS, the six Euler orders, quaternion log/exp, hemispheres.

use glam::{DAffine3, DMat3, DQuat, DVec3, EulerRot};
#[cfg(not(feature = "std"))]
use num_traits::Float;
use serde::{Deserialize, Serialize};

/// A joint's local transform: scale, then rotation, then translation (glTF's TRS).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation in the parent's space, in scene units.
    pub translation: DVec3,
    /// Rotation relative to the parent, unit quaternion.
    pub rotation: DQuat,
    /// Per-axis scale; (1, 1, 1) for most rigs.
    pub scale: DVec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// No translation, rotation or scale.
    pub const IDENTITY: Self =
        Self { translation: DVec3::ZERO, rotation: DQuat::IDENTITY, scale: DVec3::ONE };

    /// A pure translation.
    pub fn from_translation(translation: DVec3) -> Self {
        Self { translation, ..Self::IDENTITY }
    }

    /// Translation and rotation, unit scale.
    pub fn from_translation_rotation(translation: DVec3, rotation: DQuat) -> Self {
        Self { translation, rotation, scale: DVec3::ONE }
    }

    /// The affine map `parent_from_local`.
    #[inline]
    pub fn to_affine(&self) -> DAffine3 {
        DAffine3::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// Decomposes an affine map into TRS (exact for maps without shear).
    pub fn from_affine(affine: &DAffine3) -> Self {
        let (scale, rotation, translation) = affine.to_scale_rotation_translation();
        Self { translation, rotation: rotation.normalize(), scale }
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.translation.is_finite() && self.rotation.is_finite() && self.scale.is_finite()
    }
}

/// The order in which three axis rotations are applied (extrinsic, about the parent's fixed
/// axes), as Maya names rotate orders: `Xyz` turns about X first, then Y, then Z, so its matrix
/// is `Rz · Ry · Rx`. A BVH `CHANNELS … Zrotation Xrotation Yrotation` line is `Yxz`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum EulerOrder {
    /// X, then Y, then Z: `Rz · Ry · Rx`.
    #[default]
    Xyz,
    /// X, then Z, then Y: `Ry · Rz · Rx`.
    Xzy,
    /// Y, then X, then Z: `Rz · Rx · Ry`.
    Yxz,
    /// Y, then Z, then X: `Rx · Rz · Ry`.
    Yzx,
    /// Z, then X, then Y: `Ry · Rx · Rz`.
    Zxy,
    /// Z, then Y, then X: `Rx · Ry · Rz`.
    Zyx,
}

impl EulerOrder {
    /// All six orders.
    pub const ALL: [Self; 6] = [Self::Xyz, Self::Xzy, Self::Yxz, Self::Yzx, Self::Zxy, Self::Zyx];

    /// The axes (0 = X, 1 = Y, 2 = Z) in application order.
    pub fn axes(self) -> [usize; 3] {
        match self {
            Self::Xyz => [0, 1, 2],
            Self::Xzy => [0, 2, 1],
            Self::Yxz => [1, 0, 2],
            Self::Yzx => [1, 2, 0],
            Self::Zxy => [2, 0, 1],
            Self::Zyx => [2, 1, 0],
        }
    }

    /// The order whose application sequence is `axes` (each of 0, 1, 2 once).
    pub fn from_axes(axes: [usize; 3]) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.axes() == axes)
    }

    /// glam's extrinsic sequence of the same name (angles passed in application order).
    fn glam(self) -> EulerRot {
        match self {
            Self::Xyz => EulerRot::XYZEx,
            Self::Xzy => EulerRot::XZYEx,
            Self::Yxz => EulerRot::YXZEx,
            Self::Yzx => EulerRot::YZXEx,
            Self::Zxy => EulerRot::ZXYEx,
            Self::Zyx => EulerRot::ZYXEx,
        }
    }

    /// The rotation of per-axis `angles` (radians) applied in this order.
    pub fn to_quat(self, angles: DVec3) -> DQuat {
        let [a, b, c] = self.axes();
        DQuat::from_euler(self.glam(), angles[a], angles[b], angles[c])
    }

    /// Per-axis angles (radians) of `rotation` in this order; the middle angle lies in
    /// [−π/2, π/2].
    pub fn from_quat(self, rotation: DQuat) -> DVec3 {
        let [a, b, c] = self.axes();
        let (first, second, third) = rotation.to_euler(self.glam());
        let mut angles = DVec3::ZERO;
        angles[a] = first;
        angles[b] = second;
        angles[c] = third;
        angles
    }
}

/// The rotation vector (axis × angle, radians, angle in [0, π]) of a unit quaternion.
pub fn quat_log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-12 {
        // Near identity: log ≈ 2 v, exact to first order.
        return 2.0 * v;
    }
    let angle = 2.0 * s.atan2(q.w);
    v * (angle / s)
}

/// The unit quaternion of a rotation vector (axis × angle, radians).
pub fn quat_exp(v: DVec3) -> DQuat {
    let angle = v.length();
    if angle < 1e-12 {
        return DQuat::from_xyzw(0.5 * v.x, 0.5 * v.y, 0.5 * v.z, 1.0).normalize();
    }
    let (sine, cosine) = (0.5 * angle).sin_cos();
    let scale = sine / angle;
    DQuat::from_xyzw(v.x * scale, v.y * scale, v.z * scale, cosine)
}

/// Geodesic angle between two rotations, radians in [0, π].
pub fn rotation_angle_between(a: DQuat, b: DQuat) -> f64 {
    // atan2 of the relative rotation stays accurate near 0, where acos(dot) loses half the digits.
    let relative = a.conjugate() * b;
    let sine = DVec3::new(relative.x, relative.y, relative.z).length();
    2.0 * sine.atan2(relative.w.abs())
}

/// `q` or `−q`, whichever lies in the hemisphere of `reference` (same rotation).
#[inline]
pub fn hemisphere_aligned(q: DQuat, reference: DQuat) -> DQuat {
    if q.dot(reference) < 0.0 { -q } else { q }
}

/// Flips quaternions in place so consecutive ones are in the same hemisphere.
pub fn make_hemisphere_continuous(track: &mut [DQuat]) {
    for i in 1..track.len() {
        track[i] = hemisphere_aligned(track[i], track[i - 1]);
    }
}

/// The rotation part of an affine map with positive, possibly non-uniform scale: its columns
/// orthonormalised by Gram–Schmidt, which commutes with rotations (so the result is exactly
/// equivariant even when f32 data leaves scales a few ulps off 1).
pub fn rotation_of(affine: &DAffine3) -> DQuat {
    let m = affine.matrix3;
    let x = m.x_axis.normalize_or_zero();
    let y = (m.y_axis - x * m.y_axis.dot(x)).normalize_or_zero();
    let z = x.cross(y);
    DQuat::from_mat3(&DMat3::from_cols(x, y, z)).normalize()
}

/// The rigid part (rotation + translation, scale dropped) of an affine map.
pub fn rigid(affine: &DAffine3) -> DAffine3 {
    DAffine3::from_rotation_translation(rotation_of(affine), affine.translation)
}

/// The nearest rotation to a 3×3 matrix (polar decomposition), or `None` when the matrix is
/// too close to rank-deficient for the rotation to be meaningful (σ_min < 1e-6 σ_max).
pub fn polar_rotation(m: DMat3) -> Option<DQuat> {
    // Newton iteration Q ← (Q + Q⁻ᵀ)/2 converges quadratically to the orthogonal polar factor.
    let (sigma_min, sigma_max) = singular_value_bounds(m);
    let usable = sigma_max > 0.0 && sigma_min >= 1e-6 * sigma_max && m.determinant() > 0.0;
    if !usable {
        return None;
    }
    let mut q = m * (1.0 / sigma_max);
    for _ in 0..50 {
        let next = (q + q.inverse().transpose()) * 0.5;
        let change = (next - q).to_cols_array().iter().map(|x| x.abs()).fold(0.0, f64::max);
        q = next;
        if change < 1e-15 {
            break;
        }
    }
    Some(DQuat::from_mat3(&q).normalize())
}

/// Smallest and largest singular values of a 3×3 matrix, from the eigenvalues of MᵀM.
pub fn singular_value_bounds(m: DMat3) -> (f64, f64) {
    let eigen = symmetric_eigenvalues(m.transpose() * m);
    let min = eigen.iter().copied().fold(f64::INFINITY, f64::min).max(0.0).sqrt();
    let max = eigen.iter().copied().fold(0.0, f64::max).sqrt();
    (min, max)
}

/// Eigenvalues of a symmetric 3×3 matrix (closed form, Smith 1961).
fn symmetric_eigenvalues(a: DMat3) -> [f64; 3] {
    let (a00, a11, a22) = (a.x_axis.x, a.y_axis.y, a.z_axis.z);
    let (a01, a02, a12) = (a.y_axis.x, a.z_axis.x, a.z_axis.y);
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    if p1 == 0.0 {
        return [a00, a11, a22];
    }
    let q = (a00 + a11 + a22) / 3.0;
    let p2 = (a00 - q).powi(2) + (a11 - q).powi(2) + (a22 - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let b = (a - DMat3::from_diagonal(DVec3::splat(q))) * (1.0 / p);
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * core::f64::consts::PI / 3.0).cos();
    [e1, 3.0 * q - e1 - e3, e3]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn axis_rotation(axis: usize, angle: f64) -> DQuat {
        match axis {
            0 => DQuat::from_rotation_x(angle),
            1 => DQuat::from_rotation_y(angle),
            _ => DQuat::from_rotation_z(angle),
        }
    }

    #[test]
    fn euler_orders_match_the_explicit_product() {
        let angles = DVec3::new(0.3, -0.7, 1.1);
        for order in EulerOrder::ALL {
            let [a, b, c] = order.axes();
            // Extrinsic: first-applied rotation is rightmost.
            let explicit = axis_rotation(c, angles[c])
                * axis_rotation(b, angles[b])
                * axis_rotation(a, angles[a]);
            let ours = order.to_quat(angles);
            assert!(rotation_angle_between(ours, explicit) < 1e-12, "{order:?}");
        }
    }

    #[test]
    fn euler_round_trips_in_all_orders_away_from_gimbal_lock() {
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for order in EulerOrder::ALL {
            for _ in 0..500 {
                let [_, middle, _] = order.axes();
                let mut angles = DVec3::new(
                    next() * 2.0 * PI - PI,
                    next() * 2.0 * PI - PI,
                    next() * 2.0 * PI - PI,
                );
                // The middle angle stays 0.05 rad away from ±π/2.
                angles[middle] = (next() * 2.0 - 1.0) * (PI / 2.0 - 0.05);
                let back = order.from_quat(order.to_quat(angles));
                assert!((back - angles).abs().max_element() < 1e-9, "{order:?}: {angles} → {back}");
            }
        }
    }

    #[test]
    fn log_exp_round_trip_and_angle() {
        for v in [
            DVec3::new(0.1, -0.2, 0.3),
            DVec3::new(3.0, 0.0, 0.0),
            DVec3::ZERO,
            DVec3::splat(1e-14),
        ] {
            let q = quat_exp(v);
            assert!((quat_log(q) - v).length() < 1e-12, "{v}");
        }
        let q = DQuat::from_rotation_y(2.5);
        assert!((quat_log(q).length() - 2.5).abs() < 1e-12);
        assert!((quat_log(-q) - quat_log(q)).length() < 1e-12);
    }

    #[test]
    fn hemisphere_continuity_flips_only_sign() {
        let mut track =
            [DQuat::IDENTITY, -DQuat::from_rotation_x(0.1), DQuat::from_rotation_x(0.2)];
        make_hemisphere_continuous(&mut track);
        assert!(track.windows(2).all(|w| w[0].dot(w[1]) > 0.0));
        assert!(rotation_angle_between(track[1], DQuat::from_rotation_x(0.1)) < 1e-12);
    }

    #[test]
    fn polar_rotation_recovers_a_rotation_and_rejects_collapse() {
        let r = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 1.2);
        // R·S with S symmetric positive definite has polar factor R.
        let stretch = DMat3::from_diagonal(DVec3::new(2.0, 3.0, 4.0));
        let polar = polar_rotation(DMat3::from_quat(r) * stretch).expect("polar");
        assert!(rotation_angle_between(polar, r) < 1e-9);
        assert!(polar_rotation(DMat3::ZERO).is_none());
        assert!(polar_rotation(DMat3::from_diagonal(DVec3::new(1.0, 1.0, 1e-9))).is_none());
    }
}
