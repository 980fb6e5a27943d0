//! The paper's demos as built-in projects on the built-in creatures (DESIGN §5, issue #5): each
//! is an ordinary project — sets, markers and layers — that opens, edits and bakes like any
//! other. Takes are performed through the same recorder the studio uses, from scripted paths.

use glam::{DAffine3, DVec3};

use crate::iguana::iguana_setup;
use crate::script::{GAIT_PERIOD_S, IguanaScript};
use crate::{Creature, GENERATOR_VERSION};
use esk_core::Character;
use esk_core::ManipulatorValue;
use esk_core::history::Command;
use esk_core::keys::{ControllerKey, Interpolation, KeyCurve};
use esk_core::performance::{Layer, LayerMode, LayerSource, Smoothing, Timeline};
use esk_core::project::{CharacterSource, Project};
use esk_core::recorder::TakeSettings;
use esk_core::session::Session;
use esk_core::{Marker, MarkerOutputs, SetId, Setup};

/// A built-in demo project.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Demo {
    /// The crawling iguana: 700 frames, the Table 3 setup, five layers.
    Iguana,
    /// The 25-frame cyclic running man from controller keys (Table 1).
    RunningMan,
    /// The running man exaggerated by editing keys only.
    RunningManExaggerated,
    /// A swimming fish: two sets, a short take.
    Fish,
    /// A dancing mouse: three sets, a short take.
    Mouse,
    /// The humanoid stands, walks, runs and stops: four banks, three switches (issue #19).
    Story,
}

impl Demo {
    /// Every demo, in the order `esk demo --help` lists them.
    pub const ALL: [Self; 6] = [
        Self::Iguana,
        Self::RunningMan,
        Self::RunningManExaggerated,
        Self::Fish,
        Self::Mouse,
        Self::Story,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Iguana => "iguana",
            Self::RunningMan => "running-man",
            Self::RunningManExaggerated => "running-man-exaggerated",
            Self::Fish => "fish",
            Self::Mouse => "mouse",
            Self::Story => "story",
        }
    }

    /// The demo called `name` on the command line.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.name() == name)
    }

    /// The creature the demo animates.
    pub fn creature(self) -> Creature {
        match self {
            Self::Iguana => Creature::Iguana,
            Self::RunningMan | Self::RunningManExaggerated | Self::Story => Creature::Humanoid,
            Self::Fish => Creature::Fish,
            Self::Mouse => Creature::Mouse,
        }
    }

    /// Builds the project (deterministic) and its character.
    pub fn build(self) -> (Character, Project) {
        match self {
            Self::Iguana => crawling_iguana(),
            Self::RunningMan => crate::running::running_man(false),
            Self::RunningManExaggerated => crate::running::running_man(true),
            Self::Fish => crate::small::swimming_fish(),
            Self::Mouse => crate::small::dancing_mouse(),
            Self::Story => crate::story::story(),
        }
    }
}

pub(crate) fn builtin_source(creature: Creature) -> CharacterSource {
    CharacterSource::Builtin {
        builtin: creature.name().to_owned(),
        generator_version: GENERATOR_VERSION,
    }
}

/// Frames of the crawling demo (the paper's 700).
pub const IGUANA_FRAMES: u32 = 700;

/// Performs a take on `set` through the recorder: `local(t)` is the controller position in its
/// set frame at scene time `t` seconds; the pointer is what a person would see, that position
/// in world at the moment it is performed.
pub(crate) fn perform(
    session: &mut Session,
    set: SetId,
    name: &str,
    frames: u32,
    smoothing: Smoothing,
    mut local: impl FnMut(f64) -> DVec3,
) -> Vec<esk_core::performance::LayerId> {
    let fps = session.project().performance.timeline.fps;
    let settings = TakeSettings {
        controller: set,
        speed: 1.0,
        start_frame: 0.0,
        loop_range: None,
        punch: None,
        mode: None,
        smoothing,
        fps,
        name: name.to_owned(),
    };
    session.arm(settings).expect("demo take settings are valid");
    session.start(0.0).expect("armed");
    // Two pointer events per frame, as a 60 Hz display delivers them at 30 fps.
    let events = 2 * frames as usize;
    for k in 0..=events {
        let wall = k as f64 / (2.0 * f64::from(fps));
        let frame = wall * f64::from(fps);
        let world_from_frame: DAffine3 =
            session.world_from_frame_at(set, frame).expect("the demo set exists");
        let world = world_from_frame.transform_point3(local(wall));
        session.pointer(wall, world).expect("recording");
    }
    let end = events as f64 / (2.0 * f64::from(fps));
    session.stop(end).expect("recording").1
}

