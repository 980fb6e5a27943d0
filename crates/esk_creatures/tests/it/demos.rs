//! The paper's demos, checked on the baked clip (not on the inputs): the iguana's diagonal
//! gait, foot lift, spine bend and travel; the running man's keys and its exaggeration.

use std::f64::consts::PI;

use esk_core::{LayerSource, ManipulatorKind, Session};
use esk_creatures::demos::IGUANA_FRAMES;
use esk_creatures::{Demo, GAIT_PERIOD_S};
use esk_rig::{JointId, local_to_model};
use glam::DAffine3;

/// A README figure's bound.
#[derive(Debug, Clone, Copy)]
enum Bound {
    /// The README's value, give or take an absolute amount (its rounding, at most 5 %).
    Near(f64, f64),
    /// A range the README gives ("27–28 %").
    Within(f64, f64),
    /// A ceiling the README states ("< 1e-14").
    Below(f64),
}

/// Every figure the README's demo table prints, with its bound (DESIGN §9's corpus in the
/// manner of ACL). After an intended change, update the README and this table together.
const README: &[(&str, Bound)] = &[
    ("iguana FL−RR phase (°)", Bound::Near(0.0, 0.5)),
    ("iguana FL−FR phase (°)", Bound::Near(179.5, 0.5)),
    ("iguana RL−RR phase (°)", Bound::Near(179.5, 0.5)),
    ("iguana foot lift (% of leg)", Bound::Within(27.0, 28.0)),
    ("iguana spine bend at the gait frequency (m)", Bound::Near(0.039, 0.0005)),
    ("iguana spine bend at twice it (m)", Bound::Near(0.0008, 0.0001)),
    ("iguana travel (m)", Bound::Near(4.28, 0.02)),
    ("iguana planted foot slide (m/s)", Bound::Below(1e-14)),
    ("running man keys", Bound::Near(12.0, 0.0)),
    ("running man controllers", Bound::Near(3.0, 0.0)),
    ("running man feet apart (°)", Bound::Near(180.0, 0.5)),
    ("running man stride amplitude (m)", Bound::Near(0.226, 0.005)),
    ("exaggerated run key edits", Bound::Near(8.0, 0.0)),
    ("exaggerated stride (× natural)", Bound::Near(1.45, 0.005)),
];

/// Checks `value` against the README's figure `name`; a failure says how to reproduce it.
fn readme(name: &str, value: f64) {
    let (_, bound) = README.iter().find(|(n, _)| *n == name).expect("a README figure");
    let ok = match *bound {
        Bound::Near(figure, slack) => (value - figure).abs() <= slack,
        // Rounded to the README's digits: 27.5–28.4 prints as 27–28.
        Bound::Within(lo, hi) => (lo - 0.5..hi + 0.5).contains(&value),
        Bound::Below(ceiling) => value < ceiling,
    };
    assert!(
        ok,
        "README figure {name:?} moved: {value} against {bound:?} (reproduce: cargo test -p \
         esk_core --test it demos -- --nocapture; update the README and this table if intended)"
    );
}

/// World matrices of every joint at every baked frame.
fn world_poses(demo: Demo) -> (Session, Vec<Vec<DAffine3>>) {
    let (character, project) = demo.build();
    let session = Session::new(project, character).expect("demo compiles");
    let baked = crate::bake_session(&session, 1);
    let skeleton = &session.character().skeleton;
    let poses = baked
        .joints
        .iter()
        .map(|locals| {
            let mut model = vec![DAffine3::IDENTITY; skeleton.len()];
            local_to_model(skeleton, locals, &mut model);
            model
        })
        .collect();
    (session, poses)
}

fn ik_end(session: &Session, name: &str) -> (JointId, f64) {
    let setup = &session.project().setup;
    let m = setup.manipulator(setup.manipulator_by_name(name).expect(name)).expect("exists");
    let ManipulatorKind::Ik(ik) = m.kind else { panic!("{name} is an IK handle") };
    let skeleton = &session.character().skeleton;
    let chain = skeleton.chain(ik.start, ik.end).expect("chain");
    let rest = &session.character().rest_model;
    let length = chain
        .windows(2)
        .map(|w| rest[w[0].index()].translation.distance(rest[w[1].index()].translation))
        .sum();
    (ik.end, length)
}

/// Phase (radians) and amplitude of `signal` at `period_frames`, by one Fourier coefficient.
fn phase_at(signal: &[f64], period_frames: f64) -> (f64, f64) {
    let mean = signal.iter().sum::<f64>() / signal.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (t, v) in signal.iter().enumerate() {
        let w = 2.0 * PI * t as f64 / period_frames;
        re += (v - mean) * w.cos();
        im -= (v - mean) * w.sin();
    }
    let n = signal.len() as f64;
    (im.atan2(re), 2.0 * (re * re + im * im).sqrt() / n)
}

fn phase_difference_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    (if d > PI { d - 2.0 * PI } else { d }).to_degrees()
}

