//! The studio's state besides the document, split by concern. Panels read it through
//! [`crate::ctx::StudioCtx`]; only [`crate::Studio::apply`] and the frame's own clock and
//! evaluation step change it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use esk_core::{BankId, LayerId, ManipulatorId, ManipulatorValue, SetId, Setup};
use esk_io::project::Journal;
use esk_rig::JointId;
use glam::DVec3;

use crate::autosave::Autosave;
use crate::view::OrbitCamera;

/// Perform plays and records; Design builds manipulators, sets and markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Perform,
    Design,
}

/// The document's file and whether it matches it.
#[derive(Debug)]
pub(crate) struct Document {
    pub path: Option<PathBuf>,
    /// The session revision last saved (`u64::MAX`: never matches, a recovered document).
    pub saved_revision: u64,
    pub autosave: Autosave,
    /// The pose the rig is measured in for suggestions and mirroring (a glTF's bind pose),
    /// and which nodes are joints.
    pub rig: (Vec<glam::DAffine3>, Vec<bool>),
}

/// What is selected: a controller (its set), and what is picked to make a new set of.
#[derive(Debug, Clone, Default)]
pub(crate) struct Selection {
    pub set: Option<SetId>,
    /// Manipulators picked for a new individual set.
    pub picked: BTreeSet<ManipulatorId>,
    /// Top controllers picked for a new synchronizing set, in pick order.
    pub sync_children: Vec<SetId>,
    /// Joints selected in the viewport or the joint list, in selection order (the last is
    /// the active one).
    pub joints: Vec<JointId>,
    /// The manipulator whose handles show (else the selected set's first).
    pub manipulator: Option<ManipulatorId>,
    /// Symmetric editing: a re-pose edits the mirror set's marker too.
    pub symmetric: bool,
    /// The bank being edited (new sets go in it); `None` or a deleted bank: the first.
    pub bank: Option<BankId>,
}

impl Selection {
    /// The bank being edited, one the setup has.
    pub fn bank(&self, setup: &Setup) -> BankId {
        self.bank.filter(|b| setup.bank(*b).is_ok()).unwrap_or_else(|| setup.first_bank())
    }
}

/// How a joint pick combines with the selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SelectHow {
    Replace,
    /// Shift and a box: added.
    Add,
    /// Shift and a click: in if it was out, out if it was in.
    Toggle,
}

/// A manipulator made from a selected joint in one action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NewManipulator {
    /// The joint turns (R channels).
    Rotate,
    /// The joint turns and moves (T and R).
    RotateMove,
    /// An IK handle ending at the joint: two bones from its grandparent, or a chain back to
    /// the design panel's IK start when that is an ancestor.
    Ik,
}

/// The playhead and how it moves.
#[derive(Debug, Clone)]
pub(crate) struct Clock {
    /// Playhead, scene frames.
    pub frame: f64,
    pub playing: bool,
    /// Playback and recording speed, 0.25–1×.
    pub speed: f64,
    /// The wall clock of this frame and of the one before (seconds).
    pub last_time: Option<f64>,
    pub last_frame_time: Option<f64>,
}

/// Which bottom panel shows beside the timeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum BottomPanel {
    Layers,
    Curves,
    Banks,
}

/// How the viewport looks at the scene.
#[derive(Debug, Clone)]
pub(crate) struct View {
    pub camera: OrbitCamera,
    /// The person moved the camera: the view no longer re-frames when panels open or close.
    pub camera_touched: bool,
    /// Frame everything in the next frame (on opening and after a mode switch).
    pub reframe: bool,
    /// Where framing looks from: (yaw, pitch) in radians (the Front, Side and Top buttons).
    pub direction: (f64, f64),
    /// The viewport's rectangle in the last frame (points).
    pub rect: egui::Rect,
    pub show_skeleton: bool,
    /// Onion skin: how many earlier poses to draw (0 = off).
    pub ghosts: usize,
    pub bottom: BottomPanel,
    /// Follow: in Perform mode the camera keeps the character's ground position where it is
    /// on screen, smoothed.
    pub follow: bool,
    /// The camera target's offset from the character's ground position that Follow keeps
    /// (set when it engages and whenever the person moves the camera).
    pub follow_offset: Option<DVec3>,
    /// The selected controller's trail: frames either side of the playhead (0 = off).
    pub trail_frames: u32,
    /// Which axes the handles follow.
    pub gizmo_axes: crate::gizmo::Axes,
}

impl View {
    /// The camera of the viewport as last laid out.
    pub fn camera(&self) -> esk_core::Camera {
        self.camera.camera(crate::viewport::rect_size(self.rect))
    }
}

/// Recording: whether the next drag records, where takes are journaled, and what a new take
/// replaces.
#[derive(Debug, Default)]
pub(crate) struct Recording {
    pub armed: bool,
    pub journal: Option<Journal>,
    /// A layer being re-recorded: removed when the new take lands.
    pub rerecord: Option<LayerId>,
    /// A pass of bindings being recorded: every bound controller at once.
    pub pass: Option<LivePass>,
    /// Learn mode: the next source that moves far enough gets this row's target.
    pub learn: Option<LearnRow>,
    /// Keys a pass or learn mode took as sources this frame (so they are no shortcuts).
    pub keys_taken: Vec<egui::Key>,
    /// How many of the take's or pass's bank switches the journal has.
    pub switches_journaled: usize,
}

/// A pass of bindings in progress.
#[derive(Debug)]
pub(crate) struct LivePass {
    /// The bindings' state: events in, controller positions out.
    pub drive: esk_core::bindings::Drive,
    /// The wall clock the pass started at, seconds (event times count from it).
    pub start_s: f64,
}

/// A binding waiting for its source (learn mode).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LearnRow {
    pub target: esk_core::bindings::Target,
    pub mode: esk_core::bindings::Mode,
    pub shape: esk_core::bindings::Shape,
}

/// Design mode's held state: controllers left where they were dropped and manipulator values
/// typed or dragged, overriding what the sets compute until a marker registers them.
#[derive(Debug, Clone, Default)]
pub(crate) struct Posing {
    /// Absolute controller positions in their set frames.
    pub controllers: BTreeMap<SetId, DVec3>,
    pub values: BTreeMap<ManipulatorId, ManipulatorValue>,
    /// The held pose before each drag of pose mode (newest last), for Undo, and the poses
    /// undone, for Redo. Undo steps back through these before the document's history.
    pub undo: Vec<HeldPose>,
    pub redo: Vec<HeldPose>,
}

/// What pose mode holds at one moment, and how deep the document's history was then (Undo
/// takes whichever of a pose edit and a document edit is newer).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct HeldPose {
    pub controllers: BTreeMap<SetId, DVec3>,
    pub values: BTreeMap<ManipulatorId, ManipulatorValue>,
    pub edits: usize,
}

impl Posing {
    /// The held pose now, with the document's history `edits` deep.
    pub fn held(&self, edits: usize) -> HeldPose {
        HeldPose { controllers: self.controllers.clone(), values: self.values.clone(), edits }
    }

    pub fn restore(&mut self, pose: HeldPose) {
        self.controllers = pose.controllers;
        self.values = pose.values;
    }
}
