//! The editable document: manipulators, sets of spatial keyframes and their hierarchy. Every
//! edit is validated here; [`crate::Evaluator`] compiles a setup for evaluation.

use std::collections::{BTreeMap, BTreeSet};

use esk_rbf::FitOptions;
use esk_rig::{JointId, Skeleton};
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::character::Character;
use crate::manipulator::{
    ChannelMask, CurvePoints, IkHandle, Manipulator, ManipulatorId, ManipulatorKind,
    ManipulatorValue, Pole, SpaceAxes,
};
use crate::rotation::RotationMode;

/// Identifies a set (and its one controller) within a setup; stable across edits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct SetId(pub u32);

/// Identifies a bank (one motion category: idle, walk, run…) within a setup; stable across
/// edits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct BankId(pub u32);

/// A motion category: a full hierarchy of sets over the manipulators every bank shares. Only
/// one bank plays at a time; a manipulator no set of it drives holds its rest value there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bank {
    /// Display name, unique in the setup ("walk").
    pub name: String,
}

/// What a set's markers drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SetKind {
    /// Markers → channels of these manipulators.
    Individual {
        /// The manipulators every marker poses, in marker-output order.
        manipulators: Vec<ManipulatorId>,
    },
    /// Markers → positions of these sets' controllers (translation only).
    Synchronizing {
        /// The sets whose controllers every marker places, in marker-output order.
        children: Vec<SetId>,
    },
}

/// What a marker stores besides its position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum MarkerOutputs {
    /// Individual set: one value per manipulator, in the set's manipulator order.
    Pose(Vec<ManipulatorValue>),
    /// Synchronizing set: one controller position per child, each in that child's own frame.
    Controllers(Vec<DVec3>),
}

/// A spatial keyframe: a position in the set's frame registered with outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Position in the set's frame, scene units.
    pub position: DVec3,
    /// The registered pose or child controller positions.
    pub outputs: MarkerOutputs,
}

/// How a set interpolates; saved with the set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct SetOptions {
    /// Kernel, widths, tail and smoothing.
    pub fit: FitOptions,
    /// How rotations become channels.
    pub rotation: RotationMode,
}

impl SetOptions {
    /// The paper as printed: Hardy multiquadric without a tail, Euler channels.
    pub fn faithful() -> Self {
        Self { fit: FitOptions::faithful(), rotation: RotationMode::Euler }
    }
}

/// A set of spatial keyframes with its controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpatialSet {
    /// Display name of the set.
    pub name: String,
    /// Display name of its controller (the set's name unless renamed, e.g. "Crawling").
    pub controller_name: String,
    /// What the markers drive.
    pub kind: SetKind,
    /// The spatial keyframes.
    pub markers: Vec<Marker>,
    /// Interpolation settings.
    pub options: SetOptions,
    /// The controller's resting position in the set's frame.
    pub controller: DVec3,
    /// The bank (motion category) the set belongs to; a synchronizing set and its children
    /// share one.
    pub bank: BankId,
}

/// The space a set's controller and markers live in (DESIGN §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Frame {
    /// Model/world space: the one global set, which drives the root.
    World,
    /// The rigid frame (rotation + translation, scale dropped) of a joint.
    Joint(JointId),
}

/// A rejected edit, with what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// No manipulator has this id.
    #[error("no manipulator {0:?}")]
    UnknownManipulator(ManipulatorId),
    /// No set has this id.
    #[error("no set {0:?}")]
    UnknownSet(SetId),
    /// A marker index beyond the set's markers.
    #[error("no marker {index} in set {set:?}")]
    UnknownMarker {
        /// The set.
        set: SetId,
        /// The index asked for.
        index: usize,
    },
    /// A joint index beyond the skeleton.
    #[error("joint {joint} does not exist in the skeleton")]
    UnknownJoint {
        /// The joint index.
        joint: u32,
    },
    /// A manipulator name already taken.
    #[error("a manipulator is already called {0:?}")]
    DuplicateName(String),
    /// DESIGN §1: a joint is a joint manipulator or inside one IK chain, never both.
    #[error(
        "joint {joint:?} is already driven by manipulator {by:?}; a joint is a joint manipulator or in one IK chain, never both"
    )]
    JointConflict {
        /// The joint's name.
        joint: String,
        /// The manipulator that drives it.
        by: String,
    },
    /// An IK chain whose start is not a proper ancestor of its end.
    #[error(
        "IK chain {start:?} → {end:?} is invalid: the start must be a proper ancestor of the end"
    )]
    BadChain {
        /// The chain's start joint.
        start: String,
        /// The chain's end joint.
        end: String,
    },
    /// Removing a manipulator a set still uses (its name, the set's).
    #[error("manipulator {0:?} is used by {1:?}; remove it there first")]
    ManipulatorInUse(String, String),
    /// An IK edit on a manipulator that is not an IK handle.
    #[error("manipulator {0:?} is not an IK handle")]
    NotIk(String),
    /// An IK pole that is not a locator.
    #[error("an IK pole must be a locator manipulator, and {0:?} is not")]
    NotALocator(String),
    /// A set given a second synchronizing parent (its name, the parent's).
    #[error("set {0:?} is already driven by synchronizing set {1:?}")]
    AlreadyDriven(String, String),
    /// A set with nothing to drive.
    #[error("a set needs at least one manipulator or child")]
    EmptySet,
    /// A channel mask that exposes no channel.
    #[error("manipulator {0:?} would drive no channel")]
    EmptyMask(String),
    /// A synchronizing set among its own children.
    #[error("set {0:?} cannot synchronize itself")]
    SelfReference(String),
    /// DESIGN §4: the evaluation graph (tree ∪ frame edges) must be acyclic.
    #[error("this would make a cycle: {0}; a set cannot move the frame of a set that drives it")]
    Cycle(String),
    /// A marker's outputs that do not fit the set.
    #[error("marker outputs do not match set {set:?}: expected {expected} {what}, got {found}")]
    OutputsMismatch {
        /// The set's controller name.
        set: String,
        /// What was counted ("manipulator values", "child positions").
        what: &'static str,
        /// How many the set needs.
        expected: usize,
        /// How many the marker had.
        found: usize,
    },
    /// A value that must be finite is not.
    #[error("{what} is not finite")]
    NonFinite {
        /// The value, as the message names it.
        what: &'static str,
    },
    /// Manipulators belong to individual sets; a synchronizing set drives controllers.
    #[error("set {0:?} synchronizes other sets' controllers; manipulators go in individual sets")]
    NotIndividual(String),
    /// No bank has this id.
    #[error("no bank {0:?}")]
    UnknownBank(BankId),
    /// A bank name already taken, or empty.
    #[error("a bank is already called {0:?} (bank names are unique and not empty)")]
    BankName(String),
    /// A set name already taken, or empty.
    #[error("a set is already called {0:?} (set names are unique and not empty)")]
    SetName(String),
    /// A bank that still holds sets, or the last bank.
    #[error("bank {0:?} cannot be removed: {1}")]
    BankInUse(String, &'static str),
    /// A synchronizing set and its children in different banks.
    #[error(
        "set {child:?} is in another bank than its synchronizing set {set:?}; a hierarchy lives in one bank"
    )]
    BankMismatch {
        /// The synchronizing set.
        set: String,
        /// The child in another bank.
        child: String,
    },
    /// Moving a set that a synchronizing set drives (move the top of its hierarchy).
    #[error("set {0:?} is driven by {1:?}: move the top of its hierarchy to another bank")]
    NotTop(String, String),
    /// A manipulator that is not in the set.
    #[error("manipulator {manipulator:?} is not in set {set:?}")]
    NotInSet {
        /// The manipulator's name.
        manipulator: String,
        /// The set's controller name.
        set: String,
    },
}

