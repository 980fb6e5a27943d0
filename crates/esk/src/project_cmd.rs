//! `esk new`, `esk recover` and the shared way every project command opens a project: parse,
//! check, fold in journaled takes, and save only through the atomic writer.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use esk_core::{CharacterSource, Project, Session, Setup, Timeline};
use esk_creatures::{Creature, Demo, GENERATOR_VERSION, iguana_setup};
use esk_io::project::{self, Opened};

#[derive(Debug, Args)]
pub struct NewArgs {
    /// The project file to create (`.esk.json`).
    pub project: PathBuf,
    /// A built-in creature: humanoid, iguana, fish or mouse. The iguana comes with the paper's
    /// 8-set crawling setup; the others with their default manipulators.
    #[arg(long, conflicts_with_all = ["character", "demo"])]
    pub builtin: Option<String>,
    /// One of the paper's demos as an editable project: iguana, running-man,
    /// running-man-exaggerated, fish or mouse.
    #[arg(long, conflicts_with = "character")]
    pub demo: Option<String>,
    /// A character file (.glb, .gltf or .bvh), stored relative to the project with its SHA-256.
    #[arg(long)]
    pub character: Option<PathBuf>,
    /// Start without the built-in setup's sets (manipulators only).
    #[arg(long)]
    pub empty: bool,
    /// Set the character up as `esk suggest` proposes (instead of a built-in's own
    /// manipulators and sets).
    #[arg(long, conflicts_with = "demo")]
    pub suggest: bool,
    /// Frames per second: 24, 25, 30 or 60.
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// Scene length in frames.
    #[arg(long, default_value_t = 300)]
    pub frames: u32,
    /// Replace an existing project file.
    #[arg(long)]
    pub force: bool,
}

pub fn new(args: &NewArgs) -> Result<()> {
    if args.project.exists() && !args.force {
        bail!("{} exists; pass --force to replace it", args.project.display());
    }
    if let Some(name) = &args.demo {
        let Some(demo) = Demo::from_name(name) else {
            let names: Vec<&str> = Demo::ALL.iter().map(|d| d.name()).collect();
            bail!("no demo {name:?}; try {}", names.join(", "));
        };
        let (_, project) = demo.build();
        project::save(&args.project, &project)?;
        println!(
            "{}: the {} demo, {} sets, {} layers",
            args.project.display(),
            demo.name(),
            project.setup.sets().count(),
            project.performance.layers().count()
        );
        return Ok(());
    }
    let timeline = Timeline { fps: args.fps, frames: args.frames, ..Timeline::default() };
    let (source, setup, description) = match (&args.builtin, &args.character) {
        (Some(name), None) => {
            let Some(creature) = Creature::from_name(name) else {
                bail!("no built-in creature {name:?}; try humanoid, iguana, fish or mouse");
            };
            let source = CharacterSource::Builtin {
                builtin: creature.name().to_owned(),
                generator_version: GENERATOR_VERSION,
            };
            let built = creature.build();
            let setup = if args.suggest {
                Setup::new()
            } else if creature == Creature::Iguana && !args.empty {
                iguana_setup().1
            } else {
                let mut setup = Setup::new();
                for m in built.manipulators {
                    setup.manipulator_add(&built.character.skeleton, m)?;
                }
                setup
            };
            (source, setup, format!("built-in {}", creature.name()))
        }
        (None, Some(file)) => {
            let bytes =
                std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
            let character = project::character_from_file(file, &bytes)?;
            let dir = project_dir(&args.project);
            let relative = relative_path(file, &dir)?;
            let source = CharacterSource::File {
                file: relative.clone(),
                sha256: project::sha256_hex(&bytes),
            };
            let joints = character.skeleton.len();
            (source, Setup::new(), format!("{relative} ({joints} joints)"))
        }
        _ => bail!("choose the character: --builtin NAME or --character FILE"),
    };
    let mut project = Project::new(source, setup, timeline)?;
    if args.suggest {
        let what = match (&args.builtin, &args.character) {
            (Some(name), _) => name.clone(),
            (_, Some(file)) => file.display().to_string(),
            _ => unreachable!("a character was chosen above"),
        };
        let measured = crate::suggest_cmd::Measured::read(&what)?;
        let suggestion = esk_core::suggest::suggest(&measured.rig(), &project.setup);
        let mut session = Session::new(project, measured.character)?;
        let batch = suggestion.commands(session.character(), &session.project().setup, None)?;
        session.execute(batch)?;
        for reason in &suggestion.reasons {
            println!("  {reason}");
        }
        project = session.project().clone();
    }
    if args.force && args.project.exists() {
        std::fs::remove_file(&args.project)
            .with_context(|| format!("replacing {}", args.project.display()))?;
    }
    project::save(&args.project, &project)?;
    println!(
        "{}: new project on {description}, {} sets, {} fps, {} frames",
        args.project.display(),
        project.setup.sets().count(),
        args.fps,
        args.frames
    );
    Ok(())
}

