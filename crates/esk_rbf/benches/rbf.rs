//! RBF fit and evaluation at k = 30 (a set's size, 78 channels: 13 manipulators × 6) and
//! k = 1,000, with the default options (Hardy multiquadric, nearest-neighbour widths, affine
//! tail). `benches/scipy_rbf.py` times scipy's RBFInterpolator on the same data; when its JSON
//! exists the report prints our speed as a ratio. Run with `benches/run.sh`.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{BenchmarkId, Criterion, Throughput};
use esk_rbf::{FitOptions, try_fit};
use faer::Mat;
use glam::DVec3;

const CHANNELS: usize = 78;
const QUERIES: usize = 1000;
const SIZES: [usize; 2] = [30, 1000];

/// The data generator `scipy_rbf.py` reproduces: a 64-bit LCG, top 53 bits as a unit float.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Centres in a cube of side k^(1/3) (unit density), values in [−1, 1], queries in the cube.
fn data(k: usize) -> (Vec<DVec3>, Mat<f64>, Vec<DVec3>) {
    let mut rng = Lcg(0x9E37_79B9_7F4A_7C15);
    let side = (k as f64).cbrt();
    let point = |rng: &mut Lcg| DVec3::new(rng.next(), rng.next(), rng.next()) * side;
    let centres: Vec<DVec3> = (0..k).map(|_| point(&mut rng)).collect();
    let mut values = Mat::<f64>::zeros(k, CHANNELS);
    for i in 0..k {
        for c in 0..CHANNELS {
            values[(i, c)] = 2.0 * rng.next() - 1.0;
        }
    }
    let queries = (0..QUERIES).map(|_| point(&mut rng)).collect();
    (centres, values, queries)
}

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("rbf");
    for k in SIZES {
        let (centres, values, queries) = data(k);
        let options = FitOptions::default();
        if k > 100 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::new("fit", k), &k, |b, _| {
            b.iter(|| try_fit(black_box(&centres), values.as_ref(), &options).expect("fit"))
        });
        let (rbf, _) = try_fit(&centres, values.as_ref(), &options).expect("fit");
        let mut out = vec![0.0; CHANNELS];
        group.throughput(Throughput::Elements(QUERIES as u64));
        group.bench_with_input(BenchmarkId::new("eval_1000_points", k), &k, |b, _| {
            b.iter(|| {
                for q in &queries {
                    rbf.eval_into(black_box(*q), &mut out);
                }
                black_box(&out);
            })
        });
        let mut scratch = Mat::zeros(0, 0);
        let mut batch = Mat::zeros(QUERIES, CHANNELS);
        group.bench_with_input(BenchmarkId::new("eval_batch_1000_points", k), &k, |b, _| {
            b.iter(|| rbf.eval_batch(black_box(&queries), &mut scratch, batch.as_mut()))
        });
    }
    group.finish();
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    benches(&mut criterion);
    criterion.final_summary();
    report();
}

fn report() {
    let scipy = std::fs::read_to_string(root().join("docs/bench/scipy_rbf.json")).ok();
    println!("\n== esk_rbf summary (Hardy multiquadric + affine tail, {CHANNELS} channels) ==");
    for k in SIZES {
        let id = |what: &str| estimate_ns(&format!("rbf/{what}/{k}"));
        let (Some(fit), Some(eval), Some(batch)) =
            (id("fit"), id("eval_1000_points"), id("eval_batch_1000_points"))
        else {
            continue;
        };
        let (per_point, per_batched_point) = (eval / QUERIES as f64, batch / QUERIES as f64);
        println!(
            "k = {k}: fit {:.3} ms; evaluation {:.3} µs per point one at a time, {:.3} µs batched",
            fit / 1e6,
            per_point / 1e3,
            per_batched_point / 1e3
        );
        if let Some((scipy_fit, scipy_eval)) = scipy.as_deref().and_then(|json| scipy_case(json, k))
        {
            println!(
                "  scipy RBFInterpolator: fit {:.3} ms, evaluation {:.3} µs per point (batched); \
                 speed esk/scipy (>1 = esk faster): fit {:.2}×, one at a time {:.2}×, batched {:.2}×",
                scipy_fit * 1e3,
                scipy_eval * 1e6,
                scipy_fit * 1e9 / fit,
                scipy_eval * 1e9 / per_point,
                scipy_eval * 1e9 / per_batched_point
            );
        }
    }
    if scipy.is_none() {
        println!("(no docs/bench/scipy_rbf.json: run benches/scipy_rbf.py for the scipy ratio)");
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `(fit_s, eval_per_point_s)` of scipy's case with `k` centres, from its JSON.
fn scipy_case(json: &str, k: usize) -> Option<(f64, f64)> {
    let key = format!("\"k\": {k},");
    let start = json.find(&key)?;
    let field = |name: &str| -> Option<f64> {
        let at = json[start..].find(&format!("\"{name}\": "))? + start + name.len() + 4;
        let end = json[at..].find([',', '}'])? + at;
        json[at..end].trim().parse().ok()
    };
    Some((field("fit_s")?, field("eval_per_point_s")?))
}

fn estimate_ns(id: &str) -> Option<f64> {
    let dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"));
    let text =
        std::fs::read_to_string(dir.join("criterion").join(id).join("new/estimates.json")).ok()?;
    let start = text.find("\"median\"")?;
    let point = text[start..].find("\"point_estimate\":")? + start + "\"point_estimate\":".len();
    let end = text[point..].find([',', '}'])? + point;
    text[point..end].trim().parse().ok()
}
