//! A skeleton: joints in depth-first order with parents and rest transforms, built and
//! validated once.

use alloc::borrow::ToOwned;
use alloc::collections::BTreeMap;
use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;

use serde::{Deserialize, Serialize};

use crate::math::Transform;

/// Index of a joint in its skeleton (depth-first order: a parent always precedes its children).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct JointId(pub u32);

impl JointId {
    /// The index into per-joint buffers.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// An immutable, validated joint hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    names: Vec<String>,
    parents: Vec<Option<JointId>>,
    rest: Vec<Transform>,
    /// One past the last joint of each joint's subtree (depth-first order makes it contiguous).
    subtree_end: Vec<u32>,
    by_name: BTreeMap<String, JointId>,
}

/// Why a skeleton could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkeletonError {
    /// A skeleton needs at least one joint.
    #[error("the skeleton has no joints")]
    Empty,
    /// Joint names identify joints in files and projects, so they must be unique and non-empty.
    #[error("joint {index}: name {name:?} is empty or used twice")]
    BadName {
        /// The joint's index.
        index: usize,
        /// Its name.
        name: String,
    },
    /// A parent name that no joint has.
    #[error("joint {name:?}: parent {parent:?} does not exist")]
    MissingParent {
        /// The joint's name.
        name: String,
        /// The parent name it gives.
        parent: String,
    },
    /// Parent links that loop.
    #[error("joint {name:?} is its own ancestor")]
    Cycle {
        /// A joint on the loop.
        name: String,
    },
    /// NaN or infinite rest values.
    #[error("joint {name:?}: rest transform is not finite")]
    NonFinite {
        /// The joint's name.
        name: String,
    },
}

/// Collects joints in any order, then orders and validates them once.
#[derive(Debug, Default, Clone)]
pub struct SkeletonBuilder {
    joints: Vec<(String, Option<String>, Transform)>,
}

impl SkeletonBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a joint with its parent's name (`None` for a root) and rest local transform.
    pub fn joint(&mut self, name: &str, parent: Option<&str>, rest: Transform) -> &mut Self {
        self.joints.push((name.to_owned(), parent.map(str::to_owned), rest));
        self
    }

    /// Orders the joints depth-first (children in insertion order) and validates them.
    pub fn build(&self) -> Result<Skeleton, SkeletonError> {
        if self.joints.is_empty() {
            return Err(SkeletonError::Empty);
        }
        let mut index = BTreeMap::new();
        for (i, (name, _, rest)) in self.joints.iter().enumerate() {
            if name.is_empty() || index.insert(name.as_str(), i).is_some() {
                return Err(SkeletonError::BadName { index: i, name: name.clone() });
            }
            if !rest.is_finite() {
                return Err(SkeletonError::NonFinite { name: name.clone() });
            }
        }
        let mut children = vec![Vec::new(); self.joints.len()];
        let mut roots = Vec::new();
        for (i, (name, parent, _)) in self.joints.iter().enumerate() {
            match parent {
                None => roots.push(i),
                Some(p) => {
                    let &pi = index.get(p.as_str()).ok_or_else(|| {
                        SkeletonError::MissingParent { name: name.clone(), parent: p.clone() }
                    })?;
                    children[pi].push(i);
                }
            }
        }
        let order = depth_first(&roots, &children);
        if order.len() != self.joints.len() {
            // Joints unreachable from any root sit on a parent cycle.
            let seen: alloc::collections::BTreeSet<usize> = order.iter().copied().collect();
            let stuck = (0..self.joints.len()).find(|i| !seen.contains(i)).unwrap_or(0);
            return Err(SkeletonError::Cycle { name: self.joints[stuck].0.clone() });
        }
        let mut new_index = vec![0u32; self.joints.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new as u32;
        }
        let names: Vec<String> = order.iter().map(|&o| self.joints[o].0.clone()).collect();
        let parents = order
            .iter()
            .map(|&o| self.joints[o].1.as_ref().map(|p| JointId(new_index[index[p.as_str()]])))
            .collect();
        let rest = order.iter().map(|&o| self.joints[o].2).collect();
        Ok(Skeleton::from_parts(names, parents, rest))
    }
}

fn depth_first(roots: &[usize], children: &[Vec<usize>]) -> Vec<usize> {
    let mut order = Vec::with_capacity(children.len());
    let mut stack: Vec<usize> = roots.iter().rev().copied().collect();
    while let Some(j) = stack.pop() {
        order.push(j);
        stack.extend(children[j].iter().rev());
    }
    order
}

