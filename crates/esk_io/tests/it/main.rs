//! Integration tests of esk_io on the real files of `../shared/data`.

#[path = "../../../../support/testdata.rs"]
mod testdata;

mod asf;
mod bvh;
mod damage;
mod gltf;
mod hierarchy;
mod messages;
mod passes;
mod project;
#[path = "../../../../support/proposals.rs"]
mod proposals;
mod runtime;
mod suggest;
