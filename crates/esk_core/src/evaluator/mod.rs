//! The compiled runtime form of a setup and the cascade of Eq. 5 over caller-owned buffers:
//! top controllers → synchronizing sets → individual sets → rig solve → model-space joints.
//! The compiled form is an [`esk_runtime::Program`]: what a file's `ESK_spatial_keyframes`
//! extension carries and a game evaluates, so a file plays exactly as the studio does.

use esk_rbf::{FitError, FitReport, Rbf, try_fit};
use esk_rig::{EulerOrder, JointId, Skeleton, rigid};
use esk_runtime::{
    Channel, ControllerOutput, CurveData, CurvePointData, FormatError, IkData, ManipulatorData,
    ManipulatorKindData, ManipulatorOutput, OutputsData, PoleData, Program, ProgramData,
    RotationOutput, SetData,
};
use glam::{DAffine3, DQuat, DVec3};

use crate::character::Character;
use crate::manipulator::{
    ChannelMask, IkHandle, ManipulatorId, ManipulatorKind, ManipulatorValue, Pole, SpaceAxes,
};
use crate::rotation::{BRANCH_CUT_MARGIN, RotationMode, chordal_mean, to_log, unwrapped_euler};
use crate::setup::{BankId, Frame, MarkerOutputs, SetId, SetKind, Setup, SetupError, SpatialSet};

pub use esk_runtime::Buffers as EvalBuffers;
pub use esk_runtime::lanes::{LANES, LaneBuffers, LaneValue};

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
    /// The compiled program failed its own checks (a bug: the setup was valid).
    #[error("compiled program: {0}")]
    Program(FormatError),
}

