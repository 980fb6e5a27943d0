//! The two small demos: a swimming fish (two sets) and a dancing mouse (three sets), each a
//! short take performed through the recorder.

use std::f64::consts::TAU;

use glam::{DQuat, DVec3};

use crate::Creature;
use crate::demos::{builtin_source, perform};
use esk_core::Character;
use esk_core::ManipulatorValue;
use esk_core::performance::{Smoothing, Timeline};
use esk_core::project::Project;
use esk_core::session::Session;
use esk_core::{Marker, MarkerOutputs, SetId, Setup};

/// Adds `creature`'s default manipulators to a fresh setup.
fn setup_of(character: &Character, creature: Creature) -> Setup {
    let mut setup = Setup::new();
    for m in creature.build().manipulators {
        setup.manipulator_add(&character.skeleton, m).expect("built-in manipulators");
    }
    setup
}

/// Registers one marker per `(position, poses)`, poses given as a rotation per manipulator
/// applied to its rest value (and a translation offset).
fn markers(
    character: &Character,
    setup: &mut Setup,
    set: SetId,
    entries: &[(DVec3, Vec<(DVec3, DQuat)>)],
) {
    let esk_core::SetKind::Individual { manipulators } = setup.set(set).expect("set").kind.clone()
    else {
        unreachable!("individual set")
    };
    for (position, poses) in entries {
        let pose = manipulators
            .iter()
            .zip(poses)
            .map(|(id, (offset, rotation))| {
                let rest = setup
                    .manipulator(*id)
                    .expect("exists")
                    .rest_value(&character.skeleton, &character.rest_model);
                ManipulatorValue {
                    translation: rest.translation + *offset,
                    rotation: *rotation * rest.rotation,
                }
            })
            .collect();
        setup
            .marker_add(set, Marker { position: *position, outputs: MarkerOutputs::Pose(pose) })
            .expect("valid marker");
    }
}

fn session_on(creature: Creature, setup: Setup, character: Character, frames: u32) -> Session {
    let timeline = Timeline { fps: 30, frames, ..Timeline::default() };
    let project = Project::new(builtin_source(creature), setup, timeline).expect("30 fps");
    Session::new(project, character).expect("demo setup compiles")
}

/// The fish: a tail set (the tail IK target sweeping side to side) and a body set (yaw and
/// pectoral fins), one take each, 4 s.
pub(crate) fn swimming_fish() -> (Character, Project) {
    let character = Creature::Fish.build().character;
    let mut setup = setup_of(&character, Creature::Fish);
    let id = |setup: &Setup, n: &str| setup.manipulator_by_name(n).expect(n);
    let tail_centre = DVec3::new(0.0, 0.0, -0.35);
    let tail = setup
        .set_add_individual(&character, "Tail", vec![id(&setup, "tail_ik")], tail_centre)
        .expect("set");
    let side = |x: f64, yaw: f64| {
        (DVec3::new(x, 0.0, -0.03 * x.abs() / 0.12), DQuat::from_rotation_y(yaw))
    };
    markers(
        &character,
        &mut setup,
        tail,
        &[
            (tail_centre, vec![side(0.0, 0.0)]),
            (tail_centre + DVec3::X * 0.1, vec![side(0.12, 0.9)]),
            (tail_centre - DVec3::X * 0.1, vec![side(-0.12, -0.9)]),
        ],
    );
    let body_centre = DVec3::new(0.0, 0.08, 0.15);
    let fins = ["body", "l_pectoral_fin", "r_pectoral_fin"].map(|n| id(&setup, n)).to_vec();
    let body = setup.set_add_individual(&character, "Body", fins, body_centre).expect("set");
    let fin = |angle: f64| (DVec3::ZERO, DQuat::from_rotation_z(angle));
    markers(
        &character,
        &mut setup,
        body,
        &[
            (body_centre, vec![fin(0.0), fin(0.0), fin(0.0)]),
            (
                body_centre + DVec3::X * 0.05,
                vec![(DVec3::ZERO, DQuat::from_rotation_y(-0.15)), fin(0.5), fin(-0.2)],
            ),
            (
                body_centre - DVec3::X * 0.05,
                vec![(DVec3::ZERO, DQuat::from_rotation_y(0.15)), fin(0.2), fin(-0.5)],
            ),
        ],
    );
    let frames = 120;
    let mut session = session_on(Creature::Fish, setup, character, frames);
    let smooth = Smoothing::Gaussian { sigma_frames: 1.0 };
    perform(&mut session, tail, "beat", frames - 1, smooth, move |t| {
        tail_centre + DVec3::X * 0.1 * (TAU * t / 0.8).sin()
    });
    perform(&mut session, body, "steer", frames - 1, smooth, move |t| {
        body_centre + DVec3::X * 0.05 * (TAU * t / 0.8 + 2.0).sin()
    });
    let project = session.project().clone();
    (session.character().clone(), project)
}

