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
//! applied and the excavation is instantaneous. The forces go on top of the fluid's and the support's, in
//! `ext_force`, as the support does.

use crate::math::{Dim, VecN};
use crate::world::World;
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
    /// full forces are applied at once (factor 1).
    pub fn begin<D: Dim>(w: &mut World<D>, forces: &[(u32, D::V)], c0: u64, cycles: u64) -> Self {
        let mut st = Self {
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
            factor: 0.0,
        };
        if cycles > 0 {
            st.set_factor(w, 1.0);
        }
        st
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

    /// Before a cycle: set the factor of the cycle about to run (cycle `w.cycle + 1`).
    pub fn step<D: Dim>(&mut self, w: &mut World<D>) {
        if !self.active() {
            return;
        }
        let k = (w.cycle + 1).saturating_sub(self.start_cycle) as f64;
        let f = (1.0 - k / self.cycles as f64).max(0.0);
        self.set_factor(w, f);
    }

    /// After a fluid exchange has overwritten `ext_force`: add the applied share again.
    pub fn after_exchange<D: Dim>(&self, w: &mut World<D>) {
        if self.active() {
            self.add(w, self.factor);
        }
    }

    fn set_factor<D: Dim>(&mut self, w: &mut World<D>, f: f64) {
        self.add(w, f - self.factor);
        self.factor = f;
    }

    fn add<D: Dim>(&self, w: &mut World<D>, scale: f64) {
        for (id, f) in &self.forces {
            // ids increase with index and deletions keep the order
            if let Ok(a) = w.particles.id.binary_search(id) {
                w.particles.ext_force[a] += D::V::from_slice(&f[..D::N]) * scale;
            }
        }
    }
}
