//! The iguana and the paper's crawling setup (Table 3): 8 sets (2 synchronizing), 30 spatial
//! keyframes, 13 manipulators, top controllers Crawling, Head, Mouth and Tail.

use std::f64::consts::TAU;

use esk_rig::Skeleton;
use glam::{DQuat, DVec3};

use crate::{Bones, Creature, joint, joints, planted_pair};
use esk_core::Character;
use esk_core::{Manipulator, ManipulatorId, ManipulatorValue};
use esk_core::{Marker, MarkerOutputs, SetId, Setup};

/// Names of the four top controllers of the crawling setup, in the paper's order.
pub const IGUANA_TOP_CONTROLLERS: [&str; 4] = ["Crawling", "Head", "Mouth", "Tail"];

const SPINE: [&str; 4] = ["spine1", "spine2", "spine3", "spine4"];
const TAIL: [&str; 7] = ["tail1", "tail2", "tail3", "tail4", "tail5", "tail6", "tail7"];

pub(crate) fn skeleton() -> Skeleton {
    let mut b = Bones::new("pelvis", [0.0, 0.13, 0.0]);
    b.chain(&SPINE, "pelvis", &[[0.0, 0.0, 0.08]; 4]);
    b.chain(&["neck", "head"], "spine4", &[[0.0, 0.01, 0.07], [0.0, 0.015, 0.05]]);
    b.add("jaw", "head", [0.0, -0.015, 0.01]);
    b.add("dewlap", "head", [0.0, -0.025, 0.0]);
    b.chain(
        &TAIL,
        "pelvis",
        &[
            [0.0, -0.01, -0.06],
            [0.0, -0.02, -0.09],
            [0.0, -0.02, -0.09],
            [0.0, -0.02, -0.09],
            [0.0, -0.015, -0.09],
            [0.0, -0.01, -0.09],
            [0.0, -0.005, -0.09],
        ],
    );
    // Legs splay sideways from the body, then drop to the ground: a bent two-bone chain each.
    b.limbs(
        &["thigh", "shin", "foot", "toe"],
        "pelvis",
        &[[0.05, -0.01, -0.01], [0.09, -0.02, 0.0], [0.0, -0.085, 0.03], [0.0, -0.015, 0.04]],
    );
    b.limbs(
        &["upperarm", "forearm", "hand", "finger"],
        "spine4",
        &[[0.045, -0.01, 0.0], [0.08, -0.015, 0.0], [0.0, -0.09, 0.02], [0.01, -0.015, 0.035]],
    );
    b.build()
}

/// The 13 manipulators of Table 3: pelvis and four spine joints, four leg IK handles, head,
/// jaw, dewlap and a tail IK handle. The leg targets are measured along model axes from the
/// pelvis: they follow its position but not its turn, so a planted foot stays put while the
/// pelvis yaws with the gait (in the pelvis's own axes the feet slid sideways 0.14 m/s).
pub(crate) fn manipulators(s: &Skeleton) -> Vec<Manipulator> {
    let mut m = joints(s, &["pelvis"]);
    m.extend(joints(s, &SPINE));
    m.extend(planted_pair(s, "front_leg", "upperarm", "hand"));
    m.extend(planted_pair(s, "rear_leg", "thigh", "foot"));
    m.extend(joints(s, &["head", "jaw", "dewlap"]));
    m.push(Manipulator::ik(s, "tail_ik", joint(s, "tail1"), joint(s, TAIL[6])));
    m
}

/// Builds the iguana and its crawling setup.
pub fn iguana_setup() -> (Character, Setup) {
    let builtin = Creature::Iguana.build();
    let character = builtin.character;
    let mut setup = Setup::new();
    for m in builtin.manipulators {
        setup.manipulator_add(&character.skeleton, m).expect("built-in manipulators are valid");
    }
    let mut build = SetupBuilder { character: &character, setup: &mut setup };
    build.sets();
    (character, setup)
}

struct SetupBuilder<'a> {
    character: &'a Character,
    setup: &'a mut Setup,
}

