//! The recorder (DESIGN §5): a state machine, idle → armed → recording → idle, driven by
//! events that carry their own wall-clock stamps, so the studio, the CLI and the tests drive the
//! same code. It maps wall time to scene time (playback speed, loop range), stores pointer
//! samples in the controller's set frame at each sample's scene time, and turns a finished
//! take into layers on the project's frame grid.

use glam::{DAffine3, DVec3};
use serde::{Deserialize, Serialize};

use crate::performance::{
    FrameRange, Layer, LayerId, LayerMode, LayerSource, Performance, RecordedPath, Smoothing,
    WeightCurve,
};
use crate::setup::SetId;

/// Playback speeds the recorder accepts.
pub const SPEED_RANGE: std::ops::RangeInclusive<f64> = 0.25..=1.0;

/// What to record, chosen when arming.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TakeSettings {
    /// The set whose controller is performed.
    pub controller: SetId,
    /// Scene seconds per wall second, in [`SPEED_RANGE`].
    pub speed: f64,
    /// Scene frame where the take starts (the playhead when recording begins).
    pub start_frame: f64,
    /// Loop recording: scene time wraps inside this range and each cycle becomes a layer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_range: Option<FrameRange>,
    /// Punch-in/out: only this range is kept, cross-faded at its ends.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub punch: Option<FrameRange>,
    /// Layer mode; `None` picks replace for the first playing layer of a top controller and
    /// additive otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<LayerMode>,
    /// Smoothing of the layers made from this take (re-editable later).
    #[serde(default)]
    pub smoothing: Smoothing,
    /// Project frame rate (the grid the take is resampled to).
    pub fps: u32,
    /// Base name of the layers made from this take.
    pub name: String,
}

/// One stored pointer sample: scene time and the controller position in its set frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TakeSample {
    /// Loop cycle (0 without loop recording).
    pub cycle: u32,
    /// Scene time in frames.
    pub frame: f64,
    /// Position in the controller's set frame.
    pub local: DVec3,
}

/// A take: its settings and every sample so far. The journal writes exactly this.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Take {
    /// How the take was recorded.
    pub settings: TakeSettings,
    /// Every sample so far, in time order.
    pub samples: Vec<TakeSample>,
}

/// One stored sample of a layer's weight factor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WeightSample {
    /// Loop cycle (0 without loop recording).
    pub cycle: u32,
    /// Scene time in frames.
    pub frame: f64,
    /// The factor on the layer's weight, ≥ 0.
    pub factor: f64,
}

/// A layer's weight performed in a pass: it becomes the layer's keyed weight factor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WeightTake {
    /// The layer.
    pub layer: LayerId,
    /// Every sample so far, in time order.
    pub samples: Vec<WeightSample>,
}

/// What a pass recorded: a take per controller and a weight take per bound layer weight.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pass {
    /// One per controller, in the order armed.
    pub takes: Vec<Take>,
    /// One per layer weight, in the order armed.
    pub weights: Vec<WeightTake>,
}

/// Where the recorder is.
#[derive(Debug, Clone, PartialEq)]
pub enum RecorderState {
    /// Nothing armed.
    Idle,
    /// Armed: the pass starts with the next start event. One take per controller.
    Armed(Vec<TakeSettings>),
    /// Recording a pass.
    Recording {
        /// One take per controller, so far.
        takes: Vec<Take>,
        /// One weight take per bound layer weight, so far.
        weights: Vec<WeightTake>,
        /// Wall-clock time recording started, seconds.
        wall_start_s: f64,
        /// Wall-clock time of the latest event, seconds.
        last_wall_s: f64,
    },
}

