//! A 0.6 m cartoon mouse on two legs, for the paper's dancing example.

use esk_rig::Skeleton;

use crate::{Bones, ik_pair, joint, joints, planted_pair};
use esk_core::Manipulator;

pub(crate) fn skeleton() -> Skeleton {
    let mut b = Bones::new("pelvis", [0.0, 0.25, 0.0]);
    b.chain(
        &["spine1", "spine2", "neck", "head", "jaw"],
        "pelvis",
        &[
            [0.0, 0.08, 0.0],
            [0.0, 0.08, 0.0],
            [0.0, 0.07, 0.0],
            [0.0, 0.05, 0.01],
            [0.0, -0.02, 0.05],
        ],
    );
    b.limbs(&["ear"], "head", &[[0.05, 0.08, -0.01]]);
    b.limbs(
        &["upperarm", "forearm", "hand"],
        "spine2",
        &[[0.06, 0.04, 0.0], [0.09, 0.0, -0.015], [0.08, 0.0, 0.015]],
    );
    b.limbs(
        &["thigh", "shin", "foot", "toe"],
        "pelvis",
        &[[0.045, -0.02, 0.0], [0.0, -0.11, 0.015], [0.0, -0.1, -0.015], [0.0, -0.02, 0.05]],
    );
    b.chain(
        &["tail1", "tail2", "tail3", "tail4", "tail5", "tail6"],
        "pelvis",
        &[
            [0.0, -0.01, -0.05],
            [0.0, 0.0, -0.07],
            [0.0, 0.01, -0.07],
            [0.0, 0.01, -0.07],
            [0.0, 0.01, -0.06],
            [0.0, 0.01, -0.06],
        ],
    );
    b.build()
}

pub(crate) fn manipulators(s: &Skeleton) -> Vec<Manipulator> {
    let mut m = joints(s, &["pelvis", "spine1", "spine2", "head", "l_ear", "r_ear"]);
    m.extend(ik_pair(s, "arm", "upperarm", "hand"));
    m.extend(planted_pair(s, "leg", "thigh", "foot"));
    m.push(Manipulator::ik(s, "tail_ik", joint(s, "tail1"), joint(s, "tail6")));
    m
}
