//! Banks of sets: the rules (a manipulator once per bank, a hierarchy in one bank), the
//! evaluation of one bank (undriven manipulators at rest), a switch inertialized against the
//! closed form of the spring, a cut the continuity check sees, and every bank edit undone
//! byte-identically.

use esk_core::banks::{BankSwitch, switch_continuity};
use esk_core::{
    BankId, Command, Evaluator, History, ManipulatorValue, Marker, MarkerOutputs, Playback,
    SetKind, SetupError,
};
use esk_creatures::Demo;
use glam::{DQuat, DVec3};

use crate::inertialize::spring_omega_t;

fn bytes(project: &esk_core::Project) -> Vec<u8> {
    serde_json::to_vec(project).expect("serialise")
}

/// The running man with a second bank, "still", holding "Stand": the legs' two IK handles
/// posed by one marker (a wide stance). Returns the character, project and the two banks.
fn two_banks() -> (esk_core::Character, esk_core::Project, BankId, BankId) {
    let (character, mut project) = Demo::RunningMan.build();
    let setup = &mut project.setup;
    let main = setup.first_bank();
    let still = setup.bank_add("still").expect("new name");
    let legs = setup.set_by_name("Legs").expect("legs");
    let SetKind::Individual { manipulators } = setup.set(legs).expect("legs").kind.clone() else {
        panic!("individual")
    };
    let stand = setup
        .set_add_individual_in(&character, still, "Stand", manipulators.clone(), DVec3::Y)
        .expect("the same manipulators in another bank");
    let evaluator = Evaluator::new(&character, setup).expect("compiles");
    let rest = crate::at_rest(&evaluator);
    let pose: Vec<ManipulatorValue> = manipulators
        .iter()
        .map(|m| {
            let mut value = rest.values[evaluator.manipulator_slot(*m).expect("slot")];
            value.translation.x *= 1.8;
            value.rotation = DQuat::from_rotation_y(0.2) * value.rotation;
            value
        })
        .collect();
    let marker = Marker { position: DVec3::Y, outputs: MarkerOutputs::Pose(pose) };
    setup.marker_add(stand, marker).expect("marker");
    (character, project, main, still)
}

#[test]
fn a_manipulator_is_driven_once_per_bank_and_a_hierarchy_lives_in_one_bank() {
    let (character, mut project, main, still) = two_banks();
    let setup = &mut project.setup;
    assert_eq!(setup.bank_add("still"), Err(SetupError::BankName("still".into())));
    assert_eq!(setup.bank_add(" "), Err(SetupError::BankName(" ".into())));
    let legs = setup.set_by_name("Legs").expect("legs");
    let stand = setup.set_by_name("Stand").expect("stand");
    let SetKind::Individual { manipulators } = setup.set(legs).expect("legs").kind.clone() else {
        panic!("individual")
    };
    assert!(matches!(
        setup.set_add_individual_in(&character, still, "Twice", manipulators.clone(), DVec3::Y),
        Err(SetupError::ManipulatorInUse(..))
    ));
    assert_eq!(setup.set_of_manipulator(main, manipulators[0]), Some(legs));
    assert_eq!(setup.set_of_manipulator(still, manipulators[0]), Some(stand));
    let head = setup.set_by_name("Head").expect("head");
    assert!(matches!(
        setup.set_add_synchronizing(&character, "Mixed", vec![head, stand], DVec3::Y),
        Err(SetupError::BankMismatch { .. })
    ));
    // Only a hierarchy's top moves, and only where its manipulators are free.
    assert!(matches!(
        setup.set_move_to_bank(&character.skeleton, legs, still),
        Err(SetupError::NotTop(..))
    ));
    let run = setup.set_by_name("Run").expect("run");
    assert!(matches!(
        setup.set_move_to_bank(&character.skeleton, run, still),
        Err(SetupError::ManipulatorInUse(..))
    ));
    assert_eq!(setup.set_move_to_bank(&character.skeleton, head, still), Ok(main));
    assert_eq!(setup.set(head).expect("head").bank, still);
    assert!(matches!(setup.bank_remove(still), Err(SetupError::BankInUse(..))));
    setup.validate(&character.skeleton).expect("valid");
    // A file that puts a child in another bank than its parent is named.
    let mut text = serde_json::to_value(&*setup).expect("json");
    text["sets"][legs.0.to_string()]["bank"] = serde_json::json!(still.0);
    let broken: esk_core::Setup = serde_json::from_value(text).expect("reads");
    let (at, error) = broken.validate(&character.skeleton).expect_err("refused");
    assert!(matches!(error, SetupError::BankMismatch { .. }), "{at}: {error}");
}

