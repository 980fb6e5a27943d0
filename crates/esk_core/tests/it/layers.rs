//! Layer arithmetic (DESIGN §5) against hand-computed values: hold, weight, replace,
//! cross-fade, solo/mute, periodic δ, loop recording and driven controllers.

use esk_core::keys::{ControllerKey, Interpolation, KeyCurve};
use esk_core::performance::{FrameRange, RecordedPath, Smoothing};
use esk_core::recorder::TakeSettings;
use esk_core::{
    Command, Evaluator, Layer, LayerMode, LayerSource, Performance, Playback, Recorder, SetId,
    Timeline,
};
use esk_creatures::iguana_setup;
use glam::{DAffine3, DVec3};

fn path(start_frame: f64, positions: &[DVec3]) -> LayerSource {
    LayerSource::Path(RecordedPath { start_frame, positions: positions.to_vec() })
}

struct Rig {
    evaluator: Evaluator,
    head: SetId,
    legs: SetId,
}

fn rig() -> Rig {
    let (character, setup) = iguana_setup();
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    let head = setup.set_by_controller("Head").expect("head");
    let legs = setup.set_by_name("Left legs").expect("driven legs");
    Rig { evaluator, head, legs }
}

impl Rig {
    fn at(&self, performance: &Performance, set: SetId, frame: f64) -> DVec3 {
        let playback = Playback::new(performance, &self.evaluator);
        let mut input = self.evaluator.rest_input();
        playback.input_at(frame, &mut input);
        input[self.evaluator.slot(set).expect("slot")]
    }

    fn rest(&self, set: SetId) -> DVec3 {
        self.evaluator.rest_input()[self.evaluator.slot(set).expect("slot")]
    }
}

fn close(a: DVec3, b: DVec3) {
    assert!(a.distance(b) < 1e-12, "{a} vs {b}");
}

const A: DVec3 = DVec3::new(1.0, 0.0, 0.0);
const B: DVec3 = DVec3::new(1.0, 2.0, 0.0);
const C: DVec3 = DVec3::new(3.0, 2.0, -1.0);

#[test]
fn an_absolute_layer_holds_its_ends_and_interpolates_between_frames() {
    let rig = rig();
    let mut p = Performance::new(Timeline::default()).expect("timeline");
    p.layer_add(Layer::new("1", rig.head, path(10.0, &[A, B, C]), LayerMode::Replace)).unwrap();
    close(rig.at(&p, rig.head, 0.0), A);
    close(rig.at(&p, rig.head, 10.0), A);
    close(rig.at(&p, rig.head, 11.5), DVec3::new(2.0, 2.0, -0.5));
    close(rig.at(&p, rig.head, 12.0), C);
    close(rig.at(&p, rig.head, 500.0), C);
}

#[test]
fn an_additive_layer_adds_weighted_displacement_held_after_the_pass() {
    let rig = rig();
    let mut p = Performance::new(Timeline::default()).expect("timeline");
    p.layer_add(Layer::new("1", rig.head, path(0.0, &[A]), LayerMode::Replace)).unwrap();
    let mut second = Layer::new("2", rig.head, path(5.0, &[B, C, A]), LayerMode::Additive);
    second.weight = 0.5;
    p.layer_add(second).unwrap();
    // Before the pass δ = 0; inside it δ = x(t) − x(t0) = x(t) − B; after it δ(end) = A − B.
    close(rig.at(&p, rig.head, 2.0), A);
    close(rig.at(&p, rig.head, 5.0), A);
    close(rig.at(&p, rig.head, 6.0), A + 0.5 * (C - B));
    close(rig.at(&p, rig.head, 6.5), A + 0.5 * (0.5 * (C + A) - B));
    close(rig.at(&p, rig.head, 90.0), A + 0.5 * (A - B));
}

