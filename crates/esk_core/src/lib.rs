//! Spatial keyframes (DESIGN §1–4): manipulators, individual and synchronizing sets, the
//! controller hierarchy with its frames, and the evaluation of a character from its top
//! controllers; the offline stages (bake, reduction) and the paper's experiments ([`paper`]).
//! The built-in creatures live in `esk_creatures`.
//!
//! Raw, editable data ([`Setup`]) is separate from compiled runtime data ([`Evaluator`]): the
//! evaluator factors each set once and then evaluates over caller-owned [`EvalBuffers`]
//! without allocating.

#![warn(missing_docs)]

pub mod bake;
pub mod banks;
pub mod bindings;
pub mod camera;
mod character;
pub mod contacts;
pub mod cycle;
mod evaluator;
pub mod history;
pub use esk_runtime::inertialize;
pub mod keys;
mod manipulator;
pub mod paper;
pub mod performance;
pub mod project;
pub mod recorder;
pub mod reduce;
pub mod rotation;
pub mod session;
mod setup;
pub mod spline;
pub mod suggest;

pub use camera::Camera;
pub use character::Character;
pub use evaluator::{
    CompileError, EvalBuffers, Evaluator, LANES, LaneBuffers, LaneValue, SetReport,
};
pub use history::{Command, CommandError, History};
pub use manipulator::{
    CURVE_ROLL_MASK, ChannelMask, CurveHandle, CurvePoints, IkHandle, MAX_CURVE_POINTS,
    Manipulator, ManipulatorId, ManipulatorKind, ManipulatorValue, Pole, SpaceAxes, locator_frame,
};
pub use performance::{Layer, LayerId, LayerMode, LayerSource, Performance, Playback, Timeline};
pub use project::{CharacterSource, Project, SOLVER_VERSION};
pub use recorder::{Pass, Recorder, Take, TakeSettings, WeightTake};
pub use rotation::RotationMode;
pub use session::{BindingsPass, PassSettings, Session, SessionError};
pub use setup::{
    Bank, BankId, FIRST_BANK_NAME, Frame, Marker, MarkerAdded, MarkerOutputs, MarkerRegion, SetId,
    SetKind, SetOptions, Setup, SetupError, SpatialSet,
};
