//! Commands and the one history (DESIGN §5): every edit of a project is a [`Command`] whose
//! application returns its exact inverse, so undo and redo work for everything, recordings
//! included, and an undone document serialises byte-identically. Inverses hold only what the
//! edit changed (an old value, a removed entry), never a copy of the document.

use glam::DVec3;

use crate::banks::BankSwitch;
use crate::bindings::{BindingError, BindingTable};
use crate::character::Character;
use crate::keys::{ControllerKey, KeyCurve, KeyError, keys_from_path};
use crate::manipulator::{ChannelMask, Manipulator, ManipulatorId, ManipulatorValue, SpaceAxes};
use crate::performance::{
    FrameRange, KeyEditError, Layer, LayerError, LayerId, LayerMode, LayerSource, Performance,
    Smoothing, Timeline, WeightCurve,
};
use crate::project::Project;
use crate::setup::{
    Bank, BankId, Marker, MarkerAdded, MarkerOutputs, SetId, SetOptions, Setup, SetupError,
    SpatialSet,
};

/// One edit of a project.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Adds a manipulator (a joint's rotation or an IK handle) the sets may drive.
    ManipulatorAdd(Manipulator),
    /// Deletes a manipulator no set uses.
    ManipulatorRemove(ManipulatorId),
    /// Changes the channels a manipulator exposes (translation, rotation).
    ManipulatorMask {
        /// The manipulator.
        manipulator: ManipulatorId,
        /// The channels it exposes from now on.
        mask: ChannelMask,
    },
    /// Changes the axes an IK handle's target is measured along (marker values stay).
    IkAxes {
        /// The IK handle.
        manipulator: ManipulatorId,
        /// The axes from now on.
        axes: SpaceAxes,
    },
    /// Adds an individual set: a controller blending poses of `manipulators`.
    SetAddIndividual {
        /// The bank it goes in.
        bank: BankId,
        /// The controller's name, unique in the setup.
        name: String,
        /// The manipulators the set's markers pose.
        manipulators: Vec<ManipulatorId>,
        /// The controller's position in the set's frame.
        controller: DVec3,
    },
    /// Adds a synchronizing set, in its children's bank: a controller whose markers place
    /// its children's controllers.
    SetAddSynchronizing {
        /// The controller's name, unique in the setup.
        name: String,
        /// The sets it drives; they stop being top controllers.
        children: Vec<SetId>,
        /// The controller's position in the set's frame.
        controller: DVec3,
    },
    /// Deletes a set and its layers; a synchronizing set's children become top controllers.
    SetRemove(SetId),
    /// Adds a manipulator to an individual set, earlier markers back-filled with `value`.
    SetAddManipulator {
        /// The individual set.
        set: SetId,
        /// The manipulator to add.
        manipulator: ManipulatorId,
        /// Its value in the markers registered before it joined.
        value: ManipulatorValue,
    },
    /// Takes a manipulator and its marker column out of an individual set.
    SetRemoveManipulator {
        /// The individual set.
        set: SetId,
        /// The manipulator to take out.
        manipulator: ManipulatorId,
    },
    /// Replaces a set's interpolation options (kernel, width, tail).
    SetOptions {
        /// The set.
        set: SetId,
        /// The options from now on.
        options: SetOptions,
    },
    /// Moves a set's controller (in the set's frame).
    SetController {
        /// The set.
        set: SetId,
        /// The controller's new position in the set's frame.
        position: DVec3,
    },
    /// Renames a set (and its controller, when it bore the set's name).
    SetRename {
        /// The set.
        set: SetId,
        /// The new name, unique in the setup.
        name: String,
    },
    /// Renames a set's controller.
    ControllerRename {
        /// The set.
        set: SetId,
        /// The new name, unique in the setup.
        name: String,
    },
    /// Registers a marker: a controller position with the pose it stands for.
    MarkerAdd {
        /// The set.
        set: SetId,
        /// The marker; refused if it coincides with one already there.
        marker: Marker,
    },
    /// Moves a marker, keeping its pose.
    MarkerMove {
        /// The set.
        set: SetId,
        /// The marker's position in the set's markers.
        index: usize,
        /// Where it goes, in the set's frame.
        position: DVec3,
    },
    /// Gives a marker a new pose, keeping its position.
    MarkerRepose {
        /// The set.
        set: SetId,
        /// The marker's position in the set's markers.
        index: usize,
        /// The pose it stands for from now on.
        outputs: MarkerOutputs,
    },
    /// Deletes a marker.
    MarkerRemove {
        /// The set.
        set: SetId,
        /// The marker's position in the set's markers.
        index: usize,
    },
    /// Puts a marker at `index` as it is, without the coincidence check (undo of a deletion).
    MarkerInsert {
        /// The set.
        set: SetId,
        /// Where it goes in the set's markers.
        index: usize,
        /// The marker, as it was.
        marker: Marker,
    },
    /// Adds a layer (a recorded take or a keyed curve) on top of its controller's stack.
    LayerAdd(Layer),
    /// Deletes a layer.
    LayerRemove(LayerId),
    /// Moves a layer to stack position `index` (0 = bottom).
    LayerMove {
        /// The layer.
        layer: LayerId,
        /// Its stack position from now on.
        index: usize,
    },
    /// Mutes or unmutes a layer (a muted layer adds nothing).
    LayerMute {
        /// The layer.
        layer: LayerId,
        /// Whether it is muted from now on.
        muted: bool,
    },
    /// Solos a layer (while any layer is solo, only solo layers play).
    LayerSolo {
        /// The layer.
        layer: LayerId,
        /// Whether it is solo from now on.
        solo: bool,
    },
    /// Scales what a layer contributes.
    LayerWeight {
        /// The layer.
        layer: LayerId,
        /// The weight from now on, finite.
        weight: f64,
    },
    /// Sets (or clears) a layer's keyed weight factor: a performed fade.
    LayerWeightKeys {
        /// The layer.
        layer: LayerId,
        /// The factor over time from now on.
        keys: Option<WeightCurve>,
    },
    /// Makes a layer add to the ones below or replace them.
    LayerMode {
        /// The layer.
        layer: LayerId,
        /// The mode from now on.
        mode: LayerMode,
    },
    /// Limits a layer to a frame range with fades, or lifts the limit.
    LayerRange {
        /// The layer.
        layer: LayerId,
        /// The range it plays in (`None`: everywhere).
        range: Option<FrameRange>,
        /// Frames to fade in and out at the range's ends, ≥ 0.
        fade_frames: f64,
    },
    /// Changes the smoothing of a recorded layer.
    LayerSmoothing {
        /// The layer.
        layer: LayerId,
        /// The smoothing from now on.
        smoothing: Smoothing,
    },
    /// Renames a layer.
    LayerRename {
        /// The layer.
        layer: LayerId,
        /// The new name.
        name: String,
    },
    /// Replaces a layer's source (take → keys, or back).
    LayerSource {
        /// The layer.
        layer: LayerId,
        /// The new source.
        source: LayerSource,
    },
    /// Reduces a recorded layer to Catmull-Rom keys within `tolerance` scene units.
    LayerToKeys {
        /// The recorded layer.
        layer: LayerId,
        /// Largest distance allowed between the take and the keys, scene units, > 0.
        tolerance: f64,
    },
    /// Adds a key to a keyed layer (in time order).
    KeyAdd {
        /// The keyed layer.
        layer: LayerId,
        /// The key.
        key: ControllerKey,
    },
    /// Replaces key `index` (it may move in time and reorder).
    KeyMove {
        /// The keyed layer.
        layer: LayerId,
        /// The key's position in the layer's keys.
        index: usize,
        /// The key from now on.
        key: ControllerKey,
    },
    /// Deletes a key (a keyed layer keeps at least one).
    KeyRemove {
        /// The keyed layer.
        layer: LayerId,
        /// The key's position in the layer's keys.
        index: usize,
    },
    /// Replaces the timeline (frame rate, length, loop range).
    Timeline(Timeline),
    /// Replaces the binding table (checked against the setup).
    Bindings(BindingTable),
    /// Adds an empty bank (a motion category).
    BankAdd {
        /// Its name, unique in the setup.
        name: String,
    },
    /// Renames a bank.
    BankRename {
        /// The bank.
        bank: BankId,
        /// The new name, unique in the setup.
        name: String,
    },
    /// Deletes a bank without sets that no switch plays (a setup keeps one).
    BankRemove(BankId),
    /// Moves a top set and its hierarchy to another bank.
    SetBank {
        /// The top set.
        set: SetId,
        /// The bank it goes to.
        bank: BankId,
    },
    /// Replaces the bank lane: every edit of a switch (add, move, retarget, delete, blend).
    BankSwitches(Vec<BankSwitch>),
    /// Replaces the contacts (found again, or a span edited).
    Contacts(crate::contacts::Contacts),
    /// Several edits as one undo step; all or nothing.
    Batch(Vec<Command>),
    /// Puts entries back as they were (the inverse of creations and deletions).
    Restore(Box<Snapshot>),
}