/// The crawling iguana (DESIGN §4's hierarchy, Table 3's sets). Travel: the global Spine set
/// gets one more marker, ahead of the others with the pelvis moved as far forward, so its
/// affine tail maps controller z to pelvis z one to one; a "move" layer on that (driven)
/// controller then carries the body forward at the gait's speed.
pub fn crawling_iguana() -> (Character, Project) {
    crawling_iguana_with(Tail::Ik)
}

/// How the iguana's tail is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tail {
    /// The paper's: an IK handle on the tail tip (the chain curls).
    Ik,
    /// A curve manipulator through four control points ([`crate::curve_tail`]).
    Curve,
}

/// [`crawling_iguana`] with its tail driven as `tail` says; the performance is the same.
pub fn crawling_iguana_with(tail: Tail) -> (Character, Project) {
    let (character, mut setup) = iguana_setup();
    if tail == Tail::Curve {
        crate::curve_tail(&character, &mut setup);
    }
    add_travel_marker(&character, &mut setup);
    let timeline = Timeline { fps: 30, frames: IGUANA_FRAMES, ..Timeline::default() };
    let project = Project::new(builtin_source(Creature::Iguana), setup.clone(), timeline)
        .expect("30 fps is a project rate");
    let mut session = Session::new(project, character).expect("the iguana setup compiles");
    let id = |name: &str| setup.set_by_controller(name).expect("iguana controller");
    let (crawling, head, mouth, tail, spine) =
        (id("Crawling"), id("Head"), id("Mouth"), id("Tail"), id("Spine"));
    let markers = |set: SetId| -> Vec<DVec3> {
        setup.set(set).expect("exists").markers.iter().map(|m| m.position).collect()
    };

    // Layer 1 of Crawling: keys at its four markers, once round per gait cycle.
    let period = GAIT_PERIOD_S * 30.0;
    let keys = markers(crawling)
        .iter()
        .enumerate()
        .map(|(i, p)| ControllerKey::new(i as f64 * period / 4.0, *p))
        .collect();
    let gait = KeyCurve::new(keys, Interpolation::CatmullRom).cyclic(period);
    session
        .execute(Command::LayerAdd(Layer::new(
            "gait",
            crawling,
            LayerSource::Keys(gait),
            LayerMode::Replace,
        )))
        .expect("valid layer");
    // Head and tail performed live, as the scripted paths the studio-less demo used.
    let script = IguanaScript::new(&setup, session.evaluator()).expect("top controllers");
    let slot = |set: SetId| session.evaluator().slot(set).expect("compiled");
    let (head_slot, tail_slot) = (slot(head), slot(tail));
    let mut input = session.evaluator().rest_input();
    let mut at = move |t: f64, slot: usize| {
        script.input_at(t, &mut input);
        input[slot]
    };
    let gentle = Smoothing::Gaussian { sigma_frames: 1.0 };
    let frames = IGUANA_FRAMES - 1;
    perform(&mut session, head, "look around", frames, gentle, |t| at(t, head_slot));
    perform(&mut session, tail, "tail sway", frames, gentle, |t| at(t, tail_slot));
    // The mouth as keys: shut, open, shut, every five seconds.
    let mouth_markers = markers(mouth);
    let mut keys = Vec::new();
    // Flat (Hermite) tangents on the shut keys hold the jaw shut between snaps; Catmull-Rom
    // tangents there would swing it past shut.
    let shut = |frame: f64| ControllerKey {
        tangent: Some(DVec3::ZERO),
        ..ControllerKey::new(frame, mouth_markers[0])
    };
    for pulse in 0..5 {
        let start = 150.0 * pulse as f64 + 10.0;
        keys.push(shut(start));
        keys.push(ControllerKey::new(start + 12.0, mouth_markers[1]));
        keys.push(shut(start + 30.0));
    }
    session
        .execute(Command::LayerAdd(Layer::new(
            "snap",
            mouth,
            LayerSource::Keys(KeyCurve::new(keys, Interpolation::CatmullRom)),
            LayerMode::Replace,
        )))
        .expect("valid layer");
    // Travel: an additive offset on the driven global controller, straight ahead at the
    // planted feet's ground speed, so they stay put while the body moves over them.
    let travel = ground_speed_travel(&mut session, frames as usize + 1);
    let path = esk_core::performance::RecordedPath { start_frame: 0.0, positions: travel };
    session
        .execute(Command::LayerAdd(Layer::new(
            "move",
            spine,
            LayerSource::Path(path),
            LayerMode::Additive,
        )))
        .expect("valid layer");
    let project = session.project().clone();
    (session.character().clone(), project)
}

