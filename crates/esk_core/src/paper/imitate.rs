//! Imitation of real motion (the paper's Table 2), built so that it cannot cheat: the key
//! poses are chosen automatically, markers are placed by a rule that never sees the in-between
//! frames, and the controller path passes through the markers at their key frames' times only.
//! What is measured is how well the interpolation fills in the frames it never saw.

use std::f64::consts::{PI, TAU};

use esk_rbf::{FitOptions, Kernel, Tail};
use esk_rig::{EulerOrder, JointId, Skeleton, Transform, local_to_model};
use glam::{DAffine3, DQuat, DVec3};
use serde::Serialize;

use crate::character::Character;
use crate::evaluator::Evaluator;
use crate::keys::{ControllerKey, Interpolation, KeyCurve};
use crate::manipulator::{
    ChannelMask, Manipulator, ManipulatorId, ManipulatorKind, ManipulatorValue,
};
use crate::paper::metrics::{BodyPart, angle_mape, position_mape};
use crate::rotation::unwrap_near;
use crate::setup::{Marker, MarkerOutputs, SetId, SetOptions, Setup};

/// How many key poses (one marker each) each set may have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct KeyPoses {
    /// The spine set (hips height and rotation, spine, chest).
    pub spine: usize,
    /// The legs' set, or each leg's.
    pub legs: usize,
    /// The arms' set, or each arm's.
    pub arms: usize,
    /// The head's set.
    pub head: usize,
}

impl KeyPoses {
    /// The paper's Table 1 for its running man: Legs 4, Arms 4, Spine 3, Head 3.
    pub const PAPER: Self = Self { spine: 3, legs: 4, arms: 4, head: 3 };

    /// `n` for every set.
    pub const fn each(n: usize) -> Self {
        Self { spine: n, legs: n, arms: n, head: n }
    }
}

/// How the imitation is set up, within the experiment's rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ImitateOptions {
    /// Key poses per set.
    pub key_poses: KeyPoses,
    /// Each leg and each arm in a set of its own (left, right), each with its limb's budget
    /// and key poses chosen on its own side; otherwise one set per limb pair.
    pub sides: bool,
    /// How each set's key poses are picked from the cycle.
    pub key_choice: KeyChoice,
}

/// How key poses are picked, from the clip's own poses only (never from the imitation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum KeyChoice {
    /// As an animator keys a cycle: the pose farthest from the cycle's mean, then again and
    /// again the frame farthest from the curve that runs straight (in time, around the cycle)
    /// between the poses chosen so far — extremes first, then breakdowns.
    Simplify,
    /// Farthest-point sampling in pose space from the cycle's first frame (esk's first rule).
    FarthestPoint,
    /// [`KeyChoice::Simplify`] with each frame's deviation from the straight run weighed as
    /// Eq. 9 and 10 weigh an error there: a position's over its own value (floored), an angle's
    /// over its range angle limit.
    Relative,
}

impl Default for ImitateOptions {
    /// Six key poses per set, one set per limb pair (esk's own runs; the README's all-channel
    /// table).
    fn default() -> Self {
        Self { key_poses: KeyPoses::each(6), sides: false, key_choice: KeyChoice::Simplify }
    }
}
/// The exaggeration factor of the second experiment.
pub const EXAGGERATION: f64 = 1.5;

/// Body roles the imitation needs, found by joint name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Role {
    /// The pelvis: the root of the legs and the spine.
    Hips,
    /// The lower spine.
    Spine,
    /// The upper spine, where the arms and neck join.
    Chest,
    /// The head.
    Head,
    /// The left thigh.
    LeftUpperLeg,
    /// The left shin.
    LeftLowerLeg,
    /// The left foot.
    LeftFoot,
    /// The right thigh.
    RightUpperLeg,
    /// The right shin.
    RightLowerLeg,
    /// The right foot.
    RightFoot,
    /// The left upper arm.
    LeftUpperArm,
    /// The left forearm.
    LeftForearm,
    /// The left hand.
    LeftHand,
    /// The right upper arm.
    RightUpperArm,
    /// The right forearm.
    RightForearm,
    /// The right hand.
    RightHand,
}

impl Role {
    /// Every role, in report order.
    pub const ALL: [Role; 16] = [
        Role::Hips,
        Role::Spine,
        Role::Chest,
        Role::Head,
        Role::LeftUpperLeg,
        Role::LeftLowerLeg,
        Role::LeftFoot,
        Role::RightUpperLeg,
        Role::RightLowerLeg,
        Role::RightFoot,
        Role::LeftUpperArm,
        Role::LeftForearm,
        Role::LeftHand,
        Role::RightUpperArm,
        Role::RightForearm,
        Role::RightHand,
    ];

