//! A 0.45 m fish for the paper's swimming example.

use esk_rig::Skeleton;

use crate::{Bones, joint, joints};
use esk_core::Manipulator;

pub(crate) fn skeleton() -> Skeleton {
    let mut b = Bones::new("body", [0.0, 0.0, 0.0]);
    b.chain(&["head", "jaw"], "body", &[[0.0, 0.0, 0.1], [0.0, -0.012, 0.05]]);
    b.chain(
        &["spine1", "spine2", "spine3", "spine4", "tail_fin"],
        "body",
        &[
            [0.0, 0.0, -0.05],
            [0.0, 0.0, -0.06],
            [0.0, 0.0, -0.06],
            [0.0, 0.0, -0.05],
            [0.0, 0.0, -0.06],
        ],
    );
    b.add("dorsal_fin", "body", [0.0, 0.05, -0.02]);
    b.limbs(&["pectoral_fin"], "body", &[[0.03, -0.015, 0.05]]);
    b.build()
}

pub(crate) fn manipulators(s: &Skeleton) -> Vec<Manipulator> {
    let mut m =
        joints(s, &["body", "head", "jaw", "dorsal_fin", "l_pectoral_fin", "r_pectoral_fin"]);
    m.push(Manipulator::ik(s, "tail_ik", joint(s, "spine1"), joint(s, "tail_fin")));
    m
}
