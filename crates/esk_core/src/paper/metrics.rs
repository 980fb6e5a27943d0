//! Error metrics (DESIGN §6): the paper's MAPE (Eq. 9–10) with skipped-sample counts, and the
//! measures that do not blow up near zero: range-normalised MAE, RMSE, geodesic angle.

use std::f64::consts::PI;

use esk_rig::rotation_angle_between;
use glam::DQuat;

/// A MAPE figure and how many samples it skipped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mape {
    /// Percent.
    pub percent: f64,
    /// Samples used.
    pub samples: usize,
    /// Samples skipped because |O| < 1e-6 × range(O) (position MAPE only).
    pub skipped: usize,
}

/// max − min of `values` (0 when empty).
pub fn range(values: &[f64]) -> f64 {
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    if hi >= lo { hi - lo } else { 0.0 }
}

/// Eq. 9, position channels: `100/n Σ |(O − I) / O|`, skipping |O| < 1e-6 × range(O).
pub fn position_mape(original: &[f64], imitation: &[f64]) -> Mape {
    let floor = 1e-6 * range(original);
    let (mut sum, mut samples, mut skipped) = (0.0, 0, 0);
    for (o, i) in original.iter().zip(imitation) {
        if o.abs() < floor || *o == 0.0 {
            skipped += 1;
            continue;
        }
        sum += ((o - i) / o).abs();
        samples += 1;
    }
    let percent = if samples > 0 { 100.0 * sum / samples as f64 } else { 0.0 };
    Mape { percent, samples, skipped }
}

/// The difference `a − b` wrapped to (−π, π].
pub fn wrap_angle(difference: f64) -> f64 {
    let wrapped = (difference + PI).rem_euclid(2.0 * PI) - PI;
    if wrapped <= -PI { wrapped + 2.0 * PI } else { wrapped }
}

/// Eq. 10, angle channels (radians, Euler-filtered): `100/n Σ |O − I| / RAL`, differences
/// wrapped to (−π, π].
pub fn angle_mape(original: &[f64], imitation: &[f64], ral: f64) -> Mape {
    let n = original.len().min(imitation.len());
    let sum: f64 = original.iter().zip(imitation).map(|(o, i)| wrap_angle(o - i).abs() / ral).sum();
    Mape { percent: if n > 0 { 100.0 * sum / n as f64 } else { 0.0 }, samples: n, skipped: 0 }
}

/// The paper's range of allowed limits per body part (DESIGN §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyPart {
    /// Spine joints: limit π/3.
    Spine,
    /// Neck and head: limit π/2.
    Head,
    /// Limbs and tail.
    Limb,
}

impl BodyPart {
    /// RAL in radians: π/3 spine, π/2 head, π limbs and tail.
    pub fn ral(self) -> f64 {
        match self {
            BodyPart::Spine => PI / 3.0,
            BodyPart::Head => PI / 2.0,
            BodyPart::Limb => PI,
        }
    }

    /// A guess from a joint or manipulator name.
    pub fn from_name(name: &str) -> Self {
        let name = name.to_ascii_lowercase();
        if ["head", "neck", "jaw"].iter().any(|k| name.contains(k)) {
            BodyPart::Head
        } else if ["spine", "chest", "back", "pelvis", "hips", "abdomen", "thorax"]
            .iter()
            .any(|k| name.contains(k))
        {
            BodyPart::Spine
        } else {
            BodyPart::Limb
        }
    }
}

/// Mean |O − I| over the range of O (0 for a constant original).
pub fn range_normalised_mae(original: &[f64], imitation: &[f64]) -> f64 {
    let r = range(original);
    let n = original.len().min(imitation.len());
    if n == 0 || r == 0.0 {
        return 0.0;
    }
    original.iter().zip(imitation).map(|(o, i)| (o - i).abs()).sum::<f64>() / (n as f64 * r)
}

/// Root mean square of O − I.
pub fn rmse(original: &[f64], imitation: &[f64]) -> f64 {
    let n = original.len().min(imitation.len());
    if n == 0 {
        return 0.0;
    }
    (original.iter().zip(imitation).map(|(o, i)| (o - i).powi(2)).sum::<f64>() / n as f64).sqrt()
}

/// Mean and largest geodesic angle between rotation sequences, degrees.
pub fn geodesic_deg(original: &[DQuat], imitation: &[DQuat]) -> (f64, f64) {
    let angles: Vec<f64> = original
        .iter()
        .zip(imitation)
        .map(|(o, i)| rotation_angle_between(*o, *i).to_degrees())
        .collect();
    let mean =
        if angles.is_empty() { 0.0 } else { angles.iter().sum::<f64>() / angles.len() as f64 };
    (mean, angles.iter().copied().fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mape_by_hand() {
        // |1−1.1|/1 = 0.1, |−2−(−1.8)|/2 = 0.1, 0 is skipped: 10 % over 2 samples.
        let m = position_mape(&[1.0, -2.0, 0.0], &[1.1, -1.8, 5.0]);
        assert!((m.percent - 10.0).abs() < 1e-12);
        assert_eq!((m.samples, m.skipped), (2, 1));
        // 350° vs 10°: a 20° difference once wrapped, over RAL π: 20/180 = 11.1 %.
        let a = angle_mape(&[350f64.to_radians()], &[10f64.to_radians()], PI);
        assert!((a.percent - 100.0 * 20.0 / 180.0).abs() < 1e-9);
        assert!((wrap_angle(PI) - PI).abs() < 1e-15 && (wrap_angle(-PI) - PI).abs() < 1e-15);
    }

    #[test]
    fn mae_rmse_and_geodesic_by_hand() {
        let o = [0.0, 1.0, 2.0, 4.0];
        let i = [1.0, 1.0, 2.0, 2.0];
        assert!((range_normalised_mae(&o, &i) - 3.0 / (4.0 * 4.0)).abs() < 1e-15);
        assert!((rmse(&o, &i) - (5.0f64 / 4.0).sqrt()).abs() < 1e-15);
        let q = [DQuat::IDENTITY, DQuat::from_rotation_z(0.5)];
        let (mean, max) =
            geodesic_deg(&q, &[DQuat::from_rotation_x(0.2), DQuat::from_rotation_z(0.5)]);
        assert!((max - 0.2f64.to_degrees()).abs() < 1e-9 && (mean - max / 2.0).abs() < 1e-9);
    }
}
