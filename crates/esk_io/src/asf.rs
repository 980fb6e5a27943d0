//! Acclaim ASF skeletons and AMC motions (the CMU motion-capture originals), import only.
//!
//! Conventions (Acclaim, as CMU's viewer applies them): a bone's `axis ax ay az XYZ` gives its
//! frame `C` (X turn first, then Y, then Z); its motion `M` is `Rz · Ry · Rx` of the AMC values
//! for its `dof`s; its global rotation is `parent · C · M · C⁻¹`; it runs from its parent's end
//! along `length × global · direction`.

use std::path::{Path, PathBuf};

use esk_rig::{EulerOrder, Skeleton, SkeletonBuilder, Transform};
use glam::{DQuat, DVec3};

/// The cgspeed BVH conversions of the CMU database name the ASF bones differently; this is the
/// correspondence (cgspeed joint, ASF bone), `root` being the ASF root.
pub const CGSPEED_TO_ASF: [(&str, &str); 31] = [
    ("Hips", "root"),
    ("LHipJoint", "lhipjoint"),
    ("LeftUpLeg", "lfemur"),
    ("LeftLeg", "ltibia"),
    ("LeftFoot", "lfoot"),
    ("LeftToeBase", "ltoes"),
    ("RHipJoint", "rhipjoint"),
    ("RightUpLeg", "rfemur"),
    ("RightLeg", "rtibia"),
    ("RightFoot", "rfoot"),
    ("RightToeBase", "rtoes"),
    ("LowerBack", "lowerback"),
    ("Spine", "upperback"),
    ("Spine1", "thorax"),
    ("Neck", "lowerneck"),
    ("Neck1", "upperneck"),
    ("Head", "head"),
    ("LeftShoulder", "lclavicle"),
    ("LeftArm", "lhumerus"),
    ("LeftForeArm", "lradius"),
    ("LeftHand", "lwrist"),
    ("LeftFingerBase", "lhand"),
    ("LeftHandIndex1", "lfingers"),
    ("LThumb", "lthumb"),
    ("RightShoulder", "rclavicle"),
    ("RightArm", "rhumerus"),
    ("RightForeArm", "rradius"),
    ("RightHand", "rwrist"),
    ("RightFingerBase", "rhand"),
    ("RightHandIndex1", "rfingers"),
    ("RThumb", "rthumb"),
];

/// A degree of freedom of a bone or the root.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    Tx,
    Ty,
    Tz,
    Rx,
    Ry,
    Rz,
}

impl Dof {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "tx" => Self::Tx,
            "ty" => Self::Ty,
            "tz" => Self::Tz,
            "rx" => Self::Rx,
            "ry" => Self::Ry,
            "rz" => Self::Rz,
            _ => return None,
        })
    }
}

/// A bone of an ASF skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct AsfBone {
    pub name: String,
    /// Index into [`Asf::bones`] of the parent bone; `None` when it hangs from the root.
    pub parent: Option<usize>,
    /// Unit direction at rest, global frame.
    pub direction: DVec3,
    /// Length in file units.
    pub length: f64,
    /// The bone's frame `C`.
    pub axis: DQuat,
    /// The AMC values this bone reads, in order.
    pub dofs: Vec<Dof>,
}

/// A parsed ASF skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Asf {
    /// The root's AMC value order (normally TX TY TZ RX RY RZ).
    pub root_order: Vec<Dof>,
    /// The root's frame `C`.
    pub root_axis: DQuat,
    /// Bones in hierarchy order (parents before children).
    pub bones: Vec<AsfBone>,
}

/// An AMC motion: per frame, the root's values then each bone's, in [`Asf::bones`] order.
#[derive(Debug, Clone, PartialEq)]
pub struct Amc {
    pub frames: usize,
    /// `frames × width` values, degrees for rotations.
    pub values: Vec<f64>,
    /// Values per frame.
    pub width: usize,
}

