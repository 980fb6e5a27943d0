//! Controller keys (DESIGN §5): a layer can be a keyed curve of a controller position over
//! scene time instead of a recorded path, and a recorded path reduces to keys.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// One temporal key of a controller curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerKey {
    /// Scene time in frames.
    pub frame: f64,
    /// Controller position in its set's frame.
    pub position: DVec3,
    /// Hermite only: the tangent in units per frame (`None` = Catmull-Rom's tangent here).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangent: Option<DVec3>,
}

impl ControllerKey {
    /// A key with the curve's automatic tangent.
    pub fn new(frame: f64, position: DVec3) -> Self {
        Self { frame, position, tangent: None }
    }
}

/// How a curve passes between its keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Interpolation {
    /// Straight segments.
    Linear,
    /// Cubic Hermite with Catmull-Rom tangents (non-uniform: neighbour difference over
    /// neighbour time span) wherever a key has no explicit tangent.
    #[default]
    CatmullRom,
}

/// A keyed controller curve, sorted by frame. Before the first and after the last key it
/// holds; with a period it repeats (the key at `first + period` is implied by the first).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyCurve {
    /// The keys, in strictly increasing frames.
    pub keys: Vec<ControllerKey>,
    /// How the curve passes between them.
    pub interpolation: Interpolation,
    /// Cyclic curves repeat every `period` frames, measured from the first key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period: Option<f64>,
}

/// Why a key edit was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyError {
    /// A key index beyond the curve's keys.
    #[error("no key {0}")]
    UnknownKey(usize),
    /// A non-finite frame or position.
    #[error("key frame or position is not finite")]
    NonFinite,
    /// Two keys on one frame.
    #[error("a key already sits at frame {0}")]
    Occupied(f64),
    /// A key outside a cyclic curve's period.
    #[error("frame {frame} is outside the curve's period [{start}, {end})")]
    OutsidePeriod {
        /// The key's frame.
        frame: f64,
        /// The period's first frame.
        start: f64,
        /// The frame after its last.
        end: f64,
    },
}

impl KeyCurve {
    /// A curve through `keys` (sorted here).
    pub fn new(mut keys: Vec<ControllerKey>, interpolation: Interpolation) -> Self {
        keys.sort_by(|a, b| a.frame.total_cmp(&b.frame));
        Self { keys, interpolation, period: None }
    }

    /// The same curve repeating every `period` frames.
    pub fn cyclic(mut self, period: f64) -> Self {
        self.period = Some(period);
        self
    }

    /// The frame of the first key (the curve's start for additive displacement).
    pub fn start_frame(&self) -> f64 {
        self.keys.first().map_or(0.0, |k| k.frame)
    }

    /// Inserts a key keeping the order; returns its index.
    pub fn insert(&mut self, key: ControllerKey) -> Result<usize, KeyError> {
        self.check(&key, None)?;
        let index = self.keys.partition_point(|k| k.frame < key.frame);
        self.keys.insert(index, key);
        Ok(index)
    }

    /// Replaces key `index` (it may move in time); returns its new index.
    pub fn replace(&mut self, index: usize, key: ControllerKey) -> Result<usize, KeyError> {
        if index >= self.keys.len() {
            return Err(KeyError::UnknownKey(index));
        }
        self.check(&key, Some(index))?;
        self.keys.remove(index);
        let new_index = self.keys.partition_point(|k| k.frame < key.frame);
        self.keys.insert(new_index, key);
        Ok(new_index)
    }

    /// Removes key `index`.
    pub fn remove(&mut self, index: usize) -> Result<ControllerKey, KeyError> {
        if index >= self.keys.len() {
            return Err(KeyError::UnknownKey(index));
        }
        Ok(self.keys.remove(index))
    }

