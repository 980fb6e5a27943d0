//! The project model (DESIGN §7): which character, its setup, and the performance. The file
//! format (header, versions, migration, atomic saves, the take journal) lives in `esk_io`.

use serde::{Deserialize, Serialize};

use crate::character::Character;
use crate::performance::{LayerError, LayerId, Performance, Timeline};
use crate::setup::{Setup, SetupError};

/// The evaluation semantics a project was made with. Bump it whenever the same project would
/// evaluate differently; loading an older one warns that output may move.
pub const SOLVER_VERSION: u32 = 2;

/// Where the character comes from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum CharacterSource {
    /// A built-in creature; generation is deterministic per generator version.
    Builtin { builtin: String, generator_version: u32 },
    /// A character file, relative to the project file, and its SHA-256 (lowercase hex).
    File { file: String, sha256: String },
}

/// Everything a project file holds besides its header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Project {
    pub character: CharacterSource,
    pub setup: Setup,
    pub performance: Performance,
}

/// A project that does not fit its character, with where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProjectError {
    #[error("{at}: {error}")]
    Setup { at: String, error: SetupError },
    #[error("{}: {error}", .layer.map_or("timeline".to_owned(), |l| format!("layer {}", l.0)))]
    Layer { layer: Option<LayerId>, error: LayerError },
    #[error("layer {layer} moves set {set}, which does not exist")]
    LayerTarget { layer: u32, set: u32 },
}

impl Project {
    /// An empty performance on `timeline` over `setup`.
    pub fn new(
        character: CharacterSource,
        setup: Setup,
        timeline: Timeline,
    ) -> Result<Self, LayerError> {
        Ok(Self { character, setup, performance: Performance::new(timeline)? })
    }

    /// Checks everything a file could get wrong against the character it names.
    pub fn validate(&self, character: &Character) -> Result<(), ProjectError> {
        self.setup
            .validate(&character.skeleton)
            .map_err(|(at, error)| ProjectError::Setup { at, error })?;
        self.performance
            .validate()
            .map_err(|(layer, error)| ProjectError::Layer { layer, error })?;
        for (id, layer) in self.performance.layers() {
            if self.setup.set(layer.controller).is_err() {
                return Err(ProjectError::LayerTarget { layer: id.0, set: layer.controller.0 });
            }
        }
        Ok(())
    }
}
