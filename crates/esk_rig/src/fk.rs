//! Forward kinematics over caller-owned buffers.

use glam::DAffine3;

use crate::math::Transform;
use crate::skeleton::Skeleton;

/// Composes local transforms into `model_from_joint` (model space = the skeleton roots' parent
/// space). Buffers are indexed by joint and must have the skeleton's length.
///
/// # Panics
/// If a buffer's length differs from the joint count.
pub fn local_to_model(skeleton: &Skeleton, locals: &[Transform], model_from_joint: &mut [DAffine3]) {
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

/// Like [`local_to_model`] but only for joints `first..` (earlier ones must already be
/// composed): used to refresh a subtree suffix after IK changed some locals.
pub fn local_to_model_from(
    skeleton: &Skeleton,
    locals: &[Transform],
    first: usize,
    model_from_joint: &mut [DAffine3],
) {
    for i in first..skeleton.len() {
        let parent_from_joint = locals[i].to_affine();
        model_from_joint[i] = match skeleton.parents()[i] {
            Some(p) => model_from_joint[p.index()] * parent_from_joint,
            None => parent_from_joint,
        };
    }
}
