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
use crate::metrics::{BodyPart, angle_mape, position_mape};
use crate::rotation::unwrap_near;
use crate::setup::{Marker, MarkerOutputs, SetId, SetOptions, Setup};

/// Most key poses per set (the paper's budget).
pub const MAX_KEY_POSES: usize = 6;
/// The exaggeration factor of the second experiment.
pub const EXAGGERATION: f64 = 1.5;

/// Body roles the imitation needs, found by joint name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Role {
    Hips,
    Spine,
    Chest,
    Head,
    LeftUpperLeg,
    LeftLowerLeg,
    LeftFoot,
    RightUpperLeg,
    RightLowerLeg,
    RightFoot,
    LeftUpperArm,
    LeftForearm,
    LeftHand,
    RightUpperArm,
    RightForearm,
    RightHand,
}

impl Role {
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
    #[error("no joint for {role} (looked for {looked}); pass --map {role}=JOINT")]
    MissingRole { role: &'static str, looked: String },
    #[error("--map {0}: no such joint in the clip")]
    BadMap(String),
    #[error("the clip has {frames} frames, too few to find a cycle (need at least {needed})")]
    TooShort { frames: usize, needed: usize },
    #[error("building the imitation setup: {0}")]
    Setup(String),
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
            Some(name) => Some(
                skeleton
                    .find(name)
                    .ok_or_else(|| ImitateError::BadMap(format!("{}={name}", role.key())))?,
            ),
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

/// One imitation set: its name, its manipulators (ids in the setup) and their body parts.
#[derive(Debug, Clone)]
struct ImitationSet {
    name: &'static str,
    manipulators: Vec<ManipulatorId>,
}

/// The clip's manipulator values per frame (what the imitation must reproduce).
fn values_at(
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
            }
        })
        .collect()
}

/// The imitation's manipulators and sets on the clip's skeleton: Spine (hips height and
/// rotation, spine, chest), Legs and Arms (two-bone IK where the chain exists, joint rotations
/// otherwise), Head.
fn build_rig(
    character: &Character,
    roles: &RoleMap,
) -> Result<(Setup, Vec<ImitationSet>), ImitateError> {
    let skeleton = &character.skeleton;
    let mut setup = Setup::new();
    let err = |e: crate::setup::SetupError| ImitateError::Setup(e.to_string());
    let add = |setup: &mut Setup, m: Manipulator| setup.manipulator_add(skeleton, m).map_err(err);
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
     -> Result<Vec<ManipulatorId>, ImitateError> {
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
    ]
    .concat();
    let arms = [
        limb(&mut setup, "l", "arm", [Role::LeftUpperArm, Role::LeftForearm, Role::LeftHand])?,
        limb(&mut setup, "r", "arm", [Role::RightUpperArm, Role::RightForearm, Role::RightHand])?,
    ]
    .concat();
    let mut head = Manipulator::joint(skeleton, joint(Role::Head));
    head.name = "head".into();
    let head_ids = vec![add(&mut setup, head)?];
    let sets = vec![
        ImitationSet { name: "Spine", manipulators: spine_ids },
        ImitationSet { name: "Legs", manipulators: legs },
        ImitationSet { name: "Arms", manipulators: arms },
        ImitationSet { name: "Head", manipulators: head_ids },
    ];
    Ok((setup, sets))
}

