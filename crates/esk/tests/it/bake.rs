//! `esk demo`, `esk bake` and `esk stats` end to end: every demo bakes to a validator-clean
//! .glb, Eq. 11 counts as the paper does, sparse and reduced bakes keep fewer keys.

use std::path::{Path, PathBuf};

use crate::{esk, run, testdata};

fn scratch(test: &str) -> PathBuf {
    crate::scratch("bake", test)
}

fn assert_valid(test: &str, glb: &Path) {
    if let Some(report) = testdata::validate_gltf(test, glb) {
        let report: serde_json::Value = serde_json::from_str(&report).expect("json");
        assert_eq!(
            (report["errors"].as_u64(), report["warnings"].as_u64()),
            (Some(0), Some(0)),
            "{report}"
        );
    }
}

#[test]
fn every_demo_bakes_to_a_validator_clean_glb_and_prints_its_tables() {
    let dir = scratch("demos");
    for name in ["running-man", "running-man-exaggerated", "fish", "mouse"] {
        let glb = dir.join(format!("{name}.glb"));
        let out = run(esk().args(["demo", name, "--out"]).arg(&glb));
        assert!(
            out.contains("Eq. 11 keyframes") && out.contains("Key groups after reduction"),
            "{out}"
        );
        assert_valid(name, &glb);
        let scene = esk_io::GltfScene::read(&glb).expect("glb");
        assert_eq!((scene.meshes.len(), scene.skins.len(), scene.clips.len()), (1, 1, 1));
    }
}

#[test]
fn stats_counts_eq11_the_papers_way_with_one_manipulator_removed() {
    let dir = scratch("stats");
    let project = dir.join("iguana.esk.json");
    run(esk().args(["new", "--demo", "iguana"]).arg(&project));
    let json: serde_json::Value =
        serde_json::from_str(&run(esk().arg("stats").arg(&project).arg("--json"))).unwrap();
    assert_eq!(
        json["eq11_paper"],
        serde_json::json!([[1, 18200], [4, 4550]]),
        "(700, 6, 13, 1) and (…, 4)"
    );
    run(esk().arg("setup").arg(&project).args(["remove-manipulator", "dewlap"]));
    let json: serde_json::Value =
        serde_json::from_str(&run(esk().arg("stats").arg(&project).arg("--json"))).unwrap();
    assert_eq!(json["manipulators"], 12);
    assert_eq!(json["eq11_paper"], serde_json::json!([[1, 16800], [4, 4200]]));
    assert!(json["reduced_max_fraction"].as_f64().unwrap() <= 0.01, "within 1 % of each range");
}

#[test]
fn sparse_and_reduced_bakes_keep_fewer_keys_and_stay_valid() {
    let dir = scratch("reduce");
    let project = dir.join("fish.esk.json");
    run(esk().args(["new", "--demo", "fish"]).arg(&project));
    let keys = |glb: &Path| -> usize {
        let scene = esk_io::GltfScene::read(glb).expect("glb");
        scene.clips[0].channels.iter().map(|c| c.times.len()).sum()
    };
    let dense = dir.join("dense.glb");
    run(esk().arg("bake").arg(&project).arg("--out").arg(&dense));
    let sparse = dir.join("sample4.glb");
    run(esk().arg("bake").arg(&project).arg("--out").arg(&sparse).args(["--sample", "4"]));
    let reduced = dir.join("reduced.glb");
    let out = run(esk().arg("bake").arg(&project).arg("--out").arg(&reduced).arg("--reduce"));
    assert!(out.contains("keys kept"), "{out}");
    let visual = dir.join("visual.glb");
    run(esk().arg("bake").arg(&project).arg("--out").arg(&visual).args([
        "--reduce",
        "--visual-tol",
        "0.002",
    ]));
    let (d, s, r, v) = (keys(&dense), keys(&sparse), keys(&reduced), keys(&visual));
    eprintln!("keys: dense {d}, sample-4 {s}, reduced {r}, visual {v}");
    assert!(s * 3 < d && r < d && v < d);
    for glb in [&dense, &sparse, &reduced, &visual] {
        assert_valid("bake", glb);
    }
    let bvh = dir.join("fish.bvh");
    run(esk().arg("bake").arg(&project).arg("--out").arg(&bvh));
    let read = esk_io::Bvh::read(&bvh, &esk_io::BvhImportOptions::default()).expect("bvh");
    assert_eq!(read.frames, 120);
}

#[test]
fn plot_draws_controller_inputs_above_the_generated_curves() {
    let dir = scratch("plot");
    let project = dir.join("mouse.esk.json");
    run(esk().args(["new", "--demo", "mouse"]).arg(&project));
    let png_path = dir.join("curves.png");
    let out = esk()
        .arg("plot")
        .arg(&project)
        .arg("--out")
        .arg(&png_path)
        .args(["--channels", "3"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Three performed controllers, then up to three manipulators' translation/rotation panels.
    let stderr = String::from_utf8_lossy(&out.stderr);
    let panels: usize =
        stderr.split_whitespace().nth(1).and_then(|n| n.parse().ok()).expect("panel count");
    assert!((4..=9).contains(&panels), "{stderr}");
    let decoder =
        png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png_path).unwrap()));
    let reader = decoder.read_info().expect("a PNG");
    let info = reader.info();
    assert_eq!(info.width, 1200);
    assert_eq!(info.height as usize, 40 + panels * 170 + 30);
    let refused =
        esk().arg("plot").arg(&project).arg("--out").arg(dir.join("x.svg")).output().unwrap();
    assert!(!refused.status.success());
}

#[test]
fn a_gltf_character_bakes_with_its_meshes_and_skins() {
    let Some(data) = testdata::data_dir("gltf character bake") else { return };
    let dir = scratch("gltf-character");
    let project = dir.join("robot.esk.json");
    let character = data.join("gltf/RobotExpressive.glb");
    run(esk().arg("new").arg("--character").arg(&character).arg(&project));
    let glb = dir.join("robot.glb");
    run(esk().arg("bake").arg(&project).arg("--out").arg(&glb));
    // No errors, and no warning the file did not already have (RobotExpressive's skinned mesh
    // nodes sit under other nodes, which the validator warns about).
    let report = |file: &Path| -> Option<serde_json::Value> {
        let text = testdata::validate_gltf("gltf character bake", file)?;
        Some(serde_json::from_str(&text).expect("json"))
    };
    if let (Some(baked), Some(original)) = (report(&glb), report(&character)) {
        assert_eq!(baked["errors"].as_u64(), Some(0), "{baked}");
        let warnings = |r: &serde_json::Value| -> Vec<String> {
            let messages = r["messages"].as_array().cloned().unwrap_or_default();
            let mut w: Vec<String> = messages
                .iter()
                .filter_map(|m| m.as_str())
                .filter(|m| m.starts_with("W:"))
                .map(|m| m.split(':').nth(1).unwrap_or_default().to_owned())
                .collect();
            w.sort();
            w
        };
        assert_eq!(warnings(&baked), warnings(&original), "{baked}");
    }
    let original = esk_io::GltfScene::read(&character).expect("original");
    let baked = esk_io::GltfScene::read(&glb).expect("baked");
    assert_eq!(baked.meshes.len(), original.meshes.len(), "every mesh carried");
    assert_eq!(baked.skins.len(), original.skins.len(), "every skin carried");
    assert_eq!(baked.clips.len(), 1, "the baked clip replaces the file's clips");
    let names: Vec<&str> = baked.nodes.iter().map(|n| n.name.as_str()).collect();
    let original_names: Vec<&str> = original.nodes.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(names, original_names, "the node tree is the file's");
}
