//! Picking in the viewport (Design mode): joints under the pointer, nearest the camera first,
//! by click, shift and box; hover names them; one action makes manipulators and a set of them.
//! Expected screen positions come from `esk_core::Camera::project`, not the studio's mapping.

use egui::Pos2;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use esk_core::{ChannelMask, ManipulatorKind, Pole};
use esk_rig::JointId;
use esk_studio::{Studio, studio_for};

use crate::{click_at, drag, with_studio};

/// A glTF character of the data folder opened in Design mode (a copy in a temporary folder
/// when `copy`, for tests that edit: its autosave then lands there).
fn character(file: &str, copy: bool) -> Option<Harness<'static, Studio>> {
    let data = crate::testdata::data_dir("studio picking")?;
    let mut path = data.join("gltf").join(file);
    if copy {
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("pick-{file}"));
        std::fs::create_dir_all(&dir).expect("temporary folder");
        std::fs::copy(&path, dir.join(file)).expect("copied");
        path = dir.join(file);
    }
    let mut harness = with_studio(studio_for(Some(&path)).expect("opens"));
    harness.run_steps(2);
    harness.get_by_label("Design").click();
    harness.run_steps(3);
    Some(harness)
}

/// Every joint's screen position (points) and depth along the view, by the camera itself.
fn projections(harness: &Harness<'_, Studio>) -> Vec<Option<(Pos2, f64)>> {
    let studio = harness.state();
    let camera = studio.camera();
    let corner = studio.viewport_rect().min;
    studio
        .session()
        .buffers()
        .model_from_joint
        .iter()
        .map(|m| {
            let p = camera.project(m.translation)?;
            let depth = (m.translation - camera.eye).dot(camera.forward());
            Some((corner + egui::vec2(p.x as f32, p.y as f32), depth))
        })
        .collect()
}

fn joint(harness: &Harness<'_, Studio>, name: &str) -> JointId {
    harness.state().session().character().skeleton.find(name).expect(name)
}

/// 3 px off `p` in the direction (of 16) farthest from every other joint's projection.
fn beside(p: Pos2, others: &[Pos2]) -> Pos2 {
    (0..16)
        .map(|k| {
            let angle = k as f32 * std::f32::consts::TAU / 16.0;
            p + 3.0 * egui::vec2(angle.cos(), angle.sin())
        })
        .max_by(|a, b| {
            let room = |q: &Pos2| others.iter().map(|o| o.distance(*q)).fold(f32::MAX, f32::min);
            room(a).total_cmp(&room(b))
        })
        .expect("16 directions")
}

