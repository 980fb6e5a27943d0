//! The README's figures, locked (in the manner of ACL's regression configs): every figure the
//! README prints from `esk imitate` and `esk demo iguana`, timings and sizes aside, with its
//! bound. A figure that moves — better or worse — fails with the command that reproduces it;
//! after an intended change, update the README and this table together.

use serde_json::Value;

/// How far a measured figure may stray from the README's.
#[derive(Debug, Clone, Copy)]
pub enum Slack {
    /// A fraction of the README's value (at most 0.05).
    Relative(f64),
    /// An absolute amount, for figures near zero.
    Absolute(f64),
}

/// One README figure: where to find it in the command's JSON, its value, its bound.
#[derive(Debug)]
pub struct Figure {
    pub name: &'static str,
    /// JSON pointer into the command's output, or a `variants` selector (see [`measure`]).
    pub at: &'static str,
    pub readme: f64,
    pub slack: Slack,
}

const fn rel(name: &'static str, at: &'static str, readme: f64) -> Figure {
    Figure { name, at, readme, slack: Slack::Relative(0.02) }
}

/// Mean MAPE of variant `kernel[+t] natural|exaggerated`.
macro_rules! mape {
    ($name:literal, $variant:literal, $readme:expr) => {
        rel($name, concat!("variant:", $variant, ":mean_mape"), $readme)
    };
}
macro_rules! mae {
    ($name:literal, $variant:literal, $readme:expr) => {
        rel($name, concat!("variant:", $variant, ":mean_mae_percent"), $readme)
    };
}

/// A Table 2 block figure of variant `kernel[+t] natural|exaggerated`.
macro_rules! cells {
    ($name:literal, $variant:literal, $field:literal, $readme:expr) => {
        rel($name, concat!("variant:", $variant, ":table2/", $field), $readme)
    };
}

/// The README's Table 2 block (the paper's cells: the IK handles' x, y, z), Hardy + tail, per
/// clip: the IK cells' mean MAPE and mean MAE, natural and exaggerated.
pub const TABLE2_CELLS: [(&str, &[Figure]); 3] = [
    (
        "CMU 02_03 run",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 35.41),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 3.55),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 40.50),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 4.39),
        ],
    ),
    (
        "CMU 02_01 walk",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 14.88),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 3.33),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 19.10),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 4.06),
        ],
    ),
    (
        "RobotExpressive Running",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 11.78),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 4.58),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 84.24),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 7.28),
        ],
    ),
];

/// The same block at the paper's key-pose budget (`--key-poses paper`: Legs 4, Arms 4, Spine
/// 3, Head 3).
pub const TABLE2_CELLS_PAPERS_BUDGET: [(&str, &[Figure]); 3] = [
    (
        "CMU 02_03 run",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 63.60),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 7.09),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 46.62),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 7.22),
        ],
    ),
    (
        "CMU 02_01 walk",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 23.40),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 8.34),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 22.30),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 8.10),
        ],
    ),
    (
        "RobotExpressive Running",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 19.17),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 5.93),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 39.21),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 6.29),
        ],
    ),
];

/// The same block with `--key-choice relative` (keys where Eq. 9 divides by little), per CMU
/// clip at 6 key poses per set and at the paper's budget.
pub const TABLE2_CELLS_RELATIVE: [(&str, &str, &[Figure]); 4] = [
    (
        "CMU 02_03 run",
        "6",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 27.74),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 4.53),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 32.64),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 5.44),
        ],
    ),
    (
        "CMU 02_03 run",
        "paper",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 41.62),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 10.80),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 46.12),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 10.69),
        ],
    ),
    (
        "CMU 02_01 walk",
        "6",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 13.69),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 3.08),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 13.38),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 4.44),
        ],
    ),
    (
        "CMU 02_01 walk",
        "paper",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 26.71),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 7.44),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 28.71),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 7.68),
        ],
    ),
];

/// The relative block of clip `title` at budget `budget` (`6` or `paper`), run with `args`.
pub fn check_table2_relative(title: &str, budget: &str, args: &[&str], output: &Value) {
    let (_, _, cells) = TABLE2_CELLS_RELATIVE
        .iter()
        .find(|(t, b, _)| *t == title && *b == budget)
        .expect("a README clip and budget");
    let command = format!("esk imitate ../shared/data/{} --json", args.join(" "));
    check(title, &command, cells, output);
}

/// The Table 2 block of clip `title` run at the paper's budget with `args`.
pub fn check_table2_at_papers_budget(title: &str, args: &[&str], output: &Value) {
    let (_, cells) =
        TABLE2_CELLS_PAPERS_BUDGET.iter().find(|(t, _)| *t == title).expect("a README clip");
    let command = format!("esk imitate ../shared/data/{} --json", args.join(" "));
    check(title, &command, cells, output);
}

