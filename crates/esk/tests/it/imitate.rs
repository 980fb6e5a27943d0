//! `esk imitate` on real motion capture: the three clips run with no flags but 02_03's frame
//! time; key poses are few and automatic; the imitation passes exactly through them and only
//! interpolates elsewhere; the tail-less kernels show the paper's extrapolation failure.

use crate::{esk, testdata};

/// The same clip at the paper's key-pose budget (Table 1): each set has exactly its count of
/// key poses, and the Table 2 block's figures are the README's.
#[allow(clippy::unwrap_used)] // test helper
fn at_the_papers_budget(test: &str, title: &str, args: &[&str]) {
    let args: Vec<&str> = args.iter().copied().chain(["--key-poses", "paper"]).collect();
    let Some(r) = imitate(test, &args) else { return };
    let counts: Vec<(String, usize)> = r["sets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (s["name"].as_str().unwrap().to_owned(), s["key_frames"].as_array().unwrap().len())
        })
        .collect();
    // At most Table 1's counts (fewer only where a set's pose never changes: RobotExpressive's
    // spine), the limbs' exactly.
    let wanted = [("Spine", 3), ("Legs", 4), ("Arms", 4), ("Head", 3)];
    for ((name, count), (wanted_name, budget)) in counts.iter().zip(wanted) {
        assert_eq!(name, wanted_name);
        assert!((1..=budget).contains(count), "{title}: {name} has {count} key poses");
        assert!(*count == budget || name == "Spine" || name == "Head", "{title}: {name} {count}");
    }
    crate::corpus::check_table2_at_papers_budget(title, &args, &r);
}

/// IK cells' mean MAPE of the Hardy + tail variant (`exaggerated` or natural).
fn ik_cells(r: &serde_json::Value, exaggerated: bool) -> f64 {
    r["variants"]
        .as_array()
        .expect("variants")
        .iter()
        .find(|v| v["kernel"] == "hardy" && v["tail"] == true && v["exaggerated"] == exaggerated)
        .and_then(|v| v["table2"]["ik_mean_mape"].as_f64())
        .expect("hardy+t")
}

#[test]
fn keys_where_eq_9_divides_by_little_lower_the_cmu_cells_at_six_per_set() {
    // Issue #17 §2: `--key-choice relative` weighs each frame's miss as Eq. 9 weighs an error
    // there. At six key poses per set it lowers both CMU clips' IK-cell MAPE, natural and
    // exaggerated, below the default choice's; at the paper's budget the figures are locked
    // as measured (the walk's get worse: four keys cannot cover both extremes and crossings).
    for (title, args) in [
        ("CMU 02_03 run", &["bvh/cmu_02_03_run.bvh", "--frame-time", "0.0083333"][..]),
        ("CMU 02_01 walk", &["bvh/cmu_02_01_walk.bvh"][..]),
    ] {
        let Some(simplify) = imitate("relative keys", args) else { return };
        for budget in ["6", "paper"] {
            let args: Vec<&str> = args
                .iter()
                .copied()
                .chain(["--key-poses", budget, "--key-choice", "relative"])
                .collect();
            let Some(r) = imitate("relative keys", &args) else { return };
            assert_eq!(r["options"]["key_choice"], "Relative");
            if budget == "6" {
                for exaggerated in [false, true] {
                    let (with, without) =
                        (ik_cells(&r, exaggerated), ik_cells(&simplify, exaggerated));
                    assert!(with < without, "{title}: relative {with:.2} vs simplify {without:.2}");
                }
            }
            crate::corpus::check_table2_relative(title, budget, &args, &r);
        }
    }
}

fn imitate(test: &str, args: &[&str]) -> Option<serde_json::Value> {
    let dir = testdata::data_dir(test)?;
    let mut command = esk();
    command.arg("imitate").arg(dir.join(args[0])).args(&args[1..]).arg("--json");
    let output = command.output().expect("run esk");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    Some(serde_json::from_slice(&output.stdout).expect("json"))
}

