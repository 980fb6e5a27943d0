//! glTF: facts against manifest.json, clip sampling at key times, robustness.

use std::path::PathBuf;

use esk_io::{GltfChannel, GltfError, GltfScene, Interpolation, Path3};
use serde_json::Value;

use crate::testdata;

const FILES: [&str; 5] = [
    "gltf/SimpleSkin.gltf",
    "gltf/RiggedSimple.glb",
    "gltf/CesiumMan.glb",
    "gltf/Fox.glb",
    "gltf/RobotExpressive.glb",
];

fn data(test: &str) -> Option<(PathBuf, Value)> {
    let dir = testdata::data_dir(test)?;
    let manifest = std::fs::read_to_string(dir.join("manifest.json")).expect("manifest");
    Some((dir, serde_json::from_str(&manifest).expect("manifest json")))
}

/// Numbers compare to 1e-4 relative (the manifest rounds), everything else exactly.
fn assert_matches(ours: &Value, expected: &Value, at: &str) {
    match (ours, expected) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().expect("f64"), b.as_f64().expect("f64"));
            assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "{at}: {a} vs {b}");
        }
        (Value::Array(a), Value::Array(b)) => {
            assert_eq!(a.len(), b.len(), "{at}: length");
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                assert_matches(x, y, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(a), Value::Object(b)) => {
            for (key, y) in b {
                let x = a.get(key).unwrap_or_else(|| panic!("{at}.{key} missing"));
                assert_matches(x, y, &format!("{at}.{key}"));
            }
        }
        _ => assert_eq!(ours, expected, "{at}"),
    }
}

#[test]
fn facts_match_the_manifest() {
    let Some((dir, manifest)) = data("gltf facts_match_the_manifest") else { return };
    for file in FILES {
        let scene = GltfScene::read(&dir.join(file)).expect(file);
        let ours = serde_json::to_value(scene.summary()).expect("json");
        let expected = &manifest["files"][file]["inspection"];
        for key in
            ["generator", "version", "extensionsUsed", "nodes", "skins", "meshes", "animations"]
        {
            assert_matches(&ours[key], &expected[key], &format!("{file}.{key}"));
        }
        // Building the node tree as a skeleton works for every file.
        assert_eq!(scene.skeleton().len(), scene.nodes.len());
    }
    let robot = GltfScene::read(&dir.join("gltf/RobotExpressive.glb")).expect("robot");
    let summary = robot.summary();
    assert_eq!(summary.mesh_nodes, 14, "RobotExpressive: 14 mesh nodes");
    let skinned = robot.nodes.iter().filter(|n| n.mesh.is_some() && n.skin.is_some()).count();
    assert_eq!((skinned, summary.mesh_nodes - skinned), (2, 12), "2 skinned, 12 rigid");
}

#[test]
fn weights_are_renormalised() {
    let Some((dir, _)) = data("gltf weights_are_renormalised") else { return };
    let cesium = GltfScene::read(&dir.join("gltf/CesiumMan.glb")).expect("read");
    let primitive = &cesium.meshes[0].primitives[0];
    let (lo, _) = primitive.raw_weight_sums.expect("weights");
    assert!(lo < 0.19, "the file's own sums go down to 0.185");
    for influence in primitive.influences.as_ref().expect("influences") {
        let sum: f32 = influence.weights.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5);
    }
}

