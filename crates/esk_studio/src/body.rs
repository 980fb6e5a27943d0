//! The character's skin as the viewport draws it: bind-pose triangles with their joint
//! influences, deformed on the CPU each frame into caller-visible buffers (one character, so
//! the CPU is fast enough; see the studio benchmark).

use std::path::Path;

use esk_core::{CharacterSource, Project};
use esk_creatures::Creature;
use esk_io::GltfScene;
use esk_rig::{Influences, Skeleton, skin_vertices, skinning_matrices};
use glam::{Affine3A, DAffine3, Vec3};

/// A skinned triangle surface over a character's skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Skin slot → skeleton joint index.
    skin_joints: Vec<usize>,
    inverse_bind: Vec<DAffine3>,
    bind_positions: Vec<Vec3>,
    bind_normals: Vec<Vec3>,
    influences: Vec<Influences>,
    /// Triangle list, three indices per triangle.
    pub indices: Vec<u32>,
    /// Display colour per vertex (sRGB bytes): the creature's, or its primitive's material.
    pub colours: Vec<[u8; 3]>,
    skin_from_bind: Vec<Affine3A>,
    /// The deformed surface after [`Body::pose`], model space.
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
}

impl Body {
    /// The generated body of a built-in creature (its joints are the skeleton's, in order).
    pub fn builtin(creature: Creature, rest_model: &[DAffine3]) -> Self {
        let mesh = creature.mesh();
        let colours = vec![creature.colour(); mesh.positions.len()];
        Self::new(
            (0..rest_model.len()).collect(),
            rest_model.iter().map(DAffine3::inverse).collect(),
            mesh.positions.iter().map(|p| p.as_vec3()).collect(),
            mesh.normals.iter().map(|n| n.as_vec3()).collect(),
            mesh.influences,
            mesh.triangles.into_iter().flatten().collect(),
            colours,
        )
    }

    /// Every mesh of a glTF scene on `skeleton` (built from the same scene): skinned
    /// primitives through their skin, rigid ones carried by their node.
    pub fn from_gltf(scene: &GltfScene, skeleton: &Skeleton) -> Option<Self> {
        let names = scene.unique_names();
        let joint_of = |node: usize| skeleton.find(&names[node]).map(|j| j.index());
        let mut body = Self::new(
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
        );
        let mut look = crate::look::VertexColours::new(scene);
        for (node_index, node) in scene.nodes.iter().enumerate() {
            let Some(mesh) = node.mesh.and_then(|m| scene.meshes.get(m)) else { continue };
            // Skin slots for this node: the skin's joints, or the node itself for a rigid mesh.
            let first_slot = body.skin_joints.len() as u16;
            let skin = node.skin.and_then(|s| scene.skins.get(s));
            match skin {
                Some(skin) => {
                    for (&joint, bind) in skin.joints.iter().zip(&skin.inverse_bind) {
                        body.skin_joints.push(joint_of(joint)?);
                        body.inverse_bind.push(*bind);
                    }
                }
                None => {
                    body.skin_joints.push(joint_of(node_index)?);
                    body.inverse_bind.push(DAffine3::IDENTITY);
                }
            }
            // Points, lines and strips are not drawn (the body is a triangle list).
            for primitive in mesh.primitives.iter().filter(|p| p.mode.is_none()) {
                let base = body.bind_positions.len() as u32;
                let count = primitive.positions.len();
                body.bind_positions.extend(&primitive.positions);
                body.colours.extend(look.of(primitive));
                if primitive.normals.len() == count {
                    body.bind_normals.extend(&primitive.normals);
                } else {
                    body.bind_normals.extend(std::iter::repeat_n(Vec3::Y, count));
                }
                match (&primitive.influences, skin) {
                    (Some(influences), Some(_)) if influences.len() == count => {
                        body.influences.extend(influences.iter().map(|i| Influences {
                            joints: i.joints.map(|j| first_slot + j),
                            weights: i.weights,
                        }));
                    }
                    _ => body.influences.extend(std::iter::repeat_n(
                        Influences { joints: [first_slot; 4], weights: [1.0, 0.0, 0.0, 0.0] },
                        count,
                    )),
                }
                match &primitive.indices {
                    Some(indices) => body.indices.extend(
                        indices.iter().filter(|&&i| (i as usize) < count).map(|i| base + i),
                    ),
                    None => body.indices.extend(base..base + count as u32),
                }
                body.indices.truncate(body.indices.len() / 3 * 3);
            }
        }
        let slots = body.skin_joints.len();
        let valid =
            body.influences.iter().all(|i| i.joints.iter().all(|&j| usize::from(j) < slots));
        (valid && !body.indices.is_empty()).then(|| body.with_buffers())
    }

