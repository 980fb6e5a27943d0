//! Project files (`.esk.json`, DESIGN §7): a versioned header with a migration chain, the
//! character by built-in name or by file + SHA-256, lossless floats, atomic saves, and the take
//! journal that makes a crash mid-take lose at most the last second.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use esk_core::LayerId;
use esk_core::banks::BankSwitch;
use esk_core::project::ProjectError;
use esk_core::recorder::{Take, TakeSample, TakeSettings, WeightSample, WeightTake};
use esk_core::{Character, CharacterSource, Project, SOLVER_VERSION};
use esk_creatures::{Creature, GENERATOR_VERSION};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::bvh::Bvh;
use crate::gltf_read::GltfScene;

/// The `format` every project file starts with.
pub const PROJECT_FORMAT: &str = "esk-project";
/// The version this build writes; older ones load through [`migrate`].
///
/// - 1: layers as a map from id to layer, stacked in id order.
/// - 2: layers as a list of `{"id", "layer"}` in stacking order, so layers can be reordered.
/// - 3: a binding table (`"bindings"`): input sources driving controllers, and what each
///   controller does on release.
pub const PROJECT_VERSION: u32 = 5;
/// How often a take in progress reaches the disk at the latest, in seconds of event time.
pub const JOURNAL_FLUSH_INTERVAL_S: f64 = 0.5;

/// Why a project could not be opened or saved. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ProjectFileError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}:{line}:{column}: {message}")]
    Json { path: PathBuf, line: usize, column: usize, message: String },
    #[error(
        "{path}: not an esk project ({}, expected \"esk-project\")",
        .found.as_ref().map_or("it has no \"format\"".to_owned(), |f| format!("its \"format\" is {f:?}"))
    )]
    NotAProject { path: PathBuf, found: Option<String> },
    #[error(
        "{path}: project version {version} is newer than this esk reads (up to {PROJECT_VERSION}); \
         update esk — the file was not changed"
    )]
    Newer { path: PathBuf, version: u32 },
    #[error("{path}: migrating from version {from}: {error}")]
    Migration { path: PathBuf, from: u32, error: MigrationError },
    #[error("{path}: {error}")]
    Invalid { path: PathBuf, error: ProjectError },
    #[error("{path}: no built-in creature {builtin:?} (try {})", Creature::ALL.map(Creature::name).join(", "))]
    UnknownCreature { path: PathBuf, builtin: String },
    /// The character file the project names could not be read.
    #[error("{path}: character: {error}")]
    Character { path: PathBuf, error: CharacterFileError },
    #[error(
        "{path}: character file {file} changed since the project was saved (sha256 {found}, \
         expected {expected}); the setup may not fit it"
    )]
    CharacterChanged { path: PathBuf, file: String, expected: String, found: String },
}

/// Why a file older than [`PROJECT_VERSION`] could not be brought up to it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MigrationError {
    #[error("no migration from version {0}")]
    NoStep(u32),
    /// A field the old version must have is missing or of the wrong type.
    #[error("{field} {problem} in version {version}")]
    Field { version: u32, field: &'static str, problem: &'static str },
    #[error("performance.layers: key {0:?} is not a layer id")]
    LayerKey(String),
    /// The migrated JSON does not read as the current version.
    #[error("{0}")]
    Json(String),
}

/// Why a character file (glTF or BVH) could not give a character.
#[derive(Debug, thiserror::Error)]
pub enum CharacterFileError {
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error(transparent)]
    Gltf(#[from] crate::GltfError),
    #[error("{path}: {error}")]
    Bvh { path: PathBuf, error: crate::BvhError },
    #[error("{path}: not a .glb, .gltf or .bvh file")]
    Unsupported { path: PathBuf },
}

/// A project opened from disk.
#[derive(Debug, Clone)]
pub struct Opened {
    pub project: Project,
    pub character: Character,
    /// The version the file was written in (older than [`PROJECT_VERSION`] if migrated).
    pub file_version: u32,
    pub solver_version: u32,
    /// Things the user should hear about (migration, solver or generator version drift,
    /// a stale journal).
    pub warnings: Vec<String>,
    /// Takes found in the journal next to the file: recorded after the last save, not yet in
    /// `project`. Add them (`Session::add_take`) and save to keep them.
    pub recovered: Vec<Take>,
    /// The passes of `recovered`: ranges recorded together, to add as one undo step each
    /// (`Session::add_pass`).
    pub recovered_passes: Vec<std::ops::Range<usize>>,
    /// Each recovered pass's layer weights (parallel to `recovered_passes`).
    pub recovered_weights: Vec<Vec<WeightTake>>,
    /// Each recovered pass's live bank switches (parallel to `recovered_passes`).
    pub recovered_switches: Vec<Vec<BankSwitch>>,
    /// SHA-256 of the file's bytes (the base a new journal refers to).
    pub sha256: String,
}

