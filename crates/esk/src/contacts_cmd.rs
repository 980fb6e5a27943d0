//! `esk contacts PROJECT [ACTION]`: list where planted feet are pinned, find the contacts
//! again from the motion, or clear them; through the command history, saved atomically.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use esk_core::contacts::{ContactSettings, Contacts, detect};
use esk_core::{Command, Project};
use esk_io::project;

use crate::inspect::print;
use crate::project_cmd;

#[derive(Debug, Args)]
pub struct ContactsArgs {
    /// The project (`.esk.json`).
    pub project: PathBuf,
    /// Print the contacts as JSON (the project file's form).
    #[arg(long)]
    pub json: bool,
    #[command(subcommand)]
    pub action: Option<ContactsAction>,
}

#[derive(Debug, Subcommand)]
pub enum ContactsAction {
    /// Finds every planted IK handle's contacts from the motion as it plays (replacing the
    /// ones there). Defaults scale with the character's size.
    Detect {
        /// A foot is down within this height above the lowest it gets, scene units
        /// (default 2 % of the character's size).
        #[arg(long)]
        band: Option<f64>,
        /// …and slower than this, scene units per second (default 15 % of its size a second).
        #[arg(long)]
        speed: Option<f64>,
        /// It lifts off past this multiple of the band and the speed.
        #[arg(long, default_value_t = 1.5)]
        hysteresis: f64,
        /// Spans shorter than this many frames are dropped.
        #[arg(long, default_value_t = 3.0)]
        min_frames: f64,
        /// Frames over which a pin takes hold and lets go.
        #[arg(long, default_value_t = 3.0)]
        blend_frames: f64,
    },
    /// Removes every contact (the feet play as the sets put them).
    Clear,
}

pub fn run(args: &ContactsArgs) -> Result<()> {
    let project_cmd::Opening { mut session, .. } = project_cmd::open(&args.project)?;
    if let Some(action) = &args.action {
        let contacts = match action {
            ContactsAction::Detect { band, speed, hysteresis, min_frames, blend_frames } => {
                let size = session.character().rest_extent();
                let defaults = ContactSettings::for_size(size);
                let settings = ContactSettings {
                    band: band.unwrap_or(defaults.band),
                    speed: speed.unwrap_or(defaults.speed),
                    hysteresis: *hysteresis,
                    min_frames: *min_frames,
                    blend_frames: *blend_frames,
                };
                // Found from the motion without the contacts there now.
                let mut bare = session.project().clone();
                let none = Contacts { settings, tracks: Vec::new() };
                if let Err(e) = bare.performance.contacts_set(none) {
                    bail!("{}: {e}", args.project.display());
                }
                detect(session.character(), &bare, settings)?
            }
            ContactsAction::Clear => {
                Contacts { tracks: Vec::new(), ..session.project().performance.contacts().clone() }
            }
        };
        if let Err(e) = session.execute(Command::Contacts(contacts)) {
            bail!("{}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        eprintln!("{}: contacts changed; saved", args.project.display());
    }
    let contacts = session.project().performance.contacts();
    if args.json {
        print(&(serde_json::to_string_pretty(contacts)? + "\n"))
    } else {
        print(&listing(session.project()))
    }
}

fn listing(project: &Project) -> String {
    let contacts = project.performance.contacts();
    let s = &contacts.settings;
    let mut text = format!(
        "band {}, speed {} /s, hysteresis {}, spans of {}+ frames, blends of {} frames\n",
        s.band, s.speed, s.hysteresis, s.min_frames, s.blend_frames
    );
    if contacts.tracks.is_empty() {
        text.push_str("no contacts: `esk contacts PROJECT detect` finds where planted feet touch the ground\n");
    }
    for track in &contacts.tracks {
        let name = project.setup.manipulator(track.manipulator).map_or("?", |m| m.name.as_str());
        let spans: Vec<String> =
            track.spans.iter().map(|sp| format!("{}-{}", sp.start, sp.end)).collect();
        let _ = writeln!(text, "{name:<12} {} spans: {}", track.spans.len(), spans.join(", "));
    }
    text
}
