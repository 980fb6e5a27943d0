//! `esk setup PROJECT [ACTION]`: list a project's banks, sets and manipulators, or edit them
//! through the history: remove a manipulator (out of its sets first, marker columns
//! included), mirror a set, add, rename and remove banks, move a set to a bank.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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
    /// Add a curve manipulator (spline IK) on the chain START…END: POINTS locators fitted to
    /// the rest chain, in SPACE's frame, and the curve (its two rolls as channels); the chain
    /// must be one no manipulator drives. Add them to a set to animate the curve. One undoable
    /// edit, saved atomically.
    AddCurve {
        /// The chain's first joint (it moves to the curve's start).
        start: String,
        /// The chain's last joint.
        end: String,
        /// Control points, 2 to 8.
        #[arg(long, default_value_t = 4)]
        points: usize,
        /// The curve's name (its points are NAME_p0, NAME_p1, …); default START_curve.
        #[arg(long)]
        name: Option<String>,
        /// The joint whose frame the points live in, or `model`; default the chain's root.
        #[arg(long)]
        space: Option<String>,
        /// Measure the points along model axes from the space joint (planted).
        #[arg(long)]
        planted: bool,
        /// Scale the bones so the chain spans the curve.
        #[arg(long)]
        stretch: bool,
    },
    /// Make a set's mirror image on the other side: the paired manipulators (made when
    /// missing), the controller and every marker reflected across the character's mirror plane;
    /// the new set's name swaps the side word. One undoable edit, saved atomically.
    Mirror { set: String },
    /// Rename a set (and its controller, when it bore the set's name). Saved atomically.
    RenameSet { set: String, name: String },
    /// Make a cycle puppet from a clip on the project's own skeleton (a BVH or glTF clip of
    /// the character), or from a layer (a looped take or a keyed layer, `--layer ID`): the
    /// cycle at PHASES phases on a ring of markers, and the same poses exaggerated ×1.5 on a
    /// ring 1.5× as wide, so circling the controller plays the cycle (angle is phase, angular
    /// speed is speed, radius is amplitude). One undoable edit.
    CycleSet {
        #[arg(required_unless_present = "layer", conflicts_with = "layer")]
        clip: Option<PathBuf>,
        /// A layer of the project whose span is the cycle (its controller's manipulators).
        #[arg(long)]
        layer: Option<u32>,
        /// The set's (and controller's) name.
        #[arg(long)]
        name: String,
        /// The bank it goes in, made when missing (default: the first bank).
        #[arg(long)]
        bank: Option<String>,
        /// Markers on the inner ring.
        #[arg(long, default_value_t = esk_core::paper::puppet::DEFAULT_PHASES)]
        phases: usize,
        /// Joint for a body role when its name is not recognised, e.g. `--map hips=Root`.
        #[arg(long, value_parser = crate::imitate::parse_map)]
        map: Vec<(String, String)>,
    },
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
    if let Some(SetupAction::RenameSet { set, name }) = &args.action {
        let setup = &session.project().setup;
        let Some(id) = setup.set_by_name(set) else {
            let names: Vec<String> = setup.sets().map(|(_, s)| s.name.clone()).collect();
            bail!("no set {set:?} (sets: {})", names.join(", "));
        };
        if let Err(e) = session.execute(Command::SetRename { set: id, name: name.clone() }) {
            bail!("{}: renaming {set:?}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        eprintln!("{}: renamed {set:?} to {name:?}; saved", args.project.display());
    }
    if let Some(SetupAction::CycleSet { clip, layer, name, bank, phases, map }) = &args.action {
        match (clip, layer) {
            (Some(clip), _) => {
                cycle_set(&mut session, &args.project, clip, name, bank.as_deref(), *phases, map)?;
            }
            (None, Some(layer)) => {
                layer_cycle_set(
                    &mut session,
                    &args.project,
                    *layer,
                    name,
                    bank.as_deref(),
                    *phases,
                )?;
            }
            (None, None) => bail!("give a clip or --layer ID"),
        }
    }
    if let Some(SetupAction::AddCurve { start, end, points, name, space, planted, stretch }) =
        &args.action
    {
        let character = session.character();
        let skeleton = &character.skeleton;
        let joint = |name: &str| {
            skeleton.find(name).ok_or_else(|| anyhow::anyhow!("no joint {name:?} in the skeleton"))
        };
        let (first, last) = (joint(start)?, joint(end)?);
        let space = match space.as_deref() {
            Some("model") => None,
            Some(name) => Some(joint(name)?),
            None => skeleton.ancestry(first).last(),
        };
        let axes = if *planted { esk_core::SpaceAxes::Model } else { esk_core::SpaceAxes::Joint };
        let name = name.clone().unwrap_or_else(|| format!("{start}_curve"));
        let setup = &session.project().setup;
        let mut batch = match esk_core::spline::add_curve(
            setup,
            character,
            &name,
            (first, last),
            *points,
            (space, axes),
        ) {
            Ok(batch) => batch,
            Err(e) => bail!("{}: adding the curve {name:?}: {e}", args.project.display()),
        };
        if let Command::Batch(steps) = &mut batch
            && let Some(Command::ManipulatorAdd(curve)) = steps.last_mut()
            && let esk_core::ManipulatorKind::Curve(handle) = &mut curve.kind
        {
            handle.stretch = *stretch;
        }
        if let Err(e) = session.execute(batch) {
            bail!("{}: adding the curve {name:?}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        eprintln!(
            "{}: added curve {name:?} ({points} control points); saved",
            args.project.display()
        );
    }
    if let Some(SetupAction::RemoveManipulator { name }) = &args.action {
        let setup = &session.project().setup;
        let Some(id) = setup.manipulator_by_name(name) else {
            let names: Vec<String> = setup.manipulators().map(|(_, m)| m.name.clone()).collect();
            bail!("no manipulator {name:?} (manipulators: {})", names.join(", "));
        };
        let mut steps: Vec<Command> = setup
            .sets_of_manipulator(id)
            .into_iter()
            .map(|set| Command::SetRemoveManipulator { set, manipulator: id })
            .collect();
        steps.push(Command::ManipulatorRemove(id));
        if let Err(e) = session.execute(Command::Batch(steps)) {
            bail!("{}: removing {name:?}: {e}", args.project.display());
        }
        project::save(&args.project, session.project())?;
        eprintln!("{}: removed manipulator {name:?}; saved", args.project.display());
    }
    print(&listing(&session))
}

fn cycle_set(
    session: &mut Session,
    project: &Path,
    clip: &Path,
    name: &str,
    bank: Option<&str>,
    phases: usize,
    map: &[(String, String)],
) -> Result<()> {
    let motion = crate::convert::read_motion(clip, &esk_io::MotionReadOptions::default())?;
    let character = session.character();
    let names =
        |s: &esk_rig::Skeleton| s.joints().map(|j| s.name(j).to_owned()).collect::<Vec<_>>();
    let (theirs, ours) = (names(&motion.skeleton), names(&character.skeleton));
    if theirs != ours {
        let differ = match theirs.iter().zip(&ours).position(|(a, b)| a != b) {
            Some(j) => {
                format!("joint {j} is {:?} in the clip, {:?} in the character", theirs[j], ours[j])
            }
            None => format!("{} joints in the clip, {} in the character", theirs.len(), ours.len()),
        };
        bail!(
            "{}: the clip's skeleton is not {}'s ({differ}); a cycle set is made from a clip of \
             the character itself",
            clip.display(),
            project.display(),
        );
    }
    let roles = esk_core::paper::imitate::map_roles(&character.skeleton, map)
        .map_err(|e| anyhow::anyhow!("{}: {e}", clip.display()))?;
    let locals: Vec<Vec<esk_rig::Transform>> =
        (0..motion.frames()).map(|f| motion.frame(f).to_vec()).collect();
    let setup = &session.project().setup;
    let bank = match bank {
        Some(bank) => bank.to_owned(),
        None => setup.bank(setup.first_bank())?.name.clone(),
    };
    let fps = 1.0 / motion.frame_time_s;
    let made = esk_core::paper::puppet::cycle_set(
        character,
        setup,
        (&locals, fps),
        &roles,
        name,
        &bank,
        phases,
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", clip.display()))?;
    if let Err(e) = session.execute(made.command) {
        bail!("{}: making cycle set {name:?}: {e}", project.display());
    }
    project::save(project, session.project())?;
    let cycle = &made.cycle;
    eprintln!(
        "{}: cycle set {name:?} in bank {bank:?}: the cycle of {} frames ({:.2} s) from frame {}, \
         {} phases on a ring and its exaggeration{}; saved",
        project.display(),
        cycle.period,
        cycle.period as f64 * motion.frame_time_s,
        cycle.start,
        cycle.poses.len(),
        if made.added.is_empty() {
            String::new()
        } else {
            format!(" (added manipulators {})", made.added.join(", "))
        }
    );
    Ok(())
}

fn layer_cycle_set(
    session: &mut Session,
    project: &Path,
    layer: u32,
    name: &str,
    bank: Option<&str>,
    phases: usize,
) -> Result<()> {
    let setup = &session.project().setup;
    let bank = match bank {
        Some(bank) => bank.to_owned(),
        None => setup.bank(setup.first_bank())?.name.clone(),
    };
    let layer = esk_core::LayerId(layer);
    let made = esk_core::cycle::layer_cycle_set(
        session.character(),
        session.project(),
        layer,
        (name, &bank),
        phases,
    );
    let (command, frames) = match made {
        Ok(made) => made,
        Err(e) => bail!("{}: a cycle set from layer {}: {e}", project.display(), layer.0),
    };
    if let Err(e) = session.execute(command) {
        bail!("{}: making cycle set {name:?}: {e}", project.display());
    }
    project::save(project, session.project())?;
    eprintln!(
        "{}: cycle set {name:?} in bank {bank:?} from layer {}'s {frames}-frame cycle, {} \
         phases on a ring and its exaggeration; saved",
        project.display(),
        layer.0,
        phases.max(3)
    );
    Ok(())
}

fn listing(session: &Session) -> String {
    let setup = &session.project().setup;
    let mut text = String::new();
    let banked = setup.banks().count() > 1;
    for (bank_id, bank) in setup.banks() {
        if banked {
            let _ = writeln!(text, "bank {:>2} {:?}", bank_id.0, bank.name);
        }
        for (id, set) in setup.sets_in(bank_id) {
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
    }
    let skeleton = &session.character().skeleton;
    for (_, m) in setup.manipulators() {
        if let esk_core::ManipulatorKind::Curve(curve) = m.kind {
            let points: Vec<String> = curve
                .points
                .as_slice()
                .iter()
                .filter_map(|p| setup.manipulator(*p).ok().map(|p| p.name.clone()))
                .collect();
            let _ = writeln!(
                text,
                "curve {:?}: {}…{}, {} control points ({}){}",
                m.name,
                skeleton.name(curve.start),
                skeleton.name(curve.end),
                points.len(),
                points.join(", "),
                if curve.stretch { ", stretch" } else { "" }
            );
        }
    }
    let free: Vec<String> = setup
        .manipulators()
        .filter(|(id, _)| setup.sets_of_manipulator(*id).is_empty())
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
