//! `esk characters`: the built-in creatures.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use esk_creatures::{Creature, GENERATOR_VERSION};
use esk_io::write_scene_glb;

use crate::convert::write_atomically;
use crate::inspect::print;

#[derive(Debug, Args)]
pub struct CharactersArgs {
    #[command(subcommand)]
    pub command: Option<CharactersCommand>,
}

#[derive(Debug, Subcommand)]
pub enum CharactersCommand {
    /// Write a built-in creature (skinned body and skeleton, rest pose) as a .glb.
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
            let character = creature.build().character;
            let mesh = creature.mesh();
            let scene = esk_io::export::creature_scene(creature, &character, &mesh);
            let (bytes, _) = write_scene_glb(&scene);
            write_atomically(out, &bytes).context("exporting")?;
            eprintln!(
                "wrote {} ({} joints, {} vertices, {} triangles) to {}",
                creature.name(),
                character.skeleton.len(),
                mesh.positions.len(),
                mesh.triangles.len(),
                out.display()
            );
            Ok(())
        }
    }
}
