//! Reading and writing characters, motion and esk projects.
//!
//! Today: BVH import (any channel order per joint, End Sites, CRLF/LF/tabs, frame-time override,
//! scale, Z-up) with typed errors naming the line, and BVH export with a chosen rotation order
//! and precision. glTF, ASF/AMC and project files follow (issues #3 and #4).

pub mod asf;
pub mod bvh;
mod gltf_read;
mod gltf_write;
mod motion;

pub use asf::{Amc, Asf, AsfBone, AsfError, AsfFileError, CGSPEED_TO_ASF, Dof};
pub use bvh::{
    Bvh, BvhChannel, BvhError, BvhFileError, BvhImportOptions, BvhJoint, BvhSummary,
    BvhWriteOptions, UpAxis, write_bvh,
};
pub use gltf_read::{
    GltfChannel, GltfClip, GltfError, GltfMesh, GltfNode, GltfPrimitive, GltfScene, GltfSkin,
    GltfSummary, Interpolation, Path3,
};
pub use gltf_write::{write_glb, write_scene_glb};
pub use motion::{Motion, MotionError};