/// Lowercase hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

#[derive(Serialize)]
struct Header<'a> {
    format: &'a str,
    version: u32,
    solver_version: u32,
    #[serde(flatten)]
    project: &'a Project,
}

#[derive(Deserialize)]
struct HeaderIn {
    format: Option<String>,
    version: Option<u32>,
    solver_version: Option<u32>,
}

/// The project as the current version's JSON (pretty, lossless floats, stable key order).
pub fn to_json(project: &Project) -> String {
    let header = Header {
        format: PROJECT_FORMAT,
        version: PROJECT_VERSION,
        solver_version: SOLVER_VERSION,
        project,
    };
    let pretty = serde_json::to_string_pretty(&header).expect("a project always serialises");
    let mut text = inline_number_arrays(&pretty);
    text.push('\n');
    text
}

/// Puts every array holding only numbers on one line (`[0.1, 0.2, 0.3]`), so positions and
/// takes stay readable and diffable instead of one number per line.
fn inline_number_arrays(pretty: &str) -> String {
    let bytes = pretty.as_bytes();
    let mut out: Vec<u8> = Vec::with_capacity(pretty.len());
    let (mut i, mut in_string, mut escaped) = (0, false, false);
    while i < bytes.len() {
        let c = bytes[i];
        if in_string {
            in_string = c != b'"' || escaped;
            escaped = c == b'\\' && !escaped;
        } else if c == b'"' {
            in_string = true;
        } else if c == b'[' {
            let close = pretty[i..].find(']').map(|k| i + k);
            if let Some(close) = close {
                let inner = &pretty[i + 1..close];
                let numeric =
                    inner.bytes().all(|b| b.is_ascii_digit() || b"-+.eE, \n".contains(&b));
                if numeric && inner.bytes().any(|b| b.is_ascii_digit()) {
                    let items: Vec<&str> = inner.split(',').map(str::trim).collect();
                    out.push(b'[');
                    out.extend_from_slice(items.join(", ").as_bytes());
                    out.push(b']');
                    i = close + 1;
                    continue;
                }
            }
        }
        out.push(c);
        i += 1;
    }
    // Only ASCII brackets, digits and whitespace were rewritten; multi-byte text is copied whole.
    String::from_utf8(out).expect("still UTF-8")
}

fn json_error(path: &Path, e: &serde_json::Error) -> ProjectFileError {
    ProjectFileError::Json {
        path: path.to_owned(),
        line: e.line(),
        column: e.column(),
        message: json_message(e),
    }
}

/// serde_json's message without its " at line L column C" (errors here put the place first).
pub(crate) fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    text.strip_suffix(&suffix).map_or(text.clone(), str::to_owned)
}

/// Parses project text (any supported version) without resolving the character. Returns the
/// project, the file's version and solver version.
pub fn parse(text: &str, path: &Path) -> Result<(Project, u32, u32), ProjectFileError> {
    let header: HeaderIn = serde_json::from_str(text).map_err(|e| json_error(path, &e))?;
    if header.format.as_deref() != Some(PROJECT_FORMAT) {
        return Err(ProjectFileError::NotAProject { path: path.to_owned(), found: header.format });
    }
    let version = header.version.ok_or_else(|| ProjectFileError::Json {
        path: path.to_owned(),
        line: 1,
        column: 1,
        message: "missing \"version\"".to_owned(),
    })?;
    if version > PROJECT_VERSION {
        return Err(ProjectFileError::Newer { path: path.to_owned(), version });
    }
    let solver_version = header.solver_version.unwrap_or(1);
    let project = if version == PROJECT_VERSION {
        // The current version parses straight from the text, so errors carry line and column.
        serde_json::from_str(text).map_err(|e| json_error(path, &e))?
    } else {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| json_error(path, &e))?;
        let migration =
            |error| ProjectFileError::Migration { path: path.to_owned(), from: version, error };
        let value = migrate(value, version).map_err(migration)?;
        serde_json::from_value(value)
            .map_err(|e| migration(MigrationError::Json(json_message(&e))))?
    };
    Ok((project, version, solver_version))
}

