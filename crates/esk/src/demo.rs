//! `esk demo NAME`: one of the paper's demos as a built-in project — its statistics printed,
//! its bake written as an animation file (glTF binary or BVH) and/or a CSV of every
//! manipulator channel.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use esk_core::Session;
use esk_core::bake::Bake;
use esk_core::paper::stats::DEFAULT_RANGE_FRACTION;
use esk_creatures::Demo;
use esk_creatures::demos::Tail;

use crate::bake_cmd::{BakeOptions, bake_with_progress, export, format_stats, stats_with_progress};
use crate::convert::write_atomically;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Which demo: iguana (the crawling iguana, 8 sets, 700 frames), running-man,
    /// running-man-exaggerated, fish, mouse, or story (the humanoid stands, walks, runs and
    /// stops: four banks of sets, three switches, its figures checked).
    pub name: String,
    /// Write the baked animation here: `.glb` (the creature's skinned body with the clip, for
    /// Blender, Godot, Unity, three.js) or `.bvh`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write every manipulator channel per frame to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Also save the demo as a project to open, edit and re-bake.
    #[arg(long)]
    pub project: Option<PathBuf>,
    /// The iguana's tail: `ik` (the paper's tail IK handle, which curls the chain) or `curve`
    /// (a curve manipulator through four control points; the statistics then compare the two).
    #[arg(long, value_enum, default_value_t = TailArg::Ik)]
    pub tail: TailArg,
    #[command(flatten)]
    pub bake: BakeOptions,
}

/// `--tail`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TailArg {
    Ik,
    Curve,
}

pub fn run(args: &DemoArgs) -> Result<()> {
    let Some(demo) = Demo::from_name(&args.name) else {
        let names: Vec<&str> = Demo::ALL.iter().map(|d| d.name()).collect();
        bail!("unknown demo {:?}; available: {}", args.name, names.join(", "));
    };
    if args.out.is_none() && args.csv.is_none() && args.project.is_none() {
        bail!(
            "nothing to write: pass --out FILE.glb|FILE.bvh, --csv FILE.csv and/or --project FILE"
        );
    }
    if args.tail == TailArg::Curve && demo != Demo::Iguana {
        bail!("--tail curve is the iguana's: the {} demo has no tail variant", demo.name());
    }
    let (character, project) = match args.tail {
        TailArg::Curve => esk_creatures::demos::crawling_iguana_with(Tail::Curve),
        TailArg::Ik => demo.build(),
    };
    let tail_comparison =
        (args.tail == TailArg::Curve).then(|| compare_tails(&character, &project)).transpose()?;
    if let Some(path) = &args.project {
        esk_io::project::save(path, &project)?;
        eprintln!("saved the {} demo project to {}", demo.name(), path.display());
    }
    let story = if demo == Demo::Story {
        Some(esk_creatures::story::measure(&character, &project).context("measuring the story")?)
    } else {
        None
    };
    let session = Session::new(project, character).context("compiling the demo")?;
    let stats = stats_with_progress(&session, 4, DEFAULT_RANGE_FRACTION)?;
    print!("{}", format_stats(demo.name(), &stats));
    if let Some(text) = &tail_comparison {
        print!("{text}");
    }
    let baked = bake_with_progress(&session, args.bake.sample)?;
    if let Some(path) = &args.csv {
        write_atomically(path, channels_csv(&baked).as_bytes())?;
        eprintln!(
            "wrote {} frames × {} channels of {} manipulators to {}",
            baked.sampled.len(),
            baked.channels.len() * 6,
            baked.channels.len(),
            path.display()
        );
    }
    if let Some(path) = &args.out {
        let name = PathBuf::from(format!("{}.esk.json", demo.name()));
        eprintln!("{}", export(&session, &baked, &args.bake, path, &name)?);
    }
    if let Some(figures) = &story {
        let (text, failed) = story_report(figures);
        print!("{text}");
        if failed > 0 {
            bail!("{failed} of the story's checks failed");
        }
    }
    Ok(())
}

/// The story's figures, each check with its bound; returns the text and how many failed.
fn story_report(f: &esk_creatures::story::StoryFigures) -> (String, usize) {
    let mut t = String::from("\nstory: stand, walk, run, stop (four banks, three switches)\n");
    let mut failed = 0;
    let mut check = |t: &mut String, ok: bool, line: String| {
        failed += usize::from(!ok);
        let _ = writeln!(t, "  {} {line}", if ok { "ok    " } else { "FAILED" });
    };
    let [stand, walk, run] = f.speeds;
    check(
        &mut t,
        f.stands_still(),
        format!("standing {stand:.4} m/s, under 1 % of walking ({walk:.3} m/s)"),
    );
    check(
        &mut t,
        f.runs_faster(),
        format!("running {run:.3} m/s, {:.2}× walking (more than 1.3×)", run / walk),
    );
    let [w, r] = f.antiphase_deg;
    check(
        &mut t,
        f.in_antiphase(),
        format!("feet {w:.1}° apart walking, {r:.1}° running (180 ± 15°)"),
    );
    let [ws, rs] = f.slide;
    let [wu, ru] = f.slide_unpinned;
    check(
        &mut t,
        ws < 0.01 && rs < 0.01,
        format!(
            "stance-foot slide {:.2} % of body speed walking, {:.2} % running (under 1 %; \
             without contacts {:.1} % and {:.1} %)",
            100.0 * ws,
            100.0 * rs,
            100.0 * wu,
            100.0 * ru
        ),
    );
    let (spans, speed) = f.contacts;
    check(
        &mut t,
        spans > 0 && speed < 1e-6,
        format!(
            "{spans} contact spans, the pinned foot at most {speed:.1e} m/s inside them (under 1e-6)"
        ),
    );
    for s in &f.switches {
        check(
            &mut t,
            s.passes(),
            format!(
                "switch at frame {}: joints step {:.4} (banks up to {:.4}), velocity changes \
                 {:.4} per frame (≤ {}× the banks' {:.4})",
                s.frame,
                s.step,
                s.bank_step,
                s.velocity_change,
                esk_core::banks::VELOCITY_CHANGE_BOUND,
                s.bank_velocity_change
            ),
        );
    }
    (t, failed)
}

