//! Mirroring a set to the other side: the paired manipulators (made when missing), the
//! controller at the mirrored place, and every marker with its pose mirrored.
//!
//! A pose is mirrored as its change from the rest pose, in world axes: a joint's turn `d`
//! (relative to its parent, rest frames) becomes the world turn `D = P d P⁻¹`, reflected
//! across the plane (for a unit normal n a quaternion (w, v) becomes (w, −v + 2(v·n)n)), and
//! is taken back into the partner's parent frame. Moves reflect as vectors; IK targets and
//! locators as points in their space frames. On a rig whose rest pose is symmetric this is the
//! exact mirror, whatever the bones' axis conventions.

use esk_rig::{JointId, rigid, rotation_of};
use glam::{DAffine3, DQuat, DVec3};

use super::symmetry::{self, Plane, Rig};
use crate::{
    Character, Command, Frame, IkHandle, Manipulator, ManipulatorId, ManipulatorKind,
    ManipulatorValue, Marker, MarkerOutputs, Pole, SetId, SetKind, Setup, SetupError,
};

/// Why a set cannot be mirrored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MirrorError {
    /// The rig has no pairs, so no plane.
    #[error("no joint pairs: the rig has no mirror image to map onto")]
    NoPairs,
    /// The best plane explains too little of the rig to mirror across.
    #[error(
        "no mirror plane fits: {mapped} of {joints} joints map onto a joint (residual {residual:.1} % of the size)"
    )]
    DoesNotFit {
        /// Joints that map onto a joint.
        mapped: usize,
        /// Joints measured.
        joints: usize,
        /// RMS residual, percent of the size.
        residual: f64,
    },
    /// A manipulator drives a joint with no partner (on the midline, or unpaired).
    #[error("{manipulator} has no mirror: {joint} has no partner on the other side")]
    NoPartner {
        /// The manipulator's name.
        manipulator: String,
        /// The joint without a partner.
        joint: String,
    },
    /// Only individual sets are mirrored to the other side.
    #[error("{0} is a synchronizing set: mirror its children, or mirror a pose within it")]
    Synchronizing(String),
    /// A set of the mirror's name exists and is not this set's empty mirror.
    #[error("a set named {0} exists and is not an empty mirror of this one: rename or delete it")]
    Taken(String),
    /// The document refused an edit.
    #[error(transparent)]
    Setup(#[from] SetupError),
}

/// Which joint mirrors which, and across what plane.
#[derive(Debug, Clone, PartialEq)]
pub struct MirrorMap {
    /// The plane.
    pub plane: Plane,
    /// Per joint: its partner, or `None`.
    pub partner: Vec<Option<JointId>>,
}

impl MirrorMap {
    /// Pairs by name, else by geometry, and the plane they make.
    pub fn new(rig: &Rig<'_>) -> Result<Self, MirrorError> {
        let mut pairs = symmetry::pairs_by_name(rig);
        let mirror = if pairs.is_empty() {
            let found = symmetry::mirror_plane(rig).ok_or(MirrorError::NoPairs)?;
            let measured: Vec<DAffine3> = rig
                .skeleton
                .joints()
                .filter(|j| rig.is_joint(*j))
                .map(|j| rig.pose[j.index()])
                .collect();
            let size = symmetry::pose_size(&measured);
            if !found.fits(size) {
                return Err(MirrorError::DoesNotFit {
                    mapped: found.mapped,
                    joints: found.joints,
                    residual: 100.0 * found.residual / size.max(f64::MIN_POSITIVE),
                });
            }
            pairs = found.pairs.clone();
            found
        } else {
            symmetry::plane_of_pairs(rig, &pairs).ok_or(MirrorError::NoPairs)?
        };
        if pairs.is_empty() {
            return Err(MirrorError::NoPairs);
        }
        let mut partner = vec![None; rig.skeleton.len()];
        for (a, b) in pairs {
            partner[a.index()] = Some(b);
            partner[b.index()] = Some(a);
        }
        Ok(Self { plane: mirror.plane, partner })
    }

    fn of(&self, joint: JointId) -> Option<JointId> {
        self.partner.get(joint.index()).copied().flatten()
    }
}

