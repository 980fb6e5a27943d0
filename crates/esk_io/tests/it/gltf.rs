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
        // Validation messages read "invalid glTF: <JSON path>: <problem>".
        GltfError::Invalid { message, .. } => {
            ["invalid gltf: ", "[", "line ", "column", "byte", "offset", "chunk", "header"]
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
        // Every key value survives exactly (f32 in, f32 out), against the original accessors.
        for (clip, original_clip) in back.clips.iter().zip(&original.clips) {
            let kept: Vec<&GltfChannel> =
                original_clip.channels.iter().filter(|c| c.path != Path3::Weights).collect();
            assert_eq!(clip.channels.len(), kept.len());
            for (c, o) in clip.channels.iter().zip(kept) {
                assert_eq!((c.node, c.path, &c.times), (o.node, o.path, &o.times));
                for k in 0..c.times.len() {
                    assert_eq!(c.key(k), o.key(k), "{file}: key {k}");
                }
            }
        }
    }
}