    fn check(&self, key: &ControllerKey, ignore: Option<usize>) -> Result<(), KeyError> {
        let tangent_finite = key.tangent.is_none_or(|t| t.is_finite());
        if !key.frame.is_finite() || !key.position.is_finite() || !tangent_finite {
            return Err(KeyError::NonFinite);
        }
        if let Some(period) = self.period {
            let others = self.keys.iter().enumerate().filter(|(i, _)| Some(*i) != ignore);
            let frames = others.map(|(_, k)| k.frame).chain([key.frame]);
            let (start, end) =
                frames.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), f| (a.min(f), b.max(f)));
            if end - start >= period {
                return Err(KeyError::OutsidePeriod {
                    frame: key.frame,
                    start,
                    end: start + period,
                });
            }
        }
        let clash = self.keys.iter().enumerate().any(|(i, k)| {
            Some(i) != ignore && (k.frame - key.frame).abs() < 1e-9 * (1.0 + key.frame.abs())
        });
        if clash { Err(KeyError::Occupied(key.frame)) } else { Ok(()) }
    }

    /// The position at scene frame `frame`.
    pub fn eval(&self, frame: f64) -> DVec3 {
        let keys = &self.keys;
        let (Some(first), Some(last)) = (keys.first(), keys.last()) else {
            return DVec3::ZERO;
        };
        if keys.len() == 1 {
            return first.position;
        }
        match self.period {
            Some(period) if period > 0.0 => {
                let t = first.frame + (frame - first.frame).rem_euclid(period);
                let n = keys.len();
                // Segment i runs from key i to key i+1, the last one wrapping to the first.
                let i = keys.partition_point(|k| k.frame <= t).saturating_sub(1);
                let key_at = |j: isize| -> (f64, DVec3) {
                    let wraps = j.div_euclid(n as isize);
                    let k = &keys[j.rem_euclid(n as isize) as usize];
                    (k.frame + wraps as f64 * period, k.position)
                };
                let i = i as isize;
                let (t0, p0) = key_at(i);
                let (t1, p1) = key_at(i + 1);
                let m0 =
                    self.tangent(i.rem_euclid(n as isize) as usize, key_at(i - 1), key_at(i + 1));
                let m1 =
                    self.tangent((i + 1).rem_euclid(n as isize) as usize, key_at(i), key_at(i + 2));
                self.segment(t, (t0, p0, m0), (t1, p1, m1))
            }
            _ => {
                if frame <= first.frame {
                    return first.position;
                }
                if frame >= last.frame {
                    return last.position;
                }
                let i = keys.partition_point(|k| k.frame <= frame).saturating_sub(1);
                let at = |j: usize| (keys[j].frame, keys[j].position);
                let before = |j: usize| if j == 0 { at(0) } else { at(j - 1) };
                let after = |j: usize| if j + 1 >= keys.len() { at(j) } else { at(j + 1) };
                let m0 = self.tangent(i, before(i), after(i));
                let m1 = self.tangent(i + 1, before(i + 1), after(i + 1));
                self.segment(frame, (at(i).0, at(i).1, m0), (at(i + 1).0, at(i + 1).1, m1))
            }
        }
    }

    /// Tangent (units per frame) at key `index` given its neighbours.
    fn tangent(&self, index: usize, before: (f64, DVec3), after: (f64, DVec3)) -> DVec3 {
        if let Some(t) = self.keys[index].tangent {
            return t;
        }
        let span = after.0 - before.0;
        if span > 0.0 { (after.1 - before.1) / span } else { DVec3::ZERO }
    }

    fn segment(&self, t: f64, a: (f64, DVec3, DVec3), b: (f64, DVec3, DVec3)) -> DVec3 {
        let (t0, p0, m0) = a;
        let (t1, p1, m1) = b;
        let h = t1 - t0;
        if h <= 0.0 {
            return p0;
        }
        let s = ((t - t0) / h).clamp(0.0, 1.0);
        match self.interpolation {
            Interpolation::Linear => p0.lerp(p1, s),
            Interpolation::CatmullRom => {
                let (s2, s3) = (s * s, s * s * s);
                p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
                    + m0 * (h * (s3 - 2.0 * s2 + s))
                    + p1 * (-2.0 * s3 + 3.0 * s2)
                    + m1 * (h * (s3 - s2))
            }
        }
    }
}