/// Entries as they were before an edit, with the id counters.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    sets: Vec<(SetId, Option<SpatialSet>)>,
    manipulators: Vec<(ManipulatorId, Option<Manipulator>)>,
    layers: Vec<(LayerId, Option<(usize, Layer)>)>,
    /// Every bank (few and small), so adding or removing one comes back exactly.
    banks: std::collections::BTreeMap<BankId, Bank>,
    setup_counters: [u32; 3],
    layer_counter: u32,
    /// The whole binding table (small), so removing a set can drop its rows and get them back.
    bindings: BindingTable,
}

impl Snapshot {
    fn take(
        project: &Project,
        sets: &[SetId],
        manipulators: &[ManipulatorId],
        layers: &[LayerId],
    ) -> Self {
        Self {
            sets: sets.iter().map(|id| (*id, project.setup.set(*id).ok().cloned())).collect(),
            manipulators: manipulators
                .iter()
                .map(|id| (*id, project.setup.manipulator(*id).ok().cloned()))
                .collect(),
            layers: layers
                .iter()
                .map(|id| {
                    let performance = &project.performance;
                    let entry =
                        performance.index_of(*id).ok().zip(performance.layer(*id).ok().cloned());
                    (*id, entry)
                })
                .collect(),
            banks: project.setup.banks_snapshot(),
            setup_counters: project.setup.counters(),
            layer_counter: project.performance.next_layer_counter(),
            bindings: project.bindings.clone(),
        }
    }

