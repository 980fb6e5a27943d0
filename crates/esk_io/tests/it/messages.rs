//! Every reader's messages, whole: each says its place and its cause once, in the words of
//! the problem. [`full`] prints an error as the CLI does (the message, then each source).

use std::error::Error;
use std::path::Path;

use esk_io::project::{self, parse_journal};
use esk_io::{Asf, AsfFileError, Bvh, BvhFileError, GltfScene, Script};

/// The error and its sources joined with ": ", as `esk` prints it.
pub fn full(error: &dyn Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(e) = source {
        text.push_str(": ");
        text.push_str(&e.to_string());
        source = e.source();
    }
    text
}

/// Panics if a clause (text between ": ") of the printed error appears twice.
pub fn assert_each_clause_once(context: &str, error: &dyn Error) {
    let text = full(error);
    let clauses: Vec<&str> = text.split(": ").filter(|c| c.len() > 3).collect();
    for (i, clause) in clauses.iter().enumerate() {
        assert!(!clauses[..i].contains(clause), "{context}: {clause:?} twice in {text:?}");
    }
}

fn bvh_message(text: &str) -> String {
    let path = Path::new("walk.bvh").to_owned();
    let error = Bvh::parse(text.as_bytes()).expect_err(text);
    full(&BvhFileError::Parse { path, error })
}

const BVH: &str = "HIERARCHY\nROOT hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xposition Yposition Zposition\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n0 0 0\n1 2 3\n";

#[test]
fn bvh_messages() {
    Bvh::parse(BVH.as_bytes()).expect("the base file reads");
    let cases = [
        (
            BVH.replace("Frames: 2", "Frames: 1000000000"),
            "walk.bvh: line 16: the header declares 1000000000 frames, the file has 2",
        ),
        (
            BVH.replace("CHANNELS 3", "CHANNELS 300000000"),
            "walk.bvh: line 5: channel count 300000000 is out of range (0–6)",
        ),
        (
            BVH.replace("Frames: 2", "Frames: 99999999999999999999999"),
            "walk.bvh: line 12: frame count 99999999999999999999999 is out of range (too large)",
        ),
        (
            BVH.replace("1 2 3", "1 2"),
            "walk.bvh: line 15: frame has 2 values, the hierarchy declares 3 channels",
        ),
        (
            BVH.replace("Yposition", "Wposition"),
            "walk.bvh: line 5: unknown channel \"Wposition\" (X/Y/Z position or rotation)",
        ),
        (
            BVH.replace("OFFSET 0 1 0", "OFFSET 0 one 0"),
            "walk.bvh: line 8: an OFFSET value is not a number: \"one\"",
        ),
        (BVH.replace("MOTION", "MOTON"), "walk.bvh: line 16: the file ends without a MOTION block"),
        (
            BVH.replace("Frame Time: 0.5", "Frame Time: 0"),
            "walk.bvh: line 13: frame time 0 is out of range (it must be > 0 s)",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(bvh_message(&text), expected);
    }
}

const ASF: &str = ":root\n order TX TY TZ RX RY RZ\n axis XYZ\n orientation 0 0 0\n:bonedata\n begin\n name a\n direction 1 0 0\n length 2\n axis 0 0 0 XYZ\n dof rx\n end\n:hierarchy\n begin\n root a\n end\n";

fn asf_message(text: &str) -> String {
    let path = Path::new("02.asf").to_owned();
    full(&AsfFileError::Parse { path, error: Asf::parse(text.as_bytes()).expect_err(text) })
}

fn amc_message(text: &str) -> String {
    let asf = Asf::parse(ASF.as_bytes()).expect("the base skeleton reads");
    let path = Path::new("02_01.amc").to_owned();
    full(&AsfFileError::Parse { path, error: asf.parse_amc(text.as_bytes()).expect_err(text) })
}

#[test]
fn asf_and_amc_messages() {
    let cases = [
        (ASF.replace("length 2", "length two"), "02.asf: line 9: length is not a number: \"two\""),
        (ASF.replace("root a", "root b"), "02.asf: line 15: unknown bone \"b\""),
        (ASF.replace("dof rx", "dof rw"), "02.asf: line 11: unknown dof \"rw\""),
        (
            ASF.replace("axis 0 0 0 XYZ", "axis 0 0 0 XXY"),
            "02.asf: line 10: axis order \"XXY\" is not a permutation of XYZ",
        ),
        (
            ASF.replace(":hierarchy\n begin\n root a\n end\n", ""),
            "02.asf: line 12: the file ends without a :hierarchy block",
        ),
        // Found by fuzzing: each number finite, their product not.
        (
            ASF.replace("direction 1 0 0", "direction 1e300 0 0")
                .replace("length 2", "length 1e300"),
            "02.asf: line 6: bone \"a\": direction × length is too large",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(asf_message(&text), expected);
    }
    let cases = [
        ("1\nroot 0 0 0 0 0 0\na 10 20\n", "02_01.amc: line 3: a has 2 values, its dofs are 1"),
        ("1\nroot 0 0 0 0 0 0\nb 10\n", "02_01.amc: line 3: unknown bone \"b\""),
        ("root 0 0 0 0 0 0\n", "02_01.amc: line 1: values before the first frame number"),
        (
            "1\nroot 0 0 0 0 0 0\n2\nroot 0 0 0 0 0 0\na 1\n",
            "02_01.amc: line 3: the file ends inside the previous frame",
        ),
        (
            "1\nroot 0 0 0 0 0 0\na ten\n",
            "02_01.amc: line 3: a motion value is not a number: \"ten\"",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(amc_message(text), expected);
    }
}

const GLTF: &str = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"name":"hips","children":[1]},{"name":"spine"}]}"#;

