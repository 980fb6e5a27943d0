//! The proposal: from the pairs and the tree, the parts a person would set up — the root as
//! a global set, the spine and head, limbs as IK handles (with a rotation for a third bone, a
//! shoulder, or a rig's own IK target and pole bones), tails as chain IK, fins, ears and jaws as
//! joint rotations — and a set per part, limb pairs as left and right sets under a
//! synchronizing set. Each item says why, in a line a person can read.

use esk_rig::{JointId, Skeleton, rigid};
use glam::DVec3;
use serde::Serialize;

use super::symmetry::{self, Mirror, PAIR_TOLERANCE, Rig, Side};
use crate::{
    ChannelMask, Character, Command, IkHandle, Manipulator, ManipulatorId, ManipulatorKind, SetId,
    Setup, SetupError, SpaceAxes,
};

/// A proposed manipulator and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProposedManipulator {
    /// The manipulator as it would be added.
    pub manipulator: Manipulator,
    /// For an IK handle: the proposed locator (an index into the suggestion's manipulators,
    /// proposed before it) its knee or elbow aims at.
    pub pole: Option<usize>,
    /// Why, for people: "two-bone IK over the left leg (b_LeftLeg01_015 → b_LeftFoot01_017)".
    pub reason: String,
}

/// What a proposed set holds: proposed manipulators, or proposed sets under it (indices into
/// the suggestion's lists).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum ProposedMembers {
    /// An individual set over these manipulators.
    Manipulators(Vec<usize>),
    /// A synchronizing set over these sets.
    Sets(Vec<usize>),
}

/// A proposed set and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProposedSet {
    /// Its name (the controller's too).
    pub name: String,
    /// What it holds.
    pub members: ProposedMembers,
    /// Why, for people.
    pub reason: String,
}

/// A whole proposal. Deterministic: the same rig gives the same proposal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Suggestion {
    /// Joint pairs (left, right) by name, or by geometry (the side along the plane's normal
    /// first) when the names say nothing.
    pub pairs: Vec<(JointId, JointId)>,
    /// The mirror plane and its fit, when there are pairs or the geometry found one.
    pub mirror: Option<MirrorReport>,
    /// Manipulators to add.
    pub manipulators: Vec<ProposedManipulator>,
    /// Sets to make (individual sets first, then the synchronizing sets over them).
    pub sets: Vec<ProposedSet>,
    /// What it found and what it could not, for people.
    pub reasons: Vec<String>,
}

/// The mirror plane as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MirrorReport {
    /// A point on it and its unit normal.
    pub point: [f64; 3],
    /// Its unit normal.
    pub normal: [f64; 3],
    /// RMS distance of mirrored joints from their partners, as a share of the size.
    pub residual: f64,
    /// Whether it fits (residual within 2 % of the size): pairs from geometry are only used then.
    pub fits: bool,
    /// Where the pairs came from.
    pub from_names: bool,
}

/// A side chain of joints hanging off the midline (or a joint on it), both sides.
struct Branch {
    left: Vec<JointId>,
    right: Vec<JointId>,
}