/// Brings a parsed file of `version` up to [`PROJECT_VERSION`], one step per version.
pub fn migrate(
    mut value: serde_json::Value,
    version: u32,
) -> Result<serde_json::Value, MigrationError> {
    let mut version = version;
    while version < PROJECT_VERSION {
        value = match version {
            1 => v1_to_v2(value)?,
            2 => v2_to_v3(value)?,
            3 => v3_to_v4(value)?,
            4 => v4_to_v5(value)?,
            v => return Err(MigrationError::NoStep(v)),
        };
        version += 1;
    }
    Ok(value)
}

/// v1 → v2: `performance.layers` from `{"<id>": layer}` (stacked in id order) to
/// `[{"id": id, "layer": layer}]` in that order.
fn v1_to_v2(mut value: serde_json::Value) -> Result<serde_json::Value, MigrationError> {
    let field =
        |problem| MigrationError::Field { version: 1, field: "performance.layers", problem };
    let layers = value.pointer_mut("/performance/layers").ok_or(field("is missing"))?;
    let map = layers.as_object().ok_or(field("is not an object"))?;
    let mut entries = Vec::with_capacity(map.len());
    for (key, layer) in map {
        let id: u32 = key.parse().map_err(|_| MigrationError::LayerKey(key.clone()))?;
        entries.push((id, layer.clone()));
    }
    entries.sort_by_key(|(id, _)| *id);
    *layers = serde_json::Value::Array(
        entries
            .into_iter()
            .map(|(id, layer)| serde_json::json!({ "id": id, "layer": layer }))
            .collect(),
    );
    value["version"] = serde_json::json!(2);
    Ok(value)
}

/// v2 → v3: an empty binding table.
fn v2_to_v3(mut value: serde_json::Value) -> Result<serde_json::Value, MigrationError> {
    let object = value.as_object_mut().ok_or(MigrationError::Field {
        version: 2,
        field: "the file",
        problem: "is not an object",
    })?;
    object.insert("bindings".to_owned(), serde_json::json!({ "bindings": [], "release": [] }));
    value["version"] = serde_json::json!(3);
    Ok(value)
}

/// v3 → v4: one bank, [`esk_core::FIRST_BANK_NAME`], holding every set; an empty bank lane;
/// no contacts.
fn v3_to_v4(mut value: serde_json::Value) -> Result<serde_json::Value, MigrationError> {
    let field = |field, problem| MigrationError::Field { version: 3, field, problem };
    let setup = value
        .get_mut("setup")
        .and_then(serde_json::Value::as_object_mut)
        .ok_or(field("setup", "is missing or not an object"))?;
    let sets = setup
        .get_mut("sets")
        .and_then(serde_json::Value::as_object_mut)
        .ok_or(field("setup.sets", "is missing or not an object"))?;
    for set in sets.values_mut() {
        let set = set.as_object_mut().ok_or(field("setup.sets", "holds a non-object"))?;
        set.insert("bank".to_owned(), serde_json::json!(0));
    }
    setup.insert(
        "banks".to_owned(),
        serde_json::json!({ "0": { "name": esk_core::FIRST_BANK_NAME } }),
    );
    setup.insert("next_bank".to_owned(), serde_json::json!(1));
    let performance = value
        .get_mut("performance")
        .and_then(serde_json::Value::as_object_mut)
        .ok_or(field("performance", "is missing or not an object"))?;
    performance.insert("bank_switches".to_owned(), serde_json::json!([]));
    let contacts =
        serde_json::to_value(esk_core::contacts::Contacts::default()).expect("contacts serialise");
    performance.insert("contacts".to_owned(), contacts);
    value["version"] = serde_json::json!(4);
    Ok(value)
}

