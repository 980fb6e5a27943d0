//! Which joints are each other's mirror image: by the side words in their names, else by the
//! geometry of the pose (the plane that best maps joints onto joints of the same tree depth and
//! bone length).

use esk_rig::{JointId, Skeleton};
use glam::{DAffine3, DVec3};
use serde::{Deserialize, Serialize};

/// A side of the character, as its joint names say it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    /// `L`, `Left`, `left`…
    Left,
    /// `R`, `Right`, `right`…
    Right,
}

/// A name split into words: at `.`, `_`, `-`, spaces and any other punctuation, at digits
/// (a run of digits is a word of its own) and where a lowercase letter meets an uppercase one
/// (`UpperArm` → `Upper`, `Arm`). Byte ranges into the name.
pub fn words(name: &str) -> Vec<std::ops::Range<usize>> {
    #[derive(PartialEq, Clone, Copy)]
    enum Class {
        Lower,
        Upper,
        Digit,
        Other,
    }
    let class = |c: char| {
        if c.is_lowercase() {
            Class::Lower
        } else if c.is_uppercase() {
            Class::Upper
        } else if c.is_ascii_digit() {
            Class::Digit
        } else if c.is_alphanumeric() {
            Class::Lower
        } else {
            Class::Other
        }
    };
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    let mut previous = Class::Other;
    for (at, c) in name.char_indices() {
        let now = class(c);
        let boundary = match (previous, now) {
            (_, Class::Other) => true,
            (Class::Other, _) => true,
            (Class::Digit, Class::Digit) => false,
            (Class::Digit, _) | (_, Class::Digit) => true,
            (Class::Lower, Class::Upper) => true,
            _ => false,
        };
        if boundary && let Some(s) = start.take() {
            out.push(s..at);
        }
        if now != Class::Other && start.is_none() {
            start = Some(at);
        }
        previous = now;
    }
    if let Some(s) = start {
        out.push(s..name.len());
    }
    out
}

/// The side a name's words say, if exactly one side word is in it.
pub fn side_of(name: &str) -> Option<Side> {
    let sides: Vec<Side> = words(name).into_iter().filter_map(|w| side_word(&name[w])).collect();
    match sides.as_slice() {
        [side] => Some(*side),
        _ => None,
    }
}

fn side_word(word: &str) -> Option<Side> {
    match word.to_ascii_lowercase().as_str() {
        "l" | "left" => Some(Side::Left),
        "r" | "right" => Some(Side::Right),
        _ => None,
    }
}

/// `name` with its side word swapped, in the word's own case (`Foot.L` → `Foot.R`,
/// `b_LeftLeg01` → `b_RightLeg01`, `LEFT_ARM` → `RIGHT_ARM`).
pub fn swap_side(name: &str) -> Option<String> {
    let spans = words(name);
    let mut found = spans.iter().filter(|w| side_word(&name[(*w).clone()]).is_some());
    let span = found.next()?.clone();
    if found.next().is_some() {
        return None;
    }
    let word = &name[span.clone()];
    let other = match side_word(word)? {
        Side::Left if word.len() == 1 => "r",
        Side::Right if word.len() == 1 => "l",
        Side::Left => "right",
        Side::Right => "left",
    };
    let cased: String = if word.chars().all(char::is_uppercase) {
        other.to_ascii_uppercase()
    } else if word.chars().next().is_some_and(char::is_uppercase) {
        let mut c = other.chars();
        c.next().map(|f| f.to_ascii_uppercase().to_string() + c.as_str()).unwrap_or_default()
    } else {
        other.to_owned()
    };
    Some(format!("{}{cased}{}", &name[..span.start], &name[span.end..]))
}

