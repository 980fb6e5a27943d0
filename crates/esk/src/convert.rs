//! `esk convert`: between motion formats (glTF, BVH or ASF/AMC in; BVH or glTF binary out).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use esk_io::{BvhWriteOptions, GltfScene, Motion, MotionReadOptions, write_glb, write_scene_glb};
use esk_rig::EulerOrder;

use crate::inspect::Up;

#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Input: a .glb/.gltf clip, a .bvh file, or an .amc motion (skeleton from --asf).
    pub input: PathBuf,
    /// Output: a .bvh or .glb file (written atomically).
    pub output: PathBuf,
    /// The clip of a glTF input, by name or index; default the first.
    #[arg(long)]
    pub clip: Option<String>,
    /// The skin of a glTF input whose joints become the skeleton; default 0.
    #[arg(long)]
    pub skin: Option<usize>,
    /// The ASF skeleton of an .amc input; default: the only .asf beside it.
    #[arg(long)]
    pub asf: Option<PathBuf>,
    /// Frames per second to sample a glTF clip at (default: its key rate), or of an AMC
    /// input (AMC stores none; default 120, CMU's capture rate).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Seconds per frame, overriding a BVH header.
    #[arg(long)]
    pub frame_time: Option<f64>,
    /// Rotation order of the written BVH.
    #[arg(long, value_enum, default_value_t = Order::Xyz)]
    pub rotation_order: Order,
    /// Decimal places of the written values.
    #[arg(long, default_value_t = 6)]
    pub precision: usize,
    /// Multiply all lengths by this factor.
    #[arg(long)]
    pub scale: Option<f64>,
    /// The input's up axis (BVH input).
    #[arg(long, value_enum, default_value_t = Up::Y)]
    pub up: Up,
}

/// Rotation orders by the axis turned first (`xyz` is listed `Zrotation Yrotation Xrotation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Order {
    Xyz,
    Xzy,
    Yxz,
    Yzx,
    Zxy,
    Zyx,
}

impl Order {
    fn euler(self) -> EulerOrder {
        match self {
            Self::Xyz => EulerOrder::Xyz,
            Self::Xzy => EulerOrder::Xzy,
            Self::Yxz => EulerOrder::Yxz,
            Self::Yzx => EulerOrder::Yzx,
            Self::Zxy => EulerOrder::Zxy,
            Self::Zyx => EulerOrder::Zyx,
        }
    }
}

fn extension(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase()
}

pub fn run(args: &ConvertArgs) -> Result<()> {
    let gltf_input = matches!(extension(&args.input).as_str(), "glb" | "gltf");
    if gltf_input && extension(&args.output) == "glb" && args.scale.is_none() {
        // glTF to glTF keeps the whole character: meshes, skins and every clip.
        let scene = GltfScene::read(&args.input)?;
        let (bytes, warnings) = write_scene_glb(&scene);
        warnings.iter().for_each(|w| eprintln!("warning: {w}"));
        write_atomically(&args.output, &bytes)?;
        eprintln!(
            "wrote {}: {} nodes, {} meshes, {} skins, {} clips, {} materials, {} images (weights renormalised)",
            args.output.display(),
            scene.nodes.len(),
            scene.meshes.len(),
            scene.skins.len(),
            scene.clips.len(),
            scene.look.materials.len(),
            scene.look.images.len()
        );
        return Ok(());
    }
    let options = MotionReadOptions {
        frame_time_s: args.frame_time,
        scale: args.scale,
        up: args.up.axis(),
        clip: args.clip.clone(),
        skin: args.skin,
        fps: args.fps,
        asf: args.asf.clone(),
    };
    let motion = read_motion(&args.input, &options).map_err(|e| {
        // The library names no flag; `esk convert` has the one that finds the skeleton.
        match e.downcast_ref::<esk_io::MotionReadError>() {
            Some(esk_io::MotionReadError::Asf { .. }) => anyhow::anyhow!("{e}; pass --asf"),
            _ => e,
        }
    })?;

    let bytes = match extension(&args.output).as_str() {
        "bvh" => {
            let order = args.rotation_order.euler();
            let options = BvhWriteOptions { rotation_order: order, precision: args.precision };
            let (text, warnings) = motion.to_bvh(&options);
            for warning in warnings {
                eprintln!("warning: {warning}");
            }
            text.into_bytes()
        }
        "glb" => {
            let stem = args.input.file_stem().map(|s| s.to_string_lossy().into_owned());
            write_glb(&motion, stem.as_deref().unwrap_or("clip"))
        }
        other => bail!("{}: cannot write .{other} files (.bvh, .glb)", args.output.display()),
    };
    write_atomically(&args.output, &bytes)?;
    eprintln!(
        "wrote {}: {} joints, {} frames at {:.3} fps",
        args.output.display(),
        motion.skeleton.len(),
        motion.frames(),
        1.0 / motion.frame_time_s
    );
    Ok(())
}

/// Writes to a temporary file beside `path`, syncs it, then renames it over `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    esk_io::project::write_atomically(path, bytes)
        .with_context(|| format!("writing {}", path.display()))
}

/// Reads a BVH, glTF clip or ASF/AMC take as a [`Motion`], printing what was simplified.
pub fn read_motion(input: &Path, options: &MotionReadOptions) -> Result<Motion> {
    let (motion, warnings) = Motion::read(input, options)?;
    warnings.iter().for_each(|w| eprintln!("warning: {w}"));
    Ok(motion)
}