    /// The `--map` key, e.g. `l_upper_leg`.
    pub fn key(self) -> &'static str {
        match self {
            Role::Hips => "hips",
            Role::Spine => "spine",
            Role::Chest => "chest",
            Role::Head => "head",
            Role::LeftUpperLeg => "l_upper_leg",
            Role::LeftLowerLeg => "l_lower_leg",
            Role::LeftFoot => "l_foot",
            Role::RightUpperLeg => "r_upper_leg",
            Role::RightLowerLeg => "r_lower_leg",
            Role::RightFoot => "r_foot",
            Role::LeftUpperArm => "l_upper_arm",
            Role::LeftForearm => "l_forearm",
            Role::LeftHand => "l_hand",
            Role::RightUpperArm => "r_upper_arm",
            Role::RightForearm => "r_forearm",
            Role::RightHand => "r_hand",
        }
    }

    /// Joint names this role goes by: ASF (CMU), cgspeed's BVH, RobotExpressive / Mixamo-like.
    fn names(self) -> &'static [&'static str] {
        match self {
            Role::Hips => &["hip", "root", "Hips", "hips", "pelvis"],
            Role::Spine => &["lowerback", "Spine", "Abdomen", "spine"],
            Role::Chest => &["thorax", "Spine1", "Torso", "chest", "Chest", "upperback"],
            Role::Head => &["head", "Head"],
            Role::LeftUpperLeg => &["lfemur", "LeftUpLeg", "UpperLeg.L", "l_thigh"],
            Role::LeftLowerLeg => &["ltibia", "LeftLeg", "LowerLeg.L", "l_shin"],
            Role::LeftFoot => &["lfoot", "LeftFoot", "Foot.L", "l_foot"],
            Role::RightUpperLeg => &["rfemur", "RightUpLeg", "UpperLeg.R", "r_thigh"],
            Role::RightLowerLeg => &["rtibia", "RightLeg", "LowerLeg.R", "r_shin"],
            Role::RightFoot => &["rfoot", "RightFoot", "Foot.R", "r_foot"],
            Role::LeftUpperArm => &["lhumerus", "LeftArm", "UpperArm.L", "l_upperarm"],
            Role::LeftForearm => &["lradius", "LeftForeArm", "LowerArm.L", "l_forearm"],
            Role::LeftHand => &["lwrist", "LeftHand", "Palm2.L", "l_hand"],
            Role::RightUpperArm => &["rhumerus", "RightArm", "UpperArm.R", "r_upperarm"],
            Role::RightForearm => &["rradius", "RightForeArm", "LowerArm.R", "r_forearm"],
            Role::RightHand => &["rwrist", "RightHand", "Palm2.R", "r_hand"],
        }
    }
}

