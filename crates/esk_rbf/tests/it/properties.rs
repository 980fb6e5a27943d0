//! Every marker's values are reproduced at its own position, for any kernel and tail that is
//! well-posed on distinct centres.

use esk_rbf::{FitOptions, Kernel, Tail, try_fit};
use glam::DVec3;
use proptest::prelude::*;

fn kernel_and_tail() -> impl Strategy<Value = (Kernel, Tail)> {
    prop_oneof![
        (
            prop_oneof![
                Just(Kernel::Multiquadric),
                Just(Kernel::InverseMultiquadric),
                Just(Kernel::InverseQuadratic),
                Just(Kernel::Gaussian),
                Just(Kernel::Linear),
            ],
            prop_oneof![Just(Tail::None), Just(Tail::Constant), Just(Tail::Affine)],
        ),
        // Polyharmonic kernels are only conditionally definite of order 2: they need the tail.
        (prop_oneof![Just(Kernel::Cubic), Just(Kernel::ThinPlate)], Just(Tail::Affine)),
    ]
}

/// Centres in distinct cells of a 4×4×4 grid with jitter, so no two are closer than 0.2.
fn centres() -> impl Strategy<Value = Vec<DVec3>> {
    let cell = (0usize..64, -0.4f64..0.4, -0.4f64..0.4, -0.4f64..0.4);
    (proptest::collection::vec(cell, 1..24), 0.01f64..100.0).prop_map(|(cells, scale)| {
        let mut seen = std::collections::HashSet::new();
        cells
            .into_iter()
            .filter(|c| seen.insert(c.0))
            .map(|(i, a, b, c)| {
                let grid = DVec3::new((i % 4) as f64, (i / 4 % 4) as f64, (i / 16) as f64);
                (grid + DVec3::new(a, b, c)) * scale
            })
            .collect()
    })
}

proptest! {
    #[test]
    fn every_marker_is_reproduced(
        centres in centres(),
        (kernel, tail) in kernel_and_tail(),
        seed in proptest::collection::vec(-10.0f64..10.0, 24 * 3),
    ) {
        let channels = 3;
        let values = faer::Mat::from_fn(centres.len(), channels, |i, c| seed[i * channels + c]);
        let options = FitOptions { kernel, tail, ..FitOptions::default() };
        let (rbf, report) = try_fit(&centres, values.as_ref(), &options).expect("fit");
        prop_assert!(report.ridge.is_none(), "well-separated centres took the ridge: {report:?}");
        // The batched product agrees with point-by-point evaluation.
        let mut scratch = faer::Mat::zeros(0, 0);
        let mut batch = faer::Mat::zeros(centres.len(), channels);
        rbf.eval_batch(&centres, &mut scratch, batch.as_mut());
        let mut out = [0.0; 3];
        for (i, m) in centres.iter().enumerate() {
            rbf.eval_into(*m, &mut out);
            for c in 0..channels {
                prop_assert!((batch[(i, c)] - out[c]).abs() <= 1e-9 * out[c].abs().max(1.0));
            }
        }
        for (i, m) in centres.iter().enumerate() {
            rbf.eval_into(*m, &mut out);
            for c in 0..channels {
                let error = (out[c] - values[(i, c)]).abs();
                prop_assert!(error < 1e-7, "marker {i} channel {c}: error {error:e}, {report:?}");
            }
        }
    }
}
