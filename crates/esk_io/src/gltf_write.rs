//! glTF 2.0 binary (`.glb`) export: a whole [`crate::GltfScene`] (nodes, meshes, skins, clips),
//! and a baked [`Motion`] as a skeleton with one LINEAR clip (rotation for every joint,
//! translation where it moves; quaternion tracks hemisphere-continuous).

use esk_rig::JointId;
use serde_json::{Value, json};

use crate::motion::Motion;

/// Little-endian binary data with 4-byte-aligned views.
#[derive(Default)]
struct Blob {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Blob {
    /// Appends raw little-endian bytes as a 4-byte-aligned buffer view; returns its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let offset = self.bytes.len();
        self.bytes.extend_from_slice(bytes);
        let mut view = json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() });
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.views.push(view);
        self.views.len() - 1
    }

    /// Unsigned-short joint indices (`VEC4`).
    fn joints(&mut self, joints: &[[u16; 4]]) -> usize {
        let bytes: Vec<u8> = joints.iter().flatten().flat_map(|j| j.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(34962));
        self.accessors.push(json!({ "bufferView": view, "componentType": 5123, "count": joints.len(), "type": "VEC4" }));
        self.accessors.len() - 1
    }

    /// Triangle indices (`SCALAR` unsigned int).
    fn indices(&mut self, indices: &[u32]) -> usize {
        let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(34963));
        self.accessors.push(json!({ "bufferView": view, "componentType": 5125, "count": indices.len(), "type": "SCALAR" }));
        self.accessors.len() - 1
    }

    /// Adds `values` as an accessor of `kind` (`"SCALAR"`, `"VEC3"`, `"VEC4"`) and returns its
    /// index. `min`/`max` are written for every accessor (the spec requires them for animation
    /// inputs; they cost nothing elsewhere).
    fn accessor(&mut self, values: &[f32], width: usize, kind: &str) -> usize {
        self.float_accessor(values, width, kind, None)
    }

    /// Float vertex attributes, in a view marked as vertex data.
    fn vertex_accessor(&mut self, values: &[f32], width: usize, kind: &str) -> usize {
        self.float_accessor(values, width, kind, Some(34962))
    }

    fn float_accessor(
        &mut self,
        values: &[f32],
        width: usize,
        kind: &str,
        target: Option<u32>,
    ) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.view(&bytes, target);
        let mut min = vec![f32::INFINITY; width];
        let mut max = vec![f32::NEG_INFINITY; width];
        for chunk in values.chunks(width) {
            for (i, v) in chunk.iter().enumerate() {
                min[i] = min[i].min(*v);
                max[i] = max[i].max(*v);
            }
        }
        self.accessors.push(json!({
            "bufferView": self.views.len() - 1, "componentType": 5126, "count": values.len() / width,
            "type": kind, "min": min, "max": max,
        }));
        self.accessors.len() - 1
    }
}

/// The clip as a `.glb`: nodes named as the joints, rest pose kept, the animation called
/// `clip_name` (no animation for a clip without frames).
pub fn write_glb(motion: &Motion, clip_name: &str) -> Vec<u8> {
    let nodes = crate::GltfNode::from_skeleton(&motion.skeleton);
    let clips = if motion.frames() > 0 {
        vec![crate::GltfClip::from_motion(motion, clip_name, JointId::index)]
    } else {
        Vec::new()
    };
    let scene = crate::GltfScene {
        file: format!("{clip_name}.glb"),
        generator: None,
        version: "2.0".to_owned(),
        extensions_used: Vec::new(),
        root_extensions: serde_json::Map::new(),
        nodes,
        skins: Vec::new(),
        meshes: Vec::new(),
        clips,
        look: crate::GltfLook::default(),
    };
    write_scene_glb(&scene).0
}

