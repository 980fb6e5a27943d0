//! `esk demo`: a built-in setup driven by its scripted performance, written as CSV.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use esk_core::creatures::{IguanaScript, iguana_setup};
use esk_core::{EvalBuffers, Evaluator, ManipulatorKind, Setup};
use esk_rig::EulerOrder;
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Which demo: `iguana` (the paper's crawling iguana, 8 sets, 30 spatial keyframes).
    pub name: String,
    /// Write every manipulator channel per frame to this CSV file.
    #[arg(long)]
    pub csv: PathBuf,
    /// Number of frames to evaluate.
    #[arg(long, default_value_t = 700)]
    pub frames: usize,
    /// Frame rate in frames per second.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
}

pub fn run(args: &DemoArgs) -> Result<()> {
    if args.name != "iguana" {
        bail!("unknown demo {:?}; available: iguana", args.name);
    }
    if !(args.fps.is_finite() && args.fps > 0.0) {
        bail!("--fps must be a positive number, got {}", args.fps);
    }
    let (character, setup) = iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).context("compiling the iguana setup")?;
    let script =
        IguanaScript::new(&setup, &evaluator).context("the iguana setup lacks a top controller")?;
    let file =
        File::create(&args.csv).with_context(|| format!("creating {}", args.csv.display()))?;
    let mut out = BufWriter::new(file);
    let columns = Columns::new(&setup, &evaluator);
    columns.header(&mut out)?;
    let bar = ProgressBar::new(args.frames as u64).with_style(
        ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} frames").expect("valid template"),
    );
    bar.set_message("evaluating");
    let mut buffers = evaluator.buffers();
    let mut input = evaluator.rest_input();
    let mut previous: Vec<DVec3> = Vec::new();
    for frame in 0..args.frames {
        let time_s = frame as f64 / args.fps;
        script.input_at(time_s, &mut input);
        evaluator.evaluate(&input, &mut buffers);
        columns.row(&mut out, frame, time_s, &buffers, &mut previous)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    out.flush().with_context(|| format!("writing {}", args.csv.display()))?;
    eprintln!(
        "wrote {} frames × {} channels of {} manipulators to {}",
        args.frames,
        columns.manipulators.len() * 6,
        columns.manipulators.len(),
        args.csv.display()
    );
    Ok(())
}

/// The CSV layout: per manipulator tx ty tz (scene units) and rx ry rz (degrees, in the
/// manipulator's rotate order, unwrapped frame to frame).
struct Columns {
    manipulators: Vec<(String, usize, EulerOrder)>,
}

impl Columns {
    fn new(setup: &Setup, evaluator: &Evaluator) -> Self {
        let manipulators = setup
            .manipulators()
            .map(|(id, m)| {
                let order = match m.kind {
                    ManipulatorKind::Joint { rotate_order, .. } => rotate_order,
                    _ => EulerOrder::Xyz,
                };
                (m.name.clone(), evaluator.manipulator_slot(id).expect("compiled"), order)
            })
            .collect();
        Self { manipulators }
    }

    fn header(&self, out: &mut impl Write) -> Result<()> {
        write!(out, "frame,time_s")?;
        for (name, _, _) in &self.manipulators {
            for channel in ["tx", "ty", "tz", "rx_deg", "ry_deg", "rz_deg"] {
                write!(out, ",{name}.{channel}")?;
            }
        }
        writeln!(out)?;
        Ok(())
    }

    fn row(
        &self,
        out: &mut impl Write,
        frame: usize,
        time_s: f64,
        buffers: &EvalBuffers,
        previous: &mut Vec<DVec3>,
    ) -> Result<()> {
        write!(out, "{frame},{time_s:.6}")?;
        previous.resize(self.manipulators.len(), DVec3::NAN);
        for (i, (_, slot, order)) in self.manipulators.iter().enumerate() {
            let value = buffers.values[*slot];
            let mut angles = order.from_quat(value.rotation);
            if previous[i].is_finite() {
                angles = unwrap3(angles, previous[i]);
            }
            previous[i] = angles;
            let t = value.translation;
            let r = angles * (180.0 / std::f64::consts::PI);
            write!(out, ",{:.6},{:.6},{:.6},{:.4},{:.4},{:.4}", t.x, t.y, t.z, r.x, r.y, r.z)?;
        }
        writeln!(out)?;
        Ok(())
    }
}

fn unwrap3(angles: DVec3, near: DVec3) -> DVec3 {
    use esk_core::rotation::unwrap_near;
    DVec3::new(
        unwrap_near(angles.x, near.x),
        unwrap_near(angles.y, near.y),
        unwrap_near(angles.z, near.z),
    )
}
