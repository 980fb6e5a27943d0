//! [`ProgramData`] checked and compiled into a [`Program`]: interpolants rebuilt, the rig solve's
//! schedule derived (which joints forward kinematics composes before IK, which model rotations
//! the solves share), every index and size checked with the JSON path of what is wrong.

use alloc::format;
use alloc::string::{String, ToString};
use alloc::vec;
use alloc::vec::Vec;
use core::ops::Range;

use esk_rbf::Rbf;
use esk_rig::{JointId, Skeleton, SkeletonBuilder};
use glam::DVec3;

use crate::data::{
    BankData, Channel, IkData, MAJOR_VERSION, ManipulatorData, ManipulatorKindData,
    ManipulatorValue, OutputsData, PoleData, ProgramData, RotationOutput, SetData, SpaceAxes,
};

/// Data that does not make a program, with the JSON path of the first thing wrong (relative to
/// the extension object).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormatError {
    /// Where, e.g. `sets[2].rbf.coefficients`.
    pub path: String,
    /// What is wrong there.
    pub problem: String,
}

impl core::fmt::Display for FormatError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: {}", self.path, self.problem)
    }
}

impl core::error::Error for FormatError {}

fn bad<T>(path: impl Into<String>, problem: impl Into<String>) -> Result<T, FormatError> {
    Err(FormatError { path: path.into(), problem: problem.into() })
}

#[derive(Debug, Clone)]
pub(crate) enum CompiledPole {
    InSpace(DVec3),
    Locator { slot: usize, parent: Option<JointId>, axes: SpaceAxes },
    None,
}

/// A curve manipulator's solve: its control points' locators and frames.
#[derive(Debug, Clone)]
pub(crate) struct CompiledCurve {
    /// Per control point: the locator's slot, its parent joint and axes.
    pub(crate) points: Vec<(usize, Option<JointId>, SpaceAxes)>,
    pub(crate) stretch: bool,
    /// This curve's slice of the buffers' `curve_points` (model-space control points).
    pub(crate) buffer: Range<usize>,
}

/// Where an IK solve gets a joint's model rotation.
#[derive(Debug, Clone, Copy)]
pub(crate) enum RotationSource {
    /// The model root's parent space.
    Identity,
    /// Decomposed once per evaluation, before the solves, into the buffers' `rotations`:
    /// joints outside every IK subtree, which no solve moves.
    Shared(usize),
    /// Decomposed when needed: a chain solved earlier may have moved the joint.
    Fresh(JointId),
}

#[derive(Debug, Clone)]
pub(crate) struct CompiledIk {
    pub(crate) slot: usize,
    pub(crate) chain: Vec<JointId>,
    /// Chain joints' rest positions in the chain parent's frame: the solvers' starting pose.
    pub(crate) rest_in_parent: Vec<DVec3>,
    pub(crate) space: Option<JointId>,
    pub(crate) space_rotation: RotationSource,
    pub(crate) parent_rotation: RotationSource,
    pub(crate) pole: CompiledPole,
    pub(crate) softness: f64,
    /// This chain's slice of the buffers' `ik_points`.
    pub(crate) points: Range<usize>,
    /// Joints below the chain's first joint that are not in the chain, as ranges: composed
    /// after the solve.
    pub(crate) followers: Vec<Range<usize>>,
    /// A curve manipulator's chain is laid along its curve instead (the IK fields above then
    /// hold no pole, no softness and the model frame).
    pub(crate) curve: Option<CompiledCurve>,
}

#[derive(Debug, Clone)]
pub(crate) struct CompiledSet {
    /// `None` when nothing varies across markers (or there are none).
    pub(crate) rbf: Option<Rbf>,
    /// False for a set without markers: its outputs are left unchanged.
    pub(crate) active: bool,
    pub(crate) outputs: OutputsData,
}