/// A refused recorder event; the recorder's state is unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecorderError {
    /// An event the recorder's state does not allow (the state, named).
    #[error("the recorder is {0}, which this event needs it not to be")]
    WrongState(&'static str),
    /// A speed outside 0.25–1×.
    #[error("playback speed {0} is outside 0.25–1×")]
    Speed(f64),
    /// An event earlier than the one before it.
    #[error("event at wall time {at} s comes before the previous one at {previous} s")]
    OutOfOrder {
        /// This event's wall time, seconds.
        at: f64,
        /// The previous event's, seconds.
        previous: f64,
    },
    /// A non-finite sample or time stamp.
    #[error("a pointer sample or stamp is not finite")]
    NonFinite,
    /// A loop range without frames.
    #[error("the loop range is empty")]
    EmptyLoop,
    /// A frame rate other than 24, 25, 30 or 60 fps.
    #[error("frame rate {0} fps is not one of 24, 25, 30, 60")]
    FrameRate(u32),
    /// A pass without takes, with one controller twice, or whose takes disagree on the clock
    /// (speed, start, loop, punch, frame rate): a pass has one clock.
    #[error("a pass needs one take per controller on one clock: {0}")]
    Pass(&'static str),
}

/// The recorder. Events: [`Recorder::arm`], [`Recorder::start`], [`Recorder::pointer`],
/// [`Recorder::stop`], [`Recorder::disarm`].
#[derive(Debug, Clone, PartialEq)]
pub struct Recorder {
    state: RecorderState,
    /// The layer weights the armed pass records (kept apart so the single-take API stays).
    armed_weights: Vec<LayerId>,
}

impl Default for Recorder {
    fn default() -> Self {
        Self { state: RecorderState::Idle, armed_weights: Vec::new() }
    }
}

impl Recorder {
    /// An idle recorder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Where the recorder is.
    pub fn state(&self) -> &RecorderState {
        &self.state
    }

    /// The take being recorded, if any (the first of a pass).
    pub fn take(&self) -> Option<&Take> {
        self.takes().first()
    }

    /// The takes being recorded: one per controller of the pass (empty unless recording).
    pub fn takes(&self) -> &[Take] {
        match &self.state {
            RecorderState::Recording { takes, .. } => takes,
            _ => &[],
        }
    }

    /// The weight takes being recorded (empty unless recording).
    pub fn weights(&self) -> &[WeightTake] {
        match &self.state {
            RecorderState::Recording { weights, .. } => weights,
            _ => &[],
        }
    }

    /// Armed → armed, also recording these layers' weights (each once) in the pass.
    pub fn arm_weights(&mut self, layers: Vec<LayerId>) -> Result<(), RecorderError> {
        if !matches!(self.state, RecorderState::Armed(_)) {
            return Err(RecorderError::WrongState(self.state_name()));
        }
        if layers.iter().enumerate().any(|(i, l)| layers[..i].contains(l)) {
            return Err(RecorderError::Pass("a layer weight twice"));
        }
        self.armed_weights = layers;
        Ok(())
    }

    fn state_name(&self) -> &'static str {
        match self.state {
            RecorderState::Idle => "idle",
            RecorderState::Armed(_) => "armed",
            RecorderState::Recording { .. } => "recording",
        }
    }

    /// Idle or armed → armed with `settings`.
    pub fn arm(&mut self, settings: TakeSettings) -> Result<(), RecorderError> {
        self.arm_pass(vec![settings])
    }

    /// Idle or armed → armed for a pass of several controllers at once: one take each, all on
    /// one clock (the same speed, start, loop, punch and frame rate).
    pub fn arm_pass(&mut self, pass: Vec<TakeSettings>) -> Result<(), RecorderError> {
        if matches!(self.state, RecorderState::Recording { .. }) {
            return Err(RecorderError::WrongState(self.state_name()));
        }
        let Some(first) = pass.first() else { return Err(RecorderError::Pass("no takes")) };
        for settings in &pass {
            if !SPEED_RANGE.contains(&settings.speed) {
                return Err(RecorderError::Speed(settings.speed));
            }
            if !crate::performance::FRAME_RATES.contains(&settings.fps) {
                return Err(RecorderError::FrameRate(settings.fps));
            }
            if !settings.start_frame.is_finite() {
                return Err(RecorderError::NonFinite);
            }
            if settings.loop_range.is_some_and(|r| r.is_empty())
                || settings.punch.is_some_and(|r| r.is_empty())
            {
                return Err(RecorderError::EmptyLoop);
            }
            let clock = |s: &TakeSettings| (s.speed, s.start_frame, s.loop_range, s.punch, s.fps);
            if clock(settings) != clock(first) {
                return Err(RecorderError::Pass("the takes' clocks differ"));
            }
        }
        for (i, settings) in pass.iter().enumerate() {
            if pass[..i].iter().any(|o| o.controller == settings.controller) {
                return Err(RecorderError::Pass("a controller twice"));
            }
        }
        self.state = RecorderState::Armed(pass);
        self.armed_weights.clear();
        Ok(())
    }

    /// Armed → idle.
    pub fn disarm(&mut self) -> Result<(), RecorderError> {
        match self.state {
            RecorderState::Armed(_) => {
                self.state = RecorderState::Idle;
                self.armed_weights.clear();
                Ok(())
            }
            _ => Err(RecorderError::WrongState(self.state_name())),
        }
    }

    /// Armed → recording, the clock starting at `wall_s`.
    pub fn start(&mut self, wall_s: f64) -> Result<(), RecorderError> {
        if !wall_s.is_finite() {
            return Err(RecorderError::NonFinite);
        }
        let RecorderState::Armed(pass) = &self.state else {
            return Err(RecorderError::WrongState(self.state_name()));
        };
        let takes =
            pass.iter().map(|s| Take { settings: s.clone(), samples: Vec::new() }).collect();
        let weights = std::mem::take(&mut self.armed_weights)
            .into_iter()
            .map(|layer| WeightTake { layer, samples: Vec::new() })
            .collect();
        self.state =
            RecorderState::Recording { takes, weights, wall_start_s: wall_s, last_wall_s: wall_s };
        Ok(())
    }

    /// Wall seconds since recording started, while recording: the time a pass's input events
    /// count from.
    pub fn elapsed(&self, wall_s: f64) -> Option<f64> {
        match &self.state {
            RecorderState::Recording { wall_start_s, .. } => Some(wall_s - wall_start_s),
            _ => None,
        }
    }

    /// The scene frame and loop cycle at wall time `wall_s` while recording: what the caller
    /// plays back the other layers at.
    pub fn scene_time(&self, wall_s: f64) -> Option<(f64, u32)> {
        let RecorderState::Recording { takes, wall_start_s, .. } = &self.state else {
            return None;
        };
        Some(scene_time(&takes[0].settings, wall_s - wall_start_s))
    }

    /// Stores a pointer sample: `world` is the controller position the caller unprojected onto
    /// the view plane; `world_from_frame(frame)` gives the controller's set frame at that scene
    /// frame (from the lower layers the caller plays back). A pass's first take gets it.
    pub fn pointer(
        &mut self,
        wall_s: f64,
        world: DVec3,
        world_from_frame: impl FnOnce(f64) -> DAffine3,
    ) -> Result<TakeSample, RecorderError> {
        if !world.is_finite() {
            return Err(RecorderError::NonFinite);
        }
        let samples = self.sample(wall_s, |frame, locals, _| {
            locals[0] = Some(world_from_frame(frame).inverse().transform_point3(world));
        })?;
        Ok(samples.into_iter().flatten().next().expect("the pointer's take got a sample"))
    }

    /// Stores samples at wall time `wall_s`: `sampled(frame, locals, factors)` writes, at scene
    /// frame `frame`, each take's controller position in its set frame and each weight take's
    /// factor, in the order armed; `None` stores nothing for it (a controller not moved yet).
    /// Refused, storing nothing, if a value is not finite or the time goes back. Returns the
    /// takes' samples stored.
    pub fn sample(
        &mut self,
        wall_s: f64,
        sampled: impl FnOnce(f64, &mut [Option<DVec3>], &mut [Option<f64>]),
    ) -> Result<Vec<Option<TakeSample>>, RecorderError> {
        if !wall_s.is_finite() {
            return Err(RecorderError::NonFinite);
        }
        let name = self.state_name();
        let RecorderState::Recording { takes, weights, wall_start_s, last_wall_s } =
            &mut self.state
        else {
            return Err(RecorderError::WrongState(name));
        };
        if wall_s < *last_wall_s {
            return Err(RecorderError::OutOfOrder { at: wall_s, previous: *last_wall_s });
        }
        let (frame, cycle) = scene_time(&takes[0].settings, wall_s - *wall_start_s);
        let mut locals = vec![None; takes.len()];
        let mut factors = vec![None; weights.len()];
        sampled(frame, &mut locals, &mut factors);
        let finite = locals.iter().flatten().all(|p| p.is_finite())
            && factors.iter().flatten().all(|f| f.is_finite() && *f >= 0.0);
        if !finite {
            return Err(RecorderError::NonFinite);
        }
        *last_wall_s = wall_s;
        let stored: Vec<Option<TakeSample>> = locals
            .into_iter()
            .map(|local| local.map(|local| TakeSample { cycle, frame, local }))
            .collect();
        for (take, sample) in takes.iter_mut().zip(&stored) {
            take.samples.extend(*sample);
        }
        for (weight, factor) in weights.iter_mut().zip(factors) {
            weight.samples.extend(factor.map(|factor| WeightSample { cycle, frame, factor }));
        }
        Ok(stored)
    }

    /// Recording → idle, returning the take (the first of a pass).
    pub fn stop(&mut self, wall_s: f64) -> Result<Take, RecorderError> {
        Ok(self.stop_pass(wall_s)?.takes.swap_remove(0))
    }

    /// Recording → idle, returning every take of the pass.
    pub fn stop_pass(&mut self, wall_s: f64) -> Result<Pass, RecorderError> {
        let name = self.state_name();
        let RecorderState::Recording { last_wall_s, .. } = &self.state else {
            return Err(RecorderError::WrongState(name));
        };
        if !wall_s.is_finite() {
            return Err(RecorderError::NonFinite);
        }
        if wall_s < *last_wall_s {
            return Err(RecorderError::OutOfOrder { at: wall_s, previous: *last_wall_s });
        }
        let state = std::mem::replace(&mut self.state, RecorderState::Idle);
        let RecorderState::Recording { takes, weights, .. } = state else {
            unreachable!("checked above")
        };
        Ok(Pass { takes, weights })
    }
}