/// The GLB container: a 12-byte header, the JSON chunk padded with spaces, the BIN chunk padded
/// with zeros.
fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |n: usize| (4 - n % 4) % 4;
    let json_length = json.len() + pad(json.len());
    let bin_length = bin.len() + pad(bin.len());
    let total = 12 + 8 + json_length + if bin.is_empty() { 0 } else { 8 + bin_length };
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json_length as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    out.extend(std::iter::repeat_n(b' ', pad(json.len())));
    if !bin.is_empty() {
        out.extend((bin_length as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(bin);
        out.extend(std::iter::repeat_n(0u8, pad(bin.len())));
    }
    out
}

/// A whole imported scene written back as `.glb`: every node (names and rest TRS kept), skinned
/// and rigid meshes (positions, normals, tangents, texture coordinates, colours, indices,
/// renormalised weights, morph targets), materials with their textures and images embedded,
/// skins with their inverse bind matrices, and every clip's channels. Returns the bytes and
/// what could not be kept as it was.
pub fn write_scene_glb(scene: &crate::GltfScene) -> (Vec<u8>, Vec<String>) {
    let mut blob = Blob::default();
    let mut warnings = Vec::new();
    let nodes: Vec<Value> = scene
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let children: Vec<usize> =
                (0..scene.nodes.len()).filter(|c| scene.nodes[*c].parent == Some(i)).collect();
            let mut node = json!({
                "name": n.name,
                "translation": n.rest.translation.to_array(),
                "rotation": n.rest.rotation.to_array(),
                "scale": n.rest.scale.to_array(),
            });
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            if let Some(mesh) = n.mesh {
                node["mesh"] = json!(mesh);
            }
            if let Some(skin) = n.skin {
                node["skin"] = json!(skin);
            }
            node
        })
        .collect();
    let meshes: Vec<Value> = scene
        .meshes
        .iter()
        .map(|mesh| {
            let primitives: Vec<Value> = mesh
                .primitives
                .iter()
                .map(|p| primitive(&mut blob, p, scene.look.materials.len()))
                .collect();
            let mut value = json!({ "primitives": primitives });
            if let Some(name) = &mesh.name {
                value["name"] = json!(name);
            }
            if let Some(weights) = &mesh.weights {
                value["weights"] = json!(weights);
            }
            if let Some(extras) = &mesh.extras {
                value["extras"] = extras.clone();
            }
            value
        })
        .collect();
    let skins: Vec<Value> = scene
        .skins
        .iter()
        .map(|skin| {
            let matrices: Vec<f32> = skin
                .inverse_bind
                .iter()
                .flat_map(|m| glam::DMat4::from(*m).to_cols_array().map(|v| v as f32))
                .collect();
            let mut value = json!({ "joints": skin.joints, "inverseBindMatrices": blob.accessor(&matrices, 16, "MAT4") });
            if let Some(name) = &skin.name {
                value["name"] = json!(name);
            }
            if let Some(root) = skin.skeleton {
                value["skeleton"] = json!(root);
            }
            value
        })
        .collect();
    let mut animations = Vec::new();
    for clip in &scene.clips {
        let (mut samplers, mut channels) = (Vec::new(), Vec::new());
        for c in &clip.channels {
            let (path, kind, width) = match c.path {
                crate::Path3::Translation => ("translation", "VEC3", 3),
                crate::Path3::Rotation => ("rotation", "VEC4", 4),
                crate::Path3::Scale => ("scale", "VEC3", 3),
                // One scalar per morph target per key (per tangent/value/tangent when cubic).
                crate::Path3::Weights => ("weights", "SCALAR", 1),
            };
            let input = blob.accessor(&c.times, 1, "SCALAR");
            let output = blob.accessor(&c.values, width, kind);
            let interpolation = match c.interpolation {
                crate::Interpolation::Linear => "LINEAR",
                crate::Interpolation::Step => "STEP",
                crate::Interpolation::CubicSpline => "CUBICSPLINE",
            };
            samplers
                .push(json!({ "input": input, "output": output, "interpolation": interpolation }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": c.node, "path": path } }));
        }
        if !channels.is_empty() {
            let mut value = json!({ "channels": channels, "samplers": samplers });
            if let Some(name) = &clip.name {
                value["name"] = json!(name);
            }
            animations.push(value);
        }
    }
    let roots: Vec<usize> =
        (0..scene.nodes.len()).filter(|i| scene.nodes[*i].parent.is_none()).collect();
    let mut document = json!({
        "asset": { "version": "2.0", "generator": concat!("esk ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": roots }],
        "nodes": nodes,
    });
    let look = &scene.look;
    let images: Vec<Value> = look
        .images
        .iter()
        .enumerate()
        .map(|(i, image)| write_image(&mut blob, i, image, &mut warnings))
        .collect();
    for (key, value) in [
        ("meshes", meshes),
        ("skins", skins),
        ("animations", animations),
        ("materials", look.materials.clone()),
        ("textures", look.textures.clone()),
        ("samplers", look.samplers.clone()),
        ("images", images),
    ] {
        if !value.is_empty() {
            document[key] = json!(value);
        }
    }
    let mut extensions_used = look.extensions_used.clone();
    extensions_used.extend(scene.root_extensions.keys().cloned());
    if !extensions_used.is_empty() {
        document["extensionsUsed"] = json!(extensions_used);
    }
    if !scene.root_extensions.is_empty() {
        document["extensions"] = Value::Object(scene.root_extensions.clone());
    }
    if !look.extensions_required.is_empty() {
        document["extensionsRequired"] = json!(look.extensions_required);
    }
    for (m, mesh) in scene.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some((vertices, share)) = primitive.influences_dropped {
                warnings.push(format!(
                    "meshes[{m}].primitives[{p}]: {vertices} vertices had more than 4 skin influences; the 4 largest kept and renormalised (at most {:.1} % of a vertex's weight dropped)",
                    100.0 * share
                ));
            }
        }
    }
    if !blob.bytes.is_empty() {
        document["buffers"] = json!([{ "byteLength": blob.bytes.len() }]);
        document["bufferViews"] = json!(blob.views);
        document["accessors"] = json!(blob.accessors);
    }
    warnings.sort();
    warnings.dedup();
    (glb(&serde_json::to_vec(&document).expect("a JSON value serialises"), &blob.bytes), warnings)
}

