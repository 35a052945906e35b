//! # coupling — the fluid side of seepdem
//!
//! This crate holds everything seepdem does on the fluid side of its CFD-DEM coupling, and
//! nothing of the DEM: it never imports the `seepdem` package (see `shared/design.md`).
//!
//! * [`mesh`]: unstructured 2D finite-volume meshes (one cell layer, unit thickness) in
//!   OpenFOAM's face layout, with tool-free builders for the tunnel geometries;
//! * [`darcy`]: the embedded seepage solver (steady and transient Darcy flow, OpenFOAM-style
//!   `Gauss linear corrected` discretisation, fixed-head / fixed-flux / no-flux patches, a
//!   reused sparse Cholesky factorisation);
//! * [`permeability`]: Kozeny–Carman with the damage factor exp(βD), K = kρg/μ;
//! * [`verify`]: the closed-form verification problems (`thiem`, `thiem-square`,
//!   `diffusion`) as functions that return their metrics, for `cargo test` and
//!   `seepdem verify`.

pub mod cholesky;
pub mod coupler;
pub mod darcy;
pub mod exchange;
pub mod foam;
#[cfg(unix)]
pub mod foam_persistent;
pub mod gmsh;
pub mod mesh;
pub mod openfoam;
pub mod permeability;
pub mod special;
pub mod verify;
pub mod verify_openfoam;

pub use darcy::{BoundaryCondition, DarcyOptions, DarcySolver, FaceConductivity, GradientScheme, SolveReport};
pub use mesh::{Face, Mesh, Patch, RingPlacement, Vec2};
pub use permeability::{Fluid, KozenyCarman};

/// Errors of the fluid side.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CouplingError {
    #[error("mesh: {0}")]
    Mesh(String),
    #[error("no patch named `{0}` in the mesh")]
    UnknownPatch(String),
    #[error("patch `{0}` has no boundary condition")]
    MissingBoundaryCondition(String),
    #[error("patch `{0}`: boundary value is not finite")]
    BadBoundaryValue(String),
    #[error("{what}: expected {expected} values (one per cell), got {got}")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{what} must be positive and finite (first bad entry: {cell})")]
    NonPositive { what: &'static str, cell: usize },
    #[error("steady problem without a fixed-head patch: the head is defined only up to a constant")]
    NoFixedHead,
    #[error("the seepage matrix is not positive definite (check K, S_s and the boundary conditions)")]
    NotPositiveDefinite,
    #[error("{0}")]
    Parameter(String),
}

/// Writes to standard output as `print!` does, except that a closed or failing stdout (`seepdem check FILE | head`)
/// is not a panic: the text is dropped and the program goes on to finish its work quietly, as command-line tools
/// do. Used through [`outln!`] and [`out!`].
pub fn write_stdout(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    let _ = o.write_fmt(args).and_then(|_| o.flush());
}

/// `println!` that survives a closed pipe ([`write_stdout`]).
#[macro_export]
macro_rules! outln {
    () => { $crate::write_stdout(format_args!("\n")) };
    ($($t:tt)*) => { $crate::write_stdout(format_args!("{}\n", format_args!($($t)*))) };
}

/// `print!` that survives a closed pipe ([`write_stdout`]).
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => { $crate::write_stdout(format_args!($($t)*)) };
}
