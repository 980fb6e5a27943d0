//! A 1.8 m humanoid for the paper's running man.

use esk_rig::Skeleton;

use crate::{Bones, ik_pair, joints, planted_pair};
use esk_core::Manipulator;

pub(crate) fn skeleton() -> Skeleton {
    let mut b = Bones::new("hips", [0.0, 1.0, 0.0]);
    b.chain(
        &["spine", "chest", "neck", "head"],
        "hips",
        &[[0.0, 0.12, 0.0], [0.0, 0.15, 0.0], [0.0, 0.2, 0.0], [0.0, 0.1, 0.0]],
    );
    b.limbs(
        &["clavicle", "upperarm", "forearm", "hand"],
        "chest",
        &[[0.06, 0.15, 0.0], [0.12, 0.0, 0.0], [0.28, 0.0, -0.02], [0.26, 0.0, 0.02]],
    );
    // Knees slightly forward, so the legs' rest bend gives the IK pole.
    b.limbs(
        &["thigh", "shin", "foot", "toe"],
        "hips",
        &[[0.09, -0.05, 0.0], [0.0, -0.44, 0.02], [0.0, -0.43, -0.02], [0.0, -0.06, 0.13]],
    );
    b.build()
}

pub(crate) fn manipulators(s: &Skeleton) -> Vec<Manipulator> {
    let mut m = joints(s, &["hips", "spine", "chest", "head"]);
    m.extend(ik_pair(s, "arm", "upperarm", "hand"));
    m.extend(planted_pair(s, "leg", "thigh", "foot"));
    m
}
