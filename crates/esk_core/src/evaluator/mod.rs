//! The compiled runtime form of a setup and the cascade of Eq. 5 over caller-owned buffers:
//! top controllers → synchronizing sets → individual sets → rig solve → model-space joints.

use esk_rbf::{FitError, FitReport, Rbf, try_fit};
use esk_rig::{
    EulerOrder, FabrikOptions, IkGoal, IkReport, JointId, Skeleton, Transform,
    local_to_model_range, rigid, rotation_of, solve_chain, solve_two_bone,
};
use glam::{DAffine3, DQuat, DVec3};

use crate::character::Character;
use crate::manipulator::{
    ChannelMask, IkHandle, ManipulatorId, ManipulatorKind, ManipulatorValue, Pole, SpaceAxes,
};
use crate::rotation::{
    BRANCH_CUT_MARGIN, RotationMode, chordal_mean, from_log, to_log, unwrapped_euler,
};
use crate::setup::{BankId, Frame, MarkerOutputs, SetId, SetKind, Setup, SetupError, SpatialSet};

mod lanes;
pub use lanes::{LANES, LaneBuffers, LaneValue};

/// Where one output scalar comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Channel {
    /// Not driven by the set: the base value stays.
    Free,
    /// Equal at every marker: copied, never interpolated.
    Constant(f64),
    /// Column of the set's interpolant.
    Interpolated(usize),
}

impl Channel {
    #[inline]
    fn read(self, channels: &[f64], base: f64) -> f64 {
        match self {
            Self::Free => base,
            Self::Constant(v) => v,
            Self::Interpolated(c) => channels[c],
        }
    }
}

#[derive(Debug, Clone)]
enum RotationOutput {
    Free,
    Log { reference: DQuat, channels: [Channel; 3] },
    Quaternion { channels: [Channel; 4] },
    Euler { order: EulerOrder, channels: [Channel; 3] },
}

#[derive(Debug, Clone)]
struct ManipulatorOutput {
    slot: usize,
    translation: [Channel; 3],
    rotation: RotationOutput,
}

#[derive(Debug, Clone)]
enum Outputs {
    Pose(Vec<ManipulatorOutput>),
    Controllers(Vec<(usize, [Channel; 3])>),
}

#[derive(Debug, Clone)]
struct CompiledSet {
    /// `None` when nothing varies across markers (or there are none).
    rbf: Option<Rbf>,
    /// False for a set without markers: its outputs are left unchanged.
    active: bool,
    outputs: Outputs,
}

/// How a set's solve went, for the user.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SetReport {
    /// Number of markers.
    pub markers: usize,
    /// Channels interpolated by the RBF.
    pub interpolated_channels: usize,
    /// Channels copied because every marker has the same value.
    pub constant_channels: usize,
    /// The RBF fit's conditioning report, when there is an interpolant.
    pub fit: Option<FitReport>,
    /// Manipulators whose rotations neared the log map's branch cut and were blended as
    /// hemisphere-aligned quaternions instead.
    pub quaternion_fallback: Vec<String>,
    /// Manipulators whose marker rotations spread too evenly for a chordal mean (medoid used).
    pub medoid_reference: Vec<String>,
}

#[derive(Debug, Clone)]
enum CompiledPole {
    InSpace(DVec3),
    Locator { slot: usize, parent: Option<JointId> },
    None,
}

/// Where an IK solve gets a joint's model rotation.
#[derive(Debug, Clone, Copy)]
enum RotationSource {
    /// The model root's parent space.
    Identity,
    /// Decomposed once per evaluation, before the solves, into `EvalBuffers::rotations`:
    /// joints outside every IK subtree, which no solve moves.
    Shared(usize),
    /// Decomposed when needed: a chain solved earlier may have moved the joint.
    Fresh(JointId),
}

