//! What a finite-volume solver reads of a mesh, the same for the plane [`Mesh`] and the 3D [`Mesh3`]:
//! [`FvMesh`], with its vector type [`FvVector`] (`Vec2` or `Vec3`). The embedded Darcy solver, its
//! cell ordering and its geometry are written once against this trait (as rapier writes one source for
//! 2D and 3D); the plane mesh is then the one-layer case of the same code, not a second path.
//!
//! OpenFOAM's `empty` patches (the front and back of a one-cell-layer case) bound no direction of the
//! solution: [`FvMesh::patch_is_empty`] says which patches they are, and a solver leaves their faces out
//! (no boundary condition, no flux, no gradient contribution), as OpenFOAM's `emptyFvPatch` has no faces.
//! [`FvMesh::empty_directions`] gives the directions they close (OpenFOAM's `solutionD` complement), which a
//! least-squares gradient needs to keep its normal matrix regular.

use super::{Mesh, Mesh3, Vec2, Vec3};
use nalgebra::SMatrix;
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Range, Sub, SubAssign};

/// The vector type of a mesh's dimension (2 or 3 components), with the symmetric tensor a
/// least-squares gradient accumulates.
pub trait FvVector:
    Copy
    + Debug
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
{
    /// A `D × D` matrix.
    type Tensor: Copy + Debug + Send + Sync + AddAssign + Div<f64, Output = Self::Tensor> + Mul<Self, Output = Self>;
    /// Number of components.
    const DIM: usize;
    fn zeros() -> Self;
    fn dot(&self, other: &Self) -> f64;
    fn norm(&self) -> f64;
    fn norm_squared(&self) -> f64;
    /// `self selfᵀ`.
    fn outer(&self) -> Self::Tensor;
    fn tensor_zeros() -> Self::Tensor;
    /// The inverse, or zeros where the matrix is singular.
    fn inverse_or_zeros(t: &Self::Tensor) -> Self::Tensor;
    /// Component `i` (`i < DIM`).
    fn get(&self, i: usize) -> f64;
    /// The vector with `v` in component `i` and zeros elsewhere.
    fn axis(i: usize, v: f64) -> Self;
    /// The vector of the first `DIM` values of `c` (`c` holds at least `DIM`).
    fn from_components(c: &[f64]) -> Self;
}

macro_rules! fv_vector {
    ($v:ty, $d:literal) => {
        impl FvVector for $v {
            type Tensor = SMatrix<f64, $d, $d>;
            const DIM: usize = $d;
            fn zeros() -> Self {
                <$v>::zeros()
            }
            fn dot(&self, other: &Self) -> f64 {
                nalgebra::Matrix::dot(self, other)
            }
            fn norm(&self) -> f64 {
                nalgebra::Matrix::norm(self)
            }
            fn norm_squared(&self) -> f64 {
                nalgebra::Matrix::norm_squared(self)
            }
            fn outer(&self) -> Self::Tensor {
                self * self.transpose()
            }
            fn tensor_zeros() -> Self::Tensor {
                Self::Tensor::zeros()
            }
            fn inverse_or_zeros(t: &Self::Tensor) -> Self::Tensor {
                t.try_inverse().unwrap_or_else(Self::Tensor::zeros)
            }
            fn get(&self, i: usize) -> f64 {
                self[i]
            }
            fn axis(i: usize, v: f64) -> Self {
                let mut a = <$v>::zeros();
                a[i] = v;
                a
            }
            fn from_components(c: &[f64]) -> Self {
                <$v>::from_column_slice(&c[..$d])
            }
        }
    };
}

fv_vector!(Vec2, 2);
fv_vector!(Vec3, 3);

/// A finite-volume mesh in OpenFOAM's polyMesh layout: internal faces first (owner < neighbour, the
/// normal from owner to neighbour), then the boundary faces patch by patch (normals out of the domain).
pub trait FvMesh: Send + Sync {
    type V: FvVector;
    fn n_cells(&self) -> usize;
    fn n_faces(&self) -> usize;
    fn n_internal_faces(&self) -> usize;
    fn owner(&self, f: usize) -> usize;
    /// The neighbour of an internal face; `None` on the boundary.
    fn neighbour(&self, f: usize) -> Option<usize>;
    fn face_centre(&self, f: usize) -> Self::V;
    /// Face area \[m²\] (the plane mesh: edge length × thickness).
    fn face_area(&self, f: usize) -> f64;
    /// Unit normal (owner → neighbour; out of the domain on the boundary).
    fn face_normal(&self, f: usize) -> Self::V;
    fn cell_centre(&self, c: usize) -> Self::V;
    /// Cell volumes \[m³\], one per cell.
    fn cell_volumes(&self) -> &[f64];
    fn n_patches(&self) -> usize;
    fn patch_name(&self, p: usize) -> &str;
    fn patch_faces(&self, p: usize) -> Range<usize>;
    /// OpenFOAM type `empty`: the patch closes a direction the solution does not resolve.
    fn patch_is_empty(&self, p: usize) -> bool;