#[test]
fn sampling_at_key_times_gives_the_stored_values() {
    let Some((dir, _)) = data("gltf sampling") else { return };
    let mut checked = 0;
    for file in FILES {
        let scene = GltfScene::read(&dir.join(file)).expect(file);
        for clip in &scene.clips {
            for channel in &clip.channels {
                let mut out = vec![0.0; channel.width()];
                for (k, t) in channel.times.iter().enumerate() {
                    channel.sample_into(*t, &mut out);
                    for (a, b) in out.iter().zip(channel.key(k)) {
                        assert!(
                            (a - b).abs() <= 1e-6 * b.abs().max(1.0),
                            "{file} key {k}: {a} vs {b}"
                        );
                    }
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 10_000, "{checked}");
}

#[test]
fn step_and_cubic_spline_by_hand() {
    let step = GltfChannel {
        node: 0,
        path: Path3::Translation,
        interpolation: Interpolation::Step,
        times: vec![1.0, 2.0],
        values: vec![0.0, 0.0, 0.0, 4.0, 4.0, 4.0],
    };
    let mut out = [0.0; 3];
    let near = |a: [f32; 3], b: f32| a.iter().all(|x| (x - b).abs() < 1e-7);
    step.sample_into(1.9, &mut out);
    assert!(near(out, 0.0), "{out:?}");
    step.sample_into(2.0, &mut out);
    assert!(near(out, 4.0), "{out:?}");
    step.sample_into(0.0, &mut out);
    assert!(near(out, 0.0), "before the first key: clamped");
    // Cubic spline 0 → 1 over 2 s with out-tangent 1/s and in-tangent 0: at the middle,
    // h00·0 + h10·Δt·1 + h01·1 + h11·Δt·0 = 0.125·2 + 0.5 = 0.75.
    let cubic = GltfChannel {
        node: 0,
        path: Path3::Translation,
        interpolation: Interpolation::CubicSpline,
        times: vec![0.0, 2.0],
        values: vec![0., 0., 0., 0., 0., 0., 1., 1., 1., 0., 0., 0., 1., 1., 1., 0., 0., 0.],
    };
    cubic.sample_into(1.0, &mut out);
    assert!((out[0] - 0.75).abs() < 1e-6, "{out:?}");
    cubic.sample_into(2.0, &mut out);
    assert!(near(out, 1.0), "{out:?}");
}

/// A JSON path (`accessors[2].count`), a line and column, or a byte offset / GLB chunk.
fn names_a_place(error: &GltfError, _: &[u8]) -> bool {
    if std::env::var_os("ESK_PRINT_ERRORS").is_some() {
        eprintln!("{error}");
    }
    match error {
        GltfError::Io { .. } => false,
        // The catch-unwind guard is a last resort: every panic it catches is a missing check.
        GltfError::Invalid { message, .. } if message.contains("could not validate") => false,
        // Validation messages read "<JSON path>: <problem>" (`scene`, `nodes[3].children[0]`).
        GltfError::Invalid { message, .. } => {
            let json_path = message.split_once(": ").is_some_and(|(place, _)| {
                let root = place.split(['[', '.']).next().unwrap_or_default();
                !root.is_empty() && root.chars().all(|c| c.is_ascii_alphanumeric())
            });
            json_path
                || ["line ", "column", "byte", "offset", "chunk", "header"]
                    .iter()
                    .any(|place| message.to_ascii_lowercase().contains(place))
        }
        GltfError::Data { place, .. } => !place.is_empty(),
    }
}

#[test]
fn truncated_and_mutated_files_never_panic() {
    let Some((dir, _)) = data("gltf robustness") else { return };
    for file in FILES {
        let path = dir.join(file);
        let bytes = std::fs::read(&path).expect(file);
        crate::damage::check(file, &bytes, |b| GltfScene::parse(b, &path), names_a_place);
    }
}

#[test]
fn exported_motion_is_validator_clean_and_reads_back() {
    use esk_io::{Bvh, BvhImportOptions, Motion, write_glb};
    use esk_rig::{Transform, local_to_model};
    let Some((dir, _)) = data("gltf export") else { return };
    let bvh = Bvh::read(&dir.join("bvh/pirouette.bvh"), &BvhImportOptions::default()).expect("bvh");
    let motion = Motion::from_bvh(&bvh);
    let bytes = write_glb(&motion, "pirouette");
    let out = std::env::temp_dir().join(format!("esk-export-{}.glb", std::process::id()));
    std::fs::write(&out, &bytes).expect("write");
    if let Some(report) =
        testdata::validate_gltf("exported_motion_is_validator_clean_and_reads_back", &out)
    {
        let report: Value = serde_json::from_str(&report).expect("validator json");
        assert_eq!(report["errors"], 0, "{report}");
    }
    // Read back through the gltf crate and compare posed joints with the BVH's own.
    let scene = GltfScene::parse(&bytes, &out).expect("reads back");
    assert_eq!(scene.nodes.len(), bvh.joints.len());
    assert_eq!(scene.nodes[3].name, bvh.joints[3].name);
    let skeleton = scene.skeleton();
    let clip = &scene.clips[0];
    let n = skeleton.len();
    let height = 180.0;
    let mut worst = 0.0f64;
    for frame in (0..motion.frames()).step_by(23) {
        let t = (frame as f64 * bvh.frame_time_s) as f32;
        let mut locals: Vec<Transform> = skeleton.rest().to_vec();
        for channel in &clip.channels {
            let mut v = [0.0f32; 4];
            channel.sample_into(t, &mut v);
            let local = &mut locals[channel.node];
            match channel.path {
                Path3::Translation => {
                    local.translation = glam::DVec3::new(v[0].into(), v[1].into(), v[2].into())
                }
                Path3::Rotation => {
                    local.rotation =
                        glam::DQuat::from_xyzw(v[0].into(), v[1].into(), v[2].into(), v[3].into())
                            .normalize()
                }
                _ => {}
            }
        }
        let mut ours = vec![glam::DAffine3::IDENTITY; n];
        local_to_model(&skeleton, &locals, &mut ours);
        let mut expected_locals = vec![Transform::IDENTITY; n];
        bvh.local_pose(frame, &mut expected_locals);
        let mut expected = vec![glam::DAffine3::IDENTITY; n];
        local_to_model(&bvh.skeleton(), &expected_locals, &mut expected);
        for (a, b) in ours.iter().zip(&expected) {
            let error = a
                .to_cols_array()
                .iter()
                .zip(b.to_cols_array())
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            worst = worst.max(error);
        }
    }
    assert!(worst < 1e-5 * height, "joint matrices differ by {worst}");
    std::fs::remove_file(&out).ok();
}

#[test]
fn a_gltf_clip_as_bvh_keeps_every_joint_in_place() {
    use esk_io::{Bvh, BvhWriteOptions, Motion};
    use esk_rig::{Transform, local_to_model};
    let Some((dir, _)) = data("gltf clip to bvh") else { return };
    for (file, clip_name) in [
        ("gltf/RobotExpressive.glb", "Running"),
        ("gltf/CesiumMan.glb", ""),
        ("gltf/Fox.glb", "Run"),
    ] {
        let scene = GltfScene::read(&dir.join(file)).expect(file);
        let clip = scene
            .clips
            .iter()
            .position(|c| c.name.as_deref().unwrap_or("") == clip_name)
            .expect("clip");
        let (motion, _) = Motion::from_gltf(&scene, clip, None, 24.0).expect("motion");
        let (text, _) =
            motion.to_bvh(&BvhWriteOptions { precision: 9, ..BvhWriteOptions::default() });
        let bvh = Bvh::parse(text.as_bytes()).expect("reparse");
        let bvh_skeleton = bvh.skeleton();
        // The glTF side: every node, rest plus channels sampled at the key times.
        let nodes = scene.skeleton();
        let mut worst = 0.0f64;
        let mut extent = 0.0f64;
        for frame in 0..bvh.frames {
            let t = scene.clips[clip]
                .channels
                .iter()
                .flat_map(|c| c.times.first())
                .fold(f32::INFINITY, |a, b| a.min(*b))
                + frame as f32 / 24.0;
            let mut locals: Vec<Transform> = scene.nodes.iter().map(|n| n.rest).collect();
            for channel in &scene.clips[clip].channels {
                if channel.width() > 4 {
                    continue;
                }
                let mut v = [0.0f32; 4];
                channel.sample_into(t, &mut v);
                let v = v.map(f64::from);
                let local = &mut locals[channel.node];
                match channel.path {
                    Path3::Translation => local.translation = glam::DVec3::new(v[0], v[1], v[2]),
                    Path3::Rotation => {
                        local.rotation = glam::DQuat::from_xyzw(v[0], v[1], v[2], v[3]).normalize()
                    }
                    Path3::Scale => local.scale = glam::DVec3::new(v[0], v[1], v[2]),
                    Path3::Weights => {}
                }
            }
            // `nodes` is in depth-first order: place each file node by its name.
            let names = scene.unique_names();
            let mut ordered = vec![Transform::IDENTITY; nodes.len()];
            for (i, name) in names.iter().enumerate() {
                ordered[nodes.find(name).expect("node").index()] = locals[i];
            }
            let mut world = vec![glam::DAffine3::IDENTITY; nodes.len()];
            local_to_model(&nodes, &ordered, &mut world);
            let mut bvh_locals = vec![Transform::IDENTITY; bvh_skeleton.len()];
            bvh.local_pose(frame, &mut bvh_locals);
            let mut bvh_world = vec![glam::DAffine3::IDENTITY; bvh_skeleton.len()];
            local_to_model(&bvh_skeleton, &bvh_locals, &mut bvh_world);
            for joint in bvh_skeleton.joints() {
                let expected = world
                    [nodes.find(bvh_skeleton.name(joint)).expect("same names").index()]
                .translation;
                worst = worst.max(bvh_world[joint.index()].translation.distance(expected));
                extent = extent.max(expected.length());
            }
        }
        eprintln!("{file}: {} frames, worst {worst:e}, extent {extent}", bvh.frames);
        assert!(worst < 1e-5 * extent, "{file}: joints off by {worst} (extent {extent})");
    }
}

#[test]
fn whole_scenes_round_trip_validator_clean_with_renormalised_weights() {
    use esk_io::write_scene_glb;
    let Some((dir, _)) = data("gltf scene round trip") else { return };
    for file in FILES {
        let original = GltfScene::read(&dir.join(file)).expect(file);
        let (bytes, warnings) = write_scene_glb(&original);
        let out = std::env::temp_dir().join(format!(
            "esk-scene-{}-{}.glb",
            std::process::id(),
            original.file
        ));
        std::fs::write(&out, &bytes).expect("write");
        if let Some(report) = testdata::validate_gltf("whole_scenes_round_trip", &out) {
            let report: Value = serde_json::from_str(&report).expect("validator json");
            assert_eq!(
                report["errors"], 0,
                "{file}: {report} (warnings of the writer: {warnings:?})"
            );
        }
        let back = GltfScene::parse(&bytes, &out).expect("reads back");
        std::fs::remove_file(&out).ok();
        // Structure kept: names, parents, rest transforms, skins, mesh sizes.
        assert_eq!(back.nodes.len(), original.nodes.len());
        for (a, b) in back.nodes.iter().zip(&original.nodes) {
            assert_eq!(
                (&a.name, a.parent, a.mesh, a.skin),
                (&b.name, b.parent, b.mesh, b.skin),
                "{file}"
            );
            assert!(
                a.rest.translation.distance(b.rest.translation)
                    < 1e-6 * b.rest.translation.length().max(1.0)
            );
        }
        assert_eq!(
            back.skins.iter().map(|s| s.joints.clone()).collect::<Vec<_>>(),
            original.skins.iter().map(|s| s.joints.clone()).collect::<Vec<_>>()
        );
        for (m, n) in back.meshes.iter().zip(&original.meshes) {
            for (p, q) in m.primitives.iter().zip(&n.primitives) {
                assert_eq!(
                    (p.positions.len(), p.indices.as_ref().map(Vec::len)),
                    (q.positions.len(), q.indices.as_ref().map(Vec::len))
                );
                if let Some(influences) = &p.influences {
                    let (lo, hi) = p.raw_weight_sums.expect("weights");
                    assert!(
                        (lo - 1.0).abs() < 1e-5 && (hi - 1.0).abs() < 1e-5,
                        "{file}: weights stored renormalised"
                    );
                    assert_eq!(influences.len(), q.positions.len());
                }
            }
        }
        // Every key value survives exactly (f32 in, f32 out), morph weights too.
        for (clip, original_clip) in back.clips.iter().zip(&original.clips) {
            assert_eq!(clip.channels.len(), original_clip.channels.len());
            for (c, o) in clip.channels.iter().zip(&original_clip.channels) {
                assert_eq!((c.node, c.path, &c.times), (o.node, o.path, &o.times));
                for k in 0..c.times.len() {
                    assert_eq!(c.key(k), o.key(k), "{file}: key {k}");
                }
            }
        }
    }
}

/// A `.glb`'s JSON chunk and BIN chunk, read by hand (not by esk's reader).
fn glb_chunks(bytes: &[u8]) -> (Value, &[u8]) {
    let json_length = u32::from_le_bytes(bytes[12..16].try_into().expect("4 bytes")) as usize;
    let json = serde_json::from_slice(&bytes[20..20 + json_length]).expect("JSON chunk");
    let bin_start = 20 + json_length + 8;
    (json, bytes.get(bin_start..).unwrap_or_default())
}

/// The bytes of `images[i]` (a buffer view in the BIN chunk).
fn image_bytes<'a>(json: &Value, bin: &'a [u8], i: usize) -> &'a [u8] {
    let view =
        &json["bufferViews"][json["images"][i]["bufferView"].as_u64().expect("view") as usize];
    let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    &bin[offset..offset + view["byteLength"].as_u64().expect("length") as usize]
}

/// A primitive's morph-target positions and first texture coordinates.
type PrimitiveData = (Vec<Vec<[f32; 3]>>, Option<Vec<[f32; 2]>>);

/// Morph-target positions and the first texture coordinates of every primitive, through the
/// gltf crate's own reader.
fn targets_and_texcoords(bytes: &[u8]) -> Vec<PrimitiveData> {
    let gltf = gltf::Gltf::from_slice(bytes).expect("parses");
    let blob = gltf.blob.clone().expect("BIN");
    let data = |_: gltf::Buffer| Some(blob.as_slice());
    gltf.meshes()
        .flat_map(|m| m.primitives().collect::<Vec<_>>())
        .map(|p| {
            let reader = p.reader(data);
            let targets = reader
                .read_morph_targets()
                .map(|(positions, _, _)| positions.map(Iterator::collect).unwrap_or_default())
                .collect();
            let texcoords = reader.read_tex_coords(0).map(|t| t.into_f32().collect());
            (targets, texcoords)
        })
        .collect()
}

#[test]
fn materials_textures_and_morph_targets_survive_a_rewrite() {
    use esk_io::write_scene_glb;
    let Some((dir, _)) = data("gltf look round trip") else { return };
    let mut images = 0;
    let mut targets = 0;
    for file in FILES.iter().filter(|f| f.ends_with(".glb")) {
        let original_bytes = std::fs::read(dir.join(file)).expect(file);
        let scene = GltfScene::read(&dir.join(file)).expect(file);
        let (bytes, warnings) = write_scene_glb(&scene);
        assert!(
            !warnings.iter().any(|w| w.contains("dropped")),
            "{file}: nothing is dropped any more: {warnings:?}"
        );
        let (before, before_bin) = glb_chunks(&original_bytes);
        let (after, after_bin) = glb_chunks(&bytes);
        for key in ["materials", "textures", "samplers"] {
            assert_eq!(after[key], before[key], "{file}: {key}");
        }
        let image_count = before["images"].as_array().map_or(0, Vec::len);
        let summary = scene.summary();
        assert_eq!(summary.materials.len(), before["materials"].as_array().map_or(0, Vec::len));
        assert_eq!(summary.images, image_count, "{file}: inspect counts the images");
        for i in 0..image_count {
            assert_eq!(after["images"][i]["mimeType"], before["images"][i]["mimeType"], "{file}");
            assert!(
                image_bytes(&after, after_bin, i) == image_bytes(&before, before_bin, i),
                "{file}: images[{i}] bytes"
            );
        }
        images += image_count;
        for (m, mesh) in before["meshes"].as_array().expect("meshes").iter().enumerate() {
            let numbers = |v: &Value| -> Option<Vec<f64>> {
                v.as_array().map(|a| a.iter().filter_map(Value::as_f64).collect())
            };
            assert_eq!(
                numbers(&after["meshes"][m]["weights"]),
                numbers(&mesh["weights"]),
                "{file}: mesh {m} weights"
            );
            assert_eq!(after["meshes"][m]["extras"], mesh["extras"], "{file}: mesh {m} extras");
            for (p, primitive) in
                mesh["primitives"].as_array().expect("primitives").iter().enumerate()
            {
                let written = &after["meshes"][m]["primitives"][p];
                assert_eq!(written["material"], primitive["material"], "{file}: {m}/{p} material");
            }
        }
        let (a, b) = (targets_and_texcoords(&original_bytes), targets_and_texcoords(&bytes));
        assert_eq!(a.len(), b.len());
        for (before, after) in a.iter().zip(&b) {
            assert!(before == after, "{file}: morph targets and TEXCOORD_0 equal");
            targets += before.0.len();
        }
    }
    // CesiumMan's JPEG and the Fox's PNG; RobotExpressive's three face expressions on each of
    // its head's three primitives.
    assert_eq!((images, targets), (2, 9));
}

/// A hand-written triangle skinned with eight influences per vertex in two sets.
fn two_influence_sets() -> Vec<u8> {
    use base64::Engine as _;
    let mut bin: Vec<u8> = Vec::new();
    let positions: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    positions.iter().flatten().for_each(|v| bin.extend(v.to_le_bytes()));
    // Vertex 0: eight influences, joint 1 named in both sets. Vertices 1 and 2: one joint.
    let joints: [[[u16; 4]; 3]; 2] =
        [[[0, 1, 2, 3], [1, 0, 0, 0], [2, 0, 0, 0]], [[4, 5, 1, 0], [0, 0, 0, 0], [0, 0, 0, 0]]];
    let weights: [[[f32; 4]; 3]; 2] = [
        [[0.3, 0.2, 0.1, 0.05], [1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]],
        [[0.25, 0.04, 0.06, 0.0], [0.0; 4], [0.0; 4]],
    ];
    for set in 0..2 {
        joints[set].iter().flatten().for_each(|j| bin.extend(j.to_le_bytes()));
        weights[set].iter().flatten().for_each(|w| bin.extend(w.to_le_bytes()));
    }
    let inverse_bind: Vec<f32> =
        (0..6).flat_map(|_| glam::Mat4::IDENTITY.to_cols_array()).collect();
    inverse_bind.iter().for_each(|v| bin.extend(v.to_le_bytes()));
    let view = |offset: usize, length: usize| serde_json::json!({ "buffer": 0, "byteOffset": offset, "byteLength": length });
    let nodes: Vec<Value> = (0..6)
        .map(|i| {
            let mut node =
                serde_json::json!({ "name": format!("j{i}"), "translation": [0.0, 0.1, 0.0] });
            if i < 5 {
                node["children"] = serde_json::json!([i + 1]);
            }
            node
        })
        .chain([serde_json::json!({ "name": "skinned", "mesh": 0, "skin": 0 })])
        .collect();
    let json = serde_json::json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0, 6] }],
        "nodes": nodes,
        "skins": [{ "joints": [0, 1, 2, 3, 4, 5], "inverseBindMatrices": 5 }],
        "meshes": [{ "primitives": [{ "attributes": {
            "POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2, "JOINTS_1": 3, "WEIGHTS_1": 4,
        } }] }],
        "buffers": [{
            "byteLength": bin.len(),
            "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin)),
        }],
        "bufferViews": [view(0, 36), view(36, 24), view(60, 48), view(108, 24), view(132, 48), view(180, 384)],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0] },
            { "bufferView": 1, "componentType": 5123, "count": 3, "type": "VEC4" },
            { "bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC4" },
            { "bufferView": 3, "componentType": 5123, "count": 3, "type": "VEC4" },
            { "bufferView": 4, "componentType": 5126, "count": 3, "type": "VEC4" },
            { "bufferView": 5, "componentType": 5126, "count": 6, "type": "MAT4" },
        ],
    });
    serde_json::to_vec(&json).expect("JSON")
}

