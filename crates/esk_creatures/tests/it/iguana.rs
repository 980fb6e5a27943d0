//! The crawling setup matches the paper's Table 3.

use esk_core::{Evaluator, SetKind};
use esk_creatures::{Creature, GENERATOR_VERSION, IGUANA_TOP_CONTROLLERS, iguana_setup};

#[test]
fn crawling_setup_has_the_counts_of_table_3() {
    let (character, setup) = iguana_setup();
    let sets: Vec<_> = setup.sets().collect();
    assert_eq!(sets.len(), 8);
    let sync = sets.iter().filter(|(_, s)| matches!(s.kind, SetKind::Synchronizing { .. })).count();
    assert_eq!(sync, 2);
    assert_eq!(sets.iter().map(|(_, s)| s.markers.len()).sum::<usize>(), 30);
    assert_eq!(setup.manipulators().count(), 13);
    let mut top: Vec<&str> = sets
        .iter()
        .filter(|(id, _)| setup.is_top(*id))
        .map(|(_, s)| s.controller_name.as_str())
        .collect();
    top.sort_unstable();
    let mut expected = IGUANA_TOP_CONTROLLERS.to_vec();
    expected.sort_unstable();
    assert_eq!(top, expected);
    let per_set: Vec<(String, usize)> =
        sets.iter().map(|(_, s)| (s.name.clone(), s.markers.len())).collect();
    for (name, markers) in [
        ("Left legs", 4),
        ("Right legs", 4),
        ("Spine", 2),
        ("Head", 5),
        ("Mouth", 2),
        ("Tail", 5),
        ("Spine & legs", 4),
        ("Left & right legs", 4),
    ] {
        assert!(per_set.contains(&(name.to_owned(), markers)), "{name}: {per_set:?}");
    }
    let evaluator = Evaluator::new(&character, &setup).expect("compile");
    for slot in 0..sets.len() {
        let report = evaluator.report(slot);
        assert!(report.fit.as_ref().is_none_or(|f| f.ridge.is_none()), "{report:?}");
        assert!(report.quaternion_fallback.is_empty(), "{report:?}");
    }
    assert_eq!(GENERATOR_VERSION, 1);
}

#[test]
fn creatures_have_the_parts_the_paper_needs() {
    let iguana = Creature::Iguana.build();
    let s = &iguana.character.skeleton;
    let names: Vec<&str> = s.joints().map(|j| s.name(j)).collect();
    assert!(names.iter().filter(|n| n.starts_with("spine")).count() >= 4);
    assert!(names.iter().filter(|n| n.starts_with("tail")).count() >= 5);
    for leg in ["l_thigh", "r_thigh", "l_upperarm", "r_upperarm", "head", "jaw"] {
        assert!(s.find(leg).is_some(), "{leg}");
    }
    for creature in Creature::ALL {
        let built = creature.build();
        assert!(!built.manipulators.is_empty());
        // Deterministic: building twice gives the same skeleton.
        assert_eq!(built.character.skeleton, creature.build().character.skeleton);
        // The default manipulators are valid together.
        let mut setup = esk_core::Setup::new();
        for m in built.manipulators {
            setup.manipulator_add(&built.character.skeleton, m).expect("default manipulator");
        }
    }
}