/// A compiled setup: immutable, shareable across a crowd, evaluated over caller-owned
/// [`crate::Buffers`].
#[derive(Debug, Clone)]
pub struct Program {
    pub(crate) skeleton: Skeleton,
    pub(crate) nodes: Vec<Option<usize>>,
    pub(crate) set_names: Vec<String>,
    pub(crate) controller_names: Vec<String>,
    pub(crate) set_banks: Vec<usize>,
    pub(crate) frames: Vec<Option<JointId>>,
    pub(crate) parents: Vec<Option<usize>>,
    pub(crate) rest_controllers: Vec<DVec3>,
    pub(crate) sets: Vec<CompiledSet>,
    pub(crate) bank_names: Vec<String>,
    /// Per bank, its set slots in evaluation order.
    pub(crate) orders: Vec<Vec<usize>>,
    pub(crate) manipulators: Vec<ManipulatorData>,
    pub(crate) base_values: Vec<ManipulatorValue>,
    pub(crate) joints: Vec<(usize, JointId)>,
    /// In solve order: parents' chains first.
    pub(crate) ik: Vec<CompiledIk>,
    /// Joint ranges composed before IK (everything outside IK subtrees).
    pub(crate) fk_before_ik: Vec<Range<usize>>,
    /// Joints whose model rotations the solves share ([`RotationSource::Shared`]).
    pub(crate) shared_rotation_joints: Vec<JointId>,
    pub(crate) max_channels: usize,
    pub(crate) ik_points_len: usize,
    pub(crate) curve_points_len: usize,
    /// Whether the lanes evaluator can run its lanes together (else lane by lane).
    pub(crate) lanes_rig: bool,
}

impl Program {
    /// Checks `data` and compiles it.
    pub fn from_data(data: &ProgramData) -> Result<Self, FormatError> {
        check_version(&data.version)?;
        let skeleton = skeleton(data)?;
        let joints = skeleton.len();
        let joint = |path: String, index: usize| {
            if index < joints {
                Ok(JointId(index as u32))
            } else {
                bad(path, format!("joint {index} is not below {joints} joints"))
            }
        };
        let manipulators = data.manipulators.len();
        let mut names: Vec<&str> = Vec::new();
        let mut joint_manipulators = Vec::new();
        let mut ik = Vec::new();
        let mut ik_points_len = 0;
        let mut curve_points_len = 0;
        for (slot, m) in data.manipulators.iter().enumerate() {
            let path = format!("manipulators[{slot}]");
            if names.contains(&m.name.as_str()) {
                return bad(format!("{path}.name"), format!("{:?} is used twice", m.name));
            }
            names.push(&m.name);
            check_value(&format!("{path}.rest"), &m.rest)?;
            match &m.kind {
                ManipulatorKindData::Joint { joint: j } => {
                    joint_manipulators.push((slot, joint(format!("{path}.kind.joint"), *j)?));
                }
                ManipulatorKindData::Locator => {}
                ManipulatorKindData::Ik(handle) => {
                    let compiled = compile_ik(&format!("{path}.kind.ik"), slot, handle, data)?;
                    let chain_len = compiled.chain.len();
                    ik.push(CompiledIk {
                        points: ik_points_len..ik_points_len + chain_len,
                        ..compiled
                    });
                    ik_points_len += chain_len;
                }
                ManipulatorKindData::Curve(curve) => {
                    let path = format!("{path}.kind.curve");
                    let mut compiled = compile_curve(&path, slot, curve, data)?;
                    let chain_len = compiled.chain.len();
                    compiled.points = ik_points_len..ik_points_len + chain_len;
                    ik_points_len += chain_len;
                    if let Some(c) = &mut compiled.curve {
                        c.buffer = curve_points_len..curve_points_len + c.points.len();
                        curve_points_len += c.points.len();
                    }
                    ik.push(compiled);
                }
            }
        }
        let set_count = data.sets.len();
        let mut sets = Vec::with_capacity(set_count);
        let mut set_names: Vec<String> = Vec::new();
        let mut controller_names: Vec<String> = Vec::new();
        let mut max_channels = 0;
        for (i, set) in data.sets.iter().enumerate() {
            let path = format!("sets[{i}]");
            if set_names.contains(&set.name) {
                return bad(format!("{path}.name"), format!("{:?} is used twice", set.name));
            }
            set_names.push(set.name.clone());
            if controller_names.contains(&set.controller) {
                let problem = format!("{:?} is used twice", set.controller);
                return bad(format!("{path}.controller"), problem);
            }
            controller_names.push(set.controller.clone());
            if let Some(p) = set.parent
                && p >= set_count
            {
                return bad(format!("{path}.parent"), format!("{p} is not below {set_count} sets"));
            }
            if set.bank >= data.banks.len() {
                let problem = format!("{} is not below {} banks", set.bank, data.banks.len());
                return bad(format!("{path}.bank"), problem);
            }
            if let Some(f) = set.frame {
                joint(format!("{path}.frame"), f)?;
            }
            if !set.rest.is_finite() {
                return bad(format!("{path}.rest"), "is not finite");
            }
            let compiled = compile_set(&path, set, manipulators, set_count)?;
            max_channels = max_channels.max(compiled.rbf.as_ref().map_or(0, Rbf::channels));
            sets.push(compiled);
        }
        let orders = check_banks(data)?;
        let mut program = Self {
            nodes: data.joints.iter().map(|j| j.node).collect(),
            set_names,
            controller_names,
            set_banks: data.sets.iter().map(|s| s.bank).collect(),
            frames: data.sets.iter().map(|s| s.frame.map(|f| JointId(f as u32))).collect(),
            parents: data.sets.iter().map(|s| s.parent).collect(),
            rest_controllers: data.sets.iter().map(|s| s.rest).collect(),
            sets,
            bank_names: data.banks.iter().map(|b| b.name.clone()).collect(),
            orders,
            manipulators: data.manipulators.clone(),
            base_values: data.manipulators.iter().map(|m| m.rest).collect(),
            joints: joint_manipulators,
            ik,
            fk_before_ik: Vec::new(),
            shared_rotation_joints: Vec::new(),
            max_channels,
            ik_points_len,
            curve_points_len,
            lanes_rig: true,
            skeleton,
        };
        program.schedule_rig();
        Ok(program)
    }

