//! Building a built-in demo's setup: manipulators by name, their rest values and values
//! moved from rest, sets and markers.

use glam::{DQuat, DVec3};

use esk_core::{Character, ManipulatorId, ManipulatorValue, Marker, MarkerOutputs, SetId, Setup};

/// A setup being built on a built-in character, its manipulators looked up by name.
pub(crate) struct Rig<'a> {
    pub character: &'a Character,
    pub setup: Setup,
}

impl Rig<'_> {
    pub(crate) fn id(&self, name: &str) -> ManipulatorId {
        self.setup.manipulator_by_name(name).unwrap_or_else(|| panic!("manipulator {name}"))
    }

    pub(crate) fn rest(&self, name: &str) -> ManipulatorValue {
        let m = self.setup.manipulator(self.id(name)).expect("exists");
        m.rest_value(&self.character.skeleton, &self.character.rest_model)
    }

    pub(crate) fn set(&mut self, name: &str, manipulators: &[&str], controller: DVec3) -> SetId {
        let ids = manipulators.iter().map(|m| self.id(m)).collect();
        self.setup.set_add_individual(self.character, name, ids, controller).expect("valid set")
    }

    pub(crate) fn marker(&mut self, set: SetId, position: DVec3, outputs: MarkerOutputs) {
        self.setup.marker_add(set, Marker { position, outputs }).expect("valid marker");
    }

    /// An IK target `offset` from the rest target, the end joint turned by `rotation`.
    pub(crate) fn target(&self, handle: &str, offset: DVec3, rotation: DQuat) -> ManipulatorValue {
        let rest = self.rest(handle);
        ManipulatorValue {
            translation: rest.translation + offset,
            rotation: rotation * rest.rotation,
        }
    }

    pub(crate) fn turned(&self, joint: &str, rotation: DQuat) -> ManipulatorValue {
        let rest = self.rest(joint);
        ManipulatorValue { translation: rest.translation, rotation: rotation * rest.rotation }
    }
}
