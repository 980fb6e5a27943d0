//! Snapshots of every demo's baked channels and joint positions at fixed precision: a change
//! that silently moves an old project's output fails here (DESIGN §7: the solver must not drift
//! between versions). The joint positions catch what the channels cannot: IK solutions (a
//! FABRIK chain has many poses that reach one target).
//! After an intended change, review with `cargo insta review` and bump `SOLVER_VERSION`.

use std::fmt::Write as _;

use esk_core::Session;
use esk_creatures::Demo;
use esk_rig::{JointId, local_to_model};
use glam::DAffine3;

use crate::bake_session;

/// Every manipulator channel and every joint's model-space position every `step` frames,
/// 4 decimals (0.1 mm, 0.0001°).
fn channels(demo: Demo, step: usize) -> String {
    let (character, project) = demo.build();
    let frames = project.performance.timeline.frames as usize;
    let session = Session::new(project, character).expect("demo compiles");
    let baked = bake_session(&session, 1);
    // `+ 0.0` turns −0.0 into 0.0 so the sign of a zero never shows as a change.
    let fixed = |x: f64| format!("{:.4}", (x * 1e4).round() / 1e4 + 0.0);
    let mut text = format!("solver {} · {} frames\n", esk_core::SOLVER_VERSION, frames);
    for curves in &baked.channels {
        let _ = writeln!(text, "{}", curves.name);
        for (k, frame) in baked.sampled.iter().enumerate().step_by(step) {
            let v = curves.values[k];
            let row: Vec<String> = v.iter().map(|x| fixed(*x)).collect();
            let _ = writeln!(text, "  {frame:>4} {}", row.join(" "));
        }
    }
    let skeleton = session.character().skeleton.clone();
    let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
    for (k, frame) in baked.sampled.iter().enumerate().step_by(step) {
        local_to_model(&skeleton, &baked.joints[k], &mut model);
        let _ = writeln!(text, "joints at {frame}");
        for (j, m) in model.iter().enumerate() {
            let p: Vec<String> = m.translation.to_array().iter().map(|x| fixed(*x)).collect();
            let _ = writeln!(text, "  {:<10} {}", skeleton.name(JointId(j as u32)), p.join(" "));
        }
    }
    text
}

#[test]
fn demo_bakes_do_not_drift() {
    for (demo, step) in [
        (Demo::Iguana, 25),
        (Demo::RunningMan, 1),
        (Demo::RunningManExaggerated, 1),
        (Demo::Fish, 10),
        (Demo::Mouse, 10),
    ] {
        insta::assert_snapshot!(demo.name(), channels(demo, step));
    }
}

/// FNV-1a over the bits of every f64 a bake holds: sampled frames, joint TRS, channels.
fn bake_hash(baked: &esk_core::bake::Bake, hash: &mut u64) {
    let mut eat = |bits: u64| {
        for byte in bits.to_le_bytes() {
            *hash = (*hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    baked.sampled.iter().for_each(|&f| eat(f as u64));
    for t in baked.joints.iter().flatten() {
        let r = t.rotation;
        [t.translation.to_array(), [r.x, r.y, r.z], [r.w, 0.0, 0.0], t.scale.to_array()]
            .iter()
            .flatten()
            .for_each(|x| eat(x.to_bits()));
    }
    baked.channels.iter().flat_map(|c| c.values.iter().flatten()).for_each(|x| eat(x.to_bits()));
}

/// The exact bits of every demo's dense and every-4th-frame bake. A refactor must leave this
/// hash alone; an intended change of output updates it together with the snapshots above.
#[test]
fn demo_bakes_hash_to_the_same_bits() {
    let hash = |demos: &[Demo]| {
        let mut hash = 0xcbf2_9ce4_8422_2325_u64;
        for demo in demos {
            let (character, project) = demo.build();
            let session = Session::new(project, character).expect("demo compiles");
            for interval in [1, 4] {
                bake_hash(&bake_session(&session, interval), &mut hash);
            }
        }
        hash
    };
    // The paper's demos, then the story (banks: frame by frame through the switches).
    let (paper, story) = Demo::ALL.split_at(5);
    assert_eq!(story, [Demo::Story]);
    let paper = hash(paper);
    assert_eq!(paper, 0xf759_bae5_f0b7_5a62, "bake hash {paper:#018x}");
    let story = hash(story);
    assert_eq!(story, 0x809c_28b6_4ca3_5a94, "story bake hash {story:#018x}");
}
