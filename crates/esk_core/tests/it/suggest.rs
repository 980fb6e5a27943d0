//! Symmetry from a skeleton: pairs by name on the built-in creatures (the expected pairs written
//! by hand from their builders), and the same pairs from geometry alone once every joint is
//! renamed `n0…nK`.

use esk_core::suggest::{Rig, mirror_plane, pairs_by_name};
use esk_creatures::Creature;
use esk_rig::{Skeleton, SkeletonBuilder};

fn names(
    skeleton: &Skeleton,
    pairs: &[(esk_rig::JointId, esk_rig::JointId)],
) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = pairs
        .iter()
        .map(|(a, b)| (skeleton.name(*a).to_owned(), skeleton.name(*b).to_owned()))
        .collect();
    out.sort();
    out
}

fn sides(parts: &[&str]) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> =
        parts.iter().map(|p| (format!("l_{p}"), format!("r_{p}"))).collect();
    out.sort();
    out
}

/// The same skeleton with every joint named `n<index>`.
fn anonymous(skeleton: &Skeleton) -> Skeleton {
    let mut builder = SkeletonBuilder::new();
    let name = |j: esk_rig::JointId| format!("n{}", j.0);
    for j in skeleton.joints() {
        let parent = skeleton.parent(j).map(name);
        builder.joint(&name(j), parent.as_deref(), skeleton.rest()[j.index()]);
    }
    builder.build().expect("renamed")
}

#[test]
fn the_built_in_creatures_pair_by_name_and_by_geometry_alike() {
    let expected = [
        (
            Creature::Humanoid,
            sides(&["clavicle", "upperarm", "forearm", "hand", "thigh", "shin", "foot", "toe"]),
        ),
        (
            Creature::Iguana,
            sides(&["upperarm", "forearm", "hand", "finger", "thigh", "shin", "foot", "toe"]),
        ),
        (Creature::Fish, sides(&["pectoral_fin"])),
        (
            Creature::Mouse,
            sides(&["ear", "upperarm", "forearm", "hand", "thigh", "shin", "foot", "toe"]),
        ),
    ];
    for (creature, wanted) in expected {
        let character = creature.build().character;
        let by_name = pairs_by_name(&Rig::new(&character.skeleton, &character.rest_model));
        assert_eq!(names(&character.skeleton, &by_name), wanted, "{creature:?} by name");
        // Renamed: the geometry finds the same joints (lower index first in both).
        let renamed = anonymous(&character.skeleton);
        let rig = Rig::new(&renamed, &character.rest_model);
        assert!(pairs_by_name(&rig).is_empty(), "{creature:?}: no side words left");
        let mirror = mirror_plane(&rig).expect("a mirror plane");
        let mut by_geometry: Vec<(u32, u32)> =
            mirror.pairs.iter().map(|(a, b)| (a.0.min(b.0), a.0.max(b.0))).collect();
        by_geometry.sort_unstable();
        let mut by_name: Vec<(u32, u32)> =
            by_name.iter().map(|(a, b)| (a.0.min(b.0), a.0.max(b.0))).collect();
        by_name.sort_unstable();
        assert_eq!(by_geometry, by_name, "{creature:?} by geometry");
        // Built symmetric about x = 0: the plane is that, to rounding.
        let size = esk_core::suggest::symmetry::pose_size(&character.rest_model);
        assert!(mirror.plane.normal.x > 1.0 - 1e-9, "{creature:?} normal {}", mirror.plane.normal);
        assert!(
            mirror.plane.point.x.abs() < 1e-9 * size,
            "{creature:?} point {}",
            mirror.plane.point
        );
        assert!(mirror.residual < 1e-9 * size, "{creature:?} residual {}", mirror.residual);
        assert_eq!(mirror.mapped, character.skeleton.len(), "{creature:?}: every joint maps");
    }
}

#[test]
fn a_lopsided_rig_has_no_mirror_plane_that_pairs_everything() {
    // A chain of bones of different lengths bending one way: nothing is like anything.
    let mut builder = SkeletonBuilder::new();
    builder.joint("a", None, esk_rig::Transform::IDENTITY);
    let mut parent = "a".to_owned();
    for k in 1..6 {
        let name = format!("j{k}");
        let offset = glam::DVec3::new(0.1 * k as f64, 0.05 * (k * k) as f64, 0.0);
        builder.joint(&name, Some(&parent), esk_rig::Transform::from_translation(offset));
        parent = name;
    }
    let skeleton = builder.build().expect("a chain");
    let character = esk_core::Character::new("lopsided", skeleton);
    let mirror = mirror_plane(&Rig::new(&character.skeleton, &character.rest_model));
    assert!(mirror.as_ref().is_none_or(|m| m.pairs.is_empty()), "{mirror:?}");
}