    fn restore(self, project: &mut Project) -> Snapshot {
        let ids =
            |v: &[(SetId, Option<SpatialSet>)]| v.iter().map(|(id, _)| *id).collect::<Vec<_>>();
        let now = Snapshot::take(
            project,
            &ids(&self.sets),
            &self.manipulators.iter().map(|(id, _)| *id).collect::<Vec<_>>(),
            &self.layers.iter().map(|(id, _)| *id).collect::<Vec<_>>(),
        );
        for (id, set) in self.sets {
            project.setup.restore_set(id, set);
        }
        for (id, m) in self.manipulators {
            project.setup.restore_manipulator(id, m);
        }
        project.setup.restore_banks(self.banks);
        project.setup.restore_counters(self.setup_counters);
        for (id, layer) in self.layers {
            project.performance.layer_restore(id, layer);
        }
        project.performance.restore_layer_counter(self.layer_counter);
        project.bindings = self.bindings;
        now
    }
}

/// A refused command; the project is unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// The setup refused the edit.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The binding table does not fit the setup.
    #[error(transparent)]
    Bindings(#[from] BindingError),
    /// The performance refused the edit.
    #[error(transparent)]
    Layer(#[from] LayerError),
    /// A key refused the edit.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// One step of a batch was refused; nothing of the batch was applied.
    #[error("step {step} of the batch: {error}")]
    Batch {
        /// The step's position in the batch.
        step: usize,
        /// Why it was refused.
        error: Box<CommandError>,
    },
}

impl From<KeyEditError> for CommandError {
    fn from(e: KeyEditError) -> Self {
        match e {
            KeyEditError::Layer(e) => e.into(),
            KeyEditError::Key(e) => e.into(),
        }
    }
}

/// What an applied command touched, so a session refreshes only what it must.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Touched {
    /// Sets or manipulators changed: the evaluator needs recompiling.
    pub setup: bool,
    /// Layers or the timeline changed: playback needs preparing again.
    pub performance: bool,
}

