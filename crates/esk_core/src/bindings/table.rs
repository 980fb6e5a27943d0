//! The binding table a project saves: which input source drives which controller axis, how,
//! and what each controller does when its sources are let go.

use serde::{Deserialize, Serialize};

use super::Shape;
use crate::performance::{LayerId, Performance};
use crate::setup::{BankId, SetId, Setup};

/// What kind of device a source is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Device {
    /// A game controller: sticks −1…1, triggers 0…1, buttons 0 or 1.
    Gamepad,
    /// A keyboard key: 0 up, 1 held.
    Key,
    /// The mouse: `drag_x`, `drag_y` in viewport heights from the grab point, `wheel` in
    /// notches.
    Mouse,
    /// A named channel a script or another program sends.
    Event,
}

impl Device {
    const ALL: [(Device, &'static str); 4] = [
        (Device::Gamepad, "gamepad"),
        (Device::Key, "key"),
        (Device::Mouse, "mouse"),
        (Device::Event, "event"),
    ];

    fn prefix(self) -> &'static str {
        Self::ALL.iter().find(|(d, _)| *d == self).map_or("", |(_, p)| p)
    }
}

/// A gamepad's axes and buttons, as `gilrs` names them in snake case.
pub const GAMEPAD_INPUTS: [&str; 20] = [
    "left_x",
    "left_y",
    "right_x",
    "right_y",
    "left_trigger",
    "right_trigger",
    "south",
    "east",
    "north",
    "west",
    "left_bumper",
    "right_bumper",
    "dpad_up",
    "dpad_down",
    "dpad_left",
    "dpad_right",
    "start",
    "select",
    "left_thumb",
    "right_thumb",
];

/// Keys a binding may use besides the letters `a`–`z`. The number keys are left out on purpose:
/// they switch motion categories.
pub const NAMED_KEYS: [&str; 10] =
    ["up", "down", "left", "right", "space", "shift", "ctrl", "alt", "tab", "enter"];

/// The mouse's inputs.
pub const MOUSE_INPUTS: [&str; 3] = ["drag_x", "drag_y", "wheel"];

/// An input source, written `device:input` (`gamepad:left_x`, `key:w`, `mouse:wheel`,
/// `event:breath`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Source {
    /// The device.
    pub device: Device,
    /// The input on it.
    pub input: String,
}

/// A source name that is not `device:input` with a known device and input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SourceError(pub String);

impl std::str::FromStr for Source {
    type Err = SourceError;

    fn from_str(text: &str) -> Result<Self, SourceError> {
        let Some((prefix, input)) = text.split_once(':') else {
            return Err(SourceError(format!(
                "source {text:?} is not device:input (gamepad:left_x, key:w, mouse:wheel, \
                 event:name)"
            )));
        };
        let Some(&(device, _)) = Device::ALL.iter().find(|(_, p)| *p == prefix) else {
            return Err(SourceError(format!(
                "source {text:?}: no device {prefix:?} (gamepad, key, mouse, event)"
            )));
        };
        let known = match device {
            Device::Gamepad => GAMEPAD_INPUTS.contains(&input),
            Device::Key => {
                NAMED_KEYS.contains(&input)
                    || (input.len() == 1 && input.bytes().all(|b| b.is_ascii_lowercase()))
            }
            Device::Mouse => MOUSE_INPUTS.contains(&input),
            Device::Event => {
                !input.is_empty()
                    && input.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'.')
            }
        };
        if !known {
            let hint = match device {
                Device::Gamepad => GAMEPAD_INPUTS.join(", "),
                Device::Key => format!("a–z, {}", NAMED_KEYS.join(", ")),
                Device::Mouse => MOUSE_INPUTS.join(", "),
                Device::Event => "letters, digits, _ and .".to_owned(),
            };
            return Err(SourceError(format!("source {text:?}: unknown input (try {hint})")));
        }
        Ok(Self { device, input: input.to_owned() })
    }
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.device.prefix(), self.input)
    }
}

impl TryFrom<String> for Source {
    type Error = SourceError;
    fn try_from(text: String) -> Result<Self, SourceError> {
        text.parse()
    }
}

impl From<Source> for String {
    fn from(source: Source) -> String {
        source.to_string()
    }
}

/// One axis of a controller's set frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// The frame's x.
    X,
    /// The frame's y.
    Y,
    /// The frame's z.
    Z,
}

/// A direction on screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScreenAxis {
    /// Rightward on screen.
    Right,
    /// Upward on screen.
    Up,
}