/// Why a clip cannot be imitated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImitateError {
    /// No joint goes by any of the role's usual names; name one for it.
    #[error("no joint for {role} (looked for {looked})")]
    MissingRole {
        /// The role.
        role: &'static str,
        /// The names looked for.
        looked: String,
    },
    /// The joint named for a role is not in the clip.
    #[error("no joint {joint:?} in the clip for {role}")]
    UnknownJoint {
        /// The role.
        role: &'static str,
        /// The joint named for it.
        joint: String,
    },
    /// Too few frames to find a gait cycle.
    #[error("the clip has {frames} frames, too few to find a cycle (need at least {needed})")]
    TooShort {
        /// Frames in the clip.
        frames: usize,
        /// Frames needed.
        needed: usize,
    },
    /// The imitation setup could not be built.
    #[error("building the imitation setup: {0}")]
    Setup(#[from] crate::setup::SetupError),
    /// The imitation setup could not be compiled.
    #[error("compiling the imitation setup: {0}")]
    Compile(#[from] crate::evaluator::CompileError),
    /// The cycle puppet's ring could not be made.
    #[error("making the cycle puppet: {0}")]
    Cycle(#[from] crate::cycle::CycleError),
}

/// Joint per role.
pub type RoleMap = std::collections::BTreeMap<Role, JointId>;

/// Finds every role's joint by name; `overrides` (`role key → joint name`) win.
pub fn map_roles(
    skeleton: &Skeleton,
    overrides: &[(String, String)],
) -> Result<RoleMap, ImitateError> {
    let mut map = RoleMap::new();
    for role in Role::ALL {
        let chosen = overrides.iter().find(|(k, _)| k == role.key()).map(|(_, v)| v.as_str());
        let joint = match chosen {
            Some(name) => Some(skeleton.find(name).ok_or_else(|| ImitateError::UnknownJoint {
                role: role.key(),
                joint: name.to_owned(),
            })?),
            // Exact names first, then names made unique with a `#n` suffix (a glTF node sharing
            // its name with a mesh node, say).
            None => role.names().iter().find_map(|n| skeleton.find(n)).or_else(|| {
                skeleton.joints().find(|j| {
                    let base = skeleton.name(*j).split('#').next().unwrap_or("");
                    role.names().contains(&base)
                })
            }),
        };
        match joint {
            Some(j) => {
                map.insert(role, j);
            }
            None => {
                return Err(ImitateError::MissingRole {
                    role: role.key(),
                    looked: role.names().join(", "),
                });
            }
        }
    }
    Ok(map)
}

/// What the imitation built for one set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetSummary {
    /// `Spine`, `Legs` (or `Left leg`, `Right leg`), `Arms` (or per side), `Head`.
    pub name: String,
    /// The set's manipulators, by name.
    pub manipulators: Vec<String>,
    /// The cycle frames chosen as its key poses (one marker each), ascending.
    pub key_frames: Vec<usize>,
}

/// The clip's manipulator values per frame (what the imitation must reproduce).
pub(super) fn values_at(
    setup: &Setup,
    ids: &[ManipulatorId],
    model: &[DAffine3],
    locals: &[Transform],
) -> Vec<ManipulatorValue> {
    ids.iter()
        .map(|id| {
            let m = setup.manipulator(*id).expect("listed");
            match m.kind {
                ManipulatorKind::Joint { joint, .. } => {
                    let local = locals[joint.index()];
                    ManipulatorValue { translation: local.translation, rotation: local.rotation }
                }
                ManipulatorKind::Ik(ik) => {
                    let end = model[ik.end.index()];
                    let relative = ik.space_frame(model).inverse() * esk_rig::rigid(&end);
                    let (_, rotation, translation) = relative.to_scale_rotation_translation();
                    ManipulatorValue { translation, rotation }
                }
                ManipulatorKind::Locator { rest, .. } => {
                    ManipulatorValue { translation: rest.translation, rotation: rest.rotation }
                }
                // The clip says nothing of rolls.
                ManipulatorKind::Curve(_) => {
                    ManipulatorValue { translation: DVec3::ZERO, rotation: DQuat::IDENTITY }
                }
            }
        })
        .collect()
}

/// The imitation's manipulators and sets on the clip's skeleton: Spine (hips height and
/// rotation, spine, chest), Legs and Arms (two-bone IK where the chain exists, joint rotations
/// otherwise), Head.
pub(super) fn build_rig(
    character: &Character,
    roles: &RoleMap,
    options: ImitateOptions,
) -> Result<(Setup, Vec<Group>), ImitateError> {
    let skeleton = &character.skeleton;
    let mut setup = Setup::new();
    let add = |setup: &mut Setup, m: Manipulator| setup.manipulator_add(skeleton, m);
    let joint = |role: Role| roles[&role];
    let mut hips = Manipulator::joint(skeleton, joint(Role::Hips));
    // Height and rotation only: the clip's travel over the ground is not part of a cycle.
    hips.mask = ChannelMask(0b0011_1010);
    hips.name = "hips".into();
    let mut spine_ids = vec![add(&mut setup, hips)?];
    for (role, name) in [(Role::Spine, "spine"), (Role::Chest, "chest")] {
        let mut m = Manipulator::joint(skeleton, joint(role));
        m.name = name.into();
        spine_ids.push(add(&mut setup, m)?);
    }
    let limb = |setup: &mut Setup,
                side: &str,
                label: &str,
                roles3: [Role; 3]|
     -> Result<Vec<ManipulatorId>, crate::setup::SetupError> {
        let [upper, lower, end] = roles3.map(joint);
        let chain = skeleton.chain(upper, end);
        match chain {
            Some(chain) if chain.len() == 3 && chain[1] == lower => {
                let m = Manipulator::ik(skeleton, &format!("{side}_{label}_ik"), upper, end);
                Ok(vec![add(setup, m)?])
            }
            _ => {
                let mut ids = Vec::new();
                for (j, part) in [(upper, "upper"), (lower, "lower")] {
                    let mut m = Manipulator::joint(skeleton, j);
                    m.name = format!("{side}_{label}_{part}");
                    ids.push(add(setup, m)?);
                }
                Ok(ids)
            }
        }
    };
    let legs = [
        limb(&mut setup, "l", "leg", [Role::LeftUpperLeg, Role::LeftLowerLeg, Role::LeftFoot])?,
        limb(&mut setup, "r", "leg", [Role::RightUpperLeg, Role::RightLowerLeg, Role::RightFoot])?,
    ];
    let arms = [
        limb(&mut setup, "l", "arm", [Role::LeftUpperArm, Role::LeftForearm, Role::LeftHand])?,
        limb(&mut setup, "r", "arm", [Role::RightUpperArm, Role::RightForearm, Role::RightHand])?,
    ];
    let mut head = Manipulator::joint(skeleton, joint(Role::Head));
    head.name = "head".into();
    let head_ids = vec![add(&mut setup, head)?];
    let budget = options.key_poses;
    let group = |name: &str, manipulators: Vec<ManipulatorId>, budget: usize, leg: bool| Group {
        name: name.to_owned(),
        manipulators,
        budget,
        leg,
    };
    let mut groups = vec![group("Spine", spine_ids, budget.spine, false)];
    if options.sides {
        let [l, r] = legs;
        groups.push(group("Left leg", l, budget.legs, true));
        groups.push(group("Right leg", r, budget.legs, true));
        let [l, r] = arms;
        groups.push(group("Left arm", l, budget.arms, false));
        groups.push(group("Right arm", r, budget.arms, false));
    } else {
        groups.push(group("Legs", legs.concat(), budget.legs, true));
        groups.push(group("Arms", arms.concat(), budget.arms, false));
    }
    groups.push(group("Head", head_ids, budget.head, false));
    Ok((setup, groups))
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

/// [`KeyChoice::Simplify`] on a cycle of `poses`: up to `budget` frames, ascending. With
/// `weights` (per frame and dimension), a frame's deviation from the straight run is weighed.
fn simplify_keys(poses: &[Vec<f64>], budget: usize, weights: Option<&[Vec<f64>]>) -> Vec<usize> {
    let n = poses.len();
    if n == 0 || budget == 0 {
        return Vec::new();
    }
    let dims = poses[0].len();
    let mean: Vec<f64> =
        (0..dims).map(|k| poses.iter().map(|p| p[k]).sum::<f64>() / n as f64).collect();
    let first = (0..n)
        .max_by(|a, b| {
            squared_distance(&poses[*a], &mean).total_cmp(&squared_distance(&poses[*b], &mean))
        })
        .unwrap_or(0);
    let mut keys = vec![first];
    while keys.len() < budget {
        // Each frame against the straight run between the keys either side of it, around the
        // cycle (with one key, from it back to itself).
        let deviation = |f: usize| -> f64 {
            let after = keys.iter().map(|&k| (k + n - f) % n).filter(|&d| d > 0).min();
            let before = keys.iter().map(|&k| (f + n - k) % n).filter(|&d| d > 0).min();
            let (Some(after), Some(before)) = (after, before) else { return 0.0 };
            let t = before as f64 / (before + after) as f64;
            let (a, b) = (&poses[(f + n - before) % n], &poses[(f + after) % n]);
            let straight: Vec<f64> = a.iter().zip(b).map(|(x, y)| x + (y - x) * t).collect();
            match weights {
                None => squared_distance(&poses[f], &straight),
                Some(w) => poses[f]
                    .iter()
                    .zip(&straight)
                    .zip(&w[f])
                    .map(|((x, s), w)| ((x - s) * w).powi(2))
                    .sum(),
            }
        };
        // Keys stay half an even share of the cycle apart: two neighbouring frames say little
        // more than one.
        let spacing = ((n as f64 / (2 * budget) as f64).round() as usize).max(1);
        let apart = |f: usize| {
            keys.iter().all(|&k| (k + n - f) % n >= spacing && (f + n - k) % n >= spacing)
        };
        let (frame, gap) = (0..n)
            .filter(|&f| apart(f))
            .map(|f| (f, deviation(f)))
            .fold((0, 0.0), |best, e| if e.1 > best.1 { e } else { best });
        if gap <= 1e-12 {
            break;
        }
        keys.push(frame);
    }
    keys.sort_unstable();
    keys
}

/// Per frame and pose dimension, the weight Eq. 9 or 10 gives an error there
/// ([`KeyChoice::Relative`]): a position (the first three of each manipulator's six) over its
/// own value, floored at [`NEAR_ZERO`] of its range so a crossing is a peak, not a pole; a
/// rotation over its manipulator's range angle limit (`ral`, one per manipulator).
fn metric_weights(poses: &[Vec<f64>], ral: &[f64]) -> Vec<Vec<f64>> {
    let dims = poses.first().map_or(0, Vec::len);
    let floors: Vec<f64> = (0..dims)
        .map(|d| {
            let values: Vec<f64> = poses.iter().map(|p| p[d]).collect();
            (NEAR_ZERO * crate::paper::metrics::range(&values)).max(1e-12)
        })
        .collect();
    poses
        .iter()
        .map(|pose| {
            pose.iter()
                .zip(&floors)
                .enumerate()
                .map(
                    |(d, (v, floor))| {
                        if d % 6 < 3 { 1.0 / v.abs().max(*floor) } else { 1.0 / ral[d / 6] }
                    },
                )
                .collect()
        })
        .collect()
}

/// [`KeyChoice::FarthestPoint`]: up to `budget` frames, ascending.
fn farthest_point_keys(poses: &[Vec<f64>], budget: usize) -> Vec<usize> {
    let mut chosen = vec![0usize];
    while chosen.len() < budget {
        let (far, gap) = (0..poses.len())
            .map(|i| {
                let nearest = chosen
                    .iter()
                    .map(|&c| squared_distance(&poses[i], &poses[c]))
                    .fold(f64::INFINITY, f64::min);
                (i, nearest)
            })
            .fold((0, 0.0), |best, e| if e.1 > best.1 { e } else { best });
        if gap <= 1e-12 {
            break;
        }
        chosen.push(far);
    }
    chosen.sort_unstable();
    chosen
}

/// One imitation set: its manipulators and how many key poses it may have.
pub(super) struct Group {
    name: String,
    manipulators: Vec<ManipulatorId>,
    budget: usize,
    /// A leg set: its channels find the cycle.
    leg: bool,
}

/// The cycle: the lag in [0.4 s, 2.5 s] where the legs' pose best repeats, and the start
/// frame in the clip's middle third. A leading T-pose frame (far from every other frame) is
/// skipped.
pub(super) fn find_cycle(signal: &[Vec<f64>], fps: f64) -> Result<(usize, usize), ImitateError> {
    let n = signal.len();
    let distance = |a: usize, b: usize| -> f64 {
        signal[a].iter().zip(&signal[b]).map(|(x, y)| (x - y).powi(2)).sum::<f64>()
    };
    // T-pose: frame 0 much farther from frame 1 than frames typically are from their neighbour.
    let typical =
        (1..n.saturating_sub(1)).map(|f| distance(f, f + 1)).sum::<f64>() / (n.max(3) - 2) as f64;
    let first = if n > 2 && distance(0, 1) > 50.0 * typical.max(1e-12) { 1 } else { 0 };
    let usable = n - first;
    // A looping clip (a game cycle: its last frame returns to its first) is one whole cycle.
    let spread = (first..n).map(|f| distance(first, f)).fold(0.0, f64::max);
    if usable >= 8 && distance(first, n - 1) < 1e-3 * spread {
        return Ok((first, usable - 1));
    }
    let (min_lag, max_lag) = ((0.4 * fps).round() as usize, (2.5 * fps).round() as usize);
    if usable < 2 * min_lag + 2 {
        return Err(ImitateError::TooShort { frames: n, needed: first + 2 * min_lag + 2 });
    }
    let max_lag = max_lag.min(usable / 2);
    // Mean squared difference at each lag; the first clear minimum below 25 % of the lag's
    // typical value is the period (not its multiples).
    let score = |lag: usize| -> f64 {
        let pairs = usable - lag;
        (first..first + pairs).map(|f| distance(f, f + lag)).sum::<f64>() / pairs as f64
    };
    let scores: Vec<(usize, f64)> = (min_lag..=max_lag).map(|lag| (lag, score(lag))).collect();
    let best = scores.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
    let worst = scores.iter().map(|s| s.1).fold(0.0, f64::max);
    let threshold = best + 0.25 * (worst - best);
    let mut period = scores.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map_or(min_lag, |s| s.0);
    for w in scores.windows(3) {
        if w[1].1 <= w[0].1 && w[1].1 <= w[2].1 && w[1].1 <= threshold {
            period = w[1].0;
            break;
        }
    }
    let start = (first + (usable - period) / 2).min(n - period - 1);
    Ok((start, period))
}

/// One channel's error in one variant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelResult {
    /// The manipulator's name.
    pub manipulator: String,
    /// `tx`, `ty`, `tz`, `rx`, `ry` or `rz`.
    pub channel: &'static str,
    /// Eq. 9 (positions) or Eq. 10 (angles), percent.
    pub mape_percent: f64,
    /// Samples Eq. 9 skipped (a reference value too near zero to divide by).
    pub skipped: usize,
    /// Range-normalised MAE, percent of the reference's range over the cycle.
    pub mae_percent: f64,
    /// A position whose reference comes within [`NEAR_ZERO`] of its range of zero: Eq. 9
    /// divides by it there, so its MAPE says more about the frame than the fit.
    pub near_zero: bool,
}

/// The paper's Table 2, Hardy row: the IK cells x, y, z of the left arm, right arm, left leg
/// and right leg, natural then exaggerated (percent; means 15.1 and 8.7).
pub const PAPER_HARDY_IK: [[f64; 12]; 2] = [
    [2.8, 9.6, 27.2, 2.3, 13.8, 36.9, 7.3, 8.6, 27.5, 6.7, 10.2, 28.8],
    [1.9, 3.4, 5.6, 1.7, 3.0, 3.4, 21.9, 7.2, 6.5, 18.7, 5.5, 25.3],
];

/// A position channel "passes near zero" when its reference comes within this share of its
/// range of zero.
pub const NEAR_ZERO: f64 = 0.05;

/// The paper's Table 2 for one variant: the limbs' IK handles' x, y, z and the spine and head
/// joints' rotations, each cell Eq. 9 or 10 (`None`: the clip does not move it, the paper's
/// n/a), with their means apart — the paper's figures are per cell, not over every channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table2 {
    /// Left arm, right arm, left leg, right leg: those that are IK handles, in that order.
    pub ik: Vec<Table2Row>,
    /// The spine ("Spine1"), chest ("Spine2") and head joints, rx ry rz.
    pub joints: Vec<Table2Row>,
    /// Mean MAPE over the IK cells (the paper's 12), percent.
    pub ik_mean_mape: Option<f64>,
    /// Mean range-normalised MAE over the same cells, percent.
    pub ik_mean_mae_percent: Option<f64>,
    /// How many IK cells the means are over.
    pub ik_cells: usize,
    /// The share of the IK cells' MAPE sum carried by cells passing near zero, 0–1.
    pub ik_near_zero_share: f64,
    /// Mean MAPE over the joint cells, percent.
    pub joint_mean_mape: Option<f64>,
    /// How many joint cells.
    pub joint_cells: usize,
}