/// Reduces a path sampled once per frame (`positions[i]` at frame `start_frame + i`) to a
/// Catmull-Rom key curve within `tolerance` (scene units, max distance over every frame):
/// keys are inserted at the worst frame until within tolerance, then removed greedily while
/// the curve stays within it (DESIGN §6's reducer, on controller paths).
pub fn keys_from_path(
    start_frame: f64,
    positions: &[DVec3],
    tolerance: f64,
    period: Option<f64>,
) -> KeyCurve {
    let n = positions.len();
    let key = |i: usize| ControllerKey::new(start_frame + i as f64, positions[i]);
    let curve_of = |indices: &[usize]| {
        let mut curve =
            KeyCurve::new(indices.iter().map(|&i| key(i)).collect(), Interpolation::CatmullRom);
        curve.period = period;
        curve
    };
    if n == 0 {
        return curve_of(&[]);
    }
    let worst = |indices: &[usize]| -> (usize, f64) {
        let curve = curve_of(indices);
        (0..n)
            .map(|i| (i, curve.eval(start_frame + i as f64).distance(positions[i])))
            .fold((0, 0.0), |best, e| if e.1 > best.1 { e } else { best })
    };
    // A cyclic path's last frame repeats its first; it is not a key of its own.
    let last = if period.is_some() { 0 } else { n - 1 };
    let mut indices: Vec<usize> = if last == 0 { vec![0] } else { vec![0, last] };
    loop {
        let (frame, error) = worst(&indices);
        if error <= tolerance || indices.contains(&frame) {
            break;
        }
        let at = indices.partition_point(|&i| i < frame);
        indices.insert(at, frame);
    }
    // Greedy removal, first and last kept: drop any key whose removal stays within tolerance.
    let mut i = 1;
    while i + usize::from(period.is_none()) < indices.len() {
        let mut fewer = indices.clone();
        fewer.remove(i);
        if worst(&fewer).1 <= tolerance {
            indices = fewer;
        } else {
            i += 1;
        }
    }
    curve_of(&indices)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catmull_rom_passes_through_keys_and_holds_outside() {
        let curve = KeyCurve::new(
            vec![
                ControllerKey::new(0.0, DVec3::ZERO),
                ControllerKey::new(10.0, DVec3::new(1.0, 2.0, 0.0)),
                ControllerKey::new(30.0, DVec3::new(-1.0, 0.0, 4.0)),
            ],
            Interpolation::CatmullRom,
        );
        for k in &curve.keys {
            assert!(curve.eval(k.frame).distance(k.position) < 1e-12);
        }
        assert_eq!(curve.eval(-5.0), DVec3::ZERO);
        assert_eq!(curve.eval(99.0), DVec3::new(-1.0, 0.0, 4.0));
        // Hand-computed midpoint of the first segment: end tangents are zero-span clamps
        // ((p1 - p0) / 10 at key 0) and ((p2 - p0) / 30 at key 1).
        let m0 = DVec3::new(1.0, 2.0, 0.0) / 10.0;
        let m1 = DVec3::new(-1.0, 0.0, 4.0) / 30.0;
        let expected = DVec3::new(1.0, 2.0, 0.0) * 0.5 + (m0 - m1) * (10.0 * 0.125);
        assert!(curve.eval(5.0).distance(expected) < 1e-12);
    }

    #[test]
    fn cyclic_curve_repeats_and_is_smooth_across_the_seam() {
        let curve = KeyCurve::new(
            vec![
                ControllerKey::new(0.0, DVec3::X),
                ControllerKey::new(8.0, DVec3::Y),
                ControllerKey::new(16.0, -DVec3::X),
            ],
            Interpolation::CatmullRom,
        )
        .cyclic(24.0);
        assert!(curve.eval(24.0).distance(DVec3::X) < 1e-12);
        assert!(curve.eval(3.5).distance(curve.eval(27.5)) < 1e-12);
        assert!(curve.eval(3.5).distance(curve.eval(-20.5)) < 1e-12);
        let slope = |t: f64| (curve.eval(t + 1e-4) - curve.eval(t - 1e-4)) / 2e-4;
        assert!(slope(24.0 - 1e-3).distance(slope(24.0 + 1e-3)) < 1e-3);
    }

    #[test]
    fn reduction_meets_the_tolerance_with_few_keys() {
        let positions: Vec<DVec3> = (0..120)
            .map(|i| {
                let t = i as f64 / 120.0 * std::f64::consts::TAU;
                DVec3::new(t.cos(), t.sin(), 0.1 * (2.0 * t).sin())
            })
            .collect();
        // A unit circle over 120 frames: measured 49, 19 and 9 keys at 1 mm, 1 cm and 5 cm.
        let mut previous = usize::MAX;
        for (tolerance, at_most) in [(1e-3, 60), (1e-2, 24), (5e-2, 12)] {
            let curve = keys_from_path(0.0, &positions, tolerance, None);
            for (i, p) in positions.iter().enumerate() {
                assert!(curve.eval(i as f64).distance(*p) <= tolerance);
            }
            assert!(curve.keys.len() <= previous, "key count monotone in the tolerance");
            assert!(curve.keys.len() <= at_most, "{} keys at {tolerance}", curve.keys.len());
            previous = curve.keys.len();
        }
    }

    #[test]
    fn explicit_tangents_make_a_hermite_key() {
        let mut curve = KeyCurve::new(
            vec![ControllerKey::new(0.0, DVec3::ZERO), ControllerKey::new(10.0, DVec3::X)],
            Interpolation::CatmullRom,
        );
        curve.keys[0].tangent = Some(DVec3::Y);
        let slope = (curve.eval(1e-4) - curve.eval(0.0)) / 1e-4;
        assert!(slope.distance(DVec3::Y) < 1e-3, "leaves along its tangent: {slope}");
        assert!(curve.eval(10.0).distance(DVec3::X) < 1e-12);
    }

    #[test]
    fn key_edits_keep_order_and_refuse_bad_keys() {
        let mut curve =
            KeyCurve::new(vec![ControllerKey::new(0.0, DVec3::ZERO)], Interpolation::Linear);
        assert_eq!(curve.insert(ControllerKey::new(10.0, DVec3::X)), Ok(1));
        assert_eq!(curve.insert(ControllerKey::new(5.0, DVec3::Y)), Ok(1));
        assert_eq!(curve.insert(ControllerKey::new(5.0, DVec3::Z)), Err(KeyError::Occupied(5.0)));
        assert_eq!(curve.insert(ControllerKey::new(f64::NAN, DVec3::Z)), Err(KeyError::NonFinite));
        assert_eq!(curve.replace(1, ControllerKey::new(20.0, DVec3::Y)), Ok(2));
        assert_eq!(curve.keys.iter().map(|k| k.frame).collect::<Vec<_>>(), [0.0, 10.0, 20.0]);
        assert!(matches!(curve.remove(7), Err(KeyError::UnknownKey(7))));
    }
}
