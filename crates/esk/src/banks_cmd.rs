//! `esk banks PROJECT [ACTION]`: list a project's banks (motion categories), their sets and
//! the bank lane, or edit them through the command history; saved atomically after an edit.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use esk_core::banks::{BankSwitch, insert};
use esk_core::inertialize::DEFAULT_HALF_LIFE_S;
use esk_core::{BankId, Command, Project};
use esk_io::project;

use crate::inspect::print;
use crate::project_cmd;

#[derive(Debug, Args)]
pub struct BanksArgs {
    /// The project (`.esk.json`).
    pub project: PathBuf,
    /// Print the banks and the lane as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(subcommand)]
    pub action: Option<BanksAction>,
}

#[derive(Debug, Subcommand)]
pub enum BanksAction {
    /// Adds an empty bank.
    Add { name: String },
    /// Renames a bank.
    Rename { bank: String, name: String },
    /// Deletes a bank that holds no set and that no switch plays.
    Remove { bank: String },
    /// Moves a top set and every set below it to BANK.
    Move { set: String, bank: String },
    /// From FRAME on BANK plays (a switch already at FRAME is replaced); the old bank's pose
    /// decays into it with the half-life.
    Switch {
        frame: f64,
        bank: String,
        /// Seconds in which the difference from the old bank halves (0: a cut).
        #[arg(long, default_value_t = DEFAULT_HALF_LIFE_S)]
        half_life: f64,
    },
    /// Deletes the switch at FRAME.
    Unswitch { frame: f64 },
}

fn bank(project: &Project, name: &str) -> Result<BankId> {
    project.setup.bank_by_name(name).with_context(|| {
        let names: Vec<&str> = project.setup.banks().map(|(_, b)| b.name.as_str()).collect();
        format!("no bank {name:?} (banks: {})", names.join(", "))
    })
}

/// The command an action makes, read against the project as it is.
fn command(project: &Project, action: &BanksAction) -> Result<Command> {
    let setup = &project.setup;
    let lane = project.performance.bank_switches();
    Ok(match action {
        BanksAction::Add { name } => Command::BankAdd { name: name.clone() },
        BanksAction::Rename { bank: old, name } => {
            Command::BankRename { bank: bank(project, old)?, name: name.clone() }
        }
        BanksAction::Remove { bank: name } => Command::BankRemove(bank(project, name)?),
        BanksAction::Move { set, bank: name } => {
            let id = setup.set_by_name(set).with_context(|| {
                let names: Vec<&str> = setup.sets().map(|(_, s)| s.name.as_str()).collect();
                format!("no set {set:?} (sets: {})", names.join(", "))
            })?;
            Command::SetBank { set: id, bank: bank(project, name)? }
        }
        BanksAction::Switch { frame, bank: name, half_life } => {
            let mut lane = lane.to_vec();
            let switch =
                BankSwitch { frame: *frame, bank: bank(project, name)?, half_life_s: *half_life };
            insert(&mut lane, switch);
            Command::BankSwitches(lane)
        }
        BanksAction::Unswitch { frame } => {
            let mut lane = lane.to_vec();
            let before = lane.len();
            lane.retain(|s| (s.frame - frame).abs() > 1e-9);
            if lane.len() == before {
                let frames: Vec<String> = project
                    .performance
                    .bank_switches()
                    .iter()
                    .map(|s| s.frame.to_string())
                    .collect();
                bail!("no switch at frame {frame} (switches at: {})", frames.join(", "));
            }
            Command::BankSwitches(lane)
        }
    })
}

pub fn run(args: &BanksArgs) -> Result<()> {
    let project_cmd::Opening { mut session, .. } = project_cmd::open(&args.project)?;
    if let Some(action) = &args.action {
        let edit = command(session.project(), action)
            .with_context(|| args.project.display().to_string())?;
        let label = edit.label();
        if let Err(e) = session.execute(edit) {
            bail!("{}: {label}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        eprintln!("{}: {label}; saved", args.project.display());
    }
    let project = session.project();
    if args.json {
        let banks: Vec<_> = project
            .setup
            .banks()
            .map(|(id, b)| {
                let sets: Vec<&str> =
                    project.setup.sets_in(id).map(|(_, s)| s.name.as_str()).collect();
                serde_json::json!({ "id": id.0, "name": b.name, "sets": sets })
            })
            .collect();
        let lane = project.performance.bank_switches();
        let json = serde_json::json!({ "banks": banks, "bank_switches": lane });
        print(&(serde_json::to_string_pretty(&json)? + "\n"))
    } else {
        print(&listing(project))
    }
}

fn listing(project: &Project) -> String {
    let setup = &project.setup;
    let mut text = String::new();
    for (id, b) in setup.banks() {
        let sets: Vec<&str> = setup.sets_in(id).map(|(_, s)| s.name.as_str()).collect();
        let sets = if sets.is_empty() { "no sets".to_owned() } else { sets.join(", ") };
        let _ = writeln!(text, "bank {:>2} {:<12} {sets}", id.0, format!("{:?}", b.name));
    }
    let lane = project.performance.bank_switches();
    let first = setup.bank(setup.first_bank()).map_or("?", |b| b.name.as_str());
    if lane.is_empty() {
        let _ = writeln!(text, "no switches: {first:?} plays throughout");
    } else {
        let _ = writeln!(text, "from frame 0 {first:?} plays");
    }
    for s in lane {
        let name = setup.bank(s.bank).map_or("?", |b| b.name.as_str());
        let _ = writeln!(
            text,
            "at frame {:>7} switch to {:<12} half-life {} s",
            s.frame,
            format!("{name:?}"),
            s.half_life_s
        );
    }
    text
}