/// The proposal for `rig`, leaving out what `existing` already drives (joints a manipulator
/// already moves, names already taken).
pub fn suggest(rig: &Rig<'_>, existing: &Setup) -> Suggestion {
    let skeleton = rig.skeleton;
    let mut reasons = Vec::new();
    let joints: Vec<JointId> = skeleton.joints().filter(|j| rig.is_joint(*j)).collect();
    if joints.is_empty() {
        reasons.push("the rig has no joints".to_owned());
        return Suggestion {
            pairs: vec![],
            mirror: None,
            manipulators: vec![],
            sets: vec![],
            reasons,
        };
    }
    let size = symmetry::pose_size(&joints.iter().map(|j| rig.pose[j.index()]).collect::<Vec<_>>());
    let (pairs, mirror) = pairs_and_mirror(rig, size, &mut reasons);
    let mut p = Proposer::new(rig, existing, size, &pairs);
    // The root: the topmost joint moves and turns the whole character.
    let root = joints[0];
    let global = p.joint(
        root,
        ChannelMask::ALL,
        format!("the root {} moves and turns the character", skeleton.name(root)),
    );
    if let Some(global) = global {
        p.set(
            "Global",
            ProposedMembers::Manipulators(vec![global]),
            "the root, in world space".into(),
        );
    }
    // The midline: the path from the root with the most side branches is the spine (its last
    // joint the head); other midline chains from it are tails or, short, jaws.
    let spine = p.spine_path(root);
    let branches = p.branches();
    // Limbs and fins, a pair at a time, limbs first: a rig's own IK target and pole bones are
    // theirs, not fins of their own.
    let limbs = |b: &&Branch| p.reach(&b.left) >= 3 || p.reach(&b.right) >= 3;
    let (long, short): (Vec<&Branch>, Vec<&Branch>) = branches.iter().partition(limbs);
    let limb_count = long.len();
    let mut limb_pairs = Vec::new();
    for (k, branch) in long.into_iter().chain(short).enumerate() {
        if !p.reserved.contains(&branch.left[0]) {
            let pair = p.branch(branch, k + 1);
            if k < limb_count {
                limb_pairs.extend(pair);
            }
        }
    }
    let spine_set = p.spine(&spine);
    // The top of the hierarchy, as the paper's running man and iguana have: one controller
    // moving the limb pairs and the spine in step (head and tail stay apart, keyed or
    // performed on their own).
    let body: Vec<usize> = limb_pairs.into_iter().chain(spine_set).collect();
    if body.len() >= 2 {
        p.set(
            "Body",
            ProposedMembers::Sets(body),
            "the limbs and the spine in step: one top controller drives them".into(),
        );
    }
    p.tails(&spine);
    if pairs.is_empty() {
        reasons.push("no joint pairs: limbs are not told apart from the midline".to_owned());
    }
    reasons.extend(p.notes);
    Suggestion { pairs, mirror, manipulators: p.manipulators, sets: p.sets, reasons }
}

/// Pairs by name, else by geometry; the plane either way.
fn pairs_and_mirror(
    rig: &Rig<'_>,
    size: f64,
    reasons: &mut Vec<String>,
) -> (Vec<(JointId, JointId)>, Option<MirrorReport>) {
    let report = |m: &Mirror, from_names: bool| MirrorReport {
        point: m.plane.point.to_array(),
        normal: m.plane.normal.to_array(),
        residual: if size > 0.0 { m.residual / size } else { 0.0 },
        fits: m.fits(size),
        from_names,
    };
    let named = symmetry::pairs_by_name(rig);
    if !named.is_empty() {
        let mirror = symmetry::plane_of_pairs(rig, &named);
        reasons.push(format!("{} joint pairs by their side words", named.len()));
        return (named, mirror.as_ref().map(|m| report(m, true)));
    }
    let Some(mirror) = symmetry::mirror_plane(rig) else {
        reasons.push("no mirror plane: the joints are too few or all at one place".to_owned());
        return (Vec::new(), None);
    };
    if !mirror.fits(size) {
        reasons.push(format!(
            "no mirror plane fits ({} of {} joints map onto a joint, residual {:.1} % of the \
             size): no pairs",
            mirror.mapped,
            mirror.joints,
            100.0 * mirror.residual / size.max(f64::MIN_POSITIVE)
        ));
        return (Vec::new(), Some(report(&mirror, false)));
    }
    reasons.push(format!(
        "{} joint pairs by the mirror plane (names say no side)",
        mirror.pairs.len()
    ));
    // The side along the normal first, as "left".
    let side = |j: JointId| {
        (rig.pose[j.index()].translation - mirror.plane.point).dot(mirror.plane.normal)
    };
    let pairs = mirror
        .pairs
        .iter()
        .map(|&(a, b)| if side(a) >= side(b) { (a, b) } else { (b, a) })
        .collect();
    (pairs, Some(report(&mirror, false)))
}

