//! glTF 2.0 import: `.glb`, `.gltf` with data URIs, `.gltf` + external `.bin`. The whole node
//! tree with rest TRS, every skin, skinned and rigid meshes, and animation clips.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use esk_rig::{Influences, Skeleton, SkeletonBuilder, Transform};
use glam::{DAffine3, DMat4, DQuat, DVec3, Vec3};
use serde::Serialize;

/// A glTF file that could not be read: the file, and the JSON path or byte place.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    /// The gltf crate's parse or validation error names the JSON path (e.g. `accessors[3].count`).
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    /// Data the JSON points at is missing or short.
    #[error("{path}: {place}: {message}")]
    Data { path: PathBuf, place: String, message: String },
}

/// One node of the scene graph.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfNode {
    /// The node's name, or `node<i>` when it has none.
    pub name: String,
    pub parent: Option<usize>,
    /// Rest local transform (a `matrix` is decomposed once).
    pub rest: Transform,
    pub mesh: Option<usize>,
    pub skin: Option<usize>,
}

impl GltfNode {
    /// One node per joint, in skeleton order: names, parents and rest transforms kept.
    pub fn from_skeleton(skeleton: &Skeleton) -> Vec<Self> {
        skeleton
            .joints()
            .map(|j| Self {
                name: skeleton.name(j).to_owned(),
                parent: skeleton.parent(j).map(|p| p.index()),
                rest: skeleton.rest()[j.index()],
                mesh: None,
                skin: None,
            })
            .collect()
    }
}

/// A skin: joints (node indices) and their inverse bind matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfSkin {
    pub name: Option<String>,
    pub joints: Vec<usize>,
    pub inverse_bind: Vec<DAffine3>,
    pub skeleton: Option<usize>,
}

/// One drawable piece of a mesh.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GltfPrimitive {
    /// Bind-pose positions, mesh space.
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// `TANGENT` (xyz, w = handedness), when present.
    pub tangents: Vec<[f32; 4]>,
    /// `TEXCOORD_0`, `TEXCOORD_1`, … as floats.
    pub texcoords: Vec<Vec<[f32; 2]>>,
    /// `COLOR_0` as linear RGBA floats, when present.
    pub colors: Option<Vec<[f32; 4]>>,
    /// Triangle indices; `None` in the file means sequential.
    pub indices: Option<Vec<u32>>,
    /// Skin influences with weights renormalised to sum to 1: every `JOINTS_n`/`WEIGHTS_n`
    /// set merged, the four largest kept per vertex.
    pub influences: Option<Vec<Influences>>,
    /// Smallest and largest weight sum as stored, before renormalising.
    pub raw_weight_sums: Option<(f32, f32)>,
    /// Vertices with more than four influences, and the largest share of a vertex's weight
    /// that keeping four dropped (before renormalising the rest).
    pub influences_dropped: Option<(usize, f32)>,
    /// Index into [`GltfScene::look`]'s materials.
    pub material: Option<usize>,
    /// The topology as a glTF mode when not triangles (0 points, 1 lines, 5 strips, …).
    pub mode: Option<u32>,
    pub attributes: Vec<String>,
    pub morph_targets: Vec<GltfMorphTarget>,
}

/// One morph target of a primitive: per-vertex displacements (empty when not given).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GltfMorphTarget {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub tangents: Vec<Vec3>,
}

/// A mesh: a name and its primitives.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GltfMesh {
    pub name: Option<String>,
    pub primitives: Vec<GltfPrimitive>,
    /// Default morph-target weights.
    pub weights: Option<Vec<f32>>,
    /// The mesh's `extras` as written (exporters keep morph-target names there).
    pub extras: Option<serde_json::Value>,
}

/// How the scene looks, carried through a rewrite unchanged: materials, textures and samplers
/// as the file wrote them (JSON, extensions included), images with their bytes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GltfLook {
    pub materials: Vec<serde_json::Value>,
    pub textures: Vec<serde_json::Value>,
    pub samplers: Vec<serde_json::Value>,
    pub images: Vec<GltfImage>,
    /// Extensions named inside the above (for `extensionsUsed`), and those of them the file
    /// required.
    pub extensions_used: Vec<String>,
    pub extensions_required: Vec<String>,
}

impl GltfLook {
    /// A material's base colour factor (linear RGBA; white when unset) and whether it has a
    /// base colour texture; `None` for a material the file does not have.
    pub fn base_colour(&self, material: usize) -> Option<([f64; 4], bool)> {
        let pbr = &self.materials.get(material)?["pbrMetallicRoughness"];
        let factor = pbr["baseColorFactor"].as_array();
        let channel = |i: usize| {
            factor.and_then(|f| f.get(i)).and_then(serde_json::Value::as_f64).unwrap_or(1.0)
        };
        Some(([channel(0), channel(1), channel(2), channel(3)], !pbr["baseColorTexture"].is_null()))
    }
}

/// An sRGB byte as the linear value glTF colour factors hold.
pub fn srgb_to_linear(c: u8) -> f64 {
    let c = f64::from(c) / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// A linear colour value (clamped to 0–1) as an sRGB byte.
pub fn linear_to_srgb(c: f64) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let srgb = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (srgb * 255.0).round() as u8
}

/// An image's encoded bytes (PNG, JPEG, …), or where it was meant to be when the file
/// referred to an image that was not there.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfImage {
    pub name: Option<String>,
    pub mime_type: Option<String>,
    pub source: ImageSource,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ImageSource {
    Bytes(Vec<u8>),
    /// An external file that could not be read at import: kept as a reference.
    Missing {
        uri: String,
        reason: String,
    },
}

/// What a channel animates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Path3 {
    Translation,
    Rotation,
    Scale,
    Weights,
}

/// How a sampler interpolates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Interpolation {
    #[serde(rename = "LINEAR")]
    Linear,
    #[serde(rename = "STEP")]
    Step,
    #[serde(rename = "CUBICSPLINE")]
    CubicSpline,
}

/// One animated property of one node.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfChannel {
    pub node: usize,
    pub path: Path3,
    pub interpolation: Interpolation,
    /// Key times, seconds.
    pub times: Vec<f32>,
    /// Flat output values: per key 3 (T, S), 4 (R, xyzw) or the morph-target count; cubic
    /// splines store in-tangent, value, out-tangent per key.
    pub values: Vec<f32>,
}

/// An animation clip.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfClip {
    pub name: Option<String>,
    pub channels: Vec<GltfChannel>,
}

