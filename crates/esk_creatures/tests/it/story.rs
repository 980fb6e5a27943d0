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

/// The left foot's world position per frame, as `project` plays.
fn left_foot(character: &esk_core::Character, project: &esk_core::Project) -> Vec<glam::DVec3> {
    let evaluator = esk_core::Evaluator::new(character, &project.setup).expect("compiles");
    let playback = esk_core::Playback::new(&project.performance, &evaluator);
    let foot = character.skeleton.find("l_foot").expect("foot").index();
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    (0..project.performance.timeline.frames)
        .map(|f| {
            playback.evaluate(&evaluator, f64::from(f), &mut input, &mut buffers);
            buffers.model_from_joint[foot].translation
        })
        .collect()
}

#[test]
fn pinned_feet_stand_still_inside_their_spans_and_let_go_smoothly() {
    let (character, project) = story();
    let contacts = project.performance.contacts().clone();
    let leg = project.setup.manipulator_by_name("l_leg_ik").expect("left leg");
    let track = contacts.tracks.iter().find(|t| t.manipulator == leg).expect("left foot spans");
    assert!(track.spans.len() >= 8, "{:?}", track.spans);
    let pinned = left_foot(&character, &project);
    let mut unpinned_project = project.clone();
    let cleared = esk_core::contacts::Contacts { tracks: Vec::new(), ..contacts.clone() };
    unpinned_project.performance.contacts_set(cleared).expect("valid");
    let unpinned = left_foot(&character, &unpinned_project);
    let fps = f64::from(project.performance.timeline.fps);
    let change = |p: &[glam::DVec3], f: usize| (p[f + 1] - 2.0 * p[f] + p[f - 1]).length();
    // The motion's own largest velocity change, frame to frame.
    let largest = (1..unpinned.len() - 1).map(|f| change(&unpinned, f)).fold(0.0, f64::max);
    let b = contacts.settings.blend_frames;
    for span in &track.spans {
        let (s, e) = (span.start as usize, span.end as usize);
        for f in s..e {
            let speed = pinned[f + 1].distance(pinned[f]) * fps;
            assert!(speed < 1e-6, "frame {f} of {span:?}: {speed} m/s");
        }
        // Across every blend edge the velocity changes no more than the motion's own does: C1.
        for edge in [span.start - b, span.start, span.end, span.end + b] {
            let g = edge.round() as usize;
            if g >= 1 && g + 1 < pinned.len() {
                let c = change(&pinned, g);
                assert!(
                    c <= 1.5 * largest,
                    "edge {edge} of {span:?}: {c} vs the motion's {largest}"
                );
            }
        }
    }
}

#[test]
fn a_bake_of_the_story_keeps_a_key_at_every_contact_edge() {
    let (character, project) = story();
    let contacts = project.performance.contacts().clone();
    let session = esk_core::Session::new(project, character).expect("compiles");
    let baked = crate::bake_session(&session, 1);
    let b = contacts.settings.blend_frames;
    for span in contacts.tracks.iter().flat_map(|t| &t.spans) {
        for edge in [span.start - b, span.start, span.end, span.end + b] {
            if edge >= 0.0 && (edge.round() as usize) < baked.frames {
                assert!(baked.keep.contains(&(edge.round() as usize)), "{edge} of {span:?}");
            }
        }
    }
}
