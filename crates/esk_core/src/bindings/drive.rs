//! A pass driven by bindings: timed input events in, each bound controller's position out.
//! Live devices and scripted events both go through [`Drive::event`], so they record alike.
//!
//! A controller with any set-frame-axis binding is performed in its set frame: it rides on the
//! layers below as a recorded mouse drag does not. One bound only to view directions is
//! performed in world space, as the mouse drags it (its set frame moving under it). Camera
//! directions for a set-frame controller are taken as its frame stood at the pass's start.

use glam::{DAffine3, DVec3};
use serde::{Deserialize, Serialize};

use super::table::{Axis, BindingTable, Mode, OnRelease, RestPoint, ScreenAxis, Source, Target};
use super::{RateIntegral, Shape, spring_return};
use crate::camera::Camera;
use crate::performance::LayerId;
use crate::setup::{BankId, SetId, Setup};

/// One timed input value, as a device adapter or a script produces it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputEvent {
    /// Wall seconds from the start of the pass.
    pub t: f64,
    /// Which input.
    pub source: Source,
    /// −1…1 for sticks, 0…1 for triggers, 0 or 1 for buttons and keys.
    pub value: f64,
}

/// A bound controller as the pass found it when it started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grab {
    /// The controller's set.
    pub controller: SetId,
    /// Its position in its set frame.
    pub local: DVec3,
    /// Its set frame, world from frame.
    pub world_from_frame: DAffine3,
}

/// Why a pass could not start or an event was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriveError {
    /// A view-plane or view-ray binding, and no camera to take the view from.
    #[error("bindings[{0}] moves along the view, and the pass has no camera")]
    NoCamera(usize),
    /// A bound controller the caller did not grab.
    #[error("bindings[{binding}]: controller of set {set} was not grabbed")]
    NotGrabbed {
        /// The row.
        binding: usize,
        /// The set.
        set: u32,
    },
    /// A release to a marker the set does not have (markers were deleted since).
    #[error("release of set {set}: no marker {marker}")]
    NoMarker {
        /// The set.
        set: u32,
        /// The marker index named.
        marker: usize,
    },
    /// A release to a set that is gone.
    #[error("release of set {0}: no such set")]
    NoSet(u32),
    /// An event earlier than the one before it.
    #[error("event at {at} s comes before the previous one at {previous} s")]
    TimeBackwards {
        /// This event's time.
        at: f64,
        /// The previous one's.
        previous: f64,
    },
    /// A time or value that is not finite.
    #[error("an event's time or value is not finite")]
    NonFinite,
}

/// What a row moves: a controller or a layer's weight (indices into the drive's lists).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Owner {
    Controller(usize),
    Weight(usize),
    Bank(BankId),
}

#[derive(Debug, Clone)]
struct Row {
    source: Source,
    mode: Mode,
    shape: Shape,
    owner: Owner,
    /// A shaped unit moves this far, in the controller's space (one character size long).
    direction: DVec3,
    raw: f64,
    rate: RateIntegral,
}

impl Row {
    fn offset(&self, t: f64) -> DVec3 {
        self.direction
            * match self.mode {
                Mode::Absolute => self.shape.apply(self.raw),
                Mode::Rate => self.rate.at(t),
            }
    }

    fn restart(&mut self, t: f64) {
        self.rate = RateIntegral::default();
        self.rate.event(t, self.shape.apply(self.raw));
    }
}

#[derive(Debug, Clone)]
struct Driven {
    set: SetId,
    /// Performed in world space (else in its set frame).
    in_world: bool,
    /// Where the bindings' offsets start from, in its space.
    base: DVec3,
    /// Where a return goes, in its space.
    rest: DVec3,
    on_release: OnRelease,
    engaged: bool,
    /// Position and wall time at the last release, while returning.
    returning: Option<(DVec3, f64)>,
    /// Ever engaged this pass.
    moved: bool,
}

/// A layer weight bound in the pass.
#[derive(Debug, Clone, Copy)]
struct DrivenWeight {
    layer: LayerId,
    /// Ever out of its dead zones this pass.
    moved: bool,
}

/// The state of one pass's bindings. Build it with [`Drive::new`] when the pass starts, feed it
/// [`Drive::event`]s in time order, read positions with [`Drive::local`].
#[derive(Debug, Clone)]
pub struct Drive {
    rows: Vec<Row>,
    controllers: Vec<Driven>,
    weights: Vec<DrivenWeight>,
    last_t: f64,
    /// Per controller, where it is just before an event and what its rate rows carry
    /// (scratch, so an event allocates nothing).
    before: Vec<(DVec3, DVec3)>,
    /// Bank presses so far: wall time (from the pass's start) and the bank.
    presses: Vec<(f64, BankId)>,
}

