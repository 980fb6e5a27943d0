//! Reading and writing characters, motion and esk projects.
//!
//! glTF 2.0 import and export, BVH import and export, ASF/AMC import, each with typed errors
//! naming the file and the place; and esk project files (versioned, migrated, saved
//! atomically, with a journal for takes in progress).

pub mod asf;
pub mod bvh;
pub mod events;
pub mod export;
mod gltf_read;
mod gltf_write;
mod motion;
pub mod project;
pub mod script;
pub mod switches;

pub use asf::{Amc, Asf, AsfBone, AsfError, AsfFileError, CGSPEED_TO_ASF, Dof};
pub use bvh::{
    Bvh, BvhChannel, BvhError, BvhFileError, BvhImportOptions, BvhJoint, BvhSummary,
    BvhWriteOptions, UpAxis, write_bvh,
};
pub use events::{EventScript, EventsError};
pub use gltf_read::{
    GltfChannel, GltfClip, GltfError, GltfImage, GltfLook, GltfMesh, GltfMorphTarget, GltfNode,
    GltfPrimitive, GltfScene, GltfSkin, GltfSummary, ImageSource, Interpolation, Path3,
    linear_to_srgb, srgb_to_linear,
};
pub use gltf_write::{write_glb, write_scene_glb};
pub use motion::{
    Motion, MotionError, MotionReadError, MotionReadOptions, SiblingAsfError, sibling_asf,
};
pub use script::{Script, ScriptError, ScriptTake};
