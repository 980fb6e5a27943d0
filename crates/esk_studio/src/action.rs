//! What panels ask for. A panel draws over a read-only [`crate::ctx::StudioCtx`] and writes
//! actions; [`crate::Studio::apply`] runs them after drawing, in order, and is the only code
//! that changes the document or the studio's state (the egui demo's `run_cmd`, rerun's
//! command sender).

use std::path::PathBuf;

use esk_core::{Command, LayerId, ManipulatorId, ManipulatorValue, SetId};
use esk_rig::JointId;
use glam::DVec3;

use crate::open::Request;
use crate::state::{BottomPanel, Mode, NewManipulator, SelectHow};
use crate::view::OrbitCamera;

/// One thing a panel asks the studio to do.
#[derive(Debug, Clone)]
pub(crate) enum Action {
    /// A document edit through the history.
    Edit(Command),
    Undo,
    Redo,
    /// Selects a controller, or nothing.
    Select(Option<SetId>),
    /// Picks (or unpicks) a manipulator for a new individual set.
    Pick(ManipulatorId, bool),
    /// Picks (or unpicks) a top controller for a new synchronizing set.
    PickChild(SetId, bool),
    /// Selects joints (`from_viewport`: the joint list scrolls to the last).
    SelectJoints {
        joints: Vec<JointId>,
        how: SelectHow,
        from_viewport: bool,
    },
    /// A manipulator on each selected joint; the new ones are picked for a set.
    MakeManipulators(NewManipulator),
    /// An individual set over the free manipulators on the selected joints (and the picked
    /// ones).
    SetFromSelection,
    /// Proposes a setup from the skeleton (shown on the character, items ticked).
    Suggest,
    /// Ticks or unticks item `set` of the proposal's manipulators (or, not `manipulator`, sets).
    Tick {
        manipulator: bool,
        set: usize,
        on: bool,
    },
    /// Applies the proposal's ticked items as one undoable edit.
    ApplySuggestion,
    DismissSuggestion,
    /// Makes the set's mirror image on the other side.
    MirrorSet(SetId),
    /// Pose mode holds the mirror of marker `index`'s pose (sides swapped).
    MirrorPose {
        set: SetId,
        index: usize,
    },
    /// Re-poses marker `index` with the pose as it is now; with symmetric editing, the mirror
    /// set's marker of the same number takes its mirror (one Undo step).
    Repose {
        set: SetId,
        index: usize,
    },
    /// Symmetric editing on or off.
    Symmetric(bool),
    /// A synchronizing set's markers made from its children's, phase by phase (a mirrored
    /// child half a cycle later when `alternate`).
    PhaseMarkers {
        set: SetId,
        alternate: bool,
    },
    /// A looping key layer through the set's markers over the timeline.
    KeyCycle(SetId),
    /// The camera looks from a direction (yaw and pitch, radians), everything framed.
    ViewFrom {
        yaw: f64,
        pitch: f64,
    },
    Mode(Mode),
    /// Moves the playhead (scene frames, clamped to the timeline).
    Seek(f64),
    Play(bool),
    /// Playback and recording speed (0.25–1×).
    Speed(f64),
    /// Arms (or disarms) recording: the next controller drag records a take.
    Arm(bool),
    /// Arms recording from a layer's start; the new take replaces the layer.
    Rerecord(LayerId),
    ShowSkeleton(bool),
    Follow(bool),
    /// Frames of the selected controller's trail either side of the playhead (0 = off).
    Trail(u32),
    /// How many onion-skin poses to draw.
    Ghosts(usize),
    Bottom(BottomPanel),
    /// The person placed the camera.
    Camera(OrbitCamera),
    /// Centres the camera on the selected controller (or the character).
    FrameSelection,
    /// Opens a file, a blank creature, a demo or a recovery copy (`force`: even over unsaved
    /// edits, the person said so).
    Open {
        request: Request,
        force: bool,
    },
    ShowOpen,
    Save,
    ShowSaveAs,
    SaveTo(PathBuf),
    ShowExport,
    /// Bakes and writes the export dialog's file on a worker.
    Export,
    /// Shows the handles of this manipulator.
    Activate(ManipulatorId),
    /// Which axes the handles follow.
    GizmoAxes(crate::gizmo::Axes),
    /// A drag of pose mode begins: the held pose before it becomes an Undo step.
    BeginPoseEdit,
    /// It ended: a drag that changed nothing leaves no Undo step.
    EndPoseEdit,
    /// Pose mode: holds a manipulator at a value.
    Hold(ManipulatorId, ManipulatorValue),
    /// Pose mode: holds a controller at a position in its set frame.
    HoldController(SetId, DVec3),
    /// Registers the held pose as a marker of the selected set.
    AddMarker,
    /// Drops what pose mode holds for the selected set.
    CancelPose,
    /// Removes a set and everything pose mode holds.
    DeleteSet(SetId),
    /// An individual set over the design panel's picked manipulators.
    CreateSet,
    /// A synchronizing set over the picked top controllers.
    CreateSync,
    /// Two-bone IK handles on every limb chain without one.
    LimbPresets,
    /// A curve manipulator (spline IK) on the chain `start`…`end` with `points` control points
    /// fitted to the rest pose, planted or turning with the chain's root.
    AddCurve {
        start: JointId,
        end: JointId,
        points: usize,
        planted: bool,
    },
    /// Holds the selected set's manipulators at a frame of a clip file.
    PoseFromClip {
        path: PathBuf,
        frame: usize,
    },
    /// Finds the planted feet's contacts from the motion (replacing the ones there).
    DetectContacts,
    /// A cycle puppet set named `name` from the clip at `path`, in the bank edited.
    CycleSet {
        path: PathBuf,
        name: String,
    },
    /// A controller key at the playhead, where the controller is now.
    AddKey,
    /// Starts a take on `set` (the wall clock `now`, seconds).
    StartTake {
        set: SetId,
        now: f64,
    },
    /// A pointer sample of the take in progress (world position).
    RecordPointer {
        now: f64,
        world: DVec3,
    },
    StopTake {
        now: f64,
    },
    /// Learn mode: binds the next source that moves to this row (`None`: stop learning).
    Learn(Option<crate::state::LearnRow>),
    /// The default gamepad preset: two sticks on two controllers, triggers for depth.
    BindPreset,
    /// Records a pass: every bound controller at once, from the wall clock `now`.
    StartPass {
        now: f64,
    },
    StopPass {
        now: f64,
    },
    /// Replaces the document with the autosave found beside its file.
    RecoverAutosave,
    DiscardAutosave,
    /// Opens recovery copy `k` of those found on start.
    OpenRecovery(usize),
    DiscardRecovery(usize),
    /// Keeps the recovery copies for the next start.
    RecoveryLater,
    /// Says something on the status line.
    Status(String),
    /// The bank numbered `index` (0-based, the setup's order): in Perform a live switch at
    /// the playhead, in Design the bank edited.
    SwitchBank(usize),
    /// The bank edited (new sets go in it; the design mode shows it).
    EditBank(esk_core::BankId),
}
