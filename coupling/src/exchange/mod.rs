//! The data exchange of the unresolved coupling, in CFDEMcoupling's terms: a void-fraction model maps particles
//! to cells (porosity ε, damage D, particle velocity Us), and a force model maps the cell fields back to one force
//! per particle. Both are chosen by name. The DEM hands over a read-only [`ParticleView`]; nothing here knows the
//! DEM's types.
//!
//! One source for the plane and 3D meshes ([`ExchangeGeometry`], `cells.rs`; [`ExchangeMesh`] adds the plane-only circle model): in the plane, particles are discs of
//! unit thickness (volume πr²·1 m) and cells have the mesh thickness; in 3D, spheres in any polyhedra.
//!
//! The sub-models, by the name a scenario gives them (`fluid.void_fraction`, `fluid.force`: `{ model = "…" }`):
//!
//! | name | model | file | CFDEM |
//! |---|---|---|---|
//! | `circle` | [`VoidFraction::Circle`] | `void_fraction.rs`, areas in `geometry.rs` | (the study's measurement circles) |
//! | `divided` | [`VoidFraction::Divided`] | `void_fraction.rs`, satellite points in `cells.rs` | `voidFractionModel divided` |
//! | `centre` | [`VoidFraction::Centre`] | `void_fraction.rs` | `voidFractionModel centre` |
//! | `seepage` | [`ForceModel::Seepage`] | `force.rs` | (the study's seepage force) |
//! | `di-felice` | [`ForceModel::DiFelice`] | `force.rs` | `DiFeliceDrag` |
//! | `ergun-wen-yu` | [`ForceModel::ErgunWenYu`] | `force.rs` ([`drag_beta`]) | `GidaspowDrag` |
//! | `koch-hill` | [`ForceModel::KochHill`] | `force.rs` ([`drag_beta`]) | `KochHillDrag` |
//!
//! The other files: `locator.rs` ([`Locator`]: the cell that holds a point), `cells.rs` (the cell shapes it tests
//! against, and what the models read of a mesh), `geometry.rs` (the circle areas).

mod cells;
mod force;
mod geometry;
mod locator;
mod void_fraction;

use crate::mesh::{FvVector, Vec2};

pub use cells::{CellShapes, ExchangeGeometry, Polygons, Polyhedra};
pub use force::{
    darcy_momentum_exchange, drag_beta, interpolate, momentum_exchange, particle_forces, particle_forces_with,
    ForceInputs, ForceModel,
};
pub use geometry::{circle_domain_areas, circle_intersection, fast_acos};
pub use locator::{Locator, NO_CELL};
pub use void_fraction::{
    map_particles, map_particles_with, CellFields, CircleLists, CircleSums, ExchangeMesh, MapState, VoidFraction,
};

/// What the fluid side sees of the particles (discs in the plane, spheres in 3D).
#[derive(Clone, Copy, Debug)]
pub struct ParticleView<'a, V: FvVector = Vec2> {
    pub pos: &'a [V],
    pub radius: &'a [f64],
    pub vel: &'a [V],
    /// Bonds installed at each particle, and bonds still intact (damage = broken/installed).
    pub bonds0: &'a [u32],
    pub bonds: &'a [u32],
}

/// n × n discs of radius r touching on a square lattice (spacing 2r) from the origin: porosity 1 − π/4
/// everywhere, the regular packing the mapping is verified on. Returns (centres, radii).
pub fn square_packing(n: usize, r: f64) -> (Vec<Vec2>, Vec<f64>) {
    let mut pos = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            pos.push(Vec2::new((2 * i + 1) as f64 * r, (2 * j + 1) as f64 * r));
        }
    }
    (pos, vec![r; n * n])
}
