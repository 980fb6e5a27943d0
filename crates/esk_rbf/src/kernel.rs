//! Radial kernels and the policies that pick their widths.

use alloc::vec;
use alloc::vec::Vec;

use glam::DVec3;
#[cfg(not(feature = "std"))]
use num_traits::Float;
use serde::{Deserialize, Serialize};

/// A radial basis function `φ(r)`, with a per-centre width `d` where the kernel has one.
///
/// Signs follow scipy's `RBFInterpolator` (multiquadric and linear are negated) so that every
/// kernel is conditionally positive definite and a positive smoothing always regularises. The
/// sign and any constant factor do not change the interpolant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum Kernel {
    /// Hardy multiquadric `sqrt(r² + d²)` (the paper's Eq. 2, with `d` not squared).
    #[default]
    Multiquadric,
    /// `1 / sqrt(r² + d²)`.
    InverseMultiquadric,
    /// `1 / (1 + (r/d)²)`.
    InverseQuadratic,
    /// `exp(−(r/d)²)`.
    Gaussian,
    /// `r`: Spatial Keyframing's choice.
    Linear,
    /// `r³`.
    Cubic,
    /// `r² ln r`.
    ThinPlate,
}

impl Kernel {
    /// Every kernel.
    pub const ALL: [Self; 7] = [
        Self::Multiquadric,
        Self::InverseMultiquadric,
        Self::InverseQuadratic,
        Self::Gaussian,
        Self::Linear,
        Self::Cubic,
        Self::ThinPlate,
    ];

    /// Whether the kernel has a width parameter `d`.
    pub fn has_width(self) -> bool {
        matches!(
            self,
            Self::Multiquadric
                | Self::InverseMultiquadric
                | Self::InverseQuadratic
                | Self::Gaussian
        )
    }

    /// `φ(r)` with width `d` (ignored where the kernel has none), in scipy's sign convention.
    #[inline]
    pub fn eval(self, r: f64, d: f64) -> f64 {
        match self {
            Self::Multiquadric => -(r * r + d * d).sqrt(),
            Self::InverseMultiquadric => 1.0 / (r * r + d * d).sqrt(),
            Self::InverseQuadratic => 1.0 / (1.0 + (r / d) * (r / d)),
            Self::Gaussian => (-(r / d) * (r / d)).exp(),
            Self::Linear => -r,
            Self::Cubic => r * r * r,
            Self::ThinPlate if r > 0.0 => r * r * r.ln(),
            Self::ThinPlate => 0.0,
        }
    }

    /// `φ` from the squared distance `r²`, saving a square root where the kernel allows.
    #[inline]
    pub fn eval_squared(self, r_squared: f64, d: f64) -> f64 {
        match self {
            Self::Multiquadric => -(r_squared + d * d).sqrt(),
            Self::InverseMultiquadric => 1.0 / (r_squared + d * d).sqrt(),
            Self::InverseQuadratic => 1.0 / (1.0 + r_squared / (d * d)),
            Self::Gaussian => (-r_squared / (d * d)).exp(),
            Self::ThinPlate if r_squared > 0.0 => 0.5 * r_squared * r_squared.ln(),
            Self::ThinPlate => 0.0,
            Self::Linear | Self::Cubic => self.eval(r_squared.sqrt(), d),
        }
    }

    /// [`Self::eval_squared`] lane by lane, the kernel chosen once for all lanes.
    #[inline(always)]
    pub fn eval_squared_lanes<const N: usize>(self, r_squared: [f64; N], d: f64) -> [f64; N] {
        let d_squared = d * d;
        match self {
            Self::Multiquadric => r_squared.map(|r| -(r + d_squared).sqrt()),
            Self::InverseMultiquadric => r_squared.map(|r| 1.0 / (r + d_squared).sqrt()),
            _ => r_squared.map(|r| self.eval_squared(r, d)),
        }
    }