    /// The program as data, exactly: [`Self::from_data`] gives it back bit for bit.
    pub fn data(&self) -> ProgramData {
        let joints = self
            .skeleton
            .joints()
            .map(|j| crate::data::JointData {
                name: self.skeleton.name(j).to_string(),
                node: self.nodes[j.index()],
                parent: self.skeleton.parent(j).map(JointId::index),
                rest: self.skeleton.rest()[j.index()],
            })
            .collect();
        let sets = (0..self.sets.len())
            .map(|i| SetData {
                name: self.set_names[i].clone(),
                controller: self.controller_names[i].clone(),
                parent: self.parents[i],
                bank: self.set_banks[i],
                frame: self.frames[i].map(JointId::index),
                rest: self.rest_controllers[i],
                active: self.sets[i].active,
                rbf: self.sets[i].rbf.as_ref().map(Rbf::data),
                outputs: self.sets[i].outputs.clone(),
            })
            .collect();
        let banks = self
            .bank_names
            .iter()
            .zip(&self.orders)
            .map(|(name, order)| BankData { name: name.clone(), order: order.clone() })
            .collect();
        ProgramData {
            version: crate::data::VERSION.into(),
            joints,
            manipulators: self.manipulators.clone(),
            sets,
            banks,
        }
    }

    /// Replaces set `slot`'s interpolant, outputs and controller rest (its markers or options
    /// changed; the structure did not), checked as [`Self::from_data`] checks a set.
    ///
    /// # Panics
    /// If `slot` is not below [`Self::sets`].
    pub fn replace_set(&mut self, slot: usize, set: &SetData) -> Result<(), FormatError> {
        let path = format!("sets[{slot}]");
        if !set.rest.is_finite() {
            return bad(format!("{path}.rest"), "is not finite");
        }
        let compiled = compile_set(&path, set, self.manipulators.len(), self.sets.len())?;
        self.max_channels = self.max_channels.max(compiled.rbf.as_ref().map_or(0, Rbf::channels));
        self.sets[slot] = compiled;
        self.rest_controllers[slot] = set.rest;
        Ok(())
    }

    /// Sets the glTF node each joint poses (the writer knows them; `None` outside a file).
    pub fn set_nodes(&mut self, nodes: Vec<Option<usize>>) {
        assert_eq!(nodes.len(), self.skeleton.len(), "one node per joint");
        self.nodes = nodes;
    }

