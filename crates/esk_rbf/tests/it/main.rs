//! Integration tests of esk_rbf: the figures DESIGN §2 states, the scipy oracle on real pose
//! data, and the interpolation property.

#[path = "../../../../support/testdata.rs"]
#[allow(dead_code)] // shared helpers; this crate needs only the data folder
mod testdata;

mod data;
mod figures;
mod oracle;
mod properties;

use esk_rbf::{FitOptions, Rbf, try_fit};
use glam::DVec3;

/// Fits one channel on points along x.
pub fn fit_1d(xs: &[f64], values: &[f64], options: &FitOptions) -> Rbf {
    let centres: Vec<DVec3> = xs.iter().map(|&x| DVec3::new(x, 0.0, 0.0)).collect();
    fit_points(&centres, values, options)
}

/// Fits one channel at arbitrary centres.
pub fn fit_points(centres: &[DVec3], values: &[f64], options: &FitOptions) -> Rbf {
    let values = faer::Mat::from_fn(values.len(), 1, |i, _| values[i]);
    try_fit(centres, values.as_ref(), options).expect("fit").0
}

pub fn at(rbf: &Rbf, x: DVec3) -> f64 {
    rbf.eval(x)[0]
}