fn gltf_message(text: &str) -> String {
    full(&GltfScene::parse(text.as_bytes(), Path::new("robot.gltf")).expect_err(text))
}

#[test]
fn gltf_messages() {
    GltfScene::parse(GLTF.as_bytes(), Path::new("robot.gltf")).expect("the base file reads");
    let cases = [
        (GLTF.replace(r#""children":[1]"#, r#""children":[7]"#), "robot.gltf: nodes[0].children[0]: index out of bounds"),
        (GLTF.replace(r#"{"version":"2.0"}"#, r#"{}"#), "robot.gltf: not glTF JSON at line 1 column 11: missing field `version`"),
        (GLTF[..40].to_owned(), "robot.gltf: not glTF JSON at line 1 column 40: EOF while parsing a string"),
        (GLTF.replace(r#""nodes":[{"#, r#""buffers":[{"byteLength":8,"uri":"data:application/octet-stream;base64,AAAA"}],"nodes":[{"#), "robot.gltf: buffers[0]: holds 3 bytes, byteLength says 8"),
        (GLTF.replace(r#""nodes":[{"#, r#""buffers":[{"byteLength":3,"uri":"data:application/octet-stream;base64,AAAA"}],"bufferViews":[{"buffer":0,"byteLength":9}],"nodes":[{"#), "robot.gltf: bufferViews[0]: runs past the end of its buffer"),
        // Found by fuzzing: node trees the gltf crate's validation lets through, and a stride
        // its readers assert on.
        (GLTF.replace(r#""children":[1]"#, r#""children":[0]"#), "robot.gltf: nodes[0]: lists itself as a child"),
        (GLTF.replace(r#"{"name":"spine"}"#, r#"{"name":"spine"},{"name":"tail","children":[1]}"#), "robot.gltf: nodes[1]: is a child of both nodes[0] and nodes[2]"),
        (GLTF.replace(r#"{"name":"spine"}"#, r#"{"name":"spine","children":[0]}"#), "robot.gltf: nodes[0]: is its own ancestor (the children lists make a loop)"),
        (GLTF.replace(r#"{"name":"spine"}"#, r#"{"name":"spine","rotation":[0,0,0,0]}"#), "robot.gltf: nodes[1]: the rest transform is not finite (a zero rotation quaternion, a singular matrix or a value beyond f32)"),
        (r#"{"asset":{"version":"2.0"}}"#.to_owned(), "robot.gltf: nodes: there are none, and a character needs a node tree"),
        (GLTF.replace(r#""nodes":[{"#, r#""buffers":[{"byteLength":12,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAA"}],"bufferViews":[{"buffer":0,"byteLength":12,"byteStride":8}],"accessors":[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3"}],"nodes":[{"#), "robot.gltf: accessors[0]: its 12-byte elements do not fit the 8-byte stride of bufferViews[0]"),
        (GLTF.replace(r#""nodes":[{"#, r#""buffers":[{"byteLength":12,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAA"}],"bufferViews":[{"buffer":0,"byteLength":12}],"accessors":[{"bufferView":0,"componentType":5126,"count":0,"type":"VEC3"}],"nodes":[{"#), "robot.gltf: accessors[0]: count is 0; an accessor holds at least one element"),
    ];
    for (text, expected) in cases {
        assert_eq!(gltf_message(&text), expected);
    }
    // Found by AFL++: a GLB header whose total length is shorter than the header.
    let glb = [b"glTF".as_slice(), &2u32.to_le_bytes(), &0u32.to_le_bytes()].concat();
    let error = GltfScene::parse(&glb, Path::new("robot.glb")).expect_err("refused");
    assert_eq!(
        full(&error),
        "robot.glb: GLB container (12-byte header at byte 0, then chunks): the header gives a \
         total length of 0 bytes, less than the header itself"
    );
}

const PROJECT: &str = r#"{"format":"esk-project","version":5,"solver_version":2,"character":{"builtin":"iguana","generator_version":1},"setup":{"manipulators":{},"sets":{},"banks":{"0":{"name":"main"}},"next_manipulator":0,"next_set":0,"next_bank":1},"performance":{"timeline":{"fps":30,"frames":10},"layers":[],"next_layer":0,"bank_switches":[],"contacts":{"settings":{"band":0.02,"speed":0.15,"hysteresis":1.5,"min_frames":3.0,"blend_frames":3.0},"tracks":[]}},"bindings":{"bindings":[]}}"#;

fn project_message(text: &str) -> String {
    full(&project::parse(text, Path::new("walk.esk.json")).expect_err(text))
}

#[test]
fn project_and_journal_messages() {
    project::parse(PROJECT, Path::new("walk.esk.json")).expect("the base project reads");
    let cases = [
        (
            PROJECT.replace(r#""esk-project""#, r#""gltf""#),
            "walk.esk.json: not an esk project (its \"format\" is \"gltf\", expected \"esk-project\")",
        ),
        (
            PROJECT.replace(r#""version":5"#, r#""version":9"#),
            "walk.esk.json: project version 9 is newer than this esk reads (up to 5); update esk — the file was not changed",
        ),
        (PROJECT.replace(r#""version":5,"#, ""), "walk.esk.json:1:1: missing \"version\""),
        (
            PROJECT.replace(r#""format":"esk-project","#, ""),
            "walk.esk.json: not an esk project (it has no \"format\", expected \"esk-project\")",
        ),
        (
            PROJECT.replace(r#""version":5"#, r#""version":1"#),
            "walk.esk.json: migrating from version 1: performance.layers is not an object in version 1",
        ),
        (
            PROJECT.replace(r#""fps":30"#, r#""fps":"thirty""#),
            "walk.esk.json:1:267: invalid type: string \"thirty\", expected u32",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(project_message(&text), expected);
    }
    let header = r#"{"journal":{"format":"esk-journal","base_sha256":"00"}}"#;
    let take = r#"{"take":{"controller":0,"speed":1.0,"start_frame":0.0,"loop_range":null,"punch":null,"mode":null,"smoothing":{"kind":"none"},"fps":30,"name":"t"}}"#;
    parse_journal(format!("{header}\n{take}\n").as_bytes(), Path::new("j")).expect("base journal");
    let journal = |text: String| {
        full(&parse_journal(text.as_bytes(), Path::new("walk.esk.json.journal")).expect_err(&text))
    };
    let cases = [
        (
            format!("{take}\n{header}\n"),
            "walk.esk.json.journal:1:1: journal lines out of order (header, then a pass, then its samples)",
        ),
        (
            format!("{header}\n{{\"samples\":[]}}\n{take}\n"),
            "walk.esk.json.journal:2:1: journal lines out of order (header, then a pass, then its samples)",
        ),
        (format!("{header}\nnot json\n{take}\n"), "walk.esk.json.journal:2:1: expected value"),
        (
            format!("{header}\n{}\n{take}\n", take.replace("30", "\"x\"")),
            "walk.esk.json.journal:2:134: invalid type: string \"x\", expected u32",
        ),
        (
            format!("{header}\n{header}\n{take}\n"),
            "walk.esk.json.journal:2:1: journal lines out of order (header, then a pass, then its samples)",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(journal(text), expected);
    }
    let mut bytes = format!("{header}\n").into_bytes();
    bytes.extend([0xff, b'\n']);
    bytes.extend(take.as_bytes());
    let error = parse_journal(&bytes, Path::new("walk.esk.json.journal")).expect_err("binary");
    assert_eq!(full(&error), "walk.esk.json.journal:2:1: not UTF-8 text");
}

const SCRIPT: &str = r#"{"camera":{"eye":[0,1,5],"target":[0,1,0],"up":[0,1,0],"fov_y_deg":40,"viewport_px":[800,600]},"takes":[{"controller":"Head","drag_px":[[0,0,0],[0.5,10,0]]}]}"#;

fn script_message(text: &str) -> String {
    full(&Script::parse(text.as_bytes(), Path::new("drags.json")).expect_err(text))
}

#[test]
fn record_script_messages() {
    Script::parse(SCRIPT.as_bytes(), Path::new("drags.json")).expect("the base script reads");
    let cases = [
        (
            SCRIPT.replace(r#""eye":[0,1,5]"#, r#""eye":[0,1,0]"#),
            "drags.json: the camera is degenerate (eye = target, up along the view, or bad field of view)",
        ),
        (SCRIPT.replace(r#"[[0,0,0],[0.5,10,0]]"#, "[]"), "drags.json: take 0: no pointer events"),
        (SCRIPT.replace("[0.5,10,0]", "[0.5,1e999,0]"), "drags.json:1:154: number out of range"),
        (
            SCRIPT.replace("[0.5,10,0]", "[-0.5,10,0]"),
            "drags.json: take 0: pointer event 1 is earlier than the one before",
        ),
        (
            SCRIPT.replace(r#""controller""#, r#""controler""#),
            "drags.json:1:116: unknown field `controler`, expected one of `controller`, `name`, `speed`, `start_frame`, `loop_range`, `punch`, `mode`, `smoothing`, `drag_px`",
        ),
    ];
    for (text, expected) in cases {
        assert_eq!(script_message(&text), expected);
    }
}

/// The runtime extension's refusals, each with the JSON path of what is wrong (the fuzz
/// corpus's `runtime/` inputs among them).
#[test]
fn runtime_extension_messages() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/runtime");
    let overflow = std::fs::read(corpus.join("channel-count-overflows.gltf")).expect("corpus");
    let document: serde_json::Value = serde_json::from_slice(&overflow).expect("JSON");
    let error = esk_runtime::load_gltf_json(&document).expect_err("refused");
    assert_eq!(
        error.to_string(),
        "extensions.ESK_spatial_keyframes.sets[0].rbf.coefficients: 0 coefficients for 3 rows of \
         9223372036854775807 channels"
    );
}