    /// Orders the IK solves (parents' chains first, so a chain hanging below another sees its
    /// solved pose) and derives what each composes and shares.
    fn schedule_rig(&mut self) {
        let skeleton = &self.skeleton;
        // Curves and the longest chains go lane by lane through the scalar path.
        self.lanes_rig = self
            .ik
            .iter()
            .all(|ik| ik.curve.is_none() && ik.chain.len() <= esk_rig::lanes::MAX_CHAIN_BONES + 1);
        self.ik.sort_by_key(|ik| ik.chain[0]);
        // Forward kinematics before IK covers only joints outside every IK subtree; the
        // solvers recompose their subtrees.
        let mut in_ik = vec![false; skeleton.len()];
        for ik in &self.ik {
            skeleton.subtree(ik.chain[0]).for_each(|j| in_ik[j] = true);
        }
        self.fk_before_ik = runs(skeleton.len(), |j| !in_ik[j]);
        let shared = &mut self.shared_rotation_joints;
        let mut source = |joint: Option<JointId>| match joint {
            None => RotationSource::Identity,
            Some(j) if in_ik[j.index()] => RotationSource::Fresh(j),
            Some(j) => {
                RotationSource::Shared(shared.iter().position(|s| *s == j).unwrap_or_else(|| {
                    shared.push(j);
                    shared.len() - 1
                }))
            }
        };
        for ik in &mut self.ik {
            // Model axes (marked by `space_rotation` Identity at compile) stay identity.
            if let RotationSource::Fresh(space) = ik.space_rotation {
                ik.space_rotation = source(Some(space));
            }
            ik.parent_rotation = source(skeleton.parent(ik.chain[0]));
            let subtree = skeleton.subtree(ik.chain[0]);
            let offset = subtree.start;
            let mut follows = vec![true; subtree.len()];
            ik.chain.iter().for_each(|c| follows[c.index() - offset] = false);
            ik.followers = runs(follows.len(), |j| follows[j])
                .into_iter()
                .map(|r| r.start + offset..r.end + offset)
                .collect();
        }
    }

    /// The skeleton this program poses.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The glTF node of each joint, where the file named one.
    pub fn nodes(&self) -> &[Option<usize>] {
        &self.nodes
    }

    /// How many sets (controllers) there are: the length of an input.
    pub fn sets(&self) -> usize {
        self.sets.len()
    }

    /// The name of the set in `slot`.
    pub fn set_name(&self, slot: usize) -> &str {
        &self.set_names[slot]
    }

    /// The slot of the set named `name`.
    pub fn set_slot(&self, name: &str) -> Option<usize> {
        self.set_names.iter().position(|n| n == name)
    }

    /// The name of the controller in `slot`.
    pub fn controller_name(&self, slot: usize) -> &str {
        &self.controller_names[slot]
    }

    /// The slot of the controller named `name` (an input's index).
    pub fn controller_slot(&self, name: &str) -> Option<usize> {
        self.controller_names.iter().position(|n| n == name)
    }

    /// Whether the set in `slot` is performed directly (no synchronizing set drives it).
    pub fn is_top(&self, slot: usize) -> bool {
        self.parents[slot].is_none()
    }

    /// The synchronizing set driving the set in `slot`.
    pub fn parent(&self, slot: usize) -> Option<usize> {
        self.parents[slot]
    }

    /// The bank index of the set in `slot`.
    pub fn bank_of(&self, slot: usize) -> usize {
        self.set_banks[slot]
    }

    /// The joint whose rigid frame the set in `slot` lives in (`None`: model space).
    pub fn frame(&self, slot: usize) -> Option<JointId> {
        self.frames[slot]
    }

    /// The controller rest positions, in each set's frame.
    pub fn rest_controllers(&self) -> &[DVec3] {
        &self.rest_controllers
    }

    /// How many banks there are (at least one).
    pub fn banks(&self) -> usize {
        self.orders.len()
    }

    /// The name of bank index `bank`.
    pub fn bank_name(&self, bank: usize) -> &str {
        &self.bank_names[bank]
    }

    /// The manipulators.
    pub fn manipulators(&self) -> &[ManipulatorData] {
        &self.manipulators
    }

