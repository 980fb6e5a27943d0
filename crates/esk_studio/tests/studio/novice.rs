//! The novice scenarios: a person sets up a character and animates it, by hand (picking
//! joints, no suggestion, no mirror) and assisted (Suggest setup, Mirror set), and the actions
//! each way are counted. Every step goes through [`Novice`]: a click, a drag, a key press or a
//! typed field, one action each. Between steps the test only looks — it reads where things
//! are drawn, as the person's eyes would — and never calls into the studio to change it.

use std::f64::consts::{PI, TAU};

use egui::{Event, Key, Modifiers, PointerButton, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use esk_core::{LayerSource, ManipulatorId, Session, SetId};
use esk_rig::JointId;
use esk_studio::{Studio, studio_for};
use glam::DVec3;

use crate::with_studio;

/// A person at the studio: each method is one counted action.
struct Novice {
    harness: Harness<'static, Studio>,
    actions: usize,
}

impl Novice {
    fn new(studio: Studio) -> Self {
        let mut harness = with_studio(studio);
        harness.run_steps(2);
        Self { harness, actions: 0 }
    }

    fn studio(&self) -> &Studio {
        self.harness.state()
    }

    fn counted(&mut self) {
        self.actions += 1;
        if std::env::var_os("ESK_NOVICE_TRACE").is_some() {
            let studio = self.studio();
            let (controllers, values) = studio.held();
            let markers = studio.selected().and_then(|s| {
                studio.session().project().setup.set(s).ok().map(|s| s.markers.len())
            });
            eprintln!(
                "{:3} selected {:?} ({markers:?} markers), holding {} controllers {} values: {}",
                self.actions,
                studio.selected(),
                controllers.len(),
                values.len(),
                studio.status()
            );
        }
    }

    /// Clicks the one widget labelled `label` (a button, a tick box, a list row).
    fn click(&mut self, label: &str) {
        let node = self.harness.get_by_label(label);
        let window = egui::Rect::from_min_size(Pos2::ZERO, crate::SIZE.into());
        assert!(window.contains_rect(node.rect()), "{label} is in the window: {:?}", node.rect());
        node.click();
        self.harness.run_steps(2);
        self.counted();
    }

    /// A click in the viewport at `at` (shift held when `shift`).
    fn click_at(&mut self, at: Pos2, shift: bool) {
        let modifiers = if shift { Modifiers::SHIFT } else { Modifiers::NONE };
        let harness = &mut self.harness;
        harness.hover_at(at);
        harness.step();
        harness.event(Event::ModifiersChanged(modifiers));
        for pressed in [true, false] {
            let button = PointerButton::Primary;
            harness.event(Event::PointerButton { pos: at, button, pressed, modifiers });
            harness.step();
        }
        harness.event(Event::ModifiersChanged(Modifiers::NONE));
        harness.run_steps(2);
        self.counted();
    }

    /// One press, a move a frame through each of `points`, one release.
    fn drag_through(&mut self, points: &[Pos2]) {
        let harness = &mut self.harness;
        let (first, last) = (points[0], points[points.len() - 1]);
        harness.hover_at(first);
        harness.step();
        harness.drag_at(first);
        harness.step();
        for p in &points[1..] {
            harness.hover_at(*p);
            harness.step();
        }
        harness.drop_at(last);
        harness.run_steps(2);
        self.counted();
    }

    /// A drag from `from` to `to` in eight moves.
    fn drag(&mut self, from: Pos2, to: Pos2) {
        let points: Vec<Pos2> = (0..=8).map(|k| from + (to - from) * (k as f32 / 8.0)).collect();
        self.drag_through(&points);
    }

    fn key(&mut self, key: Key) {
        self.harness.key_press(key);
        self.harness.run_steps(2);
        self.counted();
    }

    /// Types `text` into the field labelled `label` (what was there replaced) and presses Enter.
    fn type_into(&mut self, label: &str, text: &str) {
        self.harness.get_by_label(label).focus();
        self.harness.run_steps(1);
        self.harness.key_press_modifiers(Modifiers::COMMAND, Key::A);
        self.harness.get_by_label(label).type_text(text);
        self.harness.key_press(Key::Enter);
        self.harness.run_steps(2);
        self.counted();
    }

    // What the person sees.

    fn screen(&self, world: DVec3) -> Pos2 {
        self.studio().world_to_screen(world).expect("in front of the camera")
    }

    fn joint(&self, name: &str) -> JointId {
        self.studio().session().character().skeleton.find(name).expect(name)
    }

    fn joint_world(&self, name: &str) -> DVec3 {
        self.studio().session().buffers().model_from_joint[self.joint(name).index()].translation
    }

    fn set(&self, name: &str) -> SetId {
        let setup = &self.studio().session().project().setup;
        setup.set_by_name(name).unwrap_or_else(|| panic!("set {name}: {}", self.studio().status()))
    }

    fn manipulator(&self, name: &str) -> ManipulatorId {
        let setup = &self.studio().session().project().setup;
        setup.manipulator_by_name(name).unwrap_or_else(|| panic!("manipulator {name}"))
    }

    fn controller_world(&self, set: SetId) -> DVec3 {
        let evaluator = self.studio().session().evaluator();
        let slot = evaluator.slot(set).expect("compiled");
        let frame =
            evaluator.world_from_frame(slot, &self.studio().session().buffers().model_from_joint);
        let (held, _) = self.studio().held();
        let local =
            held.get(&set).copied().unwrap_or(self.studio().session().buffers().controllers[slot]);
        frame.transform_point3(local)
    }

    // Compound looks and moves.

    /// Picks joint `name` where it is drawn, and checks it was the one picked.
    fn pick(&mut self, name: &str, shift: bool) {
        let at = self.screen(self.joint_world(name));
        self.click_at(at, shift);
        let j = self.joint(name);
        assert!(self.studio().selected_joints().contains(&j), "{name} picked");
    }

    /// Drags set `set`'s controller to world point `to` (the drag moves it in the view plane).
    fn move_controller(&mut self, set: SetId, to: DVec3) {
        let from = self.studio().controller_screen(set).expect("the controller on screen");
        let to = self.screen(to);
        self.drag(from, to);
    }

    /// Drags manipulator `id`'s handle centre to world point `to`.
    fn move_handle(&mut self, id: ManipulatorId, to: DVec3) {
        let from = self.studio().handle_screen(id).expect("the handle on screen");
        let to = self.screen(to);
        self.drag(from, to);
    }
}

/// A walk phase k of 4 for a foot: (forward, up) in leg lengths — contact ahead, mid-stance
/// under the hip, push-off behind, swing lifted.
const STEP: [(f64, f64); 4] = [(0.25, 0.03), (0.0, 0.0), (-0.25, 0.03), (0.0, 0.3)];

/// Point k of 4 on a circle in the view plane (up, `forward`) rising from `start`: away
/// from the feet below.
fn on_circle(start: DVec3, forward: DVec3, radius: f64, k: usize) -> DVec3 {
    let angle = TAU * k as f64 / 4.0;
    let centre = start + DVec3::Y * radius;
    centre + radius * (forward * angle.sin() - DVec3::Y * angle.cos())
}

/// The phase (radians) and amplitude of `signal`'s component at `period` frames.
fn phase_at(signal: &[f64], period: f64) -> (f64, f64) {
    let mean = signal.iter().sum::<f64>() / signal.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (t, v) in signal.iter().enumerate() {
        let w = TAU * t as f64 / period;
        re += (v - mean) * w.cos();
        im -= (v - mean) * w.sin();
    }
    let n = signal.len() as f64;
    (im.atan2(re), 2.0 * (re * re + im * im).sqrt() / n)
}

fn degrees_apart(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    (if d > PI { d - TAU } else { d }).to_degrees().abs()
}

/// The demos' gait checks on the document the scenario made: over `frames` frames the two
/// feet swing along `forward` by at least `stride` in antiphase (±30°), and the last frame's
/// pose meets the first's (to `close` of the character's size).
fn gait(studio: &Studio, feet: [&str; 2], forward: DVec3, frames: usize, stride: f64) -> f64 {
    let mut session =
        Session::new(studio.session().project().clone(), studio.session().character().clone())
            .expect("the scenario's document compiles");
    let skeleton = &session.character().skeleton;
    let ids = feet.map(|f| skeleton.find(f).expect(f).index());
    let size = session.character().rest_extent();
    let mut along = [Vec::new(), Vec::new()];
    for t in 0..frames {
        let model = &session.evaluate_at(t as f64).model_from_joint;
        for (k, id) in ids.iter().enumerate() {
            along[k].push(model[*id].translation.dot(forward));
        }
    }
    let ((left, amplitude), (right, _)) =
        (phase_at(&along[0], frames as f64), phase_at(&along[1], frames as f64));
    let apart = degrees_apart(left, right);
    eprintln!(
        "feet swing {amplitude:.3} ({:.1} % of the size), {apart:.1}° apart",
        100.0 * amplitude / size
    );
    assert!(amplitude > stride, "the feet swing: {amplitude} (wanted > {stride})");
    assert!((apart - 180.0).abs() < 30.0, "feet in antiphase: {apart}°");
    let first = session.evaluate_at(0.0).model_from_joint.clone();
    let last = session.evaluate_at(frames as f64).model_from_joint.clone();
    first
        .iter()
        .zip(&last)
        .map(|(a, b)| a.translation.distance(b.translation) / size)
        .fold(0.0, f64::max)
}

// (b) The Fox: a walk on the hind legs, two mirrored leg sets under a synchronizing set,
// recorded as one take.

const FOX_FEET: [&str; 2] = ["b_LeftFoot01_017", "b_RightFoot01_021"];
const FOX_TAKE_FRAMES: usize = 40;

/// The Fox copied to a folder of its own and opened as a character file.
fn fox(run: &str) -> Option<Novice> {
    let data = crate::testdata::data_dir("the novice scenarios")?;
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("novice-fox-{run}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("folder");
    std::fs::copy(data.join("gltf/Fox.glb"), dir.join("Fox.glb")).expect("copied");
    let mut studio = studio_for(Some(&dir.join("Fox.glb"))).expect("opens");
    studio.set_autosave_interval(1e9);
    Some(Novice::new(studio))
}

/// The Fox's forward direction (tail to head, level) and a hind leg's length, by eye.
fn fox_measures(p: &Novice) -> (DVec3, f64) {
    let forward = (p.joint_world("b_Head_05") - p.joint_world("b_Tail01_012")).with_y(0.0);
    let leg = p.joint_world("b_LeftLeg01_015").distance(p.joint_world("b_LeftFoot01_017"));
    (forward.normalize(), leg)
}

/// Four markers on `set`, whose one IK handle `handle` steps through [`STEP`]: the first
/// where the controller is, the rest around a circle in the side view.
fn step_markers(p: &mut Novice, set: SetId, handle: ManipulatorId, forward: DVec3, leg: f64) {
    let start = p.controller_world(set);
    let rest = p.studio().handle_world(handle).expect("the target");
    for (k, (ahead, up)) in STEP.iter().enumerate() {
        if k > 0 {
            p.move_controller(set, on_circle(start, forward, 0.3 * leg, k));
        }
        p.move_handle(handle, rest + forward * (ahead * leg) + DVec3::Y * (up * leg));
        p.click("Add marker");
    }
    let markers = p.studio().session().project().setup.set(set).expect("set").markers.len();
    assert_eq!(markers, 4, "{}", p.studio().status());
}

/// Perform: a cyclic timeline of the take's length, and one take circling the synchronizing
/// set's markers from the first, a frame per point.
fn record_walk(p: &mut Novice, pair: SetId) {
    p.click("Perform");
    p.type_into("Length", &FOX_TAKE_FRAMES.to_string());
    p.click("Cyclic");
    p.click("Record");
    let corners: Vec<Pos2> =
        (0..=4).map(|k| p.studio().marker_screen(pair, k % 4).expect("marker on screen")).collect();
    let start = p.studio().controller_screen(pair).expect("the controller");
    assert!(start.distance(corners[0]) < 1.0, "the controller rests on the first marker");
    let per_side = FOX_TAKE_FRAMES / 4;
    let path: Vec<Pos2> = (0..=FOX_TAKE_FRAMES)
        .map(|t| {
            let (side, s) = (t / per_side, (t % per_side) as f32 / per_side as f32);
            if side >= 4 {
                corners[4]
            } else {
                corners[side] + (corners[side + 1] - corners[side]) * s
            }
        })
        .collect();
    p.drag_through(&path);
    let performance = &p.studio().session().project().performance;
    let takes: Vec<_> = performance.layers_of(pair).collect();
    assert_eq!(takes.len(), 1, "one take: {}", p.studio().status());
    assert!(matches!(takes[0].1.source, LayerSource::Path(_)));
}

fn fox_by_hand() -> Option<Novice> {
    let mut p = fox("hand")?;
    p.click("Design");
    for (foot, name) in [(FOX_FEET[0], "Left leg"), (FOX_FEET[1], "Right leg")] {
        p.pick(foot, false);
        p.key(Key::I);
        p.type_into("Set name", name);
        p.key(Key::S);
    }
    let (forward, leg) = fox_measures(&p);
    p.click("Side");
    for (name, foot) in [("Left leg", FOX_FEET[0]), ("Right leg", FOX_FEET[1])] {
        let set = p.set(name);
        p.click(name);
        let handle = p.manipulator(&format!("{foot}_ik"));
        step_markers(&mut p, set, handle, forward, leg);
    }
    p.click("Sync Left leg");
    p.click("Sync Right leg");
    p.type_into("Synchronizing set name", "Walk");
    p.click("Create synchronizing set");
    let walk = p.set("Walk");
    p.click("Markers from children");
    record_walk(&mut p, walk);
    Some(p)
}

fn fox_assisted() -> Option<Novice> {
    let mut p = fox("assisted")?;
    p.click("Design");
    p.click("Suggest setup");
    p.click("Apply suggestion");
    let (forward, leg) = fox_measures(&p);
    p.click("Side");
    let set = p.set("Left Foot");
    p.click("Left Foot");
    let handle = p.manipulator(&format!("{}_ik", FOX_FEET[0]));
    step_markers(&mut p, set, handle, forward, leg);
    p.click("Mirror set");
    let pair = p.set("Foot pair");
    p.click("Foot pair");
    p.click("Markers from children");
    record_walk(&mut p, pair);
    Some(p)
}

#[test]
fn the_fox_walks_on_mirrored_hind_legs_in_far_fewer_actions_assisted() {
    let Some(by_hand) = fox_by_hand() else { return };
    let assisted = fox_assisted().expect("the data was there a moment ago");
    let (manual, helped) = (by_hand.actions, assisted.actions);
    eprintln!(
        "novice scenario (b), Fox walk: {manual} actions by hand, {helped} assisted ({:.0} %)",
        100.0 * helped as f64 / manual as f64
    );
    for p in [&by_hand, &assisted] {
        let (forward, leg) = fox_measures(p);
        let seam = gait(p.studio(), FOX_FEET, forward, FOX_TAKE_FRAMES, 0.1 * leg);
        assert!(seam < 1e-6, "the cycle closes: {seam} of the size apart");
    }
    assert!(helped * 10 <= manual * 6, "assisted {helped} vs by hand {manual}: at most 60 %");
}
