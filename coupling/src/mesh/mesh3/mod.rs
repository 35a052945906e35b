//! Three-dimensional finite-volume meshes of arbitrary polyhedra: [`Mesh3`].
//!
//! A [`Mesh3`] holds OpenFOAM's polyMesh layout and nothing else a solver would not need:
//!
//! * points (3D);
//! * faces as point lists (stored compressed: [`Mesh3::face`] gives one), internal faces first, each
//!   with `owner < neighbour` and its area vector pointing from owner to neighbour (the right-hand
//!   rule over its points), then the boundary faces grouped by patch in patch order, pointing out;
//! * [`Patch3`]es (name, OpenFOAM type, first face, size), the owner of every face, the neighbour of
//!   every internal face, and each cell's faces (CSR, [`Mesh3::cell_faces`]);
//! * the geometry, computed as OpenFOAM's `primitiveMesh` does it (`geometry.rs`): face centres and
//!   area vectors by the triangle fan about each face's average point, cell centres and volumes by
//!   the pyramid decomposition about each cell's estimated centre. On planar faces and convex cells
//!   these are the exact centroids; on non-planar faces and non-convex cells they are OpenFOAM's
//!   values to round-off (checked against `writeCellCentres` / `writeCellVolumes`,
//!   `tests/mesh3d.rs`);
//! * quality measures as checkMesh defines them: [`Mesh3::non_orthogonality_deg`] per internal face
//!   and [`Mesh3::closure_errors`] per cell.
//!
//! [`Mesh3::new`] checks what it is given (see [`Mesh3Error`]): point labels in range, owner and
//! neighbour in range and ordered, patches contiguous, every cell with at least four faces and
//! topologically closed (each of its edges shared by exactly two of its faces, run in opposite
//! directions, as OpenFOAM's `checkCellsZipUp`), no zero-area face, no zero or negative volume.
//!
//! Where the meshes come from:
//!
//! * [`PolyMesh::to_mesh_3d`](crate::mesh::openfoam_format::PolyMesh::to_mesh_3d): any OpenFOAM
//!   polyMesh, ASCII or binary;
//! * [`gmsh::read_msh_3d`](crate::mesh::gmsh::read_msh_3d): Gmsh tetrahedra, hexahedra, prisms and
//!   pyramids, formats 2.2 and 4.1;
//! * the builders: [`extrude`] (any 2D [`Mesh`](crate::mesh::Mesh) in `nz` layers), [`box_mesh`],
//!   [`square_with_tunnel_3d`].
//!
//! The 2D [`Mesh`](crate::mesh::Mesh) stays what the solver uses today; a one-layer [`extrude`] of
//! it has the same volumes, centres and face areas to round-off (tested), which is the link along
//! which the solver can move onto this type.

mod build;
mod check;
pub mod geometry;
#[cfg(test)]
mod tests;

pub use build::{box_mesh, extrude, square_with_tunnel_3d};

use crate::mesh::openfoam_format::{PolyMesh, PolyPatch};
use crate::CouplingError;
use nalgebra::Vector3;
use std::fmt;

/// 3D vector / point type of [`Mesh3`].
pub type Vec3 = Vector3<f64>;

/// A named group of contiguous boundary faces of a [`Mesh3`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Patch3 {
    pub name: String,
    /// OpenFOAM's patch type (`patch`, `wall`, `empty`, `symmetryPlane`, …); `patch` for the
    /// builders' and the Gmsh reader's patches.
    pub kind: String,
    /// Index of the first face of the patch.
    pub start: usize,
    /// Number of faces.
    pub size: usize,
}

impl Patch3 {
    /// A patch of type `patch`.
    pub fn new(name: &str, start: usize, size: usize) -> Patch3 {
        Patch3 {
            name: name.to_string(),
            kind: "patch".into(),
            start,
            size,
        }
    }

    /// Face indices of this patch.
    pub fn faces(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.size
    }
}

/// Which part of a mesh description a [`Mesh3Error`] is about (the polyMesh reader names the file
/// of that part: `points`, `faces`, `owner`, `neighbour`, `boundary`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Points,
    Faces,
    Owner,
    Neighbour,
    Patches,
    /// A cell as a whole (its faces together: not closed, too few faces, zero volume).
    Cells,
}

impl Part {
    /// The polyMesh file that holds this part (`None` for a cell as a whole).
    pub fn polymesh_file(self) -> Option<&'static str> {
        match self {
            Part::Points => Some("points"),
            Part::Faces => Some("faces"),
            Part::Owner => Some("owner"),
            Part::Neighbour => Some("neighbour"),
            Part::Patches => Some("boundary"),
            Part::Cells => None,
        }
    }
}

