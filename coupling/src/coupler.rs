//! The coupler: one exchange per coupling interval, in the study's order (fluid first, then particles):
//! map particles to cells, permeability per cell, solve the seepage over Δt_CFD on the chosen backend, and return
//! one force per particle for the DEM's next N_cycle cycles.

use crate::darcy::{BoundaryCondition, DarcySolver};
use crate::exchange::{
    darcy_momentum_exchange, map_particles_with, momentum_exchange, particle_forces_with, CellFields, ExchangeMesh,
    ForceInputs, ForceModel, Locator, MapState, ParticleView, VoidFraction,
};
use crate::mesh::{FvMesh, FvVector, Mesh, Vec2};
use crate::permeability::{Fluid, KozenyCarman};
use crate::CouplingError;
use serde::{Deserialize, Serialize};

/// A seepage solver the coupler can drive (the embedded one here; OpenFOAM's come behind the same trait).
pub trait SeepageBackend<M: FvMesh = Mesh> {
    fn name(&self) -> &'static str;
    fn mesh(&self) -> &M;
    fn set_conductivity(&mut self, k: &[f64]) -> Result<(), CouplingError>;
    fn set_head(&mut self, h: &[f64]) -> Result<(), CouplingError>;
    /// Change one patch's condition for the next solve (a head that varies in time). The same kind of
    /// condition keeps a kept factorisation: a head's value is on the right-hand side only.
    fn set_boundary(&mut self, patch: &str, bc: BoundaryCondition) -> Result<(), CouplingError>;
    /// A volumetric source per cell (1/s); backends that cannot take one say so.
    fn set_source(&mut self, q: &[f64]) -> Result<(), CouplingError>;
    /// Advance by `dt` (transient) or solve to steady state (`None`).
    fn solve(&mut self, dt: Option<f64>) -> Result<(), CouplingError>;
    fn head(&self) -> Vec<f64>;
    fn gradient(&self) -> Vec<M::V>;
    fn darcy_velocity(&self) -> Vec<M::V>;
    fn patch_outflow(&self, patch: &str) -> Result<f64, CouplingError>;
    /// What the backend's kept matrix factorisation was built from (conductivity, Δt; None steady), for a
    /// checkpoint: a resumed run rebuilds it ([`SeepageBackend::restore_kept_factor`]) and repeats the solves bit
    /// for bit. None: the backend keeps none (or none yet).
    fn kept_factor(&self) -> Option<(Vec<f64>, Option<f64>)> {
        None
    }
    /// Rebuild the kept factorisation from what [`SeepageBackend::kept_factor`] returned.
    fn restore_kept_factor(&mut self, _k: &[f64], _dt: Option<f64>) -> Result<(), CouplingError> {
        Ok(())
    }
    /// The outflow of every patch, in mesh order (backends that can do it in one pass override this).
    fn patch_outflows(&self) -> Result<Vec<(String, f64)>, CouplingError> {
        let m = self.mesh();
        (0..m.n_patches())
            .map(|p| Ok((m.patch_name(p).to_string(), self.patch_outflow(m.patch_name(p))?)))
            .collect()
    }
}

/// The embedded finite-volume Darcy solver as a backend.
pub struct Embedded<M: FvMesh = Mesh>(pub DarcySolver<M>);

