//! Runs a character's spatial keyframes live. A setup compiled by esk — its sets' fitted
//! interpolants, the manipulators they drive, the rig solve — is a [`Program`]: data a glTF
//! file carries in the `ESK_spatial_keyframes` extension (`docs/runtime/`), evaluated over
//! caller-owned [`Buffers`]: controller positions in, joint local transforms and model matrices
//! out. esk's own evaluator is this one, so a file plays as the studio did.
//!
//! Without the default `std` feature the crate is `no_std` + `alloc` (maths from libm); the
//! `load` feature reads the extension from a `.glb`.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let program = esk_runtime::load_glb(&std::fs::read("iguana.glb")?)?;
//! let mut buffers = program.buffers();
//! let mut input = program.rest_input();
//! let top = program.controller_slot("Crawling").expect("the iguana's top controller");
//! input[top].z += 0.05;
//! program.evaluate_bank(0, &input, &mut buffers);
//! println!("{:?}", buffers.model_from_joint[0]);
//! # Ok(()) }
//! ```

#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

extern crate alloc;

mod data;
mod eval;
pub mod inertialize;
pub mod lanes;
#[cfg(feature = "load")]
mod load;
mod program;

pub use data::{
    BankData, Channel, ControllerOutput, CurveData, CurvePointData, EXTENSION_NAME, IkData,
    JointData, MAJOR_VERSION, ManipulatorData, ManipulatorKindData, ManipulatorOutput,
    ManipulatorValue, OutputsData, PoleData, ProgramData, RotationOutput, SetData, SpaceAxes,
    VERSION,
};
pub use esk_rbf::RbfData;
pub use eval::{Buffers, locator_frame};
#[cfg(feature = "load")]
pub use load::{LoadError, load_glb, load_gltf_json, read_glb_json};
pub use program::{FormatError, Program};
