//! Event scripts (`esk record --events`): timed device events and the bindings they drive —
//! what a gamepad or keyboard sends live, written down. They go through the same binding
//! code ([`esk_core::bindings::Drive`]) and recorder as live input.

use std::path::{Path, PathBuf};

use esk_core::bindings::{
    Axis, Binding, BindingTable, ControllerRelease, Device, InputEvent, Mode, OnRelease,
    ScreenAxis, Shape, Source, Target,
};
use esk_core::performance::Smoothing;
use esk_core::{Camera, LayerId, LayerMode, Performance, Setup};
use serde::Deserialize;

/// The longest scripted pass, wall seconds (an hour): the pass is sampled every scene frame.
pub const MAX_PASS_S: f64 = 3600.0;

/// A scripted pass.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventScript {
    /// Scene seconds per wall second, 0.25–1.
    #[serde(default = "one")]
    pub speed: f64,
    /// Scene frame the pass starts at.
    #[serde(default)]
    pub start_frame: f64,
    /// Base name of the layers (default: `<controller> pass`).
    #[serde(default)]
    pub name: Option<String>,
    /// Loop recording range `[start, end)` in frames.
    #[serde(default)]
    pub loop_range: Option<[f64; 2]>,
    /// Punch-in/out range `[start, end)` in frames.
    #[serde(default)]
    pub punch: Option<[f64; 2]>,
    /// How the layers combine (default: absolute for a top controller's first layer).
    #[serde(default)]
    pub mode: Option<LayerMode>,
    /// Smoothing saved with the layers.
    #[serde(default)]
    pub smoothing: Smoothing,
    /// The view for `view_plane` and `view_ray` bindings.
    #[serde(default)]
    pub camera: Option<Camera>,
    /// The bindings of this pass; without them, the project's own table.
    #[serde(default)]
    pub bindings: Option<Vec<ScriptBinding>>,
    /// What controllers do when let go (default: hold).
    #[serde(default)]
    pub release: Vec<ScriptRelease>,
    /// Wall seconds the pass lasts (default: the last event's time).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// The device events, in time order.
    pub events: Vec<InputEvent>,
    /// Bank switches put in the bank lane with the pass (`[frame, "bank"]` or
    /// `{"frame", "bank", "half_life_s"}`).
    #[serde(default)]
    pub bank_switches: Vec<crate::switches::ScriptSwitch>,
}

/// A binding as a script writes it: the controller by name, the axis as a word.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptBinding {
    /// The input (every axis but `view_plane`).
    #[serde(default)]
    pub source: Option<Source>,
    /// `view_plane`: the input moving it right on screen.
    #[serde(default)]
    pub source_x: Option<Source>,
    /// `view_plane`: the input moving it up on screen.
    #[serde(default)]
    pub source_y: Option<Source>,
    /// The controller's name (every axis but `weight`).
    #[serde(default)]
    pub controller: Option<String>,
    /// `weight`: the layer's id (as `esk layers` lists them).
    #[serde(default)]
    pub layer: Option<u32>,
    /// `bank`: the bank a press switches to, by name.
    #[serde(default)]
    pub bank: Option<String>,
    /// `x`, `y`, `z` (its set frame), `view_ray`, `view_plane`, or `weight` (a layer's).
    pub axis: ScriptAxis,
    /// `absolute` or `rate`.
    #[serde(default)]
    pub mode: Mode,
    /// Character sizes per unit of input (per second at full deflection for rate).
    #[serde(default = "one")]
    pub scale: f64,
    /// Values within this of zero count as zero.
    #[serde(default)]
    pub dead_zone: f64,
    /// Response exponent.
    #[serde(default = "one")]
    pub exponent: f64,
    /// Flips the sign.
    #[serde(default)]
    pub invert: bool,
}

/// A script binding's axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScriptAxis {
    /// The set frame's x.
    X,
    /// The set frame's y.
    Y,
    /// The set frame's z.
    Z,
    /// Along the view ray, positive away from the camera.
    ViewRay,
    /// On the view plane: `source_x` right, `source_y` up.
    ViewPlane,
    /// A layer's weight, as a keyed factor from 1.
    Weight,
    /// A bank switch: each press (the value reaching one half) switches to `bank`.
    Bank,
}

/// A controller's release, by name.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptRelease {
    /// The controller's name.
    pub controller: String,
    /// `"hold"` or `{"return": {"to": "pass_start" | {"marker": i}, "duration_s": s}}`.
    pub on_release: OnRelease,
}