/// The key a name pairs by: its words in lowercase with the side word blanked and a trailing
/// node counter dropped (the Fox's `b_LeftLeg01_015` and `b_RightLeg01_019` both give
/// `b ? leg 01`), so numbering that differs per side does not hide a pair.
fn pairing_key(name: &str) -> Option<(Side, String)> {
    let side = side_of(name)?;
    let spans = words(name);
    let mut parts: Vec<String> = Vec::new();
    for (k, span) in spans.iter().enumerate() {
        let word = &name[span.clone()];
        let last = k + 1 == spans.len();
        let separated =
            span.start > 0 && !name[..span.start].ends_with(|c: char| c.is_alphanumeric());
        if last && separated && word.chars().all(|c| c.is_ascii_digit()) && spans.len() > 1 {
            continue;
        }
        parts.push(if side_word(word).is_some() { "?".to_owned() } else { word.to_lowercase() });
    }
    Some((side, parts.join(" ")))
}

/// What the suggestions read: a skeleton, the pose to measure it in, and which of its nodes
/// are joints (a glTF's mesh and end nodes are in the skeleton, but nobody animates them).
#[derive(Debug, Clone)]
pub struct Rig<'a> {
    /// The node tree.
    pub skeleton: &'a Skeleton,
    /// `model_from_joint` of the pose to measure: a skin's bind pose where the file has one
    /// (a rest pose can be posed asymmetrically), else the rest pose.
    pub pose: &'a [DAffine3],
    /// Per node: whether it is a joint.
    pub joints: Vec<bool>,
}

impl<'a> Rig<'a> {
    /// Every node a joint.
    pub fn new(skeleton: &'a Skeleton, pose: &'a [DAffine3]) -> Self {
        Self { skeleton, pose, joints: vec![true; skeleton.len()] }
    }

    /// Whether `joint` is one.
    pub fn is_joint(&self, joint: JointId) -> bool {
        self.joints.get(joint.index()).copied().unwrap_or(false)
    }
}

/// Joint pairs by name: a left and a right joint whose names differ only in the side word (and a
/// trailing node counter). Each pair is (left, right); a key shared by more than one joint of a
/// side pairs none of them.
pub fn pairs_by_name(rig: &Rig<'_>) -> Vec<(JointId, JointId)> {
    let skeleton = rig.skeleton;
    let mut by_key: std::collections::BTreeMap<String, (Vec<JointId>, Vec<JointId>)> =
        Default::default();
    for joint in skeleton.joints().filter(|j| rig.is_joint(*j)) {
        if let Some((side, key)) = pairing_key(skeleton.name(joint)) {
            let entry = by_key.entry(key).or_default();
            match side {
                Side::Left => entry.0.push(joint),
                Side::Right => entry.1.push(joint),
            }
        }
    }
    let mut pairs: Vec<(JointId, JointId)> = by_key
        .into_values()
        .filter_map(|(left, right)| match (left.as_slice(), right.as_slice()) {
            ([l], [r]) => Some((*l, *r)),
            _ => None,
        })
        .collect();
    pairs.sort_by_key(|(l, _)| l.0);
    pairs
}

/// A mirror plane: points `p` with `(p − point)·normal = 0`, `normal` of unit length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// A point on the plane.
    pub point: DVec3,
    /// Its unit normal.
    pub normal: DVec3,
}

impl Mirror {
    /// Whether the plane explains the rig: its pairs' residual within [`PAIR_TOLERANCE`] of
    /// `size`, and at least half the joints mapping onto a joint (a lopsided rig where a plane
    /// happens to bisect one like pair does not have a mirror plane).
    pub fn fits(&self, size: f64) -> bool {
        !self.pairs.is_empty()
            && self.residual <= PAIR_TOLERANCE * size
            && 2 * self.mapped >= self.joints
    }
}

impl Plane {
    /// `p` reflected across the plane.
    pub fn reflect(&self, p: DVec3) -> DVec3 {
        p - 2.0 * (p - self.point).dot(self.normal) * self.normal
    }

    /// A direction reflected across the plane (no translation).
    pub fn reflect_vector(&self, v: DVec3) -> DVec3 {
        v - 2.0 * v.dot(self.normal) * self.normal
    }