impl<M: FvMesh> SeepageBackend<M> for Embedded<M> {
    fn name(&self) -> &'static str {
        "embedded"
    }
    fn mesh(&self) -> &M {
        self.0.mesh()
    }
    fn set_conductivity(&mut self, k: &[f64]) -> Result<(), CouplingError> {
        self.0.set_conductivity(k)
    }
    fn set_head(&mut self, h: &[f64]) -> Result<(), CouplingError> {
        self.0.set_head(h)
    }
    fn set_boundary(&mut self, patch: &str, bc: BoundaryCondition) -> Result<(), CouplingError> {
        self.0.set_boundary(patch, bc)
    }
    fn set_source(&mut self, q: &[f64]) -> Result<(), CouplingError> {
        self.0.set_source(q)
    }
    fn solve(&mut self, dt: Option<f64>) -> Result<(), CouplingError> {
        match dt {
            Some(dt) => self.0.step(dt).map(|_| ()),
            None => self.0.solve_steady().map(|_| ()),
        }
    }
    fn head(&self) -> Vec<f64> {
        self.0.head().to_vec()
    }
    fn gradient(&self) -> Vec<M::V> {
        self.0.gradient().to_vec()
    }
    fn darcy_velocity(&self) -> Vec<M::V> {
        self.0.darcy_velocity()
    }
    fn patch_outflow(&self, patch: &str) -> Result<f64, CouplingError> {
        self.0.patch_outflow(patch)
    }
    fn kept_factor(&self) -> Option<(Vec<f64>, Option<f64>)> {
        let (k, dt) = self.0.factor_origin();
        (!k.is_empty()).then(|| (k.to_vec(), dt))
    }
    fn restore_kept_factor(&mut self, k: &[f64], dt: Option<f64>) -> Result<(), CouplingError> {
        self.0.restore_factor(k, dt)
    }
    fn patch_outflows(&self) -> Result<Vec<(String, f64)>, CouplingError> {
        Ok(self.0.patch_outflows())
    }
}

/// Steady: the seepage is solved to steady state every interval; transient: S_s ∂h/∂t = ∇·(K∇h) over Δt_CFD.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    Steady,
    Transient,
}

/// Everything one exchange needs besides the particles.
#[derive(Clone, Debug)]
pub struct Settings {
    pub void_fraction: VoidFraction,
    pub force: ForceModel,
    pub permeability: KozenyCarman,
    pub fluid: Fluid,
    pub mode: Mode,
    /// Add the skeleton's volume change as a source, q = −∂ε/∂t per cell (transient mode): a compacting
    /// skeleton expels water, a dilating one draws it in.
    pub porosity_source: bool,
}

/// What one exchange reports.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Exchange {
    /// Cells whose porosity the clamp changed.
    pub clamped: usize,
    /// Head at each monitor point (m), None outside the mesh.
    pub monitor_heads: Vec<Option<f64>>,
    /// Outflow through each patch (m³/s per metre of thickness).
    pub outflow: Vec<(String, f64)>,
    /// Sum of the particle forces (N per metre of thickness in the plane, N in 3D), one entry per component.
    pub total_force: Vec<f64>,
    /// Sum of the particle forces' magnitudes (N per metre): the scale of the force field, against which the
    /// summed force (a residual of opposing forces, small on a nearly symmetric problem) is read.
    pub force_magnitude: f64,
    /// Wall-clock seconds of this exchange's parts: particles → cells (porosity, damage, K), the seepage solve,
    /// cells → particles (forces, monitors, patch flows).
    pub seconds: ExchangeSeconds,
}

/// Where an exchange's time went (wall-clock seconds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ExchangeSeconds {
    pub map: f64,
    pub solve: f64,
    pub forces: f64,
}

impl std::ops::AddAssign for ExchangeSeconds {
    fn add_assign(&mut self, o: ExchangeSeconds) {
        self.map += o.map;
        self.solve += o.solve;
        self.forces += o.forces;
    }
}

