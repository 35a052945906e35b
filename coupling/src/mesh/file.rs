//! A mesh from a file a user names, whichever its format: an OpenFOAM case directory (its one-layer
//! `constant/polyMesh`, `openfoam_format/`) or a Gmsh `.msh` file (`gmsh.rs`), as a 2D [`Mesh`]
//! ([`read_mesh_file`]) or a 3D [`Mesh3`] ([`read_mesh_file_3d`]). Above both readers, so that neither
//! imports the other.

use crate::mesh::openfoam_format::{read_polymesh_2d, read_polymesh_3d, Location, ReadError};
use crate::mesh::{Mesh, Mesh3};
use std::path::Path;

/// An OpenFOAM case directory's one-layer polyMesh, or a Gmsh `.msh` file (plane 2D, unit thickness, or a
/// one-layer extrusion, whose depth is the thickness).
pub fn read_mesh_file(path: &Path) -> Result<Mesh, ReadError> {
    if path.is_dir() {
        read_polymesh_2d(path)
    } else if path.extension().is_some_and(|e| e == "msh") {
        crate::mesh::gmsh::read_msh(path, 1.0)
    } else {
        Err(ReadError::new(
            path.display().to_string(),
            Location::Whole,
            "not an OpenFOAM case directory (with constant/polyMesh) or a Gmsh .msh file",
        ))
    }
}

/// The 3D counterpart of [`read_mesh_file`]: an OpenFOAM case directory's polyMesh (any polyhedra) or a Gmsh
/// `.msh` file of tetrahedra, hexahedra, prisms and pyramids, as a [`Mesh3`].
pub fn read_mesh_file_3d(path: &Path) -> Result<Mesh3, ReadError> {
    if path.is_dir() {
        read_polymesh_3d(path)
    } else if path.extension().is_some_and(|e| e == "msh") {
        crate::mesh::gmsh::read_msh_3d(path)
    } else {
        Err(ReadError::new(
            path.display().to_string(),
            Location::Whole,
            "not an OpenFOAM case directory (with constant/polyMesh) or a Gmsh .msh file",
        ))
    }
}