impl Touched {
    fn union(self, other: Touched) -> Touched {
        Touched {
            setup: self.setup || other.setup,
            performance: self.performance || other.performance,
        }
    }
}

impl Command {
    /// A short description for menus ("Undo Move marker").
    pub fn label(&self) -> String {
        let name = match self {
            Command::ManipulatorAdd(m) => return format!("Add manipulator {}", m.name),
            Command::ManipulatorRemove(_) => "Remove manipulator",
            Command::ManipulatorMask { .. } => "Change channels",
            Command::IkAxes { .. } => "Change IK axes",
            Command::SetAddIndividual { name, .. } => return format!("Create set {name}"),
            Command::SetAddSynchronizing { name, .. } => {
                return format!("Create synchronizing set {name}");
            }
            Command::SetRemove(_) => "Delete set",
            Command::SetAddManipulator { .. } => "Add manipulator to set",
            Command::SetRemoveManipulator { .. } => "Remove manipulator from set",
            Command::SetOptions { .. } => "Change set options",
            Command::SetController { .. } => "Move controller",
            Command::SetRename { name, .. } => return format!("Rename set to {name}"),
            Command::ControllerRename { .. } => "Rename controller",
            Command::MarkerAdd { .. } => "Add marker",
            Command::MarkerMove { .. } => "Move marker",
            Command::MarkerRepose { .. } => "Re-pose marker",
            Command::MarkerRemove { .. } => "Delete marker",
            Command::MarkerInsert { .. } => "Insert marker",
            Command::LayerAdd(layer) => return format!("Record {}", layer.name),
            Command::LayerRemove(_) => "Delete layer",
            Command::LayerMove { .. } => "Reorder layer",
            Command::LayerMute { muted: true, .. } => "Mute layer",
            Command::LayerMute { muted: false, .. } => "Unmute layer",
            Command::LayerSolo { .. } => "Solo layer",
            Command::LayerWeight { .. } => "Change layer weight",
            Command::LayerWeightKeys { .. } => "Perform layer weight",
            Command::LayerMode { .. } => "Change layer mode",
            Command::LayerRange { .. } => "Change layer range",
            Command::LayerSmoothing { .. } => "Change smoothing",
            Command::LayerRename { .. } => "Rename layer",
            Command::LayerSource { .. } => "Replace layer source",
            Command::LayerToKeys { .. } => "Convert take to keys",
            Command::KeyAdd { .. } => "Add key",
            Command::KeyMove { .. } => "Move key",
            Command::KeyRemove { .. } => "Delete key",
            Command::Timeline(_) => "Change timeline",
            Command::Bindings(_) => "Change bindings",
            Command::BankAdd { name } => return format!("Add bank {name}"),
            Command::BankRename { .. } => "Rename bank",
            Command::BankRemove(_) => "Delete bank",
            Command::SetBank { .. } => "Move set to bank",
            Command::BankSwitches(_) => "Edit bank switches",
            Command::Contacts(_) => "Edit contacts",
            Command::Batch(commands) => {
                return match commands.first() {
                    Some(first) if commands.len() == 1 => first.label(),
                    Some(first) => format!("{} (+{})", first.label(), commands.len() - 1),
                    None => "Nothing".to_owned(),
                };
            }
            Command::Restore(_) => "Restore",
        };
        name.to_owned()
    }

    /// Whether the command edits only layers, keys or the timeline (the evaluator stays).
    fn edits_performance_only(&self) -> bool {
        use Command::*;
        matches!(
            self,
            LayerAdd(_)
                | LayerRemove(_)
                | LayerMove { .. }
                | LayerMute { .. }
                | LayerSolo { .. }
                | LayerWeight { .. }
                | LayerWeightKeys { .. }
                | LayerMode { .. }
                | LayerRange { .. }
                | LayerSmoothing { .. }
                | LayerRename { .. }
                | LayerSource { .. }
                | LayerToKeys { .. }
                | KeyAdd { .. }
                | KeyMove { .. }
                | KeyRemove { .. }
                | Timeline(_)
                | Bindings(_)
                | BankSwitches(_)
                | Contacts(_)
        )
    }

