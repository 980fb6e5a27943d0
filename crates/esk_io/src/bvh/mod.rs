//! BVH motion capture: read, sample, write.
//!
//! Conventions: a joint's CHANNELS list its rotations in the order they multiply
//! (`Zrotation Xrotation Yrotation` is `Rz · Rx · Ry`, the rightmost applied first); position
//! channels replace the OFFSET components they name (the root's OFFSET is usually zero).

mod read;
mod write;

use std::path::{Path, PathBuf};

use esk_rig::{EulerOrder, Skeleton, SkeletonBuilder, Transform};
use glam::{DQuat, DVec3};
use serde::Serialize;

pub use write::{BvhWriteOptions, write_bvh};

/// One channel of a BVH joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BvhChannel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl BvhChannel {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "xposition" => Self::Xposition,
            "yposition" => Self::Yposition,
            "zposition" => Self::Zposition,
            "xrotation" => Self::Xrotation,
            "yrotation" => Self::Yrotation,
            "zrotation" => Self::Zrotation,
            _ => return None,
        })
    }

    /// The name as BVH writes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Xposition => "Xposition",
            Self::Yposition => "Yposition",
            Self::Zposition => "Zposition",
            Self::Xrotation => "Xrotation",
            Self::Yrotation => "Yrotation",
            Self::Zrotation => "Zrotation",
        }
    }

    /// The axis (0 = x, 1 = y, 2 = z) and whether it is a rotation.
    fn axis(self) -> (usize, bool) {
        match self {
            Self::Xposition => (0, false),
            Self::Yposition => (1, false),
            Self::Zposition => (2, false),
            Self::Xrotation => (0, true),
            Self::Yrotation => (1, true),
            Self::Zrotation => (2, true),
        }
    }
}

/// A joint of the HIERARCHY block.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    pub name: String,
    /// Index of the parent in [`Bvh::joints`] (file order, parents first).
    pub parent: Option<usize>,
    /// Rest translation from the parent, file units.
    pub offset: DVec3,
    pub channels: Vec<BvhChannel>,
    /// The End Site's offset, for a leaf.
    pub end_site: Option<DVec3>,
}

/// A parsed BVH file.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// Joints in file order (depth first, parents before children).
    pub joints: Vec<BvhJoint>,
    /// Number of frames.
    pub frames: usize,
    /// Seconds per frame, as the header says unless overridden.
    pub frame_time_s: f64,
    /// `frames × channels` values, row-major; rotations in degrees.
    pub motion: Vec<f64>,
    /// The file used CRLF line ends.
    pub crlf: bool,
    /// Applied before the root's own transform: identity, or a −90° turn about x for a Z-up
    /// file read as Y-up.
    pub root_correction: DQuat,
}

