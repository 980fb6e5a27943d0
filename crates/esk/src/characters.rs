//! `esk characters`: the built-in creatures.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use esk_core::creatures::{Creature, GENERATOR_VERSION};
use esk_io::{Motion, write_glb};

use crate::convert::write_atomically;
use crate::inspect::print;

#[derive(Debug, Args)]
pub struct CharactersArgs {
    #[command(subcommand)]
    pub command: Option<CharactersCommand>,
}

#[derive(Debug, Subcommand)]
pub enum CharactersCommand {
    /// Write a built-in creature's skeleton in its rest pose as a .glb (meshes arrive with the
    /// creature-mesh work of the characters issue).
    Export {
        /// humanoid, iguana, fish or mouse.
        name: String,
        /// The .glb to write.
        out: PathBuf,
    },
}

pub fn run(args: &CharactersArgs) -> Result<()> {
    match &args.command {
        None => {
            let mut text = format!("built-in creatures (generator version {GENERATOR_VERSION}):\n");
            for creature in Creature::ALL {
                let built = creature.build();
                let names: Vec<&str> = built.manipulators.iter().map(|m| m.name.as_str()).collect();
                text.push_str(&format!(
                    "  {:<9} {:>2} joints, {:>2} default manipulators: {}\n",
                    creature.name(),
                    built.character.skeleton.len(),
                    names.len(),
                    names.join(", ")
                ));
            }
            print(&text)
        }
        Some(CharactersCommand::Export { name, out }) => {
            let Some(creature) = Creature::from_name(name) else {
                bail!("no built-in creature {name:?}; try humanoid, iguana, fish or mouse");
            };
            if !out.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")) {
                bail!("{}: characters export writes .glb", out.display());
            }
            let skeleton = creature.build().character.skeleton;
            let locals = skeleton.rest().to_vec();
            let motion =
                Motion { skeleton, end_sites: Vec::new(), locals, frame_time_s: 1.0 / 30.0 };
            write_atomically(out, &write_glb(&motion, "rest")).context("exporting")?;
            eprintln!(
                "wrote {} ({} joints) to {}",
                creature.name(),
                motion.skeleton.len(),
                out.display()
            );
            Ok(())
        }
    }
}
