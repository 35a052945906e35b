//! The fixes' forces on the particles (`fix.rs`): one buffer per fix, summed by the world, in the order the fixes
//! were registered, into `Particles::ext_force` before each cycle's pair kernel whenever one changed. The sum is
//! formed afresh from the buffers (never by adding and subtracting changes), so a resumed run, which rebuilds the
//! buffers from the fixes' checkpoint sections, applies the same forces to the bit.

use crate::dem::math::{Dim, VecN};

/// A fix's forces: (particle index, force), sorted by index.
pub type ParticleForces<D> = Vec<(u32, <D as Dim>::V)>;

/// The fixes' force buffers: per fix, the forces it applies, by particle index (sorted), in the order the fixes
/// were registered. Not in the checkpoint: each fix rebuilds its own from its section, and the first sum after a
/// construction or a load is formed from the buffers whatever `Particles::ext_force` held (a new set starts out
/// changed).
#[derive(Clone, Debug)]
pub struct ExternalForces<D: Dim> {
    slots: Vec<(&'static str, ParticleForces<D>)>,
    dirty: bool,
}

impl<D: Dim> Default for ExternalForces<D> {
    fn default() -> Self {
        Self {
            slots: vec![],
            dirty: true,
        }
    }
}

impl<D: Dim> ExternalForces<D> {
    /// The bytes the buffers hold allocated (`heap`).
    pub fn heap_bytes(&self) -> usize {
        crate::dem::heap::vec(&self.slots) + self.slots.iter().map(|s| crate::dem::heap::vec(&s.1)).sum::<usize>()
    }

    /// Register a buffer (its place in the sum is its place in the registration order); registering a name twice
    /// keeps the first place.
    pub fn register(&mut self, name: &'static str) {
        if !self.slots.iter().any(|s| s.0 == name) {
            self.slots.push((name, vec![]));
        }
    }

    /// Replace a fix's forces (particle index, force); an unregistered name is registered last.
    pub fn set(&mut self, name: &'static str, mut forces: ParticleForces<D>) {
        forces.sort_by_key(|f| f.0);
        self.register(name);
        let slot = self.slots.iter_mut().find(|s| s.0 == name).expect("registered");
        slot.1 = forces;
        self.dirty = true;
    }

    /// A fix's forces now (empty if it applies none).
    pub fn get(&self, name: &str) -> &[(u32, D::V)] {
        self.slots.iter().find(|s| s.0 == name).map(|s| &s.1[..]).unwrap_or(&[])
    }

    /// The names in summation order.
    pub fn names(&self) -> Vec<&'static str> {
        self.slots.iter().map(|s| s.0).collect()
    }

    /// Follow a deletion of particles (old index → new, None for removed).
    pub fn remap(&mut self, map: &[Option<usize>]) {
        for (_, forces) in &mut self.slots {
            forces.retain_mut(|(i, _)| match map.get(*i as usize).copied().flatten() {
                Some(k) => {
                    *i = k as u32;
                    true
                }
                None => false,
            });
            // by index again (a renumbering may reorder them), as `set` leaves them
            forces.sort_by_key(|f| f.0);
        }
        self.dirty = true;
    }

    /// Whether the last sum (`sum_into`) was of no forces at all: `ext` then holds +0 everywhere, and the pair
    /// kernel starts each particle's sum from +0 without reading it (the same bits).
    pub fn none(&self) -> bool {
        !self.dirty && self.slots.iter().all(|s| s.1.is_empty())
    }

    /// Write the sum of the buffers into `ext` if one changed since the last sum: zero, then each buffer in order.
    pub fn sum_into(&mut self, ext: &mut [D::V]) {
        if !self.dirty {
            return;
        }
        ext.fill(D::V::zero());
        for (_, forces) in &self.slots {
            for (i, f) in forces {
                if let Some(e) = ext.get_mut(*i as usize) {
                    *e += *f;
                }
            }
        }
        self.dirty = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::math::D2;
    use nalgebra::Vector2;

    #[test]
    fn buffers_sum_in_registration_order_and_follow_a_deletion() {
        let mut x = ExternalForces::<D2>::default();
        x.register("a");
        x.register("b");
        x.set("b", vec![(2, Vector2::new(1.0, 0.0)), (0, Vector2::new(0.0, 2.0))]);
        x.set("a", vec![(2, Vector2::new(1e-17, 0.0))]);
        let mut ext = vec![Vector2::new(9.0, 9.0); 3];
        x.sum_into(&mut ext);
        // a first: (0 + 1e-17) + 1 rounds to 1; the buffers are summed afresh, the old values gone
        assert_eq!(
            ext,
            vec![Vector2::new(0.0, 2.0), Vector2::zeros(), Vector2::new(1.0, 0.0)]
        );
        assert_eq!(x.names(), vec!["a", "b"]);
        // particle 1 removed: index 2 becomes 1
        x.remap(&[Some(0), None, Some(1)]);
        let mut ext = vec![Vector2::zeros(); 2];
        x.sum_into(&mut ext);
        assert_eq!(ext, vec![Vector2::new(0.0, 2.0), Vector2::new(1.0, 0.0)]);
        assert_eq!(x.get("a"), &[(1, Vector2::new(1e-17, 0.0))]);
        // unchanged buffers are not summed again
        let mut ext2 = vec![Vector2::new(5.0, 5.0); 2];
        x.sum_into(&mut ext2);
        assert_eq!(ext2[0], Vector2::new(5.0, 5.0));
        assert!(!x.none());
    }

    /// A new set (a world built or loaded) sums afresh over whatever the array held, so that "no forces" (`none`,
    /// where the pair kernel reads no array) is true of the array too; a set whose buffers are all empty again
    /// says none once summed.
    #[test]
    fn a_new_set_sums_over_what_the_array_held_before_it_says_none() {
        let mut x = ExternalForces::<D2>::default();
        assert!(!x.none(), "not summed yet");
        let mut ext = vec![Vector2::new(9.0, -1.0); 2];
        x.sum_into(&mut ext);
        assert!(x.none());
        assert_eq!(ext, vec![Vector2::zeros(); 2]);
        assert!(ext.iter().all(|e| e.iter().all(|c| c.to_bits() == 0)), "+0, not -0");
        x.set("a", vec![(1, Vector2::new(1.0, 0.0))]);
        assert!(!x.none());
        x.sum_into(&mut ext);
        assert!(!x.none());
        x.set("a", vec![]);
        assert!(!x.none(), "changed, not summed");
        x.sum_into(&mut ext);
        assert!(x.none());
        assert_eq!(ext, vec![Vector2::zeros(); 2]);
    }
}
