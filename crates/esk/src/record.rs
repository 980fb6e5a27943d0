//! `esk record PROJECT --script DRAGS.json` or `--events EVENTS.json`: a scripted performance
//! through the same recorder, bindings, journal and history the studio uses. Each take is
//! journaled while it runs and the project is saved atomically at the end.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use esk_core::bindings::pass_schedule;
use esk_core::performance::FrameRange;
use esk_core::recorder::TakeSettings;
use esk_core::{BindingsPass, PassSettings};
use esk_io::project::{self, Journal};
use esk_io::{EventScript, Script};
use glam::DVec2;
use indicatif::{ProgressBar, ProgressStyle};

use crate::project_cmd;

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["script", "events"])))]
pub struct RecordArgs {
    /// The project to perform on (`.esk.json`); saved atomically when the script ends.
    pub project: PathBuf,
    /// The performance: a JSON file with a camera and takes of timed pointer positions
    /// (see the README's "Scripted performances").
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// One pass of device events (gamepad, keys, named channels) through bindings, every
    /// bound controller at once (see the README's "Bindings").
    #[arg(long)]
    pub events: Option<PathBuf>,
    /// Play the script in real time (as a person would perform it) instead of as fast as
    /// possible.
    #[arg(long)]
    pub realtime: bool,
}

pub fn run(args: &RecordArgs) -> Result<()> {
    match (&args.script, &args.events) {
        (Some(script), _) => run_script(args, script),
        (None, Some(events)) => run_events(args, events),
        (None, None) => bail!("give --script or --events"),
    }
}

/// Sleeps until `wall_s` seconds after `clock` started (the `--realtime` pace).
fn pace(clock: &Instant, wall_s: f64) {
    let due = Duration::from_secs_f64(wall_s.max(0.0));
    if let Some(wait) = due.checked_sub(clock.elapsed()) {
        std::thread::sleep(wait);
    }
}

/// Puts a script's bank switches in the lane, before its takes, so they record against the
/// banks that will play; `false` when it has none.
fn switch_banks(
    session: &mut esk_core::Session,
    switches: &[esk_io::switches::ScriptSwitch],
    path: &Path,
) -> Result<bool> {
    if switches.is_empty() {
        return Ok(false);
    }
    let project = session.project();
    let lane = project.performance.bank_switches();
    let lane = esk_io::switches::merge_switches(switches, &project.setup, lane, path)?;
    session.execute(esk_core::Command::BankSwitches(lane))?;
    println!("{}: {} bank switches", path.display(), switches.len());
    Ok(true)
}

fn run_script(args: &RecordArgs, path: &Path) -> Result<()> {
    let script = Script::read(path)?;
    let project_cmd::Opening { mut session, opened_sha256, .. } = project_cmd::open(&args.project)?;
    switch_banks(&mut session, &script.bank_switches, path)?;
    let mut journal = Journal::open(&args.project, &opened_sha256)?;
    let fps = session.project().performance.timeline.fps;
    let clock = Instant::now();
    let mut wall_offset = 0.0;
    for (index, take) in script.takes.iter().enumerate() {
        let Some(controller) = session.project().setup.set_by_controller(&take.controller) else {
            let names: Vec<String> =
                session.project().setup.sets().map(|(_, s)| s.controller_name.clone()).collect();
            bail!(
                "take {index}: no controller {:?} (controllers: {})",
                take.controller,
                names.join(", ")
            );
        };
        let range = |r: Option<[f64; 2]>| r.map(|[a, b]| FrameRange::new(a, b));
        let settings = TakeSettings {
            controller,
            speed: take.speed,
            start_frame: take.start_frame,
            loop_range: range(take.loop_range),
            punch: range(take.punch),
            mode: take.mode,
            smoothing: take.smoothing,
            fps,
            name: take
                .name
                .clone()
                .unwrap_or_else(|| format!("{} take {}", take.controller, index + 1)),
        };
        // Grab the controller where it is when the take starts; drag on its view plane.
        let grab_world = session.controller_world_at(controller, take.start_frame)?;
        let Some(grab_px) = script.camera.project(grab_world) else {
            bail!("take {index}: controller {:?} is behind the camera", take.controller);
        };
        session.arm(settings.clone()).with_context(|| format!("take {index}"))?;
        let t0 = take.drag_px[0][0];
        let wall = |t: f64| wall_offset + (t - t0);
        session.start(wall(t0))?;
        journal.begin(&settings, wall(t0))?;
        let bar = progress(take.drag_px.len(), &settings.name);
        for event in &take.drag_px {
            let [t, dx, dy] = *event;
            if args.realtime {
                pace(&clock, wall(t));
            }
            let world =
                script.camera.unproject_on_view_plane(grab_px + DVec2::new(dx, dy), grab_world);
            session.pointer(wall(t), world).with_context(|| format!("take {index} at {t} s"))?;
            let recording = session.recorder().take().expect("recording");
            journal.record(recording, wall(t), false)?;
            bar.inc(1);
        }
        let end = wall(take.drag_px[take.drag_px.len() - 1][0]);
        let recording = session.recorder().take().expect("recording");
        journal.record(recording, end, true)?;
        let (recorded, layers) = session.stop(end)?;
        bar.finish_and_clear();
        report_take(&session, &recorded, &layers);
        wall_offset = end + 1.0;
    }
    project::save(&args.project, session.project())?;
    println!(
        "{}: saved, {} layers",
        args.project.display(),
        session.project().performance.layers().count()
    );
    Ok(())
}

