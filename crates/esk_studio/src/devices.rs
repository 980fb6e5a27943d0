//! Input devices for bindings: gamepads through gilrs (the `gamepad` feature) and the
//! keyboard, each turned into the `(source, value)` pairs a script's events carry, so live
//! input and `esk record --events` go through the same binding code.

use esk_core::bindings::{Device, Source};

/// The connected devices and the latest value of every source seen.
pub(crate) struct Devices {
    #[cfg(feature = "gamepad")]
    gilrs: Option<gilrs::Gilrs>,
    /// Why there are no gamepads at all (feature off, or the platform refused), if so.
    unavailable: Option<String>,
    /// Connected gamepads' names.
    pads: Vec<String>,
    /// Each source's latest value, in the order first seen (the bindings panel shows them).
    values: Vec<(Source, f64)>,
    /// Events given by [`Devices::inject`] (tests, other programs), delivered with the next
    /// poll exactly as a gamepad's are.
    injected: Vec<(Source, f64)>,
}

impl std::fmt::Debug for Devices {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Devices")
            .field("unavailable", &self.unavailable)
            .field("pads", &self.pads)
            .field("values", &self.values)
            .finish_non_exhaustive()
    }
}

impl Devices {
    /// Opens the gamepad backend (when built with it). Never fails: no backend, no pads.
    pub fn new() -> Self {
        let mut devices = Self {
            #[cfg(feature = "gamepad")]
            gilrs: None,
            unavailable: None,
            pads: Vec::new(),
            values: Vec::new(),
            injected: Vec::new(),
        };
        #[cfg(feature = "gamepad")]
        match gilrs::Gilrs::new() {
            Ok(gilrs) => {
                devices.pads = gilrs.gamepads().map(|(_, pad)| pad.name().to_owned()).collect();
                devices.gilrs = Some(gilrs);
            }
            Err(e) => devices.unavailable = Some(format!("gamepads unavailable: {e}")),
        }
        #[cfg(not(feature = "gamepad"))]
        {
            devices.unavailable = Some("built without the gamepad feature".to_owned());
        }
        devices
    }

    /// Connected gamepads' names.
    pub fn pads(&self) -> &[String] {
        &self.pads
    }

    /// Why there are no gamepads at all, if so.
    pub fn unavailable(&self) -> Option<&str> {
        self.unavailable.as_deref()
    }

    /// The latest value of `source` (0 if never seen).
    pub fn value(&self, source: &Source) -> f64 {
        self.values.iter().find(|(s, _)| s == source).map_or(0.0, |(_, v)| *v)
    }

    /// Queues an event as a device would send it.
    pub fn inject(&mut self, source: Source, value: f64) {
        self.injected.push((source, value));
    }

    /// Every event since the last poll (gamepads, then injected ones), noted as the latest
    /// values.
    pub fn poll(&mut self) -> Vec<(Source, f64)> {
        let mut events = Vec::new();
        #[cfg(feature = "gamepad")]
        if let Some(gilrs) = &mut self.gilrs {
            while let Some(event) = gilrs.next_event() {
                match event.event {
                    gilrs::EventType::Connected | gilrs::EventType::Disconnected => {
                        self.pads = gilrs
                            .gamepads()
                            .filter(|(_, pad)| pad.is_connected())
                            .map(|(_, pad)| pad.name().to_owned())
                            .collect();
                    }
                    other => events.extend(from_gilrs(&other)),
                }
            }
        }
        events.append(&mut self.injected);
        for (source, value) in &events {
            self.note(source, *value);
        }
        events
    }

    /// Records `value` as `source`'s latest (keys pressed and released come through here).
    pub fn note(&mut self, source: &Source, value: f64) {
        match self.values.iter_mut().find(|(s, _)| s == source) {
            Some((_, v)) => *v = value,
            None => self.values.push((source.clone(), value)),
        }
    }
}

/// A gilrs event as a source and value: sticks −1…1 (up is +), triggers and buttons 0…1.
#[cfg(feature = "gamepad")]
fn from_gilrs(event: &gilrs::EventType) -> Option<(Source, f64)> {
    use gilrs::{Axis, Button, EventType};
    let (input, value) = match *event {
        EventType::AxisChanged(axis, value, _) => (
            match axis {
                Axis::LeftStickX => "left_x",
                Axis::LeftStickY => "left_y",
                Axis::RightStickX => "right_x",
                Axis::RightStickY => "right_y",
                Axis::LeftZ => "left_trigger",
                Axis::RightZ => "right_trigger",
                _ => return None,
            },
            value,
        ),
        EventType::ButtonChanged(button, value, _) => (
            match button {
                Button::LeftTrigger2 => "left_trigger",
                Button::RightTrigger2 => "right_trigger",
                Button::LeftTrigger => "left_bumper",
                Button::RightTrigger => "right_bumper",
                Button::South => "south",
                Button::East => "east",
                Button::North => "north",
                Button::West => "west",
                Button::Start => "start",
                Button::Select => "select",
                Button::LeftThumb => "left_thumb",
                Button::RightThumb => "right_thumb",
                Button::DPadUp => "dpad_up",
                Button::DPadDown => "dpad_down",
                Button::DPadLeft => "dpad_left",
                Button::DPadRight => "dpad_right",
                _ => return None,
            },
            value,
        ),
        _ => return None,
    };
    Some((Source { device: Device::Gamepad, input: input.to_owned() }, f64::from(value)))
}

/// A key as a binding source: letters, arrows, space, tab, enter. Number keys are not
/// sources: they switch motion categories.
pub(crate) fn key_source(key: egui::Key) -> Option<Source> {
    use egui::Key;
    let name = match key {
        Key::ArrowUp => "up".to_owned(),
        Key::ArrowDown => "down".to_owned(),
        Key::ArrowLeft => "left".to_owned(),
        Key::ArrowRight => "right".to_owned(),
        Key::Space => "space".to_owned(),
        Key::Tab => "tab".to_owned(),
        Key::Enter => "enter".to_owned(),
        other => {
            let name = other.name();
            let letter = name.len() == 1 && name.bytes().all(|b| b.is_ascii_alphabetic());
            if !letter {
                return None;
            }
            name.to_ascii_lowercase()
        }
    };
    Some(Source { device: Device::Key, input: name })
}
