//! The paper's running man (Table 1): a 25-frame cyclic run on the built-in humanoid made
//! from controller keys only — four sets (legs, arms, spine, head) and a synchronizing "Run"
//! set — and its exaggerated variant, which edits keys and no spatial keyframe.

use glam::{DQuat, DVec3};

use crate::Creature;
use crate::demos::builtin_source;
use crate::rig::Rig;
use esk_core::Character;
use esk_core::history::Command;
use esk_core::keys::{ControllerKey, Interpolation, KeyCurve};
use esk_core::performance::{Layer, LayerId, LayerMode, LayerSource, Timeline};
use esk_core::project::Project;
use esk_core::session::Session;

use esk_core::{MarkerOutputs, SetId, Setup};

/// Frames per running cycle.
pub const RUN_CYCLE_FRAMES: f64 = 25.0;
/// How much the exaggerated run scales the keys about their centroid.
pub const EXAGGERATION: f64 = 1.5;

/// Run phase `k` of 4 on a circle about `centre` in the YZ plane.
fn on_circle(centre: DVec3, radius: f64, k: usize) -> DVec3 {
    let angle = std::f64::consts::TAU * k as f64 / 4.0;
    centre + radius * DVec3::new(0.0, angle.sin(), angle.cos())
}

/// A foot at run phase 0 contact, 1 mid-stance, 2 toe-off, 3 swing (offsets from rest, metres,
/// in the hips frame; the foot's pitch in radians).
const FOOT: [([f64; 3], f64); 4] = [
    ([0.0, 0.07, 0.22], -0.25),
    ([0.0, 0.10, 0.0], 0.0),
    ([0.0, 0.08, -0.26], 0.6),
    ([0.0, 0.36, -0.02], 0.9),
];
/// A hand at phase 0 forward, 1 mid, 2 back, 3 mid (from where the arm hangs bent).
const HAND: [[f64; 3]; 4] =
    [[0.0, 0.14, 0.24], [0.0, 0.04, 0.02], [0.0, 0.02, -0.2], [0.0, 0.04, 0.02]];

fn build_setup(character: &Character) -> (Setup, [SetId; 5]) {
    let built = Creature::Humanoid.build();
    let mut rig = Rig { character, setup: Setup::new() };
    for m in built.manipulators {
        rig.setup.manipulator_add(&character.skeleton, m).expect("built-in manipulators");
    }
    // Legs: left at phase k, right half a cycle later.
    let legs_centre = DVec3::new(0.0, -0.35, 0.45);
    let legs = rig.set("Legs", &["l_leg_ik", "r_leg_ik"], legs_centre);
    for k in 0..4 {
        let pose = ["l_leg_ik", "r_leg_ik"]
            .iter()
            .zip([k, (k + 2) % 4])
            .map(|(handle, phase)| {
                let (offset, pitch) = FOOT[phase];
                rig.target(handle, DVec3::from(offset), DQuat::from_rotation_x(pitch))
            })
            .collect();
        rig.marker(legs, on_circle(legs_centre, 0.12, k), MarkerOutputs::Pose(pose));
    }
    // Arms swing against the legs, hanging bent rather than in the rest T-pose.
    let arms_centre = DVec3::new(0.0, 0.1, 0.45);
    let arms = rig.set("Arms", &["l_arm_ik", "r_arm_ik"], arms_centre);
    for k in 0..4 {
        let pose = [("l_arm_ik", 1.0), ("r_arm_ik", -1.0)]
            .iter()
            .zip([(k + 2) % 4, k])
            .map(|((handle, side), phase)| {
                let rest = rig.rest(handle).translation;
                // From the T-pose hand to a hand beside the hip, elbow bent forward.
                let hanging = DVec3::new(side * 0.22, 0.08, 0.12) - rest;
                rig.target(handle, hanging + DVec3::from(HAND[phase]), DQuat::IDENTITY)
            })
            .collect();
        rig.marker(arms, on_circle(arms_centre, 0.12, k), MarkerOutputs::Pose(pose));
    }
    // Spine (the global set: it holds the hips): bob low at mid-stance, hips and chest twist
    // against each other, a constant forward lean.
    let spine_centre = DVec3::new(0.0, 1.2, 0.5);
    let spine = rig.set("Spine", &["hips", "spine", "chest"], spine_centre);
    for k in 0..4 {
        let bob = [0.0, -0.05, 0.0, -0.05][k];
        let twist = [0.18, 0.0, -0.18, 0.0][k];
        let mut hips = rig.turned("hips", DQuat::from_rotation_y(twist));
        hips.translation.y += bob;
        let pose = vec![
            hips,
            rig.turned("spine", DQuat::from_rotation_x(0.12)),
            rig.turned(
                "chest",
                DQuat::from_rotation_y(-1.6 * twist) * DQuat::from_rotation_x(0.08),
            ),
        ];
        rig.marker(spine, on_circle(spine_centre, 0.12, k), MarkerOutputs::Pose(pose));
    }
    // Head: neutral, nodding down and up; the head controller is performed by keys.
    let head_centre = DVec3::new(0.0, 0.1, 0.15);
    let head = rig.set("Head", &["head"], head_centre);
    for (offset, pitch) in [(0.0, 0.0), (-0.05, 0.25), (0.05, -0.2)] {
        let pose = vec![rig.turned("head", DQuat::from_rotation_x(pitch))];
        rig.marker(head, head_centre + DVec3::Y * offset, MarkerOutputs::Pose(pose));
    }
    // Run: one controller for legs, arms and spine, its markers the four phases.
    let run_centre = DVec3::new(0.0, 1.0, 0.8);
    let run = rig
        .setup
        .set_add_synchronizing(character, "Run", vec![legs, arms, spine], run_centre)
        .expect("valid set");
    let positions = |set: SetId, rig: &Rig<'_>| -> Vec<DVec3> {
        rig.setup.set(set).expect("exists").markers.iter().map(|m| m.position).collect()
    };
    let (l, a, s) = (positions(legs, &rig), positions(arms, &rig), positions(spine, &rig));
    for k in 0..4 {
        let outputs = MarkerOutputs::Controllers(vec![l[k], a[k], s[k]]);
        rig.marker(run, on_circle(run_centre, 0.15, k), outputs);
    }
    (rig.setup, [legs, arms, spine, head, run])
}