/// A loaded glTF asset.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfScene {
    pub file: String,
    pub generator: Option<String>,
    pub version: String,
    pub extensions_used: Vec<String>,
    /// Root-level extension objects a writer adds (`ESK_spatial_keyframes`), each also named
    /// in `extensionsUsed`; a read leaves it empty (the writer's own are written fresh).
    pub root_extensions: serde_json::Map<String, serde_json::Value>,
    pub nodes: Vec<GltfNode>,
    pub skins: Vec<GltfSkin>,
    pub meshes: Vec<GltfMesh>,
    pub clips: Vec<GltfClip>,
    pub look: GltfLook,
}

impl GltfScene {
    /// Reads a `.glb` or `.gltf` (external buffers resolved beside it).
    pub fn read(path: &Path) -> Result<Self, GltfError> {
        let bytes =
            std::fs::read(path).map_err(|error| GltfError::Io { path: path.to_owned(), error })?;
        Self::parse(&bytes, path)
    }

    /// Parses glTF bytes; `path` names the file in errors and locates external buffers.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Self, GltfError> {
        guarded(path, || Self::parse_unguarded(bytes, path))
    }

    fn parse_unguarded(bytes: &[u8], path: &Path) -> Result<Self, GltfError> {
        let invalid = |error: gltf::Error| {
            let message = match error {
                // GLB errors name the container part, not an offset: say where that is.
                gltf::Error::Binary(b) => {
                    format!("GLB container (12-byte header at byte 0, then chunks): {b:?}")
                }
                // Each problem at its JSON path, in our words' case ("index out of bounds").
                gltf::Error::Validation(problems) => problems
                    .iter()
                    .map(|(place, problem)| {
                        format!("{place}: {}", lower_first(&problem.to_string()))
                    })
                    .collect::<Vec<_>>()
                    .join("; "),
                gltf::Error::Deserialize(e) => format!(
                    "not glTF JSON at line {} column {}: {}",
                    e.line(),
                    e.column(),
                    crate::project::json_message(&e)
                ),
                other => other.to_string(),
            };
            GltfError::Invalid { path: path.to_owned(), message }
        };
        // The gltf crate subtracts the header from the GLB's declared length unchecked.
        if let Some(length) = bytes.strip_prefix(b"glTF").and_then(|rest| rest.get(4..8)) {
            let length = u32::from_le_bytes([length[0], length[1], length[2], length[3]]);
            if length < 12 {
                let message = format!(
                    "GLB container (12-byte header at byte 0, then chunks): the header gives a \
                     total length of {length} bytes, less than the header itself"
                );
                return Err(GltfError::Invalid { path: path.to_owned(), message });
            }
        }
        let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(invalid)?;
        check_before_validation(raw.document.as_json(), path)?;
        let gltf::Gltf { document, blob } = raw;
        let document = gltf::Document::from_json(document.into_json()).map_err(invalid)?;
        let gltf = gltf::Gltf { document, blob };
        let buffers = load_buffers(&gltf, path)?;
        check_accessors(&gltf, &buffers, path)?;
        check_animations(&gltf, path)?;
        check_semantics(&gltf.document, path)?;
        let document = &gltf.document;
        let file = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let asset = &document.as_json().asset;
        let mut scene = Self {
            file,
            generator: asset.generator.clone(),
            version: asset.version.clone(),
            extensions_used: document.extensions_used().map(str::to_owned).collect(),
            root_extensions: serde_json::Map::new(),
            nodes: nodes(document, path)?,
            skins: Vec::new(),
            meshes: Vec::new(),
            clips: Vec::new(),
            look: GltfLook::default(),
        };
        let data = |buffer: gltf::Buffer| buffers.get(buffer.index()).map(Vec::as_slice);
        for skin in document.skins() {
            let reader = skin.reader(data);
            let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
            let inverse_bind = match reader.read_inverse_bind_matrices() {
                Some(m) => m
                    .map(|m| {
                        DAffine3::from_mat4(DMat4::from_cols_array_2d(&m.map(|c| c.map(f64::from))))
                    })
                    .collect(),
                None => vec![DAffine3::IDENTITY; joints.len()],
            };
            scene.skins.push(GltfSkin {
                name: skin.name().map(str::to_owned),
                joints,
                inverse_bind,
                skeleton: skin.skeleton().map(|n| n.index()),
            });
        }
        let raw = raw_json(bytes);
        for mesh in document.meshes() {
            let primitives = mesh.primitives().map(|p| primitive(&p, data)).collect();
            scene.meshes.push(GltfMesh {
                name: mesh.name().map(str::to_owned),
                primitives,
                weights: mesh.weights().map(<[f32]>::to_vec),
                extras: raw.as_ref().and_then(|r| r["meshes"][mesh.index()].get("extras")).cloned(),
            });
        }
        scene.look = look(&gltf, raw.as_ref(), &buffers, path);
        for animation in document.animations() {
            let mut channels = Vec::new();
            for c in animation.channels() {
                let Some(read) = channel(&c, data) else { continue };
                // Output counts are not checked against input counts by the gltf crate.
                let per_key = if read.interpolation == Interpolation::CubicSpline { 3 } else { 1 };
                let width = match read.path {
                    Path3::Translation | Path3::Scale => 3,
                    Path3::Rotation => 4,
                    Path3::Weights => read.values.len() / (read.times.len() * per_key).max(1),
                };
                if width == 0 || read.values.len() != read.times.len() * per_key * width {
                    let place =
                        format!("animations[{}].channels[{}]", animation.index(), c.index());
                    let message =
                        format!("{} outputs for {} key times", read.values.len(), read.times.len());
                    return Err(GltfError::Data { path: path.to_owned(), place, message });
                }
                channels.push(read);
            }
            scene.clips.push(GltfClip { name: animation.name().map(str::to_owned), channels });
        }
        Ok(scene)
    }

    /// The whole node tree as a skeleton (unique names: a repeated name gets `#<i>`).
    pub fn skeleton(&self) -> Skeleton {
        let mut builder = SkeletonBuilder::new();
        let names = self.unique_names();
        for (i, node) in self.nodes.iter().enumerate() {
            builder.joint(&names[i], node.parent.map(|p| names[p].as_str()), node.rest);
        }
        builder
            .build()
            .expect("the reader checked the node tree: a non-empty forest of finite transforms")
    }

    /// The skins' bind pose over [`Self::skeleton`]'s joints (which it orders depth-first, not
    /// by file index), for measuring the rig (a rest pose can be posed asymmetrically): a skin
    /// joint's `model_from_joint` is its skinned mesh node's rest transform times its inverse
    /// bind matrix's inverse (the first skin holding it wins); every other node keeps
    /// `rest_model`. With it, which joints are skin joints. `None` for a file without skins.
    pub fn bind_pose(
        &self,
        skeleton: &Skeleton,
        rest_model: &[DAffine3],
    ) -> Option<(Vec<DAffine3>, Vec<bool>)> {
        if self.skins.is_empty() || rest_model.len() != skeleton.len() {
            return None;
        }
        let names = self.unique_names();
        let joint_of =
            |node: usize| names.get(node).and_then(|n| skeleton.find(n)).map(|j| j.index());
        let mut pose = rest_model.to_vec();
        let mut joints = vec![false; skeleton.len()];
        for (s, skin) in self.skins.iter().enumerate() {
            // The mesh node this skin deforms (bind poses are in its space).
            let mesh = self.nodes.iter().position(|n| n.skin == Some(s)).and_then(joint_of);
            let mesh_world = mesh.map_or(DAffine3::IDENTITY, |m| rest_model[m]);
            for (node, inverse_bind) in skin.joints.iter().zip(&skin.inverse_bind) {
                let Some(joint) = joint_of(*node) else { continue };
                let bind = mesh_world * inverse_bind.inverse();
                if !joints[joint] && bind.is_finite() {
                    pose[joint] = bind;
                    joints[joint] = true;
                }
            }
        }
        Some((pose, joints))
    }

    /// Node names made unique (a repeated name gets `#<file index>`), by file index: the
    /// names [`Self::skeleton`] uses.
    pub fn unique_names(&self) -> Vec<String> {
        let mut seen = std::collections::HashSet::new();
        self.nodes
            .iter()
            .enumerate()
            .map(|(i, n)| {
                if seen.insert(n.name.clone()) { n.name.clone() } else { format!("{}#{i}", n.name) }
            })
            .collect()
    }
}