/// One manipulator's row of [`Table2`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table2Row {
    /// The manipulator's name.
    pub manipulator: String,
    /// Eq. 10's range angle limit for a joint row (π/3 spine, π/2 head), radians.
    pub range_angle_limit: Option<f64>,
    /// x, y, z (positions for IK, rotations for joints).
    pub cells: [Option<Table2Cell>; 3],
}

/// One cell of [`Table2`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Table2Cell {
    /// Eq. 9 or Eq. 10, percent.
    pub mape_percent: f64,
    /// Range-normalised MAE, percent.
    pub mae_percent: f64,
    /// See [`ChannelResult::near_zero`].
    pub near_zero: bool,
}

impl Table2 {
    /// The block from a variant's channels: IK rows by name (`l_arm_ik` …), joint rows
    /// `spine`, `chest`, `head`.
    pub fn of(channels: &[ChannelResult]) -> Self {
        let row = |name: &str, axes: [&str; 3], ral: Option<f64>| -> Option<Table2Row> {
            let cells = axes.map(|axis| {
                channels.iter().find(|c| c.manipulator == name && c.channel == axis).map(|c| {
                    Table2Cell {
                        mape_percent: c.mape_percent,
                        mae_percent: c.mae_percent,
                        near_zero: c.near_zero,
                    }
                })
            });
            cells.iter().any(Option::is_some).then(|| Table2Row {
                manipulator: name.to_owned(),
                range_angle_limit: ral,
                cells,
            })
        };
        let ik: Vec<Table2Row> = ["l_arm_ik", "r_arm_ik", "l_leg_ik", "r_leg_ik"]
            .iter()
            .filter_map(|n| row(n, ["tx", "ty", "tz"], None))
            .collect();
        let joints: Vec<Table2Row> = ["spine", "chest", "head"]
            .iter()
            .filter_map(|n| row(n, ["rx", "ry", "rz"], Some(BodyPart::from_name(n).ral())))
            .collect();
        let cells = |rows: &[Table2Row]| -> Vec<Table2Cell> {
            rows.iter().flat_map(|r| r.cells.iter().flatten().copied()).collect()
        };
        let mean = |values: Vec<f64>| {
            (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
        };
        let (ik_cells, joint_cells) = (cells(&ik), cells(&joints));
        let ik_sum: f64 = ik_cells.iter().map(|c| c.mape_percent).sum();
        let near: f64 = ik_cells.iter().filter(|c| c.near_zero).map(|c| c.mape_percent).sum();
        Table2 {
            ik_mean_mape: mean(ik_cells.iter().map(|c| c.mape_percent).collect()),
            ik_mean_mae_percent: mean(ik_cells.iter().map(|c| c.mae_percent).collect()),
            ik_cells: ik_cells.len(),
            ik_near_zero_share: if ik_sum > 0.0 { near / ik_sum } else { 0.0 },
            joint_mean_mape: mean(joint_cells.iter().map(|c| c.mape_percent).collect()),
            joint_cells: joint_cells.len(),
            ik,
            joints,
        }
    }
}

/// One variant's figures.
#[derive(Debug, Clone, Serialize)]
pub struct VariantResult {
    /// `linear`, `gaussian` or `hardy`.
    pub kernel: &'static str,
    /// Whether the fit has the affine tail.
    pub tail: bool,
    /// Whether the reference is the clip exaggerated by [`EXAGGERATION`].
    pub exaggerated: bool,
    /// Every channel the clip moves, in manipulator order.
    pub channels: Vec<ChannelResult>,
    /// Mean of the channels' MAPE, percent.
    pub mean_mape: f64,
    /// Mean range-normalised MAE over the channels, percent.
    pub mean_mae_percent: f64,
    /// The paper's cells, their means apart.
    pub table2: Table2,
}

/// A channel over the cycle: the clip's values and the imitation's, scene units or degrees.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelCurve {
    /// `manipulator.channel`, e.g. `l_leg_ik.ty`.
    pub channel: String,
    /// The clip's value at each frame of the cycle.
    pub clip: Vec<f64>,
    /// The imitation's value at the same frames.
    pub imitation: Vec<f64>,
}

