//! Creature bodies: one generator of blended capsule profiles along bones (metaballs), turned
//! into a closed, connected, skinned triangle surface by marching tetrahedra.

use std::collections::HashMap;

use esk_rig::{Influences, JointId, Skeleton};
use glam::{DAffine3, DVec3};

/// One body part: a capsule from a joint to a point (its child or a tip), radii at both ends,
/// squashed across the bone for fins and ears.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// The joint that moves this part (its skin influence).
    pub joint: JointId,
    /// The start, model space at rest.
    pub start: DVec3,
    /// The end, model space at rest.
    pub end: DVec3,
    /// Radii at the start and the end, metres.
    pub radius: (f64, f64),
    /// Thickness factor across the bone along model-space `flat_axis` (1 = round, < 1 flat).
    pub flatness: f64,
    /// The model-space axis along which the part is flattened.
    pub flat_axis: DVec3,
    /// Parts of one group (a run of nearly straight bones: a spine, a tail, a limb segment)
    /// join as a union, without the bulge that adding their fields makes at every joint;
    /// groups blend into each other by adding.
    pub group: usize,
}

/// A generated surface in the bind (rest) pose, model space.
#[derive(Debug, Clone, PartialEq)]
pub struct CreatureMesh {
    /// Vertex positions, model space.
    pub positions: Vec<DVec3>,
    /// Unit vertex normals, model space.
    pub normals: Vec<DVec3>,
    /// Counter-clockwise (outward-facing) triangles of vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Up to four joints per vertex, weights summing to 1.
    pub influences: Vec<Influences>,
}

/// The metaball falloff reaches zero at this multiple of a part's radius.
const REACH: f64 = 1.6;

impl Blob {
    /// A round part between two points.
    pub fn capsule(joint: JointId, start: DVec3, end: DVec3, radius: (f64, f64)) -> Self {
        Self { joint, start, end, radius, flatness: 1.0, flat_axis: DVec3::X, group: 0 }
    }

    /// Distance from `p` to the part's axis, in units of the local radius, and the position
    /// along it (0 at the start, 1 at the end).
    fn normalised_distance(&self, p: DVec3) -> (f64, f64) {
        let axis = self.end - self.start;
        let t = ((p - self.start).dot(axis) / axis.length_squared().max(1e-18)).clamp(0.0, 1.0);
        let mut offset = p - (self.start + axis * t);
        if self.flatness < 1.0 {
            let across = self.flat_axis.normalize_or_zero();
            offset += across * offset.dot(across) * (1.0 / self.flatness - 1.0);
        }
        let radius = self.radius.0 + (self.radius.1 - self.radius.0) * t;
        (offset.length() / radius.max(1e-9), t)
    }
}

/// The metaball field `(1 − (d/R)²)³` of a normalised distance, 0 beyond `R = REACH`.
fn falloff(d: f64) -> f64 {
    let x = d / REACH;
    if x >= 1.0 { 0.0 } else { (1.0 - x * x).powi(3) }
}

/// The iso-level that puts a lone part's surface at exactly its radius.
fn iso_level() -> f64 {
    let x = 1.0 / REACH;
    (1.0 - x * x).powi(3)
}

/// The summed field of the groups, each group's field that of its nearest part. `blobs` must
/// be sorted by group.
fn field(blobs: &[Blob], p: DVec3) -> f64 {
    let mut total = 0.0;
    let mut group = None;
    let mut nearest = f64::INFINITY;
    for blob in blobs {
        if group != Some(blob.group) {
            total += falloff(nearest);
            group = Some(blob.group);
            nearest = f64::INFINITY;
        }
        nearest = nearest.min(blob.normalised_distance(p).0);
    }
    total + falloff(nearest)
}

