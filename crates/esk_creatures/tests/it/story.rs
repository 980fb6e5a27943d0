//! The story demo (issue #19 §5–6): the humanoid stands, walks, runs and stops in four banks;
//! its figures are measured on the evaluated joints, and the continuity check passes every
//! blended switch and fails every one cut (half-life 0).

use esk_creatures::story::{measure, story};

#[test]
fn the_story_stands_walks_runs_and_stops_without_a_pop() {
    let (character, mut project) = story();
    let figures = measure(&character, &project).expect("compiles");
    assert!(figures.stands_still(), "{:?}", figures.speeds);
    assert!(figures.runs_faster(), "{:?}", figures.speeds);
    assert!(figures.in_antiphase(), "{:?}", figures.antiphase_deg);
    assert_eq!(figures.switches.len(), 3);
    for s in &figures.switches {
        assert!(s.passes(), "{s:?}");
    }
    // Cut at every switch instead: the check sees each pop.
    let cut: Vec<_> = project
        .performance
        .bank_switches()
        .iter()
        .map(|s| esk_core::banks::BankSwitch { half_life_s: 0.0, ..*s })
        .collect();
    project.performance.bank_switches_set(cut, |_| true).expect("valid");
    let cut = esk_core::banks::switch_continuity(&character, &project).expect("compiles");
    assert_eq!(cut.len(), 3);
    for s in &cut {
        assert!(!s.passes(), "a cut must fail: {s:?}");
    }
}
