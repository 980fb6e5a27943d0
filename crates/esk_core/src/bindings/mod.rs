//! Bindings, device-independent: how an input source (a gamepad stick, a key, the mouse, a
//! script's channel) drives a controller. This module holds the maths every device shares —
//! shaping a raw value, a rate binding's integral, the return on release — as pure functions
//! over plain numbers, so live input and scripted events go through the same code.

use glam::DVec3;
use serde::{Deserialize, Serialize};

mod drive;
mod table;

pub use drive::{Drive, DriveError, Grab, InputEvent, pass_schedule};
pub use table::{
    Axis, Binding, BindingError, BindingTable, ControllerRelease, Device, GAMEPAD_INPUTS,
    MOUSE_INPUTS, Mode, NAMED_KEYS, OnRelease, RestPoint, ScreenAxis, Source, SourceError, Target,
    two_stick_preset,
};

/// How a raw input value (−1…1 for sticks, 0…1 for triggers, 0 or 1 for buttons) becomes a
/// displacement, in character sizes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Shape {
    /// Values within this of zero count as zero; the rest is rescaled to start from zero at
    /// its edge, so there is no jump when the stick leaves it.
    pub dead_zone: f64,
    /// The response curve's exponent on the rescaled magnitude (1: linear; 2: fine near the
    /// centre).
    pub exponent: f64,
    /// Character sizes per unit of shaped input (absolute), or per second at full deflection
    /// (rate): a binding means the same on a 1.8 m humanoid and a 120-unit Fox.
    pub scale: f64,
    /// Flips the sign.
    pub invert: bool,
}

impl Default for Shape {
    fn default() -> Self {
        Self { dead_zone: 0.0, exponent: 1.0, scale: 1.0, invert: false }
    }
}

impl Shape {
    /// The shaped value: 0 inside the dead zone, else sign · ((|v| − dz) / (1 − dz))^exponent
    /// · scale, negated when inverted. A non-finite value reads as 0 (a lost device).
    pub fn apply(&self, value: f64) -> f64 {
        if !value.is_finite() {
            return 0.0;
        }
        let dead = self.dead_zone.clamp(0.0, 0.999);
        let magnitude = value.abs().min(1.0);
        if magnitude <= dead {
            return 0.0;
        }
        let rescaled = (magnitude - dead) / (1.0 - dead);
        // The sign from the value, then the scale (which may be negative) on top.
        let shaped = rescaled.powf(self.exponent.max(1e-3)).copysign(value) * self.scale;
        if self.invert { -shaped } else { shaped }
    }

    /// Why the shape cannot be used, if it cannot: a dead zone outside [0, 1), an exponent
    /// that is not positive, anything not finite.
    pub fn check(&self) -> Result<(), String> {
        if !(self.dead_zone.is_finite() && (0.0..1.0).contains(&self.dead_zone)) {
            return Err(format!("dead zone {} is outside [0, 1)", self.dead_zone));
        }
        if !(self.exponent.is_finite() && self.exponent > 0.0) {
            return Err(format!("exponent {} is not positive", self.exponent));
        }
        if !self.scale.is_finite() {
            return Err(format!("scale {} is not finite", self.scale));
        }
        Ok(())
    }

    /// Whether `value` is inside the dead zone (what a release waits for).
    pub fn is_released(&self, value: f64) -> bool {
        !value.is_finite() || value.abs() <= self.dead_zone.clamp(0.0, 0.999)
    }
}

/// A rate binding's integral: each event's value held until the next.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RateIntegral {
    /// ∫ shaped(value) dt so far, shaped units × seconds.
    pub total: f64,
    /// The shaped value now held and since when (wall seconds).
    held: Option<(f64, f64)>,
}

impl RateIntegral {
    /// The integral up to wall time `t` (seconds), the held value carried on.
    pub fn at(&self, t: f64) -> f64 {
        match self.held {
            Some((value, since)) if t > since => self.total + value * (t - since),
            _ => self.total,
        }
    }

    /// An event at wall time `t`: the held value is integrated up to `t`, then `shaped` is
    /// held. Events going back in time add nothing.
    pub fn event(&mut self, t: f64, shaped: f64) {
        self.total = self.at(t);
        let since = self.held.map_or(t, |(_, since)| since.max(t));
        self.held = Some((shaped, since));
    }
}

/// The share of the distance a return leaves at its duration.
pub const RETURN_WITHIN: f64 = 1e-3;

/// ω·T for a critically damped spring whose remaining share `(1 + ωT)·e^(−ωT)` is
/// [`RETURN_WITHIN`] at time T (Newton's method from 9; the unit test checks it).
const OMEGA_T: f64 = 9.233_413_476_451_586;

/// Where a returning controller is `elapsed` seconds after release: from `from` toward `rest`
/// on a critically damped spring that starts at zero velocity, `x(t) = rest + (from − rest) ·
/// (1 + ωt)·e^(−ωt)`, within [`RETURN_WITHIN`] of the distance at `duration`. The distance to
/// rest never grows. A duration ≤ 0 is there at once.
pub fn spring_return(from: DVec3, rest: DVec3, elapsed: f64, duration: f64) -> DVec3 {
    if duration.is_nan() || duration <= 0.0 || !elapsed.is_finite() {
        return rest;
    }
    // The same spring a bank switch's offset decays on, from rest: the share still to go.
    let remaining = crate::inertialize::Decay { x0: 1.0, v0: 0.0, omega: OMEGA_T / duration };
    rest + (from - rest) * remaining.at(elapsed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spring_constant_leaves_a_thousandth_at_the_duration() {
        let x = OMEGA_T;
        assert!(((1.0 + x) * (-x).exp() - RETURN_WITHIN).abs() < 1e-15, "{x}");
    }
}