/// The editable setup: manipulators, sets and banks with stable ids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Setup {
    manipulators: BTreeMap<ManipulatorId, Manipulator>,
    sets: BTreeMap<SetId, SpatialSet>,
    banks: BTreeMap<BankId, Bank>,
    next_manipulator: u32,
    next_set: u32,
    next_bank: u32,
}

/// The name of the one bank a new setup (or one from before banks) has.
pub const FIRST_BANK_NAME: &str = "main";

impl Default for Setup {
    /// An empty setup with one bank, [`FIRST_BANK_NAME`].
    fn default() -> Self {
        Self {
            manipulators: BTreeMap::new(),
            sets: BTreeMap::new(),
            banks: BTreeMap::from([(BankId(0), Bank { name: FIRST_BANK_NAME.to_owned() })]),
            next_manipulator: 0,
            next_set: 0,
            next_bank: 1,
        }
    }
}

/// What `marker_add` did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerAdded {
    /// A new marker at this index.
    New(usize),
    /// The position was within 1e-6 × the largest marker distance of marker `index`, whose pose
    /// was replaced.
    Replaced(usize),
}

impl Setup {
    /// An empty setup.
    pub fn new() -> Self {
        Self::default()
    }

    /// All manipulators, by id.
    pub fn manipulators(&self) -> impl Iterator<Item = (ManipulatorId, &Manipulator)> {
        self.manipulators.iter().map(|(id, m)| (*id, m))
    }

    /// All sets, by id.
    pub fn sets(&self) -> impl Iterator<Item = (SetId, &SpatialSet)> {
        self.sets.iter().map(|(id, s)| (*id, s))
    }

    /// All banks, by id (the order number keys pick them in).
    pub fn banks(&self) -> impl Iterator<Item = (BankId, &Bank)> {
        self.banks.iter().map(|(id, b)| (*id, b))
    }

    /// One bank.
    pub fn bank(&self, id: BankId) -> Result<&Bank, SetupError> {
        self.banks.get(&id).ok_or(SetupError::UnknownBank(id))
    }

    /// The first bank by id: where sets go when no bank is named.
    pub fn first_bank(&self) -> BankId {
        *self.banks.keys().next().expect("a setup always has a bank")
    }

    /// The bank called `name`.
    pub fn bank_by_name(&self, name: &str) -> Option<BankId> {
        self.banks.iter().find(|(_, b)| b.name == name).map(|(id, _)| *id)
    }

    /// The sets of one bank, by id.
    pub fn sets_in(&self, bank: BankId) -> impl Iterator<Item = (SetId, &SpatialSet)> {
        self.sets().filter(move |(_, s)| s.bank == bank)
    }

    /// Adds an empty bank.
    pub fn bank_add(&mut self, name: &str) -> Result<BankId, SetupError> {
        self.check_bank_name(name)?;
        let id = BankId(self.next_bank);
        self.banks.insert(id, Bank { name: name.to_owned() });
        self.next_bank += 1;
        Ok(id)
    }

    /// Renames a bank; returns the old name.
    pub fn bank_rename(&mut self, id: BankId, name: &str) -> Result<String, SetupError> {
        self.bank(id)?;
        if self.banks[&id].name != name {
            self.check_bank_name(name)?;
        }
        let bank = self.banks.get_mut(&id).expect("checked above");
        Ok(std::mem::replace(&mut bank.name, name.to_owned()))
    }

    /// Removes an empty bank that is not the last one.
    pub fn bank_remove(&mut self, id: BankId) -> Result<Bank, SetupError> {
        let name = self.bank(id)?.name.clone();
        if self.sets.values().any(|s| s.bank == id) {
            return Err(SetupError::BankInUse(name, "it holds sets; move or delete them first"));
        }
        if self.banks.len() == 1 {
            return Err(SetupError::BankInUse(name, "a setup keeps at least one bank"));
        }
        Ok(self.banks.remove(&id).expect("checked above"))
    }

