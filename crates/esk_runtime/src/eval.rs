//! The cascade of Eq. 5 over caller-owned buffers: top controllers → synchronizing sets →
//! individual sets → rig solve → model-space joints.

use alloc::vec;
use alloc::vec::Vec;

use esk_rig::{
    CurveGoal, FabrikOptions, IkGoal, IkReport, Transform, local_to_model_range, quat_exp,
    rotation_of, solve_chain, solve_curve, solve_two_bone,
};
use glam::{DAffine3, DQuat, DVec3};

use crate::data::{Channel, ManipulatorValue, OutputsData, RotationOutput, SpaceAxes};
use crate::program::{CompiledPole, Program, RotationSource};

/// The working state and result of an evaluation; allocated once, reused every frame. It
/// carries nothing from one evaluation to the next (the pose is a function of the input), so
/// a crowd shares one per thread and copies out what each member keeps.
#[derive(Debug, Clone)]
pub struct Buffers {
    /// Every set's controller position after the cascade, in its set's frame.
    pub controllers: Vec<DVec3>,
    /// Every manipulator's value after the cascade.
    pub values: Vec<ManipulatorValue>,
    /// Joint local transforms after the rig solve.
    pub locals: Vec<Transform>,
    /// `model_from_joint` after the rig solve.
    pub model_from_joint: Vec<DAffine3>,
    /// One report per IK handle, in [`Program::ik_handles`] order.
    pub ik: Vec<IkReport>,
    pub(crate) channels: Vec<f64>,
    /// Working space of the long-chain and curve solves, one point per chain joint.
    pub(crate) ik_points: Vec<DVec3>,
    /// Curves' control points in model space.
    pub(crate) curve_points: Vec<DVec3>,
    pub(crate) rotations: Vec<DQuat>,
}

impl Program {
    /// Buffers sized for this program.
    pub fn buffers(&self) -> Buffers {
        Buffers {
            controllers: self.rest_controllers.clone(),
            values: self.base_values.clone(),
            locals: self.skeleton.rest().to_vec(),
            model_from_joint: vec![DAffine3::IDENTITY; self.skeleton.len()],
            ik: vec![IkReport { reached: true, error: 0.0, iterations: 0 }; self.ik.len()],
            channels: vec![0.0; self.max_channels],
            ik_points: vec![DVec3::ZERO; self.ik_points_len],
            curve_points: vec![DVec3::ZERO; self.curve_points_len],
            rotations: vec![DQuat::IDENTITY; self.shared_rotation_joints.len()],
        }
    }

    /// Evaluates the sets of bank index `bank`: `input[slot]` is the absolute position of a top
    /// controller, or the additive offset of a driven one, in the set's frame. The other banks'
    /// controllers stay at rest and the manipulators none of this bank's sets drive hold their
    /// rest values. Allocates nothing.
    ///
    /// # Panics
    /// If `input` has fewer entries than there are sets, `bank` is not below
    /// [`Self::banks`], or `buffers` came from another program.
    pub fn evaluate_bank(&self, bank: usize, input: &[DVec3], buffers: &mut Buffers) {
        self.evaluate_values(bank, input, buffers);
        self.pose_from_values(buffers);
    }

