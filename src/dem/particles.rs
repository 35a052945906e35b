//! Particle storage, structure of arrays. 2D particles are discs of unit thickness (PFC2D) or, by name, spheres
//! confined to a plane (the LIGGGHTS/LAMMPS `dimension 2` convention); 3D particles are spheres.

use crate::dem::math::{Dim, VecN};
use serde::{Deserialize, Serialize};

/// How a 2D particle gets its mass and moment of inertia.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MassConvention {
    /// PFC2D: a disc of unit thickness, m = ρπr²·1 m, I = ½mr².
    #[default]
    Disc,
    /// LIGGGHTS/LAMMPS 2D: a sphere moving in a plane, m = ρ(4/3)πr³, I = 0.4mr².
    Sphere,
}

impl MassConvention {
    /// (mass, moment of inertia) of a particle of density ρ and radius r in dimension `n`.
    pub fn mass_inertia(self, n: usize, rho: f64, r: f64) -> (f64, f64) {
        use std::f64::consts::PI;
        if n == 2 && self == MassConvention::Disc {
            let m = rho * PI * r * r;
            (m, 0.5 * m * r * r)
        } else {
            let m = rho * 4.0 / 3.0 * PI * r * r * r;
            (m, 0.4 * m * r * r)
        }
    }
}

/// Which degrees of freedom a particle has fixed (PFC `ball fix`): fixed ones keep their velocity.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fixity {
    pub translation: bool,
    pub rotation: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Particles<D: Dim> {
    /// Stable identifiers (survive deletions such as excavation).
    pub id: Vec<u32>,
    pub pos: Vec<D::V>,
    pub vel: Vec<D::V>,
    pub omega: Vec<D::A>,
    pub orient: Vec<D::Q>,
    pub radius: Vec<f64>,
    pub density: Vec<f64>,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    /// Unbalanced force and moment of the current cycle (contacts + walls + body + external), before damping.
    pub force: Vec<D::V>,
    pub torque: Vec<D::A>,
    /// The fixes' forces summed (`external.rs`: each fix's own buffer, summed afresh when one changes).
    pub ext_force: Vec<D::V>,
    pub fixity: Vec<Fixity>,
    /// Position at creation (for displacement output).
    pub pos0: Vec<D::V>,
    /// The index of each id (`u32::MAX`: none), for `index_of`; not in the checkpoint.
    #[serde(skip)]
    pub index_by_id: Vec<u32>,
}

impl<D: Dim> Default for Particles<D> {
    fn default() -> Self {
        Self {
            id: vec![],
            pos: vec![],
            vel: vec![],
            omega: vec![],
            orient: vec![],
            radius: vec![],
            density: vec![],
            mass: vec![],
            inertia: vec![],
            force: vec![],
            torque: vec![],
            ext_force: vec![],
            fixity: vec![],
            pos0: vec![],
            index_by_id: vec![],
        }
    }
}

