//! Pose mode from a frame of an imported clip: each manipulator of the selected set takes the
//! clip's value for the joint of the same name (a joint's local rotation, and translation when
//! its mask has it; an IK handle's end joint in its space joint's frame). The clip is a .bvh,
//! .glb/.gltf (first clip) or .amc (with the .asf beside it).

use std::path::Path;

use esk_core::{ManipulatorKind, ManipulatorValue, SetKind};
use esk_io::{Motion, MotionReadOptions};
use esk_rig::{local_to_model, rigid};
use glam::DAffine3;

use crate::app::Studio;

impl Studio {
    /// A cycle puppet named `name` from the clip at `path` (of this character's skeleton, by
    /// joint name) in the bank edited: one Undo step; the new set is selected.
    pub fn cycle_set_from_clip(&mut self, path: &Path, name: &str) -> Result<String, String> {
        let (motion, _) =
            Motion::read(path, &MotionReadOptions::default()).map_err(|e| e.to_string())?;
        let character = self.session.character();
        let names =
            |s: &esk_rig::Skeleton| s.joints().map(|j| s.name(j).to_owned()).collect::<Vec<_>>();
        if names(&motion.skeleton) != names(&character.skeleton) {
            return Err(format!(
                "{}: a cycle set is made from a clip of this character; its joints differ",
                path.display()
            ));
        }
        let roles = esk_core::paper::imitate::map_roles(&character.skeleton, &[])
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let locals: Vec<Vec<esk_rig::Transform>> =
            (0..motion.frames()).map(|f| motion.frame(f).to_vec()).collect();
        let setup = &self.session.project().setup;
        let bank = setup.bank(self.selection.bank(setup)).map_err(|e| e.to_string())?.name.clone();
        let made = esk_core::paper::puppet::cycle_set(
            character,
            setup,
            (&locals, 1.0 / motion.frame_time_s),
            &roles,
            name,
            &bank,
            esk_core::paper::puppet::DEFAULT_PHASES,
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
        let period = made.cycle.period;
        if !self.execute(made.command) {
            return Err(self.status.clone());
        }
        self.selection.set = self.session.project().setup.set_by_name(name);
        Ok(format!("Cycle set {name} in {bank}: the clip's {period}-frame cycle on a ring"))
    }

    /// Types the clip path and frame of the "Pose from clip" row (and the Banks tab's cycle clip).
    pub fn set_clip(&mut self, path: &Path, frame: usize) {
        self.panels.design.clip_path = path.display().to_string();
        self.panels.design.clip_frame = frame;
        self.panels.banks.clip = path.display().to_string();
    }

    /// Holds the selected set's manipulators at frame `frame` of the clip in `path`; says how
    /// many it matched by joint name.
    pub fn pose_from_clip(&mut self, path: &Path, frame: usize) -> Result<String, String> {
        let set_id = self.selection.set.ok_or("select a set first")?;
        let setup = &self.session.project().setup;
        let set = setup.set(set_id).map_err(|e| e.to_string())?;
        let SetKind::Individual { manipulators } = &set.kind else {
            return Err("a synchronizing set is posed by its children's controllers".into());
        };
        // Read as `esk convert` reads it: BVH, the first glTF clip at its key rate, or AMC.
        let (motion, _) =
            Motion::read(path, &MotionReadOptions::default()).map_err(|e| e.to_string())?;
        if frame >= motion.frames() {
            return Err(format!("{}: frame {frame} of {} frames", path.display(), motion.frames()));
        }
        let clip = &motion.skeleton;
        let locals = motion.frame(frame);
        let mut model = vec![DAffine3::IDENTITY; clip.len()];
        local_to_model(clip, locals, &mut model);
        let skeleton = &self.session.character().skeleton;
        let in_clip = |joint: esk_rig::JointId| clip.find(skeleton.name(joint));
        let mut held = Vec::new();
        for id in manipulators {
            let Ok(manipulator) = setup.manipulator(*id) else { continue };
            let Some(slot) = self.session.evaluator().manipulator_slot(*id) else { continue };
            let mut value: ManipulatorValue = self.session.buffers().values[slot];
            let matched = match manipulator.kind {
                ManipulatorKind::Joint { joint, .. } => in_clip(joint).map(|c| {
                    let local = locals[c.index()];
                    value.rotation = local.rotation;
                    if manipulator.mask.any_translation() {
                        value.translation = local.translation;
                    }
                }),
                ManipulatorKind::Ik(ik) => in_clip(ik.end).map(|end| {
                    let space = ik.frame_of(ik.space.and_then(in_clip).map(|s| &model[s.index()]));
                    let (_, rotation, translation) = (space.inverse() * rigid(&model[end.index()]))
                        .to_scale_rotation_translation();
                    value.translation = translation;
                    value.rotation = rotation.normalize();
                }),
                // Neither a locator nor a curve's rolls are in a clip.
                ManipulatorKind::Locator { .. } | ManipulatorKind::Curve(_) => None,
            };
            if matched.is_some() {
                held.push((*id, value));
            }
        }
        let matched = held.len();
        self.posing.values.extend(held);
        Ok(format!(
            "Posed {matched} of {} manipulators from {} frame {frame}",
            manipulators.len(),
            path.display()
        ))
    }
}
