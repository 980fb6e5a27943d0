//! The rig maths over [`LANES`] independent problems at once (struct of arrays: one `f64` per
//! lane in each field), for evaluating several characters or frames in one pass. Every
//! operation is the scalar glam formula written lane-wise in the same order, so a lane rounds
//! as the scalar path does (NaN payloads aside); the compiler maps the lane-wise loops onto
//! SIMD registers (two lanes per SSE2 register, four per AVX register).

use core::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

use glam::{DAffine3, DMat3, DQuat, DVec3};
#[cfg(not(feature = "std"))]
use num_traits::Float;

use crate::Transform;

mod ik;
pub use ik::{LIkGoal, solve_chain_lanes, solve_two_bone_lanes};

/// Problems evaluated together.
pub const LANES: usize = 4;

/// The longest chain [`solve_chain_lanes`] takes, in bones.
pub const MAX_CHAIN_BONES: usize = crate::ik::MAX_CACHED_BONES;

/// One `f64` per lane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(32))]
pub struct Lanes(pub [f64; LANES]);

/// One `bool` per lane.
pub type Mask = [bool; LANES];

const _: () = assert!(LANES == 4, "lanewise! spells out four lanes");

macro_rules! lanewise {
    ($a:expr, $b:expr, $op:tt) => {
        Lanes([$a.0[0] $op $b.0[0], $a.0[1] $op $b.0[1], $a.0[2] $op $b.0[2], $a.0[3] $op $b.0[3]])
    };
}

impl Lanes {
    /// Zero in every lane.
    pub const ZERO: Self = Self([0.0; LANES]);
    /// One in every lane.
    pub const ONE: Self = Self([1.0; LANES]);

    /// `v` in every lane.
    #[inline(always)]
    pub const fn splat(v: f64) -> Self {
        Self([v; LANES])
    }

    /// `f` applied lane by lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(self.0.map(f))
    }

    /// `f` applied to the lanes of `self` and `other` pairwise.
    #[inline(always)]
    pub fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(core::array::from_fn(|i| f(self.0[i], other.0[i])))
    }

    /// Square root per lane.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }

    /// Absolute value per lane.
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f64::abs)
    }

    /// The smaller per lane (`f64::min`).
    #[inline(always)]
    pub fn min(self, other: Self) -> Self {
        self.zip(other, f64::min)
    }

    /// The larger per lane (`f64::max`).
    #[inline(always)]
    pub fn max(self, other: Self) -> Self {
        self.zip(other, f64::max)
    }

    /// `a` where `mask`, else `b`.
    #[inline(always)]
    pub fn select(mask: Mask, a: Self, b: Self) -> Self {
        Self(core::array::from_fn(|i| if mask[i] { a.0[i] } else { b.0[i] }))
    }

    /// `self < other` per lane.
    #[inline(always)]
    pub fn lt(self, other: Self) -> Mask {
        core::array::from_fn(|i| self.0[i] < other.0[i])
    }

    /// `self >= other` per lane.
    #[inline(always)]
    pub fn ge(self, other: Self) -> Mask {
        core::array::from_fn(|i| self.0[i] >= other.0[i])
    }

    /// `self > other` per lane.
    #[inline(always)]
    pub fn gt(self, other: Self) -> Mask {
        core::array::from_fn(|i| self.0[i] > other.0[i])
    }
}

impl Add for Lanes {
    type Output = Self;
    #[inline(always)]
    fn add(self, rhs: Self) -> Self {
        lanewise!(self, rhs, +)
    }
}

impl AddAssign for Lanes {
    #[inline(always)]
    fn add_assign(&mut self, rhs: Self) {
        *self = *self + rhs;
    }
}

impl Sub for Lanes {
    type Output = Self;
    #[inline(always)]
    fn sub(self, rhs: Self) -> Self {
        lanewise!(self, rhs, -)
    }
}

impl Mul for Lanes {
    type Output = Self;
    #[inline(always)]
    fn mul(self, rhs: Self) -> Self {
        lanewise!(self, rhs, *)
    }
}

impl Div for Lanes {
    type Output = Self;
    #[inline(always)]
    fn div(self, rhs: Self) -> Self {
        lanewise!(self, rhs, /)
    }
}

impl Neg for Lanes {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|v| -v)
    }
}

/// A 3-vector per lane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LVec3 {
    /// X per lane.
    pub x: Lanes,
    /// Y per lane.
    pub y: Lanes,
    /// Z per lane.
    pub z: Lanes,
}

impl LVec3 {
    /// The zero vector in every lane.
    pub const ZERO: Self = Self { x: Lanes::ZERO, y: Lanes::ZERO, z: Lanes::ZERO };