    fn check_bank_name(&self, name: &str) -> Result<(), SetupError> {
        if name.trim().is_empty() || self.banks.values().any(|b| b.name == name) {
            return Err(SetupError::BankName(name.to_owned()));
        }
        Ok(())
    }

    /// Moves a top set and every set below it to `bank`; returns the bank it was in. Refused
    /// if a manipulator of the hierarchy is already driven by a set of `bank`, or the move
    /// makes a cycle there.
    pub fn set_move_to_bank(
        &mut self,
        skeleton: &Skeleton,
        id: SetId,
        bank: BankId,
    ) -> Result<BankId, SetupError> {
        let set = self.set(id)?;
        let old = set.bank;
        if let Some(parent) = self.parent(id) {
            return Err(SetupError::NotTop(set.name.clone(), self.sets[&parent].name.clone()));
        }
        self.bank(bank)?;
        let tree = self.hierarchy(id);
        for &member in &tree {
            if let SetKind::Individual { manipulators } = &self.sets[&member].kind {
                for &m in manipulators {
                    if let Some(owner) = self.set_of_manipulator(bank, m) {
                        let name = self.manipulator(m)?.name.clone();
                        return Err(SetupError::ManipulatorInUse(
                            name,
                            self.sets[&owner].name.clone(),
                        ));
                    }
                }
            }
        }
        let assign = |setup: &mut Self, to: BankId| {
            for member in &tree {
                setup.sets.get_mut(member).expect("listed").bank = to;
            }
        };
        assign(self, bank);
        if let Err(e) = self.evaluation_order(skeleton) {
            assign(self, old);
            return Err(e);
        }
        Ok(old)
    }

    /// `id` and every set below it, parents before children.
    pub fn hierarchy(&self, id: SetId) -> Vec<SetId> {
        let mut tree = vec![id];
        let mut next = 0;
        while next < tree.len() {
            if let Some(SpatialSet { kind: SetKind::Synchronizing { children }, .. }) =
                self.sets.get(&tree[next])
            {
                tree.extend(children.iter().copied());
            }
            next += 1;
        }
        tree
    }

    /// One manipulator.
    pub fn manipulator(&self, id: ManipulatorId) -> Result<&Manipulator, SetupError> {
        self.manipulators.get(&id).ok_or(SetupError::UnknownManipulator(id))
    }

    /// One set.
    pub fn set(&self, id: SetId) -> Result<&SpatialSet, SetupError> {
        self.sets.get(&id).ok_or(SetupError::UnknownSet(id))
    }

    /// The set called `name`.
    pub fn set_by_name(&self, name: &str) -> Option<SetId> {
        self.sets.iter().find(|(_, s)| s.name == name).map(|(id, _)| *id)
    }

    /// The manipulator called `name`.
    pub fn manipulator_by_name(&self, name: &str) -> Option<ManipulatorId> {
        self.manipulators.iter().find(|(_, m)| m.name == name).map(|(id, _)| *id)
    }

    /// Adds a manipulator after checking its joints exist and no joint is driven twice.
    pub fn manipulator_add(
        &mut self,
        skeleton: &Skeleton,
        manipulator: Manipulator,
    ) -> Result<ManipulatorId, SetupError> {
        if self.manipulators.values().any(|m| m.name == manipulator.name) {
            return Err(SetupError::DuplicateName(manipulator.name));
        }
        check_joints(skeleton, &manipulator)?;
        if let ManipulatorKind::Ik(IkHandle { pole: Pole::Locator(pole), .. }) = manipulator.kind
            && !matches!(self.manipulator(pole)?.kind, ManipulatorKind::Locator { .. })
        {
            return Err(SetupError::NotALocator(self.manipulator(pole)?.name.clone()));
        }
        if let ManipulatorKind::Curve(curve) = manipulator.kind {
            self.check_curve_points(&manipulator.name, &curve.points, None)?;
        }
        for joint in manipulator.driven_joints(skeleton) {
            if let Some(other) =
                self.manipulators.values().find(|m| m.driven_joints(skeleton).contains(&joint))
            {
                return Err(SetupError::JointConflict {
                    joint: skeleton.name(joint).to_owned(),
                    by: other.name.clone(),
                });
            }
        }
        let id = ManipulatorId(self.next_manipulator);
        self.next_manipulator += 1;
        self.manipulators.insert(id, manipulator);
        Ok(id)
    }

    /// Removes a manipulator that no set uses, no IK handle has as its pole and no curve as a
    /// control point.
    pub fn manipulator_remove(&mut self, id: ManipulatorId) -> Result<Manipulator, SetupError> {
        let manipulator = self.manipulator(id)?;
        let pole_of = self.manipulators.values().find(|m| match m.kind {
            ManipulatorKind::Ik(IkHandle { pole: Pole::Locator(p), .. }) => p == id,
            ManipulatorKind::Curve(curve) => curve.points.as_slice().contains(&id),
            _ => false,
        });
        if let Some(handle) = pole_of {
            return Err(SetupError::ManipulatorInUse(
                manipulator.name.clone(),
                handle.name.clone(),
            ));
        }
        if let Some(&set) = self.sets_of_manipulator(id).first() {
            return Err(SetupError::ManipulatorInUse(
                manipulator.name.clone(),
                self.sets[&set].name.clone(),
            ));
        }
        Ok(self.manipulators.remove(&id).expect("checked above"))
    }

    /// Changes which channels a manipulator exposes to its set (markers keep every channel's
    /// value, so nothing is lost); returns the old mask.
    pub fn manipulator_set_mask(
        &mut self,
        id: ManipulatorId,
        mask: ChannelMask,
    ) -> Result<ChannelMask, SetupError> {
        let manipulator =
            self.manipulators.get_mut(&id).ok_or(SetupError::UnknownManipulator(id))?;
        if mask == ChannelMask::NONE {
            return Err(SetupError::EmptyMask(manipulator.name.clone()));
        }
        Ok(std::mem::replace(&mut manipulator.mask, mask))
    }

