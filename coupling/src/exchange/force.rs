//! Cells to particles: the force models ([`ForceModel`], CFDEM's `forceModels`), chosen by name, and
//! [`particle_forces`], one force per particle from the cell fields interpolated to its centre ([`interpolate`]).
//!
//! * `seepage` ([`ForceModel::Seepage`]): the study's seepage force from the pore-pressure gradient;
//! * `di-felice` ([`ForceModel::DiFelice`]): Di Felice drag (CFDEM's `DiFeliceDrag`);
//! * `ergun-wen-yu` ([`ForceModel::ErgunWenYu`]): Ergun / Wen & Yu (CFDEM's `GidaspowDrag`), β from [`drag_beta`];
//! * `koch-hill` ([`ForceModel::KochHill`]): Koch & Hill (CFDEM's `KochHillDrag`), β from [`drag_beta`].

use super::cells::ExchangeGeometry as ExchangeMesh;
use super::locator::{Locator, NO_CELL};
use super::void_fraction::MapState;
use super::ParticleView;
use crate::mesh::{FvVector, Vec2};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How cell fields become particle forces (CFDEM `forceModels`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ForceModel {
    /// The study's seepage force F = −V_p ∇p/(1−ε), p = ρ_f g h the pore pressure.
    Seepage,
    /// Di Felice drag from the relative velocity (the study's C = (0.63 + 4.8/√Re_p)², χ = 3.7 −
    /// 0.65 exp(−(1.5 − log10 Re)²/2)), per unit solid volume of the equivalent sphere, times the disc volume.
    DiFelice,
    /// CFDEM's `GidaspowDrag` (Ergun below ε = 0.8, Wen & Yu above): β = 150 φν ρ/(ε d²) + 1.75 ρ|U_r|/d, or
    /// ¾ ρ ε C_d|U_r| ε^(−2.65)/d with C_d = 24/Re (1 + 0.15 Re^0.687); F = V_p β U_r.
    ErgunWenYu,
    /// CFDEM's `KochHillDrag`: F0(φ), F3(φ), F = ε(F0 + ½F3 Re), β = 18 ν ρ ε F/d²; F = V_p β U_r.
    KochHill,
}

/// The drag coefficient β (kg/(m³·s)) per unit particle volume of the named drag laws, with φ = 1 − ε,
/// Re = ε d |U_r| ρ/μ (CFDEM's forms, dem-models.md §3.5): the force on a particle is β V_p U_r. Di Felice's is its
/// sphere's force over the sphere's volume and the speed (0 at rest); the seepage force has none (0).
pub fn drag_beta(model: &ForceModel, eps: f64, d: f64, speed: f64, rho: f64, mu: f64) -> f64 {
    let nu = mu / rho;
    let phi = 1.0 - eps;
    let re = eps * d * speed / nu;
    match model {
        ForceModel::ErgunWenYu => {
            if eps > 0.8 {
                let cd_ur = if re > 0.0 {
                    24.0 * nu / (d * eps) * (1.0 + 0.15 * re.powf(0.687))
                } else {
                    24.0 * nu / (d * eps)
                };
                0.75 * rho * eps * cd_ur / (d * eps.powf(2.65))
            } else {
                150.0 * phi * nu * rho / (eps * d * d) + 1.75 * speed * rho / d
            }
        }
        ForceModel::KochHill => {
            let f0 = if phi < 0.4 {
                (1.0 + 3.0 * (phi / 2.0).sqrt() + 135.0 / 64.0 * phi * phi.max(1e-300).ln() + 16.14 * phi)
                    / (1.0 + 0.681 * phi - 8.48 * phi * phi + 8.16 * phi.powi(3))
            } else {
                10.0 * phi / eps.powi(3)
            };
            let f3 = 0.0673 + 0.212 * phi + 0.0232 / eps.powi(5);
            let f = eps * (f0 + 0.5 * f3 * re);
            18.0 * nu * rho * eps * f / (d * d)
        }
        ForceModel::DiFelice => {
            if speed == 0.0 {
                return 0.0;
            }
            let re = rho * d * eps * speed / mu;
            let cd = (0.63 + 4.8 / re.sqrt()).powi(2);
            let chi = 3.7 - 0.65 * (-(1.5 - re.log10()).powi(2) / 2.0).exp();
            // sphere of diameter d: F = ½ C_d ρ (πd²/4) |εU_r| εU_r ε^(−χ); per unit volume (πd³/6)
            let f_sphere = 0.5 * cd * rho * (PI * d * d / 4.0) * (eps * speed) * eps * eps.powf(-chi);
            f_sphere / (PI * d * d * d / 6.0) / speed
        }
        ForceModel::Seepage => 0.0,
    }
}

/// Interpolate a cell field to a point: inverse-distance weights over the containing cell and its face
/// neighbours (the containing cell alone when the point sits on its centre).
pub fn interpolate<M: ExchangeMesh>(mesh: &M, cell: usize, field: &[M::V], p: M::V) -> M::V {
    let mut sum = M::V::zeros();
    let mut wsum = 0.0;
    let mut add = |c: usize| {
        let d = (mesh.cell_centre(c) - p).norm();
        if d < 1e-12 {
            return true;
        }
        let w = 1.0 / d;
        sum += field[c] * w;
        wsum += w;
        false
    };
    if add(cell) {
        return field[cell];
    }
    for &f in mesh.faces_of(cell) {
        if let Some(nb) = mesh.neighbour(f) {
            let owner = mesh.owner(f);
            let other = if owner == cell { nb } else { owner };
            if add(other) {
                return field[other];
            }
        }
    }
    sum / wsum
}

/// Fluid properties the forces need.
#[derive(Clone, Copy, Debug)]
pub struct ForceInputs<'a, V = Vec2> {
    pub rho: f64,
    pub mu: f64,
    pub g: f64,
    /// Head gradient per cell (∇h), Darcy velocity per cell, porosity per cell.
    pub grad_h: &'a [V],
    pub darcy: &'a [V],
    pub porosity: &'a [f64],
    /// ε is clamped to [eps_min, eps_max] inside the force laws.
    pub eps_min: f64,
    pub eps_max: f64,
}

