//! The seepage coupling inside a run: builds the coupler of a scenario's `[fluid]` table, exchanges every
//! `n_cycle` cycles (fluid first, then the particles run with the new forces), and reports what it did.

use crate::math::{Dim, VecN};
use crate::scenario::{Backend, FluidSpec, MeshKind, Scenario, Schemes};
use crate::world::World;
use anyhow::{Context, Result};
use coupling::coupler::{translated, Coupler, Exchange, Settings};
use coupling::exchange::ParticleView;
use coupling::mesh::{square_with_tunnel, RingPlacement, Vec2};
use coupling::permeability::{Fluid, KozenyCarman};
use serde::{Deserialize, Serialize};

/// What a checkpoint keeps of the coupling (the solver is rebuilt from it on resume).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FluidState {
    pub started: bool,
    pub start_cycle: u64,
    /// DEM time of the last exchange.
    pub last_time: f64,
    /// Fluid time so far (s): Σ Δt_CFD.
    pub fluid_time: f64,
    pub exchanges: u64,
    pub head: Vec<f64>,
    /// The last exchange's time-series cells.
    pub last_row: Vec<String>,
    pub clamped_max: usize,
    /// Wall-clock seconds spent in exchanges (mapping, permeability, solve, forces) and in the coupled part of
    /// the run (cycles and exchanges): their ratio is the coupling overhead.
    pub exchange_s: f64,
    pub coupled_s: f64,
    /// `exchange_s` by part (the particle view copy is in `map`).
    #[serde(default)]
    pub exchange_parts_s: coupling::coupler::ExchangeSeconds,
    /// Porosity of the last exchange (for ∂ε/∂t after a resume).
    pub prev_porosity: Vec<f64>,
}

pub struct FluidRun {
    pub coupler: Coupler,
    pub last: Option<Exchange>,
    /// The last exchange's force on each particle (N per metre of thickness), with the particles' ids: CFDEM's
    /// per-particle fluid force, written to `particles_*.vtu`. Not in the checkpoint: after a resume it is known
    /// again from the next exchange on.
    pub particle_force: Option<(Vec<u32>, Vec<Vec2>)>,
}

impl FluidState {
    /// The head at monitor `k` at the last exchange (the time-series row: fluid time, exchanges, then the heads).
    pub fn monitor_head(&self, k: usize) -> Option<f64> {
        self.last_row.get(2 + k).and_then(|v| v.parse().ok())
    }
}

/// The mean diameter of discs of these radii (m).
fn mean_diameter(radii: &[f64]) -> f64 {
    2.0 * radii.iter().sum::<f64>() / radii.len().max(1) as f64
}

/// The scenario's Kozeny–Carman law for particles of mean diameter `d` (`fluid.diameter` where given).
fn kozeny_carman(spec: &FluidSpec, d: f64) -> KozenyCarman {
    let mut kc = KozenyCarman::new(spec.diameter.unwrap_or(d)).with_beta(spec.beta);
    kc.k0 = spec.k0;
    kc.eps_min = spec.porosity_range[0];
    kc.eps_max = spec.porosity_range[1];
    kc
}

/// The scenario's fluid properties.
fn fluid_of(spec: &FluidSpec) -> Fluid {
    Fluid {
        density: spec.density,
        viscosity: spec.viscosity,
        gravity: spec.gravity,
    }
}

fn mesh_of(spec: &FluidSpec) -> Result<coupling::mesh::Mesh> {
    let m = &spec.mesh;
    if let (Some(p), MeshKind::Polymesh | MeshKind::Gmsh) = (&m.path, m.kind) {
        // the user's own mesh, in the particles' coordinates as it is
        return coupling::mesh_file::read_mesh_file(p)
            .with_context(|| format!("reading the fluid mesh {}", p.display()));
    }
    let mesh = square_with_tunnel(m.half_width, m.r0, m.n_r, m.n_theta, RingPlacement::FaceCentresOnCircle)
        .context("building the fluid mesh ([fluid.mesh])")?;
    Ok(translated(mesh, Vec2::new(m.center[0], m.center[1])))
}

