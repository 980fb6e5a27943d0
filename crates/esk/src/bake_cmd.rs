//! `esk bake` and `esk stats`: a project's performance baked to a .glb or .bvh (every frame,
//! every N frames, or reduced to keys), and the paper's statistics tables.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::Args;
use esk_core::Session;
use esk_core::bake::{Bake, bake};
use esk_core::paper::stats::{DEFAULT_RANGE_FRACTION, PAPER_IGUANA_KEY_GROUPS, Stats, statistics};
use esk_io::export::{ExportOptions, Format, encode};
use indicatif::{ProgressBar, ProgressStyle};

use crate::convert::write_atomically;
use crate::inspect::print;
use crate::project_cmd;

#[derive(Debug, Args)]
pub struct BakeArgs {
    /// The project (`.esk.json`).
    pub project: PathBuf,
    /// The animation to write: `.glb` (the character with the clip) or `.bvh`.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub options: BakeOptions,
}

/// How to bake and reduce.
#[derive(Debug, Args, Clone)]
pub struct BakeOptions {
    /// Evaluate every N frames (Maya's bake `sampleBy`); in-between frames are linear.
    #[arg(long, default_value_t = 1)]
    pub sample: usize,
    /// Reduce each joint track to keys within the tolerances (LINEAR/slerp between keys).
    #[arg(long)]
    pub reduce: bool,
    /// Value tolerance of rotations: geodesic angle in degrees.
    #[arg(long, default_value_t = 0.5)]
    pub value_tol: f64,
    /// Value tolerance of translations, scene units (default: 0.1 % of the character's size).
    #[arg(long)]
    pub translation_tol: Option<f64>,
    /// Use the visual measure instead: world displacement (scene units) of each joint and of
    /// points 10 % of the character's size out along its axes.
    #[arg(long)]
    pub visual_tol: Option<f64>,
    /// Also write the sets, fitted, as the glTF extension ESK_spatial_keyframes, so a game or a
    /// web page can pose the character from its controllers live (docs/runtime/). The baked
    /// clip stays for viewers that ignore it.
    #[arg(long)]
    pub runtime: bool,
}

pub fn run_bake(args: &BakeArgs) -> Result<()> {
    let project_cmd::Opening { session, .. } = project_cmd::open(&args.project)?;
    let baked = bake_with_progress(&session, args.options.sample)?;
    let summary = export(&session, &baked, &args.options, &args.out, &args.project)?;
    println!("{summary}");
    Ok(())
}

fn progress_bar(len: usize, message: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64).with_style(
        ProgressStyle::with_template("{msg:>12} {bar:40} {pos}/{len} frames")
            .expect("valid template"),
    );
    bar.set_message(message.to_owned());
    bar
}

/// Bakes the session's timeline with a progress bar.
pub fn bake_with_progress(session: &Session, sample: usize) -> Result<Bake> {
    if sample == 0 {
        bail!("--sample must be at least 1");
    }
    let project = session.project();
    let timeline = &project.performance.timeline;
    let sampled = esk_core::bake::sample_frames(timeline.frames as usize, sample).len();
    let bar = progress_bar(sampled, "baking");
    let baked =
        bake(session.evaluator(), session.playback(), &project.setup, timeline, sample, |done| {
            bar.set_position(done as u64)
        });
    bar.finish_and_clear();
    Ok(baked)
}

impl BakeOptions {
    /// The export settings these flags ask for.
    pub fn export_options(&self) -> ExportOptions {
        ExportOptions {
            reduce: self.reduce,
            rotation_tol_deg: self.value_tol,
            translation_tol: self.translation_tol,
            visual_tol: self.visual_tol,
        }
    }
}

/// Writes a bake as `.glb` or `.bvh`; returns a one-line summary.
pub fn export(
    session: &Session,
    baked: &Bake,
    options: &BakeOptions,
    out: &Path,
    project_path: &Path,
) -> Result<String> {
    let Some(format) = Format::of(out) else {
        bail!("{}: --out writes .glb or .bvh", out.display())
    };
    let clip_name = project_path.file_stem().and_then(|s| s.to_str()).unwrap_or("take");
    let clip_name = clip_name.trim_end_matches(".esk");
    let project_dir = project_path.parent().filter(|d| !d.as_os_str().is_empty());
    let project_dir = project_dir.unwrap_or(Path::new("."));
    let exported = encode(
        session.character(),
        &session.project().character,
        baked,
        &options.export_options(),
        format,
        clip_name,
        Some(project_dir),
        options.runtime.then(|| session.evaluator().program()),
    )?;
    for warning in &exported.warnings {
        eprintln!("warning: {warning}");
    }
    write_atomically(out, &exported.bytes)?;
    Ok(format!("wrote {} to {}", exported.summary, out.display()))
}

