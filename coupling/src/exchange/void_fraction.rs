//! Particles to cells: the void-fraction models ([`VoidFraction`], CFDEM's `voidFractionModel`), chosen by
//! name, and [`map_particles`], which gives porosity, damage and the particle velocity per cell ([`CellFields`]).
//!
//! * `circle` ([`VoidFraction::Circle`]): the study's measurement circles; the candidate discs of each circle
//!   are kept between exchanges ([`CircleLists`]), the areas come from `geometry.rs`;
//! * `divided` ([`VoidFraction::Divided`]): CFDEM's `divided`, equal parts of each particle at satellite points
//!   (19 per disc, 29 per sphere by default);
//! * `centre` ([`VoidFraction::Centre`]): CFDEM's `centre`, each particle in the cell of its centre.
//!
//! One source for the plane and 3D meshes ([`ExchangeMesh`]); the circle model is plane only.

use super::cells::ExchangeGeometry;
use super::geometry::circle_intersection;
use super::locator::{Bins, Locator, NO_CELL};
use super::ParticleView;
use crate::mesh::{FvVector, Mesh, Mesh3, Vec2, Vec3};
use crate::CouplingError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How particles become cell porosity (CFDEM `voidFractionModel`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum VoidFraction {
    /// The study's measurement circles: a circle of the given radius centred on each cell; ε = 1 − (solid area
    /// inside the circle, disc–circle lens areas to 2.5e-8·(R² + r²))/(circle area), where both count only the
    /// seepage domain: the area is the part of the circle inside the mesh, the solid that of the discs centred in
    /// the mesh (so a mesh smaller than the assembly, or its hole, reads the porosity of the rock it covers). Damage
    /// and Us over the same circle.
    Circle { radius: f64 },
    /// CFDEM's `divided`: each particle split into `points` equal parts located in the cells that hold their
    /// satellite points ([`ExchangeMesh::divided_points`]): in the plane 19 by default (the centre and rings of 6
    /// and 12 discs' equal-area parts), in 3D CFDEM's 29 (the centre and two shells of 14); ε = 1 − solid/cell
    /// volume (area in the plane).
    Divided {
        #[serde(default)]
        points: Option<usize>,
    },
    /// CFDEM's `centre`: each particle's whole volume in the cell that holds its centre.
    Centre,
}

/// Cell fields from the particles.
#[derive(Clone, Debug, Serialize)]
pub struct CellFields<V = Vec2> {
    pub porosity: Vec<f64>,
    /// Broken over installed bonds of the particles counted in the cell (0 where none).
    pub damage: Vec<f64>,
    /// The particle-velocity field (CFDEM's `Us`): the solid-volume-weighted velocity of the particles' parts
    /// in the cell (0 where none).
    pub us: Vec<V>,
}

impl<V> Default for CellFields<V> {
    fn default() -> Self {
        CellFields {
            porosity: vec![],
            damage: vec![],
            us: vec![],
        }
    }
}

/// The particles that may overlap each cell's measurement circle, kept between exchanges as a Verlet list is
/// kept between DEM cycles: built with a margin, it stays valid until some particle has moved more than the
/// margin since the build (or the particle set or radii change). Each entry is a particle index, flagged when the
/// disc lies wholly inside the circle for any move within the margin (its area is then πr² with no distance
/// computed). Entries are in particle order, so the sums are the same whenever the lists were built.
#[derive(Clone, Debug, Default)]
pub struct CircleLists {
    ref_pos: Vec<Vec2>,
    radius: Vec<f64>,
    circle: f64,
    margin: f64,
    start: Vec<usize>,
    items: Vec<u32>,
    /// How many times the lists were (re)built.
    pub builds: u64,
}

const WHOLLY_INSIDE: u32 = 1 << 31;

impl CircleLists {
    fn valid(&self, p: &ParticleView<'_, Vec2>, circle: f64) -> bool {
        self.circle == circle
            && self.ref_pos.len() == p.pos.len()
            && self.radius.as_slice() == p.radius
            && self.start.len() > 1
            && p.pos
                .par_iter()
                .zip(self.ref_pos.par_iter())
                .with_min_len(4096)
                .all(|(a, b)| (a - b).norm_squared() <= self.margin * self.margin)
    }

    fn build(&mut self, mesh: &Mesh, locator: &Locator<Mesh>, p: &ParticleView<'_, Vec2>, circle: f64) {
        assert!(
            p.pos.len() < WHOLLY_INSIDE as usize,
            "more particles than the circle lists can index"
        );
        let rmax = p.radius.iter().cloned().fold(0.0, f64::max);
        // a third of the largest radius: the lists outlive many exchanges of a quasi-static rock model, and a
        // wider margin would only add candidates
        let margin = rmax / 3.0;
        let reach = circle + rmax + margin;
        let bins = Bins::<Vec2>::new(p.pos, 0.5 * reach);
        // only the particles centred in the seepage domain: the denominator is the part of the circle inside the
        // domain, so the discs outside it (an O-grid inside the square assembly, the tunnel's hole) must not add
        // their solid to it
        let in_domain: Vec<bool> = p.pos.par_iter().map(|&x| locator.locate(x).is_some()).collect();
        let per_cell: Vec<Vec<u32>> = (0..mesh.n_cells())
            .into_par_iter()
            .map(|c| {
                let centre = mesh.cell_centres[c];
                let mut v = vec![];
                bins.near(centre, reach, |k| {
                    if !in_domain[k] {
                        return;
                    }
                    let d = (p.pos[k] - centre).norm();
                    let r = p.radius[k];
                    if d + margin <= circle - r {
                        v.push(k as u32 | WHOLLY_INSIDE);
                    } else if d - margin < circle + r {
                        v.push(k as u32);
                    }
                });
                v.sort_unstable_by_key(|e| e & !WHOLLY_INSIDE);
                v
            })
            .collect();
        self.start.clear();
        self.start.push(0);
        self.items.clear();
        for v in per_cell {
            self.items.extend_from_slice(&v);
            self.start.push(self.items.len());
        }
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(p.pos);
        self.radius.clear();
        self.radius.extend_from_slice(p.radius);
        self.circle = circle;
        self.margin = margin;
        self.builds += 1;
    }

    /// Solid area, area-weighted velocity and installed/intact bonds of the particles centred in the circle,
    /// per cell; particles centred outside the seepage domain count in no circle.
    pub(super) fn sums(
        &mut self,
        mesh: &Mesh,
        locator: &Locator<Mesh>,
        p: &ParticleView<'_, Vec2>,
        circle: f64,
    ) -> Vec<(f64, Vec2, f64, f64)> {
        if !self.valid(p, circle) {
            self.build(mesh, locator, p, circle);
        }
        (0..mesh.n_cells())
            .into_par_iter()
            .map(|c| {
                let centre = mesh.cell_centres[c];
                let (mut s, mut u, mut n0, mut n1) = (0.0, Vec2::zeros(), 0.0, 0.0);
                for &e in &self.items[self.start[c]..self.start[c + 1]] {
                    let k = (e & !WHOLLY_INSIDE) as usize;
                    let r = p.radius[k];
                    let centred = if e & WHOLLY_INSIDE != 0 {
                        // the value circle_intersection returns for a disc inside the circle
                        let a = PI * r * r;
                        s += a;
                        u += p.vel[k] * a;
                        true
                    } else {
                        let d2 = (p.pos[k] - centre).norm_squared();
                        let reach = circle + r;
                        if d2 >= reach * reach {
                            continue;
                        }
                        let d = d2.sqrt();
                        let a = circle_intersection(circle, r, d);
                        if a > 0.0 {
                            s += a;
                            u += p.vel[k] * a;
                        }
                        d <= circle
                    };
                    if centred {
                        n0 += p.bonds0[k] as f64;
                        n1 += p.bonds[k] as f64;
                    }
                }
                (s, u, n0, n1)
            })
            .collect()
    }
}

/// A mesh the exchange can map particles onto: its cells' geometry ([`ExchangeGeometry`]) and whether it takes the
/// study's measurement circles (plane meshes only).
pub trait ExchangeMesh: ExchangeGeometry {
    /// The circle model's sums per cell (solid, solid-weighted velocity, installed and intact bonds).
    fn circle_sums(
        &self,
        locator: &Locator<Self>,
        p: &ParticleView<'_, Self::V>,
        radius: f64,
        lists: &mut CircleLists,
    ) -> Result<CircleSums<Self::V>, CouplingError>
    where
        Self: Sized;
    /// The part of each measurement circle inside the domain (None in 3D, which has no circle model).
    fn circle_areas(&self, radius: f64) -> Option<Vec<f64>>;
}

/// Per cell: solid, solid-weighted velocity, installed bonds, intact bonds.
pub type CircleSums<V> = Vec<(f64, V, f64, f64)>;

impl ExchangeMesh for Mesh {
    fn circle_sums(
        &self,
        locator: &Locator<Mesh>,
        p: &ParticleView<'_, Vec2>,
        radius: f64,
        lists: &mut CircleLists,
    ) -> Result<CircleSums<Vec2>, CouplingError> {
        Ok(lists.sums(self, locator, p, radius))
    }
    fn circle_areas(&self, radius: f64) -> Option<Vec<f64>> {
        Some(super::circle_domain_areas(self, radius))
    }
}

impl ExchangeMesh for Mesh3 {
    fn circle_sums(
        &self,
        _locator: &Locator<Mesh3>,
        _p: &ParticleView<'_, Vec3>,
        radius: f64,
        _lists: &mut CircleLists,
    ) -> Result<CircleSums<Vec3>, CouplingError> {
        Err(CouplingError::Parameter(format!(
            "fluid.void_fraction: the circle model (radius {radius} m) is the plane study's measurement circle; a 3D \
             mesh takes `divided` or `centre`"
        )))
    }
    fn circle_areas(&self, _radius: f64) -> Option<Vec<f64>> {
        None
    }
}

/// What a mapping keeps between calls (a coupler keeps one between exchanges): the circle model's particle
/// lists, each particle's centre cell and `divided`'s satellite points' cells (where they are looked for first
/// next time) and the cells its volume went to.
#[derive(Clone, Debug, Default)]
pub struct MapState {
    pub circle_lists: CircleLists,
    /// Each particle's centre cell at the last mapping (`NO_CELL` outside the mesh).
    pub centre_cells: Vec<u32>,
    /// The cells each particle's volume went to and their shares: `stride` entries per particle, the centre's
    /// cell first, each cell once, `NO_CELL` after the last (CFDEM's `cellIDs` and `particleWeights`). For the
    /// circle model, whose circles overlap, the centre's cell alone with the whole share.
    pub parts: Vec<(u32, f64)>,
    pub stride: usize,
    /// `divided`: each satellite point's cell at the last mapping (`stride − 1` per particle, `NO_CELL` outside the
    /// mesh or before the first): where it is looked for first, as a particle's centre is in its last cell.
    pub satellite_cells: Vec<u32>,
}

impl MapState {
    /// The cells particle `k`'s volume went to, with their shares (summing to 1, or 0 outside the mesh).
    pub fn parts_of(&self, k: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.parts[k * self.stride..(k + 1) * self.stride]
            .iter()
            .take_while(|(c, _)| *c != NO_CELL)
            .map(|&(c, w)| (c as usize, w))
    }
}

/// Map the particles to cell fields. `circle_areas`: for the circle model, the part of each circle inside the
/// domain ([`circle_domain_areas`](super::circle_domain_areas)); None counts the whole circle.
pub fn map_particles<M: ExchangeMesh>(
    mesh: &M,
    locator: &Locator<M>,
    model: &VoidFraction,
    p: ParticleView<'_, M::V>,
    circle_areas: Option<&[f64]>,
) -> Result<CellFields<M::V>, CouplingError> {
    map_particles_with(mesh, locator, model, p, circle_areas, &mut MapState::default())
}

/// [`map_particles`] with what it keeps between calls held by the caller ([`MapState`]).
///
/// `divided` and `centre` are CFDEM's: a particle whose centre lies outside the mesh counts in no cell; a
/// satellite point outside the mesh gives its share to the centre's cell (`dividedVoidFraction`: the centre
/// weight is 1/n plus the shares of the points not found), so every particle centred in the mesh puts its whole
/// volume in. The points are located in parallel; the sums are then formed particle by particle in index order,
/// so the fields are the same for any number of threads.
pub fn map_particles_with<M: ExchangeMesh>(
    mesh: &M,
    locator: &Locator<M>,
    model: &VoidFraction,
    p: ParticleView<'_, M::V>,
    circle_areas: Option<&[f64]>,
    state: &mut MapState,
) -> Result<CellFields<M::V>, CouplingError> {
    let nc = mesh.n_cells();
    let n = p.pos.len();
    for (what, len) in [
        ("radius", p.radius.len()),
        ("vel", p.vel.len()),
        ("bonds0", p.bonds0.len()),
        ("bonds", p.bonds.len()),
    ] {
        if len != n {
            return Err(CouplingError::LengthMismatch {
                what,
                expected: n,
                got: len,
            });
        }
    }
    let mut solid = vec![0.0f64; nc];
    let mut b0 = vec![0.0f64; nc];
    let mut b1 = vec![0.0f64; nc];
    let mut us = vec![M::V::zeros(); nc];
    state.centre_cells.resize(n, NO_CELL);
    {
        let cells = &mut state.centre_cells;
        cells
            .par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(k, c)| *c = locator.locate_from(p.pos[k], *c));
    }
    let denom: Vec<f64> = match model {
        VoidFraction::Circle { radius } => {
            for (c, (s, u, n0, n1)) in mesh
                .circle_sums(locator, &p, *radius, &mut state.circle_lists)?
                .into_iter()
                .enumerate()
            {
                solid[c] = s;
                us[c] = u;
                b0[c] = n0;
                b1[c] = n1;
            }
            // the forces' Ksl goes to the centre's cell
            state.stride = 1;
            state.parts.clear();
            state.parts.extend(
                state
                    .centre_cells
                    .iter()
                    .map(|&c| (c, if c == NO_CELL { 0.0 } else { 1.0 })),
            );
            match circle_areas {
                Some(a) => a.to_vec(),
                None => vec![PI * radius * radius; nc],
            }
        }
        VoidFraction::Divided { .. } | VoidFraction::Centre => {
            let points = match model {
                VoidFraction::Divided { points } => M::divided_points(points.unwrap_or(M::DIVIDED_POINTS))
                    .map_err(|e| CouplingError::Parameter(format!("fluid.void_fraction: {e}")))?,
                _ => vec![(M::V::zeros(), 0.0)],
            };
            let np = points.len();
            // the satellites' cells of the last mapping, kept while the particles and the points are the same
            let ns = (np - 1).max(1);
            if state.stride != np || state.satellite_cells.len() != n * ns {
                state.satellite_cells.clear();
                state.satellite_cells.resize(n * ns, NO_CELL);
            }
            state.stride = np;
            state.parts.clear();
            state.parts.resize(n * np, (NO_CELL, 0.0));
            let centres = &state.centre_cells;
            state
                .parts
                .par_chunks_mut(np)
                .zip(state.satellite_cells.par_chunks_mut(ns))
                .enumerate()
                .with_min_len(256)
                .for_each(|(k, (out, last))| {
                    let home = centres[k];
                    if home == NO_CELL {
                        return;
                    }
                    let share = 1.0 / np as f64;
                    // the centre's cell first, with the shares of the points outside the mesh
                    out[0] = (home, share);
                    let mut used = 1;
                    for (s, &(dir, f)) in points[1..].iter().enumerate() {
                        let q = p.pos[k] + dir * (f * p.radius[k]);
                        let hint = if last[s] == NO_CELL { home } else { last[s] };
                        let c = locator.locate_from(q, hint);
                        last[s] = c;
                        let c = if c == NO_CELL { home } else { c };
                        match out[..used].iter_mut().find(|(e, _)| *e == c) {
                            Some(e) => e.1 += share,
                            None => {
                                out[used] = (c, share);
                                used += 1;
                            }
                        }
                    }
                });
            for k in 0..n {
                let vol = M::particle_volume(p.radius[k]);
                for (c, w) in state.parts_of(k) {
                    solid[c] += vol * w;
                    us[c] += p.vel[k] * (vol * w);
                }
                let home = state.centre_cells[k];
                if home != NO_CELL {
                    b0[home as usize] += p.bonds0[k] as f64;
                    b1[home as usize] += p.bonds[k] as f64;
                }
            }
            (0..nc).map(|c| mesh.bulk_volume(c)).collect()
        }
    };
    let porosity = (0..nc).map(|c| 1.0 - solid[c] / denom[c]).collect();
    let damage = (0..nc)
        .map(|c| if b0[c] > 0.0 { 1.0 - b1[c] / b0[c] } else { 0.0 })
        .collect();
    let us = (0..nc)
        .map(|c| {
            if solid[c] > 0.0 {
                us[c] / solid[c]
            } else {
                M::V::zeros()
            }
        })
        .collect();
    Ok(CellFields { porosity, damage, us })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exchange::square_packing;
    use crate::mesh::rectangle;

    #[test]
    fn porosity_of_a_regular_packing_within_one_percent() {
        let r = 0.5e-3;
        let (pos, rad) = square_packing(100, r); // 0.1 m square
        let vel = vec![Vec2::new(1.0, -2.0); pos.len()];
        let b0 = vec![4u32; pos.len()];
        let b1: Vec<u32> = (0..pos.len()).map(|k| if k % 2 == 0 { 3 } else { 4 }).collect();
        let view = ParticleView {
            pos: &pos,
            radius: &rad,
            vel: &vel,
            bonds0: &b0,
            bonds: &b1,
        };
        let mesh = rectangle(0.1, 0.1, 10, 10).unwrap();
        let loc = Locator::new(&mesh);
        let want = 1.0 - PI / 4.0;
        // circles of 10 particle diameters: a smaller circle samples the lattice unevenly (a 4-diameter circle is
        // off by up to 3.6 % depending on where it sits, 8 diameters by 1 %)
        for model in [
            VoidFraction::Circle { radius: 0.01 },
            VoidFraction::Divided { points: None },
        ] {
            let f = map_particles(&mesh, &loc, &model, view, None).unwrap();
            for c in 0..mesh.n_cells() {
                let centre = mesh.cell_centres[c];
                let interior = centre.x > 0.01 && centre.x < 0.09 && centre.y > 0.01 && centre.y < 0.09;
                if interior || matches!(model, VoidFraction::Divided { .. }) {
                    assert!(
                        ((f.porosity[c] - want) / want).abs() < 0.01,
                        "{model:?} cell {c}: {}",
                        f.porosity[c]
                    );
                }
                assert!((f.us[c] - Vec2::new(1.0, -2.0)).norm() < 1e-9);
                // damage: every other particle lost one of its four bonds → D = 1/8 (2 %)
                if interior {
                    assert!((f.damage[c] - 0.125).abs() < 0.02 * 0.125, "{}", f.damage[c]);
                }
            }
        }
    }

    /// Kept circle lists give bit for bit what a fresh mapping gives, through small moves (no rebuild), a move
    /// past the margin (rebuild) and a deletion (rebuild).
    #[test]
    fn kept_circle_lists_map_as_a_fresh_mapping() {
        let (mut pos, mut rad) = square_packing(60, 0.8e-3);
        for (k, r) in rad.iter_mut().enumerate() {
            *r *= 0.8 + 0.2 * ((k * 7919) % 101) as f64 / 100.0;
        }
        let vel: Vec<Vec2> = (0..pos.len()).map(|k| Vec2::new(k as f64, 1.0)).collect();
        let b0 = vec![4u32; pos.len()];
        let b1: Vec<u32> = (0..pos.len()).map(|k| (k % 5) as u32).collect();
        let mesh = rectangle(0.096, 0.096, 12, 12).unwrap();
        let loc = Locator::new(&mesh);
        let model = VoidFraction::Circle { radius: 0.006 };
        let mut lists = MapState::default();
        let check = |pos: &[Vec2], rad: &[f64], vel: &[Vec2], b0: &[u32], b1: &[u32], lists: &mut MapState| {
            let view = ParticleView {
                pos,
                radius: rad,
                vel,
                bonds0: b0,
                bonds: b1,
            };
            let kept = map_particles_with(&mesh, &loc, &model, view, None, lists).unwrap();
            let fresh = map_particles(&mesh, &loc, &model, view, None).unwrap();
            assert_eq!(kept.porosity, fresh.porosity);
            assert_eq!(kept.damage, fresh.damage);
            assert_eq!(kept.us, fresh.us);
        };
        check(&pos, &rad, &vel, &b0, &b1, &mut lists);
        assert_eq!(lists.circle_lists.builds, 1);
        // every particle moves a tenth of the smallest radius: the lists stay
        for (k, p) in pos.iter_mut().enumerate() {
            let a = k as f64;
            *p += Vec2::new(a.cos(), a.sin()) * 0.064e-3;
        }
        check(&pos, &rad, &vel, &b0, &b1, &mut lists);
        assert_eq!(lists.circle_lists.builds, 1);
        // one particle jumps two diameters: rebuilt
        pos[1830] += Vec2::new(3.2e-3, -1.0e-3);
        check(&pos, &rad, &vel, &b0, &b1, &mut lists);
        assert_eq!(lists.circle_lists.builds, 2);
        // a deletion (excavation) renumbers the particles: rebuilt
        pos.remove(5);
        rad.remove(5);
        check(&pos, &rad, &vel[1..], &b0[1..], &b1[1..], &mut lists);
        assert_eq!(lists.circle_lists.builds, 3);
    }
}