/// v4 → v5 (curve manipulators): every locator says its axes, `Joint`, the frame it was made
/// with. Curves are new; nothing older has one.
fn v4_to_v5(mut value: serde_json::Value) -> Result<serde_json::Value, MigrationError> {
    let field = |field, problem| MigrationError::Field { version: 4, field, problem };
    let manipulators = value
        .pointer_mut("/setup/manipulators")
        .and_then(serde_json::Value::as_object_mut)
        .ok_or(field("setup.manipulators", "is missing or not an object"))?;
    for manipulator in manipulators.values_mut() {
        if let Some(locator) =
            manipulator.pointer_mut("/kind/Locator").and_then(serde_json::Value::as_object_mut)
        {
            locator.insert("axes".to_owned(), serde_json::json!("Joint"));
        }
    }
    value["version"] = serde_json::json!(5);
    Ok(value)
}

/// Builds the character a project names; `project_dir` anchors relative file paths.
pub fn resolve_character(
    source: &CharacterSource,
    project_dir: &Path,
    path: &Path,
) -> Result<(Character, Vec<String>), ProjectFileError> {
    let mut warnings = Vec::new();
    let character_error =
        |error: CharacterFileError| ProjectFileError::Character { path: path.to_owned(), error };
    match source {
        CharacterSource::Builtin { builtin, generator_version } => {
            let creature =
                Creature::from_name(builtin).ok_or_else(|| ProjectFileError::UnknownCreature {
                    path: path.to_owned(),
                    builtin: builtin.clone(),
                })?;
            if *generator_version != GENERATOR_VERSION {
                warnings.push(format!(
                    "the built-in {builtin} was generated by version {generator_version}, this esk \
                     generates version {GENERATOR_VERSION}: its shape may differ"
                ));
            }
            Ok((creature.build().character, warnings))
        }
        CharacterSource::File { file, sha256 } => {
            let full = project_dir.join(file);
            let bytes = std::fs::read(&full).map_err(|error| {
                character_error(CharacterFileError::Io { path: full.clone(), error })
            })?;
            let found = sha256_hex(&bytes);
            if &found != sha256 {
                return Err(ProjectFileError::CharacterChanged {
                    path: path.to_owned(),
                    file: full.display().to_string(),
                    expected: sha256.clone(),
                    found,
                });
            }
            Ok((character_from_file(&full, &bytes).map_err(character_error)?, warnings))
        }
    }
}

/// A character (skeleton and rest pose) from a glTF or BVH file's bytes.
pub fn character_from_file(path: &Path, bytes: &[u8]) -> Result<Character, CharacterFileError> {
    let name = path.file_stem().and_then(|n| n.to_str()).unwrap_or("character");
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let skeleton = match extension.as_str() {
        "glb" | "gltf" => GltfScene::parse(bytes, path)?.skeleton(),
        "bvh" => Bvh::parse(bytes)
            .map_err(|error| CharacterFileError::Bvh { path: path.to_owned(), error })?
            .skeleton(),
        _ => return Err(CharacterFileError::Unsupported { path: path.to_owned() }),
    };
    Ok(Character::new(name, skeleton))
}

/// The pose a character's rig is measured in (mirror pairs, suggestions), and which of its
/// nodes are joints: a glTF file's skin bind pose and skin joints (its rest pose can be posed
/// asymmetrically, and its mesh and end nodes are no joints); else the rest pose, every node a
/// joint. A file that cannot be read again falls back to the rest pose.
pub fn rig_pose(file: Option<&Path>, character: &Character) -> (Vec<glam::DAffine3>, Vec<bool>) {
    let rest = || (character.rest_model.clone(), vec![true; character.skeleton.len()]);
    let gltf = file.is_some_and(|f| {
        matches!(
            f.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref(),
            Some("glb" | "gltf")
        )
    });
    match file {
        Some(file) if gltf => GltfScene::read(file)
            .ok()
            .and_then(|scene| scene.bind_pose(&character.skeleton, &character.rest_model))
            .unwrap_or_else(rest),
        _ => rest(),
    }
}

