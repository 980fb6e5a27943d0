//! `esk imitate CLIP`: the paper's imitation experiment (Table 2) on real motion capture.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use esk_core::Character;
use esk_core::paper::imitate::{
    ImitateError, ImitateOptions, Imitation, KeyChoice, KeyPoses, NEAR_ZERO, PAPER_HARDY_IK,
    Table2Cell, VariantResult, imitate, map_roles,
};

use crate::convert::{read_motion, write_atomically};
use crate::inspect::print;
use crate::plot::{Panel, Series, write_png};

#[derive(Debug, Args)]
pub struct ImitateArgs {
    /// A humanoid clip: BVH, glTF/.glb (see --clip) or ASF/AMC.
    pub clip: PathBuf,
    /// Seconds per BVH frame, overriding the header (cmu_02_03_run.bvh says 1/30, it is 1/120).
    #[arg(long)]
    pub frame_time: Option<f64>,
    /// Which glTF animation, by name or index (default: the first).
    #[arg(long)]
    pub clip_name: Option<String>,
    /// Which glTF skin (default: the first).
    #[arg(long)]
    pub skin: Option<usize>,
    /// Sampling rate for glTF clips, frames per second (default: the clip's key rate).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Joint for a body role when its name is not recognised, e.g. `--map l_hand=LeftWrist`
    /// (roles: hips spine chest head {l,r}_{upper_leg,lower_leg,foot,upper_arm,forearm,hand}).
    #[arg(long, value_parser = parse_map)]
    pub map: Vec<(String, String)>,
    /// Write every channel of the clip and of the Hardy + tail imitation per cycle frame.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Plot the clip (dashed) against the Hardy + tail imitation, per channel (PNG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Key poses per set: `paper` (Table 1: Legs 4, Arms 4, Spine 3, Head 3) or a number for
    /// every set.
    #[arg(long, default_value = "6", value_parser = parse_key_poses)]
    pub key_poses: KeyPoses,
    /// Each leg and arm in a set of its own, each with its limb's key-pose budget.
    #[arg(long)]
    pub sides: bool,
    /// How key poses are picked: `simplify` (extremes, then the frames farthest from a
    /// straight run between those chosen), `relative` (simplify with each miss weighed as the
    /// paper's MAPE weighs an error there: keys go to where positions cross zero) or
    /// `farthest` (farthest-point in pose space).
    #[arg(long, default_value = "simplify", value_parser = parse_key_choice)]
    pub key_choice: KeyChoice,
    /// Print JSON instead of the table (fields: docs/imitate-json.md).
    #[arg(long)]
    pub json: bool,
}

fn parse_key_choice(text: &str) -> Result<KeyChoice, String> {
    match text {
        "simplify" => Ok(KeyChoice::Simplify),
        "farthest" => Ok(KeyChoice::FarthestPoint),
        "relative" => Ok(KeyChoice::Relative),
        _ => Err(format!("{text:?}: expected \"simplify\", \"relative\" or \"farthest\"")),
    }
}

fn parse_key_poses(text: &str) -> Result<KeyPoses, String> {
    match text {
        "paper" => Ok(KeyPoses::PAPER),
        n => match n.parse::<usize>() {
            Ok(n) if n >= 2 => Ok(KeyPoses::each(n)),
            _ => Err(format!("{text:?}: expected \"paper\" or a number of key poses, 2 or more")),
        },
    }
}

pub fn parse_map(text: &str) -> Result<(String, String), String> {
    text.split_once('=')
        .map(|(a, b)| (a.trim().to_owned(), b.trim().to_owned()))
        .ok_or_else(|| format!("{text:?}: expected ROLE=JOINT"))
}