/// A world rotation reflected across the plane with unit normal `n`: (w, v) → (w, −v + 2(v·n)n).
pub fn reflect_rotation(q: DQuat, n: DVec3) -> DQuat {
    let v = DVec3::new(q.x, q.y, q.z);
    let r = -v + 2.0 * v.dot(n) * n;
    DQuat::from_xyzw(r.x, r.y, r.z, q.w)
}

/// The mirror of one manipulator's value, given both manipulators and the rest pose.
fn mirror_value(
    character: &Character,
    plane: &Plane,
    (from, to): (&Manipulator, &Manipulator),
    value: ManipulatorValue,
) -> ManipulatorValue {
    let skeleton = &character.skeleton;
    let rest = &character.rest_model;
    let (rest_from, rest_to) = (from.rest_value(skeleton, rest), to.rest_value(skeleton, rest));
    // The frames the values live in, at rest.
    let frame = |m: &Manipulator| -> DAffine3 {
        match m.kind {
            ManipulatorKind::Joint { joint, .. } => {
                skeleton.parent(joint).map_or(DAffine3::IDENTITY, |p| rest[p.index()])
            }
            ManipulatorKind::Ik(ik) => ik.space_frame(rest),
            ManipulatorKind::Locator { parent, axes, .. } => {
                crate::manipulator::locator_frame(parent.map(|p| &rest[p.index()]), axes)
            }
            ManipulatorKind::Curve(_) => DAffine3::IDENTITY,
        }
    };
    let (f, g) = (frame(from), frame(to));
    let (fr, gr) = (rotation_of(&f), rotation_of(&g));
    // The turn from rest, in world axes, reflected, and back in the partner's frame.
    let turn = fr * (value.rotation * rest_from.rotation.inverse()) * fr.inverse();
    let mirrored = reflect_rotation(turn, plane.normal);
    let rotation = (gr.inverse() * mirrored * gr * rest_to.rotation).normalize();
    let translation = match from.kind {
        // A joint's move from rest, as a world vector.
        ManipulatorKind::Joint { .. } => {
            let moved = f.matrix3 * (value.translation - rest_from.translation);
            rest_to.translation + g.matrix3.inverse() * plane.reflect_vector(moved)
        }
        // Targets and locators are places.
        ManipulatorKind::Ik(_) | ManipulatorKind::Locator { .. } => {
            let world = f.transform_point3(value.translation);
            g.inverse().transform_point3(plane.reflect(world))
        }
        // A curve's rolls: a reflection turns a twist the other way.
        ManipulatorKind::Curve(_) => {
            let [x, y, z] = value.translation.to_array();
            DVec3::new(-x, -y, z)
        }
    };
    ManipulatorValue { translation, rotation }
}

/// A place in `set`'s frame (at rest) reflected into `mirror`'s frame.
fn mirror_point(
    character: &Character,
    plane: &Plane,
    (set_frame, mirror_frame): (Frame, Frame),
    point: DVec3,
) -> DVec3 {
    let world = |frame: Frame| match frame {
        Frame::World => DAffine3::IDENTITY,
        Frame::Joint(j) => rigid(&character.rest_model[j.index()]),
    };
    let reflected = plane.reflect(world(set_frame).transform_point3(point));
    world(mirror_frame).inverse().transform_point3(reflected)
}