/// Builds the lists, skipping what the existing setup already has.
struct Proposer<'a> {
    rig: &'a Rig<'a>,
    skeleton: &'a Skeleton,
    existing: &'a Setup,
    size: f64,
    /// Each paired joint's side and partner.
    side: std::collections::BTreeMap<JointId, (Side, JointId)>,
    /// Joints a proposed (or existing) manipulator drives.
    driven: Vec<bool>,
    /// A rig's own IK target and pole bones, taken by their limbs.
    reserved: std::collections::BTreeSet<JointId>,
    manipulators: Vec<ProposedManipulator>,
    sets: Vec<ProposedSet>,
    notes: Vec<String>,
}

impl<'a> Proposer<'a> {
    fn new(rig: &'a Rig<'a>, existing: &'a Setup, size: f64, pairs: &[(JointId, JointId)]) -> Self {
        let skeleton = rig.skeleton;
        let mut driven = vec![false; skeleton.len()];
        for (_, m) in existing.manipulators() {
            for j in m.driven_joints(skeleton) {
                driven[j.index()] = true;
            }
        }
        let mut side = std::collections::BTreeMap::new();
        for &(l, r) in pairs {
            side.insert(l, (Side::Left, r));
            side.insert(r, (Side::Right, l));
        }
        Self {
            rig,
            skeleton,
            existing,
            size,
            side,
            driven,
            reserved: Default::default(),
            manipulators: Vec::new(),
            sets: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// The joint children of `j` (other nodes skipped through).
    fn children(&self, j: JointId) -> Vec<JointId> {
        let mut out = Vec::new();
        let mut stack: Vec<JointId> = self.skeleton.children(j).collect();
        stack.reverse();
        while let Some(c) = stack.pop() {
            if self.rig.is_joint(c) {
                out.push(c);
            } else {
                let mut below: Vec<JointId> = self.skeleton.children(c).collect();
                below.reverse();
                stack.extend(below);
            }
        }
        out
    }

    fn at(&self, j: JointId) -> DVec3 {
        self.rig.pose[j.index()].translation
    }

    /// Adds a manipulator unless its name is taken or a joint it drives is driven already.
    fn add(&mut self, manipulator: Manipulator, reason: String) -> Option<usize> {
        let joints = manipulator.driven_joints(self.skeleton);
        let taken = self.existing.manipulator_by_name(&manipulator.name).is_some()
            || self.manipulators.iter().any(|m| m.manipulator.name == manipulator.name);
        if taken || joints.iter().any(|j| self.driven[j.index()]) {
            self.notes.push(format!("{} is driven already: left as it is", manipulator.name));
            return None;
        }
        for j in joints {
            self.driven[j.index()] = true;
        }
        self.manipulators.push(ProposedManipulator { manipulator, pole: None, reason });
        Some(self.manipulators.len() - 1)
    }

    fn joint(&mut self, joint: JointId, mask: ChannelMask, reason: String) -> Option<usize> {
        let manipulator = Manipulator { mask, ..Manipulator::joint(self.skeleton, joint) };
        self.add(manipulator, reason)
    }

    fn set(&mut self, name: &str, members: ProposedMembers, reason: String) -> Option<usize> {
        let empty = match &members {
            ProposedMembers::Manipulators(m) | ProposedMembers::Sets(m) => m.is_empty(),
        };
        let taken =
            self.existing.set_by_name(name).is_some() || self.sets.iter().any(|s| s.name == name);
        if empty || taken {
            return None;
        }
        self.sets.push(ProposedSet { name: name.to_owned(), members, reason });
        Some(self.sets.len() - 1)
    }

    /// The midline path from `root` passing the most side-branch starts (the longest of those
    /// that tie): the spine, up to the head, where it forks into two or more midline chains (a
    /// jaw, a dewlap) or ends.
    fn spine_path(&self, root: JointId) -> Vec<JointId> {
        let midline = |j: &JointId| !self.side.contains_key(j);
        let starts =
            |j: JointId| self.children(j).iter().filter(|c| self.side.contains_key(c)).count();
        fn best(
            p: &Proposer<'_>,
            j: JointId,
            midline: &dyn Fn(&JointId) -> bool,
            starts: &dyn Fn(JointId) -> usize,
        ) -> (usize, Vec<JointId>) {
            let next: Vec<JointId> = p.children(j).into_iter().filter(|c| midline(c)).collect();
            let mut path = vec![j];
            let mut count = starts(j);
            // A fork of midline chains past the root is the head's: the path ends there.
            if next.len() >= 2 && p.skeleton.depth(j) > 0 && starts(j) == 0 {
                return (count, path);
            }
            let mut best_child: (usize, Vec<JointId>) = (0, Vec::new());
            for c in next {
                let candidate = best(p, c, midline, starts);
                if (candidate.0, candidate.1.len()) > (best_child.0, best_child.1.len()) {
                    best_child = candidate;
                }
            }
            count += best_child.0;
            path.extend(best_child.1);
            (count, path)
        }
        let (count, mut path) = best(self, root, &midline, &starts);
        // No side branch past the root (a fish, a snake): no spine and head to tell apart.
        if count <= starts(root) {
            return vec![root];
        }
        // A last joint hanging off a head that has other children (the mouse's jaw under a
        // head with ears) is the head's, not the head.
        if path.len() >= 3
            && let [.., head, last] = path.as_slice()
            && self.children(*last).is_empty()
            && self.children(*head).len() >= 2
        {
            path.pop();
        }
        path
    }

    /// Side branches: paired joints whose parent is on the midline (or unpaired), walked down
    /// while unbranched; a branch point whose children sit at one place (a wrist's palms) is
    /// passed into its first child and ends there.
    fn branches(&self) -> Vec<Branch> {
        let mut out = Vec::new();
        let mut seen = std::collections::BTreeSet::new();
        let mut starts: Vec<JointId> = Vec::new();
        for j in self.skeleton.joints().filter(|j| self.rig.is_joint(*j)) {
            let Some((Side::Left, _)) = self.side.get(&j) else { continue };
            let parent = self.skeleton.ancestry(j).skip(1).find(|a| self.rig.is_joint(*a));
            if parent.is_none_or(|p| !self.side.contains_key(&p)) {
                starts.push(j);
            }
        }
        for start in starts {
            let Some(&(_, right)) = self.side.get(&start) else { continue };
            let left = self.walk(start);
            let right = self.walk(right);
            if seen.insert(start) {
                out.push(Branch { left, right });
            }
        }
        out
    }

    fn walk(&self, start: JointId) -> Vec<JointId> {
        let mut chain = vec![start];
        let mut at = start;
        loop {
            let children = self.children(at);
            if let [only] = children.as_slice() {
                chain.push(*only);
                at = *only;
                continue;
            }
            // Two or more children at one place (a wrist's palms): the chain ends there.
            let together = |a: JointId, b: JointId| {
                self.at(a).distance(self.at(b)) <= PAIR_TOLERANCE * self.size
            };
            let cluster = children
                .iter()
                .find(|a| children.iter().filter(|b| together(**a, **b)).count() >= 2);
            if let Some(first) = cluster {
                chain.push(*first);
            }
            break;
        }
        chain
    }

    /// A limb or a fin, both sides, and their sets: left, right, and a synchronizing set over
    /// the two (its index returned, when both sides got a set).
    fn branch(&mut self, branch: &Branch, number: usize) -> Option<usize> {
        let left = self.one_side(&branch.left, Side::Left, number);
        let right = self.one_side(&branch.right, Side::Right, number);
        let (Some((left_name, left_items)), Some((right_name, right_items))) = (left, right) else {
            return None;
        };
        let both = pair_name(&left_name);
        let l = self.set(
            &left_name,
            ProposedMembers::Manipulators(left_items),
            format!("the left {}", both.to_lowercase()),
        );
        let r = self.set(
            &right_name,
            ProposedMembers::Manipulators(right_items),
            format!("the right {}", both.to_lowercase()),
        );
        self.set(
            &format!("{both} pair"),
            ProposedMembers::Sets(vec![l?, r?]),
            format!("both sides' {} in step", both.to_lowercase()),
        )
    }

    /// One side of a branch: its manipulators and the set's name. `number` names the sets of
    /// a rig whose joints have no names (`nodeN`).
    fn one_side(
        &mut self,
        chain: &[JointId],
        side: Side,
        number: usize,
    ) -> Option<(String, Vec<usize>)> {
        let skeleton = self.skeleton;
        let name = |j: JointId| skeleton.name(j).to_owned();
        let mut items = Vec::new();
        let mut limb: Vec<JointId> = chain.to_vec();
        // A last joint with only end nodes below (RobotExpressive's LowerLeg.L_end): the bone
        // reaches the farthest one, where the IK can end.
        if let Some(&last) = limb.last()
            && self.children(last).is_empty()
            && let Some(end) = self
                .skeleton
                .children(last)
                .filter(|c| !self.rig.is_joint(*c) && self.skeleton.children(*c).next().is_none())
                .max_by(|a, b| {
                    self.at(*a)
                        .distance(self.at(last))
                        .total_cmp(&self.at(*b).distance(self.at(last)))
                })
        {
            limb.push(end);
        }
        let segments: Vec<f64> =
            limb.windows(2).map(|w| self.at(w[0]).distance(self.at(w[1]))).collect();
        // A short first bone (a clavicle, a shoulder) turns on its own; the limb starts after it.
        if segments.len() >= 3 && segments[0] < 0.5 * segments[1] {
            let why = format!("{} turns the shoulder (a short first bone)", name(limb[0]));
            items.extend(self.joint(limb[0], ChannelMask::R, why));
            limb.remove(0);
        }
        let bones = limb.len().saturating_sub(1);
        let end = limb.get(2).copied();
        let unnamed = |j: JointId| {
            let n = skeleton.name(j);
            n.strip_prefix("node")
                .is_some_and(|d| !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()))
        };
        let named_after =
            self.target_bone(side, end.unwrap_or(limb[0]), chain).filter(|_| bones >= 2);
        let set_name = match named_after.or(end).or(limb.first().copied()) {
            Some(j) if unnamed(j) => {
                let word = if bones >= 2 { "limb" } else { "fin" };
                format!("{} {word} {number}", if side == Side::Left { "Left" } else { "Right" })
            }
            Some(j) => set_name(skeleton.name(j)),
            None => return None,
        };
        if let (true, Some(end)) = (bones >= 2, end) {
            let start = limb[0];
            let mut handle = Manipulator::ik(skeleton, &format!("{}_ik", name(end)), start, end);
            let mut why = format!("two-bone IK over {} → {}", name(start), name(end));
            if bones == 3 {
                why.push_str(&format!("; its target's turn sets the third bone ({})", name(end)));
            }
            // The rig's own IK target and pole bones, when it has them.
            let target = self.target_bone(side, end, chain);
            let pole = target.and_then(|_| self.pole_bone(side, chain));
            for bone in [target, pole].into_iter().flatten() {
                self.reserved.insert(bone);
                if let Some((_, partner)) = self.side.get(&bone) {
                    self.reserved.insert(*partner);
                }
            }
            if let ManipulatorKind::Ik(ik) = &mut handle.kind {
                match target {
                    Some(target) => {
                        ik.space = Some(target);
                        why.push_str(&format!(", following the rig's IK target {}", name(target)));
                    }
                    None => self.plant(ik, *limb.last()?, &mut why),
                }
            }
            let locator = pole.and_then(|pole| {
                let locator = Manipulator {
                    name: format!("{}_pole", name(pole)),
                    kind: ManipulatorKind::Locator {
                        parent: Some(pole),
                        rest: esk_rig::Transform::IDENTITY,
                        axes: SpaceAxes::Joint,
                    },
                    mask: ChannelMask::T,
                };
                self.add(
                    locator,
                    format!("the knee or elbow aims at the rig's pole {}", name(pole)),
                )
            });
            let ik = self.add(handle, why);
            if let (Some(ik), Some(locator)) = (ik, locator) {
                self.manipulators[ik].pole = Some(locator);
            }
            match target {
                // The set moves the rig's target (and pole) bones; the IK follows them.
                Some(target) => {
                    let why = format!(
                        "{} is the rig's IK target: the set moves and turns it",
                        name(target)
                    );
                    items.extend(self.joint(target, ChannelMask::ALL, why));
                    if let Some(pole) = pole {
                        let why = format!("{} is the rig's pole: the set moves it", name(pole));
                        items.extend(self.joint(pole, ChannelMask::T, why));
                    }
                }
                None => items.extend(ik),
            }
            if bones > 3 {
                let (start, last) = (limb[3], *limb.last()?);
                let handle = Manipulator::ik(skeleton, &format!("{}_ik", name(last)), start, last);
                let why = format!("chain IK over the rest, {} → {}", name(start), name(last));
                items.extend(self.add(handle, why));
            }
        } else {
            for &j in limb.iter().take(2).filter(|j| self.rig.is_joint(**j)) {
                let why = format!("{} turns (a short side chain: a fin, an ear)", name(j));
                items.extend(self.joint(j, ChannelMask::R, why));
            }
        }
        (!items.is_empty()).then_some((set_name, items))
    }

    /// How many joints a chain reaches, an end node below its last joint counted.
    fn reach(&self, chain: &[JointId]) -> usize {
        let end = chain.last().is_some_and(|last| {
            self.children(*last).is_empty()
                && self.skeleton.children(*last).any(|c| !self.rig.is_joint(c))
        });
        chain.len() + usize::from(end)
    }

    /// A rig's own IK target for a limb ending at `end`: a joint of the same side outside the
    /// limb, hanging off the midline, within 10 % of the size of the limb's end.
    fn target_bone(&self, side: Side, end: JointId, chain: &[JointId]) -> Option<JointId> {
        let tip = self.at(end);
        self.side
            .iter()
            .filter(|(j, (s, _))| *s == side && !chain.contains(j))
            .filter(|(j, _)| {
                let parent = self.skeleton.ancestry(**j).skip(1).find(|a| self.rig.is_joint(*a));
                parent.is_none_or(|p| !self.side.contains_key(&p))
            })
            .map(|(j, _)| (*j, self.at(*j).distance(tip)))
            .filter(|(_, d)| *d <= 0.1 * self.size)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(j, _)| j)
    }