    /// Applies the command; returns its inverse and what it touched. On error nothing changed.
    /// Each edit is one call into the document, which validates it and hands back the old value.
    pub fn apply(
        self,
        project: &mut Project,
        character: &Character,
    ) -> Result<(Command, Touched), CommandError> {
        let touched = if self.edits_performance_only() { PERFORMANCE } else { SETUP };
        let setup = &mut project.setup;
        let p = &mut project.performance;
        let inverse = match self {
            Command::ManipulatorAdd(manipulator) => {
                manipulator_add(project, character, manipulator)?
            }
            Command::ManipulatorRemove(id) => {
                let before = Snapshot::take(project, &[], &[id], &[]);
                project.setup.manipulator_remove(id)?;
                Command::Restore(Box::new(before))
            }
            Command::ManipulatorMask { manipulator, mask } => Command::ManipulatorMask {
                manipulator,
                mask: setup.manipulator_set_mask(manipulator, mask)?,
            },
            Command::IkAxes { manipulator, axes } => {
                Command::IkAxes { manipulator, axes: setup.ik_set_axes(manipulator, axes)? }
            }
            Command::SetAddIndividual { bank, name, manipulators, controller } => {
                let kind = NewSet::Individual(bank, manipulators);
                set_add(project, character, &name, kind, controller)?
            }
            Command::SetAddSynchronizing { name, children, controller } => {
                set_add(project, character, &name, NewSet::Synchronizing(children), controller)?
            }
            Command::SetRemove(id) => set_remove(project, id)?,
            Command::SetAddManipulator { set, manipulator, value } => {
                setup.set_add_manipulator(set, manipulator, value)?;
                Command::SetRemoveManipulator { set, manipulator }
            }
            Command::SetRemoveManipulator { set, manipulator } => {
                let before = Snapshot::take(project, &[set], &[], &[]);
                project.setup.set_remove_manipulator(set, manipulator)?;
                Command::Restore(Box::new(before))
            }
            Command::SetOptions { set, options } => {
                Command::SetOptions { set, options: setup.set_options(set, options)? }
            }
            Command::SetController { set, position } => {
                Command::SetController { set, position: setup.set_controller(set, position)? }
            }
            Command::SetRename { set, name } => {
                Command::SetRename { set, name: setup.set_rename(set, &name)? }
            }
            Command::ControllerRename { set, name } => {
                Command::ControllerRename { set, name: setup.controller_rename(set, &name)? }
            }
            Command::MarkerAdd { set, marker } => marker_add(setup, set, marker)?,
            Command::MarkerMove { set, index, position } => {
                let position = setup.marker_move(set, index, position)?;
                Command::MarkerMove { set, index, position }
            }
            Command::MarkerRepose { set, index, outputs } => {
                let outputs = setup.marker_repose(set, index, outputs)?;
                Command::MarkerRepose { set, index, outputs }
            }
            Command::MarkerRemove { set, index } => {
                Command::MarkerInsert { set, index, marker: setup.marker_remove(set, index)? }
            }
            Command::MarkerInsert { set, index, marker } => {
                setup.marker_insert(set, index, marker)?;
                Command::MarkerRemove { set, index }
            }
            Command::LayerAdd(layer) => layer_add(project, layer)?,
            Command::LayerRemove(id) => {
                let before = Snapshot::take(project, &[], &[], &[id]);
                project.performance.layer_remove(id)?;
                project.bindings.forget(None, &[id]);
                Command::Restore(Box::new(before))
            }
            Command::LayerMove { layer, index } => {
                Command::LayerMove { layer, index: p.layer_move(layer, index)? }
            }
            Command::LayerMute { layer, muted } => {
                Command::LayerMute { layer, muted: p.layer_set_mute(layer, muted)? }
            }
            Command::LayerSolo { layer, solo } => {
                Command::LayerSolo { layer, solo: p.layer_set_solo(layer, solo)? }
            }
            Command::LayerWeight { layer, weight } => {
                Command::LayerWeight { layer, weight: p.layer_set_weight(layer, weight)? }
            }
            Command::LayerWeightKeys { layer, keys } => {
                Command::LayerWeightKeys { layer, keys: p.layer_set_weight_keys(layer, keys)? }
            }
            Command::LayerMode { layer, mode } => {
                Command::LayerMode { layer, mode: p.layer_set_mode(layer, mode)? }
            }
            Command::LayerRange { layer, range, fade_frames } => {
                let (range, fade_frames) = p.layer_set_range(layer, range, fade_frames)?;
                Command::LayerRange { layer, range, fade_frames }
            }
            Command::LayerSmoothing { layer, smoothing } => {
                let smoothing = p.layer_set_smoothing(layer, smoothing)?;
                Command::LayerSmoothing { layer, smoothing }
            }
            Command::LayerRename { layer, name } => {
                Command::LayerRename { layer, name: p.layer_rename(layer, name)? }
            }
            Command::LayerSource { layer, source } => {
                Command::LayerSource { layer, source: p.layer_set_source(layer, source)? }
            }
            Command::LayerToKeys { layer, tolerance } => layer_to_keys(p, layer, tolerance)?,
            Command::KeyAdd { layer, key } => {
                Command::KeyRemove { layer, index: p.key_add(layer, key)? }
            }
            Command::KeyMove { layer, index, key } => {
                let (old, index) = p.key_move(layer, index, key)?;
                Command::KeyMove { layer, index, key: old }
            }
            Command::KeyRemove { layer, index } => {
                Command::KeyAdd { layer, key: p.key_remove(layer, index)? }
            }
            Command::Timeline(timeline) => Command::Timeline(p.timeline_set(timeline)?),
            Command::Bindings(table) => {
                table.validate(&project.setup, &project.performance)?;
                Command::Bindings(std::mem::replace(&mut project.bindings, table))
            }
            Command::BankAdd { name } => {
                let before = Snapshot::take(project, &[], &[], &[]);
                project.setup.bank_add(&name)?;
                Command::Restore(Box::new(before))
            }
            Command::BankRename { bank, name } => {
                Command::BankRename { bank, name: setup.bank_rename(bank, &name)? }
            }
            Command::BankRemove(bank) => bank_remove(project, bank)?,
            Command::SetBank { set, bank } => {
                let old = setup.set_move_to_bank(&character.skeleton, set, bank)?;
                Command::SetBank { set, bank: old }
            }
            Command::BankSwitches(lane) => {
                let known = |b: BankId| project.setup.bank(b).is_ok();
                Command::BankSwitches(project.performance.bank_switches_set(lane, known)?)
            }
            Command::Contacts(contacts) => {
                for track in &contacts.tracks {
                    let m = project.setup.manipulator(track.manipulator)?;
                    if !matches!(m.kind, crate::ManipulatorKind::Ik(_)) {
                        return Err(SetupError::NotIk(m.name.clone()).into());
                    }
                }
                Command::Contacts(project.performance.contacts_set(contacts)?)
            }
            Command::Batch(commands) => return apply_batch(commands, project, character),
            Command::Restore(snapshot) => Command::Restore(Box::new(snapshot.restore(project))),
        };
        Ok((inverse, touched))
    }
}

