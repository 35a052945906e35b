//! The `[fluid]` table: the seepage backend, the mesh, the patches' conditions, the exchange's sub-models, the
//! fluid and the Kozeny–Carman law, each key with its default, doc and unit beside it.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Each `[fluid]` key's unit (or the values it takes), for the error messages and the README's key table; the
/// mesh's keys are [`MESH_UNITS`].
pub const UNITS: &[(&str, &str)] = &[
    ("backend", "\"embedded\", \"restart\", \"files\" or \"socket\""),
    ("foam_solver", "a path to the seepdemFoam binary"),
    ("foam_timeout", "s of wall clock per coupling interval"),
    (
        "foam_processes",
        "an integer ≥ 1 (MPI processes, backend = \"restart\")",
    ),
    ("schemes", "\"accurate\" or \"openfoam\""),
    ("start_stage", "a stage name"),
    ("mode", "\"steady\" or \"transient\""),
    ("n_cycle", "cycles"),
    ("time_scale", "fluid seconds per DEM second"),
    ("storage", "1/m"),
    ("initial_head", "m"),
    (
        "boundary",
        "per patch: { head = m } or { head_table = [[s, m], …] } or { flux = m/s } or { no_flux = true }",
    ),
    ("beta", "dimensionless"),
    ("diameter", "m"),
    ("k0", "dimensionless (Kozeny constant)"),
    ("porosity_range", "[min, max] fractions"),
    ("density", "kg/m³"),
    ("viscosity", "Pa·s"),
    ("gravity", "m/s²"),
    (
        "void_fraction",
        "{ model = \"circle\", radius = m } or { model = \"divided\" }",
    ),
    (
        "force",
        "{ model = \"seepage\" }, \"di-felice\", \"ergun-wen-yu\" or \"koch-hill\"",
    ),
    ("monitor", "points [[x, y], ...] in m"),
    ("porosity_source", "true or false"),
];

/// Each mesh key's unit (`[fluid.mesh]` of a run, `[mesh]` of `seepdem seepage`).
pub const MESH_UNITS: &[(&str, &str)] = &[
    (
        "kind",
        "\"square-tunnel\", \"annulus\", \"rectangle\", \"polymesh\" or \"gmsh\"",
    ),
    ("path", "a path: an OpenFOAM case directory or a .msh file"),
    ("center", "m, [x, y]"),
    ("half_width", "m"),
    ("r0", "m"),
    ("n_r", "cells"),
    ("n_theta", "cells, a multiple of 8"),
    ("re", "m"),
    ("lx", "m"),
    ("ly", "m"),
    ("nx", "cells"),
    ("ny", "cells"),
];

named_choice! {
    /// The seepage backend (`fluid.backend`).
    Backend {
        /// The project's own finite-volume Darcy solver.
        Embedded = "embedded",
        /// Debian's stock laplacianFoam, started for each coupling interval.
        Restart = "restart",
        /// The persistent seepdemFoam, driven by field files.
        Files = "files",
        /// The persistent seepdemFoam, driven by a Unix domain socket.
        Socket = "socket",
    } default Embedded
}

named_choice! {
    /// The embedded solver's discretisation (`fluid.schemes`).
    Schemes {
        /// Harmonic K, least-squares gradients, converged non-orthogonal correction.
        Accurate = "accurate",
        /// laplacianFoam's `Gauss linear corrected` with 3 correctors, to compare with the OpenFOAM backends.
        Openfoam = "openfoam",
    } default Accurate
}

