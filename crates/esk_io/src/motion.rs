//! A sampled clip on a skeleton: what every importer produces and every exporter consumes.

use std::path::{Path, PathBuf};

use esk_rig::{JointId, Skeleton, Transform};
use glam::{DAffine3, DQuat, DVec3};

use crate::asf::{Amc, Asf, AsfFileError};
use crate::bvh::{Bvh, BvhFileError, BvhImportOptions, BvhWriteOptions, UpAxis, write_bvh};
use crate::{GltfError, GltfScene};

/// How to read motion from a file (what `esk convert`, `esk imitate` and the studio share).
#[derive(Debug, Clone, Default)]
pub struct MotionReadOptions {
    /// BVH: seconds per frame, overriding the header (which can be wrong).
    pub frame_time_s: Option<f64>,
    /// Every translation times this.
    pub scale: Option<f64>,
    /// BVH: the file's up axis.
    pub up: UpAxis,
    /// glTF: the clip, by name or index; default the first.
    pub clip: Option<String>,
    /// glTF: the skin whose joints become the skeleton.
    pub skin: Option<usize>,
    /// glTF: the sampling rate (default the clip's key rate); AMC: the capture rate (default 120).
    pub fps: Option<f64>,
    /// AMC: the skeleton (default the only `.asf` beside the motion).
    pub asf: Option<PathBuf>,
}

