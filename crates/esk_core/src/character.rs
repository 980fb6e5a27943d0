//! A character: its skeleton and the rest pose in model space, computed once.

use esk_rig::{Skeleton, local_to_model};
use glam::DAffine3;

/// A rigged character as the engine sees it.
#[derive(Debug, Clone)]
pub struct Character {
    /// Display name.
    pub name: String,
    /// The joint hierarchy with rest transforms.
    pub skeleton: Skeleton,
    /// `model_from_joint` of the rest pose.
    pub rest_model: Vec<DAffine3>,
}

impl Character {
    /// Wraps a skeleton, composing its rest pose.
    pub fn new(name: &str, skeleton: Skeleton) -> Self {
        let mut rest_model = vec![DAffine3::IDENTITY; skeleton.len()];
        local_to_model(&skeleton, skeleton.rest(), &mut rest_model);
        Self { name: name.to_owned(), skeleton, rest_model }
    }

    /// The character's height-like size: the diagonal of the rest joints' bounding box.
    pub fn rest_extent(&self) -> f64 {
        let (lo, hi) = self.rest_model.iter().fold(
            (glam::DVec3::splat(f64::INFINITY), glam::DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), m| (lo.min(m.translation), hi.max(m.translation)),
        );
        (hi - lo).length()
    }
}
