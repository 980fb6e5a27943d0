//! Performances (DESIGN §5): per controller a stack of layers, each a recorded path or a keyed
//! curve over scene time, combined by Eq. 6–7 read as a telescoped sum:
//! `Y_c(t) = a_c(t) + Σ_{j≥2} w_j δ_cj(t)` with `δ_cj(t) = x_j(t) − x_j(t_j0)`, held after the
//! pass. Paths are stored in the controller's set frame; poses are never stored, so editing a
//! marker re-propagates to every take.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::banks::{BankLaneError, BankSwitch, check_lane};
use crate::contacts::{ContactError, ContactSettings, ContactSpan, Contacts};
use crate::evaluator::{EvalBuffers, Evaluator};
use crate::inertialize::Inertialization;
use crate::keys::{ControllerKey, KeyCurve, KeyError};
use crate::setup::SetId;

/// Frame rates a project may use.
pub const FRAME_RATES: [u32; 4] = [24, 25, 30, 60];

/// Default cross-fade of replace layers and punch-in/out, in frames (DESIGN §5).
pub const DEFAULT_FADE_FRAMES: f64 = 3.0;

/// A span of scene time in frames, half-open: `start <= t < end`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameRange {
    /// First frame inside.
    pub start: f64,
    /// First frame after.
    pub end: f64,
}

impl FrameRange {
    /// The range `start..end` (checked where it is used: [`FrameRange::check`]).
    pub fn new(start: f64, end: f64) -> Self {
        Self { start, end }
    }

    /// `end - start`, in frames.
    pub fn len(&self) -> f64 {
        self.end - self.start
    }

    /// Whether the range is empty or not finite.
    pub fn is_empty(&self) -> bool {
        self.end <= self.start || !self.start.is_finite() || !self.end.is_finite()
    }
}

/// The project's clock: frame grid, length and loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timeline {
    /// Frames per second, one of [`FRAME_RATES`].
    pub fps: u32,
    /// Scene length in frames (the bake range is `0..frames`).
    pub frames: u32,
    /// Playback and loop-recording range, if looping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_range: Option<FrameRange>,
    /// Whether the clip is cyclic: recorded displacements are made periodic so it still loops.
    #[serde(default)]
    pub cyclic: bool,
}

impl Timeline {
    /// The frame rate must be one of [`FRAME_RATES`]; a loop range must hold frames.
    pub fn check(&self) -> Result<(), LayerError> {
        if !FRAME_RATES.contains(&self.fps) {
            return Err(LayerError::FrameRate(self.fps));
        }
        self.loop_range.as_ref().map_or(Ok(()), FrameRange::check)
    }
}

impl Default for Timeline {
    fn default() -> Self {
        Self { fps: 30, frames: 300, loop_range: None, cyclic: false }
    }
}

/// Identifies a layer within a performance; stable across edits. Layers of one controller
/// stack in id order (the order they were recorded).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct LayerId(pub u32);

/// How a layer combines with the layers below it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LayerMode {
    /// Adds `weight × δ(t)`, the displacement since the layer began.
    Additive,
    /// Lerps from the layers below to the layer's own path by `weight` (absolute). Layer 1 of
    /// a top controller. On a driven controller it acts as additive (driven controllers only
    /// take offsets, DESIGN §1).
    Replace,
}

/// Smoothing of a recorded path: a saved, re-editable parameter (the raw path is kept).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Smoothing {
    /// The path as recorded.
    #[default]
    None,
    /// Centred Gaussian over the frames, σ in frames (truncated at 3σ, renormalised at ends).
    Gaussian {
        /// σ in frames, > 0.
        sigma_frames: f64,
    },
    /// The One Euro filter (Casiez et al. 2012), run forward over the frames.
    OneEuro {
        /// The cut-off at rest, Hz, > 0 (lower: smoother when slow).
        min_cutoff_hz: f64,
        /// How fast the cut-off rises with speed, ≥ 0 (higher: less lag when fast).
        beta: f64,
        /// The cut-off of the speed estimate, Hz, > 0.
        derivative_cutoff_hz: f64,
    },
}

/// A recorded controller path on the frame grid: `positions[i]` at frame `start_frame + i`,
/// in the controller's set frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedPath {
    /// The scene frame of `positions[0]`.
    pub start_frame: f64,
    /// One position a frame, in the controller's set frame.
    pub positions: Vec<DVec3>,
}

/// What a layer plays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LayerSource {
    /// A recorded take: one controller position a frame.
    Path(RecordedPath),
    /// Keys interpolated in time.
    Keys(KeyCurve),
}