/// Everything `esk imitate` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Imitation {
    /// The cycle's first frame in the clip.
    pub cycle_start: usize,
    /// The cycle's length, frames.
    pub cycle_frames: usize,
    /// The clip's frame rate, Hz.
    pub fps: f64,
    /// Upper plus lower leg at rest, scene units: the markers' circle radius.
    pub leg_length: f64,
    /// How it was set up.
    pub options: ImitateOptions,
    /// Per set, in build order: its manipulators and key poses.
    pub sets: Vec<SetSummary>,
    /// One result per kernel and tail variant, natural and exaggerated.
    pub variants: Vec<VariantResult>,
    /// The dense channel curves of the Hardy + tail natural run and the clip (for CSV/plots).
    pub curves: Vec<ChannelCurve>,
    /// A cycle puppet of the same cycle (every manipulator in one set, its markers on a ring)
    /// played once round at constant speed.
    pub puppet: super::puppet::PuppetResult,
}

/// What every variant of one imitation shares.
struct Experiment<'a> {
    character: &'a Character,
    /// The manipulators, no sets yet.
    setup: &'a Setup,
    groups: &'a [Group],
    /// Per group, its key poses' cycle frames.
    key_frames: &'a [Vec<usize>],
    /// The clip's value of every manipulator (in `all_ids` order) per clip frame.
    clip_values: &'a [Vec<ManipulatorValue>],
    all_ids: &'a [ManipulatorId],
    /// The clip frames of the cycle.
    cycle: &'a [usize],
    leg_length: f64,
}