/// The node tree, checked to be what a skeleton needs: a non-empty forest (no node a child of
/// two parents or of itself, no loop) of finite rest transforms.
fn nodes(document: &gltf::Document, path: &Path) -> Result<Vec<GltfNode>, GltfError> {
    let bad = |node: usize, message: String| GltfError::Data {
        path: path.to_owned(),
        place: format!("nodes[{node}]"),
        message,
    };
    let mut nodes: Vec<GltfNode> = document
        .nodes()
        .map(|n| {
            let rest = match n.transform() {
                gltf::scene::Transform::Matrix { matrix } => {
                    let m = DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)));
                    Transform::from_affine(&DAffine3::from_mat4(m))
                }
                gltf::scene::Transform::Decomposed { translation, rotation, scale } => Transform {
                    translation: DVec3::from(translation.map(f64::from)),
                    rotation: DQuat::from_array(rotation.map(f64::from)).normalize(),
                    scale: DVec3::from(scale.map(f64::from)),
                },
            };
            GltfNode {
                name: n.name().map_or_else(|| format!("node{}", n.index()), str::to_owned),
                parent: None,
                rest,
                mesh: n.mesh().map(|m| m.index()),
                skin: n.skin().map(|s| s.index()),
            }
        })
        .collect();
    for n in document.nodes() {
        for child in n.children() {
            match nodes[child.index()].parent.replace(n.index()) {
                _ if child.index() == n.index() => {
                    return Err(bad(n.index(), "lists itself as a child".into()));
                }
                Some(other) => {
                    let message =
                        format!("is a child of both nodes[{other}] and nodes[{}]", n.index());
                    return Err(bad(child.index(), message));
                }
                None => {}
            }
        }
    }
    if nodes.is_empty() {
        let message = "there are none, and a character needs a node tree".to_owned();
        return Err(GltfError::Data { path: path.to_owned(), place: "nodes".into(), message });
    }
    for (i, node) in nodes.iter().enumerate() {
        if !node.rest.is_finite() {
            let message = "the rest transform is not finite (a zero rotation quaternion, a singular \
                           matrix or a value beyond f32)";
            return Err(bad(i, message.into()));
        }
    }
    // One parent each, so walking up reaches a root, a node already known to, or a loop.
    // `walk[i]`: 0 unseen, `start + 1` on the walk from `start`, `usize::MAX` reaches a root.
    let mut walk = vec![0; nodes.len()];
    for start in 0..nodes.len() {
        let mut at = Some(start);
        while let Some(i) = at.filter(|i| walk[*i] != usize::MAX) {
            if walk[i] == start + 1 {
                return Err(bad(i, "is its own ancestor (the children lists make a loop)".into()));
            }
            walk[i] = start + 1;
            at = nodes[i].parent;
        }
        let mut at = Some(start);
        while let Some(i) = at.filter(|i| walk[*i] == start + 1) {
            walk[i] = usize::MAX;
            at = nodes[i].parent;
        }
    }
    Ok(nodes)
}

fn primitive<'a, 's, F>(p: &'a gltf::Primitive<'a>, data: F) -> GltfPrimitive
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let reader = p.reader(data);
    let positions: Vec<Vec3> =
        reader.read_positions().map(|r| r.map(Vec3::from).collect()).unwrap_or_default();
    let normals = reader.read_normals().map(|r| r.map(Vec3::from).collect()).unwrap_or_default();
    let tangents = reader.read_tangents().map(Iterator::collect).unwrap_or_default();
    let texcoords = (0..)
        .map_while(|set| reader.read_tex_coords(set).map(|t| t.into_f32().collect()))
        .collect();
    let colors = reader.read_colors(0).map(|c| c.into_rgba_f32().collect());
    let indices = reader.read_indices().map(|r| r.into_u32().collect());
    let sets: Vec<InfluenceSet> = (0..)
        .map_while(|set| {
            let joints = reader.read_joints(set)?.into_u16().collect();
            let weights = reader.read_weights(set)?.into_f32().collect();
            Some((joints, weights))
        })
        .collect();
    let merged = merge_influences(&sets);
    let morph_targets = reader
        .read_morph_targets()
        .map(|(positions, normals, tangents)| GltfMorphTarget {
            positions: positions.map(|r| r.map(Vec3::from).collect()).unwrap_or_default(),
            normals: normals.map(|r| r.map(Vec3::from).collect()).unwrap_or_default(),
            tangents: tangents.map(|r| r.map(Vec3::from).collect()).unwrap_or_default(),
        })
        .collect();
    let mut attributes: Vec<String> =
        p.attributes().map(|(semantic, _)| semantic.to_string()).collect();
    attributes.sort();
    GltfPrimitive {
        positions,
        normals,
        tangents,
        texcoords,
        colors,
        indices,
        influences: merged.as_ref().map(|m| m.influences.clone()),
        raw_weight_sums: merged.as_ref().map(|m| m.raw_sums),
        influences_dropped: merged.and_then(|m| m.dropped),
        material: p.material().index(),
        mode: Some(p.mode().as_gl_enum())
            .filter(|m| *m != gltf::mesh::Mode::Triangles.as_gl_enum()),
        attributes,
        morph_targets,
    }
}

