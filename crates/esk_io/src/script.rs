//! Record scripts (`esk record --script`): a camera and takes of timed pointer positions, the
//! same input a person's drags give the recorder.

use std::path::{Path, PathBuf};

use esk_core::performance::Smoothing;
use esk_core::{Camera, LayerMode};
use serde::Deserialize;

/// A scripted performance.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Script {
    /// The view the pointer positions are in.
    pub camera: Camera,
    /// The takes, performed in order.
    pub takes: Vec<ScriptTake>,
    /// Bank switches put in the bank lane with the takes (`[frame, "bank"]` or
    /// `{"frame", "bank", "half_life_s"}`).
    #[serde(default)]
    pub bank_switches: Vec<crate::switches::ScriptSwitch>,
}

/// One take: which controller, how, and the pointer path.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptTake {
    /// The controller's name (e.g. "Head", "Crawling").
    pub controller: String,
    /// The layer's name (default: `<controller> take <n>`).
    #[serde(default)]
    pub name: Option<String>,
    /// Playback speed while recording, 0.25–1.
    #[serde(default = "one")]
    pub speed: f64,
    /// Scene frame the take starts at.
    #[serde(default)]
    pub start_frame: f64,
    /// Loop recording range `[start, end)` in frames.
    #[serde(default)]
    pub loop_range: Option<[f64; 2]>,
    /// Punch-in/out range `[start, end)` in frames.
    #[serde(default)]
    pub punch: Option<[f64; 2]>,
    /// How the layer combines (default: absolute for a top controller's first layer).
    #[serde(default)]
    pub mode: Option<LayerMode>,
    /// Smoothing saved with the layer.
    #[serde(default)]
    pub smoothing: Smoothing,
    /// Pointer events `[t_s, x_px, y_px]`, time from the take's start, pixels offset from where
    /// the controller appears when the take starts (the grab point).
    pub drag_px: Vec<[f64; 3]>,
}

fn one() -> f64 {
    1.0
}

/// A script that cannot be performed. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    /// Not JSON, or not a script's fields.
    #[error("{path}:{line}:{column}: {message}")]
    Json { path: PathBuf, line: usize, column: usize, message: String },
    #[error(
        "{path}: the camera is degenerate (eye = target, up along the view, or bad field of view)"
    )]
    Camera { path: PathBuf },
    #[error("{path}: take {take}: no pointer events")]
    NoEvents { path: PathBuf, take: usize },
    #[error("{path}: take {take}: pointer event {event} is not finite")]
    NonFinite { path: PathBuf, take: usize, event: usize },
    #[error("{path}: take {take}: pointer event {event} is earlier than the one before")]
    TimeBackwards { path: PathBuf, take: usize, event: usize },
}

impl Script {
    /// Reads and checks a script file.
    pub fn read(path: &Path) -> Result<Self, ScriptError> {
        let bytes = std::fs::read(path)
            .map_err(|error| ScriptError::Io { path: path.to_owned(), error })?;
        Self::parse(&bytes, path)
    }

    /// Parses and checks a script's bytes; `path` names it in errors.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Self, ScriptError> {
        let script: Script = serde_json::from_slice(bytes).map_err(|e| ScriptError::Json {
            path: path.to_owned(),
            line: e.line(),
            column: e.column(),
            message: crate::project::json_message(&e),
        })?;
        let path = || path.to_owned();
        if !script.camera.is_valid() {
            return Err(ScriptError::Camera { path: path() });
        }
        for (take, t) in script.takes.iter().enumerate() {
            if t.drag_px.is_empty() {
                return Err(ScriptError::NoEvents { path: path(), take });
            }
            if let Some(event) = t.drag_px.iter().position(|e| e.iter().any(|v| !v.is_finite())) {
                return Err(ScriptError::NonFinite { path: path(), take, event });
            }
            if let Some(event) = t.drag_px.windows(2).position(|w| w[1][0] < w[0][0]) {
                return Err(ScriptError::TimeBackwards { path: path(), take, event: event + 1 });
            }
        }
        Ok(script)
    }
}