#[derive(Debug, Args)]
pub struct StatsArgs {
    /// The project (`.esk.json`).
    pub project: PathBuf,
    /// Sample interval of the sparse bake compared with the dense one.
    #[arg(long, default_value_t = 4)]
    pub sample: usize,
    /// Reduction tolerance as a fraction of each channel's range.
    #[arg(long, default_value_t = DEFAULT_RANGE_FRACTION)]
    pub range_fraction: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run_stats(args: &StatsArgs) -> Result<()> {
    let project_cmd::Opening { session, .. } = project_cmd::open(&args.project)?;
    let name = args.project.file_stem().and_then(|s| s.to_str()).unwrap_or("project");
    let stats = stats_with_progress(&session, args.sample, args.range_fraction)?;
    if args.json {
        print(&(serde_json::to_string_pretty(&stats)? + "\n"))
    } else {
        print(&format_stats(name.trim_end_matches(".esk"), &stats))
    }
}

/// Statistics with a progress bar.
pub fn stats_with_progress(session: &Session, sample: usize, fraction: f64) -> Result<Stats> {
    if sample == 0 || !(fraction > 0.0 && fraction.is_finite()) {
        bail!("--sample must be at least 1 and --range-fraction positive");
    }
    let project = session.project();
    let timeline = &project.performance.timeline;
    let frames = timeline.frames as usize;
    let bar = progress_bar(2 * frames, "statistics");
    let (evaluator, playback) = (session.evaluator(), session.playback());
    let stats = statistics(
        evaluator,
        playback,
        &project.setup,
        timeline,
        sample,
        fraction,
        |stage, done, _| {
            let offset = if stage == "dense bake" { 0 } else { frames };
            bar.set_position(
                (offset + done * if offset == 0 { 1 } else { sample }).min(2 * frames) as u64,
            );
        },
    );
    bar.finish_and_clear();
    Ok(stats)
}

fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

/// Tables 3–5 as text.
pub fn format_stats(name: &str, s: &Stats) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{name}: {} sets ({} synchronizing), {} markers, {} manipulators, {} frames at {} fps",
        s.sets, s.synchronizing_sets, s.markers, s.manipulators, s.frames, s.fps
    );
    let [(i1, p1), (i4, p4)] = s.eq11_paper;
    let [(_, a1), (_, a4)] = s.eq11_animated;
    let _ =
        writeln!(t, "\nEq. 11 keyframes                         interval {i1:<4} interval {i4}");
    let label = format!("paper (6 DOF × {} manipulators)", s.manipulators);
    let _ = writeln!(t, "  {label:<38} {:>10} {:>11}", thousands(p1), thousands(p4));
    let label = format!("animated ({} channels)", s.animated_channels);
    let _ = writeln!(t, "  {label:<38} {:>10} {:>11}", thousands(a1), thousands(a4));
    let _ = writeln!(
        t,
        "\nKey groups after reduction (Hermite keys, tangents fitted per segment, ≤ {:.1} % of \
         each channel's range): {} ({} constant; tangents the curve's slope: {}; linear keys: {})",
        100.0 * s.range_fraction,
        thousands(s.key_groups),
        s.constant_groups,
        thousands(s.key_groups_slope_tangents),
        thousands(s.key_groups_linear)
    );
    let verdict = if s.key_groups < PAPER_IGUANA_KEY_GROUPS {
        format!(
            "{:.0} % fewer",
            100.0 * (1.0 - s.key_groups as f64 / PAPER_IGUANA_KEY_GROUPS as f64)
        )
    } else {
        format!(
            "misses by {:.0} %",
            100.0 * (s.key_groups as f64 / PAPER_IGUANA_KEY_GROUPS as f64 - 1.0)
        )
    };
    let _ = writeln!(
        t,
        "  against Table 4's {} for the iguana: {verdict}; largest error {:.2} % of a channel's range",
        thousands(PAPER_IGUANA_KEY_GROUPS),
        100.0 * s.reduced_max_fraction
    );
    let _ = writeln!(
        t,
        "  at Maya's value tolerance 0.5 read as 0.5° and 0.5 cm (no time tolerance): {}",
        thousands(s.key_groups_maya_like)
    );
    let interval = s.eq11_paper[1].0;
    let _ = writeln!(
        t,
        "\nPer-channel error against the dense bake (units; degrees for r*)\n  {:<22} {:>9} {:>11} {:>10} {:>11} {:>10}",
        "channel",
        "range",
        "reduced max",
        "rmse",
        format!("sample-{interval} max"),
        "rmse"
    );
    for c in s.channels.iter().filter(|c| c.range > 1e-9) {
        let _ = writeln!(
            t,
            "  {:<22} {:>9.4} {:>11.5} {:>10.5} {:>11.5} {:>10.5}",
            format!("{}.{}", c.manipulator, c.channel),
            c.range,
            c.reduced_max,
            c.reduced_rmse,
            c.sampled_max,
            c.sampled_rmse
        );
    }
    t
}