fn project_dir(project: &Path) -> PathBuf {
    match project.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// `file` relative to `dir` (both made absolute), with `/` separators.
fn relative_path(file: &Path, dir: &Path) -> Result<String> {
    let file = std::path::absolute(file)?;
    let dir = std::path::absolute(dir)?;
    let (f, d): (Vec<_>, Vec<_>) = (file.components().collect(), dir.components().collect());
    let common = f.iter().zip(&d).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = vec!["..".to_owned(); d.len() - common];
    parts.extend(f[common..].iter().map(|c| c.as_os_str().to_string_lossy().into_owned()));
    Ok(parts.join("/"))
}

/// A project opened for a command, with any journaled takes folded in.
pub struct Opening {
    pub session: Session,
    pub opened_sha256: String,
    /// Takes recovered from the journal (already layers in `session`, not yet saved).
    pub recovered_samples: Vec<usize>,
}

/// Opens `path`, reports warnings, and adds recovered takes as layers (unsaved).
pub fn open(path: &Path) -> Result<Opening> {
    let Opened {
        project,
        character,
        warnings,
        recovered,
        recovered_passes,
        recovered_weights,
        recovered_switches,
        sha256,
        ..
    } = project::open(path)?;
    for warning in &warnings {
        eprintln!("warning: {warning}");
    }
    let mut session = Session::new(project, character)?;
    let mut recovered_samples = Vec::new();
    let passes = recovered_passes.into_iter().zip(recovered_weights);
    for ((pass, weights), switches) in passes.zip(recovered_switches) {
        let takes = &recovered[pass];
        let layers = session.add_pass(takes, &weights, &switches)?;
        if !switches.is_empty() {
            eprintln!("recovered {} bank switches made during the pass", switches.len());
        }
        for take in takes {
            eprintln!(
                "recovered take {:?} ({} samples) from {}",
                take.settings.name,
                take.samples.len(),
                project::journal_path(path).display()
            );
            recovered_samples.push(take.samples.len());
        }
        let s = if layers.len() == 1 { "" } else { "s" };
        eprintln!("  as {} layer{s}, one undo step", layers.len());
    }
    Ok(Opening { session, opened_sha256: sha256, recovered_samples })
}

#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The project whose journal to fold in and save.
    pub project: PathBuf,
}

pub fn recover(args: &RecoverArgs) -> Result<()> {
    let opening = open(&args.project)?;
    if opening.recovered_samples.is_empty() {
        println!("{}: nothing to recover", args.project.display());
        return Ok(());
    }
    project::save(&args.project, opening.session.project())?;
    println!(
        "{}: saved {} recovered take{}",
        args.project.display(),
        opening.recovered_samples.len(),
        if opening.recovered_samples.len() == 1 { "" } else { "s" }
    );
    Ok(())
}