/// Foot phases of the gait cycle: planted forward, mid-stance, planted back, swing.
const STRIDE_M: f64 = 0.055;
const LIFT_M: f64 = 0.045;

impl SetupBuilder<'_> {
    fn id(&self, name: &str) -> ManipulatorId {
        self.setup.manipulator_by_name(name).unwrap_or_else(|| panic!("manipulator {name}"))
    }

    fn rest(&self, name: &str) -> ManipulatorValue {
        let m = self.setup.manipulator(self.id(name)).expect("exists");
        m.rest_value(&self.character.skeleton, &self.character.rest_model)
    }

    /// A foot's pose at gait phase 0–3 (forward, mid, back, swing).
    fn foot(&self, handle: &str, phase: usize) -> ManipulatorValue {
        let rest = self.rest(handle);
        let (offset, pitch) = match phase % 4 {
            0 => (DVec3::new(0.0, 0.0, STRIDE_M), 0.0),
            1 => (DVec3::ZERO, 0.0),
            2 => (DVec3::new(0.0, 0.0, -STRIDE_M), 0.15),
            _ => (DVec3::new(0.0, LIFT_M, 0.0), 0.35),
        };
        ManipulatorValue {
            translation: rest.translation + offset,
            rotation: DQuat::from_rotation_x(pitch) * rest.rotation,
        }
    }

    fn rotated(&self, name: &str, rotation: DQuat) -> ManipulatorValue {
        let rest = self.rest(name);
        ManipulatorValue { translation: rest.translation, rotation: rotation * rest.rotation }
    }

    fn individual(&mut self, name: &str, manipulators: &[&str], controller: DVec3) -> SetId {
        let ids = manipulators.iter().map(|m| self.id(m)).collect();
        self.setup.set_add_individual(self.character, name, ids, controller).expect("valid set")
    }

    fn marker(&mut self, set: SetId, position: DVec3, outputs: MarkerOutputs) {
        self.setup.marker_add(set, Marker { position, outputs }).expect("valid marker");
    }

    fn sets(&mut self) {
        let (left, right) = self.legs();
        let spine = self.spine();
        let legs = self.setup_sync(
            "Left & right legs",
            &[left, right],
            DVec3::new(0.0, 0.3, -0.05),
            |i, c| vec![c[0][i], c[1][i]],
        );
        let spine_positions = self.marker_positions(spine);
        let legs_positions = self.marker_positions(legs);
        let crawl_centre = DVec3::new(0.0, 0.6, 0.0);
        let crawling = self
            .setup
            .set_add_synchronizing(
                self.character,
                "Spine & legs",
                vec![spine, legs],
                circle(crawl_centre, 0.08, 0),
            )
            .expect("valid set");
        self.setup.controller_rename(crawling, "Crawling").expect("exists");
        let mid = (spine_positions[0] + spine_positions[1]) / 2.0;
        for i in 0..4 {
            // The spine bends one way, straightens, bends the other way: in phase with the gait.
            let bend = [spine_positions[0], mid, spine_positions[1], mid][i];
            let outputs = MarkerOutputs::Controllers(vec![bend, legs_positions[i]]);
            self.marker(crawling, circle(crawl_centre, 0.08, i), outputs);
        }
        self.head();
        self.mouth();
        self.tail();
    }

    fn marker_positions(&self, set: SetId) -> Vec<DVec3> {
        self.setup.set(set).expect("exists").markers.iter().map(|m| m.position).collect()
    }

    /// A synchronizing set whose marker i stores `outputs(i, child marker positions)`.
    fn setup_sync(
        &mut self,
        name: &str,
        children: &[SetId],
        centre: DVec3,
        outputs: impl Fn(usize, &[Vec<DVec3>]) -> Vec<DVec3>,
    ) -> SetId {
        let child_markers: Vec<Vec<DVec3>> =
            children.iter().map(|c| self.marker_positions(*c)).collect();
        let set = self
            .setup
            .set_add_synchronizing(self.character, name, children.to_vec(), circle(centre, 0.06, 0))
            .expect("valid set");
        for i in 0..4 {
            self.marker(
                set,
                circle(centre, 0.06, i),
                MarkerOutputs::Controllers(outputs(i, &child_markers)),
            );
        }
        set
    }

    /// Left and right legs: four gait phases each, diagonal pairs in phase.
    fn legs(&mut self) -> (SetId, SetId) {
        let sides = [
            ("Left legs", ["l_front_leg_ik", "l_rear_leg_ik"], [0, 2], 1.0),
            ("Right legs", ["r_front_leg_ik", "r_rear_leg_ik"], [2, 0], -1.0),
        ];
        let ids = sides.map(|(name, handles, phase_shift, side)| {
            let centre = DVec3::new(side * 0.3, 0.1, 0.1);
            let set = self.individual(name, &handles, circle(centre, 0.05, 0));
            for i in 0..4 {
                let pose = vec![
                    self.foot(handles[0], i + phase_shift[0]),
                    self.foot(handles[1], i + phase_shift[1]),
                ];
                self.marker(set, circle(centre, 0.05, i), MarkerOutputs::Pose(pose));
            }
            set
        });
        (ids[0], ids[1])
    }

    /// The global set: pelvis (translation and rotation) and four spine joints, bent left and
    /// right.
    fn spine(&mut self) -> SetId {
        let mut names = vec!["pelvis"];
        names.extend(SPINE);
        let set = self.individual("Spine", &names, DVec3::new(0.0, 0.45, 0.15));
        for (side, x) in [(1.0, -0.12), (-1.0, 0.12)] {
            let mut pose = vec![self.rotated("pelvis", DQuat::from_rotation_y(side * 0.12))];
            for (bend, name) in [0.08, 0.1, 0.08, 0.05].iter().zip(SPINE) {
                pose.push(self.rotated(name, DQuat::from_rotation_y(-side * bend)));
            }
            self.marker(set, DVec3::new(x, 0.45, 0.15), MarkerOutputs::Pose(pose));
        }
        set
    }

    fn head(&mut self) {
        let centre = DVec3::new(0.0, 0.06, 0.2);
        let set = self.individual("Head", &["head"], centre);
        let looks = [
            (DVec3::ZERO, DQuat::IDENTITY),
            (DVec3::X * 0.05, DQuat::from_rotation_y(0.5)),
            (DVec3::X * -0.05, DQuat::from_rotation_y(-0.5)),
            (DVec3::Y * 0.05, DQuat::from_rotation_x(-0.35)),
            (DVec3::Y * -0.05, DQuat::from_rotation_x(0.3)),
        ];
        for (offset, rotation) in looks {
            let pose = vec![self.rotated("head", rotation)];
            self.marker(set, centre + offset, MarkerOutputs::Pose(pose));
        }
    }

    fn mouth(&mut self) {
        let closed = DVec3::new(0.0, -0.04, 0.1);
        let set = self.individual("Mouth", &["jaw", "dewlap"], closed);
        let open = [
            self.rotated("jaw", DQuat::from_rotation_x(0.45)),
            self.rotated("dewlap", DQuat::from_rotation_x(0.6)),
        ];
        self.marker(set, closed, MarkerOutputs::Pose(vec![self.rest("jaw"), self.rest("dewlap")]));
        self.marker(set, closed - DVec3::Y * 0.06, MarkerOutputs::Pose(open.to_vec()));
    }

    fn tail(&mut self) {
        let rest = self.rest("tail_ik");
        let centre = rest.translation + DVec3::new(0.0, 0.15, 0.0);
        let set = self.individual("Tail", &["tail_ik"], centre);
        let curls = [
            (DVec3::ZERO, DVec3::ZERO),
            (DVec3::X * 0.1, DVec3::new(0.3, 0.0, 0.1)),
            (DVec3::X * -0.1, DVec3::new(-0.3, 0.0, 0.1)),
            (DVec3::Y * 0.08, DVec3::new(0.0, 0.22, 0.08)),
            (DVec3::Y * -0.08, DVec3::new(0.0, -0.03, 0.02)),
        ];
        for (offset, tip) in curls {
            let pose = vec![ManipulatorValue {
                translation: rest.translation + tip,
                rotation: rest.rotation,
            }];
            self.marker(set, centre + offset, MarkerOutputs::Pose(pose));
        }
    }
}