#[test]
fn a_bank_drives_its_manipulators_and_leaves_the_others_at_rest() {
    let (character, project, main, still) = two_banks();
    let setup = &project.setup;
    let evaluator = Evaluator::new(&character, setup).expect("compiles");
    let rest_values = {
        // Every manipulator's own rest value, from a setup without sets.
        let mut bare = setup.clone();
        let ids: Vec<_> = bare.sets().map(|(id, _)| id).collect();
        for id in ids.into_iter().rev() {
            bare.set_remove(id).expect("remove");
        }
        crate::at_rest(&Evaluator::new(&character, &bare).expect("compiles")).values
    };
    let stand = setup.set(setup.set_by_name("Stand").expect("stand")).expect("stand");
    let SetKind::Individual { manipulators: legs } = &stand.kind else { panic!("individual") };
    let MarkerOutputs::Pose(pose) = &stand.markers[0].outputs else { panic!("pose") };
    let (main_index, still_index) =
        (evaluator.bank_index(main).expect("main"), evaluator.bank_index(still).expect("still"));
    let mut buffers = evaluator.buffers();
    evaluator.evaluate_bank(still_index, &evaluator.rest_input(), &mut buffers);
    for (id, _) in setup.manipulators() {
        let slot = evaluator.manipulator_slot(id).expect("slot");
        let expected = match legs.iter().position(|m| *m == id) {
            Some(k) => pose[k],
            None => rest_values[slot],
        };
        assert!(crate::value_error(&buffers.values[slot], &expected) < 1e-12, "{id:?}");
    }
    // The main bank drives the arms away from rest; "still" does not.
    let arms = setup.manipulator_by_name("l_arm_ik").expect("arm");
    let arm = evaluator.manipulator_slot(arms).expect("slot");
    let mut main_buffers = evaluator.buffers();
    evaluator.evaluate_bank(main_index, &evaluator.rest_input(), &mut main_buffers);
    assert!(crate::value_error(&main_buffers.values[arm], &rest_values[arm]) > 0.01);
}

#[test]
fn a_switch_decays_the_old_banks_pose_into_the_new_along_the_spring() {
    let (character, mut project, _, still) = two_banks();
    let (switch_frame, half_life_s) = (12.0, 0.15);
    let lane = vec![BankSwitch { frame: switch_frame, bank: still, half_life_s }];
    project.performance.bank_switches_set(lane, |_| true).expect("a valid lane");
    let evaluator = Evaluator::new(&character, &project.setup).expect("compiles");
    let playback = Playback::new(&project.performance, &evaluator);
    let fps = f64::from(project.performance.timeline.fps);
    let still_index = evaluator.bank_index(still).expect("still");
    let mut input = evaluator.rest_input();
    let mut buffers = evaluator.buffers();
    let mut bank_values = |bank: usize, frame: f64| {
        playback.input_at(frame, &mut input);
        evaluator.evaluate_bank(bank, &input, &mut buffers);
        buffers.values.clone()
    };
    let old = [bank_values(0, switch_frame), bank_values(0, switch_frame - 1.0)];
    let new =
        [bank_values(still_index, switch_frame), bank_values(still_index, switch_frame - 1.0)];
    let leg = evaluator.manipulator_slot(project.setup.manipulator_by_name("l_leg_ik").unwrap());
    let slot = leg.expect("left leg");
    // One channel by hand: the left foot target's height, x(t) = (x₀ + (v₀ + ωx₀)t)e^(−ωt), v₀ clamped.
    let w = spring_omega_t(0.5) / half_life_s;
    let x0 = old[0][slot].translation.y - new[0][slot].translation.y;
    let before = old[1][slot].translation.y - new[1][slot].translation.y;
    let v0 = (x0 - before) * fps;
    let v0 = if x0 >= 0.0 { v0.clamp(-w * x0, 0.0) } else { v0.clamp(0.0, -w * x0) };
    assert!(x0.abs() > 1e-3, "the banks differ at the switch: {x0}");
    let mut out_input = evaluator.rest_input();
    let mut out = evaluator.buffers();
    for k in 0..40 {
        let frame = switch_frame + f64::from(k) * 0.5;
        let t = (frame - switch_frame) / fps;
        playback.evaluate(&evaluator, frame, &mut out_input, &mut out);
        let new_y = bank_values(still_index, frame)[slot].translation.y;
        let expected = (x0 + (v0 + w * x0) * t) * (-w * t).exp();
        let offset = out.values[slot].translation.y - new_y;
        assert!((offset - expected).abs() < 1e-12, "frame {frame}: {offset} vs {expected}");
        assert!(offset.abs() <= x0.abs() + 1e-15, "never past its value at the switch");
    }
    // At the switch the output is the old bank's pose; long after, the new bank's.
    playback.evaluate(&evaluator, switch_frame, &mut out_input, &mut out);
    for (a, b) in out.values.iter().zip(&old[0]) {
        assert!(crate::value_error(a, b) < 1e-12);
    }
    let late = switch_frame + 25.0 * half_life_s * fps;
    playback.evaluate(&evaluator, late, &mut out_input, &mut out);
    for (a, b) in out.values.iter().zip(&bank_values(still_index, late)) {
        assert!(crate::value_error(a, b) < 1e-12);
    }
}

