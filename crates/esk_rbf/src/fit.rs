//! Assembling, factoring and solving one interpolation system for all channels at once.

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::{Accum, Mat, MatMut, MatRef, Par};
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::kernel::{Kernel, WidthPolicy, nearest_neighbour_distances, widths};
use crate::rbf::Rbf;

/// The polynomial added to the kernel sum, with the side conditions that make it exact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum Tail {
    /// No polynomial: the paper's Eq. 1 exactly ("faithful").
    None,
    /// A constant, with `Σ w_j = 0`: constants are reproduced exactly.
    Constant,
    /// An affine function on the centres' affine span (rank 0–3), with `Σ w_j = 0` and
    /// `Σ w_j u(m_j) = 0`: constants and linear trends are exact, the far field is linear.
    #[default]
    Affine,
}

/// Everything that decides an interpolant besides the data. Saved with each set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct FitOptions {
    /// The radial kernel; default Hardy multiquadric.
    pub kernel: Kernel,
    /// How per-centre widths are chosen; default nearest other centre.
    pub width: WidthPolicy,
    /// The polynomial tail; default affine.
    pub tail: Tail,
    /// λ ≥ 0 added to the kernel diagonal in the centres' own units (scipy's convention);
    /// 0 interpolates exactly.
    pub smoothing: f64,
}

impl FitOptions {
    /// The paper's Eq. 1–3 as printed: Hardy multiquadric, nearest-neighbour widths, no tail.
    pub fn faithful() -> Self {
        Self { tail: Tail::None, ..Self::default() }
    }
}

/// Reciprocal condition below which the system is refactored with a ridge.
pub const RCOND_RIDGE_THRESHOLD: f64 = 1e-12;
/// The ridge, as a fraction of the mean kernel diagonal.
pub const RIDGE_FRACTION: f64 = 1e-10;
/// Rank threshold of the centres' spread, relative to the largest singular value.
pub const SPAN_RANK_TOLERANCE: f64 = 1e-6;
/// Smallest width, relative to the normalisation scale, so width kernels never divide by zero.
pub const MIN_RELATIVE_WIDTH: f64 = 1e-6;

/// How a fit went: conditioning, fallbacks, and what the tail could use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Number of centres.
    pub centres: usize,
    /// Dimension of the centres' affine span (0–3).
    pub span_rank: usize,
    /// Polynomial columns used (0 without a tail, else 1 + span rank for affine).
    pub tail_columns: usize,
    /// Estimated reciprocal 1-norm condition of the normalised system as first factored.
    pub rcond: f64,
    /// The ridge λ added to the normalised kernel diagonal when `rcond` was below
    /// [`RCOND_RIDGE_THRESHOLD`], and the reciprocal condition after it.
    pub ridge: Option<Ridge>,
    /// The normalisation length (mean nearest-neighbour distance), in the centres' units.
    pub scale: f64,
    /// How many widths were raised to [`MIN_RELATIVE_WIDTH`] × scale (coincident centres).
    pub widths_floored: usize,
}

/// A ridge fallback applied to an ill-conditioned system.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ridge {
    /// λ added to the normalised kernel diagonal.
    pub lambda: f64,
    /// Estimated reciprocal condition after the ridge.
    pub rcond_after: f64,
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// There is nothing to interpolate; callers treat an empty set as inactive.
    #[error("no centres to fit")]
    NoCentres,
    /// The values matrix must have one row per centre.
    #[error("{centres} centres but {rows} rows of values")]
    Shape {
        /// Centres given.
        centres: usize,
        /// Rows of values given.
        rows: usize,
    },
    /// A centre, value or option is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// The value, as the message names it.
        what: String,
    },
    /// An option is out of its valid range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// Even with the ridge the system could not be solved (should not happen for finite input).
    #[error("the interpolation system is singular (rcond {rcond:e}) even with a ridge")]
    Singular {
        /// The reciprocal condition estimate reached.
        rcond: f64,
    },
}

