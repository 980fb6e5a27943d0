//! Live input for bindings: each frame's device events feed learn mode or the pass in
//! progress, through the same drive and recorder as `esk record --events`.

use esk_core::bindings::{Binding, InputEvent, Source};
use esk_core::{Command, PassSettings, SetId};

use crate::app::Studio;
use crate::devices::key_source;
use crate::state::{LearnRow, LivePass, Mode};

/// How far a source must move for learn mode to take it (sticks rest near 0).
const LEARN_THRESHOLD: f64 = 0.5;

impl Studio {
    /// Queues a device event as the gamepad adapter produces it (tests and embeddings).
    pub fn inject_input(&mut self, source: &str, value: f64) -> Result<(), String> {
        let source: Source = source.parse().map_err(|e: esk_core::bindings::SourceError| e.0)?;
        self.devices.inject(source, value);
        Ok(())
    }

    /// Connected gamepads' names (empty: "No gamepad").
    pub fn gamepads(&self) -> &[String] {
        self.devices.pads()
    }

    /// One frame of device input: gamepad and injected events, and keys while a pass or
    /// learn mode listens (so keys stay shortcuts otherwise).
    pub(crate) fn devices_frame(&mut self, now: f64, ui: &egui::Ui) {
        let mut events = self.devices.poll();
        self.recording.keys_taken.clear();
        let listening = self.recording.pass.is_some() || self.recording.learn.is_some();
        if listening && self.mode == Mode::Perform && !ui.ctx().egui_wants_keyboard_input() {
            let learning = self.recording.learn.is_some();
            let table = &self.session.project().bindings;
            let taken = &mut self.recording.keys_taken;
            ui.input(|i| {
                for event in &i.events {
                    if let egui::Event::Key { key, pressed, repeat: false, .. } = event
                        && let Some(source) = key_source(*key)
                        && (learning || table.bindings.iter().any(|b| b.source == source))
                    {
                        taken.push(*key);
                        events.push((source, if *pressed { 1.0 } else { 0.0 }));
                    }
                }
            });
            for (source, value) in &events {
                self.devices.note(source, *value);
            }
        }
        for (source, value) in events {
            if let Some(row) = self.recording.learn
                && value.abs() >= LEARN_THRESHOLD
            {
                self.recording.learn = None;
                self.learned(source.clone(), row);
            }
            if let Some(pass) = &mut self.recording.pass
                && pass.drive.listens_to(&source)
            {
                let event = InputEvent { t: now - pass.start_s, source, value };
                if let Err(e) = pass.drive.event(&event) {
                    self.status = format!("Input: {e}");
                }
            }
        }
        if let Some(pass) = &self.recording.pass {
            if let Err(e) = self.session.drive(now, &pass.drive) {
                self.status = format!("Recording: {e}");
            }
            // A bound button may have switched banks.
            self.journal_switches();
            let recorder = self.session.recorder();
            if let Some(journal) = &mut self.recording.journal
                && let Err(e) =
                    journal.record_pass(recorder.takes(), recorder.weights(), now, false)
            {
                self.status = format!("Journal not written, save soon: {e}");
            }
        }
    }

    fn learned(&mut self, source: Source, row: LearnRow) {
        let mut table = self.session.project().bindings.clone();
        let text = source.to_string();
        table.bindings.push(Binding {
            source,
            target: row.target,
            mode: row.mode,
            shape: row.shape,
        });
        if self.execute(Command::Bindings(table)) {
            self.status = format!("Bound {text}");
        }
    }

    /// The default preset on the selected controller (or the first top one) and the next top
    /// controller after it.
    pub(crate) fn bind_preset(&mut self) {
        let setup = &self.session.project().setup;
        let tops: Vec<SetId> =
            setup.sets().map(|(id, _)| id).filter(|id| setup.is_top(*id)).collect();
        let first = self.selection.set.filter(|s| tops.contains(s)).or(tops.first().copied());
        let Some(first) = first else {
            self.status = "No controller to bind".to_owned();
            return;
        };
        let at = tops.iter().position(|s| *s == first).unwrap_or(0);
        let second = tops[(at + 1) % tops.len()];
        let table = esk_core::bindings::two_stick_preset(first, second);
        if self.execute(Command::Bindings(table)) {
            self.status =
                "Bound two sticks: left on the selected controller, right on the next".to_owned();
        }
    }

    /// Arms and starts a pass on every bound controller (and layer weight) from the playhead.
    pub(crate) fn start_pass(&mut self, now: f64) {
        if self.session.recorder().take().is_some() {
            return;
        }
        if let Err(why) = self.open_journal() {
            self.status = format!("Cannot record: {why}; nothing was recorded");
            return;
        }
        let table = self.session.project().bindings.clone();
        let settings = PassSettings::at(self.clock.frame.floor(), self.clock.speed);
        let camera = self.view.camera();
        let pass = match self.session.start_bindings_pass(&table, &settings, Some(&camera), now) {
            Ok(pass) => pass,
            Err(e) => {
                self.status = format!("Cannot record: {e}");
                return;
            }
        };
        if let Some(journal) = &mut self.recording.journal
            && let Err(e) = journal.begin_pass(&pass.takes, &pass.weights, now)
        {
            self.status = format!("Journal: {e}");
        }
        self.status = format!(
            "Recording {} controller(s) and {} layer weight(s) at {:.2}x speed",
            table.controllers().len(),
            pass.weights.len(),
            self.clock.speed
        );
        self.recording.pass = Some(LivePass { drive: pass.drive, start_s: now });
        self.recording.switches_journaled = 0;
        self.clock.playing = false;
    }

    /// Stops the pass: one layer per controller that moved, one undo step.
    pub(crate) fn stop_pass(&mut self, now: f64) {
        if self.recording.pass.take().is_none() {
            return;
        }
        let recorder = self.session.recorder();
        if let Some(journal) = &mut self.recording.journal
            && let Err(e) = journal.record_pass(recorder.takes(), recorder.weights(), now, true)
        {
            self.status = format!("Journal not written, save soon: {e}");
        }
        match self.session.stop_pass(now) {
            Ok((_, layers)) => {
                self.status = format!("Recorded a pass: {} layer(s), one undo step", layers.len());
            }
            Err(e) => self.status = format!("Recording: {e}"),
        }
    }
}