/// One `JOINTS_n`/`WEIGHTS_n` pair, per vertex.
type InfluenceSet = (Vec<[u16; 4]>, Vec<[f32; 4]>);

struct MergedInfluences {
    influences: Vec<Influences>,
    raw_sums: (f32, f32),
    dropped: Option<(usize, f32)>,
}

/// Every `JOINTS_n`/`WEIGHTS_n` set merged per vertex (a joint named twice counts once, with
/// the summed weight), the four largest kept and renormalised to sum to 1.
fn merge_influences(sets: &[InfluenceSet]) -> Option<MergedInfluences> {
    let vertices = sets.iter().map(|(j, w)| j.len().min(w.len())).min()?;
    let mut raw_sums = (f32::INFINITY, f32::NEG_INFINITY);
    let (mut dropped_vertices, mut dropped_share) = (0, 0.0f32);
    let mut pairs: Vec<(u16, f32)> = Vec::with_capacity(4 * sets.len());
    let influences = (0..vertices)
        .map(|v| {
            pairs.clear();
            for (joints, weights) in sets {
                for (joint, weight) in joints[v].iter().zip(weights[v]) {
                    match pairs.iter_mut().find(|(j, _)| j == joint) {
                        Some((_, w)) => *w += weight,
                        None => pairs.push((*joint, weight)),
                    }
                }
            }
            let sum: f32 = pairs.iter().map(|(_, w)| w).sum();
            raw_sums = (raw_sums.0.min(sum), raw_sums.1.max(sum));
            // Largest first; equal weights keep their file order.
            pairs.sort_by(|a, b| b.1.total_cmp(&a.1));
            let dropped: f32 = pairs.iter().skip(4).map(|(_, w)| w.max(0.0)).sum();
            if dropped > 0.0 {
                dropped_vertices += 1;
                dropped_share = dropped_share.max(dropped / sum);
            }
            let mut out = Influences { joints: [0; 4], weights: [0.0; 4] };
            for (slot, (joint, weight)) in pairs.iter().take(4).enumerate() {
                out.joints[slot] = *joint;
                out.weights[slot] = *weight;
            }
            // Most real files do not sum to 1: renormalise, or bind fully to the first joint.
            let kept: f32 = out.weights.iter().sum();
            out.weights =
                if kept > 0.0 { out.weights.map(|w| w / kept) } else { [1.0, 0.0, 0.0, 0.0] };
            out
        })
        .collect();
    let dropped = (dropped_vertices > 0).then_some((dropped_vertices, dropped_share));
    Some(MergedInfluences { influences, raw_sums, dropped })
}

/// The JSON text of a `.glb` (its JSON chunk) or `.gltf`, parsed as plain JSON: what the
/// look is copied from, extensions and extras included.
fn raw_json(bytes: &[u8]) -> Option<serde_json::Value> {
    let json = if bytes.starts_with(b"glTF") {
        let length = u32::from_le_bytes(bytes.get(12..16)?.try_into().ok()?) as usize;
        bytes.get(20..20usize.checked_add(length)?)?
    } else {
        bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
    };
    serde_json::from_slice(json).ok()
}

/// Materials, textures, samplers and images, as the file has them.
fn look(
    gltf: &gltf::Gltf,
    raw: Option<&serde_json::Value>,
    buffers: &[Vec<u8>],
    path: &Path,
) -> GltfLook {
    let Some(raw) = raw else { return GltfLook::default() };
    let array = |key: &str| raw.get(key).and_then(|v| v.as_array()).cloned().unwrap_or_default();
    // From the raw JSON, not gltf's `Image::source`, which unwraps a missing `mimeType`.
    let raw_images = array("images");
    let images = raw_images
        .iter()
        .enumerate()
        .map(|(i, image)| {
            let name = image.get("name").and_then(|n| n.as_str()).map(str::to_owned);
            let declared = image.get("mimeType").and_then(|m| m.as_str()).map(str::to_owned);
            let source = match (
                image.get("bufferView").and_then(serde_json::Value::as_u64),
                image.get("uri").and_then(|u| u.as_str()),
            ) {
                (Some(v), _) => gltf
                    .document
                    .views()
                    .nth(v as usize)
                    .and_then(|view| {
                        buffers
                            .get(view.buffer().index())?
                            .get(view.offset()..view.offset() + view.length())
                    })
                    .map_or_else(
                        || ImageSource::Missing {
                            uri: String::new(),
                            reason: format!("images[{i}].bufferView {v} is not in the file"),
                        },
                        |bytes| ImageSource::Bytes(bytes.to_vec()),
                    ),
                (None, Some(uri)) => image_from_uri(uri, path),
                (None, None) => ImageSource::Missing {
                    uri: String::new(),
                    reason: format!("images[{i}] has no data"),
                },
            };
            let mime_type = declared
                .or_else(|| image.get("uri").and_then(|u| u.as_str()).and_then(mime_of))
                .or_else(|| match &source {
                    ImageSource::Bytes(bytes) => sniff_mime(bytes),
                    ImageSource::Missing { .. } => None,
                });
            GltfImage { name, mime_type, source }
        })
        .collect();
    let mut look = GltfLook {
        materials: array("materials"),
        textures: array("textures"),
        samplers: array("samplers"),
        images,
        ..GltfLook::default()
    };
    let mut named = std::collections::BTreeSet::new();
    for value in
        look.materials.iter().chain(&look.textures).chain(&look.samplers).chain(&raw_images)
    {
        extension_names(value, &mut named);
    }
    look.extensions_used = named.into_iter().collect();
    look.extensions_required = gltf
        .document
        .extensions_required()
        .filter(|e| look.extensions_used.iter().any(|u| u == e))
        .map(str::to_owned)
        .collect();
    look
}

