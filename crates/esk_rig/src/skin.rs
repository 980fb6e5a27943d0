//! CPU linear-blend skinning over caller-owned buffers.

use glam::{Affine3A, DAffine3, Vec3};

/// Up to four joint influences per vertex; weights sum to 1 (importers renormalise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Influences {
    /// Indices into the skin's joint list.
    pub joints: [u16; 4],
    /// Weights of those joints.
    pub weights: [f32; 4],
}

/// `skin_from_bind[j] = model_from_joint[skin_joints[j]] · inverse_bind[j]`, narrowed to f32
/// for the vertex loop. `skin_joints` maps skin slots to skeleton joint indices.
pub fn skinning_matrices(
    model_from_joint: &[DAffine3],
    skin_joints: &[usize],
    inverse_bind: &[DAffine3],
    skin_from_bind: &mut [Affine3A],
) {
    for ((out, &joint), bind) in skin_from_bind.iter_mut().zip(skin_joints).zip(inverse_bind) {
        let m = model_from_joint[joint] * *bind;
        *out = Affine3A::from_cols_array(&m.to_cols_array().map(|x| x as f32));
    }
}

/// Deforms bind-pose positions and normals (model space) into `positions` and `normals`.
///
/// # Panics
/// If the output buffers are shorter than the inputs.
pub fn skin_vertices(
    skin_from_bind: &[Affine3A],
    influences: &[Influences],
    bind_positions: &[Vec3],
    bind_normals: &[Vec3],
    positions: &mut [Vec3],
    normals: &mut [Vec3],
) {
    for (i, influence) in influences.iter().enumerate() {
        let mut blended = Affine3A::ZERO;
        for (&joint, &weight) in influence.joints.iter().zip(&influence.weights) {
            if weight != 0.0 {
                let m = &skin_from_bind[joint as usize];
                blended.matrix3 += m.matrix3 * weight;
                blended.translation += m.translation * weight;
            }
        }
        positions[i] = blended.transform_point3(bind_positions[i]);
        if let Some(n) = bind_normals.get(i) {
            // Rigid-ish blends: the linear part is close to a rotation, so no inverse-transpose.
            normals[i] = blended.transform_vector3(*n).normalize_or_zero();
        }
    }
}