    /// A vector per lane from its components.
    #[inline(always)]
    pub fn new(x: Lanes, y: Lanes, z: Lanes) -> Self {
        Self { x, y, z }
    }

    /// `v` in every lane.
    #[inline(always)]
    pub fn splat(v: DVec3) -> Self {
        Self::new(Lanes::splat(v.x), Lanes::splat(v.y), Lanes::splat(v.z))
    }

    /// Lane `i` holds `v[i]`.
    #[inline(always)]
    pub fn from_lanes(v: [DVec3; LANES]) -> Self {
        Self::new(Lanes(v.map(|v| v.x)), Lanes(v.map(|v| v.y)), Lanes(v.map(|v| v.z)))
    }

    /// Lane `i` as a glam vector.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> DVec3 {
        DVec3::new(self.x.0[i], self.y.0[i], self.z.0[i])
    }

    /// Sets lane `i` to `v`.
    #[inline(always)]
    pub fn set_lane(&mut self, i: usize, v: DVec3) {
        (self.x.0[i], self.y.0[i], self.z.0[i]) = (v.x, v.y, v.z);
    }

    /// Dot product per lane.
    #[inline(always)]
    pub fn dot(self, rhs: Self) -> Lanes {
        self.x * rhs.x + self.y * rhs.y + self.z * rhs.z
    }

    /// Cross product per lane.
    #[inline(always)]
    pub fn cross(self, rhs: Self) -> Self {
        Self::new(
            self.y * rhs.z - rhs.y * self.z,
            self.z * rhs.x - rhs.z * self.x,
            self.x * rhs.y - rhs.x * self.y,
        )
    }

    /// Squared length per lane.
    #[inline(always)]
    pub fn length_squared(self) -> Lanes {
        self.dot(self)
    }

    /// Length per lane.
    #[inline(always)]
    pub fn length(self) -> Lanes {
        self.dot(self).sqrt()
    }

    /// Distance per lane.
    #[inline(always)]
    pub fn distance(self, rhs: Self) -> Lanes {
        (self - rhs).length()
    }

    /// glam's `normalize`: times the reciprocal length.
    #[inline(always)]
    pub fn normalize(self) -> Self {
        self * (Lanes::ONE / self.length())
    }

    /// Times the scalar of each lane.
    #[inline(always)]
    pub fn scale(self, s: Lanes) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }

    /// `a` where `mask`, else `b`, per lane.
    #[inline(always)]
    pub fn select(mask: Mask, a: Self, b: Self) -> Self {
        Self::new(
            Lanes::select(mask, a.x, b.x),
            Lanes::select(mask, a.y, b.y),
            Lanes::select(mask, a.z, b.z),
        )
    }
}

impl Add for LVec3 {
    type Output = Self;
    #[inline(always)]
    fn add(self, rhs: Self) -> Self {
        Self::new(self.x + rhs.x, self.y + rhs.y, self.z + rhs.z)
    }
}

impl AddAssign for LVec3 {
    #[inline(always)]
    fn add_assign(&mut self, rhs: Self) {
        *self = *self + rhs;
    }
}

impl Sub for LVec3 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, rhs: Self) -> Self {
        Self::new(self.x - rhs.x, self.y - rhs.y, self.z - rhs.z)
    }
}

impl Mul<Lanes> for LVec3 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, rhs: Lanes) -> Self {
        self.scale(rhs)
    }
}

impl Mul<LVec3> for Lanes {
    type Output = LVec3;
    #[inline(always)]
    fn mul(self, rhs: LVec3) -> LVec3 {
        LVec3::new(self * rhs.x, self * rhs.y, self * rhs.z)
    }
}

/// A quaternion per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LQuat {
    /// X per lane.
    pub x: Lanes,
    /// Y per lane.
    pub y: Lanes,
    /// Z per lane.
    pub z: Lanes,
    /// W (the real part) per lane.
    pub w: Lanes,
}

impl LQuat {
    /// The identity rotation in every lane.
    pub const IDENTITY: Self =
        Self { x: Lanes::ZERO, y: Lanes::ZERO, z: Lanes::ZERO, w: Lanes::ONE };

    /// `q` in every lane.
    #[inline(always)]
    pub fn splat(q: DQuat) -> Self {
        Self {
            x: Lanes::splat(q.x),
            y: Lanes::splat(q.y),
            z: Lanes::splat(q.z),
            w: Lanes::splat(q.w),
        }
    }

    /// Lane `i` holds `q[i]`.
    #[inline(always)]
    pub fn from_lanes(q: [DQuat; LANES]) -> Self {
        Self {
            x: Lanes(q.map(|q| q.x)),
            y: Lanes(q.map(|q| q.y)),
            z: Lanes(q.map(|q| q.z)),
            w: Lanes(q.map(|q| q.w)),
        }
    }

