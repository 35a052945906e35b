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
        "{ model = \"circle\", radius = m }, { model = \"divided\", points = N (optional) } or { model = \"centre\" }",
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
    ("z0", "m (3D runs: where the extruded mesh starts along z)"),
    ("depth", "m (3D runs: the extrusion along z)"),
    ("nz", "cells (3D runs: layers along z)"),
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
    /// The seepdemFoam binary of the persistent backends (`files`, `socket`; default:
    /// `$SEEPDEM_FOAM_BIN/seepdemFoam`, then `openfoam-case/bin/seepdemFoam` of the source tree, then `seepdemFoam`
    /// on PATH).
    #[serde(default)]
    pub foam_solver: Option<std::path::PathBuf>,
    /// Wall-clock limit of one OpenFOAM solve (one coupling interval), s (the OpenFOAM backends; default 600).
    #[serde(default)]
    pub foam_timeout: Option<f64>,
    /// MPI processes of each OpenFOAM solve (`restart` backend; default 1): decomposePar, mpirun -np N,
    /// reconstructPar.
    #[serde(default)]
    pub foam_processes: Option<usize>,
    /// The embedded solver's schemes: "accurate" (harmonic K, least-squares gradients, converged non-orthogonal
    /// correction; second order on the study's skewed square mesh; the default) or "openfoam" (laplacianFoam's
    /// `Gauss linear corrected` with 3 correctors, to compare with the OpenFOAM backends, which take "openfoam"
    /// only: the schemes they run).
    #[serde(default)]
    pub schemes: Option<Schemes>,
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
/// A backend with its own keys, read from the flat `[fluid]` keys of the scenarios (`FluidSpec::backend_spec`):
/// each backend takes only the keys it reads.
#[derive(Clone, Debug, PartialEq)]
pub enum BackendSpec {
    /// The embedded finite-volume solver and its schemes.
    Embedded { schemes: Schemes },
    /// laplacianFoam per interval: the wall-clock limit of a solve and its MPI processes.
    Restart { timeout: f64, processes: usize },
    /// The kept seepdemFoam, fed by files (`socket` false) or a Unix socket: its binary and a solve's limit.
    Persistent {
        socket: bool,
        solver: Option<std::path::PathBuf>,
        timeout: f64,
    },
}

/// A `[fluid]` key that does not belong to the chosen backend, or a backend key out of range: the key and why.
pub type BackendKeyError = (String, String);

impl FluidSpec {
    /// The chosen backend with its keys (defaults where left out); else the first key that the backend does not
    /// take, or one out of range, and why.
    pub fn backend_spec(&self) -> Result<BackendSpec, BackendKeyError> {
        let b = self.backend;
        let foreign = |key: &str, takes: &str| {
            Err((
                format!("fluid.{key}"),
                format!("is not a key of backend = \"{b}\" (it is one of {takes})"),
            ))
        };
        let timeout = match self.foam_timeout {
            Some(t) if t.is_nan() || t <= 0.0 => {
                return Err(("fluid.foam_timeout".into(), format!("must be positive, got {t}")))
            }
            Some(t) => t,
            None => 600.0,
        };
        let processes = self.foam_processes.unwrap_or(1);
        if processes == 0 {
            return Err(("fluid.foam_processes".into(), "must be at least 1".into()));
        }
        match b {
            Backend::Embedded => {
                if self.foam_solver.is_some() {
                    return foreign("foam_solver", "the persistent backends \"files\" and \"socket\"");
                }
                if self.foam_timeout.is_some() {
                    return foreign("foam_timeout", "the OpenFOAM backends");
                }
                if self.foam_processes.is_some() {
                    return foreign("foam_processes", "backend = \"restart\"");
                }
                return Ok(BackendSpec::Embedded {
                    schemes: self.schemes.unwrap_or_default(),
                });
            }
            _ if self.schemes == Some(Schemes::Accurate) => {
                return Err((
                    "fluid.schemes".into(),
                    format!(
                        "backend = \"{b}\" runs OpenFOAM's own schemes: give schemes = \"openfoam\" or leave it out \
                         (\"accurate\" is the embedded solver's)"
                    ),
                ))
            }
            _ => {}
        }
        if b == Backend::Restart {
            if self.foam_solver.is_some() {
                return foreign("foam_solver", "the persistent backends \"files\" and \"socket\"");
            }
            return Ok(BackendSpec::Restart { timeout, processes });
        }
        if processes > 1 {
            return Err((
                "fluid.foam_processes".into(),
                format!(
                    "{processes} processes need backend = \"restart\" (the persistent seepdemFoam runs serially; got \"{b}\")"
                ),
            ));
        }
        Ok(BackendSpec::Persistent {
            socket: b == Backend::Socket,
            solver: self.foam_solver.clone(),
            timeout,
        })
    }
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
/// table for a coupled run's `[fluid.mesh]` and for `seepdem seepage`'s `[mesh]`. `kind` picks the struct that
/// reads the table's other keys (each kind's keys, defaults and docs beside it; a key of another kind is an
/// error that lists this kind's keys). `center` (m, [x, y]; default the origin) places the built-in hole and is
/// the centre of a seepage run's K expression.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "kind")]
pub enum MeshSpec {
    #[serde(rename = "square-tunnel")]
    SquareTunnel(SquareTunnelMesh),
    #[serde(rename = "annulus")]
    Annulus(AnnulusMesh),
    #[serde(rename = "rectangle")]
    Rectangle(RectangleMesh),
    #[serde(rename = "polymesh")]
    Polymesh(MeshFile),
    #[serde(rename = "gmsh")]
    Gmsh(MeshFile),
}

/// `kind = "square-tunnel"`: the study's square with a central tunnel, an O-grid blended into the square.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SquareTunnelMesh {
    /// The hole's centre (m, [x, y]; default the origin).
    #[serde(default)]
    pub center: Option<Vec<f64>>,
    /// The square's half side (m).
    pub half_width: f64,
    /// The hole's radius (m).
    pub r0: f64,
    /// Cells across the ring.
    pub n_r: usize,
    /// Cells around it, a multiple of 8.
    pub n_theta: usize,
    /// 3D runs only: where the mesh starts along z (m; default 0).
    #[serde(default)]
    pub z0: Option<f64>,
    /// 3D runs only: the plane mesh extruded along z over this depth (m), front and back the patches `back`
    /// (z = z0) and `front` (z = z0 + depth).
    #[serde(default)]
    pub depth: Option<f64>,
    /// 3D runs only: layers of cells along z.
    #[serde(default)]
    pub nz: Option<usize>,
}

