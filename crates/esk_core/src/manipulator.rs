//! Manipulators: the handles that articulate a character (joints, IK handles, locators, curves),
//! their channel masks and their values.

use esk_rig::{EulerOrder, JointId, Skeleton, Transform, rigid};
use glam::DAffine3;
use serde::{Deserialize, Serialize};

/// Identifies a manipulator within a setup; stable across edits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ManipulatorId(pub u32);

/// Which of a manipulator's six channels (tx ty tz rx ry rz) sets may drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ChannelMask(pub u8);

impl ChannelMask {
    /// Translation x, y, z.
    pub const T: Self = Self(0b000_111);
    /// Rotation x, y, z.
    pub const R: Self = Self(0b111_000);
    /// All six channels.
    pub const ALL: Self = Self(0b111_111);
    /// No channel.
    pub const NONE: Self = Self(0);

    /// Channel `i` (0–2 translation x y z, 3–5 rotation x y z) is driven.
    pub fn has(self, channel: usize) -> bool {
        self.0 & (1 << channel) != 0
    }

    /// Any translation channel is driven.
    pub fn any_translation(self) -> bool {
        self.0 & Self::T.0 != 0
    }

    /// Any rotation channel is driven.
    pub fn any_rotation(self) -> bool {
        self.0 & Self::R.0 != 0
    }

    /// All three rotation channels are driven (rotations then blend as a whole, by log map).
    pub fn full_rotation(self) -> bool {
        self.0 & Self::R.0 == Self::R.0
    }
}

/// Where an IK handle's pole vector comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum Pole {
    /// A point fixed in the space joint, placed from the rest pose's bend.
    #[default]
    Rest,
    /// The position of a locator manipulator.
    Locator(ManipulatorId),
    /// Keep the current bend plane.
    None,
}

pub use esk_runtime::{ManipulatorValue, SpaceAxes, locator_frame};

/// An IK handle: a chain from `start` down to `end`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IkHandle {
    /// First joint of the chain (hip, shoulder, tail base).
    pub start: JointId,
    /// Last joint of the chain, the end effector (ankle, wrist, tail tip).
    pub end: JointId,
    /// The joint whose frame the target and end orientation are expressed in; `None` = model
    /// space. Default: the character's root joint.
    pub space: Option<JointId>,
    /// The pole vector source (two-bone chains only).
    pub pole: Pole,
    /// Soft reach in [0, 1), see [`esk_rig::IkGoal::softness`].
    pub softness: f64,
    /// Whether the target turns with the space joint. Files written before this field existed
    /// read as [`SpaceAxes::Joint`], the behaviour they were made with.
    #[serde(default)]
    pub axes: SpaceAxes,
}

impl IkHandle {
    /// `model_from_space`: the rigid frame the target and end orientation are expressed in,
    /// from a solved (or rest) pose's `model_from_joint`.
    pub fn space_frame(&self, model_from_joint: &[DAffine3]) -> DAffine3 {
        self.frame_of(self.space.map(|s| &model_from_joint[s.index()]))
    }

    /// The space frame given the space joint's `model_from_joint` (`None`: model space).
    pub fn frame_of(&self, model_from_space_joint: Option<&DAffine3>) -> DAffine3 {
        space_frame(model_from_space_joint, self.axes)
    }
}

/// `model_from_space` of a joint's frame along `axes`: its rigid frame, or only its position
/// with the model's axes (`None`: model space).
pub fn space_frame(model_from_space_joint: Option<&DAffine3>, axes: SpaceAxes) -> DAffine3 {
    match (model_from_space_joint, axes) {
        (None, _) => DAffine3::IDENTITY,
        (Some(joint), SpaceAxes::Joint) => rigid(joint),
        (Some(joint), SpaceAxes::Model) => DAffine3::from_translation(joint.translation),
    }
}

/// Most control points a curve manipulator takes.
pub const MAX_CURVE_POINTS: usize = 8;

/// A curve's control points: 2 to [`MAX_CURVE_POINTS`] locators, in curve order (a list in
/// files).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct CurvePoints {
    ids: [ManipulatorId; MAX_CURVE_POINTS],
    len: u8,
}

impl CurvePoints {
    /// The points `ids`, or `None` unless there are 2 to [`MAX_CURVE_POINTS`] of them.
    pub fn new(ids: &[ManipulatorId]) -> Option<Self> {
        if !(2..=MAX_CURVE_POINTS).contains(&ids.len()) {
            return None;
        }
        let mut points = Self { ids: [ManipulatorId(0); MAX_CURVE_POINTS], len: ids.len() as u8 };
        points.ids[..ids.len()].copy_from_slice(ids);
        Some(points)
    }

    /// The locators, in curve order.
    pub fn as_slice(&self) -> &[ManipulatorId] {
        &self.ids[..usize::from(self.len)]
    }
}

impl std::fmt::Debug for CurvePoints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

impl Serialize for CurvePoints {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.as_slice().serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for CurvePoints {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let ids = Vec::<ManipulatorId>::deserialize(deserializer)?;
        Self::new(&ids).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "a curve takes 2 to {MAX_CURVE_POINTS} control points, not {}",
                ids.len()
            ))
        })
    }
}

