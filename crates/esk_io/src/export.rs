//! A baked performance encoded for other tools: `.glb` (the character with the clip, dense,
//! sampled or reduced to keys) or `.bvh`. The CLI's `esk bake` and the studio's export
//! dialog both come here.

use std::path::Path;

use esk_core::bake::Bake;
use esk_core::reduce::{JointTolerance, Reduced, ReducedJoint, reduce_joints_keeping};
use esk_core::{Character, CharacterSource};
use esk_creatures::Creature;
use esk_creatures::mesh::CreatureMesh;
use esk_rig::{JointId, local_to_model};
use esk_runtime::Program;
use glam::DAffine3;

use crate::{BvhWriteOptions, GltfClip, GltfScene, Motion, write_scene_glb};

/// How a bake becomes keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExportOptions {
    /// Reduce each joint track to keys within the tolerances (LINEAR/slerp between keys).
    pub reduce: bool,
    /// Value tolerance of rotations: geodesic angle, degrees.
    pub rotation_tol_deg: f64,
    /// Value tolerance of translations, scene units (`None`: 0.1 % of the character's size).
    pub translation_tol: Option<f64>,
    /// The visual measure instead: world displacement (scene units) of each joint and of
    /// points 10 % of the character's size out along its axes.
    pub visual_tol: Option<f64>,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self { reduce: false, rotation_tol_deg: 0.5, translation_tol: None, visual_tol: None }
    }
}

/// The file format, from the output's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Glb,
    Bvh,
}

impl Format {
    /// `.glb` or `.bvh` (any case), else `None`.
    pub fn of(path: &Path) -> Option<Self> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "glb" => Some(Self::Glb),
            "bvh" => Some(Self::Bvh),
            _ => None,
        }
    }
}

/// An encoded animation file.
#[derive(Debug, Clone)]
pub struct Exported {
    pub bytes: Vec<u8>,
    /// What the format could not carry.
    pub warnings: Vec<String>,
    /// One line: frames, joints and, when reduced, keys kept and their worst error.
    pub summary: String,
}

/// Why a bake could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("no built-in creature {0:?}")]
    UnknownCreature(String),
    #[error(transparent)]
    Character(#[from] crate::GltfError),
}

/// Encodes a bake of `character`, which `source` names. A glTF character file is found
/// relative to `project_dir` and carried whole (meshes, skins, materials and textures kept as
/// on any rewrite); without a directory, or for a BVH character, the `.glb` holds the skeleton
/// and the clip. With `runtime`, a `.glb` also carries the compiled sets as the
/// `ESK_spatial_keyframes` extension (`docs/runtime/`), its joints bound to the file's nodes.
// The arguments are what a file needs, each from a different owner (project, bake, dialog).
#[allow(clippy::too_many_arguments)]
pub fn encode(
    character: &Character,
    source: &CharacterSource,
    baked: &Bake,
    options: &ExportOptions,
    format: Format,
    clip_name: &str,
    project_dir: Option<&Path>,
    runtime: Option<&Program>,
) -> Result<Exported, ExportError> {
    let skeleton = &character.skeleton;
    let dense = baked.dense_joints();
    let motion = Motion {
        skeleton: skeleton.clone(),
        end_sites: Vec::new(),
        locals: dense.iter().flatten().copied().collect(),
        frame_time_s: 1.0 / f64::from(baked.fps),
    };
    let extent = character.rest_extent().max(1e-9);
    // Which frames each joint keeps: all of a sparse bake's samples, or the reducer's keys.
    let reduced: Option<Vec<ReducedJoint>> = if options.reduce {
        let tolerance = match options.visual_tol {
            Some(displacement) => JointTolerance::Visual { displacement, reach: 0.1 * extent },
            None => JointTolerance::Value {
                translation: options.translation_tol.unwrap_or(1e-3 * extent),
                rotation_deg: options.rotation_tol_deg,
            },
        };
        let scales = parent_world_scales(character, &dense);
        Some(reduce_joints_keeping(&dense, tolerance, Some(&scales), &baked.keep))
    } else if baked.sample_interval > 1 {
        let keys = Reduced { keys: baked.sampled.clone(), max_error: 0.0 };
        Some(
            (0..skeleton.len())
                .map(|_| ReducedJoint { translation: keys.clone(), rotation: keys.clone() })
                .collect(),
        )
    } else {
        None
    };
    let (bytes, warnings) = match format {
        Format::Glb => {
            let (mut scene, node_of_joint) = scene_of(character, source, project_dir)?;
            let node_of = |j: JointId| node_of_joint.get(j.index()).copied().unwrap_or(j.index());
            let mut clip =
                GltfClip::from_motion_keys(&motion, clip_name, node_of, reduced.as_deref());
            // A node carrying a skinned mesh ignores its own transform (glTF 5.29.3).
            clip.channels.retain(|c| scene.nodes.get(c.node).is_none_or(|n| n.skin.is_none()));
            scene.clips = vec![clip];
            if let Some(program) = runtime {
                let mut program = program.clone();
                program.set_nodes(skeleton.joints().map(|j| Some(node_of(j))).collect());
                let data = serde_json::to_value(program.data()).expect("program data serialises");
                scene.root_extensions.insert(esk_runtime::EXTENSION_NAME.to_owned(), data);
            }
            write_scene_glb(&scene)
        }
        Format::Bvh => {
            let (text, mut warnings) = motion.to_bvh(&BvhWriteOptions::default());
            if runtime.is_some() {
                warnings.push("a .bvh cannot carry the live sets: write a .glb for them".into());
            }
            (text.into_bytes(), warnings)
        }
    };
    let keys = reduced.as_ref().map(|r| {
        let t: usize = r.iter().map(|j| j.translation.keys.len()).sum();
        let q: usize = r.iter().map(|j| j.rotation.keys.len()).sum();
        let worst_t = r.iter().map(|j| j.translation.max_error).fold(0.0, f64::max);
        let worst_r = r.iter().map(|j| j.rotation.max_error).fold(0.0, f64::max);
        format!(
            ", {t} translation + {q} rotation keys kept (max error {worst_t:.3e}, {worst_r:.3e})"
        )
    });
    let summary =
        format!("{} frames of {} joints{}", baked.frames, skeleton.len(), keys.unwrap_or_default());
    Ok(Exported { bytes, warnings, summary })
}

