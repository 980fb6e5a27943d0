//! The `esk` command line: projects, performing, baking, the paper's demos, and the studio.

mod bake_cmd;
mod banks_cmd;
mod bindings_cmd;
mod characters;
mod contacts_cmd;
mod convert;
mod demo;
mod imitate;
mod inspect;
mod layers;
mod plot;
mod plot_cmd;
mod project_cmd;
mod record;
mod setup_cmd;
mod suggest_cmd;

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
    /// Run one of the paper's demos: print its statistics, write its bake.
    Demo(demo::DemoArgs),
    /// Bake a project's performance to a .glb or .bvh (every N frames, or reduced to keys).
    Bake(bake_cmd::BakeArgs),
    /// The paper's statistics (Tables 3–5) for a project.
    Stats(bake_cmd::StatsArgs),
    /// Plot controller inputs and the manipulator curves they generate (PNG).
    Plot(plot_cmd::PlotArgs),
    /// List the built-in creatures, or export one (`esk characters export iguana out.glb`).
    Characters(characters::CharactersArgs),
    /// Convert motion between formats: BVH or ASF/AMC in, BVH or .glb out.
    Convert(convert::ConvertArgs),
    /// The paper's imitation experiment (Table 2) on a humanoid clip.
    Imitate(imitate::ImitateArgs),
    /// Show what a character or motion file holds: skeleton tree, channels, frames.
    Inspect(inspect::InspectArgs),
    /// Create a project on a built-in creature or a character file.
    New(project_cmd::NewArgs),
    /// Perform scripted takes (timed pointer drags, or device events through bindings).
    Record(record::RecordArgs),
    /// List a project's layers, or mute/solo/weight/rename/delete/reduce one.
    Layers(layers::LayersArgs),
    /// List a project's bindings (gamepad, keys, scripts), or set the preset or a release.
    Bindings(bindings_cmd::BindingsArgs),
    /// List a project's sets and manipulators, or remove a manipulator.
    Setup(setup_cmd::SetupArgs),
    /// List a project's banks (motion categories) and bank switches, or edit them.
    Banks(banks_cmd::BanksArgs),
    /// List where planted feet are pinned to the ground, find them again, or clear them.
    Contacts(contacts_cmd::ContactsArgs),
    /// Propose a setup from a character's skeleton: mirror pairs, manipulators and sets.
    Suggest(suggest_cmd::SuggestArgs),
    /// Fold takes journaled before a crash into a project and save it.
    Recover(project_cmd::RecoverArgs),
    /// The interactive editor: perform layers, design sets in pose mode, key curves, export.
    Studio {
        /// A project (`.esk.json`), or a character (`.glb`, `.gltf`, `.bvh`: a new project saved
        /// beside it as `<name>.esk.json`); without one, the crawling-iguana demo.
        file: Option<std::path::PathBuf>,
    },
}

#[cfg(feature = "studio")]
fn studio(file: Option<&std::path::Path>) -> anyhow::Result<()> {
    Ok(esk_studio::run(file)?)
}

/// What `esk studio` says when this esk was built without the editor.
#[cfg(not(feature = "studio"))]
const NO_STUDIO: &str = "this esk was built without the studio; rebuild with the default \
    features (`cargo install --path crates/esk`, or `--features studio`)";

#[cfg(not(feature = "studio"))]
fn studio(_file: Option<&std::path::Path>) -> anyhow::Result<()> {
    anyhow::bail!(NO_STUDIO)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (name, result) = match &cli.command {
        Command::Demo(args) => ("demo", demo::run(args)),
        Command::Bake(args) => ("bake", bake_cmd::run_bake(args)),
        Command::Stats(args) => ("stats", bake_cmd::run_stats(args)),
        Command::Plot(args) => ("plot", plot_cmd::run(args)),
        Command::Characters(args) => ("characters", characters::run(args)),
        Command::Convert(args) => ("convert", convert::run(args)),
        Command::Inspect(args) => ("inspect", inspect::run(args)),
        Command::Imitate(args) => ("imitate", imitate::run(args)),
        Command::New(args) => ("new", project_cmd::new(args)),
        Command::Record(args) => ("record", record::run(args)),
        Command::Layers(args) => ("layers", layers::run(args)),
        Command::Bindings(args) => ("bindings", bindings_cmd::run(args)),
        Command::Recover(args) => ("recover", project_cmd::recover(args)),
        Command::Setup(args) => ("setup", setup_cmd::run(args)),
        Command::Banks(args) => ("banks", banks_cmd::run(args)),
        Command::Contacts(args) => ("contacts", contacts_cmd::run(args)),
        Command::Suggest(args) => ("suggest", suggest_cmd::run(args)),
        Command::Studio { file } => ("studio", studio(file.as_deref())),
    };
    // Every error is reported once, here, with its causes.
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("esk {name}: {error:#}");
            ExitCode::FAILURE
        }
    }
}