/// One pass on one controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    /// Shown in the layer list; need not be unique.
    pub name: String,
    /// The set whose controller this layer moves.
    pub controller: SetId,
    /// What the layer plays.
    pub source: LayerSource,
    /// Whether it adds to the layers below or replaces them.
    pub mode: LayerMode,
    /// Scales δ (additive) or the lerp toward the layer (replace).
    pub weight: f64,
    /// A muted layer contributes nothing.
    #[serde(default)]
    pub muted: bool,
    /// When any layer of a controller is soloed, only its soloed layers play.
    #[serde(default)]
    pub solo: bool,
    /// Punch-in/out: active only inside this range, faded over `fade_frames` at both ends.
    /// `None`: the whole timeline (an absolute layer holds its ends, δ holds after the pass).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<FrameRange>,
    /// Frames of fade in and out at the range's ends, ≥ 0.
    pub fade_frames: f64,
    /// Smoothing of a recorded path (keys are not smoothed).
    pub smoothing: Smoothing,
    /// Made periodic (the drift of the pass spread linearly over it) for cyclic clips.
    #[serde(default)]
    pub periodic: bool,
    /// A performed fade: a keyed factor on `weight` over time (a trigger bound to the layer's
    /// weight records it). `None`: the weight alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight_keys: Option<WeightCurve>,
}

/// A keyed factor on a layer's weight: `[frame, factor]` keys, linear between them, each end
/// held beyond. Factors are ≥ 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct WeightCurve {
    /// `[frame, factor]`, frames strictly increasing.
    pub keys: Vec<[f64; 2]>,
}

impl WeightCurve {
    /// The factor at `frame`.
    pub fn at(&self, frame: f64) -> f64 {
        let keys = &self.keys;
        let Some(first) = keys.first() else { return 1.0 };
        let after = keys.partition_point(|k| k[0] <= frame);
        match (after.checked_sub(1).map(|i| keys[i]), keys.get(after)) {
            (Some(a), Some(b)) => a[1] + (b[1] - a[1]) * (frame - a[0]) / (b[0] - a[0]),
            (Some(a), None) => a[1],
            (None, _) => first[1],
        }
    }

    /// Keys in order, finite, factors ≥ 0, at least one.
    pub fn check(&self) -> Result<(), LayerError> {
        if self.keys.is_empty() {
            return Err(LayerError::Empty);
        }
        for (index, key) in self.keys.iter().enumerate() {
            if !key.iter().all(|v| v.is_finite()) || key[1] < 0.0 {
                return Err(LayerError::NonFiniteKey { index });
            }
            if index > 0 && key[0] <= self.keys[index - 1][0] {
                return Err(LayerError::KeysOutOfOrder { index });
            }
        }
        Ok(())
    }

    /// `new` over `old`: the new keys, and the old ones outside the new span (a punched-in
    /// fade replaces only what it covers).
    pub fn spliced(old: Option<&WeightCurve>, new: WeightCurve) -> WeightCurve {
        let (Some(old), Some(first), Some(last)) = (old, new.keys.first(), new.keys.last()) else {
            return new;
        };
        let (start, end) = (first[0], last[0]);
        let mut keys: Vec<[f64; 2]> = old.keys.iter().copied().filter(|k| k[0] < start).collect();
        keys.extend(new.keys);
        keys.extend(old.keys.iter().copied().filter(|k| k[0] > end));
        WeightCurve { keys }
    }
}

impl Layer {
    /// A layer with the defaults: weight 1, no range, the default fade, no smoothing.
    pub fn new(name: &str, controller: SetId, source: LayerSource, mode: LayerMode) -> Self {
        Self {
            name: name.to_owned(),
            controller,
            source,
            mode,
            weight: 1.0,
            muted: false,
            solo: false,
            range: None,
            fade_frames: DEFAULT_FADE_FRAMES,
            smoothing: Smoothing::None,
            periodic: false,
            weight_keys: None,
        }
    }

    /// The frames the layer's source covers (a single key or sample covers one frame).
    pub fn span(&self) -> FrameRange {
        match &self.source {
            LayerSource::Path(path) => FrameRange::new(
                path.start_frame,
                path.start_frame + path.positions.len().saturating_sub(1) as f64,
            ),
            LayerSource::Keys(curve) => match (curve.keys.first(), curve.keys.last(), curve.period)
            {
                // A cyclic curve spans its whole period (its end repeats its start).
                (Some(a), _, Some(period)) => FrameRange::new(a.frame, a.frame + period),
                (Some(a), Some(b), None) => FrameRange::new(a.frame, b.frame),
                _ => FrameRange::new(0.0, 0.0),
            },
        }
    }

    /// Checks the values a file or a command could get wrong.
    pub fn validate(&self) -> Result<(), LayerError> {
        check_weight(self.weight)?;
        if let Some(keys) = &self.weight_keys {
            keys.check()?;
        }
        check_fade(self.fade_frames)?;
        if let Some(range) = self.range {
            range.check()?;
        }
        self.smoothing.check()?;
        self.source.check()
    }
}

impl FrameRange {
    /// A punch or loop range must hold frames: finite, `end > start`.
    pub fn check(&self) -> Result<(), LayerError> {
        if self.is_empty() { Err(LayerError::EmptyRange(*self)) } else { Ok(()) }
    }
}

