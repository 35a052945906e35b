//! The seepage coupling as a fix of the engine (`dem::fix`): it starts at its stage, exchanges before every
//! n_cycle-th cycle (fluid first, the study's order, then the particles run n_cycle cycles with its forces), keeps
//! the monitor heads' drop, and writes its columns, its VTK frames and its checkpoint section.

use super::build::build;
use super::interval::{header, maybe_exchange, row, FluidRun, FluidState};
use super::mesh::{components, FluidMesh};
use super::monitor::DropTracker;
use super::spec::FluidSpec;
use super::vtk::{particle_force_field, write_vtk};
use crate::dem::fix::{Fix, FixCtx};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use anyhow::{Context, Result};
use coupling::mesh::{FvVector, Mesh, Mesh3};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// What the fluid fix keeps in its checkpoint section; `F` is a particle force's components (`[f64; 2]` in the
/// plane — the section's layout since the fix had one —, `[f64; 3]` in 3D).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(bound(serialize = "F: Serialize", deserialize = "F: DeserializeOwned"))]
pub struct FluidSection<F = [f64; 2]> {
    pub state: FluidState,
    /// What the seepage solver's kept factorisation was built from (K per cell, Δt): a resume rebuilds it, so
    /// the solves after it are the same to the bit. This and `particle_force` are taken from the coupler when
    /// the section is written, not kept beside it.
    pub factor: Option<(Vec<f64>, Option<f64>)>,
    /// The monitor-head drop, per monitor point.
    pub monitors: Vec<DropTracker>,
    /// The last exchange's force on each particle, with the particles' ids (N; per metre in the plane).
    pub particle_force: Option<(Vec<u32>, Vec<F>)>,
}

/// The coupling on the mesh of the run's dimension.
pub enum Runs {
    Plane(FluidRun<Mesh>),
    Space(FluidRun<Mesh3>),
}

/// `$body` with `$r` the run on its own mesh, whichever dimension it is.
macro_rules! on_run {
    ($runs:expr, $r:ident => $body:expr) => {
        match $runs {
            Runs::Plane($r) => $body,
            Runs::Space($r) => $body,
        }
    };
}

impl Runs {
    /// The plane coupling (a 2D run's), for the plane's figures.
    pub fn plane(&self) -> Option<&FluidRun<Mesh>> {
        match self {
            Runs::Plane(r) => Some(r),
            Runs::Space(_) => None,
        }
    }

    /// The coupling on the mesh of dimension `D` (built at the start or on resume).
    fn build<D: Dim>(spec: &FluidSpec, w: &World<D>, st: &FluidState) -> Result<Runs> {
        Ok(if D::N == 2 {
            Runs::Plane(build(spec, w, st)?)
        } else {
            Runs::Space(build(spec, w, st)?)
        })
    }
}

/// A run's checkpoint section with its particle forces as components (`F` = `[f64; DIM]`).
fn section_with<M: FluidMesh, F>(sec: &FluidSection, run: &FluidRun<M>, take: fn([f64; 3]) -> F) -> FluidSection<F> {
    FluidSection {
        state: sec.state.clone(),
        factor: run.coupler.backend.kept_factor(),
        monitors: sec.monitors.clone(),
        particle_force: run
            .particle_force
            .as_ref()
            .map(|(ids, f)| (ids.clone(), f.iter().map(|v| take(components(v))).collect())),
    }
}

/// A section as read (its forces' components in the mesh's dimension): the saved state, the kept factor and the
/// forces restored into the rebuilt run.
fn restore<M: FluidMesh, F: AsRef<[f64]>>(
    saved: FluidSection<F>,
    run: Option<&mut FluidRun<M>>,
) -> Result<FluidSection> {
    let FluidSection {
        state,
        factor,
        monitors,
        particle_force,
    } = saved;
    if let Some(run) = run {
        if let Some((k, dt)) = &factor {
            run.coupler
                .backend
                .restore_kept_factor(k, *dt)
                .context("rebuilding the seepage solver's factorisation from the checkpoint")?;
        }
        run.particle_force =
            particle_force.map(|(ids, f)| (ids, f.iter().map(|v| M::V::from_components(v.as_ref())).collect()));
    }
    Ok(FluidSection {
        state,
        factor,
        monitors,
        particle_force: None,
    })
}

/// The seepage-coupling fix: the `[fluid]` table, the coupler once the coupling has started, and its record.
pub struct FluidCoupling {
    spec: FluidSpec,
    drop_fraction: f64,
    pub run: Option<Runs>,
    pub section: FluidSection,
    /// When the current coupled cycle began (its wall-clock time goes into `coupled_s`).
    t0: Option<std::time::Instant>,
}

impl FluidCoupling {
    pub const NAME: &'static str = "fluid";

    pub fn new(spec: FluidSpec, drop_fraction: f64) -> Self {
        Self {
            spec,
            drop_fraction,
            run: None,
            section: FluidSection::default(),
            t0: None,
        }
    }

    pub fn spec(&self) -> &FluidSpec {
        &self.spec
    }

    pub fn state(&self) -> &FluidState {
        &self.section.state
    }

    /// The plane coupling once started (a 2D run's), for the plane's figures.
    pub fn plane_run(&self) -> Option<&FluidRun<Mesh>> {
        self.run.as_ref().and_then(Runs::plane)
    }