    /// A rig's own pole bone on `side`: a joint outside the limb whose name has the word
    /// "pole".
    fn pole_bone(&self, side: Side, chain: &[JointId]) -> Option<JointId> {
        self.side.iter().find_map(|(j, (s, _))| {
            let name = self.skeleton.name(*j);
            let pole =
                symmetry::words(name).into_iter().any(|w| name[w].eq_ignore_ascii_case("pole"));
            (*s == side && pole && !chain.contains(j)).then_some(*j)
        })
    }

    /// An IK handle's target along model axes (planted) when its chain ends near the ground.
    fn plant(&self, ik: &mut IkHandle, lowest_of_chain: JointId, why: &mut String) {
        let ground = self
            .rig
            .pose
            .iter()
            .enumerate()
            .filter(|(k, _)| self.rig.joints[*k])
            .map(|(_, m)| m.translation.y)
            .fold(f64::INFINITY, f64::min);
        if self.at(lowest_of_chain).y - ground <= 0.1 * self.size {
            ik.axes = SpaceAxes::Model;
            why.push_str(", planted (it ends near the ground)");
        }
    }

    /// The spine's joints between the hips (the last joint of the path that limbs hang off
    /// before the spine proper) and the head: up to three, evenly spaced, turn; the head turns
    /// with its own set. Returns the spine set's index, when it has one.
    fn spine(&mut self, spine: &[JointId]) -> Option<usize> {
        let skeleton = self.skeleton;
        if spine.len() < 2 {
            return None;
        }
        let head = *spine.last().expect("two or more");
        let hub = spine
            .iter()
            .position(|j| self.children(*j).iter().any(|c| self.side.contains_key(c)))
            .unwrap_or(0);
        let body = &spine[(hub + 1).min(spine.len() - 1)..spine.len() - 1];
        let count = body.len().min(3);
        let mut items = Vec::new();
        for k in 0..count {
            let j = body[((k + 1) * body.len()) / (count + 1)];
            items.extend(self.joint(
                j,
                ChannelMask::R,
                format!("{} bends the spine", skeleton.name(j)),
            ));
        }
        let spine_set =
            self.set("Spine", ProposedMembers::Manipulators(items), "the spine's bend".into());
        let why = format!("{} turns the head", skeleton.name(head));
        let head_items: Vec<usize> = self.joint(head, ChannelMask::R, why).into_iter().collect();
        self.set("Head", ProposedMembers::Manipulators(head_items), "the head".into());
        spine_set
    }