#[derive(Debug, Clone)]
struct CompiledIk {
    slot: usize,
    chain: Vec<JointId>,
    /// Chain joints' rest positions in the chain parent's frame: the solvers' starting pose.
    rest_in_parent: Vec<DVec3>,
    space: Option<JointId>,
    axes: SpaceAxes,
    space_rotation: RotationSource,
    parent_rotation: RotationSource,
    pole: CompiledPole,
    softness: f64,
    /// This chain's slice of [`EvalBuffers::ik_points`].
    points: std::ops::Range<usize>,
    /// Joints below the chain's first joint that are not in the chain, as ranges: composed
    /// after the solve.
    followers: Vec<std::ops::Range<usize>>,
}

/// Why a setup could not be compiled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompileError {
    /// The setup is not valid.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// A set's interpolant could not be fitted.
    #[error("set {set:?}: {error}")]
    Fit {
        /// The set's controller name.
        set: String,
        /// Why its interpolant could not be fitted.
        error: FitError,
    },
}

/// A setup compiled against a character: immutable and shareable across a crowd.
#[derive(Debug, Clone)]
pub struct Evaluator {
    skeleton: Skeleton,
    set_ids: Vec<SetId>,
    /// Bank ids by bank index (the setup's order).
    bank_ids: Vec<BankId>,
    /// Each set slot's bank index.
    set_banks: Vec<usize>,
    /// Per bank index, its set slots in evaluation order.
    orders: Vec<Vec<usize>>,
    parents: Vec<Option<usize>>,
    frames: Vec<Frame>,
    rest_controllers: Vec<DVec3>,
    sets: Vec<CompiledSet>,
    reports: Vec<SetReport>,
    manipulator_ids: Vec<ManipulatorId>,
    base_values: Vec<ManipulatorValue>,
    joints: Vec<(usize, JointId)>,
    ik: Vec<CompiledIk>,
    /// Joint ranges composed before IK (everything outside IK subtrees).
    fk_before_ik: Vec<std::ops::Range<usize>>,
    /// Joints whose model rotations the solves share ([`RotationSource::Shared`]).
    shared_rotation_joints: Vec<JointId>,
    max_channels: usize,
    ik_points_len: usize,
    /// Whether [`Self::evaluate_lanes`] can run its lanes together (else lane by lane).
    lanes_rig: bool,
}

/// The working state and result of an evaluation; allocated once, reused every frame. It
/// carries nothing from one evaluation to the next (the pose is a function of the input), so
/// a crowd shares one per thread and copies out what each member keeps.
#[derive(Debug, Clone)]
pub struct EvalBuffers {
    /// Every set's controller position after the cascade, in its set's frame.
    pub controllers: Vec<DVec3>,
    /// Every manipulator's value after the cascade.
    pub values: Vec<ManipulatorValue>,
    /// Joint local transforms after the rig solve.
    pub locals: Vec<Transform>,
    /// `model_from_joint` after the rig solve.
    pub model_from_joint: Vec<DAffine3>,
    /// One report per IK handle, in [`Evaluator::ik_handles`] order.
    pub ik: Vec<IkReport>,
    channels: Vec<f64>,
    /// Working space of the long-chain solves, one point per chain joint.
    ik_points: Vec<DVec3>,
    rotations: Vec<DQuat>,
}