/// Every joint's parent world scale per dense frame (its largest axis; 1 for roots).
fn parent_world_scales(character: &Character, dense: &[Vec<esk_rig::Transform>]) -> Vec<Vec<f64>> {
    let skeleton = &character.skeleton;
    let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
    dense
        .iter()
        .map(|locals| {
            local_to_model(skeleton, locals, &mut model);
            skeleton
                .joints()
                .map(|j| {
                    skeleton.parent(j).map_or(1.0, |p| {
                        let m = model[p.index()].matrix3;
                        m.x_axis.length().max(m.y_axis.length()).max(m.z_axis.length())
                    })
                })
                .collect()
        })
        .collect()
}

/// A built-in creature as a glTF scene: its skeleton and its skinned body in the rest pose.
/// Its body carries one material in the creature's colour.
pub fn creature_scene(creature: Creature, character: &Character, mesh: &CreatureMesh) -> GltfScene {
    let mut scene = GltfScene::from_skinned_mesh(
        creature.name(),
        &character.skeleton,
        &character.rest_model,
        &mesh.positions,
        &mesh.normals,
        &mesh.triangles,
        &mesh.influences,
    );
    // glTF colour factors are linear; the creature's colour is sRGB.
    let [r, g, b] = creature.colour().map(crate::srgb_to_linear);
    scene.look.materials.push(serde_json::json!({
        "name": format!("{}_skin", creature.name()),
        "pbrMetallicRoughness": {
            "baseColorFactor": [r, g, b, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.75,
        },
    }));
    scene.meshes.iter_mut().flat_map(|m| &mut m.primitives).for_each(|p| p.material = Some(0));
    scene
}

/// The character as a glTF scene to carry the clip, with each joint's node index: a built-in
/// creature with its skinned body, the project's glTF file as it is (its nodes are the
/// skeleton's joints, matched by name), or the skeleton alone.
fn scene_of(
    character: &Character,
    source: &CharacterSource,
    project_dir: Option<&Path>,
) -> Result<(GltfScene, Vec<usize>), ExportError> {
    let skeleton = &character.skeleton;
    let in_order: Vec<usize> = (0..skeleton.len()).collect();
    match source {
        CharacterSource::Builtin { builtin, .. } => {
            let creature = Creature::from_name(builtin)
                .ok_or_else(|| ExportError::UnknownCreature(builtin.clone()))?;
            Ok((creature_scene(creature, character, &creature.mesh()), in_order))
        }
        CharacterSource::File { file, .. } => {
            let path = project_dir.map(|d| d.join(file));
            let gltf = path.as_ref().filter(|p| {
                matches!(
                    p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref(),
                    Some("glb" | "gltf")
                )
            });
            if let Some(path) = gltf {
                let scene = GltfScene::read(path)?;
                let names = scene.unique_names();
                let nodes: Option<Vec<usize>> = skeleton
                    .joints()
                    .map(|j| names.iter().position(|n| n == skeleton.name(j)))
                    .collect();
                if let Some(nodes) = nodes {
                    return Ok((scene, nodes));
                }
            }
            let scene = GltfScene {
                file: character.name.clone(),
                generator: None,
                version: "2.0".into(),
                extensions_used: Vec::new(),
                root_extensions: serde_json::Map::new(),
                nodes: crate::GltfNode::from_skeleton(skeleton),
                skins: Vec::new(),
                meshes: Vec::new(),
                clips: Vec::new(),
                look: crate::GltfLook::default(),
            };
            Ok((scene, in_order))
        }
    }
}