/// A malformed ASF or AMC file, with the 1-based line where it went wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AsfError {
    #[error("byte {byte_offset}: not UTF-8 text")]
    NotText { byte_offset: usize },
    #[error("line {line}: {message}")]
    Syntax { line: usize, message: String },
    #[error("line {line}: {what} is not a number: {token:?}")]
    BadNumber { line: usize, what: &'static str, token: String },
    #[error("line {line}: unknown bone {name:?}")]
    UnknownBone { line: usize, name: String },
    #[error("line {line}: the file ends inside {inside}")]
    Truncated { line: usize, inside: &'static str },
}

impl AsfError {
    /// The 1-based line of the problem (0 for a byte-offset error).
    pub fn line(&self) -> usize {
        match self {
            Self::NotText { .. } => 0,
            Self::Syntax { line, .. }
            | Self::BadNumber { line, .. }
            | Self::UnknownBone { line, .. }
            | Self::Truncated { line, .. } => *line,
        }
    }
}

/// An ASF or AMC file that could not be read, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum AsfFileError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: {error}")]
    Parse { path: PathBuf, error: AsfError },
}

fn text(bytes: &[u8]) -> Result<&str, AsfError> {
    std::str::from_utf8(bytes).map_err(|e| AsfError::NotText { byte_offset: e.valid_up_to() })
}

fn number(token: &str, line: usize, what: &'static str) -> Result<f64, AsfError> {
    token.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| AsfError::BadNumber {
        line,
        what,
        token: token.to_owned(),
    })
}

fn syntax(line: usize, message: impl Into<String>) -> AsfError {
    AsfError::Syntax { line, message: message.into() }
}

/// `ax ay az ORDER` → the frame rotation (degrees, ORDER's first axis turned first).
fn axis_frame(words: &[&str], line: usize) -> Result<DQuat, AsfError> {
    let [x, y, z, order] = words else {
        return Err(syntax(line, "axis needs three angles and an order such as XYZ"));
    };
    let angles =
        DVec3::new(number(x, line, "axis")?, number(y, line, "axis")?, number(z, line, "axis")?);
    let axes: Vec<usize> =
        order.chars().filter_map(|c| "XYZ".find(c.to_ascii_uppercase())).collect();
    let order = <[usize; 3]>::try_from(axes)
        .ok()
        .and_then(EulerOrder::from_axes)
        .ok_or_else(|| syntax(line, format!("axis order {order:?} is not a permutation of XYZ")))?;
    Ok(order.to_quat(angles * (std::f64::consts::PI / 180.0)))
}