    /// Sets the axes an IK handle's target is measured along; returns the old ones. Marker
    /// values stay as registered (they are read along the new axes).
    pub fn ik_set_axes(
        &mut self,
        id: ManipulatorId,
        axes: SpaceAxes,
    ) -> Result<SpaceAxes, SetupError> {
        let manipulator =
            self.manipulators.get_mut(&id).ok_or(SetupError::UnknownManipulator(id))?;
        match &mut manipulator.kind {
            ManipulatorKind::Ik(ik) => Ok(std::mem::replace(&mut ik.axes, axes)),
            _ => Err(SetupError::NotIk(manipulator.name.clone())),
        }
    }

    /// The individual set of `bank` that drives `manipulator`, if any (each bank drives a
    /// manipulator from at most one set).
    pub fn set_of_manipulator(&self, bank: BankId, manipulator: ManipulatorId) -> Option<SetId> {
        self.sets_in(bank).find_map(|(id, s)| match &s.kind {
            SetKind::Individual { manipulators } if manipulators.contains(&manipulator) => Some(id),
            _ => None,
        })
    }

    /// Every individual set that drives `manipulator`, one per bank at most.
    pub fn sets_of_manipulator(&self, manipulator: ManipulatorId) -> Vec<SetId> {
        self.sets()
            .filter(|(_, s)| {
                matches!(&s.kind, SetKind::Individual { manipulators } if manipulators.contains(&manipulator))
            })
            .map(|(id, _)| id)
            .collect()
    }

    /// The synchronizing set that drives `set`'s controller, if any.
    pub fn parent(&self, set: SetId) -> Option<SetId> {
        self.sets.iter().find_map(|(id, s)| match &s.kind {
            SetKind::Synchronizing { children } if children.contains(&set) => Some(*id),
            _ => None,
        })
    }

    /// Whether `set`'s controller is performed directly (no synchronizing set drives it).
    pub fn is_top(&self, set: SetId) -> bool {
        self.parent(set).is_none()
    }

    /// Creates an individual set over `manipulators` in the first bank with its controller at
    /// `controller` (set frame).
    pub fn set_add_individual(
        &mut self,
        character: &Character,
        name: &str,
        manipulators: Vec<ManipulatorId>,
        controller: DVec3,
    ) -> Result<SetId, SetupError> {
        let bank = self.first_bank();
        self.set_add_individual_in(character, bank, name, manipulators, controller)
    }

    /// Creates an individual set in `bank` over `manipulators` (none driven by another set of
    /// that bank) with its controller at `controller` (set frame).
    pub fn set_add_individual_in(
        &mut self,
        character: &Character,
        bank: BankId,
        name: &str,
        manipulators: Vec<ManipulatorId>,
        controller: DVec3,
    ) -> Result<SetId, SetupError> {
        self.bank(bank)?;
        if manipulators.is_empty() {
            return Err(SetupError::EmptySet);
        }
        for &m in &manipulators {
            let manipulator = self.manipulator(m)?;
            if let Some(set) = self.set_of_manipulator(bank, m) {
                return Err(SetupError::ManipulatorInUse(
                    manipulator.name.clone(),
                    self.sets[&set].name.clone(),
                ));
            }
        }
        let kind = SetKind::Individual { manipulators };
        self.insert_checked(character, bank, name, kind, controller)
    }

    /// Creates a synchronizing set over the controllers of `children`, in their bank.
    pub fn set_add_synchronizing(
        &mut self,
        character: &Character,
        name: &str,
        children: Vec<SetId>,
        controller: DVec3,
    ) -> Result<SetId, SetupError> {
        let Some(&first) = children.first() else {
            return Err(SetupError::EmptySet);
        };
        let bank = self.set(first)?.bank;
        for &child in &children {
            let set = self.set(child)?;
            if let Some(parent) = self.parent(child) {
                return Err(SetupError::AlreadyDriven(
                    set.name.clone(),
                    self.sets[&parent].name.clone(),
                ));
            }
            if set.bank != bank {
                return Err(SetupError::BankMismatch {
                    set: name.to_owned(),
                    child: set.name.clone(),
                });
            }
        }
        let kind = SetKind::Synchronizing { children };
        self.insert_checked(character, bank, name, kind, controller)
    }

    fn insert_checked(
        &mut self,
        character: &Character,
        bank: BankId,
        name: &str,
        kind: SetKind,
        controller: DVec3,
    ) -> Result<SetId, SetupError> {
        if !controller.is_finite() {
            return Err(SetupError::NonFinite { what: "the controller position" });
        }
        let id = SetId(self.next_set);
        let set = SpatialSet {
            name: name.to_owned(),
            controller_name: name.to_owned(),
            kind,
            markers: Vec::new(),
            options: SetOptions::default(),
            controller,
            bank,
        };
        self.sets.insert(id, set);
        if let Err(e) = self.evaluation_order(&character.skeleton) {
            self.sets.remove(&id);
            return Err(e);
        }
        self.next_set += 1;
        Ok(id)
    }

    /// Adds a manipulator to an individual set; every existing marker is back-filled with
    /// `value` (the manipulator's value when it joined), so earlier poses keep it still.
    pub fn set_add_manipulator(
        &mut self,
        id: SetId,
        manipulator: ManipulatorId,
        value: ManipulatorValue,
    ) -> Result<(), SetupError> {
        let name = self.manipulator(manipulator)?.name.clone();
        if let Some(owner) = self.set_of_manipulator(self.set(id)?.bank, manipulator) {
            return Err(SetupError::ManipulatorInUse(name, self.sets[&owner].name.clone()));
        }
        if !value.translation.is_finite() || !value.rotation.is_finite() {
            return Err(SetupError::NonFinite { what: "the manipulator's value" });
        }
        let set = self.set_mut(id)?;
        let SetKind::Individual { manipulators } = &mut set.kind else {
            return Err(SetupError::NotIndividual(set.name.clone()));
        };
        manipulators.push(manipulator);
        for marker in &mut set.markers {
            if let MarkerOutputs::Pose(values) = &mut marker.outputs {
                values.push(value);
            }
        }
        Ok(())
    }