impl Smoothing {
    /// Gaussian σ and One Euro cut-offs must be positive and finite, β finite and ≥ 0.
    pub fn check(&self) -> Result<(), LayerError> {
        match *self {
            Smoothing::None => Ok(()),
            Smoothing::Gaussian { sigma_frames } => {
                positive(sigma_frames, "the Gaussian σ (frames)")
            }
            Smoothing::OneEuro { min_cutoff_hz, beta, derivative_cutoff_hz } => {
                positive(min_cutoff_hz, "the One Euro minimum cut-off (Hz)")?;
                positive(derivative_cutoff_hz, "the One Euro derivative cut-off (Hz)")?;
                if beta.is_finite() && beta >= 0.0 {
                    Ok(())
                } else {
                    Err(LayerError::NegativeBeta(beta))
                }
            }
        }
    }
}

impl LayerSource {
    /// A path needs finite samples; keys must be finite, strictly increasing and, on a cyclic
    /// curve, within one period.
    pub fn check(&self) -> Result<(), LayerError> {
        match self {
            LayerSource::Path(path) => {
                if path.positions.is_empty() {
                    return Err(LayerError::Empty);
                }
                if !path.start_frame.is_finite() {
                    return Err(LayerError::NonFinite { what: "the path's start frame" });
                }
                match path.positions.iter().position(|p| !p.is_finite()) {
                    Some(sample) => Err(LayerError::NonFiniteSample { sample }),
                    None => Ok(()),
                }
            }
            LayerSource::Keys(curve) => {
                let (Some(first), Some(last)) = (curve.keys.first(), curve.keys.last()) else {
                    return Err(LayerError::Empty);
                };
                let finite = |k: &ControllerKey| {
                    k.frame.is_finite()
                        && k.position.is_finite()
                        && k.tangent.is_none_or(|t| t.is_finite())
                };
                if let Some(index) = curve.keys.iter().position(|k| !finite(k)) {
                    return Err(LayerError::NonFiniteKey { index });
                }
                if let Some(index) = curve.keys.windows(2).position(|w| w[0].frame >= w[1].frame) {
                    return Err(LayerError::KeysOutOfOrder { index: index + 1 });
                }
                match curve.period {
                    Some(period) if !(period > 0.0 && last.frame < first.frame + period) => {
                        Err(LayerError::KeysBeyondPeriod { period, span: last.frame - first.frame })
                    }
                    _ => Ok(()),
                }
            }
        }
    }
}

fn check_weight(weight: f64) -> Result<(), LayerError> {
    if weight.is_finite() { Ok(()) } else { Err(LayerError::NonFinite { what: "the weight" }) }
}

fn check_fade(fade_frames: f64) -> Result<(), LayerError> {
    if !fade_frames.is_finite() {
        return Err(LayerError::NonFinite { what: "the fade" });
    }
    if fade_frames < 0.0 { Err(LayerError::NegativeFade(fade_frames)) } else { Ok(()) }
}

fn positive(value: f64, what: &'static str) -> Result<(), LayerError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(LayerError::NotPositive { what, value })
    }
}

/// A layer, a performance or an edit of one that cannot be played. One variant per cause.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayerError {
    /// No layer has this id.
    #[error("no layer {0:?}")]
    Unknown(LayerId),
    /// A layer with nothing to play.
    #[error("the layer has no samples or keys")]
    Empty,
    /// A value that must be finite is not.
    #[error("{what} is not finite")]
    NonFinite {
        /// The value, as the message names it.
        what: &'static str,
    },
    /// A sample of a recorded path is not finite.
    #[error("sample {sample} of the recorded path is not finite")]
    NonFiniteSample {
        /// The sample's index in the path.
        sample: usize,
    },
    /// A key is not finite.
    #[error("key {index} is not finite")]
    NonFiniteKey {
        /// The key's index in the curve.
        index: usize,
    },
    /// Keys out of time order.
    #[error("key {index} is not after key {}: keys must be in strictly increasing frames", .index - 1)]
    KeysOutOfOrder {
        /// The first key not after the one before it.
        index: usize,
    },
    /// A cyclic curve's keys span more than its period.
    #[error(
        "a cyclic curve's keys must lie within one period: they span {span} frames, the period \
         is {period}"
    )]
    KeysBeyondPeriod {
        /// The curve's period, frames.
        period: f64,
        /// Frames from the first key to the last.
        span: f64,
    },
    /// A negative fade, frames.
    #[error("the fade is {0} frames; it must be ≥ 0")]
    NegativeFade(f64),
    /// A value that must be positive is not.
    #[error("{what} must be positive, got {value}")]
    NotPositive {
        /// The value, as the message names it.
        what: &'static str,
        /// What it was.
        value: f64,
    },
    /// A negative One Euro β.
    #[error("the One Euro β is {0}; it must be finite and ≥ 0")]
    NegativeBeta(f64),
    /// A range without frames.
    #[error("the range {}..{} holds no frames (it needs a finite end > start)", .0.start, .0.end)]
    EmptyRange(FrameRange),
    /// A stack position beyond the top.
    #[error("stack position {index} is beyond the top of {len} layers")]
    StackPosition {
        /// The position asked for.
        index: usize,
        /// Layers in the stack.
        len: usize,
    },
    /// Two layers with one id.
    #[error("two layers share id {0:?}")]
    DuplicateId(LayerId),
    /// A layer id at or above the file's id counter.
    #[error("layer id {id:?} is not below the file's id counter {next}")]
    IdBeyondCounter {
        /// The layer's id.
        id: LayerId,
        /// The id the file says comes next.
        next: u32,
    },
    /// A frame rate other than 24, 25, 30 or 60 fps.
    #[error("frame rate {0} fps is not one of 24, 25, 30, 60")]
    FrameRate(u32),
    /// A key edit on a recorded layer.
    #[error("the layer is not a keyed curve")]
    NotKeys,
    /// A path edit on a keyed layer.
    #[error("the layer is not a recorded path")]
    NotPath,
    /// Removing the last key of a keyed layer.
    #[error("a keyed curve keeps at least one key")]
    LastKey,
    /// The bank lane cannot be played.
    #[error(transparent)]
    BankLane(#[from] BankLaneError),
    /// The contacts cannot be played.
    #[error(transparent)]
    Contacts(#[from] ContactError),
}

/// A refused key edit: the layer, or the key within it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyEditError {
    /// The layer refused the edit.
    #[error(transparent)]
    Layer(#[from] LayerError),
    /// The key refused the edit.
    #[error(transparent)]
    Key(#[from] KeyError),
}

/// A layer with its id, in a performance's stacking order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerEntry {
    /// The layer's id, stable across edits.
    pub id: LayerId,
    /// The layer.
    pub layer: Layer,
}

/// Every layer of every controller, in stacking order (bottom first), the bank lane and the
/// clock. Each bank's layers are its controllers' layers; they play while it does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Performance {
    /// Frame rate, length and loop range.
    pub timeline: Timeline,
    layers: Vec<LayerEntry>,
    next_layer: u32,
    bank_switches: Vec<BankSwitch>,
    contacts: Contacts,
}