/// Polygonises the blended parts with marching tetrahedra, refining the grid until the surface
/// has between `min_vertices` and `max_vertices` vertices, then skins it to the parts' joints.
pub fn generate(blobs: &[Blob], min_vertices: usize, max_vertices: usize) -> CreatureMesh {
    let mut sorted = blobs.to_vec();
    sorted.sort_by_key(|b| b.group);
    let blobs = sorted.as_slice();
    let (lo, hi) = blobs.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), b| {
            let reach = DVec3::splat(REACH * b.radius.0.max(b.radius.1));
            (lo.min(b.start - reach).min(b.end - reach), hi.max(b.start + reach).max(b.end + reach))
        },
    );
    let mut cell = ((hi - lo).x * (hi - lo).y * (hi - lo).z / 200_000.0).cbrt();
    let mut mesh = polygonise(blobs, lo, hi, cell);
    for _ in 0..12 {
        let n = mesh.positions.len();
        if n > max_vertices {
            cell *= (n as f64 / (0.8 * max_vertices as f64)).sqrt();
        } else if n < min_vertices {
            cell *= (n as f64 / (1.25 * min_vertices as f64)).sqrt();
        } else {
            break;
        }
        mesh = polygonise(blobs, lo, hi, cell);
    }
    keep_largest_component(&mut mesh);
    mesh.influences = mesh.positions.iter().map(|p| influences(blobs, *p)).collect();
    mesh
}

/// Drops islands a coarse grid can leave off thin parts, keeping the largest connected piece.
fn keep_largest_component(mesh: &mut CreatureMesh) {
    let n = mesh.positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in &mesh.triangles {
        for k in 1..3 {
            let (a, b) = (root(&mut parent, t[0] as usize), root(&mut parent, t[k] as usize));
            parent[a] = b;
        }
    }
    let mut size = vec![0usize; n];
    for i in 0..n {
        let r = root(&mut parent, i);
        size[r] += 1;
    }
    let Some(largest) = (0..n).max_by_key(|i| size[*i]) else { return };
    let mut remap = vec![u32::MAX; n];
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for (i, slot) in remap.iter_mut().enumerate() {
        if root(&mut parent, i) == largest {
            *slot = positions.len() as u32;
            positions.push(mesh.positions[i]);
            normals.push(mesh.normals[i]);
        }
    }
    mesh.triangles.retain(|t| remap[t[0] as usize] != u32::MAX);
    mesh.triangles.iter_mut().for_each(|t| *t = t.map(|i| remap[i as usize]));
    mesh.positions = positions;
    mesh.normals = normals;
}

/// Freudenthal split of a cube into six tetrahedra around the 0–6 diagonal; every cube splits
/// the same way, so neighbouring faces match and the surface is watertight.
const TETRAHEDRA: [[usize; 4]; 6] =
    [[0, 5, 1, 6], [0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6]];
const CORNERS: [[usize; 3]; 8] =
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]];

