//! The creatures' generated bodies: closed, connected, skinned, with their features.

use std::collections::HashMap;

use esk_creatures::Creature;
use esk_creatures::mesh::CreatureMesh;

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

/// A small CPU rasteriser: orthographic three-quarter view, z-buffer, Lambert shading.
fn render(mesh: &CreatureMesh, width: usize, height: usize) -> Vec<u8> {
    render_fitted(mesh, width, height, None).0
}

/// Renders `mesh` framed by `fit` (view-space centre and pixels per unit), or fitted to the
/// image; returns the image and the framing used.
fn render_fitted(
    mesh: &CreatureMesh,
    width: usize,
    height: usize,
    fit: Option<(glam::DVec3, f64)>,
) -> (Vec<u8>, (glam::DVec3, f64)) {
    let view = glam::DQuat::from_rotation_x(0.35) * glam::DQuat::from_rotation_y(-0.8);
    render_seen(mesh, width, height, fit, view)
}

/// [`render_fitted`] seen through `view` (world to view rotation; +y up, +z toward the eye).
fn render_seen(
    mesh: &CreatureMesh,
    width: usize,
    height: usize,
    fit: Option<(glam::DVec3, f64)>,
    view: glam::DQuat,
) -> (Vec<u8>, (glam::DVec3, f64)) {
    use glam::DVec3;
    let points: Vec<DVec3> = mesh.positions.iter().map(|p| view * *p).collect();
    let (lo, hi) = points
        .iter()
        .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let (centre, scale) = fit.unwrap_or((
        (lo + hi) * 0.5,
        0.9 * (width as f64 / (hi.x - lo.x)).min(height as f64 / (hi.y - lo.y)),
    ));
    let screen = |p: DVec3| {
        DVec3::new(
            width as f64 / 2.0 + (p.x - centre.x) * scale,
            height as f64 / 2.0 - (p.y - centre.y) * scale,
            p.z,
        )
    };
    let light = DVec3::new(-0.4, 0.7, 0.6).normalize();
    let mut depth = vec![f64::NEG_INFINITY; width * height];
    let mut image = vec![0u8; width * height * 3];
    for pixel in image.chunks_mut(3) {
        pixel.copy_from_slice(&[236, 232, 224]);
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| screen(points[i as usize]));
        let normal = (view
            * (mesh.positions[t[1] as usize] - mesh.positions[t[0] as usize])
                .cross(mesh.positions[t[2] as usize] - mesh.positions[t[0] as usize]))
        .normalize_or_zero();
        if normal.z <= 0.0 {
            continue; // facing away
        }
        let vertex_normals = t.map(|i| view * mesh.normals[i as usize]);
        let (x0, x1) = (
            a.x.min(b.x).min(c.x).floor().max(0.0) as usize,
            (a.x.max(b.x).max(c.x).ceil() as usize).min(width - 1),
        );
        let (y0, y1) = (
            a.y.min(b.y).min(c.y).floor().max(0.0) as usize,
            (a.y.max(b.y).max(c.y).ceil() as usize).min(height - 1),
        );
        let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if area.abs() < 1e-12 {
            continue;
        }
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = ((b.x - px) * (c.y - py) - (b.y - py) * (c.x - px)) / area;
                let w1 = ((c.x - px) * (a.y - py) - (c.y - py) * (a.x - px)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * a.z + w1 * b.z + w2 * c.z;
                let i = y * width + x;
                if z > depth[i] {
                    depth[i] = z;
                    // Smooth shading from the interpolated vertex normals.
                    let n =
                        (vertex_normals[0] * w0 + vertex_normals[1] * w1 + vertex_normals[2] * w2)
                            .normalize_or_zero();
                    let shade = 0.25 + 0.75 * n.dot(light).max(0.0);
                    let colour = [
                        (70.0 + 120.0 * shade) as u8,
                        (110.0 + 120.0 * shade) as u8,
                        (60.0 + 90.0 * shade) as u8,
                    ];
                    image[i * 3..i * 3 + 3].copy_from_slice(&colour);
                }
            }
        }
    }
    (image, (centre, scale))
}

