//! Unstructured finite-volume meshes: the 2D [`Mesh`] the solver uses, and the 3D [`Mesh3`]
//! ([`mesh3`]: any polyhedra in OpenFOAM's polyMesh layout, with its geometry computed as OpenFOAM
//! does; readers [`openfoam_format::PolyMesh::to_mesh_3d`] and [`gmsh::read_msh_3d`], builders
//! [`extrude`], [`box_mesh`], [`square_with_tunnel_3d`]).
//!
//! A [`Mesh`] is a plane mesh of convex or non-convex polygonal cells of unit thickness (PFC2D's
//! and OpenFOAM's one-cell-layer convention: a face "area" is its edge length × `thickness`,
//! a cell "volume" is its polygon area × `thickness`). Faces follow OpenFOAM's polyMesh
//! layout so that a polyMesh or Gmsh reader can fill the same type:
//!
//! * internal faces first, each with `owner < neighbour` and its unit normal pointing from
//!   owner to neighbour;
//! * then the boundary faces, grouped by patch in patch order, normals pointing out of the
//!   domain.
//!
//! [`Mesh::from_polygons`] builds everything (faces, centres, areas, normals) from vertex loops
//! and a boundary-edge classifier; the builders [`annulus`] and [`square_with_tunnel`] make the
//! verification and study meshes without any external tool.
//!
//! The mesh files a user names are read by
//!
//! * [`openfoam_format`]: OpenFOAM's file formats (a one-layer `constant/polyMesh`, or any polyMesh
//!   as a [`Mesh3`], and the volScalarField / volVectorField files the OpenFOAM backends exchange),
//!   reading and writing;
//! * [`gmsh`]: Gmsh `.msh` files (2.2 and 4.1; plane and one-layer meshes as a [`Mesh`], volume
//!   meshes as a [`Mesh3`]);
//! * [`file`](mod@file): [`file::read_mesh_file`] and [`file::read_mesh_file_3d`], the entries that
//!   pick the reader by the path.

pub mod file;
pub mod fv;
pub mod gmsh;
pub mod mesh3;
pub mod openfoam_format;

pub use fv::{FvMesh, FvVector};
pub use mesh3::{box_mesh, extrude, square_with_tunnel_3d, Mesh3, Patch3, Vec3};

use crate::CouplingError;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::f64::consts::PI;

/// 2D vector / point type used throughout the crate.
pub type Vec2 = Vector2<f64>;

/// One face (an edge of the plane mesh, extruded by the mesh thickness).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Face {
    /// The two vertex indices, in the owner's counter-clockwise order.
    pub vertices: [usize; 2],
    pub owner: usize,
    /// `None` for boundary faces.
    pub neighbour: Option<usize>,
    /// Face centre (edge midpoint).
    pub centre: Vec2,
    /// Edge length × mesh thickness \[m²\].
    pub area: f64,
    /// Unit normal, from owner to neighbour (outward on the boundary).
    pub normal: Vec2,
    /// Patch index for boundary faces.
    pub patch: Option<usize>,
}

/// A named group of contiguous boundary faces.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Patch {
    pub name: String,
    /// Index of the first face of the patch in [`Mesh::faces`].
    pub start: usize,
    /// Number of faces.
    pub size: usize,
}

impl Patch {
    /// Face indices of this patch.
    pub fn faces(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.size
    }
}

/// Unstructured 2D finite-volume mesh (one cell layer of thickness [`Mesh::thickness`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Mesh {
    pub points: Vec<Vec2>,
    /// Vertex loops of the cells, counter-clockwise.
    pub cell_vertices: Vec<Vec<usize>>,
    /// Cell centroids.
    pub cell_centres: Vec<Vec2>,
    /// Cell volumes: polygon area × thickness \[m³\] (m² per metre of thickness).
    pub cell_volumes: Vec<f64>,
    pub faces: Vec<Face>,
    /// Number of internal faces; faces `0..n_internal_faces` are internal.
    pub n_internal_faces: usize,
    pub patches: Vec<Patch>,
    /// CSR offsets into [`Mesh::cell_face_list`]: the faces of cell `c` are
    /// `cell_face_list[cell_face_offsets[c]..cell_face_offsets[c + 1]]`.
    pub cell_face_offsets: Vec<usize>,
    pub cell_face_list: Vec<usize>,
    /// Out-of-plane thickness \[m\] (1 for the unit-thickness convention).
    pub thickness: f64,
}