/// Opens a project: parses (migrating older versions), resolves and checks the character,
/// validates the setup and performance against it, and collects journaled takes.
pub fn open(path: &Path) -> Result<Opened, ProjectFileError> {
    let io = |error| ProjectFileError::Io { path: path.to_owned(), error };
    let bytes = std::fs::read(path).map_err(io)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| ProjectFileError::Json {
        path: path.to_owned(),
        line: 1,
        column: 1,
        message: format!("not UTF-8 text: {e}"),
    })?;
    let (project, file_version, solver_version) = parse(text, path)?;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let (character, mut warnings) = resolve_character(&project.character, dir, path)?;
    project
        .validate(&character)
        .map_err(|error| ProjectFileError::Invalid { path: path.to_owned(), error })?;
    if file_version < PROJECT_VERSION {
        warnings.push(format!(
            "migrated from project version {file_version} to {PROJECT_VERSION}; saving writes \
             version {PROJECT_VERSION}"
        ));
    }
    if solver_version != SOLVER_VERSION {
        warnings.push(format!(
            "made with solver version {solver_version}, this esk evaluates with version \
             {SOLVER_VERSION}: baked output may differ"
        ));
    }
    let sha256 = sha256_hex(&bytes);
    let (mut recovered, mut recovered_passes, mut recovered_weights, mut recovered_switches) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    if let Some(journal) = read_journal(&journal_path(path))? {
        if journal.base_sha256 == sha256 {
            recovered = journal.takes;
            recovered_passes = journal.passes;
            recovered_weights = journal.weights;
            recovered_switches = journal.switches;
        } else {
            warnings.push(format!(
                "ignored journal {}: it belongs to an earlier save of this project",
                journal_path(path).display()
            ));
        }
    }
    Ok(Opened {
        project,
        character,
        file_version,
        solver_version,
        warnings,
        recovered,
        recovered_passes,
        recovered_weights,
        recovered_switches,
        sha256,
    })
}

/// Test hook: milliseconds to pause inside a save after the new file is written and synced
/// but before it replaces the old one (lets a test kill a save half-way).
pub const SAVE_PAUSE_ENV: &str = "ESK_TEST_SAVE_PAUSE_MS";

/// Writes `bytes` to `path` atomically: a temporary file beside it, fsync, rename, fsync of
/// the directory. A crash leaves either the old file or the new one, never a mix.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let temporary = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut file = File::create(&temporary)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        if let Some(ms) = std::env::var(SAVE_PAUSE_ENV).ok().and_then(|v| v.parse::<u64>().ok()) {
            std::thread::sleep(std::time::Duration::from_millis(ms));
        }
        std::fs::rename(&temporary, path)?;
        // Durability of the rename itself; not every platform can open a directory.
        if let Ok(d) = File::open(dir) {
            d.sync_all().ok();
        }
        Ok(())
    })();
    if result.is_err() {
        std::fs::remove_file(&temporary).ok();
    }
    result
}

/// Saves a project atomically and then retires its journal (its takes are in the file now).
/// Refuses to replace a file that is not a project this esk can read, so a corrupt or newer
/// file is never overwritten. Returns the SHA-256 of what was written.
pub fn save(path: &Path, project: &Project) -> Result<String, ProjectFileError> {
    let io = |error| ProjectFileError::Io { path: path.to_owned(), error };
    match std::fs::read(path) {
        Ok(existing) => {
            let text = String::from_utf8_lossy(&existing);
            parse(&text, path)?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(io(e)),
    }
    let text = to_json(project);
    write_atomically(path, text.as_bytes()).map_err(io)?;
    remove_stale_temporaries(path);
    match std::fs::remove_file(journal_path(path)) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(ProjectFileError::Io { path: journal_path(path), error: e }),
    }
    Ok(sha256_hex(text.as_bytes()))
}

/// Removes temporary files that saves killed half-way left beside `path` (they never replaced
/// the project, so nothing in them is needed).
fn remove_stale_temporaries(path: &Path) {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else {
        return;
    };
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let prefix = format!(".{name}.");
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(file_name) = file_name.to_str() else { continue };
        if file_name.starts_with(&prefix) && file_name.ends_with(".tmp") {
            std::fs::remove_file(entry.path()).ok();
        }
    }
}

/// Where the journal of `project_path` lives: `<file>.journal` beside it.
pub fn journal_path(project_path: &Path) -> PathBuf {
    let mut name = project_path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".journal");
    project_path.with_file_name(name)
}

