//! The Ergun packed bed (issue 17 item 5), as CFDEMcoupling's `ErgunTestMPI` tutorial does it: a settled bed of
//! spheres in a square column, fluid driven up through it at a set superficial velocity U, the pressure drop over
//! the bed against the Ergun equation over a range of velocities below fluidisation.
//!
//! The reading (each choice with its source):
//! * The fluid side is the unresolved volume-averaged momentum balance of a fixed bed at steady state with the
//!   fluid's own viscous and inertial terms dropped (they are small against the drag in a packed bed; CFDEM's
//!   model A): −ε∇p = Ksl (u_f − u_s) with the particles at rest and u_f = U/ε, so −∇p = Ksl U/ε² — Darcy's law
//!   with the permeability k = μ ε²/Ksl. `Ksl` is CFDEM's momentum-exchange field from the drag law
//!   ([`momentum_exchange`]: each particle's β V_p over the cells its volume went to), β at the particle's cell
//!   porosity and interstitial speed |U|/ε. A drag law that depends on the speed (Ergun's inertial term, Di
//!   Felice, Koch–Hill) makes k depend on the flow: the embedded Darcy solver is re-solved with the k of the
//!   last solution's velocity (Picard) until the pressure drop changes by less than 1e-12 of itself.
//! * The cell velocity is reconstructed from the solver's face discharges, u_c = Σ_f φ_f (x_f − x_c)/V_c
//!   (OpenFOAM's `fvc::reconstruct` in its simplest form; exact for a uniform flow), faces by the harmonic mean of
//!   K (flux-continuous: the drop over a column of layers is the sum of the layers' drops).
//! * The pressure drop is read between two probes on the column's axis at 20 % and 80 % of the bed's height (away
//!   from the floor and the loose top, as the tutorial's probes are), and compared with the drag law's own
//!   closed form integrated over the same length layer by layer at the layers' measured porosities (for
//!   `ergun-wen-yu`, CFDEM's `GidaspowDrag`, that closed form is Ergun's equation: [`law_gradient`]), and with
//!   Ergun's equation at the probed length's mean porosity (the tutorial's comparison).
//! * The column is one cell across and layers of about three diameters high (CFDEM's rule of thumb for cells
//!   against particles): the flow is one-dimensional, as the Ergun equation is.

use crate::darcy::{BoundaryCondition, DarcyOptions, DarcySolver, FaceConductivity};
use crate::exchange::{
    drag_beta, map_particles_with, momentum_exchange, ExchangeGeometry, ForceModel, Locator, MapState, ParticleView,
    VoidFraction,
};
use crate::mesh::{box_mesh, FvMesh, Mesh3, Vec3};
use crate::permeability::Fluid;
use crate::CouplingError;

/// Ergun's pressure gradient (Pa/m) through a bed of porosity ε of spheres of diameter d at superficial velocity u.
pub fn ergun_gradient(eps: f64, d: f64, u: f64, fluid: &Fluid) -> f64 {
    150.0 * fluid.viscosity * (1.0 - eps).powi(2) * u / (eps.powi(3) * d * d)
        + 1.75 * fluid.density * (1.0 - eps) * u * u / (eps.powi(3) * d)
}

/// A drag law's own pressure gradient (Pa/m) through a fixed bed: (1 − ε) β(ε, d, u/ε) u/ε², the momentum balance
/// −ε∇p = Ksl u/ε with Ksl = (1 − ε) β. For `ergun-wen-yu` below ε = 0.8 it is [`ergun_gradient`].
pub fn law_gradient(model: &ForceModel, eps: f64, d: f64, u: f64, fluid: &Fluid) -> f64 {
    (1.0 - eps) * drag_beta(model, eps, d, u / eps, fluid.density, fluid.viscosity) * u / (eps * eps)
}

/// The superficial velocity at which Ergun's pressure drop carries the bed's buoyant weight (1 − ε)(ρ_p − ρ_f) g
/// per unit height: the minimum fluidisation velocity (the tutorial's `Umf`).
pub fn minimum_fluidisation(eps: f64, d: f64, rho_p: f64, fluid: &Fluid) -> f64 {
    let a = 1.75 * fluid.density * (1.0 - eps) / (eps.powi(3) * d);
    let b = 150.0 * fluid.viscosity * (1.0 - eps).powi(2) / (eps.powi(3) * d * d);
    let c = -(rho_p - fluid.density) * fluid.gravity * (1.0 - eps);
    (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)
}