#[test]
fn a_click_3_px_off_a_joint_selects_it_unless_a_nearer_one_hides_it() {
    for file in ["RobotExpressive.glb", "Fox.glb"] {
        let Some(mut harness) = character(file, false) else { return };
        let shown = harness.state().viewport_rect().shrink(12.0);
        let joints = projections(&harness);
        let names: Vec<String> = {
            let skeleton = &harness.state().session().character().skeleton;
            skeleton.joints().map(|j| skeleton.name(j).to_owned()).collect()
        };
        let mut checked = 0;
        let mut hidden = 0;
        for (j, projection) in joints.iter().enumerate() {
            let Some((p, depth)) = *projection else { continue };
            if !shown.contains(p) {
                continue;
            }
            let others: Vec<Pos2> = joints
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != j)
                .filter_map(|(_, q)| q.map(|q| q.0))
                .collect();
            let at = beside(p, &others);
            click_at(&mut harness, at, false);
            let picked = harness.state().selected_joints().to_vec();
            assert_eq!(picked.len(), 1, "{file}: a click near {} picks one joint", names[j]);
            let k = picked[0].index();
            if k == j {
                checked += 1;
            } else {
                // Only a joint within 4 px and nearer the camera (or as near: joints at one
                // place, which the status line points to the joint list for) may win instead.
                let (q, other_depth) = joints[k].expect("a picked joint projects");
                if q.distance(p) < 1.0 && (other_depth - depth).abs() < 1e-9 {
                    let status = harness.state().status();
                    assert!(status.contains("joints lie under the pointer"), "{status}");
                }
                assert!(
                    q.distance(p) <= 4.0 && other_depth <= depth + 1e-9,
                    "{file}: 3 px off {} picked {} ({:.1} px away, depth {other_depth:.3} vs \
                     {depth:.3})",
                    names[j],
                    names[k],
                    q.distance(p),
                );
                hidden += 1;
            }
        }
        println!("{file}: {checked} joints picked 3 px off, {hidden} hidden by a nearer one");
        assert!(checked >= 20, "{file}: only {checked} joints checked");
        // Hovering names the joint under the pointer.
        let head = names.iter().position(|n| n.contains("Head")).expect("a head joint");
        let (p, _) = joints[head].expect("the head projects");
        harness.hover_at(p);
        harness.run_steps(2);
        let under = harness.state().selected_joints().to_vec();
        assert!(!under.is_empty());
        harness.get_by_label(&format!("Joint {}", names[head]));
        // 20 px or more from every joint: nothing.
        let empty = (0..60)
            .flat_map(|x| (0..40).map(move |y| (x, y)))
            .map(|(x, y)| shown.min + egui::vec2(x as f32 * 20.0, y as f32 * 20.0))
            .filter(|q| shown.contains(*q))
            .find(|q| joints.iter().flatten().all(|(p, _)| p.distance(*q) >= 20.0))
            .expect("an empty spot");
        click_at(&mut harness, empty, false);
        assert!(
            harness.state().selected_joints().is_empty(),
            "{file}: nothing picked at {empty:?}"
        );
    }
}

#[test]
fn a_box_selects_the_joints_inside_and_shift_adds_and_toggles() {
    let Some(mut harness) = character("Fox.glb", false) else { return };
    let joints = projections(&harness);
    let leg =
        ["b_LeftUpperArm_09", "b_LeftForeArm_010", "b_LeftHand_011"].map(|n| joint(&harness, n));
    let at = |j: JointId| joints[j.index()].expect("projects").0;
    let area = leg.iter().fold(egui::Rect::NOTHING, |r, j| r.union(egui::Rect::from_pos(at(*j))));
    let area = area.expand(3.0);
    let inside: Vec<usize> = joints
        .iter()
        .enumerate()
        .filter(|(_, p)| p.is_some_and(|(p, _)| area.contains(p)))
        .map(|(k, _)| k)
        .collect();
    drag(&mut harness, area.left_top(), area.right_bottom(), 6);
    let mut selected: Vec<usize> =
        harness.state().selected_joints().iter().map(|j| j.index()).collect();
    selected.sort_unstable();
    assert_eq!(selected, inside, "the box selects what projects inside it");
    for j in leg {
        assert!(selected.contains(&j.index()));
    }
    // Shift-click the head: added; shift-click it again: out again.
    let head = joint(&harness, "b_Head_05");
    let others: Vec<Pos2> =
        joints.iter().flatten().map(|p| p.0).filter(|p| *p != at(head)).collect();
    let near_head = beside(at(head), &others);
    click_at(&mut harness, near_head, true);
    assert_eq!(harness.state().selected_joints().len(), inside.len() + 1);
    assert_eq!(harness.state().selected_joints().last(), Some(&head));
    click_at(&mut harness, near_head, true);
    assert_eq!(harness.state().selected_joints().len(), inside.len());
    assert!(!harness.state().selected_joints().contains(&head));
}

