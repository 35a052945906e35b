//! The fluid mesh of a run in the run's dimension ([`FluidMesh`]): the plane [`Mesh`] of a 2D run (one cell
//! layer of unit thickness) or the 3D [`Mesh3`] of a 3D run (CFDEMcoupling's case: spheres in a 3D OpenFOAM
//! mesh). What the fluid fix needs of a mesh beyond the exchange's and OpenFOAM's traits: built from the
//! `[fluid.mesh]` table, its points read from the scenario's lists, its VTK frame. The particles' vectors cross
//! to the mesh's by their components ([`to_mesh`], [`to_dem`]), so one coupling path serves both dimensions.

use super::spec::MeshSpec;
use crate::dem::math::VecN;
use coupling::backends::openfoam_restart::FoamMesh;
use coupling::exchange::ExchangeMesh;
use coupling::mesh::{FvMesh, FvVector, Mesh, Mesh3};
use std::path::Path;

/// A fluid mesh of a coupled run, plane or 3D.
pub trait FluidMesh: ExchangeMesh + FoamMesh + Clone + 'static {
    /// Build or read the mesh of `[fluid.mesh]` (a relative path from `base`); else the key (relative to the mesh
    /// table) and why.
    fn of_spec(spec: &MeshSpec, base: &Path) -> Result<Self, (String, String)>;
}

/// A particle's vector as the mesh's (the same components; the plane's two of a 2D run's).
pub fn to_mesh<V: VecN, W: FvVector>(v: &V) -> W {
    let mut c = [0.0; 3];
    for (i, x) in c.iter_mut().enumerate().take(W::DIM) {
        *x = v.get(i);
    }
    W::from_components(&c)
}

/// A mesh vector as the particles' (the run's dimension is the mesh's).
pub fn to_dem<V: VecN, W: FvVector>(w: &W) -> V {
    let c = components(w);
    V::from_slice(&c[..W::DIM])
}

/// A mesh vector's components, padded with zeros to three (VTK's vectors).
pub fn components<W: FvVector>(w: &W) -> [f64; 3] {
    let mut c = [0.0; 3];
    for (i, x) in c.iter_mut().enumerate().take(W::DIM) {
        *x = w.get(i);
    }
    c
}

/// A point of the scenario's lists (`fluid.monitor`) as a mesh vector (the scenario has checked its length).
pub fn point_of<W: FvVector>(c: &[f64]) -> W {
    W::from_components(c)
}

impl FluidMesh for Mesh {
    fn of_spec(spec: &MeshSpec, base: &Path) -> Result<Self, (String, String)> {
        spec.check_dimension(2)?;
        spec.build(base).map(|(mesh, _)| mesh)
    }
}

impl FluidMesh for Mesh3 {
    fn of_spec(spec: &MeshSpec, base: &Path) -> Result<Self, (String, String)> {
        spec.build_3d(base)
    }
}

/// The names of a mesh's patches, in order.
pub fn patch_names<M: FvMesh>(mesh: &M) -> Vec<&str> {
    (0..mesh.n_patches()).map(|p| mesh.patch_name(p)).collect()
}