/// One velocity's result.
#[derive(Clone, Debug)]
pub struct ErgunPoint {
    /// Superficial velocity U (m/s).
    pub superficial: f64,
    /// The particle Reynolds number ρ U d/μ.
    pub reynolds: f64,
    /// The simulated pressure gradient between the probes (Pa/m).
    pub simulated: f64,
    /// The drag law's closed form integrated layer by layer between the probes (Pa/m).
    pub law: f64,
    /// Ergun's equation at the probed length's mean porosity (Pa/m).
    pub ergun_mean: f64,
    /// Picard iterations to 1e-12.
    pub iterations: usize,
}

/// The bed's pressure drop over a range of velocities.
#[derive(Clone, Debug)]
pub struct ErgunRun {
    pub cells: usize,
    /// Heights of the two probes (m).
    pub probes: (f64, f64),
    /// The probed length's mean porosity (layers weighted as the pressure drop weights them).
    pub porosity: f64,
    /// The porosity of each layer between the probes, bottom up.
    pub layer_porosity: Vec<f64>,
    pub points: Vec<ErgunPoint>,
}

/// The settled bed: sphere centres and radii, the column's side (the walls at 0 and `side` in x and y, the floor
/// at z = 0).
pub struct Bed<'a> {
    pub pos: &'a [Vec3],
    pub radius: &'a [f64],
    pub side: f64,
}

/// The pressure drop of `bed` under `model`'s drag with the void fraction `void`, at each superficial velocity: a
/// [`FluidisedColumn`] up to the bed's top, the particles at rest, mapped once.
pub fn pressure_drop(
    bed: &Bed<'_>,
    model: &ForceModel,
    void: &VoidFraction,
    fluid: &Fluid,
    velocities: &[f64],
) -> Result<ErgunRun, CouplingError> {
    let n = bed.pos.len();
    if n == 0 {
        return Err(CouplingError::Parameter("the Ergun bed has no particles".into()));
    }
    let d = 2.0 * bed.radius.iter().sum::<f64>() / n as f64;
    let top = (0..n).map(|k| bed.pos[k].z + bed.radius[k]).fold(0.0, f64::max);
    let mut col = FluidisedColumn::new(bed.side, top, d, model.clone(), void.clone(), *fluid)?;
    col.map(bed.pos, bed.radius)?;
    if let Some(c) = col.porosity.iter().position(|e| !(*e > 0.0 && *e < 1.0)) {
        return Err(CouplingError::Parameter(format!(
            "the Ergun bed's layer {c} has a porosity of {} (a layer outside the bed, or overfilled)",
            col.porosity[c]
        )));
    }
    let eps = col.porosity.clone();
    let mesh = &col.mesh;
    let nc = mesh.n_cells();
    // layers in z order (box_mesh numbers them so; checked)
    let z: Vec<f64> = (0..nc).map(|c| mesh.cell_centre(c).z).collect();
    if z.windows(2).any(|w| w[1] <= w[0]) {
        return Err(CouplingError::Mesh(
            "the column's layers are not numbered bottom up".into(),
        ));
    }
    let (z1, z2) = (0.2 * top, 0.8 * top);
    let i1 = z.iter().position(|&x| x >= z1).unwrap_or(0);
    let i2 = z.iter().rposition(|&x| x <= z2).unwrap_or(nc - 1);
    if i2 <= i1 {
        return Err(CouplingError::Parameter(
            "the Ergun bed is too shallow for two probe layers".into(),
        ));
    }
    // the trapezoid weights of the layers between the probes' cell centres: the series sum of the two-point fluxes
    let weight = |i: usize| if i == i1 || i == i2 { 0.5 } else { 1.0 };
    let length = z[i2] - z[i1];
    let dz = top / nc as f64;
    let porosity = (i1..=i2).map(|i| weight(i) * eps[i]).sum::<f64>() * dz / length;
    let rho_g = fluid.density * fluid.gravity;
    let mut points = vec![];
    for &u in velocities {
        col.solve(bed.radius, u)?;
        let h = col.solver.head();
        let law = (i1..=i2)
            .map(|i| weight(i) * law_gradient(model, eps[i], d, u, fluid))
            .sum::<f64>()
            * dz
            / length;
        points.push(ErgunPoint {
            superficial: u,
            reynolds: fluid.density * u * d / fluid.viscosity,
            simulated: rho_g * (h[i1] - h[i2]) / length,
            law,
            ergun_mean: ergun_gradient(porosity, d, u, fluid),
            iterations: col.iterations,
        });
    }
    Ok(ErgunRun {
        cells: nc,
        probes: (z[i1], z[i2]),
        porosity,
        layer_porosity: eps[i1..=i2].to_vec(),
        points,
    })
}

