//! `esk inspect`: what a character or motion file holds.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use esk_io::{Bvh, BvhImportOptions, UpAxis};

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The file to inspect (BVH today; glTF and ASF/AMC arrive with the characters issue).
    pub file: PathBuf,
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

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Up {
    Y,
    Z,
}

pub fn run(args: &InspectArgs) -> Result<()> {
    let extension =
        args.file.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if extension != "bvh" {
        bail!(
            "{}: only BVH files can be inspected so far (glTF and ASF/AMC arrive with the characters issue)",
            args.file.display()
        );
    }
    let up = match args.up {
        Up::Y => UpAxis::Y,
        Up::Z => UpAxis::Z,
    };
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