/// Why a motion file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MotionReadError {
    #[error(transparent)]
    Bvh(#[from] BvhFileError),
    #[error(transparent)]
    Gltf(#[from] GltfError),
    #[error(transparent)]
    AsfFile(#[from] AsfFileError),
    #[error("{path}: {error}")]
    Motion { path: PathBuf, error: MotionError },
    #[error("{path}: no clip called {name:?}")]
    NoClipNamed { path: PathBuf, name: String },
    #[error("{path}: the frame rate must be positive, got {fps}")]
    BadRate { path: PathBuf, fps: f64 },
    /// An `.amc` take needs its skeleton: one `.asf` beside it, or named.
    #[error("{path}: {error}")]
    Asf { path: PathBuf, error: SiblingAsfError },
    #[error("{path}: motion is read from .bvh, .glb, .gltf or .amc files")]
    Unsupported { path: PathBuf },
}

/// Why the `.asf` skeleton of an `.amc` take could not be found beside it.
#[derive(Debug, thiserror::Error)]
pub enum SiblingAsfError {
    #[error("listing {dir}: {error}")]
    List { dir: PathBuf, error: std::io::Error },
    #[error("no .asf skeleton beside it")]
    None,
    #[error("{0} .asf files beside it")]
    Several(usize),
}

/// Frames of joint local transforms at a fixed rate.
#[derive(Debug, Clone)]
pub struct Motion {
    pub skeleton: Skeleton,
    /// Leaf joints' tip offsets (BVH End Sites, ASF bone ends), in the joint's frame.
    pub end_sites: Vec<(JointId, DVec3)>,
    /// `frames × joints` local transforms, frame-major.
    pub locals: Vec<Transform>,
    /// Seconds per frame.
    pub frame_time_s: f64,
}

impl Motion {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.locals.len() / self.skeleton.len().max(1)
    }

    /// One frame's local transforms.
    pub fn frame(&self, frame: usize) -> &[Transform] {
        let n = self.skeleton.len();
        &self.locals[frame * n..(frame + 1) * n]
    }

    /// Every frame of a BVH file.
    pub fn from_bvh(bvh: &Bvh) -> Self {
        let skeleton = bvh.skeleton();
        let n = skeleton.len();
        let mut locals = vec![Transform::IDENTITY; n * bvh.frames];
        for (f, frame) in locals.chunks_mut(n).enumerate() {
            bvh.local_pose(f, frame);
        }
        let end_sites = bvh
            .joints
            .iter()
            .enumerate()
            .filter_map(|(i, j)| j.end_site.map(|s| (JointId(i as u32), s)))
            .collect();
        Self { skeleton, end_sites, locals, frame_time_s: bvh.frame_time_s }
    }

    /// Every frame of an AMC motion on its ASF skeleton; AMC stores no rate, so the caller
    /// gives it (CMU captures at 120 fps).
    pub fn from_asf_amc(asf: &Asf, amc: &Amc, frame_time_s: f64) -> Self {
        let skeleton = asf.skeleton();
        let n = skeleton.len();
        let mut locals = vec![Transform::IDENTITY; n * amc.frames];
        let mut global = vec![DQuat::IDENTITY; n];
        for (f, frame) in locals.chunks_mut(n).enumerate() {
            asf.local_pose(amc, f, &mut global, frame);
        }
        let end_sites = asf
            .bones
            .iter()
            .enumerate()
            .filter(|(i, _)| !asf.bones.iter().any(|b| b.parent == Some(*i)))
            .map(|(i, b)| (JointId(i as u32 + 1), b.direction * b.length))
            .collect();
        Self { skeleton, end_sites, locals, frame_time_s }
    }

    /// Multiplies every length (rest offsets, translations, end sites) by `factor`.
    pub fn scale(&mut self, factor: f64) {
        let mut builder = esk_rig::SkeletonBuilder::new();
        for j in self.skeleton.joints() {
            let mut rest = self.skeleton.rest()[j.index()];
            rest.translation *= factor;
            builder.joint(
                self.skeleton.name(j),
                self.skeleton.parent(j).map(|p| self.skeleton.name(p)),
                rest,
            );
        }
        self.skeleton = builder.build().expect("rescaling keeps a valid skeleton");
        self.locals.iter_mut().for_each(|t| t.translation *= factor);
        self.end_sites.iter_mut().for_each(|(_, s)| *s *= factor);
    }

    /// The clip as BVH text, with warnings for what BVH cannot store.
    pub fn to_bvh(&self, options: &BvhWriteOptions) -> (String, Vec<String>) {
        write_bvh(&self.skeleton, &self.end_sites, &self.locals, self.frame_time_s, options)
    }
}

/// Why a glTF clip could not become a [`Motion`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("no clip {index}: the file has {count}")]
    NoClip { index: usize, count: usize },
    #[error("no skin {index}: the file has {count}")]
    NoSkin { index: usize, count: usize },
    #[error("frame rate must be positive, got {0}")]
    BadRate(f64),
    #[error("the file has no nodes to animate")]
    Empty,
}

impl Motion {
    /// Reads a BVH, glTF clip or ASF/AMC take, with what was simplified on the way.
    pub fn read(
        path: &Path,
        options: &MotionReadOptions,
    ) -> Result<(Self, Vec<String>), MotionReadError> {
        let extension =
            path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let (mut motion, warnings) = match extension.as_str() {
            "bvh" => {
                let import = BvhImportOptions {
                    frame_time_s: options.frame_time_s,
                    scale: options.scale,
                    up: options.up,
                };
                // The importer scales (and ignores a scale that is not positive).
                return Ok((Self::from_bvh(&Bvh::read(path, &import)?), Vec::new()));
            }
            "glb" | "gltf" => {
                let scene = GltfScene::read(path)?;
                let clip = match &options.clip {
                    None => 0,
                    Some(name) => match name.parse::<usize>() {
                        Ok(index) => index,
                        Err(_) => scene
                            .clips
                            .iter()
                            .position(|c| c.name.as_deref() == Some(name))
                            .ok_or_else(|| MotionReadError::NoClipNamed {
                                path: path.to_owned(),
                                name: name.clone(),
                            })?,
                    },
                };
                let fps = options.fps.unwrap_or_else(|| key_rate(&scene, clip));
                Self::from_gltf(&scene, clip, options.skin, fps)
                    .map_err(|error| MotionReadError::Motion { path: path.to_owned(), error })?
            }
            "amc" => {
                let fps = options.fps.unwrap_or(120.0);
                if !(fps.is_finite() && fps > 0.0) {
                    return Err(MotionReadError::BadRate { path: path.to_owned(), fps });
                }
                let asf_path = match &options.asf {
                    Some(asf) => asf.clone(),
                    None => sibling_asf(path)
                        .map_err(|error| MotionReadError::Asf { path: path.to_owned(), error })?,
                };
                let asf = Asf::read(&asf_path)?;
                let amc = asf.read_amc(path)?;
                (Self::from_asf_amc(&asf, &amc, 1.0 / fps), Vec::new())
            }
            _ => return Err(MotionReadError::Unsupported { path: path.to_owned() }),
        };
        if let Some(scale) = options.scale {
            motion.scale(scale);
        }
        Ok((motion, warnings))
    }

