//! `esk suggest`: the setup proposed from a character's skeleton — its mirror pairs and plane,
//! manipulators and sets, each with why.

use std::path::Path;

use anyhow::{Context, Result};
use clap::Args;
use esk_core::suggest::{ProposedMembers, Rig, Suggestion, suggest};
use esk_core::{Character, ManipulatorKind, Setup};
use esk_creatures::Creature;
use esk_rig::JointId;
use glam::DAffine3;
use serde_json::json;

#[derive(Debug, Args)]
pub struct SuggestArgs {
    /// A character file (.glb, .gltf or .bvh) or a built-in creature (humanoid, iguana, fish,
    /// mouse).
    pub character: String,
    /// Print machine-readable JSON: `pairs` ([[left, right], …] by joint name), `plane`
    /// (`point`, `normal`, `residual` as a share of the size, `fits`, `from`),
    /// `manipulators`, `sets`, `reasons`.
    #[arg(long)]
    pub json: bool,
}

/// A character to propose for: its skeleton, the pose to measure it in (a skin's bind pose
/// where the file has one), and which nodes are joints.
pub struct Measured {
    pub character: Character,
    pub pose: Vec<DAffine3>,
    pub joints: Vec<bool>,
}

impl Measured {
    /// Reads a character file, or builds a built-in creature by name.
    pub fn read(what: &str) -> Result<Self> {
        if let Some(creature) = Creature::from_name(what) {
            let character = creature.build().character;
            let pose = character.rest_model.clone();
            let joints = vec![true; pose.len()];
            return Ok(Self { character, pose, joints });
        }
        let path = Path::new(what);
        let bytes =
            std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
        let character = esk_io::project::character_from_file(path, &bytes)?;
        let (pose, joints) = esk_io::project::rig_pose(Some(path), &character);
        Ok(Self { character, pose, joints })
    }

    pub fn rig(&self) -> Rig<'_> {
        Rig { skeleton: &self.character.skeleton, pose: &self.pose, joints: self.joints.clone() }
    }
}

pub fn run(args: &SuggestArgs) -> Result<()> {
    let measured = Measured::read(&args.character)?;
    let suggestion = suggest(&measured.rig(), &Setup::new());
    let skeleton = &measured.character.skeleton;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&to_json(skeleton, &suggestion))?);
    } else {
        print!("{}", to_text(&args.character, skeleton, &suggestion));
    }
    Ok(())
}

/// The proposal as JSON, joints by name.
pub fn to_json(skeleton: &esk_rig::Skeleton, suggestion: &Suggestion) -> serde_json::Value {
    let name = |j: JointId| skeleton.name(j).to_owned();
    let pairs: Vec<[String; 2]> =
        suggestion.pairs.iter().map(|(l, r)| [name(*l), name(*r)]).collect();
    let plane = suggestion.mirror.as_ref().map(|m| {
        json!({
            "point": m.point, "normal": m.normal, "residual": m.residual, "fits": m.fits,
            "from": if m.from_names { "names" } else { "geometry" },
        })
    });
    let manipulators: Vec<serde_json::Value> = suggestion
        .manipulators
        .iter()
        .map(|p| {
            let m = &p.manipulator;
            let kind = match m.kind {
                ManipulatorKind::Joint { joint, .. } => json!({ "joint": name(joint) }),
                ManipulatorKind::Ik(ik) => json!({
                    "ik": { "start": name(ik.start), "end": name(ik.end),
                            "space": ik.space.map(name), "planted": ik.axes == esk_core::SpaceAxes::Model,
                            "pole": p.pole.map(|k| suggestion.manipulators[k].manipulator.name.clone()) }
                }),
                ManipulatorKind::Locator { parent, .. } => json!({ "locator": parent.map(name) }),
                ManipulatorKind::Curve(c) => json!({
                    "curve": { "start": name(c.start), "end": name(c.end), "points": c.points.as_slice().len() }
                }),
            };
            json!({ "name": m.name, "kind": kind, "channels": mask_name(m.mask), "reason": p.reason })
        })
        .collect();
    let sets: Vec<serde_json::Value> = suggestion
        .sets
        .iter()
        .map(|s| {
            let (kind, members): (&str, Vec<String>) = match &s.members {
                ProposedMembers::Manipulators(m) => (
                    "individual",
                    m.iter()
                        .map(|k| suggestion.manipulators[*k].manipulator.name.clone())
                        .collect(),
                ),
                ProposedMembers::Sets(c) => {
                    ("synchronizing", c.iter().map(|k| suggestion.sets[*k].name.clone()).collect())
                }
            };
            json!({ "name": s.name, "kind": kind, "members": members, "reason": s.reason })
        })
        .collect();
    json!({
        "pairs": pairs, "plane": plane, "manipulators": manipulators, "sets": sets,
        "reasons": suggestion.reasons,
    })
}

fn mask_name(mask: esk_core::ChannelMask) -> &'static str {
    match (mask.any_translation(), mask.any_rotation()) {
        (true, true) => "translate+rotate",
        (true, false) => "translate",
        (false, true) => "rotate",
        (false, false) => "none",
    }
}

fn to_text(what: &str, skeleton: &esk_rig::Skeleton, suggestion: &Suggestion) -> String {
    let name = |j: JointId| skeleton.name(j);
    let mut out = format!("{what}: a proposed setup\n");
    for reason in &suggestion.reasons {
        out.push_str(&format!("  {reason}\n"));
    }
    if let Some(m) = &suggestion.mirror {
        let [x, y, z] = m.normal;
        out.push_str(&format!(
            "mirror plane (from {}): normal ({x:.3}, {y:.3}, {z:.3}), residual {:.2} % of the size{}\n",
            if m.from_names { "the names" } else { "the geometry" },
            100.0 * m.residual,
            if m.fits { "" } else { ": does not fit, not used" }
        ));
    }
    for (l, r) in &suggestion.pairs {
        out.push_str(&format!("  pair {} ↔ {}\n", name(*l), name(*r)));
    }
    out.push_str(&format!("{} manipulators:\n", suggestion.manipulators.len()));
    for p in &suggestion.manipulators {
        out.push_str(&format!("  {:<24} {}\n", p.manipulator.name, p.reason));
    }
    out.push_str(&format!("{} sets:\n", suggestion.sets.len()));
    for s in &suggestion.sets {
        let members: Vec<&str> = match &s.members {
            ProposedMembers::Manipulators(m) => {
                m.iter().map(|k| suggestion.manipulators[*k].manipulator.name.as_str()).collect()
            }
            ProposedMembers::Sets(c) => {
                c.iter().map(|k| suggestion.sets[*k].name.as_str()).collect()
            }
        };
        out.push_str(&format!("  {:<20} {} — {}\n", s.name, members.join(", "), s.reason));
    }
    out
}