named_choice! {
    /// A seepage mesh's kind (`fluid.mesh.kind` of a coupled run, `mesh.kind` of `seepdem seepage`: one grammar).
    MeshKind {
        /// The study's square with a central tunnel, an O-grid blended into the square (center, half_width, r0,
        /// n_r, n_theta).
        SquareTunnel = "square-tunnel",
        /// A ring between two circles (center, r0, re, n_r, n_theta).
        Annulus = "annulus",
        /// A rectangle from the origin (lx, ly, nx, ny).
        Rectangle = "rectangle",
        /// An OpenFOAM case directory's one-layer polyMesh (path).
        Polymesh = "polymesh",
        /// A Gmsh `.msh` file (path).
        Gmsh = "gmsh",
    } default SquareTunnel
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    /// The seepage backend: "embedded" (the project's own finite-volume solver), "restart" (stock
    /// laplacianFoam per interval), "files" or "socket" (the persistent seepdemFoam, driven by files or a
    /// Unix domain socket).
    #[serde(default)]
    pub backend: Backend,
    /// The seepdemFoam binary of the persistent backends (default: `$SEEPDEM_FOAM_BIN/seepdemFoam`, then
    /// `openfoam-case/bin/seepdemFoam` of the source tree, then `seepdemFoam` on PATH).
    #[serde(default)]
    pub foam_solver: Option<std::path::PathBuf>,
    /// Wall-clock limit of one OpenFOAM solve (one coupling interval), s.
    #[serde(default = "default_foam_timeout")]
    pub foam_timeout: f64,
    /// MPI processes of each OpenFOAM solve (`restart` backend): decomposePar, mpirun -np N, reconstructPar.
    #[serde(default = "default_foam_processes")]
    pub foam_processes: usize,
    /// The embedded solver's schemes: "accurate" (harmonic K, least-squares gradients, converged non-orthogonal
    /// correction; second order on the study's skewed square mesh) or "openfoam" (laplacianFoam's
    /// `Gauss linear corrected` with 3 correctors, to compare with the OpenFOAM backends).
    #[serde(default)]
    pub schemes: Schemes,
    /// The coupling starts with this stage (after its excavation, if any).
    pub start_stage: String,
    pub mesh: MeshSpec,
    pub mode: coupling::coupler::Mode,
    /// DEM cycles per coupling interval: Δt_CFD = n_cycle · Δt_DEM · time_scale (CFDEM's `couplingInterval`,
    /// accepted by that name).
    #[serde(alias = "couplingInterval")]
    pub n_cycle: u64,
    /// Fluid seconds per DEM second (1: physical time).
    #[serde(default = "one")]
    pub time_scale: f64,
    /// Specific storage S_s (1/m).
    #[serde(default = "default_storage")]
    pub storage: f64,
    #[serde(default)]
    pub initial_head: f64,
    /// One boundary condition per mesh patch.
    pub boundary: BTreeMap<String, BoundarySpec>,
    /// Damage factor β of k = k_KC(ε)·exp(βD).
    #[serde(default)]
    pub beta: f64,
    /// Characteristic diameter of Kozeny–Carman (m; default: the mean particle diameter).
    #[serde(default)]
    pub diameter: Option<f64>,
    #[serde(default = "default_k0")]
    pub k0: f64,
    #[serde(default = "default_eps_range")]
    pub porosity_range: Vec<f64>,
    #[serde(default = "default_rho")]
    pub density: f64,
    #[serde(default = "default_mu")]
    pub viscosity: f64,
    #[serde(default = "default_g")]
    pub gravity: f64,
    pub void_fraction: coupling::exchange::VoidFraction,
    #[serde(default = "default_force")]
    pub force: coupling::exchange::ForceModel,
    /// Add q = −∂ε/∂t per cell to the transient seepage (the skeleton's volume change; off by default).
    #[serde(default)]
    pub porosity_source: bool,
    /// Points where the head is reported every interval (m, [x, y]).
    #[serde(default)]
    pub monitor: Vec<Vec<f64>>,
}
fn default_foam_processes() -> usize {
    1
}

fn default_foam_timeout() -> f64 {
    600.0
}
fn one() -> f64 {
    1.0
}
fn default_storage() -> f64 {
    1e-4
}
fn default_k0() -> f64 {
    180.0
}
fn default_eps_range() -> Vec<f64> {
    vec![0.05, 0.95]
}
fn default_rho() -> f64 {
    1000.0
}
fn default_mu() -> f64 {
    1e-3
}
fn default_g() -> f64 {
    9.81
}
fn default_force() -> coupling::exchange::ForceModel {
    coupling::exchange::ForceModel::Seepage
}

