//! The built-in creatures of the paper's examples, generated deterministically in code: a
//! humanoid, an iguana, a fish and a mouse, each with default manipulators. Y is up, the
//! creature faces +Z, units are metres.

#![warn(missing_docs)]

pub mod demos;
mod fish;
mod humanoid;
mod iguana;
pub mod mesh;
mod mouse;
mod rig;
pub mod running;
mod script;
mod small;
pub mod story;

use esk_rig::{Skeleton, SkeletonBuilder, Transform};
use glam::DVec3;

use esk_core::Character;
use esk_core::Manipulator;

pub use demos::Demo;
pub use iguana::{IGUANA_TOP_CONTROLLERS, TAIL_CURVE_POINTS, curve_tail, iguana_setup};
pub use script::{GAIT_PERIOD_S, IguanaScript, closed_catmull_rom};

/// Bumped whenever a generator's output changes, so projects can tell (DESIGN §7).
pub const GENERATOR_VERSION: u32 = 1;

/// A built-in creature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Creature {
    /// A 1.8 m humanoid: the paper's running man.
    Humanoid,
    /// The paper's crawling iguana: four legs, a spine, a long tail.
    Iguana,
    /// A 0.45 m fish: the paper's swimming example.
    Fish,
    /// A 0.6 m cartoon mouse on two legs: the paper's dancing example.
    Mouse,
}

impl Creature {
    /// Every built-in creature.
    pub const ALL: [Self; 4] = [Self::Humanoid, Self::Iguana, Self::Fish, Self::Mouse];

    /// The body's colour, sRGB bytes (the studio draws it, exports carry it as a material).
    pub fn colour(self) -> [u8; 3] {
        match self {
            Self::Iguana => [112, 168, 78],
            Self::Fish => [222, 150, 64],
            Self::Mouse => [176, 160, 150],
            Self::Humanoid => [200, 160, 130],
        }
    }

    /// The name used on the command line and in projects.
    pub fn name(self) -> &'static str {
        match self {
            Self::Humanoid => "humanoid",
            Self::Iguana => "iguana",
            Self::Fish => "fish",
            Self::Mouse => "mouse",
        }
    }

    /// The creature called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The character and its default manipulators.
    pub fn build(self) -> Builtin {
        let (skeleton, manipulators): (Skeleton, fn(&Skeleton) -> Vec<Manipulator>) = match self {
            Self::Humanoid => (humanoid::skeleton(), humanoid::manipulators),
            Self::Iguana => (iguana::skeleton(), iguana::manipulators),
            Self::Fish => (fish::skeleton(), fish::manipulators),
            Self::Mouse => (mouse::skeleton(), mouse::manipulators),
        };
        let manipulators = manipulators(&skeleton);
        Builtin { character: Character::new(self.name(), skeleton), manipulators }
    }
}

/// A built-in character with the manipulators an animator would start from.
#[derive(Debug, Clone)]
pub struct Builtin {
    /// The skeleton at rest, named after the creature.
    pub character: Character,
    /// The default manipulators (joints, IK handles, poles), ready to add to a setup.
    pub manipulators: Vec<Manipulator>,
}

/// Joints placed by offsets from their parents, all with identity rest rotations.
struct Bones(SkeletonBuilder);

impl Bones {
    fn new(root: &str, at: [f64; 3]) -> Self {
        let mut builder = SkeletonBuilder::new();
        builder.joint(root, None, Transform::from_translation(DVec3::from(at)));
        Self(builder)
    }

    fn add(&mut self, name: &str, parent: &str, offset: [f64; 3]) -> &mut Self {
        self.0.joint(name, Some(parent), Transform::from_translation(DVec3::from(offset)));
        self
    }

    /// A chain of joints, each `offset` from the previous.
    fn chain(&mut self, names: &[&str], parent: &str, offsets: &[[f64; 3]]) -> &mut Self {
        let mut parent = parent;
        for (name, offset) in names.iter().zip(offsets) {
            self.add(name, parent, *offset);
            parent = name;
        }
        self
    }

    /// A limb on both sides: names get `l_`/`r_` prefixes, x offsets mirror for the right.
    fn limbs(&mut self, names: &[&str], parent: &str, offsets: &[[f64; 3]]) -> &mut Self {
        for (prefix, sign) in [("l_", 1.0), ("r_", -1.0)] {
            let mut parent_name = parent.to_owned();
            for (name, [x, y, z]) in names.iter().zip(offsets) {
                let full = format!("{prefix}{name}");
                self.add(&full, &parent_name, [sign * x, *y, *z]);
                parent_name = full;
            }
        }
        self
    }

    fn build(&self) -> Skeleton {
        self.0.build().expect("built-in skeletons are valid")
    }
}

/// Looks up a built-in joint by name (they exist by construction).
fn joint(skeleton: &Skeleton, name: &str) -> esk_rig::JointId {
    skeleton.find(name).unwrap_or_else(|| panic!("built-in joint {name} missing"))
}

/// Joint manipulators for `names` with their default masks.
fn joints(skeleton: &Skeleton, names: &[&str]) -> Vec<Manipulator> {
    names.iter().map(|n| Manipulator::joint(skeleton, joint(skeleton, n))).collect()
}

/// [`ik_pair`] for legs: targets along model axes, so planted feet stay put while the pelvis
/// turns above them (see [`esk_core::SpaceAxes::Model`]).
fn planted_pair(skeleton: &Skeleton, label: &str, start: &str, end: &str) -> Vec<Manipulator> {
    let mut legs = ik_pair(skeleton, label, start, end);
    for leg in &mut legs {
        if let esk_core::ManipulatorKind::Ik(ik) = &mut leg.kind {
            ik.axes = esk_core::SpaceAxes::Model;
        }
    }
    legs
}

/// A two-sided set of IK handles `l_<start>`→`l_<end>` and `r_…`, named `<side> <label>`.
fn ik_pair(skeleton: &Skeleton, label: &str, start: &str, end: &str) -> Vec<Manipulator> {
    ["l", "r"]
        .iter()
        .map(|side| {
            let (s, e) = (
                joint(skeleton, &format!("{side}_{start}")),
                joint(skeleton, &format!("{side}_{end}")),
            );
            Manipulator::ik(skeleton, &format!("{side}_{label}_ik"), s, e)
        })
        .collect()
}