fn image_from_uri(uri: &str, path: &Path) -> ImageSource {
    if let Some(rest) = uri.strip_prefix("data:") {
        return match rest.split_once(";base64,") {
            Some((_, encoded)) => match base64::engine::general_purpose::STANDARD.decode(encoded) {
                Ok(bytes) => ImageSource::Bytes(bytes),
                Err(e) => ImageSource::Missing {
                    uri: "data:…".into(),
                    reason: format!("bad base64: {e}"),
                },
            },
            None => ImageSource::Missing {
                uri: "data:…".into(),
                reason: "not a base64 data URI".into(),
            },
        };
    }
    let file = path.parent().unwrap_or(Path::new(".")).join(uri);
    match std::fs::read(&file) {
        Ok(bytes) => ImageSource::Bytes(bytes),
        Err(e) => {
            ImageSource::Missing { uri: uri.to_owned(), reason: format!("{}: {e}", file.display()) }
        }
    }
}

fn mime_of(uri: &str) -> Option<String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        return rest.split_once(';').map(|(mime, _)| mime.to_owned());
    }
    let extension = Path::new(uri).extension()?.to_str()?.to_ascii_lowercase();
    Some(
        match extension.as_str() {
            "png" => "image/png",
            "jpg" | "jpeg" => "image/jpeg",
            "webp" => "image/webp",
            "ktx2" => "image/ktx2",
            _ => return None,
        }
        .to_owned(),
    )
}

/// The image type from its first bytes (a `bufferView` image must say it).
fn sniff_mime(bytes: &[u8]) -> Option<String> {
    let mime = if bytes.starts_with(b"\x89PNG") {
        "image/png"
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        "image/jpeg"
    } else if bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WEBP" {
        "image/webp"
    } else {
        return None;
    };
    Some(mime.to_owned())
}

/// Every key of every `extensions` object inside `value`.
fn extension_names(value: &serde_json::Value, names: &mut std::collections::BTreeSet<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (key, child) in map {
                if let Some(extensions) = child.as_object().filter(|_| key == "extensions") {
                    names.extend(extensions.keys().cloned());
                }
                extension_names(child, names);
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| extension_names(v, names)),
        _ => {}
    }
}

fn channel<'a, 's, F>(c: &'a gltf::animation::Channel<'a>, data: F) -> Option<GltfChannel>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    use gltf::animation::util::ReadOutputs;
    let reader = c.reader(data);
    let times: Vec<f32> = reader.read_inputs()?.collect();
    let (path, values): (Path3, Vec<f32>) = match reader.read_outputs()? {
        ReadOutputs::Translations(t) => (Path3::Translation, t.flatten().collect()),
        ReadOutputs::Rotations(r) => (Path3::Rotation, r.into_f32().flatten().collect()),
        ReadOutputs::Scales(s) => (Path3::Scale, s.flatten().collect()),
        ReadOutputs::MorphTargetWeights(w) => (Path3::Weights, w.into_f32().collect()),
    };
    let interpolation = match c.sampler().interpolation() {
        gltf::animation::Interpolation::Linear => Interpolation::Linear,
        gltf::animation::Interpolation::Step => Interpolation::Step,
        gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
    };
    Some(GltfChannel { node: c.target().node().index(), path, interpolation, times, values })
}

/// Runs `f`, turning a panic inside the gltf crate into an error: the last guard behind the
/// checks that run before gltf 1.4.1 validates (its validator and readers index some arrays
/// unchecked). A caught panic is a bug to pre-validate: its message still prints (library code
/// leaves the process's panic hook alone) and the fuzz harness counts it as a failure.
fn guarded<T>(path: &Path, f: impl FnOnce() -> Result<T, GltfError>) -> Result<T, GltfError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|panic| {
        let why = panic
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let message =
            format!("malformed glTF the reader could not validate, place unknown ({why})");
        Err(GltfError::Invalid { path: path.to_owned(), message })
    })
}

fn lower_first(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| c.to_lowercase().chain(chars).collect())
}

/// The BIN chunk, data URIs and external files, each checked against its declared length.
fn load_buffers(gltf: &gltf::Gltf, path: &Path) -> Result<Vec<Vec<u8>>, GltfError> {
    let error =
        |place: String, message: String| GltfError::Data { path: path.to_owned(), place, message };
    gltf.document
        .buffers()
        .map(|buffer| {
            let place = format!("buffers[{}]", buffer.index());
            let bytes = match buffer.source() {
                gltf::buffer::Source::Bin => gltf
                    .blob
                    .clone()
                    .ok_or_else(|| error(place.clone(), "the BIN chunk is missing".into()))?,
                gltf::buffer::Source::Uri(uri) => {
                    if let Some(rest) = uri.strip_prefix("data:") {
                        let encoded =
                            rest.split_once(";base64,").map(|(_, d)| d).ok_or_else(|| {
                                error(place.clone(), "only base64 data URIs are supported".into())
                            })?;
                        base64::engine::general_purpose::STANDARD.decode(encoded).map_err(|e| {
                            error(format!("{place}.uri"), format!("bad base64: {e}"))
                        })?
                    } else {
                        let file = path.parent().unwrap_or(Path::new(".")).join(uri);
                        std::fs::read(&file).map_err(|e| {
                            error(format!("{place}.uri"), format!("{}: {e}", file.display()))
                        })?
                    }
                }
            };
            if bytes.len() < buffer.length() {
                return Err(error(
                    place,
                    format!("holds {} bytes, byteLength says {}", bytes.len(), buffer.length()),
                ));
            }
            Ok(bytes)
        })
        .collect()
}

