//! Validation against the industry code: the same mesh and problem solved by the embedded solver (with
//! laplacianFoam's schemes, [`DarcyOptions::openfoam`]-style options matched to the backend's) and by an
//! OpenFOAM backend, compared cell by cell.
//!
//! * `openfoam-thiem`: steady radial flow to a tunnel, R0 = 1 m inside Re = 10 m, He = 25 m, H0 = 0,
//!   uniform K = 1e-6 m/s, on 9,600 cells.
//! * `openfoam-transient`: the same annulus initially at h = 0, S_s = 1e-4 1/m, the outer head raised to
//!   25 m at t = 0; 10 implicit-Euler steps of 400 s (the diffusivity K/S_s = 0.01 m²/s and (Re − R0)² / D =
//!   8,100 s: the head reaches the tunnel during the run and is still rising at the end).
//! * `openfoam-damage`: the steady problem with K = K0 · exp(β D(r, θ)) across a damage halo — D = 1 at
//!   the wall falling to 0 two radii out, stronger on one side, β = 9.2: K spans four orders of magnitude.
//!
//! * `openfoam-thiem-3d`, `openfoam-transient-3d`: the steady and the transient problem in 3D, on Gmsh's
//!   tetrahedra of the hollow cylinder R0 ≤ r ≤ Re, 3 m high (`verify thiem-tet`'s coarsest mesh, 11,671 cells,
//!   non-orthogonality up to ~70°; top and bottom impermeable), the case written as it is (no extrusion, no
//!   `empty` patch).
//!
//! The metric is max |h_embedded − h_OpenFOAM| / (He − H0) over all cells (pass ≤ 1e-6); the tunnel
//! inflows and the Thiem error of each solver are reported beside it.

use crate::backends::openfoam_restart::{FoamMesh, FoamOptions, FoamRestart};
use crate::coupler::SeepageBackend;
use crate::darcy::{BoundaryCondition, DarcySolver};
use crate::mesh::{annulus, FvMesh, Mesh, Mesh3, RingPlacement, Vec2, Vec3};
use crate::verify::thiem_head;
use crate::CouplingError;
use serde::Serialize;

const R0: f64 = 1.0;
const RE: f64 = 10.0;
const HE: f64 = 25.0;
const K0: f64 = 1e-6;

/// Which problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FoamProblem {
    Thiem,
    Transient,
    Damage,
    Thiem3d,
    Transient3d,
}

impl FoamProblem {
    fn transient(self) -> bool {
        matches!(self, FoamProblem::Transient | FoamProblem::Transient3d)
    }
}

/// One comparison.
#[derive(Clone, Debug, Serialize)]
pub struct FoamComparison {
    pub problem: String,
    pub backend: String,
    pub cells: usize,
    /// Steps compared (1 for steady problems); the metric is the worst over them.
    pub steps: usize,
    /// max |h_embedded − h_OpenFOAM| / (He − H0) over the cells and steps.
    pub max_head_difference: f64,
    /// Tunnel inflow (m³/s per m), embedded and OpenFOAM, at the end.
    pub inflow_embedded: f64,
    pub inflow_openfoam: f64,
    /// Ratio of the largest to the smallest K.
    pub k_range: f64,
    /// max |H − Ha|/(He − H0) of each solver against Thiem (steady uniform problem only).
    pub thiem_error_embedded: Option<f64>,
    pub thiem_error_openfoam: Option<f64>,
    /// Wall-clock seconds of the OpenFOAM side.
    pub openfoam_seconds: f64,
}

fn mesh() -> Result<Mesh, CouplingError> {
    annulus(R0, RE, 60, 160, RingPlacement::FaceCentresOnCircle)
}

/// K of the problem per cell.
pub fn conductivity(problem: FoamProblem, m: &Mesh) -> Vec<f64> {
    m.cell_centres
        .iter()
        .map(|c| match problem {
            FoamProblem::Damage => {
                let r = c.norm();
                let th = c.y.atan2(c.x);
                // damage 1 at the wall, 0 beyond 3 R0, twice as deep towards +x
                let reach = 2.0 * R0 * (1.0 + 0.5 * th.cos()) / 1.5;
                let d = (1.0 - (r - R0) / reach).clamp(0.0, 1.0);
                K0 * (9.2 * d).exp()
            }
            _ => K0,
        })
        .collect()
}

/// The 3D problems' mesh: Gmsh's tetrahedra of the hollow cylinder (R0, Re, 3 m high), size 0.2 r.
fn mesh_3d() -> Result<Mesh3, CouplingError> {
    crate::verify::three_d::gmsh_mesh(crate::verify::three_d::HOLLOW_CYLINDER_GEO, &[("f", 0.2), ("hz", 3.0)])
}

/// Solve `problem` (one of the plane ones) with the embedded solver and with the backend `foam` builds, and
/// compare.
pub fn compare_with(
    problem: FoamProblem,
    foam: impl FnOnce(Mesh, &[(&str, BoundaryCondition)]) -> Result<Box<dyn SeepageBackend>, CouplingError>,
    embedded_options: crate::DarcyOptions,
) -> Result<FoamComparison, CouplingError> {
    let m = mesh()?;
    let k = conductivity(problem, &m);
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("outer", BoundaryCondition::FixedHead(HE)),
    ];
    compare_on(problem, m, &bcs, k, |c: Vec2| c.norm(), foam, embedded_options)
}

