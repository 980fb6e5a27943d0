//! `esk demo`: a built-in setup driven by its scripted performance, written as an animation
//! file (glTF binary or BVH) and/or a CSV of every manipulator channel.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use esk_core::creatures::{Creature, IguanaScript, iguana_setup};
use esk_core::{EvalBuffers, Evaluator, ManipulatorKind, Setup};
use esk_io::{BvhWriteOptions, GltfClip, GltfScene, Motion, write_scene_glb};
use esk_rig::{EulerOrder, JointId};
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};

use crate::convert::write_atomically;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Which demo: `iguana` (the paper's crawling iguana, 8 sets, 30 spatial keyframes).
    pub name: String,
    /// Write the baked animation here: `.glb` (Blender, Godot, Unity, three.js) or `.bvh`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write every manipulator channel per frame to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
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
    if args.out.is_none() && args.csv.is_none() {
        bail!("nothing to write: pass --out FILE.glb|FILE.bvh and/or --csv FILE.csv");
    }
    let (character, setup) = iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).context("compiling the iguana setup")?;
    let script =
        IguanaScript::new(&setup, &evaluator).context("the iguana setup lacks a top controller")?;
    let columns = Columns::new(&setup, &evaluator);
    let mut csv = String::new();
    columns.header(&mut csv);
    let bar = ProgressBar::new(args.frames as u64).with_style(
        ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} frames").expect("valid template"),
    );
    bar.set_message("evaluating");
    let mut buffers = evaluator.buffers();
    let mut input = evaluator.rest_input();
    let mut previous: Vec<DVec3> = Vec::new();
    let mut locals = Vec::with_capacity(args.frames * character.skeleton.len());
    for frame in 0..args.frames {
        let time_s = frame as f64 / args.fps;
        script.input_at(time_s, &mut input);
        evaluator.evaluate(&input, &mut buffers);
        columns.row(&mut csv, frame, time_s, &buffers, &mut previous);
        locals.extend_from_slice(&buffers.locals);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(path) = &args.csv {
        write_atomically(path, csv.as_bytes())?;
        let manipulators = columns.manipulators.len();
        eprintln!(
            "wrote {} frames × {} channels of {manipulators} manipulators to {}",
            args.frames,
            manipulators * 6,
            path.display()
        );
    }
    if let Some(path) = &args.out {
        let motion = Motion {
            skeleton: character.skeleton,
            end_sites: Vec::new(),
            locals,
            frame_time_s: 1.0 / args.fps,
        };
        let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let bytes = match extension.as_deref() {
            // The character itself (skinned body) with the baked crawl.
            Some("glb") => {
                let mesh = Creature::Iguana.mesh();
                let mut scene = GltfScene::from_skinned_mesh(
                    "iguana",
                    &motion.skeleton,
                    &character.rest_model,
                    &mesh.positions,
                    &mesh.normals,
                    &mesh.triangles,
                    &mesh.influences,
                );
                scene.clips.push(GltfClip::from_motion(&motion, "crawl", JointId::index));
                write_scene_glb(&scene).0
            }
            Some("bvh") => motion.to_bvh(&BvhWriteOptions::default()).0.into_bytes(),
            _ => bail!("{}: --out writes .glb or .bvh", path.display()),
        };
        write_atomically(path, &bytes)?;
        eprintln!(
            "wrote {} frames of {} joints to {}",
            args.frames,
            motion.skeleton.len(),
            path.display()
        );
    }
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

    fn header(&self, out: &mut String) {
        out.push_str("frame,time_s");
        for (name, _, _) in &self.manipulators {
            for channel in ["tx", "ty", "tz", "rx_deg", "ry_deg", "rz_deg"] {
                let _ = write!(out, ",{name}.{channel}");
            }
        }
        out.push('\n');
    }

    fn row(
        &self,
        out: &mut String,
        frame: usize,
        time_s: f64,
        buffers: &EvalBuffers,
        previous: &mut Vec<DVec3>,
    ) {
        let _ = write!(out, "{frame},{time_s:.6}");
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
            let _ =
                write!(out, ",{:.6},{:.6},{:.6},{:.4},{:.4},{:.4}", t.x, t.y, t.z, r.x, r.y, r.z);
        }
        out.push('\n');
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