#[test]
fn replace_lerps_from_below_by_weight_and_cross_fades_inside_its_range() {
    let rig = rig();
    let mut p = Performance::new(Timeline::default()).expect("timeline");
    p.layer_add(Layer::new("1", rig.head, path(0.0, &[A]), LayerMode::Replace)).unwrap();
    let mut over = Layer::new("2", rig.head, path(0.0, &[C]), LayerMode::Replace);
    over.weight = 0.25;
    let over = p.layer_add(over).unwrap();
    close(rig.at(&p, rig.head, 3.0), A + 0.25 * (C - A));
    // Punch range [10, 20) with a 4-frame fade: 0 outside, ramps 10→14 and 16→20.
    let mut punched = p.layer(over).unwrap().clone();
    punched.weight = 1.0;
    punched.range = Some(FrameRange::new(10.0, 20.0));
    punched.fade_frames = 4.0;
    p.layer_remove(over).unwrap();
    p.layer_add(punched).unwrap();
    close(rig.at(&p, rig.head, 9.0), A);
    close(rig.at(&p, rig.head, 10.0), A);
    close(rig.at(&p, rig.head, 12.0), A + 0.5 * (C - A));
    close(rig.at(&p, rig.head, 15.0), C);
    close(rig.at(&p, rig.head, 17.0), A + 0.75 * (C - A));
    close(rig.at(&p, rig.head, 20.0), A);
}

#[test]
fn mute_and_solo_choose_what_plays_per_controller() {
    let rig = rig();
    let character = iguana_setup().0;
    let mut project = project_of(Performance::new(Timeline::default()).expect("timeline"));
    let p = &mut project.performance;
    p.layer_add(Layer::new("1", rig.head, path(0.0, &[A]), LayerMode::Replace)).unwrap();
    let add =
        p.layer_add(Layer::new("2", rig.head, path(0.0, &[A, B]), LayerMode::Additive)).unwrap();
    let legs =
        p.layer_add(Layer::new("3", rig.legs, path(0.0, &[A, C]), LayerMode::Additive)).unwrap();
    close(rig.at(&project.performance, rig.head, 1.0), A + (B - A));
    Command::LayerMute { layer: add, muted: true }.apply(&mut project, &character).unwrap();
    close(rig.at(&project.performance, rig.head, 1.0), A);
    Command::LayerMute { layer: add, muted: false }.apply(&mut project, &character).unwrap();
    // Solo the additive layer: the absolute base stops playing, the rest position is below it;
    // another controller's layers are not affected.
    Command::LayerSolo { layer: add, solo: true }.apply(&mut project, &character).unwrap();
    close(rig.at(&project.performance, rig.head, 1.0), rig.rest(rig.head) + (B - A));
    close(rig.at(&project.performance, rig.legs, 1.0), C - A);
    Command::LayerMute { layer: legs, muted: true }.apply(&mut project, &character).unwrap();
    close(rig.at(&project.performance, rig.legs, 1.0), DVec3::ZERO);
}

fn project_of(performance: Performance) -> esk_core::Project {
    let (_, setup) = iguana_setup();
    esk_core::Project {
        character: esk_core::CharacterSource::Builtin {
            builtin: "iguana".into(),
            generator_version: esk_creatures::GENERATOR_VERSION,
        },
        setup,
        performance,
        bindings: Default::default(),
    }
}

#[test]
fn periodic_layers_lose_their_drift_so_a_cycle_loops() {
    let rig = rig();
    let timeline = Timeline { cyclic: true, ..Timeline::default() };
    let mut p = Performance::new(timeline).expect("timeline");
    let x = |v: f64| DVec3::new(v, 0.0, 0.0);
    let mut layer =
        Layer::new("1", rig.head, path(0.0, &[x(0.0), x(2.0), x(1.0), x(3.0)]), LayerMode::Replace);
    layer.periodic = true;
    p.layer_add(layer).unwrap();
    // Drift 3 over 3 frames = 1 per frame, subtracted: 0, 1, −1, 0.
    for (frame, expected) in [(0.0, 0.0), (1.0, 1.0), (2.0, -1.0), (3.0, 0.0), (1.5, 0.0)] {
        close(rig.at(&p, rig.head, frame), x(expected));
    }
}

