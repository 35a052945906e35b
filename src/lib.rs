//! seepdem: a bonded-particle DEM (PFC-style linear parallel bonds; LIGGGHTS hertz/hooke) for rock around
//! tunnels, built to exchange porosity, damage-based permeability and pressure/drag fields with seepage solvers.

pub mod bench;
pub mod calibration;
pub mod checkpoint;
pub mod contact;
pub mod expansion;
pub mod figures;
pub mod fluid;
pub mod math;
pub mod measure;
pub mod neighbor;
pub mod output;
pub mod paper;
pub mod particles;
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
pub mod walls;
pub mod world;