    /// Midline chains off the spine that are not the spine: long ones are tails (chain IK),
    /// short ones (a jaw) turn.
    fn tails(&mut self, spine: &[JointId]) {
        let skeleton = self.skeleton;
        let mut chains = Vec::new();
        for &s in spine {
            for c in self.children(s) {
                if !self.side.contains_key(&c) && !spine.contains(&c) {
                    let mut chain = vec![c];
                    let mut at = c;
                    while let [only] = self.children(at).as_slice() {
                        chain.push(*only);
                        at = *only;
                    }
                    chains.push(chain);
                }
            }
        }
        for chain in chains {
            let (first, last) = (chain[0], *chain.last().expect("one joint"));
            if chain.len() >= 3 {
                let handle =
                    Manipulator::ik(skeleton, &format!("{}_ik", skeleton.name(last)), first, last);
                let item = self.add(
                    handle,
                    format!(
                        "chain IK over the tail {} → {}",
                        skeleton.name(first),
                        skeleton.name(last)
                    ),
                );
                let name = (1..)
                    .map(|k| if k == 1 { "Tail".to_owned() } else { format!("Tail {k}") })
                    .find(|n| self.sets.iter().all(|s| &s.name != n))
                    .unwrap_or_default();
                self.set(
                    &name,
                    ProposedMembers::Manipulators(item.into_iter().collect()),
                    "a tail: one target curls it".into(),
                );
            } else {
                let item = self.joint(
                    first,
                    ChannelMask::R,
                    format!("{} turns (a jaw, a fin on the midline)", skeleton.name(first)),
                );
                let name = set_name(skeleton.name(first));
                self.set(
                    &name,
                    ProposedMembers::Manipulators(item.into_iter().collect()),
                    "a short midline chain".into(),
                );
            }
        }
    }
}

