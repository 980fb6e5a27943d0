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