/// The cycle: the lag in [0.4 s, 2.5 s] where the legs' pose best repeats, and the start
/// frame in the clip's middle third. A leading T-pose frame (far from every other frame) is
/// skipped.
fn find_cycle(signal: &[Vec<f64>], fps: f64) -> Result<(usize, usize), ImitateError> {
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

/// One variant's figures.
#[derive(Debug, Clone, Serialize)]
pub struct VariantResult {
    pub kernel: &'static str,
    pub tail: bool,
    pub exaggerated: bool,
    /// Per manipulator channel: (manipulator, channel, MAPE %, skipped samples).
    pub channels: Vec<(String, &'static str, f64, usize)>,
    pub mean_mape: f64,
    /// Mean range-normalised MAE over the channels, percent.
    pub mean_mae_percent: f64,
}

/// A channel over the cycle: (name, the clip's values, the imitation's), degrees for angles.
pub type Curve = (String, Vec<f64>, Vec<f64>);

/// Everything `esk imitate` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Imitation {
    pub cycle_start: usize,
    pub cycle_frames: usize,
    pub fps: f64,
    pub leg_length: f64,
    /// Per set: its name, the cycle frames chosen as key poses, and its manipulators.
    pub key_frames: Vec<(&'static str, Vec<usize>)>,
    pub set_manipulators: Vec<(&'static str, Vec<String>)>,
    pub variants: Vec<VariantResult>,
    /// The dense channel curves of the Hardy + tail natural run and the clip (for CSV/plots).
    pub curves: Vec<Curve>,
}

const KERNELS: [(&str, Kernel); 3] =
    [("linear", Kernel::Linear), ("gaussian", Kernel::Gaussian), ("hardy", Kernel::Multiquadric)];

/// Channel values of a manipulator as six numbers: translation and unwrapped Euler angles
/// (radians; the joint's rotate order, XYZ for IK).
fn channels_of(value: &ManipulatorValue, order: EulerOrder, near: Option<[f64; 6]>) -> [f64; 6] {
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

fn order_of(m: &Manipulator) -> EulerOrder {
    match m.kind {
        ManipulatorKind::Joint { rotate_order, .. } => rotate_order,
        _ => EulerOrder::Xyz,
    }
}

/// Imitates the clip `locals[frame][joint]` at `fps` on `character` (whose skeleton the clip
/// animates).
pub fn imitate(
    character: &Character,
    locals: &[Vec<Transform>],
    fps: f64,
    roles: &RoleMap,
) -> Result<Imitation, ImitateError> {
    let skeleton = &character.skeleton;
    let (setup0, sets) = build_rig(character, roles)?;
    let leg_length = {
        let r = &character.rest_model;
        let p = |role: Role| r[roles[&role].index()].translation;
        p(Role::LeftUpperLeg).distance(p(Role::LeftLowerLeg))
            + p(Role::LeftLowerLeg).distance(p(Role::LeftFoot))
    };
    let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
    let all_ids: Vec<ManipulatorId> = setup0.manipulators().map(|(id, _)| id).collect();
    let clip_values: Vec<Vec<ManipulatorValue>> = locals
        .iter()
        .map(|frame| {
            local_to_model(skeleton, frame, &mut model);
            values_at(&setup0, &all_ids, &model, frame)
        })
        .collect();
    // The cycle from the leg channels (feet in hips space, or leg joint rotations).
    let leg_ids = &sets[1].manipulators;
    let signal: Vec<Vec<f64>> = clip_values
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
        .collect();
    let (start, period) = find_cycle(&signal, fps)?;
    let cycle: Vec<usize> = (start..start + period).collect();

    // Key poses per set: farthest-point sampling in the set's (normalised) pose space.
    let slot = |id: &ManipulatorId| all_ids.iter().position(|i| i == id).expect("listed");
    let pose_vector = |f: usize, ids: &[ManipulatorId]| -> Vec<f64> {
        ids.iter()
            .flat_map(|id| {
                let v = clip_values[f][slot(id)];
                let t = v.translation / leg_length;
                let r = esk_rig::quat_log(v.rotation);
                [t.x, t.y, t.z, r.x, r.y, r.z]
            })
            .collect()
    };
    let mut key_frames = Vec::new();
    for set in &sets {
        let vectors: Vec<Vec<f64>> =
            cycle.iter().map(|&f| pose_vector(f, &set.manipulators)).collect();
        let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
        let mut chosen = vec![0usize];
        while chosen.len() < MAX_KEY_POSES {
            let (far, gap) = (0..vectors.len())
                .map(|i| {
                    (
                        i,
                        chosen
                            .iter()
                            .map(|&c| d(&vectors[i], &vectors[c]))
                            .fold(f64::INFINITY, f64::min),
                    )
                })
                .fold((0, 0.0), |best, e| if e.1 > best.1 { e } else { best });
            if gap <= 1e-12 {
                break;
            }
            chosen.push(far);
        }
        chosen.sort_unstable();
        key_frames.push((set.name, chosen));
    }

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
                let run = run_variant(
                    character,
                    &setup0,
                    &sets,
                    &key_frames,
                    &clip_values,
                    &all_ids,
                    &cycle,
                    options,
                    leg_length,
                    exaggerated,
                )?;
                let (result, dense) = run;
                if !exaggerated && kernel_name == "hardy" && tail {
                    curves = dense;
                }
                variants.push(VariantResult { kernel: kernel_name, tail, exaggerated, ..result });
            }
        }
    }
    let set_manipulators = sets
        .iter()
        .map(|set| {
            let names = set
                .manipulators
                .iter()
                .map(|id| setup0.manipulator(*id).map(|m| m.name.clone()).unwrap_or_default())
                .collect();
            (set.name, names)
        })
        .collect();
    Ok(Imitation {
        cycle_start: start,
        cycle_frames: period,
        fps,
        leg_length,
        key_frames,
        set_manipulators,
        variants,
        curves,
    })
}

#[allow(clippy::too_many_arguments)]
fn run_variant(
    character: &Character,
    setup0: &Setup,
    sets: &[ImitationSet],
    key_frames: &[(&'static str, Vec<usize>)],
    clip_values: &[Vec<ManipulatorValue>],
    all_ids: &[ManipulatorId],
    cycle: &[usize],
    options: SetOptions,
    leg_length: f64,
    exaggerated: bool,
) -> Result<(VariantResult, Vec<Curve>), ImitateError> {
    let period = cycle.len() as f64;
    let slot = |id: &ManipulatorId| all_ids.iter().position(|i| i == id).expect("listed");
    let mut setup = setup0.clone();
    let mut curves: Vec<(SetId, KeyCurve)> = Vec::new();
    let err = |e: crate::setup::SetupError| ImitateError::Setup(e.to_string());
    for (index, (set, (_, keys))) in sets.iter().zip(key_frames).enumerate() {
        // Markers on a circle in cycle-phase order, radius the leg length; each set's circle
        // stands apart so no two share a position.
        let centre = DVec3::new(3.0 * leg_length * index as f64, leg_length, 0.0);
        let on_circle = |k: usize| {
            let angle = TAU * k as f64 / period;
            centre + leg_length * DVec3::new(angle.cos(), angle.sin(), 0.0)
        };
        let id = setup
            .set_add_individual(character, set.name, set.manipulators.clone(), centre)
            .map_err(err)?;
        setup.set_options(id, options).map_err(err)?;
        for &k in keys {
            // The markers hold the clip's own key poses in both runs; only the path changes.
            let pose = set.manipulators.iter().map(|m| clip_values[cycle[k]][slot(m)]).collect();
            setup
                .marker_add(
                    id,
                    Marker { position: on_circle(k), outputs: MarkerOutputs::Pose(pose) },
                )
                .map_err(err)?;
        }
        // The controller passes through the markers at their key frames' times, nothing more;
        // exaggerated, the same path scaled about the markers' centroid.
        let centroid = keys.iter().map(|&k| on_circle(k)).sum::<DVec3>() / keys.len() as f64;
        let scale = if exaggerated { EXAGGERATION } else { 1.0 };
        let path = keys
            .iter()
            .map(|&k| ControllerKey::new(k as f64, centroid + (on_circle(k) - centroid) * scale))
            .collect();
        curves.push((id, KeyCurve::new(path, Interpolation::CatmullRom).cyclic(period)));
    }
    let evaluator =
        Evaluator::new(character, &setup).map_err(|e| ImitateError::Setup(e.to_string()))?;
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
            mape_sum += mape;
            mae_sum += 100.0 * crate::metrics::range_normalised_mae(&o, &im);
            count += 1;
            channels.push((m.name.clone(), names[c], mape, skipped));
            let scale = if c < 3 { 1.0 } else { 180.0 / PI };
            dense.push((
                format!("{}.{}", m.name, names[c]),
                o.iter().map(|v| v * scale).collect(),
                im.iter().map(|v| v * scale).collect(),
            ));
        }
    }
    let n = count.max(1) as f64;
    let result = VariantResult {
        kernel: "",
        tail: false,
        exaggerated,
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
