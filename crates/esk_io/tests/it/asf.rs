//! ASF/AMC: the CMU originals of subject 02 against the BVH conversion of the same take, an
//! independent check of both readers' forward kinematics.

use esk_io::{Asf, AsfError, Bvh, BvhImportOptions};
use esk_rig::{Transform, local_to_model, rotation_angle_between};
use glam::{DAffine3, DQuat, DVec3};

use crate::testdata;

/// Bones whose positions must agree: legs and the spine below the neck.
const LEGS_AND_SPINE: [&str; 13] = [
    "lhipjoint",
    "lfemur",
    "ltibia",
    "lfoot",
    "ltoes",
    "rhipjoint",
    "rfemur",
    "rtibia",
    "rfoot",
    "rtoes",
    "lowerback",
    "upperback",
    "thorax",
];

/// Worst (rotation °, leg and spine distance, upper-body distance) between the AMC forward
/// kinematics and a BVH conversion of the same take. `asf_name` maps BVH joint names to ASF
/// bones; `first_bvh_frame` skips a leading T-pose.
fn compare(
    asf: &Asf,
    amc: &esk_io::Amc,
    bvh: &Bvh,
    asf_name: impl Fn(&str) -> String,
    first_bvh_frame: usize,
) -> (f64, f64, f64) {
    assert_eq!(amc.frames + first_bvh_frame, bvh.frames);
    let skeleton = bvh.skeleton();
    let bone_of = |name: &str| {
        let bone = asf_name(name);
        if bone == "root" {
            Some(0)
        } else {
            asf.bones.iter().position(|b| b.name == bone).map(|b| b + 1)
        }
    };
    let mut locals = vec![Transform::IDENTITY; skeleton.len()];
    let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
    let mut global = vec![DQuat::IDENTITY; asf.bones.len() + 1];
    let (mut worst_angle, mut worst_lower, mut worst_upper) = (0.0f64, 0.0f64, 0.0f64);
    for frame in 0..amc.frames {
        bvh.local_pose(frame + first_bvh_frame, &mut locals);
        local_to_model(&skeleton, &locals, &mut model);
        let root = asf.global_rotations(amc, frame, &mut global);
        // Bone starts: the root, then each bone's parent end.
        let mut start = vec![DVec3::ZERO; asf.bones.len() + 1];
        let mut end = vec![DVec3::ZERO; asf.bones.len()];
        start[0] = root;
        for (i, bone) in asf.bones.iter().enumerate() {
            start[i + 1] = bone.parent.map_or(root, |p| end[p]);
            end[i] = start[i + 1] + global[i + 1] * bone.direction * bone.length;
        }
        for joint in skeleton.joints() {
            let name = skeleton.name(joint);
            let b = bone_of(name).unwrap_or_else(|| panic!("BVH joint {name} has no ASF bone"));
            let bvh_rotation = DQuat::from_mat3(&esk_rig::rigid(&model[joint.index()]).matrix3);
            worst_angle =
                worst_angle.max(rotation_angle_between(bvh_rotation, global[b]).to_degrees());
            let distance = model[joint.index()].translation.distance(start[b]);
            let bone = if b == 0 { "root" } else { asf.bones[b - 1].name.as_str() };
            if bone == "root" || LEGS_AND_SPINE.contains(&bone) {
                worst_lower = worst_lower.max(distance);
            } else {
                worst_upper = worst_upper.max(distance);
            }
        }
    }
    (worst_angle, worst_lower, worst_upper)
}

fn check(what: &str, (angle, lower, upper): (f64, f64, f64)) {
    eprintln!(
        "{what}: AMC vs BVH rotations {angle:.2e}°, legs and spine {lower:.2e}, upper body {upper:.3}"
    );
    assert!(angle < 1e-3, "{what}: global rotations differ by {angle}°");
    assert!(lower < 1e-3, "{what}: leg and spine positions differ by {lower}");
    // The BVH zeroes the lowerneck, clavicle and hand offsets: a known upper-body difference.
    assert!(upper > 1.0 && upper < 3.5, "{what}: upper-body difference {upper}");
}