impl Drive {
    /// A pass over `table`'s bindings, starting at wall time 0 with every source at rest.
    /// `grabs` give each bound controller's place at the start; `camera` the view for
    /// view-plane and view-ray rows; `size_m` the character's size, which scales every row.
    pub fn new(
        table: &BindingTable,
        setup: &Setup,
        grabs: &[Grab],
        camera: Option<&Camera>,
        size_m: f64,
    ) -> Result<Self, DriveError> {
        let mut controllers: Vec<Driven> = Vec::new();
        let mut grab_of = Vec::new();
        let mut weights: Vec<DrivenWeight> = Vec::new();
        for (i, b) in table.bindings.iter().enumerate() {
            if b.target.is_view() && camera.is_none() {
                return Err(DriveError::NoCamera(i));
            }
            let Some(set) = b.target.controller() else {
                if let Target::LayerWeight { layer } = b.target
                    && !weights.iter().any(|w| w.layer == layer)
                {
                    weights.push(DrivenWeight { layer, moved: false });
                }
                continue;
            };
            if controllers.iter().any(|c| c.set == set) {
                continue;
            }
            let grab = grabs
                .iter()
                .find(|g| g.controller == set)
                .ok_or(DriveError::NotGrabbed { binding: i, set: set.0 })?;
            let in_world = table
                .bindings
                .iter()
                .filter(|o| o.target.controller() == Some(set))
                .all(|o| o.target.is_view());
            let on_release = table.on_release(set);
            let rest_local = match on_release {
                OnRelease::Return { to: RestPoint::Marker(marker), .. } => {
                    let markers = &setup.set(set).map_err(|_| DriveError::NoSet(set.0))?.markers;
                    markers.get(marker).ok_or(DriveError::NoMarker { set: set.0, marker })?.position
                }
                _ => grab.local,
            };
            let to_space = |p: DVec3| {
                if in_world { grab.world_from_frame.transform_point3(p) } else { p }
            };
            controllers.push(Driven {
                set,
                in_world,
                base: to_space(grab.local),
                rest: to_space(rest_local),
                on_release,
                engaged: false,
                returning: None,
                moved: false,
            });
            grab_of.push(*grab);
        }
        let view = camera.map(Camera::screen_axes).unwrap_or_default();
        let rows = table
            .bindings
            .iter()
            .map(|b| {
                let (owner, direction) = match b.target {
                    Target::Bank { bank } => (Owner::Bank(bank), DVec3::ZERO),
                    Target::LayerWeight { layer } => {
                        let w = weights.iter().position(|w| w.layer == layer).expect("added");
                        // A weight factor is a number: it rides on x, one unit per unit.
                        (Owner::Weight(w), DVec3::X)
                    }
                    Target::Axis { controller: set, .. }
                    | Target::ViewPlane { controller: set, .. }
                    | Target::ViewRay { controller: set } => {
                        let c = controllers
                            .iter()
                            .position(|c| c.set == set)
                            .expect("every bound controller was added above");
                        let (in_world, grab) = (controllers[c].in_world, grab_of[c]);
                        let world = |v: DVec3| {
                            if in_world { v } else { grab.world_from_frame.matrix3.inverse() * v }
                        };
                        let unit = match b.target {
                            Target::Axis { axis: Axis::X, .. } => DVec3::X,
                            Target::Axis { axis: Axis::Y, .. } => DVec3::Y,
                            Target::Axis { axis: Axis::Z, .. } => DVec3::Z,
                            Target::ViewPlane { direction: ScreenAxis::Right, .. } => world(view.0),
                            Target::ViewPlane { direction: ScreenAxis::Up, .. } => world(view.1),
                            _ => world(view.2),
                        };
                        (Owner::Controller(c), unit * size_m)
                    }
                };
                Row {
                    source: b.source.clone(),
                    mode: b.mode,
                    shape: b.shape,
                    owner,
                    direction,
                    raw: 0.0,
                    rate: RateIntegral::default(),
                }
            })
            .collect();
        let before = vec![(DVec3::ZERO, DVec3::ZERO); controllers.len()];
        Ok(Self { rows, controllers, weights, last_t: 0.0, before, presses: Vec::new() })
    }

    /// Whether `set`'s controller was moved at all this pass (a source left its dead zone).
    pub fn moved(&self, set: SetId) -> bool {
        self.controllers.iter().any(|c| c.set == set && c.moved)
    }

    /// Whether `layer`'s weight was moved at all this pass.
    pub fn weight_moved(&self, layer: LayerId) -> bool {
        self.weights.iter().any(|w| w.layer == layer && w.moved)
    }

    /// `layer`'s weight factor at wall time `t`: 1 plus its rows' offsets (absolute: scale ×
    /// shaped value; rate: the integral since the pass began), never below 0. `None` if the
    /// layer is not bound.
    pub fn weight(&self, layer: LayerId, t: f64) -> Option<f64> {
        let w = self.weights.iter().position(|w| w.layer == layer)?;
        let t = t.max(self.last_t);
        let rows = self.rows.iter().filter(|r| r.owner == Owner::Weight(w));
        Some((1.0 + rows.map(|r| r.offset(t).x).sum::<f64>()).max(0.0))
    }

    /// Every bank press so far, in time order: wall seconds from the pass's start, and the
    /// bank switched to.
    pub fn bank_presses(&self) -> &[(f64, BankId)] {
        &self.presses
    }

