//! The cascade of Eq. 5 for [`LANES`] independent inputs at once — crowd members, or frames of
//! a bake (evaluation keeps no state, so frames are independent). Each lane follows the scalar
//! [`Program::evaluate_bank`] operation for operation, so it returns the same bits; the work is laid
//! out lane-wise so the compiler can keep it in SIMD registers.

use alloc::boxed::Box;
use alloc::vec;
use alloc::vec::Vec;

use esk_rig::lanes::{
    LAffine, LIkGoal, LQuat, LTransform, LVec3, Lanes, local_to_model_range_lanes,
    solve_chain_lanes, solve_two_bone_lanes,
};
use esk_rig::{FabrikOptions, IkReport, Transform, quat_exp, rotation_of};
use glam::{DAffine3, DVec3};
#[cfg(not(feature = "std"))]
use num_traits::Float;

use crate::data::{Channel, ManipulatorValue, OutputsData, RotationOutput, SpaceAxes};
use crate::eval::{Buffers, read_rotation_with};
use crate::program::{CompiledPole, Program, RotationSource};

pub use esk_rig::lanes::LANES;

/// A manipulator's value per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneValue {
    /// Translation per lane.
    pub translation: LVec3,
    /// Rotation per lane.
    pub rotation: LQuat,
}

impl LaneValue {
    fn splat(v: &ManipulatorValue) -> Self {
        Self { translation: LVec3::splat(v.translation), rotation: LQuat::splat(v.rotation) }
    }

    /// Lane `i` as a scalar value.
    pub fn lane(&self, i: usize) -> ManipulatorValue {
        ManipulatorValue { translation: self.translation.lane(i), rotation: self.rotation.lane(i) }
    }
}

/// The working state and results of [`Program::evaluate_lanes`], the lanes' counterpart of
/// [`Buffers`]; allocated once, reused, carrying nothing from one evaluation to the next.
#[derive(Debug, Clone)]
pub struct LaneBuffers {
    /// Every set's controller position after the cascade, in its set's frame.
    pub controllers: Vec<LVec3>,
    /// Every manipulator's value after the cascade.
    pub values: Vec<LaneValue>,
    /// Joint local transforms after the rig solve.
    pub locals: Vec<LTransform>,
    /// `model_from_joint` after the rig solve.
    pub model_from_joint: Vec<LAffine>,
    /// One report per IK handle and lane, in [`Program::ik_handles`] order.
    pub ik: Vec<[IkReport; LANES]>,
    channels: Vec<[f64; LANES]>,
    ik_points: Vec<LVec3>,
    rotations: Vec<LQuat>,
    /// Lane by lane through the scalar path, for rigs the lanes' solvers do not take.
    scalar: Option<Box<Buffers>>,
}

impl LaneBuffers {
    /// Lane `i`'s model-space joint matrices into `out`.
    pub fn model_from_joint_into(&self, i: usize, out: &mut [DAffine3]) {
        out.iter_mut().zip(&self.model_from_joint).for_each(|(o, m)| *o = m.lane(i));
    }

    /// Lane `i`'s joint locals into `out`.
    pub fn locals_into(&self, i: usize, out: &mut [Transform]) {
        out.iter_mut().zip(&self.locals).for_each(|(o, l)| *o = l.lane(i));
    }

    /// Lane `i` as scalar buffers (every public field of [`Buffers`]).
    pub fn lane_into(&self, i: usize, out: &mut Buffers) {
        out.controllers.iter_mut().zip(&self.controllers).for_each(|(o, c)| *o = c.lane(i));
        out.values.iter_mut().zip(&self.values).for_each(|(o, v)| *o = v.lane(i));
        self.locals_into(i, &mut out.locals);
        self.model_from_joint_into(i, &mut out.model_from_joint);
        out.ik.iter_mut().zip(&self.ik).for_each(|(o, r)| *o = r[i]);
    }

