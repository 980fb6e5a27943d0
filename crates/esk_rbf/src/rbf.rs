//! A fitted interpolant and its evaluation, and the same as plain data: what a file stores and
//! a runtime evaluates. Needs no std and no linear algebra.

use alloc::format;
use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::kernel::Kernel;

/// A fitted interpolant: evaluates every channel at a point with no allocation.
#[derive(Debug, Clone)]
pub struct Rbf {
    pub(crate) kernel: Kernel,
    /// Centres in kernel coordinates: `(m − origin) / kernel_scale`.
    pub(crate) centres: Vec<DVec3>,
    /// Widths in kernel coordinates.
    pub(crate) widths: Vec<f64>,
    pub(crate) origin: DVec3,
    pub(crate) inv_kernel_scale: f64,
    /// Tail axes scaled by `1 / scale`, so `u_a(x) = axes[a] · (x − origin)`.
    pub(crate) tail_axes: Vec<DVec3>,
    pub(crate) has_constant: bool,
    pub(crate) channels: usize,
    /// Row-major `(centres + tail columns) × channels`: kernel weights, then tail coefficients.
    pub(crate) coefficients: Vec<f64>,
}

impl Rbf {
    /// Number of output channels.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Number of centres carrying a kernel (0 for a single-centre constant fit).
    pub fn centres(&self) -> usize {
        self.centres.len()
    }

    /// Writes every channel's value at `x` into `out` (length [`Self::channels`]), allocating
    /// nothing.
    ///
    /// # Panics
    /// If `out` is shorter than the channel count.
    pub fn eval_into(&self, x: DVec3, out: &mut [f64]) {
        let c = self.channels;
        let out = &mut out[..c];
        out.fill(0.0);
        let xk = (x - self.origin) * self.inv_kernel_scale;
        let mut rows = self.coefficients.chunks_exact(c);
        for ((centre, width), row) in self.centres.iter().zip(&self.widths).zip(&mut rows) {
            axpy(out, self.kernel.eval_squared(xk.distance_squared(*centre), *width), row);
        }
        if self.has_constant {
            let row = rows.next().expect("a constant row");
            out.iter_mut().zip(row).for_each(|(o, r)| *o += r);
        }
        let offset = x - self.origin;
        for (axis, row) in self.tail_axes.iter().zip(rows) {
            axpy(out, axis.dot(offset), row);
        }
    }

    /// [`Self::eval_into`] at `N` points at once, lane `i` of every output channel for
    /// `x[i]`: the same arithmetic in the same order, so each lane equals `eval_into` at its
    /// point bit for bit, with the work laid out for SIMD (one kernel per centre for all lanes).
    ///
    /// # Panics
    /// If `out` is shorter than the channel count.
    #[inline(always)]
    pub fn eval_lanes_into<const N: usize>(&self, x: [DVec3; N], out: &mut [[f64; N]]) {
        let c = self.channels;
        let out = &mut out[..c];
        out.fill([0.0; N]);
        let xk = x.map(|x| (x - self.origin) * self.inv_kernel_scale);
        let mut rows = self.coefficients.chunks_exact(c);
        for ((centre, width), row) in self.centres.iter().zip(&self.widths).zip(&mut rows) {
            let r_squared = xk.map(|xk| xk.distance_squared(*centre));
            let phi = self.kernel.eval_squared_lanes(r_squared, *width);
            axpy_lanes(out, phi, row);
        }
        if self.has_constant {
            let row = rows.next().expect("a constant row");
            out.iter_mut().zip(row).for_each(|(o, r)| o.iter_mut().for_each(|o| *o += r));
        }
        let offset = x.map(|x| x - self.origin);
        for (axis, row) in self.tail_axes.iter().zip(rows) {
            axpy_lanes(out, offset.map(|o| axis.dot(o)), row);
        }
    }

    /// Convenience for tests and tools: the values at `x` in a new vector.
    pub fn eval(&self, x: DVec3) -> Vec<f64> {
        let mut out = vec![0.0; self.channels];
        self.eval_into(x, &mut out);
        out
    }
}

#[inline]
fn axpy(out: &mut [f64], a: f64, x: &[f64]) {
    for (o, xi) in out.iter_mut().zip(x) {
        *o += a * xi;
    }
}

#[inline(always)]
fn axpy_lanes<const N: usize>(out: &mut [[f64; N]], a: [f64; N], x: &[f64]) {
    for (o, xi) in out.iter_mut().zip(x) {
        for (o, a) in o.iter_mut().zip(a) {
            *o += a * xi;
        }
    }
}