    /// Lane `i` as a glam quaternion.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> DQuat {
        DQuat::from_xyzw(self.x.0[i], self.y.0[i], self.z.0[i], self.w.0[i])
    }

    /// Sets lane `i` to `q`.
    #[inline(always)]
    pub fn set_lane(&mut self, i: usize, q: DQuat) {
        (self.x.0[i], self.y.0[i], self.z.0[i], self.w.0[i]) = (q.x, q.y, q.z, q.w);
    }

    /// The conjugate per lane (the inverse of a unit quaternion).
    #[inline(always)]
    pub fn conjugate(self) -> Self {
        Self { x: -self.x, y: -self.y, z: -self.z, w: self.w }
    }

    /// 4-D dot product per lane.
    #[inline(always)]
    pub fn dot(self, rhs: Self) -> Lanes {
        self.x * rhs.x + self.y * rhs.y + self.z * rhs.z + self.w * rhs.w
    }

    /// glam's `normalize`: times the reciprocal length.
    #[inline(always)]
    pub fn normalize(self) -> Self {
        let r = Lanes::ONE / self.dot(self).sqrt();
        Self { x: self.x * r, y: self.y * r, z: self.z * r, w: self.w * r }
    }

    /// Hamilton product `self · rhs` per lane (glam's order of operations).
    #[inline(always)]
    pub fn mul_quat(self, rhs: Self) -> Self {
        let (x0, y0, z0, w0) = (self.x, self.y, self.z, self.w);
        let (x1, y1, z1, w1) = (rhs.x, rhs.y, rhs.z, rhs.w);
        Self {
            x: w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            y: w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            z: w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
            w: w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
        }
    }

    /// `rhs` rotated by `self` per lane (glam's formula).
    #[inline(always)]
    pub fn mul_vec3(self, rhs: LVec3) -> LVec3 {
        let w = self.w;
        let b = LVec3::new(self.x, self.y, self.z);
        let b2 = b.dot(b);
        rhs * (w * w - b2)
            + b * (rhs.dot(b) * Lanes::splat(2.0))
            + b.cross(rhs) * (w * Lanes::splat(2.0))
    }

    /// `a` where `mask`, else `b`, per lane.
    #[inline(always)]
    pub fn select(mask: Mask, a: Self, b: Self) -> Self {
        Self {
            x: Lanes::select(mask, a.x, b.x),
            y: Lanes::select(mask, a.y, b.y),
            z: Lanes::select(mask, a.z, b.z),
            w: Lanes::select(mask, a.w, b.w),
        }
    }
}

impl Mul for LQuat {
    type Output = Self;
    #[inline(always)]
    fn mul(self, rhs: Self) -> Self {
        self.mul_quat(rhs)
    }
}

impl Mul<LVec3> for LQuat {
    type Output = LVec3;
    #[inline(always)]
    fn mul(self, rhs: LVec3) -> LVec3 {
        self.mul_vec3(rhs)
    }
}

/// A 3×3 matrix per lane, by columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LMat3 {
    /// First column per lane.
    pub x_axis: LVec3,
    /// Second column per lane.
    pub y_axis: LVec3,
    /// Third column per lane.
    pub z_axis: LVec3,
}

impl LMat3 {
    /// glam's `DMat3::from_quat`.
    #[inline(always)]
    pub fn from_quat(q: LQuat) -> Self {
        let (x2, y2, z2) = (q.x + q.x, q.y + q.y, q.z + q.z);
        let (xx, xy, xz) = (q.x * x2, q.x * y2, q.x * z2);
        let (yy, yz, zz) = (q.y * y2, q.y * z2, q.z * z2);
        let (wx, wy, wz) = (q.w * x2, q.w * y2, q.w * z2);
        let one = Lanes::ONE;
        Self {
            x_axis: LVec3::new(one - (yy + zz), xy + wz, xz - wy),
            y_axis: LVec3::new(xy - wz, one - (xx + zz), yz + wx),
            z_axis: LVec3::new(xz + wy, yz - wx, one - (xx + yy)),
        }
    }

    /// `self · v`, glam's summation order.
    #[inline(always)]
    pub fn mul_vec3(&self, v: LVec3) -> LVec3 {
        self.x_axis * v.x + self.y_axis * v.y + self.z_axis * v.z
    }

    /// `selfᵀ · v`.
    #[inline(always)]
    pub fn transpose_mul_vec3(&self, v: LVec3) -> LVec3 {
        LVec3::new(self.x_axis.dot(v), self.y_axis.dot(v), self.z_axis.dot(v))
    }