/// Signed area and centroid of a polygon (shoelace formula).
pub fn polygon_area_centroid(pts: &[Vec2]) -> (f64, Vec2) {
    let n = pts.len();
    // shift to the first vertex to limit round-off for polygons far from the origin
    let o = pts[0];
    let mut a2 = 0.0;
    let mut c = Vec2::zeros();
    for i in 0..n {
        let p = pts[i] - o;
        let q = pts[(i + 1) % n] - o;
        let cross = p.x * q.y - q.x * p.y;
        a2 += cross;
        c += (p + q) * cross;
    }
    let area = 0.5 * a2;
    if area.abs() < f64::MIN_POSITIVE {
        return (area, o);
    }
    (area, o + c / (3.0 * a2))
}

/// An edge of the mesh as it is collected: its two vertices in the owner's counter-clockwise order, the owner
/// and (for an internal edge) the neighbour.
struct RawEdge {
    v: [usize; 2],
    owner: usize,
    neighbour: Option<usize>,
}

/// Each cell's centroid and volume (area × thickness), its vertex loop turned counter-clockwise; a loop of fewer
/// than three vertices, a vertex out of range or a zero area is an error.
fn cell_geometry(
    cells: &mut [Vec<usize>],
    points: &[Vec2],
    thickness: f64,
) -> Result<(Vec<Vec2>, Vec<f64>), CouplingError> {
    let mut cell_centres = Vec::with_capacity(cells.len());
    let mut cell_volumes = Vec::with_capacity(cells.len());
    for (c, loop_) in cells.iter_mut().enumerate() {
        if loop_.len() < 3 || loop_.iter().any(|&v| v >= points.len()) {
            return Err(CouplingError::Mesh(format!("cell {c}: bad vertex loop")));
        }
        let pts: Vec<Vec2> = loop_.iter().map(|&v| points[v]).collect();
        let (mut a, cen) = polygon_area_centroid(&pts);
        if a < 0.0 {
            loop_.reverse();
            a = -a;
        }
        if a <= 0.0 {
            return Err(CouplingError::Mesh(format!("cell {c}: zero area")));
        }
        cell_centres.push(cen);
        cell_volumes.push(a * thickness);
    }
    Ok((cell_centres, cell_volumes))
}

/// Every edge once, in the order the cells first meet it; an edge of more than two cells is an error.
fn edges(cells: &[Vec<usize>]) -> Result<Vec<RawEdge>, CouplingError> {
    let mut edge_map: HashMap<(usize, usize), usize> = HashMap::new();
    let mut raw: Vec<RawEdge> = Vec::new();
    for (c, loop_) in cells.iter().enumerate() {
        let n = loop_.len();
        for i in 0..n {
            let (a, b) = (loop_[i], loop_[(i + 1) % n]);
            let key = (a.min(b), a.max(b));
            match edge_map.get(&key) {
                None => {
                    edge_map.insert(key, raw.len());
                    raw.push(RawEdge {
                        v: [a, b],
                        owner: c,
                        neighbour: None,
                    });
                }
                Some(&f) => {
                    if raw[f].neighbour.is_some() || raw[f].owner == c {
                        return Err(CouplingError::Mesh(format!(
                            "edge ({a},{b}) shared by more than two cells"
                        )));
                    }
                    raw[f].neighbour = Some(c);
                }
            }
        }
    }
    Ok(raw)
}