    /// IK handle manipulator slots, in solve order (matching [`crate::Buffers::ik`]).
    pub fn ik_handles(&self) -> impl Iterator<Item = usize> + '_ {
        self.ik.iter().map(|ik| ik.slot)
    }

    /// The end joint of the IK handle in manipulator slot `slot`.
    pub fn ik_end(&self, slot: usize) -> Option<JointId> {
        self.ik.iter().find(|ik| ik.slot == slot).and_then(|ik| ik.chain.last().copied())
    }

    /// The input that leaves every controller at rest: top controllers at their resting
    /// positions, driven controllers with zero offset.
    pub fn rest_input(&self) -> Vec<DVec3> {
        (0..self.sets.len())
            .map(|i| if self.parents[i].is_none() { self.rest_controllers[i] } else { DVec3::ZERO })
            .collect()
    }
}

fn check_version(version: &str) -> Result<(), FormatError> {
    let major = version.split('.').next().and_then(|m| m.parse::<u32>().ok());
    let minor_ok = version.split('.').nth(1).is_some_and(|m| m.parse::<u32>().is_ok());
    match major {
        Some(MAJOR_VERSION) if minor_ok && version.split('.').count() == 2 => Ok(()),
        Some(m) if minor_ok => {
            bad("version", format!("major version {m} is not {MAJOR_VERSION}, the one read here"))
        }
        _ => bad("version", format!("{version:?} is not \"major.minor\"")),
    }
}

fn skeleton(data: &ProgramData) -> Result<Skeleton, FormatError> {
    if data.joints.is_empty() {
        return bad("joints", "no joints");
    }
    let mut builder = SkeletonBuilder::new();
    for (i, j) in data.joints.iter().enumerate() {
        if let Some(p) = j.parent
            && p >= i
        {
            return bad(format!("joints[{i}].parent"), format!("{p} is not below {i}"));
        }
        if !j.rest.is_finite() {
            return bad(format!("joints[{i}].rest"), "is not finite");
        }
        let parent = j.parent.map(|p| data.joints[p].name.as_str());
        builder.joint(&j.name, parent, j.rest);
    }
    let skeleton = builder
        .build()
        .map_err(|e| FormatError { path: "joints".into(), problem: e.to_string() })?;
    // The builder orders depth first; a file in another parent-first order is refused.
    for (i, j) in data.joints.iter().enumerate() {
        if skeleton.find(&j.name) != Some(JointId(i as u32)) {
            return bad(format!("joints[{i}]"), "joints are not in depth-first order");
        }
    }
    Ok(skeleton)
}

fn check_value(path: &str, value: &ManipulatorValue) -> Result<(), FormatError> {
    if !(value.translation.is_finite() && value.rotation.is_finite()) {
        return bad(path, "is not finite");
    }
    if (value.rotation.length() - 1.0).abs() > 1e-6 {
        return bad(format!("{path}.rotation"), "is not a unit quaternion");
    }
    Ok(())
}

fn compile_ik(
    path: &str,
    slot: usize,
    handle: &IkData,
    data: &ProgramData,
) -> Result<CompiledIk, FormatError> {
    let joints = data.joints.len();
    let in_range = |field: &str, j: usize| {
        if j < joints {
            Ok(JointId(j as u32))
        } else {
            bad(format!("{path}.{field}"), format!("joint {j} is not below {joints} joints"))
        }
    };
    let chain = check_chain(path, &handle.chain, data)?;
    if handle.rest_in_parent.len() != chain.len()
        || handle.rest_in_parent.iter().any(|p| !p.is_finite())
    {
        let problem = format!(
            "{} finite points for {} chain joints",
            handle.rest_in_parent.len(),
            chain.len()
        );
        return bad(format!("{path}.rest_in_parent"), problem);
    }
    let space = handle.space.map(|s| in_range("space", s)).transpose()?;
    if !(handle.softness.is_finite() && (0.0..1.0).contains(&handle.softness)) {
        return bad(format!("{path}.softness"), format!("{} is not in [0, 1)", handle.softness));
    }
    let pole = match handle.pole {
        PoleData::None => CompiledPole::None,
        PoleData::InSpace(p) if p.is_finite() => CompiledPole::InSpace(p),
        PoleData::InSpace(_) => return bad(format!("{path}.pole.in_space"), "is not finite"),
        PoleData::Locator { manipulator, parent, axes } => {
            let is_locator = data
                .manipulators
                .get(manipulator)
                .is_some_and(|m| m.kind == ManipulatorKindData::Locator);
            if !is_locator {
                let problem = format!("{manipulator} is not a locator manipulator");
                return bad(format!("{path}.pole.locator.manipulator"), problem);
            }
            let parent = parent.map(|p| in_range("pole.locator.parent", p)).transpose()?;
            CompiledPole::Locator { slot: manipulator, parent, axes }
        }
    };
    // Marked for `schedule_rig`: Fresh(space) to be resolved, Identity for model axes.
    let space_rotation = match (handle.axes, space) {
        (SpaceAxes::Joint, Some(s)) => RotationSource::Fresh(s),
        _ => RotationSource::Identity,
    };
    Ok(CompiledIk {
        slot,
        chain,
        rest_in_parent: handle.rest_in_parent.clone(),
        space,
        space_rotation,
        parent_rotation: RotationSource::Identity,
        pole,
        softness: handle.softness,
        points: 0..0,
        followers: Vec::new(),
        curve: None,
    })
}

