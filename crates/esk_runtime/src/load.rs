//! Reading the extension out of a `.glb` (or a glTF document's JSON), naming the JSON path of
//! whatever does not fit.

use crate::data::{EXTENSION_NAME, ProgramData};
use crate::program::{FormatError, Program};

/// Why a file gave no program. A player falls back to the file's baked clips.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LoadError {
    /// Not a binary glTF 2.0 container, or its JSON chunk is not JSON.
    Container(String),
    /// The document does not use the extension.
    NoExtension,
    /// The extension is there but wrong, at a JSON path from the document root.
    Format(FormatError),
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Container(problem) => write!(f, "not a readable .glb: {problem}"),
            Self::NoExtension => write!(f, "the file has no {EXTENSION_NAME} extension"),
            Self::Format(error) => write!(f, "{error}"),
        }
    }
}

impl std::error::Error for LoadError {}

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;

/// The JSON chunk of a binary glTF 2.0 file.
pub fn read_glb_json(bytes: &[u8]) -> Result<serde_json::Value, LoadError> {
    let container = |problem: &str| LoadError::Container(problem.into());
    let word =
        |at: usize| bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    if bytes.get(0..4) != Some(GLB_MAGIC.as_slice()) {
        return Err(container("no glTF magic"));
    }
    if word(4) != Some(2) {
        return Err(container("not glTF container version 2"));
    }
    let (Some(length), Some(chunk_type)) = (word(12), word(16)) else {
        return Err(container("truncated header"));
    };
    if chunk_type != CHUNK_JSON {
        return Err(container("the first chunk is not JSON"));
    }
    let json = bytes.get(20..20 + length as usize).ok_or_else(|| container("truncated JSON"))?;
    serde_json::from_slice(json).map_err(|e| LoadError::Container(format!("JSON chunk: {e}")))
}

/// The program a binary glTF file carries.
pub fn load_glb(bytes: &[u8]) -> Result<Program, LoadError> {
    load_gltf_json(&read_glb_json(bytes)?)
}

/// The program a glTF document carries, its joints checked against the document's nodes.
pub fn load_gltf_json(document: &serde_json::Value) -> Result<Program, LoadError> {
    let prefix = format!("extensions.{EXTENSION_NAME}");
    let at = |error: FormatError| {
        let path =
            if error.path.is_empty() { prefix.clone() } else { format!("{prefix}.{}", error.path) };
        LoadError::Format(FormatError { path, problem: error.problem })
    };
    let extension = document
        .get("extensions")
        .and_then(|e| e.get(EXTENSION_NAME))
        .ok_or(LoadError::NoExtension)?;
    let data: ProgramData = serde_path_to_error::deserialize(extension).map_err(|e| {
        let path = e.path().to_string();
        at(FormatError {
            path: if path == "." { String::new() } else { path },
            problem: e.into_inner().to_string(),
        })
    })?;
    let nodes = document.get("nodes").and_then(|n| n.as_array()).map_or(0, Vec::len);
    for (i, joint) in data.joints.iter().enumerate() {
        match joint.node {
            Some(node) if node < nodes => {}
            Some(node) => {
                let problem = format!("node {node} is not below the file's {nodes} nodes");
                return Err(at(FormatError { path: format!("joints[{i}].node"), problem }));
            }
            None => {
                let problem = "no node: a file binds every joint to a node".to_owned();
                return Err(at(FormatError { path: format!("joints[{i}].node"), problem }));
            }
        }
    }
    Program::from_data(&data).map_err(at)
}
