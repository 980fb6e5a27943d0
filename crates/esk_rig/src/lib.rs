//! Character rig maths (f64): transforms and rotation maps, skeletons, forward kinematics,
//! inverse kinematics and CPU skinning. Every stage is a function over caller-owned buffers.

#![warn(missing_docs)]
// The evaluation maths builds without std (the runtime's `no_std` player): maths functions then
// come from libm through `num_traits::Float`. With std they are std's, bit for bit.
#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

mod curve;
mod fk;
mod ik;
pub mod lanes;
mod math;
mod skeleton;
mod skin;

pub use curve::{CurveGoal, CurveReport, MAX_CURVE_POINTS, curve_point, solve_curve};
pub use fk::{local_to_model, local_to_model_range};
pub use ik::{FabrikOptions, IkGoal, IkReport, solve_chain, solve_two_bone};
pub use math::{
    EulerOrder, Transform, hemisphere_aligned, make_hemisphere_continuous, polar_rotation,
    quat_exp, quat_log, rigid, rotation_angle_between, rotation_of, singular_value_bounds,
};
pub use skeleton::{JointId, Skeleton, SkeletonBuilder, SkeletonError};
pub use skin::{Influences, skin_vertices, skinning_matrices};