/// Fits an interpolant through `values` (one row per centre, one column per channel) at
/// `centres`, solving all channels with one factorisation.
pub fn try_fit(
    centres: &[DVec3],
    values: MatRef<'_, f64>,
    options: &FitOptions,
) -> Result<(Rbf, FitReport), FitError> {
    validate(centres, values, options)?;
    let k = centres.len();
    let origin = centres.iter().copied().sum::<DVec3>() / k as f64;
    let nn = nearest_neighbour_distances(centres);
    let scale = normalisation_scale(&nn);
    if k == 1 {
        return Ok(constant_fit(centres[0], values, options.kernel, scale));
    }
    let span = affine_span(centres, origin, scale);
    let tail_axes: Vec<DVec3> = match options.tail {
        Tail::Affine => span.iter().map(|axis| *axis / scale).collect(),
        Tail::None | Tail::Constant => Vec::new(),
    };
    let has_constant = options.tail != Tail::None;
    let homogeneity = options.kernel.homogeneity(options.tail == Tail::Affine);
    let kernel_scale = if homogeneity.is_some() { scale } else { 1.0 };
    let mut widths_floored = 0;
    let kernel_widths: Vec<f64> = widths(options.width, centres)
        .into_iter()
        .map(|d| {
            let d = d / kernel_scale;
            let floor = MIN_RELATIVE_WIDTH * scale / kernel_scale;
            if options.kernel.has_width() && d < floor {
                widths_floored += 1;
                floor
            } else {
                d
            }
        })
        .collect();
    let mut rbf = Rbf {
        kernel: options.kernel,
        centres: centres.iter().map(|m| (*m - origin) / kernel_scale).collect(),
        widths: kernel_widths,
        origin,
        inv_kernel_scale: 1.0 / kernel_scale,
        tail_axes,
        has_constant,
        channels: values.ncols(),
        coefficients: Vec::new(),
    };
    // Smoothing is given for the kernel in the centres' units: express it for the scaled kernel.
    let smoothing = options.smoothing / kernel_scale.powi(homogeneity.unwrap_or(0));
    let (solution, rcond, ridge) = rbf.solve(centres, values, smoothing)?;
    rbf.coefficients = solution;
    let report = FitReport {
        centres: k,
        span_rank: span.len(),
        tail_columns: rbf.tail_columns(),
        rcond,
        ridge,
        scale,
        widths_floored,
    };
    Ok((rbf, report))
}

impl Rbf {
    /// Values at many points at once, as one matrix product (what a bake wants):
    /// `out[(i, c)]` is channel `c` at `points[i]`. `scratch` is a caller-owned kernel matrix,
    /// resized on first use; `out` must be `points.len() × channels`.
    ///
    /// # Panics
    /// If `out` has the wrong shape.
    pub fn eval_batch(&self, points: &[DVec3], scratch: &mut Mat<f64>, out: MatMut<'_, f64>) {
        let rows = self.centres.len() + self.tail_columns();
        assert_eq!((out.nrows(), out.ncols()), (points.len(), self.channels), "output shape");
        scratch.resize_with(points.len(), rows, |_, _| 0.0);
        for (i, x) in points.iter().enumerate() {
            let xk = (*x - self.origin) * self.inv_kernel_scale;
            for (j, (centre, width)) in self.centres.iter().zip(&self.widths).enumerate() {
                scratch[(i, j)] = self.kernel.eval_squared(xk.distance_squared(*centre), *width);
            }
            let mut column = self.centres.len();
            if self.has_constant {
                scratch[(i, column)] = 1.0;
                column += 1;
            }
            for axis in &self.tail_axes {
                scratch[(i, column)] = axis.dot(*x - self.origin);
                column += 1;
            }
        }
        let weights = MatRef::from_row_major_slice(&self.coefficients, rows, self.channels);
        matmul(out, Accum::Replace, scratch.as_ref(), weights, 1.0, Par::Seq);
    }

    fn tail_columns(&self) -> usize {
        usize::from(self.has_constant) + self.tail_axes.len()
    }

    /// The polynomial columns `[1, u_1, …]` at `x` (in the centres' units).
    fn tail_row(&self, x: DVec3, row: &mut Vec<f64>) {
        row.clear();
        if self.has_constant {
            row.push(1.0);
        }
        row.extend(self.tail_axes.iter().map(|axis| axis.dot(x - self.origin)));
    }