/// A malformed BVH file, with the 1-based line (or byte offset) where it went wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BvhError {
    #[error("byte {byte_offset}: not UTF-8 text")]
    NotText { byte_offset: usize },
    #[error("line {line}: expected {expected}, found {found:?}")]
    Unexpected { line: usize, expected: &'static str, found: String },
    #[error("line {line}: the file ends inside {inside}")]
    Truncated { line: usize, inside: &'static str },
    #[error("line {line}: the file ends without a MOTION block")]
    NoMotion { line: usize },
    #[error("line {line}: {what} is not a number: {token:?}")]
    BadNumber { line: usize, what: &'static str, token: String },
    #[error("line {line}: {what} {token} is out of range ({range})")]
    OutOfRange { line: usize, what: &'static str, token: String, range: &'static str },
    #[error("line {line}: unknown channel {token:?} (X/Y/Z position or rotation)")]
    UnknownChannel { line: usize, token: String },
    #[error("line {line}: channel {token:?} listed twice")]
    RepeatedChannel { line: usize, token: String },
    #[error("line {line}: joint name {name:?} is used twice")]
    DuplicateJoint { line: usize, name: String },
    /// A frame line has fewer or more values than the hierarchy declares channels. Check the
    /// MOTION block.
    #[error("line {line}: frame has {found} values, the hierarchy declares {expected} channels")]
    FrameWidth { line: usize, expected: usize, found: usize },
    #[error("line {line}: the header declares {declared} frames, the file has {found}")]
    FrameCount { line: usize, declared: usize, found: usize },
}

impl BvhError {
    /// The 1-based line of the problem (0 for a byte-offset error).
    pub fn line(&self) -> usize {
        match self {
            Self::NotText { .. } => 0,
            Self::Unexpected { line, .. }
            | Self::Truncated { line, .. }
            | Self::NoMotion { line }
            | Self::BadNumber { line, .. }
            | Self::OutOfRange { line, .. }
            | Self::UnknownChannel { line, .. }
            | Self::RepeatedChannel { line, .. }
            | Self::DuplicateJoint { line, .. }
            | Self::FrameWidth { line, .. }
            | Self::FrameCount { line, .. } => *line,
        }
    }
}

/// A BVH file that could not be read, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum BvhFileError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: {error}")]
    Parse { path: PathBuf, error: BvhError },
}

/// Import adjustments: the header's frame time can lie, units and up axes differ.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BvhImportOptions {
    /// Seconds per frame to use instead of the header's (`cmu_02_03_run.bvh` claims 30 fps of
    /// what is 120 fps data).
    pub frame_time_s: Option<f64>,
    /// Multiply every length by this (e.g. 0.0564 for CMU units to metres); default 1.
    pub scale: Option<f64>,
    /// The file's up axis; Z-up files are turned to esk's Y-up.
    pub up: UpAxis,
}

/// Which axis points up in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpAxis {
    #[default]
    Y,
    Z,
}

impl Bvh {
    /// Parses BVH bytes.
    pub fn parse(bytes: &[u8]) -> Result<Self, BvhError> {
        read::parse(bytes)
    }

    /// Reads and parses a BVH file, applying `options`.
    pub fn read(path: &Path, options: &BvhImportOptions) -> Result<Self, BvhFileError> {
        let bytes = std::fs::read(path)
            .map_err(|error| BvhFileError::Io { path: path.to_owned(), error })?;
        let mut bvh = Self::parse(&bytes)
            .map_err(|error| BvhFileError::Parse { path: path.to_owned(), error })?;
        bvh.apply(options);
        Ok(bvh)
    }

    /// Applies frame-time override, scale and up-axis conversion in place.
    pub fn apply(&mut self, options: &BvhImportOptions) {
        if let Some(t) = options.frame_time_s.filter(|t| t.is_finite() && *t > 0.0) {
            self.frame_time_s = t;
        }
        if let Some(scale) = options.scale.filter(|s| s.is_finite() && *s > 0.0) {
            for joint in &mut self.joints {
                joint.offset *= scale;
                joint.end_site = joint.end_site.map(|s| s * scale);
            }
            let width = self.channel_count();
            let positions: Vec<usize> =
                self.channel_columns().filter(|(_, c)| !c.axis().1).map(|(i, _)| i).collect();
            for frame in self.motion.chunks_mut(width.max(1)) {
                positions.iter().for_each(|&i| frame[i] *= scale);
            }
        }
        if options.up == UpAxis::Z {
            self.turn_z_up_to_y_up();
        }
    }