const KERNELS: [(&str, Kernel); 3] =
    [("linear", Kernel::Linear), ("gaussian", Kernel::Gaussian), ("hardy", Kernel::Multiquadric)];

/// Channel values of a manipulator as six numbers: translation and unwrapped Euler angles
/// (radians; the joint's rotate order, XYZ for IK).
pub(super) fn channels_of(
    value: &ManipulatorValue,
    order: EulerOrder,
    near: Option<[f64; 6]>,
) -> [f64; 6] {
    let mut e = order.from_quat(value.rotation);
    if let Some(near) = near {
        e = DVec3::new(
            unwrap_near(e.x, near[3]),
            unwrap_near(e.y, near[4]),
            unwrap_near(e.z, near[5]),
        );
    }
    let t = value.translation;
    [t.x, t.y, t.z, e.x, e.y, e.z]
}

pub(super) fn order_of(m: &Manipulator) -> EulerOrder {
    match m.kind {
        ManipulatorKind::Joint { rotate_order, .. } => rotate_order,
        _ => EulerOrder::Xyz,
    }
}

/// Upper plus lower leg at rest, scene units.
pub(super) fn leg_length(character: &Character, roles: &RoleMap) -> f64 {
    let r = &character.rest_model;
    let p = |role: Role| r[roles[&role].index()].translation;
    p(Role::LeftUpperLeg).distance(p(Role::LeftLowerLeg))
        + p(Role::LeftLowerLeg).distance(p(Role::LeftFoot))
}

/// What the cycle is found from: per clip frame, the leg manipulators' channels (feet in hips
/// space over the leg length, or leg joint rotations).
pub(super) fn clip_signal(
    groups: &[Group],
    all_ids: &[ManipulatorId],
    clip_values: &[Vec<ManipulatorValue>],
    leg_length: f64,
) -> Vec<Vec<f64>> {
    let leg_ids: Vec<ManipulatorId> =
        groups.iter().filter(|g| g.leg).flat_map(|g| g.manipulators.clone()).collect();
    clip_values
        .iter()
        .map(|values| {
            leg_ids
                .iter()
                .flat_map(|id| {
                    let v = values[all_ids.iter().position(|i| i == id).expect("listed")];
                    let t = v.translation / leg_length;
                    let r = esk_rig::quat_log(v.rotation);
                    [t.x, t.y, t.z, r.x, r.y, r.z]
                })
                .collect()
        })
        .collect()
}

/// Imitates the clip `locals[frame][joint]` at `fps` on `character` (whose skeleton the clip
/// animates).
pub fn imitate(
    character: &Character,
    locals: &[Vec<Transform>],
    fps: f64,
    roles: &RoleMap,
    options: ImitateOptions,
) -> Result<Imitation, ImitateError> {
    let skeleton = &character.skeleton;
    let (setup0, groups) = build_rig(character, roles, options)?;
    let leg_length = leg_length(character, roles);
    let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
    let all_ids: Vec<ManipulatorId> = setup0.manipulators().map(|(id, _)| id).collect();
    let clip_values: Vec<Vec<ManipulatorValue>> = locals
        .iter()
        .map(|frame| {
            local_to_model(skeleton, frame, &mut model);
            values_at(&setup0, &all_ids, &model, frame)
        })
        .collect();
    let signal = clip_signal(&groups, &all_ids, &clip_values, leg_length);
    let (start, period) = find_cycle(&signal, fps)?;
    let cycle: Vec<usize> = (start..start + period).collect();

    // Key poses per set, from the set's (normalised) pose over the cycle.
    let slot = |id: &ManipulatorId| all_ids.iter().position(|i| i == id).expect("listed");
    let pose_vector = |f: usize, ids: &[ManipulatorId]| -> Vec<f64> {
        ids.iter()
            .flat_map(|id| {
                let v = clip_values[f][slot(id)];
                let t = v.translation / leg_length;
                // On the hemisphere of the cycle's first frame: q and −q are one turn, and a
                // flip between frames would read as a jump.
                let first = clip_values[cycle[0]][slot(id)].rotation;
                let q = if v.rotation.dot(first) < 0.0 { -v.rotation } else { v.rotation };
                let r = esk_rig::quat_log(q);
                [t.x, t.y, t.z, r.x, r.y, r.z]
            })
            .collect()
    };
    let choose = |group: &Group| -> Vec<usize> {
        let poses: Vec<Vec<f64>> =
            cycle.iter().map(|&f| pose_vector(f, &group.manipulators)).collect();
        match options.key_choice {
            KeyChoice::Simplify => simplify_keys(&poses, group.budget, None),
            KeyChoice::Relative => {
                let ral: Vec<f64> = group
                    .manipulators
                    .iter()
                    .map(|id| {
                        let name = &setup0.manipulator(*id).expect("listed").name;
                        BodyPart::from_name(name).ral()
                    })
                    .collect();
                simplify_keys(&poses, group.budget, Some(&metric_weights(&poses, &ral)))
            }
            KeyChoice::FarthestPoint => farthest_point_keys(&poses, group.budget),
        }
    };
    let key_frames: Vec<Vec<usize>> = groups.iter().map(choose).collect();
    let experiment = Experiment {
        character,
        setup: &setup0,
        groups: &groups,
        key_frames: &key_frames,
        clip_values: &clip_values,
        all_ids: &all_ids,
        cycle: &cycle,
        leg_length,
    };

    let mut variants = Vec::new();
    let mut curves = Vec::new();
    for exaggerated in [false, true] {
        for (kernel_name, kernel) in KERNELS {
            for tail in [false, true] {
                let options = SetOptions {
                    fit: FitOptions {
                        kernel,
                        tail: if tail { Tail::Affine } else { Tail::None },
                        ..FitOptions::default()
                    },
                    ..SetOptions::default()
                };
                let (result, dense) = run_variant(&experiment, options, exaggerated)?;
                if !exaggerated && kernel_name == "hardy" && tail {
                    curves = dense;
                }
                variants.push(VariantResult { kernel: kernel_name, tail, exaggerated, ..result });
            }
        }
    }
    let puppet = super::puppet::measure(
        character,
        &setup0,
        &all_ids,
        &clip_values,
        (start, period),
        leg_length,
    )?;
    let sets = groups
        .iter()
        .zip(&key_frames)
        .map(|(group, keys)| {
            let manipulators = group
                .manipulators
                .iter()
                .map(|id| Ok(setup0.manipulator(*id)?.name.clone()))
                .collect::<Result<_, ImitateError>>()?;
            Ok(SetSummary { name: group.name.clone(), manipulators, key_frames: keys.clone() })
        })
        .collect::<Result<_, ImitateError>>()?;
    Ok(Imitation {
        cycle_start: start,
        cycle_frames: period,
        fps,
        leg_length,
        options,
        sets,
        variants,
        curves,
        puppet,
    })
}