/// The partner of manipulator `m`: an existing manipulator on the partner joints, or a new one
/// (named with the side word swapped; a locator's rest place and turn reflected).
fn partner(
    setup: &Setup,
    character: &Character,
    map: &MirrorMap,
    m: &Manipulator,
) -> Result<(Option<ManipulatorId>, Manipulator), MirrorError> {
    let skeleton = &character.skeleton;
    let across = |joint: JointId| {
        map.of(joint).ok_or_else(|| MirrorError::NoPartner {
            manipulator: m.name.clone(),
            joint: skeleton.name(joint).to_owned(),
        })
    };
    // A space or parent on the midline stays itself.
    let across_or_same = |joint: JointId| map.of(joint).unwrap_or(joint);
    let kind = match m.kind {
        ManipulatorKind::Joint { joint, rotate_order } => {
            ManipulatorKind::Joint { joint: across(joint)?, rotate_order }
        }
        ManipulatorKind::Ik(ik) => {
            let pole = match ik.pole {
                Pole::Locator(locator) => {
                    let l = setup.manipulator(locator)?;
                    let (existing, _) = partner(setup, character, map, l)?;
                    existing.map_or(Pole::Rest, Pole::Locator)
                }
                other => other,
            };
            ManipulatorKind::Ik(IkHandle {
                start: across(ik.start)?,
                end: across(ik.end)?,
                space: ik.space.map(across_or_same),
                pole,
                ..ik
            })
        }
        ManipulatorKind::Locator { parent, rest, axes } => {
            let to_parent = parent.map(across_or_same);
            let frame = |p: Option<JointId>| {
                crate::manipulator::locator_frame(p.map(|p| &character.rest_model[p.index()]), axes)
            };
            let (f, g) = (frame(parent), frame(to_parent));
            let world = f.transform_point3(rest.translation);
            let turn = reflect_rotation(rotation_of(&f) * rest.rotation, map.plane.normal);
            let rest = esk_rig::Transform {
                translation: g.inverse().transform_point3(map.plane.reflect(world)),
                rotation: (rotation_of(&g).inverse() * turn).normalize(),
                scale: rest.scale,
            };
            ManipulatorKind::Locator { parent: to_parent, rest, axes }
        }
        // A curve's partner uses its points' partners, which must exist already
        // ([`mirror_set`] makes them first).
        ManipulatorKind::Curve(curve) => {
            let mut points = Vec::with_capacity(curve.points.as_slice().len());
            for id in curve.points.as_slice() {
                let point = setup.manipulator(*id)?;
                match partner(setup, character, map, point)? {
                    (Some(existing), _) => points.push(existing),
                    (None, _) => {
                        let joint = point
                            .parent_joint(skeleton)
                            .map_or("model space", |j| skeleton.name(j));
                        return Err(MirrorError::NoPartner {
                            manipulator: point.name.clone(),
                            joint: joint.to_owned(),
                        });
                    }
                }
            }
            ManipulatorKind::Curve(crate::manipulator::CurveHandle {
                start: across(curve.start)?,
                end: across(curve.end)?,
                points: crate::manipulator::CurvePoints::new(&points).expect("as many as before"),
                ..curve
            })
        }
    };
    let same_place = |other: &Manipulator| match (other.kind, kind) {
        (ManipulatorKind::Joint { joint: a, .. }, ManipulatorKind::Joint { joint: b, .. }) => {
            a == b
        }
        (ManipulatorKind::Ik(a), ManipulatorKind::Ik(b)) => a.start == b.start && a.end == b.end,
        (
            ManipulatorKind::Locator { parent: a, .. },
            ManipulatorKind::Locator { parent: b, .. },
        ) => a == b && other.name == mirrored_name(&m.name),
        _ => false,
    };
    if let Some((id, existing)) = setup.manipulators().find(|(_, o)| same_place(o)) {
        return Ok((Some(id), existing.clone()));
    }
    Ok((None, Manipulator { name: mirrored_name(&m.name), kind, mask: m.mask }))
}

/// A name with its side word swapped, else marked as a mirror.
pub fn mirrored_name(name: &str) -> String {
    symmetry::swap_side(name).unwrap_or_else(|| format!("{name} (mirror)"))
}