/// A fitted interpolant as plain data: what a file stores and a runtime evaluates
/// (`docs/runtime/`). At `x`, channel `c` is
/// `Σ_i φ(|(x − origin)·s − centres[i]|; widths[i])·w[i][c] + [constant] w[k][c] +
/// Σ_a (tail_axes[a]·(x − origin))·w[k + constant + a][c]`, with `s = inv_kernel_scale` and
/// `w` the rows of `coefficients` (`channels` to a row): kernel weights, then the constant,
/// then one row per tail axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RbfData {
    /// The kernel `φ`, in [`Kernel::eval`]'s sign convention.
    pub kernel: Kernel,
    /// The centres' mean, in the set frame.
    pub origin: DVec3,
    /// One over the scale that maps the set frame into kernel coordinates.
    pub inv_kernel_scale: f64,
    /// Centres in kernel coordinates, `(marker − origin) · inv_kernel_scale`.
    pub centres: Vec<DVec3>,
    /// Each centre's width in kernel coordinates (kernels without one ignore it).
    pub widths: Vec<f64>,
    /// Tail axes, each already divided by the scale: `u_a(x) = tail_axes[a] · (x − origin)`.
    pub tail_axes: Vec<DVec3>,
    /// Whether the tail has a constant term.
    pub has_constant: bool,
    /// Output channels.
    pub channels: usize,
    /// Row-major `(centres + constant + tail axes) × channels`.
    pub coefficients: Vec<f64>,
}

/// Interpolant data that does not fit together, naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {problem}")]
pub struct RbfDataError {
    /// The field, as [`RbfData`] names it.
    pub field: &'static str,
    /// What is wrong with it.
    pub problem: String,
}

impl Rbf {
    /// The interpolant as data (exactly: [`Rbf::from_data`] gives it back bit for bit).
    pub fn data(&self) -> RbfData {
        RbfData {
            kernel: self.kernel,
            origin: self.origin,
            inv_kernel_scale: self.inv_kernel_scale,
            centres: self.centres.clone(),
            widths: self.widths.clone(),
            tail_axes: self.tail_axes.clone(),
            has_constant: self.has_constant,
            channels: self.channels,
            coefficients: self.coefficients.clone(),
        }
    }

    /// An interpolant from data a file held, after checking that its sizes agree and every
    /// number is finite (widths ≥ 0, the scale > 0, at most three tail axes).
    pub fn from_data(data: RbfData) -> Result<Self, RbfDataError> {
        let bad = |field, problem: String| Err(RbfDataError { field, problem });
        let finite3 = |v: &[DVec3]| v.iter().all(|p| p.is_finite());
        if !(data.inv_kernel_scale.is_finite() && data.inv_kernel_scale > 0.0) {
            return bad(
                "inv_kernel_scale",
                format!("{} is not finite and > 0", data.inv_kernel_scale),
            );
        }
        if !data.origin.is_finite() {
            return bad("origin", "is not finite".into());
        }
        if !finite3(&data.centres) {
            return bad("centres", "a centre is not finite".into());
        }
        if data.widths.len() != data.centres.len() {
            let problem =
                format!("{} widths for {} centres", data.widths.len(), data.centres.len());
            return bad("widths", problem);
        }
        if data.widths.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return bad("widths", "a width is not finite and ≥ 0".into());
        }
        if data.tail_axes.len() > 3 || !finite3(&data.tail_axes) {
            return bad("tail_axes", "more than three axes, or one not finite".into());
        }
        let rows = data.centres.len() + usize::from(data.has_constant) + data.tail_axes.len();
        // Checked: a file may claim any channel count.
        if data.channels == 0 || rows.checked_mul(data.channels) != Some(data.coefficients.len()) {
            let problem = format!(
                "{} coefficients for {rows} rows of {} channels",
                data.coefficients.len(),
                data.channels
            );
            return bad("coefficients", problem);
        }
        if data.coefficients.iter().any(|c| !c.is_finite()) {
            return bad("coefficients", "a coefficient is not finite".into());
        }
        Ok(Self {
            kernel: data.kernel,
            centres: data.centres,
            widths: data.widths,
            origin: data.origin,
            inv_kernel_scale: data.inv_kernel_scale,
            tail_axes: data.tail_axes,
            has_constant: data.has_constant,
            channels: data.channels,
            coefficients: data.coefficients,
        })
    }
}
