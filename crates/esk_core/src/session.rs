//! A working session on one project: the document, its compiled evaluator and playback, the
//! history and the recorder. The CLI and the studio both edit and perform through this, so
//! they share every rule.

use glam::{DAffine3, DVec3};

use crate::banks::{BankSwitch, insert};
use crate::bindings::{BindingTable, Drive, DriveError, Grab};
use crate::camera::Camera;
use crate::character::Character;
use crate::evaluator::{CompileError, EvalBuffers, Evaluator};
use crate::history::{Command, CommandError, History, Touched};
use crate::manipulator::{ManipulatorId, ManipulatorValue};
use crate::performance::{FrameRange, LayerId, LayerMode, Playback, Smoothing};
use crate::project::Project;
use crate::recorder::{Pass, Recorder, RecorderError, Take, TakeSample, TakeSettings, WeightTake};
use crate::setup::{BankId, SetId};

/// Why a session could not start or an edit was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// The setup does not compile.
    #[error(transparent)]
    Compile(#[from] CompileError),
    /// An edit was refused.
    #[error(transparent)]
    Command(#[from] CommandError),
    /// The recorder refused an event.
    #[error(transparent)]
    Recorder(#[from] RecorderError),
    /// No set has this id.
    #[error("no set {0:?}")]
    UnknownSet(SetId),
    /// A pass of bindings could not start.
    #[error(transparent)]
    Drive(#[from] DriveError),
    /// A pass of bindings with nothing bound.
    #[error("nothing is bound: bind a source to a controller or a layer's weight first")]
    NothingBound,
    /// A switch to a bank the setup does not have, or at a frame that is not a frame.
    #[error("cannot switch to bank {bank:?} at frame {frame}")]
    Switch {
        /// The bank asked for.
        bank: BankId,
        /// The frame asked for.
        frame: f64,
    },
}

/// What every take of a pass of bindings shares (the frame rate is the project's).
#[derive(Debug, Clone, PartialEq)]
pub struct PassSettings {
    /// Scene seconds per wall second, 0.25–1.
    pub speed: f64,
    /// Scene frame the pass starts at.
    pub start_frame: f64,
    /// Loop recording: each cycle becomes a layer.
    pub loop_range: Option<FrameRange>,
    /// Punch-in/out: only this range is kept.
    pub punch: Option<FrameRange>,
    /// Layer mode (`None`: replace for a top controller's first playing layer).
    pub mode: Option<LayerMode>,
    /// Smoothing of the layers made.
    pub smoothing: Smoothing,
    /// Takes are named `"<name> · <controller>"`, or `"<controller> pass"` without one.
    pub name: Option<String>,
}

impl PassSettings {
    /// Speed 1 from `start_frame`, no loop or punch, the default mode and no smoothing.
    pub fn at(start_frame: f64, speed: f64) -> Self {
        Self {
            speed,
            start_frame,
            loop_range: None,
            punch: None,
            mode: None,
            smoothing: Smoothing::None,
            name: None,
        }
    }
}

/// A pass of bindings as it started: the drive to feed input events to, and what the journal
/// begins the pass with.
#[derive(Debug, Clone)]
pub struct BindingsPass {
    /// Events in, controller positions and layer weights out.
    pub drive: Drive,
    /// One take per controller, in the order armed.
    pub takes: Vec<TakeSettings>,
    /// The layer weights recorded.
    pub weights: Vec<LayerId>,
}

/// One project being edited and performed.
#[derive(Debug, Clone)]
pub struct Session {
    project: Project,
    character: Character,
    evaluator: Evaluator,
    playback: Playback,
    history: History,
    recorder: Recorder,
    buffers: EvalBuffers,
    input: Vec<DVec3>,
    /// Bumped by every edit, undo and redo: compare with a saved revision for "unsaved".
    revision: u64,
    /// Bank switches made live: previewed while playing, recorded with a pass while one is.
    live: LiveSwitches,
}

/// Switches of the bank lane made live, and the playback that shows them.
#[derive(Debug, Clone, Default)]
struct LiveSwitches {
    /// The lane as previewed (the document's, from the first live switch on replaced).
    lane: Vec<BankSwitch>,
    /// What plays while previewing, `None` when nothing is.
    playback: Option<Playback>,
    /// The switches made while recording, for the pass.
    recorded: Vec<BankSwitch>,
    /// How many of the pass's bound bank presses are switched already.
    presses: usize,
}

impl LiveSwitches {
    /// What plays: the preview, else `document` (a field apart from the session's buffers,
    /// so evaluation can borrow both).
    fn over<'a>(&'a self, document: &'a Playback) -> &'a Playback {
        self.playback.as_ref().unwrap_or(document)
    }
}

impl Session {
    /// Compiles `project` against `character`.
    pub fn new(project: Project, character: Character) -> Result<Self, SessionError> {
        let evaluator = Evaluator::new(&character, &project.setup)?;
        let playback = Playback::new(&project.performance, &evaluator);
        Ok(Self {
            buffers: evaluator.buffers(),
            input: evaluator.rest_input(),
            project,
            character,
            evaluator,
            playback,
            history: History::new(),
            recorder: Recorder::new(),
            revision: 0,
            live: LiveSwitches::default(),
        })
    }

    /// The document as edited so far.
    pub fn project(&self) -> &Project {
        &self.project
    }

    /// The character the project animates.
    pub fn character(&self) -> &Character {
        &self.character
    }

    /// The setup compiled: what evaluation reads.
    pub fn evaluator(&self) -> &Evaluator {
        &self.evaluator
    }

    /// The performance compiled against [`Self::evaluator`]: what a bake or a worker thread
    /// clones instead of the whole session.
    pub fn playback(&self) -> &Playback {
        &self.playback
    }

    /// The undo and redo stacks.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// The take recorder.
    pub fn recorder(&self) -> &Recorder {
        &self.recorder
    }

    /// Changes with every edit, undo and redo.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Applies an edit through the history. A setup the evaluator cannot compile is undone
    /// again and reported, so the session never holds a document it cannot play.
    pub fn execute(&mut self, command: Command) -> Result<(), SessionError> {
        let touched = self.history.execute(&mut self.project, &self.character, command)?;
        if let Err(e) = self.refresh(touched) {
            self.history.undo(&mut self.project, &self.character)?;
            self.refresh(touched)?;
            return Err(e);
        }
        self.revision += 1;
        Ok(())
    }

    /// Makes the last two edits one undo step called `label` (see [`History::join_last`]).
    pub fn join_last_edits(&mut self, label: &str) -> bool {
        self.history.join_last(label)
    }

    /// Undoes the last edit; returns its label.
    pub fn undo(&mut self) -> Result<Option<String>, SessionError> {
        let step = self.history.undo(&mut self.project, &self.character)?;
        self.after_step(step)
    }

    /// Redoes the last undone edit; returns its label.
    pub fn redo(&mut self) -> Result<Option<String>, SessionError> {
        let step = self.history.redo(&mut self.project, &self.character)?;
        self.after_step(step)
    }

    fn after_step(
        &mut self,
        step: Option<(String, Touched)>,
    ) -> Result<Option<String>, SessionError> {
        let Some((label, touched)) = step else { return Ok(None) };
        self.refresh(touched)?;
        self.revision += 1;
        Ok(Some(label))
    }

    fn refresh(&mut self, touched: Touched) -> Result<(), SessionError> {
        if touched.setup {
            self.evaluator = Evaluator::new(&self.character, &self.project.setup)?;
            self.buffers = self.evaluator.buffers();
            self.input = self.evaluator.rest_input();
        }
        if touched.setup || touched.performance {
            self.playback = Playback::new(&self.project.performance, &self.evaluator);
            // A preview goes on over the edited document.
            if self.live.playback.is_some() {
                self.live.playback = Some(self.preview_playback(&self.live.lane));
            }
        }
        Ok(())
    }

    /// What evaluation plays: the live preview of bank switches, else the performance.
    fn playing(&self) -> &Playback {
        self.live.over(&self.playback)
    }

    /// Switches to `bank` from scene frame `frame` on, live: the lane plays it from there
    /// (blended with the default half-life) in every evaluation until the preview ends
    /// ([`Self::end_preview`]; edits keep it). While recording, the switch is also kept for the
    /// pass, which adds it to the bank lane; otherwise it writes nothing. Returns the switch.
    pub fn switch_bank(&mut self, frame: f64, bank: BankId) -> Result<BankSwitch, SessionError> {
        if self.project.setup.bank(bank).is_err() || !(frame.is_finite() && frame >= 0.0) {
            return Err(SessionError::Switch { bank, frame });
        }
        let switch = BankSwitch::new(frame, bank);
        let mut lane = if self.live.playback.is_some() {
            std::mem::take(&mut self.live.lane)
        } else {
            self.project.performance.bank_switches().to_vec()
        };
        lane.retain(|s| s.frame < frame);
        lane.push(switch);
        self.live.playback = Some(self.preview_playback(&lane));
        self.live.lane = lane;
        if matches!(self.recorder.state(), crate::recorder::RecorderState::Recording { .. }) {
            self.live.recorded.push(switch);
        }
        Ok(switch)
    }

    /// The performance played with `lane` instead of its own.
    fn preview_playback(&self, lane: &[BankSwitch]) -> Playback {
        let mut performance = self.project.performance.clone();
        match performance.bank_switches_set(lane.to_vec(), |_| true) {
            Ok(_) => Playback::new(&performance, &self.evaluator),
            Err(_) => self.playback.clone(),
        }
    }

    /// Shows `bank` throughout (a cut at frame 0), writing nothing: what the design mode
    /// edits. Showing it again costs nothing.
    pub fn show_bank(&mut self, bank: BankId) {
        let lane = [BankSwitch { frame: 0.0, bank, half_life_s: 0.0 }];
        if self.live.playback.is_none() || self.live.lane != lane {
            self.live.playback = Some(self.preview_playback(&lane));
            self.live.lane = lane.to_vec();
        }
    }

    /// The bank switches made while recording so far (for the journal).
    pub fn recorded_switches(&self) -> &[BankSwitch] {
        &self.live.recorded
    }

    /// Ends the preview of live switches: the document's lane plays again.
    pub fn end_preview(&mut self) {
        self.live.playback = None;
    }

    /// Whether live switches are being previewed.
    pub fn previewing(&self) -> bool {
        self.live.playback.is_some()
    }

    /// The bank playing at scene frame `frame` (the preview's, while one is on).
    pub fn bank_at(&self, frame: f64) -> BankId {
        self.evaluator.bank_ids()[self.bank_index_at(frame)]
    }

    /// [`Self::bank_at`] as the evaluator's bank index.
    pub fn bank_index_at(&self, frame: f64) -> usize {
        self.playing().bank_at(frame)
    }

    /// Evaluates the performance at scene frame `frame`: the bank playing there, blended
    /// out of the last switch.
    pub fn evaluate_at(&mut self, frame: f64) -> &EvalBuffers {
        let playback = self.live.over(&self.playback);
        playback.evaluate(&self.evaluator, frame, &mut self.input, &mut self.buffers);
        &self.buffers
    }

    /// Evaluates at scene frame `frame` with some controllers held at `overrides` (set frame;
    /// absolute for top controllers, an offset for driven ones): a live drag or pose mode.
    pub fn evaluate_with(&mut self, frame: f64, overrides: &[(SetId, DVec3)]) -> &EvalBuffers {
        let playback = self.live.over(&self.playback);
        playback.input_at(frame, &mut self.input);
        for (set, position) in overrides {
            if let Some(slot) = self.evaluator.slot(*set) {
                self.input[slot] = *position;
            }
        }
        playback.evaluate_input(&self.evaluator, frame, &self.input, &mut self.buffers);
        &self.buffers
    }

    /// Pose mode: evaluates at `frame` with controllers held at absolute positions in their
    /// set frames (driven ones too, as a synchronizing set's pose is made) and manipulators
    /// held at values (as an individual set's pose is made), everything else as performed.
    pub fn evaluate_posed(
        &mut self,
        frame: f64,
        held_controllers: &[(SetId, DVec3)],
        held_values: &[(ManipulatorId, ManipulatorValue)],
    ) -> &EvalBuffers {
        let playback = self.live.over(&self.playback);
        playback.input_at(frame, &mut self.input);
        let mut driven = false;
        for &(set, position) in held_controllers {
            match self.evaluator.slot(set) {
                Some(slot) if self.evaluator.is_top(slot) => self.input[slot] = position,
                Some(_) => driven = true,
                None => {}
            }
        }
        let evaluator = &self.evaluator;
        playback.evaluate_values(evaluator, frame, &self.input, &mut self.buffers);
        if driven {
            // A driven controller is its parent's output plus its input; the parent does not
            // depend on the child, so one more pass with the difference holds it exactly.
            for &(set, position) in held_controllers {
                if let Some(slot) = self.evaluator.slot(set)
                    && !self.evaluator.is_top(slot)
                {
                    let from_parent = self.buffers.controllers[slot] - self.input[slot];
                    self.input[slot] = position - from_parent;
                }
            }
            playback.evaluate_values(evaluator, frame, &self.input, &mut self.buffers);
        }
        for (manipulator, value) in held_values {
            if let Some(slot) = self.evaluator.manipulator_slot(*manipulator) {
                self.buffers.values[slot] = *value;
            }
        }
        self.evaluator.pose_from_values(&mut self.buffers);
        &self.buffers
    }

    /// Evaluates scene frame `frame` into caller-owned buffers (from [`Evaluator::buffers`] and
    /// [`Evaluator::rest_input`]), leaving the session's own state alone: ghosts, previews.
    pub fn evaluate_into(&self, frame: f64, input: &mut [DVec3], buffers: &mut EvalBuffers) {
        self.playing().evaluate(&self.evaluator, frame, input, buffers);
    }

    /// The evaluated state of the last [`Session::evaluate_at`].
    pub fn buffers(&self) -> &EvalBuffers {
        &self.buffers
    }

    /// `world_from_frame` of `set` at scene frame `frame` under the current performance.
    pub fn world_from_frame_at(
        &mut self,
        set: SetId,
        frame: f64,
    ) -> Result<DAffine3, SessionError> {
        let slot = self.evaluator.slot(set).ok_or(SessionError::UnknownSet(set))?;
        self.evaluate_at(frame);
        Ok(self.evaluator.world_from_frame(slot, &self.buffers.model_from_joint))
    }

    /// The world position of `set`'s controller at scene frame `frame`.
    pub fn controller_world_at(&mut self, set: SetId, frame: f64) -> Result<DVec3, SessionError> {
        let slot = self.evaluator.slot(set).ok_or(SessionError::UnknownSet(set))?;
        self.evaluate_at(frame);
        let world_from_frame =
            self.evaluator.world_from_frame(slot, &self.buffers.model_from_joint);
        Ok(world_from_frame.transform_point3(self.buffers.controllers[slot]))
    }

    /// Arms the recorder on a controller.
    pub fn arm(&mut self, settings: TakeSettings) -> Result<(), SessionError> {
        self.arm_pass(vec![settings])
    }

    /// Arms the recorder for a pass over several controllers at once (one take each, one
    /// clock): what a bound gamepad performs.
    pub fn arm_pass(&mut self, pass: Vec<TakeSettings>) -> Result<(), SessionError> {
        for settings in &pass {
            self.evaluator
                .slot(settings.controller)
                .ok_or(SessionError::UnknownSet(settings.controller))?;
        }
        Ok(self.recorder.arm_pass(pass)?)
    }

    /// Where `set`'s controller is at scene frame `frame`: what a pass of bindings starts from.
    pub fn grab(&mut self, set: SetId, frame: f64) -> Result<Grab, SessionError> {
        let slot = self.evaluator.slot(set).ok_or(SessionError::UnknownSet(set))?;
        self.evaluate_at(frame);
        let world_from_frame =
            self.evaluator.world_from_frame(slot, &self.buffers.model_from_joint);
        Ok(Grab { controller: set, local: self.buffers.controllers[slot], world_from_frame })
    }

    /// Starts recording at wall time `wall_s`.
    pub fn start(&mut self, wall_s: f64) -> Result<(), SessionError> {
        self.live.recorded.clear();
        self.live.presses = 0;
        Ok(self.recorder.start(wall_s)?)
    }

    /// Records a pointer sample at wall time `wall_s`: `world` is the point the caller's camera
    /// unprojected. The controller's frame comes from the layers playing at that sample's
    /// scene time.
    pub fn pointer(&mut self, wall_s: f64, world: DVec3) -> Result<TakeSample, SessionError> {
        let Some(take) = self.recorder.take() else {
            return Ok(self.recorder.pointer(wall_s, world, |_| DAffine3::IDENTITY)?);
        };
        let set = take.settings.controller;
        let slot = self.evaluator.slot(set).ok_or(SessionError::UnknownSet(set))?;
        let (playback, evaluator) = (self.live.over(&self.playback), &self.evaluator);
        let (input, buffers) = (&mut self.input, &mut self.buffers);
        let sample = self.recorder.pointer(wall_s, world, |frame| {
            evaluate_for(playback, evaluator, frame, &[slot], input, buffers);
            evaluator.world_from_frame(slot, &buffers.model_from_joint)
        })?;
        Ok(sample)
    }

    /// Arms the armed pass to record these layers' weights too (a trigger's fade).
    pub fn arm_weights(&mut self, layers: Vec<LayerId>) -> Result<(), SessionError> {
        for layer in &layers {
            self.project.performance.layer(*layer).map_err(CommandError::from)?;
        }
        Ok(self.recorder.arm_weights(layers)?)
    }

    /// Arms and starts, at wall time `wall_s`, a pass of `table`'s bindings on `settings`'
    /// clock: a take per bound controller, grabbed where the layers put it at the start frame,
    /// and every bound layer weight. A pass of layer weights alone keeps its clock on the first
    /// layer's controller, which nothing moves, so it records nothing. `camera` is the view
    /// for view-plane and view-ray rows. Live input and scripts both start passes here.
    pub fn start_bindings_pass(
        &mut self,
        table: &BindingTable,
        settings: &PassSettings,
        camera: Option<&Camera>,
        wall_s: f64,
    ) -> Result<BindingsPass, SessionError> {
        let weights = table.weight_layers();
        let mut controllers = table.controllers();
        if controllers.is_empty() {
            let layer = weights.first().ok_or(SessionError::NothingBound)?;
            let layer = self.project.performance.layer(*layer).map_err(CommandError::from)?;
            controllers.push(layer.controller);
        }
        let fps = self.project.performance.timeline.fps;
        let mut takes = Vec::with_capacity(controllers.len());
        let mut grabs = Vec::with_capacity(controllers.len());
        for set in &controllers {
            let controller = &self.project.setup.set(*set).map_err(CommandError::from)?;
            let name = match &settings.name {
                Some(name) => format!("{name} · {}", controller.controller_name),
                None => format!("{} pass", controller.controller_name),
            };
            takes.push(TakeSettings {
                controller: *set,
                speed: settings.speed,
                start_frame: settings.start_frame,
                loop_range: settings.loop_range,
                punch: settings.punch,
                mode: settings.mode,
                smoothing: settings.smoothing,
                fps,
                name,
            });
            grabs.push(self.grab(*set, settings.start_frame)?);
        }
        let size = self.character.rest_extent();
        let drive = Drive::new(table, &self.project.setup, &grabs, camera, size)?;
        self.arm_pass(takes.clone())?;
        self.arm_weights(weights.clone())?;
        self.start(wall_s)?;
        Ok(BindingsPass { drive, takes, weights })
    }

    /// Records the pass at wall time `wall_s`: each controller where `drive` puts it and each
    /// bound layer weight, from the moment it first moves (a controller never touched records
    /// nothing, so it gets no layer, live or recovered). `drive`'s event times count from the
    /// start of recording. Call it after each instant's events and at every display frame, so
    /// returns and rate bindings are sampled between events too.
    pub fn drive(
        &mut self,
        wall_s: f64,
        drive: &Drive,
    ) -> Result<Vec<Option<TakeSample>>, SessionError> {
        let elapsed = self.recorder.elapsed(wall_s).unwrap_or(0.0);
        let sets: Vec<SetId> =
            self.recorder.takes().iter().map(|t| t.settings.controller).collect();
        let layers: Vec<LayerId> = self.recorder.weights().iter().map(|w| w.layer).collect();
        let mut slots = Vec::with_capacity(sets.len());
        for set in &sets {
            slots.push(self.evaluator.slot(*set).ok_or(SessionError::UnknownSet(*set))?);
        }
        let (playback, evaluator) = (self.live.over(&self.playback), &self.evaluator);
        let (input, buffers) = (&mut self.input, &mut self.buffers);
        let samples = self.recorder.sample(wall_s, |frame, locals, factors| {
            evaluate_for(playback, evaluator, frame, &slots, input, buffers);
            for ((local, set), slot) in locals.iter_mut().zip(&sets).zip(&slots) {
                if drive.moved(*set) {
                    let world_from_frame =
                        evaluator.world_from_frame(*slot, &buffers.model_from_joint);
                    *local = drive.local(*set, elapsed, &world_from_frame);
                }
            }
            for (factor, layer) in factors.iter_mut().zip(&layers) {
                if drive.weight_moved(*layer) {
                    *factor = drive.weight(*layer, elapsed);
                }
            }
        })?;
        // A bound button pressed since the last call switches banks where the scene was then.
        let wall_start = wall_s - elapsed;
        let presses = drive.bank_presses();
        let new: Vec<(f64, BankId)> = presses[self.live.presses.min(presses.len())..].to_vec();
        self.live.presses = presses.len();
        for (t, bank) in new {
            let frame = self.recorder.scene_time(wall_start + t).map_or(0.0, |(f, _)| f);
            self.switch_bank(frame, bank)?;
        }
        Ok(samples)
    }

    /// Stops a pass and adds what it recorded as one undoable edit: a layer per controller
    /// that moved, a keyed weight per layer weight that moved. Returns the pass (for the
    /// journal) and the new layers.
    pub fn stop_pass(&mut self, wall_s: f64) -> Result<(Pass, Vec<LayerId>), SessionError> {
        let pass = self.recorder.stop_pass(wall_s)?;
        let switches = std::mem::take(&mut self.live.recorded);
        let ids = self.add_pass(&pass.takes, &pass.weights, &switches)?;
        if !switches.is_empty() {
            // The lane holds them now: it plays as the document says.
            self.live.playback = None;
        }
        Ok((pass, ids))
    }

    /// Stops recording and adds the take's layers as one undoable edit; returns the take (for
    /// the journal) and the new layers' ids.
    pub fn stop(&mut self, wall_s: f64) -> Result<(Take, Vec<LayerId>), SessionError> {
        let take = self.recorder.stop(wall_s)?;
        let switches = std::mem::take(&mut self.live.recorded);
        let ids = self.add_pass(std::slice::from_ref(&take), &[], &switches)?;
        if !switches.is_empty() {
            self.live.playback = None;
        }
        Ok((take, ids))
    }

    /// Adds a take's layers (a finished or a recovered one) as one undoable edit.
    pub fn add_take(&mut self, take: &Take) -> Result<Vec<LayerId>, SessionError> {
        self.add_pass(std::slice::from_ref(take), &[], &[])
    }

    /// Adds what a pass recorded (finished or recovered) as one undoable edit: its takes'
    /// layers, its weight takes' keyed factors (on the pass's clock, over the layers' earlier
    /// keys) and the bank switches made during it (each put in the lane, one at its frame
    /// replaced). A weight take of a layer deleted since, or a switch to a bank deleted
    /// since, is skipped.
    pub fn add_pass(
        &mut self,
        takes: &[Take],
        weights: &[WeightTake],
        switches: &[BankSwitch],
    ) -> Result<Vec<LayerId>, SessionError> {
        let performance = &self.project.performance;
        let layers: Vec<_> = takes
            .iter()
            .flat_map(|take| {
                let top = self.project.setup.is_top(take.settings.controller);
                take.layers(performance, top)
            })
            .collect();
        let first = performance.next_layer_id().0;
        let count = layers.len() as u32;
        let mut commands: Vec<Command> = layers.into_iter().map(Command::LayerAdd).collect();
        if let Some(clock) = takes.first().map(|t| &t.settings) {
            for weight in weights {
                let Ok(layer) = performance.layer(weight.layer) else { continue };
                if let Some(keys) = weight.curve(clock, layer.weight_keys.as_ref()) {
                    let keys = Some(keys);
                    commands.push(Command::LayerWeightKeys { layer: weight.layer, keys });
                }
            }
        }
        let setup = &self.project.setup;
        let known: Vec<&BankSwitch> =
            switches.iter().filter(|s| setup.bank(s.bank).is_ok()).collect();
        if !known.is_empty() {
            let mut lane = performance.bank_switches().to_vec();
            for switch in known {
                insert(&mut lane, *switch);
            }
            commands.push(Command::BankSwitches(lane));
        }
        if !commands.is_empty() {
            self.execute(Command::Batch(commands))?;
        }
        Ok((first..first + count).map(LayerId).collect())
    }
}

/// Evaluates scene frame `frame` for recording the sets in `slots`: as the lane plays there,
/// or, when the first of them belongs to another bank, that bank (a controller's frame is
/// its own bank's pose).
fn evaluate_for(
    playback: &Playback,
    evaluator: &Evaluator,
    frame: f64,
    slots: &[usize],
    input: &mut [DVec3],
    buffers: &mut EvalBuffers,
) {
    match slots.first().map(|&slot| evaluator.bank_of(slot)) {
        Some(bank) if bank != playback.bank_at(frame) => {
            playback.input_at(frame, input);
            evaluator.evaluate_bank(bank, input, buffers);
        }
        _ => playback.evaluate(evaluator, frame, input, buffers),
    }
}