#[test]
fn amc_forward_kinematics_matches_the_bvh_conversions() {
    let Some(dir) = testdata::data_dir("amc_forward_kinematics_matches_the_bvh_conversions") else {
        return;
    };
    let asf = Asf::read(&dir.join("cmu_asfamc/02.asf")).expect("asf");
    assert_eq!(asf.bones.len(), 30);
    let run = asf.read_amc(&dir.join("cmu_asfamc/02_03.amc")).expect("amc");
    let run_bvh =
        Bvh::read(&dir.join("bvh/cmu_02_03_run.bvh"), &BvhImportOptions::default()).expect("bvh");
    // 02_03 uses the ASF names themselves (the root is called hip).
    let same = |name: &str| if name == "hip" { "root".to_owned() } else { name.to_owned() };
    check("02_03 run", compare(&asf, &run, &run_bvh, same, 0));
    // 02_01 uses cgspeed names and adds a T-pose as frame 0.
    let walk = asf.read_amc(&dir.join("cmu_asfamc/02_01.amc")).expect("amc");
    let walk_bvh =
        Bvh::read(&dir.join("bvh/cmu_02_01_walk.bvh"), &BvhImportOptions::default()).expect("bvh");
    let cgspeed = |name: &str| {
        esk_io::CGSPEED_TO_ASF
            .iter()
            .find(|(c, _)| *c == name)
            .map(|(_, a)| (*a).to_owned())
            .unwrap_or_default()
    };
    check("02_01 walk", compare(&asf, &walk, &walk_bvh, cgspeed, 1));
}

#[test]
fn malformed_asf_and_amc_name_the_line() {
    let asf_text = ":root\n order TX TY TZ RX RY RZ\n axis XYZ\n orientation 0 0 0\n:bonedata\n begin\n name a\n direction 1 0 0\n length 2\n axis 0 0 0 XYZ\n dof rx\n end\n:hierarchy\n begin\n root a\n end\n";
    let asf = Asf::parse(asf_text.as_bytes()).expect("asf");
    assert_eq!(asf.skeleton().len(), 2);
    let bad = asf_text.replace("length 2", "length two");
    assert_eq!(Asf::parse(bad.as_bytes()).expect_err("bad").line(), 9);
    let bad = asf_text.replace("root a", "root b");
    assert_eq!(Asf::parse(bad.as_bytes()).expect_err("unknown").line(), 15);
    let amc = asf
        .parse_amc(b":DEGREES\n1\nroot 0 0 0 0 0 0\na 10\n2\nroot 0 0 0 0 0 0\na 20 30\n")
        .expect_err("width");
    assert_eq!(amc.line(), 7);
    let motion = asf.parse_amc(b"1\nroot 1 2 3 0 0 90\na 90\n").expect("amc");
    let mut global = vec![DQuat::IDENTITY; 2];
    let root = asf.global_rotations(&motion, 0, &mut global);
    assert!(root.distance(DVec3::new(1.0, 2.0, 3.0)) < 1e-12);
    // Root turned 90° about z, the bone 90° about x after it: its x direction points along +y.
    assert!((global[1] * DVec3::X).distance(DVec3::Y) < 1e-12);
    assert!((global[1] * DVec3::Y).distance(DVec3::Z) < 1e-12);
}

fn names_a_place(error: &AsfError, bytes: &[u8]) -> bool {
    match error {
        AsfError::NotText { byte_offset } => *byte_offset <= bytes.len(),
        other => other.line() >= 1 && other.line() <= bytes.split(|b| *b == b'\n').count(),
    }
}

#[test]
fn truncated_and_mutated_asf_and_amc_never_panic_and_name_a_place() {
    let Some(dir) = testdata::data_dir("asf robustness") else { return };
    let asf_bytes = std::fs::read(dir.join("cmu_asfamc/02.asf")).expect("asf");
    crate::damage::check("02.asf", &asf_bytes, Asf::parse, names_a_place);
    let asf = Asf::parse(&asf_bytes).expect("asf");
    for file in ["cmu_asfamc/02_01.amc", "cmu_asfamc/02_03.amc"] {
        let bytes = std::fs::read(dir.join(file)).expect(file);
        crate::damage::check(file, &bytes, |b| asf.parse_amc(b), names_a_place);
    }
}