/// One force per particle (N per metre of thickness in 2D); particles outside the mesh get none.
pub fn particle_forces<M: ExchangeMesh>(
    mesh: &M,
    locator: &Locator<M>,
    model: &ForceModel,
    p: ParticleView<'_, M::V>,
    fin: ForceInputs<'_, M::V>,
) -> Vec<M::V> {
    particle_forces_with(mesh, locator, model, p, fin, &mut vec![])
        .into_iter()
        .map(|(f, _)| f)
        .collect()
}

/// [`particle_forces`] with each particle's cell kept by the caller between calls (`NO_CELL` where none): a
/// particle is looked for in its last cell first. Each force comes with its drag coefficient, the force over
/// the fluid's velocity relative to the particle (CFDEM's implicit drag, β V_p; kg/s, per metre in the plane):
/// [`momentum_exchange`] sums them into CFDEM's `Ksl`. The seepage force, a pressure-gradient force, has none.
pub fn particle_forces_with<M: ExchangeMesh>(
    mesh: &M,
    locator: &Locator<M>,
    model: &ForceModel,
    p: ParticleView<'_, M::V>,
    fin: ForceInputs<'_, M::V>,
    cells: &mut Vec<u32>,
) -> Vec<(M::V, f64)> {
    cells.resize(p.pos.len(), NO_CELL);
    cells
        .par_iter_mut()
        .enumerate()
        .with_min_len(1024)
        .for_each(|(k, c)| *c = locator.locate_from(p.pos[k], *c));
    let cells = &*cells;
    let none = (M::V::zeros(), 0.0);
    (0..p.pos.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|k| {
            if cells[k] == NO_CELL {
                return none;
            }
            let c = cells[k] as usize;
            let eps = fin.porosity[c].clamp(fin.eps_min, fin.eps_max);
            let vp = M::particle_volume(p.radius[k]);
            match model {
                ForceModel::Seepage => {
                    let gh = interpolate(mesh, c, fin.grad_h, p.pos[k]);
                    (-(gh * (fin.rho * fin.g)) * (vp / (1.0 - eps)), 0.0)
                }
                ForceModel::ErgunWenYu | ForceModel::KochHill | ForceModel::DiFelice => {
                    let q = interpolate(mesh, c, fin.darcy, p.pos[k]);
                    let ur = q / eps - p.vel[k];
                    let coef = drag_beta(model, eps, 2.0 * p.radius[k], ur.norm(), fin.rho, fin.mu) * vp;
                    (ur * coef, coef)
                }
            }
        })
        .collect()
}

/// The momentum-exchange field the seepage force amounts to, Darcy's Ksl = μ ε / k = ε ρ g / K (kg/(m³·s)) per
/// cell from its porosity and hydraulic conductivity (0 where K is not set).
pub fn darcy_momentum_exchange(porosity: &[f64], conductivity: &[f64], rho_g: f64) -> Vec<f64> {
    porosity
        .iter()
        .zip(conductivity)
        .map(|(e, k)| if *k > 0.0 { e * rho_g / k } else { 0.0 })
        .collect()
}