/// The journal version this build writes: 2 numbers every take and groups a pass's takes; 3
/// adds the bank switches made live during a pass.
pub const JOURNAL_VERSION: u32 = 3;

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum JournalLine {
    /// First line: which save the journal continues from (version 1 had no version).
    Journal {
        format: String,
        #[serde(default = "journal_v1", skip_serializing_if = "is_v1")]
        version: u32,
        base_sha256: String,
    },
    /// Version 1: a take begins (a pass of one).
    Take(TakeSettings),
    /// Version 1: samples of the current take.
    Samples(Vec<TakeSample>),
    /// A pass begins: its takes, numbered across the journal.
    Pass(Vec<PassTake>),
    /// The layer weights the pass just begun records, numbered on from its takes.
    PassWeights(Vec<PassWeight>),
    /// Samples of the take numbered `take`.
    TakeSamples { take: u32, samples: Vec<TakeSample> },
    /// Samples of the weight take numbered `take`.
    WeightSamples { take: u32, samples: Vec<WeightSample> },
    /// A bank switch made live during the current pass.
    BankSwitch(BankSwitch),
}

#[derive(Debug, Serialize, Deserialize)]
struct PassWeight {
    id: u32,
    layer: LayerId,
}

#[derive(Debug, Serialize, Deserialize)]
struct PassTake {
    id: u32,
    settings: TakeSettings,
}

fn journal_v1() -> u32 {
    1
}

fn is_v1(version: &u32) -> bool {
    *version == 1
}

/// What a journal held.
#[derive(Debug, Clone, PartialEq)]
pub struct JournalContents {
    pub base_sha256: String,
    /// The journal's version (1: before passes).
    pub version: u32,
    /// Every take, in the order they began.
    pub takes: Vec<Take>,
    /// The passes: ranges of `takes` recorded together (one undo step each).
    pub passes: Vec<std::ops::Range<usize>>,
    /// Each pass's layer weights (parallel to `passes`).
    pub weights: Vec<Vec<WeightTake>>,
    /// Each pass's live bank switches (parallel to `passes`).
    pub switches: Vec<Vec<BankSwitch>>,
    /// A torn last line (the process died while writing it) was skipped.
    pub torn_tail: bool,
}

/// Reads a journal; `None` if there is none. A torn final line is skipped; damage elsewhere is
/// an error naming the line.
pub fn read_journal(path: &Path) -> Result<Option<JournalContents>, ProjectFileError> {
    match std::fs::read(path) {
        Ok(bytes) => parse_journal(&bytes, path).map(Some),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ProjectFileError::Io { path: path.to_owned(), error: e }),
    }
}

/// Parses a journal's bytes; `path` names it in errors.
pub fn parse_journal(bytes: &[u8], path: &Path) -> Result<JournalContents, ProjectFileError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()].iter().filter(|b| **b == b'\n').count();
        let message = "not UTF-8 text".to_owned();
        ProjectFileError::Json { path: path.to_owned(), line, column: 1, message }
    })?;
    let lines: Vec<&str> = text.lines().collect();
    let mut contents = JournalContents {
        base_sha256: String::new(),
        version: 1,
        takes: Vec::new(),
        passes: Vec::new(),
        weights: Vec::new(),
        switches: Vec::new(),
        torn_tail: false,
    };
    // Take ids (version 2) → index in `contents.takes`, or (pass, index) of a weight take.
    let mut ids: Vec<(u32, usize)> = Vec::new();
    let mut weight_ids: Vec<(u32, usize, usize)> = Vec::new();
    for (index, line) in lines.iter().enumerate() {
        let parsed = match serde_json::from_str::<JournalLine>(line) {
            Ok(parsed) => parsed,
            Err(_) if index + 1 == lines.len() => {
                contents.torn_tail = true;
                break;
            }
            Err(e) => {
                return Err(ProjectFileError::Json {
                    path: path.to_owned(),
                    line: index + 1,
                    column: e.column(),
                    message: json_message(&e),
                });
            }
        };
        let takes = &mut contents.takes;
        match parsed {
            JournalLine::Journal { base_sha256, version, .. } if index == 0 => {
                contents.base_sha256 = base_sha256;
                contents.version = version;
            }
            JournalLine::Take(settings) if index > 0 => {
                contents.passes.push(takes.len()..takes.len() + 1);
                contents.weights.push(Vec::new());
                contents.switches.push(Vec::new());
                takes.push(Take { settings, samples: Vec::new() });
            }
            JournalLine::Samples(samples) if index > 0 => match takes.last_mut() {
                Some(take) => take.samples.extend(samples),
                None => return Err(journal_order(path, index)),
            },
            JournalLine::Pass(pass) if index > 0 && !pass.is_empty() => {
                let first = takes.len();
                for PassTake { id, settings } in pass {
                    if ids.iter().any(|(known, _)| *known == id) {
                        return Err(journal_line(path, index, format!("take {id} begins twice")));
                    }
                    ids.push((id, takes.len()));
                    takes.push(Take { settings, samples: Vec::new() });
                }
                contents.passes.push(first..takes.len());
                contents.weights.push(Vec::new());
                contents.switches.push(Vec::new());
            }
            JournalLine::BankSwitch(switch) if index > 0 => match contents.switches.last_mut() {
                Some(list) => list.push(switch),
                None => return Err(journal_order(path, index)),
            },
            JournalLine::PassWeights(weights) if index > 0 => {
                let pass = contents.weights.len();
                let Some(list) = contents.weights.last_mut() else {
                    return Err(journal_order(path, index));
                };
                for PassWeight { id, layer } in weights {
                    let known = ids.iter().any(|(k, _)| *k == id)
                        || weight_ids.iter().any(|(k, _, _)| *k == id);
                    if known {
                        return Err(journal_line(path, index, format!("take {id} begins twice")));
                    }
                    weight_ids.push((id, pass - 1, list.len()));
                    list.push(WeightTake { layer, samples: Vec::new() });
                }
            }
            JournalLine::WeightSamples { take, samples } if index > 0 => {
                match weight_ids.iter().find(|(id, _, _)| *id == take) {
                    Some(&(_, pass, at)) => contents.weights[pass][at].samples.extend(samples),
                    None => {
                        let message = format!("samples of take {take}, which has not begun");
                        return Err(journal_line(path, index, message));
                    }
                }
            }
            JournalLine::TakeSamples { take, samples } if index > 0 => {
                match ids.iter().find(|(id, _)| *id == take) {
                    Some(&(_, at)) => takes[at].samples.extend(samples),
                    None => {
                        let message = format!("samples of take {take}, which has not begun");
                        return Err(journal_line(path, index, message));
                    }
                }
            }
            _ => return Err(journal_order(path, index)),
        }
    }
    Ok(contents)
}