fn polygonise(blobs: &[Blob], lo: DVec3, hi: DVec3, cell: f64) -> CreatureMesh {
    let dims = ((hi - lo) / cell).ceil().as_uvec3() + glam::UVec3::splat(2);
    let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
    let level = iso_level();
    let index = |x: usize, y: usize, z: usize| x + nx * (y + ny * z);
    let point = |x: usize, y: usize, z: usize| {
        lo + DVec3::new(x as f64, y as f64, z as f64) * cell - DVec3::splat(cell * 0.5)
    };
    // Values never sit exactly on the level, so no surface vertex falls on a grid node.
    let values: Vec<f64> = (0..nx * ny * nz)
        .map(|i| {
            let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
            let v = field(blobs, point(x, y, z)) - level;
            if v.abs() < 1e-12 { 1e-12 } else { v }
        })
        .collect();
    let mut mesh = CreatureMesh {
        positions: Vec::new(),
        normals: Vec::new(),
        triangles: Vec::new(),
        influences: Vec::new(),
    };
    let mut edge_vertex: HashMap<(usize, usize), u32> = HashMap::new();
    for z in 0..nz - 1 {
        for y in 0..ny - 1 {
            for x in 0..nx - 1 {
                let corner = |c: usize| {
                    let [dx, dy, dz] = CORNERS[c];
                    index(x + dx, y + dy, z + dz)
                };
                for tet in TETRAHEDRA {
                    let ids = tet.map(corner);
                    let inside: Vec<usize> =
                        ids.iter().copied().filter(|i| values[*i] > 0.0).collect();
                    let outside: Vec<usize> =
                        ids.iter().copied().filter(|i| values[*i] <= 0.0).collect();
                    if inside.is_empty() || outside.is_empty() {
                        continue;
                    }
                    let mut vertex = |a: usize, b: usize, mesh: &mut CreatureMesh| {
                        let key = (a.min(b), a.max(b));
                        *edge_vertex.entry(key).or_insert_with(|| {
                            let at = |i: usize| point(i % nx, (i / nx) % ny, i / (nx * ny));
                            let t = values[a] / (values[a] - values[b]);
                            mesh.positions.push(at(a).lerp(at(b), t));
                            (mesh.positions.len() - 1) as u32
                        })
                    };
                    let anchor = {
                        let i = inside[0];
                        point(i % nx, (i / nx) % ny, i / (nx * ny))
                    };
                    let triangles: Vec<[u32; 3]> = match (inside.len(), outside.len()) {
                        (1, 3) => vec![[0, 1, 2].map(|k| vertex(inside[0], outside[k], &mut mesh))],
                        (3, 1) => vec![[0, 1, 2].map(|k| vertex(inside[k], outside[0], &mut mesh))],
                        _ => {
                            let q = [
                                vertex(inside[0], outside[0], &mut mesh),
                                vertex(inside[0], outside[1], &mut mesh),
                                vertex(inside[1], outside[1], &mut mesh),
                                vertex(inside[1], outside[0], &mut mesh),
                            ];
                            vec![[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
                        }
                    };
                    for mut t in triangles {
                        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                        // Outward: away from the inside corner of this tetrahedron.
                        if (b - a).cross(c - a).dot((a + b + c) / 3.0 - anchor) < 0.0 {
                            t.swap(1, 2);
                        }
                        mesh.triangles.push(t);
                    }
                }
            }
        }
    }
    mesh.normals = mesh.positions.iter().map(|p| gradient_normal(blobs, *p, cell * 0.25)).collect();
    // Where the blended field is flat the gradient vanishes: use the faces around the vertex.
    let mut face_normals = vec![DVec3::ZERO; mesh.positions.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let n = (b - a).cross(c - a);
        t.iter().for_each(|i| face_normals[*i as usize] += n);
    }
    for (normal, fallback) in mesh.normals.iter_mut().zip(face_normals) {
        if normal.length_squared() < 0.25 {
            *normal = fallback.try_normalize().unwrap_or(DVec3::Y);
        }
    }
    mesh
}

/// The outward normal: minus the field's gradient, by central differences.
fn gradient_normal(blobs: &[Blob], p: DVec3, h: f64) -> DVec3 {
    let d = |axis: DVec3| field(blobs, p + axis * h) - field(blobs, p - axis * h);
    (-DVec3::new(d(DVec3::X), d(DVec3::Y), d(DVec3::Z))).normalize_or_zero()
}

/// Up to four joints, weighted by how close the vertex is to each part's surface.
fn influences(blobs: &[Blob], p: DVec3) -> Influences {
    let mut per_joint: Vec<(JointId, f64)> = Vec::new();
    for blob in blobs {
        let (d, _) = blob.normalised_distance(p);
        // Inverse fourth power of the distance in radii: parts meeting at a joint share it.
        let w = 1.0 / d.max(0.3).powi(4);
        match per_joint.iter_mut().find(|(j, _)| *j == blob.joint) {
            Some((_, total)) => *total += w,
            None => per_joint.push((blob.joint, w)),
        }
    }
    per_joint.sort_by(|a, b| b.1.total_cmp(&a.1));
    per_joint.truncate(4);
    let sum: f64 = per_joint.iter().map(|(_, w)| w).sum();
    let mut out = Influences::default();
    for (k, (joint, w)) in per_joint.iter().enumerate() {
        out.joints[k] = joint.0 as u16;
        out.weights[k] = if sum > 0.0 {
            (w / sum) as f32
        } else if k == 0 {
            1.0
        } else {
            0.0
        };
    }
    out
}

/// Parts along every bone of `skeleton` (joint → child), radii from `radius(joint)`, plus a tip
/// part for each `(joint, tip offset in model space, tip radius)`. A part continues the group
/// of the bone into its joint when it is that joint's straightest continuation (within 50°).
pub fn blobs_along_bones(
    skeleton: &Skeleton,
    rest_model: &[DAffine3],
    radius: impl Fn(&str) -> f64,
    tips: &[(&str, DVec3, f64)],
) -> Vec<Blob> {
    let position = |j: JointId| rest_model[j.index()].translation;
    // Per joint: the group and direction of the bone ending there.
    let mut incoming: Vec<Option<(usize, DVec3)>> = vec![None; skeleton.len()];
    let mut groups = 0;
    let mut blobs = Vec::new();
    let mut add = |joint: JointId,
                   end: DVec3,
                   r: (f64, f64),
                   siblings: &[DVec3],
                   into: Option<(usize, DVec3)>| {
        let direction = (end - position(joint)).normalize_or_zero();
        let continues = into.is_some_and(|(_, into)| {
            let straightest =
                siblings.iter().map(|d| d.dot(into)).fold(f64::NEG_INFINITY, f64::max);
            into.dot(direction) > 50f64.to_radians().cos()
                && into.dot(direction) >= straightest - 1e-12
        });
        let group = match into {
            Some((group, _)) if continues => group,
            _ => {
                groups += 1;
                groups
            }
        };
        let mut blob = Blob::capsule(joint, position(joint), end, r);
        blob.group = group;
        blobs.push(blob);
        (group, direction)
    };
    let tip_offsets = |joint: JointId| -> Vec<DVec3> {
        tips.iter()
            .filter(|(name, ..)| skeleton.find(name) == Some(joint))
            .map(|(_, o, _)| *o)
            .collect()
    };
    for joint in skeleton.joints() {
        let directions: Vec<DVec3> = skeleton
            .children(joint)
            .map(|c| position(c) - position(joint))
            .chain(tip_offsets(joint))
            .map(DVec3::normalize_or_zero)
            .collect();
        for child in skeleton.children(joint) {
            let r = (radius(skeleton.name(joint)), radius(skeleton.name(child)));
            let into = incoming[joint.index()];
            incoming[child.index()] = Some(add(joint, position(child), r, &directions, into));
        }
        for (name, offset, tip_radius) in
            tips.iter().filter(|(name, ..)| skeleton.find(name) == Some(joint))
        {
            let into = incoming[joint.index()];
            add(joint, position(joint) + *offset, (radius(name), *tip_radius), &directions, into);
        }
    }
    blobs
}

/// A tip part: the joint it grows from, its offset (model space) and its end radius.
type Tip = (&'static str, DVec3, f64);

impl crate::Creature {
    /// The creature's body: 3–10k vertices, closed, connected and skinned.
    pub fn mesh(self) -> CreatureMesh {
        let built = self.build();
        let character = &built.character;
        let z = DVec3::Z;
        let y = DVec3::Y;
        let (radius, tips): (fn(&str) -> f64, Vec<Tip>) = match self {
            crate::Creature::Iguana => (
                iguana_radius,
                vec![
                    ("head", z * 0.06, 0.012),
                    ("jaw", DVec3::new(0.0, -0.004, 0.05), 0.008),
                    ("dewlap", DVec3::new(0.0, -0.025, 0.03), 0.006),
                    ("tail7", -z * 0.1, 0.004),
                    ("l_toe", z * 0.03, 0.005),
                    ("r_toe", z * 0.03, 0.005),
                    ("l_finger", z * 0.025, 0.005),
                    ("r_finger", z * 0.025, 0.005),
                ],
            ),
            crate::Creature::Humanoid => (
                humanoid_radius,
                vec![
                    ("head", y * 0.2, 0.08),
                    ("l_hand", DVec3::X * 0.15, 0.035),
                    ("r_hand", -DVec3::X * 0.15, 0.035),
                    ("l_toe", z * 0.06, 0.03),
                    ("r_toe", z * 0.06, 0.03),
                ],
            ),
            crate::Creature::Fish => (
                fish_radius,
                vec![
                    ("jaw", z * 0.03, 0.01),
                    ("tail_fin", -z * 0.08, 0.005),
                    ("dorsal_fin", DVec3::new(0.0, 0.05, -0.04), 0.004),
                    ("l_pectoral_fin", DVec3::new(0.05, -0.01, -0.02), 0.004),
                    ("r_pectoral_fin", DVec3::new(-0.05, -0.01, -0.02), 0.004),
                ],
            ),
            crate::Creature::Mouse => (
                mouse_radius,
                vec![
                    ("head", z * 0.07, 0.02),
                    ("l_ear", DVec3::new(0.02, 0.03, 0.0), 0.03),
                    ("r_ear", DVec3::new(-0.02, 0.03, 0.0), 0.03),
                    ("tail6", -z * 0.08, 0.004),
                    ("l_toe", z * 0.03, 0.01),
                    ("r_toe", z * 0.03, 0.01),
                    ("l_hand", DVec3::X * 0.03, 0.012),
                    ("r_hand", -DVec3::X * 0.03, 0.012),
                ],
            ),
        };
        let mut blobs =
            blobs_along_bones(&character.skeleton, &character.rest_model, radius, &tips);
        // Fins and ears are flat: squash them across their plane.
        for blob in &mut blobs {
            let name = character.skeleton.name(blob.joint);
            if name.ends_with("fin") {
                blob.flatness = 0.25;
                blob.flat_axis = if name.contains("pectoral") { y } else { DVec3::X };
            } else if name.ends_with("ear") || name == "dewlap" {
                blob.flatness = 0.3;
                blob.flat_axis = if name == "dewlap" { DVec3::X } else { z };
            }
        }
        generate(&blobs, 3000, 10_000)
    }
}

fn iguana_radius(joint: &str) -> f64 {
    match joint {
        "pelvis" => 0.045,
        "spine1" => 0.05,
        "spine2" => 0.055,
        "spine3" => 0.05,
        "spine4" => 0.045,
        "neck" => 0.035,
        "head" => 0.03,
        "jaw" => 0.016,
        "dewlap" => 0.012,
        j if j.starts_with("tail") => {
            let k: f64 = j[4..].parse().unwrap_or(1.0);
            0.036 * (1.0 - (k - 1.0) / 7.5)
        }
        j if j.ends_with("thigh") => 0.02,
        j if j.ends_with("shin") => 0.015,
        j if j.ends_with("upperarm") => 0.018,
        j if j.ends_with("forearm") => 0.014,
        j if j.ends_with("foot") || j.ends_with("hand") => 0.011,
        _ => 0.007,
    }
}

fn humanoid_radius(joint: &str) -> f64 {
    match joint {
        "hips" => 0.15,
        "spine" => 0.14,
        "chest" => 0.16,
        "neck" => 0.06,
        "head" => 0.1,
        j if j.ends_with("clavicle") => 0.06,
        j if j.ends_with("upperarm") => 0.055,
        j if j.ends_with("forearm") => 0.045,
        j if j.ends_with("hand") => 0.04,
        j if j.ends_with("thigh") => 0.08,
        j if j.ends_with("shin") => 0.06,
        j if j.ends_with("foot") => 0.045,
        _ => 0.035,
    }
}

fn fish_radius(joint: &str) -> f64 {
    match joint {
        "body" => 0.05,
        "head" => 0.04,
        "jaw" => 0.02,
        "spine1" => 0.045,
        "spine2" => 0.035,
        "spine3" => 0.025,
        "spine4" => 0.015,
        "tail_fin" => 0.01,
        _ => 0.012,
    }
}

fn mouse_radius(joint: &str) -> f64 {
    match joint {
        "pelvis" => 0.06,
        "spine1" => 0.065,
        "spine2" => 0.06,
        "neck" => 0.035,
        "head" => 0.045,
        "jaw" => 0.02,
        j if j.ends_with("ear") => 0.02,
        j if j.starts_with("tail") => 0.008,
        j if j.ends_with("thigh") => 0.03,
        j if j.ends_with("shin") => 0.022,
        j if j.ends_with("upperarm") => 0.02,
        j if j.ends_with("forearm") => 0.016,
        _ => 0.014,
    }
}