impl Evaluator {
    /// Compiles every set (one factorisation each) and the rig solve.
    pub fn new(character: &Character, setup: &Setup) -> Result<Self, CompileError> {
        let skeleton = &character.skeleton;
        let set_ids: Vec<SetId> = setup.sets().map(|(id, _)| id).collect();
        let slot_of = |id: SetId| set_ids.iter().position(|s| *s == id).expect("set listed");
        let order: Vec<usize> =
            setup.evaluation_order(skeleton)?.into_iter().map(slot_of).collect();
        let bank_ids: Vec<BankId> = setup.banks().map(|(id, _)| id).collect();
        let bank_index =
            |id: BankId| bank_ids.iter().position(|b| *b == id).expect("validated bank");
        let set_banks: Vec<usize> = setup.sets().map(|(_, s)| bank_index(s.bank)).collect();
        let orders = (0..bank_ids.len())
            .map(|b| order.iter().copied().filter(|&slot| set_banks[slot] == b).collect())
            .collect();
        let manipulator_ids: Vec<ManipulatorId> = setup.manipulators().map(|(id, _)| id).collect();
        let manipulator_slot =
            |id: ManipulatorId| manipulator_ids.iter().position(|m| *m == id).expect("listed");
        let base_values = setup
            .manipulators()
            .map(|(_, m)| m.rest_value(skeleton, &character.rest_model))
            .collect();
        let mut evaluator = Self {
            skeleton: skeleton.clone(),
            parents: set_ids.iter().map(|id| setup.parent(*id).map(slot_of)).collect(),
            frames: set_ids
                .iter()
                .map(|id| setup.frame(skeleton, *id))
                .collect::<Result<_, _>>()?,
            rest_controllers: setup.sets().map(|(_, s)| s.controller).collect(),
            bank_ids,
            set_banks,
            orders,
            sets: Vec::new(),
            reports: Vec::new(),
            base_values,
            joints: Vec::new(),
            ik: Vec::new(),
            fk_before_ik: Vec::new(),
            shared_rotation_joints: Vec::new(),
            max_channels: 0,
            ik_points_len: 0,
            lanes_rig: true,
            set_ids: set_ids.clone(),
            manipulator_ids: manipulator_ids.clone(),
        };
        for (_, set) in setup.sets() {
            let (compiled, report) = compile_set(setup, set, &slot_of, &manipulator_slot)?;
            evaluator.push_set(compiled, report);
        }
        evaluator.compile_rig(character, setup, &manipulator_slot);
        Ok(evaluator)
    }

    /// Refits one set after its markers or options changed (structure unchanged).
    pub fn refit_set(&mut self, setup: &Setup, id: SetId) -> Result<(), CompileError> {
        let slot = self.slot(id).ok_or(SetupError::UnknownSet(id))?;
        let set_ids = self.set_ids.clone();
        let manipulator_ids = self.manipulator_ids.clone();
        let slot_of = |id: SetId| set_ids.iter().position(|s| *s == id).expect("set listed");
        let manipulator_slot =
            |id: ManipulatorId| manipulator_ids.iter().position(|m| *m == id).expect("listed");
        let (compiled, report) = compile_set(setup, setup.set(id)?, &slot_of, &manipulator_slot)?;
        self.max_channels = self.max_channels.max(compiled.rbf.as_ref().map_or(0, Rbf::channels));
        self.sets[slot] = compiled;
        self.reports[slot] = report;
        self.rest_controllers[slot] = setup.set(id)?.controller;
        Ok(())
    }

    fn push_set(&mut self, compiled: CompiledSet, report: SetReport) {
        self.max_channels = self.max_channels.max(compiled.rbf.as_ref().map_or(0, Rbf::channels));
        self.sets.push(compiled);
        self.reports.push(report);
    }