impl Performance {
    /// An empty performance on `timeline`.
    pub fn new(timeline: Timeline) -> Result<Self, LayerError> {
        timeline.check()?;
        Ok(Self {
            timeline,
            layers: Vec::new(),
            next_layer: 0,
            bank_switches: Vec::new(),
            contacts: Contacts::default(),
        })
    }

    /// Where planted feet are pinned to the ground.
    pub fn contacts(&self) -> &Contacts {
        &self.contacts
    }

    /// Replaces the contacts after checking their settings and spans; returns the old ones.
    pub fn contacts_set(&mut self, contacts: Contacts) -> Result<Contacts, LayerError> {
        contacts.check()?;
        Ok(std::mem::replace(&mut self.contacts, contacts))
    }

    /// The bank lane: switches in strictly increasing frames.
    pub fn bank_switches(&self) -> &[BankSwitch] {
        &self.bank_switches
    }

    /// Replaces the bank lane after checking it (every bank one `known` accepts); returns the
    /// old lane. Each timeline edit of a switch (move, retarget, delete, blend) is one of these.
    pub fn bank_switches_set(
        &mut self,
        lane: Vec<BankSwitch>,
        known: impl Fn(crate::BankId) -> bool,
    ) -> Result<Vec<BankSwitch>, LayerError> {
        check_lane(&lane, known)?;
        Ok(std::mem::replace(&mut self.bank_switches, lane))
    }

    /// All layers, bottom first.
    pub fn layers(&self) -> impl Iterator<Item = (LayerId, &Layer)> {
        self.layers.iter().map(|e| (e.id, &e.layer))
    }

    /// The layers of one controller, bottom first.
    pub fn layers_of(&self, controller: SetId) -> impl Iterator<Item = (LayerId, &Layer)> {
        self.layers().filter(move |(_, l)| l.controller == controller)
    }

    /// Where a layer sits in the stack.
    pub fn index_of(&self, id: LayerId) -> Result<usize, LayerError> {
        self.layers.iter().position(|e| e.id == id).ok_or(LayerError::Unknown(id))
    }

    /// The layer with id `id`.
    pub fn layer(&self, id: LayerId) -> Result<&Layer, LayerError> {
        Ok(&self.layers[self.index_of(id)?].layer)
    }

    fn layer_mut(&mut self, id: LayerId) -> Result<&mut Layer, LayerError> {
        let index = self.index_of(id)?;
        Ok(&mut self.layers[index].layer)
    }

    /// Mutes or unmutes a layer; returns the old state.
    pub fn layer_set_mute(&mut self, id: LayerId, muted: bool) -> Result<bool, LayerError> {
        Ok(std::mem::replace(&mut self.layer_mut(id)?.muted, muted))
    }

    /// Solos or unsolos a layer; returns the old state.
    pub fn layer_set_solo(&mut self, id: LayerId, solo: bool) -> Result<bool, LayerError> {
        Ok(std::mem::replace(&mut self.layer_mut(id)?.solo, solo))
    }

    /// Sets a layer's weight factor over time; returns the old one.
    pub fn layer_set_weight_keys(
        &mut self,
        id: LayerId,
        keys: Option<WeightCurve>,
    ) -> Result<Option<WeightCurve>, LayerError> {
        if let Some(keys) = &keys {
            keys.check()?;
        }
        let layer = self.layer_mut(id)?;
        Ok(std::mem::replace(&mut layer.weight_keys, keys))
    }