#[test]
fn the_continuity_check_sees_a_cut_that_a_blend_smooths() {
    // Running → a still stance → running, mid-stride both ways.
    let (character, mut project, main, still) = two_banks();
    let mut measure = |half_life_s: f64| {
        let lane = vec![
            BankSwitch { frame: 8.0, bank: still, half_life_s },
            BankSwitch { frame: 17.0, bank: main, half_life_s },
        ];
        project.performance.bank_switches_set(lane, |_| true).expect("valid");
        switch_continuity(&character, &project).expect("compiles")
    };
    let cut = measure(0.0);
    let blended = measure(0.15);
    assert_eq!((cut.len(), blended.len()), (2, 2));
    for (cut, blended) in cut.iter().zip(&blended) {
        assert!(!cut.passes() && cut.step > 2.0 * cut.bank_step, "a cut is a pop: {cut:?}");
        // Blended, the pose steps no further than the banks do; what is left of the velocity
        // change is the clamp's (the running feet's speed where it points away from the
        // stance), which the story demo's slow switches keep inside the bound.
        assert!(blended.step <= blended.bank_step, "{blended:?}");
        assert!(blended.velocity_change < 0.5 * cut.velocity_change, "{blended:?} {cut:?}");
    }
}

#[test]
fn every_bank_edit_undoes_byte_identically() {
    let (character, mut project, main, still) = two_banks();
    let start = bytes(&project);
    let mut history = History::new();
    let head = project.setup.set_by_name("Head").expect("head");
    let edits = [
        Command::BankAdd { name: "run".into() },
        Command::BankRename { bank: still, name: "idle".into() },
        Command::SetBank { set: head, bank: still },
        Command::BankSwitches(vec![BankSwitch::new(5.0, still), BankSwitch::new(15.0, main)]),
        // The timeline's edits: move, retarget, change the blend, delete.
        Command::BankSwitches(vec![BankSwitch::new(7.0, still), BankSwitch::new(15.0, main)]),
        Command::BankSwitches(vec![BankSwitch::new(7.0, BankId(2)), BankSwitch::new(15.0, main)]),
        Command::BankSwitches(vec![
            BankSwitch { frame: 7.0, bank: BankId(2), half_life_s: 0.4 },
            BankSwitch::new(15.0, main),
        ]),
        Command::BankSwitches(vec![BankSwitch::new(15.0, main)]),
        Command::BankSwitches(Vec::new()),
        Command::BankRemove(BankId(2)),
    ];
    let mut states = vec![start.clone()];
    for edit in edits {
        let label = edit.label();
        history.execute(&mut project, &character, edit).unwrap_or_else(|e| panic!("{label}: {e}"));
        states.push(bytes(&project));
    }
    // Refused: a bank that holds sets, a switch to a bank that does not exist, a lane out of
    // order; each leaves the document as it was.
    let last = bytes(&project);
    for refused in [
        Command::BankRemove(still),
        Command::BankSwitches(vec![BankSwitch::new(3.0, BankId(9))]),
        Command::BankSwitches(vec![BankSwitch::new(3.0, main), BankSwitch::new(3.0, still)]),
    ] {
        assert!(history.execute(&mut project, &character, refused).is_err());
        assert_eq!(bytes(&project), last);
    }
    for state in states.iter().rev().skip(1) {
        history.undo(&mut project, &character).expect("undo").expect("a step");
        assert_eq!(&bytes(&project), state);
    }
    assert_eq!(bytes(&project), start);
    while history.redo(&mut project, &character).expect("redo").is_some() {}
    assert_eq!(&bytes(&project), states.last().expect("end"));
}