fn one() -> f64 {
    1.0
}

/// An event script that cannot be performed. Every variant names the file and the place.
#[derive(Debug, thiserror::Error)]
pub enum EventsError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    /// Not JSON, an unknown source, a field of the wrong type.
    #[error("{path}:{line}:{column}: {message}")]
    Json { path: PathBuf, line: usize, column: usize, message: String },
    /// Something wrong at `at` (`events[3]`, `bindings[1]`, `camera`).
    #[error("{path}: {at}: {message}")]
    At { path: PathBuf, at: String, message: String },
}

impl EventScript {
    /// Reads and checks an event script.
    pub fn read(path: &Path) -> Result<Self, EventsError> {
        let bytes = std::fs::read(path)
            .map_err(|error| EventsError::Io { path: path.to_owned(), error })?;
        Self::parse(&bytes, path)
    }

    /// Parses and checks a script's bytes; `path` names it in errors. What needs the project
    /// (controller names) is checked by [`EventScript::binding_table`].
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Self, EventsError> {
        let script: EventScript = serde_json::from_slice(bytes).map_err(|e| EventsError::Json {
            path: path.to_owned(),
            line: e.line(),
            column: e.column(),
            message: crate::project::json_message(&e),
        })?;
        let at =
            |at: String, message: String| EventsError::At { path: path.to_owned(), at, message };
        if script.camera.is_some_and(|c| !c.is_valid()) {
            let message = "degenerate (eye = target, up along the view, or bad field of view)";
            return Err(at("camera".into(), message.into()));
        }
        for (name, value) in [("speed", script.speed), ("start_frame", script.start_frame)] {
            if !value.is_finite() {
                return Err(at(name.into(), format!("{value} is not finite")));
            }
        }
        if !esk_core::recorder::SPEED_RANGE.contains(&script.speed) {
            return Err(at("speed".into(), format!("{} is outside 0.25–1×", script.speed)));
        }
        let longest =
            script.duration_s.unwrap_or(0.0).max(script.events.last().map_or(0.0, |e| e.t));
        if longest > MAX_PASS_S {
            let message = format!("a pass of {longest} s is longer than {MAX_PASS_S} s");
            return Err(at("events".into(), message));
        }
        if script.events.is_empty() {
            return Err(at("events".into(), "no events".into()));
        }
        for (i, e) in script.events.iter().enumerate() {
            let here = || format!("events[{i}]");
            if !(e.t.is_finite() && e.value.is_finite()) {
                return Err(at(here(), "time or value is not finite".into()));
            }
            if e.t < 0.0 {
                return Err(at(here(), format!("t = {} s is before the pass starts", e.t)));
            }
            if i > 0 && e.t < script.events[i - 1].t {
                let message = format!("t = {} s is earlier than the event before", e.t);
                return Err(at(here(), message));
            }
            let bounded = matches!(e.source.device, Device::Gamepad | Device::Key);
            if bounded && e.value.abs() > 1.0 {
                return Err(at(here(), format!("value {} is outside −1…1", e.value)));
            }
        }
        if let Some(d) = script.duration_s
            && !(d.is_finite() && d >= script.events[script.events.len() - 1].t)
        {
            return Err(at("duration_s".into(), format!("{d} s ends before the last event")));
        }
        for (i, b) in script.bindings.iter().flatten().enumerate() {
            let here = || format!("bindings[{i}]");
            let plane = b.axis == ScriptAxis::ViewPlane;
            let sources = (b.source.is_some(), b.source_x.is_some() || b.source_y.is_some());
            if plane && (b.source_x.is_none() || b.source_y.is_none() || sources.0) {
                return Err(at(here(), "view_plane takes source_x and source_y".into()));
            }
            if !plane && (!sources.0 || sources.1) {
                return Err(at(here(), "takes one source (source_x, source_y: view_plane)".into()));
            }
            let (weight, bank) = (b.axis == ScriptAxis::Weight, b.axis == ScriptAxis::Bank);
            let names_one = b.controller.is_some() != (weight || bank);
            if weight != b.layer.is_some() || bank != b.bank.is_some() || !names_one {
                let message = "takes a controller, for axis weight a layer, for axis bank a bank";
                return Err(at(here(), message.into()));
            }
            let view = matches!(b.axis, ScriptAxis::ViewRay | ScriptAxis::ViewPlane);
            if view && script.camera.is_none() {
                return Err(at(
                    here(),
                    "moves along the view, and the script has no camera".into(),
                ));
            }
            b.shape().check().map_err(|message| at(here(), message))?;
        }
        Ok(script)
    }