    /// Sets a layer's weight (finite); returns the old one.
    pub fn layer_set_weight(&mut self, id: LayerId, weight: f64) -> Result<f64, LayerError> {
        let layer = self.layer_mut(id)?;
        check_weight(weight)?;
        Ok(std::mem::replace(&mut layer.weight, weight))
    }

    /// Sets how a layer combines with the ones below; returns the old mode.
    pub fn layer_set_mode(
        &mut self,
        id: LayerId,
        mode: LayerMode,
    ) -> Result<LayerMode, LayerError> {
        Ok(std::mem::replace(&mut self.layer_mut(id)?.mode, mode))
    }

    /// Sets a layer's punch range and fade (frames); returns the old pair.
    pub fn layer_set_range(
        &mut self,
        id: LayerId,
        range: Option<FrameRange>,
        fade_frames: f64,
    ) -> Result<(Option<FrameRange>, f64), LayerError> {
        let layer = self.layer_mut(id)?;
        range.as_ref().map_or(Ok(()), FrameRange::check)?;
        check_fade(fade_frames)?;
        let old = (layer.range, layer.fade_frames);
        (layer.range, layer.fade_frames) = (range, fade_frames);
        Ok(old)
    }

    /// Sets a layer's smoothing; returns the old one.
    pub fn layer_set_smoothing(
        &mut self,
        id: LayerId,
        smoothing: Smoothing,
    ) -> Result<Smoothing, LayerError> {
        let layer = self.layer_mut(id)?;
        smoothing.check()?;
        Ok(std::mem::replace(&mut layer.smoothing, smoothing))
    }

    /// Replaces what a layer plays (take → keys, or back); returns the old source.
    pub fn layer_set_source(
        &mut self,
        id: LayerId,
        source: LayerSource,
    ) -> Result<LayerSource, LayerError> {
        let layer = self.layer_mut(id)?;
        source.check()?;
        Ok(std::mem::replace(&mut layer.source, source))
    }

    /// Renames a layer; returns the old name.
    pub fn layer_rename(&mut self, id: LayerId, name: String) -> Result<String, LayerError> {
        Ok(std::mem::replace(&mut self.layer_mut(id)?.name, name))
    }

    /// A keyed layer's curve, to edit its keys (its own methods keep them in order).
    fn keys_mut(&mut self, id: LayerId) -> Result<&mut KeyCurve, LayerError> {
        match &mut self.layer_mut(id)?.source {
            LayerSource::Keys(curve) => Ok(curve),
            LayerSource::Path(_) => Err(LayerError::NotKeys),
        }
    }

    /// Adds a key to a keyed layer; returns its index.
    pub fn key_add(&mut self, id: LayerId, key: ControllerKey) -> Result<usize, KeyEditError> {
        Ok(self.keys_mut(id)?.insert(key)?)
    }

    /// Replaces key `index` of a keyed layer (it may move in time and reorder); returns the
    /// old key and the new key's index.
    pub fn key_move(
        &mut self,
        id: LayerId,
        index: usize,
        key: ControllerKey,
    ) -> Result<(ControllerKey, usize), KeyEditError> {
        let curve = self.keys_mut(id)?;
        let old = *curve.keys.get(index).ok_or(KeyError::UnknownKey(index))?;
        Ok((old, curve.replace(index, key)?))
    }

    /// Removes key `index` of a keyed layer, which keeps at least one; returns it.
    pub fn key_remove(&mut self, id: LayerId, index: usize) -> Result<ControllerKey, KeyEditError> {
        let curve = self.keys_mut(id)?;
        if curve.keys.len() == 1 && index == 0 {
            return Err(LayerError::LastKey.into());
        }
        Ok(curve.remove(index)?)
    }

    /// Replaces the timeline (a listed frame rate, a loop range with frames); returns the old.
    pub fn timeline_set(&mut self, timeline: Timeline) -> Result<Timeline, LayerError> {
        timeline.check()?;
        Ok(std::mem::replace(&mut self.timeline, timeline))
    }

    /// The id the next added layer gets.
    pub fn next_layer_id(&self) -> LayerId {
        LayerId(self.next_layer)
    }

    /// Adds a layer on top of the stack.
    pub fn layer_add(&mut self, layer: Layer) -> Result<LayerId, LayerError> {
        layer.validate()?;
        let id = LayerId(self.next_layer);
        self.next_layer += 1;
        self.layers.push(LayerEntry { id, layer });
        Ok(id)
    }

    /// Removes a layer.
    pub fn layer_remove(&mut self, id: LayerId) -> Result<Layer, LayerError> {
        let index = self.index_of(id)?;
        Ok(self.layers.remove(index).layer)
    }

    /// Moves a layer to stack position `index` (0 = bottom); returns where it was.
    pub fn layer_move(&mut self, id: LayerId, index: usize) -> Result<usize, LayerError> {
        let from = self.index_of(id)?;
        let len = self.layers.len();
        if index >= len {
            return Err(LayerError::StackPosition { index, len });
        }
        let entry = self.layers.remove(from);
        self.layers.insert(index, entry);
        Ok(from)
    }

