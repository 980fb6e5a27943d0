//! Reading a setup proposal by joint name, for the tests of esk_core and esk_io that check
//! proposals against lists written by hand.

use esk_core::ManipulatorKind;
use esk_core::suggest::Suggestion;
use esk_rig::{JointId, Skeleton};

/// The proposal's IK handles as (start, end) and its joint manipulators, by joint name, sorted.
pub fn proposed(
    skeleton: &Skeleton,
    suggestion: &Suggestion,
) -> (Vec<(String, String)>, Vec<String>) {
    let name = |j: JointId| skeleton.name(j).to_owned();
    let mut iks = Vec::new();
    let mut joints = Vec::new();
    for p in &suggestion.manipulators {
        match p.manipulator.kind {
            ManipulatorKind::Ik(ik) => iks.push((name(ik.start), name(ik.end))),
            ManipulatorKind::Joint { joint, .. } => joints.push(name(joint)),
            ManipulatorKind::Locator { .. } | ManipulatorKind::Curve(_) => {}
        }
    }
    iks.sort();
    joints.sort();
    (iks, joints)
}

/// Names written by hand, owned and sorted to compare with [`proposed`].
pub fn sorted(list: &[&str]) -> Vec<String> {
    let mut out: Vec<String> = list.iter().map(|s| s.to_string()).collect();
    out.sort();
    out
}