    /// Whether any row listens to `source`.
    pub fn listens_to(&self, source: &Source) -> bool {
        self.rows.iter().any(|r| &r.source == source)
    }

    /// An input event. Refused (and nothing changed) if it is earlier than the last one or not
    /// finite; a source no row listens to changes nothing.
    pub fn event(&mut self, event: &InputEvent) -> Result<(), DriveError> {
        let t = event.t;
        if !(t.is_finite() && event.value.is_finite()) {
            return Err(DriveError::NonFinite);
        }
        if t < self.last_t {
            return Err(DriveError::TimeBackwards { at: t, previous: self.last_t });
        }
        self.last_t = t;
        // Where each controller is just before the event, and how much of that its rate rows
        // carry: what a release returns from or keeps.
        for c in 0..self.controllers.len() {
            self.before[c] = (self.position(c, t), self.rate_offsets(c, t));
        }
        for row in self.rows.iter_mut().filter(|r| r.source == event.source) {
            if let Owner::Bank(bank) = row.owner
                && row.raw < 0.5
                && event.value >= 0.5
            {
                self.presses.push((t, bank));
            }
            row.raw = event.value;
            row.rate.event(t, row.shape.apply(row.raw));
            if let Owner::Weight(w) = row.owner
                && !row.shape.is_released(row.raw)
            {
                self.weights[w].moved = true;
            }
        }
        for (c, driven) in self.controllers.iter_mut().enumerate() {
            let mut rows = self.rows.iter_mut().filter(|r| r.owner == Owner::Controller(c));
            let engaged = rows.any(|r| !r.shape.is_released(r.raw));
            if engaged == driven.engaged {
                continue;
            }
            let (position, rates) = self.before[c];
            if engaged {
                // Offsets start from wherever it is now (held, or part-way back).
                driven.base = position;
                driven.returning = None;
                driven.moved = true;
            } else {
                match driven.on_release {
                    // What the rate rows moved stays; absolute rows are back at their zero, as
                    // their mapping says.
                    OnRelease::Hold => driven.base += rates,
                    OnRelease::Return { .. } => {
                        driven.returning = Some((position, t));
                        driven.base = driven.rest;
                    }
                }
            }
            driven.engaged = engaged;
            for row in self.rows.iter_mut().filter(|r| r.owner == Owner::Controller(c)) {
                row.restart(t);
            }
        }
        Ok(())
    }

    fn rate_offsets(&self, c: usize, t: f64) -> DVec3 {
        let rows =
            self.rows.iter().filter(|r| r.owner == Owner::Controller(c) && r.mode == Mode::Rate);
        rows.map(|r| r.offset(t)).sum()
    }

    /// Controller `c`'s position at wall time `t` (not before the last event) in its space.
    fn position(&self, c: usize, t: f64) -> DVec3 {
        let driven = &self.controllers[c];
        if let (Some((from, since)), OnRelease::Return { duration_s, .. }) =
            (driven.returning, driven.on_release)
        {
            return spring_return(from, driven.rest, t - since, duration_s);
        }
        let offsets: DVec3 =
            self.rows.iter().filter(|r| r.owner == Owner::Controller(c)).map(|r| r.offset(t)).sum();
        driven.base + offsets
    }

    /// `set`'s controller at wall time `t` in its set frame, given that frame now
    /// (`world_from_frame`, from the layers playing at the scene time of `t`). `None` if the
    /// set is not bound.
    pub fn local(&self, set: SetId, t: f64, world_from_frame: &DAffine3) -> Option<DVec3> {
        let c = self.controllers.iter().position(|c| c.set == set)?;
        let p = self.position(c, t.max(self.last_t));
        Some(if self.controllers[c].in_world {
            world_from_frame.inverse().transform_point3(p)
        } else {
            p
        })
    }
}

/// The instants a scripted pass is sampled at, in time order, each with the events that
/// happen at it (a range of `events`): every scene frame from 0 to `end_s`
/// (`frames_per_wall_s` of them a wall second) and every event time. Apply an instant's
/// events, then sample once, so no sample sees half of what happened at one instant. Events
/// are expected in time order.
pub fn pass_schedule(
    events: &[InputEvent],
    end_s: f64,
    frames_per_wall_s: f64,
) -> Vec<(f64, std::ops::Range<usize>)> {
    let frames = (end_s.max(0.0) * frames_per_wall_s + 1e-9).floor() as usize;
    let mut out: Vec<(f64, std::ops::Range<usize>)> = Vec::with_capacity(frames + 1 + events.len());
    let (mut next, mut frame) = (0, 0);
    loop {
        let frame_t = (frame <= frames).then(|| frame as f64 / frames_per_wall_s);
        let event_t = events.get(next).map(|e| e.t);
        let t = match (frame_t, event_t) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => break,
        };
        let first = next;
        while events.get(next).is_some_and(|e| e.t <= t) {
            next += 1;
        }
        if frame_t == Some(t) {
            frame += 1;
        }
        out.push((t, first..next));
    }
    out
}