    fn compile_rig(
        &mut self,
        character: &Character,
        setup: &Setup,
        manipulator_slot: &dyn Fn(ManipulatorId) -> usize,
    ) {
        let skeleton = &character.skeleton;
        for (slot, (_, manipulator)) in setup.manipulators().enumerate() {
            match manipulator.kind {
                ManipulatorKind::Joint { joint, .. } => self.joints.push((slot, joint)),
                ManipulatorKind::Ik(ik) => {
                    let chain = skeleton.chain(ik.start, ik.end).expect("validated chain");
                    let pole = match ik.pole {
                        Pole::Rest => rest_pole(character, &chain, &ik),
                        Pole::Locator(id) => {
                            let parent = match setup.manipulator(id).map(|m| m.kind) {
                                Ok(ManipulatorKind::Locator { parent, .. }) => parent,
                                _ => None,
                            };
                            CompiledPole::Locator { slot: manipulator_slot(id), parent }
                        }
                        Pole::None => CompiledPole::None,
                    };
                    let points = self.ik_points_len..self.ik_points_len + chain.len();
                    self.ik_points_len += chain.len();
                    let parent = skeleton.parent(chain[0]);
                    let parent_rest =
                        parent.map_or(DAffine3::IDENTITY, |p| character.rest_model[p.index()]);
                    let rest_in_parent = chain
                        .iter()
                        .map(|j| {
                            parent_rest
                                .inverse()
                                .transform_point3(character.rest_model[j.index()].translation)
                        })
                        .collect();
                    let compiled = CompiledIk {
                        slot,
                        chain,
                        rest_in_parent,
                        space: ik.space,
                        axes: ik.axes,
                        space_rotation: RotationSource::Identity,
                        parent_rotation: RotationSource::Identity,
                        pole,
                        softness: ik.softness,
                        points,
                        followers: Vec::new(),
                    };
                    self.ik.push(compiled);
                }
                ManipulatorKind::Locator { .. } => {}
            }
        }
        self.lanes_rig =
            self.ik.iter().all(|ik| ik.chain.len() <= esk_rig::lanes::MAX_CHAIN_BONES + 1);
        // Parents' chains first, so a chain hanging below another sees its solved pose.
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
            ik.space_rotation = match ik.axes {
                SpaceAxes::Joint => source(ik.space),
                SpaceAxes::Model => RotationSource::Identity,
            };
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

    /// Buffers sized for this evaluator.
    pub fn buffers(&self) -> EvalBuffers {
        EvalBuffers {
            controllers: self.rest_controllers.clone(),
            values: self.base_values.clone(),
            locals: self.skeleton.rest().to_vec(),
            model_from_joint: vec![DAffine3::IDENTITY; self.skeleton.len()],
            ik: vec![IkReport { reached: true, error: 0.0, iterations: 0 }; self.ik.len()],
            channels: vec![0.0; self.max_channels],
            ik_points: vec![DVec3::ZERO; self.ik_points_len],
            rotations: vec![DQuat::IDENTITY; self.shared_rotation_joints.len()],
        }
    }

    /// The input that leaves every controller at rest: top controllers at their resting
    /// positions, driven controllers with zero offset.
    pub fn rest_input(&self) -> Vec<DVec3> {
        (0..self.set_ids.len())
            .map(|i| if self.parents[i].is_none() { self.rest_controllers[i] } else { DVec3::ZERO })
            .collect()
    }

    /// Evaluates one time step of the first bank (every set of a one-bank setup).
    /// `input[slot]` is the absolute position of a top controller, or the additive offset of a
    /// driven one, in the set's frame. Allocates nothing.
    ///
    /// # Panics
    /// If `input` has fewer entries than there are sets, or `buffers` came from another
    /// evaluator.
    pub fn evaluate(&self, input: &[DVec3], buffers: &mut EvalBuffers) {
        self.evaluate_bank(0, input, buffers);
    }

    /// [`Self::evaluate`] with the sets of bank index `bank` (see [`Self::bank_index`]): the
    /// other banks' controllers stay at rest and the manipulators none of this bank's sets
    /// drive hold their rest values.
    ///
    /// # Panics
    /// As [`Self::evaluate`], or if `bank` is not below [`Self::banks`].
    pub fn evaluate_bank(&self, bank: usize, input: &[DVec3], buffers: &mut EvalBuffers) {
        self.evaluate_values(bank, input, buffers);
        self.pose_from_values(buffers);
    }

    /// The cascade of bank index `bank` alone, controllers to manipulator values, without the
    /// rig solve: for a caller that offsets the values (a bank switch's inertialization)
    /// before [`Self::pose_from_values`].
    ///
    /// # Panics
    /// As [`Self::evaluate_bank`].
    pub fn evaluate_values(&self, bank: usize, input: &[DVec3], buffers: &mut EvalBuffers) {
        if buffers.channels.len() < self.max_channels {
            // Only after a refit added channels; never in steady state.
            buffers.channels.resize(self.max_channels, 0.0);
        }
        buffers.values.copy_from_slice(&self.base_values);
        // Driven controllers start from rest each step, so a set without markers leaves its
        // children where they rest instead of accumulating offsets.
        buffers.controllers.copy_from_slice(&self.rest_controllers);
        for &slot in &self.orders[bank] {
            let x = match self.parents[slot] {
                None => input[slot],
                Some(_) => buffers.controllers[slot] + input[slot],
            };
            buffers.controllers[slot] = x;
            self.apply_set(slot, x, buffers);
        }
    }

    fn apply_set(&self, slot: usize, x: DVec3, buffers: &mut EvalBuffers) {
        let set = &self.sets[slot];
        if !set.active {
            return;
        }
        if let Some(rbf) = &set.rbf {
            rbf.eval_into(x, &mut buffers.channels);
        }
        let channels = &buffers.channels;
        match &set.outputs {
            Outputs::Controllers(children) => {
                for (child, axes) in children {
                    let base = self.rest_controllers[*child];
                    buffers.controllers[*child] = read3(axes, channels, base);
                }
            }
            Outputs::Pose(outputs) => {
                for out in outputs {
                    let value = &mut buffers.values[out.slot];
                    value.translation = read3(&out.translation, channels, value.translation);
                    value.rotation = read_rotation(&out.rotation, channels, value.rotation);
                }
            }
        }
    }

    /// The rig solve alone: joint manipulator values into locals, forward kinematics, then IK
    /// in skeleton order, from whatever `buffers.values` holds (pose mode edits them directly).
    pub fn pose_from_values(&self, buffers: &mut EvalBuffers) {
        self.pose_from_values_pinned(buffers, |_| None);
    }

    /// [`Self::pose_from_values`] with IK targets pinned: `pin(slot)` of an IK handle's
    /// manipulator slot gives a world (model-space) point and a weight in 0…1, and the handle's
    /// target moves that far toward it (a foot held where it touched the ground).
    pub fn pose_from_values_pinned(
        &self,
        buffers: &mut EvalBuffers,
        pin: impl Fn(usize) -> Option<(DVec3, f64)>,
    ) {
        let skeleton = &self.skeleton;
        buffers.locals.copy_from_slice(skeleton.rest());
        for &(slot, joint) in &self.joints {
            let value = buffers.values[slot];
            let local = &mut buffers.locals[joint.index()];
            local.translation = value.translation;
            local.rotation = value.rotation;
        }
        for range in &self.fk_before_ik {
            local_to_model_range(
                skeleton,
                &buffers.locals,
                range.clone(),
                &mut buffers.model_from_joint,
            );
        }
        for (rotation, joint) in buffers.rotations.iter_mut().zip(&self.shared_rotation_joints) {
            *rotation = rotation_of(&buffers.model_from_joint[joint.index()]);
        }
        for (i, ik) in self.ik.iter().enumerate() {
            let value = buffers.values[ik.slot];
            let model = &buffers.model_from_joint;
            let rotation = |source: RotationSource| match source {
                RotationSource::Identity => DQuat::IDENTITY,
                RotationSource::Shared(r) => buffers.rotations[r],
                RotationSource::Fresh(j) => rotation_of(&model[j.index()]),
            };
            let space_rotation = rotation(ik.space_rotation);
            let space = DAffine3::from_rotation_translation(
                space_rotation,
                ik.space.map_or(DVec3::ZERO, |s| model[s.index()].translation),
            );
            let pole = match ik.pole {
                CompiledPole::InSpace(p) => Some(space.transform_point3(p)),
                CompiledPole::Locator { slot, parent } => {
                    let frame = parent.map_or(DAffine3::IDENTITY, |p| model[p.index()]);
                    Some(frame.transform_point3(buffers.values[slot].translation))
                }
                CompiledPole::None => None,
            };
            let target = space.transform_point3(value.translation);
            let target = match pin(ik.slot) {
                Some((world, weight)) => target.lerp(world, weight),
                None => target,
            };
            let goal = IkGoal {
                target,
                end_rotation: Some(space_rotation * value.rotation),
                pole,
                softness: ik.softness,
                parent_rotation: Some(rotation(ik.parent_rotation)),
            };
            // The chain starts from its rest pose under its (already composed) parent; the
            // solvers read only these translations of the chain joints.
            let parent = skeleton
                .parent(ik.chain[0])
                .map_or(DAffine3::IDENTITY, |p| buffers.model_from_joint[p.index()]);
            for (j, rest) in ik.chain.iter().zip(&ik.rest_in_parent) {
                buffers.model_from_joint[j.index()].translation = parent.transform_point3(*rest);
            }
            buffers.ik[i] = if let [a, b, c] = ik.chain[..] {
                solve_two_bone(
                    skeleton,
                    [a, b, c],
                    &goal,
                    &mut buffers.locals,
                    &mut buffers.model_from_joint,
                )
            } else {
                let points = &mut buffers.ik_points[ik.points.clone()];
                let options = FabrikOptions::default();
                solve_chain(
                    skeleton,
                    &ik.chain,
                    &goal,
                    &options,
                    points,
                    &mut buffers.locals,
                    &mut buffers.model_from_joint,
                )
            };
            // The solver updated the chain; the rest of the subtree below its first joint follows.
            for range in &ik.followers {
                local_to_model_range(
                    skeleton,
                    &buffers.locals,
                    range.clone(),
                    &mut buffers.model_from_joint,
                );
            }
        }
    }

    /// The skeleton this evaluator drives.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// Dense index of a set in inputs and [`EvalBuffers::controllers`].
    pub fn slot(&self, id: SetId) -> Option<usize> {
        self.set_ids.iter().position(|s| *s == id)
    }

    /// Dense index of a manipulator in [`EvalBuffers::values`].
    pub fn manipulator_slot(&self, id: ManipulatorId) -> Option<usize> {
        self.manipulator_ids.iter().position(|m| *m == id)
    }

    /// Set ids by slot.
    pub fn set_ids(&self) -> &[SetId] {
        &self.set_ids
    }

    /// How many banks the setup has (at least one).
    pub fn banks(&self) -> usize {
        self.bank_ids.len()
    }

    /// Dense index of a bank, as [`Self::evaluate_bank`] takes it.
    pub fn bank_index(&self, id: BankId) -> Option<usize> {
        self.bank_ids.iter().position(|b| *b == id)
    }

    /// Bank ids by bank index.
    pub fn bank_ids(&self) -> &[BankId] {
        &self.bank_ids
    }

    /// The bank index of the set in `slot`.
    pub fn bank_of(&self, slot: usize) -> usize {
        self.set_banks[slot]
    }

    /// Whether the set in `slot` is performed directly.
    pub fn is_top(&self, slot: usize) -> bool {
        self.parents[slot].is_none()
    }

    /// The frame of the set in `slot`.
    pub fn frame(&self, slot: usize) -> Frame {
        self.frames[slot]
    }

    /// `world_from_frame` for the set in `slot`, from a solved pose (rigid: scale dropped).
    pub fn world_from_frame(&self, slot: usize, model_from_joint: &[DAffine3]) -> DAffine3 {
        match self.frames[slot] {
            Frame::World => DAffine3::IDENTITY,
            Frame::Joint(j) => rigid(&model_from_joint[j.index()]),
        }
    }

    /// The fit report of the set in `slot`.
    pub fn report(&self, slot: usize) -> &SetReport {
        &self.reports[slot]
    }

    /// IK handle manipulator slots, in solve order (matching [`EvalBuffers::ik`]).
    pub fn ik_handles(&self) -> impl Iterator<Item = usize> + '_ {
        self.ik.iter().map(|ik| ik.slot)
    }