    /// The particles' forces of the last exchange by index, matched by id (particles removed since have none).
    fn set_forces<D: Dim>(&self, w: &mut World<D>) {
        let Some(runs) = &self.run else { return };
        let f = on_run!(runs, r => {
            let Some((ids, forces)) = r.particle_force.as_ref() else {
                return;
            };
            ids.iter()
                .zip(forces)
                .filter_map(|(id, f)| {
                    let a = w.particles.index_of(*id)?;
                    Some((a as u32, D::V::from_slice(&components(f)[..D::N])))
                })
                .collect()
        });
        w.external.set(Self::NAME, f);
    }
}

impl<D: Dim> Fix<D> for FluidCoupling {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn start_stage(&mut self, ctx: &mut FixCtx<D>) -> Result<()> {
        let st = &mut self.section.state;
        if self.spec.start_stage != ctx.stage.name || st.started {
            return Ok(());
        }
        st.started = true;
        st.start_cycle = ctx.world.cycle;
        st.last_time = ctx.world.time;
        self.run = Some(Runs::build(&self.spec, ctx.world, st)?);
        let spec = &self.spec;
        (ctx.log)(format!(
            "stage {}: seepage coupling starts ({}, {:?}, Δt_CFD = {} cycles × Δt_DEM × time_scale {})",
            ctx.stage.name, spec.backend, spec.mode, spec.n_cycle, spec.time_scale
        ));
        Ok(())
    }

    /// Fluid first (the study's order), then the particles run n_cycle cycles with its forces.
    fn pre_cycle(&mut self, ctx: &mut FixCtx<D>) -> Result<()> {
        let Some(runs) = self.run.as_mut() else {
            return Ok(());
        };
        self.t0 = Some(std::time::Instant::now());
        let sec = &mut self.section;
        let exchanged = on_run!(runs, run => maybe_exchange(&self.spec, run, &mut sec.state, ctx.world)?
            .map(|f| (f, run.last.as_ref().map(|ex| ex.monitor_heads.clone()))));
        let Some((forces, heads)) = exchanged else {
            return Ok(());
        };
        ctx.world.external.set(Self::NAME, forces);
        if let Some(heads) = heads {
            let m = &mut sec.monitors;
            m.resize(heads.len(), Default::default());
            for (t, h) in m.iter_mut().zip(&heads) {
                if let Some(h) = h {
                    t.push(ctx.world.cycle, *h, self.drop_fraction);
                }
            }
        }
        Ok(())
    }

    fn post_cycle(&mut self, _ctx: &mut FixCtx<D>) -> Option<String> {
        if let Some(t) = self.t0.take() {
            self.section.state.coupled_s += t.elapsed().as_secs_f64();
        }
        None
    }

    fn columns(&self) -> Vec<String> {
        header(&self.spec, D::N)
    }

    fn row(&self, _w: &World<D>) -> Vec<String> {
        row(&self.spec, D::N, &self.section.state)
    }

    fn status(&self) -> String {
        if self.run.is_none() {
            return String::new();
        }
        (0..self.section.monitors.len())
            .filter_map(|k| Some(format!(", head{} {:.2} m", k + 1, self.section.state.monitor_head(k)?)))
            .collect()
    }

    fn particle_fields(&self, w: &World<D>) -> Vec<(&'static str, Vec<f64>)> {
        match &self.run {
            Some(runs) => on_run!(runs, r => particle_force_field(r, w)),
            None => vec![],
        }
    }

    fn write_frames(&self, w: &World<D>, dir: &std::path::Path) -> Result<()> {
        match &self.run {
            Some(runs) => on_run!(runs, r => write_vtk(r, w.cycle, dir)),
            None => Ok(()),
        }
    }

    fn write_restart(&self) -> Result<Vec<u8>> {
        // the solver's kept factorisation and the last forces are the coupler's own: taken from it when saved
        Ok(match &self.run {
            None => bincode::serialize(&self.section)?,
            Some(Runs::Plane(r)) => bincode::serialize(&section_with(&self.section, r, |c| [c[0], c[1]]))?,
            Some(Runs::Space(r)) => bincode::serialize(&section_with(&self.section, r, |c| c))?,
        })
    }

    /// The coupler is rebuilt from the saved head (and its kept factorisation, so the solves are the same to the
    /// bit), the particles' forces from the last exchange's.
    fn read_restart(&mut self, bytes: &[u8], w: &mut World<D>) -> Result<()> {
        // the section's first field is the state; its forces have the run's dimension (none before the start)
        let st: FluidState = bincode::deserialize(bytes)?;
        let mut runs = if st.started {
            Some(Runs::build(&self.spec, w, &st)?)
        } else {
            None
        };
        self.section = match &mut runs {
            Some(Runs::Space(r)) => restore(bincode::deserialize::<FluidSection<[f64; 3]>>(bytes)?, Some(r))?,
            Some(Runs::Plane(r)) => restore(bincode::deserialize::<FluidSection<[f64; 2]>>(bytes)?, Some(r))?,
            None => restore::<Mesh, _>(bincode::deserialize::<FluidSection<[f64; 2]>>(bytes)?, None)?,
        };
        self.run = runs;
        self.set_forces(w);
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