fn scene_time(settings: &TakeSettings, wall_elapsed_s: f64) -> (f64, u32) {
    let elapsed = wall_elapsed_s.max(0.0) * settings.speed * f64::from(settings.fps);
    // Stamps like 100 + k/30 s carry rounding noise; within a microframe of a frame is on it
    // (so a loop seam falls where the performer meant it).
    let elapsed = if (elapsed - elapsed.round()).abs() < 1e-6 { elapsed.round() } else { elapsed };
    let frame = settings.start_frame + elapsed;
    match settings.loop_range {
        Some(range) if frame >= range.start => {
            let cycles = ((frame - range.start) / range.len()).floor();
            (range.start + (frame - range.start) - cycles * range.len(), cycles as u32)
        }
        _ => (frame, 0),
    }
}

impl Take {
    /// The layers this take makes on `performance`: one per loop cycle, each resampled to the
    /// frame grid (linear between samples), clipped to the punch range. Cycles that cover no
    /// grid frame are dropped.
    pub fn layers(&self, performance: &Performance, top: bool) -> Vec<Layer> {
        let settings = &self.settings;
        let cycles = self.samples.iter().map(|s| s.cycle).max().map_or(0, |c| c + 1);
        let mut first_playing = top
            && !performance
                .layers_of(settings.controller)
                .any(|(_, l)| !l.muted && l.weight != 0.0);
        let mut layers = Vec::new();
        for cycle in 0..cycles {
            let samples: Vec<&TakeSample> = self
                .samples
                .iter()
                .filter(|s| s.cycle == cycle)
                .filter(|s| settings.punch.is_none_or(|p| s.frame >= p.start && s.frame < p.end))
                .collect();
            let Some(path) = resample(&samples) else { continue };
            let mode = settings.mode.unwrap_or(if first_playing {
                LayerMode::Replace
            } else {
                LayerMode::Additive
            });
            first_playing = false;
            let name = if cycles > 1 {
                format!("{} · cycle {}", settings.name, cycle + 1)
            } else {
                settings.name.clone()
            };
            let mut layer = Layer::new(&name, settings.controller, LayerSource::Path(path), mode);
            layer.smoothing = settings.smoothing;
            layer.range = settings.punch.or(settings.loop_range);
            if settings.punch.is_none() && settings.loop_range.is_some() {
                // A loop layer covers its whole cycle; a fade would dip at the seam.
                layer.fade_frames = 0.0;
            }
            layer.periodic = performance.timeline.cyclic;
            layers.push(layer);
        }
        layers
    }
}