/// A seepage mesh: built in (square-tunnel, annulus, rectangle) or read from a file (polymesh, gmsh), the same
/// table for a coupled run's `[fluid.mesh]` and for `seepdem seepage`'s `[mesh]`. Each kind reads its own keys;
/// `center` (m, [x, y]; default the origin) places the built-in hole and is the centre of a seepage run's K
/// expression.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    pub kind: MeshKind,
    /// The mesh file of `polymesh` (an OpenFOAM case directory) or `gmsh` (a `.msh` file); relative to the working
    /// folder.
    #[serde(default)]
    pub path: Option<std::path::PathBuf>,
    #[serde(default)]
    pub center: Option<Vec<f64>>,
    /// The square's half side (m).
    #[serde(default)]
    pub half_width: Option<f64>,
    /// The hole's radius (m).
    #[serde(default)]
    pub r0: Option<f64>,
    /// The annulus' outer radius (m).
    #[serde(default)]
    pub re: Option<f64>,
    /// Cells across the ring and around it (n_theta a multiple of 8 for the square).
    #[serde(default)]
    pub n_r: Option<usize>,
    #[serde(default)]
    pub n_theta: Option<usize>,
    /// The rectangle's sides (m) and cells along them.
    #[serde(default)]
    pub lx: Option<f64>,
    #[serde(default)]
    pub ly: Option<f64>,
    #[serde(default)]
    pub nx: Option<usize>,
    #[serde(default)]
    pub ny: Option<usize>,
}

impl MeshSpec {
    /// The centre: the one given, else the origin; the key and why where it is not [x, y].
    pub fn centre(&self) -> Result<coupling::mesh::Vec2, (String, String)> {
        match &self.center {
            Some(c) if c.len() == 2 => Ok(coupling::mesh::Vec2::new(c[0], c[1])),
            Some(_) => Err(("center".into(), "needs [x, y]".into())),
            None => Ok(coupling::mesh::Vec2::zeros()),
        }
    }

    /// The cells a built-in kind will have, and the key that sets them (for the memory check before building).
    pub fn cells(&self) -> (f64, &'static str) {
        match self.kind {
            MeshKind::Rectangle => (self.nx.unwrap_or(0) as f64 * self.ny.unwrap_or(0) as f64, "nx"),
            MeshKind::SquareTunnel | MeshKind::Annulus => {
                (self.n_r.unwrap_or(0) as f64 * self.n_theta.unwrap_or(0) as f64, "n_r")
            }
            MeshKind::Polymesh | MeshKind::Gmsh => (0.0, "path"),
        }
    }