#[allow(clippy::unwrap_used)] // test helper: a missing field is a failed test
fn mean(result: &serde_json::Value, kernel: &str, tail: bool, exaggerated: bool, key: &str) -> f64 {
    result["variants"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["kernel"] == kernel && v["tail"] == tail && v["exaggerated"] == exaggerated)
        .and_then(|v| v[key].as_f64())
        .expect("variant")
}

#[allow(clippy::unwrap_used)] // test helper
fn check(name: &str, result: &serde_json::Value) {
    let cycle = result["cycle_frames"].as_u64().unwrap() as usize;
    let sets = result["sets"].as_array().unwrap();
    let names: Vec<&str> = sets.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["Spine", "Legs", "Arms", "Head"]);
    for set in sets {
        let frames: Vec<usize> = set["key_frames"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_u64().unwrap() as usize)
            .collect();
        assert!(!frames.is_empty() && frames.len() <= 6, "{name}: {set}");
        assert!(frames.iter().all(|&f| f < cycle));
        // At its key frames the imitation (Hardy + tail, natural) is the clip, to rounding.
        for manipulator in set["manipulators"].as_array().unwrap() {
            let prefix = format!("{}.", manipulator.as_str().unwrap());
            for curve in result["curves"].as_array().unwrap() {
                if !curve["channel"].as_str().unwrap().starts_with(&prefix) {
                    continue;
                }
                let (original, imitated) =
                    (curve["clip"].as_array().unwrap(), curve["imitation"].as_array().unwrap());
                for &f in &frames {
                    let (o, i) = (original[f].as_f64().unwrap(), imitated[f].as_f64().unwrap());
                    assert!(
                        (o - i).abs() < 1e-6 * (1.0 + o.abs()),
                        "{name} {} frame {f}: {o} vs {i}",
                        curve["channel"]
                    );
                }
            }
        }
    }
    // Exaggerated, the tail-less kernels cannot extrapolate: each is worse than with its tail.
    for kernel in ["linear", "gaussian", "hardy"] {
        let (without, with) = (
            mean(result, kernel, false, true, "mean_mae_percent"),
            mean(result, kernel, true, true, "mean_mae_percent"),
        );
        eprintln!(
            "{name} exaggerated {kernel}: MAE {without:.2} % of range without the tail, {with:.2} % with"
        );
        assert!(without > with, "{name}: {kernel} without the tail {without} vs {with}");
    }
    eprintln!(
        "{name}: Hardy + tail MAPE {:.2} % natural, {:.2} % exaggerated",
        mean(result, "hardy", true, false, "mean_mape"),
        mean(result, "hardy", true, true, "mean_mape")
    );
}

#[test]
fn imitates_the_cmu_run_with_its_true_frame_time() {
    let Some(r) = imitate("imitate run", &["bvh/cmu_02_03_run.bvh", "--frame-time", "0.0083333"])
    else {
        return;
    };
    // A running stride at 120 fps: about 0.7 s.
    let seconds = r["cycle_frames"].as_f64().unwrap() / r["fps"].as_f64().unwrap();
    assert!((0.5..1.0).contains(&seconds), "{seconds} s");
    check("02_03 run", &r);
    crate::corpus::check_imitation("CMU 02_03 run", &r);
    at_the_papers_budget(
        "imitate run",
        "CMU 02_03 run",
        &["bvh/cmu_02_03_run.bvh", "--frame-time", "0.0083333"],
    );
}

#[test]
fn imitates_the_cgspeed_walk_skipping_its_t_pose() {
    let Some(r) = imitate("imitate walk", &["bvh/cmu_02_01_walk.bvh"]) else { return };
    assert!(r["cycle_start"].as_u64().unwrap() >= 1, "the T-pose frame is not in the cycle");
    let seconds = r["cycle_frames"].as_f64().unwrap() / r["fps"].as_f64().unwrap();
    assert!((0.8..1.5).contains(&seconds), "a walking stride: {seconds} s");
    check("02_01 walk", &r);
    crate::corpus::check_imitation("CMU 02_01 walk", &r);
    at_the_papers_budget("imitate walk", "CMU 02_01 walk", &["bvh/cmu_02_01_walk.bvh"]);
}

