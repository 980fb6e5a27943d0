//! `esk inspect`: what a character or motion file holds.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use esk_io::{Asf, Bvh, BvhImportOptions, GltfScene, UpAxis};

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The file to inspect: .glb, .gltf, .bvh, .asf, or .amc (with --asf).
    pub file: PathBuf,
    /// The ASF skeleton of an .amc file; default: the only .asf beside it.
    #[arg(long)]
    pub asf: Option<PathBuf>,
    /// Print machine-readable JSON instead of a tree.
    #[arg(long)]
    pub json: bool,
    /// Seconds per frame, overriding the file's header (some headers lie).
    #[arg(long)]
    pub frame_time: Option<f64>,
    /// Multiply all lengths by this factor.
    #[arg(long)]
    pub scale: Option<f64>,
    /// The file's up axis.
    #[arg(long, value_enum, default_value_t = Up::Y)]
    pub up: Up,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Up {
    #[default]
    Y,
    Z,
}

impl Up {
    pub fn axis(self) -> UpAxis {
        match self {
            Self::Y => UpAxis::Y,
            Self::Z => UpAxis::Z,
        }
    }
}

pub fn run(args: &InspectArgs) -> Result<()> {
    let extension =
        args.file.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match extension.as_str() {
        "bvh" => inspect_bvh(args),
        "glb" | "gltf" => inspect_gltf(args),
        "asf" | "amc" => inspect_asf(args),
        other => bail!("{}: cannot read .{other} files (glTF, BVH, ASF/AMC)", args.file.display()),
    }
}

fn inspect_gltf(args: &InspectArgs) -> Result<()> {
    let scene = GltfScene::read(&args.file)?;
    let summary = scene.summary();
    if args.json {
        return print(&format!("{}\n", serde_json::to_string_pretty(&summary)?));
    }
    let mut out = format!(
        "{}: glTF {} ({}), {} nodes ({} with meshes), {} skins, {} meshes, {} clips\n",
        args.file.display(),
        summary.version,
        summary.generator.as_deref().unwrap_or("unknown generator"),
        summary.nodes,
        summary.mesh_nodes,
        scene.skins.len(),
        scene.meshes.len(),
        scene.clips.len()
    );
    for (i, node) in scene.nodes.iter().enumerate() {
        let depth = std::iter::successors(node.parent, |p| scene.nodes[*p].parent).count();
        let mut marks = Vec::new();
        if let Some(m) = node.mesh {
            marks.push(format!("mesh {m}{}", if node.skin.is_some() { " (skinned)" } else { "" }));
        }
        if scene.skins.iter().any(|s| s.joints.contains(&i)) {
            marks.push("joint".to_owned());
        }
        out.push_str(&format!("{}{}  {}\n", "  ".repeat(depth + 1), node.name, marks.join(", ")));
    }
    if !summary.materials.is_empty() {
        let names: Vec<&str> =
            summary.materials.iter().map(|m| m["name"].as_str().unwrap_or("(unnamed)")).collect();
        out.push_str(&format!(
            "materials: {} ({} images, {} textures)\n",
            names.join(", "),
            summary.images,
            scene.look.textures.len()
        ));
    }
    for clip in &scene.clips {
        let end = clip.channels.iter().flat_map(|c| c.times.last()).fold(0.0f32, |a, b| a.max(*b));
        let name = clip.name.as_deref().unwrap_or("(unnamed)");
        out.push_str(&format!("clip {name}: {} channels, {end:.3} s\n", clip.channels.len()));
    }
    print(&out)
}

fn inspect_asf(args: &InspectArgs) -> Result<()> {
    let is_amc = args.file.extension().is_some_and(|e| e.eq_ignore_ascii_case("amc"));
    let asf_path = match (&args.asf, is_amc) {
        (Some(path), _) => path.clone(),
        (None, true) => esk_io::sibling_asf(&args.file)
            .map_err(|e| anyhow::anyhow!("{}: {e}; pass --asf", args.file.display()))?,
        (None, false) => args.file.clone(),
    };
    let asf = Asf::read(&asf_path)?;
    let frames = if is_amc { Some(asf.read_amc(&args.file)?.frames) } else { None };
    if args.json {
        let names: Vec<&str> = asf.bones.iter().map(|b| b.name.as_str()).collect();
        let parents: Vec<&str> = asf
            .bones
            .iter()
            .map(|b| b.parent.map_or("root", |p| asf.bones[p].name.as_str()))
            .collect();
        let json = serde_json::json!({
            "format": "asf", "bones": asf.bones.len(), "bone_names": names, "bone_parents": parents, "frames": frames,
        });
        return print(&format!("{}\n", serde_json::to_string_pretty(&json)?));
    }
    let mut out = format!("{}: ASF skeleton, {} bones", asf_path.display(), asf.bones.len());
    if let Some(frames) = frames {
        out.push_str(&format!("; {}: {frames} frames", args.file.display()));
    }
    out.push('\n');
    for bone in &asf.bones {
        let depth = std::iter::successors(bone.parent, |p| asf.bones[*p].parent).count();
        out.push_str(&format!(
            "{}{}  length {:.4}\n",
            "  ".repeat(depth + 1),
            bone.name,
            bone.length
        ));
    }
    print(&out)
}

fn inspect_bvh(args: &InspectArgs) -> Result<()> {
    let up = args.up.axis();
    let options = BvhImportOptions { frame_time_s: args.frame_time, scale: args.scale, up };
    let bvh = Bvh::read(&args.file, &options)?;
    let summary = bvh.summary();
    if args.json {
        return print(&format!("{}\n", serde_json::to_string_pretty(&summary)?));
    }
    let mut out = format!(
        "{}: BVH, {} joints ({} end sites), {} channels, {} frames at {:.3} fps ({:.3} s)\n",
        args.file.display(),
        summary.joints,
        summary.end_sites,
        summary.channels,
        summary.frames,
        summary.fps,
        summary.duration_s
    );
    for joint in &bvh.joints {
        let depth = std::iter::successors(joint.parent, |p| bvh.joints[*p].parent).count();
        let channels: Vec<&str> = joint.channels.iter().map(|c| c.name()).collect();
        out.push_str(&format!(
            "{}{}  [{}]\n",
            "  ".repeat(depth + 1),
            joint.name,
            channels.join(" ")
        ));
    }
    print(&out)
}

/// Writes to stdout; a closed pipe (`esk inspect … | head`) is not an error.
pub fn print(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
