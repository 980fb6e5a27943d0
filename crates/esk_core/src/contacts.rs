//! Contacts (issue #19 §4): spans in which a planted IK handle's foot is on the ground, found
//! from the evaluated motion, during which playback pins the handle's target where the foot
//! stands and from which it lets go along a smoothstep blend at each edge (C1: no jump in
//! position or velocity). Spans are saved with the performance and edited like any other
//! part of it; the pinned point is worked out from the motion when the playback is prepared,
//! so an edit that moves the foot moves its pin too.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::character::Character;
use crate::evaluator::{CompileError, Evaluator};
use crate::manipulator::{ManipulatorId, ManipulatorKind, SpaceAxes};
use crate::performance::Playback;
use crate::project::Project;

/// How contacts are found and blended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactSettings {
    /// A foot is down within this height above the lowest it gets, scene units.
    pub band: f64,
    /// …and moving slower than this, scene units per second.
    pub speed: f64,
    /// It lifts off when higher or faster than this multiple of the band and the speed.
    pub hysteresis: f64,
    /// Spans shorter than this many frames are dropped.
    pub min_frames: f64,
    /// Frames over which the pin takes hold before a span and lets go after it.
    pub blend_frames: f64,
}

impl ContactSettings {
    /// Defaults for a character `size` scene units across (its rest extent): a band of 2 % of
    /// it, a speed of 15 % of it a second, hysteresis 1.5, spans of 3 frames or more, blends
    /// of 3 frames.
    pub fn for_size(size: f64) -> Self {
        Self {
            band: 0.02 * size,
            speed: 0.15 * size,
            hysteresis: 1.5,
            min_frames: 3.0,
            blend_frames: 3.0,
        }
    }

    /// The pin's weight at `frame` for a span: 1 inside, a smoothstep over the blend frames
    /// on either side, 0 beyond.
    pub fn weight(&self, span: &ContactSpan, frame: f64) -> f64 {
        let blend = self.blend_frames;
        if frame >= span.start && frame <= span.end {
            return 1.0;
        }
        if blend <= 0.0 {
            return 0.0;
        }
        let away = if frame < span.start { span.start - frame } else { frame - span.end };
        let u = (1.0 - away / blend).clamp(0.0, 1.0);
        u * u * (3.0 - 2.0 * u)
    }

    fn check(&self) -> Result<(), ContactError> {
        let positive = [self.band, self.speed, self.min_frames];
        if positive.iter().any(|v| !(v.is_finite() && *v > 0.0))
            || !(self.hysteresis.is_finite() && self.hysteresis >= 1.0)
            || !(self.blend_frames.is_finite() && self.blend_frames >= 0.0)
        {
            return Err(ContactError::Settings);
        }
        Ok(())
    }
}

impl Default for ContactSettings {
    fn default() -> Self {
        Self::for_size(1.0)
    }
}

/// A foot down: pinned from frame `start` through frame `end`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactSpan {
    /// First frame pinned.
    pub start: f64,
    /// Last frame pinned.
    pub end: f64,
}

/// One planted IK handle's spans, in time order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactTrack {
    /// The IK handle.
    pub manipulator: ManipulatorId,
    /// Its spans, in time order, apart by at least two blends.
    pub spans: Vec<ContactSpan>,
}

/// Every contact of a performance and how they were found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Contacts {
    /// What detection used (and blends use).
    pub settings: ContactSettings,
    /// One track per planted IK handle with contacts.
    pub tracks: Vec<ContactTrack>,
}

/// Contacts that cannot be played.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContactError {
    /// A band, speed or length that is not finite and positive, hysteresis under 1, or a
    /// negative blend.
    #[error(
        "contact settings must be finite: band, speed and minimum length > 0, hysteresis ≥ 1, blend ≥ 0"
    )]
    Settings,
    /// A span that is not finite or ends before it starts, or overlaps the one before.
    #[error(
        "contact track {track}, span {span}: spans go in time order, each from start to a later or equal end"
    )]
    Span {
        /// The track's index.
        track: usize,
        /// The span's index.
        span: usize,
    },
}

impl Contacts {
    /// Checks the settings and every span's order.
    pub fn check(&self) -> Result<(), ContactError> {
        self.settings.check()?;
        for (track, t) in self.tracks.iter().enumerate() {
            for (span, s) in t.spans.iter().enumerate() {
                let ordered = s.start.is_finite() && s.end.is_finite() && s.start <= s.end;
                let after = span == 0 || t.spans[span - 1].end < s.start;
                if !(ordered && after) {
                    return Err(ContactError::Span { track, span });
                }
            }
        }
        Ok(())
    }
}

