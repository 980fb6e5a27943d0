//! The esk interactive editor (egui/eframe), a library the `esk` binary calls.
//!
//! Empty until the studio issue (#6) lands: `esk studio` says so and exits with status 2.
