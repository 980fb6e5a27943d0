//! scipy's RBF interpolators on real pose data (`oracle/scipy_rbf_pirouette.json`): every case
//! the oracle holds that our kernels and tails express, to max|Δ| ≤ 1e-9 × max|ref|.

use esk_rbf::{FitOptions, Kernel, Tail, WidthPolicy, nearest_neighbour_distances, try_fit};
use glam::DVec3;
use serde_json::Value;

use crate::testdata;

struct Oracle {
    centres: Vec<DVec3>,
    values: faer::Mat<f64>,
    queries: Vec<DVec3>,
    json: Value,
}

fn load(test: &str) -> Option<Oracle> {
    let path = testdata::data_dir(test)?.join("oracle/scipy_rbf_pirouette.json");
    let text = std::fs::read_to_string(&path).expect("read oracle");
    let json: Value = serde_json::from_str(&text).expect("parse oracle");
    let points = |key: &str| -> Vec<DVec3> {
        json[key].as_array().expect(key).iter().map(|p| DVec3::from_array(triple(p))).collect()
    };
    let rows = rows(&json["values"]);
    let values = faer::Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j]);
    Some(Oracle { centres: points("centers"), queries: points("queries"), values, json })
}

fn triple(p: &Value) -> [f64; 3] {
    let v: Vec<f64> =
        p.as_array().expect("point").iter().map(|x| x.as_f64().expect("f64")).collect();
    [v[0], v[1], v[2]]
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("rows")
        .iter()
        .map(|r| r.as_array().expect("row").iter().map(|x| x.as_f64().expect("f64")).collect())
        .collect()
}

/// Fits with `options`, evaluates at the queries and compares against `expected`.
fn check(oracle: &Oracle, name: &str, options: &FitOptions, expected: &Value) {
    let expected = rows(expected);
    let (rbf, report) = try_fit(&oracle.centres, oracle.values.as_ref(), options).expect(name);
    let max_ref = expected.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut worst = (0.0f64, 0, 0);
    for (q, row) in oracle.queries.iter().zip(&expected) {
        let got = rbf.eval(*q);
        for (c, (g, e)) in got.iter().zip(row).enumerate() {
            let error = (g - e).abs();
            if error > worst.0 {
                worst = (error, oracle.queries.iter().position(|p| p == q).unwrap_or(0), c);
            }
        }
    }
    let (error, query, channel) = worst;
    assert!(
        error <= 1e-9 * max_ref,
        "{name}: max |Δ| {error:e} at query {query} channel {channel} (limit {:e}); {report:?}",
        1e-9 * max_ref
    );
}

fn tail_of_degree(degree: i64) -> Tail {
    match degree {
        -1 => Tail::None,
        0 => Tail::Constant,
        1 => Tail::Affine,
        other => panic!("degree {other} has no tail here"),
    }
}

#[test]
fn scipy_rbf_interpolator_cases() {
    let Some(oracle) = load("scipy_rbf_interpolator_cases") else { return };
    let mut checked = Vec::new();
    for case in oracle.json["cases"].as_array().expect("cases") {
        if case["api"] != "RBFInterpolator" {
            continue;
        }
        let kernel = match case["kernel"].as_str().expect("kernel") {
            "linear" => Kernel::Linear,
            "thin_plate_spline" => Kernel::ThinPlate,
            "cubic" => Kernel::Cubic,
            "multiquadric" => Kernel::Multiquadric,
            "inverse_multiquadric" => Kernel::InverseMultiquadric,
            "inverse_quadratic" => Kernel::InverseQuadratic,
            "gaussian" => Kernel::Gaussian,
            _ => continue, // quintic needs a quadratic tail, which sets never use
        };
        let epsilon = case["epsilon"].as_f64().expect("epsilon");
        let degree = case["degree"].as_i64().expect("degree");
        let options = FitOptions {
            kernel,
            // scipy scales r by multiplying with ε: our width is 1/ε.
            width: WidthPolicy::Uniform(1.0 / epsilon),
            tail: tail_of_degree(degree),
            smoothing: case["smoothing"].as_f64().expect("smoothing"),
        };
        let name = format!("{kernel:?} degree {degree} smoothing {}", options.smoothing);
        check(&oracle, &name, &options, &case["outputs"]);
        checked.push(name);
    }
    // linear d0; thin-plate d1 and with smoothing; cubic d1; mq, imq, iq, gaussian at −1/0/1.
    assert_eq!(checked.len(), 16, "{checked:?}");
}

#[test]
fn scipy_legacy_rbf_cases() {
    let Some(oracle) = load("scipy_legacy_rbf_cases") else { return };
    let mut checked = 0;
    for case in oracle.json["cases"].as_array().expect("cases") {
        if case["api"] != "Rbf(legacy)" {
            continue;
        }
        let epsilon = case["epsilon_default_used"].as_f64().expect("epsilon");
        let kernel = match case["function"].as_str().expect("function") {
            "multiquadric" => Kernel::Multiquadric,
            "inverse" => Kernel::InverseMultiquadric,
            "gaussian" => Kernel::Gaussian,
            "linear" => Kernel::Linear,
            "cubic" => Kernel::Cubic,
            "thin_plate" => Kernel::ThinPlate,
            other => panic!("unexpected legacy function {other}"),
        };
        // Legacy Rbf divides r by ε and has no polynomial.
        let options = FitOptions {
            kernel,
            width: WidthPolicy::Uniform(epsilon),
            tail: Tail::None,
            smoothing: 0.0,
        };
        check(&oracle, &format!("legacy {kernel:?}"), &options, &case["outputs"]);
        checked += 1;
    }
    assert_eq!(checked, 6);
}

#[test]
fn hardy_cases_uniform_and_per_centre() {
    let Some(oracle) = load("hardy_cases_uniform_and_per_centre") else { return };
    let hardy = &oracle.json["hardy_multiquadric"];
    let d_j: Vec<f64> =
        hardy["d_j"].as_array().expect("d_j").iter().flat_map(Value::as_f64).collect();
    let ours = nearest_neighbour_distances(&oracle.centres);
    for (j, (a, b)) in ours.iter().zip(&d_j).enumerate() {
        assert!((a - b).abs() < 1e-9 * b, "d_{j}: ours {a}, oracle {b}");
    }
    let d_uniform = hardy["d_uniform"].as_f64().expect("d_uniform");
    for case in hardy["cases"].as_array().expect("cases") {
        let who = case["who"].as_str().expect("who");
        let tail = if case["tail"] == "none" { Tail::None } else { Tail::Affine };
        let width = if who.contains("per-centre") {
            WidthPolicy::NearestNeighbour
        } else {
            WidthPolicy::Uniform(d_uniform)
        };
        let options = FitOptions { kernel: Kernel::Multiquadric, width, tail, smoothing: 0.0 };
        check(&oracle, who, &options, &case["outputs"]);
    }
}