pub fn run(args: &ImitateArgs) -> Result<()> {
    let options = esk_io::MotionReadOptions {
        frame_time_s: args.frame_time,
        scale: None,
        up: esk_io::UpAxis::Y,
        clip: args.clip_name.clone(),
        skin: args.skin,
        fps: args.fps,
        asf: None,
    };
    let motion = read_motion(&args.clip, &options)?;
    let frames = motion.frames();
    if frames < 10 {
        bail!("{}: {frames} frames is too short to imitate", args.clip.display());
    }
    let fps = 1.0 / motion.frame_time_s;
    let name = args.clip.file_stem().and_then(|s| s.to_str()).unwrap_or("clip");
    let character = Character::new(name, motion.skeleton.clone());
    let roles = map_roles(&character.skeleton, &args.map).map_err(|e| {
        let hint = match &e {
            ImitateError::MissingRole { role, .. } => format!("; pass --map {role}=JOINT"),
            ImitateError::UnknownJoint { role, .. } => format!(" (--map {role}=…)"),
            _ => String::new(),
        };
        anyhow::anyhow!("{}: {e}{hint}", args.clip.display())
    })?;
    let locals: Vec<Vec<esk_rig::Transform>> =
        (0..frames).map(|f| motion.frame(f).to_vec()).collect();
    let options = ImitateOptions {
        key_poses: args.key_poses,
        sides: args.sides,
        key_choice: args.key_choice,
    };
    let result = imitate(&character, &locals, fps, &roles, options)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.clip.display()))?;
    if let Some(path) = &args.csv {
        write_atomically(path, curves_csv(&result).as_bytes())?;
        eprintln!("wrote the clip and its imitation per cycle frame to {}", path.display());
    }
    if let Some(path) = &args.plot {
        plot(path, name, &result)?;
        eprintln!("wrote {}", path.display());
    }
    if args.json {
        print(&(serde_json::to_string_pretty(&result)? + "\n"))
    } else {
        print(&table(name, &result))
    }
}

/// The clip against its imitation for the most moving channel of each manipulator.
fn plot(path: &std::path::Path, name: &str, result: &Imitation) -> Result<()> {
    let mut panels: Vec<Panel> = Vec::new();
    let spread = |v: &[f64]| {
        let (lo, hi) =
            v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(*x), h.max(*x)));
        hi - lo
    };
    for set in &result.sets {
        for manipulator in &set.manipulators {
            let prefix = format!("{manipulator}.");
            let best = result
                .curves
                .iter()
                .filter(|c| c.channel.starts_with(&prefix) && c.channel.contains(".r"))
                .max_by(|a, b| spread(&a.clip).total_cmp(&spread(&b.clip)));
            if let Some(curve) = best {
                panels.push(Panel {
                    title: format!("{} (degrees)", curve.channel),
                    series: vec![
                        Series { label: "clip".into(), values: curve.clip.clone(), dashed: true },
                        Series {
                            label: "esk hardy+tail".into(),
                            values: curve.imitation.clone(),
                            dashed: false,
                        },
                    ],
                });
            }
        }
    }
    let x_label = format!("cycle frames 0-{} at {:.0} fps", result.cycle_frames - 1, result.fps);
    write_png(path, &format!("{name} - imitation, natural"), &x_label, &panels)
}

fn curves_csv(result: &Imitation) -> String {
    let mut out = String::from("cycle_frame");
    for curve in &result.curves {
        let name = &curve.channel;
        let _ = write!(out, ",{name}.clip,{name}.esk");
    }
    out.push('\n');
    for k in 0..result.cycle_frames {
        let _ = write!(out, "{k}");
        for curve in &result.curves {
            let _ = write!(out, ",{:.6},{:.6}", curve.clip[k], curve.imitation[k]);
        }
        out.push('\n');
    }
    out
}