    /// The body a project's character wears: the built-in creature's, or the glTF file's
    /// meshes; `None` for a BVH or a file without meshes (the skeleton is drawn alone).
    pub fn for_project(
        project: &Project,
        project_dir: &Path,
        skeleton: &Skeleton,
        rest: &[DAffine3],
    ) -> Option<Self> {
        match &project.character {
            CharacterSource::Builtin { builtin, .. } => {
                Creature::from_name(builtin).map(|c| Self::builtin(c, rest))
            }
            CharacterSource::File { file, .. } => {
                let path = project_dir.join(file);
                let gltf = matches!(
                    path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase),
                    Some(e) if e == "glb" || e == "gltf"
                );
                if !gltf {
                    return None;
                }
                Self::from_gltf(&GltfScene::read(&path).ok()?, skeleton)
            }
        }
    }

    fn new(
        skin_joints: Vec<usize>,
        inverse_bind: Vec<DAffine3>,
        bind_positions: Vec<Vec3>,
        bind_normals: Vec<Vec3>,
        influences: Vec<Influences>,
        indices: Vec<u32>,
        colours: Vec<[u8; 3]>,
    ) -> Self {
        Self {
            skin_joints,
            inverse_bind,
            bind_positions,
            bind_normals,
            influences,
            indices,
            colours,
            skin_from_bind: Vec::new(),
            positions: Vec::new(),
            normals: Vec::new(),
        }
        .with_buffers()
    }

    fn with_buffers(mut self) -> Self {
        self.skin_from_bind = vec![Affine3A::IDENTITY; self.skin_joints.len()];
        self.positions = self.bind_positions.clone();
        self.normals = self.bind_normals.clone();
        self
    }

    pub fn vertex_count(&self) -> usize {
        self.bind_positions.len()
    }

    /// Deforms the surface to a pose (`model_from_joint` of the skeleton).
    pub fn pose(&mut self, model_from_joint: &[DAffine3]) {
        skinning_matrices(
            model_from_joint,
            &self.skin_joints,
            &self.inverse_bind,
            &mut self.skin_from_bind,
        );
        skin_vertices(
            &self.skin_from_bind,
            &self.influences,
            &self.bind_positions,
            &self.bind_normals,
            &mut self.positions,
            &mut self.normals,
        );
    }

    /// Interleaved position + normal per vertex, as the GPU takes it.
    pub fn write_vertices(&self, out: &mut Vec<crate::gpu::Vertex>) {
        out.clear();
        out.extend(self.positions.iter().zip(&self.normals).zip(&self.colours).map(
            |((p, n), c)| {
                let [r, g, b] = c.map(|c| f32::from(c) / 255.0);
                [p.x, p.y, p.z, n.x, n.y, n.z, r, g, b]
            },
        ));
    }

    /// The distinct display colours, in vertex order.
    pub fn palette(&self) -> Vec<[u8; 3]> {
        let mut palette: Vec<[u8; 3]> = Vec::new();
        for colour in &self.colours {
            if !palette.contains(colour) {
                palette.push(*colour);
            }
        }
        palette
    }
}
