//! The export dialog: bake the performance and write `.glb` or `.bvh` on a worker thread
//! (the UI keeps drawing, with a progress bar), through the same encoder as `esk bake`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::thread::JoinHandle;

use esk_core::Session;
use esk_core::bake::{bake, sample_frames};
use esk_io::export::{ExportOptions, Format, encode};

/// A bake and write in progress.
#[derive(Debug)]
struct Job {
    done: Arc<AtomicUsize>,
    total: usize,
    handle: JoinHandle<Result<String, String>>,
}

/// What the dialog asks, and the job it runs.
#[derive(Debug)]
pub struct ExportDialog {
    pub open: bool,
    /// Output file; its extension picks the format.
    pub path: String,
    /// Evaluate every N frames.
    pub sample: usize,
    pub options: ExportOptions,
    /// Also write the live sets (the runtime extension).
    pub runtime: bool,
    job: Option<Job>,
    /// The last export's summary or error.
    pub last: Option<Result<String, String>>,
}

impl ExportDialog {
    /// A dialog writing beside the project (`walk.esk.json` → `walk.glb`).
    pub fn new(project: Option<&Path>) -> Self {
        let path = project.map_or_else(
            || PathBuf::from("esk_export.glb"),
            |p| {
                let stem = p.file_name().and_then(|n| n.to_str()).unwrap_or("export");
                let stem = stem.trim_end_matches(".json").trim_end_matches(".esk");
                p.with_file_name(format!("{stem}.glb"))
            },
        );
        Self {
            open: false,
            path: path.display().to_string(),
            sample: 1,
            options: ExportOptions::default(),
            runtime: false,
            job: None,
            last: None,
        }
    }

    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// Frames baked so far and in all, while a job runs.
    pub fn progress(&self) -> Option<(usize, usize)> {
        self.job.as_ref().map(|job| (job.done.load(Ordering::Relaxed), job.total))
    }

    /// Starts baking and writing on a worker with its own copy of the compiled evaluator and
    /// playback (the document and its history stay with the UI).
    pub(crate) fn start(&mut self, session: &Session, project_dir: Option<PathBuf>) {
        let out = PathBuf::from(self.path.trim());
        let Some(format) = Format::of(&out) else {
            self.last = Some(Err(format!("{}: export writes .glb or .bvh", out.display())));
            return;
        };
        let project = session.project();
        let timeline = project.performance.timeline;
        let (setup, source) = (project.setup.clone(), project.character.clone());
        let (evaluator, playback) = (session.evaluator().clone(), session.playback().clone());
        let character = session.character().clone();
        let frames = timeline.frames as usize;
        let sample = self.sample.max(1);
        let (options, runtime) = (self.options, self.runtime);
        let done = Arc::new(AtomicUsize::new(0));
        let progress = Arc::clone(&done);
        let handle = std::thread::spawn(move || {
            let clip = out.file_stem().and_then(|s| s.to_str()).unwrap_or("take").to_owned();
            let baked = bake(&evaluator, &playback, &setup, &timeline, sample, |n| {
                progress.store(n, Ordering::Relaxed)
            });
            let dir = project_dir.as_deref();
            let program = runtime.then(|| evaluator.program());
            let exported =
                encode(&character, &source, &baked, &options, format, &clip, dir, program)
                    .map_err(|e| e.to_string())?;
            esk_io::project::write_atomically(&out, &exported.bytes)
                .map_err(|e| format!("{}: {e}", out.display()))?;
            let mut summary = format!("Exported {} to {}", exported.summary, out.display());
            for warning in exported.warnings {
                summary.push_str(&format!("; {warning}"));
            }
            Ok(summary)
        });
        self.job = Some(Job { done, total: sample_frames(frames, sample).len(), handle });
        self.last = None;
    }

    /// Collects a finished job's result.
    pub(crate) fn poll(&mut self) -> Option<&Result<String, String>> {
        if self.job.as_ref().is_some_and(|j| j.handle.is_finished()) {
            let job = self.job.take()?;
            self.last = Some(job.handle.join().unwrap_or_else(|_| Err("the export failed".into())));
            return self.last.as_ref();
        }
        None
    }
}