impl Skeleton {
    fn from_parts(names: Vec<String>, parents: Vec<Option<JointId>>, rest: Vec<Transform>) -> Self {
        let by_name =
            names.iter().enumerate().map(|(i, n)| (n.clone(), JointId(i as u32))).collect();
        let mut subtree_end: Vec<u32> = (1..=names.len() as u32).collect();
        for i in (0..names.len()).rev() {
            if let Some(p) = parents[i] {
                subtree_end[p.index()] = subtree_end[p.index()].max(subtree_end[i]);
            }
        }
        Self { names, parents, rest, subtree_end, by_name }
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Always false: a built skeleton has at least one joint.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Every joint id, parents before children.
    pub fn joints(&self) -> impl ExactSizeIterator<Item = JointId> + use<> {
        (0..self.names.len() as u32).map(JointId)
    }

    /// The joint called `name`.
    pub fn find(&self, name: &str) -> Option<JointId> {
        self.by_name.get(name).copied()
    }

    /// The name of `joint`.
    pub fn name(&self, joint: JointId) -> &str {
        &self.names[joint.index()]
    }

    /// The parent of `joint`, `None` for a root.
    pub fn parent(&self, joint: JointId) -> Option<JointId> {
        self.parents[joint.index()]
    }

    /// All parents, indexed by joint.
    pub fn parents(&self) -> &[Option<JointId>] {
        &self.parents
    }

    /// The rest local transforms, indexed by joint.
    pub fn rest(&self) -> &[Transform] {
        &self.rest
    }

    /// Whether `ancestor` is `joint` or one of its ancestors.
    pub fn is_ancestor_or_self(&self, ancestor: JointId, joint: JointId) -> bool {
        let mut j = Some(joint);
        while let Some(current) = j {
            if current == ancestor {
                return true;
            }
            j = self.parent(current);
        }
        false
    }

    /// Joints from `joint` up to its root, `joint` first.
    pub fn ancestry(&self, joint: JointId) -> impl Iterator<Item = JointId> + '_ {
        core::iter::successors(Some(joint), |j| self.parent(*j))
    }

    /// Number of ancestors of `joint` (0 for a root).
    pub fn depth(&self, joint: JointId) -> usize {
        self.ancestry(joint).count() - 1
    }

    /// The deepest joint that is an ancestor-or-self of both, if they share a root.
    pub fn common_ancestor(&self, a: JointId, b: JointId) -> Option<JointId> {
        self.ancestry(a).find(|&candidate| self.is_ancestor_or_self(candidate, b))
    }

    /// The chain from `start` down to `end` (both included), if `start` is an ancestor of `end`.
    pub fn chain(&self, start: JointId, end: JointId) -> Option<Vec<JointId>> {
        let mut chain: Vec<JointId> = Vec::new();
        for j in self.ancestry(end) {
            chain.push(j);
            if j == start {
                chain.reverse();
                return Some(chain);
            }
        }
        None
    }

    /// The joints of `joint`'s subtree (itself included) as an index range.
    pub fn subtree(&self, joint: JointId) -> core::ops::Range<usize> {
        joint.index()..self.subtree_end[joint.index()] as usize
    }

    /// Children of `joint`, in order.
    pub fn children(&self, joint: JointId) -> impl Iterator<Item = JointId> + '_ {
        self.joints().filter(move |&j| self.parent(j) == Some(joint))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builder_orders_depth_first_and_validates() {
        let t = Transform::IDENTITY;
        let mut b = SkeletonBuilder::new();
        b.joint("hand", Some("arm"), t).joint("root", None, t).joint("arm", Some("root"), t);
        b.joint("leg", Some("root"), t);
        let s = b.build().expect("build");
        let names: Vec<&str> = s.joints().map(|j| s.name(j)).collect();
        assert_eq!(names, ["root", "arm", "hand", "leg"]);
        assert!(s.joints().all(|j| s.parent(j).is_none_or(|p| p < j)));
        assert_eq!(s.subtree(s.find("arm").unwrap()), 1..3);
        assert_eq!(s.subtree(s.find("root").unwrap()), 0..4);
        assert_eq!(s.chain(s.find("root").unwrap(), s.find("hand").unwrap()).unwrap().len(), 3);
        assert_eq!(
            s.common_ancestor(s.find("hand").unwrap(), s.find("leg").unwrap()),
            s.find("root")
        );

        let mut cyclic = SkeletonBuilder::new();
        cyclic.joint("a", Some("b"), t).joint("b", Some("a"), t).joint("r", None, t);
        assert!(matches!(cyclic.build(), Err(SkeletonError::Cycle { .. })));
        let mut missing = SkeletonBuilder::new();
        missing.joint("a", Some("nope"), t);
        assert!(matches!(missing.build(), Err(SkeletonError::MissingParent { .. })));
        let mut twice = SkeletonBuilder::new();
        twice.joint("a", None, t).joint("a", None, t);
        assert!(matches!(twice.build(), Err(SkeletonError::BadName { .. })));
    }
}
