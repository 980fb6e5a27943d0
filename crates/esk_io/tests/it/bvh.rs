//! BVH: facts against manifest.json, hand-computed poses, robustness, write → read.

use std::path::PathBuf;

use esk_io::{Bvh, BvhError, BvhImportOptions, BvhWriteOptions, UpAxis, write_bvh};
use esk_rig::{
    EulerOrder, JointId, SkeletonBuilder, Transform, local_to_model, rotation_angle_between,
};
use glam::{DAffine3, DQuat, DVec3};
use proptest::prelude::*;
use serde_json::Value;

use crate::testdata;

const FILES: [&str; 3] = ["bvh/cmu_02_01_walk.bvh", "bvh/cmu_02_03_run.bvh", "bvh/pirouette.bvh"];

fn data(test: &str) -> Option<(PathBuf, Value)> {
    let dir = testdata::data_dir(test)?;
    let manifest = std::fs::read_to_string(dir.join("manifest.json")).expect("manifest");
    Some((dir, serde_json::from_str(&manifest).expect("manifest json")))
}

#[test]
fn facts_match_the_manifest() {
    let Some((dir, manifest)) = data("bvh facts_match_the_manifest") else { return };
    for file in FILES {
        let bvh = Bvh::read(&dir.join(file), &BvhImportOptions::default()).expect(file);
        let expected = &manifest["files"][file]["inspection"];
        let ours = serde_json::to_value(bvh.summary()).expect("summary json");
        for key in [
            "joints",
            "end_sites",
            "channels",
            "frames",
            "crlf",
            "root",
            "root_channels",
            "rotation_order_nonroot",
            "joint_names",
            "joint_parents",
        ] {
            assert_eq!(ours[key], expected[key], "{file}: {key}");
        }
        for key in ["frame_time", "fps", "duration_s"] {
            let (a, b) = (ours[key].as_f64().expect(key), expected[key].as_f64().expect(key));
            assert!((a - b).abs() <= 1e-4 * b.abs(), "{file}: {key} {a} vs {b}");
        }
    }
}

#[test]
fn frame_time_scale_and_up_options_apply() {
    let Some((dir, _)) = data("bvh options") else { return };
    let path = dir.join("bvh/cmu_02_03_run.bvh");
    let plain = Bvh::read(&path, &BvhImportOptions::default()).expect("read");
    assert!((plain.fps() - 30.0).abs() < 0.01, "the header claims 30 fps");
    let options =
        BvhImportOptions { frame_time_s: Some(1.0 / 120.0), scale: Some(0.0564), up: UpAxis::Z };
    let fixed = Bvh::read(&path, &options).expect("read");
    assert!(
        (fixed.fps() - 120.0).abs() < 1e-9 && (fixed.duration_s() - 173.0 / 120.0).abs() < 1e-9
    );
    let (mut a, mut b) = (
        vec![Transform::IDENTITY; plain.joints.len()],
        vec![Transform::IDENTITY; fixed.joints.len()],
    );
    plain.local_pose(10, &mut a);
    fixed.local_pose(10, &mut b);
    let turn = DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    assert!(b[0].translation.distance(turn * a[0].translation * 0.0564) < 1e-9);
    assert!(rotation_angle_between(b[0].rotation, turn * a[0].rotation) < 1e-12);
    assert!(b[5].translation.distance(a[5].translation * 0.0564) < 1e-12, "offsets scale too");
}

/// A two-joint file whose pose can be worked out by hand.
const TINY: &str = "HIERARCHY\r\nROOT hips\r\n{\r\n\tOFFSET 0 0 0\r\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n\tJOINT arm\r\n\t{\r\n\t\tOFFSET 1 0 0\r\n\t\tCHANNELS 3 Zrotation Yrotation Xrotation\r\n\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 2 0\r\n\t\t}\r\n\t}\r\n}\r\nMOTION\r\nFrames: 2\r\nFrame Time:\t0.5\r\n0 0 0 0 0 0 0 0 0\r\n1 2 3 90 0 0 0 0 90\r\n";

#[test]
fn a_hand_computed_pose() {
    let bvh = Bvh::parse(TINY.as_bytes()).expect("parse");
    assert_eq!(bvh.joints[1].end_site, Some(DVec3::new(0.0, 2.0, 0.0)));
    assert_eq!(bvh.rotation_order(0), Some(EulerOrder::Yxz));
    assert_eq!(bvh.rotation_order(1), Some(EulerOrder::Xyz));
    let skeleton = bvh.skeleton();
    let mut locals = vec![Transform::IDENTITY; 2];
    bvh.local_pose(1, &mut locals);
    let mut model = vec![DAffine3::IDENTITY; 2];
    local_to_model(&skeleton, &locals, &mut model);
    // Root at (1, 2, 3) turned 90° about z: the arm's offset (1, 0, 0) points along +y.
    assert!(model[1].translation.distance(DVec3::new(1.0, 3.0, 3.0)) < 1e-12);
    // The arm turns 90° about its x after the root's z turn: its end site (0, 2, 0) → along z.
    let tip = model[1].transform_point3(DVec3::new(0.0, 2.0, 0.0));
    assert!(tip.distance(DVec3::new(1.0, 3.0, 5.0)) < 1e-12, "{tip}");
}

#[test]
fn a_file_without_frames_poses_at_rest() {
    let empty = TINY.replace("Frames: 2", "Frames: 0");
    let cut = &empty[..empty.find("0 0 0 0 0 0 0 0 0").expect("first frame")];
    let bvh = Bvh::parse(cut.as_bytes()).expect("parse");
    let mut locals = vec![Transform::IDENTITY; 2];
    bvh.local_pose(5, &mut locals);
    assert!(locals[1].translation.distance(DVec3::X) < 1e-15);
}