const SETUP: Touched = Touched { setup: true, performance: true };
const PERFORMANCE: Touched = Touched { setup: false, performance: true };

fn manipulator_add(
    project: &mut Project,
    character: &Character,
    manipulator: Manipulator,
) -> Result<Command, CommandError> {
    let mut before = Snapshot::take(project, &[], &[], &[]);
    let id = project.setup.manipulator_add(&character.skeleton, manipulator)?;
    before.manipulators.push((id, None));
    Ok(Command::Restore(Box::new(before)))
}

/// What a new set holds.
enum NewSet {
    Individual(BankId, Vec<ManipulatorId>),
    Synchronizing(Vec<SetId>),
}

fn set_add(
    project: &mut Project,
    character: &Character,
    name: &str,
    kind: NewSet,
    controller: DVec3,
) -> Result<Command, CommandError> {
    let mut before = Snapshot::take(project, &[], &[], &[]);
    let setup = &mut project.setup;
    let id = match kind {
        NewSet::Individual(bank, m) => {
            setup.set_add_individual_in(character, bank, name, m, controller)?
        }
        NewSet::Synchronizing(c) => setup.set_add_synchronizing(character, name, c, controller)?,
    };
    before.sets.push((id, None));
    Ok(Command::Restore(Box::new(before)))
}

