//! The bank lane: which bank of sets plays from which frame, and how fast each switch's
//! inertialization (docs/inertialization.md) settles. Before the first switch the setup's
//! first bank plays.

use serde::{Deserialize, Serialize};

use glam::DVec3;

use crate::character::Character;
use crate::evaluator::{CompileError, EvalBuffers, Evaluator};
use crate::inertialize::DEFAULT_HALF_LIFE_S;
use crate::performance::Playback;
use crate::project::Project;
use crate::setup::BankId;

/// The longest blend a switch takes, seconds: past a few seconds a transition is a motion of
/// its own, to be performed.
pub const MAX_HALF_LIFE_S: f64 = 5.0;

/// From `frame` on, `bank` plays; the pose at the switch decays into it with `half_life_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BankSwitch {
    /// Scene frame of the switch.
    pub frame: f64,
    /// The bank that plays from here.
    pub bank: BankId,
    /// Half-life of the offset from the old bank's pose, seconds (0: a cut).
    pub half_life_s: f64,
}

impl BankSwitch {
    /// A switch to `bank` at `frame` with the default half-life.
    pub fn new(frame: f64, bank: BankId) -> Self {
        Self { frame, bank, half_life_s: DEFAULT_HALF_LIFE_S }
    }
}

/// A bank switch that cannot be played.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BankLaneError {
    /// A frame that is not finite or is negative.
    #[error("bank switch {index}: frame {frame} is not a finite frame ≥ 0")]
    Frame {
        /// The switch's index in the lane.
        index: usize,
        /// Its frame.
        frame: f64,
    },
    /// A half-life outside 0…[`MAX_HALF_LIFE_S`].
    #[error("bank switch {index}: half-life {half_life_s} s is outside 0–{MAX_HALF_LIFE_S} s")]
    HalfLife {
        /// The switch's index in the lane.
        index: usize,
        /// Its half-life.
        half_life_s: f64,
    },
    /// Switches out of time order, or two at one frame.
    #[error("bank switch {index} is not after switch {}: switches go in strictly increasing frames", .index - 1)]
    OutOfOrder {
        /// The first switch not after the one before it.
        index: usize,
    },
    /// A switch to a bank the setup does not have.
    #[error("bank switch {index} names bank {}, which the setup does not have", .bank.0)]
    UnknownBank {
        /// The switch's index in the lane.
        index: usize,
        /// The bank it names.
        bank: BankId,
    },
}

/// Checks a lane's frames, half-lives and order, and that every bank is one `known` accepts.
pub fn check_lane(
    lane: &[BankSwitch],
    known: impl Fn(BankId) -> bool,
) -> Result<(), BankLaneError> {
    for (index, switch) in lane.iter().enumerate() {
        if !(switch.frame.is_finite() && switch.frame >= 0.0) {
            return Err(BankLaneError::Frame { index, frame: switch.frame });
        }
        let half_life_s = switch.half_life_s;
        if !(0.0..=MAX_HALF_LIFE_S).contains(&half_life_s) {
            return Err(BankLaneError::HalfLife { index, half_life_s });
        }
        if index > 0 && switch.frame <= lane[index - 1].frame {
            return Err(BankLaneError::OutOfOrder { index });
        }
        if !known(switch.bank) {
            return Err(BankLaneError::UnknownBank { index, bank: switch.bank });
        }
    }
    Ok(())
}

/// The index of the switch in effect at `frame` (the last at or before it), if any.
pub fn switch_at(lane: &[BankSwitch], frame: f64) -> Option<usize> {
    lane.partition_point(|s| s.frame <= frame).checked_sub(1)
}

/// `lane` with `switch` in time order; one already at its frame is replaced. Returns the
/// switch's index.
pub fn insert(lane: &mut Vec<BankSwitch>, switch: BankSwitch) -> usize {
    let index = lane.partition_point(|s| s.frame < switch.frame);
    match lane.get_mut(index) {
        Some(at) if at.frame.total_cmp(&switch.frame).is_eq() => *at = switch,
        _ => lane.insert(index, switch),
    }
    index
}

/// How one switch of a performance reads in joint positions (model space, scene units per
/// frame): the pose's step and velocity change across the switch beside the largest of the
/// two banks it joins, each played alone over the whole timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchContinuity {
    /// The switch's frame.
    pub frame: f64,
    /// Largest joint step into and out of the switch frame.
    pub step: f64,
    /// Largest joint step of the two banks alone, any frame.
    pub bank_step: f64,
    /// Largest change of a joint's velocity (second difference) at the switch frame and its
    /// neighbours.
    pub velocity_change: f64,
    /// Largest change of a joint's velocity of the two banks alone, any frame.
    pub bank_velocity_change: f64,
}

/// How far past the banks' own largest velocity change a switch may go.
pub const VELOCITY_CHANGE_BOUND: f64 = 1.5;

impl SwitchContinuity {
    /// No pop: the position steps no further than the banks do, and the velocity changes by
    /// at most [`VELOCITY_CHANGE_BOUND`] × the banks' largest change.
    pub fn passes(&self) -> bool {
        self.step <= self.bank_step
            && self.velocity_change <= VELOCITY_CHANGE_BOUND * self.bank_velocity_change
    }
}