fn journal_line(path: &Path, index: usize, message: String) -> ProjectFileError {
    ProjectFileError::Json { path: path.to_owned(), line: index + 1, column: 1, message }
}

fn journal_order(path: &Path, index: usize) -> ProjectFileError {
    ProjectFileError::Json {
        path: path.to_owned(),
        line: index + 1,
        column: 1,
        message: "journal lines out of order (header, then a pass, then its samples)".to_owned(),
    }
}

/// Appends takes in progress to a project's journal and syncs it at least every
/// [`JOURNAL_FLUSH_INTERVAL_S`] of event time.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    /// The current pass: each take's id and how many of its samples are written.
    pass: Vec<(u32, usize)>,
    /// The same for the pass's weight takes.
    pass_weights: Vec<(u32, usize)>,
    /// The id the next take gets.
    next_id: u32,
    last_flush_wall_s: Option<f64>,
}

impl Journal {
    /// Opens (or starts) the journal of `project_path`, continuing from the save whose bytes
    /// hash to `base_sha256`. An existing journal from the same save is appended to.
    pub fn open(project_path: &Path, base_sha256: &str) -> Result<Self, ProjectFileError> {
        let path = journal_path(project_path);
        let io = |error| ProjectFileError::Io { path: path.clone(), error };
        let existing = match read_journal(&path) {
            Ok(Some(j)) if j.base_sha256 == base_sha256 && !j.torn_tail => Some(j),
            _ => None,
        };
        let continuing = existing.is_some();
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(continuing)
            .write(true)
            .truncate(!continuing)
            .open(&path)
            .map_err(io)?;
        if !continuing {
            let header = JournalLine::Journal {
                format: "esk-journal".to_owned(),
                version: JOURNAL_VERSION,
                base_sha256: base_sha256.to_owned(),
            };
            writeln!(file, "{}", serde_json::to_string(&header).expect("serialises"))
                .map_err(io)?;
            file.sync_data().map_err(io)?;
        }
        // Ids go on from the takes already there, weight takes included (ids are given in
        // order from 0; a version-1 journal's takes count too).
        let next_id = existing
            .map_or(0, |j| (j.takes.len() + j.weights.iter().map(Vec::len).sum::<usize>()) as u32);
        let (pass, pass_weights) = (Vec::new(), Vec::new());
        Ok(Self { path, file, pass, pass_weights, next_id, last_flush_wall_s: None })
    }

