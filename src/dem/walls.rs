//! Planar walls (lines in 2D, planes in 3D), frictional, with the particles' contact model. A wall is fixed,
//! moved at a set velocity, or servo-controlled to a target stress with PFC's gain rule
//! v_n = G (F_target − F_measured), G = α/(K_c Δt), |v_n| ≤ v_max (dem-models.md §1.7), where K_c is the summed
//! normal stiffness of the wall's contacts and F_target = σ·A_wall(current).

use crate::dem::contact::PairState;
use crate::dem::math::{Dim, VecN};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Servo {
    /// Target stress, positive in compression (Pa).
    pub stress: f64,
    /// PFC gain-factor α (default 0.8).
    pub gain: f64,
    /// Velocity cap (m/s).
    pub vmax: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct WallContact<D: Dim> {
    pub p: u32,
    pub state: PairState<D>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Wall<D: Dim> {
    pub name: String,
    pub point: D::V,
    /// Unit normal pointing into the domain.
    pub normal: D::V,
    pub vel: D::V,
    pub servo: Option<Servo>,
    /// Box walls: (axis, is_max side); their area follows the opposite walls.
    pub box_side: Option<(usize, bool)>,
    /// Point at the last neighbour build (for the rebuild trigger).
    pub ref_point: D::V,
    /// Particles within reach of the wall, sorted, with their contact state.
    pub contacts: Vec<WallContact<D>>,
    /// Force of the particles on the wall in the last cycle (N) and the normal stiffness sum K_c.
    pub force: D::V,
    pub k_sum: f64,
    /// Current area (m², 2D: length × 1 m) for stress and servo.
    pub area: f64,
}

impl<D: Dim> Wall<D> {
    /// The bytes the wall holds allocated (`heap`): its name and its contacts with their states.
    pub fn heap_bytes(&self) -> usize {
        self.name.capacity()
            + crate::dem::heap::vec(&self.contacts)
            + self.contacts.iter().map(|c| c.state.heap_bytes()).sum::<usize>()
    }

    pub fn new(name: &str, point: D::V, normal: D::V) -> Self {
        let n = normal * (1.0 / normal.norm());
        Self {
            name: name.to_string(),
            point,
            normal: n,
            vel: D::V::zero(),
            servo: None,
            box_side: None,
            ref_point: point,
            contacts: vec![],
            force: D::V::zero(),
            k_sum: 0.0,
            area: 1.0,
        }
    }

    /// Signed distance of a point from the wall (positive inside).
    #[inline]
    pub fn distance(&self, x: &D::V) -> f64 {
        (*x - self.point).dot(&self.normal)
    }

    /// Normal stress of the particles on the wall, positive in compression (Pa).
    pub fn stress(&self) -> f64 {
        -self.force.dot(&self.normal) / self.area
    }

    /// Rebuild the wall's contact list: particles within r + skin, carrying states over.
    pub fn rebuild(&mut self, pos: &[D::V], radius: &[f64], skin: f64) {
        let old = std::mem::take(&mut self.contacts);
        let mut k = 0;
        for (p, x) in pos.iter().enumerate() {
            let p = p as u32;
            let near = self.distance(x) < radius[p as usize] + skin;
            while k < old.len() && old[k].p < p {
                k += 1;
            }
            let prev = (k < old.len() && old[k].p == p).then(|| old[k].state.clone());
            if near || prev.as_ref().map(|s| s.is_live()).unwrap_or(false) {
                self.contacts.push(WallContact {
                    p,
                    state: prev.unwrap_or_default(),
                });
            }
        }
        self.ref_point = self.point;
    }

    pub fn remap(&mut self, map: &[Option<usize>]) {
        self.contacts.retain(|c| map[c.p as usize].is_some());
        for c in &mut self.contacts {
            c.p = map[c.p as usize].unwrap() as u32;
        }
        // in particle order again (a renumbering may reorder them): `rebuild` merges by index
        self.contacts.sort_by_key(|c| c.p);
    }

    /// The servo's normal velocity for the next cycle.
    pub fn servo_velocity(&self, dt: f64) -> Option<f64> {
        let s = self.servo.as_ref()?;
        let target = s.stress * self.area;
        let measured = -self.force.dot(&self.normal);
        let v = if self.k_sum > 0.0 {
            s.gain / (self.k_sum * dt) * (target - measured)
        } else {
            s.vmax * (target - measured).signum()
        };
        Some(v.clamp(-s.vmax, s.vmax))
    }
}

/// Areas of box walls from the positions of the other box walls (2D: unit thickness).
pub fn update_box_areas<D: Dim>(walls: &mut [Wall<D>]) {
    let mut lo = vec![None; D::N];
    let mut hi = vec![None; D::N];
    for w in walls.iter() {
        if let Some((a, is_max)) = w.box_side {
            if is_max {
                hi[a] = Some(w.point.get(a));
            } else {
                lo[a] = Some(w.point.get(a));
            }
        }
    }
    let extent = |a: usize| match (lo[a], hi[a]) {
        (Some(l), Some(h)) => Some(h - l),
        _ => None,
    };
    for w in walls.iter_mut() {
        if let Some((a, _)) = w.box_side {
            let mut area = 1.0;
            for b in 0..D::N {
                if b != a {
                    if let Some(e) = extent(b) {
                        area *= e;
                    }
                }
            }
            w.area = area;
        }
    }
}
