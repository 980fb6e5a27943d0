//! Forward kinematics over caller-owned buffers.

use glam::DAffine3;

use crate::math::Transform;
use crate::skeleton::Skeleton;

/// Composes local transforms into `model_from_joint` (model space = the skeleton roots' parent
/// space). Buffers are indexed by joint and must have the skeleton's length.
///
/// # Panics
/// If a buffer's length differs from the joint count.
pub fn local_to_model(
    skeleton: &Skeleton,
    locals: &[Transform],
    model_from_joint: &mut [DAffine3],
) {
    assert_eq!(locals.len(), skeleton.len(), "locals buffer length");
    assert_eq!(model_from_joint.len(), skeleton.len(), "model buffer length");
    for (i, (local, parent)) in locals.iter().zip(skeleton.parents()).enumerate() {
        let parent_from_joint = local.to_affine();
        model_from_joint[i] = match parent {
            Some(p) => model_from_joint[p.index()] * parent_from_joint,
            None => parent_from_joint,
        };
    }
}

/// Recomposes only the joints in `range` (the ones before it must be current): after IK
/// changed a chain, pass [`Skeleton::subtree`] of the chain's first joint.
pub fn local_to_model_range(
    skeleton: &Skeleton,
    locals: &[Transform],
    range: core::ops::Range<usize>,
    model_from_joint: &mut [DAffine3],
) {
    for i in range {
        let parent_from_joint = locals[i].to_affine();
        model_from_joint[i] = match skeleton.parents()[i] {
            Some(p) => model_from_joint[p.index()] * parent_from_joint,
            None => parent_from_joint,
        };
    }
}