/// Every accessor must lie inside its view and every view inside its buffer, so the readers
/// never index past the data (a truncated file is an error, not a panic).
fn check_accessors(gltf: &gltf::Gltf, buffers: &[Vec<u8>], path: &Path) -> Result<(), GltfError> {
    let error =
        |place: String, message: String| GltfError::Data { path: path.to_owned(), place, message };
    for view in gltf.document.views() {
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|end| end > buffers.get(view.buffer().index()).map_or(0, Vec::len)) {
            return Err(error(
                format!("bufferViews[{}]", view.index()),
                "runs past the end of its buffer".into(),
            ));
        }
    }
    for accessor in gltf.document.accessors() {
        let place = format!("accessors[{}]", accessor.index());
        if accessor.sparse().is_some() {
            return Err(error(place, "sparse accessors are not supported".into()));
        }
        // glTF requires count ≥ 1, and the gltf crate's readers subtract one from it.
        if accessor.count() == 0 {
            return Err(error(place, "count is 0; an accessor holds at least one element".into()));
        }
        let Some(view) = accessor.view() else { continue };
        let element = accessor.size();
        let stride = view.stride().unwrap_or(element);
        if stride < element {
            return Err(error(
                place,
                format!(
                    "its {element}-byte elements do not fit the {stride}-byte stride of \
                     bufferViews[{}]",
                    view.index()
                ),
            ));
        }
        let needed = (accessor.count() - 1)
            .checked_mul(stride)
            .and_then(|b| b.checked_add(element))
            .and_then(|b| b.checked_add(accessor.offset()));
        if needed.is_none_or(|needed| needed > view.length()) {
            return Err(error(
                place,
                format!("needs more bytes than bufferViews[{}] holds", view.index()),
            ));
        }
    }
    Ok(())
}

/// Accessors must have the type their use needs, or the gltf crate's readers assert.
fn check_semantics(document: &gltf::Document, path: &Path) -> Result<(), GltfError> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    let check = |accessor: gltf::Accessor, dimensions: &[D], types: &[T], place: String| {
        if dimensions.contains(&accessor.dimensions()) && types.contains(&accessor.data_type()) {
            Ok(())
        } else {
            let message = format!(
                "accessors[{}] is {:?} {:?}, which this use cannot read",
                accessor.index(),
                accessor.dimensions(),
                accessor.data_type()
            );
            Err(GltfError::Data { path: path.to_owned(), place, message })
        }
    };
    for mesh in document.meshes() {
        for primitive in mesh.primitives() {
            let at = format!("meshes[{}].primitives[{}]", mesh.index(), primitive.index());
            for (semantic, accessor) in primitive.attributes() {
                let (dimensions, types): (&[D], &[T]) = match semantic {
                    gltf::Semantic::Positions | gltf::Semantic::Normals => (&[D::Vec3], &[T::F32]),
                    gltf::Semantic::Joints(_) => (&[D::Vec4], &[T::U8, T::U16]),
                    gltf::Semantic::Weights(_) => (&[D::Vec4], &[T::F32, T::U8, T::U16]),
                    gltf::Semantic::Tangents => (&[D::Vec4], &[T::F32]),
                    gltf::Semantic::TexCoords(_) => (&[D::Vec2], &[T::F32, T::U8, T::U16]),
                    gltf::Semantic::Colors(_) => (&[D::Vec3, D::Vec4], &[T::F32, T::U8, T::U16]),
                    _ => continue,
                };
                check(accessor, dimensions, types, format!("{at}.attributes.{semantic:?}"))?;
            }
            for (t, target) in primitive.morph_targets().enumerate() {
                let attributes = [
                    ("POSITION", target.positions()),
                    ("NORMAL", target.normals()),
                    ("TANGENT", target.tangents()),
                ];
                for (name, accessor) in attributes {
                    if let Some(accessor) = accessor {
                        check(
                            accessor,
                            &[D::Vec3],
                            &[T::F32],
                            format!("{at}.targets[{t}].{name}"),
                        )?;
                    }
                }
            }
            if let Some(indices) = primitive.indices() {
                check(indices, &[D::Scalar], &[T::U8, T::U16, T::U32], format!("{at}.indices"))?;
            }
        }
    }
    for skin in document.skins() {
        if let Some(matrices) = skin.inverse_bind_matrices() {
            check(
                matrices,
                &[D::Mat4],
                &[T::F32],
                format!("skins[{}].inverseBindMatrices", skin.index()),
            )?;
        }
    }
    for animation in document.animations() {
        for sampler in animation.samplers() {
            let at = format!("animations[{}].samplers[{}]", animation.index(), sampler.index());
            check(sampler.input(), &[D::Scalar], &[T::F32], format!("{at}.input"))?;
        }
        for channel in animation.channels() {
            let (dimensions, types): (&[D], &[T]) = match channel.target().property() {
                gltf::animation::Property::Translation | gltf::animation::Property::Scale => {
                    (&[D::Vec3], &[T::F32])
                }
                gltf::animation::Property::Rotation => {
                    (&[D::Vec4], &[T::F32, T::I8, T::U8, T::I16, T::U16])
                }
                gltf::animation::Property::MorphTargetWeights => {
                    (&[D::Scalar], &[T::F32, T::I8, T::U8, T::I16, T::U16])
                }
            };
            let at = format!(
                "animations[{}].samplers[{}].output",
                animation.index(),
                channel.sampler().index()
            );
            check(channel.sampler().output(), dimensions, types, at)?;
        }
    }
    Ok(())
}

/// gltf 1.4.1's own validation indexes primitive attributes' accessors before checking them.
fn check_before_validation(json: &gltf::json::Root, path: &Path) -> Result<(), GltfError> {
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            for (semantic, accessor) in &primitive.attributes {
                if accessor.value() >= json.accessors.len() {
                    let place = format!("meshes[{m}].primitives[{p}].attributes.{semantic:?}");
                    return Err(GltfError::Data {
                        path: path.to_owned(),
                        place,
                        message: "no such accessor".into(),
                    });
                }
            }
        }
    }
    Ok(())
}

/// gltf 1.4.1 does not validate animation channel targets and would panic on a bad one.
fn check_animations(gltf: &gltf::Gltf, path: &Path) -> Result<(), GltfError> {
    use gltf::json::validation::Checked;
    let json = gltf.document.as_json();
    for (a, animation) in json.animations.iter().enumerate() {
        for (c, channel) in animation.channels.iter().enumerate() {
            let place = format!("animations[{a}].channels[{c}].target");
            if !matches!(channel.target.path, Checked::Valid(_)) {
                return Err(GltfError::Data {
                    path: path.to_owned(),
                    place: format!("{place}.path"),
                    message: "unknown target path".into(),
                });
            }
            if channel.target.node.value() >= json.nodes.len() {
                return Err(GltfError::Data {
                    path: path.to_owned(),
                    place: format!("{place}.node"),
                    message: "no such node".into(),
                });
            }
        }
    }
    Ok(())
}