/// The internal edges in OpenFOAM's order (owner < neighbour, sorted by owner then neighbour) and the boundary
/// edges per patch (`classify` names each one's patch; sorted by owner); an unclassified edge is an error.
fn classify_edges(
    raw: Vec<RawEdge>,
    points: &[Vec2],
    n_patches: usize,
    mut classify: impl FnMut(Vec2, Vec2) -> Option<usize>,
) -> Result<(Vec<RawEdge>, Vec<Vec<RawEdge>>), CouplingError> {
    let mut internal: Vec<RawEdge> = Vec::new();
    let mut boundary: Vec<Vec<RawEdge>> = (0..n_patches).map(|_| Vec::new()).collect();
    for r in raw {
        match r.neighbour {
            Some(_) => internal.push(r),
            None => {
                let p = classify(points[r.v[0]], points[r.v[1]]).ok_or_else(|| {
                    CouplingError::Mesh(format!(
                        "boundary edge ({}, {}) at {:?} belongs to no patch",
                        r.v[0],
                        r.v[1],
                        (points[r.v[0]] + points[r.v[1]]) * 0.5
                    ))
                })?;
                if p >= n_patches {
                    return Err(CouplingError::Mesh(format!("patch index {p} out of range")));
                }
                boundary[p].push(r);
            }
        }
    }
    for r in internal.iter_mut() {
        let n = r.neighbour.expect("an internal edge");
        if n < r.owner {
            r.neighbour = Some(r.owner);
            r.owner = n;
            r.v.swap(0, 1);
        }
    }
    internal.sort_by_key(|r| (r.owner, r.neighbour));
    for b in boundary.iter_mut() {
        b.sort_by_key(|r| r.owner);
    }
    Ok((internal, boundary))
}

/// The faces (internal first, then each patch's) with their centres, areas and outward normals, and the
/// patches; a zero-length face is an error.
fn faces_of(
    internal: &[RawEdge],
    boundary: &[Vec<RawEdge>],
    points: &[Vec2],
    patch_names: &[&str],
    thickness: f64,
) -> Result<(Vec<Face>, Vec<Patch>), CouplingError> {
    let mut faces = Vec::new();
    let mut patches = Vec::new();
    let make_face = |r: &RawEdge, patch: Option<usize>| {
        let (pa, pb) = (points[r.v[0]], points[r.v[1]]);
        let e = pb - pa;
        let len = e.norm();
        // outward normal of a counter-clockwise loop: the edge turned clockwise
        let normal = Vec2::new(e.y, -e.x) / len;
        Face {
            vertices: r.v,
            owner: r.owner,
            neighbour: r.neighbour,
            centre: (pa + pb) * 0.5,
            area: len * thickness,
            normal,
            patch,
        }
    };
    for r in internal {
        faces.push(make_face(r, None));
    }
    for (p, b) in boundary.iter().enumerate() {
        patches.push(Patch {
            name: patch_names[p].to_string(),
            start: faces.len(),
            size: b.len(),
        });
        for r in b {
            faces.push(make_face(r, Some(p)));
        }
    }
    if faces.iter().any(|f| f.area <= 0.0) {
        return Err(CouplingError::Mesh("zero-length face".into()));
    }
    Ok((faces, patches))
}

/// Each cell's faces (CSR: offsets and the list), in face order.
fn cell_faces(faces: &[Face], n_cells: usize) -> (Vec<usize>, Vec<usize>) {
    let mut counts = vec![0usize; n_cells + 1];
    for f in faces {
        counts[f.owner + 1] += 1;
        if let Some(n) = f.neighbour {
            counts[n + 1] += 1;
        }
    }
    for c in 0..n_cells {
        counts[c + 1] += counts[c];
    }
    let cell_face_offsets = counts.clone();
    let mut fill = counts;
    let mut cell_face_list = vec![0usize; cell_face_offsets[n_cells]];
    for (fi, f) in faces.iter().enumerate() {
        cell_face_list[fill[f.owner]] = fi;
        fill[f.owner] += 1;
        if let Some(n) = f.neighbour {
            cell_face_list[fill[n]] = fi;
            fill[n] += 1;
        }
    }
    (cell_face_offsets, cell_face_list)
}