/// A chain's joints, each the parent of the next, checked at `path.chain`.
fn check_chain(
    path: &str,
    chain: &[usize],
    data: &ProgramData,
) -> Result<Vec<JointId>, FormatError> {
    let joints = data.joints.len();
    if chain.len() < 2 {
        return bad(format!("{path}.chain"), "fewer than two joints");
    }
    let mut ids = Vec::with_capacity(chain.len());
    for (k, &j) in chain.iter().enumerate() {
        if j >= joints {
            return bad(
                format!("{path}.chain[{k}]"),
                format!("joint {j} is not below {joints} joints"),
            );
        }
        if k > 0 && data.joints[j].parent != Some(chain[k - 1]) {
            let problem = format!("joint {j}'s parent is not {}", chain[k - 1]);
            return bad(format!("{path}.chain[{k}]"), problem);
        }
        ids.push(JointId(j as u32));
    }
    Ok(ids)
}

fn compile_curve(
    path: &str,
    slot: usize,
    curve: &crate::data::CurveData,
    data: &ProgramData,
) -> Result<CompiledIk, FormatError> {
    let chain = check_chain(path, &curve.chain, data)?;
    if !(2..=esk_rig::MAX_CURVE_POINTS).contains(&curve.points.len()) {
        let problem = format!(
            "{} control points: a curve takes 2 to {}",
            curve.points.len(),
            esk_rig::MAX_CURVE_POINTS
        );
        return bad(format!("{path}.points"), problem);
    }
    let mut points = Vec::with_capacity(curve.points.len());
    for (k, point) in curve.points.iter().enumerate() {
        let is_locator = data
            .manipulators
            .get(point.manipulator)
            .is_some_and(|m| m.kind == ManipulatorKindData::Locator);
        if !is_locator {
            let problem = format!("{} is not a locator manipulator", point.manipulator);
            return bad(format!("{path}.points[{k}].manipulator"), problem);
        }
        let parent = match point.parent {
            Some(p) if p >= data.joints.len() => {
                let problem = format!("joint {p} is not below {} joints", data.joints.len());
                return bad(format!("{path}.points[{k}].parent"), problem);
            }
            other => other.map(|p| JointId(p as u32)),
        };
        points.push((point.manipulator, parent, point.axes));
    }
    Ok(CompiledIk {
        slot,
        rest_in_parent: Vec::new(),
        space: None,
        space_rotation: RotationSource::Identity,
        parent_rotation: RotationSource::Identity,
        pole: CompiledPole::None,
        softness: 0.0,
        points: 0..0,
        followers: Vec::new(),
        curve: Some(CompiledCurve { points, stretch: curve.stretch, buffer: 0..0 }),
        chain,
    })
}