/// The README's Table 2 rows, clip by clip, with the command that prints them.
pub const IMITATION: [(&str, &[&str], &[Figure]); 3] = [
    (
        "CMU 02_03 run",
        &["bvh/cmu_02_03_run.bvh", "--frame-time", "0.0083333"],
        &[
            rel("cycle frames", "/cycle_frames", 86.0),
            mape!("linear natural", "linear natural", 12.99),
            mape!("linear+t natural", "linear+t natural", 11.89),
            mape!("Gaussian natural", "gaussian natural", 14.22),
            mape!("Gaussian+t natural", "gaussian+t natural", 11.93),
            mape!("Hardy natural", "hardy natural", 12.27),
            mape!("Hardy+t natural", "hardy+t natural", 12.21),
            mape!("linear exaggerated", "linear exaggerated", 29.52),
            mape!("linear+t exaggerated", "linear+t exaggerated", 16.87),
            mape!("Gaussian exaggerated", "gaussian exaggerated", 28.75),
            mape!("Gaussian+t exaggerated", "gaussian+t exaggerated", 14.29),
            mape!("Hardy exaggerated", "hardy exaggerated", 19.15),
            mape!("Hardy+t exaggerated", "hardy+t exaggerated", 14.32),
            mae!("MAE linear exaggerated", "linear exaggerated", 19.6),
            mae!("MAE Gaussian exaggerated", "gaussian exaggerated", 30.1),
            mae!("MAE Hardy exaggerated", "hardy exaggerated", 12.2),
            mae!("MAE linear+t exaggerated", "linear+t exaggerated", 7.4),
            mae!("MAE Gaussian+t exaggerated", "gaussian+t exaggerated", 7.2),
            mae!("MAE Hardy+t exaggerated", "hardy+t exaggerated", 5.8),
        ],
    ),
    (
        "CMU 02_01 walk",
        &["bvh/cmu_02_01_walk.bvh"],
        &[
            rel("cycle frames", "/cycle_frames", 132.0),
            mape!("linear natural", "linear natural", 7.41),
            mape!("linear+t natural", "linear+t natural", 5.48),
            mape!("Gaussian natural", "gaussian natural", 10.77),
            mape!("Gaussian+t natural", "gaussian+t natural", 5.58),
            mape!("Hardy natural", "hardy natural", 5.84),
            mape!("Hardy+t natural", "hardy+t natural", 5.28),
            mape!("linear exaggerated", "linear exaggerated", 20.00),
            mape!("linear+t exaggerated", "linear+t exaggerated", 7.26),
            mape!("Gaussian exaggerated", "gaussian exaggerated", 25.19),
            mape!("Gaussian+t exaggerated", "gaussian+t exaggerated", 7.92),
            mape!("Hardy exaggerated", "hardy exaggerated", 13.66),
            mape!("Hardy+t exaggerated", "hardy+t exaggerated", 7.04),
        ],
    ),
    (
        "RobotExpressive Running",
        &["gltf/RobotExpressive.glb", "--clip-name", "Running"],
        &[
            rel("cycle frames", "/cycle_frames", 23.0),
            mape!("linear natural", "linear natural", 5.67),
            mape!("linear+t natural", "linear+t natural", 4.96),
            mape!("Gaussian natural", "gaussian natural", 5.61),
            mape!("Gaussian+t natural", "gaussian+t natural", 4.34),
            mape!("Hardy natural", "hardy natural", 4.33),
            mape!("Hardy+t natural", "hardy+t natural", 4.36),
            mape!("linear exaggerated", "linear exaggerated", 82.77),
            mape!("linear+t exaggerated", "linear+t exaggerated", 42.30),
            mape!("Gaussian exaggerated", "gaussian exaggerated", 35.54),
            mape!("Gaussian+t exaggerated", "gaussian+t exaggerated", 41.12),
            mape!("Hardy exaggerated", "hardy exaggerated", 30.42),
            mape!("Hardy+t exaggerated", "hardy+t exaggerated", 24.11),
        ],
    ),
];

/// The README's range of Hardy + tail MAE over the three clips: natural, exaggerated (%).
pub const HARDY_TAIL_MAE_RANGE: [(f64, f64); 2] = [(5.0, 6.5), (5.7, 7.9)];