/// What `esk inspect --json` reports for a glTF file (field names match `manifest.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GltfSummary {
    pub file: String,
    pub generator: Option<String>,
    pub version: String,
    #[serde(rename = "extensionsUsed")]
    pub extensions_used: Vec<String>,
    pub nodes: usize,
    pub mesh_nodes: usize,
    pub skins: Vec<serde_json::Value>,
    pub meshes: Vec<serde_json::Value>,
    pub animations: Vec<serde_json::Value>,
    /// Name, base colour factor and whether it is textured, per material.
    pub materials: Vec<serde_json::Value>,
    pub images: usize,
}

fn round(value: f64, places: i32) -> f64 {
    let f = 10f64.powi(places);
    (value * f).round() / f
}

impl GltfScene {
    /// The inspection summary.
    pub fn summary(&self) -> GltfSummary {
        use serde_json::json;
        let name = |i: usize| self.nodes[i].name.clone();
        let skins = self
            .skins
            .iter()
            .map(|s| {
                let parents: Vec<Option<String>> =
                    s.joints.iter().map(|j| self.nodes[*j].parent.map(name)).collect();
                let roots: Vec<String> = s
                    .joints
                    .iter()
                    .filter(|j| self.nodes[**j].parent.is_none_or(|p| !s.joints.contains(&p)))
                    .map(|j| name(*j))
                    .collect();
                json!({
                    "name": s.name, "joint_count": s.joints.len(), "skeleton": s.skeleton,
                    "joint_names": s.joints.iter().map(|j| name(*j)).collect::<Vec<_>>(),
                    "joint_parent": parents, "roots": roots, "ibm_count": s.inverse_bind.len(),
                })
            })
            .collect();
        let meshes = self
            .meshes
            .iter()
            .map(|m| {
                let primitives: Vec<serde_json::Value> = m
                    .primitives
                    .iter()
                    .map(|p| {
                        let mut v = json!({
                            "vertices": p.positions.len(), "indices": p.indices.as_ref().map(Vec::len),
                            "attributes": p.attributes, "morph_targets": p.morph_targets.len(),
                            "material": p.material,
                        });
                        if let (Some((lo, hi)), Some(influences)) = (p.raw_weight_sums, &p.influences) {
                            v["weight_sum_min_max"] = json!([round(f64::from(lo), 4), round(f64::from(hi), 4)]);
                            v["max_joint_index"] = json!(influences.iter().flat_map(|i| i.joints).max());
                        }
                        v
                    })
                    .collect();
                json!({ "name": m.name, "primitives": primitives })
            })
            .collect();
        let animations = self.clips.iter().map(clip_summary).collect();
        GltfSummary {
            file: self.file.clone(),
            generator: self.generator.clone(),
            version: self.version.clone(),
            extensions_used: self.extensions_used.clone(),
            nodes: self.nodes.len(),
            mesh_nodes: self.nodes.iter().filter(|n| n.mesh.is_some()).count(),
            skins,
            meshes,
            animations,
            materials: (0..self.look.materials.len())
                .map(|m| {
                    let (colour, textured) = self.look.base_colour(m).unwrap_or(([1.0; 4], false));
                    json!({
                        "name": self.look.materials[m].get("name"),
                        "base_colour": colour.map(|c| round(c, 4)),
                        "textured": textured,
                    })
                })
                .collect(),
            images: self.look.images.len(),
        }
    }
}

fn clip_summary(clip: &GltfClip) -> serde_json::Value {
    let mut paths: BTreeMap<&str, usize> = BTreeMap::new();
    let mut interpolations: Vec<Interpolation> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    let mut targets: Vec<usize> = Vec::new();
    let (mut t_min, mut t_max) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut steps: Vec<f64> = Vec::new();
    for c in &clip.channels {
        let key = match c.path {
            Path3::Translation => "translation",
            Path3::Rotation => "rotation",
            Path3::Scale => "scale",
            Path3::Weights => "weights",
        };
        *paths.entry(key).or_default() += 1;
        if !interpolations.contains(&c.interpolation) {
            interpolations.push(c.interpolation);
        }
        if !counts.contains(&c.times.len()) {
            counts.push(c.times.len());
        }
        if !targets.contains(&c.node) {
            targets.push(c.node);
        }
        for t in &c.times {
            t_min = t_min.min(f64::from(*t));
            t_max = t_max.max(f64::from(*t));
        }
        steps.extend(c.times.windows(2).map(|w| f64::from(w[1] - w[0])));
    }
    steps.sort_by(f64::total_cmp);
    let median = match steps.len() {
        0 => 0.0,
        n if n % 2 == 1 => steps[n / 2],
        n => 0.5 * (steps[n / 2 - 1] + steps[n / 2]),
    };
    serde_json::json!({
        "name": clip.name, "channels": clip.channels.len(), "target_nodes": targets.len(),
        "paths": paths, "interpolation": interpolations,
        "t_min": round(t_min, 6), "t_max": round(t_max, 6), "duration_s": round(t_max - t_min, 6),
        "keyframe_counts": counts, "median_dt_s": round(median, 6),
        "approx_fps": if median > 0.0 { round(1.0 / median, 2) } else { 0.0 },
    })
}

impl GltfChannel {
    /// Components per key value (3 for T/S, 4 for R, the morph count for weights).
    pub fn width(&self) -> usize {
        let keys = self.times.len().max(1);
        let per_key = self.values.len() / keys;
        if self.interpolation == Interpolation::CubicSpline { per_key / 3 } else { per_key }
    }

    /// The key value `k` (for cubic splines, the value between its tangents).
    pub fn key(&self, k: usize) -> &[f32] {
        let w = self.width();
        let start =
            if self.interpolation == Interpolation::CubicSpline { (3 * k + 1) * w } else { k * w };
        &self.values[start..start + w]
    }

