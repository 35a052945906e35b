//! What is checked of a `[fluid]` table before a run starts (the backend's solver exists, the mesh builds, every
//! patch has one condition, the monitor points lie in the mesh, the void-fraction model suits the particles),
//! and what `seepdem check` says of the fluid side. A refusal names the key at fault and why.

use super::build::{boundary_conditions, fluid_of, kozeny_carman, mean_diameter, mesh_of};
use super::mesh::{point_of, FluidMesh};
use super::spec::{BackendSpec, FluidSpec};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use anyhow::Result;
use coupling::mesh::{FvMesh, FvVector, Mesh, Mesh3};

/// A refusal: the key path at fault (`fluid.mesh`, `fluid.monitor[0]`) and why.
pub type KeyError = (String, String);

fn key_err(key: &str, message: impl Into<String>) -> KeyError {
    (key.to_string(), message.into())
}

/// Check a `[fluid]` table against its mesh before anything runs, in a run of `dimension` 2 or 3: the mesh builds,
/// and every patch has exactly one boundary condition.
pub fn check_spec(spec: &FluidSpec, dimension: usize) -> Result<(), KeyError> {
    // an OpenFOAM backend fails here, before any stage runs, when its solver cannot be found
    match spec.backend_spec().map_err(|(k, m)| key_err(&k, m))? {
        BackendSpec::Restart { .. }
            if coupling::backends::openfoam_restart::find_program(std::path::Path::new("laplacianFoam")).is_none() =>
        {
            return Err(key_err(
                "fluid.backend",
                "\"restart\" runs laplacianFoam, which is not on PATH: install OpenFOAM (apt-get install openfoam)",
            ));
        }
        BackendSpec::Persistent { solver, .. } => {
            let found = match &solver {
                Some(p) => coupling::backends::openfoam_restart::find_program(p)
                    .map(|_| ())
                    .ok_or_else(|| {
                        key_err(
                            "fluid.foam_solver",
                            format!(
                                "{} is not an executable file (build it: openfoam-case/build.sh)",
                                p.display()
                            ),
                        )
                    }),
                None => coupling::backends::openfoam_persistent::default_solver()
                    .map(|_| ())
                    .map_err(|e| key_err("fluid.backend", e.to_string())),
            };
            found?;
        }
        BackendSpec::Restart { .. } | BackendSpec::Embedded { .. } => {}
    }
    if dimension == 2 {
        check_mesh::<Mesh>(spec)
    } else {
        check_mesh::<Mesh3>(spec)
    }
}

/// The mesh builds, every patch has its condition, the monitor points lie in the mesh.
fn check_mesh<M: FluidMesh>(spec: &FluidSpec) -> Result<(), KeyError> {
    let mesh: M = mesh_of(spec)?;
    boundary_conditions(spec, &mesh, 0.0)?;
    let locator = coupling::exchange::Locator::new(&mesh);
    for (k, m) in spec.monitor.iter().enumerate() {
        if locator.locate(point_of(m)).is_none() {
            return Err(key_err(
                &format!("fluid.monitor[{k}]"),
                format!("the point {m:?} lies outside the fluid mesh (or in its hole): it would never read a head"),
            ));
        }
    }
    Ok(())
}

/// The void-fraction settings against the particles they measure, refused where they cannot work: CFDEM's
/// `divided` needs cells larger than the particles (a typical cell smaller than one disc holds pieces of discs
/// and reads a porosity of 0 or 1, clamped); a measurement circle must hold several discs (a radius of at least
/// the mean diameter) and lie mostly in the seepage domain (at least a tenth of every circle inside the mesh).
/// `diameter` is the particles' final mean diameter where the scenario says it (a generator's), else the
/// world's is taken.
pub fn check_void_fraction<D: Dim>(spec: &FluidSpec, diameter: Option<f64>, w: &World<D>) -> Result<(), KeyError> {
    let d = diameter.unwrap_or_else(|| mean_diameter(&w.particles.radius));
    if D::N == 2 {
        check_void_fraction_on::<Mesh>(spec, d)
    } else {
        check_void_fraction_on::<Mesh3>(spec, d)
    }
}