fn compile_set(
    path: &str,
    set: &SetData,
    manipulators: usize,
    sets: usize,
) -> Result<CompiledSet, FormatError> {
    let rbf = match &set.rbf {
        Some(data) => Some(Rbf::from_data(data.clone()).map_err(|e| FormatError {
            path: format!("{path}.rbf.{}", e.field),
            problem: e.problem,
        })?),
        None => None,
    };
    let columns = rbf.as_ref().map_or(0, Rbf::channels);
    let check = |path: String, channels: &[Channel]| -> Result<(), FormatError> {
        for (a, channel) in channels.iter().enumerate() {
            match *channel {
                Channel::Free => {}
                Channel::Constant(v) if v.is_finite() => {}
                Channel::Constant(_) => return bad(format!("{path}[{a}]"), "is not finite"),
                Channel::Interpolated(c) if c < columns => {}
                Channel::Interpolated(c) => {
                    let problem = format!("column {c} is not below the interpolant's {columns}");
                    return bad(format!("{path}[{a}]"), problem);
                }
            }
        }
        Ok(())
    };
    match &set.outputs {
        OutputsData::Pose(outputs) => {
            for (o, out) in outputs.iter().enumerate() {
                let path = format!("{path}.outputs.pose[{o}]");
                if out.manipulator >= manipulators {
                    let problem =
                        format!("{} is not below {manipulators} manipulators", out.manipulator);
                    return bad(format!("{path}.manipulator"), problem);
                }
                check(format!("{path}.translation"), &out.translation)?;
                let rotation = format!("{path}.rotation");
                match &out.rotation {
                    RotationOutput::Free => {}
                    RotationOutput::Log { reference, channels } => {
                        if !(reference.is_finite() && (reference.length() - 1.0).abs() <= 1e-6) {
                            return bad(
                                format!("{rotation}.log.reference"),
                                "is not a unit quaternion",
                            );
                        }
                        check(format!("{rotation}.log.channels"), channels)?;
                    }
                    RotationOutput::Quaternion { channels } => {
                        check(format!("{rotation}.quaternion.channels"), channels)?;
                    }
                    RotationOutput::Euler { channels, .. } => {
                        check(format!("{rotation}.euler.channels"), channels)?;
                    }
                }
            }
        }
        OutputsData::Controllers(children) => {
            for (c, child) in children.iter().enumerate() {
                let path = format!("{path}.outputs.controllers[{c}]");
                if child.set >= sets {
                    return bad(
                        format!("{path}.set"),
                        format!("{} is not below {sets} sets", child.set),
                    );
                }
                check(format!("{path}.axes"), &child.axes)?;
            }
        }
    }
    Ok(CompiledSet { rbf, active: set.active, outputs: set.outputs.clone() })
}

/// Every set in its own bank's order once, a synchronizing set before its children.
fn check_banks(data: &ProgramData) -> Result<Vec<Vec<usize>>, FormatError> {
    if data.banks.is_empty() {
        return bad("banks", "no banks");
    }
    let mut position = vec![None; data.sets.len()];
    for (b, bank) in data.banks.iter().enumerate() {
        for (k, &slot) in bank.order.iter().enumerate() {
            let path = format!("banks[{b}].order[{k}]");
            let Some(set) = data.sets.get(slot) else {
                return bad(path, format!("{slot} is not below {} sets", data.sets.len()));
            };
            if set.bank != b {
                return bad(path, format!("set {slot} is in bank {}", set.bank));
            }
            if position[slot].replace(k).is_some() {
                return bad(path, format!("set {slot} is listed twice"));
            }
            if let Some(parent) = set.parent
                && position[parent].is_none()
            {
                return bad(path, format!("set {slot} comes before its parent {parent}"));
            }
        }
    }
    if let Some(slot) = position.iter().position(Option::is_none) {
        return bad(format!("sets[{slot}]"), "is in no bank's order");
    }
    Ok(data.banks.iter().map(|b| b.order.clone()).collect())
}

/// The maximal runs of `0..len` where `keep` holds.
fn runs(len: usize, keep: impl Fn(usize) -> bool) -> Vec<Range<usize>> {
    let mut runs = Vec::new();
    let mut start = None;
    for j in 0..=len {
        match (start, j < len && keep(j)) {
            (None, true) => start = Some(j),
            (Some(s), false) => {
                runs.push(s..j);
                start = None;
            }
            _ => {}
        }
    }
    runs
}