    /// The end joint of the IK handle in manipulator slot `slot`.
    pub fn ik_end(&self, slot: usize) -> Option<JointId> {
        self.ik.iter().find(|ik| ik.slot == slot).and_then(|ik| ik.chain.last().copied())
    }

    /// The outputs to register as a new marker of `id`: the set's manipulator values (or child
    /// controller positions) in the evaluated state `buffers`.
    pub fn capture(
        &self,
        setup: &Setup,
        id: SetId,
        buffers: &EvalBuffers,
    ) -> Result<MarkerOutputs, SetupError> {
        Ok(match &setup.set(id)?.kind {
            SetKind::Individual { manipulators } => MarkerOutputs::Pose(
                manipulators
                    .iter()
                    .filter_map(|m| self.manipulator_slot(*m))
                    .map(|s| buffers.values[s])
                    .collect(),
            ),
            SetKind::Synchronizing { children } => MarkerOutputs::Controllers(
                children
                    .iter()
                    .filter_map(|c| self.slot(*c))
                    .map(|s| buffers.controllers[s])
                    .collect(),
            ),
        })
    }
}

/// The maximal runs of `0..len` where `keep` holds.
fn runs(len: usize, keep: impl Fn(usize) -> bool) -> Vec<std::ops::Range<usize>> {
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

#[inline]
fn read3(axes: &[Channel; 3], channels: &[f64], base: DVec3) -> DVec3 {
    DVec3::new(
        axes[0].read(channels, base.x),
        axes[1].read(channels, base.y),
        axes[2].read(channels, base.z),
    )
}

#[inline]
fn read_rotation(rotation: &RotationOutput, channels: &[f64], base: DQuat) -> DQuat {
    read_rotation_with(rotation, |c, base| c.read(channels, base), base)
}

/// [`read_rotation`] with each channel read by `read(channel, base)`.
#[inline]
fn read_rotation_with(
    rotation: &RotationOutput,
    read: impl Fn(Channel, f64) -> f64,
    base: DQuat,
) -> DQuat {
    let read3 = |axes: &[Channel; 3], base: DVec3| {
        DVec3::new(read(axes[0], base.x), read(axes[1], base.y), read(axes[2], base.z))
    };
    match rotation {
        RotationOutput::Free => base,
        RotationOutput::Log { reference, channels: axes } => {
            from_log(*reference, read3(axes, DVec3::ZERO))
        }
        RotationOutput::Quaternion { channels: c } => {
            let q = DQuat::from_xyzw(
                read(c[0], base.x),
                read(c[1], base.y),
                read(c[2], base.z),
                read(c[3], base.w),
            );
            let length = q.length();
            if length > 1e-12 && length.is_finite() { q / length } else { base }
        }
        RotationOutput::Euler { order, channels: axes } => {
            let base_angles = order.from_quat(base);
            order.to_quat(read3(axes, base_angles))
        }
    }
}

/// Gathers per-marker columns, copying constants and numbering the rest.
struct Columns {
    markers: usize,
    data: Vec<Vec<f64>>,
    constants: usize,
}

impl Columns {
    fn add(&mut self, column: Vec<f64>) -> Channel {
        let (lo, hi) = column
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
        if self.markers == 0 || hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1.0) {
            self.constants += 1;
            return Channel::Constant(column.first().copied().unwrap_or(0.0));
        }
        self.data.push(column);
        Channel::Interpolated(self.data.len() - 1)
    }

    fn add3(&mut self, columns: impl Fn(usize) -> Vec<f64>, mask: [bool; 3]) -> [Channel; 3] {
        [0, 1, 2].map(|axis| if mask[axis] { self.add(columns(axis)) } else { Channel::Free })
    }
}