    /// Puts a layer back at its old stack position, or takes it out (undo).
    pub(crate) fn layer_restore(&mut self, id: LayerId, layer: Option<(usize, Layer)>) {
        self.layers.retain(|e| e.id != id);
        if let Some((index, layer)) = layer {
            self.layers.insert(index.min(self.layers.len()), LayerEntry { id, layer });
        }
    }

    pub(crate) fn restore_layer_counter(&mut self, next_layer: u32) {
        self.next_layer = next_layer;
    }

    pub(crate) fn next_layer_counter(&self) -> u32 {
        self.next_layer
    }

    /// Checks every layer, the timeline and the bank lane's order and values (after loading
    /// a file; its banks are checked against the setup by [`crate::Project::validate`]).
    pub fn validate(&self) -> Result<(), (Option<LayerId>, LayerError)> {
        self.timeline.check().map_err(|e| (None, e))?;
        check_lane(&self.bank_switches, |_| true).map_err(|e| (None, e.into()))?;
        self.contacts.check().map_err(|e| (None, e.into()))?;
        for (index, LayerEntry { id, layer }) in self.layers.iter().enumerate() {
            layer.validate().map_err(|e| (Some(*id), e))?;
            if id.0 >= self.next_layer {
                let next = self.next_layer;
                return Err((Some(*id), LayerError::IdBeyondCounter { id: *id, next }));
            }
            if self.layers[..index].iter().any(|e| e.id == *id) {
                return Err((Some(*id), LayerError::DuplicateId(*id)));
            }
        }
        Ok(())
    }
}

/// A layer prepared for playback: its source smoothed and made periodic once.
#[derive(Debug, Clone)]
struct PlaybackLayer {
    slot: usize,
    additive: bool,
    weight: f64,
    weight_keys: Option<WeightCurve>,
    range: Option<FrameRange>,
    fade: f64,
    source: PreparedSource,
    /// Subtracted drift per frame of the pass (periodic layers), from its start.
    drift_per_frame: DVec3,
    start: f64,
    end: f64,
    origin: DVec3,
}

#[derive(Debug, Clone)]
enum PreparedSource {
    Path { start_frame: f64, positions: Vec<DVec3> },
    Keys(KeyCurve),
}

impl PreparedSource {
    fn raw(&self, frame: f64) -> DVec3 {
        match self {
            PreparedSource::Keys(curve) => curve.eval(frame),
            PreparedSource::Path { start_frame, positions } => {
                let u = (frame - start_frame).clamp(0.0, (positions.len() - 1) as f64);
                let i = (u.floor() as usize).min(positions.len().saturating_sub(2));
                match positions.get(i + 1) {
                    Some(next) => positions[i].lerp(*next, u - i as f64),
                    None => positions[i],
                }
            }
        }
    }
}

impl PlaybackLayer {
    /// The layer's position after periodic correction, held outside its span.
    fn position(&self, frame: f64) -> DVec3 {
        let progress = (frame.clamp(self.start, self.end) - self.start).max(0.0);
        self.source.raw(frame) - self.drift_per_frame * progress
    }

    /// The punch-in/out envelope: 1 inside the range, linear fades at both ends inside it.
    fn envelope(&self, frame: f64) -> f64 {
        let Some(range) = self.range else { return 1.0 };
        if frame < range.start || frame >= range.end {
            return 0.0;
        }
        if self.fade <= 0.0 {
            return 1.0;
        }
        let fade = self.fade.min(range.len() / 2.0);
        ((frame - range.start) / fade).min((range.end - frame) / fade).min(1.0)
    }
}

/// A performance compiled against an evaluator: fills its input per scene frame and
/// evaluates the bank playing there, inertializing across its switches, without allocating.
#[derive(Debug, Clone)]
pub struct Playback {
    rest: Vec<DVec3>,
    layers: Vec<PlaybackLayer>,
    switches: Vec<PlaybackSwitch>,
    /// Per contact track: its IK handle's manipulator slot and each span with its pin.
    pins: Vec<(usize, Vec<(ContactSpan, DVec3)>)>,
    /// How the contacts blend, for their weights.
    contact_settings: ContactSettings,
    fps: f64,
}

/// A bank switch prepared for playback: the bank index and the offsets at the switch.
#[derive(Debug, Clone)]
struct PlaybackSwitch {
    frame: f64,
    bank: usize,
    offsets: Inertialization,
    /// Seconds after the switch from which the offsets are below 1e-12 of their start.
    settled_s: f64,
}

/// Half-lives after which a switch's offset is negligible: `(1 + ωt)·e^(−ωt)` < 1e-13 for
/// ωt ≥ 1.68 × 20.
const SETTLED_HALF_LIVES: f64 = 20.0;