/// What is wrong with a mesh handed to [`Mesh3::new`]: the part, the entry (a point, face, patch
/// or cell index) and a message that names both.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mesh3Error {
    pub part: Part,
    /// The point, face, patch or cell the message is about.
    pub index: Option<usize>,
    pub message: String,
}

impl Mesh3Error {
    fn new(part: Part, index: Option<usize>, message: impl Into<String>) -> Mesh3Error {
        Mesh3Error {
            part,
            index,
            message: message.into(),
        }
    }
}

impl fmt::Display for Mesh3Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Mesh3Error {}

impl From<Mesh3Error> for CouplingError {
    fn from(e: Mesh3Error) -> Self {
        CouplingError::Mesh(e.message)
    }
}

/// A 3D unstructured finite-volume mesh of arbitrary polyhedra in OpenFOAM's polyMesh layout (see
/// the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh3 {
    pub points: Vec<Vec3>,
    /// CSR offsets into [`Mesh3::face_point_list`]: face `f` is
    /// `face_point_list[face_point_offsets[f]..face_point_offsets[f + 1]]`.
    pub face_point_offsets: Vec<usize>,
    pub face_point_list: Vec<usize>,
    /// The cell each face belongs to (internal faces: the lower of the two cells).
    pub owner: Vec<usize>,
    /// The other cell of each internal face; its length is the number of internal faces.
    pub neighbour: Vec<usize>,
    pub patches: Vec<Patch3>,
    /// CSR offsets into [`Mesh3::cell_face_list`]: see [`Mesh3::cell_faces`].
    pub cell_face_offsets: Vec<usize>,
    pub cell_face_list: Vec<usize>,
    /// Face centres (OpenFOAM's `Cf`).
    pub face_centres: Vec<Vec3>,
    /// Face area vectors (OpenFOAM's `Sf`): magnitude the area \[m²\], direction owner → neighbour
    /// (outward on the boundary).
    pub face_area_vectors: Vec<Vec3>,
    /// Cell centres (OpenFOAM's `C`).
    pub cell_centres: Vec<Vec3>,
    /// Cell volumes (OpenFOAM's `V`) \[m³\].
    pub cell_volumes: Vec<f64>,
}

impl Mesh3 {
    /// Build a mesh from OpenFOAM's description: `faces` (point labels, internal faces first),
    /// `owner` (one per face), `neighbour` (one per internal face), `patches` (covering the boundary
    /// faces in order) and the number of cells. Everything is checked (see [`Mesh3Error`]); the
    /// geometry is computed as OpenFOAM does.
    pub fn new(
        points: Vec<Vec3>,
        faces: &[Vec<usize>],
        owner: Vec<usize>,
        neighbour: Vec<usize>,
        patches: Vec<Patch3>,
        n_cells: usize,
    ) -> Result<Mesh3, Mesh3Error> {
        check::topology(&points, faces, &owner, &neighbour, &patches, n_cells)?;
        let mut face_point_offsets = Vec::with_capacity(faces.len() + 1);
        face_point_offsets.push(0);
        for f in faces {
            face_point_offsets.push(face_point_offsets[face_point_offsets.len() - 1] + f.len());
        }
        let face_point_list: Vec<usize> = faces.iter().flatten().copied().collect();
        let (cell_face_offsets, cell_face_list) = cell_faces(&owner, &neighbour, n_cells);
        let (face_centres, face_area_vectors): (Vec<Vec3>, Vec<Vec3>) =
            faces.iter().map(|f| geometry::face_centre_and_area(&points, f)).unzip();
        let (cell_centres, cell_volumes) =
            geometry::cell_centres_and_volumes(&face_centres, &face_area_vectors, &owner, &neighbour, n_cells);
        let mesh = Mesh3 {
            points,
            face_point_offsets,
            face_point_list,
            owner,
            neighbour,
            patches,
            cell_face_offsets,
            cell_face_list,
            face_centres,
            face_area_vectors,
            cell_centres,
            cell_volumes,
        };
        check::closed_cells(&mesh)?;
        check::geometry(&mesh)?;
        Ok(mesh)
    }

    pub fn n_cells(&self) -> usize {
        self.cell_volumes.len()
    }

    pub fn n_faces(&self) -> usize {
        self.owner.len()
    }

    pub fn n_internal_faces(&self) -> usize {
        self.neighbour.len()
    }