    fn io(&self) -> impl Fn(std::io::Error) -> ProjectFileError + '_ {
        |error| ProjectFileError::Io { path: self.path.clone(), error }
    }

    fn write_line(&mut self, line: &JournalLine) -> Result<(), ProjectFileError> {
        let text = serde_json::to_string(line).expect("serialises");
        writeln!(self.file, "{text}").map_err(self.io())?;
        self.file.sync_data().map_err(self.io())
    }

    /// Starts a take (call once recording starts).
    pub fn begin(&mut self, settings: &TakeSettings, wall_s: f64) -> Result<(), ProjectFileError> {
        self.begin_pass(std::slice::from_ref(settings), &[], wall_s)
    }

    /// Starts a pass of several takes and layer weights (call once recording starts).
    pub fn begin_pass(
        &mut self,
        pass: &[TakeSettings],
        weights: &[LayerId],
        wall_s: f64,
    ) -> Result<(), ProjectFileError> {
        let first = self.next_id;
        let takes = pass
            .iter()
            .zip(first..)
            .map(|(settings, id)| PassTake { id, settings: settings.clone() })
            .collect();
        self.write_line(&JournalLine::Pass(takes))?;
        self.pass = (first..first + pass.len() as u32).map(|id| (id, 0)).collect();
        self.next_id = first + pass.len() as u32;
        self.pass_weights.clear();
        if !weights.is_empty() {
            let first = self.next_id;
            let list = weights
                .iter()
                .zip(first..)
                .map(|(layer, id)| PassWeight { id, layer: *layer })
                .collect();
            self.write_line(&JournalLine::PassWeights(list))?;
            self.pass_weights = (first..first + weights.len() as u32).map(|id| (id, 0)).collect();
            self.next_id = first + weights.len() as u32;
        }
        self.last_flush_wall_s = Some(wall_s);
        Ok(())
    }

    /// Writes a bank switch made live during the pass (synced at once: it is one line, made
    /// by a key press).
    pub fn bank_switch(&mut self, switch: &BankSwitch) -> Result<(), ProjectFileError> {
        self.write_line(&JournalLine::BankSwitch(*switch))
    }

    /// Writes the take's new samples if the flush interval passed since the last write (or
    /// `force`). Returns whether it wrote.
    pub fn record(
        &mut self,
        take: &Take,
        wall_s: f64,
        force: bool,
    ) -> Result<bool, ProjectFileError> {
        self.record_pass(std::slice::from_ref(take), &[], wall_s, force)
    }

    /// Writes each take's new samples (the pass's takes, in the order begun) if the flush
    /// interval passed since the last write (or `force`). Returns whether it wrote.
    pub fn record_pass(
        &mut self,
        takes: &[Take],
        weights: &[WeightTake],
        wall_s: f64,
        force: bool,
    ) -> Result<bool, ProjectFileError> {
        let due = self.last_flush_wall_s.is_none_or(|t| wall_s - t >= JOURNAL_FLUSH_INTERVAL_S);
        let fresh = self.pass.iter().zip(takes).any(|((_, written), t)| *written < t.samples.len())
            || self.pass_weights.iter().zip(weights).any(|((_, n), w)| *n < w.samples.len());
        if !(due || force) || !fresh {
            return Ok(false);
        }
        let mut text = String::new();
        for ((id, written), take) in self.pass.iter_mut().zip(takes) {
            if *written < take.samples.len() {
                let samples = take.samples[*written..].to_vec();
                let line = JournalLine::TakeSamples { take: *id, samples };
                text.push_str(&serde_json::to_string(&line).expect("serialises"));
                text.push('\n');
                *written = take.samples.len();
            }
        }
        for ((id, written), weight) in self.pass_weights.iter_mut().zip(weights) {
            if *written < weight.samples.len() {
                let samples = weight.samples[*written..].to_vec();
                let line = JournalLine::WeightSamples { take: *id, samples };
                text.push_str(&serde_json::to_string(&line).expect("serialises"));
                text.push('\n');
                *written = weight.samples.len();
            }
        }
        // One write and one sync for the whole pass.
        self.file.write_all(text.as_bytes()).map_err(self.io())?;
        self.file.sync_data().map_err(self.io())?;
        self.last_flush_wall_s = Some(wall_s);
        Ok(true)
    }
}
