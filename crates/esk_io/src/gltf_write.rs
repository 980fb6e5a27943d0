//! glTF 2.0 binary (`.glb`) export of a skeleton and a baked clip: one node per joint with its
//! rest TRS and name, one animation with LINEAR translation (where it moves) and rotation
//! channels. Quaternion tracks are hemisphere-continuous.

use esk_rig::{JointId, make_hemisphere_continuous};
use glam::DQuat;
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
    /// Adds `values` as an accessor of `kind` (`"SCALAR"`, `"VEC3"`, `"VEC4"`) and returns its
    /// index. `min`/`max` are written for every accessor (the spec requires them for animation
    /// inputs; they cost nothing elsewhere).
    fn accessor(&mut self, values: &[f32], width: usize, kind: &str) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let offset = self.bytes.len();
        self.bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
        self.views
            .push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": values.len() * 4 }));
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
/// `clip_name`.
pub fn write_glb(motion: &Motion, clip_name: &str) -> Vec<u8> {
    let skeleton = &motion.skeleton;
    let frames = motion.frames();
    let mut blob = Blob::default();
    let nodes: Vec<Value> = skeleton
        .joints()
        .map(|j| {
            let rest = skeleton.rest()[j.index()];
            let children: Vec<u32> = skeleton.children(j).map(|c| c.0).collect();
            let mut node = json!({
                "name": skeleton.name(j),
                "translation": rest.translation.to_array(),
                "rotation": rest.rotation.to_array(),
                "scale": rest.scale.to_array(),
            });
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            node
        })
        .collect();
    let roots: Vec<u32> =
        skeleton.joints().filter(|j| skeleton.parent(*j).is_none()).map(|j| j.0).collect();
    let mut channels = Vec::new();
    let mut samplers = Vec::new();
    if frames > 0 {
        let times: Vec<f32> =
            (0..frames).map(|f| (f as f64 * motion.frame_time_s) as f32).collect();
        let input = blob.accessor(&times, 1, "SCALAR");
        for j in skeleton.joints() {
            let track = |f: usize| motion.frame(f)[j.index()];
            let rest = skeleton.rest()[j.index()].translation;
            let moves = (0..frames)
                .any(|f| track(f).translation.distance(rest) > 1e-9 * rest.length().max(1.0));
            if moves || skeleton.parent(j).is_none() {
                let values: Vec<f32> = (0..frames)
                    .flat_map(|f| track(f).translation.to_array().map(|v| v as f32))
                    .collect();
                let output = blob.accessor(&values, 3, "VEC3");
                add_channel(&mut samplers, &mut channels, input, output, j, "translation");
            }
            let mut rotations: Vec<DQuat> =
                (0..frames).map(|f| track(f).rotation.normalize()).collect();
            make_hemisphere_continuous(&mut rotations);
            let values: Vec<f32> =
                rotations.iter().flat_map(|q| q.to_array().map(|v| v as f32)).collect();
            let output = blob.accessor(&values, 4, "VEC4");
            add_channel(&mut samplers, &mut channels, input, output, j, "rotation");
        }
    }
    let mut document = json!({
        "asset": { "version": "2.0", "generator": concat!("esk ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": roots }],
        "nodes": nodes,
    });
    if !channels.is_empty() {
        document["animations"] =
            json!([{ "name": clip_name, "channels": channels, "samplers": samplers }]);
    }
    if !blob.bytes.is_empty() {
        document["buffers"] = json!([{ "byteLength": blob.bytes.len() }]);
        document["bufferViews"] = json!(blob.views);
        document["accessors"] = json!(blob.accessors);
    }
    glb(&serde_json::to_vec(&document).expect("a JSON value serialises"), &blob.bytes)
}

fn add_channel(
    samplers: &mut Vec<Value>,
    channels: &mut Vec<Value>,
    input: usize,
    output: usize,
    joint: JointId,
    path: &str,
) {
    samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
    channels.push(
        json!({ "sampler": samplers.len() - 1, "target": { "node": joint.0, "path": path } }),
    );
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