#[test]
fn a_second_influence_set_is_merged_into_the_four_largest() {
    let path = PathBuf::from("eight-influences.gltf");
    let scene = GltfScene::parse(&two_influence_sets(), &path).expect("reads");
    let primitive = &scene.meshes[0].primitives[0];
    let influences = primitive.influences.as_ref().expect("skinned");
    // By hand: joint 0 0.3, joint 1 0.2 + 0.06 = 0.26, joint 4 0.25, joint 2 0.1 kept (0.91);
    // joint 3 0.05 and joint 5 0.04 dropped, 9 % of the vertex's weight.
    assert_eq!(influences[0].joints, [0, 1, 4, 2]);
    let expected = [0.3 / 0.91, 0.26 / 0.91, 0.25 / 0.91, 0.1 / 0.91];
    for (w, e) in influences[0].weights.iter().zip(expected) {
        assert!((w - e).abs() < 1e-6, "{:?} vs {expected:?}", influences[0].weights);
    }
    assert_eq!((influences[1].joints[0], influences[1].weights[0]), (1, 1.0));
    assert_eq!((influences[2].joints[0], influences[2].weights[0]), (2, 1.0));
    let (vertices, share) = primitive.influences_dropped.expect("one vertex lost influences");
    assert_eq!(vertices, 1);
    assert!((share - 0.09).abs() < 1e-6, "{share}");
    let (bytes, warnings) = esk_io::write_scene_glb(&scene);
    assert!(
        warnings.iter().any(
            |w| w.contains("1 vertices had more than 4 skin influences") && w.contains("9.0 %")
        ),
        "{warnings:?}"
    );
    let out = std::env::temp_dir().join(format!("esk-eight-influences-{}.glb", std::process::id()));
    std::fs::write(&out, &bytes).expect("write");
    if let Some(report) = testdata::validate_gltf("a_second_influence_set", &out) {
        let report: Value = serde_json::from_str(&report).expect("validator json");
        assert_eq!(report["errors"], 0, "{report}");
    }
    std::fs::remove_file(&out).ok();
}
