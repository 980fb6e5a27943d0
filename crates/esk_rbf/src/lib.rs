//! Scattered-data interpolation with radial basis functions (DESIGN §2).
//!
//! `f_c(x) = Σ_j w_jc φ_j(‖x − m_j‖) + p_c(x)`: one system per set of centres, assembled in
//! normalised coordinates, factored once by LU with partial pivoting (the Hardy widths make it
//! unsymmetric), and solved for every channel as one multi-column right-hand side. Evaluation
//! writes into a caller-owned buffer and allocates nothing. Nothing here knows about animation.
//!
//! ```
//! use esk_rbf::{try_fit, FitOptions};
//! use glam::DVec3;
//! let centres = [DVec3::ZERO, DVec3::X];
//! let values = faer::mat![[0.0], [1.0]];
//! let (rbf, _report) = try_fit(&centres, values.as_ref(), &FitOptions::default()).unwrap();
//! let mut out = [0.0];
//! rbf.eval_into(DVec3::new(0.25, 0.0, 0.0), &mut out);
//! assert!((out[0] - 0.25).abs() < 1e-12); // two centres with the affine tail: exactly linear
//! ```

#![warn(missing_docs)]
// Evaluation builds without std and without the solver (the runtime's `no_std` player): turn
// off the default features `std` and `fit`. Maths then come from libm through
// `num_traits::Float`; with std they are std's, bit for bit.
#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

#[cfg(feature = "fit")]
mod fit;
mod kernel;
mod rbf;

#[cfg(feature = "fit")]
pub use faer;
#[cfg(feature = "fit")]
pub use fit::{
    FitError, FitOptions, FitReport, MIN_RELATIVE_WIDTH, RCOND_RIDGE_THRESHOLD, RIDGE_FRACTION,
    Ridge, SPAN_RANK_TOLERANCE, Tail, try_fit,
};
pub use kernel::{Kernel, WidthPolicy, nearest_neighbour_distances, widths};
pub use rbf::{Rbf, RbfData, RbfDataError};
