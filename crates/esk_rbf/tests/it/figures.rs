//! The reference numbers of DESIGN §2, each checked numerically when the design was written.

use esk_rbf::{FitOptions, Kernel, Tail, try_fit};
use glam::DVec3;

use crate::{at, fit_1d, fit_points};

fn x(v: f64) -> DVec3 {
    DVec3::new(v, 0.0, 0.0)
}

#[test]
fn hardy_width_is_not_squared_so_scale_does_not_matter() {
    for scale in [0.01, 1.0, 100.0] {
        let xs = [0.0, scale, 3.0 * scale];
        let faithful = fit_1d(&xs, &[0.0, 1.0, 0.0], &FitOptions::faithful());
        let tail = fit_1d(&xs, &[0.0, 1.0, 0.0], &FitOptions::default());
        let (f, t) = (at(&faithful, x(2.0 * scale)), at(&tail, x(2.0 * scale)));
        assert!((f - 0.7879).abs() < 5e-5, "faithful at scale {scale}: {f}");
        assert!((t - 0.7720).abs() < 5e-5, "affine tail at scale {scale}: {t}");
    }
}

#[test]
fn constants_are_exact_only_with_a_tail() {
    let centres = [DVec3::ZERO, DVec3::X, DVec3::Y];
    let centroid = DVec3::new(1.0, 1.0, 0.0) / 3.0;
    let far = DVec3::new(0.0, 0.0, 5.0);
    for tail in [Tail::Constant, Tail::Affine] {
        let rbf = fit_points(&centres, &[5.0; 3], &FitOptions { tail, ..FitOptions::default() });
        for p in [centroid, far, DVec3::new(3.0, 3.0, 0.0)] {
            assert!((at(&rbf, p) - 5.0).abs() < 1e-12, "{tail:?} at {p}: {}", at(&rbf, p));
        }
    }
    let faithful = fit_points(&centres, &[5.0; 3], &FitOptions::faithful());
    assert!((at(&faithful, centroid) - 4.49).abs() < 0.01, "{}", at(&faithful, centroid));
    assert!((at(&faithful, far) - 18.9).abs() < 0.05, "{}", at(&faithful, far));
}

#[test]
fn two_markers_are_linear_with_the_tail() {
    let tail = fit_1d(&[0.0, 1.0], &[0.0, 1.0], &FitOptions::default());
    for v in [0.5, 2.0, -1.0, 0.1] {
        assert!((at(&tail, x(v)) - v).abs() < 1e-12, "tail at {v}: {}", at(&tail, x(v)));
    }
    // Across the line the tail is constant: the span is one-dimensional.
    assert!((at(&tail, DVec3::new(0.5, 7.0, -3.0)) - 0.5).abs() < 1e-12);
    let faithful = fit_1d(&[0.0, 1.0], &[0.0, 1.0], &FitOptions::faithful());
    assert!((at(&faithful, x(0.5)) - 0.4631).abs() < 5e-5, "{}", at(&faithful, x(0.5)));
}

#[test]
fn a_single_marker_is_constant_in_every_mode() {
    for options in [FitOptions::faithful(), FitOptions::default()] {
        let rbf = fit_points(&[DVec3::ONE], &[2.5], &options);
        assert!((at(&rbf, DVec3::new(40.0, -3.0, 9.0)) - 2.5).abs() < 1e-15);
    }
}

#[test]
fn coincident_markers_take_the_ridge_and_stay_finite() {
    let centres = [DVec3::ZERO, DVec3::X, DVec3::X, DVec3::Y, DVec3::Z];
    let values = faer::mat![[0.0], [1.0], [3.0], [2.0], [4.0]];
    for kernel in [Kernel::Multiquadric, Kernel::Gaussian, Kernel::Linear] {
        for tail in [Tail::None, Tail::Affine] {
            let options = FitOptions { kernel, tail, ..FitOptions::default() };
            let (rbf, report) = try_fit(&centres, values.as_ref(), &options).expect("fit");
            let ridge = report.ridge.expect("coincident centres must take the ridge");
            assert!(report.rcond < 1e-12 && ridge.lambda > 0.0 && ridge.rcond_after > report.rcond);
            let value = at(&rbf, DVec3::X);
            // The two coincident markers' values 1 and 3 are averaged; the others still hold.
            assert!((value - 2.0).abs() < 1e-3, "{kernel:?} {tail:?}: {value}");
            assert!((at(&rbf, DVec3::Z) - 4.0).abs() < 1e-3);
        }
    }
}

#[test]
fn far_field_with_the_tail_is_the_linear_trend() {
    let centres = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, DVec3::new(0.7, 0.4, 0.9)];
    let values = [0.3, 1.2, -0.4, 2.0, 5.0];
    let direction = DVec3::new(0.6, -0.8, 0.0);
    // f(Re) + f(−Re) − 2 f(0) cancels an affine function exactly: with the tail only the decaying
    // kernel part is left, without it the kernel's cone grows linearly with R.
    let symmetric =
        |rbf, r: f64| at(rbf, direction * r) + at(rbf, -direction * r) - 2.0 * at(rbf, DVec3::ZERO);
    let tail = fit_points(&centres, &values, &FitOptions::default());
    let faithful = fit_points(&centres, &values, &FitOptions::faithful());
    let (t3, t4, t5) = (symmetric(&tail, 1e3), symmetric(&tail, 1e4), symmetric(&tail, 1e5));
    assert!((t4 - t5).abs() < 0.1 * (t3 - t4).abs() + 1e-9, "tail part does not settle");
    assert!((t3 - t4).abs() < 1e-2, "{t3} {t4}");
    let (f3, f4) = (symmetric(&faithful, 1e3), symmetric(&faithful, 1e4));
    assert!((f4 / f3 - 10.0).abs() < 0.1, "faithful far field should be a cone: {f3} {f4}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let values = faer::mat![[0.0], [1.0]];
    let nan = [DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0)];
    assert!(try_fit(&nan, values.as_ref(), &FitOptions::default()).is_err());
    assert!(try_fit(&[], faer::Mat::<f64>::zeros(0, 1).as_ref(), &FitOptions::default()).is_err());
    let smoothing = FitOptions { smoothing: -1.0, ..FitOptions::default() };
    assert!(try_fit(&[DVec3::ZERO, DVec3::X], values.as_ref(), &smoothing).is_err());
    let wrong_rows = faer::mat![[0.0]];
    assert!(
        try_fit(&[DVec3::ZERO, DVec3::X], wrong_rows.as_ref(), &FitOptions::default()).is_err()
    );
}
