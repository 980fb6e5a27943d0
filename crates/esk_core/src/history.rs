//! Commands and the one history (DESIGN §5): every edit of a project is a [`Command`] whose
//! application returns its exact inverse, so undo and redo work for everything, recordings
//! included, and an undone document serialises byte-identically. Inverses hold only what the
//! edit changed (an old value, a removed entry), never a copy of the document.

use glam::DVec3;

use crate::character::Character;
use crate::keys::{ControllerKey, KeyCurve, KeyError, keys_from_path};
use crate::manipulator::{ChannelMask, Manipulator, ManipulatorId, ManipulatorValue, SpaceAxes};
use crate::performance::{
    FRAME_RATES, FrameRange, Layer, LayerError, LayerId, LayerMode, LayerSource, Smoothing,
    Timeline,
};
use crate::project::Project;
use crate::setup::{Marker, MarkerAdded, MarkerOutputs, SetId, SetOptions, SetupError, SpatialSet};

/// One edit of a project.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    ManipulatorAdd(Manipulator),
    ManipulatorRemove(ManipulatorId),
    /// Changes the channels a manipulator exposes (translation, rotation).
    ManipulatorMask {
        manipulator: ManipulatorId,
        mask: ChannelMask,
    },
    /// Changes the axes an IK handle's target is measured along (marker values stay).
    IkAxes {
        manipulator: ManipulatorId,
        axes: SpaceAxes,
    },
    SetAddIndividual {
        name: String,
        manipulators: Vec<ManipulatorId>,
        controller: DVec3,
    },
    SetAddSynchronizing {
        name: String,
        children: Vec<SetId>,
        controller: DVec3,
    },
    /// Deletes a set and its layers; a synchronizing set's children become top controllers.
    SetRemove(SetId),
    /// Adds a manipulator to an individual set, earlier markers back-filled with `value`.
    SetAddManipulator {
        set: SetId,
        manipulator: ManipulatorId,
        value: ManipulatorValue,
    },
    /// Takes a manipulator and its marker column out of an individual set.
    SetRemoveManipulator {
        set: SetId,
        manipulator: ManipulatorId,
    },
    SetOptions {
        set: SetId,
        options: SetOptions,
    },
    SetController {
        set: SetId,
        position: DVec3,
    },
    ControllerRename {
        set: SetId,
        name: String,
    },
    MarkerAdd {
        set: SetId,
        marker: Marker,
    },
    MarkerMove {
        set: SetId,
        index: usize,
        position: DVec3,
    },
    MarkerRepose {
        set: SetId,
        index: usize,
        outputs: MarkerOutputs,
    },
    MarkerRemove {
        set: SetId,
        index: usize,
    },
    /// Puts a marker at `index` as it is, without the coincidence check (undo of a deletion).
    MarkerInsert {
        set: SetId,
        index: usize,
        marker: Marker,
    },
    /// Adds a layer (a recorded take or a keyed curve) on top of its controller's stack.
    LayerAdd(Layer),
    LayerRemove(LayerId),
    /// Moves a layer to stack position `index` (0 = bottom).
    LayerMove {
        layer: LayerId,
        index: usize,
    },
    LayerMute {
        layer: LayerId,
        muted: bool,
    },
    LayerSolo {
        layer: LayerId,
        solo: bool,
    },
    LayerWeight {
        layer: LayerId,
        weight: f64,
    },
    LayerMode {
        layer: LayerId,
        mode: LayerMode,
    },
    LayerRange {
        layer: LayerId,
        range: Option<FrameRange>,
        fade_frames: f64,
    },
    LayerSmoothing {
        layer: LayerId,
        smoothing: Smoothing,
    },
    LayerRename {
        layer: LayerId,
        name: String,
    },
    /// Replaces a layer's source (take → keys, or back).
    LayerSource {
        layer: LayerId,
        source: LayerSource,
    },
    /// Reduces a recorded layer to Catmull-Rom keys within `tolerance` scene units.
    LayerToKeys {
        layer: LayerId,
        tolerance: f64,
    },
    KeyAdd {
        layer: LayerId,
        key: ControllerKey,
    },
    /// Replaces key `index` (it may move in time and reorder).
    KeyMove {
        layer: LayerId,
        index: usize,
        key: ControllerKey,
    },
    KeyRemove {
        layer: LayerId,
        index: usize,
    },
    Timeline(Timeline),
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
    setup_counters: (u32, u32),
    layer_counter: u32,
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
            setup_counters: project.setup.counters(),
            layer_counter: project.performance.next_layer_counter(),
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
        project.setup.restore_counters(self.setup_counters);
        for (id, layer) in self.layers {
            project.performance.layer_restore(id, layer);
        }
        project.performance.restore_layer_counter(self.layer_counter);
        now
    }
}