    fn assemble(&self, centres: &[DVec3], smoothing: f64) -> Mat<f64> {
        let k = self.centres.len();
        let n = k + self.tail_columns();
        let mut a = Mat::<f64>::zeros(n, n);
        for i in 0..k {
            for j in 0..k {
                let r = self.centres[i].distance(self.centres[j]);
                a[(i, j)] = self.kernel.eval(r, self.widths[j]);
            }
            a[(i, i)] += smoothing;
        }
        let mut row = Vec::with_capacity(4);
        for (i, centre) in centres.iter().enumerate() {
            self.tail_row(*centre, &mut row);
            for (col, p) in row.iter().enumerate() {
                a[(i, k + col)] = *p;
                a[(k + col, i)] = *p;
            }
        }
        a
    }

    /// Factors the system (once, or twice with the ridge fallback) and solves every channel.
    fn solve(
        &self,
        centres: &[DVec3],
        values: MatRef<'_, f64>,
        smoothing: f64,
    ) -> Result<(Vec<f64>, f64, Option<Ridge>), FitError> {
        let k = self.centres.len();
        let mut a = self.assemble(centres, smoothing);
        let lu = PartialPivLu::new(a.as_ref());
        let rcond = reciprocal_condition(a.as_ref(), &lu);
        let (lu, rcond_used, ridge) = if rcond < RCOND_RIDGE_THRESHOLD {
            let lambda = RIDGE_FRACTION * kernel_diagonal_scale(a.as_ref(), k);
            for i in 0..k {
                a[(i, i)] += lambda;
            }
            let lu = PartialPivLu::new(a.as_ref());
            let rcond_after = reciprocal_condition(a.as_ref(), &lu);
            (lu, rcond_after, Some(Ridge { lambda, rcond_after }))
        } else {
            (lu, rcond, None)
        };
        let n = a.nrows();
        let mut rhs = Mat::<f64>::zeros(n, values.ncols());
        rhs.as_mut().subrows_mut(0, k).copy_from(values);
        lu.solve_in_place(rhs.as_mut());
        let solution: Vec<f64> = (0..n)
            .flat_map(|i| (0..values.ncols()).map(move |c| (i, c)))
            .map(|ic| rhs[ic])
            .collect();
        if rcond_used == 0.0 || solution.iter().any(|v| !v.is_finite()) {
            return Err(FitError::Singular { rcond: rcond_used });
        }
        Ok((solution, rcond, ridge))
    }
}

fn validate(
    centres: &[DVec3],
    values: MatRef<'_, f64>,
    options: &FitOptions,
) -> Result<(), FitError> {
    if centres.is_empty() {
        return Err(FitError::NoCentres);
    }
    if values.nrows() != centres.len() {
        return Err(FitError::Shape { centres: centres.len(), rows: values.nrows() });
    }
    if let Some(j) = centres.iter().position(|m| !m.is_finite()) {
        return Err(FitError::NonFinite { what: format!("centre {j}") });
    }
    for i in 0..values.nrows() {
        for c in 0..values.ncols() {
            if !values[(i, c)].is_finite() {
                return Err(FitError::NonFinite {
                    what: format!("value of centre {i}, channel {c}"),
                });
            }
        }
    }
    if !(options.smoothing.is_finite() && options.smoothing >= 0.0) {
        return Err(FitError::InvalidOption(format!(
            "smoothing must be finite and ≥ 0, got {}",
            options.smoothing
        )));
    }
    if let WidthPolicy::Uniform(d) = options.width
        && !(d.is_finite() && d > 0.0)
    {
        return Err(FitError::InvalidOption(format!("uniform width must be > 0, got {d}")));
    }
    Ok(())
}

/// Mean nearest-neighbour distance, or 1 when every centre coincides.
fn normalisation_scale(nearest: &[f64]) -> f64 {
    let mean = nearest.iter().sum::<f64>() / nearest.len() as f64;
    if mean > 0.0 && mean.is_finite() { mean } else { 1.0 }
}

/// A single centre is a constant in every mode.
fn constant_fit(
    centre: DVec3,
    values: MatRef<'_, f64>,
    kernel: Kernel,
    scale: f64,
) -> (Rbf, FitReport) {
    let channels = values.ncols();
    let rbf = Rbf {
        kernel,
        centres: Vec::new(),
        widths: Vec::new(),
        origin: centre,
        inv_kernel_scale: 1.0,
        tail_axes: Vec::new(),
        has_constant: true,
        channels,
        coefficients: (0..channels).map(|c| values[(0, c)]).collect(),
    };
    let report = FitReport {
        centres: 1,
        span_rank: 0,
        tail_columns: 1,
        rcond: 1.0,
        ridge: None,
        scale,
        widths_floored: 0,
    };
    (rbf, report)
}

