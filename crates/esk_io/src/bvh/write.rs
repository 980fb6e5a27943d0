//! The BVH writer: a chosen rotation order and precision, Euler angles kept continuous from
//! frame to frame.

use std::fmt::Write as _;

use esk_rig::{EulerOrder, JointId, Skeleton, Transform};
use glam::DVec3;

/// How to write a BVH file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhWriteOptions {
    /// Rotation order of every joint; default `Xyz` (listed `Zrotation Yrotation Xrotation`, as
    /// CMU files do).
    pub rotation_order: EulerOrder,
    /// Decimal places of every value; default 6.
    pub precision: usize,
}

impl Default for BvhWriteOptions {
    fn default() -> Self {
        Self { rotation_order: EulerOrder::Xyz, precision: 6 }
    }
}

/// Writes `skeleton` with `frames × joints` local transforms (`locals`, frame-major) as BVH.
/// Roots get position and rotation channels; other joints rotation channels, plus position
/// channels where their translation moves away from the rest offset. Returns the text and the
/// warnings (BVH cannot store scale, so scaled joints are written without it).
///
/// # Panics
/// If `locals` is not a whole number of frames, or the frame time is not positive.
pub fn write_bvh(
    skeleton: &Skeleton,
    end_sites: &[(JointId, DVec3)],
    locals: &[Transform],
    frame_time_s: f64,
    options: &BvhWriteOptions,
) -> (String, Vec<String>) {
    let joints = skeleton.len();
    assert!(joints > 0 && locals.len().is_multiple_of(joints), "locals must hold whole frames");
    assert!(frame_time_s > 0.0, "frame time must be positive");
    let frames = locals.len() / joints;
    let mut warnings = Vec::new();
    // f32 sources (glTF) jitter around their rest values: only real motion gets channels.
    let animated_translation: Vec<bool> = skeleton
        .joints()
        .map(|j| {
            let rest = skeleton.rest()[j.index()].translation;
            let tolerance = 1e-5 * rest.length().max(1e-3);
            skeleton.parent(j).is_none()
                || (0..frames)
                    .any(|f| locals[f * joints + j.index()].translation.distance(rest) > tolerance)
        })
        .collect();
    let scale_error = |j: JointId| {
        (0..frames)
            .map(|f| (locals[f * joints + j.index()].scale - DVec3::ONE).abs().max_element())
            .fold(0.0, f64::max)
    };
    let scaled: Vec<(JointId, f64)> =
        skeleton.joints().map(|j| (j, scale_error(j))).filter(|(_, e)| *e > 1e-4).collect();
    if let Some((worst, error)) = scaled.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1)) {
        warnings.push(format!(
            "{} joints are scaled (up to {error:.3} from 1, at {:?}); BVH cannot store scale, written without it",
            scaled.len(),
            skeleton.name(worst)
        ));
    }
    let mut out = String::from("HIERARCHY\n");
    let context =
        Context { skeleton, end_sites, animated_translation: &animated_translation, options };
    for root in skeleton.joints().filter(|j| skeleton.parent(*j).is_none()) {
        context.joint(&mut out, root, 0);
    }
    let _ = writeln!(out, "MOTION\nFrames: {frames}\nFrame Time: {frame_time_s:.9}");
    let mut previous = vec![DVec3::NAN; joints];
    for frame in locals.chunks(joints) {
        let mut values: Vec<String> = Vec::with_capacity(joints * 6);
        for j in skeleton.joints() {
            let local = frame[j.index()];
            if animated_translation[j.index()] {
                values.extend(local.translation.to_array().map(|v| fixed(v, options.precision)));
            }
            let mut angles = options.rotation_order.from_quat(local.rotation);
            if previous[j.index()].is_finite() {
                angles = unwrap(angles, previous[j.index()]);
            }
            previous[j.index()] = angles;
            let [a, b, c] = options.rotation_order.axes();
            values
                .extend([c, b, a].map(|axis| fixed(angles[axis].to_degrees(), options.precision)));
        }
        out.push_str(&values.join(" "));
        out.push('\n');
    }
    (out, warnings)
}

struct Context<'a> {
    skeleton: &'a Skeleton,
    end_sites: &'a [(JointId, DVec3)],
    animated_translation: &'a [bool],
    options: &'a BvhWriteOptions,
}

impl Context<'_> {
    fn joint(&self, out: &mut String, joint: JointId, depth: usize) {
        let indent = "  ".repeat(depth);
        let keyword = if depth == 0 { "ROOT" } else { "JOINT" };
        let offset = self.skeleton.rest()[joint.index()].translation;
        let _ = writeln!(out, "{indent}{keyword} {}\n{indent}{{", self.skeleton.name(joint));
        let _ = writeln!(out, "{indent}  OFFSET {}", self.vector(offset));
        let [a, b, c] = self.options.rotation_order.axes();
        let rotations =
            [c, b, a].map(|axis| ["Xrotation", "Yrotation", "Zrotation"][axis]).join(" ");
        if self.animated_translation[joint.index()] {
            let _ = writeln!(out, "{indent}  CHANNELS 6 Xposition Yposition Zposition {rotations}");
        } else {
            let _ = writeln!(out, "{indent}  CHANNELS 3 {rotations}");
        }
        let mut children = self.skeleton.children(joint).peekable();
        if children.peek().is_none() {
            let site =
                self.end_sites.iter().find(|(j, _)| *j == joint).map_or(DVec3::ZERO, |(_, s)| *s);
            let _ = writeln!(
                out,
                "{indent}  End Site\n{indent}  {{\n{indent}    OFFSET {}\n{indent}  }}",
                self.vector(site)
            );
        }
        for child in children {
            self.joint(out, child, depth + 1);
        }
        let _ = writeln!(out, "{indent}}}");
    }

    fn vector(&self, v: DVec3) -> String {
        v.to_array().map(|x| fixed(x, self.options.precision)).join(" ")
    }
}

fn fixed(value: f64, precision: usize) -> String {
    let text = format!("{value:.precision$}");
    // "-0.000" reads back as 0 anyway; write it as such.
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_owned()
    } else {
        text
    }
}

fn unwrap(angles: DVec3, near: DVec3) -> DVec3 {
    let turn = std::f64::consts::TAU;
    let one = |a: f64, n: f64| a - turn * ((a - n) / turn).round();
    DVec3::new(one(angles.x, near.x), one(angles.y, near.y), one(angles.z, near.z))
}