/// One pass of device events: the bindings (the script's or the project's) drive every bound
/// controller at once; the samples are taken at every event and every scene frame between.
fn run_events(args: &RecordArgs, path: &Path) -> Result<()> {
    let script = EventScript::read(path)?;
    let project_cmd::Opening { mut session, opened_sha256, .. } = project_cmd::open(&args.project)?;
    let (setup, performance) = (&session.project().setup, &session.project().performance);
    let table = match script.binding_table(setup, performance, path)? {
        Some(table) => table,
        None => {
            let table = session.project().bindings.clone();
            if table.bindings.is_empty() {
                bail!("{}: no bindings, and {} has none", path.display(), args.project.display());
            }
            script.check_sources(&table, path)?;
            table
        }
    };
    let fps = session.project().performance.timeline.fps;
    let range = |r: Option<[f64; 2]>| r.map(|[a, b]| FrameRange::new(a, b));
    let settings = PassSettings {
        speed: script.speed,
        start_frame: script.start_frame,
        loop_range: range(script.loop_range),
        punch: range(script.punch),
        mode: script.mode,
        smoothing: script.smoothing,
        name: script.name.clone(),
    };
    let switched = switch_banks(&mut session, &script.bank_switches, path)?;
    let BindingsPass { mut drive, takes, weights } = session
        .start_bindings_pass(&table, &settings, script.camera.as_ref(), 0.0)
        .with_context(|| path.display().to_string())?;
    let mut journal = Journal::open(&args.project, &opened_sha256)?;
    journal.begin_pass(&takes, &weights, 0.0)?;

    // Samples at every event, and at every scene frame so returns and rates are sampled
    // between events.
    let end = script.end_s();
    let schedule = pass_schedule(&script.events, end, f64::from(fps) * script.speed);
    let bar = progress(schedule.len(), "pass");
    let clock = Instant::now();
    let mut journaled = 0;
    for (t, events) in schedule {
        for i in events {
            let here = || format!("{}: events[{i}]", path.display());
            drive.event(&script.events[i]).with_context(here)?;
        }
        if args.realtime {
            pace(&clock, t);
        }
        session.drive(t, &drive)?;
        // A bound button's bank switch is journaled as it happens.
        for switch in &session.recorded_switches()[journaled..] {
            journal.bank_switch(switch)?;
        }
        journaled = session.recorded_switches().len();
        let recorder = session.recorder();
        journal.record_pass(recorder.takes(), recorder.weights(), t, false)?;
        bar.inc(1);
    }
    let recorder = session.recorder();
    journal.record_pass(recorder.takes(), recorder.weights(), end, true)?;
    let (done, layers) = session.stop_pass(end)?;
    if switched && !layers.is_empty() {
        // The switches and the pass: one undo step.
        session.join_last_edits("Record pass with bank switches");
    }
    bar.finish_and_clear();
    for take in done.takes.iter().filter(|t| t.samples.is_empty()) {
        if table.controllers().contains(&take.settings.controller) {
            println!("{}: not moved, no layer", take.settings.name);
        }
    }
    for weight in &done.weights {
        let performance = &session.project().performance;
        let name = performance.layer(weight.layer).map_or("?", |l| l.name.as_str());
        match performance.layer(weight.layer).ok().and_then(|l| l.weight_keys.as_ref()) {
            Some(keys) if !weight.samples.is_empty() => {
                println!(
                    "layer {} {name:?}: weight performed, {} keys",
                    weight.layer.0,
                    keys.keys.len()
                )
            }
            _ => println!("layer {} {name:?}: weight not moved", weight.layer.0),
        }
    }
    for take in done.takes.iter().filter(|t| !t.samples.is_empty()) {
        let mine: Vec<_> = layers
            .iter()
            .copied()
            .filter(|id| {
                session
                    .project()
                    .performance
                    .layer(*id)
                    .is_ok_and(|l| l.controller == take.settings.controller)
            })
            .collect();
        report_take(&session, take, &mine);
    }
    project::save(&args.project, session.project())?;
    println!(
        "{}: saved, {} layers ({} from this pass, one undo step)",
        args.project.display(),
        session.project().performance.layers().count(),
        layers.len()
    );
    Ok(())
}

fn progress(len: usize, name: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg:>20} [{bar:30}] {pos}/{len} events")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(name.to_owned());
    bar
}

fn report_take(session: &esk_core::Session, take: &esk_core::Take, layers: &[esk_core::LayerId]) {
    for id in layers {
        if let Ok(layer) = session.project().performance.layer(*id) {
            let span = layer.span();
            let controller = session
                .project()
                .setup
                .set(take.settings.controller)
                .map_or("?", |s| s.controller_name.as_str());
            println!(
                "layer {}: {:?} on {controller}, {:?}, frames {}–{} ({} samples)",
                id.0,
                layer.name,
                layer.mode,
                span.start,
                span.end,
                take.samples.len()
            );
        }
    }
}