fn run_variant(
    experiment: &Experiment,
    options: SetOptions,
    exaggerated: bool,
) -> Result<(VariantResult, Vec<ChannelCurve>), ImitateError> {
    let Experiment { character, clip_values, all_ids, cycle, leg_length, .. } = *experiment;
    let period = cycle.len() as f64;
    let slot = |id: &ManipulatorId| all_ids.iter().position(|i| i == id).expect("listed");
    let mut setup = experiment.setup.clone();
    let mut curves: Vec<(SetId, KeyCurve)> = Vec::new();
    for (index, (group, keys)) in experiment.groups.iter().zip(experiment.key_frames).enumerate() {
        let (name, manipulators) = (&group.name, &group.manipulators);
        // Markers on a circle in cycle-phase order, radius the leg length; each set's circle
        // stands apart so no two share a position.
        let centre = DVec3::new(3.0 * leg_length * index as f64, leg_length, 0.0);
        let on_circle = |k: usize| {
            let angle = TAU * k as f64 / period;
            centre + leg_length * DVec3::new(angle.cos(), angle.sin(), 0.0)
        };
        let id = setup.set_add_individual(character, name, manipulators.clone(), centre)?;
        setup.set_options(id, options)?;
        for &k in keys {
            // The markers hold the clip's own key poses in both runs; only the path changes.
            let pose = manipulators.iter().map(|m| clip_values[cycle[k]][slot(m)]).collect();
            let outputs = MarkerOutputs::Pose(pose);
            setup.marker_add(id, Marker { position: on_circle(k), outputs })?;
        }
        // The controller passes through the markers at their key frames' times, nothing more;
        // exaggerated, the same path scaled 1.5× about its own mean over the cycle, as the
        // reference scales each pose's deviation from the cycle's mean pose.
        let through = |scale: f64, centre: DVec3| {
            let path = keys
                .iter()
                .map(|&k| ControllerKey::new(k as f64, centre + (on_circle(k) - centre) * scale))
                .collect();
            KeyCurve::new(path, Interpolation::CatmullRom).cyclic(period)
        };
        let natural = through(1.0, DVec3::ZERO);
        let mean = (0..cycle.len()).map(|f| natural.eval(f as f64)).sum::<DVec3>() / period;
        let scale = if exaggerated { EXAGGERATION } else { 1.0 };
        curves.push((id, through(scale, mean)));
    }
    let evaluator = Evaluator::new(character, &setup)?;
    let mut buffers = evaluator.buffers();
    let mut input = evaluator.rest_input();
    let manipulators: Vec<(ManipulatorId, Manipulator)> =
        setup.manipulators().map(|(id, m)| (id, m.clone())).collect();
    let references: Vec<Vec<ManipulatorValue>> = manipulators
        .iter()
        .map(|(id, _)| reference(clip_values, cycle, slot(id), exaggerated))
        .collect();
    let mut original: Vec<Vec<[f64; 6]>> = vec![Vec::new(); manipulators.len()];
    let mut imitated: Vec<Vec<[f64; 6]>> = vec![Vec::new(); manipulators.len()];
    for (k, _) in cycle.iter().enumerate() {
        for (set, curve) in &curves {
            input[evaluator.slot(*set).expect("compiled")] = curve.eval(k as f64);
        }
        evaluator.evaluate(&input, &mut buffers);
        for (i, (id, m)) in manipulators.iter().enumerate() {
            let order = order_of(m);
            let o = references[i][k];
            let near_o = original[i].last().copied();
            original[i].push(channels_of(&o, order, near_o));
            let near_i = imitated[i].last().copied().or(near_o);
            let value = buffers.values[evaluator.manipulator_slot(*id).expect("compiled")];
            imitated[i].push(channels_of(&value, order, near_i));
        }
    }
    let mut channels = Vec::new();
    let mut dense = Vec::new();
    let names = ["tx", "ty", "tz", "rx", "ry", "rz"];
    let (mut mape_sum, mut mae_sum, mut count) = (0.0, 0.0, 0);
    for (i, (_, m)) in manipulators.iter().enumerate() {
        for c in 0..6 {
            if !m.mask.has(c) {
                continue;
            }
            let o: Vec<f64> = original[i].iter().map(|v| v[c]).collect();
            let im: Vec<f64> = imitated[i].iter().map(|v| v[c]).collect();
            let (lo, hi) = o
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
            if hi - lo < 1e-9 {
                continue; // a channel the clip never moves says nothing about interpolation
            }
            let (mape, skipped) = if c < 3 {
                let m = position_mape(&o, &im);
                (m.percent, m.skipped)
            } else {
                (angle_mape(&o, &im, BodyPart::from_name(&m.name).ral()).percent, 0)
            };
            let mae = 100.0 * crate::paper::metrics::range_normalised_mae(&o, &im);
            mape_sum += mape;
            mae_sum += mae;
            count += 1;
            let nearest = o.iter().map(|v| v.abs()).fold(f64::INFINITY, f64::min);
            channels.push(ChannelResult {
                manipulator: m.name.clone(),
                channel: names[c],
                mape_percent: mape,
                skipped,
                mae_percent: mae,
                near_zero: c < 3 && nearest < NEAR_ZERO * (hi - lo),
            });
            let scale = if c < 3 { 1.0 } else { 180.0 / PI };
            dense.push(ChannelCurve {
                channel: format!("{}.{}", m.name, names[c]),
                clip: o.iter().map(|v| v * scale).collect(),
                imitation: im.iter().map(|v| v * scale).collect(),
            });
        }
    }
    let n = count.max(1) as f64;
    let result = VariantResult {
        kernel: "",
        tail: false,
        exaggerated,
        table2: Table2::of(&channels),
        channels,
        mean_mape: mape_sum / n,
        mean_mae_percent: mae_sum / n,
    };
    Ok((result, dense))
}