    /// Samples clip `clip` of a glTF scene at `fps` into a single-rooted skeleton: the nodes
    /// from the lowest common ancestor of skin `skin`'s joints (every node when the file has no
    /// skin) down to each joint. Non-joint ancestors above it (matrices, scale) are baked into
    /// the root; a non-uniform scale there is approximated by its mean and reported.
    pub fn from_gltf(
        scene: &GltfScene,
        clip: usize,
        skin: Option<usize>,
        fps: f64,
    ) -> Result<(Self, Vec<String>), MotionError> {
        let mut warnings = Vec::new();
        if !(fps.is_finite() && fps > 0.0) {
            return Err(MotionError::BadRate(fps));
        }
        let clip_data = scene
            .clips
            .get(clip)
            .ok_or(MotionError::NoClip { index: clip, count: scene.clips.len() })?;
        let wanted: Vec<usize> = match (scene.skins.is_empty(), skin.unwrap_or(0)) {
            (true, _) => (0..scene.nodes.len()).collect(),
            (false, s) => scene
                .skins
                .get(s)
                .ok_or(MotionError::NoSkin { index: s, count: scene.skins.len() })?
                .joints
                .clone(),
        };
        if wanted.is_empty() {
            return Err(MotionError::Empty);
        }
        let ancestry = |n: usize| {
            std::iter::successors(Some(n), |c| scene.nodes[*c].parent).collect::<Vec<_>>()
        };
        // Keep every node on a path from the top of the wanted joints down to one of them.
        let mut keep = vec![false; scene.nodes.len()];
        for &w in &wanted {
            ancestry(w).into_iter().for_each(|a| keep[a] = true);
        }
        let top = {
            let first = ancestry(wanted[0]);
            let common =
                first.iter().copied().find(|a| wanted.iter().all(|w| ancestry(*w).contains(a)));
            common.unwrap_or(*first.last().expect("a node is its own ancestor"))
        };
        ancestry(top).into_iter().skip(1).for_each(|a| keep[a] = false);
        let above = ancestry(top)
            .into_iter()
            .skip(1)
            .fold(DAffine3::IDENTITY, |acc, a| scene.nodes[a].rest.to_affine() * acc);
        let (scale, rotation, translation) = above.to_scale_rotation_translation();
        if (scale - DVec3::splat(scale.x)).abs().max_element() > 1e-6 * scale.x.abs() {
            warnings
                .push(format!("non-uniform scale {scale} above the skeleton, baked as its mean"));
        }
        let uniform = (scale.x + scale.y + scale.z) / 3.0;
        let baked = DAffine3::from_rotation_translation(rotation, translation);
        let kept: Vec<usize> = (0..scene.nodes.len()).filter(|i| keep[*i]).collect();
        let names = scene.unique_names();
        let mut builder = esk_rig::SkeletonBuilder::new();
        for &i in &kept {
            let node = &scene.nodes[i];
            let parent = node.parent.filter(|_| i != top).map(|p| names[p].as_str());
            builder.joint(&names[i], parent, bake(node.rest, i == top, uniform, &baked));
        }
        let skeleton = builder.build().expect("kept nodes form a tree");
        let index_of: Vec<Option<usize>> = {
            let mut map = vec![None; scene.nodes.len()];
            for &i in &kept {
                map[i] = skeleton.find(&names[i]).map(JointId::index);
            }
            map
        };
        let (t_min, t_max) = clip_data
            .channels
            .iter()
            .flat_map(|c| c.times.iter())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), t| (lo.min(*t), hi.max(*t)));
        let frames = if t_max >= t_min {
            ((f64::from(t_max - t_min)) * fps).round() as usize + 1
        } else {
            1
        };
        let n = skeleton.len();
        let mut locals = Vec::with_capacity(frames * n);
        let mut value = [0.0f32; 4];
        for f in 0..frames {
            let t = if t_max >= t_min { t_min + (f as f64 / fps) as f32 } else { 0.0 };
            // In skeleton order (depth-first), which need not be the file's.
            let mut pose: Vec<Transform> = skeleton.rest().to_vec();
            for &i in &kept {
                if let Some(j) = index_of[i] {
                    pose[j] = scene.nodes[i].rest;
                }
            }
            for channel in &clip_data.channels {
                let Some(j) = index_of.get(channel.node).copied().flatten() else { continue };
                if channel.width() > 4 {
                    continue;
                }
                channel.sample_into(t, &mut value);
                let v = value.map(f64::from);
                match channel.path {
                    crate::Path3::Translation => pose[j].translation = DVec3::new(v[0], v[1], v[2]),
                    crate::Path3::Rotation => {
                        pose[j].rotation = DQuat::from_xyzw(v[0], v[1], v[2], v[3]).normalize()
                    }
                    crate::Path3::Scale => pose[j].scale = DVec3::new(v[0], v[1], v[2]),
                    crate::Path3::Weights => {}
                }
            }
            for (j, local) in pose.iter_mut().enumerate() {
                let is_top = skeleton.parent(JointId(j as u32)).is_none();
                *local = bake(*local, is_top, uniform, &baked);
            }
            locals.extend(pose);
        }
        let end_sites = Vec::new();
        Ok((Self { skeleton, end_sites, locals, frame_time_s: 1.0 / fps }, warnings))
    }
}