    /// The same plane with its normal's largest component positive (a deterministic sign).
    pub fn canonical(self) -> Self {
        let n = self.normal;
        let largest = [n.x, n.y, n.z].into_iter().max_by(|a, b| a.abs().total_cmp(&b.abs()));
        let normal = if largest.is_some_and(|c| c < 0.0) { -n } else { n };
        Self { normal, ..self }
    }

    /// The angle between two planes' normals (radians, sign ignored).
    pub fn angle_to(&self, other: &Plane) -> f64 {
        self.normal.dot(other.normal).abs().clamp(0.0, 1.0).acos()
    }
}

/// The mirror plane found for a pose, how well it fits, and the pairs it makes.
#[derive(Debug, Clone, PartialEq)]
pub struct Mirror {
    /// The plane.
    pub plane: Plane,
    /// Root-mean-square distance from each joint's mirror image to the joint it maps onto,
    /// over the joints that map onto one (scene units).
    pub residual: f64,
    /// How many joints map onto a joint (themselves included, for joints on the plane).
    pub mapped: usize,
    /// How many joints were measured.
    pub joints: usize,
    /// Pairs of distinct joints that map onto each other, each once, lower index first.
    pub pairs: Vec<(JointId, JointId)>,
}

/// How far (a share of the character's size) a joint's mirror image may be from its partner.
pub const PAIR_TOLERANCE: f64 = 0.02;

/// The size a pose's tolerances are measured against: its bounding box's diagonal.
pub fn pose_size(model: &[DAffine3]) -> f64 {
    let (lo, hi) = model
        .iter()
        .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), m| {
            (lo.min(m.translation), hi.max(m.translation))
        });
    if model.is_empty() { 0.0 } else { (hi - lo).length() }
}

/// The joints measured: positions, tree depth, the bone to the parent, and children (indices
/// into these lists).
struct Measured {
    positions: Vec<DVec3>,
    depth: Vec<usize>,
    bone: Vec<f64>,
    children: Vec<Vec<usize>>,
}

impl Measured {
    fn new(skeleton: &Skeleton, model: &[DAffine3], joints: &[JointId]) -> Self {
        let index_of = |j: JointId| joints.iter().position(|k| *k == j);
        let positions: Vec<DVec3> = joints.iter().map(|j| model[j.index()].translation).collect();
        let bone = joints
            .iter()
            .map(|&j| {
                skeleton.parent(j).map_or(0.0, |p| {
                    model[j.index()].translation.distance(model[p.index()].translation)
                })
            })
            .collect();
        let mut children = vec![Vec::new(); joints.len()];
        for (k, &j) in joints.iter().enumerate() {
            if let Some(parent) = skeleton.parent(j).and_then(index_of) {
                children[parent].push(k);
            }
        }
        let depth = joints.iter().map(|j| skeleton.depth(*j)).collect();
        Self { positions, depth, bone, children }
    }

    /// Whether `k` could be `j`'s mirror: the same depth and bone length (within `tolerance`).
    fn like(&self, j: usize, k: usize, tolerance: f64) -> bool {
        self.depth[j] == self.depth[k] && (self.bone[j] - self.bone[k]).abs() <= tolerance
    }
}

/// For each joint, the joint its mirror image across `plane` lands on: of the like joints
/// within `tolerance` of the image, the one whose children also land on its children best (so
/// joints at one place, like RobotExpressive's three palms, are told apart by their fingers).
/// With the image's distance to it.
fn map_across(plane: &Plane, measured: &Measured, tolerance: f64) -> Mapping {
    let positions = &measured.positions;
    let image_of = |j: usize| plane.reflect(positions[j]);
    (0..positions.len())
        .map(|j| {
            let image = image_of(j);
            let children_cost = |k: usize| -> f64 {
                measured.children[j]
                    .iter()
                    .map(|&c| {
                        let seen = image_of(c);
                        measured.children[k]
                            .iter()
                            .map(|&d| positions[d].distance(seen))
                            .fold(10.0 * tolerance, f64::min)
                    })
                    .sum()
            };
            (0..positions.len())
                .filter(|&k| measured.like(j, k, tolerance))
                .map(|k| (k, positions[k].distance(image)))
                .filter(|(_, d)| *d <= tolerance)
                .map(|(k, d)| (k, d, d + children_cost(k)))
                .min_by(|a, b| a.2.total_cmp(&b.2))
                .map(|(k, d, _)| (k, d))
        })
        .collect()
}

