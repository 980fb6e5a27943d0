//! Key reduction: within tolerance on every frame under the same metric, key count monotone in
//! the tolerance (property tests), and joint tracks by geodesic angle.

use esk_core::reduce::{
    ChannelGroup, FittedHermiteGroup, JointTolerance, Reduced, fitted_slopes, reduce,
    reduce_joints, reduce_keeping,
};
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

/// A cubic Hermite segment from (a, va, slope ma) to (b, vb, slope mb) at `f`, slopes per
/// frame (the textbook basis, written here apart from the reducer's).
fn hermite_at(a: usize, b: usize, (va, ma): (f64, f64), (vb, mb): (f64, f64), f: usize) -> f64 {
    let h = (b - a) as f64;
    let t = (f - a) as f64 / h;
    let (h00, h10) = (2.0 * t.powi(3) - 3.0 * t * t + 1.0, t.powi(3) - 2.0 * t * t + t);
    let (h01, h11) = (-2.0 * t.powi(3) + 3.0 * t * t, t.powi(3) - t * t);
    h00 * va + h10 * h * ma + h01 * vb + h11 * h * mb
}

/// The channel rebuilt from fitted-tangent keys: each segment's slopes fitted to it.
fn rebuild_fitted(channel: &[f64], keys: &[usize]) -> Vec<f64> {
    let mut out = vec![channel[0]];
    for pair in keys.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let (ma, mb) = fitted_slopes(channel, a, b);
        out.extend(((a + 1)..=b).map(|f| hermite_at(a, b, (channel[a], ma), (channel[b], mb), f)));
    }
    out
}

proptest! {
    #[test]
    fn fitted_tangent_keys_stay_within_tolerance_and_fall_with_it(channels in curve(), base in 0.001f64..0.5) {
        let mut previous = usize::MAX;
        for tolerance in (0..12).map(|k| base * 1.05f64.powi(k)) {
            let group = FittedHermiteGroup {
                channels: channels.iter().map(Vec::as_slice).collect(),
                scales: vec![1.0; channels.len()],
            };
            let reduced = reduce(&group, tolerance);
            let mut worst: f64 = 0.0;
            for channel in &channels {
                for (a, b) in rebuild_fitted(channel, &reduced.keys).iter().zip(channel) {
                    worst = worst.max((a - b).abs());
                }
            }
            prop_assert!(worst <= tolerance + 1e-12, "error {} > {}", worst, tolerance);
            prop_assert!(reduced.keys.len() <= previous);
            previous = reduced.keys.len();
        }
    }
}

#[test]
fn fitted_tangents_reproduce_a_cubic_from_its_ends_and_are_least_squares() {
    // f(t) = t³ − 4t² + t over 0..=12: one segment holds it exactly with slopes 1 and
    // 3·144 − 8·12 + 1 = 337 per frame.
    let cubic: Vec<f64> = (0..=12)
        .map(|t| f64::from(t).powi(3) - 4.0 * f64::from(t).powi(2) + f64::from(t))
        .collect();
    let (ma, mb) = fitted_slopes(&cubic, 0, 12);
    assert!((ma - 1.0).abs() < 1e-9 && (mb - 337.0).abs() < 1e-9, "{ma}, {mb}");
    let group = FittedHermiteGroup { channels: vec![&cubic], scales: vec![1.0] };
    assert_eq!(reduce(&group, 1e-9).keys, [0, 12], "two keys hold a cubic");
    // On a curve no cubic fits, nudging either slope only raises the squared error.
    let wave: Vec<f64> =
        (0..=20).map(|t| (0.7 * f64::from(t)).sin() + 0.01 * f64::from(t * t)).collect();
    let (ma, mb) = fitted_slopes(&wave, 0, 20);
    let squared = |ma: f64, mb: f64| -> f64 {
        (1..20)
            .map(|f| (hermite_at(0, 20, (wave[0], ma), (wave[20], mb), f) - wave[f]).powi(2))
            .sum()
    };
    let best = squared(ma, mb);
    for (da, db) in [(1e-4, 0.0), (-1e-4, 0.0), (0.0, 1e-4), (0.0, -1e-4)] {
        assert!(squared(ma + da, mb + db) > best, "a nudge ({da}, {db}) fits better");
    }
    // One frame between: the slopes pass through it; none: the chord.
    let three = [0.0, 2.0, 1.0];
    let (ma, mb) = fitted_slopes(&three, 0, 2);
    assert!((hermite_at(0, 2, (0.0, ma), (1.0, mb), 1) - 2.0).abs() < 1e-12);
    assert_eq!(fitted_slopes(&[0.0, 3.0], 0, 1), (3.0, 3.0));
}