/// The commands that make `set`'s mirror image on the other side, as one batch: the partner
/// manipulators that do not exist yet, the mirrored set (its name's side word swapped) with its
/// controller at the mirrored place, and each marker mirrored, in order.
pub fn mirror_set(
    setup: &Setup,
    character: &Character,
    map: &MirrorMap,
    set: SetId,
) -> Result<Command, MirrorError> {
    let skeleton = &character.skeleton;
    let source = setup.set(set)?;
    let SetKind::Individual { manipulators } = &source.kind else {
        return Err(MirrorError::Synchronizing(source.name.clone()));
    };
    let mut scratch = setup.clone();
    let mut commands = Vec::new();
    // A curve's control points first, members of the set or not: its partner names theirs.
    for id in manipulators {
        if let ManipulatorKind::Curve(curve) = setup.manipulator(*id)?.kind {
            for point in curve.points.as_slice() {
                let point = setup.manipulator(*point)?;
                if let (None, mirrored) = partner(&scratch, character, map, point)? {
                    commands.push(Command::ManipulatorAdd(mirrored.clone()));
                    scratch.manipulator_add(skeleton, mirrored)?;
                }
            }
        }
    }
    let mut ids = Vec::new();
    let mut pairs = Vec::new();
    for id in manipulators {
        let m = setup.manipulator(*id)?;
        let (existing, mirrored) = partner(&scratch, character, map, m)?;
        let partner_id = match existing {
            Some(id) => id,
            None => {
                commands.push(Command::ManipulatorAdd(mirrored.clone()));
                scratch.manipulator_add(skeleton, mirrored.clone())?
            }
        };
        ids.push(partner_id);
        pairs.push((m.clone(), mirrored));
    }
    let name = mirrored_name(&source.name);
    let frame = setup.frame(skeleton, set)?;
    // The mirror set: made, or one of that name already there with the partners and no
    // markers (a suggested side awaiting its poses), filled; `order[k]` is the source member
    // whose mirror is its k-th member.
    let (target, order, filled): (SetId, Vec<usize>, bool) = match setup.set_by_name(&name) {
        None => {
            let made = scratch.set_add_individual_in(
                character,
                source.bank,
                &name,
                ids.clone(),
                source.controller,
            )?;
            (made, (0..ids.len()).collect(), false)
        }
        Some(existing) => {
            let taken = || MirrorError::Taken(name.clone());
            let theirs = match &setup.set(existing)?.kind {
                SetKind::Individual { manipulators } => manipulators,
                SetKind::Synchronizing { .. } => return Err(taken()),
            };
            let order: Option<Vec<usize>> =
                theirs.iter().map(|m| ids.iter().position(|i| i == m)).collect();
            match order {
                Some(order)
                    if theirs.len() == ids.len() && setup.set(existing)?.markers.is_empty() =>
                {
                    (existing, order, true)
                }
                _ => return Err(taken()),
            }
        }
    };
    let mirror_frame = scratch.frame(skeleton, target)?;
    let frames = (frame, mirror_frame);
    let controller = mirror_point(character, &map.plane, frames, source.controller);
    if filled {
        commands.push(Command::SetController { set: target, position: controller });
    } else {
        let bank = source.bank;
        commands.push(Command::SetAddIndividual { bank, name, manipulators: ids, controller });
    }
    for marker in &source.markers {
        let MarkerOutputs::Pose(values) = &marker.outputs else { continue };
        let outputs = order
            .iter()
            .map(|&k| mirror_value(character, &map.plane, (&pairs[k].0, &pairs[k].1), values[k]))
            .collect();
        let position = mirror_point(character, &map.plane, frames, marker.position);
        let marker = Marker { position, outputs: MarkerOutputs::Pose(outputs) };
        commands.push(Command::MarkerAdd { set: target, marker });
    }
    Ok(Command::Batch(commands))
}

/// The mirror of marker `from`'s outputs for a set spanning both sides: each manipulator takes
/// its partner's value mirrored (one on the midline, its own), each child controller its
/// partner child's position reflected into its own frame. An error names a member with no
/// partner in the set.
pub fn mirrored_outputs(
    setup: &Setup,
    character: &Character,
    map: &MirrorMap,
    set: SetId,
    from: usize,
) -> Result<MarkerOutputs, MirrorError> {
    let skeleton = &character.skeleton;
    let source = setup.set(set)?;
    let marker = source.markers.get(from).ok_or(SetupError::UnknownMarker { set, index: from })?;
    match (&source.kind, &marker.outputs) {
        (SetKind::Individual { manipulators }, MarkerOutputs::Pose(values)) => {
            let members: Vec<&Manipulator> =
                manipulators.iter().map(|m| setup.manipulator(*m)).collect::<Result<_, _>>()?;
            let mut out = Vec::with_capacity(values.len());
            for to in &members {
                // The member whose mirror `to` is: its partner in the set, or itself on the midline.
                let (_, wanted) =
                    partner(setup, character, map, to).or_else(|e| match on_midline(map, to) {
                        true => Ok((None, (*to).clone())),
                        false => Err(e),
                    })?;
                let k = members.iter().position(|m| same_joints(m, &wanted)).ok_or_else(|| {
                    MirrorError::NoPartner {
                        manipulator: to.name.clone(),
                        joint: format!("its mirror {} is not in {}", wanted.name, source.name),
                    }
                })?;
                out.push(mirror_value(character, &map.plane, (members[k], to), values[k]));
            }
            Ok(MarkerOutputs::Pose(out))
        }
        (SetKind::Synchronizing { children }, MarkerOutputs::Controllers(positions)) => {
            let mut out = Vec::with_capacity(positions.len());
            for child in children {
                let name = mirrored_name(&setup.set(*child)?.name);
                let k = children
                    .iter()
                    .position(|c| setup.set(*c).is_ok_and(|s| s.name == name))
                    .ok_or_else(|| MirrorError::NoPartner {
                    manipulator: setup.set(*child).map(|s| s.name.clone()).unwrap_or_default(),
                    joint: format!("no set {name} beside it"),
                })?;
                let frames = (setup.frame(skeleton, children[k])?, setup.frame(skeleton, *child)?);
                out.push(mirror_point(character, &map.plane, frames, positions[k]));
            }
            Ok(MarkerOutputs::Controllers(out))
        }
        // Outputs of the other kind cannot be in a validated document.
        _ => Err(MirrorError::Setup(SetupError::UnknownMarker { set, index: from })),
    }
}