/// `kind = "annulus"`: a ring between two circles.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnnulusMesh {
    /// The circles' centre (m, [x, y]; default the origin).
    #[serde(default)]
    pub center: Option<Vec<f64>>,
    /// The inner radius (m).
    pub r0: f64,
    /// The outer radius (m).
    pub re: f64,
    /// Cells across the ring.
    pub n_r: usize,
    /// Cells around it.
    pub n_theta: usize,
    /// 3D runs only: where the mesh starts along z (m; default 0).
    #[serde(default)]
    pub z0: Option<f64>,
    /// 3D runs only: the plane mesh extruded along z over this depth (m), front and back the patches `back`
    /// (z = z0) and `front` (z = z0 + depth).
    #[serde(default)]
    pub depth: Option<f64>,
    /// 3D runs only: layers of cells along z.
    #[serde(default)]
    pub nz: Option<usize>,
}

/// `kind = "rectangle"`: a rectangle from the origin.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RectangleMesh {
    /// The centre of a seepage run's K expression (m, [x, y]; default the origin); the rectangle stays at the
    /// origin.
    #[serde(default)]
    pub center: Option<Vec<f64>>,
    /// The sides (m).
    pub lx: f64,
    pub ly: f64,
    /// Cells along them.
    pub nx: usize,
    pub ny: usize,
    /// 3D runs only: where the mesh starts along z (m; default 0).
    #[serde(default)]
    pub z0: Option<f64>,
    /// 3D runs only: the plane mesh extruded along z over this depth (m), front and back the patches `back`
    /// (z = z0) and `front` (z = z0 + depth).
    #[serde(default)]
    pub depth: Option<f64>,
    /// 3D runs only: layers of cells along z.
    #[serde(default)]
    pub nz: Option<usize>,
}

/// `kind = "polymesh"` (an OpenFOAM case directory's one-layer polyMesh) or `kind = "gmsh"` (a `.msh` file): the
/// user's own mesh, in the particles' coordinates as it is.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshFile {
    /// The mesh file, relative to the working folder.
    pub path: std::path::PathBuf,
    /// The centre of a seepage run's K expression (m, [x, y]; default the origin).
    #[serde(default)]
    pub center: Option<Vec<f64>>,
}