    /// Build or read the mesh (a relative path from `base`) and its centre; else the key (relative to the mesh
    /// table: `r0`, `path`) and why.
    pub fn build(&self, base: &std::path::Path) -> Result<(coupling::Mesh, coupling::mesh::Vec2), (String, String)> {
        use coupling::mesh::{annulus, rectangle, square_with_tunnel, RingPlacement};
        let centre = self.centre()?;
        let need = |v: Option<f64>, k: &str| {
            v.filter(|x| *x > 0.0)
                .ok_or_else(|| (k.to_string(), "is required and must be positive".to_string()))
        };
        let needn = |v: Option<usize>, k: &str| {
            v.filter(|x| *x > 0)
                .ok_or_else(|| (k.to_string(), "is required".into()))
        };
        let ring = RingPlacement::FaceCentresOnCircle;
        let built = match self.kind {
            MeshKind::Polymesh | MeshKind::Gmsh => {
                let p = self
                    .path
                    .as_ref()
                    .ok_or_else(|| ("path".to_string(), format!("is required with kind = \"{}\"", self.kind)))?;
                let mesh = coupling::mesh::file::read_mesh_file(&base.join(p))
                    .map_err(|e| ("path".to_string(), format!("{e:#}")))?;
                // the user's own mesh, in the particles' coordinates as it is
                return Ok((mesh, centre));
            }
            MeshKind::SquareTunnel => square_with_tunnel(
                need(self.half_width, "half_width")?,
                need(self.r0, "r0")?,
                needn(self.n_r, "n_r")?,
                needn(self.n_theta, "n_theta")?,
                ring,
            ),
            MeshKind::Annulus => annulus(
                need(self.r0, "r0")?,
                need(self.re, "re")?,
                needn(self.n_r, "n_r")?,
                needn(self.n_theta, "n_theta")?,
                ring,
            ),
            MeshKind::Rectangle => rectangle(
                need(self.lx, "lx")?,
                need(self.ly, "ly")?,
                needn(self.nx, "nx")?,
                needn(self.ny, "ny")?,
            ),
        }
        .map_err(|e| (String::new(), e.to_string()))?;
        let mesh = if self.kind == MeshKind::Rectangle {
            built
        } else {
            coupling::coupler::translated(built, centre)
        };
        Ok((mesh, centre))
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpec {
    /// Fixed head (m).
    #[serde(default)]
    pub head: Option<f64>,
    /// A fixed head that varies in time, as OpenFOAM's `uniformFixedValue` with a `table`: rows
    /// `[fluid time (s), head (m)]` with increasing times, linear between rows and held at the first and last
    /// row's head outside them (OpenFOAM's `outOfBounds clamp`). A ramp is two rows. The fluid time is Σ Δt_CFD
    /// (the time series' `fluid_time_s`); each interval's solve takes the head at its end, as OpenFOAM evaluates
    /// a boundary condition at the new time level.
    #[serde(default)]
    pub head_table: Option<Vec<Vec<f64>>>,
    /// Fixed Darcy flux into the domain (m/s).
    #[serde(default)]
    pub flux: Option<f64>,
    /// Impermeable.
    #[serde(default)]
    pub no_flux: bool,
}

impl BoundarySpec {
    /// What is wrong with this condition, if anything (exactly one kind, a table's rows well formed).
    pub fn problem(&self) -> Option<String> {
        let given = self.head.is_some() as u8
            + self.head_table.is_some() as u8
            + self.flux.is_some() as u8
            + self.no_flux as u8;
        if given != 1 {
            return Some("give exactly one of head, head_table, flux, no_flux = true".into());
        }
        let rows = self.head_table.as_ref()?;
        if rows.is_empty() {
            return Some("head_table needs at least one row [time s, head m]".into());
        }
        for (k, r) in rows.iter().enumerate() {
            if r.len() != 2 || !r.iter().all(|v| v.is_finite()) {
                return Some(format!(
                    "head_table row {k} must be [time s, head m] (two finite numbers), got {r:?}"
                ));
            }
            if k > 0 && r[0] <= rows[k - 1][0] {
                return Some(format!(
                    "head_table times must increase: row {k} has t = {} s after {} s",
                    r[0],
                    rows[k - 1][0]
                ));
            }
        }
        None
    }

    /// Whether the condition changes in time (a `head_table`).
    pub fn varies(&self) -> bool {
        self.head_table.is_some()
    }

    /// The solver's condition at fluid time `t` (s) (validation has made sure exactly one kind is given).
    pub fn condition_at(&self, t: f64) -> coupling::darcy::BoundaryCondition {
        use coupling::darcy::BoundaryCondition as B;
        if let Some(rows) = &self.head_table {
            return B::FixedHead(table_value(rows, t));
        }
        match (self.head, self.flux) {
            (Some(h), _) => B::FixedHead(h),
            (None, Some(q)) => B::FixedFlux(q),
            _ => B::NoFlux,
        }
    }

    /// The solver's condition at the start (fluid time 0).
    pub fn condition(&self) -> coupling::darcy::BoundaryCondition {
        self.condition_at(0.0)
    }
}

/// A table's value at `t`: linear between rows, the end rows' values outside them (OpenFOAM's `clamp`).
fn table_value(rows: &[Vec<f64>], t: f64) -> f64 {
    let k = rows.partition_point(|r| r[0] <= t);
    if k == 0 {
        return rows[0][1];
    }
    if k == rows.len() {
        return rows[k - 1][1];
    }
    let (a, b) = (&rows[k - 1], &rows[k]);
    a[1] + (b[1] - a[1]) * (t - a[0]) / (b[0] - a[0])
}
