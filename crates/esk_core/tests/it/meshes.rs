//! The creatures' generated bodies: closed, connected, skinned, with their features.

use std::collections::HashMap;

use esk_core::creatures::Creature;
use esk_core::creatures::mesh::CreatureMesh;

fn edges_shared_by_two(mesh: &CreatureMesh) -> bool {
    let mut count: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &mesh.triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    count.values().all(|c| *c == 2)
}

fn connected(mesh: &CreatureMesh) -> bool {
    let n = mesh.positions.len();
    let mut neighbours = vec![Vec::new(); n];
    for t in &mesh.triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            neighbours[a as usize].push(b as usize);
            neighbours[b as usize].push(a as usize);
        }
    }
    let mut seen = vec![false; n];
    let mut stack = vec![0];
    seen[0] = true;
    while let Some(v) = stack.pop() {
        for &w in &neighbours[v] {
            if !seen[w] {
                seen[w] = true;
                stack.push(w);
            }
        }
    }
    seen.iter().all(|s| *s)
}

/// Features: points (model space) the surface must come close to, with a tolerance.
fn features(creature: Creature) -> Vec<(&'static str, f64)> {
    match creature {
        Creature::Iguana => vec![
            ("tail7", 0.03),
            ("l_toe", 0.03),
            ("r_toe", 0.03),
            ("l_finger", 0.03),
            ("r_finger", 0.03),
            ("jaw", 0.03),
        ],
        Creature::Fish => vec![("tail_fin", 0.03), ("dorsal_fin", 0.03)],
        Creature::Mouse => vec![("l_ear", 0.05), ("r_ear", 0.05), ("tail6", 0.03)],
        Creature::Humanoid => vec![("head", 0.15), ("l_hand", 0.08), ("r_toe", 0.08)],
    }
}

#[test]
fn every_creature_has_one_closed_connected_skinned_body() {
    for creature in Creature::ALL {
        let mesh = creature.mesh();
        let built = creature.build();
        let n = mesh.positions.len();
        eprintln!("{}: {n} vertices, {} triangles", creature.name(), mesh.triangles.len());
        assert!((3000..=10_000).contains(&n), "{}: {n} vertices", creature.name());
        assert!(
            edges_shared_by_two(&mesh),
            "{}: an edge is not shared by exactly two triangles",
            creature.name()
        );
        assert!(connected(&mesh), "{}: not one piece", creature.name());
        // Outward normals: the surface encloses positive volume (divergence theorem).
        let volume: f64 = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        assert!(volume > 0.0, "{}: inside out", creature.name());
        for influence in &mesh.influences {
            assert!((influence.weights.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            assert!(
                influence.joints.iter().all(|j| (*j as usize) < built.character.skeleton.len())
            );
        }
        for (joint, tolerance) in features(creature) {
            let at = built.character.rest_model
                [built.character.skeleton.find(joint).expect(joint).index()]
            .translation;
            let nearest =
                mesh.positions.iter().map(|p| p.distance(at)).fold(f64::INFINITY, f64::min);
            assert!(
                nearest < tolerance,
                "{}: no surface near {joint} ({nearest})",
                creature.name()
            );
        }
    }
}

#[test]
fn joints_blend_between_their_bones() {
    let creature = Creature::Iguana;
    let mesh = creature.mesh();
    let built = creature.build();
    let s = &built.character.skeleton;
    // Articulations along the body and legs: surface near them is weighted to two joints.
    for joint in ["spine2", "spine3", "tail3", "l_shin", "r_forearm", "neck"] {
        let at = built.character.rest_model[s.find(joint).expect(joint).index()].translation;
        // The ring of surface around the joint: within 1.3 × the nearest surface distance.
        let nearest = mesh.positions.iter().map(|p| p.distance(at)).fold(f64::INFINITY, f64::min);
        let near: Vec<usize> = (0..mesh.positions.len())
            .filter(|i| mesh.positions[*i].distance(at) < 1.3 * nearest)
            .collect();
        let blended = near
            .iter()
            .filter(|i| mesh.influences[**i].weights.iter().filter(|w| **w > 0.05).count() >= 2)
            .count();
        assert!(
            blended * 2 >= near.len(),
            "{joint}: only {blended} of {} nearby vertices blend two joints",
            near.len()
        );
    }
}