/// A setup compiled against a character: immutable and shareable across a crowd.
#[derive(Debug, Clone)]
pub struct Evaluator {
    program: Program,
    set_ids: Vec<SetId>,
    /// Bank ids by bank index (the setup's order).
    bank_ids: Vec<BankId>,
    frames: Vec<Frame>,
    reports: Vec<SetReport>,
    manipulator_ids: Vec<ManipulatorId>,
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
        let manipulator_ids: Vec<ManipulatorId> = setup.manipulators().map(|(id, _)| id).collect();
        let manipulator_slot =
            |id: ManipulatorId| manipulator_ids.iter().position(|m| *m == id).expect("listed");
        let frames: Vec<Frame> =
            set_ids.iter().map(|id| setup.frame(skeleton, *id)).collect::<Result<_, _>>()?;
        let mut sets = Vec::with_capacity(set_ids.len());
        let mut reports = Vec::with_capacity(set_ids.len());
        for (slot, (id, set)) in setup.sets().enumerate() {
            let (mut data, report) = compile_set(setup, set, &slot_of, &manipulator_slot)?;
            data.parent = setup.parent(id).map(slot_of);
            data.bank = bank_index(set.bank);
            data.frame = match frames[slot] {
                Frame::World => None,
                Frame::Joint(j) => Some(j.index()),
            };
            sets.push(data);
            reports.push(report);
        }
        let banks = setup
            .banks()
            .enumerate()
            .map(|(b, (_, bank))| esk_runtime::BankData {
                name: bank.name.clone(),
                order: order.iter().copied().filter(|&slot| sets[slot].bank == b).collect(),
            })
            .collect();
        let joints = skeleton
            .joints()
            .map(|j| esk_runtime::JointData {
                name: skeleton.name(j).to_owned(),
                node: None,
                parent: skeleton.parent(j).map(JointId::index),
                rest: skeleton.rest()[j.index()],
            })
            .collect();
        let manipulators = setup
            .manipulators()
            .map(|(_, m)| ManipulatorData {
                name: m.name.clone(),
                rest: m.rest_value(skeleton, &character.rest_model),
                kind: manipulator_kind(character, setup, m.kind, &manipulator_slot),
            })
            .collect();
        let data =
            ProgramData { version: esk_runtime::VERSION.into(), joints, manipulators, sets, banks };
        let program = Program::from_data(&data).map_err(CompileError::Program)?;
        Ok(Self { program, set_ids, bank_ids, frames, reports, manipulator_ids })
    }

    /// Refits one set after its markers or options changed (structure unchanged).
    pub fn refit_set(&mut self, setup: &Setup, id: SetId) -> Result<(), CompileError> {
        let slot = self.slot(id).ok_or(SetupError::UnknownSet(id))?;
        let slot_of = |id: SetId| self.set_ids.iter().position(|s| *s == id).expect("set listed");
        let manipulator_slot =
            |id: ManipulatorId| self.manipulator_ids.iter().position(|m| *m == id).expect("listed");
        let (data, report) = compile_set(setup, setup.set(id)?, &slot_of, &manipulator_slot)?;
        self.program.replace_set(slot, &data).map_err(CompileError::Program)?;
        self.reports[slot] = report;
        Ok(())
    }

    /// The compiled program: what a file's runtime extension carries.
    pub fn program(&self) -> &Program {
        &self.program
    }

    /// Buffers sized for this evaluator.
    pub fn buffers(&self) -> EvalBuffers {
        self.program.buffers()
    }

    /// Buffers for [`Self::evaluate_lanes`].
    pub fn lane_buffers(&self) -> LaneBuffers {
        self.program.lane_buffers()
    }

    /// The input that leaves every controller at rest: top controllers at their resting
    /// positions, driven controllers with zero offset.
    pub fn rest_input(&self) -> Vec<DVec3> {
        self.program.rest_input()
    }

    /// Evaluates one time step of the first bank (every set of a one-bank setup).
    /// `input[slot]` is the absolute position of a top controller, or the additive offset of a
    /// driven one, in the set's frame. Allocates nothing.
    ///
    /// # Panics
    /// If `input` has fewer entries than there are sets, or `buffers` came from another
    /// evaluator.
    pub fn evaluate(&self, input: &[DVec3], buffers: &mut EvalBuffers) {
        self.program.evaluate_bank(0, input, buffers);
    }

    /// [`Self::evaluate`] with the sets of bank index `bank` (see [`Self::bank_index`]): the
    /// other banks' controllers stay at rest and the manipulators none of this bank's sets
    /// drive hold their rest values.
    ///
    /// # Panics
    /// As [`Self::evaluate`], or if `bank` is not below [`Self::banks`].
    pub fn evaluate_bank(&self, bank: usize, input: &[DVec3], buffers: &mut EvalBuffers) {
        self.program.evaluate_bank(bank, input, buffers);
    }

    /// The cascade of bank index `bank` alone, controllers to manipulator values, without the
    /// rig solve: for a caller that offsets the values (a bank switch's inertialization)
    /// before [`Self::pose_from_values`].
    ///
    /// # Panics
    /// As [`Self::evaluate_bank`].
    pub fn evaluate_values(&self, bank: usize, input: &[DVec3], buffers: &mut EvalBuffers) {
        self.program.evaluate_values(bank, input, buffers);
    }

    /// [`Self::evaluate`] for `LANES` inputs at once, bit for bit as each alone
    /// ([`Program::evaluate_lanes`]).
    pub fn evaluate_lanes(&self, inputs: [&[DVec3]; LANES], buffers: &mut LaneBuffers) {
        self.program.evaluate_lanes(inputs, buffers);
    }

    /// [`Self::evaluate_lanes`] as compiled for the baseline target, whatever the CPU offers:
    /// for tests that check both entry points.
    #[doc(hidden)]
    pub fn evaluate_lanes_baseline(&self, inputs: [&[DVec3]; LANES], buffers: &mut LaneBuffers) {
        self.program.evaluate_lanes_baseline(inputs, buffers);
    }

    /// The rig solve alone: joint manipulator values into locals, forward kinematics, then IK
    /// in skeleton order, from whatever `buffers.values` holds (pose mode edits them directly).
    pub fn pose_from_values(&self, buffers: &mut EvalBuffers) {
        self.program.pose_from_values(buffers);
    }

    /// [`Self::pose_from_values`] with IK targets pinned: `pin(slot)` of an IK handle's
    /// manipulator slot gives a world (model-space) point and a weight in 0…1, and the handle's
    /// target moves that far toward it (a foot held where it touched the ground).
    pub fn pose_from_values_pinned(
        &self,
        buffers: &mut EvalBuffers,
        pin: impl Fn(usize) -> Option<(DVec3, f64)>,
    ) {
        self.program.pose_from_values_pinned(buffers, pin);
    }

    /// The skeleton this evaluator drives.
    pub fn skeleton(&self) -> &Skeleton {
        self.program.skeleton()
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
        self.program.bank_of(slot)
    }

    /// Whether the set in `slot` is performed directly.
    pub fn is_top(&self, slot: usize) -> bool {
        self.program.is_top(slot)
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
        self.program.ik_handles()
    }

    /// The end joint of the IK handle in manipulator slot `slot`.
    pub fn ik_end(&self, slot: usize) -> Option<JointId> {
        self.program.ik_end(slot)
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

/// A manipulator's kind as the program carries it: an IK handle's chain, rest pose and pole.
fn manipulator_kind(
    character: &Character,
    setup: &Setup,
    kind: ManipulatorKind,
    manipulator_slot: &dyn Fn(ManipulatorId) -> usize,
) -> ManipulatorKindData {
    let skeleton = &character.skeleton;
    // A locator's frame: its parent joint and axes.
    let locator = |id: ManipulatorId| match setup.manipulator(id).map(|m| m.kind) {
        Ok(ManipulatorKind::Locator { parent, axes, .. }) => (parent.map(JointId::index), axes),
        _ => (None, SpaceAxes::Joint),
    };
    match kind {
        ManipulatorKind::Joint { joint, .. } => ManipulatorKindData::Joint { joint: joint.index() },
        ManipulatorKind::Locator { .. } => ManipulatorKindData::Locator,
        ManipulatorKind::Curve(curve) => ManipulatorKindData::Curve(CurveData {
            chain: skeleton
                .chain(curve.start, curve.end)
                .expect("validated chain")
                .iter()
                .map(|j| j.index())
                .collect(),
            points: curve
                .points
                .as_slice()
                .iter()
                .map(|id| {
                    let (parent, axes) = locator(*id);
                    CurvePointData { manipulator: manipulator_slot(*id), parent, axes }
                })
                .collect(),
            stretch: curve.stretch,
        }),
        ManipulatorKind::Ik(ik) => {
            let chain = skeleton.chain(ik.start, ik.end).expect("validated chain");
            let pole = match ik.pole {
                Pole::Rest => rest_pole(character, &chain, &ik),
                Pole::Locator(id) => {
                    let (parent, axes) = locator(id);
                    PoleData::Locator { manipulator: manipulator_slot(id), parent, axes }
                }
                Pole::None => PoleData::None,
            };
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
            ManipulatorKindData::Ik(IkData {
                chain: chain.iter().map(|j| j.index()).collect(),
                rest_in_parent,
                space: ik.space.map(JointId::index),
                axes: ik.axes,
                pole,
                softness: ik.softness,
            })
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
) -> Result<(SetData, SetReport), CompileError> {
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
                    ControllerOutput { set: slot_of(*child), axes }
                })
                .collect();
            OutputsData::Controllers(outputs)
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
                    manipulator: manipulator_slot(*id),
                    translation,
                    rotation,
                });
            }
            OutputsData::Pose(outputs)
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
    // Placement in the hierarchy, bank and frame are the caller's to fill.
    let data = SetData {
        name: set.name.clone(),
        controller: set.controller_name.clone(),
        parent: None,
        bank: 0,
        frame: None,
        rest: set.controller,
        active: k > 0,
        rbf: rbf.as_ref().map(Rbf::data),
        outputs,
    };
    Ok((data, report))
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
fn rest_pole(character: &Character, chain: &[JointId], ik: &IkHandle) -> PoleData {
    let [a, b, c] = match chain {
        [a, b, c] => [*a, *b, *c].map(|j| character.rest_model[j.index()].translation),
        _ => return PoleData::None,
    };
    let axis = (c - a).normalize_or_zero();
    let bend = (b - a) - axis * (b - a).dot(axis);
    let length = a.distance(b) + b.distance(c);
    let Some(bend) = bend.try_normalize() else {
        return PoleData::None;
    };
    let pole_model = b + bend * length;
    let space_model = ik.space_frame(&character.rest_model);
    PoleData::InSpace(space_model.inverse().transform_point3(pole_model))
}