impl<D: Dim> Particles<D> {
    /// The bytes the arrays hold allocated (`heap`): every field, named so that a new one must be counted.
    pub fn heap_bytes(&self) -> usize {
        use crate::dem::heap::vec;
        let Particles {
            id,
            pos,
            vel,
            omega,
            orient,
            radius,
            density,
            mass,
            inertia,
            force,
            torque,
            ext_force,
            fixity,
            pos0,
            index_by_id,
        } = self;
        vec(id)
            + vec(pos)
            + vec(vel)
            + vec(omega)
            + vec(orient)
            + vec(radius)
            + vec(density)
            + vec(mass)
            + vec(inertia)
            + vec(force)
            + vec(torque)
            + vec(ext_force)
            + vec(fixity)
            + vec(pos0)
            + vec(index_by_id)
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn push(&mut self, pos: D::V, radius: f64, density: f64, conv: MassConvention) -> usize {
        let (m, i) = conv.mass_inertia(D::N, density, radius);
        let id = self.id.last().map(|x| x + 1).unwrap_or(0);
        self.id.push(id);
        self.pos.push(pos);
        self.pos0.push(pos);
        self.vel.push(D::V::zero());
        self.omega.push(D::A::zero());
        self.orient.push(D::q_identity());
        self.radius.push(radius);
        self.density.push(density);
        self.mass.push(m);
        self.inertia.push(i);
        self.force.push(D::V::zero());
        self.torque.push(D::A::zero());
        self.ext_force.push(D::V::zero());
        self.fixity.push(Fixity::default());
        self.len() - 1
    }

    /// Change a radius keeping density (radius expansion); mass and inertia follow.
    pub fn set_radius(&mut self, i: usize, r: f64, conv: MassConvention) {
        let (m, inertia) = conv.mass_inertia(D::N, self.density[i], r);
        self.radius[i] = r;
        self.mass[i] = m;
        self.inertia[i] = inertia;
    }

    /// Remove the particles for which `remove` is true; returns the old→new index map (None for removed).
    pub fn retain(&mut self, remove: &[bool]) -> Vec<Option<usize>> {
        let mut map = vec![None; self.len()];
        let mut k = 0;
        for (i, m) in map.iter_mut().enumerate() {
            if !remove[i] {
                *m = Some(k);
                k += 1;
            }
        }
        fn keep<T: Clone>(v: &mut Vec<T>, remove: &[bool]) {
            let mut i = 0;
            v.retain(|_| {
                let r = !remove[i];
                i += 1;
                r
            });
        }
        keep(&mut self.id, remove);
        keep(&mut self.pos, remove);
        keep(&mut self.vel, remove);
        keep(&mut self.omega, remove);
        keep(&mut self.orient, remove);
        keep(&mut self.radius, remove);
        keep(&mut self.density, remove);
        keep(&mut self.mass, remove);
        keep(&mut self.inertia, remove);
        keep(&mut self.force, remove);
        keep(&mut self.torque, remove);
        keep(&mut self.ext_force, remove);
        keep(&mut self.fixity, remove);
        keep(&mut self.pos0, remove);
        if !self.index_by_id.is_empty() {
            self.index_ids();
        }
        map
    }

    /// Reorder the particles: particle k becomes the old `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        fn take<T: Clone>(v: &mut Vec<T>, order: &[u32]) {
            *v = order.iter().map(|&o| v[o as usize].clone()).collect();
        }
        take(&mut self.id, order);
        take(&mut self.pos, order);
        take(&mut self.vel, order);
        take(&mut self.omega, order);
        take(&mut self.orient, order);
        take(&mut self.radius, order);
        take(&mut self.density, order);
        take(&mut self.mass, order);
        take(&mut self.inertia, order);
        take(&mut self.force, order);
        take(&mut self.torque, order);
        take(&mut self.ext_force, order);
        take(&mut self.fixity, order);
        take(&mut self.pos0, order);
        self.index_ids();
    }

    /// The index of the particle with this id (None if none has it). Ids increase with the index until the
    /// particles are renumbered in spatial order (`World::sort`); `index_by_id`, refreshed by every renumbering
    /// and deletion, serves any order, and an entry is used only if it names the particle (a stale table is never
    /// a wrong answer: a search then finds it).
    pub fn index_of(&self, id: u32) -> Option<usize> {
        if let Some(&k) = self.index_by_id.get(id as usize) {
            if self.id.get(k as usize) == Some(&id) {
                return Some(k as usize);
            }
        }
        match self.id.binary_search(&id) {
            Ok(k) => Some(k),
            Err(_) if self.id.windows(2).all(|w| w[0] < w[1]) => None,
            Err(_) => self.id.iter().position(|&x| x == id),
        }
    }

    /// Refresh `index_by_id` (after a renumbering, a deletion or a load).
    pub fn index_ids(&mut self) {
        let top = self.id.iter().max().map_or(0, |&m| m as usize + 1);
        self.index_by_id.clear();
        self.index_by_id.resize(top, u32::MAX);
        for (k, &id) in self.id.iter().enumerate() {
            self.index_by_id[id as usize] = k as u32;
        }
    }

    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|i| 0.5 * self.mass[i] * self.vel[i].norm_sq() + 0.5 * self.inertia[i] * self.omega[i].norm_sq())
            .sum()
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }
    pub fn min_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::math::D2;
    use std::f64::consts::PI;

    #[test]
    fn pfc2d_disc_mass_is_unit_thickness() {
        let (m, i) = MassConvention::Disc.mass_inertia(2, 2000.0, 0.01);
        assert!((m - 2000.0 * PI * 1e-4).abs() < 1e-15);
        assert!((i - 0.5 * m * 1e-4).abs() < 1e-20);
        let (m3, i3) = MassConvention::Disc.mass_inertia(3, 2000.0, 0.01);
        assert!((m3 - 2000.0 * 4.0 / 3.0 * PI * 1e-6).abs() < 1e-15);
        assert!((i3 - 0.4 * m3 * 1e-4).abs() < 1e-20);
    }

    #[test]
    fn retain_maps_indices() {
        let mut p = Particles::<D2>::default();
        for k in 0..5 {
            p.push(
                crate::dem::math::Vec2::new(k as f64, 0.0),
                0.1,
                1.0,
                MassConvention::Disc,
            );
        }
        let map = p.retain(&[false, true, false, true, false]);
        assert_eq!(map, vec![Some(0), None, Some(1), None, Some(2)]);
        assert_eq!(p.id, vec![0, 2, 4]);
        assert_eq!(p.pos[2][0], 4.0);
    }
}