#[test]
fn driven_controllers_take_every_layer_as_an_offset() {
    let rig = rig();
    let mut p = Performance::new(Timeline::default()).expect("timeline");
    // Even a "replace" layer only offsets a driven controller: input is its δ.
    p.layer_add(Layer::new("1", rig.legs, path(0.0, &[A, B]), LayerMode::Replace)).unwrap();
    close(rig.at(&p, rig.legs, 0.0), DVec3::ZERO);
    close(rig.at(&p, rig.legs, 1.0), B - A);
}

#[test]
fn keyed_layers_combine_like_recorded_ones() {
    let rig = rig();
    let mut p = Performance::new(Timeline::default()).expect("timeline");
    let curve = KeyCurve::new(
        vec![ControllerKey::new(0.0, A), ControllerKey::new(10.0, C)],
        Interpolation::Linear,
    );
    p.layer_add(Layer::new("1", rig.head, LayerSource::Keys(curve), LayerMode::Replace)).unwrap();
    close(rig.at(&p, rig.head, 5.0), 0.5 * (A + C));
    let bump = KeyCurve::new(
        vec![ControllerKey::new(20.0, DVec3::ZERO), ControllerKey::new(30.0, B)],
        Interpolation::Linear,
    );
    p.layer_add(Layer::new("2", rig.head, LayerSource::Keys(bump), LayerMode::Additive)).unwrap();
    close(rig.at(&p, rig.head, 25.0), C + 0.5 * B);
    close(rig.at(&p, rig.head, 40.0), C + B);
}

#[test]
fn loop_recording_makes_a_layer_per_cycle_active_in_the_loop() {
    let rig = rig();
    let timeline = Timeline { fps: 30, ..Timeline::default() };
    let mut p = Performance::new(timeline).expect("timeline");
    p.layer_add(Layer::new("base", rig.head, path(0.0, &[A]), LayerMode::Replace)).unwrap();
    let mut recorder = Recorder::new();
    recorder
        .arm(TakeSettings {
            controller: rig.head,
            speed: 1.0,
            start_frame: 0.0,
            loop_range: Some(FrameRange::new(0.0, 10.0)),
            punch: None,
            mode: None,
            smoothing: Smoothing::None,
            fps: 30,
            name: "loop".into(),
        })
        .unwrap();
    recorder.start(100.0).unwrap();
    // 20 frames of wall time at 30 fps: two cycles; the pointer moves +0.01 x per frame in
    // cycle 1 and +0.02 y per frame in cycle 2 (world = frame here).
    for k in 0..20 {
        let wall = 100.0 + k as f64 / 30.0;
        let world = if k < 10 {
            DVec3::new(0.01 * k as f64, 0.0, 0.0)
        } else {
            DVec3::new(0.0, 0.02 * (k - 10) as f64, 0.0)
        };
        let sample = recorder.pointer(wall, world, |_| DAffine3::IDENTITY).unwrap();
        assert!((sample.frame - (k % 10) as f64).abs() < 1e-9, "frame {}", sample.frame);
        assert_eq!(sample.cycle, k / 10);
    }
    let take = recorder.stop(100.0 + 20.0 / 30.0).unwrap();
    let layers = take.layers(&p, true);
    assert_eq!(layers.len(), 2);
    for layer in &layers {
        assert_eq!(layer.range, Some(FrameRange::new(0.0, 10.0)));
        assert_eq!(layer.mode, LayerMode::Additive, "the base layer already plays");
    }
    for layer in layers {
        p.layer_add(layer).unwrap();
    }
    // Inside the loop both cycles' δ add: at frame 4, 0.04 x + 0.08 y.
    close(rig.at(&p, rig.head, 4.0), A + DVec3::new(0.04, 0.08, 0.0));
    // Outside the loop range the cycle layers are silent.
    close(rig.at(&p, rig.head, 12.0), A);
}