/// `mirror_pose`: marker `to` of `set` takes the mirror of marker `from`'s pose (sides
/// swapped), as one re-pose.
pub fn mirror_pose(
    setup: &Setup,
    character: &Character,
    map: &MirrorMap,
    set: SetId,
    (from, to): (usize, usize),
) -> Result<Command, MirrorError> {
    let outputs = mirrored_outputs(setup, character, map, set, from)?;
    Ok(Command::MarkerRepose { set, index: to, outputs })
}

/// Whether every joint a manipulator drives lies on the midline (has no partner).
fn on_midline(map: &MirrorMap, m: &Manipulator) -> bool {
    match m.kind {
        ManipulatorKind::Joint { joint, .. } => map.of(joint).is_none(),
        ManipulatorKind::Ik(ik) => map.of(ik.start).is_none() && map.of(ik.end).is_none(),
        ManipulatorKind::Locator { parent, .. } => parent.is_none_or(|p| map.of(p).is_none()),
        ManipulatorKind::Curve(c) => map.of(c.start).is_none() && map.of(c.end).is_none(),
    }
}

fn same_joints(a: &Manipulator, b: &Manipulator) -> bool {
    match (a.kind, b.kind) {
        (ManipulatorKind::Joint { joint: x, .. }, ManipulatorKind::Joint { joint: y, .. }) => {
            x == y
        }
        (ManipulatorKind::Ik(x), ManipulatorKind::Ik(y)) => x.start == y.start && x.end == y.end,
        (
            ManipulatorKind::Locator { parent: x, .. },
            ManipulatorKind::Locator { parent: y, .. },
        ) => x == y,
        (ManipulatorKind::Curve(x), ManipulatorKind::Curve(y)) => {
            x.start == y.start && x.end == y.end
        }
        _ => false,
    }
}

/// A pose of individual set `from` mirrored onto its mirror set `to` (member by member: each
/// manipulator of `to` takes its partner's value in `from`, mirrored).
pub fn mirror_outputs_onto(
    setup: &Setup,
    character: &Character,
    map: &MirrorMap,
    (from, to): (SetId, SetId),
    outputs: &MarkerOutputs,
) -> Result<MarkerOutputs, MirrorError> {
    let (source, target) = (setup.set(from)?, setup.set(to)?);
    let (
        SetKind::Individual { manipulators: ours },
        SetKind::Individual { manipulators: theirs },
        MarkerOutputs::Pose(values),
    ) = (&source.kind, &target.kind, outputs)
    else {
        return Err(MirrorError::Synchronizing(source.name.clone()));
    };
    let mut out = Vec::with_capacity(theirs.len());
    for id in theirs {
        let to_m = setup.manipulator(*id)?;
        let (_, wanted) = partner(setup, character, map, to_m)?;
        let k = ours
            .iter()
            .position(|m| setup.manipulator(*m).is_ok_and(|m| same_joints(m, &wanted)))
            .ok_or_else(|| MirrorError::NoPartner {
                manipulator: to_m.name.clone(),
                joint: format!("its mirror {} is not in {}", wanted.name, source.name),
            })?;
        let from_m = setup.manipulator(ours[k])?;
        out.push(mirror_value(character, &map.plane, (from_m, to_m), values[k]));
    }
    Ok(MarkerOutputs::Pose(out))
}
