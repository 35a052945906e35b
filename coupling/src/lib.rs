//! # coupling — the fluid side of seepdem
//!
//! This crate holds everything seepdem does on the fluid side of its CFD-DEM coupling, and
//! nothing of the DEM: it never imports the `seepdem` package (see `shared/design.md`).
//!
//! * [`mesh`]: unstructured 2D finite-volume meshes (one cell layer, unit thickness) in
//!   OpenFOAM's face layout, with tool-free builders for the tunnel geometries; 3D meshes of any
//!   polyhedra ([`mesh::mesh3`], geometry as OpenFOAM computes it; the solver does not use them
//!   yet); and the mesh files: [`mesh::openfoam_format`] (OpenFOAM's polyMesh and field file formats, read and
//!   written), [`mesh::gmsh`] (Gmsh `.msh`), [`mesh::file`] (the one entry above both readers);
//! * [`darcy`]: the embedded seepage solver (steady and transient Darcy flow, OpenFOAM-style
//!   `Gauss linear corrected` discretisation, fixed-head / fixed-flux / no-flux patches, a
//!   reused sparse Cholesky factorisation, [`darcy::cholesky`]);
//! * [`permeability`]: Kozeny–Carman with the damage factor exp(βD), K = kρg/μ;
//! * [`exchange`]: particles and cells, in CFDEMcoupling's terms: the cell locator, the
//!   void-fraction models (particles → porosity, damage, velocity per cell) and the force models
//!   (cells → one force per particle), each chosen by name;
//! * [`coupler`]: one exchange per coupling interval, the [`coupler::SeepageBackend`] trait every
//!   seepage solver implements, and the embedded solver behind it ([`coupler::Embedded`]);
//! * [`backends`]: the OpenFOAM solvers behind it: [`backends::openfoam_restart`] (stock
//!   laplacianFoam per interval) and `backends::openfoam_persistent` (Unix: the project's
//!   seepdemFoam kept running, driven by files or a socket);
//! * [`verify`]: the closed-form verification problems (`thiem`, `thiem-square`,
//!   `diffusion`) as functions that return their metrics, for `cargo test` and
//!   `seepdem verify`, and the comparisons with OpenFOAM ([`verify::openfoam`]).
//!
//! At the root: [`write_atomic`] and [`write_atomic_durable`] (every file written whole),
//! [`outln!`] and [`out!`] (standard output that survives a closed pipe), [`CouplingError`], and
//! the most used types of [`darcy`], [`mesh`] and [`permeability`].

pub mod backends;
pub mod coupler;
pub mod darcy;
pub mod exchange;
pub mod mesh;
pub mod permeability;
pub mod verify;

pub use darcy::{
    BoundaryCondition, DarcyOptions, DarcySolver, FaceConductivity, GradientScheme, LinearSolver, SolveReport,
};
pub use mesh::{Face, Mesh, Patch, RingPlacement, Vec2};
pub use permeability::{Fluid, KozenyCarman};

/// The name prefix and suffix of [`write_atomic`]'s temporary files: a kill between a temporary's creation and its
/// rename leaves one behind, which a later run may remove by these.
pub const TMP_PREFIX: &str = ".seepdem-";
pub const TMP_SUFFIX: &str = ".tmp";

/// Write `bytes` to `path` atomically, the one writer of every file seepdem writes whole: a temporary file in the
/// same folder (`.seepdem-<name>.<pid>-<n>.tmp`, created with the folder's usual permissions), then renamed over
/// `path`, so that a reader — OpenFOAM waiting for an input, a user's viewer — never sees half a file. Not synced
/// to the disk: the solver's exchange files live for one interval ([`write_atomic_durable`] for results).
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    write_whole(path, bytes, false)
}

/// [`write_atomic`], with the file synced to the disk before the rename (checkpoints and results: a crash of the
/// machine leaves the old file or the new one).
pub fn write_atomic_durable(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    write_whole(path, bytes, true)
}

fn write_whole(path: &std::path::Path, bytes: &[u8], sync: bool) -> std::io::Result<()> {
    use std::io::Write;
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNT: AtomicU64 = AtomicU64::new(0);
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(
        "{TMP_PREFIX}{name}.{}-{}{TMP_SUFFIX}",
        std::process::id(),
        COUNT.fetch_add(1, Ordering::Relaxed)
    ));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        if sync {
            f.sync_all()?;
        }
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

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
    #[error("patch `{0}` is of type `empty` (the front and back of a one-layer case): it takes no boundary condition")]
    EmptyPatch(String),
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
    /// An iterative linear solve that did not converge (with what it reached).
    #[error("the seepage solver: {0}")]
    Solver(String),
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