/// Every manipulator channel per baked frame: tx ty tz in scene units, rx ry rz in degrees
/// (the manipulator's rotate order, unwrapped frame to frame).
fn channels_csv(baked: &Bake) -> String {
    let mut out = String::from("frame,time_s");
    for curves in &baked.channels {
        for channel in ["tx", "ty", "tz", "rx_deg", "ry_deg", "rz_deg"] {
            let _ = write!(out, ",{}.{channel}", curves.name);
        }
    }
    out.push('\n');
    for (k, frame) in baked.sampled.iter().enumerate() {
        let _ = write!(out, "{frame},{:.6}", *frame as f64 / f64::from(baked.fps));
        for curves in &baked.channels {
            let v = curves.values[k];
            let _ = write!(
                out,
                ",{:.6},{:.6},{:.6},{:.4},{:.4},{:.4}",
                v[0], v[1], v[2], v[3], v[4], v[5]
            );
        }
        out.push('\n');
    }
    out
}

/// The curve tail against the paper's IK curl over the whole performance: how far apart the
/// tail joints are, and how the two bend (largest bend between bones, and how often the bend
/// changes side along the tail: an S where the curl only curls).
fn compare_tails(character: &esk_core::Character, curve: &esk_core::Project) -> Result<String> {
    let (ik_character, ik) = esk_creatures::demos::crawling_iguana();
    let mut curve_session = Session::new(curve.clone(), character.clone()).context("curve tail")?;
    let mut ik_session = Session::new(ik, ik_character).context("IK tail")?;
    let skeleton = &character.skeleton;
    let tail: Vec<usize> = ["tail1", "tail2", "tail3", "tail4", "tail5", "tail6", "tail7"]
        .iter()
        .filter_map(|n| skeleton.find(n).map(|j| j.index()))
        .collect();
    let frames = curve.performance.timeline.frames;
    let (mut sum, mut worst) = (0.0, 0.0f64);
    let mut bends = [0.0f64; 2];
    let mut sign_changes = [0usize; 2];
    let length: f64 = {
        let rest = &character.rest_model;
        tail.windows(2).map(|w| rest[w[0]].translation.distance(rest[w[1]].translation)).sum()
    };
    for frame in 0..frames {
        let a: Vec<glam::DVec3> = tail
            .iter()
            .map(|j| curve_session.evaluate_at(f64::from(frame)).model_from_joint[*j].translation)
            .collect();
        let b: Vec<glam::DVec3> = tail
            .iter()
            .map(|j| ik_session.evaluate_at(f64::from(frame)).model_from_joint[*j].translation)
            .collect();
        for (p, q) in a.iter().zip(&b) {
            let d = p.distance(*q);
            sum += d;
            worst = worst.max(d);
        }
        for (k, joints) in [&a, &b].into_iter().enumerate() {
            let bones: Vec<glam::DVec3> = joints.windows(2).map(|w| w[1] - w[0]).collect();
            let turns: Vec<glam::DVec3> = bones.windows(2).map(|w| w[0].cross(w[1])).collect();
            for w in bones.windows(2) {
                bends[k] = bends[k].max(w[0].angle_between(w[1]).to_degrees());
            }
            sign_changes[k] += turns.windows(2).filter(|t| t[0].dot(t[1]) < 0.0).count();
        }
    }
    let samples = f64::from(frames) * tail.len() as f64;
    let mut text = String::new();
    writeln!(text, "\nTail as a curve manipulator vs the paper's IK curl, {frames} frames:")?;
    writeln!(
        text,
        "  tail joints apart: mean {:.1} mm, max {:.1} mm (the tail is {:.0} mm long)",
        1e3 * sum / samples,
        1e3 * worst,
        1e3 * length
    )?;
    writeln!(
        text,
        "  largest bend between bones: curve {:.1}°, curl {:.1}°; the bend changes side along the tail {:.2} times a frame (curve) vs {:.2} (curl)",
        bends[0],
        bends[1],
        sign_changes[0] as f64 / f64::from(frames),
        sign_changes[1] as f64 / f64::from(frames)
    )?;
    Ok(text)
}
