//! A setup proposed from a skeleton alone: which joints mirror which ([`symmetry`]: by the side
//! words in their names, else by the geometry of the pose), and from that the limbs, spine,
//! tails and fins a person would make manipulators and sets of. Recomputed when needed, never
//! saved in a project.

pub mod mirror;
pub mod proposal;
pub mod symmetry;

pub use mirror::{
    MirrorError, MirrorMap, mirror_outputs_onto, mirror_pose, mirror_set, mirrored_name,
    mirrored_outputs, reflect_rotation,
};
pub use proposal::{
    MirrorReport, ProposedManipulator, ProposedMembers, ProposedSet, Suggestion, set_name, suggest,
};
pub use symmetry::{
    Mirror, Plane, Rig, Side, mirror_plane, pairs_by_name, plane_of_pairs, side_of, swap_side,
};