/// A bank deleted: refused while a switch of the lane plays it.
fn bank_remove(project: &mut Project, bank: BankId) -> Result<Command, CommandError> {
    let name = project.setup.bank(bank)?.name.clone();
    if project.performance.bank_switches().iter().any(|s| s.bank == bank) {
        let why = "switches in the bank lane play it; delete them first";
        return Err(SetupError::BankInUse(name, why).into());
    }
    let switches_to =
        |b: &crate::bindings::Binding| b.target == crate::bindings::Target::Bank { bank };
    if project.bindings.bindings.iter().any(switches_to) {
        let why = "a binding switches to it; unbind it first";
        return Err(SetupError::BankInUse(name, why).into());
    }
    let before = Snapshot::take(project, &[], &[], &[]);
    project.setup.bank_remove(bank)?;
    Ok(Command::Restore(Box::new(before)))
}

/// A marker added, or, at an existing marker's place, that marker re-posed.
fn marker_add(setup: &mut Setup, set: SetId, marker: Marker) -> Result<Command, CommandError> {
    let old = setup.set(set)?.markers.clone();
    Ok(match setup.marker_add(set, marker)? {
        MarkerAdded::New(index) => Command::MarkerRemove { set, index },
        MarkerAdded::Replaced(index) => {
            Command::MarkerRepose { set, index, outputs: old[index].outputs.clone() }
        }
    })
}

fn layer_add(project: &mut Project, layer: Layer) -> Result<Command, CommandError> {
    project.setup.set(layer.controller)?;
    let mut before = Snapshot::take(project, &[], &[], &[]);
    let id = project.performance.layer_add(layer)?;
    before.layers.push((id, None));
    Ok(Command::Restore(Box::new(before)))
}

/// Deletes a set with its layers; a synchronizing parent loses its column.
fn set_remove(project: &mut Project, id: SetId) -> Result<Command, CommandError> {
    project.setup.set(id)?;
    let mut sets = vec![id];
    sets.extend(project.setup.parent(id));
    let layers: Vec<LayerId> = project.performance.layers_of(id).map(|(l, _)| l).collect();
    let before = Snapshot::take(project, &sets, &[], &layers);
    project.setup.set_remove(id)?;
    for layer in &layers {
        project.performance.layer_remove(*layer)?;
    }
    project.bindings.forget(Some(id), &layers);
    Ok(Command::Restore(Box::new(before)))
}

/// All the commands or none: a failing step undoes the ones before it.
fn apply_batch(
    commands: Vec<Command>,
    project: &mut Project,
    character: &Character,
) -> Result<(Command, Touched), CommandError> {
    let mut inverses = Vec::with_capacity(commands.len());
    let mut touched = Touched::default();
    for (step, command) in commands.into_iter().enumerate() {
        match command.apply(project, character) {
            Ok((inverse, t)) => {
                inverses.push(inverse);
                touched = touched.union(t);
            }
            Err(error) => {
                for inverse in inverses.into_iter().rev() {
                    inverse.apply(project, character).expect("an inverse applies");
                }
                return Err(CommandError::Batch { step, error: Box::new(error) });
            }
        }
    }
    inverses.reverse();
    Ok((Command::Batch(inverses), touched))
}