    /// Takes a manipulator out of its individual set with its column of every marker; the set
    /// must keep at least one manipulator. Returns the removed column.
    pub fn set_remove_manipulator(
        &mut self,
        id: SetId,
        manipulator: ManipulatorId,
    ) -> Result<Vec<ManipulatorValue>, SetupError> {
        let name = self.manipulator(manipulator)?.name.clone();
        let set = self.set_mut(id)?;
        let SetKind::Individual { manipulators } = &mut set.kind else {
            return Err(SetupError::NotIndividual(set.name.clone()));
        };
        let Some(column) = manipulators.iter().position(|m| *m == manipulator) else {
            return Err(SetupError::NotInSet { manipulator: name, set: set.name.clone() });
        };
        if manipulators.len() == 1 {
            return Err(SetupError::EmptySet);
        }
        manipulators.remove(column);
        Ok(set
            .markers
            .iter_mut()
            .filter_map(|m| match &mut m.outputs {
                MarkerOutputs::Pose(values) => Some(values.remove(column)),
                MarkerOutputs::Controllers(_) => None,
            })
            .collect())
    }

    /// Deletes a set. A synchronizing set's children become top controllers; a child is
    /// removed from its synchronizing parent together with its column in the parent's markers.
    pub fn set_remove(&mut self, id: SetId) -> Result<SpatialSet, SetupError> {
        self.set(id)?;
        if let Some(parent) = self.parent(id) {
            let parent = self.sets.get_mut(&parent).expect("parent exists");
            if let SetKind::Synchronizing { children } = &mut parent.kind {
                let column = children.iter().position(|c| *c == id).expect("child listed");
                children.remove(column);
                for marker in &mut parent.markers {
                    if let MarkerOutputs::Controllers(positions) = &mut marker.outputs {
                        positions.remove(column);
                    }
                }
            }
        }
        Ok(self.sets.remove(&id).expect("checked above"))
    }

    /// Changes a set's interpolation settings; returns the old ones.
    pub fn set_options(
        &mut self,
        id: SetId,
        options: SetOptions,
    ) -> Result<SetOptions, SetupError> {
        Ok(std::mem::replace(&mut self.set_mut(id)?.options, options))
    }

    /// Renames a set; its controller follows when it bore the set's name (an animator's own
    /// controller name stays). Returns the old name.
    pub fn set_rename(&mut self, id: SetId, name: &str) -> Result<String, SetupError> {
        let old = self.set(id)?.name.clone();
        if old != name && (name.trim().is_empty() || self.set_by_name(name).is_some()) {
            return Err(SetupError::SetName(name.to_owned()));
        }
        let set = self.set_mut(id)?;
        if set.controller_name == old {
            set.controller_name = name.to_owned();
        }
        set.name = name.to_owned();
        Ok(old)
    }

    /// Renames a set's controller; returns the old name.
    pub fn controller_rename(&mut self, id: SetId, name: &str) -> Result<String, SetupError> {
        Ok(std::mem::replace(&mut self.set_mut(id)?.controller_name, name.to_owned()))
    }

    /// The set whose controller is called `name`.
    pub fn set_by_controller(&self, name: &str) -> Option<SetId> {
        self.sets.iter().find(|(_, s)| s.controller_name == name).map(|(id, _)| *id)
    }

    /// Moves a set's resting controller position (set frame); returns the old one.
    pub fn set_controller(&mut self, id: SetId, controller: DVec3) -> Result<DVec3, SetupError> {
        if !controller.is_finite() {
            return Err(SetupError::NonFinite { what: "the controller position" });
        }
        Ok(std::mem::replace(&mut self.set_mut(id)?.controller, controller))
    }

    fn set_mut(&mut self, id: SetId) -> Result<&mut SpatialSet, SetupError> {
        self.sets.get_mut(&id).ok_or(SetupError::UnknownSet(id))
    }

    /// Registers a spatial keyframe. A position within 1e-6 × the largest marker distance of
    /// an existing marker replaces that marker's outputs instead of adding a near-duplicate.
    pub fn marker_add(&mut self, id: SetId, marker: Marker) -> Result<MarkerAdded, SetupError> {
        self.check_marker(id, &marker)?;
        let set = self.set_mut(id)?;
        let largest = set
            .markers
            .iter()
            .flat_map(|a| set.markers.iter().map(move |b| a.position.distance(b.position)))
            .chain(set.markers.iter().map(|a| a.position.distance(marker.position)))
            .fold(0.0, f64::max);
        let near =
            set.markers.iter().position(|m| m.position.distance(marker.position) <= 1e-6 * largest);
        match near {
            Some(index) => {
                set.markers[index].outputs = marker.outputs;
                Ok(MarkerAdded::Replaced(index))
            }
            None => {
                set.markers.push(marker);
                Ok(MarkerAdded::New(set.markers.len() - 1))
            }
        }
    }

    /// Moves marker `index` of set `id` to `position` (set frame); returns the old position.
    pub fn marker_move(
        &mut self,
        id: SetId,
        index: usize,
        position: DVec3,
    ) -> Result<DVec3, SetupError> {
        if !position.is_finite() {
            return Err(SetupError::NonFinite { what: "the marker position" });
        }
        Ok(std::mem::replace(&mut self.marker_mut(id, index)?.position, position))
    }

    /// Replaces the outputs registered at marker `index`; returns the old outputs.
    pub fn marker_repose(
        &mut self,
        id: SetId,
        index: usize,
        outputs: MarkerOutputs,
    ) -> Result<MarkerOutputs, SetupError> {
        let position = self.marker_mut(id, index)?.position;
        self.check_marker(id, &Marker { position, outputs: outputs.clone() })?;
        Ok(std::mem::replace(&mut self.marker_mut(id, index)?.outputs, outputs))
    }