    /// The value at `t_s` seconds, clamped to the first and last keys, into `out` (width
    /// values). LINEAR slerps rotations; CUBICSPLINE is Hermite with tangents × Δt (glTF).
    pub fn sample_into(&self, t_s: f32, out: &mut [f32]) {
        let w = self.width();
        let n = self.times.len();
        if n == 0 {
            return;
        }
        let upper = self.times.partition_point(|t| *t <= t_s);
        if upper == 0 || n == 1 {
            out[..w].copy_from_slice(self.key(0));
            return;
        }
        if upper >= n {
            out[..w].copy_from_slice(self.key(n - 1));
            return;
        }
        let (k0, k1) = (upper - 1, upper);
        let dt = self.times[k1] - self.times[k0];
        let s = if dt > 0.0 { (t_s - self.times[k0]) / dt } else { 0.0 };
        match self.interpolation {
            Interpolation::Step => out[..w].copy_from_slice(self.key(k0)),
            Interpolation::Linear if self.path == Path3::Rotation && w == 4 => {
                let q = |k: usize| {
                    let v = self.key(k);
                    glam::Quat::from_xyzw(v[0], v[1], v[2], v[3])
                };
                let r = q(k0).slerp(q(k1), s);
                out[..4].copy_from_slice(&r.to_array());
            }
            Interpolation::Linear => {
                for (i, o) in out[..w].iter_mut().enumerate() {
                    *o = self.key(k0)[i] * (1.0 - s) + self.key(k1)[i] * s;
                }
            }
            Interpolation::CubicSpline => {
                let (s2, s3) = (s * s, s * s * s);
                let (h00, h10, h01, h11) =
                    (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2);
                let out_tangent = &self.values[(3 * k0 + 2) * w..(3 * k0 + 3) * w];
                let in_tangent = &self.values[(3 * k1) * w..(3 * k1 + 1) * w];
                for (i, o) in out[..w].iter_mut().enumerate() {
                    *o = h00 * self.key(k0)[i]
                        + h10 * dt * out_tangent[i]
                        + h01 * self.key(k1)[i]
                        + h11 * dt * in_tangent[i];
                }
                if self.path == Path3::Rotation && w == 4 {
                    let length = out[..4].iter().map(|x| x * x).sum::<f32>().sqrt();
                    if length > 0.0 {
                        out[..4].iter_mut().for_each(|x| *x /= length);
                    }
                }
            }
        }
    }
}

impl GltfScene {
    /// A skinned character as a scene ready for [`crate::write_scene_glb`]: one node per joint
    /// (rest TRS, names kept), one skin over all joints with inverse bind matrices from the rest
    /// pose, and the mesh (bind pose, model space) on a root node of its own.
    pub fn from_skinned_mesh(
        name: &str,
        skeleton: &Skeleton,
        rest_model: &[DAffine3],
        positions: &[DVec3],
        normals: &[DVec3],
        triangles: &[[u32; 3]],
        influences: &[Influences],
    ) -> Self {
        let mut nodes = GltfNode::from_skeleton(skeleton);
        nodes.push(GltfNode {
            name: format!("{name}_body"),
            parent: None,
            rest: Transform::IDENTITY,
            mesh: Some(0),
            skin: Some(0),
        });
        let to_f32 = |v: &DVec3| v.as_vec3();
        let primitive = GltfPrimitive {
            positions: positions.iter().map(to_f32).collect(),
            normals: normals.iter().map(to_f32).collect(),
            indices: Some(triangles.iter().flatten().copied().collect()),
            influences: Some(influences.to_vec()),
            raw_weight_sums: Some((1.0, 1.0)),
            attributes: vec![
                "JOINTS_0".into(),
                "NORMAL".into(),
                "POSITION".into(),
                "WEIGHTS_0".into(),
            ],
            ..GltfPrimitive::default()
        };
        let skin = GltfSkin {
            name: Some(name.to_owned()),
            joints: (0..skeleton.len()).collect(),
            inverse_bind: rest_model.iter().map(DAffine3::inverse).collect(),
            skeleton: skeleton.joints().find(|j| skeleton.parent(*j).is_none()).map(|j| j.index()),
        };
        Self {
            file: format!("{name}.glb"),
            generator: Some(concat!("esk ", env!("CARGO_PKG_VERSION")).to_owned()),
            version: "2.0".to_owned(),
            extensions_used: Vec::new(),
            root_extensions: serde_json::Map::new(),
            nodes,
            skins: vec![skin],
            meshes: vec![GltfMesh {
                name: Some(format!("{name}_body")),
                primitives: vec![primitive],
                ..GltfMesh::default()
            }],
            clips: Vec::new(),
            look: GltfLook::default(),
        }
    }
}

impl GltfClip {
    /// A baked [`crate::Motion`] as LINEAR channels on the nodes `node_of(joint)`: rotation for
    /// every joint (hemisphere-continuous), translation for the roots and any joint that moves.
    pub fn from_motion(
        motion: &crate::Motion,
        name: &str,
        node_of: impl Fn(esk_rig::JointId) -> usize,
    ) -> Self {
        Self::from_motion_keys(motion, name, node_of, None)
    }

    /// Like [`GltfClip::from_motion`], keeping per joint only the translation and rotation key
    /// frames of `reduced` (LINEAR and slerp between them: what the reducer measured).
    pub fn from_motion_keys(
        motion: &crate::Motion,
        name: &str,
        node_of: impl Fn(esk_rig::JointId) -> usize,
        reduced: Option<&[esk_core::reduce::ReducedJoint]>,
    ) -> Self {
        let skeleton = &motion.skeleton;
        let frames = motion.frames();
        let all: Vec<usize> = (0..frames).collect();
        let time = |f: usize| (f as f64 * motion.frame_time_s) as f32;
        let mut channels = Vec::new();
        for j in skeleton.joints() {
            let track = |f: usize| motion.frame(f)[j.index()];
            let rest = skeleton.rest()[j.index()].translation;
            let kept = reduced.and_then(|r| r.get(j.index()));
            let moves = (0..frames)
                .any(|f| track(f).translation.distance(rest) > 1e-9 * rest.length().max(1.0));
            if moves || skeleton.parent(j).is_none() {
                let keys = kept.map_or(all.as_slice(), |k| k.translation.keys.as_slice());
                let values = keys
                    .iter()
                    .flat_map(|&f| track(f).translation.to_array().map(|v| v as f32))
                    .collect();
                channels.push(GltfChannel {
                    node: node_of(j),
                    path: Path3::Translation,
                    interpolation: Interpolation::Linear,
                    times: keys.iter().map(|&f| time(f)).collect(),
                    values,
                });
            }
            let mut rotations: Vec<DQuat> =
                (0..frames).map(|f| track(f).rotation.normalize()).collect();
            esk_rig::make_hemisphere_continuous(&mut rotations);
            let keys = kept.map_or(all.as_slice(), |k| k.rotation.keys.as_slice());
            let values =
                keys.iter().flat_map(|&f| rotations[f].to_array().map(|v| v as f32)).collect();
            channels.push(GltfChannel {
                node: node_of(j),
                path: Path3::Rotation,
                interpolation: Interpolation::Linear,
                times: keys.iter().map(|&f| time(f)).collect(),
                values,
            });
        }
        Self { name: Some(name.to_owned()), channels }
    }
}
