//! `esk setup PROJECT [ACTION]`: list a project's sets and manipulators, or remove a
//! manipulator (out of its set first, marker columns included) through the history.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use esk_core::{Command, Session, SetKind};
use esk_io::project;

use crate::inspect::print;
use crate::project_cmd;

#[derive(Debug, Args)]
pub struct SetupArgs {
    /// The project (`.esk.json`).
    pub project: PathBuf,
    #[command(subcommand)]
    pub action: Option<SetupAction>,
}

#[derive(Debug, Subcommand)]
pub enum SetupAction {
    /// Remove a manipulator: from its set (with its column of every marker), then the rig.
    RemoveManipulator { name: String },
    /// Make a set's mirror image on the other side: the paired manipulators (made when
    /// missing), the controller and every marker reflected across the character's mirror plane;
    /// the new set's name swaps the side word. One undoable edit, saved atomically.
    Mirror { set: String },
}

pub fn run(args: &SetupArgs) -> Result<()> {
    let project_cmd::Opening { mut session, .. } = project_cmd::open(&args.project)?;
    if let Some(SetupAction::Mirror { set }) = &args.action {
        let setup = &session.project().setup;
        let Some(id) = setup.set_by_name(set) else {
            let names: Vec<String> = setup.sets().map(|(_, s)| s.name.clone()).collect();
            bail!("no set {set:?} (sets: {})", names.join(", "));
        };
        let character = session.character();
        let rig = esk_core::suggest::Rig::new(&character.skeleton, &character.rest_model);
        let mirrored = esk_core::suggest::MirrorMap::new(&rig)
            .and_then(|map| esk_core::suggest::mirror_set(setup, character, &map, id));
        let batch = match mirrored {
            Ok(batch) => batch,
            Err(e) => bail!("{}: mirroring {set:?}: {e}", args.project.display()),
        };
        if let Err(e) = session.execute(batch) {
            bail!("{}: mirroring {set:?}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        let name = esk_core::suggest::mirrored_name(set);
        eprintln!("{}: mirrored {set:?} as {name:?}; saved", args.project.display());
    }
    if let Some(SetupAction::RemoveManipulator { name }) = &args.action {
        let setup = &session.project().setup;
        let Some(id) = setup.manipulator_by_name(name) else {
            let names: Vec<String> = setup.manipulators().map(|(_, m)| m.name.clone()).collect();
            bail!("no manipulator {name:?} (manipulators: {})", names.join(", "));
        };
        let mut steps = Vec::new();
        if let Some(set) = setup.set_of_manipulator(id) {
            steps.push(Command::SetRemoveManipulator { set, manipulator: id });
        }
        steps.push(Command::ManipulatorRemove(id));
        if let Err(e) = session.execute(Command::Batch(steps)) {
            bail!("{}: removing {name:?}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        eprintln!("{}: removed manipulator {name:?}; saved", args.project.display());
    }
    print(&listing(&session))
}

fn listing(session: &Session) -> String {
    let setup = &session.project().setup;
    let mut text = String::new();
    for (id, set) in setup.sets() {
        let (kind, members): (&str, Vec<String>) = match &set.kind {
            SetKind::Individual { manipulators } => (
                "individual",
                manipulators
                    .iter()
                    .filter_map(|m| setup.manipulator(*m).ok().map(|m| m.name.clone()))
                    .collect(),
            ),
            SetKind::Synchronizing { children } => (
                "synchronizing",
                children
                    .iter()
                    .filter_map(|c| setup.set(*c).ok().map(|s| s.controller_name.clone()))
                    .collect(),
            ),
        };
        let top = if setup.is_top(id) { ", top" } else { "" };
        let _ = writeln!(
            text,
            "set {:>2} {:<20} controller {:<18} {kind}{top}, {} markers: {}",
            id.0,
            format!("{:?}", set.name),
            format!("{:?}", set.controller_name),
            set.markers.len(),
            members.join(", ")
        );
    }
    let free: Vec<String> = setup
        .manipulators()
        .filter(|(id, _)| setup.set_of_manipulator(*id).is_none())
        .map(|(_, m)| m.name.clone())
        .collect();
    let _ = writeln!(
        text,
        "{} manipulators{}",
        setup.manipulators().count(),
        if free.is_empty() {
            String::new()
        } else {
            format!(" ({} in no set: {})", free.len(), free.join(", "))
        }
    );
    text
}
