//! The excavation fix: a stage's `excavate` removes the particles inside the opening, records the opening and the
//! particles that form its surface (the [`Tunnel`]), and releases the removed particles' forces on the rock over
//! `release_cycles` cycles (`release.rs`); the tunnel-wall convergence and the damage zone are measured from the
//! record. The engine knows no tunnel: it deletes particles; this fix says which and keeps what it did.

use crate::app::release::ReleaseState;
use crate::dem::fix::{Fix, FixCtx};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::{Deleted, World};
use anyhow::Result;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcavateSpec {
    pub center: Vec<f64>,
    pub radius: f64,
    /// Excavation by relaxation: the removed particles' forces on the rock released linearly over this many
    /// cycles (0: all at once). See `crate::app::release`.
    #[serde(default)]
    pub release_cycles: u64,
    /// The damage zone's radial bound, in R0: cracks farther from the centre are not part of it (the study's
    /// damage figures span about 3 R0).
    #[serde(default = "default_zone_radius")]
    pub zone_radius: f64,
}
fn default_zone_radius() -> f64 {
    3.0
}

/// A circular opening (2D) or a cylinder along z (3D) and the particles that form its surface.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Tunnel {
    pub center: [f64; 2],
    pub r0: f64,
    /// Cycle of the excavation (cracks from then on form the damage zone).
    pub cycle: u64,
    pub removed: usize,
    /// Surface particles: those the excavation circle cuts (centre outside, body overlapping the circle),
    /// followed by id; with their initial distance from the centre.
    pub surface_ids: Vec<u32>,
    pub surface_d0: Vec<f64>,
}

/// Excavate: delete the particles whose centres lie inside the circle (in the x–y plane) and record the opening
/// and its surface particles.
pub fn excavate<D: Dim>(w: &mut World<D>, center: [f64; 2], r0: f64) -> (Deleted, Tunnel) {
    let remove = w.inside(center, r0);
    let deleted = w.delete(&remove);
    let (mut ids, mut d0) = (vec![], vec![]);
    for a in 0..w.particles.len() {
        let d = w.plane_distance(a, center);
        if d - w.particles.radius[a] < r0 {
            ids.push(w.particles.id[a]);
            d0.push(d);
        }
    }
    let tunnel = Tunnel {
        center,
        r0,
        cycle: w.cycle,
        removed: deleted.particles,
        surface_ids: ids,
        surface_d0: d0,
    };
    (deleted, tunnel)
}

impl Tunnel {
    /// Each surface particle's inward radial displacement since the excavation, (id, m), for those still there.
    fn surface_displacements<D: Dim>(&self, w: &World<D>) -> Vec<(u32, f64)> {
        self.surface_ids
            .iter()
            .zip(&self.surface_d0)
            .filter_map(|(id, d0)| {
                let a = w.particles.index_of(*id)?;
                Some((*id, d0 - w.plane_distance(a, self.center)))
            })
            .collect()
    }

    /// Tunnel-wall convergence as a distribution over the surface particles (`measure::convergence`).
    pub fn convergence_stats<D: Dim>(&self, w: &World<D>) -> Option<crate::app::measure::Convergence> {
        crate::app::measure::convergence(&self.surface_displacements(w))
    }

    /// Tunnel-wall convergence: mean inward radial displacement of the surface particles since excavation (m).
    pub fn convergence<D: Dim>(&self, w: &World<D>) -> Option<f64> {
        let d = self.surface_displacements(w);
        (!d.is_empty()).then(|| d.iter().map(|x| x.1).sum::<f64>() / d.len() as f64)
    }

    /// The damage zone of the cracks since excavation, bounded at `zone_radius_ratio` R0; cracks are linked into
    /// the connected zone at twice the largest diameter, and the boundary layer is five largest diameters wide
    /// along the box walls (where a wall's packing differs from the bulk: ordering near a flat wall decays over
    /// about five particle diameters).
    pub fn damage_zone<D: Dim>(&self, w: &World<D>, zone_radius_ratio: f64) -> crate::app::measure::DamageZone {
        let d_max = 2.0 * w.particles.radius.iter().copied().fold(0.0, f64::max);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for wall in &w.walls {
            if let Some((axis, is_max)) = wall.box_side.filter(|b| b.0 < 2) {
                if is_max {
                    hi[axis] = wall.point.get(axis);
                } else {
                    lo[axis] = wall.point.get(axis);
                }
            }
        }
        let bounds = (lo.iter().chain(&hi).all(|v| v.is_finite())).then_some((lo, hi, 5.0 * d_max));
        let spec = crate::app::measure::ZoneSpec {
            radius_ratio: zone_radius_ratio,
            link: 2.0 * d_max,
            bounds,
        };
        let cracks: Vec<(f64, f64, bool)> = w
            .cracks
            .iter()
            .filter(|c| c.cycle >= self.cycle)
            .map(|c| (c.pos.get(0), c.pos.get(1), c.tensile))
            .collect();
        crate::app::measure::damage_zone(&cracks, (self.center[0], self.center[1]), self.r0, &spec)
    }
}