/// The mouse: legs (IK), arms (IK) and head sets, a bouncing dance, 3 s.
pub(crate) fn dancing_mouse() -> (Character, Project) {
    let character = Creature::Mouse.build().character;
    let mut setup = setup_of(&character, Creature::Mouse);
    let names: Vec<String> = setup.manipulators().map(|(_, m)| m.name.clone()).collect();
    let pick = |setup: &Setup, keyword: &str| -> Vec<esk_core::ManipulatorId> {
        names
            .iter()
            .filter(|n| n.contains(keyword) && n.ends_with("_ik"))
            .map(|n| setup.manipulator_by_name(n).expect("listed"))
            .collect()
    };
    let legs_centre = DVec3::new(0.0, -0.1, 0.15);
    let legs = setup
        .set_add_individual(&character, "Legs", pick(&setup, "leg"), legs_centre)
        .expect("set");
    let step = |l: f64, r: f64| {
        vec![
            (DVec3::new(0.0, l, 0.01), DQuat::IDENTITY),
            (DVec3::new(0.0, r, 0.01), DQuat::IDENTITY),
        ]
    };
    markers(
        &character,
        &mut setup,
        legs,
        &[
            (legs_centre, step(0.0, 0.0)),
            (legs_centre + DVec3::X * 0.04, step(0.05, 0.0)),
            (legs_centre - DVec3::X * 0.04, step(0.0, 0.05)),
        ],
    );
    let arms_centre = DVec3::new(0.0, 0.05, 0.15);
    let arms = setup
        .set_add_individual(&character, "Arms", pick(&setup, "arm"), arms_centre)
        .expect("set");
    let wave = |up: f64| {
        vec![
            (DVec3::new(0.0, up, 0.03), DQuat::IDENTITY),
            (DVec3::new(0.0, -up, 0.03), DQuat::IDENTITY),
        ]
    };
    markers(
        &character,
        &mut setup,
        arms,
        &[
            (arms_centre, wave(0.0)),
            (arms_centre + DVec3::Y * 0.04, wave(0.06)),
            (arms_centre - DVec3::Y * 0.04, wave(-0.06)),
        ],
    );
    let head_centre = DVec3::new(0.0, 0.04, 0.08);
    let head_ids = vec![setup.manipulator_by_name("head").expect("head")];
    let head = setup.set_add_individual(&character, "Head", head_ids, head_centre).expect("set");
    let tilt = |z: f64| vec![(DVec3::ZERO, DQuat::from_rotation_z(z))];
    markers(
        &character,
        &mut setup,
        head,
        &[
            (head_centre, tilt(0.0)),
            (head_centre + DVec3::X * 0.03, tilt(0.35)),
            (head_centre - DVec3::X * 0.03, tilt(-0.35)),
        ],
    );
    let frames = 90;
    let mut session = session_on(Creature::Mouse, setup, character, frames);
    let beat = 0.5;
    let smooth = Smoothing::None;
    perform(&mut session, legs, "steps", frames - 1, smooth, move |t| {
        legs_centre + DVec3::X * 0.04 * (TAU * t / (2.0 * beat)).sin()
    });
    perform(&mut session, arms, "waves", frames - 1, smooth, move |t| {
        arms_centre + DVec3::Y * 0.04 * (TAU * t / beat).sin()
    });
    perform(&mut session, head, "sway", frames - 1, smooth, move |t| {
        head_centre + DVec3::X * 0.03 * (TAU * t / (2.0 * beat) + 1.0).sin()
    });
    let project = session.project().clone();
    (session.character().clone(), project)
}