    /// The exponent `p` with `φ(r/s; d/s) = φ(r; d) / s^p` up to terms the tail absorbs, or
    /// `None` when scaling the argument would change the interpolant: thin-plate picks up an
    /// `r²` term that only an affine tail's side conditions cancel.
    #[cfg(feature = "fit")]
    pub(crate) fn homogeneity(self, affine_tail: bool) -> Option<i32> {
        match self {
            Self::Multiquadric | Self::Linear => Some(1),
            Self::InverseMultiquadric => Some(-1),
            Self::InverseQuadratic | Self::Gaussian => Some(0),
            Self::Cubic => Some(3),
            Self::ThinPlate => affine_tail.then_some(2),
        }
    }
}

/// How each centre's width `d_j` is chosen (for kernels with a width).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum WidthPolicy {
    /// `d_j` = distance from centre j to its nearest other centre (the paper's Eq. 3, unsquared).
    #[default]
    NearestNeighbour,
    /// One width for every centre, in the centres' units.
    Uniform(f64),
    /// The mean of all pairwise centre distances.
    MeanPairwise,
    /// The standard deviation of all pairwise centre distances.
    StdDevPairwise,
}

/// Distance from each centre to its nearest other centre; 0 for a single centre.
pub fn nearest_neighbour_distances(centres: &[DVec3]) -> Vec<f64> {
    centres
        .iter()
        .enumerate()
        .map(|(j, cj)| {
            let nearest = centres
                .iter()
                .enumerate()
                .filter(|&(i, _)| i != j)
                .map(|(_, ci)| ci.distance(*cj))
                .fold(f64::INFINITY, f64::min);
            if nearest.is_finite() { nearest } else { 0.0 }
        })
        .collect()
}

/// The widths `d_j` that `policy` gives for `centres`, in the centres' units.
pub fn widths(policy: WidthPolicy, centres: &[DVec3]) -> Vec<f64> {
    let k = centres.len();
    let pairwise = || {
        let mut distances = Vec::with_capacity(k * k.saturating_sub(1) / 2);
        for (i, ci) in centres.iter().enumerate() {
            distances.extend(centres[i + 1..].iter().map(|cj| ci.distance(*cj)));
        }
        distances
    };
    match policy {
        WidthPolicy::NearestNeighbour => nearest_neighbour_distances(centres),
        WidthPolicy::Uniform(d) => vec![d; k],
        WidthPolicy::MeanPairwise => vec![mean(&pairwise()); k],
        WidthPolicy::StdDevPairwise => {
            let distances = pairwise();
            let m = mean(&distances);
            let variance = distances.iter().map(|x| (x - m) * (x - m)).sum::<f64>()
                / distances.len().max(1) as f64;
            vec![variance.sqrt(); k]
        }
    }
}

fn mean(values: &[f64]) -> f64 {
    if values.is_empty() { 0.0 } else { values.iter().sum::<f64>() / values.len() as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_neighbour_widths_are_unsquared_distances() {
        let centres = [DVec3::ZERO, DVec3::X, DVec3::new(3.0, 0.0, 0.0)];
        assert_eq!(nearest_neighbour_distances(&centres), vec![1.0, 1.0, 2.0]);
    }

    #[test]
    fn squared_distance_form_matches_the_kernel() {
        for kernel in Kernel::ALL {
            for r in [0.0, 1e-3, 0.5, 1.0, 2.7, 40.0] {
                let (a, b) = (kernel.eval(r, 1.3), kernel.eval_squared(r * r, 1.3));
                assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{kernel:?} at {r}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn pairwise_policies() {
        let centres = [DVec3::ZERO, DVec3::X, DVec3::new(3.0, 0.0, 0.0)];
        // Pairwise distances 1, 3, 2: mean 2, population standard deviation sqrt(2/3).
        assert!((widths(WidthPolicy::MeanPairwise, &centres)[0] - 2.0).abs() < 1e-15);
        let sd = widths(WidthPolicy::StdDevPairwise, &centres)[2];
        assert!((sd - (2.0f64 / 3.0).sqrt()).abs() < 1e-15);
    }
}