    /// The point labels of face `f`.
    pub fn face(&self, f: usize) -> &[usize] {
        &self.face_point_list[self.face_point_offsets[f]..self.face_point_offsets[f + 1]]
    }

    /// The neighbour of face `f` (`None` for a boundary face).
    pub fn neighbour_of(&self, f: usize) -> Option<usize> {
        self.neighbour.get(f).copied()
    }

    /// The faces of cell `c`, in face order.
    pub fn cell_faces(&self, c: usize) -> &[usize] {
        &self.cell_face_list[self.cell_face_offsets[c]..self.cell_face_offsets[c + 1]]
    }

    /// Index of the patch called `name`.
    pub fn patch_index(&self, name: &str) -> Option<usize> {
        self.patches.iter().position(|p| p.name == name)
    }

    /// The patch called `name`.
    pub fn patch(&self, name: &str) -> Option<&Patch3> {
        self.patches.iter().find(|p| p.name == name)
    }

    /// Area of face `f` \[m²\].
    pub fn face_area(&self, f: usize) -> f64 {
        self.face_area_vectors[f].norm()
    }

    /// Sum of the cell volumes.
    pub fn total_volume(&self) -> f64 {
        self.cell_volumes.iter().sum()
    }

    /// Area vector of face `f` seen from cell `c` (outward from `c`).
    pub fn outward_area_vector(&self, f: usize, c: usize) -> Vec3 {
        if self.owner[f] == c {
            self.face_area_vectors[f]
        } else {
            -self.face_area_vectors[f]
        }
    }

    /// Non-orthogonality of every internal face: the angle (degrees) between its area vector and
    /// the owner-to-neighbour centre vector (checkMesh's measure).
    pub fn non_orthogonality_deg(&self) -> Vec<f64> {
        self.neighbour
            .iter()
            .enumerate()
            .map(|(f, &nb)| {
                let d = self.cell_centres[nb] - self.cell_centres[self.owner[f]];
                let s = self.face_area_vectors[f];
                let c = (d.dot(&s) / (d.norm() * s.norm())).clamp(-1.0, 1.0);
                c.acos().to_degrees()
            })
            .collect()
    }

    /// Per cell, |Σ outward area vectors| / Σ face areas: zero (to round-off) for a closed cell.
    pub fn closure_errors(&self) -> Vec<f64> {
        (0..self.n_cells())
            .map(|c| {
                let mut s = Vec3::zeros();
                let mut total = 0.0;
                for &f in self.cell_faces(c) {
                    s += self.outward_area_vector(f, c);
                    total += self.face_area(f);
                }
                s.norm() / total
            })
            .collect()
    }

    /// The largest of [`Mesh3::closure_errors`].
    pub fn max_closure_error(&self) -> f64 {
        self.closure_errors().into_iter().fold(0.0, f64::max)
    }

    /// The mesh as an OpenFOAM polyMesh (to write a case): the same points, faces, owners,
    /// neighbours and patches (with their types).
    pub fn to_polymesh(&self) -> PolyMesh {
        PolyMesh {
            points: self.points.iter().map(|p| [p.x, p.y, p.z]).collect(),
            faces: (0..self.n_faces()).map(|f| self.face(f).to_vec()).collect(),
            owner: self.owner.clone(),
            neighbour: self.neighbour.clone(),
            patches: self
                .patches
                .iter()
                .map(|p| PolyPatch {
                    name: p.name.clone(),
                    kind: p.kind.clone(),
                    n_faces: p.size,
                    start_face: p.start,
                    in_groups: if p.kind == "patch" {
                        Vec::new()
                    } else {
                        vec![p.kind.clone()]
                    },
                })
                .collect(),
            n_cells: self.n_cells(),
            source: "(Mesh3)".into(),
        }
    }
}

/// Each cell's faces (CSR: offsets and the list), in face order.
fn cell_faces(owner: &[usize], neighbour: &[usize], n_cells: usize) -> (Vec<usize>, Vec<usize>) {
    let mut offsets = vec![0usize; n_cells + 1];
    for &c in owner.iter().chain(neighbour) {
        offsets[c + 1] += 1;
    }
    for c in 0..n_cells {
        offsets[c + 1] += offsets[c];
    }
    let mut fill = offsets.clone();
    let mut list = vec![0usize; offsets[n_cells]];
    for (f, &o) in owner.iter().enumerate() {
        for c in [Some(o), neighbour.get(f).copied()].into_iter().flatten() {
            list[fill[c]] = f;
            fill[c] += 1;
        }
    }
    (offsets, list)
}