/// What the excavation did: the opening, the bonds it cut and the release of the removed particles' forces.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ExcavationState {
    /// Intact bonds between an excavated and a kept particle, removed with the particles (neither broken nor
    /// counted in the damage).
    pub bonds_cut: u64,
    pub release: ReleaseState,
    /// The opening, once excavated.
    pub tunnel: Option<Tunnel>,
}

/// The excavation fix: the stages' `excavate` tables by stage index, and what they did.
pub struct Excavation {
    specs: Vec<(usize, ExcavateSpec)>,
    pub state: ExcavationState,
}

impl Excavation {
    pub const NAME: &'static str = "excavation";

    /// The fix of the stages' `excavate` tables, by stage index (every run has one: its time-series column, the
    /// tunnel-wall convergence, is empty until a stage excavates).
    pub fn new(specs: Vec<(usize, ExcavateSpec)>) -> Self {
        Self {
            specs,
            state: ExcavationState::default(),
        }
    }

    pub fn tunnel(&self) -> Option<&Tunnel> {
        self.state.tunnel.as_ref()
    }

    fn set_forces<D: Dim>(&self, w: &mut World<D>) {
        let f = self.state.release.forces_now(w);
        w.external.set(Self::NAME, f);
    }
}

impl<D: Dim> Fix<D> for Excavation {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn start_stage(&mut self, ctx: &mut FixCtx<D>) -> Result<()> {
        let Some((_, x)) = self.specs.iter().find(|s| s.0 == ctx.stage.index) else {
            return Ok(());
        };
        let w = &mut *ctx.world;
        let stage = ctx.stage.name;
        let c = [x.center[0], x.center[1]];
        // the forces to release are those of the particles about to go, evaluated before they do
        let forces = if x.release_cycles > 0 {
            w.forces_of_removed(&w.inside(c, x.radius))
        } else {
            vec![]
        };
        let (gone, tunnel) = excavate(w, c, x.radius);
        (ctx.log)(format!(
            "stage {stage}: excavated {} particles inside R0 = {:e} m at {:?} ({} bonds cut with them, not counted \
             as damage); {} surface particles",
            gone.particles,
            x.radius,
            x.center,
            gone.bonds_cut,
            tunnel.surface_ids.len()
        ));
        self.state.bonds_cut = gone.bonds_cut as u64;
        self.state.tunnel = Some(tunnel);
        self.state.release = ReleaseState::begin::<D>(&forces, w.cycle, x.release_cycles);
        self.set_forces(w);
        if x.release_cycles > 0 {
            (ctx.log)(format!(
                "stage {stage}: the removed particles' forces on {} particles (Σ|F| = {:.4e} N/m) released over {} \
                 cycles",
                forces.len(),
                self.state.release.total_force(),
                x.release_cycles
            ));
        }
        Ok(())
    }

    fn pre_cycle(&mut self, ctx: &mut FixCtx<D>) -> Result<()> {
        if self.state.release.step(ctx.world) {
            self.set_forces(ctx.world);
        }
        Ok(())
    }

    fn columns(&self) -> Vec<String> {
        vec!["tunnel_convergence_m".into()]
    }

    fn row(&self, w: &World<D>) -> Vec<String> {
        let c = self.tunnel().and_then(|t| t.convergence(w));
        vec![c.map(|c| format!("{c:.9e}")).unwrap_or_default()]
    }

    fn write_restart(&self) -> Result<Vec<u8>> {
        Ok(bincode::serialize(&self.state)?)
    }

    fn read_restart(&mut self, bytes: &[u8], w: &mut World<D>) -> Result<()> {
        self.state = bincode::deserialize(bytes)?;
        self.set_forces(w);
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