/// The forward offset per frame that cancels the planted feet's sliding: at each frame the
/// lower diagonal pair of feet is the one on the ground; the body moves forward by as much as
/// those feet move back in world while the body stands still.
fn ground_speed_travel(session: &mut Session, frames: usize) -> Vec<DVec3> {
    let setup = session.project().setup.clone();
    let feet: Vec<usize> = ["l_front_leg_ik", "r_rear_leg_ik", "r_front_leg_ik", "l_rear_leg_ik"]
        .iter()
        .map(|name| {
            let id = setup.manipulator_by_name(name).expect("iguana leg");
            match setup.manipulator(id).expect("exists").kind {
                esk_core::ManipulatorKind::Ik(ik) => ik.end.index(),
                _ => unreachable!("legs are IK handles"),
            }
        })
        .collect();
    let at = |session: &mut Session, frame: usize| -> Vec<DVec3> {
        let model = &session.evaluate_at(frame as f64).model_from_joint;
        feet.iter().map(|&j| model[j].translation).collect()
    };
    let mut offset = DVec3::ZERO;
    let mut path = Vec::with_capacity(frames);
    let mut previous = at(session, 0);
    path.push(offset);
    for frame in 1..frames {
        let now = at(session, frame);
        let pair_height = |pair: usize| now[2 * pair].y + now[2 * pair + 1].y;
        let planted = if pair_height(0) <= pair_height(1) { 0 } else { 1 };
        let back =
            (0..2).map(|k| previous[2 * planted + k].z - now[2 * planted + k].z).sum::<f64>() / 2.0;
        offset.z += back.max(0.0);
        path.push(offset);
        previous = now;
    }
    path
}

/// Distance ahead of the Spine markers of the travel marker, metres (any distance gives the
/// same affine map; this one keeps it near the others).
const TRAVEL_MARKER_M: f64 = 0.2;

fn add_travel_marker(character: &Character, setup: &mut Setup) {
    let spine = setup.set_by_name("Spine").expect("iguana Spine set");
    let set = setup.set(spine).expect("exists");
    let centre = set.markers.iter().map(|m| m.position).sum::<DVec3>() / set.markers.len() as f64;
    let esk_core::SetKind::Individual { manipulators } = &set.kind else {
        unreachable!("Spine is an individual set")
    };
    let pose: Vec<ManipulatorValue> = manipulators
        .iter()
        .map(|id| {
            let m = setup.manipulator(*id).expect("exists");
            let mut value = m.rest_value(&character.skeleton, &character.rest_model);
            if m.name == "pelvis" {
                value.translation += DVec3::Z * TRAVEL_MARKER_M;
            }
            value
        })
        .collect();
    let marker = Marker {
        position: centre + DVec3::Z * TRAVEL_MARKER_M,
        outputs: MarkerOutputs::Pose(pose),
    };
    setup.marker_add(spine, marker).expect("a valid marker");
}