/// Orthonormal axes of the centres' affine span, from an SVD of the centred centres.
fn affine_span(centres: &[DVec3], origin: DVec3, scale: f64) -> Vec<DVec3> {
    let centred = Mat::<f64>::from_fn(centres.len(), 3, |i, j| (centres[i] - origin)[j] / scale);
    let Ok(svd) = centred.thin_svd() else {
        return Vec::new();
    };
    let s = svd.S().column_vector();
    let v = svd.V();
    let mut order: Vec<usize> = (0..s.nrows()).collect();
    order.sort_by(|&a, &b| s[b].total_cmp(&s[a]));
    let largest = order.first().map_or(0.0, |&i| s[i]);
    order
        .into_iter()
        .filter(|&i| largest > 0.0 && s[i] > SPAN_RANK_TOLERANCE * largest)
        .map(|i| DVec3::new(v[(0, i)], v[(1, i)], v[(2, i)]))
        .collect()
}

/// Mean |kernel diagonal|, or mean |kernel entry| for kernels that vanish at 0.
fn kernel_diagonal_scale(a: MatRef<'_, f64>, k: usize) -> f64 {
    let diagonal = (0..k).map(|i| a[(i, i)].abs()).sum::<f64>() / k as f64;
    if diagonal > 0.0 {
        return diagonal;
    }
    let entries = (0..k).flat_map(|i| (0..k).map(move |j| (i, j))).map(|ij| a[ij].abs());
    let mean = entries.sum::<f64>() / (k * k) as f64;
    if mean > 0.0 { mean } else { 1.0 }
}

/// Hager–Higham estimate of `1 / (‖A‖₁ ‖A⁻¹‖₁)` from the LU factors; 0 when singular.
fn reciprocal_condition(a: MatRef<'_, f64>, lu: &PartialPivLu<f64>) -> f64 {
    let n = a.nrows();
    let u = lu.U();
    if (0..n).any(|i| !(u[(i, i)].is_finite() && u[(i, i)] != 0.0)) {
        return 0.0;
    }
    let norm_a = (0..n).map(|j| (0..n).map(|i| a[(i, j)].abs()).sum::<f64>()).fold(0.0, f64::max);
    let inverse_norm = inverse_one_norm(lu, n);
    let rcond = 1.0 / (norm_a * inverse_norm);
    if rcond.is_finite() { rcond } else { 0.0 }
}

fn inverse_one_norm(lu: &PartialPivLu<f64>, n: usize) -> f64 {
    let one_norm = |x: &Mat<f64>| (0..n).map(|i| x[(i, 0)].abs()).sum::<f64>();
    let mut x = Mat::<f64>::from_fn(n, 1, |_, _| 1.0 / n as f64);
    let mut estimate = 0.0;
    for _ in 0..5 {
        let mut y = x.clone();
        lu.solve_in_place(y.as_mut());
        estimate = one_norm(&y);
        let mut z = Mat::<f64>::from_fn(n, 1, |i, _| if y[(i, 0)] >= 0.0 { 1.0 } else { -1.0 });
        lu.solve_transpose_in_place(z.as_mut());
        let (j, z_max) = (0..n)
            .map(|i| (i, z[(i, 0)].abs()))
            .fold((0, 0.0), |best, c| if c.1 > best.1 { c } else { best });
        let ztx: f64 = (0..n).map(|i| z[(i, 0)] * x[(i, 0)]).sum();
        if z_max <= ztx {
            break;
        }
        x = Mat::<f64>::from_fn(n, 1, |i, _| if i == j { 1.0 } else { 0.0 });
    }
    // Higham's extra test vector guards against the estimator's known blind spots.
    let denominator = (n.max(2) - 1) as f64;
    let mut alternating = Mat::<f64>::from_fn(n, 1, |i, _| {
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        sign * (1.0 + i as f64 / denominator)
    });
    lu.solve_in_place(alternating.as_mut());
    estimate.max(2.0 * one_norm(&alternating) / (3.0 * n as f64))
}