    /// Deletes marker `index`.
    pub fn marker_remove(&mut self, id: SetId, index: usize) -> Result<Marker, SetupError> {
        self.marker_mut(id, index)?;
        Ok(self.set_mut(id)?.markers.remove(index))
    }

    fn marker_mut(&mut self, id: SetId, index: usize) -> Result<&mut Marker, SetupError> {
        self.set_mut(id)?.markers.get_mut(index).ok_or(SetupError::UnknownMarker { set: id, index })
    }

    fn check_marker(&self, id: SetId, marker: &Marker) -> Result<(), SetupError> {
        let set = self.set(id)?;
        if !marker.position.is_finite() {
            return Err(SetupError::NonFinite { what: "the marker position" });
        }
        let (what, expected, found, finite) = match (&set.kind, &marker.outputs) {
            (SetKind::Individual { manipulators }, MarkerOutputs::Pose(values)) => (
                "manipulator values",
                manipulators.len(),
                values.len(),
                values.iter().all(|v| v.translation.is_finite() && v.rotation.is_finite()),
            ),
            (SetKind::Synchronizing { children }, MarkerOutputs::Controllers(positions)) => (
                "controller positions",
                children.len(),
                positions.len(),
                positions.iter().all(|p| p.is_finite()),
            ),
            (SetKind::Individual { manipulators }, _) => {
                ("manipulator values", manipulators.len(), 0, true)
            }
            (SetKind::Synchronizing { children }, _) => {
                ("controller positions", children.len(), 0, true)
            }
        };
        if expected != found || !matches_kind(&set.kind, &marker.outputs) {
            return Err(SetupError::OutputsMismatch {
                set: set.name.clone(),
                what,
                expected,
                found,
            });
        }
        if !finite {
            return Err(SetupError::NonFinite { what: "the marker's outputs" });
        }
        Ok(())
    }

    /// The frame of `set` (DESIGN §4): for an individual set the deepest joint that is an
    /// ancestor-or-self of every manipulator's parent joint (world if any has none); for a
    /// synchronizing set the lowest common ancestor of its children's frames.
    pub fn frame(&self, skeleton: &Skeleton, id: SetId) -> Result<Frame, SetupError> {
        let set = self.set(id)?;
        let frames: Vec<Frame> = match &set.kind {
            SetKind::Individual { manipulators } => manipulators
                .iter()
                .map(|m| {
                    Ok(self
                        .manipulator(*m)?
                        .parent_joint(skeleton)
                        .map_or(Frame::World, Frame::Joint))
                })
                .collect::<Result<_, SetupError>>()?,
            SetKind::Synchronizing { children } => {
                children.iter().map(|c| self.frame(skeleton, *c)).collect::<Result<_, _>>()?
            }
        };
        Ok(common_frame(skeleton, &frames))
    }

    /// Joints moved by the manipulators of an individual set (none for a synchronizing set).
    pub fn driven_joints(
        &self,
        skeleton: &Skeleton,
        id: SetId,
    ) -> Result<Vec<JointId>, SetupError> {
        Ok(match &self.set(id)?.kind {
            SetKind::Individual { manipulators } => manipulators
                .iter()
                .filter_map(|m| self.manipulators.get(m))
                .flat_map(|m| m.driven_joints(skeleton))
                .collect(),
            SetKind::Synchronizing { .. } => Vec::new(),
        })
    }

    /// Sets in evaluation order: the tree edges (synchronizing → child) and the frame edges (a
    /// set after every set of its bank that drives an ancestor-or-self of its frame joint), or
    /// the cycle. Restricted to one bank, it is that bank's order.
    pub fn evaluation_order(&self, skeleton: &Skeleton) -> Result<Vec<SetId>, SetupError> {
        let ids: Vec<SetId> = self.sets.keys().copied().collect();
        let mut after: BTreeMap<SetId, BTreeSet<SetId>> =
            ids.iter().map(|i| (*i, BTreeSet::new())).collect();
        for &id in &ids {
            if let SetKind::Synchronizing { children } = &self.sets[&id].kind {
                for child in children {
                    after.entry(*child).or_default().insert(id);
                }
            }
            if let Frame::Joint(frame) = self.frame(skeleton, id)? {
                // Banks never evaluate together, so frame edges stay inside a bank.
                let bank = self.sets[&id].bank;
                for &other in ids.iter().filter(|o| self.sets[o].bank == bank) {
                    let drives_frame = self
                        .driven_joints(skeleton, other)?
                        .iter()
                        .any(|j| skeleton.is_ancestor_or_self(*j, frame));
                    if drives_frame {
                        after.entry(id).or_default().insert(other);
                    }
                }
            }
        }
        topological(&after, |id| self.sets[&id].name.clone())
    }
}

/// The region a set's markers cover, in its frame: their bounding box grown on every axis by
/// half the mean distance to each marker's nearest neighbour (so a flat layout, markers on a
/// circle say, still has thickness). Outside it the interpolation extrapolates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerRegion {
    /// Lower corner.
    pub min: DVec3,
    /// Upper corner.
    pub max: DVec3,
}

impl MarkerRegion {
    /// Whether `p` (in the set's frame) lies inside or on the box.
    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

impl Setup {
    /// The region of `id`'s markers; `None` with fewer than two markers (nothing to cover).
    pub fn marker_region(&self, id: SetId) -> Option<MarkerRegion> {
        let positions: Vec<DVec3> = self.set(id).ok()?.markers.iter().map(|m| m.position).collect();
        if positions.len() < 2 {
            return None;
        }
        let nearest = |i: usize| {
            positions
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| q.distance(positions[i]))
                .fold(f64::INFINITY, f64::min)
        };
        let margin = 0.5 * (0..positions.len()).map(nearest).sum::<f64>() / positions.len() as f64;
        let (min, max) = positions
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        Some(MarkerRegion { min: min - DVec3::splat(margin), max: max + DVec3::splat(margin) })
    }

