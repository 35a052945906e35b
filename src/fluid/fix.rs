//! The seepage coupling as a fix of the engine (`dem::fix`): it starts at its stage, exchanges before every
//! n_cycle-th cycle (fluid first, the study's order, then the particles run n_cycle cycles with its forces), keeps
//! the monitor heads' drop, and writes its columns, its VTK frames and its checkpoint section.

use super::build::build;
use super::interval::{header, maybe_exchange, row, FluidRun, FluidState};
use super::monitor::DropTracker;
use super::spec::FluidSpec;
use super::vtk::{particle_force_field, write_vtk};
use crate::dem::fix::{Fix, FixCtx};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use anyhow::{Context, Result};
use coupling::mesh::Vec2;
use serde::{Deserialize, Serialize};

/// What the fluid fix keeps in its checkpoint section.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FluidSection {
    pub state: FluidState,
    /// What the seepage solver's kept factorisation was built from (K per cell, Δt): a resume rebuilds it, so
    /// the solves after it are the same to the bit. This and `particle_force` are taken from the coupler when
    /// the section is written, not kept beside it.
    pub factor: Option<(Vec<f64>, Option<f64>)>,
    /// The monitor-head drop, per monitor point.
    pub monitors: Vec<DropTracker>,
    /// The last exchange's force on each particle, with the particles' ids (N per metre).
    pub particle_force: Option<(Vec<u32>, Vec<[f64; 2]>)>,
}

/// The seepage-coupling fix: the `[fluid]` table, the coupler once the coupling has started, and its record.
pub struct FluidCoupling {
    spec: FluidSpec,
    drop_fraction: f64,
    pub run: Option<FluidRun>,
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

    /// The particles' forces of the last exchange by index, matched by id (particles removed since have none).
    fn set_forces<D: Dim>(&self, w: &mut World<D>) {
        let Some((ids, forces)) = self.run.as_ref().and_then(|r| r.particle_force.as_ref()) else {
            return;
        };
        let f = ids
            .iter()
            .zip(forces)
            .filter_map(|(id, f)| {
                let a = w.particles.index_of(*id)?;
                Some((a as u32, D::V::from_slice(&[f.x, f.y])))
            })
            .collect();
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
        self.run = Some(build(&self.spec, ctx.world, st)?);
        let spec = &self.spec;
        (ctx.log)(format!(
            "stage {}: seepage coupling starts ({}, {:?}, Δt_CFD = {} cycles × Δt_DEM × time_scale {})",
            ctx.stage.name, spec.backend, spec.mode, spec.n_cycle, spec.time_scale
        ));
        Ok(())
    }

    /// Fluid first (the study's order), then the particles run n_cycle cycles with its forces.
    fn pre_cycle(&mut self, ctx: &mut FixCtx<D>) -> Result<()> {
        let Some(run) = self.run.as_mut() else {
            return Ok(());
        };
        self.t0 = Some(std::time::Instant::now());
        let sec = &mut self.section;
        let Some(forces) = maybe_exchange(&self.spec, run, &mut sec.state, ctx.world)? else {
            return Ok(());
        };
        ctx.world.external.set(Self::NAME, forces);
        if let Some(ex) = &run.last {
            let m = &mut sec.monitors;
            m.resize(ex.monitor_heads.len(), Default::default());
            for (t, h) in m.iter_mut().zip(&ex.monitor_heads) {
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
        header(&self.spec)
    }

    fn row(&self, _w: &World<D>) -> Vec<String> {
        row(&self.spec, &self.section.state)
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
        self.run
            .as_ref()
            .map(|r| particle_force_field(r, w))
            .unwrap_or_default()
    }

    fn write_frames(&self, w: &World<D>, dir: &std::path::Path) -> Result<()> {
        match &self.run {
            Some(run) => write_vtk(run, w.cycle, dir),
            None => Ok(()),
        }
    }

    fn write_restart(&self) -> Result<Vec<u8>> {
        // the solver's kept factorisation and the last forces are the coupler's own: taken from it when saved
        let mut sec = self.section.clone();
        if let Some(run) = &self.run {
            sec.factor = run.coupler.backend.kept_factor();
            sec.particle_force = run
                .particle_force
                .as_ref()
                .map(|(ids, f)| (ids.clone(), f.iter().map(|v| [v.x, v.y]).collect()));
        }
        Ok(bincode::serialize(&sec)?)
    }

    /// The coupler is rebuilt from the saved head (and its kept factorisation, so the solves are the same to the
    /// bit), the particles' forces from the last exchange's.
    fn read_restart(&mut self, bytes: &[u8], w: &mut World<D>) -> Result<()> {
        self.section = bincode::deserialize(bytes)?;
        if self.section.state.started {
            let mut run = build(&self.spec, w, &self.section.state)?;
            if let Some((k, dt)) = &self.section.factor {
                run.coupler
                    .backend
                    .restore_kept_factor(k, *dt)
                    .context("rebuilding the seepage solver's factorisation from the checkpoint")?;
            }
            run.particle_force = self
                .section
                .particle_force
                .take()
                .map(|(ids, f)| (ids, f.iter().map(|v| Vec2::new(v[0], v[1])).collect()));
            self.run = Some(run);
        }
        self.set_forces(w);
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