    /// Z-up to Y-up: a −90° turn about x ahead of the root (offsets stay in joint frames).
    fn turn_z_up_to_y_up(&mut self) {
        self.root_correction =
            DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2) * self.root_correction;
    }

    /// Total number of channels (values per frame).
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// `(column, channel)` for every channel of every joint, in frame order.
    fn channel_columns(&self) -> impl Iterator<Item = (usize, BvhChannel)> + '_ {
        self.joints.iter().flat_map(|j| j.channels.iter().copied()).enumerate()
    }

    /// Frames per second implied by the frame time.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time_s
    }

    /// Duration in seconds: frames × frame time.
    pub fn duration_s(&self) -> f64 {
        self.frames as f64 * self.frame_time_s
    }

    /// The skeleton: one joint per BVH joint (End Sites are not joints), rest = OFFSETs.
    pub fn skeleton(&self) -> Skeleton {
        let mut builder = SkeletonBuilder::new();
        for joint in &self.joints {
            let parent = joint.parent.map(|p| self.joints[p].name.as_str());
            builder.joint(&joint.name, parent, Transform::from_translation(joint.offset));
        }
        builder.build().expect("a parsed BVH hierarchy is a valid skeleton")
    }

    /// Local transforms of every joint at `frame` (clamped to the last; rest for a file without
    /// frames), in file order.
    pub fn local_pose(&self, frame: usize, out: &mut [Transform]) {
        let width = self.channel_count();
        let frame = frame.min(self.frames.saturating_sub(1));
        // A file with no frames poses at rest: every channel 0.
        let rest = vec![0.0; if self.frames == 0 { width } else { 0 }];
        let values = self.motion.get(frame * width..(frame + 1) * width).unwrap_or(&rest);
        let mut column = 0;
        for (joint, local) in self.joints.iter().zip(out.iter_mut()) {
            let mut translation = joint.offset;
            let mut rotation = DQuat::IDENTITY;
            for channel in &joint.channels {
                let value = values[column];
                column += 1;
                match channel.axis() {
                    (axis, false) => translation[axis] = value,
                    (axis, true) => rotation *= axis_rotation(axis, value.to_radians()),
                }
            }
            if joint.parent.is_none() {
                translation = self.root_correction * translation;
                rotation = self.root_correction * rotation;
            }
            *local = Transform::from_translation_rotation(translation, rotation.normalize());
        }
    }

    /// The rotation order of a joint's rotation channels in esk's terms, if it has all three.
    pub fn rotation_order(&self, joint: usize) -> Option<EulerOrder> {
        let axes: Vec<usize> = self.joints[joint]
            .channels
            .iter()
            .filter_map(|c| match c.axis() {
                (axis, true) => Some(axis),
                _ => None,
            })
            .collect();
        // Listed order multiplies left to right, so the application order is reversed.
        match axes[..] {
            [a, b, c] => EulerOrder::from_axes([c, b, a]),
            _ => None,
        }
    }

    /// What `esk inspect --json` reports for a BVH file.
    pub fn summary(&self) -> BvhSummary {
        let channel_names =
            |j: &BvhJoint| j.channels.iter().map(|c| c.name().to_owned()).collect::<Vec<_>>();
        let mut rotation_orders: Vec<String> = Vec::new();
        for joint in self.joints.iter().filter(|j| j.parent.is_some()) {
            let listed: Vec<&str> =
                joint.channels.iter().filter(|c| c.axis().1).map(|c| c.name()).collect();
            let listed = listed.join(" ");
            if !listed.is_empty() && !rotation_orders.contains(&listed) {
                rotation_orders.push(listed);
            }
        }
        BvhSummary {
            format: "bvh",
            joints: self.joints.len(),
            end_sites: self.joints.iter().filter(|j| j.end_site.is_some()).count(),
            channels: self.channel_count(),
            frames: self.frames,
            frame_time: self.frame_time_s,
            fps: self.fps(),
            duration_s: self.duration_s(),
            crlf: self.crlf,
            root: self.joints[0].name.clone(),
            root_channels: channel_names(&self.joints[0]),
            rotation_order_nonroot: rotation_orders,
            joint_names: self.joints.iter().map(|j| j.name.clone()).collect(),
            joint_parents: self
                .joints
                .iter()
                .map(|j| j.parent.map(|p| self.joints[p].name.clone()))
                .collect(),
        }
    }
}

/// The facts `esk inspect` prints for a BVH file (field names match `manifest.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BvhSummary {
    pub format: &'static str,
    pub joints: usize,
    pub end_sites: usize,
    pub channels: usize,
    pub frames: usize,
    pub frame_time: f64,
    pub fps: f64,
    pub duration_s: f64,
    pub crlf: bool,
    pub root: String,
    pub root_channels: Vec<String>,
    pub rotation_order_nonroot: Vec<String>,
    pub joint_names: Vec<String>,
    pub joint_parents: Vec<Option<String>>,
}

fn axis_rotation(axis: usize, radians: f64) -> DQuat {
    match axis {
        0 => DQuat::from_rotation_x(radians),
        1 => DQuat::from_rotation_y(radians),
        _ => DQuat::from_rotation_z(radians),
    }
}