fn compile_set(
    setup: &Setup,
    set: &SpatialSet,
    slot_of: &dyn Fn(SetId) -> usize,
    manipulator_slot: &dyn Fn(ManipulatorId) -> usize,
) -> Result<(CompiledSet, SetReport), CompileError> {
    let k = set.markers.len();
    let mut columns = Columns { markers: k, data: Vec::new(), constants: 0 };
    let mut report = SetReport { markers: k, ..SetReport::default() };
    let outputs = match &set.kind {
        SetKind::Synchronizing { children } => {
            let positions: Vec<&Vec<DVec3>> = set
                .markers
                .iter()
                .filter_map(|m| match &m.outputs {
                    MarkerOutputs::Controllers(p) => Some(p),
                    MarkerOutputs::Pose(_) => None,
                })
                .collect();
            let outputs = children
                .iter()
                .enumerate()
                .map(|(c, child)| {
                    let axes =
                        columns.add3(|a| positions.iter().map(|p| p[c][a]).collect(), [true; 3]);
                    (slot_of(*child), axes)
                })
                .collect();
            Outputs::Controllers(outputs)
        }
        SetKind::Individual { manipulators } => {
            let poses: Vec<&Vec<ManipulatorValue>> = set
                .markers
                .iter()
                .filter_map(|m| match &m.outputs {
                    MarkerOutputs::Pose(p) => Some(p),
                    MarkerOutputs::Controllers(_) => None,
                })
                .collect();
            let mut outputs = Vec::with_capacity(manipulators.len());
            for (i, id) in manipulators.iter().enumerate() {
                let manipulator = setup.manipulator(*id)?;
                let values: Vec<ManipulatorValue> = poses.iter().map(|p| p[i]).collect();
                let mask = manipulator.mask;
                let translation = columns.add3(
                    |a| values.iter().map(|v| v.translation[a]).collect(),
                    [0, 1, 2].map(|a| mask.has(a)),
                );
                let order = match manipulator.kind {
                    ManipulatorKind::Joint { rotate_order, .. } => rotate_order,
                    _ => EulerOrder::Xyz,
                };
                let rotation = compile_rotation(
                    &values,
                    mask,
                    order,
                    set.options.rotation,
                    &mut columns,
                    &manipulator.name,
                    &mut report,
                );
                outputs.push(ManipulatorOutput {
                    slot: manipulator_slot(*id),
                    translation,
                    rotation,
                });
            }
            Outputs::Pose(outputs)
        }
    };
    report.interpolated_channels = columns.data.len();
    report.constant_channels = columns.constants;
    let rbf = if columns.data.is_empty() {
        None
    } else {
        let centres: Vec<DVec3> = set.markers.iter().map(|m| m.position).collect();
        let values = esk_rbf::faer::Mat::from_fn(k, columns.data.len(), |i, c| columns.data[c][i]);
        let (rbf, fit) = try_fit(&centres, values.as_ref(), &set.options.fit)
            .map_err(|error| CompileError::Fit { set: set.name.clone(), error })?;
        report.fit = Some(fit);
        Some(rbf)
    };
    Ok((CompiledSet { rbf, active: k > 0, outputs }, report))
}

