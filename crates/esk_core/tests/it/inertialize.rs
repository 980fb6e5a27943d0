//! Inertialization by hand: one channel against the closed form of the critically damped
//! spring, the clamped start velocity, the offset never past its value at the switch, and a
//! manipulator's switch continuous in position and velocity.

use esk_core::ManipulatorValue;
use esk_core::inertialize::{Decay, Inertialization, ValueOffset, omega};
use glam::{DQuat, DVec3};
use proptest::prelude::*;

/// ω·T of a critically damped spring from rest that leaves `share` of its offset at T: the
/// root of `(1 + x)·e^(−x) = share`, by bisection.
pub(crate) fn spring_omega_t(share: f64) -> f64 {
    let (mut lo, mut hi) = (0.0_f64, 50.0_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (1.0 + mid) * (-mid).exp() > share { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// ω for half-life h.
fn omega_by_hand(h: f64) -> f64 {
    spring_omega_t(0.5) / h
}

/// The spring's closed form, written out.
fn closed_form(x0: f64, v0: f64, w: f64, t: f64) -> f64 {
    (x0 + (v0 + w * x0) * t) * (-w * t).exp()
}

#[test]
fn one_channel_follows_the_closed_form_with_its_velocity_clamped() {
    let h = 0.15;
    let w = omega_by_hand(h);
    assert!((omega(h) - w).abs() < 1e-9 * w);
    // Toward zero, slower than ω·x₀: kept as it is.
    let d = Decay::new(0.3, -1.0, h);
    assert!((d.v0 + 1.0).abs() < 1e-15);
    // Away from zero: clamped to 0. Faster toward zero than ω·x₀: clamped to −ω·x₀.
    assert!(Decay::new(0.3, 2.0, h).v0.abs() < 1e-300);
    assert!((Decay::new(0.3, -50.0, h).v0 + w * 0.3).abs() < 1e-9);
    assert!(Decay::new(-0.3, -2.0, h).v0.abs() < 1e-300, "mirrored below zero");
    for (x0, v0, kept) in [(0.3, -1.0, -1.0), (0.3, 2.0, 0.0), (-0.2, 0.5, 0.5), (1.0, 0.0, 0.0)] {
        let d = Decay::new(x0, v0, h);
        for k in 0..=300 {
            let t = k as f64 * 0.005;
            let expected = closed_form(x0, kept, w, t);
            assert!((d.at(t) - expected).abs() < 1e-12, "x0 {x0} v0 {v0} t {t}");
        }
    }
    // A half-life halves an offset from rest.
    assert!((Decay::new(0.8, 0.0, h).at(h) - 0.4).abs() < 1e-12);
    // No blend: gone at once, a zero offset too (ω·x₀ would be ∞·0), and no panic on NaN.
    assert!(Decay::new(0.8, 0.0, 0.0).at(1e-9).abs() < 1e-300);
    assert!(Decay::new(0.0, 3.0, 0.0).at(1e-9).abs() < 1e-300);
    assert!(Decay::new(f64::NAN, 3.0, h).v0.abs() < 1e-300);
}

proptest! {
    #[test]
    fn the_offset_never_grows_past_its_value_at_the_switch(
        x0 in -2.0..2.0f64, v0 in -100.0..100.0f64, h in 0.01..1.0f64,
    ) {
        let d = Decay::new(x0, v0, h);
        let mut previous = x0.abs();
        for k in 0..=400 {
            let x = d.at(k as f64 * h / 50.0);
            prop_assert!(x.abs() <= x0.abs() + 1e-15, "{x} past {x0}");
            prop_assert!(x.abs() <= previous + 1e-15, "grew at step {k}");
            prop_assert!(x * x0 >= 0.0, "crossed zero");
            previous = x.abs();
        }
    }
}

/// How far apart two rotations are as unit quaternions (either sign).
fn apart(a: DQuat, b: DQuat) -> f64 {
    (a - b).length().min((a + b).length())
}

fn value(t: f64, speed: f64) -> ManipulatorValue {
    ManipulatorValue {
        translation: DVec3::new(0.2 * t, 0.1 * (3.0 * t).sin(), -0.05),
        rotation: DQuat::from_rotation_y(speed * t) * DQuat::from_rotation_x(0.3 * t),
    }
}

#[test]
fn a_switch_is_continuous_in_position_and_velocity_and_ends_on_the_new_source() {
    // The old source turns at 1 rad/s, the new at −0.5; both translate. A switch at t = 1.
    let dt = 1e-4;
    let old = |t: f64| value(t, 1.0);
    let new = |t: f64| {
        let v = value(t, -0.5);
        ManipulatorValue { translation: v.translation + DVec3::new(0.05, 0.0, 0.02), ..v }
    };
    let offset = ValueOffset::new([old(1.0), old(1.0 - dt)], [new(1.0), new(1.0 - dt)], dt, 0.15);
    let out = |s: f64| offset.apply(s, new(1.0 + s));
    // At the switch: the old pose.
    assert!(out(0.0).translation.distance(old(1.0).translation) < 1e-12);
    assert!(apart(out(0.0).rotation, old(1.0).rotation) < 1e-12);
    // Just after: the old velocity (the start velocity is inside the clamp here).
    let velocity = (out(dt).translation - out(0.0).translation) / dt;
    let old_velocity = (old(1.0 + dt).translation - old(1.0).translation) / dt;
    assert!(velocity.distance(old_velocity) < 1e-3, "{velocity} vs {old_velocity}");
    // Long after: the new source.
    assert!(out(3.0).translation.distance(new(4.0).translation) < 1e-9);
    assert!(apart(out(3.0).rotation, new(4.0).rotation) < 1e-9);

    // Over a whole pose: the same per slot, in place.
    let (olds, news) = ([old(1.0), old(2.0)], [new(1.0), new(2.0)]);
    let befores = ([old(1.0 - dt), old(2.0 - dt)], [new(1.0 - dt), new(2.0 - dt)]);
    let all = Inertialization::begin([&olds, &befores.0], [&news, &befores.1], dt, 0.15);
    let mut values = news;
    all.apply(0.0, &mut values);
    for (got, want) in values.iter().zip(&olds) {
        assert!(got.translation.distance(want.translation) < 1e-12);
    }
}
