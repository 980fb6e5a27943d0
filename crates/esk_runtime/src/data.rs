//! The extension's JSON as serde types: what `docs/runtime/ESK_spatial_keyframes.md` specifies,
//! field for field. Indices are into the lists of this object (joints, manipulators, sets,
//! banks); `null` means none.

use alloc::string::String;
use alloc::vec::Vec;

use esk_rbf::RbfData;
use esk_rig::{EulerOrder, Transform};
use glam::{DAffine3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// The extension's name in `extensionsUsed` and the root `extensions` object.
pub const EXTENSION_NAME: &str = "ESK_spatial_keyframes";

/// The version written; a reader takes any minor version of its major. 1.1 added curve
/// manipulators and locator axes.
pub const VERSION: &str = "1.1";

/// The major version this reader takes.
pub const MAJOR_VERSION: u32 = 1;

/// A compiled setup, as the file carries it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProgramData {
    /// `"major.minor"`.
    pub version: String,
    /// The skeleton in depth-first order (a parent before its children).
    pub joints: Vec<JointData>,
    /// The manipulators, in the order sets' outputs index them.
    pub manipulators: Vec<ManipulatorData>,
    /// The sets, in the order inputs and controllers index them.
    pub sets: Vec<SetData>,
    /// At least one bank; the first plays by default.
    pub banks: Vec<BankData>,
}

/// One joint of the skeleton.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointData {
    /// Unique, non-empty.
    pub name: String,
    /// The glTF node this joint poses (absent outside a file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<usize>,
    /// The parent joint's index, below this one's; `null` for a root.
    pub parent: Option<usize>,
    /// The rest local transform (f64; the node's own TRS is its f32 rounding).
    pub rest: Transform,
}

/// A manipulator's six channels as a rigid transform in its parent frame: the joint's parent for
/// a joint, the space joint for an IK handle, the parent joint for a locator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ManipulatorValue {
    /// tx ty tz, in the parent frame's units.
    pub translation: DVec3,
    /// rx ry rz as a unit quaternion.
    pub rotation: DQuat,
}

impl ManipulatorValue {
    /// The rigid map `parent_from_manipulator`.
    pub fn to_affine(&self) -> DAffine3 {
        DAffine3::from_rotation_translation(self.rotation, self.translation)
    }
}

/// Which axes an IK handle's target and end orientation are measured along.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum SpaceAxes {
    /// The space joint's: the target turns with it (a hand that stays on the hip).
    #[default]
    Joint,
    /// Model space's: the target follows only the space joint's position, so a planted foot
    /// stays put on the ground while the pelvis yaws and rolls above it.
    Model,
}

/// One manipulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManipulatorData {
    /// Unique among manipulators.
    pub name: String,
    /// The value it holds when no set of the playing bank drives it.
    pub rest: ManipulatorValue,
    /// What it poses.
    pub kind: ManipulatorKindData,
}

/// What a manipulator poses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ManipulatorKindData {
    /// A joint's local translation and rotation.
    Joint {
        /// The joint's index.
        joint: usize,
    },
    /// An IK handle: its value is the end joint's target in the space frame.
    Ik(IkData),
    /// A point (an IK handle's pole, a curve's control point), posing no joint itself.
    Locator,
    /// A curve manipulator (spline IK, 1.1): its value's translation x and y are the rolls at
    /// the chain's start and end, radians.
    Curve(CurveData),
}

/// A curve manipulator: the chain laid along a clamped B-spline through its control points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurveData {
    /// The chain's joints from its first down to its end, each the parent of the next.
    pub chain: Vec<usize>,
    /// The control points in curve order (2 to 64), each a locator's translation in its frame.
    pub points: Vec<CurvePointData>,
    /// Scale the bones so the chain spans the curve.
    pub stretch: bool,
}

/// One control point of a curve: a locator manipulator and the frame its translation is in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurvePointData {
    /// The locator's manipulator index.
    pub manipulator: usize,
    /// Its parent joint (`null`: model space).
    pub parent: Option<usize>,
    /// Whether its frame turns with the parent joint (`Joint`: the joint's rigid frame) or
    /// keeps the model's axes at the joint's position (`Model`).
    pub axes: SpaceAxes,
}