impl WeightTake {
    /// The keyed factor this weight take makes over `old` on the clock of `settings`: the
    /// samples resampled to whole frames (a loop pass's last cycle, the punch range only),
    /// keys in a straight line dropped, spliced over `old` where it spans. `None` without
    /// samples.
    pub fn curve(&self, settings: &TakeSettings, old: Option<&WeightCurve>) -> Option<WeightCurve> {
        let last = self.samples.iter().map(|s| s.cycle).max()?;
        let samples: Vec<TakeSample> = self
            .samples
            .iter()
            .filter(|s| s.cycle == last)
            .filter(|s| settings.punch.is_none_or(|p| s.frame >= p.start && s.frame < p.end))
            .map(|s| TakeSample { cycle: 0, frame: s.frame, local: DVec3::X * s.factor })
            .collect();
        let path = resample(&samples.iter().collect::<Vec<_>>())?;
        let factors: Vec<f64> = path.positions.iter().map(|p| p.x).collect();
        // A key inside a run of equal factors (a held trigger) adds nothing.
        let same = |a: f64, b: f64| (a - b).abs() < 1e-12;
        let keys = (0..factors.len())
            .filter(|&i| {
                let inside = i > 0 && i + 1 < factors.len();
                !(inside && same(factors[i - 1], factors[i]) && same(factors[i + 1], factors[i]))
            })
            .map(|i| [path.start_frame + i as f64, factors[i]])
            .collect();
        Some(WeightCurve::spliced(old, WeightCurve { keys }))
    }
}

/// Resamples samples (in time order) to every whole frame they span; a take too short to span
/// one frame boundary becomes a single frame at the nearest one.
fn resample(samples: &[&TakeSample]) -> Option<RecordedPath> {
    let (first, last) = (samples.first()?, samples.last()?);
    let start = first.frame.ceil();
    let end = last.frame.floor();
    if end < start {
        let frame = first.frame.round();
        return Some(RecordedPath { start_frame: frame, positions: vec![first.local] });
    }
    let mut positions = Vec::with_capacity((end - start) as usize + 1);
    let mut j = 0;
    let mut frame = start;
    while frame <= end {
        while j + 1 < samples.len() && samples[j + 1].frame <= frame {
            j += 1;
        }
        let a = samples[j];
        let position = match samples.get(j + 1) {
            Some(b) if b.frame > a.frame => {
                a.local.lerp(b.local, ((frame - a.frame) / (b.frame - a.frame)).clamp(0.0, 1.0))
            }
            _ => a.local,
        };
        positions.push(position);
        frame += 1.0;
    }
    Some(RecordedPath { start_frame: start, positions })
}