#[test]
fn a_live_switch_previews_without_writing_and_a_recorded_one_joins_the_take() {
    let (character, project, main, still) = two_banks();
    let mut session = esk_core::Session::new(project, character).expect("compiles");
    let before = bytes(session.project());
    let leg = session.project().setup.manipulator_by_name("l_leg_ik").unwrap();
    let slot = session.evaluator().manipulator_slot(leg).unwrap();
    let running = session.evaluate_at(20.0).values[slot];
    // While playing: a preview. Long after the switch the stance plays; nothing is written.
    session.switch_bank(5.0, still).expect("a bank");
    assert!(session.previewing());
    assert_eq!(session.bank_at(20.0), still);
    let standing = session.evaluate_at(20.0).values[slot];
    assert!(crate::value_error(&running, &standing) > 0.05);
    assert_eq!(bytes(session.project()), before, "a preview writes nothing");
    session.end_preview();
    assert_eq!(session.bank_at(20.0), main);
    assert!(crate::value_error(&session.evaluate_at(20.0).values[slot], &running) < 1e-12);
    assert!(session.switch_bank(5.0, BankId(9)).is_err(), "no such bank");

    // While recording: the switch joins the take's undo step.
    let head = session.project().setup.set_by_name("Head").unwrap();
    let settings = esk_core::TakeSettings {
        controller: head,
        speed: 1.0,
        start_frame: 0.0,
        loop_range: None,
        punch: None,
        mode: None,
        smoothing: esk_core::performance::Smoothing::None,
        fps: session.project().performance.timeline.fps,
        name: "nod".into(),
    };
    session.arm(settings).expect("armed");
    session.start(0.0).expect("started");
    let grab = session.controller_world_at(head, 0.0).unwrap();
    for k in 0..=20 {
        let t = f64::from(k) / 25.0;
        if k == 10 {
            session.switch_bank(10.0, still).expect("a bank");
        }
        session.pointer(t, grab + DVec3::Y * 0.01 * t).expect("sample");
    }
    session.stop(0.8).expect("stopped");
    let lane = session.project().performance.bank_switches().to_vec();
    assert_eq!(lane, [BankSwitch::new(10.0, still)]);
    assert_eq!(session.project().performance.layers().count(), 4, "three keyed + the take");
    session.undo().expect("undo").expect("a step");
    assert_eq!(bytes(session.project()), before, "one step took the take and the switch");
}

#[test]
fn a_cycle_set_from_a_keyed_layer_plays_the_run_round_its_ring() {
    let (character, project) = Demo::RunningMan.build();
    let run = project.setup.set_by_name("Run").expect("run");
    let (layer, _) = project.performance.layers_of(run).next().expect("the run's keys");
    let (edit, frames) =
        esk_core::cycle::layer_cycle_set(&character, &project, layer, ("Puppet", "puppet"), 8)
            .expect("a cycle");
    assert!((frames - 25.0).abs() < 1e-12, "the keyed cycle's period");
    let mut session = esk_core::Session::new(project.clone(), character).unwrap();
    session.execute(edit).expect("applies");
    let setup = &session.project().setup;
    let puppet_bank = setup.bank_by_name("puppet").expect("made");
    let puppet = setup.set_by_name("Puppet").expect("made");
    let set = setup.set(puppet).expect("set");
    assert_eq!((set.bank, set.markers.len()), (puppet_bank, 16));
    // Once round the inner ring over the cycle: halfway between markers the puppet's feet are
    // within 1 cm of the run's (its 8 phases blend a cycle 4 keyed phases made).
    let evaluator = session.evaluator().clone();
    let playback = session.playback().clone();
    let bank = evaluator.bank_index(puppet_bank).expect("bank");
    let slot = evaluator.slot(puppet).expect("slot");
    let leg = evaluator.manipulator_slot(setup.manipulator_by_name("l_leg_ik").unwrap()).unwrap();
    let inner = (set.markers[0].position - set.controller).length();
    let (mut input, mut buffers) = (evaluator.rest_input(), evaluator.buffers());
    let (mut run_input, mut run_buffers) = (evaluator.rest_input(), evaluator.buffers());
    let mut worst: f64 = 0.0;
    for k in 0..8 {
        let frame = 25.0 * (k as f64 + 0.5) / 8.0;
        let angle = std::f64::consts::TAU * frame / 25.0;
        input[slot] = set.controller + inner * DVec3::new(angle.cos(), 0.0, angle.sin());
        evaluator.evaluate_bank(bank, &input, &mut buffers);
        playback.evaluate(&evaluator, frame, &mut run_input, &mut run_buffers);
        let gap = buffers.values[leg].translation.distance(run_buffers.values[leg].translation);
        worst = worst.max(gap);
    }
    assert!(worst < 0.01, "the left foot target is {worst} m off the run");
    session.undo().expect("undo").expect("a step");
    assert_eq!(bytes(session.project()), bytes(&project), "one undo step");
}
