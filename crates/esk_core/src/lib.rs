//! Spatial keyframes (DESIGN §1–4): manipulators, individual and synchronizing sets, the
//! controller hierarchy with its frames, and the evaluation of a character from its top
//! controllers. Also the built-in creatures and the paper's iguana setup.
//!
//! Raw, editable data ([`Setup`]) is separate from compiled runtime data ([`Evaluator`]): the
//! evaluator factors each set once and then evaluates over caller-owned [`EvalBuffers`]
//! without allocating.

mod character;
pub mod creatures;
mod evaluator;
mod manipulator;
pub mod rotation;
mod setup;

pub use character::Character;
pub use evaluator::{CompileError, EvalBuffers, Evaluator, SetReport};
pub use manipulator::{
    ChannelMask, IkHandle, Manipulator, ManipulatorId, ManipulatorKind, ManipulatorValue, Pole,
};
pub use rotation::RotationMode;
pub use setup::{
    Frame, Marker, MarkerAdded, MarkerOutputs, SetId, SetKind, SetOptions, Setup, SetupError,
    SpatialSet,
};