/// What a binding moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// One axis of a controller's set frame.
    Axis {
        /// The controller's set.
        controller: SetId,
        /// Which axis.
        axis: Axis,
    },
    /// One direction of the view plane through the controller (the plane a mouse drag moves
    /// it on).
    ViewPlane {
        /// The controller's set.
        controller: SetId,
        /// Right or up on screen.
        direction: ScreenAxis,
    },
    /// Along the view ray through the controller; positive goes away from the camera.
    ViewRay {
        /// The controller's set.
        controller: SetId,
    },
    /// A layer's weight, as a keyed factor from 1 (a performed fade: a trigger with scale −1
    /// fades the layer out).
    LayerWeight {
        /// The layer.
        layer: LayerId,
    },
    /// A bank switch: each press (the source reaching one half from below) switches to it.
    Bank {
        /// The bank.
        bank: BankId,
    },
}

impl Target {
    /// The controller this target moves (`None`: a layer's weight).
    pub fn controller(&self) -> Option<SetId> {
        match *self {
            Target::Axis { controller, .. }
            | Target::ViewPlane { controller, .. }
            | Target::ViewRay { controller } => Some(controller),
            Target::LayerWeight { .. } | Target::Bank { .. } => None,
        }
    }

    /// What the target moves, for people: "Head x", "Head view right", "Head view ray",
    /// "weight of layer 3 (gait)".
    pub fn describe(&self, setup: &Setup, performance: &Performance) -> String {
        let name = |set: SetId| setup.set(set).map_or("?", |s| s.controller_name.as_str());
        match *self {
            Target::Axis { controller, axis } => {
                let axis = match axis {
                    Axis::X => "x",
                    Axis::Y => "y",
                    Axis::Z => "z",
                };
                format!("{} {axis}", name(controller))
            }
            Target::ViewPlane { controller, direction: ScreenAxis::Right } => {
                format!("{} view right", name(controller))
            }
            Target::ViewPlane { controller, direction: ScreenAxis::Up } => {
                format!("{} view up", name(controller))
            }
            Target::ViewRay { controller } => format!("{} view ray", name(controller)),
            Target::LayerWeight { layer } => {
                let layer_name = performance.layer(layer).map_or("?", |l| l.name.as_str());
                format!("weight of layer {} ({layer_name})", layer.0)
            }
            Target::Bank { bank } => {
                format!("switch to bank {}", setup.bank(bank).map_or("?", |b| b.name.as_str()))
            }
        }
    }

    /// Whether the target is a camera direction (needs a camera to perform).
    pub fn is_view(&self) -> bool {
        matches!(self, Target::ViewPlane { .. } | Target::ViewRay { .. })
    }
}

/// How a source's value becomes a position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Offset from where the pass grabbed the controller: scale × shaped value.
    #[default]
    Absolute,
    /// Velocity: scale × ∫ shaped value dt over wall seconds, each value held until the next.
    Rate,
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Binding {
    /// The input.
    pub source: Source,
    /// What it moves.
    pub target: Target,
    /// Absolute or rate.
    #[serde(default)]
    pub mode: Mode,
    /// Dead zone, exponent, scale (character sizes per unit, or per second for rate), invert.
    #[serde(default)]
    pub shape: Shape,
}

/// Where a returning controller goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RestPoint {
    /// Where the pass grabbed it.
    PassStart,
    /// One of its set's markers (by index).
    Marker(usize),
}

/// What a controller does when every source bound to it is back inside its dead zone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnRelease {
    /// Stays where it was let go: what its rate rows moved stays, and absolute rows follow
    /// their mapping back to zero offset.
    #[default]
    Hold,
    /// Springs back (critically damped, from rest, never overshooting).
    Return {
        /// Where to.
        to: RestPoint,
        /// Seconds of wall time until it is within a thousandth of the distance.
        duration_s: f64,
    },
}

/// A controller's release behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerRelease {
    /// The controller's set.
    pub controller: SetId,
    /// What happens when it is let go.
    pub on_release: OnRelease,
}

/// The bindings a project saves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BindingTable {
    /// The rows, in the order they were made.
    pub bindings: Vec<Binding>,
    /// Release behaviour per controller; a controller not listed holds.
    #[serde(default)]
    pub release: Vec<ControllerRelease>,
}

/// A binding table that does not fit its setup, with where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BindingError {
    /// A row or release names a set that does not exist.
    #[error("{at}: no set {set}")]
    NoSet {
        /// `bindings[i]` or `release[i]`.
        at: String,
        /// The set id named.
        set: u32,
    },
    /// A row names a layer that does not exist.
    #[error("{at}: no layer {layer}")]
    NoLayer {
        /// `bindings[i]`.
        at: String,
        /// The layer id named.
        layer: u32,
    },
    /// A shape or duration that is not finite or out of range.
    #[error("{at}: {what}")]
    Value {
        /// `bindings[i]` or `release[i]`.
        at: String,
        /// What is wrong.
        what: String,
    },
    /// A row switches to a bank that does not exist.
    #[error("{at}: no bank {bank}")]
    NoBank {
        /// `bindings[i]`.
        at: String,
        /// The bank id named.
        bank: u32,
    },
    /// Two release rows for one controller.
    #[error("{at}: a second release for set {set}")]
    DuplicateRelease {
        /// `release[i]`.
        at: String,
        /// The set.
        set: u32,
    },
}

