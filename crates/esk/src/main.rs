//! The `esk` command line: headless demos and (soon) the studio.

mod characters;
mod convert;
mod demo;
mod inspect;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// esk — Extended Spatial Keyframing: performance-driven character animation.
#[derive(Debug, Parser)]
#[command(name = "esk", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate a built-in demo setup along a scripted performance and write every
    /// manipulator channel per frame.
    Demo(demo::DemoArgs),
    /// List the built-in creatures, or export one (`esk characters export iguana out.glb`).
    Characters(characters::CharactersArgs),
    /// Convert motion between formats: BVH or ASF/AMC in, BVH or .glb out.
    Convert(convert::ConvertArgs),
    /// Show what a character or motion file holds: skeleton tree, channels, frames.
    Inspect(inspect::InspectArgs),
    /// The interactive editor (arrives with the studio issue).
    Studio,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Demo(args) => match demo::run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("esk demo: {error:#}");
                ExitCode::FAILURE
            }
        },
        Command::Characters(args) => match characters::run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("esk characters: {error:#}");
                ExitCode::FAILURE
            }
        },
        Command::Convert(args) => match convert::run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("esk convert: {error:#}");
                ExitCode::FAILURE
            }
        },
        Command::Inspect(args) => match inspect::run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("esk inspect: {error:#}");
                ExitCode::FAILURE
            }
        },
        Command::Studio => {
            eprintln!(
                "esk studio is not built yet: it arrives with the studio issue. \
                 Meanwhile `esk demo iguana --csv iguana.csv` evaluates the crawling iguana headless."
            );
            ExitCode::from(2)
        }
    }
}