/// A set's name from a joint's: its words without node counters or a one-letter prefix
/// (`b_LeftHand_011` → `Left Hand`, `l_shin` → `l shin`).
pub fn set_name(joint: &str) -> String {
    let words: Vec<&str> = symmetry::words(joint).into_iter().map(|w| &joint[w]).collect();
    let kept: Vec<&str> = words
        .iter()
        .enumerate()
        .filter(|(k, w)| {
            let counter = w.chars().all(|c| c.is_ascii_digit());
            // A one-letter prefix (the Fox's `b_`) that is not a side word.
            let prefix =
                *k == 0 && w.len() == 1 && words.len() > 2 && symmetry::side_of(w).is_none();
            !(counter || prefix)
        })
        .map(|(_, w)| *w)
        .collect();
    let mut name = kept.join(" ");
    if let Some(first) = name.get_mut(0..1) {
        first.make_ascii_uppercase();
    }
    if name.is_empty() { joint.to_owned() } else { name }
}

/// A set's name without its side word: what the two sides are called together (`Left Hand` →
/// `Hand`, `l foot` → `Foot`).
fn pair_name(name: &str) -> String {
    let words: Vec<&str> = symmetry::words(name).into_iter().map(|w| &name[w]).collect();
    let kept: Vec<&str> = words.into_iter().filter(|w| symmetry::side_of(w).is_none()).collect();
    let mut out = kept.join(" ");
    if let Some(first) = out.get_mut(0..1) {
        first.make_ascii_uppercase();
    }
    if out.is_empty() { name.to_owned() } else { out }
}