#[test]
fn the_crawling_iguana_walks_a_diagonal_gait_forward() {
    let (session, poses) = world_poses(Demo::Iguana);
    assert_eq!(poses.len(), IGUANA_FRAMES as usize);
    let project = session.project();
    let top_with_layers: std::collections::BTreeSet<_> = project
        .performance
        .layers()
        .filter(|(_, l)| project.setup.is_top(l.controller))
        .map(|(_, l)| l.controller)
        .collect();
    assert!(project.performance.layers().count() >= 3 && top_with_layers.len() >= 3);

    let period = GAIT_PERIOD_S * 30.0;
    let feet = ["l_front_leg_ik", "r_front_leg_ik", "l_rear_leg_ik", "r_rear_leg_ik"];
    let mut phases = Vec::new();
    let mut slide_speeds = Vec::new();
    for name in feet {
        let (foot, leg_length) = ik_end(&session, name);
        let heights: Vec<f64> = poses.iter().map(|p| p[foot.index()].translation.y).collect();
        let ground = heights.iter().copied().fold(f64::INFINITY, f64::min);
        let lift = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max) - ground;
        eprintln!(
            "{name}: lift {lift:.4} m = {:.1} % of leg {leg_length:.3} m",
            100.0 * lift / leg_length
        );
        assert!(lift >= 0.15 * leg_length, "{name} lifts {lift} of leg {leg_length}");
        readme("iguana foot lift (% of leg)", 100.0 * lift / leg_length);
        // Planted feet: while within 3 mm of the ground, how fast does the foot slide?
        let slides: Vec<f64> = (1..poses.len())
            .filter(|&t| heights[t] - ground < 0.003 && heights[t - 1] - ground < 0.003)
            .map(|t| {
                (poses[t][foot.index()].translation.z - poses[t - 1][foot.index()].translation.z)
                    .abs()
                    * 30.0
            })
            .collect();
        let lateral: Vec<f64> = (1..poses.len())
            .filter(|&t| heights[t] - ground < 0.003 && heights[t - 1] - ground < 0.003)
            .map(|t| {
                (poses[t][foot.index()].translation.x - poses[t - 1][foot.index()].translation.x)
                    .abs()
                    * 30.0
            })
            .collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let (mean_slide, mean_lateral) = (mean(&slides), mean(&lateral));
        eprintln!(
            "{name}: planted {} frames, mean slide forward {mean_slide:.2e} m/s, sideways {mean_lateral:.2e} m/s",
            slides.len(),
        );
        slide_speeds.push(mean_slide.max(mean_lateral));
        phases.push(phase_at(&heights, period).0);
    }
    let (fl, fr, rl, rr) = (phases[0], phases[1], phases[2], phases[3]);
    let diagonal = phase_difference_deg(fl, rr);
    let sides = phase_difference_deg(fl, fr).abs();
    let rear_sides = phase_difference_deg(rl, rr).abs();
    eprintln!("FL−RR {diagonal:.1}°, FL−FR {sides:.1}°, RL−RR {rear_sides:.1}°");
    assert!(diagonal.abs() <= 30.0, "front-left and rear-right in phase: {diagonal}°");
    assert!((sides - 180.0).abs() <= 30.0, "left and right in antiphase: {sides}°");
    assert!((rear_sides - 180.0).abs() <= 30.0, "rear left and right in antiphase: {rear_sides}°");
    readme("iguana FL−RR phase (°)", diagonal);
    readme("iguana FL−FR phase (°)", sides);
    readme("iguana RL−RR phase (°)", rear_sides);

    // The spine bends sideways once per gait cycle, locked to the feet: the chest's lateral
    // offset in the pelvis frame has its main component at the gait frequency.
    let skeleton = &session.character().skeleton;
    let pelvis = skeleton.find("pelvis").expect("pelvis").index();
    let chest = skeleton.find("spine4").expect("spine4").index();
    let bend: Vec<f64> = poses
        .iter()
        .map(|p| p[pelvis].inverse().transform_point3(p[chest].translation).x)
        .collect();
    let (bend_phase, at_gait) = phase_at(&bend, period);
    let (_, at_double) = phase_at(&bend, period / 2.0);
    let (_, at_slow) = phase_at(&bend, period * 3.0);
    eprintln!(
        "spine bend {at_gait:.4} m at the gait frequency (vs {at_double:.4} at 2×, {at_slow:.4} at ⅓), \
         phase {:.1}° from FL lift",
        phase_difference_deg(bend_phase, fl)
    );
    assert!(at_gait > 0.005 && at_gait > 3.0 * at_double && at_gait > 3.0 * at_slow);
    readme("iguana spine bend at the gait frequency (m)", at_gait);
    readme("iguana spine bend at twice it (m)", at_double);

    // Travel: the pelvis moves forward, straight, while planted feet barely slide.
    let start = poses[0][pelvis].translation;
    let end = poses[poses.len() - 1][pelvis].translation;
    let speed = (end.z - start.z) / (f64::from(IGUANA_FRAMES - 1) / 30.0);
    eprintln!("travelled {:.3} m, {speed:.3} m/s", end.z - start.z);
    assert!(speed > 0.1, "the iguana travels forward: {speed} m/s");
    assert!((end.x - start.x).abs() < 0.05, "straight ahead");
    readme("iguana travel (m)", end.z - start.z);
    // The travel cancels the planted pair's mean backward motion, and the leg targets follow
    // the pelvis's position but not its yaw (±0.12 rad): in the pelvis's own axes the yaw
    // turned the two planted feet in opposite directions, 0.055 m/s forward and 0.14 m/s
    // sideways at the front (session 5).
    for slide in slide_speeds {
        assert!(slide < 0.01 * speed, "planted feet slide {slide} m/s at body speed {speed}");
        readme("iguana planted foot slide (m/s)", slide);
    }
}