/// An IK handle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkData {
    /// The chain's joints from its first down to its end, each the parent of the next: three
    /// for the analytic two-bone solve, more for the curl / FABRIK solve.
    pub chain: Vec<usize>,
    /// Each chain joint's rest position in the frame of the first joint's parent: the pose
    /// every solve starts from.
    pub rest_in_parent: Vec<DVec3>,
    /// The space joint (`null`: the model frame).
    pub space: Option<usize>,
    /// Whether the space frame turns with the space joint.
    pub axes: SpaceAxes,
    /// What the chain bends toward.
    pub pole: PoleData,
    /// Soft reach in [0, 1): the last fraction of the reach eased into full extension.
    pub softness: f64,
}

/// An IK handle's pole.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PoleData {
    /// No pole: the current bend plane is kept.
    None,
    /// A fixed point in the space frame.
    InSpace(DVec3),
    /// A locator manipulator's translation, in its parent joint's frame (`null`: model).
    Locator {
        /// The locator's manipulator index.
        manipulator: usize,
        /// Its parent joint.
        parent: Option<usize>,
        /// `Joint`: the parent's whole frame; `Model`: only its position (1.1; absent reads as
        /// `Joint`).
        #[serde(default)]
        axes: SpaceAxes,
    },
}

/// One set of spatial keyframes, already fitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetData {
    /// The set's name, unique.
    pub name: String,
    /// Its controller's name, unique: what an animator drags and a player's API takes.
    pub controller: String,
    /// The synchronizing set driving this one's controller (`null`: a top set, performed).
    pub parent: Option<usize>,
    /// The bank index the set belongs to.
    pub bank: usize,
    /// The joint whose rigid frame the controller and markers live in (`null`: model space).
    pub frame: Option<usize>,
    /// The controller's rest position, in the set's frame.
    pub rest: DVec3,
    /// False for a set without markers: it changes nothing.
    pub active: bool,
    /// The fitted interpolant (`null` when no channel varies across the markers).
    pub rbf: Option<RbfData>,
    /// Where each output scalar goes and comes from.
    pub outputs: OutputsData,
}

/// A set's outputs: manipulator values, or its children's controller positions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum OutputsData {
    /// An individual set's manipulators.
    Pose(Vec<ManipulatorOutput>),
    /// A synchronizing set's children.
    Controllers(Vec<ControllerOutput>),
}

/// Where one output scalar comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Channel {
    /// Not driven by the set: the value before the set stays.
    Free,
    /// Equal at every marker: copied, never interpolated.
    Constant(f64),
    /// Column of the set's interpolant.
    Interpolated(usize),
}

impl Channel {
    /// The channel's value, given the interpolant's `channels` and the value before the set.
    #[inline]
    pub fn read(self, channels: &[f64], base: f64) -> f64 {
        match self {
            Self::Free => base,
            Self::Constant(v) => v,
            Self::Interpolated(c) => channels[c],
        }
    }
}

/// How a manipulator's rotation is blended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum RotationOutput {
    /// Not driven: the rotation before the set stays.
    Free,
    /// The log map about the markers' chordal mean: `reference · exp(v)`.
    Log {
        /// The chordal mean, `[x, y, z, w]`.
        reference: DQuat,
        /// `v`'s three components.
        channels: [Channel; 3],
    },
    /// Hemisphere-aligned quaternion components `[x, y, z, w]`, normalised after blending:
    /// the fallback near the log map's branch cut.
    Quaternion {
        /// The four components.
        channels: [Channel; 4],
    },
    /// Euler angles in a rotate order (a partly masked rotation, or the set's choice).
    Euler {
        /// The order the angles apply in.
        order: EulerOrder,
        /// Angles about x, y, z, radians.
        channels: [Channel; 3],
    },
}

/// One driven manipulator of an individual set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManipulatorOutput {
    /// The manipulator's index.
    pub manipulator: usize,
    /// Translation x, y, z.
    pub translation: [Channel; 3],
    /// Rotation.
    pub rotation: RotationOutput,
}

/// One child controller of a synchronizing set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerOutput {
    /// The child set's index.
    pub set: usize,
    /// The child controller's x, y, z in the child's frame.
    pub axes: [Channel; 3],
}

/// A bank: one motion category's sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BankData {
    /// Unique among banks.
    pub name: String,
    /// Every set of the bank, each synchronizing set before its children and a set before the
    /// sets whose frame joint it moves.
    pub order: Vec<usize>,
}