/// Per joint: the joint it maps onto across a plane, and how far its image is from it.
type Mapping = Vec<Option<(usize, f64)>>;

/// How a candidate plane scores: joints mapped (more is better), then the residual.
fn score(mapping: &[Option<(usize, f64)>]) -> (usize, f64) {
    let mapped: Vec<f64> = mapping.iter().flatten().map(|(_, d)| *d).collect();
    let rms = if mapped.is_empty() {
        f64::INFINITY
    } else {
        (mapped.iter().map(|d| d * d).sum::<f64>() / mapped.len() as f64).sqrt()
    };
    (mapped.len(), rms)
}

/// The plane fitted to matched joints: the normal along the mean direction from each joint to
/// its partner, through the mean of the midpoints (joints on the plane count as their own
/// midpoint).
fn fit(positions: &[DVec3], mapping: &[Option<(usize, f64)>], guess: &Plane) -> Option<Plane> {
    let mut direction = DVec3::ZERO;
    let mut middle = DVec3::ZERO;
    let mut count = 0.0;
    for (j, m) in mapping.iter().enumerate() {
        let Some((k, _)) = m else { continue };
        let d = positions[*k] - positions[j];
        // Each pair is seen from both ends: count the direction once, along the guess.
        if d.dot(guess.normal) > 0.0 {
            direction += d;
        }
        middle += 0.5 * (positions[j] + positions[*k]);
        count += 1.0;
    }
    let normal = direction.try_normalize()?;
    (count > 0.0).then(|| Plane { point: middle / count, normal })
}

/// The plane that best mirrors the given pairs onto each other (through their midpoints, the
/// normal along their mean difference), with its residual: the plane the names say. `None`
/// without a pair of distinct places.
pub fn plane_of_pairs(rig: &Rig<'_>, pairs: &[(JointId, JointId)]) -> Option<Mirror> {
    let at = |j: JointId| rig.pose[j.index()].translation;
    let first = pairs.iter().map(|(a, b)| at(*b) - at(*a)).find(|d| d.length() > 0.0)?;
    let mut direction = DVec3::ZERO;
    let mut middle = DVec3::ZERO;
    for (a, b) in pairs {
        let d = at(*b) - at(*a);
        direction += if d.dot(first) < 0.0 { -d } else { d };
        middle += 0.5 * (at(*a) + at(*b));
    }
    let plane = Plane { point: middle / pairs.len() as f64, normal: direction.try_normalize()? };
    let squares: f64 =
        pairs.iter().map(|(a, b)| plane.reflect(at(*a)).distance_squared(at(*b))).sum();
    let residual = (squares / pairs.len() as f64).sqrt();
    // The names say which joints mirror: only the paired ones are measured.
    let joints = 2 * pairs.len();
    Some(Mirror {
        plane: plane.canonical(),
        residual,
        mapped: joints,
        joints,
        pairs: pairs.to_vec(),
    })
}