impl<'de> Deserialize<'de> for MeshSpec {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        let (kind, rest) = crate::tagged_table::<De, MeshKind>(d, "kind", None)?;
        let what = format!("kind = \"{kind}\"");
        Ok(match kind {
            MeshKind::SquareTunnel => MeshSpec::SquareTunnel(crate::table_as::<De, _>(rest, &what, mesh_unit)?),
            MeshKind::Annulus => MeshSpec::Annulus(crate::table_as::<De, _>(rest, &what, mesh_unit)?),
            MeshKind::Rectangle => MeshSpec::Rectangle(crate::table_as::<De, _>(rest, &what, mesh_unit)?),
            MeshKind::Polymesh => MeshSpec::Polymesh(crate::table_as::<De, _>(rest, &what, mesh_unit)?),
            MeshKind::Gmsh => MeshSpec::Gmsh(crate::table_as::<De, _>(rest, &what, mesh_unit)?),
        })
    }
}

/// A mesh key's unit ("" for a key that is not one).
pub fn mesh_unit(key: &str) -> &'static str {
    MESH_UNITS.iter().find(|(k, _)| *k == key).map_or("", |(_, u)| *u)
}

impl MeshSpec {
    /// Which kind it is.
    pub fn kind(&self) -> MeshKind {
        match self {
            MeshSpec::SquareTunnel(_) => MeshKind::SquareTunnel,
            MeshSpec::Annulus(_) => MeshKind::Annulus,
            MeshSpec::Rectangle(_) => MeshKind::Rectangle,
            MeshSpec::Polymesh(_) => MeshKind::Polymesh,
            MeshSpec::Gmsh(_) => MeshKind::Gmsh,
        }
    }

    /// The centre: the one given, else the origin; the key and why where it is not [x, y].
    pub fn centre(&self) -> Result<coupling::mesh::Vec2, (String, String)> {
        let given = match self {
            MeshSpec::SquareTunnel(m) => &m.center,
            MeshSpec::Annulus(m) => &m.center,
            MeshSpec::Rectangle(m) => &m.center,
            MeshSpec::Polymesh(m) | MeshSpec::Gmsh(m) => &m.center,
        };
        match given {
            Some(c) if c.len() == 2 => Ok(coupling::mesh::Vec2::new(c[0], c[1])),
            Some(_) => Err(("center".into(), "needs [x, y]".into())),
            None => Ok(coupling::mesh::Vec2::zeros()),
        }
    }

    /// The cells a built-in kind will have, and the key that sets them (for the memory check before building).
    pub fn cells(&self) -> (f64, &'static str) {
        let layers = self.extrusion().and_then(|e| e.2).unwrap_or(1) as f64;
        match self {
            MeshSpec::Rectangle(m) => (m.nx as f64 * m.ny as f64 * layers, "nx"),
            MeshSpec::SquareTunnel(SquareTunnelMesh { n_r, n_theta, .. })
            | MeshSpec::Annulus(AnnulusMesh { n_r, n_theta, .. }) => (*n_r as f64 * *n_theta as f64 * layers, "n_r"),
            MeshSpec::Polymesh(_) | MeshSpec::Gmsh(_) => (0.0, "path"),
        }
    }

    /// A built-in kind's extrusion keys (z0, depth, nz), None for a mesh file.
    fn extrusion(&self) -> Option<(Option<f64>, Option<f64>, Option<usize>)> {
        match self {
            MeshSpec::SquareTunnel(m) => Some((m.z0, m.depth, m.nz)),
            MeshSpec::Annulus(m) => Some((m.z0, m.depth, m.nz)),
            MeshSpec::Rectangle(m) => Some((m.z0, m.depth, m.nz)),
            MeshSpec::Polymesh(_) | MeshSpec::Gmsh(_) => None,
        }
    }

    /// Whether the table suits a run of `dimension` 2 or 3: a plane run's built-in mesh takes no extrusion keys,
    /// a 3D run's needs `depth` and `nz` (a mesh file is read in the run's dimension); else the key (relative to
    /// the mesh table) and why.
    pub fn check_dimension(&self, dimension: usize) -> Result<(), (String, String)> {
        let Some((z0, depth, nz)) = self.extrusion() else {
            return Ok(());
        };
        if dimension == 2 {
            let given = [("z0", z0.is_some()), ("depth", depth.is_some()), ("nz", nz.is_some())];
            if let Some((k, _)) = given.iter().find(|g| g.1) {
                return Err((
                    k.to_string(),
                    "extrudes the mesh along z for a 3D run (dimension = 3); a plane run's mesh has unit thickness"
                        .into(),
                ));
            }
            return Ok(());
        }
        match depth {
            None => {
                return Err((
                    "depth".into(),
                    "is needed in a 3D run: the extrusion along z (m)".into(),
                ))
            }
            Some(d) if !(d > 0.0 && d.is_finite()) => {
                return Err(("depth".into(), format!("must be positive, got {d}")))
            }
            _ => {}
        }
        match nz {
            None => Err(("nz".into(), "is needed in a 3D run: the layers of cells along z".into())),
            Some(0) => Err(("nz".into(), "must be at least 1".into())),
            _ if z0.is_some_and(|z| !z.is_finite()) => Err(("z0".into(), "must be a finite number".into())),
            _ => Ok(()),
        }
    }