#[test]
fn smoothing_is_a_saved_parameter_over_the_kept_raw_take() {
    let rig = rig();
    let character = iguana_setup().0;
    let mut project = project_of(Performance::new(Timeline::default()).expect("timeline"));
    // A slow sweep with ±5 mm alternating jitter.
    let clean = |i: usize| DVec3::new(0.01 * i as f64, 0.0, 0.0);
    let noisy: Vec<DVec3> =
        (0..90).map(|i| clean(i) + DVec3::Y * if i % 2 == 0 { 0.005 } else { -0.005 }).collect();
    let id = project
        .performance
        .layer_add(Layer::new("jittery", rig.head, path(0.0, &noisy), LayerMode::Replace))
        .unwrap();
    let worst = |project: &esk_core::Project| {
        (10..80)
            .map(|i| rig.at(&project.performance, rig.head, i as f64).distance(clean(i)))
            .fold(0.0, f64::max)
    };
    assert!((worst(&project) - 0.005).abs() < 1e-12);
    let raw = project.clone();
    for smoothing in [
        Smoothing::Gaussian { sigma_frames: 2.0 },
        Smoothing::OneEuro { min_cutoff_hz: 1.0, beta: 0.0, derivative_cutoff_hz: 1.0 },
    ] {
        let (inverse, _) = Command::LayerSmoothing { layer: id, smoothing }
            .apply(&mut project, &character)
            .unwrap();
        // Gaussian: centred, so the jitter goes and the sweep stays (measured 3.8e-6). One Euro
        // at 1 Hz is a causal first-order low-pass: it lags the 0.3 m/s sweep by τ·v =
        // 0.159 s × 0.3 m/s = 0.048 m (measured 0.0477) while the jitter is gone.
        let limit = if matches!(smoothing, Smoothing::Gaussian { .. }) { 1e-4 } else { 0.049 };
        let error = worst(&project);
        assert!(error < limit, "{smoothing:?}: {error}");
        inverse.apply(&mut project, &character).unwrap();
        assert_eq!(project, raw, "the raw take is kept; smoothing is undone exactly");
    }
    let bad = Command::LayerSmoothing {
        layer: id,
        smoothing: Smoothing::Gaussian { sigma_frames: -1.0 },
    };
    assert!(bad.apply(&mut project, &character).is_err());
}

#[test]
fn a_keyed_weight_fades_a_layer_and_a_punched_fade_replaces_only_its_span() {
    use esk_core::performance::WeightCurve;
    let rig = rig();
    let mut p = Performance::new(Timeline::default()).expect("timeline");
    p.layer_add(Layer::new("1", rig.head, path(0.0, &[A]), LayerMode::Replace)).unwrap();
    let mut over = Layer::new("2", rig.head, path(0.0, &[C]), LayerMode::Replace);
    over.weight = 0.5;
    let over = p.layer_add(over).unwrap();
    // A fade in over frames 10–20 and out by 30: factor 0, 1, 0.
    let fade = WeightCurve { keys: vec![[10.0, 0.0], [20.0, 1.0], [30.0, 0.0]] };
    assert_eq!(p.layer_set_weight_keys(over, Some(fade.clone())).unwrap(), None);
    close(rig.at(&p, rig.head, 0.0), A);
    close(rig.at(&p, rig.head, 15.0), A + 0.5 * 0.5 * (C - A));
    close(rig.at(&p, rig.head, 20.0), A + 0.5 * (C - A));
    close(rig.at(&p, rig.head, 27.5), A + 0.5 * 0.25 * (C - A));
    close(rig.at(&p, rig.head, 99.0), A);
    // A punched-in fade over 18–22 keeps the old keys outside it.
    let punched = WeightCurve { keys: vec![[18.0, 0.3], [22.0, 0.3]] };
    let spliced = WeightCurve::spliced(Some(&fade), punched);
    assert_eq!(spliced.keys, [[10.0, 0.0], [18.0, 0.3], [22.0, 0.3], [30.0, 0.0]]);
    // Bad curves are refused and change nothing.
    for bad in [vec![], vec![[1.0, 0.5], [1.0, 0.6]], vec![[1.0, -0.1]], vec![[f64::NAN, 1.0]]] {
        assert!(p.layer_set_weight_keys(over, Some(WeightCurve { keys: bad })).is_err());
    }
    assert_eq!(p.layer(over).unwrap().weight_keys, Some(fade));
}