    /// The bindings and releases with controllers resolved against `setup` (and layers
    /// checked against `performance`), or `None` when the script has no bindings of its own.
    /// Every event's source must be bound.
    pub fn binding_table(
        &self,
        setup: &Setup,
        performance: &Performance,
        path: &Path,
    ) -> Result<Option<BindingTable>, EventsError> {
        let at =
            |at: String, message: String| EventsError::At { path: path.to_owned(), at, message };
        let controller = |name: &str, here: String| {
            setup.set_by_controller(name).ok_or_else(|| {
                let names: Vec<&str> =
                    setup.sets().map(|(_, s)| s.controller_name.as_str()).collect();
                at(here, format!("no controller {name:?} (controllers: {})", names.join(", ")))
            })
        };
        let mut table = BindingTable::default();
        for (i, r) in self.release.iter().enumerate() {
            let controller = controller(&r.controller, format!("release[{i}]"))?;
            table.release.push(ControllerRelease { controller, on_release: r.on_release });
        }
        let Some(bindings) = &self.bindings else {
            return if self.release.is_empty() {
                Ok(None)
            } else {
                Err(at("release".into(), "needs the script's own bindings".into()))
            };
        };
        for (i, b) in bindings.iter().enumerate() {
            if let Some(name) = &b.bank {
                let Some(bank) = setup.bank_by_name(name) else {
                    let names: Vec<&str> = setup.banks().map(|(_, b)| b.name.as_str()).collect();
                    let message = format!("no bank {name:?} (banks: {})", names.join(", "));
                    return Err(at(format!("bindings[{i}]"), message));
                };
                let source = b.source.clone().expect("checked when parsed");
                let target = Target::Bank { bank };
                table.bindings.push(Binding { source, target, mode: b.mode, shape: b.shape() });
                continue;
            }
            if let Some(layer) = b.layer {
                let target = Target::LayerWeight { layer: LayerId(layer) };
                let source = b.source.clone().expect("checked when parsed");
                table.bindings.push(Binding { source, target, mode: b.mode, shape: b.shape() });
                continue;
            }
            let name = b.controller.as_deref().expect("checked when parsed");
            let set = controller(name, format!("bindings[{i}]"))?;
            let mut push = |source: &Option<Source>, target| {
                let source = source.clone().expect("checked when parsed");
                table.bindings.push(Binding { source, target, mode: b.mode, shape: b.shape() });
            };
            match b.axis {
                ScriptAxis::X | ScriptAxis::Y | ScriptAxis::Z => {
                    let axis = match b.axis {
                        ScriptAxis::X => Axis::X,
                        ScriptAxis::Y => Axis::Y,
                        _ => Axis::Z,
                    };
                    push(&b.source, Target::Axis { controller: set, axis });
                }
                ScriptAxis::ViewRay => push(&b.source, Target::ViewRay { controller: set }),
                ScriptAxis::Weight | ScriptAxis::Bank => {
                    unreachable!("a weight or bank binding names a layer or bank (checked)")
                }
                ScriptAxis::ViewPlane => {
                    let right = ScreenAxis::Right;
                    push(&b.source_x, Target::ViewPlane { controller: set, direction: right });
                    let up = ScreenAxis::Up;
                    push(&b.source_y, Target::ViewPlane { controller: set, direction: up });
                }
            }
        }
        table.validate(setup, performance).map_err(|e| at("bindings".into(), e.to_string()))?;
        self.check_sources(&table, path)?;
        Ok(Some(table))
    }

    /// Every event's source is bound in `table` (an unbound one is most likely a typo).
    pub fn check_sources(&self, table: &BindingTable, path: &Path) -> Result<(), EventsError> {
        for (i, e) in self.events.iter().enumerate() {
            if !table.bindings.iter().any(|b| b.source == e.source) {
                return Err(EventsError::At {
                    path: path.to_owned(),
                    at: format!("events[{i}]"),
                    message: format!("no binding listens to {}", e.source),
                });
            }
        }
        Ok(())
    }

    /// When the pass ends, wall seconds.
    pub fn end_s(&self) -> f64 {
        self.duration_s.unwrap_or_else(|| self.events.last().map_or(0.0, |e| e.t))
    }
}

impl ScriptBinding {
    fn shape(&self) -> Shape {
        Shape {
            dead_zone: self.dead_zone,
            exponent: self.exponent,
            scale: self.scale,
            invert: self.invert,
        }
    }
}
