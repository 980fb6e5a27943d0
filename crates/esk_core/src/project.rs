//! The project model (DESIGN §7): which character, its setup, and the performance. The file
//! format (header, versions, migration, atomic saves, the take journal) lives in `esk_io`.

use serde::{Deserialize, Serialize};

use crate::bindings::{BindingError, BindingTable};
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
    Builtin {
        /// The creature's name (`iguana`, `humanoid`, `fish`, `mouse`).
        builtin: String,
        /// The generator version it was made with.
        generator_version: u32,
    },
    /// A character file, relative to the project file, and its SHA-256 (lowercase hex).
    File {
        /// The file's path relative to the project file.
        file: String,
        /// Its SHA-256 when the project was made.
        sha256: String,
    },
}

/// Everything a project file holds besides its header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Project {
    /// The character animated.
    pub character: CharacterSource,
    /// Manipulators, sets and markers.
    pub setup: Setup,
    /// Layers and the timeline.
    pub performance: Performance,
    /// Which input sources drive which controllers while performing.
    pub bindings: BindingTable,
}

/// A project that does not fit its character, with where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProjectError {
    /// The setup does not fit the character.
    #[error("{at}: {error}")]
    Setup {
        /// Where: the manipulator, set or marker.
        at: String,
        /// What is wrong there.
        error: SetupError,
    },
    /// A layer, or the timeline, cannot be played.
    #[error("{}: {error}", .layer.map_or("timeline".to_owned(), |l| format!("layer {}", l.0)))]
    Layer {
        /// The layer (`None`: the timeline).
        layer: Option<LayerId>,
        /// What is wrong with it.
        error: LayerError,
    },
    /// A layer moves a set that does not exist.
    #[error("layer {layer} moves set {set}, which does not exist")]
    LayerTarget {
        /// The layer's id.
        layer: u32,
        /// The set id it names.
        set: u32,
    },
    /// The binding table does not fit the setup.
    #[error(transparent)]
    Bindings(#[from] BindingError),
}

impl Project {
    /// An empty performance on `timeline` over `setup`.
    pub fn new(
        character: CharacterSource,
        setup: Setup,
        timeline: Timeline,
    ) -> Result<Self, LayerError> {
        let performance = Performance::new(timeline)?;
        Ok(Self { character, setup, performance, bindings: BindingTable::default() })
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
        crate::banks::check_lane(self.performance.bank_switches(), |b| self.setup.bank(b).is_ok())
            .map_err(|e| ProjectError::Layer { layer: None, error: e.into() })?;
        for track in &self.performance.contacts().tracks {
            let error = match self.setup.manipulator(track.manipulator) {
                Ok(m) if matches!(m.kind, crate::ManipulatorKind::Ik(_)) => continue,
                Ok(m) => SetupError::NotIk(m.name.clone()),
                Err(error) => error,
            };
            return Err(ProjectError::Setup { at: "contacts".to_owned(), error });
        }
        self.bindings.validate(&self.setup, &self.performance)?;
        Ok(())
    }
}