/// [`check_void_fraction`] on the run's mesh, for particles of mean diameter `d`.
fn check_void_fraction_on<M: FluidMesh>(spec: &FluidSpec, d: f64) -> Result<(), KeyError> {
    if let coupling::exchange::VoidFraction::Divided { points: Some(n) } = spec.void_fraction {
        M::divided_points(n).map_err(|e| key_err("fluid.void_fraction.points", e))?;
    }
    let key = "fluid.void_fraction";
    if let coupling::exchange::VoidFraction::Circle { .. } = spec.void_fraction {
        if M::V::DIM == 3 {
            return Err(key_err(
                key,
                "the circle model is the plane study's measurement circle: a 3D run takes { model = \"divided\" } \
                 (CFDEM's dividedVoidFraction) or { model = \"centre\" }",
            ));
        }
    }
    if d.is_nan() || d <= 0.0 {
        return Ok(());
    }
    let mesh: M = mesh_of(spec)?;
    match spec.void_fraction {
        coupling::exchange::VoidFraction::Divided { .. } | coupling::exchange::VoidFraction::Centre => {
            let model = if spec.void_fraction == coupling::exchange::VoidFraction::Centre {
                "centre"
            } else {
                "divided"
            };
            let mut bulk: Vec<f64> = (0..mesh.n_cells()).map(|c| mesh.bulk_volume(c)).collect();
            bulk.sort_by(f64::total_cmp);
            let median = bulk[bulk.len() / 2];
            let particle = M::particle_volume(0.5 * d);
            let (u, what, instead) = if M::V::DIM == 2 {
                ("m²", "disc", "a coarser mesh or the circle model")
            } else {
                ("m³", "sphere", "a coarser mesh")
            };
            if median < particle {
                return Err(key_err(key,
                    format!(
                        "the {model} model needs cells larger than the particles: the median cell is {median:.3e} {u}, a \
                         {what} of the mean diameter {d:.3e} m is {particle:.3e} {u} (each cell would hold pieces of \
                         particles and read a porosity of 0 or 1): use {instead}"
                    ),
                ));
            }
        }
        coupling::exchange::VoidFraction::Circle { radius } => {
            if radius < d {
                return Err(key_err(&format!("{key}.radius"),
                    format!(
                        "a measurement circle of radius {radius:e} m holds too few discs to measure a porosity: make it at \
                         least the mean disc diameter, {d:.3e} m (PFC's practice: several particles across)"
                    ),
                ));
            }
            let full = std::f64::consts::PI * radius * radius;
            let areas = mesh.circle_areas(radius).unwrap_or_default();
            if let Some((c, a)) = areas.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) {
                if *a < 0.1 * full {
                    let x = super::mesh::components(&mesh.cell_centre(c));
                    return Err(key_err(&format!("{key}.radius"),
                        format!(
                            "the circle about cell {c} at ({:.4e}, {:.4e}) m has only {:.1} % of its area in the fluid mesh: \
                             circles far larger than the cells near the boundary measure mostly outside the rock (make \
                             the radius smaller)",
                            x[0],
                            x[1],
                            100.0 * a / full
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// What `seepdem check` says about the fluid side, from the built mesh and the specimen: the backend and mode,
/// the mesh's cells and patches with their conditions, Δt_CFD, the intact rock's Kozeny–Carman conductivity, the
/// diffusion time over the drainage length against the coupled fluid time, and the particle Reynolds number of
/// the expected Darcy flow. Returns the lines and the warnings (Darcy's law out of range, a transient that never
/// approaches steady or is steady long before the run ends is said, not refused). `radii` are the particles'
/// final radii (after a radius expansion), `dt_dem` the first cycle's Δt.
/// `coupled_cycles` are the cycles of the stages from the coupling's start on.
pub fn describe<D: Dim>(
    spec: &FluidSpec,
    w: &World<D>,
    radii: &[f64],
    dt_dem: f64,
    coupled: u64,
) -> Result<(Vec<String>, Vec<String>)> {
    if D::N == 2 {
        describe_on::<D, Mesh>(spec, w, radii, dt_dem, coupled)
    } else {
        describe_on::<D, Mesh3>(spec, w, radii, dt_dem, coupled)
    }
}

/// [`describe`] on the run's mesh.
fn describe_on<D: Dim, M: FluidMesh>(
    spec: &FluidSpec,
    w: &World<D>,
    radii: &[f64],
    dt_dem: f64,
    coupled: u64,
) -> Result<(Vec<String>, Vec<String>)> {
    let mut lines = vec![];
    let mut warn = vec![];
    let mesh: M = mesh_of(spec).map_err(|(k, m)| anyhow::anyhow!("{k} {m}"))?;
    let bulk: f64 = (0..mesh.n_cells()).map(|c| mesh.bulk_volume(c)).sum();
    lines.push(format!(
        "fluid: backend {}, {:?}, mesh {} with {} cells ({bulk:.4e} {}), starts at stage {}",
        spec.backend,
        spec.mode,
        spec.mesh.kind(),
        mesh.n_cells(),
        if D::N == 2 { "m² in the plane" } else { "m³" },
        spec.start_stage
    ));
    let heads = describe_patches(spec, &mesh, &mut lines);
    let dt_cfd = spec.n_cycle as f64 * dt_dem * spec.time_scale;
    lines.push(format!(
        "  exchange every {} cycles: Δt_CFD = {} × Δt_DEM × time_scale {} ≈ {dt_cfd:.4e} s (at the first cycle's Δt)",
        spec.n_cycle, spec.n_cycle, spec.time_scale
    ));
    // the intact rock: Kozeny–Carman at the specimen's porosity (solid area over the particles' bounding box)
    let eps = specimen_porosity(w, radii);
    let kc = kozeny_carman(spec, mean_diameter(radii));
    let d = kc.diameter;
    let k0 = fluid_of(spec).conductivity(kc.permeability(eps, 0.0));
    lines.push(format!(
        "  intact rock: porosity ≈ {eps:.3} ({} over the specimen's extent), d = {d:.4e} m → K = {k0:.4e} m/s \
         (Kozeny–Carman, k0 = {}); × exp(β) = {:.3e} where every bond is broken (β = {})",
        if D::N == 2 { "2D solid area" } else { "solid volume" },
        spec.k0,
        spec.beta.exp(),
        spec.beta
    ));
    let drain = drainage_length(&mesh, &heads);
    describe_diffusion(spec, drain, k0, dt_dem, coupled, &mut lines, &mut warn);
    describe_flow(spec, &heads, drain, k0, d, &mut lines, &mut warn);
    Ok((lines, warn))
}

/// One line per mesh patch with its condition; returns the patches that fix the head (by index), each with its
/// (last) head.
fn describe_patches<M: FvMesh>(spec: &FluidSpec, mesh: &M, lines: &mut Vec<String>) -> Vec<(usize, f64)> {
    let mut heads = vec![];
    for p in 0..mesh.n_patches() {
        let (name, size) = (mesh.patch_name(p), mesh.patch_faces(p).len());
        if mesh.patch_is_empty(p) {
            lines.push(format!("  patch {name}: {size} faces, empty (no condition)"));
            continue;
        }
        let b = spec.boundary.get(name);
        let said = match b.map(|b| (b.condition(), b.head_table.as_deref())) {
            Some((_, Some(rows))) => {
                let last = &rows[rows.len() - 1];
                heads.push((p, last[1]));
                format!(
                    "head from a table of {} rows: {} m at t ≤ {} s … {} m at t ≥ {} s",
                    rows.len(),
                    rows[0][1],
                    rows[0][0],
                    last[1],
                    last[0]
                )
            }
            Some((coupling::darcy::BoundaryCondition::FixedHead(h), None)) => {
                heads.push((p, h));
                format!("head {h} m")
            }
            Some((coupling::darcy::BoundaryCondition::FixedFlux(q), _)) => format!("inflow {q:e} m/s"),
            Some((coupling::darcy::BoundaryCondition::NoFlux, _)) => "no flow".into(),
            None => "no condition".into(),
        };
        lines.push(format!("  patch {name}: {size} faces, {said}"));
    }
    heads
}

/// The specimen's porosity: one less the particles' solid (discs' area in 2D, spheres' volume in 3D, at `radii`)
/// over their bounding box.
fn specimen_porosity<D: Dim>(w: &World<D>, radii: &[f64]) -> f64 {
    let p = &w.particles;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (x, &r) in p.pos.iter().zip(radii) {
        for a in 0..D::N {
            lo[a] = lo[a].min(x.get(a) - r);
            hi[a] = hi[a].max(x.get(a) + r);
        }
    }
    let pi = std::f64::consts::PI;
    let solid: f64 = radii
        .iter()
        .map(|r| {
            if D::N == 2 {
                pi * r * r
            } else {
                4.0 / 3.0 * pi * r * r * r
            }
        })
        .sum();
    let extent: f64 = (0..D::N).map(|a| hi[a] - lo[a]).product();
    1.0 - solid / extent.max(f64::MIN_POSITIVE)
}

/// The drainage length: the farthest any cell lies from a fixed-head face (infinite without one).
fn drainage_length<M: FvMesh>(mesh: &M, heads: &[(usize, f64)]) -> f64 {
    let fixed: Vec<M::V> = heads
        .iter()
        .flat_map(|(p, _)| mesh.patch_faces(*p).map(|f| mesh.face_centre(f)))
        .collect();
    (0..mesh.n_cells())
        .map(|c| {
            let x = mesh.cell_centre(c);
            fixed.iter().map(|f| (x - *f).norm()).fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// The diffusion time over the drainage length against the coupled stages' fluid time, warning where a transient
/// run's fluid time is under a tenth of it.
fn describe_diffusion(
    spec: &FluidSpec,
    drain: f64,
    k0: f64,
    dt_dem: f64,
    coupled: u64,
    lines: &mut Vec<String>,
    warn: &mut Vec<String>,
) {
    let t_run = coupled as f64 * dt_dem * spec.time_scale;
    if drain.is_finite() && drain > 0.0 {
        let t_d = drain * drain * spec.storage / k0;
        let steady = 4.0 / std::f64::consts::PI.powi(2) * (400.0 / std::f64::consts::PI).ln() * t_d;
        lines.push(format!(
            "  diffusion: drainage length L = {drain:.4e} m, t_D = L²·S_s/K = {t_d:.4e} s; a transient is within 1 % of \
             steady after ≈ {steady:.4e} s (1D diffusion's slowest mode, e^(−π²t/4t_D)), {:.0} % of the coupled \
             stages' {coupled} cycles ≈ {t_run:.4e} s of fluid time (at most)",
            100.0 * steady / t_run.max(f64::MIN_POSITIVE)
        ));
        if spec.mode == coupling::coupler::Mode::Transient && t_run > 0.0 && t_run < 0.1 * t_d {
            warn.push(format!(
                "fluid: the run's fluid time ({t_run:.2e} s) is under a tenth of the diffusion time ({t_d:.2e} s): the \
                 head barely moves from fluid.initial_head (raise fluid.time_scale or the cycles, or say why)"
            ));
        }
    }
}

/// The expected Darcy flow under the fixed heads' mean gradient and its particle Reynolds number, warning above
/// Darcy's range.
fn describe_flow(
    spec: &FluidSpec,
    heads: &[(usize, f64)],
    drain: f64,
    k0: f64,
    d: f64,
    lines: &mut Vec<String>,
    warn: &mut Vec<String>,
) {
    if let (Some(hmax), Some(hmin)) = (
        heads.iter().map(|(_, h)| *h).reduce(f64::max),
        heads.iter().map(|(_, h)| *h).reduce(f64::min),
    ) {
        if hmax > hmin && drain > 0.0 {
            let q = k0 * (hmax - hmin) / drain;
            let re = spec.density * q * d / spec.viscosity;
            lines.push(format!(
                "  expected flow: mean gradient (Δh = {:.4} m over L) → Darcy speed {q:.4e} m/s, particle Reynolds \
                 number ρ·q·d/μ = {re:.3e} (× exp(βD) where damaged)",
                hmax - hmin
            ));
            if re > 10.0 {
                warn.push(format!(
                    "fluid: the particle Reynolds number of the expected flow is {re:.2e}, above Darcy's range (Re < 1–10; the \
                     study's own limit is 10): inertial losses (Forchheimer) are not modelled"
                ));
            }
        }
    }
}