/// A curve manipulator (spline IK, the paper's "constrained NURBS curve clustered with several
/// parts"): the chain from `start` to `end` laid along a clamped B-spline whose control points
/// are locators, each a 3-channel translation the sets blend like any other
/// ([`esk_rig::solve_curve`], `docs/curves.md`). The curve's own value holds its two roll
/// channels: translation x is the twist at the chain's start and translation y at its end,
/// radians (scalars, blended linearly).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurveHandle {
    /// First joint of the chain (it moves to the curve's start).
    pub start: JointId,
    /// Last joint of the chain.
    pub end: JointId,
    /// The control points.
    pub points: CurvePoints,
    /// Scale the bones so the chain spans the curve (else bone lengths are kept).
    #[serde(default)]
    pub stretch: bool,
}

/// The channels of a curve manipulator's value that hold its rolls (translation x and y).
pub const CURVE_ROLL_MASK: ChannelMask = ChannelMask(0b000_011);

/// What a manipulator moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ManipulatorKind {
    /// A joint's local translation and rotation; Euler channels in `rotate_order`.
    Joint {
        /// The joint.
        joint: JointId,
        /// The order its Euler channels compose in.
        rotate_order: EulerOrder,
    },
    /// An IK handle: translation = end target, rotation = end orientation, in the space joint.
    Ik(IkHandle),
    /// A free transform in a joint's frame (or model space): a pole target, a curve's control
    /// point or a helper.
    Locator {
        /// The joint whose frame it lives in (`None`: model space).
        parent: Option<JointId>,
        /// Its transform at rest, in that frame.
        rest: Transform,
        /// Whether that frame turns with the joint (a curve's control point may follow only its
        /// position, planted). Files written before this field read as [`SpaceAxes::Joint`].
        #[serde(default)]
        axes: SpaceAxes,
    },
    /// A curve manipulator: translation x, y = the rolls at the chain's start and end.
    Curve(CurveHandle),
}

/// A named handle with the channels sets may drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manipulator {
    /// Display name, unique in a setup.
    pub name: String,
    /// What it moves.
    pub kind: ManipulatorKind,
    /// Channels sets drive; the others keep their base value.
    pub mask: ChannelMask,
}

impl Manipulator {
    /// A joint manipulator with the default mask: rotation only, translation too for a root.
    pub fn joint(skeleton: &Skeleton, joint: JointId) -> Self {
        let mask = if skeleton.parent(joint).is_none() { ChannelMask::ALL } else { ChannelMask::R };
        Self {
            name: skeleton.name(joint).to_owned(),
            kind: ManipulatorKind::Joint { joint, rotate_order: EulerOrder::Xyz },
            mask,
        }
    }

    /// An IK handle in the root joint's space with a rest-pose pole, driving T and R.
    pub fn ik(skeleton: &Skeleton, name: &str, start: JointId, end: JointId) -> Self {
        let root = skeleton.ancestry(start).last();
        Self {
            name: name.to_owned(),
            kind: ManipulatorKind::Ik(IkHandle {
                start,
                end,
                space: root,
                pole: Pole::Rest,
                softness: 0.0,
                axes: SpaceAxes::Joint,
            }),
            mask: ChannelMask::ALL,
        }
    }

    /// The joint whose frame the manipulator's value is expressed in (`None` = model space).
    pub fn parent_joint(&self, skeleton: &Skeleton) -> Option<JointId> {
        match self.kind {
            ManipulatorKind::Joint { joint, .. } => skeleton.parent(joint),
            ManipulatorKind::Ik(ik) => ik.space,
            ManipulatorKind::Locator { parent, .. } => parent,
            ManipulatorKind::Curve(_) => None,
        }
    }

    /// The joints this manipulator moves: its joint, or every joint of its IK chain.
    pub fn driven_joints(&self, skeleton: &Skeleton) -> Vec<JointId> {
        match self.kind {
            ManipulatorKind::Joint { joint, .. } => vec![joint],
            ManipulatorKind::Ik(ik) => skeleton.chain(ik.start, ik.end).unwrap_or_default(),
            ManipulatorKind::Curve(curve) => {
                skeleton.chain(curve.start, curve.end).unwrap_or_default()
            }
            ManipulatorKind::Locator { .. } => Vec::new(),
        }
    }

    /// The value that leaves the character in its rest pose.
    pub fn rest_value(&self, skeleton: &Skeleton, rest_model: &[DAffine3]) -> ManipulatorValue {
        match self.kind {
            ManipulatorKind::Joint { joint, .. } => {
                let rest = skeleton.rest()[joint.index()];
                ManipulatorValue { translation: rest.translation, rotation: rest.rotation }
            }
            ManipulatorKind::Ik(ik) => {
                let end = rigid(&rest_model[ik.end.index()]);
                let local = ik.space_frame(rest_model).inverse() * end;
                let (_, rotation, translation) = local.to_scale_rotation_translation();
                ManipulatorValue { translation, rotation: rotation.normalize() }
            }
            ManipulatorKind::Locator { rest, .. } => {
                ManipulatorValue { translation: rest.translation, rotation: rest.rotation }
            }
            ManipulatorKind::Curve(_) => {
                ManipulatorValue { translation: glam::DVec3::ZERO, rotation: glam::DQuat::IDENTITY }
            }
        }
    }
}
