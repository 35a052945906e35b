//! What is checked of a `[fluid]` table before a run starts (the backend's solver exists, the mesh builds, every
//! patch has one condition, the monitor points lie in the mesh, the void-fraction model suits the particles),
//! and what `seepdem check` says of the fluid side. A refusal names the key at fault and why.

use super::build::{boundary_conditions, fluid_of, kozeny_carman, mean_diameter, mesh_of};
use super::spec::{BackendSpec, FluidSpec};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use anyhow::Result;
use coupling::mesh::Vec2;

/// A refusal: the key path at fault (`fluid.mesh`, `fluid.monitor[0]`) and why.
pub type KeyError = (String, String);

fn key_err(key: &str, message: impl Into<String>) -> KeyError {
    (key.to_string(), message.into())
}

/// Check a `[fluid]` table against its mesh before anything runs: the mesh builds, and every patch has exactly
/// one boundary condition.
pub fn check_spec(spec: &FluidSpec) -> Result<(), KeyError> {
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
    let mesh = mesh_of(spec)?;
    boundary_conditions(spec, &mesh, 0.0)?;
    let locator = coupling::exchange::Locator::new(&mesh);
    for (k, m) in spec.monitor.iter().enumerate() {
        if locator.locate(Vec2::new(m[0], m[1])).is_none() {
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
    use coupling::exchange::ExchangeGeometry;
    if let coupling::exchange::VoidFraction::Divided { points: Some(n) } = spec.void_fraction {
        let counts = if D::N == 2 {
            coupling::Mesh::divided_points(n).map(|_| ())
        } else {
            coupling::mesh::Mesh3::divided_points(n).map(|_| ())
        };
        counts.map_err(|e| key_err("fluid.void_fraction.points", e))?;
    }
    if D::N != 2 {
        return Ok(());
    }
    let d = diameter.unwrap_or_else(|| mean_diameter(&w.particles.radius));
    if d.is_nan() || d <= 0.0 {
        return Ok(());
    }
    let mesh = mesh_of(spec)?;
    let key = "fluid.void_fraction";
    match spec.void_fraction {
        coupling::exchange::VoidFraction::Divided { .. } | coupling::exchange::VoidFraction::Centre => {
            let model = if spec.void_fraction == coupling::exchange::VoidFraction::Centre {
                "centre"
            } else {
                "divided"
            };
            let mut areas: Vec<f64> = mesh.cell_volumes.iter().map(|v| v / mesh.thickness).collect();
            areas.sort_by(f64::total_cmp);
            let median = areas[areas.len() / 2];
            let disc = std::f64::consts::PI * 0.25 * d * d;
            if median < disc {
                return Err(key_err(key,
                    format!(
                        "the {model} model needs cells larger than the particles: the median cell is {median:.3e} m², a \
                         disc of the mean diameter {d:.3e} m is {disc:.3e} m² (each cell would hold pieces of discs and \
                         read a porosity of 0 or 1): use a coarser mesh or the circle model"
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
            let areas = coupling::exchange::circle_domain_areas(&mesh, radius);
            if let Some((c, a)) = areas.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) {
                if *a < 0.1 * full {
                    let x = mesh.cell_centres[c];
                    return Err(key_err(&format!("{key}.radius"),
                        format!(
                            "the circle about cell {c} at ({:.4e}, {:.4e}) m has only {:.1} % of its area in the fluid mesh: \
                             circles far larger than the cells near the boundary measure mostly outside the rock (make \
                             the radius smaller)",
                            x.x,
                            x.y,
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
    let mut lines = vec![];
    let mut warn = vec![];
    let mesh = mesh_of(spec).map_err(|(k, m)| anyhow::anyhow!("{k} {m}"))?;
    let area: f64 = mesh.cell_volumes.iter().sum::<f64>() / mesh.thickness;
    lines.push(format!(
        "fluid: backend {}, {:?}, mesh {} with {} cells ({:.4e} m² in the plane), starts at stage {}",
        spec.backend,
        spec.mode,
        spec.mesh.kind(),
        mesh.n_cells(),
        area,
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
        "  intact rock: porosity ≈ {eps:.3} (2D solid area over the specimen's extent), d = {d:.4e} m → K = {k0:.4e} m/s \
         (Kozeny–Carman, k0 = {}); × exp(β) = {:.3e} where every bond is broken (β = {})",
        spec.k0,
        spec.beta.exp(),
        spec.beta
    ));
    let drain = drainage_length(&mesh, &heads);
    describe_diffusion(spec, drain, k0, dt_dem, coupled, &mut lines, &mut warn);
    describe_flow(spec, &heads, drain, k0, d, &mut lines, &mut warn);
    Ok((lines, warn))
}

/// One line per mesh patch with its condition; returns the patches that fix the head, each with its (last) head.
fn describe_patches<'m>(
    spec: &FluidSpec,
    mesh: &'m coupling::mesh::Mesh,
    lines: &mut Vec<String>,
) -> Vec<(&'m coupling::mesh::Patch, f64)> {
    let mut heads = vec![];
    for p in &mesh.patches {
        let b = spec.boundary.get(&p.name);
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
        lines.push(format!("  patch {}: {} faces, {said}", p.name, p.size));
    }
    heads
}

/// The specimen's 2D porosity: one less the particles' solid area (at `radii`) over their bounding box.
fn specimen_porosity<D: Dim>(w: &World<D>, radii: &[f64]) -> f64 {
    let p = &w.particles;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (x, &r) in p.pos.iter().zip(radii) {
        for a in 0..2 {
            lo[a] = lo[a].min(x.get(a) - r);
            hi[a] = hi[a].max(x.get(a) + r);
        }
    }
    let solid: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    1.0 - solid / ((hi[0] - lo[0]) * (hi[1] - lo[1])).max(f64::MIN_POSITIVE)
}

/// The drainage length: the farthest any cell lies from a fixed-head face (infinite without one).
fn drainage_length(mesh: &coupling::mesh::Mesh, heads: &[(&coupling::mesh::Patch, f64)]) -> f64 {
    let fixed: Vec<Vec2> = heads
        .iter()
        .flat_map(|(p, _)| p.faces().map(|f| mesh.faces[f].centre))
        .collect();
    mesh.cell_centres
        .iter()
        .map(|c| fixed.iter().map(|f| (c - f).norm()).fold(f64::INFINITY, f64::min))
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
    heads: &[(&coupling::mesh::Patch, f64)],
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
