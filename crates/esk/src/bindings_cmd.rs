//! `esk bindings PROJECT [ACTION]`: list a project's binding table, or set the gamepad preset,
//! release behaviour or clear it, through the command history; saved atomically after an edit.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use esk_core::bindings::{
    BindingTable, ControllerRelease, Mode, OnRelease, RestPoint, two_stick_preset,
};
use esk_core::{Command, Project, SetId};
use esk_io::project;

use crate::inspect::print;
use crate::project_cmd;

#[derive(Debug, Args)]
pub struct BindingsArgs {
    /// The project (`.esk.json`).
    pub project: PathBuf,
    /// Print the table as JSON (the project file's form).
    #[arg(long)]
    pub json: bool,
    #[command(subcommand)]
    pub action: Option<BindingsAction>,
}

#[derive(Debug, Subcommand)]
pub enum BindingsAction {
    /// The default gamepad preset: the left stick and trigger on FIRST, the right ones on
    /// SECOND (controller names; by default the first two top controllers).
    TwoSticks { first: Option<String>, second: Option<String> },
    /// What a controller does when its sources are let go: `hold`, or return to the pass's
    /// start over SECONDS (`--to-marker I`: to its set's marker I).
    Release {
        controller: String,
        /// Seconds to return in; without it the controller holds.
        #[arg(long)]
        return_s: Option<f64>,
        #[arg(long, requires = "return_s")]
        to_marker: Option<usize>,
    },
    /// Removes every binding.
    Clear,
}

fn controller(project: &Project, name: &str) -> Result<SetId> {
    project.setup.set_by_controller(name).with_context(|| {
        let names: Vec<&str> =
            project.setup.sets().map(|(_, s)| s.controller_name.as_str()).collect();
        format!("no controller {name:?} (controllers: {})", names.join(", "))
    })
}

pub fn run(args: &BindingsArgs) -> Result<()> {
    let project_cmd::Opening { mut session, .. } = project_cmd::open(&args.project)?;
    if let Some(action) = &args.action {
        let project = session.project();
        let table = match action {
            BindingsAction::TwoSticks { first, second } => {
                let setup = &project.setup;
                let tops: Vec<SetId> =
                    setup.sets().map(|(id, _)| id).filter(|id| setup.is_top(*id)).collect();
                let pick = |name: &Option<String>, k: usize| match name {
                    Some(name) => controller(project, name),
                    None => tops.get(k).copied().context("fewer than two top controllers"),
                };
                two_stick_preset(pick(first, 0)?, pick(second, 1)?)
            }
            BindingsAction::Release { controller: name, return_s, to_marker } => {
                let set = controller(project, name)?;
                let mut table = project.bindings.clone();
                table.release.retain(|r| r.controller != set);
                if let Some(duration_s) = *return_s {
                    let to = to_marker.map_or(RestPoint::PassStart, RestPoint::Marker);
                    let on_release = OnRelease::Return { to, duration_s };
                    table.release.push(ControllerRelease { controller: set, on_release });
                }
                table
            }
            BindingsAction::Clear => BindingTable::default(),
        };
        if let Err(e) = session.execute(Command::Bindings(table)) {
            bail!("{}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        eprintln!("{}: bindings changed; saved", args.project.display());
    }
    let table = &session.project().bindings;
    if args.json {
        print(&(serde_json::to_string_pretty(table)? + "\n"))
    } else {
        print(&listing(session.project()))
    }
}

fn listing(project: &Project) -> String {
    let name = |set: SetId| project.setup.set(set).map_or("?", |s| s.controller_name.as_str());
    let table = &project.bindings;
    let mut text = String::new();
    if table.bindings.is_empty() {
        text.push_str("no bindings: `esk bindings PROJECT two-sticks` sets the gamepad preset\n");
    }
    for (i, b) in table.bindings.iter().enumerate() {
        let target = b.target.describe(&project.setup, &project.performance);
        let mode = match b.mode {
            Mode::Absolute => "absolute",
            Mode::Rate => "rate",
        };
        let s = &b.shape;
        text.push_str(&format!(
            "{i:>3}  {:<22} -> {target:<24} {mode:<8} scale {} dead zone {} exponent {}{}\n",
            b.source.to_string(),
            s.scale,
            s.dead_zone,
            s.exponent,
            if s.invert { " inverted" } else { "" }
        ));
    }
    for r in &table.release {
        let what = match r.on_release {
            OnRelease::Hold => "holds".to_owned(),
            OnRelease::Return { to: RestPoint::PassStart, duration_s } => {
                format!("returns to the pass's start in {duration_s} s")
            }
            OnRelease::Return { to: RestPoint::Marker(i), duration_s } => {
                format!("returns to marker {i} in {duration_s} s")
            }
        };
        text.push_str(&format!("     {} {what} when let go\n", name(r.controller)));
    }
    text
}