/// `materials` is how many the scene has: a primitive never points past them.
fn primitive(blob: &mut Blob, p: &crate::GltfPrimitive, materials: usize) -> Value {
    let flat3 = |v: &[glam::Vec3]| -> Vec<f32> { v.iter().flat_map(|v| v.to_array()).collect() };
    let mut attributes =
        json!({ "POSITION": blob.vertex_accessor(&flat3(&p.positions), 3, "VEC3") });
    let per_vertex = |n: usize| n == p.positions.len() && n > 0;
    if per_vertex(p.normals.len()) {
        let normals: Vec<glam::Vec3> = p.normals.iter().map(|n| n.normalize_or_zero()).collect();
        attributes["NORMAL"] = json!(blob.vertex_accessor(&flat3(&normals), 3, "VEC3"));
    }
    if per_vertex(p.tangents.len()) {
        let tangents: Vec<f32> = p.tangents.iter().flatten().copied().collect();
        attributes["TANGENT"] = json!(blob.vertex_accessor(&tangents, 4, "VEC4"));
    }
    for (set, texcoords) in p.texcoords.iter().enumerate().filter(|(_, t)| per_vertex(t.len())) {
        let values: Vec<f32> = texcoords.iter().flatten().copied().collect();
        attributes[format!("TEXCOORD_{set}")] = json!(blob.vertex_accessor(&values, 2, "VEC2"));
    }
    if let Some(colors) = p.colors.as_ref().filter(|c| per_vertex(c.len())) {
        let values: Vec<f32> = colors.iter().flatten().copied().collect();
        attributes["COLOR_0"] = json!(blob.vertex_accessor(&values, 4, "VEC4"));
    }
    if let Some(influences) = &p.influences {
        let joints: Vec<[u16; 4]> = influences.iter().map(|i| i.joints).collect();
        // Weights were renormalised on import.
        let weights: Vec<f32> = influences.iter().flat_map(|i| i.weights).collect();
        attributes["JOINTS_0"] = json!(blob.joints(&joints));
        attributes["WEIGHTS_0"] = json!(blob.vertex_accessor(&weights, 4, "VEC4"));
    }
    let mut value = json!({ "attributes": attributes });
    if let Some(indices) = &p.indices {
        value["indices"] = json!(blob.indices(indices));
    }
    if let Some(material) = p.material.filter(|m| *m < materials) {
        value["material"] = json!(material);
    }
    if let Some(mode) = p.mode {
        value["mode"] = json!(mode);
    }
    if !p.morph_targets.is_empty() {
        let targets: Vec<Value> = p
            .morph_targets
            .iter()
            .map(|t| {
                let mut target = json!({});
                for (name, values) in
                    [("POSITION", &t.positions), ("NORMAL", &t.normals), ("TANGENT", &t.tangents)]
                {
                    if per_vertex(values.len()) {
                        target[name] = json!(blob.vertex_accessor(&flat3(values), 3, "VEC3"));
                    }
                }
                target
            })
            .collect();
        value["targets"] = json!(targets);
    }
    value
}

/// An image embedded as a buffer view, or its original reference when the file had none.
fn write_image(
    blob: &mut Blob,
    index: usize,
    image: &crate::GltfImage,
    warnings: &mut Vec<String>,
) -> Value {
    let mut value = match &image.source {
        crate::ImageSource::Bytes(bytes) => json!({ "bufferView": blob.view(bytes, None) }),
        crate::ImageSource::Missing { uri, reason } => {
            warnings.push(format!(
                "images[{index}] was not found at import ({reason}): its reference is kept"
            ));
            json!({ "uri": uri })
        }
    };
    if let Some(mime_type) = &image.mime_type {
        value["mimeType"] = json!(mime_type);
    }
    if let Some(name) = &image.name {
        value["name"] = json!(name);
    }
    value
}