/// The mirror plane of a pose: candidates bisect pairs of joints of the same depth and bone
/// length; the one mapping the most joints onto joints (then the smallest residual) is refined
/// by refitting to its matches. `None` for fewer than two joints or a pose with no size.
pub fn mirror_plane(rig: &Rig<'_>) -> Option<Mirror> {
    let (skeleton, model) = (rig.skeleton, rig.pose);
    let joints: Vec<JointId> = skeleton.joints().filter(|j| rig.is_joint(*j)).collect();
    let measured: Vec<DAffine3> = joints.iter().map(|j| model[j.index()]).collect();
    let size = pose_size(&measured);
    let positions: Vec<DVec3> = measured.iter().map(|m| m.translation).collect();
    if positions.len() < 2
        || size.is_nan()
        || size <= 0.0
        || positions.iter().any(|p| !p.is_finite())
    {
        return None;
    }
    let tolerance = PAIR_TOLERANCE * size;
    let measured = Measured::new(skeleton, model, &joints);
    // Candidate normals from like joints' differences, one per direction (within ~1°).
    let mut candidates: Vec<Plane> = Vec::new();
    for a in 0..positions.len() {
        for b in a + 1..positions.len() {
            let like = measured.like(a, b, tolerance);
            let d = positions[b] - positions[a];
            if !like || d.length() <= tolerance {
                continue;
            }
            let normal = d.normalize();
            let plane = Plane { point: 0.5 * (positions[a] + positions[b]), normal };
            if !candidates.iter().any(|c| {
                c.angle_to(&plane) < 0.02 && (plane.point - c.point).dot(c.normal).abs() < tolerance
            }) {
                candidates.push(plane);
            }
        }
    }
    let mut best: Option<(Plane, Mapping, (usize, f64))> = None;
    for plane in candidates {
        let mapping = map_across(&plane, &measured, tolerance);
        let s = score(&mapping);
        let better = best.as_ref().is_none_or(|(_, _, b)| s.0 > b.0 || (s.0 == b.0 && s.1 < b.1));
        if better {
            best = Some((plane, mapping, s));
        }
    }
    let (mut plane, mut mapping, mut s) = best?;
    for _ in 0..3 {
        let Some(refit) = fit(&positions, &mapping, &plane) else { break };
        let remapped = map_across(&refit, &measured, tolerance);
        let rs = score(&remapped);
        if rs.0 < s.0 || (rs.0 == s.0 && rs.1 >= s.1) {
            break;
        }
        (plane, mapping, s) = (refit, remapped, rs);
    }
    // Pairs: distinct joints that map onto each other.
    let mut pairs = Vec::new();
    for (j, m) in mapping.iter().enumerate() {
        if let Some((k, _)) = *m
            && k > j
            && mapping[k].is_some_and(|(back, _)| back == j)
        {
            pairs.push((joints[j], joints[k]));
        }
    }
    Some(Mirror {
        plane: plane.canonical(),
        residual: s.1,
        mapped: s.0,
        joints: joints.len(),
        pairs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split(name: &str) -> Vec<&str> {
        words(name).into_iter().map(|w| &name[w]).collect()
    }

    #[test]
    fn names_split_at_punctuation_digits_and_lower_to_upper() {
        assert_eq!(split("b_LeftUpperArm_09"), ["b", "Left", "Upper", "Arm", "09"]);
        assert_eq!(split("Foot.L_end"), ["Foot", "L", "end"]);
        assert_eq!(split("mixamorig:LeftUpLeg"), ["mixamorig", "Left", "Up", "Leg"]);
        assert_eq!(split("l_front_leg"), ["l", "front", "leg"]);
        assert_eq!(split("Shoulder"), ["Shoulder"]);
        assert_eq!(split("spine2"), ["spine", "2"]);
        assert_eq!(split("LEFT ARM"), ["LEFT", "ARM"]);
    }

    #[test]
    fn side_words_are_whole_words_only() {
        assert_eq!(side_of("Shoulder.L"), Some(Side::Left));
        assert_eq!(side_of("forearm_R"), Some(Side::Right));
        assert_eq!(side_of("Shoulder"), None, "not the l in Shoulder");
        assert_eq!(side_of("forearm"), None, "not the r in forearm");
        assert_eq!(side_of("RightHandIndex1"), Some(Side::Right));
        assert_eq!(side_of("left_right"), None, "two side words say nothing");
    }

    #[test]
    fn swapping_keeps_the_words_case() {
        assert_eq!(swap_side("Foot.L").as_deref(), Some("Foot.R"));
        assert_eq!(swap_side("b_LeftLeg01_015").as_deref(), Some("b_RightLeg01_015"));
        assert_eq!(swap_side("LEFT_ARM").as_deref(), Some("RIGHT_ARM"));
        assert_eq!(swap_side("r_hand").as_deref(), Some("l_hand"));
        assert_eq!(swap_side("hand"), None);
    }
}