/// Check a `[fluid]` table against its mesh before anything runs: the mesh builds, and every patch has exactly
/// one boundary condition.
pub fn check_spec(sc: &Scenario, file: &str) -> Result<(), crate::scenario::ScenarioError> {
    let Some(spec) = &sc.fluid else { return Ok(()) };
    // an OpenFOAM backend fails here, before any stage runs, when its solver cannot be found
    match spec.backend {
        Backend::Restart if coupling::openfoam::find_program(std::path::Path::new("laplacianFoam")).is_none() => {
            return Err(sc.err(
                file,
                "fluid.backend",
                "\"restart\" runs laplacianFoam, which is not on PATH: install OpenFOAM (apt-get install openfoam)",
            ));
        }
        Backend::Files | Backend::Socket => {
            let found = match &spec.foam_solver {
                Some(p) => coupling::openfoam::find_program(p).map(|_| ()).ok_or_else(|| {
                    sc.err(
                        file,
                        "fluid.foam_solver",
                        format!(
                            "{} is not an executable file (build it: openfoam-case/build.sh)",
                            p.display()
                        ),
                    )
                }),
                None => coupling::foam_persistent::default_solver()
                    .map(|_| ())
                    .map_err(|e| sc.err(file, "fluid.backend", e.to_string())),
            };
            found?;
        }
        Backend::Restart | Backend::Embedded => {}
    }
    let mesh = mesh_of(spec).map_err(|e| sc.err(file, "fluid.mesh", format!("{e:#}")))?;
    boundary_conditions(spec, &mesh, 0.0).map_err(|(key, m)| sc.err(file, &key, m))?;
    let locator = coupling::exchange::Locator::new(&mesh);
    for (k, m) in spec.monitor.iter().enumerate() {
        if locator.locate(Vec2::new(m[0], m[1])).is_none() {
            return Err(sc.err(
                file,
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
pub fn check_void_fraction<D: Dim>(
    sc: &Scenario,
    file: &str,
    w: &World<D>,
) -> Result<(), crate::scenario::ScenarioError> {
    let Some(spec) = &sc.fluid else { return Ok(()) };
    if D::N != 2 {
        return Ok(());
    }
    // the particles' final mean diameter: the generator's, else the saved specimen's
    let ps = sc.particles.as_ref();
    let d = if let Some(r) = ps.and_then(|p| p.random.as_ref()) {
        0.5 * (r.diameter[0] + r.diameter[1])
    } else if let Some(l) = ps.and_then(|p| p.lattice.as_ref()) {
        2.0 * l.radius
    } else {
        mean_diameter(&w.particles.radius)
    };
    if d.is_nan() || d <= 0.0 {
        return Ok(());
    }
    let mesh = mesh_of(spec).map_err(|e| sc.err(file, "fluid.mesh", format!("{e:#}")))?;
    let key = "fluid.void_fraction";
    match spec.void_fraction {
        coupling::exchange::VoidFraction::Divided => {
            let mut areas: Vec<f64> = mesh.cell_volumes.iter().map(|v| v / mesh.thickness).collect();
            areas.sort_by(f64::total_cmp);
            let median = areas[areas.len() / 2];
            let disc = std::f64::consts::PI * 0.25 * d * d;
            if median < disc {
                return Err(sc.err(
                    file,
                    key,
                    format!(
                        "the divided model needs cells larger than the particles: the median cell is {median:.3e} m², a \
                         disc of the mean diameter {d:.3e} m is {disc:.3e} m² (each cell would hold pieces of discs and \
                         read a porosity of 0 or 1): use a coarser mesh or the circle model"
                    ),
                ));
            }
        }
        coupling::exchange::VoidFraction::Circle { radius } => {
            if radius < d {
                return Err(sc.err(
                    file,
                    &format!("{key}.radius"),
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
                    return Err(sc.err(
                        file,
                        &format!("{key}.radius"),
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
pub fn describe<D: Dim>(sc: &Scenario, w: &World<D>, radii: &[f64], dt_dem: f64) -> Result<(Vec<String>, Vec<String>)> {
    let Some(spec) = &sc.fluid else {
        return Ok((vec![], vec![]));
    };
    let mut lines = vec![];
    let mut warn = vec![];
    let mesh = mesh_of(spec)?;
    let area: f64 = mesh.cell_volumes.iter().sum::<f64>() / mesh.thickness;
    lines.push(format!(
        "fluid: backend {}, {:?}, mesh {} with {} cells ({:.4e} m² in the plane), starts at stage {}",
        spec.backend,
        spec.mode,
        spec.mesh.kind,
        mesh.n_cells(),
        area,
        spec.start_stage
    ));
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
    let dt_cfd = spec.n_cycle as f64 * dt_dem * spec.time_scale;
    lines.push(format!(
        "  exchange every {} cycles: Δt_CFD = {} × Δt_DEM × time_scale {} ≈ {dt_cfd:.4e} s (at the first cycle's Δt)",
        spec.n_cycle, spec.n_cycle, spec.time_scale
    ));
    // the intact rock: Kozeny–Carman at the specimen's porosity (solid area over the particles' bounding box)
    let p = &w.particles;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (x, &r) in p.pos.iter().zip(radii) {
        for a in 0..2 {
            lo[a] = lo[a].min(x.get(a) - r);
            hi[a] = hi[a].max(x.get(a) + r);
        }
    }
    let solid: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let eps = 1.0 - solid / ((hi[0] - lo[0]) * (hi[1] - lo[1])).max(f64::MIN_POSITIVE);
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
    // the drainage length: the farthest any cell lies from a fixed-head face
    let fixed: Vec<Vec2> = heads
        .iter()
        .flat_map(|(p, _)| p.faces().map(|f| mesh.faces[f].centre))
        .collect();
    let drain = mesh
        .cell_centres
        .iter()
        .map(|c| fixed.iter().map(|f| (c - f).norm()).fold(f64::INFINITY, f64::min))
        .fold(0.0, f64::max);
    let coupled: u64 = sc
        .stages
        .iter()
        .skip_while(|st| st.name != spec.start_stage && !st.name.starts_with(&format!("{}:", spec.start_stage)))
        .map(|st| st.cycles)
        .sum();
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
    Ok((lines, warn))
}

/// One condition per mesh patch at fluid time `t`, in the mesh's patch order; else the key at fault and why (a
/// patch without a condition, a condition for a patch the mesh does not have).
fn boundary_conditions(
    spec: &FluidSpec,
    mesh: &coupling::mesh::Mesh,
    t: f64,
) -> Result<Vec<(String, coupling::darcy::BoundaryCondition)>, (String, String)> {
    let names: Vec<&str> = mesh.patches.iter().map(|p| p.name.as_str()).collect();
    let mut bcs = vec![];
    for p in &names {
        let b = spec.boundary.get(*p).ok_or_else(|| {
            (
                format!("fluid.boundary.{p}"),
                format!("is missing: the mesh patches are {}", names.join(", ")),
            )
        })?;
        bcs.push((p.to_string(), b.condition_at(t)));
    }
    if let Some(name) = spec.boundary.keys().find(|n| !names.contains(&n.as_str())) {
        return Err((
            format!("fluid.boundary.{name}"),
            format!("the mesh has no patch `{name}` (its patches: {})", names.join(", ")),
        ));
    }
    Ok(bcs)
}

/// Build the coupler for a world (at the start of the coupling, or on resume with the saved head).
pub fn build<D: Dim>(sc: &Scenario, w: &World<D>, state: &FluidState) -> Result<FluidRun> {
    let spec = sc.fluid.as_ref().expect("fluid table");
    let mesh = mesh_of(spec)?;
    // a head that varies in time at the fluid time reached (0 at the start, the saved time on resume)
    let bcs = boundary_conditions(spec, &mesh, state.fluid_time).map_err(|(key, m)| anyhow::anyhow!("{key} {m}"))?;
    let settings = Settings {
        void_fraction: spec.void_fraction.clone(),
        force: spec.force.clone(),
        permeability: kozeny_carman(spec, mean_diameter(&w.particles.radius)),
        fluid: fluid_of(spec),
        mode: spec.mode,
        porosity_source: spec.porosity_source,
    };
    let monitors = spec.monitor.iter().map(|m| Vec2::new(m[0], m[1])).collect();
    let timeout = std::time::Duration::try_from_secs_f64(spec.foam_timeout).unwrap_or(std::time::Duration::MAX);
    let mut coupler = match spec.backend {
        mode @ (Backend::Files | Backend::Socket) => {
            // the project's persistent seepdemFoam (openfoam-case/), started once and kept for the run
            use coupling::coupler::SeepageBackend;
            use coupling::foam_persistent::{ExchangeMode, FoamPersistent, PersistentOptions};
            let n = mesh.n_cells();
            let mut opts = PersistentOptions::new(if mode == Backend::Files {
                ExchangeMode::Files
            } else {
                ExchangeMode::Socket
            });
            opts.program.clone_from(&spec.foam_solver);
            opts.foam.timeout = timeout;
            let mut foam = FoamPersistent::new(mesh, &bcs, opts)
                .map_err(|e| anyhow::anyhow!("OpenFOAM {mode} backend (seepdemFoam): {e}"))?;
            foam.set_storage(&vec![spec.storage; n])?;
            foam.set_head(&vec![spec.initial_head; n])?;
            Coupler::new(Box::new(foam), settings, monitors)
        }
        Backend::Restart => {
            // Debian's stock laplacianFoam, started for each coupling interval (DT = K/S_s in the time directory)
            let n = mesh.n_cells();
            let opts = coupling::openfoam::FoamOptions {
                timeout,
                processes: spec.foam_processes,
                ..Default::default()
            };
            let mut foam = coupling::openfoam::FoamRestart::new(mesh, &bcs, opts)
                .map_err(|e| anyhow::anyhow!("OpenFOAM restart backend: {e}"))?;
            foam.set_storage(&vec![spec.storage; n])?;
            use coupling::coupler::SeepageBackend;
            foam.set_head(&vec![spec.initial_head; n])?;
            Coupler::new(Box::new(foam), settings, monitors)
        }
        Backend::Embedded => {
            let options = match spec.schemes {
                // the discretisation laplacianFoam uses (`Gauss linear corrected`, 3 correctors), for comparisons
                Schemes::Openfoam => coupling::openfoam::FoamOptions::default().darcy_options(),
                Schemes::Accurate => Default::default(),
            };
            Coupler::embedded(mesh, &bcs, spec.storage, spec.initial_head, settings, monitors, options)?
        }
    };
    if !state.head.is_empty() {
        coupler.backend.set_head(&state.head)?;
    }
    coupler.prev_porosity.clone_from(&state.prev_porosity);
    Ok(FluidRun {
        coupler,
        last: None,
        particle_force: None,
    })
}

/// Time-series columns of the coupling.
pub fn header(spec: &FluidSpec) -> Vec<String> {
    let mut h = vec!["fluid_time_s".to_string(), "exchanges".into()];
    for k in 0..spec.monitor.len() {
        h.push(format!("monitor{}_head_m", k + 1));
    }
    h.extend([
        "tunnel_inflow_m3_per_s".into(),
        "fluid_force_x_N".into(),
        "fluid_force_y_N".into(),
        "clamped_cells".into(),
        "damage_max".into(),
        "permeability_gain_max".into(),
    ]);
    h
}

/// One exchange if this cycle closes a coupling interval. Returns whether it exchanged.
pub fn maybe_exchange<D: Dim>(
    spec: &FluidSpec,
    run: &mut FluidRun,
    st: &mut FluidState,
    w: &mut World<D>,
) -> Result<bool> {
    if !(w.cycle - st.start_cycle).is_multiple_of(spec.n_cycle) {
        return Ok(false);
    }
    let t0 = std::time::Instant::now();
    let p = &w.particles;
    let pos: Vec<Vec2> = p.pos.iter().map(|x| Vec2::new(x.get(0), x.get(1))).collect();
    let vel: Vec<Vec2> = p.vel.iter().map(|x| Vec2::new(x.get(0), x.get(1))).collect();
    let bonds = w.bonds_per_particle();
    let view = ParticleView {
        pos: &pos,
        radius: &p.radius,
        vel: &vel,
        bonds0: &w.bonds0,
        bonds: &bonds,
    };
    // Δt_CFD = the DEM time of this interval (N_cycle cycles of the possibly varying Δt_DEM) × time_scale
    let dt_cfd = (w.time - st.last_time) * spec.time_scale;
    let t_view = t0.elapsed().as_secs_f64();
    // heads that vary in time (`head_table`): this interval's solve takes the value at its end
    for (patch, b) in spec.boundary.iter().filter(|(_, b)| b.varies()) {
        run.coupler
            .backend
            .set_boundary(patch, b.condition_at(st.fluid_time + dt_cfd))
            .with_context(|| format!("[fluid.boundary.{patch}] at fluid time {} s", st.fluid_time + dt_cfd))?;
    }
    let (forces, ex) = run
        .coupler
        .exchange(view, dt_cfd)
        .with_context(|| format!("seepage exchange at cycle {}", w.cycle))?;
    for (f, e) in w.particles.ext_force.iter_mut().zip(&forces) {
        *f = D::V::from_slice(&[e.x, e.y]);
    }
    run.particle_force = Some((w.particles.id.clone(), forces));
    st.exchange_s += t0.elapsed().as_secs_f64();
    let mut parts = ex.seconds;
    parts.map += t_view;
    st.exchange_parts_s += parts;
    st.last_time = w.time;
    st.fluid_time += dt_cfd;
    st.exchanges += 1;
    st.head = run.coupler.backend.head();
    if ex.clamped > 0 && st.clamped_max == 0 {
        eprintln!(
            "note: cycle {}: porosity clamped to [{}, {}] in {} fluid cells (fluid.porosity_range); the count per \
             exchange is the time series' clamped_cells",
            w.cycle, spec.porosity_range[0], spec.porosity_range[1], ex.clamped
        );
    }
    st.clamped_max = st.clamped_max.max(ex.clamped);
    st.prev_porosity.clone_from(&run.coupler.prev_porosity);
    let inflow: f64 = ex.outflow.iter().filter(|(n, _)| n == "tunnel").map(|(_, q)| q).sum();
    let mut row = vec![format!("{:.9e}", st.fluid_time), st.exchanges.to_string()];
    for h in &ex.monitor_heads {
        row.push(h.map(|h| format!("{h:.9e}")).unwrap_or_default());
    }
    row.extend([
        format!("{inflow:.9e}"),
        format!("{:.9e}", ex.total_force[0]),
        format!("{:.9e}", ex.total_force[1]),
        ex.clamped.to_string(),
    ]);
    // the damage–permeability link's reach: the most damaged cell's D and its factor exp(βD) on Kozeny–Carman
    let d_max = run.coupler.fields.damage.iter().copied().fold(0.0, f64::max);
    let gain = (run.coupler.settings.permeability.beta * d_max).exp();
    row.extend([format!("{d_max:.9e}"), format!("{gain:.9e}")]);
    st.last_row = row;
    run.last = Some(ex);
    Ok(true)
}

/// Time-series cells: the last exchange's, blanks before the coupling starts.
pub fn row(spec: &FluidSpec, st: &FluidState) -> Vec<String> {
    if st.last_row.is_empty() {
        vec![String::new(); header(spec).len()]
    } else {
        st.last_row.clone()
    }
}

/// The per-particle fluid force of the last exchange for the particles' VTK frame (`fluid_force_N`, x y z per
/// particle, matched by id: particles removed since have none), or nothing before the first exchange.
pub fn particle_force_field<D: Dim>(run: &FluidRun, w: &World<D>) -> Vec<(&'static str, Vec<f64>)> {
    let Some((ids, forces)) = &run.particle_force else {
        return vec![];
    };
    let mut v = Vec::with_capacity(3 * w.particles.len());
    if ids == &w.particles.id {
        for f in forces {
            v.extend([f.x, f.y, 0.0]);
        }
    } else {
        let by_id: std::collections::HashMap<u32, Vec2> = ids.iter().copied().zip(forces.iter().copied()).collect();
        for id in &w.particles.id {
            let f = by_id.get(id).copied().unwrap_or_else(Vec2::zeros);
            v.extend([f.x, f.y, 0.0]);
        }
    }
    vec![("fluid_force_N", v)]
}

/// CFDEM's momentum-exchange coefficient per cell, Ksl = ε ρ g / K (kg/(m³·s)): the drag per unit bulk volume
/// over the fluid's speed relative to the skeleton, Darcy's μ ε / k with k = K μ/(ρg); 0 where K is not set.
pub fn momentum_exchange(run: &FluidRun) -> Vec<f64> {
    let n = run.coupler.backend.mesh().n_cells();
    let (eps, k) = (&run.coupler.fields.porosity, &run.coupler.conductivity);
    if eps.len() != n || k.len() != n {
        return vec![0.0; n];
    }
    let rho_g = run.coupler.settings.fluid.density * run.coupler.settings.fluid.gravity;
    eps.iter()
        .zip(k)
        .map(|(e, k)| if *k > 0.0 { e * rho_g / k } else { 0.0 })
        .collect()
}

/// The fluid mesh and its fields as a VTK frame (`fluid_<cycle>.vtu`): head, hydraulic conductivity, porosity,
/// damage, the momentum-exchange coefficient Ksl, Darcy velocity, head gradient, particle velocity.
pub fn write_vtk(run: &FluidRun, cycle: u64, dir: &std::path::Path) -> Result<()> {
    let mesh = run.coupler.backend.mesh();
    let n = mesh.n_cells();
    let f = &run.coupler.fields;
    let or_zero = |v: &Vec<f64>| if v.len() == n { v.clone() } else { vec![0.0; n] };
    let scalars = vec![
        ("head_m", run.coupler.backend.head()),
        ("K_m_per_s", or_zero(&run.coupler.conductivity)),
        ("voidfraction", or_zero(&f.porosity)),
        ("damage", or_zero(&f.damage)),
        ("Ksl_kg_per_m3_s", momentum_exchange(run)),
    ];
    let grad = run.coupler.backend.gradient();
    let fl = &run.coupler.settings.fluid;
    let vectors = vec![
        ("U_darcy_m_per_s", run.coupler.backend.darcy_velocity()),
        // the seepage force on the skeleton per unit bulk volume, −∇p = −ρg∇h (N/m³)
        (
            "seepage_force_N_per_m3",
            grad.iter().map(|g| -g * (fl.density * fl.gravity)).collect(),
        ),
        ("grad_h", grad.clone()),
        (
            "Us_m_per_s",
            if f.us.len() == n {
                f.us.clone()
            } else {
                vec![Vec2::zeros(); n]
            },
        ),
    ];
    std::fs::create_dir_all(dir)?;
    write_mesh_vtk(mesh, &scalars, &vectors, &dir.join(format!("fluid_{cycle:09}.vtu")))
}

/// A 2D fluid mesh as VTK polygons with cell fields.
pub fn write_mesh_vtk(
    mesh: &coupling::mesh::Mesh,
    scalars: &[(&str, Vec<f64>)],
    vectors: &[(&str, Vec<Vec2>)],
    path: &std::path::Path,
) -> Result<()> {
    use vtkio::model::*;
    let mut pts = Vec::with_capacity(3 * mesh.points.len());
    for p in &mesh.points {
        pts.extend([p.x, p.y, 0.0]);
    }
    let mut conn = vec![];
    let mut offsets = vec![];
    for c in &mesh.cell_vertices {
        conn.extend(c.iter().map(|&v| v as u64));
        offsets.push(conn.len() as u64);
    }
    let mut cell = vec![];
    for (name, v) in scalars {
        cell.push(Attribute::DataArray(DataArray {
            name: name.to_string(),
            elem: ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            data: IOBuffer::F64(v.clone()),
        }));
    }
    for (name, v) in vectors {
        cell.push(Attribute::DataArray(DataArray {
            name: name.to_string(),
            elem: ElementType::Vectors,
            data: IOBuffer::F64(v.iter().flat_map(|q| [q.x, q.y, 0.0]).collect()),
        }));
    }
    let vtk = Vtk {
        version: Version::new((1, 0)),
        byte_order: ByteOrder::LittleEndian,
        title: "seepdem fluid".into(),
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: IOBuffer::F64(pts),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity: conn,
                    offsets,
                },
                // triangles and quadrilaterals by their own types (as OpenFOAM's foamToVTK writes them),
                // other cells as polygons
                types: mesh
                    .cell_vertices
                    .iter()
                    .map(|c| match c.len() {
                        3 => CellType::Triangle,
                        4 => CellType::Quad,
                        _ => CellType::Polygon,
                    })
                    .collect(),
            },
            data: Attributes { point: vec![], cell },
        }),
    };
    crate::output::export_vtu(vtk, path)
}