    /// The cascade of bank index `bank` alone, controllers to manipulator values, without the
    /// rig solve: for a caller that offsets the values (a bank switch's inertialization)
    /// before [`Self::pose_from_values`].
    ///
    /// # Panics
    /// As [`Self::evaluate_bank`].
    pub fn evaluate_values(&self, bank: usize, input: &[DVec3], buffers: &mut Buffers) {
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

    fn apply_set(&self, slot: usize, x: DVec3, buffers: &mut Buffers) {
        let set = &self.sets[slot];
        if !set.active {
            return;
        }
        if let Some(rbf) = &set.rbf {
            rbf.eval_into(x, &mut buffers.channels);
        }
        let channels = &buffers.channels;
        match &set.outputs {
            OutputsData::Controllers(children) => {
                for child in children {
                    let base = self.rest_controllers[child.set];
                    buffers.controllers[child.set] = read3(&child.axes, channels, base);
                }
            }
            OutputsData::Pose(outputs) => {
                for out in outputs {
                    let value = &mut buffers.values[out.manipulator];
                    value.translation = read3(&out.translation, channels, value.translation);
                    value.rotation = read_rotation(&out.rotation, channels, value.rotation);
                }
            }
        }
    }

    /// The rig solve alone: joint manipulator values into locals, forward kinematics, then IK
    /// in skeleton order, from whatever `buffers.values` holds.
    pub fn pose_from_values(&self, buffers: &mut Buffers) {
        self.pose_from_values_pinned(buffers, |_| None);
    }

    /// [`Self::pose_from_values`] with IK targets pinned: `pin(slot)` of an IK handle's
    /// manipulator slot gives a world (model-space) point and a weight in 0…1, and the handle's
    /// target moves that far toward it (a foot held where it touched the ground).
    pub fn pose_from_values_pinned(
        &self,
        buffers: &mut Buffers,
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
            buffers.ik[i] = if let Some(curve) = &ik.curve {
                for (point, (slot, parent, axes)) in
                    buffers.curve_points[curve.buffer.clone()].iter_mut().zip(&curve.points)
                {
                    let frame = locator_frame(parent.map(|p| &model[p.index()]), *axes);
                    *point = frame.transform_point3(buffers.values[*slot].translation);
                }
                let goal = CurveGoal {
                    points: &buffers.curve_points[curve.buffer.clone()],
                    roll: [value.translation.x, value.translation.y],
                    stretch: curve.stretch,
                    parent_rotation: Some(rotation(ik.parent_rotation)),
                };
                let report = solve_curve(
                    skeleton,
                    &ik.chain,
                    &goal,
                    &mut buffers.ik_points[ik.points.clone()],
                    &mut buffers.locals,
                    &mut buffers.model_from_joint,
                );
                IkReport { reached: !report.fallback, error: 0.0, iterations: report.on_curve }
            } else {
                let space_rotation = rotation(ik.space_rotation);
                let space = DAffine3::from_rotation_translation(
                    space_rotation,
                    ik.space.map_or(DVec3::ZERO, |s| model[s.index()].translation),
                );
                let pole = match ik.pole {
                    CompiledPole::InSpace(p) => Some(space.transform_point3(p)),
                    CompiledPole::Locator { slot, parent, axes } => {
                        let frame = locator_frame(parent.map(|p| &model[p.index()]), axes);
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
                    buffers.model_from_joint[j.index()].translation =
                        parent.transform_point3(*rest);
                }
                if let [a, b, c] = ik.chain[..] {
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
                }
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
}

/// `model_from_locator_frame`: a locator's value frame from its parent joint's
/// `model_from_joint` — the whole joint frame (scale too, as a pole has always used it), or
/// only its position along model axes (`None`: model space).
#[inline]
pub fn locator_frame(model_from_parent: Option<&DAffine3>, axes: SpaceAxes) -> DAffine3 {
    match (model_from_parent, axes) {
        (None, _) => DAffine3::IDENTITY,
        (Some(parent), SpaceAxes::Joint) => *parent,
        (Some(parent), SpaceAxes::Model) => DAffine3::from_translation(parent.translation),
    }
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
pub(crate) fn read_rotation_with(
    rotation: &RotationOutput,
    read: impl Fn(Channel, f64) -> f64,
    base: DQuat,
) -> DQuat {
    let read3 = |axes: &[Channel; 3], base: DVec3| {
        DVec3::new(read(axes[0], base.x), read(axes[1], base.y), read(axes[2], base.z))
    };
    match rotation {
        RotationOutput::Free => base,
        // Both factors are unit, so the product is unit to rounding: no normalisation needed.
        RotationOutput::Log { reference, channels: axes } => {
            *reference * quat_exp(read3(axes, DVec3::ZERO))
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
