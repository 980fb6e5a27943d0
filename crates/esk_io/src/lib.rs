//! Reading and writing characters, motion and esk projects: glTF 2.0, BVH and ASF/AMC import,
//! glTF and BVH export, and `.esk.json` project files.
//!
//! Empty until the characters issue (#3) and the performing issue (#4) land; nothing here
//! claims to read or write a file yet.