    /// Matrix product `self · rhs` per lane.
    #[inline(always)]
    pub fn mul_mat3(&self, rhs: &Self) -> Self {
        Self {
            x_axis: self.mul_vec3(rhs.x_axis),
            y_axis: self.mul_vec3(rhs.y_axis),
            z_axis: self.mul_vec3(rhs.z_axis),
        }
    }
}

/// An affine map per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LAffine {
    /// The linear part per lane.
    pub matrix3: LMat3,
    /// The translation per lane.
    pub translation: LVec3,
}

impl LAffine {
    /// The identity map in every lane.
    pub const IDENTITY: Self = Self {
        matrix3: LMat3 {
            x_axis: LVec3 { x: Lanes::ONE, y: Lanes::ZERO, z: Lanes::ZERO },
            y_axis: LVec3 { x: Lanes::ZERO, y: Lanes::ONE, z: Lanes::ZERO },
            z_axis: LVec3 { x: Lanes::ZERO, y: Lanes::ZERO, z: Lanes::ONE },
        },
        translation: LVec3::ZERO,
    };

    /// The rigid map of `rotation` then `translation`, per lane.
    #[inline(always)]
    pub fn from_rotation_translation(rotation: LQuat, translation: LVec3) -> Self {
        Self { matrix3: LMat3::from_quat(rotation), translation }
    }

    /// `p` mapped per lane.
    #[inline(always)]
    pub fn transform_point3(&self, p: LVec3) -> LVec3 {
        self.matrix3.x_axis * p.x
            + self.matrix3.y_axis * p.y
            + self.matrix3.z_axis * p.z
            + self.translation
    }

    /// The composition `self ∘ rhs` per lane (`rhs` first).
    #[inline(always)]
    pub fn mul_affine(&self, rhs: &Self) -> Self {
        Self {
            matrix3: self.matrix3.mul_mat3(&rhs.matrix3),
            translation: self.matrix3.mul_vec3(rhs.translation) + self.translation,
        }
    }

    /// Lane `i` as a glam affine map.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> DAffine3 {
        DAffine3 {
            matrix3: DMat3::from_cols(
                self.matrix3.x_axis.lane(i),
                self.matrix3.y_axis.lane(i),
                self.matrix3.z_axis.lane(i),
            ),
            translation: self.translation.lane(i),
        }
    }

    /// Sets lane `i` to `a`.
    #[inline(always)]
    pub fn set_lane(&mut self, i: usize, a: &DAffine3) {
        self.matrix3.x_axis.set_lane(i, a.matrix3.x_axis);
        self.matrix3.y_axis.set_lane(i, a.matrix3.y_axis);
        self.matrix3.z_axis.set_lane(i, a.matrix3.z_axis);
        self.translation.set_lane(i, a.translation);
    }
}

/// A joint's local TRS per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LTransform {
    /// Translation per lane.
    pub translation: LVec3,
    /// Rotation per lane.
    pub rotation: LQuat,
    /// Scale per lane.
    pub scale: LVec3,
}

impl LTransform {
    /// `t` in every lane.
    #[inline(always)]
    pub fn splat(t: &Transform) -> Self {
        Self {
            translation: LVec3::splat(t.translation),
            rotation: LQuat::splat(t.rotation),
            scale: LVec3::splat(t.scale),
        }
    }

    /// Lane `i` as a scalar transform.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Transform {
        Transform {
            translation: self.translation.lane(i),
            rotation: self.rotation.lane(i),
            scale: self.scale.lane(i),
        }
    }

    /// Sets lane `i` to `t`.
    #[inline(always)]
    pub fn set_lane(&mut self, i: usize, t: &Transform) {
        self.translation.set_lane(i, t.translation);
        self.rotation.set_lane(i, t.rotation);
        self.scale.set_lane(i, t.scale);
    }

    /// [`Transform::to_affine`].
    #[inline(always)]
    pub fn to_affine(&self) -> LAffine {
        let r = LMat3::from_quat(self.rotation);
        LAffine {
            matrix3: LMat3 {
                x_axis: r.x_axis * self.scale.x,
                y_axis: r.y_axis * self.scale.y,
                z_axis: r.z_axis * self.scale.z,
            },
            translation: self.translation,
        }
    }
}

/// [`crate::local_to_model_range`] over lanes.
#[inline(always)]
pub fn local_to_model_range_lanes(
    parents: &[Option<crate::JointId>],
    locals: &[LTransform],
    range: core::ops::Range<usize>,
    model_from_joint: &mut [LAffine],
) {
    for i in range {
        let parent_from_joint = locals[i].to_affine();
        model_from_joint[i] = match parents[i] {
            Some(p) => model_from_joint[p.index()].mul_affine(&parent_from_joint),
            None => parent_from_joint,
        };
    }
}