/// Finds the contacts of every planted IK handle (one measured along model axes) of
/// `project`, as its performance plays without contacts, with `settings`.
pub fn detect(
    character: &Character,
    project: &Project,
    settings: ContactSettings,
) -> Result<Contacts, CompileError> {
    let evaluator = Evaluator::new(character, &project.setup)?;
    let mut performance = project.performance.clone();
    performance.contacts_set(Contacts { settings, tracks: Vec::new() }).expect("no spans to check");
    let playback = Playback::new(&performance, &evaluator);
    let planted: Vec<(ManipulatorId, usize, usize)> = project
        .setup
        .manipulators()
        .filter(|(_, m)| matches!(m.kind, ManipulatorKind::Ik(ik) if ik.axes == SpaceAxes::Model))
        .filter_map(|(id, _)| {
            let slot = evaluator.manipulator_slot(id)?;
            Some((id, slot, evaluator.ik_end(slot)?.index()))
        })
        .collect();
    let frames = performance.timeline.frames as usize;
    let fps = f64::from(performance.timeline.fps);
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    let mut feet: Vec<Vec<DVec3>> = vec![Vec::with_capacity(frames); planted.len()];
    for f in 0..frames {
        playback.evaluate(&evaluator, f as f64, &mut input, &mut buffers);
        for (path, (_, _, joint)) in feet.iter_mut().zip(&planted) {
            path.push(buffers.model_from_joint[*joint].translation);
        }
    }
    let tracks = planted
        .iter()
        .zip(&feet)
        .map(|((id, _, _), path)| ContactTrack {
            manipulator: *id,
            spans: spans_of(path, fps, &settings),
        })
        .filter(|t| !t.spans.is_empty())
        .collect();
    Ok(Contacts { settings, tracks })
}

/// The spans of one foot's path (a point per frame): down while low and slow, with
/// hysteresis; short spans dropped, spans closer than two blends apart merged.
fn spans_of(path: &[DVec3], fps: f64, settings: &ContactSettings) -> Vec<ContactSpan> {
    let ground = path.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let speed = |f: usize| {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(path.len() - 1));
        if a == b { 0.0 } else { path[b].distance(path[a]) * fps / (b - a) as f64 }
    };
    let (band, slow, h) = (settings.band, settings.speed, settings.hysteresis);
    let mut spans: Vec<ContactSpan> = Vec::new();
    let mut start: Option<usize> = None;
    for (f, p) in path.iter().enumerate() {
        let height = p.y - ground;
        let down = match start {
            None => height <= band && speed(f) <= slow,
            Some(_) => height <= band * h && speed(f) <= slow * h,
        };
        match (start, down) {
            (None, true) => start = Some(f),
            (Some(s), false) => {
                spans.push(ContactSpan { start: s as f64, end: (f - 1) as f64 });
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        spans.push(ContactSpan { start: s as f64, end: (path.len() - 1) as f64 });
    }
    spans.retain(|s| s.end - s.start + 1.0 >= settings.min_frames);
    let mut merged: Vec<ContactSpan> = Vec::with_capacity(spans.len());
    for span in spans {
        match merged.last_mut() {
            Some(last) if span.start - last.end <= 2.0 * settings.blend_frames => {
                last.end = span.end
            }
            _ => merged.push(span),
        }
    }
    merged
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_foot_is_down_while_low_and_slow_with_hysteresis() {
        // Down for frames 0–9, lifted 10–19 (0.2 high), down 20–29; a 1-frame dip at 15.
        let path: Vec<DVec3> = (0..30)
            .map(|f| {
                let up = (10..20).contains(&f) && f != 15;
                DVec3::new(0.0, if up { 0.2 } else { 0.0 }, if up { f as f64 * 0.1 } else { 0.0 })
            })
            .collect();
        let settings = ContactSettings { blend_frames: 1.0, ..ContactSettings::for_size(1.0) };
        let spans = spans_of(&path, 30.0, &settings);
        // The edge frames move fast (a 0.2 jump), so each span ends a frame early.
        assert_eq!(
            spans,
            [ContactSpan { start: 0.0, end: 8.0 }, ContactSpan { start: 21.0, end: 29.0 }]
        );
    }

    #[test]
    fn the_weight_is_one_inside_and_a_smoothstep_either_side() {
        let contacts = ContactSettings::default();
        let span = ContactSpan { start: 10.0, end: 20.0 };
        assert!((contacts.weight(&span, 15.0) - 1.0).abs() < 1e-15);
        assert!(contacts.weight(&span, 6.9).abs() < 1e-15);
        assert!((contacts.weight(&span, 8.5) - 0.5).abs() < 1e-12);
        assert!((contacts.weight(&span, 21.5) - 0.5).abs() < 1e-12);
        // C1: at each edge the slope is 0 on both sides (a linear blend's would be 1/3).
        let h = 1e-5;
        for edge in [7.0, 10.0, 20.0, 23.0] {
            for side in [-1.0, 1.0] {
                let slope =
                    (contacts.weight(&span, edge + side * h) - contacts.weight(&span, edge)) / h;
                assert!(slope.abs() < 1e-4, "edge {edge}, side {side}: slope {slope}");
            }
        }
    }
}