/// Table 2's layout: per manipulator channel, MAPE for linear, Gaussian and Hardy, each
/// without and with the tail; natural, then exaggerated.
pub fn table(name: &str, r: &Imitation) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{name}: cycle of {} frames ({:.2} s) from frame {}, leg length {:.3}",
        r.cycle_frames,
        r.cycle_frames as f64 / r.fps,
        r.cycle_start,
        r.leg_length
    );
    for set in &r.sets {
        let _ = writeln!(t, "  {:<9} key poses at cycle frames {:?}", set.name, set.key_frames);
    }
    for exaggerated in [false, true] {
        let variants: Vec<_> = r.variants.iter().filter(|v| v.exaggerated == exaggerated).collect();
        let title = if exaggerated { "exaggerated ×1.5" } else { "natural" };
        let _ = writeln!(t, "\nMAPE % ({title})");
        let _ = write!(t, "  {:<22}", "channel");
        for v in &variants {
            let _ = write!(t, " {:>10}", format!("{}{}", v.kernel, if v.tail { "+t" } else { "" }));
        }
        t.push('\n');
        let rows = variants.first().map_or(0, |v| v.channels.len());
        for row in 0..rows {
            let first = &variants[0].channels[row];
            let label = format!("{}.{}", first.manipulator, first.channel);
            let _ = write!(t, "  {label:<22}");
            for v in &variants {
                let _ = write!(t, " {:>10.2}", v.channels[row].mape_percent);
            }
            if first.skipped > 0 {
                let _ = write!(t, "  ({} skipped)", first.skipped);
            }
            t.push('\n');
        }
        let _ = write!(t, "  {:<22}", "mean");
        for v in &variants {
            let _ = write!(t, " {:>10.2}", v.mean_mape);
        }
        t.push('\n');
        let _ = write!(t, "  {:<22}", "mean MAE % of range");
        for v in &variants {
            let _ = write!(t, " {:>10.2}", v.mean_mae_percent);
        }
        t.push('\n');
        table2(&mut t, &variants, exaggerated);
    }
    let hardy = r.variants.iter().find(|v| !v.exaggerated && v.kernel == "hardy" && v.tail);
    let p = &r.puppet;
    let _ = writeln!(
        t,
        "\ncycle puppet ({} phases on a ring, once round at constant speed): MAE {:.2} % of range \
         halfway between markers (hardy+t imitation: {}); across the phase seam {:.2}× the \
         clip's largest frame step",
        p.phases,
        p.mae_percent,
        hardy.map_or("n/a".to_owned(), |h| format!("{:.2} %", h.mean_mae_percent)),
        p.seam_ratio
    );
    t
}

/// The paper's Table 2 layout: the IK handles' x y z and the spine and head joints' rotations,
/// each cell's MAPE (`*`: the reference passes near zero), the means over those cells apart.
fn table2(t: &mut String, variants: &[&VariantResult], exaggerated: bool) {
    let Some(first) = variants.first() else { return };
    let heads: Vec<String> = first.table2.ik.iter().map(|r| r.manipulator.clone()).collect();
    let _ = writeln!(
        t,
        "\n  Table 2 cells, MAPE % (IK positions in the hips' frame; * passes within {:.0} % of its \
         range of zero)",
        100.0 * NEAR_ZERO
    );
    let _ = write!(t, "  {:<10}", "");
    for head in &heads {
        let _ = write!(t, " {:^20}", head);
    }
    let _ = writeln!(
        t,
        " {:>9} {:>7} {:>6} | joints {:>6}",
        format!("mean({})", first.table2.ik_cells),
        "MAE %",
        "*share",
        format!("mean({})", first.table2.joint_cells)
    );
    let cell = |c: &Option<Table2Cell>| match c {
        Some(c) => format!("{:.1}{}", c.mape_percent, if c.near_zero { "*" } else { "" }),
        None => "n/a".to_owned(),
    };
    let or_na = |v: Option<f64>| v.map_or("n/a".to_owned(), |v| format!("{v:.2}"));
    for v in variants {
        let label = format!("{}{}", v.kernel, if v.tail { "+t" } else { "" });
        let _ = write!(t, "  {label:<10}");
        for row in &v.table2.ik {
            let cells: Vec<String> = row.cells.iter().map(cell).collect();
            let _ = write!(t, " {:>6}{:>7}{:>7}", cells[0], cells[1], cells[2]);
        }
        let _ = writeln!(
            t,
            " {:>9} {:>7} {:>5.0}% |        {:>6}",
            or_na(v.table2.ik_mean_mape),
            or_na(v.table2.ik_mean_mae_percent),
            100.0 * v.table2.ik_near_zero_share,
            or_na(v.table2.joint_mean_mape)
        );
    }
    let paper = PAPER_HARDY_IK[usize::from(exaggerated)];
    let _ = write!(t, "  {:<10}", "paper hardy");
    for row in paper.chunks(3) {
        let _ = write!(t, " {:>6.1}{:>7.1}{:>7.1}", row[0], row[1], row[2]);
    }
    let _ = writeln!(t, " {:>9.2}", paper.iter().sum::<f64>() / 12.0);
    if heads != ["l_arm_ik", "r_arm_ik", "l_leg_ik", "r_leg_ik"] {
        let _ = writeln!(t, "  (the paper's order: left arm, right arm, left leg, right leg)");
    }
}