/// A refused command; the project is unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    Layer(#[from] LayerError),
    #[error(transparent)]
    Key(#[from] KeyError),
    #[error("step {step} of the batch: {source}")]
    Batch { step: usize, source: Box<CommandError> },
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

    /// Applies the command; returns its inverse and what it touched. On error nothing changed.
    pub fn apply(
        self,
        project: &mut Project,
        character: &Character,
    ) -> Result<(Command, Touched), CommandError> {
        const SETUP: Touched = Touched { setup: true, performance: true };
        const PERFORMANCE: Touched = Touched { setup: false, performance: true };
        let skeleton = &character.skeleton;
        let inverse = match self {
            Command::ManipulatorAdd(manipulator) => {
                let before = Snapshot::take(project, &[], &[], &[]);
                let id = project.setup.manipulator_add(skeleton, manipulator)?;
                let mut before = before;
                before.manipulators.push((id, None));
                (Command::Restore(Box::new(before)), SETUP)
            }
            Command::ManipulatorRemove(id) => {
                let before = Snapshot::take(project, &[], &[id], &[]);
                project.setup.manipulator_remove(id)?;
                (Command::Restore(Box::new(before)), SETUP)
            }
            Command::ManipulatorMask { manipulator, mask } => {
                let old = project.setup.manipulator_set_mask(manipulator, mask)?;
                (Command::ManipulatorMask { manipulator, mask: old }, SETUP)
            }
            Command::IkAxes { manipulator, axes } => {
                let old = project.setup.ik_set_axes(manipulator, axes)?;
                (Command::IkAxes { manipulator, axes: old }, SETUP)
            }
            Command::SetAddIndividual { name, manipulators, controller } => {
                let before = Snapshot::take(project, &[], &[], &[]);
                let id =
                    project.setup.set_add_individual(character, &name, manipulators, controller)?;
                let mut before = before;
                before.sets.push((id, None));
                (Command::Restore(Box::new(before)), SETUP)
            }
            Command::SetAddSynchronizing { name, children, controller } => {
                let before = Snapshot::take(project, &[], &[], &[]);
                let id =
                    project.setup.set_add_synchronizing(character, &name, children, controller)?;
                let mut before = before;
                before.sets.push((id, None));
                (Command::Restore(Box::new(before)), SETUP)
            }
            Command::SetRemove(id) => {
                project.setup.set(id)?;
                let mut sets = vec![id];
                sets.extend(project.setup.parent(id));
                let layers: Vec<LayerId> =
                    project.performance.layers_of(id).map(|(l, _)| l).collect();
                let before = Snapshot::take(project, &sets, &[], &layers);
                project.setup.set_remove(id)?;
                for layer in layers {
                    project.performance.layer_remove(layer)?;
                }
                (Command::Restore(Box::new(before)), SETUP)
            }
            Command::SetAddManipulator { set, manipulator, value } => {
                project.setup.set_add_manipulator(set, manipulator, value)?;
                (Command::SetRemoveManipulator { set, manipulator }, SETUP)
            }
            Command::SetRemoveManipulator { set, manipulator } => {
                let before = Snapshot::take(project, &[set], &[], &[]);
                project.setup.set_remove_manipulator(set, manipulator)?;
                (Command::Restore(Box::new(before)), SETUP)
            }
            Command::SetOptions { set, options } => {
                let old = project.setup.set(set)?.options;
                project.setup.set_options(set, options)?;
                (Command::SetOptions { set, options: old }, SETUP)
            }
            Command::SetController { set, position } => {
                let old = project.setup.set(set)?.controller;
                project.setup.set_controller(set, position)?;
                (Command::SetController { set, position: old }, SETUP)
            }
            Command::ControllerRename { set, name } => {
                let old = project.setup.set(set)?.controller_name.clone();
                project.setup.controller_rename(set, &name)?;
                (Command::ControllerRename { set, name: old }, SETUP)
            }
            Command::MarkerAdd { set, marker } => {
                let old = project.setup.set(set)?.markers.clone();
                match project.setup.marker_add(set, marker)? {
                    MarkerAdded::New(index) => (Command::MarkerRemove { set, index }, SETUP),
                    MarkerAdded::Replaced(index) => {
                        let outputs = old[index].outputs.clone();
                        (Command::MarkerRepose { set, index, outputs }, SETUP)
                    }
                }
            }
            Command::MarkerMove { set, index, position } => {
                let old = marker(project.setup.set(set)?, set, index)?.position;
                project.setup.marker_move(set, index, position)?;
                (Command::MarkerMove { set, index, position: old }, SETUP)
            }
            Command::MarkerRepose { set, index, outputs } => {
                let old = marker(project.setup.set(set)?, set, index)?.outputs.clone();
                project.setup.marker_repose(set, index, outputs)?;
                (Command::MarkerRepose { set, index, outputs: old }, SETUP)
            }
            Command::MarkerRemove { set, index } => {
                let marker = project.setup.marker_remove(set, index)?;
                (Command::MarkerInsert { set, index, marker }, SETUP)
            }
            Command::MarkerInsert { set, index, marker } => {
                project.setup.marker_insert(set, index, marker)?;
                (Command::MarkerRemove { set, index }, SETUP)
            }
            Command::LayerAdd(layer) => {
                if project.setup.set(layer.controller).is_err() {
                    return Err(SetupError::UnknownSet(layer.controller).into());
                }
                let mut before = Snapshot::take(project, &[], &[], &[]);
                let id = project.performance.layer_add(layer)?;
                before.layers.push((id, None));
                (Command::Restore(Box::new(before)), PERFORMANCE)
            }
            Command::LayerRemove(id) => {
                let before = Snapshot::take(project, &[], &[], &[id]);
                project.performance.layer_remove(id)?;
                (Command::Restore(Box::new(before)), PERFORMANCE)
            }
            Command::LayerMove { layer, index } => {
                let from = project.performance.layer_move(layer, index)?;
                (Command::LayerMove { layer, index: from }, PERFORMANCE)
            }
            Command::LayerMute { layer, muted } => {
                let l = project.performance.layer_mut(layer)?;
                let old = std::mem::replace(&mut l.muted, muted);
                (Command::LayerMute { layer, muted: old }, PERFORMANCE)
            }
            Command::LayerSolo { layer, solo } => {
                let l = project.performance.layer_mut(layer)?;
                let old = std::mem::replace(&mut l.solo, solo);
                (Command::LayerSolo { layer, solo: old }, PERFORMANCE)
            }
            Command::LayerWeight { layer, weight } => {
                if !weight.is_finite() {
                    return Err(LayerError::BadValue("weight must be finite").into());
                }
                let l = project.performance.layer_mut(layer)?;
                let old = std::mem::replace(&mut l.weight, weight);
                (Command::LayerWeight { layer, weight: old }, PERFORMANCE)
            }
            Command::LayerMode { layer, mode } => {
                let l = project.performance.layer_mut(layer)?;
                let old = std::mem::replace(&mut l.mode, mode);
                (Command::LayerMode { layer, mode: old }, PERFORMANCE)
            }
            Command::LayerRange { layer, range, fade_frames } => {
                let l = project.performance.layer_mut(layer)?;
                let mut edited = l.clone();
                edited.range = range;
                edited.fade_frames = fade_frames;
                edited.validate()?;
                let old = (l.range, l.fade_frames);
                (l.range, l.fade_frames) = (range, fade_frames);
                (Command::LayerRange { layer, range: old.0, fade_frames: old.1 }, PERFORMANCE)
            }
            Command::LayerSmoothing { layer, smoothing } => {
                let l = project.performance.layer_mut(layer)?;
                let mut edited = l.clone();
                edited.smoothing = smoothing;
                edited.validate()?;
                let old = std::mem::replace(&mut l.smoothing, smoothing);
                (Command::LayerSmoothing { layer, smoothing: old }, PERFORMANCE)
            }
            Command::LayerRename { layer, name } => {
                let l = project.performance.layer_mut(layer)?;
                let old = std::mem::replace(&mut l.name, name);
                (Command::LayerRename { layer, name: old }, PERFORMANCE)
            }
            Command::LayerSource { layer, source } => replace_source(project, layer, source)?,
            Command::LayerToKeys { layer, tolerance } => {
                let l = project.performance.layer(layer)?;
                let LayerSource::Path(path) = &l.source else {
                    return Err(LayerError::NotPath.into());
                };
                if !(tolerance > 0.0 && tolerance.is_finite()) {
                    return Err(LayerError::BadValue("tolerance must be positive").into());
                }
                let fps = f64::from(project.performance.timeline.fps);
                let smoothed = crate::performance::smooth(&path.positions, l.smoothing, fps);
                let mut curve = keys_from_path(path.start_frame, &smoothed, tolerance, None);
                if l.periodic {
                    curve = periodic_keys(path.start_frame, &smoothed, tolerance);
                }
                let (inverse, touched) = replace_source(project, layer, LayerSource::Keys(curve))?;
                // Keys carry the smoothing already; the inverse restores both.
                let l = project.performance.layer_mut(layer)?;
                let smoothing = std::mem::replace(&mut l.smoothing, Smoothing::None);
                let inverse =
                    Command::Batch(vec![Command::LayerSmoothing { layer, smoothing }, inverse]);
                (inverse, touched)
            }
            Command::KeyAdd { layer, key } => {
                let index = keys_mut(project, layer)?.insert(key)?;
                (Command::KeyRemove { layer, index }, PERFORMANCE)
            }
            Command::KeyMove { layer, index, key } => {
                let curve = keys_mut(project, layer)?;
                let old = *curve.keys.get(index).ok_or(KeyError::UnknownKey(index))?;
                let new_index = curve.replace(index, key)?;
                (Command::KeyMove { layer, index: new_index, key: old }, PERFORMANCE)
            }
            Command::KeyRemove { layer, index } => {
                let curve = keys_mut(project, layer)?;
                if curve.keys.len() == 1 {
                    return Err(LayerError::Empty.into());
                }
                let key = curve.remove(index)?;
                (Command::KeyAdd { layer, key }, PERFORMANCE)
            }
            Command::Timeline(timeline) => {
                if !FRAME_RATES.contains(&timeline.fps) {
                    return Err(LayerError::FrameRate(timeline.fps).into());
                }
                if timeline.loop_range.is_some_and(|r| r.is_empty()) {
                    return Err(LayerError::BadValue("loop range must have end > start").into());
                }
                let old = std::mem::replace(&mut project.performance.timeline, timeline);
                (Command::Timeline(old), PERFORMANCE)
            }
            Command::Batch(commands) => {
                let mut inverses = Vec::with_capacity(commands.len());
                let mut touched = Touched::default();
                for (step, command) in commands.into_iter().enumerate() {
                    match command.apply(project, character) {
                        Ok((inverse, t)) => {
                            inverses.push(inverse);
                            touched = touched.union(t);
                        }
                        Err(source) => {
                            for inverse in inverses.into_iter().rev() {
                                inverse.apply(project, character).expect("an inverse applies");
                            }
                            return Err(CommandError::Batch { step, source: Box::new(source) });
                        }
                    }
                }
                inverses.reverse();
                (Command::Batch(inverses), touched)
            }
            Command::Restore(snapshot) => {
                (Command::Restore(Box::new(snapshot.restore(project))), SETUP)
            }
        };
        Ok(inverse)
    }
}

fn marker(set: &SpatialSet, id: SetId, index: usize) -> Result<&Marker, SetupError> {
    set.markers.get(index).ok_or(SetupError::UnknownMarker { set: id, index })
}

fn keys_mut(project: &mut Project, layer: LayerId) -> Result<&mut KeyCurve, CommandError> {
    match &mut project.performance.layer_mut(layer)?.source {
        LayerSource::Keys(curve) => Ok(curve),
        LayerSource::Path(_) => Err(LayerError::NotKeys.into()),
    }
}

fn replace_source(
    project: &mut Project,
    layer: LayerId,
    source: LayerSource,
) -> Result<(Command, Touched), CommandError> {
    let l = project.performance.layer_mut(layer)?;
    let mut edited = l.clone();
    edited.source = source;
    edited.validate()?;
    let old = std::mem::replace(&mut l.source, edited.source);
    Ok((Command::LayerSource { layer, source: old }, Touched { setup: false, performance: true }))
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

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}