    /// Index of the patch called `name`.
    fn patch_by_name(&self, name: &str) -> Option<usize> {
        (0..self.n_patches()).find(|&p| self.patch_name(p) == name)
    }

    /// The unit directions the `empty` patches close (at most `DIM − 1`, each an axis-free unit vector,
    /// mutually orthogonal), found from their faces' normals; none without `empty` patches.
    fn empty_directions(&self) -> Vec<Self::V> {
        let mut dirs: Vec<Self::V> = Vec::new();
        for p in (0..self.n_patches()).filter(|&p| self.patch_is_empty(p)) {
            for f in self.patch_faces(p) {
                let mut n = self.face_normal(f);
                for e in &dirs {
                    n -= *e * n.dot(e);
                }
                // a normal along an already found direction leaves (almost) nothing
                if n.norm() > 0.5 && dirs.len() + 1 < Self::V::DIM {
                    dirs.push(n / n.norm());
                }
            }
        }
        dirs
    }
}

impl FvMesh for Mesh {
    type V = Vec2;
    fn n_cells(&self) -> usize {
        self.cell_centres.len()
    }
    fn n_faces(&self) -> usize {
        self.faces.len()
    }
    fn n_internal_faces(&self) -> usize {
        self.n_internal_faces
    }
    fn owner(&self, f: usize) -> usize {
        self.faces[f].owner
    }
    fn neighbour(&self, f: usize) -> Option<usize> {
        self.faces[f].neighbour
    }
    fn face_centre(&self, f: usize) -> Vec2 {
        self.faces[f].centre
    }
    fn face_area(&self, f: usize) -> f64 {
        self.faces[f].area
    }
    fn face_normal(&self, f: usize) -> Vec2 {
        self.faces[f].normal
    }
    fn cell_centre(&self, c: usize) -> Vec2 {
        self.cell_centres[c]
    }
    fn cell_volumes(&self) -> &[f64] {
        &self.cell_volumes
    }
    fn n_patches(&self) -> usize {
        self.patches.len()
    }
    fn patch_name(&self, p: usize) -> &str {
        &self.patches[p].name
    }
    fn patch_faces(&self, p: usize) -> Range<usize> {
        self.patches[p].faces()
    }
    fn patch_is_empty(&self, _p: usize) -> bool {
        false
    }
}

impl FvMesh for Mesh3 {
    type V = Vec3;
    fn n_cells(&self) -> usize {
        self.cell_volumes.len()
    }
    fn n_faces(&self) -> usize {
        self.owner.len()
    }
    fn n_internal_faces(&self) -> usize {
        self.neighbour.len()
    }
    fn owner(&self, f: usize) -> usize {
        self.owner[f]
    }
    fn neighbour(&self, f: usize) -> Option<usize> {
        self.neighbour.get(f).copied()
    }
    fn face_centre(&self, f: usize) -> Vec3 {
        self.face_centres[f]
    }
    fn face_area(&self, f: usize) -> f64 {
        self.face_area_vectors[f].norm()
    }
    fn face_normal(&self, f: usize) -> Vec3 {
        let s = self.face_area_vectors[f];
        s / s.norm()
    }
    fn cell_centre(&self, c: usize) -> Vec3 {
        self.cell_centres[c]
    }
    fn cell_volumes(&self) -> &[f64] {
        &self.cell_volumes
    }
    fn n_patches(&self) -> usize {
        self.patches.len()
    }
    fn patch_name(&self, p: usize) -> &str {
        &self.patches[p].name
    }
    fn patch_faces(&self, p: usize) -> Range<usize> {
        self.patches[p].faces()
    }
    fn patch_is_empty(&self, p: usize) -> bool {
        self.patches[p].kind == "empty"
    }
}