impl Mesh {
    /// Build a mesh from polygonal cells.
    ///
    /// * `points`: vertex coordinates;
    /// * `cells`: vertex loops (either orientation; stored counter-clockwise);
    /// * `patch_names`: the boundary patches, in the order their faces are stored;
    /// * `classify`: for a boundary edge (its two end points), the index into `patch_names`.
    ///
    /// An edge shared by more than two cells, a degenerate cell or an unclassified boundary edge
    /// is an error.
    pub fn from_polygons(
        points: Vec<Vec2>,
        cells: Vec<Vec<usize>>,
        patch_names: &[&str],
        thickness: f64,
        classify: impl FnMut(Vec2, Vec2) -> Option<usize>,
    ) -> Result<Mesh, CouplingError> {
        let n_cells = cells.len();
        let mut cell_vertices = cells;
        let (cell_centres, cell_volumes) = cell_geometry(&mut cell_vertices, &points, thickness)?;
        let raw = edges(&cell_vertices)?;
        let (internal, boundary) = classify_edges(raw, &points, patch_names.len(), classify)?;
        let n_internal_faces = internal.len();
        let (faces, patches) = faces_of(&internal, &boundary, &points, patch_names, thickness)?;
        let (cell_face_offsets, cell_face_list) = cell_faces(&faces, n_cells);
        Ok(Mesh {
            points,
            cell_vertices,
            cell_centres,
            cell_volumes,
            faces,
            n_internal_faces,
            patches,
            cell_face_offsets,
            cell_face_list,
            thickness,
        })
    }

    pub fn n_cells(&self) -> usize {
        self.cell_centres.len()
    }

    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// Faces of one cell.
    pub fn cell_faces(&self, c: usize) -> &[usize] {
        &self.cell_face_list[self.cell_face_offsets[c]..self.cell_face_offsets[c + 1]]
    }

    /// Index of the patch called `name`.
    pub fn patch_index(&self, name: &str) -> Option<usize> {
        self.patches.iter().position(|p| p.name == name)
    }

    /// Sum of the cell volumes.
    pub fn total_volume(&self) -> f64 {
        self.cell_volumes.iter().sum()
    }

    /// Area vector of face `f` seen from cell `c` (outward from `c`).
    pub fn outward_area_vector(&self, f: usize, c: usize) -> Vec2 {
        let face = &self.faces[f];
        if face.owner == c {
            face.normal * face.area
        } else {
            -face.normal * face.area
        }
    }

    /// Non-orthogonality of every internal face: the angle (degrees) between the face normal and
    /// the owner-to-neighbour centre vector (checkMesh's measure).
    pub fn non_orthogonality_deg(&self) -> Vec<f64> {
        self.faces[..self.n_internal_faces]
            .iter()
            .map(|f| {
                let d = self.cell_centres[f.neighbour.unwrap()] - self.cell_centres[f.owner];
                let c = (d.dot(&f.normal) / d.norm()).clamp(-1.0, 1.0);
                c.acos().to_degrees()
            })
            .collect()
    }

    /// Largest |Σ_faces A n| / (perimeter × thickness) over all cells: zero for closed cells.
    pub fn max_closure_error(&self) -> f64 {
        (0..self.n_cells())
            .map(|c| {
                let mut s = Vec2::zeros();
                let mut per = 0.0;
                for &f in self.cell_faces(c) {
                    s += self.outward_area_vector(f, c);
                    per += self.faces[f].area;
                }
                s.norm() / per
            })
            .fold(0.0, f64::max)
    }
}

/// Where the vertex rings of an O-grid sit relative to the nominal radii.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RingPlacement {
    /// Vertices on the circle; the faces are chords, their centres at `r cos(π/n_θ)`.
    VerticesOnCircle,
    /// Vertices at `r / cos(π/n_θ)`, so the face centres (where a cell-centred scheme imposes a
    /// boundary value) lie on the circle of radius `r`.
    FaceCentresOnCircle,
}

impl RingPlacement {
    fn vertex_scale(self, n_theta: usize) -> f64 {
        match self {
            RingPlacement::VerticesOnCircle => 1.0,
            RingPlacement::FaceCentresOnCircle => 1.0 / (PI / n_theta as f64).cos(),
        }
    }
}

/// Radii `r0 = ρ_0 < ρ_1 < ... < ρ_n = re` with a constant ratio (uniform in ln r: the natural
/// spacing for radial flow, where h varies linearly in ln r).
pub fn geometric_radii(r0: f64, re: f64, n: usize) -> Vec<f64> {
    let g = (re / r0).ln() / n as f64;
    (0..=n).map(|i| r0 * (g * i as f64).exp()).collect()
}