/// A node's local transform with the ancestors' uniform scale applied to its translation and,
/// for the top node, the ancestors' rigid transform composed in front.
fn bake(local: Transform, top: bool, scale: f64, above: &DAffine3) -> Transform {
    let mut local = Transform { translation: local.translation * scale, ..local };
    if top {
        let (_, rotation, _) = above.to_scale_rotation_translation();
        local.translation = above.transform_point3(local.translation);
        local.rotation = (rotation * local.rotation).normalize();
    }
    local
}

/// A clip's key rate: 1 / the median key spacing, 30 if it has none.
fn key_rate(scene: &GltfScene, clip: usize) -> f64 {
    let mut steps: Vec<f32> = scene
        .clips
        .get(clip)
        .into_iter()
        .flat_map(|c| c.channels.iter())
        .flat_map(|c| c.times.windows(2).map(|w| w[1] - w[0]))
        .filter(|d| *d > 0.0)
        .collect();
    steps.sort_by(f32::total_cmp);
    steps.get(steps.len() / 2).map_or(30.0, |d| (1.0 / f64::from(*d)).round().max(1.0))
}

/// The only `.asf` file in the folder of `amc`.
pub fn sibling_asf(amc: &Path) -> Result<PathBuf, SiblingAsfError> {
    let dir = amc.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|error| SiblingAsfError::List { dir: dir.to_owned(), error })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("asf")))
        .collect();
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err(SiblingAsfError::None),
        n => Err(SiblingAsfError::Several(n)),
    }
}