impl Asf {
    /// Parses an ASF file's bytes.
    pub fn parse(bytes: &[u8]) -> Result<Self, AsfError> {
        let lines: Vec<(usize, Vec<&str>)> = text(bytes)?
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.split_whitespace().collect::<Vec<_>>()))
            .filter(|(_, w)| !w.is_empty() && !w[0].starts_with('#'))
            .collect();
        let mut asf =
            Self { root_order: Vec::new(), root_axis: DQuat::IDENTITY, bones: Vec::new() };
        let mut section = "";
        let mut bone: Option<(AsfBone, usize)> = None;
        let mut hierarchy: Vec<(usize, Vec<String>)> = Vec::new();
        for (line, words) in &lines {
            let (line, first) = (*line, words[0]);
            if let Some(name) = first.strip_prefix(':') {
                section = match name {
                    "root" | "bonedata" | "hierarchy" => name,
                    _ => "",
                };
                continue;
            }
            match (section, first) {
                ("root", "order") => {
                    asf.root_order = words[1..]
                        .iter()
                        .map(|w| {
                            Dof::from_name(w)
                                .ok_or_else(|| syntax(line, format!("unknown root dof {w:?}")))
                        })
                        .collect::<Result<_, _>>()?;
                }
                ("root", "axis") if words.len() == 2 => {
                    // The root's axis line names only an order; its angles are `orientation`.
                    bone = None;
                }
                ("root", "orientation") => {
                    let order = lines
                        .iter()
                        .find(|(_, w)| w[0] == "axis")
                        .map_or("XYZ", |(_, w)| w.get(1).copied().unwrap_or("XYZ"));
                    let mut words = words[1..].to_vec();
                    words.push(order);
                    asf.root_axis = axis_frame(&words, line)?;
                }
                ("bonedata", "begin") => {
                    let empty = AsfBone {
                        name: String::new(),
                        parent: None,
                        direction: DVec3::ZERO,
                        length: 0.0,
                        axis: DQuat::IDENTITY,
                        dofs: Vec::new(),
                    };
                    bone = Some((empty, line));
                }
                ("bonedata", "end") => {
                    let (done, start) =
                        bone.take().ok_or_else(|| syntax(line, "end without begin"))?;
                    if done.name.is_empty() {
                        return Err(syntax(start, "bone without a name"));
                    }
                    if !(done.direction * done.length).is_finite() {
                        let message =
                            format!("bone {:?}: direction × length is too large", done.name);
                        return Err(syntax(start, message));
                    }
                    asf.bones.push(done);
                }
                ("bonedata", key) => {
                    let Some((b, _)) = bone.as_mut() else { continue };
                    match key {
                        "name" => {
                            b.name = words
                                .get(1)
                                .ok_or_else(|| syntax(line, "name needs a value"))?
                                .to_string()
                        }
                        "direction" if words.len() == 4 => {
                            b.direction = DVec3::new(
                                number(words[1], line, "direction")?,
                                number(words[2], line, "direction")?,
                                number(words[3], line, "direction")?,
                            );
                        }
                        "length" if words.len() == 2 => {
                            b.length = number(words[1], line, "length")?
                        }
                        "axis" => b.axis = axis_frame(&words[1..], line)?,
                        "dof" => {
                            b.dofs = words[1..]
                                .iter()
                                .map(|w| {
                                    Dof::from_name(w)
                                        .ok_or_else(|| syntax(line, format!("unknown dof {w:?}")))
                                })
                                .collect::<Result<_, _>>()?;
                        }
                        "direction" | "length" => {
                            return Err(syntax(line, format!("malformed {key}")));
                        }
                        _ => {}
                    }
                }
                ("hierarchy", "begin" | "end") => {}
                ("hierarchy", _) => {
                    hierarchy.push((line, words.iter().map(|w| w.to_string()).collect()))
                }
                _ => {}
            }
        }
        if bone.is_some() {
            return Err(AsfError::Truncated {
                line: lines.last().map_or(0, |l| l.0),
                inside: "a bone",
            });
        }
        let last_line = lines.last().map_or(1, |l| l.0);
        if hierarchy.is_empty() && !asf.bones.is_empty() {
            return Err(syntax(last_line, "the file ends without a :hierarchy block"));
        }
        asf.link(&hierarchy, last_line)?;
        Ok(asf)
    }

    /// Applies the `:hierarchy` lines and orders bones parents first.
    fn link(
        &mut self,
        hierarchy: &[(usize, Vec<String>)],
        last_line: usize,
    ) -> Result<(), AsfError> {
        let index = |name: &str, line: usize, bones: &[AsfBone]| {
            bones
                .iter()
                .position(|b| b.name == name)
                .ok_or_else(|| AsfError::UnknownBone { line, name: name.to_owned() })
        };
        let mut parent_name: Vec<Option<String>> = vec![None; self.bones.len()];
        let mut attached = vec![false; self.bones.len()];
        for (line, words) in hierarchy {
            let parent = &words[0];
            if parent != "root" {
                index(parent, *line, &self.bones)?;
            }
            for child in &words[1..] {
                let c = index(child, *line, &self.bones)?;
                if attached[c] {
                    return Err(syntax(*line, format!("bone {child:?} has two parents")));
                }
                attached[c] = true;
                parent_name[c] = (parent != "root").then(|| parent.clone());
            }
        }
        // Depth-first order from the root (children in listing order), as the skeleton has it.
        let children_of = |parent: &Option<String>| -> Vec<usize> {
            (0..self.bones.len()).filter(|&i| attached[i] && parent_name[i] == *parent).collect()
        };
        let mut order = Vec::with_capacity(self.bones.len());
        let mut stack: Vec<usize> = children_of(&None).into_iter().rev().collect();
        while let Some(bone) = stack.pop() {
            if order.contains(&bone) {
                return Err(syntax(
                    hierarchy.first().map_or(0, |h| h.0),
                    "the hierarchy has a cycle",
                ));
            }
            order.push(bone);
            stack.extend(children_of(&Some(self.bones[bone].name.clone())).into_iter().rev());
        }
        if let Some(orphan) = (0..self.bones.len()).find(|i| !order.contains(i)) {
            let line = hierarchy.first().map_or(last_line, |h| h.0);
            return Err(syntax(
                line,
                format!("bone {:?} is not reachable from the root", self.bones[orphan].name),
            ));
        }
        let old = std::mem::take(&mut self.bones);
        self.bones = order.iter().map(|&i| old[i].clone()).collect();
        for i in 0..self.bones.len() {
            let parent = parent_name[order[i]].as_deref();
            self.bones[i].parent = parent.and_then(|p| self.bones.iter().position(|b| b.name == p));
        }
        Ok(())
    }

    /// Reads and parses an ASF file.
    pub fn read(path: &Path) -> Result<Self, AsfFileError> {
        let bytes = std::fs::read(path)
            .map_err(|error| AsfFileError::Io { path: path.to_owned(), error })?;
        Self::parse(&bytes).map_err(|error| AsfFileError::Parse { path: path.to_owned(), error })
    }

    /// Parses an AMC motion for this skeleton.
    pub fn parse_amc(&self, bytes: &[u8]) -> Result<Amc, AsfError> {
        let width = self.root_order.len() + self.bones.iter().map(|b| b.dofs.len()).sum::<usize>();
        let offsets: Vec<usize> = self
            .bones
            .iter()
            .scan(self.root_order.len(), |at, b| {
                let start = *at;
                *at += b.dofs.len();
                Some(start)
            })
            .collect();
        // Bones without dofs have no line in a frame.
        let lines_per_frame = 1 + self.bones.iter().filter(|b| !b.dofs.is_empty()).count();
        let mut values = Vec::new();
        let mut frames = 0;
        let mut seen = 0usize;
        let mut last_line = 0;
        for (i, raw) in text(bytes)?.lines().enumerate() {
            let line = i + 1;
            last_line = line;
            let words: Vec<&str> = raw.split_whitespace().collect();
            let Some(&first) = words.first() else { continue };
            if first.starts_with('#') || first.starts_with(':') {
                continue;
            }
            if words.len() == 1 && first.parse::<usize>().is_ok() {
                if frames > 0 && seen != lines_per_frame {
                    return Err(AsfError::Truncated { line, inside: "the previous frame" });
                }
                frames += 1;
                seen = 0;
                values.resize(frames * width, 0.0);
                continue;
            }
            if frames == 0 {
                return Err(syntax(line, "values before the first frame number"));
            }
            let (start, count) = if first == "root" {
                (0, self.root_order.len())
            } else {
                let b = self
                    .bones
                    .iter()
                    .position(|b| b.name == first)
                    .ok_or_else(|| AsfError::UnknownBone { line, name: first.to_owned() })?;
                (offsets[b], self.bones[b].dofs.len())
            };
            if words.len() - 1 != count {
                return Err(syntax(
                    line,
                    format!("{first} has {} values, its dofs are {count}", words.len() - 1),
                ));
            }
            let base = (frames - 1) * width + start;
            for (k, w) in words[1..].iter().enumerate() {
                values[base + k] = number(w, line, "a motion value")?;
            }
            seen += 1;
        }
        if frames > 0 && seen != lines_per_frame {
            return Err(AsfError::Truncated { line: last_line, inside: "the last frame" });
        }
        Ok(Amc { frames, values, width })
    }

    /// Reads and parses an AMC file for this skeleton.
    pub fn read_amc(&self, path: &Path) -> Result<Amc, AsfFileError> {
        let bytes = std::fs::read(path)
            .map_err(|error| AsfFileError::Io { path: path.to_owned(), error })?;
        self.parse_amc(&bytes).map_err(|error| AsfFileError::Parse { path: path.to_owned(), error })
    }

    /// The skeleton: a `root` joint, then one joint per bone at its start (its parent's end).
    pub fn skeleton(&self) -> Skeleton {
        let mut builder = SkeletonBuilder::new();
        builder.joint("root", None, Transform::IDENTITY);
        for bone in &self.bones {
            let (parent, offset) = match bone.parent {
                Some(p) => {
                    (self.bones[p].name.as_str(), self.bones[p].direction * self.bones[p].length)
                }
                None => ("root", DVec3::ZERO),
            };
            builder.joint(&bone.name, Some(parent), Transform::from_translation(offset));
        }
        builder.build().expect("a linked ASF hierarchy is a valid skeleton")
    }

    /// Global rotations (`[root, bones…]`) and the root position at `frame` (clamped to the
    /// last; an empty motion is the rest pose): the Acclaim forward kinematics,
    /// `parent · C · M · C⁻¹` down the hierarchy.
    pub fn global_rotations(&self, amc: &Amc, frame: usize, out: &mut [DQuat]) -> DVec3 {
        let rest = vec![0.0; amc.width];
        let frame = frame.min(amc.frames.saturating_sub(1));
        let values = amc.values.get(frame * amc.width..(frame + 1) * amc.width).unwrap_or(&rest);
        let (translation, root_motion) = motion(&self.root_order, &values[..self.root_order.len()]);
        out[0] = self.root_axis * root_motion * self.root_axis.inverse();
        let mut at = self.root_order.len();
        for (i, bone) in self.bones.iter().enumerate() {
            let (_, m) = motion(&bone.dofs, &values[at..at + bone.dofs.len()]);
            at += bone.dofs.len();
            let parent = bone.parent.map_or(out[0], |p| out[p + 1]);
            out[i + 1] = (parent * bone.axis * m * bone.axis.inverse()).normalize();
        }
        translation
    }

    /// Local transforms of [`Self::skeleton`]'s joints at `frame` (joint `i + 1` is bone `i`);
    /// `global` receives the global rotations.
    pub fn local_pose(&self, amc: &Amc, frame: usize, global: &mut [DQuat], out: &mut [Transform]) {
        let root_position = self.global_rotations(amc, frame, global);
        out[0] = Transform::from_translation_rotation(root_position, global[0]);
        for (i, bone) in self.bones.iter().enumerate() {
            let (parent_global, offset) = match bone.parent {
                Some(p) => (global[p + 1], self.bones[p].direction * self.bones[p].length),
                None => (global[0], DVec3::ZERO),
            };
            let rotation = (parent_global.inverse() * global[i + 1]).normalize();
            out[i + 1] = Transform::from_translation_rotation(offset, rotation);
        }
    }
}

/// Translation and rotation `Rz · Ry · Rx` (degrees) of one dof list's values.
fn motion(dofs: &[Dof], values: &[f64]) -> (DVec3, DQuat) {
    let (mut t, mut r) = (DVec3::ZERO, DVec3::ZERO);
    for (dof, v) in dofs.iter().zip(values) {
        match dof {
            Dof::Tx => t.x = *v,
            Dof::Ty => t.y = *v,
            Dof::Tz => t.z = *v,
            Dof::Rx => r.x = v.to_radians(),
            Dof::Ry => r.y = v.to_radians(),
            Dof::Rz => r.z = v.to_radians(),
        }
    }
    (t, EulerOrder::Xyz.to_quat(r))
}