/// The running man; `exaggerated` edits only keys (Table 1). Returns the character and the
/// project; the exaggerated project's history is not kept, but [`exaggerate`] is the edit.
pub(crate) fn running_man(exaggerated: bool) -> (Character, Project) {
    let character = Creature::Humanoid.build().character;
    let (setup, [_, arms, _, head, run]) = build_setup(&character);
    let timeline =
        Timeline { fps: 25, frames: RUN_CYCLE_FRAMES as u32, loop_range: None, cyclic: true };
    let project = Project::new(builtin_source(Creature::Humanoid), setup.clone(), timeline)
        .expect("25 fps is a project rate");
    let mut session = Session::new(project, character).expect("the run setup compiles");
    let markers = |set: SetId| -> Vec<DVec3> {
        setup.set(set).expect("exists").markers.iter().map(|m| m.position).collect()
    };
    let quarter = RUN_CYCLE_FRAMES / 4.0;
    let cyclic = |keys: Vec<ControllerKey>| {
        LayerSource::Keys(KeyCurve::new(keys, Interpolation::CatmullRom).cyclic(RUN_CYCLE_FRAMES))
    };
    // Run: through its four phase markers, 4 keys.
    let run_keys = markers(run)
        .iter()
        .enumerate()
        .map(|(k, p)| ControllerKey::new(k as f64 * quarter, *p))
        .collect();
    session
        .execute(Command::LayerAdd(Layer::new("run", run, cyclic(run_keys), LayerMode::Replace)))
        .expect("valid");
    // Head: nods down at each mid-stance (twice a cycle), 4 keys.
    let h = markers(head);
    let head_keys = [h[0], h[0].lerp(h[1], 0.6), h[0], h[0].lerp(h[1], 0.6)]
        .iter()
        .enumerate()
        .map(|(k, p)| ControllerKey::new(k as f64 * quarter, *p))
        .collect();
    session
        .execute(Command::LayerAdd(Layer::new("nod", head, cyclic(head_keys), LayerMode::Replace)))
        .expect("valid");
    // Arms: an additive offset on the driven arms controller lifting the swing at the front, 4
    // keys.
    let arm_keys = [DVec3::ZERO, DVec3::Y * 0.02, DVec3::ZERO, DVec3::Y * -0.01]
        .iter()
        .enumerate()
        .map(|(k, p)| ControllerKey::new(k as f64 * quarter, *p))
        .collect();
    session
        .execute(Command::LayerAdd(Layer::new(
            "arm lift",
            arms,
            cyclic(arm_keys),
            LayerMode::Additive,
        )))
        .expect("valid");
    if exaggerated {
        for command in exaggerate(session.project()) {
            session.execute(command).expect("key edits apply");
        }
    }
    let project = session.project().clone();
    (session.character().clone(), project)
}

/// The exaggeration as key edits: every key of the Run and Head layers scaled by
/// [`EXAGGERATION`] about its layer's key centroid. No marker changes.
pub fn exaggerate(project: &Project) -> Vec<Command> {
    let mut commands = Vec::new();
    for (id, layer) in project.performance.layers() {
        let name = project.setup.set(layer.controller).map_or("", |s| s.controller_name.as_str());
        let LayerSource::Keys(curve) = &layer.source else { continue };
        if name != "Run" && name != "Head" {
            continue;
        }
        let centroid =
            curve.keys.iter().map(|k| k.position).sum::<DVec3>() / curve.keys.len() as f64;
        for (index, key) in curve.keys.iter().enumerate() {
            let position = centroid + (key.position - centroid) * EXAGGERATION;
            commands.push(Command::KeyMove {
                layer: LayerId(id.0),
                index,
                key: ControllerKey { position, ..*key },
            });
        }
    }
    commands
}