/// Point `i` of four on a circle in the set frame's y–z plane (side view: forward and up).
fn circle(centre: DVec3, radius: f64, i: usize) -> DVec3 {
    let angle = TAU * i as f64 / 4.0;
    centre + radius * DVec3::new(0.0, angle.sin(), angle.cos())
}

/// The iguana's tail as a curve manipulator instead of the tail IK handle (issue #21): the
/// chain tail1…tail7 along a cubic curve through four control points in the root's frame, and
/// the Tail set rebuilt over them. Each Tail marker registers the control points fitted (least
/// squares) to the tail the IK handle gave at that marker, so the two setups aim at the same
/// poses and differ in how the tail bends between its ends.
pub fn curve_tail(character: &Character, setup: &mut Setup) {
    let skeleton = &character.skeleton;
    let tail = setup.set_by_controller("Tail").expect("the iguana's tail set");
    let (controller, positions): (DVec3, Vec<DVec3>) = {
        let set = setup.set(tail).expect("exists");
        (set.controller, set.markers.iter().map(|m| m.position).collect())
    };
    let handle = setup.manipulator_by_name("tail_ik").expect("the tail IK handle");
    let space = match setup.manipulator(handle).expect("exists").kind {
        esk_core::ManipulatorKind::Ik(ik) => ik.space,
        _ => unreachable!("tail_ik is an IK handle"),
    };
    let chain = skeleton.chain(joint(skeleton, "tail1"), joint(skeleton, TAIL[6])).expect("chain");
    // The tail the IK handle gives at each marker, everything else at rest.
    let evaluator = esk_core::Evaluator::new(character, setup).expect("the iguana compiles");
    let slot = evaluator.slot(tail).expect("tail slot");
    let mut buffers = evaluator.buffers();
    let posed: Vec<(Vec<DVec3>, glam::DAffine3)> = positions
        .iter()
        .map(|p| {
            let mut input = evaluator.rest_input();
            input[slot] = *p;
            evaluator.evaluate(&input, &mut buffers);
            let model = &buffers.model_from_joint;
            let joints = chain.iter().map(|j| model[j.index()].translation).collect();
            let frame = esk_core::locator_frame(
                space.map(|s| &model[s.index()]),
                esk_core::SpaceAxes::Joint,
            );
            (joints, frame)
        })
        .collect();
    setup.set_remove(tail).expect("the tail set goes");
    setup.manipulator_remove(handle).expect("and its handle");
    let frame = (space, esk_core::SpaceAxes::Joint);
    let manipulators = esk_core::spline::curve_manipulators(
        setup,
        character,
        "tail_curve",
        (chain[0], chain[chain.len() - 1]),
        TAIL_CURVE_POINTS,
        frame,
    )
    .expect("a valid curve");
    let ids: Vec<ManipulatorId> = manipulators
        .into_iter()
        .map(|m| setup.manipulator_add(skeleton, m).expect("the curve and its points"))
        .collect();
    let set = setup.set_add_individual(character, "Tail", ids, controller).expect("the tail set");
    for (position, (joints, frame)) in positions.iter().zip(&posed) {
        let mut pose: Vec<ManipulatorValue> =
            esk_core::spline::fit_control_points(joints, TAIL_CURVE_POINTS)
                .into_iter()
                .map(|p| ManipulatorValue {
                    translation: frame.inverse().transform_point3(p),
                    rotation: DQuat::IDENTITY,
                })
                .collect();
        // No roll: the IK tail did not twist.
        pose.push(ManipulatorValue { translation: DVec3::ZERO, rotation: DQuat::IDENTITY });
        let marker = Marker { position: *position, outputs: MarkerOutputs::Pose(pose) };
        setup.marker_add(set, marker).expect("a tail marker");
    }
}

/// Control points of the iguana's curve tail (the default).
pub const TAIL_CURVE_POINTS: usize = 4;