#[test]
fn malformed_files_give_the_line() {
    let cases: [(&str, &str, usize); 4] = [
        ("\r\n1 2 3 90 0 0 0 0 90\r\n", "\r\n1 2 3 90 0 0 0 90\r\n", 20),
        ("Frames: 2", "Frames: two", 17),
        ("Xrotation Yrotation\r\n", "Xrotation Wrotation\r\n", 5),
        ("OFFSET 1 0 0", "OFFSET 1 0 zero", 8),
    ];
    for (from, to, line) in cases {
        let broken = TINY.replacen(from, to, 1);
        let error = Bvh::parse(broken.as_bytes()).expect_err(to);
        assert_eq!(error.line(), line, "{to:?}: {error}");
    }
    let error = Bvh::parse(&TINY.as_bytes()[..TINY.len() - 12]).expect_err("truncated");
    assert!(matches!(error, BvhError::FrameWidth { line: 20, .. }), "{error}");
    let error = Bvh::read(std::path::Path::new("/no/such/file.bvh"), &BvhImportOptions::default())
        .expect_err("missing");
    assert!(error.to_string().contains("/no/such/file.bvh"));
}

fn names_a_place(error: &BvhError, bytes: &[u8]) -> bool {
    let lines = bytes.split(|b| *b == b'\n').count();
    match error {
        BvhError::NotText { byte_offset } => *byte_offset <= bytes.len(),
        other => other.line() >= 1 && other.line() <= lines,
    }
}

#[test]
fn truncated_and_mutated_real_files_never_panic_and_name_a_place() {
    let Some((dir, _)) = data("bvh robustness") else { return };
    for file in FILES {
        let bytes = std::fs::read(dir.join(file)).expect(file);
        crate::damage::check(file, &bytes, Bvh::parse, names_a_place);
    }
}

fn model_of(bvh: &Bvh, frame: usize) -> Vec<DAffine3> {
    let skeleton = bvh.skeleton();
    let mut locals = vec![Transform::IDENTITY; skeleton.len()];
    bvh.local_pose(frame, &mut locals);
    let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
    local_to_model(&skeleton, &locals, &mut model);
    model
}

#[test]
fn real_files_survive_write_and_read_in_every_rotation_order() {
    let Some((dir, _)) = data("bvh round trip") else { return };
    let bvh =
        Bvh::read(&dir.join("bvh/pirouette.bvh"), &BvhImportOptions::default()).expect("read");
    let skeleton = bvh.skeleton();
    let n = skeleton.len();
    let frames: Vec<usize> = (0..bvh.frames).step_by(37).collect();
    let mut locals = vec![Transform::IDENTITY; n * frames.len()];
    for (i, f) in frames.iter().enumerate() {
        bvh.local_pose(*f, &mut locals[i * n..(i + 1) * n]);
    }
    let end_sites: Vec<(JointId, DVec3)> = bvh
        .joints
        .iter()
        .enumerate()
        .filter_map(|(i, j)| j.end_site.map(|s| (JointId(i as u32), s)))
        .collect();
    let height = 180.0;
    for order in EulerOrder::ALL {
        let options = BvhWriteOptions { rotation_order: order, precision: 9 };
        let (text, warnings) =
            write_bvh(&skeleton, &end_sites, &locals, bvh.frame_time_s, &options);
        assert!(warnings.is_empty());
        let back = Bvh::parse(text.as_bytes()).expect("reparse");
        assert_eq!(back.summary().joint_names, bvh.summary().joint_names);
        assert_eq!(back.summary().end_sites, bvh.summary().end_sites);
        for (i, f) in frames.iter().enumerate() {
            let (a, b) = (model_of(&bvh, *f), model_of(&back, i));
            for (j, (x, y)) in a.iter().zip(&b).enumerate() {
                let error = x.translation.distance(y.translation);
                assert!(error < 1e-5 * height, "{order:?} frame {f} joint {j}: {error}");
            }
        }
    }
}

proptest! {
    #[test]
    fn write_then_read_keeps_every_pose(
        offsets in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 1..6),
        angles in proptest::collection::vec((-3.0f64..3.0, -1.4f64..1.4, -3.0f64..3.0), 6 * 3),
        order in 0usize..6,
    ) {
        let mut b = SkeletonBuilder::new();
        b.joint("j0", None, Transform::IDENTITY);
        for (i, offset) in offsets.iter().enumerate().skip(1) {
            b.joint(&format!("j{i}"), Some(&format!("j{}", (i - 1) / 2)), Transform::from_translation(DVec3::from(*offset)));
        }
        let skeleton = b.build().expect("skeleton");
        let n = skeleton.len();
        let order = EulerOrder::ALL[order];
        let locals: Vec<Transform> = (0..3 * n)
            .map(|k| {
                let (x, y, z) = angles[k % angles.len()];
                let rest = skeleton.rest()[k % n];
                let translation = if k % n == 0 { DVec3::from(offsets[0]) * (k / n) as f64 } else { rest.translation };
                Transform::from_translation_rotation(translation, order.to_quat(DVec3::new(x, y, z)))
            })
            .collect();
        let (text, _) = write_bvh(&skeleton, &[], &locals, 1.0 / 30.0, &BvhWriteOptions { rotation_order: order, precision: 9 });
        let back = Bvh::parse(text.as_bytes()).expect("reparse");
        prop_assert_eq!(back.frames, 3);
        let mut read = vec![Transform::IDENTITY; n];
        for f in 0..3 {
            back.local_pose(f, &mut read);
            for j in 0..n {
                let (a, b) = (locals[f * n + j], read[j]);
                prop_assert!(a.translation.distance(b.translation) < 1e-8);
                prop_assert!(rotation_angle_between(a.rotation, b.rotation) < 1e-8);
            }
        }
    }
}
