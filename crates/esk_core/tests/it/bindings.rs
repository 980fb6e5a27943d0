//! The binding maths, by hand: shaping (dead zone, exponent, scale, invert), a rate binding's
//! held-value integral, and the release spring that never overshoots.

use esk_core::bindings::{RETURN_WITHIN, RateIntegral, Shape, spring_return};
use glam::DVec3;

#[test]
fn shaping_rescales_past_the_dead_zone_curves_and_scales() {
    let shape = Shape { dead_zone: 0.1, exponent: 2.0, scale: 0.5, invert: false };
    // 0.55: (0.55 − 0.1) / 0.9 = 0.5, squared 0.25, × 0.5 = 0.125.
    assert!((shape.apply(0.55) - 0.125).abs() < 1e-15);
    assert!((shape.apply(-0.55) + 0.125).abs() < 1e-15);
    assert!((Shape { invert: true, ..shape }.apply(-0.55) - 0.125).abs() < 1e-15);
    assert!(shape.apply(0.05).abs() < 1e-300, "inside the dead zone: exactly 0");
    assert!(shape.apply(0.1000001) < 1e-12, "no jump at its edge");
    assert!((shape.apply(1.5) - 0.5).abs() < 1e-15, "past full deflection: full");
    assert!(shape.apply(f64::NAN).abs() < 1e-300, "a lost device reads as rest");
    assert!(shape.is_released(0.1) && !shape.is_released(0.11) && shape.is_released(f64::NAN));
    // A negative scale flips the direction as invert does.
    let backwards = Shape { scale: -0.5, ..shape };
    assert!((backwards.apply(0.55) + 0.125).abs() < 1e-15);
    assert!((backwards.apply(-0.55) - 0.125).abs() < 1e-15);
}

#[test]
fn a_rate_integral_holds_each_value_until_the_next_event() {
    let mut rate = RateIntegral::default();
    rate.event(0.0, 0.5);
    rate.event(1.0, -0.25);
    assert!((rate.at(3.0) - 0.0).abs() < 1e-15, "0.5 × 1 s − 0.25 × 2 s");
    assert!((rate.at(1.5) - 0.375).abs() < 1e-15);
    // An event from the past adds nothing and holds its value from the latest time on.
    rate.event(0.5, 1.0);
    assert!((rate.at(1.0) - 0.5).abs() < 1e-15);
    assert!((rate.at(2.0) - 1.5).abs() < 1e-15);
}

#[test]
fn the_release_spring_starts_still_never_overshoots_and_arrives_by_its_duration() {
    let (from, rest) = (DVec3::new(0.3, 1.2, -0.4), DVec3::new(0.0, 1.0, 0.0));
    let distance = from.distance(rest);
    let duration = 0.8;
    assert_eq!(spring_return(from, rest, 0.0, duration), from);
    // Zero velocity at release: the first millisecond moves it by ~ω²t²/2 of the way.
    let early = spring_return(from, rest, 1e-3, duration).distance(from);
    assert!(early < 1e-3 * distance, "{early}");
    let mut previous = distance;
    for k in 1..=400 {
        let at = spring_return(from, rest, 2.0 * duration * k as f64 / 400.0, duration);
        let d = at.distance(rest);
        assert!(d <= previous + 1e-15, "the distance grew at step {k}: {d} > {previous}");
        // Along the line to rest, never past it.
        assert!((at - rest).dot(from - rest) >= 0.0);
        previous = d;
    }
    let end = spring_return(from, rest, duration, duration).distance(rest);
    assert!(end <= RETURN_WITHIN * distance + 1e-15, "{end} of {distance}");
    assert_eq!(spring_return(from, rest, 0.1, 0.0), rest, "no duration: there at once");
    assert_eq!(spring_return(from, rest, f64::NAN, duration), rest);
}
