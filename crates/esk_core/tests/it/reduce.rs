//! Key reduction: within tolerance on every frame under the same metric, key count monotone in
//! the tolerance (property tests), and joint tracks by geodesic angle.

use esk_core::reduce::{ChannelGroup, JointTolerance, Reduced, reduce, reduce_joints};
use esk_rig::Transform;
use glam::{DQuat, DVec3};
use proptest::prelude::*;

/// The reconstructed channel at every frame from the kept keys (written independently of the
/// reducer's own segment bookkeeping).
fn reconstruct(channel: &[f64], keys: &[usize]) -> Vec<f64> {
    (0..channel.len())
        .map(|f| {
            let k = keys.iter().rposition(|&key| key <= f).expect("first frame is a key");
            match keys.get(k + 1) {
                Some(&b) => {
                    let a = keys[k];
                    channel[a] + (channel[b] - channel[a]) * (f - a) as f64 / (b - a) as f64
                }
                None => channel[keys[k]],
            }
        })
        .collect()
}

fn curve() -> impl Strategy<Value = Vec<Vec<f64>>> {
    // 1–3 channels of 3–120 frames: random walks with occasional jumps.
    (1usize..4, 3usize..120).prop_flat_map(|(channels, frames)| {
        prop::collection::vec(prop::collection::vec(-1.0f64..1.0, frames), channels).prop_map(
            |steps| {
                steps
                    .into_iter()
                    .map(|s| {
                        s.iter()
                            .scan(0.0, |acc, d| {
                                *acc += d * d * d;
                                Some(*acc)
                            })
                            .collect()
                    })
                    .collect()
            },
        )
    })
}

fn reduce_group(channels: &[Vec<f64>], tolerance: f64) -> Reduced {
    let group = ChannelGroup {
        channels: channels.iter().map(Vec::as_slice).collect(),
        scales: vec![1.0; channels.len()],
    };
    reduce(&group, tolerance)
}

proptest! {
    #[test]
    fn every_frame_is_within_tolerance_and_keys_fall_with_tolerance(channels in curve(), base in 0.001f64..0.5) {
        let mut previous = usize::MAX;
        for tolerance in (0..12).map(|k| base * 1.05f64.powi(k)) {
            let reduced = reduce_group(&channels, tolerance);
            prop_assert_eq!(reduced.keys.first(), Some(&0));
            prop_assert_eq!(reduced.keys.last(), Some(&(channels[0].len() - 1)));
            let mut worst: f64 = 0.0;
            for channel in &channels {
                let rebuilt = reconstruct(channel, &reduced.keys);
                for (a, b) in rebuilt.iter().zip(channel) {
                    worst = worst.max((a - b).abs());
                }
            }
            prop_assert!(worst <= tolerance + 1e-12, "error {} > {}", worst, tolerance);
            prop_assert!((worst - reduced.max_error).abs() < 1e-9, "reported {} vs {}", reduced.max_error, worst);
            prop_assert!(reduced.keys.len() <= previous, "{} keys at {} after {}", reduced.keys.len(), tolerance, previous);
            previous = reduced.keys.len();
        }
    }
}

#[test]
fn a_line_needs_two_keys_and_a_corner_three() {
    let line: Vec<f64> = (0..50).map(|i| 0.5 * i as f64 - 3.0).collect();
    assert_eq!(reduce_group(&[line], 1e-9).keys, vec![0, 49]);
    let corner: Vec<f64> = (0..50).map(|i| (i as f64 - 20.0).abs()).collect();
    assert_eq!(reduce_group(&[corner], 1e-9).keys, vec![0, 20, 49]);
}

#[test]
fn joint_rotations_reduce_by_geodesic_angle_across_the_hemisphere() {
    // A steady 0.05 rad/frame spin about y, stored with alternating quaternion signs: slerp of
    // the hemisphere-aligned track keeps 2 keys; a kink at frame 30 adds one.
    let frames: Vec<Vec<Transform>> = (0..60)
        .map(|f| {
            let angle = if f <= 30 { 0.05 * f as f64 } else { 1.5 - 0.02 * (f - 30) as f64 };
            let q = DQuat::from_rotation_y(angle);
            let rotation = if f % 2 == 0 { q } else { -q };
            vec![Transform { translation: DVec3::X * f as f64, rotation, scale: DVec3::ONE }]
        })
        .collect();
    let tolerance = JointTolerance::Value { translation: 1e-9, rotation_deg: 1e-6 };
    let reduced = reduce_joints(&frames, tolerance, None);
    assert_eq!(reduced[0].translation.keys, vec![0, 59]);
    assert_eq!(reduced[0].rotation.keys, vec![0, 30, 59]);
}

/// The visual measure weighs a joint's translation error by its parent's world scale: under a
/// parent shrunk to a tenth the same local wobble is a tenth as visible, so fewer keys hold the
/// same world tolerance, and every frame stays within it in the world.
#[test]
fn visual_translation_error_is_measured_at_the_parent_world_scale() {
    let frames: Vec<Vec<Transform>> = (0..120)
        .map(|f| {
            let x = (f as f64 * 0.15).sin() * 0.05;
            vec![Transform { translation: DVec3::new(x, 0.0, 0.0), ..Transform::IDENTITY }]
        })
        .collect();
    let tolerance = JointTolerance::Visual { displacement: 0.002, reach: 0.1 };
    let x: Vec<f64> = frames.iter().map(|f| f[0].translation.x).collect();
    let mut kept = Vec::new();
    for scale in [1.0, 0.1] {
        let scales = vec![vec![scale]; frames.len()];
        let keys = reduce_joints(&frames, tolerance, Some(&scales))[0].translation.keys.clone();
        for (f, (got, want)) in reconstruct(&x, &keys).iter().zip(&x).enumerate() {
            let world = (got - want).abs() * scale;
            assert!(world <= 0.002 + 1e-12, "scale {scale}, frame {f}: {world}");
        }
        kept.push(keys.len());
    }
    assert!(kept[1] < kept[0], "keys at scale 1 and 0.1: {kept:?}");
}