/// CFDEM's momentum-exchange field `Ksl` (kg/(m³·s)): each particle's drag coefficient spread over the cells
/// its volume went to, with the same shares ([`MapState::parts_of`]), over the cell's bulk volume. The sums are
/// formed particle by particle in index order (the same for any number of threads).
pub fn momentum_exchange<M: ExchangeMesh>(mesh: &M, parts: &MapState, coefficients: &[f64]) -> Vec<f64> {
    let mut ksl = vec![0.0; mesh.n_cells()];
    for (k, &b) in coefficients.iter().enumerate() {
        if b == 0.0 || (k + 1) * parts.stride > parts.parts.len() {
            continue;
        }
        for (c, w) in parts.parts_of(k) {
            ksl[c] += b * w;
        }
    }
    for (c, v) in ksl.iter_mut().enumerate() {
        *v /= mesh.bulk_volume(c);
    }
    ksl
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exchange::{map_particles, square_packing, VoidFraction};
    use crate::mesh::rectangle;

    /// A packed bed under Ergun's pressure drop ΔP/L = 150 μ(1−ε)²U/(ε³d²) + 1.75 ρ(1−ε)U²/(ε³d) (U superficial):
    /// in the volume-averaged balance −ε∇p − β_G(u_f − u_s) = 0 (CFDEM model A), the drag per unit bed volume,
    /// (1−ε)·β·U_r with U_r = U/ε, carries the fluid's share ε·ΔP/L (the solid's share (1−ε)ΔP/L is the
    /// pressure-gradient force).
    #[test]
    fn ergun_drag_reproduces_the_ergun_pressure_drop() {
        let (eps, d, mu, rho) = (0.4, 1e-3, 1e-3, 1000.0);
        let u_sup = 1e-6;
        let ur = u_sup / eps;
        let beta = drag_beta(&ForceModel::ErgunWenYu, eps, d, ur, rho, mu);
        let per_bed_volume = (1.0 - eps) * beta * ur;
        let ergun = 150.0 * mu * (1.0 - eps).powi(2) * u_sup / (eps.powi(3) * d * d)
            + 1.75 * rho * (1.0 - eps) * u_sup * u_sup / (eps.powi(3) * d);
        assert!(
            ((per_bed_volume - eps * ergun) / ergun).abs() < 1e-6,
            "{per_bed_volume} vs ε·{ergun}"
        );
        // Koch–Hill in the same limit gives a drag of the same order (its own fit to lattice-Boltzmann data)
        let kh = drag_beta(&ForceModel::KochHill, eps, d, ur, rho, mu) * (1.0 - eps) * ur;
        assert!(kh > 0.3 * eps * ergun && kh < 3.0 * eps * ergun, "{kh} vs ε·{ergun}");
    }

    #[test]
    fn summed_seepage_force_equals_the_pressure_gradient_over_the_solid() {
        // uniform head gradient: the summed force is −∇p × (solid volume)/(1 − ε); with ε from the same
        // particles, (solid volume)/(1 − ε) = the cell volume they fill, so ΣF = −∇p × V_cells within 1 %.
        let r = 0.5e-3;
        let (pos, rad) = square_packing(100, r);
        let vel = vec![Vec2::zeros(); pos.len()];
        let b = vec![0u32; pos.len()];
        let view = ParticleView {
            pos: &pos,
            radius: &rad,
            vel: &vel,
            bonds0: &b,
            bonds: &b,
        };
        let mesh = rectangle(0.1, 0.1, 10, 10).unwrap();
        let loc = Locator::new(&mesh);
        let cells = map_particles(&mesh, &loc, &VoidFraction::Divided { points: None }, view, None).unwrap();
        let gh = vec![Vec2::new(0.3, -0.1); mesh.n_cells()];
        let q = vec![Vec2::zeros(); mesh.n_cells()];
        let fin = ForceInputs {
            rho: 1000.0,
            mu: 1e-3,
            g: 9.81,
            grad_h: &gh,
            darcy: &q,
            porosity: &cells.porosity,
            eps_min: 0.05,
            eps_max: 0.95,
        };
        let f = particle_forces(&mesh, &loc, &ForceModel::Seepage, view, fin);
        let total: Vec2 = f.iter().sum();
        let grad_p = Vec2::new(0.3, -0.1) * (1000.0 * 9.81);
        let solid: f64 = rad.iter().map(|r| PI * r * r).sum();
        let eps = 1.0 - PI / 4.0;
        let want = -grad_p * (solid / (1.0 - eps));
        assert!((total - want).norm() / want.norm() < 0.01, "{total} vs {want}");
    }
}
