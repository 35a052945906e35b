//! OpenFOAM file formats: the polyMesh reader (and writer), and volScalarField / volVectorField
//! reading and writing, ASCII and binary, as OpenFOAM v1912 writes them
//! (`shared/reference/openfoam-v1912.md` §6).
//!
//! * [`PolyMesh::read`] reads `points`, `faces`, `owner`, `neighbour` and `boundary` (ASCII, or
//!   binary with `arch "LSB;label=32|64;scalar=32|64"`, including the compact `faceCompactList`
//!   face form that binary v1912 writes); [`PolyMesh::to_mesh_2d`] turns a one-cell-layer case
//!   with `empty` front and back patches into a [`Mesh`](crate::mesh::Mesh), [`PolyMesh::to_mesh_3d`]
//!   any polyMesh into a [`Mesh3`](crate::mesh::Mesh3). [`PolyMesh::extrude`] and
//!   [`PolyMesh::write`] go the other way, so an embedded mesh can be handed to OpenFOAM.
//! * [`VolField`] ([`VolScalarField`], [`VolVectorField`]): `uniform` / `nonuniform List<…>`
//!   internal fields and the boundary-field forms `fixedValue`, `calculated`, `zeroGradient`,
//!   `empty`, `fixedGradient` (others are kept by type name, with their `value`).
//!
//! Every malformed input gives a [`ReadError`] that names the file and the line (ASCII files) or
//! the byte offset (binary files); the readers never panic (fuzzed in `tests/readers.rs`).
//! Not supported: compressed (`.gz`) files, `#include` / `$macro` expansion, big-endian binary.
//!
//! The files: `lexer.rs` (the tokenizer, the `FoamFile` header, [`ReadError`]), `write.rs` (banner,
//! header, footer, label lists), `polymesh.rs` ([`PolyMesh`]), `fields.rs` ([`VolField`]).

mod fields;
mod lexer;
mod polymesh;
mod write;

pub use fields::{FieldValue, PatchField, Values, VolField, VolScalarField, VolVectorField};
pub(crate) use lexer::read_file;
pub use lexer::{parse_header, FoamHeader, Format, Location, ReadError};
pub use polymesh::{read_polymesh_2d, read_polymesh_3d, PolyMesh, PolyMeshFiles, PolyPatch};