    /// Writes scalar buffers into lane `i`.
    fn set_lane(&mut self, i: usize, from: &Buffers) {
        self.controllers.iter_mut().zip(&from.controllers).for_each(|(o, c)| o.set_lane(i, *c));
        for (o, v) in self.values.iter_mut().zip(&from.values) {
            o.translation.set_lane(i, v.translation);
            o.rotation.set_lane(i, v.rotation);
        }
        self.locals.iter_mut().zip(&from.locals).for_each(|(o, l)| o.set_lane(i, l));
        self.model_from_joint
            .iter_mut()
            .zip(&from.model_from_joint)
            .for_each(|(o, m)| o.set_lane(i, m));
        self.ik.iter_mut().zip(&from.ik).for_each(|(o, r)| o[i] = *r);
    }
}

#[inline(always)]
fn read_lanes(channel: Channel, channels: &[[f64; LANES]], base: Lanes) -> Lanes {
    match channel {
        Channel::Free => base,
        Channel::Constant(v) => Lanes::splat(v),
        Channel::Interpolated(c) => Lanes(channels[c]),
    }
}

#[inline(always)]
fn read_lane(channel: Channel, channels: &[[f64; LANES]], lane: usize, base: f64) -> f64 {
    match channel {
        Channel::Free => base,
        Channel::Constant(v) => v,
        Channel::Interpolated(c) => channels[c][lane],
    }
}

#[inline(always)]
fn read3_lanes(axes: &[Channel; 3], channels: &[[f64; LANES]], base: LVec3) -> LVec3 {
    LVec3::new(
        read_lanes(axes[0], channels, base.x),
        read_lanes(axes[1], channels, base.y),
        read_lanes(axes[2], channels, base.z),
    )
}

/// [`esk_rig::quat_exp`] per lane.
#[inline(always)]
fn quat_exp_lanes(v: LVec3) -> LQuat {
    let angle = v.length();
    let half = Lanes::splat(0.5) * angle;
    let pairs = half.0.map(|h| h.sin_cos());
    let (sine, cosine) = (Lanes(pairs.map(|p| p.0)), Lanes(pairs.map(|p| p.1)));
    let scale = sine / angle;
    let mut q = LQuat { x: v.x * scale, y: v.y * scale, z: v.z * scale, w: cosine };
    for i in (0..LANES).filter(|i| angle.0[*i] < 1e-12) {
        q.set_lane(i, quat_exp(v.lane(i)));
    }
    q
}

#[inline(always)]
fn read_rotation_lanes(rotation: &RotationOutput, channels: &[[f64; LANES]], base: LQuat) -> LQuat {
    match rotation {
        RotationOutput::Free => base,
        // The log map's `reference · exp(v)`, lane-wise.
        RotationOutput::Log { reference, channels: axes } => {
            LQuat::splat(*reference) * quat_exp_lanes(read3_lanes(axes, channels, LVec3::ZERO))
        }
        // Rare (a fallback, or Euler channels): the scalar code lane by lane.
        _ => LQuat::from_lanes(core::array::from_fn(|i| {
            read_rotation_with(rotation, |c, base| read_lane(c, channels, i, base), base.lane(i))
        })),
    }
}

impl Program {
    /// Buffers for [`Self::evaluate_lanes`].
    pub fn lane_buffers(&self) -> LaneBuffers {
        let joints = self.skeleton.len();
        LaneBuffers {
            controllers: self.rest_controllers.iter().map(|c| LVec3::splat(*c)).collect(),
            values: self.base_values.iter().map(LaneValue::splat).collect(),
            locals: self.skeleton.rest().iter().map(LTransform::splat).collect(),
            model_from_joint: vec![LAffine::IDENTITY; joints],
            ik: vec![[IkReport { reached: true, error: 0.0, iterations: 0 }; LANES]; self.ik.len()],
            channels: vec![[0.0; LANES]; self.max_channels],
            ik_points: vec![LVec3::ZERO; self.ik_points_len],
            rotations: vec![LQuat::IDENTITY; self.shared_rotation_joints.len()],
            scalar: (!self.lanes_rig).then(|| Box::new(self.buffers())),
        }
    }