impl Suggestion {
    /// The commands that apply the ticked items (all when `ticked` is `None`), as one batch:
    /// the manipulators, then the sets with their controllers a little above what they move
    /// (individual sets) or above their children (synchronizing sets), each in its set's frame.
    /// A set whose members were left out is left out too.
    pub fn commands(
        &self,
        character: &Character,
        setup: &Setup,
        ticked: Option<(&[bool], &[bool])>,
    ) -> Result<Command, SetupError> {
        let skeleton = &character.skeleton;
        let keep_m = |k: usize| ticked.is_none_or(|(m, _)| m.get(k).copied().unwrap_or(false));
        let keep_s = |k: usize| ticked.is_none_or(|(_, s)| s.get(k).copied().unwrap_or(false));
        let mut scratch = setup.clone();
        let mut commands = Vec::new();
        let mut ids: Vec<Option<ManipulatorId>> = vec![None; self.manipulators.len()];
        for (k, proposed) in self.manipulators.iter().enumerate().filter(|(k, _)| keep_m(*k)) {
            let mut manipulator = proposed.manipulator.clone();
            if let (ManipulatorKind::Ik(ik), Some(pole)) = (&mut manipulator.kind, proposed.pole)
                && let Some(locator) = ids[pole]
            {
                ik.pole = crate::Pole::Locator(locator);
            }
            let id = scratch.manipulator_add(skeleton, manipulator.clone())?;
            ids[k] = Some(id);
            commands.push(Command::ManipulatorAdd(manipulator));
        }
        let lift = DVec3::Y * 0.1 * character.rest_extent();
        let mut set_ids: Vec<Option<SetId>> = vec![None; self.sets.len()];
        let mut worlds: Vec<DVec3> = vec![DVec3::ZERO; self.sets.len()];
        for (k, proposed) in self.sets.iter().enumerate().filter(|(k, _)| keep_s(*k)) {
            let (kind_ids, world) = match &proposed.members {
                ProposedMembers::Manipulators(members) => {
                    let chosen: Vec<ManipulatorId> =
                        members.iter().filter_map(|m| ids[*m]).collect();
                    if chosen.len() != members.len() {
                        continue;
                    }
                    let points: Vec<DVec3> = members
                        .iter()
                        .map(|m| handle_point(character, &self.manipulators[*m].manipulator))
                        .collect();
                    (Members::Manipulators(chosen), mean(&points) + lift)
                }
                ProposedMembers::Sets(children) => {
                    let chosen: Vec<SetId> = children.iter().filter_map(|c| set_ids[*c]).collect();
                    if chosen.len() != children.len() {
                        continue;
                    }
                    let points: Vec<DVec3> = children.iter().map(|c| worlds[*c]).collect();
                    (Members::Sets(chosen), mean(&points) + 1.2 * lift)
                }
            };
            let name = &proposed.name;
            let id = match &kind_ids {
                Members::Manipulators(m) => {
                    scratch.set_add_individual(character, name, m.clone(), world)?
                }
                Members::Sets(c) => {
                    scratch.set_add_synchronizing(character, name, c.clone(), world)?
                }
            };
            let controller = match scratch.frame(skeleton, id)? {
                crate::Frame::Joint(joint) => {
                    rigid(&character.rest_model[joint.index()]).inverse().transform_point3(world)
                }
                crate::Frame::World => world,
            };
            scratch.set_controller(id, controller)?;
            set_ids[k] = Some(id);
            worlds[k] = world;
            commands.push(match kind_ids {
                Members::Manipulators(manipulators) => Command::SetAddIndividual {
                    bank: scratch.first_bank(),
                    name: name.clone(),
                    manipulators,
                    controller,
                },
                Members::Sets(children) => {
                    Command::SetAddSynchronizing { name: name.clone(), children, controller }
                }
            });
        }
        Ok(Command::Batch(commands))
    }
}

enum Members {
    Manipulators(Vec<ManipulatorId>),
    Sets(Vec<SetId>),
}

fn mean(points: &[DVec3]) -> DVec3 {
    points.iter().sum::<DVec3>() / points.len().max(1) as f64
}

/// Where a manipulator is in the rest pose: its joint, or its IK chain's end.
fn handle_point(character: &Character, manipulator: &Manipulator) -> DVec3 {
    let at = |j: JointId| character.rest_model[j.index()].translation;
    match manipulator.kind {
        ManipulatorKind::Joint { joint, .. } => at(joint),
        ManipulatorKind::Ik(ik) => at(ik.end),
        ManipulatorKind::Curve(curve) => at(curve.end),
        ManipulatorKind::Locator { parent, .. } => parent.map_or(DVec3::ZERO, at),
    }
}
