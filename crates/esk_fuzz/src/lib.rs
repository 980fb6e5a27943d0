//! Fuzz targets for every reader of bytes from outside: glTF (JSON and `.glb`), BVH, ASF and
//! AMC, project files, take journals and record scripts. A target fails by panicking (a
//! reader must return an error instead), by a glTF reader panic its guard caught, by
//! allocating past [`CAP_BYTES`] ([`CappedAlloc`] aborts) or by running past [`HANG_S`].
//!
//! The same targets run three ways: instrumented under AFL++ (`fuzz/afl`, driven by
//! `fuzz/run`), replayed over the saved corpus (`fuzz/corpus`) and mutated in-process for a
//! minute in the test suite, both uninstrumented.

#![warn(missing_docs)]

mod alloc;
mod mutate;
mod seeds;
mod targets;

pub use alloc::{CAP_BYTES, CappedAlloc, live_bytes, watch_input};
pub use mutate::Mutator;
pub use seeds::{SEED_MAX_BYTES, seeds};
pub use targets::{AMC_SPLIT, Target};

/// An input running longer than this, seconds, is a hang.
pub const HANG_S: f64 = 1.0;
