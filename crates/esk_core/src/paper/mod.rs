//! The paper's experiments: imitation of real motion (Table 2), the statistics of a project
//! (Tables 3–5), and the error metrics both report.

pub mod imitate;
pub mod metrics;
pub mod puppet;
pub mod stats;