#[test]
fn a_line_needs_two_keys_and_a_corner_three() {
    let line: Vec<f64> = (0..50).map(|i| 0.5 * i as f64 - 3.0).collect();
    assert_eq!(reduce_group(&[line], 1e-9).keys, vec![0, 49]);
    let corner: Vec<f64> = (0..50).map(|i| (i as f64 - 20.0).abs()).collect();
    assert_eq!(reduce_group(&[corner], 1e-9).keys, vec![0, 20, 49]);
}

#[test]
fn kept_frames_stay_keys_and_the_rest_still_reduces() {
    let line: Vec<f64> = (0..50).map(|i| 0.5 * i as f64 - 3.0).collect();
    let group = ChannelGroup { channels: vec![&line], scales: vec![1.0] };
    assert_eq!(reduce_keeping(&group, 1e-9, &[12, 30]).keys, vec![0, 12, 30, 49]);
    let corner: Vec<f64> = (0..50).map(|i| (i as f64 - 20.0).abs()).collect();
    let group = ChannelGroup { channels: vec![&corner], scales: vec![1.0] };
    assert_eq!(reduce_keeping(&group, 1e-9, &[5]).keys, vec![0, 5, 20, 49]);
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

#[test]
fn absolute_group_tolerances_read_translations_in_scene_units_and_rotations_in_degrees() {
    use esk_core::bake::{Bake, ChannelCurves};
    use esk_core::paper::stats::{GroupTolerance, KeyShape, count_key_groups, reduce_channels};
    // One manipulator, 41 frames: tx and rx straight ramps with a triangular bump of `tx_bump`
    // (scene units) and `rx_bump` (degrees) peaking at frame 20.
    let bake = |tx_bump: f64, rx_bump: f64| {
        let values = (0..41)
            .map(|f| {
                let bump = (1.0 - (f as f64 - 20.0).abs() / 4.0).max(0.0);
                [
                    0.01 * f as f64 + tx_bump * bump,
                    0.0,
                    0.0,
                    0.5 * f as f64 + rx_bump * bump,
                    0.0,
                    0.0,
                ]
            })
            .collect();
        Bake {
            fps: 30,
            frames: 41,
            sample_interval: 1,
            sampled: (0..41).collect(),
            joints: Vec::new(),
            channels: vec![ChannelCurves {
                name: "m".into(),
                order: esk_rig::EulerOrder::Xyz,
                values,
            }],
            keep: Vec::new(),
        }
    };
    let tolerance = GroupTolerance::Absolute { translation: 0.005, rotation_deg: 0.5 };
    let keys = |b: &Bake| reduce_channels(b, tolerance, KeyShape::Linear);
    // Bumps under the tolerances: each group is its two end keys.
    assert_eq!(count_key_groups(&keys(&bake(0.004, 0.4))), 4);
    // Over: the translate group keys its bump, and then the rotate group (0.6° > 0.5°).
    let over_t = keys(&bake(0.006, 0.4));
    assert!(over_t[0][0].as_ref().unwrap().len() > 2 && over_t[0][1].as_ref().unwrap().len() == 2);
    let over_r = keys(&bake(0.004, 0.6));
    assert!(over_r[0][0].as_ref().unwrap().len() == 2 && over_r[0][1].as_ref().unwrap().len() > 2);
}
