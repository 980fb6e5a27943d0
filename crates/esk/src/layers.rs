//! `esk layers PROJECT [ACTION]`: list a project's layers, or mute, solo, weight, rename,
//! delete or reduce one, through the command history; the project is saved atomically after
//! an edit.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use esk_core::{Command, LayerId, LayerSource, Session};
use esk_io::project;

use crate::inspect::print;
use crate::project_cmd;

#[derive(Debug, Args)]
pub struct LayersArgs {
    /// The project (`.esk.json`).
    pub project: PathBuf,
    /// Print the listing as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(subcommand)]
    pub action: Option<LayerAction>,
}

#[derive(Debug, Subcommand)]
pub enum LayerAction {
    /// Silence a layer.
    Mute {
        layer: u32,
    },
    Unmute {
        layer: u32,
    },
    /// Play only this controller's soloed layers.
    Solo {
        layer: u32,
    },
    Unsolo {
        layer: u32,
    },
    /// Scale a layer's displacement (additive) or its lerp (replace).
    Weight {
        layer: u32,
        weight: f64,
    },
    Rename {
        layer: u32,
        name: String,
    },
    Delete {
        layer: u32,
    },
    /// Reduce a recorded take to Catmull-Rom controller keys.
    ToKeys {
        layer: u32,
        /// Largest distance from the take, scene units.
        #[arg(long, default_value_t = 1e-3)]
        tolerance: f64,
    },
}

pub fn run(args: &LayersArgs) -> Result<()> {
    let project_cmd::Opening { mut session, recovered_samples, .. } =
        project_cmd::open(&args.project)?;
    if let Some(action) = &args.action {
        let command = match *action {
            LayerAction::Mute { layer } => {
                Command::LayerMute { layer: LayerId(layer), muted: true }
            }
            LayerAction::Unmute { layer } => {
                Command::LayerMute { layer: LayerId(layer), muted: false }
            }
            LayerAction::Solo { layer } => Command::LayerSolo { layer: LayerId(layer), solo: true },
            LayerAction::Unsolo { layer } => {
                Command::LayerSolo { layer: LayerId(layer), solo: false }
            }
            LayerAction::Weight { layer, weight } => {
                Command::LayerWeight { layer: LayerId(layer), weight }
            }
            LayerAction::Rename { layer, ref name } => {
                Command::LayerRename { layer: LayerId(layer), name: name.clone() }
            }
            LayerAction::Delete { layer } => Command::LayerRemove(LayerId(layer)),
            LayerAction::ToKeys { layer, tolerance } => {
                Command::LayerToKeys { layer: LayerId(layer), tolerance }
            }
        };
        let label = command.label();
        if let Err(e) = session.execute(command) {
            bail!("{}: {label}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        eprintln!("{}: {label}; saved", args.project.display());
    } else if !recovered_samples.is_empty() {
        eprintln!(
            "note: recovered layers are not saved yet; `esk recover {}` keeps them",
            args.project.display()
        );
    }
    if args.json {
        print(&(serde_json::to_string_pretty(&listing_json(&session))? + "\n"))
    } else {
        print(&listing(&session))
    }
}

fn source_summary(source: &LayerSource) -> String {
    match source {
        LayerSource::Path(path) => format!("take, {} frames", path.positions.len()),
        LayerSource::Keys(curve) => format!("{} keys", curve.keys.len()),
    }
}

fn listing(session: &Session) -> String {
    let project = session.project();
    let mut text = String::new();
    let layers: Vec<_> = project.performance.layers().collect();
    if layers.is_empty() {
        text.push_str("no layers yet: `esk record PROJECT --script DRAGS.json` performs some\n");
    }
    for (id, layer) in layers {
        let controller =
            project.setup.set(layer.controller).map_or("?", |s| s.controller_name.as_str());
        let span = layer.span();
        let flags = [(layer.muted, "muted"), (layer.solo, "solo"), (layer.periodic, "periodic")]
            .iter()
            .filter(|(on, _)| *on)
            .map(|(_, f)| *f)
            .collect::<Vec<_>>()
            .join(", ");
        text.push_str(&format!(
            "{:>3}  {:<12} {:<24} {:<8} w={:<5} frames {:>6.1}–{:<6.1} {}{}\n",
            id.0,
            controller,
            format!("{:?}", layer.name),
            format!("{:?}", layer.mode).to_lowercase(),
            layer.weight,
            span.start,
            span.end,
            source_summary(&layer.source),
            if flags.is_empty() { String::new() } else { format!(" [{flags}]") },
        ));
    }
    text
}

fn listing_json(session: &Session) -> serde_json::Value {
    let project = session.project();
    let layers: Vec<serde_json::Value> = project
        .performance
        .layers()
        .map(|(id, layer)| {
            let span = layer.span();
            let (kind, count) = match &layer.source {
                LayerSource::Path(path) => ("take", path.positions.len()),
                LayerSource::Keys(curve) => ("keys", curve.keys.len()),
            };
            serde_json::json!({
                "id": id.0,
                "name": layer.name,
                "controller": project.setup.set(layer.controller).map_or("?", |s| s.controller_name.as_str()),
                "mode": format!("{:?}", layer.mode).to_lowercase(),
                "weight": layer.weight,
                "muted": layer.muted,
                "solo": layer.solo,
                "periodic": layer.periodic,
                "start_frame": span.start,
                "end_frame": span.end,
                "source": kind,
                "count": count,
            })
        })
        .collect();
    serde_json::json!({ "fps": project.performance.timeline.fps, "layers": layers })
}