    /// [`Self::evaluate_bank`] of the first bank for `LANES` inputs at once: lane `i` of every
    /// output equals what `evaluate_bank(0, inputs[i], …)` writes, bit for bit (NaN payloads
    /// aside). Allocates nothing. Rigs with a chain longer than the lanes' chain solver takes
    /// run lane by lane.
    ///
    /// # Panics
    /// As [`Self::evaluate_bank`], for any input.
    pub fn evaluate_lanes(&self, inputs: [&[DVec3]; LANES], buffers: &mut LaneBuffers) {
        #[cfg(all(target_arch = "x86_64", feature = "std"))]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX, checked on the line above.
            #[allow(unsafe_code)]
            return unsafe { self.evaluate_lanes_avx(inputs, buffers) };
        }
        self.evaluate_lanes_here(inputs, buffers);
    }

    /// [`Self::evaluate_lanes`] compiled for AVX: four lanes in one register. It adds no fused
    /// multiply-add (Rust never contracts), so every lane still rounds as the scalar path.
    #[cfg(all(target_arch = "x86_64", feature = "std"))]
    #[target_feature(enable = "avx")]
    fn evaluate_lanes_avx(&self, inputs: [&[DVec3]; LANES], buffers: &mut LaneBuffers) {
        self.evaluate_lanes_here(inputs, buffers);
    }

    /// [`Self::evaluate_lanes`] as compiled for the baseline target, whatever the CPU offers:
    /// for tests that check both entry points.
    #[doc(hidden)]
    pub fn evaluate_lanes_baseline(&self, inputs: [&[DVec3]; LANES], buffers: &mut LaneBuffers) {
        self.evaluate_lanes_here(inputs, buffers);
    }

    /// The body of [`Self::evaluate_lanes`], inlined into each target's entry point.
    #[inline(always)]
    fn evaluate_lanes_here(&self, inputs: [&[DVec3]; LANES], buffers: &mut LaneBuffers) {
        if let Some(mut scalar) = buffers.scalar.take() {
            for (i, input) in inputs.iter().enumerate() {
                self.evaluate_bank(0, input, &mut scalar);
                buffers.set_lane(i, &scalar);
            }
            buffers.scalar = Some(scalar);
            return;
        }
        if buffers.channels.len() < self.max_channels {
            buffers.channels.resize(self.max_channels, [0.0; LANES]);
        }
        for (value, base) in buffers.values.iter_mut().zip(&self.base_values) {
            *value = LaneValue::splat(base);
        }
        for (controller, rest) in buffers.controllers.iter_mut().zip(&self.rest_controllers) {
            *controller = LVec3::splat(*rest);
        }
        for &slot in &self.orders[0] {
            let input = LVec3::from_lanes(inputs.map(|input| input[slot]));
            let x = match self.parents[slot] {
                None => input,
                Some(_) => buffers.controllers[slot] + input,
            };
            buffers.controllers[slot] = x;
            self.apply_set_lanes(slot, x, buffers);
        }
        self.pose_from_values_lanes(buffers);
    }

    #[inline(always)]
    fn apply_set_lanes(&self, slot: usize, x: LVec3, buffers: &mut LaneBuffers) {
        let set = &self.sets[slot];
        if !set.active {
            return;
        }
        if let Some(rbf) = &set.rbf {
            rbf.eval_lanes_into(core::array::from_fn(|i| x.lane(i)), &mut buffers.channels);
        }
        let channels = &buffers.channels;
        match &set.outputs {
            OutputsData::Controllers(children) => {
                for child in children {
                    let base = LVec3::splat(self.rest_controllers[child.set]);
                    buffers.controllers[child.set] = read3_lanes(&child.axes, channels, base);
                }
            }
            OutputsData::Pose(outputs) => {
                for out in outputs {
                    let value = &mut buffers.values[out.manipulator];
                    value.translation = read3_lanes(&out.translation, channels, value.translation);
                    value.rotation = read_rotation_lanes(&out.rotation, channels, value.rotation);
                }
            }
        }
    }

    /// [`Self::pose_from_values`] over lanes.
    #[inline(always)]
    fn pose_from_values_lanes(&self, buffers: &mut LaneBuffers) {
        let skeleton = &self.skeleton;
        let parents = skeleton.parents();
        for (local, rest) in buffers.locals.iter_mut().zip(skeleton.rest()) {
            *local = LTransform::splat(rest);
        }
        for &(slot, joint) in &self.joints {
            let value = buffers.values[slot];
            let local = &mut buffers.locals[joint.index()];
            local.translation = value.translation;
            local.rotation = value.rotation;
        }
        for range in &self.fk_before_ik {
            local_to_model_range_lanes(
                parents,
                &buffers.locals,
                range.clone(),
                &mut buffers.model_from_joint,
            );
        }
        for (rotation, joint) in buffers.rotations.iter_mut().zip(&self.shared_rotation_joints) {
            *rotation = rotation_lanes(&buffers.model_from_joint[joint.index()]);
        }
        // A rig with a curve runs lane by lane through the scalar path (`lanes_rig`), never here.
        for (i, ik) in self.ik.iter().enumerate() {
            let value = buffers.values[ik.slot];
            let model = &buffers.model_from_joint;
            let rotation = |source: RotationSource| match source {
                RotationSource::Identity => LQuat::IDENTITY,
                RotationSource::Shared(r) => buffers.rotations[r],
                RotationSource::Fresh(j) => rotation_lanes(&model[j.index()]),
            };
            let space_rotation = rotation(ik.space_rotation);
            let space = LAffine::from_rotation_translation(
                space_rotation,
                ik.space.map_or(LVec3::ZERO, |s| model[s.index()].translation),
            );
            let pole = match ik.pole {
                CompiledPole::InSpace(p) => Some(space.transform_point3(LVec3::splat(p))),
                CompiledPole::Locator { slot, parent, axes } => {
                    let frame = match (parent, axes) {
                        (None, _) => LAffine::IDENTITY,
                        (Some(p), SpaceAxes::Joint) => model[p.index()],
                        (Some(p), SpaceAxes::Model) => LAffine {
                            translation: model[p.index()].translation,
                            ..LAffine::IDENTITY
                        },
                    };
                    Some(frame.transform_point3(buffers.values[slot].translation))
                }
                CompiledPole::None => None,
            };
            let goal = LIkGoal {
                target: space.transform_point3(value.translation),
                end_rotation: Some(space_rotation * value.rotation),
                pole,
                softness: ik.softness,
                parent_rotation: Some(rotation(ik.parent_rotation)),
            };
            let parent = skeleton
                .parent(ik.chain[0])
                .map_or(LAffine::IDENTITY, |p| buffers.model_from_joint[p.index()]);
            for (j, rest) in ik.chain.iter().zip(&ik.rest_in_parent) {
                buffers.model_from_joint[j.index()].translation =
                    parent.transform_point3(LVec3::splat(*rest));
            }
            buffers.ik[i] = if let [a, b, c] = ik.chain[..] {
                solve_two_bone_lanes(
                    skeleton,
                    [a, b, c],
                    &goal,
                    &mut buffers.locals,
                    &mut buffers.model_from_joint,
                )
            } else {
                solve_chain_lanes(
                    skeleton,
                    &ik.chain,
                    &goal,
                    &FabrikOptions::default(),
                    &mut buffers.ik_points[ik.points.clone()],
                    &mut buffers.locals,
                    &mut buffers.model_from_joint,
                )
            };
            for range in &ik.followers {
                local_to_model_range_lanes(
                    parents,
                    &buffers.locals,
                    range.clone(),
                    &mut buffers.model_from_joint,
                );
            }
        }
    }
}

/// [`rotation_of`] lane by lane (it branches on the matrix; a few joints a frame).
fn rotation_lanes(model: &LAffine) -> LQuat {
    LQuat::from_lanes(core::array::from_fn(|i| rotation_of(&model.lane(i))))
}