impl Playback {
    /// Prepares every playing layer (mute and solo applied, smoothing run once). Layers of
    /// controllers the evaluator does not know are skipped.
    pub fn new(performance: &Performance, evaluator: &Evaluator) -> Self {
        let fps = f64::from(performance.timeline.fps);
        let soloed: Vec<SetId> =
            performance.layers().filter(|(_, l)| l.solo).map(|(_, l)| l.controller).collect();
        let layers = performance
            .layers()
            .filter(|(_, l)| !l.muted && (!soloed.contains(&l.controller) || l.solo))
            .filter_map(|(_, layer)| {
                let slot = evaluator.slot(layer.controller)?;
                Some(prepare(layer, slot, !evaluator.is_top(slot), fps))
            })
            .collect();
        let mut playback = Self {
            rest: evaluator.rest_input(),
            layers,
            switches: Vec::new(),
            pins: Vec::new(),
            contact_settings: performance.contacts().settings,
            fps,
        };
        playback.prepare_switches(performance.bank_switches(), evaluator);
        playback.pins = playback.prepare_pins(performance.contacts(), evaluator);
        playback
    }

    /// Each contact span's pin: where its IK handle's end joint stands, on average over the
    /// span, as the performance plays without contacts. Tracks of a manipulator the evaluator
    /// has no IK handle for are skipped.
    fn prepare_pins(
        &self,
        contacts: &Contacts,
        evaluator: &Evaluator,
    ) -> Vec<(usize, Vec<(ContactSpan, DVec3)>)> {
        let mut input = evaluator.rest_input();
        let mut buffers = evaluator.buffers();
        let mut pins = Vec::with_capacity(contacts.tracks.len());
        for track in &contacts.tracks {
            let Some(slot) = evaluator.manipulator_slot(track.manipulator) else { continue };
            let Some(end) = evaluator.ik_end(slot) else { continue };
            let spans = track
                .spans
                .iter()
                .map(|span| {
                    let (first, last) = (span.start.ceil() as i64, span.end.floor() as i64);
                    let last = last.max(first);
                    let mut sum = DVec3::ZERO;
                    for f in first..=last {
                        self.evaluate(evaluator, f as f64, &mut input, &mut buffers);
                        sum += buffers.model_from_joint[end.index()].translation;
                    }
                    (*span, sum / (last - first + 1) as f64)
                })
                .collect();
            pins.push((slot, spans));
        }
        pins
    }

    /// Where manipulator slot `slot`'s IK target is pinned at `frame`, and how firmly.
    fn pin(&self, slot: usize, frame: f64) -> Option<(DVec3, f64)> {
        let (_, spans) = self.pins.iter().find(|(s, _)| *s == slot)?;
        spans
            .iter()
            .map(|(span, at)| (*at, self.contact_settings.weight(span, frame)))
            .filter(|(_, w)| *w > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Each switch's offsets: the output so far (earlier switches' offsets included) minus the
    /// new bank's values, at the switch frame and one frame before for the velocity. Switches
    /// to a bank the evaluator does not know are skipped.
    fn prepare_switches(&mut self, lane: &[BankSwitch], evaluator: &Evaluator) {
        let dt_s = 1.0 / self.fps;
        let mut input = evaluator.rest_input();
        let mut buffers = evaluator.buffers();
        let mut values = |playback: &Self, frame: f64, bank: Option<usize>| {
            playback.input_at(frame, &mut input);
            match bank {
                Some(bank) => evaluator.evaluate_values(bank, &input, &mut buffers),
                None => playback.evaluate_values(evaluator, frame, &input, &mut buffers),
            }
            buffers.values.clone()
        };
        for switch in lane {
            let Some(bank) = evaluator.bank_index(switch.bank) else { continue };
            let (now, before) = (switch.frame, switch.frame - 1.0);
            let old = [values(self, now, None), values(self, before, None)];
            let new = [values(self, now, Some(bank)), values(self, before, Some(bank))];
            let offsets = Inertialization::begin(
                [&old[0], &old[1]],
                [&new[0], &new[1]],
                dt_s,
                switch.half_life_s,
            );
            let settled_s = SETTLED_HALF_LIVES * switch.half_life_s;
            self.switches.push(PlaybackSwitch { frame: now, bank, offsets, settled_s });
        }
    }

    /// The bank index playing at `frame`: the last switch's at or before it, else the first.
    pub fn bank_at(&self, frame: f64) -> usize {
        self.switch_at(frame).map_or(0, |s| s.bank)
    }

    fn switch_at(&self, frame: f64) -> Option<&PlaybackSwitch> {
        let index = self.switches.partition_point(|s| s.frame <= frame).checked_sub(1)?;
        Some(&self.switches[index])
    }

    /// Evaluates scene frame `frame`: its input ([`Self::input_at`]) through the bank playing
    /// there, with the last switch's offsets, then the rig. Allocates nothing.
    pub fn evaluate(
        &self,
        evaluator: &Evaluator,
        frame: f64,
        input: &mut [DVec3],
        buffers: &mut EvalBuffers,
    ) {
        self.input_at(frame, input);
        self.evaluate_input(evaluator, frame, input, buffers);
    }

    /// [`Self::evaluate`] from an input the caller filled (and may have changed: a live drag).
    pub fn evaluate_input(
        &self,
        evaluator: &Evaluator,
        frame: f64,
        input: &[DVec3],
        buffers: &mut EvalBuffers,
    ) {
        self.evaluate_values(evaluator, frame, input, buffers);
        if self.pins.is_empty() {
            evaluator.pose_from_values(buffers);
        } else {
            evaluator.pose_from_values_pinned(buffers, |slot| self.pin(slot, frame));
        }
    }

    /// The manipulator values of [`Self::evaluate_input`], before the rig solve.
    pub fn evaluate_values(
        &self,
        evaluator: &Evaluator,
        frame: f64,
        input: &[DVec3],
        buffers: &mut EvalBuffers,
    ) {
        let switch = self.switch_at(frame);
        evaluator.evaluate_values(switch.map_or(0, |s| s.bank), input, buffers);
        if let Some(switch) = switch {
            let t = (frame - switch.frame) / self.fps;
            if t < switch.settled_s {
                switch.offsets.apply(t, &mut buffers.values);
            }
        }
    }

    /// Frames below `frames` where a contact's pin takes hold or lets go (each span's ends and
    /// its blends' outer ends), ascending: a key reduction keeps them.
    pub fn key_frames(&self, frames: usize) -> Vec<usize> {
        let b = self.contact_settings.blend_frames;
        let mut keep: Vec<usize> = self
            .pins
            .iter()
            .flat_map(|(_, spans)| spans.iter())
            .flat_map(|(s, _)| [s.start - b, s.start, s.end, s.end + b])
            .filter(|f| *f >= 0.0)
            .map(|f| f.round() as usize)
            .filter(|f| *f < frames)
            .collect();
        keep.sort_unstable();
        keep.dedup();
        keep
    }

    /// Whether the performance switches banks or pins feet (a bake then evaluates frame by
    /// frame, through [`Self::evaluate`]).
    pub fn frame_by_frame(&self) -> bool {
        !self.switches.is_empty() || !self.pins.is_empty()
    }

    /// The evaluator input at scene frame `frame`: top controllers absolute, driven
    /// controllers as offsets.
    pub fn input_at(&self, frame: f64, input: &mut [DVec3]) {
        input[..self.rest.len()].copy_from_slice(&self.rest);
        for layer in &self.layers {
            let keyed = layer.weight_keys.as_ref().map_or(1.0, |k| k.at(frame));
            let weight = layer.weight * keyed * layer.envelope(frame);
            if weight == 0.0 {
                continue;
            }
            let y = &mut input[layer.slot];
            let x = layer.position(frame);
            if layer.additive {
                *y += weight * (x - layer.origin);
            } else {
                *y = y.lerp(x, weight);
            }
        }
    }

    /// Whether anything plays (a performance with no audible layer leaves the rest pose).
    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }
}