#[test]
fn renders_of_every_creature_for_the_readme() {
    let (width, height) = (320, 200);
    let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/creatures");
    std::fs::create_dir_all(&docs).expect("docs folder");
    for creature in Creature::ALL {
        let image = render(&creature.mesh(), width, height);
        let covered = image.chunks(3).filter(|p| p != &[236, 232, 224]).count();
        assert!(
            covered * 20 > width * height,
            "{}: the body covers only {covered} pixels",
            creature.name()
        );
        let path = docs.join(format!("{}.png", creature.name()));
        let file = std::io::BufWriter::new(std::fs::File::create(&path).expect("png file"));
        let mut encoder = png::Encoder::new(file, width as u32, height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.write_header().expect("png header").write_image_data(&image).expect("png data");
    }
}

/// Six frames of the crawling iguana demo's baked clip, skinned on the CPU, side by side: half a
/// gait cycle apart in pairs, so the diagonal pairs of feet can be seen swapping.
#[test]
fn a_filmstrip_of_the_crawling_iguana_for_the_readme() {
    let frames = [300, 306, 312, 318, 324, 330];
    filmstrip(
        esk_creatures::Demo::Iguana,
        "pelvis",
        &frames,
        (300, 120, 0.95),
        "iguana_filmstrip.png",
    );
}

/// The story demo standing, walking, running and stopping, two frames of each part.
#[test]
fn a_filmstrip_of_the_story_for_the_readme() {
    let frames = [20, 100, 112, 210, 218, 300, 350];
    filmstrip(esk_creatures::Demo::Story, "hips", &frames, (150, 230, 0.8), "story_filmstrip.png");
}

/// Frames of `demo`'s baked clip skinned on the CPU, side by side in `docs/demos/<file>`, the
/// camera following `follow` over the ground, framed by the first frame scaled by `zoom`.
fn filmstrip(
    demo: esk_creatures::Demo,
    follow: &str,
    frames: &[usize],
    (width, height, zoom): (usize, usize, f64),
    file: &str,
) {
    use esk_core::Session;
    use esk_rig::local_to_model;
    use glam::{DAffine3, DVec3};

    let (character, project) = demo.build();
    let session = Session::new(project, character.clone()).expect("demo");
    let baked = crate::bake_session(&session, 1);
    let mesh = demo.creature().mesh();
    let mut strip = vec![0u8; width * frames.len() * height * 3];
    let mut fit = None;
    let follow = character.skeleton.find(follow).expect("the joint to follow").index();
    for (k, &frame) in frames.iter().enumerate() {
        let mut model = vec![DAffine3::IDENTITY; character.skeleton.len()];
        local_to_model(&character.skeleton, &baked.joints[frame], &mut model);
        // Follow the creature as it travels: keep the joint in the middle of every frame.
        let at = model[follow].translation;
        let follow = DVec3::new(at.x, 0.0, at.z);
        let posed = skinned(&mesh, &character, &model, follow);
        // The first frame sets the framing (with room for the limbs' swing) for all.
        let (mut image, used) = render_fitted(&posed, width, height, fit);
        if fit.is_none() {
            fit = Some((used.0, used.1 * zoom));
            image = render_fitted(&posed, width, height, fit).0;
        }
        for y in 0..height {
            let row = &image[y * width * 3..(y + 1) * width * 3];
            let at = (y * width * frames.len() + k * width) * 3;
            strip[at..at + width * 3].copy_from_slice(row);
        }
    }
    let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/demos");
    std::fs::create_dir_all(&docs).expect("docs folder");
    let file = std::fs::File::create(docs.join(file)).expect("create");
    let mut encoder = png::Encoder::new(
        std::io::BufWriter::new(file),
        (width * frames.len()) as u32,
        height as u32,
    );
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header().expect("png header").write_image_data(&strip).expect("png data");
    // Something was drawn in every frame.
    for k in 0..frames.len() {
        let background = [236u8, 232, 224];
        let drawn = (0..height).any(|y| {
            let at = (y * width * frames.len() + k * width + width / 2) * 3;
            strip[at..at + 3] != background
        });
        assert!(drawn, "frame {k} is empty");
    }
}

/// The iguana with its curve tail (#21) bent into an S by its four control points, seen from
/// above with the control points marked: the README's picture. The chain follows the curve, so
/// the tail's bend changes side.
#[test]
fn the_curve_tail_bent_into_an_s_for_the_readme() {
    use esk_core::Evaluator;
    use glam::{DQuat, DVec3};

    let (character, mut setup) = esk_creatures::iguana_setup();
    esk_creatures::curve_tail(&character, &mut setup);
    let evaluator = Evaluator::new(&character, &setup).expect("compiles");
    let mut buffers = evaluator.buffers();
    evaluator.evaluate(&evaluator.rest_input(), &mut buffers);
    let slot = |name: &str| {
        evaluator.manipulator_slot(setup.manipulator_by_name(name).expect(name)).expect("slot")
    };
    let points: Vec<usize> = (0..4).map(|i| slot(&format!("tail_curve_p{i}"))).collect();
    // Sideways in the points' frame: across the tail, in the ground plane.
    let along = buffers.values[points[3]].translation - buffers.values[points[0]].translation;
    let side = along.cross(DVec3::Y).normalize() * 0.35 * along.length();
    buffers.values[points[1]].translation += side;
    buffers.values[points[2]].translation -= side;
    evaluator.pose_from_values(&mut buffers);
    let model = buffers.model_from_joint.clone();
    let skeleton = &character.skeleton;
    let tail: Vec<DVec3> = (1..=7)
        .map(|i| model[skeleton.find(&format!("tail{i}")).expect("tail joint").index()].translation)
        .collect();
    let turns: Vec<f64> =
        tail.windows(3).map(|w| (w[1] - w[0]).cross(w[2] - w[1]).dot(DVec3::Y)).collect();
    assert!(turns.iter().any(|t| *t > 1e-6) && turns.iter().any(|t| *t < -1e-6), "an S: {turns:?}");

    let posed = skinned(&Creature::Iguana.mesh(), &character, &model, DVec3::ZERO);
    let (width, height) = (360, 300);
    let view = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
    let (mut image, (centre, scale)) = render_seen(&posed, width, height, None, view);
    // The control points (in the root's frame) marked as dark squares.
    let space = setup.manipulator(setup.manipulator_by_name("tail_curve_p0").unwrap()).unwrap();
    let esk_core::ManipulatorKind::Locator { parent, axes, .. } = space.kind else {
        panic!("a locator")
    };
    let frame = esk_core::locator_frame(parent.map(|p| &model[p.index()]), axes);
    for p in &points {
        let world = frame.transform_point3(buffers.values[*p].translation);
        let v = view * world;
        let (x, y) = (
            width as f64 / 2.0 + (v.x - centre.x) * scale,
            height as f64 / 2.0 - (v.y - centre.y) * scale,
        );
        for dy in -3i64..=3 {
            for dx in -3i64..=3 {
                let (px, py) = (x as i64 + dx, y as i64 + dy);
                if (0..width as i64).contains(&px) && (0..height as i64).contains(&py) {
                    let i = (py as usize * width + px as usize) * 3;
                    image[i..i + 3].copy_from_slice(&[200, 60, 40]);
                }
            }
        }
    }
    let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/demos");
    std::fs::create_dir_all(&docs).expect("docs folder");
    let file = std::fs::File::create(docs.join("curve_tail.png")).expect("create");
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header().expect("png header").write_image_data(&image).expect("png data");
}

/// `mesh` skinned on the CPU to the pose `model_from_joint`, moved by `-offset`.
fn skinned(
    mesh: &CreatureMesh,
    character: &esk_core::Character,
    model_from_joint: &[glam::DAffine3],
    offset: glam::DVec3,
) -> CreatureMesh {
    use esk_rig::{skin_vertices, skinning_matrices};
    use glam::Vec3;
    let joints: Vec<usize> = (0..character.skeleton.len()).collect();
    let inverse_bind: Vec<glam::DAffine3> =
        character.rest_model.iter().map(|m| m.inverse()).collect();
    let mut skin = vec![glam::Affine3A::IDENTITY; joints.len()];
    skinning_matrices(model_from_joint, &joints, &inverse_bind, &mut skin);
    let bind_positions: Vec<Vec3> = mesh.positions.iter().map(|p| p.as_vec3()).collect();
    let bind_normals: Vec<Vec3> = mesh.normals.iter().map(|n| n.as_vec3()).collect();
    let (mut positions, mut normals) = (bind_positions.clone(), bind_normals.clone());
    skin_vertices(
        &skin,
        &mesh.influences,
        &bind_positions,
        &bind_normals,
        &mut positions,
        &mut normals,
    );
    CreatureMesh {
        positions: positions.iter().map(|p| p.as_dvec3() - offset).collect(),
        normals: normals.iter().map(|n| n.as_dvec3()).collect(),
        triangles: mesh.triangles.clone(),
        influences: mesh.influences.clone(),
    }
}