/// [`compare_with`] for the 3D problems, on [`mesh_3d`] (top and bottom impermeable).
pub fn compare_with_3d(
    problem: FoamProblem,
    foam: impl FnOnce(Mesh3, &[(&str, BoundaryCondition)]) -> Result<Box<dyn SeepageBackend<Mesh3>>, CouplingError>,
    embedded_options: crate::DarcyOptions,
) -> Result<FoamComparison, CouplingError> {
    let m = mesh_3d()?;
    let k = vec![K0; m.n_cells()];
    let bcs = [
        ("tunnel", BoundaryCondition::FixedHead(0.0)),
        ("outer", BoundaryCondition::FixedHead(HE)),
        ("top", BoundaryCondition::NoFlux),
        ("bottom", BoundaryCondition::NoFlux),
    ];
    compare_on(problem, m, &bcs, k, |c: Vec3| c.xy().norm(), foam, embedded_options)
}

/// The comparison on any mesh: `radius` is a cell centre's distance from the tunnel axis (for the Thiem error).
fn compare_on<M: FoamMesh>(
    problem: FoamProblem,
    m: M,
    bcs: &[(&str, BoundaryCondition)],
    k: Vec<f64>,
    radius: impl Fn(M::V) -> f64,
    foam: impl FnOnce(M, &[(&str, BoundaryCondition)]) -> Result<Box<dyn SeepageBackend<M>>, CouplingError>,
    embedded_options: crate::DarcyOptions,
) -> Result<FoamComparison, CouplingError> {
    let n = m.n_cells();
    let radii: Vec<f64> = (0..n).map(|c| radius(m.cell_centre(c))).collect();
    let k_range = k.iter().cloned().fold(0.0, f64::max) / k.iter().cloned().fold(f64::MAX, f64::min);
    let mut emb = DarcySolver::new(m.clone(), bcs, embedded_options)?;
    let mut of = foam(m, bcs)?;
    emb.set_conductivity(&k)?;
    of.set_conductivity(&k)?;
    let (steps, dt) = if problem.transient() {
        (10, Some(400.0))
    } else {
        (1, None)
    };
    if problem.transient() {
        emb.set_storage(&vec![1e-4; n])?;
        emb.set_head(&vec![0.0; n])?;
        of.set_head(&vec![0.0; n])?;
    }
    let (worst, foam_s) = solve_both(&mut emb, of.as_mut(), steps, dt)?;
    let (te, tf) = if matches!(problem, FoamProblem::Thiem | FoamProblem::Thiem3d) {
        (
            Some(thiem_error(&radii, emb.head())),
            Some(thiem_error(&radii, &of.head())),
        )
    } else {
        (None, None)
    };
    Ok(FoamComparison {
        problem: problem_name(problem).to_string(),
        backend: of.name().to_string(),
        cells: n,
        steps,
        max_head_difference: worst,
        inflow_embedded: emb.patch_outflow("tunnel")?,
        inflow_openfoam: of.patch_outflow("tunnel")?,
        k_range,
        thiem_error_embedded: te,
        thiem_error_openfoam: tf,
        openfoam_seconds: foam_s,
    })
}

/// The name of `problem` in the reports.
fn problem_name(problem: FoamProblem) -> &'static str {
    match problem {
        FoamProblem::Thiem => "openfoam-thiem",
        FoamProblem::Transient => "openfoam-transient",
        FoamProblem::Damage => "openfoam-damage",
        FoamProblem::Thiem3d => "openfoam-thiem-3d",
        FoamProblem::Transient3d => "openfoam-transient-3d",
    }
}

/// `steps` solves of both solvers (implicit-Euler steps of `dt`, or steady for `None`): the worst
/// max |h_embedded − h_OpenFOAM| / He over them, and the wall-clock seconds of the OpenFOAM side.
fn solve_both<M: FvMesh>(
    emb: &mut DarcySolver<M>,
    of: &mut dyn SeepageBackend<M>,
    steps: usize,
    dt: Option<f64>,
) -> Result<(f64, f64), CouplingError> {
    let mut worst = 0.0f64;
    let mut foam_s = 0.0;
    for _ in 0..steps {
        match dt {
            Some(dt) => {
                emb.step(dt)?;
            }
            None => {
                emb.solve_steady()?;
            }
        }
        let t = std::time::Instant::now();
        of.solve(dt)?;
        foam_s += t.elapsed().as_secs_f64();
        let hf = of.head();
        let d = emb
            .head()
            .iter()
            .zip(&hf)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / HE;
        worst = worst.max(d);
    }
    Ok((worst, foam_s))
}

/// max |h − h_Thiem| / He over the cells (their distances from the axis `radii`).
fn thiem_error(radii: &[f64], h: &[f64]) -> f64 {
    radii
        .iter()
        .zip(h)
        .map(|(r, h)| (h - thiem_head(*r, R0, RE, 0.0, HE)).abs() / HE)
        .fold(0.0, f64::max)
}

/// The comparison with the `restart` backend (stock laplacianFoam started for every solve).
pub fn compare_restart(problem: FoamProblem) -> Result<FoamComparison, CouplingError> {
    let opts = FoamOptions::default();
    let emb_opts = opts.darcy_options();
    fn build<M: FoamMesh + 'static>(
        m: M,
        bcs: &[(&str, BoundaryCondition)],
        opts: FoamOptions,
        transient: bool,
    ) -> Result<Box<dyn SeepageBackend<M>>, CouplingError> {
        let mut f = FoamRestart::new(m, bcs, opts)?;
        if transient {
            let n = f.shadow().mesh().n_cells();
            f.set_storage(&vec![1e-4; n])?;
        }
        Ok(Box::new(f))
    }
    match problem {
        FoamProblem::Thiem3d | FoamProblem::Transient3d => {
            compare_with_3d(problem, |m, bcs| build(m, bcs, opts, problem.transient()), emb_opts)
        }
        _ => compare_with(problem, |m, bcs| build(m, bcs, opts, problem.transient()), emb_opts),
    }
}