#[test]
fn imitates_robot_expressive_running() {
    let Some(r) = imitate("imitate robot", &["gltf/RobotExpressive.glb", "--clip-name", "Running"])
    else {
        return;
    };
    check("RobotExpressive Running", &r);
    crate::corpus::check_imitation("RobotExpressive Running", &r);
    at_the_papers_budget(
        "imitate robot",
        "RobotExpressive Running",
        &["gltf/RobotExpressive.glb", "--clip-name", "Running"],
    );
}

#[test]
fn a_cycle_puppet_of_the_cmu_walk_plays_it_as_well_as_the_hardy_imitation() {
    // Issue #19 §6: 8 phases on a ring, the controller once round at constant speed over the
    // cycle; halfway between markers its error is no larger than the Hardy + tail imitation's
    // (over every cycle frame) in the same run, and the phase seam changes the pose by no more
    // than the clip's largest frame-to-frame change.
    let Some(r) = imitate("puppet", &["bvh/cmu_02_01_walk.bvh"]) else { return };
    let puppet = &r["puppet"];
    assert_eq!(puppet["phases"], 8);
    let mae = puppet["mae_percent"].as_f64().expect("mae");
    let hardy = mean(&r, "hardy", true, false, "mean_mae_percent");
    assert!(mae <= hardy, "puppet {mae:.2} % vs hardy+t {hardy:.2} %");
    let seam = puppet["seam_ratio"].as_f64().expect("seam");
    assert!(seam <= 1.0, "the seam changes {seam:.2}× the clip's largest frame step");
}

#[test]
fn esk_setup_cycle_set_makes_a_ring_puppet_in_its_bank_and_refuses_another_skeleton() {
    let Some(data) = testdata::data_dir("cycle-set") else { return };
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cycle-set");
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).expect("dir");
    let project = dir.join("walk.esk.json");
    let walk = data.join("bvh/cmu_02_01_walk.bvh");
    let ok = |command: &mut std::process::Command| {
        let output = command.output().expect("run esk");
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        String::from_utf8_lossy(&output.stderr).into_owned()
    };
    ok(esk().arg("new").arg(&project).arg("--character").arg(&walk).arg("--empty"));
    let said = ok(esk()
        .args(["setup"])
        .arg(&project)
        .arg("cycle-set")
        .arg(&walk)
        .args(["--name", "Walk", "--bank", "walk"]));
    assert!(said.contains("cycle set \"Walk\" in bank \"walk\""), "{said}");
    let opened = esk_io::project::open(&project).expect("opens");
    let setup = &opened.project.setup;
    let bank = setup.bank_by_name("walk").expect("the bank was made");
    let set = setup.set(setup.set_by_name("Walk").expect("the set")).expect("set");
    assert_eq!(set.bank, bank);
    assert_eq!(set.markers.len(), 16, "8 phases, each on both rings");
    // The inner ring: 8 markers round the controller's rest position in the x–z plane.
    let radii: Vec<f64> =
        set.markers.iter().map(|m| (m.position - set.controller).length()).collect();
    for k in 0..8 {
        assert!((radii[k + 8] / radii[k] - 1.5).abs() < 1e-12, "outer ring 1.5× the inner");
        assert!((m_y(set, k) - set.controller.y).abs() < 1e-12);
    }
    // The run is another skeleton (its joints are named otherwise): refused, file unchanged.
    let before = std::fs::read(&project).expect("read");
    let output = esk()
        .arg("setup")
        .arg(&project)
        .arg("cycle-set")
        .arg(data.join("bvh/cmu_02_03_run.bvh"))
        .args(["--name", "Run"])
        .output()
        .expect("run esk");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("joint 0 is \"hip\" in the clip, \"Hips\" in the character"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&project).expect("read"), before);
}

fn m_y(set: &esk_core::SpatialSet, k: usize) -> f64 {
    set.markers[k].position.y
}
