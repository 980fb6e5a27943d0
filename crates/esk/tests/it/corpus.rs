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
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 52.13),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 4.87),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 37.18),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 5.84),
        ],
    ),
    (
        "CMU 02_01 walk",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 19.72),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 4.13),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 22.15),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 5.65),
        ],
    ),
    (
        "RobotExpressive Running",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 12.17),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 4.70),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 73.48),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 6.79),
        ],
    ),
];

/// The same block at the paper's key-pose budget (`--key-poses paper`: Legs 4, Arms 4, Spine
/// 3, Head 3).
pub const TABLE2_CELLS_PAPERS_BUDGET: [(&str, &[Figure]); 3] = [
    (
        "CMU 02_03 run",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 78.88),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 8.90),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 47.73),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 8.94),
        ],
    ),
    (
        "CMU 02_01 walk",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 31.59),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 5.97),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 29.14),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 7.07),
        ],
    ),
    (
        "RobotExpressive Running",
        &[
            cells!("natural IK cells MAPE", "hardy+t natural", "ik_mean_mape", 47.56),
            cells!("natural IK cells MAE", "hardy+t natural", "ik_mean_mae_percent", 17.46),
            cells!("exaggerated IK cells MAPE", "hardy+t exaggerated", "ik_mean_mape", 346.18),
            cells!("exaggerated IK cells MAE", "hardy+t exaggerated", "ik_mean_mae_percent", 17.95),
        ],
    ),
];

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
            mape!("linear natural", "linear natural", 19.38),
            mape!("linear+t natural", "linear+t natural", 18.23),
            mape!("Gaussian natural", "gaussian natural", 28.19),
            mape!("Gaussian+t natural", "gaussian+t natural", 19.82),
            mape!("Hardy natural", "hardy natural", 17.51),
            mape!("Hardy+t natural", "hardy+t natural", 17.83),
            mape!("linear exaggerated", "linear exaggerated", 31.08),
            mape!("linear+t exaggerated", "linear+t exaggerated", 16.27),
            mape!("Gaussian exaggerated", "gaussian exaggerated", 33.81),
            mape!("Gaussian+t exaggerated", "gaussian+t exaggerated", 16.99),
            mape!("Hardy exaggerated", "hardy exaggerated", 24.14),
            mape!("Hardy+t exaggerated", "hardy+t exaggerated", 13.53),
            mae!("MAE linear exaggerated", "linear exaggerated", 20.8),
            mae!("MAE Gaussian exaggerated", "gaussian exaggerated", 29.6),
            mae!("MAE Hardy exaggerated", "hardy exaggerated", 13.3),
            mae!("MAE linear+t exaggerated", "linear+t exaggerated", 8.4),
            mae!("MAE Gaussian+t exaggerated", "gaussian+t exaggerated", 8.7),
            mae!("MAE Hardy+t exaggerated", "hardy+t exaggerated", 7.3),
        ],
    ),
    (
        "CMU 02_01 walk",
        &["bvh/cmu_02_01_walk.bvh"],
        &[
            rel("cycle frames", "/cycle_frames", 132.0),
            mape!("linear natural", "linear natural", 7.59),
            mape!("linear+t natural", "linear+t natural", 7.30),
            mape!("Gaussian natural", "gaussian natural", 10.13),
            mape!("Gaussian+t natural", "gaussian+t natural", 7.79),
            mape!("Hardy natural", "hardy natural", 6.50),
            mape!("Hardy+t natural", "hardy+t natural", 6.95),
            mape!("linear exaggerated", "linear exaggerated", 21.60),
            mape!("linear+t exaggerated", "linear+t exaggerated", 8.90),
            mape!("Gaussian exaggerated", "gaussian exaggerated", 23.90),
            mape!("Gaussian+t exaggerated", "gaussian+t exaggerated", 9.44),
            mape!("Hardy exaggerated", "hardy exaggerated", 14.03),
            mape!("Hardy+t exaggerated", "hardy+t exaggerated", 8.19),
        ],
    ),
    (
        "RobotExpressive Running",
        &["gltf/RobotExpressive.glb", "--clip-name", "Running"],
        &[
            rel("cycle frames", "/cycle_frames", 23.0),
            mape!("linear natural", "linear natural", 7.40),
            mape!("linear+t natural", "linear+t natural", 6.74),
            mape!("Gaussian natural", "gaussian natural", 8.61),
            mape!("Gaussian+t natural", "gaussian+t natural", 6.22),
            mape!("Hardy natural", "hardy natural", 4.59),
            mape!("Hardy+t natural", "hardy+t natural", 4.84),
            mape!("linear exaggerated", "linear exaggerated", 79.00),
            mape!("linear+t exaggerated", "linear+t exaggerated", 45.63),
            mape!("Gaussian exaggerated", "gaussian exaggerated", 33.20),
            mape!("Gaussian+t exaggerated", "gaussian+t exaggerated", 47.19),
            mape!("Hardy exaggerated", "hardy exaggerated", 54.83),
            mape!("Hardy+t exaggerated", "hardy+t exaggerated", 22.20),
        ],
    ),
];

/// The README's range of Hardy + tail MAE over the three clips: natural, exaggerated (%).
pub const HARDY_TAIL_MAE_RANGE: [(f64, f64); 2] = [(5.7, 6.8), (6.6, 8.5)];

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
    rel("key groups at Maya's 0.5 (0.5°, 0.5 cm)", "/key_groups_maya_like", 1_906.0),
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