fn compile_rotation(
    values: &[ManipulatorValue],
    mask: ChannelMask,
    order: EulerOrder,
    mode: RotationMode,
    columns: &mut Columns,
    name: &str,
    report: &mut SetReport,
) -> RotationOutput {
    if !mask.any_rotation() {
        return RotationOutput::Free;
    }
    let rotations: Vec<DQuat> = values.iter().map(|v| v.rotation).collect();
    if mode == RotationMode::Euler || !mask.full_rotation() {
        let angles = unwrapped_euler(&rotations, order);
        let channels =
            columns.add3(|a| angles.iter().map(|e| e[a]).collect(), [3, 4, 5].map(|c| mask.has(c)));
        return RotationOutput::Euler { order, channels };
    }
    let reference = chordal_mean(&rotations);
    if reference.medoid {
        report.medoid_reference.push(name.to_owned());
    }
    let logs: Vec<DVec3> = rotations.iter().map(|q| to_log(reference.rotation, *q)).collect();
    if logs.iter().any(|v| v.length() > BRANCH_CUT_MARGIN) {
        report.quaternion_fallback.push(name.to_owned());
        let aligned: Vec<DQuat> =
            rotations.iter().map(|q| esk_rig::hemisphere_aligned(*q, reference.rotation)).collect();
        let component = |q: &DQuat, c: usize| [q.x, q.y, q.z, q.w][c];
        let channels =
            [0, 1, 2, 3].map(|c| columns.add(aligned.iter().map(|q| component(q, c)).collect()));
        return RotationOutput::Quaternion { channels };
    }
    let channels = columns.add3(|a| logs.iter().map(|v| v[a]).collect(), [true; 3]);
    RotationOutput::Log { reference: reference.rotation, channels }
}

/// A pole in the handle's space frame, out from the rest pose's knee along its bend.
fn rest_pole(character: &Character, chain: &[JointId], ik: &IkHandle) -> CompiledPole {
    let [a, b, c] = match chain {
        [a, b, c] => [*a, *b, *c].map(|j| character.rest_model[j.index()].translation),
        _ => return CompiledPole::None,
    };
    let axis = (c - a).normalize_or_zero();
    let bend = (b - a) - axis * (b - a).dot(axis);
    let length = a.distance(b) + b.distance(c);
    let Some(bend) = bend.try_normalize() else {
        return CompiledPole::None;
    };
    let pole_model = b + bend * length;
    let space_model = ik.space_frame(&character.rest_model);
    CompiledPole::InSpace(space_model.inverse().transform_point3(pole_model))
}