#[test]
fn the_foxs_front_left_foot_and_i_make_a_two_bone_leg_handle_and_s_a_set() {
    let Some(mut harness) = character("Fox.glb", true) else { return };
    harness.state_mut().set_autosave_interval(1e9);
    let joints = projections(&harness);
    let foot = joint(&harness, "b_LeftHand_011");
    let p = joints[foot.index()].expect("projects").0;
    let others: Vec<Pos2> = joints.iter().flatten().map(|q| q.0).filter(|q| *q != p).collect();
    click_at(&mut harness, beside(p, &others), false);
    assert_eq!(harness.state().selected_joints(), &[foot]);
    // The joint list opened on it, in view.
    let row = harness.get_by_label("b_LeftHand_011").rect();
    let window = egui::Rect::from_min_size(Pos2::ZERO, crate::SIZE.into());
    assert!(window.contains_rect(row), "the joint list scrolled to the foot: {row:?}");
    harness.key_press(egui::Key::I);
    harness.run_steps(2);
    let setup = &harness.state().session().project().setup;
    let id = setup.manipulator_by_name("b_LeftHand_011_ik").expect("the handle");
    let handle = setup.manipulator(id).expect("exists");
    let ManipulatorKind::Ik(ik) = handle.kind else { panic!("an IK handle: {:?}", handle.kind) };
    assert_eq!(ik.start, joint(&harness, "b_LeftUpperArm_09"), "from the grandparent");
    assert_eq!(ik.end, foot);
    assert_eq!(ik.pole, Pole::Rest);
    // R on the head: a rotating joint; T on the tail's tip: rotate and move.
    for (name, key, mask) in [
        ("b_Head_05", egui::Key::R, ChannelMask::R),
        ("b_Tail03_014", egui::Key::T, ChannelMask::ALL),
    ] {
        let j = joint(&harness, name);
        let p = joints[j.index()].expect("projects").0;
        let others: Vec<Pos2> = joints.iter().flatten().map(|q| q.0).filter(|q| *q != p).collect();
        click_at(&mut harness, beside(p, &others), false);
        assert_eq!(harness.state().selected_joints(), &[j], "{name} picked");
        harness.key_press(key);
        harness.run_steps(2);
        let setup = &harness.state().session().project().setup;
        let id = setup.manipulator_by_name(name).expect("a joint manipulator");
        assert_eq!(setup.manipulator(id).expect("exists").mask, mask, "{name}");
    }
    // Drawn grey while in no set.
    let dots = [foot, joint(&harness, "b_Head_05"), joint(&harness, "b_Tail03_014")];
    for j in dots {
        let at = joints[j.index()].expect("projects").0;
        assert_eq!(dot_colour(&harness, at), Some(egui::Color32::from_gray(140)), "grey");
    }
    // The three new manipulators are picked: S makes one set of the selected joint's.
    harness.key_press(egui::Key::S);
    harness.run_steps(2);
    let setup = &harness.state().session().project().setup;
    let sets: Vec<_> = setup.sets().collect();
    assert_eq!(sets.len(), 1, "{}", harness.state().status());
    let esk_core::SetKind::Individual { manipulators } = &sets[0].1.kind else { panic!() };
    assert_eq!(manipulators.len(), 3, "the handle and both joints: {}", harness.state().status());
    assert_eq!(harness.state().selected(), Some(sets[0].0));
    // The manipulators are drawn in their set's colour now.
    let joints = projections(&harness);
    for j in dots {
        let at = joints[j.index()].expect("projects").0;
        assert_eq!(dot_colour(&harness, at), Some(esk_studio::view::set_colour(0)), "set colour");
    }
}

/// The fill of the manipulator dot (a 4.5-point circle) drawn at `at` in the last frame.
fn dot_colour(harness: &Harness<'_, Studio>, at: Pos2) -> Option<egui::Color32> {
    fn find(shape: &egui::Shape, at: Pos2) -> Option<egui::Color32> {
        match shape {
            egui::Shape::Circle(c)
                if (c.radius - 4.5).abs() < 1e-3 && c.center.distance(at) < 0.5 =>
            {
                Some(c.fill)
            }
            egui::Shape::Vec(shapes) => shapes.iter().find_map(|s| find(s, at)),
            _ => None,
        }
    }
    harness.output().shapes.iter().find_map(|c| find(&c.shape, at))
}