    /// Build or read the mesh of a 3D run (a relative path from `base`): a mesh file in 3D, a built-in kind's
    /// plane mesh extruded along z from `z0` over `depth` in `nz` layers (patches `back` at z0 and `front`);
    /// else the key (relative to the mesh table) and why.
    pub fn build_3d(&self, base: &std::path::Path) -> Result<coupling::mesh::Mesh3, (String, String)> {
        if let MeshSpec::Polymesh(m) | MeshSpec::Gmsh(m) = self {
            return coupling::mesh::file::read_mesh_file_3d(&base.join(&m.path))
                .map_err(|e| ("path".to_string(), format!("{e:#}")));
        }
        self.check_dimension(3)?;
        let (z0, depth, nz) = self.extrusion().expect("a built-in kind");
        let (plane, _) = self.build(base)?;
        coupling::mesh::mesh3::extrude(
            &plane,
            z0.unwrap_or(0.0),
            depth.expect("checked"),
            nz.expect("checked"),
            "back",
            "front",
        )
        .map_err(|e| (String::new(), e.to_string()))
    }

    /// Build or read the mesh (a relative path from `base`) and its centre; else the key (relative to the mesh
    /// table: `r0`, `path`) and why.
    pub fn build(&self, base: &std::path::Path) -> Result<(coupling::Mesh, coupling::mesh::Vec2), (String, String)> {
        use coupling::mesh::{annulus, rectangle, square_with_tunnel, RingPlacement};
        let centre = self.centre()?;
        let pos = |v: f64, k: &str| {
            if v > 0.0 {
                Ok(v)
            } else {
                Err((k.to_string(), format!("must be positive, got {v}")))
            }
        };
        let count = |v: usize, k: &str| {
            if v > 0 {
                Ok(v)
            } else {
                Err((k.to_string(), "must be at least 1".to_string()))
            }
        };
        let ring = RingPlacement::FaceCentresOnCircle;
        let built = match self {
            MeshSpec::Polymesh(m) | MeshSpec::Gmsh(m) => {
                let mesh = coupling::mesh::file::read_mesh_file(&base.join(&m.path))
                    .map_err(|e| ("path".to_string(), format!("{e:#}")))?;
                // the user's own mesh, in the particles' coordinates as it is
                return Ok((mesh, centre));
            }
            MeshSpec::SquareTunnel(m) => square_with_tunnel(
                pos(m.half_width, "half_width")?,
                pos(m.r0, "r0")?,
                count(m.n_r, "n_r")?,
                count(m.n_theta, "n_theta")?,
                ring,
            ),
            MeshSpec::Annulus(m) => annulus(
                pos(m.r0, "r0")?,
                pos(m.re, "re")?,
                count(m.n_r, "n_r")?,
                count(m.n_theta, "n_theta")?,
                ring,
            ),
            MeshSpec::Rectangle(m) => rectangle(
                pos(m.lx, "lx")?,
                pos(m.ly, "ly")?,
                count(m.nx, "nx")?,
                count(m.ny, "ny")?,
            ),
        }
        .map_err(|e| (String::new(), e.to_string()))?;
        let mesh = if self.kind() == MeshKind::Rectangle {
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

#[cfg(test)]
mod tests {
    use super::*;

    const FLUID: &str = r#"
start_stage = "s"
mode = "steady"
n_cycle = 10
void_fraction = { model = "divided" }
boundary = { tunnel = { head = 0.0 } }
mesh = { kind = "square-tunnel", half_width = 0.05, r0 = 0.01, n_r = 4, n_theta = 16 }
"#;

    fn parse(text: &str) -> Result<FluidSpec, String> {
        toml::from_str::<FluidSpec>(text).map_err(|e| e.to_string())
    }

    #[test]
    fn a_mesh_key_of_another_kind_is_named_with_the_kinds_keys() {
        let e = parse(&FLUID.replace("n_theta = 16", "n_theta = 16, nx = 3")).unwrap_err();
        assert!(
            e.contains("kind = \"square-tunnel\": unknown field `nx`, expected one of `center`, `half_width`"),
            "{e}"
        );
        let e = parse(&FLUID.replace("r0 = 0.01, ", "")).unwrap_err();
        assert!(e.contains("kind = \"square-tunnel\": missing field `r0`"), "{e}");
        let e = parse(&FLUID.replace("r0 = 0.01", "r0 = \"wide\"")).unwrap_err();
        assert!(e.contains("r0 (m): invalid type: string \"wide\""), "{e}");
        let e = parse(&FLUID.replace("square-tunnel", "squares")).unwrap_err();
        assert!(e.contains("kind: unknown variant `squares`"), "{e}");
        let e = parse(&FLUID.replace("kind = \"square-tunnel\", ", "")).unwrap_err();
        assert!(e.contains("missing field `kind`"), "{e}");
        let e = parse(&FLUID.replace(
            "kind = \"square-tunnel\", half_width = 0.05, r0 = 0.01, n_r = 4, n_theta = 16",
            "kind = \"gmsh\"",
        ))
        .unwrap_err();
        assert!(e.contains("kind = \"gmsh\": missing field `path`"), "{e}");
    }

    #[test]
    fn each_mesh_kind_reads_its_own_struct() {
        let f = parse(FLUID).unwrap();
        assert!(matches!(&f.mesh, MeshSpec::SquareTunnel(m) if m.r0 == 0.01 && m.n_theta == 16));
        assert_eq!(f.mesh.kind(), MeshKind::SquareTunnel);
        assert_eq!(f.mesh.cells(), (64.0, "n_r"));
        let r = parse(&FLUID.replace(
            "kind = \"square-tunnel\", half_width = 0.05, r0 = 0.01, n_r = 4, n_theta = 16",
            "kind = \"rectangle\", lx = 1.0, ly = 0.5, nx = 10, ny = 5",
        ))
        .unwrap();
        assert!(matches!(&r.mesh, MeshSpec::Rectangle(m) if m.nx == 10 && m.ly == 0.5));
        let (mesh, _) = r.mesh.build(std::path::Path::new("")).unwrap();
        assert_eq!(mesh.n_cells(), 50);
        // written back (a sweep's scenario), the kind is the tag again
        let back = parse(&toml::to_string(&r).unwrap()).unwrap();
        assert!(matches!(&back.mesh, MeshSpec::Rectangle(m) if m.nx == 10));
    }

    #[test]
    fn a_key_the_backend_does_not_take_is_refused() {
        let spec = |extra: &str| parse(&format!("{extra}\n{FLUID}")).unwrap().backend_spec();
        assert_eq!(
            spec("").unwrap(),
            BackendSpec::Embedded {
                schemes: Schemes::Accurate
            }
        );
        for (extra, key, want) in [
            (
                "foam_timeout = 60.0",
                "fluid.foam_timeout",
                "not a key of backend = \"embedded\"",
            ),
            (
                "foam_processes = 2",
                "fluid.foam_processes",
                "not a key of backend = \"embedded\"",
            ),
            (
                "foam_solver = \"x\"",
                "fluid.foam_solver",
                "not a key of backend = \"embedded\"",
            ),
            (
                "backend = \"restart\"\nfoam_solver = \"x\"",
                "fluid.foam_solver",
                "not a key of backend = \"restart\"",
            ),
            (
                "backend = \"socket\"\nfoam_processes = 2",
                "fluid.foam_processes",
                "need backend = \"restart\"",
            ),
            (
                "backend = \"files\"\nschemes = \"accurate\"",
                "fluid.schemes",
                "OpenFOAM's own schemes",
            ),
            (
                "backend = \"restart\"\nfoam_timeout = 0.0",
                "fluid.foam_timeout",
                "must be positive",
            ),
            (
                "backend = \"restart\"\nfoam_processes = 0",
                "fluid.foam_processes",
                "at least 1",
            ),
        ] {
            let (k, m) = spec(extra).unwrap_err();
            assert_eq!(k, key, "{extra}: {m}");
            assert!(m.contains(want), "{extra}: {m}");
        }
        assert_eq!(
            spec("backend = \"restart\"\nfoam_processes = 4\nschemes = \"openfoam\"").unwrap(),
            BackendSpec::Restart {
                timeout: 600.0,
                processes: 4
            }
        );
        assert_eq!(
            spec("backend = \"socket\"\nfoam_timeout = 30.0").unwrap(),
            BackendSpec::Persistent {
                socket: true,
                solver: None,
                timeout: 30.0
            }
        );
    }
}