/// O-grid annulus between `r0` and `re`: `n_r` × `n_theta` quads, geometric radial spacing,
/// patches `tunnel` (inner) and `outer`. Cell `i_r * n_theta + j` is ring `i_r`, sector `j`.
pub fn annulus(r0: f64, re: f64, n_r: usize, n_theta: usize, placement: RingPlacement) -> Result<Mesh, CouplingError> {
    if !(r0 > 0.0 && re > r0 && n_r >= 1 && n_theta >= 3) {
        return Err(CouplingError::Mesh(format!(
            "annulus needs 0 < r0 < re, n_r >= 1, n_theta >= 3 (got {r0}, {re}, {n_r}, {n_theta})"
        )));
    }
    let radii = geometric_radii(r0, re, n_r);
    let s = placement.vertex_scale(n_theta);
    let mut points = Vec::with_capacity((n_r + 1) * n_theta);
    for r in &radii {
        for j in 0..n_theta {
            let t = 2.0 * PI * j as f64 / n_theta as f64;
            points.push(Vec2::new(t.cos(), t.sin()) * (r * s));
        }
    }
    let idx = |i: usize, j: usize| i * n_theta + (j % n_theta);
    let mut cells = Vec::with_capacity(n_r * n_theta);
    for i in 0..n_r {
        for j in 0..n_theta {
            cells.push(vec![idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j)]);
        }
    }
    let rmid = (r0 * re).sqrt() * s;
    Mesh::from_polygons(points, cells, &["tunnel", "outer"], 1.0, |a, b| {
        let r = ((a + b) * 0.5).norm();
        Some(if r < rmid { 0 } else { 1 })
    })
}

/// Exact area of the polygonal annulus that [`annulus`] builds (outer polygon minus inner
/// polygon), for a mesh thickness of 1.
pub fn annulus_polygon_area(r0: f64, re: f64, n_theta: usize, placement: RingPlacement) -> f64 {
    let s = placement.vertex_scale(n_theta);
    let a = 2.0 * PI / n_theta as f64;
    0.5 * n_theta as f64 * a.sin() * s * s * (re * re - r0 * r0)
}

/// The study's square (half-width `a`, centred on the origin) with a central tunnel of radius
/// `r0`: an O-grid whose rings are circles near the tunnel and blend into the square.
///
/// * `n_theta` cells around (a multiple of 8, so that grid lines run to the corners and the side
///   midpoints), `n_r` rings;
/// * ring `i` has the "radius" `ρ_i` of a geometric progression from `r0` to `a`, and its vertex
///   `j` is `ρ_i [(1 − b_i) e(θ_j) + b_i s(θ_j)]`, where `e` is the unit circle, `s(θ)` the
///   point of the unit square on the ray at angle θ, and the blend `b_i = ξ_i²` with
///   `ξ_i = ln(ρ_i/r0)/ln(a/r0)`. The rings stay circles (near-orthogonal cells) where the head
///   gradient is largest, and the square is reached smoothly; the rays stay straight, so the
///   only non-orthogonality comes from the rings becoming square-like (see the tests for the
///   measured maximum).
/// * patches `tunnel`, `left`, `right`, `top`, `bottom`.
pub fn square_with_tunnel(
    a: f64,
    r0: f64,
    n_r: usize,
    n_theta: usize,
    placement: RingPlacement,
) -> Result<Mesh, CouplingError> {
    if !(r0 > 0.0 && a > 1.5 * r0 && n_r >= 2 && n_theta >= 8 && n_theta.is_multiple_of(8)) {
        return Err(CouplingError::Mesh(format!(
            "square_with_tunnel needs 0 < 1.5 r0 < a, n_r >= 2, n_theta a multiple of 8 \
             (got a={a}, r0={r0}, n_r={n_r}, n_theta={n_theta})"
        )));
    }
    let rho = geometric_radii(r0, a, n_r);
    let s_in = placement.vertex_scale(n_theta);
    let lnr = (a / r0).ln();
    let mut points = Vec::with_capacity((n_r + 1) * n_theta);
    for &r in rho.iter() {
        let xi = (r / r0).ln() / lnr;
        let b = xi * xi;
        // the tunnel ring may be pushed out so that its face centres lie on the circle
        let sc = 1.0 + (s_in - 1.0) * (1.0 - xi);
        for j in 0..n_theta {
            let t = 2.0 * PI * j as f64 / n_theta as f64;
            let e = Vec2::new(t.cos(), t.sin());
            let sq = e / t.cos().abs().max(t.sin().abs());
            let p = (e * (1.0 - b) * sc + sq * b) * r;
            points.push(p);
        }
    }
    // snap the outer ring exactly onto the square
    for j in 0..n_theta {
        let p = &mut points[n_r * n_theta + j];
        if (p.x.abs() - a).abs() < 1e-9 * a {
            p.x = a.copysign(p.x);
        }
        if (p.y.abs() - a).abs() < 1e-9 * a {
            p.y = a.copysign(p.y);
        }
    }
    let idx = |i: usize, j: usize| i * n_theta + (j % n_theta);
    let mut cells = Vec::with_capacity(n_r * n_theta);
    for i in 0..n_r {
        for j in 0..n_theta {
            cells.push(vec![idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j)]);
        }
    }
    let tol = 1e-9 * a;
    Mesh::from_polygons(
        points,
        cells,
        &["tunnel", "left", "right", "top", "bottom"],
        1.0,
        |p, q| {
            let m = (p + q) * 0.5;
            if (p.x + a).abs() < tol && (q.x + a).abs() < tol {
                Some(1)
            } else if (p.x - a).abs() < tol && (q.x - a).abs() < tol {
                Some(2)
            } else if (p.y - a).abs() < tol && (q.y - a).abs() < tol {
                Some(3)
            } else if (p.y + a).abs() < tol && (q.y + a).abs() < tol {
                Some(4)
            } else if m.norm() < 2.0 * r0 {
                Some(0)
            } else {
                None
            }
        },
    )
}

