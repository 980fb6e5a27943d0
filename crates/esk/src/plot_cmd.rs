//! `esk plot PROJECT --out curves.png`: the paper's graph comparison — each performed
//! controller's input over time, above the manipulator channel curves it generates.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use esk_core::bake::bake;

use crate::plot::{Panel, Series, write_png};
use crate::project_cmd;

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The project (`.esk.json`).
    pub project: PathBuf,
    /// The PNG to write.
    #[arg(long)]
    pub out: PathBuf,
    /// How many manipulator channel panels (the most animated, relative to their range kind).
    #[arg(long, default_value_t = 6)]
    pub channels: usize,
}

pub fn run(args: &PlotArgs) -> Result<()> {
    if args.out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref()
        != Some("png")
    {
        bail!("{}: --out writes a .png", args.out.display());
    }
    let project_cmd::Opening { mut session, .. } = project_cmd::open(&args.project)?;
    let frames = session.project().performance.timeline.frames as usize;
    // Controller inputs: every top controller that has layers, in its set frame.
    let setup = session.project().setup.clone();
    let performed: Vec<_> = setup
        .sets()
        .filter(|(id, _)| {
            setup.is_top(*id) && session.project().performance.layers_of(*id).next().is_some()
        })
        .map(|(id, s)| (id, s.controller_name.clone()))
        .collect();
    let mut inputs: Vec<[Vec<f64>; 3]> =
        vec![[Vec::new(), Vec::new(), Vec::new()]; performed.len()];
    for frame in 0..frames {
        let buffers = session.evaluate_at(frame as f64).controllers.clone();
        for (k, (id, _)) in performed.iter().enumerate() {
            let slot = session.evaluator().slot(*id).expect("compiled");
            for axis in 0..3 {
                inputs[k][axis].push(buffers[slot][axis]);
            }
        }
    }
    let mut panels: Vec<Panel> = performed
        .iter()
        .zip(&inputs)
        .map(|((_, name), xyz)| Panel {
            title: format!("controller {name} (input, set frame)"),
            series: ["x", "y", "z"]
                .iter()
                .zip(xyz)
                .map(|(axis, values)| Series {
                    label: (*axis).to_owned(),
                    values: values.clone(),
                    dashed: true,
                })
                .collect(),
        })
        .collect();
    // Generated curves: the manipulators whose channels move most (translations by their range
    // over the character's size, rotations by range over 90°).
    let timeline = &session.project().performance.timeline;
    let baked = bake(session.evaluator(), session.playback(), &setup, timeline, 1, |_| {});
    let size = session.character().rest_extent().max(1e-9);
    let mut ranked: Vec<(f64, usize)> = (0..baked.channels.len())
        .map(|m| {
            let spread = (0..6)
                .map(|c| {
                    let v = baked.dense_channel(m, c);
                    let (lo, hi) =
                        v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                            (l.min(*x), h.max(*x))
                        });
                    (hi - lo) / if c < 3 { size } else { 90.0 }
                })
                .fold(0.0, f64::max);
            (spread, m)
        })
        .collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    for &(spread, m) in ranked.iter().take(args.channels) {
        if spread <= 1e-9 {
            continue;
        }
        let curves = &baked.channels[m];
        // Translations and rotations in separate panels: their units differ.
        for (kind, channels) in [("translation", 0..3), ("rotation, degrees", 3..6)] {
            let series: Vec<Series> = channels
                .map(|c| (["tx", "ty", "tz", "rx", "ry", "rz"][c], baked.dense_channel(m, c)))
                .filter(|(_, v)| {
                    let (lo, hi) =
                        v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                            (l.min(*x), h.max(*x))
                        });
                    hi - lo > 1e-9
                })
                .map(|(label, values)| Series { label: label.to_owned(), values, dashed: false })
                .collect();
            if !series.is_empty() {
                panels.push(Panel { title: format!("manipulator {} {kind}", curves.name), series });
            }
        }
    }
    let name = args.project.file_stem().and_then(|s| s.to_str()).unwrap_or("project");
    let x_label = format!("frames 0-{} at {} fps", frames.saturating_sub(1), baked.fps);
    write_png(
        &args.out,
        &format!("{} - controller input and generated curves", name.trim_end_matches(".esk")),
        &x_label,
        &panels,
    )?;
    eprintln!("wrote {} panels to {}", panels.len(), args.out.display());
    Ok(())
}
