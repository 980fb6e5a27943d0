//! An interpolant as data: every kernel and tail comes back from its data (and through JSON)
//! evaluating bit for bit as fitted; data whose sizes disagree is refused by field.

use esk_rbf::{FitOptions, Kernel, Rbf, RbfData, Tail, try_fit};
use glam::DVec3;

fn fitted(kernel: Kernel, tail: Tail) -> Rbf {
    // Ten scattered markers and three channels of a smooth function.
    let centres: Vec<DVec3> = (0..10)
        .map(|i| {
            let t = f64::from(i);
            DVec3::new((1.7 * t).sin(), (0.9 * t).cos() * 0.5, 0.3 * t - 1.0)
        })
        .collect();
    let values = faer::Mat::<f64>::from_fn(10, 3, |i, c| {
        let p = centres[i];
        [p.x * p.y + 0.2, (p.z + 1.0).powi(2), (3.0 * p.x).sin()][c]
    });
    let options = FitOptions { kernel, tail, ..FitOptions::default() };
    try_fit(&centres, values.as_ref(), &options).expect("fits").0
}

fn eval(rbf: &Rbf, x: DVec3) -> [f64; 3] {
    let mut out = [0.0; 3];
    rbf.eval_into(x, &mut out);
    out
}

#[test]
fn every_kernel_and_tail_comes_back_from_its_data_bit_for_bit() {
    for kernel in Kernel::ALL {
        for tail in [Tail::None, Tail::Constant, Tail::Affine] {
            let rbf = fitted(kernel, tail);
            let data = rbf.data();
            let json = serde_json::to_string(&data).expect("serialises");
            let read: RbfData = serde_json::from_str(&json).expect("reads");
            assert_eq!(read, data, "{kernel:?} {tail:?}: JSON keeps every bit");
            let back = Rbf::from_data(read).expect("valid data");
            for k in 0..50 {
                let t = f64::from(k) * 0.37;
                let x = DVec3::new(t.sin() * 1.5, (0.7 * t).cos(), 0.2 * t - 2.0);
                let (a, b) = (eval(&rbf, x), eval(&back, x));
                for c in 0..3 {
                    assert_eq!(a[c].to_bits(), b[c].to_bits(), "{kernel:?} {tail:?} at {x}");
                }
            }
        }
    }
}

#[test]
fn data_that_does_not_fit_together_is_refused_by_field() {
    let good = fitted(Kernel::Multiquadric, Tail::Affine).data();
    type Spoil = fn(&mut RbfData);
    let cases: [(&str, Spoil); 7] = [
        ("widths", |d| {
            d.widths.pop();
        }),
        // A channel count whose product with the rows overflows (found by fuzzing).
        ("coefficients", |d| d.channels = usize::MAX / 2),
        ("coefficients", |d| {
            d.coefficients.pop();
        }),
        ("coefficients", |d| d.coefficients[3] = f64::NAN),
        ("inv_kernel_scale", |d| d.inv_kernel_scale = 0.0),
        ("tail_axes", |d| d.tail_axes.push(DVec3::X)),
        ("centres", |d| d.centres[0].x = f64::INFINITY),
    ];
    for (field, spoil) in cases {
        let mut data = good.clone();
        spoil(&mut data);
        let error = Rbf::from_data(data).expect_err("refused");
        assert_eq!(error.field, field, "{error}");
    }
}
