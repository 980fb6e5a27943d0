//! The Table 2 block: the paper's cells picked out of a variant's channels, in the paper's
//! order, with their means and the share carried by cells passing near zero.

use esk_core::paper::imitate::{ChannelResult, Table2};

fn channel(manipulator: &str, channel: &'static str, mape: f64, near_zero: bool) -> ChannelResult {
    ChannelResult {
        manipulator: manipulator.into(),
        channel,
        mape_percent: mape,
        skipped: 0,
        mae_percent: mape / 10.0,
        near_zero,
    }
}

#[test]
fn the_block_takes_the_ik_cells_in_the_papers_order_and_the_joint_cells_apart() {
    let mut channels = vec![
        channel("hips", "ty", 50.0, false),
        channel("l_leg_ik", "tx", 30.0, true),
        channel("l_leg_ik", "tz", 10.0, false),
        channel("r_leg_ik", "tx", 20.0, false),
        channel("l_arm_ik", "ty", 4.0, false),
        channel("spine", "rx", 1.0, false),
        channel("head", "ry", 3.0, false),
    ];
    channels.push(channel("l_arm_ik", "tz", 6.0, false));
    let block = Table2::of(&channels);
    let rows: Vec<&str> = block.ik.iter().map(|r| r.manipulator.as_str()).collect();
    assert_eq!(rows, ["l_arm_ik", "l_leg_ik", "r_leg_ik"], "the paper's order, present ones");
    // By hand: IK cells 4, 6, 30, 10, 20 → mean 14; MAE a tenth; 30 of 70 near zero.
    assert_eq!(block.ik_cells, 5);
    assert!((block.ik_mean_mape.unwrap() - 14.0).abs() < 1e-12);
    assert!((block.ik_mean_mae_percent.unwrap() - 1.4).abs() < 1e-12);
    assert!((block.ik_near_zero_share - 30.0 / 70.0).abs() < 1e-12);
    assert!(block.ik[0].cells[0].is_none(), "l_arm_ik.tx not moved: n/a");
    // Joints: spine rx 1 and head ry 3 (the hips are in neither), their range angle limits.
    assert_eq!(block.joint_cells, 2);
    assert!((block.joint_mean_mape.unwrap() - 2.0).abs() < 1e-12);
    let limits: Vec<f64> = block.joints.iter().filter_map(|r| r.range_angle_limit).collect();
    let wanted = [std::f64::consts::FRAC_PI_3, std::f64::consts::FRAC_PI_2];
    assert!(limits.iter().zip(wanted).all(|(a, b)| (a - b).abs() < 1e-12), "{limits:?}");
    assert_eq!(limits.len(), 2);
    assert!(Table2::of(&[]).ik_mean_mape.is_none(), "no cells, no mean");
}