/// The coupling of one seepage backend to the particles, on a plane [`Mesh`] (the default) or a 3D
/// [`Mesh3`](crate::mesh::Mesh3): one source for both.
pub struct Coupler<M: ExchangeMesh = Mesh> {
    pub backend: Box<dyn SeepageBackend<M> + Send>,
    pub settings: Settings,
    locator: Locator<M>,
    pub fields: CellFields<M::V>,
    pub conductivity: Vec<f64>,
    /// CFDEM's momentum-exchange field `Ksl` (kg/(m³·s)) of the last exchange: the particles' drag coefficients
    /// per unit bulk volume ([`momentum_exchange`]) under a drag law; under the seepage force, Darcy's μ ε / k
    /// from the cell's conductivity (k = K μ/(ρ g)), the coefficient the seepage force amounts to.
    pub ksl: Vec<f64>,
    pub monitors: Vec<M::V>,
    circle_areas: Option<Vec<f64>>,
    /// Porosity of the previous exchange (for ∂ε/∂t).
    pub prev_porosity: Vec<f64>,
    /// What the mapping keeps between exchanges (the circle lists, each particle's cell and parts).
    pub map_state: MapState,
    /// Each particle's cell at the last exchange (where its force was interpolated).
    pub particle_cells: Vec<u32>,
}

impl<M: ExchangeMesh + 'static> Coupler<M> {
    pub fn new(backend: Box<dyn SeepageBackend<M> + Send>, settings: Settings, monitors: Vec<M::V>) -> Self {
        let locator = Locator::new(backend.mesh());
        let circle_areas = match settings.void_fraction {
            VoidFraction::Circle { radius } => backend.mesh().circle_areas(radius),
            _ => None,
        };
        Coupler {
            prev_porosity: vec![],
            map_state: MapState::default(),
            particle_cells: vec![],
            ksl: vec![],
            circle_areas,
            backend,
            settings,
            locator,
            fields: CellFields::default(),
            conductivity: vec![],
            monitors,
        }
    }

    /// The embedded backend on `mesh` with head boundary conditions per patch and the given schemes.
    pub fn embedded(
        mesh: M,
        bcs: &[(String, BoundaryCondition)],
        storage: f64,
        initial_head: f64,
        settings: Settings,
        monitors: Vec<M::V>,
        options: crate::darcy::DarcyOptions,
    ) -> Result<Self, CouplingError> {
        let n = mesh.n_cells();
        let mut solver = DarcySolver::new(mesh, bcs, options)?;
        solver.set_storage(&vec![storage; n])?;
        solver.set_head(&vec![initial_head; n])?;
        Ok(Coupler::new(Box::new(Embedded(solver)), settings, monitors))
    }

    /// Head at a point: the containing cell's value plus its gradient times the offset from the centre.
    pub fn head_at(&self, head: &[f64], grad: &[M::V], p: M::V) -> Option<f64> {
        let c = self.locator.locate(p)?;
        let m = self.backend.mesh();
        Some(head[c] + grad[c].dot(&(p - m.cell_centre(c))))
    }

    /// One coupling interval: fields, permeability, seepage over `dt_cfd` (fluid seconds), forces.
    pub fn exchange(
        &mut self,
        view: ParticleView<'_, M::V>,
        dt_cfd: f64,
    ) -> Result<(Vec<M::V>, Exchange), CouplingError> {
        let t0 = std::time::Instant::now();
        let mesh = self.backend.mesh();
        self.fields = map_particles_with(
            mesh,
            &self.locator,
            &self.settings.void_fraction,
            view,
            self.circle_areas.as_deref(),
            &mut self.map_state,
        )?;
        let (k, clamped) = self.settings.permeability.conductivity_field(
            &self.fields.porosity,
            &self.fields.damage,
            &self.settings.fluid,
        )?;
        self.backend.set_conductivity(&k)?;
        self.conductivity = k;
        let dt = match self.settings.mode {
            Mode::Steady => None,
            Mode::Transient => Some(dt_cfd),
        };
        if self.settings.porosity_source && self.settings.mode == Mode::Transient {
            let q: Vec<f64> = if self.prev_porosity.len() == self.fields.porosity.len() && dt_cfd > 0.0 {
                self.fields
                    .porosity
                    .iter()
                    .zip(&self.prev_porosity)
                    .map(|(e, e0)| -(e - e0) / dt_cfd)
                    .collect()
            } else {
                vec![0.0; self.fields.porosity.len()]
            };
            self.backend.set_source(&q)?;
        }
        self.prev_porosity.clone_from(&self.fields.porosity);
        let t1 = std::time::Instant::now();
        // at the very start of a transient coupling no fluid time has passed: nothing to advance
        if dt != Some(0.0) {
            self.backend.solve(dt)?;
        }
        let t2 = std::time::Instant::now();
        let head = self.backend.head();
        let grad = self.backend.gradient();
        let q = self.backend.darcy_velocity();
        let kc = &self.settings.permeability;
        let inputs = ForceInputs {
            rho: self.settings.fluid.density,
            mu: self.settings.fluid.viscosity,
            g: self.settings.fluid.gravity,
            grad_h: &grad,
            darcy: &q,
            porosity: &self.fields.porosity,
            eps_min: kc.eps_min,
            eps_max: kc.eps_max,
        };
        let with_coefficients = particle_forces_with(
            self.backend.mesh(),
            &self.locator,
            &self.settings.force,
            view,
            inputs,
            &mut self.particle_cells,
        );
        let (forces, coefficients): (Vec<M::V>, Vec<f64>) = with_coefficients.into_iter().unzip();
        self.ksl = match self.settings.force {
            ForceModel::Seepage => darcy_momentum_exchange(
                &self.fields.porosity,
                &self.conductivity,
                self.settings.fluid.density * self.settings.fluid.gravity,
            ),
            _ => momentum_exchange(self.backend.mesh(), &self.map_state, &coefficients),
        };
        let total = forces.iter().fold(M::V::zeros(), |a, &f| a + f);
        let mut report = Exchange {
            clamped,
            monitor_heads: self.monitors.iter().map(|&p| self.head_at(&head, &grad, p)).collect(),
            outflow: self.backend.patch_outflows()?,
            total_force: (0..<M::V as FvVector>::DIM).map(|i| total.get(i)).collect(),
            force_magnitude: forces.iter().map(|f| f.norm()).sum(),
            seconds: ExchangeSeconds::default(),
        };
        report.seconds = ExchangeSeconds {
            map: (t1 - t0).as_secs_f64(),
            solve: (t2 - t1).as_secs_f64(),
            forces: t2.elapsed().as_secs_f64(),
        };
        Ok((forces, report))
    }
}