impl BindingTable {
    /// The release behaviour of `controller` (hold unless listed).
    pub fn on_release(&self, controller: SetId) -> OnRelease {
        self.release
            .iter()
            .find(|r| r.controller == controller)
            .map_or(OnRelease::Hold, |r| r.on_release)
    }

    /// The controllers bound, each once, in the order their first row appears.
    pub fn controllers(&self) -> Vec<SetId> {
        let mut out: Vec<SetId> = Vec::new();
        for set in self.bindings.iter().filter_map(|b| b.target.controller()) {
            if !out.contains(&set) {
                out.push(set);
            }
        }
        out
    }

    /// The layers whose weight is bound, each once, in the order their first row appears.
    pub fn weight_layers(&self) -> Vec<LayerId> {
        let mut out: Vec<LayerId> = Vec::new();
        for b in &self.bindings {
            if let Target::LayerWeight { layer } = b.target
                && !out.contains(&layer)
            {
                out.push(layer);
            }
        }
        out
    }

    /// Drops the rows of a deleted set or layer.
    pub fn forget(&mut self, set: Option<SetId>, layers: &[LayerId]) {
        self.bindings.retain(|b| match b.target {
            Target::LayerWeight { layer } => !layers.contains(&layer),
            Target::Bank { .. } => true,
            _ => b.target.controller() != set,
        });
        self.release.retain(|r| Some(r.controller) != set);
    }

    /// Checks every row against `setup` and `performance`.
    pub fn validate(&self, setup: &Setup, performance: &Performance) -> Result<(), BindingError> {
        for (i, b) in self.bindings.iter().enumerate() {
            let at = || format!("bindings[{i}]");
            match b.target {
                Target::LayerWeight { layer } => {
                    if performance.layer(layer).is_err() {
                        return Err(BindingError::NoLayer { at: at(), layer: layer.0 });
                    }
                }
                Target::Bank { bank } => {
                    if setup.bank(bank).is_err() {
                        return Err(BindingError::NoBank { at: at(), bank: bank.0 });
                    }
                }
                _ => {
                    let set = b.target.controller().expect("a controller target");
                    if setup.set(set).is_err() {
                        return Err(BindingError::NoSet { at: at(), set: set.0 });
                    }
                }
            }
            b.shape.check().map_err(|what| BindingError::Value { at: at(), what })?;
        }
        for (i, r) in self.release.iter().enumerate() {
            let at = || format!("release[{i}]");
            if setup.set(r.controller).is_err() {
                return Err(BindingError::NoSet { at: at(), set: r.controller.0 });
            }
            if self.release[..i].iter().any(|o| o.controller == r.controller) {
                return Err(BindingError::DuplicateRelease { at: at(), set: r.controller.0 });
            }
            // A return to a marker deleted since is refused when a pass starts, not here, so
            // deleting a marker never makes a project unopenable.
            if let OnRelease::Return { duration_s, .. } = r.on_release
                && !(duration_s.is_finite() && duration_s >= 0.0)
            {
                let what = format!("return duration {duration_s} s is not finite and ≥ 0");
                return Err(BindingError::Value { at: at(), what });
            }
        }
        Ok(())
    }
}

/// The default gamepad preset, "two sticks, two controllers, triggers for depth": the left
/// stick moves `first` on the view plane and the left trigger pulls it toward the camera; the
/// right stick and trigger do the same for `second`. Scale 0.25 sizes, dead zone 0.1 (0.05
/// on the triggers).
pub fn two_stick_preset(first: SetId, second: SetId) -> BindingTable {
    let stick = Shape { dead_zone: 0.1, exponent: 1.0, scale: 0.25, invert: false };
    let trigger = Shape { dead_zone: 0.05, exponent: 1.0, scale: -0.25, invert: false };
    let row = |input: &str, target, shape| Binding {
        source: Source { device: Device::Gamepad, input: input.to_owned() },
        target,
        mode: Mode::Absolute,
        shape,
    };
    let plane = |controller, direction| Target::ViewPlane { controller, direction };
    BindingTable {
        bindings: vec![
            row("left_x", plane(first, ScreenAxis::Right), stick),
            row("left_y", plane(first, ScreenAxis::Up), stick),
            row("left_trigger", Target::ViewRay { controller: first }, trigger),
            row("right_x", plane(second, ScreenAxis::Right), stick),
            row("right_y", plane(second, ScreenAxis::Up), stick),
            row("right_trigger", Target::ViewRay { controller: second }, trigger),
        ],
        release: Vec::new(),
    }
}