/// Every switch of `project`'s bank lane, measured on its timeline's frames.
pub fn switch_continuity(
    character: &Character,
    project: &Project,
) -> Result<Vec<SwitchContinuity>, CompileError> {
    let evaluator = Evaluator::new(character, &project.setup)?;
    let performance = &project.performance;
    let frames = performance.timeline.frames as usize;
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    let mut positions = |evaluate: &mut dyn FnMut(f64, &mut [DVec3], &mut EvalBuffers)| {
        (0..frames)
            .map(|f| {
                evaluate(f as f64, &mut input, &mut buffers);
                buffers.model_from_joint.iter().map(|m| m.translation).collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    let playback = Playback::new(performance, &evaluator);
    let output =
        positions(&mut |f, input, buffers| playback.evaluate(&evaluator, f, input, buffers));
    let mut alone = performance.clone();
    alone.bank_switches_set(Vec::new(), |_| true).expect("an empty lane is valid");
    let alone = Playback::new(&alone, &evaluator);
    let banks: Vec<(f64, f64)> = (0..evaluator.banks())
        .map(|bank| {
            let p = positions(&mut |f, input, buffers| {
                alone.input_at(f, input);
                evaluator.evaluate_bank(bank, input, buffers);
            });
            let steps = (1..p.len()).map(|f| largest_step(&p, f));
            let changes = (1..p.len().saturating_sub(1)).map(|f| largest_change(&p, f));
            (steps.fold(0.0, f64::max), changes.fold(0.0, f64::max))
        })
        .collect();
    let lane = performance.bank_switches();
    let mut measured = Vec::with_capacity(lane.len());
    for (k, switch) in lane.iter().enumerate() {
        let Some(new) = evaluator.bank_index(switch.bank) else { continue };
        let old = k.checked_sub(1).and_then(|j| evaluator.bank_index(lane[j].bank)).unwrap_or(0);
        let s = switch.frame.ceil() as usize;
        if s < 2 || s + 2 > output.len() {
            continue;
        }
        measured.push(SwitchContinuity {
            frame: switch.frame,
            step: largest_step(&output, s).max(largest_step(&output, s + 1)),
            bank_step: banks[old].0.max(banks[new].0),
            velocity_change: (s - 1..=s + 1)
                .map(|f| largest_change(&output, f))
                .fold(0.0, f64::max),
            bank_velocity_change: banks[old].1.max(banks[new].1),
        });
    }
    Ok(measured)
}

/// Largest joint distance from frame `f − 1` to `f`.
fn largest_step(p: &[Vec<DVec3>], f: usize) -> f64 {
    p[f].iter().zip(&p[f - 1]).map(|(a, b)| a.distance(*b)).fold(0.0, f64::max)
}

/// Largest joint second difference at frame `f`.
fn largest_change(p: &[Vec<DVec3>], f: usize) -> f64 {
    (0..p[f].len())
        .map(|j| (p[f + 1][j] - 2.0 * p[f][j] + p[f - 1][j]).length())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lane(frames: &[f64]) -> Vec<BankSwitch> {
        frames.iter().map(|f| BankSwitch::new(*f, BankId(1))).collect()
    }

    #[test]
    fn the_switch_in_effect_is_the_last_at_or_before_the_frame() {
        let lane = lane(&[10.0, 20.0]);
        assert_eq!(switch_at(&lane, 9.5), None);
        assert_eq!(switch_at(&lane, 10.0), Some(0));
        assert_eq!(switch_at(&lane, 19.9), Some(0));
        assert_eq!(switch_at(&lane, 25.0), Some(1));
    }

    #[test]
    fn insert_keeps_time_order_and_replaces_a_switch_at_the_same_frame() {
        let mut lane = lane(&[10.0, 20.0]);
        assert_eq!(insert(&mut lane, BankSwitch::new(15.0, BankId(2))), 1);
        assert_eq!(insert(&mut lane, BankSwitch::new(20.0, BankId(3))), 2);
        let frames: Vec<f64> = lane.iter().map(|s| s.frame).collect();
        assert_eq!(frames, [10.0, 15.0, 20.0]);
        assert_eq!(lane[2].bank, BankId(3));
        assert_eq!(check_lane(&lane, |_| true), Ok(()));
    }

    #[test]
    fn a_lane_out_of_order_or_with_a_bad_value_names_the_switch() {
        let known = |b: BankId| b.0 < 2;
        assert_eq!(
            check_lane(&lane(&[10.0, 10.0]), known),
            Err(BankLaneError::OutOfOrder { index: 1 })
        );
        let mut bad = lane(&[f64::NAN]);
        assert!(matches!(check_lane(&bad, known), Err(BankLaneError::Frame { index: 0, .. })));
        bad[0] = BankSwitch { frame: 1.0, bank: BankId(1), half_life_s: -0.1 };
        assert!(matches!(check_lane(&bad, known), Err(BankLaneError::HalfLife { index: 0, .. })));
        bad[0] = BankSwitch::new(1.0, BankId(7));
        assert_eq!(
            check_lane(&bad, known),
            Err(BankLaneError::UnknownBank { index: 0, bank: BankId(7) })
        );
    }
}
