//! Inertialization (docs/inertialization.md): at a switch from one source of motion to
//! another — one bank of sets to the next — the output goes straight to the new source plus
//! an offset that starts at the difference (old − new) and its velocity and decays to zero
//! along a critically damped spring. One evaluation a frame, no cross-fade, no jump in
//! position or velocity. Allocation-free once begun; rotations offset in the log map.

use alloc::vec::Vec;

use esk_rig::{quat_exp, quat_log};
use glam::{DQuat, DVec3};
#[cfg(not(feature = "std"))]
use num_traits::Float;

use crate::data::ManipulatorValue;

/// The log-map channels of `rotation` about `reference`.
fn to_log(reference: DQuat, rotation: DQuat) -> DVec3 {
    quat_log(reference.inverse() * rotation)
}

/// The rotation of log-map channels `v` about `reference`.
fn from_log(reference: DQuat, v: DVec3) -> DQuat {
    reference * quat_exp(v)
}

/// A switch's default half-life, seconds.
pub const DEFAULT_HALF_LIFE_S: f64 = 0.15;

/// ω·h for a half-life h: a critically damped spring from rest leaves `(1 + ωh)·e^(−ωh)` =
/// ½ of its offset at h (Newton's method from 1.7; the unit test checks it).
const OMEGA_HALF_LIFE: f64 = 1.678_346_990_016_660_8;

/// The spring's ω (1/s) for a half-life in seconds (≤ 0: no blend, ω infinite).
pub fn omega(half_life_s: f64) -> f64 {
    if half_life_s > 0.0 { OMEGA_HALF_LIFE / half_life_s } else { f64::INFINITY }
}

/// One channel's offset after a switch: `x(t) = (x₀ + (v₀ + ω·x₀)·t)·e^(−ωt)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decay {
    /// The offset at the switch.
    pub x0: f64,
    /// Its velocity at the switch (per second), clamped by [`Decay::new`].
    pub v0: f64,
    /// The spring's ω, 1/s.
    pub omega: f64,
}

impl Decay {
    /// The decay of offset `x0` moving at `v0` (per second), on a spring of `half_life_s`.
    /// The velocity is clamped into `[−ω·x₀, 0]` (mirrored for x₀ < 0): one pointing away
    /// from zero would grow the offset past its value at the switch, one faster toward zero
    /// than ω·x₀ would overshoot it. Inside that range x(t) goes monotonically to zero.
    pub fn new(x0: f64, v0: f64, half_life_s: f64) -> Self {
        let omega = omega(half_life_s);
        let toward = -omega * x0;
        if !(toward.is_finite() && v0.is_finite()) {
            // A cut (ω infinite) or a value that is not a number: nothing to carry.
            return Self { x0, v0: 0.0, omega };
        }
        let v0 = if x0 >= 0.0 { v0.clamp(toward, 0.0) } else { v0.clamp(0.0, toward) };
        Self { x0, v0, omega }
    }

    /// The offset `t` seconds after the switch (the switch's own value before it).
    pub fn at(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return self.x0;
        }
        if !self.omega.is_finite() {
            return 0.0;
        }
        (self.x0 + (self.v0 + self.omega * self.x0) * t) * (-self.omega * t).exp()
    }
}

/// A manipulator value's offset: translation per axis, rotation per log-map channel (about
/// the new value, so the offset turns with it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValueOffset {
    translation: [Decay; 3],
    rotation: [Decay; 3],
}

fn decays(x0: DVec3, v0: DVec3, half_life_s: f64) -> [Decay; 3] {
    [0, 1, 2].map(|i| Decay::new(x0[i], v0[i], half_life_s))
}

impl ValueOffset {
    /// At a switch from `old` to `new` (their values at the switch), with their values `dt_s`
    /// seconds before (`old_before`, `new_before`) for the velocities.
    pub fn new(
        [old, old_before]: [ManipulatorValue; 2],
        [new, new_before]: [ManipulatorValue; 2],
        dt_s: f64,
        half_life_s: f64,
    ) -> Self {
        let dt = if dt_s > 0.0 { dt_s } else { f64::INFINITY };
        let x0 = old.translation - new.translation;
        let before = old_before.translation - new_before.translation;
        let r0 = to_log(new.rotation, old.rotation);
        let r_before = to_log(new_before.rotation, old_before.rotation);
        Self {
            translation: decays(x0, (x0 - before) / dt, half_life_s),
            rotation: decays(r0, (r0 - r_before) / dt, half_life_s),
        }
    }

    /// `value` (the new source's, `t` seconds after the switch) with the offset applied.
    pub fn apply(&self, t: f64, value: ManipulatorValue) -> ManipulatorValue {
        let at = |d: &[Decay; 3]| DVec3::new(d[0].at(t), d[1].at(t), d[2].at(t));
        ManipulatorValue {
            translation: value.translation + at(&self.translation),
            rotation: from_log(value.rotation, at(&self.rotation)),
        }
    }
}

/// Every manipulator's offset for one switch. Build it once at the switch, then
/// [`Inertialization::apply`] each frame after over the new source's values in place.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Inertialization {
    offsets: Vec<ValueOffset>,
}

impl Inertialization {
    /// The offsets at a switch: the old source's values at the switch and `dt_s` before it,
    /// the new source's the same, one per manipulator slot.
    pub fn begin(
        old: [&[ManipulatorValue]; 2],
        new: [&[ManipulatorValue]; 2],
        dt_s: f64,
        half_life_s: f64,
    ) -> Self {
        let slots = old[0].len().min(old[1].len()).min(new[0].len()).min(new[1].len());
        let offsets = (0..slots)
            .map(|k| {
                ValueOffset::new([old[0][k], old[1][k]], [new[0][k], new[1][k]], dt_s, half_life_s)
            })
            .collect();
        Self { offsets }
    }

    /// Adds the offsets `t` seconds after the switch to the new source's `values`.
    pub fn apply(&self, t: f64, values: &mut [ManipulatorValue]) {
        for (value, offset) in values.iter_mut().zip(&self.offsets) {
            *value = offset.apply(t, *value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_half_life_constant_halves_an_offset_from_rest() {
        let x = OMEGA_HALF_LIFE;
        assert!(((1.0 + x) * (-x).exp() - 0.5).abs() < 1e-15, "{x}");
    }
}
