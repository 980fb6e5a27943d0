//! A sampled clip on a skeleton: what every importer produces and every exporter consumes.

use esk_rig::{JointId, Skeleton, Transform};
use glam::{DQuat, DVec3};

use crate::asf::{Amc, Asf};
use crate::bvh::{Bvh, BvhWriteOptions, write_bvh};

/// Frames of joint local transforms at a fixed rate.
#[derive(Debug, Clone)]
pub struct Motion {
    pub skeleton: Skeleton,
    /// Leaf joints' tip offsets (BVH End Sites, ASF bone ends), in the joint's frame.
    pub end_sites: Vec<(JointId, DVec3)>,
    /// `frames × joints` local transforms, frame-major.
    pub locals: Vec<Transform>,
    /// Seconds per frame.
    pub frame_time_s: f64,
}

impl Motion {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.locals.len() / self.skeleton.len().max(1)
    }

    /// One frame's local transforms.
    pub fn frame(&self, frame: usize) -> &[Transform] {
        let n = self.skeleton.len();
        &self.locals[frame * n..(frame + 1) * n]
    }

    /// Every frame of a BVH file.
    pub fn from_bvh(bvh: &Bvh) -> Self {
        let skeleton = bvh.skeleton();
        let n = skeleton.len();
        let mut locals = vec![Transform::IDENTITY; n * bvh.frames];
        for (f, frame) in locals.chunks_mut(n).enumerate() {
            bvh.local_pose(f, frame);
        }
        let end_sites = bvh
            .joints
            .iter()
            .enumerate()
            .filter_map(|(i, j)| j.end_site.map(|s| (JointId(i as u32), s)))
            .collect();
        Self { skeleton, end_sites, locals, frame_time_s: bvh.frame_time_s }
    }

    /// Every frame of an AMC motion on its ASF skeleton; AMC stores no rate, so the caller
    /// gives it (CMU captures at 120 fps).
    pub fn from_asf_amc(asf: &Asf, amc: &Amc, frame_time_s: f64) -> Self {
        let skeleton = asf.skeleton();
        let n = skeleton.len();
        let mut locals = vec![Transform::IDENTITY; n * amc.frames];
        let mut global = vec![DQuat::IDENTITY; n];
        for (f, frame) in locals.chunks_mut(n).enumerate() {
            asf.local_pose(amc, f, &mut global, frame);
        }
        let end_sites = asf
            .bones
            .iter()
            .enumerate()
            .filter(|(i, _)| !asf.bones.iter().any(|b| b.parent == Some(*i)))
            .map(|(i, b)| (JointId(i as u32 + 1), b.direction * b.length))
            .collect();
        Self { skeleton, end_sites, locals, frame_time_s }
    }

    /// Multiplies every length (rest offsets, translations, end sites) by `factor`.
    pub fn scale(&mut self, factor: f64) {
        let mut builder = esk_rig::SkeletonBuilder::new();
        for j in self.skeleton.joints() {
            let mut rest = self.skeleton.rest()[j.index()];
            rest.translation *= factor;
            builder.joint(
                self.skeleton.name(j),
                self.skeleton.parent(j).map(|p| self.skeleton.name(p)),
                rest,
            );
        }
        self.skeleton = builder.build().expect("rescaling keeps a valid skeleton");
        self.locals.iter_mut().for_each(|t| t.translation *= factor);
        self.end_sites.iter_mut().for_each(|(_, s)| *s *= factor);
    }

    /// The clip as BVH text, with warnings for what BVH cannot store.
    pub fn to_bvh(&self, options: &BvhWriteOptions) -> (String, Vec<String>) {
        write_bvh(&self.skeleton, &self.end_sites, &self.locals, self.frame_time_s, options)
    }
}