fn keyed(session: &Session) -> (usize, usize) {
    let performance = &session.project().performance;
    let keys = performance
        .layers()
        .map(|(_, l)| match &l.source {
            LayerSource::Keys(curve) => curve.keys.len(),
            LayerSource::Path(_) => panic!("the running man is keys only"),
        })
        .sum();
    let controllers: std::collections::BTreeSet<_> =
        performance.layers().map(|(_, l)| l.controller).collect();
    (keys, controllers.len())
}

#[test]
fn the_running_man_is_a_cycle_of_at_most_16_keys_on_3_controllers() {
    let (session, poses) = world_poses(Demo::RunningMan);
    let (keys, controllers) = keyed(&session);
    eprintln!("running man: {keys} keys on {controllers} controllers");
    assert!(keys <= 16 && controllers <= 3);
    readme("running man keys", keys as f64);
    readme("running man controllers", controllers as f64);
    assert_eq!(poses.len(), 25);
    let skeleton = &session.character().skeleton;
    let (l, r) =
        (skeleton.find("l_foot").unwrap().index(), skeleton.find("r_foot").unwrap().index());
    let strides: Vec<(f64, f64)> =
        poses.iter().map(|p| (p[l].translation.z, p[r].translation.z)).collect();
    let left: Vec<f64> = strides.iter().map(|s| s.0).collect();
    let right: Vec<f64> = strides.iter().map(|s| s.1).collect();
    let (pl, al) = phase_at(&left, 25.0);
    let (pr, _) = phase_at(&right, 25.0);
    let between = phase_difference_deg(pl, pr).abs();
    eprintln!("feet stride amplitude {al:.3} m, left–right {between:.1}°");
    assert!(al > 0.1, "the feet swing: {al}");
    assert!((between - 180.0).abs() < 30.0, "feet in antiphase: {between}");
    readme("running man feet apart (°)", between);
    readme("running man stride amplitude (m)", al);
    // Cyclic: one period on, the pose repeats.
    let (character, project) = Demo::RunningMan.build();
    let mut s = Session::new(project, character).unwrap();
    let at0 = s.evaluate_at(0.0).model_from_joint.clone();
    let at25 = s.evaluate_at(25.0).model_from_joint.clone();
    for (a, b) in at0.iter().zip(&at25) {
        assert!(a.translation.distance(b.translation) < 1e-9);
    }
}

#[test]
fn the_exaggerated_run_edits_at_most_11_keys_and_no_spatial_keyframe() {
    let (_, natural) = Demo::RunningMan.build();
    let edits = esk_creatures::running::exaggerate(&natural);
    assert!(edits.len() <= 11, "{} key edits", edits.len());
    readme("exaggerated run key edits", edits.len() as f64);
    let (_, exaggerated) = Demo::RunningManExaggerated.build();
    assert_eq!(exaggerated.setup, natural.setup, "no marker changed");
    let amplitude = |demo: Demo| {
        let (session, poses) = world_poses(demo);
        let skeleton = &session.character().skeleton;
        let l = skeleton.find("l_foot").unwrap().index();
        let z: Vec<f64> = poses.iter().map(|p| p[l].translation.z).collect();
        phase_at(&z, 25.0).1
    };
    let (a, b) = (amplitude(Demo::RunningMan), amplitude(Demo::RunningManExaggerated));
    eprintln!("stride amplitude natural {a:.3} m, exaggerated {b:.3} m ({:.2}×)", b / a);
    assert!(b > 1.25 * a, "exaggerated stride {b} vs {a}");
    readme("exaggerated stride (× natural)", b / a);
}

#[test]
fn the_fish_swims_and_the_mouse_dances() {
    for demo in [Demo::Fish, Demo::Mouse] {
        let (session, poses) = world_poses(demo);
        let sets = session.project().setup.sets().count();
        assert!((2..=3).contains(&sets), "{}: {sets} sets", demo.name());
        let moved = poses
            .iter()
            .flat_map(|p| {
                p.iter().zip(&poses[0]).map(|(a, b)| a.translation.distance(b.translation))
            })
            .fold(0.0, f64::max);
        eprintln!("{}: {sets} sets, joints move up to {moved:.3} m", demo.name());
        assert!(moved > 0.02, "{} moves", demo.name());
        assert!(poses.iter().flatten().all(|m| m.is_finite()));
    }
}

#[test]
fn demo_names_round_trip() {
    for demo in Demo::ALL {
        assert_eq!(Demo::from_name(demo.name()), Some(demo));
    }
}
