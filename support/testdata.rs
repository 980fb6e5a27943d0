//! Shared by the integration tests of every crate (`#[path]`-included, not a crate): finding the
//! real data of DESIGN §9 and reporting skips so that `.ci/run` can count them.

use std::path::PathBuf;

/// The data folder: `ESK_DATA_DIR`, else `../shared/data` beside the project root.
///
/// When it is missing the calling test is skipped with a message, or fails if
/// `ESK_REQUIRE_DATA=1` (as in CI).
pub fn data_dir(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("ESK_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    if dir.join("manifest.json").is_file() {
        return Some(dir);
    }
    skip(test, &format!("test data not found at {}", dir.display()), "ESK_REQUIRE_DATA");
    None
}

/// Skips `test`, or panics when the environment variable `require` is `1`.
pub fn skip(test: &str, why: &str, require: &str) {
    if std::env::var(require).is_ok_and(|v| v == "1") {
        panic!("{test}: {why}, and {require}=1 forbids skipping");
    }
    eprintln!("SKIPPED {test}: {why}");
    if let Some(log) = std::env::var_os("ESK_SKIP_LOG") {
        use std::io::Write;
        if let Ok(mut file) = std::fs::OpenOptions::new().create(true).append(true).open(log) {
            let _ = writeln!(file, "{test}: {why}");
        }
    }
}

/// Runs the Khronos glTF validator (`.ci/validator`, set up by `.ci/run` with npm) on `file`
/// and returns its one-line JSON report; `None` (a skip, or a failure when
/// `ESK_REQUIRE_VALIDATOR=1`) when node or the validator is missing.
pub fn validate_gltf(test: &str, file: &std::path::Path) -> Option<String> {
    let script = std::env::var_os("ESK_VALIDATOR").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../.ci/validator/validate.mjs")
    });
    let installed = script.with_file_name("node_modules").join("gltf-validator").is_dir();
    let output = installed
        .then(|| std::process::Command::new("node").arg(&script).arg(file).output().ok())
        .flatten();
    match output {
        Some(out) if out.status.success() => {
            Some(String::from_utf8_lossy(&out.stdout).into_owned())
        }
        Some(out) => {
            panic!("{test}: the validator failed: {}", String::from_utf8_lossy(&out.stderr))
        }
        None => {
            let why = format!(
                "no glTF validator at {} (cd .ci/validator && npm install)",
                script.display()
            );
            skip(test, &why, "ESK_REQUIRE_VALIDATOR");
            None
        }
    }
}