/// The square column of the module docs, one cell across: [`FluidisedColumn::map`] maps the particles,
/// [`FluidisedColumn::solve`] solves the fixed-bed balance at superficial velocity U (Picard, from the last solve's
/// speeds, until the column's drop changes by less than 1e-12 of itself) and [`FluidisedColumn::forces`] gives each
/// particle the fluid's force: the seepage force of the dynamic pressure gradient, −V_p ∇p_d/(1 − ε) (its sum over a
/// layer is the layer's drop times the column's section), and the buoyancy ρ_f g V_p upwards (the hydrostatic part
/// of the pressure). [`FluidisedColumn::exchange`] does the three, for a coupled run (the bed's lift-off), in a
/// column with room above the bed. Cells without particles (the freeboard) have no drag: their permeability is
/// capped at 1e4 times the bed's largest, so their drop is negligible.
pub struct FluidisedColumn {
    mesh: Mesh3,
    locator: Locator<Mesh3>,
    solver: DarcySolver<Mesh3>,
    state: MapState,
    /// Interstitial speed per cell of the last solve.
    speed: Vec<f64>,
    /// Hydraulic conductivity per cell of the last solve.
    k: Vec<f64>,
    /// Porosity per cell of the last mapping, as mapped and as the drag reads it (clamped to [0.05, 1]).
    pub porosity: Vec<f64>,
    eps: Vec<f64>,
    /// The particles at rest, without bonds, as the mapping views them.
    zeros: Vec<Vec3>,
    no_bonds: Vec<u32>,
    pub model: ForceModel,
    pub void: VoidFraction,
    pub fluid: Fluid,
    /// The last solve's pressure drop over the whole column (Pa) and Picard iterations.
    pub drop: f64,
    pub iterations: usize,
}

impl FluidisedColumn {
    /// A column of `side` × `side` × `height`, layers of about three diameters `d`; `model` a drag law.
    pub fn new(
        side: f64,
        height: f64,
        d: f64,
        model: ForceModel,
        void: VoidFraction,
        fluid: Fluid,
    ) -> Result<Self, CouplingError> {
        if matches!(model, ForceModel::Seepage) {
            return Err(CouplingError::Parameter(
                "the Ergun bed needs a drag law (ergun-wen-yu, koch-hill, di-felice), not the seepage force".into(),
            ));
        }
        let layers = ((height / (3.0 * d)).round() as usize).max(5);
        let mesh = box_mesh(side, side, height, 1, 1, layers)?;
        let bcs = [
            ("back", BoundaryCondition::FixedFlux(0.0)),
            ("front", BoundaryCondition::FixedHead(0.0)),
            ("left", BoundaryCondition::NoFlux),
            ("right", BoundaryCondition::NoFlux),
            ("top", BoundaryCondition::NoFlux),
            ("bottom", BoundaryCondition::NoFlux),
        ];
        let options = DarcyOptions {
            face_conductivity: FaceConductivity::Harmonic,
            refactor_tolerance: 0.0,
            ..Default::default()
        };
        let solver = DarcySolver::new(mesh.clone(), &bcs, options)?;
        Ok(FluidisedColumn {
            locator: Locator::new(&mesh),
            speed: vec![],
            k: vec![],
            porosity: vec![],
            eps: vec![],
            zeros: vec![],
            no_bonds: vec![],
            mesh,
            solver,
            state: MapState::default(),
            model,
            void,
            fluid,
            drop: 0.0,
            iterations: 0,
        })
    }

    /// Maps the particles (at rest) onto the column's layers.
    pub fn map(&mut self, pos: &[Vec3], radius: &[f64]) -> Result<(), CouplingError> {
        let n = pos.len();
        self.zeros.resize(n, Vec3::zeros());
        self.no_bonds.resize(n, 0);
        let view = ParticleView {
            pos,
            radius,
            vel: &self.zeros,
            bonds0: &self.no_bonds,
            bonds: &self.no_bonds,
        };
        let cells = map_particles_with(&self.mesh, &self.locator, &self.void, view, None, &mut self.state)?;
        self.porosity = cells.porosity;
        self.eps = self.porosity.iter().map(|e| e.clamp(0.05, 1.0)).collect();
        Ok(())
    }