/// Rectangular strip `[0, lx] × [0, ly]` of `nx × ny` quads with patches `left`, `right`,
/// `bottom`, `top` (the 1D verification problems).
pub fn rectangle(lx: f64, ly: f64, nx: usize, ny: usize) -> Result<Mesh, CouplingError> {
    if !(lx > 0.0 && ly > 0.0 && nx >= 1 && ny >= 1) {
        return Err(CouplingError::Mesh("rectangle needs positive sizes".into()));
    }
    let mut points = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            points.push(Vec2::new(lx * i as f64 / nx as f64, ly * j as f64 / ny as f64));
        }
    }
    let idx = |i: usize, j: usize| j * (nx + 1) + i;
    let mut cells = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            cells.push(vec![idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    let (tx, ty) = (1e-9 * lx, 1e-9 * ly);
    Mesh::from_polygons(points, cells, &["left", "right", "bottom", "top"], 1.0, |p, q| {
        if p.x.abs() < tx && q.x.abs() < tx {
            Some(0)
        } else if (p.x - lx).abs() < tx && (q.x - lx).abs() < tx {
            Some(1)
        } else if p.y.abs() < ty && q.y.abs() < ty {
            Some(2)
        } else if (p.y - ly).abs() < ty && (q.y - ly).abs() < ty {
            Some(3)
        } else {
            None
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_normals_owner_to_neighbour(m: &Mesh) {
        for f in &m.faces[..m.n_internal_faces] {
            let d = m.cell_centres[f.neighbour.unwrap()] - m.cell_centres[f.owner];
            assert!(d.dot(&f.normal) > 0.0, "normal does not point owner -> neighbour");
            assert!(f.owner < f.neighbour.unwrap());
        }
        for f in &m.faces[m.n_internal_faces..] {
            let d = f.centre - m.cell_centres[f.owner];
            assert!(d.dot(&f.normal) > 0.0, "boundary normal not outward");
        }
    }

    #[test]
    fn annulus_geometry() {
        for placement in [RingPlacement::VerticesOnCircle, RingPlacement::FaceCentresOnCircle] {
            let m = annulus(1.0, 10.0, 40, 64, placement).unwrap();
            assert_eq!(m.n_cells(), 40 * 64);
            let exact = annulus_polygon_area(1.0, 10.0, 64, placement);
            // polygon area vs the exact polygonal annulus: round-off only (tolerance 1e-12)
            assert!((m.total_volume() - exact).abs() / exact < 1e-12);
            // and vs the circle: the chord deficit is second order in π/n_θ
            let circle = PI * (100.0 - 1.0);
            let rel = (m.total_volume() - circle).abs() / circle;
            assert!(rel < 2.0 * (PI / 64.0).powi(2), "rel {rel}");
            check_normals_owner_to_neighbour(&m);
            // Σ A n over a closed cell = 0 (tolerance 1e-13 of the perimeter)
            assert!(m.max_closure_error() < 1e-13);
            assert_eq!(m.patches[0].name, "tunnel");
            assert_eq!(m.patches[0].size, 64);
            assert_eq!(m.patches[1].size, 64);
            assert_eq!(m.n_internal_faces, 2 * 40 * 64 - 64);
            // tunnel faces: centre radius is r0 cos(π/n) or exactly r0
            let rf = m.faces[m.patches[0].start].centre.norm();
            let want = match placement {
                RingPlacement::VerticesOnCircle => (PI / 64.0).cos(),
                RingPlacement::FaceCentresOnCircle => 1.0,
            };
            assert!((rf - want).abs() < 1e-14);
            // the O-grid is orthogonal: max non-orthogonality below 1e-5 degrees (acos round-off
            // near 1 is ~1e-6 degrees)
            let no = m.non_orthogonality_deg().into_iter().fold(0.0, f64::max);
            assert!(no < 1e-5, "non-orthogonality {no}");
        }
    }

    #[test]
    fn square_geometry() {
        // measured 5.3°
        const NEAR_TOL: f64 = 6.0;
        let a = 10.0;
        let r0 = 1.0;
        for placement in [RingPlacement::VerticesOnCircle, RingPlacement::FaceCentresOnCircle] {
            let n_theta = 96;
            let m = square_with_tunnel(a, r0, 48, n_theta, placement).unwrap();
            // the tunnel is a regular n_theta-gon
            let inner = 0.5
                * n_theta as f64
                * (2.0 * PI / n_theta as f64).sin()
                * (r0 * placement.vertex_scale(n_theta)).powi(2);
            let exact = 4.0 * a * a - inner;
            assert!(
                (m.total_volume() - exact).abs() / exact < 1e-12,
                "{} vs {}",
                m.total_volume(),
                exact
            );
            check_normals_owner_to_neighbour(&m);
            assert!(m.max_closure_error() < 1e-13);
            let names: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
            assert_eq!(names, ["tunnel", "left", "right", "top", "bottom"]);
            for p in &m.patches[1..] {
                assert_eq!(p.size, n_theta / 4);
                let len: f64 = p.faces().map(|f| m.faces[f].area).sum();
                assert!((len - 2.0 * a).abs() < 1e-12);
            }
            // straight rays meeting the square sides: 45° is the bound at the corners; the
            // blend keeps the rest well below it (measured 42.3° max, 8.1° mean)
            let no = m.non_orthogonality_deg();
            let max = no.iter().cloned().fold(0.0, f64::max);
            let mean = no.iter().sum::<f64>() / no.len() as f64;
            println!("non-orthogonality max {max:.2} mean {mean:.2}");
            assert!(max < 45.0, "max non-orthogonality {max}");
            assert!(mean < 10.0, "mean non-orthogonality {mean}");
            // near the tunnel (r < 2 r0) the rings are still nearly circles (≤ 6°)
            let near = m.faces[..m.n_internal_faces]
                .iter()
                .zip(&no)
                .filter(|(f, _)| f.centre.norm() < 2.0 * r0)
                .map(|(_, a)| *a)
                .fold(0.0, f64::max);
            println!("near-tunnel non-orthogonality max {near:.2}");
            assert!(near < NEAR_TOL);
        }
    }

    #[test]
    fn rectangle_geometry() {
        let m = rectangle(2.0, 0.5, 8, 3).unwrap();
        assert!((m.total_volume() - 1.0).abs() < 1e-14);
        check_normals_owner_to_neighbour(&m);
        assert!(m.max_closure_error() < 1e-14);
        assert_eq!(m.patches[0].size, 3);
        assert_eq!(m.patches[2].size, 8);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(annulus(1.0, 0.5, 4, 8, RingPlacement::VerticesOnCircle).is_err());
        assert!(square_with_tunnel(10.0, 1.0, 4, 12, RingPlacement::VerticesOnCircle).is_err());
        // a boundary edge the classifier rejects
        let r = Mesh::from_polygons(
            vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)],
            vec![vec![0, 1, 2]],
            &["a"],
            1.0,
            |_, _| None,
        );
        assert!(r.is_err());
    }
}
