//! The application: what a scenario file says (`scenario.rs`), how a world is built from it (`setup.rs`), the run
//! driver (`run.rs`) and its checkpoints (`checkpoint/`), the fixes other than the fluid's (`fixes.rs` holds
//! their order: `expansion.rs`, `excavation.rs` with `release.rs`, `calibration.rs`, `support.rs`), measurements
//! (`measure.rs`), outputs and figures, the studies (`study.rs`, `sweep.rs`, `paper.rs`, `support_search.rs`),
//! the seepage-only solver (`seepage.rs`), verification (`verify/`) and benchmarks (`bench.rs`).

pub mod bench;
pub mod calibration;
pub mod checkpoint;
pub mod excavation;
pub mod expansion;
pub mod figures;
pub mod fixes;
pub mod measure;
pub mod output;
pub mod paper;
pub mod read_data;
pub mod release;
pub mod run;
pub mod scenario;
pub mod seepage;
pub mod setup;
pub mod study;
pub mod support;
pub mod support_search;
pub mod sweep;
pub mod verify;