/// A recorded layer reduced to keys within `tolerance` scene units. The keys carry the
/// smoothing, so the layer's own is cleared; the inverse restores both.
fn layer_to_keys(
    performance: &mut Performance,
    layer: LayerId,
    tolerance: f64,
) -> Result<Command, CommandError> {
    let l = performance.layer(layer)?;
    let LayerSource::Path(path) = &l.source else {
        return Err(LayerError::NotPath.into());
    };
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        return Err(LayerError::NotPositive { what: "the key tolerance", value: tolerance }.into());
    }
    let fps = f64::from(performance.timeline.fps);
    let smoothed = crate::performance::smooth(&path.positions, l.smoothing, fps);
    let curve = if l.periodic {
        periodic_keys(path.start_frame, &smoothed, tolerance)
    } else {
        keys_from_path(path.start_frame, &smoothed, tolerance, None)
    };
    let source = performance.layer_set_source(layer, LayerSource::Keys(curve))?;
    let smoothing = performance.layer_set_smoothing(layer, Smoothing::None)?;
    Ok(Command::Batch(vec![
        Command::LayerSmoothing { layer, smoothing },
        Command::LayerSource { layer, source },
    ]))
}

/// Keys for a periodic layer: the drift-corrected path (as playback makes it) reduced as a
/// cycle, so the keyed layer loops exactly like the take did.
fn periodic_keys(start_frame: f64, positions: &[DVec3], tolerance: f64) -> KeyCurve {
    let n = positions.len();
    if n < 2 {
        return keys_from_path(start_frame, positions, tolerance, None);
    }
    let drift = (positions[n - 1] - positions[0]) / (n - 1) as f64;
    let corrected: Vec<DVec3> =
        positions.iter().enumerate().map(|(i, p)| *p - drift * i as f64).collect();
    keys_from_path(start_frame, &corrected, tolerance, Some((n - 1) as f64))
}

/// The undo and redo stacks. The studio, the CLI and the project all edit through this.
#[derive(Debug, Clone, Default)]
pub struct History {
    undo: Vec<(String, Command)>,
    redo: Vec<(String, Command)>,
}

impl History {
    /// An empty history.
    pub fn new() -> Self {
        Self::default()
    }

    /// Applies `command` and records its inverse; clears the redo stack.
    pub fn execute(
        &mut self,
        project: &mut Project,
        character: &Character,
        command: Command,
    ) -> Result<Touched, CommandError> {
        let label = command.label();
        let (inverse, touched) = command.apply(project, character)?;
        self.undo.push((label, inverse));
        self.redo.clear();
        Ok(touched)
    }

    /// Makes the last two edits one, called `label`: a single undo reverts both (the later
    /// first). `false`, and nothing changed, when there are fewer than two.
    pub fn join_last(&mut self, label: &str) -> bool {
        if self.undo.len() < 2 {
            return false;
        }
        let (_, later) = self.undo.pop().expect("two edits");
        let (_, earlier) = self.undo.pop().expect("two edits");
        self.undo.push((label.to_owned(), Command::Batch(vec![later, earlier])));
        true
    }

    /// Undoes the last edit; `None` when there is nothing to undo.
    pub fn undo(
        &mut self,
        project: &mut Project,
        character: &Character,
    ) -> Result<Option<(String, Touched)>, CommandError> {
        Self::step(&mut self.undo, &mut self.redo, project, character)
    }

    /// Redoes the last undone edit.
    pub fn redo(
        &mut self,
        project: &mut Project,
        character: &Character,
    ) -> Result<Option<(String, Touched)>, CommandError> {
        Self::step(&mut self.redo, &mut self.undo, project, character)
    }

    fn step(
        from: &mut Vec<(String, Command)>,
        to: &mut Vec<(String, Command)>,
        project: &mut Project,
        character: &Character,
    ) -> Result<Option<(String, Touched)>, CommandError> {
        let Some((label, command)) = from.pop() else { return Ok(None) };
        match command.clone().apply(project, character) {
            Ok((inverse, touched)) => {
                to.push((label.clone(), inverse));
                Ok(Some((label, touched)))
            }
            Err(e) => {
                from.push((label, command));
                Err(e)
            }
        }
    }

    /// Labels of the edits that can be undone, oldest first.
    pub fn undo_labels(&self) -> impl Iterator<Item = &str> {
        self.undo.iter().map(|(l, _)| l.as_str())
    }

    /// Labels of the edits that can be redone, next first.
    pub fn redo_labels(&self) -> impl Iterator<Item = &str> {
        self.redo.iter().rev().map(|(l, _)| l.as_str())
    }

    /// Whether there is an edit to undo.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether there is an undone edit to redo.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}
