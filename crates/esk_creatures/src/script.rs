//! A scripted performance of the iguana setup: what `esk demo` and the benchmarks drive until
//! recorded takes exist.

use std::f64::consts::TAU;

use glam::DVec3;

use esk_core::Evaluator;
use esk_core::{SetId, Setup};

/// Top-controller paths through the iguana's markers, as functions of scene time.
#[derive(Debug, Clone)]
pub struct IguanaScript {
    crawling: Path,
    head: Path,
    mouth: Path,
    tail: Path,
}

#[derive(Debug, Clone)]
struct Path {
    slot: usize,
    markers: Vec<DVec3>,
}

/// Seconds per gait cycle of the scripted crawl.
pub const GAIT_PERIOD_S: f64 = 1.2;

impl IguanaScript {
    /// Reads marker positions from the iguana setup; `None` if a top controller is missing.
    pub fn new(setup: &Setup, evaluator: &Evaluator) -> Option<Self> {
        let path = |controller: &str| {
            let id: SetId = setup.set_by_controller(controller)?;
            let markers = setup.set(id).ok()?.markers.iter().map(|m| m.position).collect();
            Some(Path { slot: evaluator.slot(id)?, markers })
        };
        Some(Self {
            crawling: path("Crawling")?,
            head: path("Head")?,
            mouth: path("Mouth")?,
            tail: path("Tail")?,
        })
    }

    /// Writes the top controllers' positions at `time_s` into `input` (other entries untouched).
    pub fn input_at(&self, time_s: f64, input: &mut [DVec3]) {
        let crawl = &self.crawling.markers;
        input[self.crawling.slot] = closed_catmull_rom(crawl, time_s / GAIT_PERIOD_S);
        // The head looks left, up, right and down around its neutral marker, slowly.
        let head = &self.head.markers;
        let looks = [head[1], head[3], head[2], head[4]];
        let around = closed_catmull_rom(&looks, time_s / 7.0);
        input[self.head.slot] = head[0].lerp(around, 0.7 + 0.3 * (TAU * time_s / 11.0).sin());
        // The mouth opens in a smooth pulse every five seconds.
        let phase = (time_s / 5.0).fract();
        let open = if phase < 0.3 { (TAU * phase / 0.6).sin().powi(2) } else { 0.0 };
        input[self.mouth.slot] = self.mouth.markers[0].lerp(self.mouth.markers[1], open);
        // The tail sways against the gait, lifting now and then.
        let tail = &self.tail.markers;
        let sway = (TAU * time_s / (2.0 * GAIT_PERIOD_S)).sin();
        let lift = 0.5 + 0.5 * (TAU * time_s / 6.0).cos();
        let side = if sway >= 0.0 { tail[1] } else { tail[2] };
        input[self.tail.slot] =
            tail[0] + (side - tail[0]) * sway.abs() + (tail[3] - tail[0]) * 0.4 * lift;
    }
}

/// A closed Catmull-Rom curve through `points` at parameter `u` (one lap per unit).
pub fn closed_catmull_rom(points: &[DVec3], u: f64) -> DVec3 {
    let n = points.len();
    let s = u.rem_euclid(1.0) * n as f64;
    let i = (s.floor() as usize).min(n - 1);
    let t = s - i as f64;
    let p = |k: isize| points[(i as isize + k).rem_euclid(n as isize) as usize];
    let (p0, p1, p2, p3) = (p(-1), p(0), p(1), p(2));
    let t2 = t * t;
    let t3 = t2 * t;
    0.5 * (2.0 * p1
        + (p2 - p0) * t
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2
        + (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catmull_rom_passes_through_its_points() {
        let points = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        for (i, p) in points.iter().enumerate() {
            assert!(closed_catmull_rom(&points, i as f64 / 4.0).distance(*p) < 1e-12);
        }
        assert!(closed_catmull_rom(&points, 1.0).distance(points[0]) < 1e-12);
    }
}