fn prepare(layer: &Layer, slot: usize, driven: bool, fps: f64) -> PlaybackLayer {
    let source = match &layer.source {
        LayerSource::Keys(curve) => PreparedSource::Keys(curve.clone()),
        LayerSource::Path(path) => PreparedSource::Path {
            start_frame: path.start_frame,
            positions: smooth(&path.positions, layer.smoothing, fps),
        },
    };
    let span = layer.span();
    let origin = source.raw(span.start);
    let drift_per_frame = if layer.periodic && span.len() > 0.0 {
        (source.raw(span.end) - origin) / span.len()
    } else {
        DVec3::ZERO
    };
    PlaybackLayer {
        slot,
        additive: driven || layer.mode == LayerMode::Additive,
        weight: layer.weight,
        weight_keys: layer.weight_keys.clone(),
        range: layer.range,
        fade: layer.fade_frames,
        source,
        drift_per_frame,
        start: span.start,
        end: span.end,
        origin,
    }
}

/// Smooths a path sampled at `fps`.
pub fn smooth(positions: &[DVec3], smoothing: Smoothing, fps: f64) -> Vec<DVec3> {
    match smoothing {
        Smoothing::None => positions.to_vec(),
        Smoothing::Gaussian { sigma_frames } => {
            let radius = (3.0 * sigma_frames).ceil() as isize;
            let weights: Vec<f64> = (-radius..=radius)
                .map(|d| (-0.5 * (d as f64 / sigma_frames).powi(2)).exp())
                .collect();
            let n = positions.len() as isize;
            (0..n)
                .map(|i| {
                    let (mut sum, mut total) = (DVec3::ZERO, 0.0);
                    for (k, w) in weights.iter().enumerate() {
                        let j = i + k as isize - radius;
                        if (0..n).contains(&j) {
                            sum += *w * positions[j as usize];
                            total += w;
                        }
                    }
                    sum / total
                })
                .collect()
        }
        Smoothing::OneEuro { min_cutoff_hz, beta, derivative_cutoff_hz } => {
            let dt = 1.0 / fps;
            let alpha = |cutoff: f64| {
                let tau = 1.0 / (std::f64::consts::TAU * cutoff);
                1.0 / (1.0 + tau / dt)
            };
            let mut out = Vec::with_capacity(positions.len());
            let Some(&first) = positions.first() else { return out };
            let (mut x, mut dx) = (first, DVec3::ZERO);
            out.push(x);
            for &p in &positions[1..] {
                let raw_dx = (p - x) / dt;
                dx = dx.lerp(raw_dx, alpha(derivative_cutoff_hz));
                let cutoff = min_cutoff_hz + beta * dx.length();
                x = x.lerp(p, alpha(cutoff));
                out.push(x);
            }
            out
        }
    }
}
