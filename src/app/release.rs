//! Excavation by relaxation ("core replacement"): the forces that the excavated particles exerted on the rock
//! that stays are applied to it as external forces at the excavation and released linearly over
//! `excavate.release_cycles` cycles, so the opening unloads gradually instead of all at once. It is the DEM form
//! of the practice of PFC and FLAC users who replace the core by its boundary tractions and reduce them step by
//! step (the convergence–confinement method's fictitious support pressure, Panet 1995; Itasca's FLAC "relaxation"
//! of an excavation), a quasi-static reading of a 2D section behind an advancing face.
//!
//! The force on a kept particle is the sum of the contact and bond forces of its removed neighbours, evaluated at
//! the excavation from the state then (`World::forces_of_removed`), applied at its centre (moments are left out).
//! On the k-th cycle after the excavation the factor is max(0, 1 − k/N); with N = 0 (the default) nothing is
//! applied and the excavation is instantaneous. The forces are the excavation fix's force buffer
//! (`excavation.rs`), summed with the other fixes' by the world.

use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ReleaseState {
    /// The excavation's cycle and the cycles over which the forces fall to zero.
    pub start_cycle: u64,
    pub cycles: u64,
    /// Per kept particle: its id and the force of the removed particles on it at the excavation (N, per metre in
    /// 2D; three components, the unused ones zero).
    pub forces: Vec<(u32, [f64; 3])>,
    /// The factor now applied (1 at the excavation, 0 once released).
    pub factor: f64,
}

impl ReleaseState {
    /// Take the removed particles' forces at an excavation at cycle `c0`, to release over `cycles` cycles; the
    /// full forces apply at once (factor 1).
    pub fn begin<D: Dim>(forces: &[(u32, D::V)], c0: u64, cycles: u64) -> Self {
        Self {
            start_cycle: c0,
            cycles,
            forces: forces
                .iter()
                .map(|(id, f)| {
                    let mut a = [0.0; 3];
                    for (k, v) in a.iter_mut().enumerate().take(D::N) {
                        *v = f.get(k);
                    }
                    (*id, a)
                })
                .collect(),
            factor: if cycles > 0 { 1.0 } else { 0.0 },
        }
    }

    /// Σ|F| of the forces at the excavation (N per metre in 2D).
    pub fn total_force(&self) -> f64 {
        self.forces
            .iter()
            .map(|(_, f)| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt())
            .sum()
    }

    /// Whether forces are still applied.
    pub fn active(&self) -> bool {
        self.factor > 0.0
    }

    /// Before a cycle: the factor of the cycle about to run (cycle `w.cycle + 1`). Whether it changed.
    pub fn step<D: Dim>(&mut self, w: &World<D>) -> bool {
        if !self.active() {
            return false;
        }
        let k = (w.cycle + 1).saturating_sub(self.start_cycle) as f64;
        self.factor = (1.0 - k / self.cycles as f64).max(0.0);
        true
    }

    /// The forces applied now, by particle index: each removed-neighbour force times the factor (none once
    /// released).
    pub fn forces_now<D: Dim>(&self, w: &World<D>) -> Vec<(u32, D::V)> {
        if !self.active() {
            return vec![];
        }
        self.forces
            .iter()
            .filter_map(|(id, f)| {
                let a = w.particles.index_of(*id)?;
                Some((a as u32, D::V::from_slice(&f[..D::N]) * self.factor))
            })
            .collect()
    }
}
