//! One frame's read-only view of the studio, which every panel draws from.

use esk_core::{Camera, ManipulatorId, ManipulatorKind, Session, SetId, locator_frame};
use glam::DVec3;

use crate::autosave::Autosave;
use crate::state::{Clock, Document, Mode, Posing, Recording, Selection, View};

/// The document and the studio's state, borrowed for one frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StudioCtx<'a> {
    pub session: &'a Session,
    pub document: &'a Document,
    pub mode: Mode,
    pub selection: &'a Selection,
    pub clock: &'a Clock,
    pub view: &'a View,
    pub recording: &'a Recording,
    pub posing: &'a Posing,
    /// Controllers (driven ones too) outside the region their markers cover.
    pub outside: &'a [SetId],
    pub status: &'a str,
    /// Gamepads and the latest value of every input source.
    pub devices: &'a crate::devices::Devices,
    /// The wall clock of this frame (seconds).
    pub now: f64,
}

impl StudioCtx<'_> {
    pub fn selected(&self) -> Option<SetId> {
        self.selection.set
    }

    /// Frames in the timeline (at least one).
    pub fn frames(&self) -> f64 {
        frames(self.session)
    }

    pub fn fps(&self) -> f64 {
        f64::from(self.session.project().performance.timeline.fps)
    }

    pub fn unsaved(&self) -> bool {
        self.session.revision() != self.document.saved_revision
    }

    pub fn autosave(&self) -> &Autosave {
        &self.document.autosave
    }

    /// Whether a take (or a pass) is being recorded.
    pub fn take_live(&self) -> bool {
        self.session.recorder().take().is_some()
    }

    /// Whether a pass of bindings is being recorded.
    pub fn pass_live(&self) -> bool {
        self.recording.pass.is_some()
    }

    pub fn camera(&self) -> Camera {
        self.view.camera()
    }

    /// A world point in `set`'s frame, from the evaluated state.
    pub fn world_to_set_frame(&self, set: SetId, world: DVec3) -> Option<DVec3> {
        world_to_set_frame(self.session, set, world)
    }

    /// The manipulator whose handles show: the one last activated, else the selected
    /// individual set's first.
    pub fn active_manipulator(&self) -> Option<ManipulatorId> {
        let setup = &self.session.project().setup;
        let chosen = self.selection.manipulator.filter(|id| setup.manipulator(*id).is_ok());
        chosen.or_else(|| {
            let set = setup.set(self.selected()?).ok()?;
            match &set.kind {
                esk_core::SetKind::Individual { manipulators } => manipulators.first().copied(),
                esk_core::SetKind::Synchronizing { .. } => None,
            }
        })
    }

    /// Where a manipulator's handle is: a rotating joint's bone tip (the mean of its
    /// children), else the joint, IK target or locator itself.
    pub fn handle_world(&self, id: ManipulatorId) -> Option<DVec3> {
        handle_world(self.session, id)
    }
}

/// The manipulator on `joint`: a joint manipulator of it, an IK handle ending at it, or a
/// locator under it (in that order).
pub(crate) fn manipulator_on(session: &Session, joint: esk_rig::JointId) -> Option<ManipulatorId> {
    let setup = &session.project().setup;
    let find = |wanted: fn(&ManipulatorKind, esk_rig::JointId) -> bool| {
        setup.manipulators().find(|(_, m)| wanted(&m.kind, joint)).map(|(id, _)| id)
    };
    find(|k, j| matches!(k, ManipulatorKind::Joint { joint, .. } if *joint == j))
        .or_else(|| find(|k, j| matches!(k, ManipulatorKind::Ik(ik) if ik.end == j)))
        .or_else(|| {
            find(|k, j| matches!(k, ManipulatorKind::Locator { parent: Some(p), .. } if *p == j))
        })
}

/// Evaluation buffers of a panel's own, made again after any edit (a setup edit recompiles the
/// evaluator, and its buffers' shape goes with it), keyed by the session's revision.
pub(crate) fn own_buffers<'a>(
    buffers: &'a mut Option<(u64, esk_core::EvalBuffers)>,
    session: &Session,
) -> &'a mut esk_core::EvalBuffers {
    let revision = session.revision();
    if buffers.as_ref().is_none_or(|(at, _)| *at != revision) {
        *buffers = Some((revision, session.evaluator().buffers()));
    }
    &mut buffers.as_mut().expect("made above").1
}

/// Frames in the session's timeline (at least one).
pub(crate) fn frames(session: &Session) -> f64 {
    f64::from(session.project().performance.timeline.frames.max(1))
}

/// A world point in `set`'s frame, from the session's evaluated state.
pub(crate) fn world_to_set_frame(session: &Session, set: SetId, world: DVec3) -> Option<DVec3> {
    let evaluator = session.evaluator();
    let slot = evaluator.slot(set)?;
    let frame = evaluator.world_from_frame(slot, &session.buffers().model_from_joint);
    Some(frame.inverse().transform_point3(world))
}

/// Where `set`'s controller is in the world, in the session's evaluated state.
pub(crate) fn controller_world(session: &Session, set: SetId) -> Option<DVec3> {
    let evaluator = session.evaluator();
    let slot = evaluator.slot(set)?;
    let buffers = session.buffers();
    let world = evaluator
        .world_from_frame(slot, &buffers.model_from_joint)
        .transform_point3(buffers.controllers[slot]);
    Some(world)
}

/// Where a manipulator's handle is in the session's evaluated state (see
/// [`StudioCtx::handle_world`]).
pub(crate) fn handle_world(session: &Session, id: ManipulatorId) -> Option<DVec3> {
    let manipulator = session.project().setup.manipulator(id).ok()?;
    let evaluator = session.evaluator();
    let buffers = session.buffers();
    let model = &buffers.model_from_joint;
    let value = buffers.values[evaluator.manipulator_slot(id)?];
    let skeleton = evaluator.skeleton();
    Some(match manipulator.kind {
        ManipulatorKind::Joint { joint, .. } => {
            let pivot = model[joint.index()].translation;
            let mut children = skeleton.children(joint).peekable();
            if manipulator.mask.any_translation() || children.peek().is_none() {
                pivot
            } else {
                // Out along the bone, at least a lever long enough to turn it gently.
                let (sum, count) = children
                    .fold((DVec3::ZERO, 0), |(s, n), c| (s + model[c.index()].translation, n + 1));
                let tip = sum / f64::from(count);
                let lever = 0.08 * session.character().rest_extent();
                let along = tip - pivot;
                pivot + along.normalize_or(DVec3::Y) * along.length().max(lever)
            }
        }
        ManipulatorKind::Ik(ik) => ik.space_frame(model).transform_point3(value.translation),
        ManipulatorKind::Locator { parent, axes, .. } => {
            locator_frame(parent.map(|p| &model[p.index()]), axes)
                .transform_point3(value.translation)
        }
        // A curve's own handle (its rolls) sits on the chain's end.
        ManipulatorKind::Curve(curve) => model[curve.end.index()].translation,
    })
}