    /// The set's cardinal functions: evaluated at a controller position (set frame), each
    /// marker's share of the blend — the output it would give if its pose were 1 and every
    /// other marker's 0. They sum to 1 with a constant or affine tail. `None` without markers
    /// or for a singular layout.
    pub fn marker_weights(&self, id: SetId) -> Option<esk_rbf::Rbf> {
        let set = self.set(id).ok()?;
        let centres: Vec<DVec3> = set.markers.iter().map(|m| m.position).collect();
        if centres.is_empty() {
            return None;
        }
        let identity = esk_rbf::faer::Mat::<f64>::identity(centres.len(), centres.len());
        let (rbf, _) = esk_rbf::try_fit(&centres, identity.as_ref(), &set.options.fit).ok()?;
        Some(rbf)
    }
}

/// Undo support: entries put back exactly as they were, id counters included, so an undone
/// document serialises byte-identically.
impl Setup {
    pub(crate) fn counters(&self) -> [u32; 3] {
        [self.next_manipulator, self.next_set, self.next_bank]
    }

    pub(crate) fn restore_counters(&mut self, [next_manipulator, next_set, next_bank]: [u32; 3]) {
        self.next_manipulator = next_manipulator;
        self.next_set = next_set;
        self.next_bank = next_bank;
    }

    pub(crate) fn banks_snapshot(&self) -> BTreeMap<BankId, Bank> {
        self.banks.clone()
    }

    pub(crate) fn restore_banks(&mut self, banks: BTreeMap<BankId, Bank>) {
        self.banks = banks;
    }

    pub(crate) fn restore_set(&mut self, id: SetId, set: Option<SpatialSet>) {
        match set {
            Some(set) => self.sets.insert(id, set),
            None => self.sets.remove(&id),
        };
    }

    pub(crate) fn restore_manipulator(&mut self, id: ManipulatorId, m: Option<Manipulator>) {
        match m {
            Some(m) => self.manipulators.insert(id, m),
            None => self.manipulators.remove(&id),
        };
    }

    /// Puts a removed marker back at `index` (no coincidence check: it was there before).
    pub(crate) fn marker_insert(
        &mut self,
        id: SetId,
        index: usize,
        marker: Marker,
    ) -> Result<(), SetupError> {
        self.check_marker(id, &marker)?;
        let set = self.set_mut(id)?;
        if index > set.markers.len() {
            return Err(SetupError::UnknownMarker { set: id, index });
        }
        set.markers.insert(index, marker);
        Ok(())
    }

    /// Checks a setup that did not come through the editing methods (a loaded file): every
    /// reference resolves, joints exist, no joint is driven twice, marker outputs match their
    /// sets, ids are below their counters and the evaluation graph is acyclic. The error names
    /// the manipulator or set.
    pub fn validate(&self, skeleton: &Skeleton) -> Result<(), (String, SetupError)> {
        let mut driven: BTreeMap<JointId, &str> = BTreeMap::new();
        for (id, m) in &self.manipulators {
            let at = || format!("manipulator {} ({:?})", id.0, m.name);
            if id.0 >= self.next_manipulator {
                return Err((at(), SetupError::UnknownManipulator(*id)));
            }
            check_joints(skeleton, m).map_err(|e| (at(), e))?;
            if let ManipulatorKind::Ik(IkHandle { pole: Pole::Locator(pole), .. }) = m.kind {
                match self.manipulators.get(&pole) {
                    Some(p) if matches!(p.kind, ManipulatorKind::Locator { .. }) => {}
                    Some(p) => return Err((at(), SetupError::NotALocator(p.name.clone()))),
                    None => return Err((at(), SetupError::UnknownManipulator(pole))),
                }
            }
            if let ManipulatorKind::Curve(curve) = m.kind {
                self.check_curve_points(&m.name, &curve.points, Some(*id))
                    .map_err(|e| (at(), e))?;
            }
            for joint in m.driven_joints(skeleton) {
                if let Some(by) = driven.insert(joint, &m.name) {
                    let joint = skeleton.name(joint).to_owned();
                    return Err((at(), SetupError::JointConflict { joint, by: by.to_owned() }));
                }
            }
        }
        if self.banks.is_empty() {
            return Err((
                "banks".to_owned(),
                SetupError::BankInUse(String::new(), "a setup keeps at least one bank"),
            ));
        }
        let mut names = BTreeSet::new();
        for (id, bank) in &self.banks {
            let at = || format!("bank {} ({:?})", id.0, bank.name);
            if id.0 >= self.next_bank {
                return Err((at(), SetupError::UnknownBank(*id)));
            }
            if bank.name.trim().is_empty() || !names.insert(bank.name.as_str()) {
                return Err((at(), SetupError::BankName(bank.name.clone())));
            }
        }
        let mut owner: BTreeMap<(BankId, ManipulatorId), SetId> = BTreeMap::new();
        let mut parent: BTreeMap<SetId, SetId> = BTreeMap::new();
        for (id, set) in &self.sets {
            let at = || format!("set {} ({:?})", id.0, set.name);
            if id.0 >= self.next_set {
                return Err((at(), SetupError::UnknownSet(*id)));
            }
            self.bank(set.bank).map_err(|e| (at(), e))?;
            if !set.controller.is_finite() {
                return Err((at(), SetupError::NonFinite { what: "the controller position" }));
            }
            match &set.kind {
                SetKind::Individual { manipulators } => {
                    if manipulators.is_empty() {
                        return Err((at(), SetupError::EmptySet));
                    }
                    for m in manipulators {
                        let name = &self.manipulator(*m).map_err(|e| (at(), e))?.name;
                        if let Some(other) = owner.insert((set.bank, *m), *id) {
                            let other = self.sets[&other].name.clone();
                            return Err((at(), SetupError::ManipulatorInUse(name.clone(), other)));
                        }
                    }
                }
                SetKind::Synchronizing { children } => {
                    if children.is_empty() {
                        return Err((at(), SetupError::EmptySet));
                    }
                    for child in children {
                        let child_set = self.set(*child).map_err(|e| (at(), e))?;
                        if child == id {
                            return Err((at(), SetupError::SelfReference(set.name.clone())));
                        }
                        if child_set.bank != set.bank {
                            return Err((
                                at(),
                                SetupError::BankMismatch {
                                    set: set.name.clone(),
                                    child: child_set.name.clone(),
                                },
                            ));
                        }
                        if let Some(other) = parent.insert(*child, *id) {
                            let other = self.sets[&other].name.clone();
                            return Err((
                                at(),
                                SetupError::AlreadyDriven(child_set.name.clone(), other),
                            ));
                        }
                    }
                }
            }
            for (index, marker) in set.markers.iter().enumerate() {
                self.check_marker(*id, marker)
                    .map_err(|e| (format!("set {} ({:?}) marker {index}", id.0, set.name), e))?;
            }
        }
        self.evaluation_order(skeleton).map_err(|e| ("sets".to_owned(), e))?;
        Ok(())
    }
}