/// What `esk demo iguana` prints (Tables 3–5), from `esk stats --json` on the saved demo.
pub const IGUANA_STATS: &[Figure] = &[
    rel("sets", "/sets", 8.0),
    rel("synchronizing sets", "/synchronizing_sets", 2.0),
    rel("markers", "/markers", 31.0),
    rel("manipulators", "/manipulators", 13.0),
    rel("frames", "/frames", 700.0),
    rel("Eq. 11 paper, interval 1", "/eq11_paper/0/1", 18_200.0),
    rel("Eq. 11 paper, interval 4", "/eq11_paper/1/1", 4_550.0),
    rel("Eq. 11 animated, interval 1", "/eq11_animated/0/1", 6_066.0),
    rel("Eq. 11 animated, interval 4", "/eq11_animated/1/1", 1_516.0),
    rel("animated channels", "/animated_channels", 26.0),
    rel("fitted Hermite key groups", "/key_groups", 1_238.0),
    rel("Hermite key groups, slope tangents", "/key_groups_slope_tangents", 1_978.0),
    rel("key groups at Maya's 0.5 (0.5°, 0.5 cm)", "/key_groups_maya_like", 820.0),
    Figure {
        name: "constant groups",
        at: "/constant_groups",
        readme: 8.0,
        slack: Slack::Absolute(0.5),
    },
    rel("linear keys", "/key_groups_linear", 5_351.0),
    rel("largest reduced error, % of range", "/reduced_max_percent", 0.94),
];

/// The figure's value in `output`.
fn measure(output: &Value, at: &str) -> Option<f64> {
    if let Some(selector) = at.strip_prefix("variant:") {
        let (variant, field) = selector.rsplit_once(':')?;
        let (kernel, kind) = variant.split_once(' ')?;
        let (kernel, tail) = kernel.strip_suffix("+t").map_or((kernel, false), |k| (k, true));
        let exaggerated = kind == "exaggerated";
        return output["variants"].as_array()?.iter().find_map(|v| {
            let matches =
                v["kernel"] == kernel && v["tail"] == tail && v["exaggerated"] == exaggerated;
            matches.then(|| v.pointer(&format!("/{field}")).and_then(Value::as_f64)).flatten()
        });
    }
    if at == "/reduced_max_percent" {
        return output["reduced_max_fraction"].as_f64().map(|f| 100.0 * f);
    }
    output.pointer(at)?.as_f64()
}

/// Checks every figure of `table` against `output`; a failure names each figure that moved and
/// the command that reproduces it.
pub fn check(title: &str, command: &str, table: &[Figure], output: &Value) {
    let mut moved = Vec::new();
    for figure in table {
        let Some(value) = measure(output, figure.at) else {
            moved.push(format!("{}: not in the output ({})", figure.name, figure.at));
            continue;
        };
        let allowed = match figure.slack {
            Slack::Relative(fraction) => fraction * figure.readme.abs(),
            Slack::Absolute(amount) => amount,
        };
        eprintln!(
            "{title}: {} = {value:.4} (README {}, ± {allowed:.4})",
            figure.name, figure.readme
        );
        if (value - figure.readme).abs() > allowed {
            moved.push(format!(
                "{}: {value:.4}, README {} ± {allowed:.4}",
                figure.name, figure.readme
            ));
        }
    }
    assert!(
        moved.is_empty(),
        "{title}: README figures moved (reproduce: {command}):\n  {}",
        moved.join("\n  ")
    );
}

/// Table 2's clip `title` against its README row (called with the JSON its test already has).
pub fn check_imitation(title: &str, output: &Value) {
    let (_, args, table) = IMITATION.iter().find(|(t, ..)| *t == title).expect("a README clip");
    let command = format!("esk imitate ../shared/data/{} --json", args.join(" "));
    check(title, &command, table, output);
    let (_, cells) = TABLE2_CELLS.iter().find(|(t, _)| *t == title).expect("its Table 2 block");
    check(title, &command, cells, output);
    for (exaggerated, (lo, hi)) in [false, true].into_iter().zip(HARDY_TAIL_MAE_RANGE) {
        let variant = if exaggerated { "hardy+t exaggerated" } else { "hardy+t natural" };
        let at = format!("variant:{variant}:mean_mae_percent");
        let mae = measure(output, &at).expect("the Hardy + tail variant");
        assert!(
            (0.98 * lo..=1.02 * hi).contains(&mae),
            "{title}: {variant} MAE {mae:.2} % is outside the README's {lo}–{hi} % (reproduce: {command})"
        );
    }
}

#[test]
fn the_iguana_demo_prints_the_readmes_tables() {
    let dir = std::env::temp_dir().join(format!("esk-corpus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let project = dir.join("iguana.esk.json");
    let saved =
        crate::esk().args(["demo", "iguana", "--project"]).arg(&project).output().expect("run");
    assert!(saved.status.success(), "{}", String::from_utf8_lossy(&saved.stderr));
    let stats = crate::esk().arg("stats").arg(&project).arg("--json").output().expect("run");
    assert!(stats.status.success(), "{}", String::from_utf8_lossy(&stats.stderr));
    let output: Value = serde_json::from_slice(&stats.stdout).expect("json");
    check(
        "esk demo iguana",
        "esk demo iguana --project p.esk.json && esk stats p.esk.json --json",
        IGUANA_STATS,
        &output,
    );
    std::fs::remove_dir_all(&dir).ok();
}