    /// Solves the column at superficial velocity `u` for the particles of the last [`FluidisedColumn::map`].
    pub fn solve(&mut self, radius: &[f64], u: f64) -> Result<(), CouplingError> {
        let (mesh, eps) = (&self.mesh, &self.eps);
        let nc = mesh.n_cells();
        if self.speed.len() != nc {
            self.speed = eps.iter().map(|e| u / e).collect();
        }
        self.solver.set_boundary("back", BoundaryCondition::FixedFlux(u))?;
        let rho_g = self.fluid.density * self.fluid.gravity;
        let home = &self.state.centre_cells;
        let mut last = f64::NAN;
        self.iterations = 0;
        loop {
            let coef: Vec<f64> = (0..radius.len())
                .map(|p| match home[p] {
                    crate::exchange::NO_CELL => 0.0,
                    c => {
                        let c = c as usize;
                        let (rho, mu) = (self.fluid.density, self.fluid.viscosity);
                        drag_beta(&self.model, eps[c], 2.0 * radius[p], self.speed[c], rho, mu)
                            * Mesh3::particle_volume(radius[p])
                    }
                })
                .collect();
            let ksl = momentum_exchange(mesh, &self.state, &coef);
            let kmax = (0..nc)
                .filter(|&c| ksl[c] > 0.0)
                .map(|c| rho_g * eps[c] * eps[c] / ksl[c])
                .fold(0.0, f64::max);
            self.k = (0..nc)
                .map(|c| {
                    if ksl[c] > 0.0 {
                        rho_g * eps[c] * eps[c] / ksl[c]
                    } else {
                        1e4 * kmax.max(1e-300)
                    }
                })
                .collect();
            self.solver.set_conductivity(&self.k)?;
            self.solver.solve_steady()?;
            self.iterations += 1;
            // the cell velocity from the face discharges (exact for a uniform flow)
            let phi = self.solver.face_discharge();
            for (c, s) in self.speed.iter_mut().enumerate() {
                let xc = mesh.cell_centre(c);
                let mut v = Vec3::zeros();
                for &f in mesh.cell_faces(c) {
                    let sign = if mesh.owner(f) == c { 1.0 } else { -1.0 };
                    v += (mesh.face_centre(f) - xc) * (sign * phi[f]);
                }
                *s = (v / mesh.cell_volumes[c]).norm() / eps[c];
            }
            let h = self.solver.head();
            let dp = rho_g * (h[0] - h[nc - 1]);
            if (dp - last).abs() <= 1e-12 * dp.abs() || self.iterations >= 200 {
                self.drop = dp;
                return Ok(());
            }
            last = dp;
        }
    }

    /// The fluid's force on each particle (N) from the last solve.
    pub fn forces(&self, radius: &[f64]) -> Vec<Vec3> {
        let rho_g = self.fluid.density * self.fluid.gravity;
        let up = Vec3::new(0.0, 0.0, 1.0);
        (0..radius.len())
            .map(|p| match self.state.centre_cells[p] {
                crate::exchange::NO_CELL => Vec3::zeros(),
                c => {
                    let c = c as usize;
                    let vp = Mesh3::particle_volume(radius[p]);
                    // −∇h: the superficial velocity over K (one-dimensional: exact)
                    let grad_h = self.speed[c] * self.eps[c] / self.k[c];
                    up * (vp * rho_g * grad_h / (1.0 - self.eps[c]).max(0.05) + rho_g * vp)
                }
            })
            .collect()
    }

    /// One exchange at superficial velocity `u`: map, solve, the force on each particle (N).
    pub fn exchange(&mut self, pos: &[Vec3], radius: &[f64], u: f64) -> Result<Vec<Vec3>, CouplingError> {
        self.map(pos, radius)?;
        self.solve(radius, u)?;
        Ok(self.forces(radius))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tutorial's numbers: d = 1 mm, ρ_p = 2000 kg/m³, air (ρ = 1.18 kg/m³, μ = 2e-5 Pa·s), ε = 0.451335:
    /// its octave script's U_mf from the same quadratic.
    #[test]
    fn minimum_fluidisation_solves_ergun_against_the_buoyant_weight() {
        let air = Fluid {
            density: 1.18,
            viscosity: 2e-5,
            gravity: 9.81,
        };
        let (eps, d) = (0.451335, 1e-3);
        let u = minimum_fluidisation(eps, d, 2000.0, &air);
        let weight = (1.0 - eps) * (2000.0 - 1.18) * 9.81;
        assert!((ergun_gradient(eps, d, u, &air) - weight).abs() < 1e-10 * weight);
        assert!(u > 0.5 && u < 0.8, "{u}");
        // Gidaspow's Ergun branch is Ergun's equation
        for v in [0.01, 0.1, 0.5] {
            let a = law_gradient(&ForceModel::ErgunWenYu, eps, d, v, &air);
            assert!((a - ergun_gradient(eps, d, v, &air)).abs() < 1e-12 * a);
        }
    }
}