fn matches_kind(kind: &SetKind, outputs: &MarkerOutputs) -> bool {
    matches!(
        (kind, outputs),
        (SetKind::Individual { .. }, MarkerOutputs::Pose(_))
            | (SetKind::Synchronizing { .. }, MarkerOutputs::Controllers(_))
    )
}

fn check_joints(skeleton: &Skeleton, manipulator: &Manipulator) -> Result<(), SetupError> {
    let exists = |j: JointId| {
        if j.index() < skeleton.len() {
            Ok(())
        } else {
            Err(SetupError::UnknownJoint { joint: j.0 })
        }
    };
    match manipulator.kind {
        ManipulatorKind::Joint { joint, .. } => exists(joint),
        ManipulatorKind::Ik(ik) => {
            exists(ik.start)?;
            exists(ik.end)?;
            if let Some(space) = ik.space {
                exists(space)?;
            }
            if ik.start == ik.end || skeleton.chain(ik.start, ik.end).is_none() {
                return Err(SetupError::BadChain {
                    start: skeleton.name(ik.start).to_owned(),
                    end: skeleton.name(ik.end).to_owned(),
                });
            }
            Ok(())
        }
        ManipulatorKind::Locator { parent, .. } => parent.map_or(Ok(()), exists),
        ManipulatorKind::Curve(curve) => {
            exists(curve.start)?;
            exists(curve.end)?;
            if curve.start == curve.end || skeleton.chain(curve.start, curve.end).is_none() {
                return Err(SetupError::BadChain {
                    start: skeleton.name(curve.start).to_owned(),
                    end: skeleton.name(curve.end).to_owned(),
                });
            }
            Ok(())
        }
    }
}

impl Setup {
    /// A curve's control points are distinct locators no other curve uses (`curve`: its own id
    /// when it is already in the setup).
    fn check_curve_points(
        &self,
        name: &str,
        points: &CurvePoints,
        curve: Option<ManipulatorId>,
    ) -> Result<(), SetupError> {
        let ids = points.as_slice();
        for (k, id) in ids.iter().enumerate() {
            let point = self.manipulator(*id)?;
            if !matches!(point.kind, ManipulatorKind::Locator { .. }) {
                return Err(SetupError::NotALocator(point.name.clone()));
            }
            if ids[..k].contains(id) {
                return Err(SetupError::ManipulatorInUse(point.name.clone(), name.to_owned()));
            }
            let other = self.manipulators.iter().find(|(other, m)| {
                Some(**other) != curve
                    && matches!(m.kind, ManipulatorKind::Curve(c) if c.points.as_slice().contains(id))
            });
            if let Some((_, other)) = other {
                return Err(SetupError::ManipulatorInUse(point.name.clone(), other.name.clone()));
            }
        }
        Ok(())
    }

    /// The id the next added manipulator gets (a batch adding a curve and its points names
    /// them before they exist).
    pub fn next_manipulator_id(&self) -> ManipulatorId {
        ManipulatorId(self.next_manipulator)
    }
}

/// The deepest frame containing all of `frames` (world if any is world or they share no joint).
fn common_frame(skeleton: &Skeleton, frames: &[Frame]) -> Frame {
    let mut joints = Vec::with_capacity(frames.len());
    for frame in frames {
        match frame {
            Frame::World => return Frame::World,
            Frame::Joint(j) => joints.push(*j),
        }
    }
    let mut common = joints.first().copied();
    for &j in &joints[1..] {
        common = common.and_then(|c| skeleton.common_ancestor(c, j));
    }
    common.map_or(Frame::World, Frame::Joint)
}

/// Kahn's algorithm over "set → sets it must come after"; names the sets left on a cycle.
fn topological(
    after: &BTreeMap<SetId, BTreeSet<SetId>>,
    name: impl Fn(SetId) -> String,
) -> Result<Vec<SetId>, SetupError> {
    let mut remaining: BTreeMap<SetId, usize> =
        after.iter().map(|(id, deps)| (*id, deps.len())).collect();
    let mut order = Vec::with_capacity(after.len());
    let mut ready: Vec<SetId> =
        remaining.iter().filter(|(_, n)| **n == 0).map(|(id, _)| *id).collect();
    ready.reverse();
    while let Some(id) = ready.pop() {
        remaining.remove(&id);
        order.push(id);
        for (other, deps) in after {
            if deps.contains(&id)
                && let Some(n) = remaining.get_mut(other)
            {
                *n -= 1;
                if *n == 0 {
                    ready.insert(0, *other);
                }
            }
        }
    }
    if remaining.is_empty() {
        Ok(order)
    } else {
        let names: Vec<String> = remaining.keys().map(|id| name(*id)).collect();
        Err(SetupError::Cycle(names.join(" → ")))
    }
}