/// The reference values of manipulator `slot` over the cycle: the clip's, or exaggerated —
/// each deviation from the cycle mean scaled by [`EXAGGERATION`] (translation per axis,
/// rotation in the log map about the cycle's mean rotation).
fn reference(
    clip: &[Vec<ManipulatorValue>],
    cycle: &[usize],
    slot: usize,
    exaggerated: bool,
) -> Vec<ManipulatorValue> {
    let values: Vec<ManipulatorValue> = cycle.iter().map(|&f| clip[f][slot]).collect();
    if !exaggerated {
        return values;
    }
    let mean_t = values.iter().map(|v| v.translation).sum::<DVec3>() / values.len() as f64;
    let rotations: Vec<DQuat> = values.iter().map(|v| v.rotation).collect();
    let mean_r = crate::rotation::chordal_mean(&rotations).rotation;
    values
        .iter()
        .map(|value| {
            let log = esk_rig::quat_log(mean_r.inverse() * value.rotation);
            ManipulatorValue {
                translation: mean_t + (value.translation - mean_t) * EXAGGERATION,
                rotation: mean_r * esk_rig::quat_exp(log * EXAGGERATION),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A triangle wave over a 40-frame cycle: up from −1 at frame 30 to 1 at frame 10 (through
    /// the wrap), down again — its two corners are its keys.
    fn triangle() -> Vec<Vec<f64>> {
        (0..40)
            .map(|f: i32| {
                let from_peak = (f - 10).rem_euclid(40);
                let v = if from_peak <= 20 {
                    1.0 - from_peak as f64 / 10.0
                } else {
                    -3.0 + from_peak as f64 / 10.0
                };
                vec![v]
            })
            .collect()
    }

    #[test]
    fn simplify_keys_the_corners_of_a_piecewise_straight_cycle_and_stops() {
        assert_eq!(
            simplify_keys(&triangle(), 6, None),
            [10, 30],
            "the corners, nothing in between"
        );
        // A bump on the way down: the third key is there.
        let mut bumped = triangle();
        bumped[20][0] += 0.5;
        assert_eq!(simplify_keys(&bumped, 3, None), [10, 20, 30]);
        // Keys stay apart (10 of 40 frames: 2 frames, half an even share): a notch beside a
        // corner is not keyed next to it.
        let mut notched = triangle();
        notched[11][0] -= 0.3;
        let keys = simplify_keys(&notched, 10, None);
        assert!(keys.contains(&10) && !keys.contains(&11), "{keys:?}");
        for (a, b) in keys.iter().zip(keys.iter().skip(1)) {
            assert!(b - a >= 2, "{keys:?}");
        }
        assert!(simplify_keys(&[], 4, None).is_empty());
    }

    #[test]
    fn relative_keys_go_where_eq_9_divides_by_little() {
        // One manipulator whose x runs a sine over 40 frames: extremes at 10 and 30, zero at 0
        // and 20; its other channels still.
        let poses: Vec<Vec<f64>> = (0..40)
            .map(|f| {
                let x = (TAU * f as f64 / 40.0).sin();
                vec![x, 0.0, 0.0, 0.0, 0.0, 0.0]
            })
            .collect();
        let plain = simplify_keys(&poses, 2, None);
        assert!(plain == [10, 30], "{plain:?}");
        // Relative: after an extreme, a crossing — the straight run from the extreme back to
        // itself misses it by 1, over a floor of 5 % of the range 2 (weight 10), where the
        // other extreme is missed by 2 over its own size 1.
        let weights = metric_weights(&poses, &[PI / 2.0]);
        assert!((weights[0][0] - 10.0).abs() < 1e-9 && (weights[10][0] - 1.0).abs() < 1e-9);
        assert!((weights[0][3] - 2.0 / PI).abs() < 1e-12, "an angle over its limit π/2");
        let relative = simplify_keys(&poses, 2, Some(&weights));
        assert!(relative.contains(&0) || relative.contains(&20), "{relative:?}");
    }
}
