//! One coupling interval: the particles' view handed to the coupler, the solve, the forces back, the record a
//! checkpoint keeps and the time-series cells.

use super::mesh::{to_dem, to_mesh, FluidMesh};
use super::spec::FluidSpec;
use crate::dem::external::ParticleForces;
use crate::dem::math::Dim;
use crate::dem::world::World;
use anyhow::{Context, Result};
use coupling::coupler::{Coupler, Exchange};
use coupling::exchange::ParticleView;
use coupling::mesh::Mesh;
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

/// The coupling of a run on its fluid mesh (the plane's by default).
pub struct FluidRun<M: FluidMesh = Mesh> {
    pub coupler: Coupler<M>,
    pub last: Option<Exchange>,
    /// The last exchange's force on each particle (N; per metre of thickness in the plane), with the particles'
    /// ids: CFDEM's per-particle fluid force, written to `particles_*.vtu` (and kept in the fluid fix's checkpoint
    /// section).
    pub particle_force: Option<(Vec<u32>, Vec<M::V>)>,
}

impl FluidState {
    /// The head at monitor `k` at the last exchange (the time-series row: fluid time, exchanges, then the heads).
    pub fn monitor_head(&self, k: usize) -> Option<f64> {
        self.last_row.get(2 + k).and_then(|v| v.parse().ok())
    }
}

/// Time-series columns of the coupling in a run of `dimension` 2 or 3 (the summed fluid force by component).
pub fn header(spec: &FluidSpec, dimension: usize) -> Vec<String> {
    let mut h = vec!["fluid_time_s".to_string(), "exchanges".into()];
    for k in 0..spec.monitor.len() {
        h.push(format!("monitor{}_head_m", k + 1));
    }
    h.extend([
        "tunnel_inflow_m3_per_s".into(),
        "fluid_force_x_N".into(),
        "fluid_force_y_N".into(),
    ]);
    if dimension == 3 {
        h.push("fluid_force_z_N".into());
    }
    h.extend([
        "fluid_force_abs_N".into(),
        "clamped_cells".into(),
        "damage_max".into(),
        "permeability_gain_max".into(),
    ]);
    h
}

/// The particles' positions, velocities and intact bonds as the exchange reads them, in the mesh's vectors.
struct Copied<V> {
    pos: Vec<V>,
    vel: Vec<V>,
    bonds: Vec<u32>,
}

impl<V: coupling::mesh::FvVector> Copied<V> {
    fn of<D: Dim>(w: &World<D>) -> Self {
        let p = &w.particles;
        Copied {
            pos: p.pos.iter().map(to_mesh).collect(),
            vel: p.vel.iter().map(to_mesh).collect(),
            bonds: w.bonds_per_particle(),
        }
    }

    fn view<'a, D: Dim>(&'a self, w: &'a World<D>) -> ParticleView<'a, V> {
        ParticleView {
            pos: &self.pos,
            radius: &w.particles.radius,
            vel: &self.vel,
            bonds0: &w.bonds0,
            bonds: &self.bonds,
        }
    }
}

/// One exchange now over `dt_cfd` fluid seconds, outside the coupling's cadence and record (a verification's
/// probe of a saved state): the force on each particle (by index) and what the exchange measured.
pub fn exchange_now<D: Dim, M: FluidMesh>(
    run: &mut FluidRun<M>,
    w: &World<D>,
    dt_cfd: f64,
) -> Result<(Vec<M::V>, Exchange)> {
    let copied = Copied::<M::V>::of(w);
    Ok(run.coupler.exchange(copied.view(w), dt_cfd)?)
}

/// One exchange if this cycle closes a coupling interval: the fluid's force on each particle (by index), or None
/// between exchanges.
pub(crate) fn maybe_exchange<D: Dim, M: FluidMesh>(
    spec: &FluidSpec,
    run: &mut FluidRun<M>,
    st: &mut FluidState,
    w: &World<D>,
) -> Result<Option<ParticleForces<D>>> {
    if !(w.cycle - st.start_cycle).is_multiple_of(spec.n_cycle) {
        return Ok(None);
    }
    let t0 = std::time::Instant::now();
    let copied = Copied::<M::V>::of(w);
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
        .exchange(copied.view(w), dt_cfd)
        .with_context(|| format!("seepage exchange at cycle {}", w.cycle))?;
    let on_particles: Vec<(u32, D::V)> = forces.iter().enumerate().map(|(i, e)| (i as u32, to_dem(e))).collect();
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
    row.push(format!("{inflow:.9e}"));
    row.extend(ex.total_force.iter().map(|f| format!("{f:.9e}")));
    row.extend([format!("{:.9e}", ex.force_magnitude), ex.clamped.to_string()]);
    // the damage–permeability link's reach: the most damaged cell's D and its factor exp(βD) on Kozeny–Carman
    let d_max = run.coupler.fields.damage.iter().copied().fold(0.0, f64::max);
    let gain = (run.coupler.settings.permeability.beta * d_max).exp();
    row.extend([format!("{d_max:.9e}"), format!("{gain:.9e}")]);
    st.last_row = row;
    run.last = Some(ex);
    Ok(Some(on_particles))
}

/// Time-series cells: the last exchange's, blanks before the coupling starts.
pub fn row(spec: &FluidSpec, dimension: usize, st: &FluidState) -> Vec<String> {
    if st.last_row.is_empty() {
        vec![String::new(); header(spec, dimension).len()]
    } else {
        st.last_row.clone()
    }
}