/// A copy of `mesh` moved by `d` (builders centre their meshes on the origin).
pub fn translated(mut mesh: Mesh, d: Vec2) -> Mesh {
    for p in &mut mesh.points {
        *p += d;
    }
    for c in &mut mesh.cell_centres {
        *c += d;
    }
    for f in &mut mesh.faces {
        f.centre += d;
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{square_with_tunnel, RingPlacement};

    /// With no particles the coupler is a plain seepage solve: Thiem-like drawdown to the tunnel, heads between
    /// the boundary values, inflow equal to the outflow through the outer sides.
    #[test]
    fn an_empty_domain_drains_to_the_tunnel() {
        let mesh = translated(
            square_with_tunnel(0.05, 0.01, 16, 64, RingPlacement::FaceCentresOnCircle).unwrap(),
            Vec2::new(0.05, 0.05),
        );
        let bcs: Vec<(String, BoundaryCondition)> = [
            ("left", 25.0),
            ("right", 25.0),
            ("top", 25.0),
            ("bottom", 25.0),
            ("tunnel", 0.0),
        ]
        .iter()
        .map(|(n, h)| (n.to_string(), BoundaryCondition::FixedHead(*h)))
        .collect();
        let settings = Settings {
            void_fraction: VoidFraction::Circle { radius: 0.004 },
            force: ForceModel::Seepage,
            permeability: KozenyCarman::new(4e-4),
            fluid: Fluid::default(),
            mode: Mode::Steady,
            porosity_source: false,
        };
        let mut c = Coupler::embedded(
            mesh,
            &bcs,
            1e-4,
            0.0,
            settings,
            vec![Vec2::new(0.03, 0.05)],
            Default::default(),
        )
        .unwrap();
        let none: [Vec2; 0] = [];
        let view = ParticleView {
            pos: &none,
            radius: &[],
            vel: &none,
            bonds0: &[],
            bonds: &[],
        };
        let (f, r) = c.exchange(view, 1.0).unwrap();
        assert!(f.is_empty());
        // ε = 1 everywhere → clamped to eps_max in every cell
        assert_eq!(r.clamped, c.fields.porosity.len());
        let h = r.monitor_heads[0].unwrap();
        // one radius from the wall of a tunnel in a square: Thiem with Re = 1.0787a gives
        // 25 ln(2)/ln(1.0787·0.05/0.01) = 10.3 m (to the mesh's error, a few mm)
        let want = 25.0 * 2f64.ln() / (1.0787 * 0.05 / 0.01f64).ln();
        assert!((h - want).abs() < 0.05, "{h} vs {want}");
        let inflow: f64 = r.outflow.iter().filter(|(n, _)| n == "tunnel").map(|(_, q)| *q).sum();
        let outer: f64 = r.outflow.iter().filter(|(n, _)| n != "tunnel").map(|(_, q)| *q).sum();
        assert!(
            inflow > 0.0 && (inflow + outer).abs() < 1e-9 * inflow,
            "{inflow} {outer}"
        );
    }

    /// q = −∂ε/∂t: when the particles shrink between two exchanges (ε rises), the water drawn into the pores
    /// comes in through the one open patch: its inflow equals Σ Δε·V/Δt (storage made negligible).
    #[test]
    fn porosity_source_balances_the_patch_flow() {
        use crate::exchange::ForceModel;
        use crate::mesh::rectangle;
        let mesh = rectangle(0.02, 0.02, 10, 10).unwrap();
        let vol: Vec<f64> = mesh.cell_volumes.clone();
        let bcs: Vec<(String, BoundaryCondition)> = vec![
            ("left".into(), BoundaryCondition::NoFlux),
            ("top".into(), BoundaryCondition::NoFlux),
            ("bottom".into(), BoundaryCondition::NoFlux),
            ("right".into(), BoundaryCondition::FixedHead(0.0)),
        ];
        let settings = Settings {
            void_fraction: VoidFraction::Divided { points: None },
            force: ForceModel::Seepage,
            permeability: KozenyCarman::new(1e-3),
            fluid: Fluid::default(),
            mode: Mode::Transient,
            porosity_source: true,
        };
        let mut c = Coupler::embedded(mesh, &bcs, 1e-12, 0.0, settings, vec![], Default::default()).unwrap();
        let mut pos = vec![];
        for i in 0..20 {
            for j in 0..20 {
                pos.push(Vec2::new((i as f64 + 0.5) * 1e-3, (j as f64 + 0.5) * 1e-3));
            }
        }
        let vel = vec![Vec2::zeros(); pos.len()];
        let b = vec![0u32; pos.len()];
        let mut eps = vec![];
        for r in [0.45e-3, 0.40e-3] {
            let rad = vec![r; pos.len()];
            let view = ParticleView {
                pos: &pos,
                radius: &rad,
                vel: &vel,
                bonds0: &b,
                bonds: &b,
            };
            let (_, ex) = c.exchange(view, 0.5).unwrap();
            eps.push(c.fields.porosity.clone());
            if eps.len() == 2 {
                let drawn: f64 = (0..vol.len()).map(|k| (eps[1][k] - eps[0][k]) * vol[k]).sum::<f64>() / 0.5;
                let right = ex.outflow.iter().find(|(n, _)| n == "right").unwrap().1;
                assert!(drawn > 0.0);
                assert!(
                    ((-right - drawn) / drawn).abs() < 1e-6,
                    "inflow {} vs Σ Δε V/Δt {drawn}",
                    -right
                );
            }
        }
    }
}
