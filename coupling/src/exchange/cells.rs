//! What the exchange reads of a mesh, the same for the plane [`Mesh`] and the 3D [`Mesh3`]:
//! [`ExchangeGeometry`] (the particle's volume in the mesh's dimension, the cell volume a void fraction divides by,
//! `divided`'s satellite points, the cell shapes a point is located in). The void-fraction and force models are
//! written once against it, as the Darcy solver is written once against [`FvMesh`].
//!
//! Point location ([`CellShapes::inside`]):
//! * plane cells ([`Polygons`]): the crossing-number test on the cell's vertex loop (convex or not);
//! * 3D cells ([`Polyhedra`]): a convex cell with plane faces by its face planes; any other cell (warped faces,
//!   concave cells) by its decomposition into tetrahedra — the cell centre, a face's centre and one edge of that
//!   face — which two cells sharing a face cut the same way, so the cells' tetrahedra fill the mesh without gaps
//!   (OpenFOAM's `polyMesh::findCell` decomposes the same way, about its face base points).

use crate::mesh::{FvMesh, FvVector, Mesh, Mesh3, Vec2, Vec3};
use std::f64::consts::PI;

/// What the exchange's models read of a mesh's cells (the circle model's plane-only part is
/// [`ExchangeMesh`](super::ExchangeMesh), in `void_fraction.rs`).
pub trait ExchangeGeometry: FvMesh {
    /// The cell shapes a [`Locator`](super::Locator) keeps.
    type Shapes: CellShapes<Self::V>;
    /// The dimension's name, for messages ("plane", "3D").
    const SPACE: &'static str;
    /// `divided`'s default count of satellite points: 19 in the plane, CFDEM's 29 in 3D.
    const DIVIDED_POINTS: usize;
    fn shapes(&self) -> Self::Shapes;
    /// The volume of a particle of radius `r` \[m³\]: a disc of unit thickness in the plane (πr² per metre), a
    /// sphere in 3D.
    fn particle_volume(r: f64) -> f64;
    /// The volume a cell's solid fraction is taken of: the cell's area in the plane (volume over thickness, so
    /// that it compares with discs of unit thickness), its volume in 3D.
    fn bulk_volume(&self, c: usize) -> f64;
    /// The faces of cell `c`.
    fn faces_of(&self, c: usize) -> &[usize];
    /// Mean cell size: the side of a square (cube) of the mean cell area (volume).
    fn mean_cell_size(&self) -> f64;
    /// `divided`'s satellite points of a particle of unit radius, as (direction, distance): the particle's
    /// `points` equal parts, the first its centre. The counts a dimension takes are named in the error.
    fn divided_points(points: usize) -> Result<Vec<(Self::V, f64)>, String>;
}

/// The cells' shapes, for point location.
pub trait CellShapes<V>: Send + Sync {
    /// Whether cell `c` holds point `p`.
    fn inside(&self, c: usize, p: V) -> bool;
    /// The largest distance from a cell's centre to one of its vertices.
    fn reach(&self) -> f64;
}

/// Plane cells as vertex loops.
pub struct Polygons {
    points: Vec<Vec2>,
    cells: Vec<Vec<usize>>,
    reach: f64,
}

impl CellShapes<Vec2> for Polygons {
    fn inside(&self, c: usize, p: Vec2) -> bool {
        let v = &self.cells[c];
        let pts = &self.points;
        // convex or not: winding test by ray crossing
        let mut inside = false;
        let n = v.len();
        for k in 0..n {
            let a = pts[v[k]];
            let b = pts[v[(k + 1) % n]];
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }
    fn reach(&self) -> f64 {
        self.reach
    }
}

impl ExchangeGeometry for Mesh {
    type Shapes = Polygons;
    const SPACE: &'static str = "plane";
    const DIVIDED_POINTS: usize = 19;
    fn shapes(&self) -> Polygons {
        let mut reach: f64 = 0.0;
        for (c, verts) in self.cell_vertices.iter().enumerate() {
            for &v in verts {
                reach = reach.max((self.points[v] - self.cell_centres[c]).norm());
            }
        }
        Polygons {
            points: self.points.clone(),
            cells: self.cell_vertices.clone(),
            reach,
        }
    }
    fn particle_volume(r: f64) -> f64 {
        PI * r * r
    }
    fn bulk_volume(&self, c: usize) -> f64 {
        self.cell_volumes[c] / self.thickness
    }
    fn faces_of(&self, c: usize) -> &[usize] {
        self.cell_faces(c)
    }
    fn mean_cell_size(&self) -> f64 {
        let n = self.n_cells().max(1) as f64;
        (self.total_volume() / self.thickness / n).sqrt()
    }
    /// Rings of equal area about the centre: ring k of 6k points, `points` = 1 + 3n(n + 1) for n rings (1, 7,
    /// 19, 37, …); the ring boundaries enclose 1, 7, 19, … parts, each ring's points sit on the circle that halves
    /// its area, the odd rings' first point on the x axis, the even rings' half a step on.
    fn divided_points(points: usize) -> Result<Vec<(Vec2, f64)>, String> {
        let rings = (0..64).find(|n| 1 + 3 * n * (n + 1) >= points).unwrap_or(64);
        if 1 + 3 * rings * (rings + 1) != points {
            return Err(format!(
                "divided takes 1 + 3n(n + 1) points in the plane (1, 7, 19, 37, …: n rings of 6, 12, 18, … about the \
                 centre), not {points}"
            ));
        }
        let total = points as f64;
        let mut out = vec![(Vec2::zeros(), 0.0)];
        for k in 1..=rings {
            let inner = 1 + 3 * (k - 1) * k;
            let outer = 1 + 3 * k * (k + 1);
            let f = ((inner + outer) as f64 / 2.0 / total).sqrt();
            let shift = if k % 2 == 0 { 0.5 } else { 0.0 };
            for j in 0..6 * k {
                let ang = (j as f64 + shift) * PI / (3 * k) as f64;
                out.push((Vec2::new(ang.cos(), ang.sin()), f));
            }
        }
        Ok(out)
    }
}

/// 3D cells: each cell's faces as fans of outward triangles about the face centres, and the face planes of the
/// cells that are convex with plane faces.
pub struct Polyhedra {
    /// The mesh points, then the face centres.
    points: Vec<Vec3>,
    centres: Vec<Vec3>,
    /// Per cell: the largest distance from its centre to a vertex (a point farther away is outside).
    radius: Vec<f64>,
    /// Per cell: a range of `fans`; per fan (a face seen from the cell): its centre (an index into `points`), a
    /// range of `loops` (the face's vertices in the cell's outward order, the first repeated at the end) and the
    /// sign of each of its tetrahedra's volume (cell centre, face centre, edge), one bit per edge.
    fan_start: Vec<u32>,
    fans: Vec<Fan>,
    loops: Vec<u32>,
    /// Per cell: a range of `planes` (a point of the face and its outward unit normal) when the cell is convex
    /// with plane faces; an empty range otherwise.
    plane_start: Vec<u32>,
    planes: Vec<(Vec3, Vec3)>,
    /// The slack of the tests, a small fraction of each cell's size: a point on a shared face is in both cells
    /// (the first found is taken) rather than, by rounding, in neither.
    slack: Vec<f64>,
    reach: f64,
}

#[derive(Clone, Copy, Debug)]
struct Fan {
    centre: u32,
    start: u32,
    end: u32,
    /// Bit k set: the tetrahedron on edge k has a negative volume (a cell not star-shaped about its centre).
    negative: u64,
}

/// Six times the signed volume of the tetrahedron (a, b, c, d).
fn orient(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> f64 {
    (b - a).cross(&(c - a)).dot(&(d - a))
}

impl CellShapes<Vec3> for Polyhedra {
    fn inside(&self, c: usize, p: Vec3) -> bool {
        let slack = self.slack[c];
        let (p0, p1) = (self.plane_start[c] as usize, self.plane_start[c + 1] as usize);
        if p1 > p0 {
            return self.planes[p0..p1].iter().all(|(x, n)| (p - x).dot(n) <= slack);
        }
        let cc = &self.centres[c];
        let r = self.radius[c] + slack;
        if (p - cc).norm_squared() > r * r {
            return false;
        }
        let pts = &self.points;
        let tol = -slack * slack * slack;
        // tetrahedron k of a fan (cc, f, a_k, a_k+1) holds p when its four barycentric volumes have its own sign:
        // the two through the spokes (cc, f, a_k) are shared with the neighbouring tetrahedra, so they are formed
        // once per vertex
        self.fans[self.fan_start[c] as usize..self.fan_start[c + 1] as usize]
            .iter()
            .any(|fan| {
                let f = &pts[fan.centre as usize];
                let lp = &self.loops[fan.start as usize..fan.end as usize];
                let mut spoke = orient(cc, f, &pts[lp[0] as usize], &p);
                for k in 0..lp.len() - 1 {
                    let next = orient(cc, f, &pts[lp[k + 1] as usize], &p);
                    let s = if k < 64 && (fan.negative >> k) & 1 == 1 {
                        -1.0
                    } else {
                        1.0
                    };
                    if s * spoke >= tol && -s * next >= tol {
                        let (a, b) = (&pts[lp[k] as usize], &pts[lp[k + 1] as usize]);
                        if s * orient(&p, f, a, b) >= tol && s * orient(cc, &p, a, b) >= tol {
                            return true;
                        }
                    }
                    spoke = next;
                }
                false
            })
    }
    fn reach(&self) -> f64 {
        self.reach
    }
}

impl ExchangeGeometry for Mesh3 {
    type Shapes = Polyhedra;
    const SPACE: &'static str = "3D";
    const DIVIDED_POINTS: usize = 29;
    fn shapes(&self) -> Polyhedra {
        let np = self.points.len();
        let mut points = self.points.clone();
        points.extend_from_slice(&self.face_centres);
        let (mut fan_start, mut fans, mut loops) = (vec![0u32], vec![], vec![]);
        let mut radius = Vec::with_capacity(self.n_cells());
        let (mut plane_start, mut planes) = (vec![0u32], vec![]);
        let mut slack = Vec::with_capacity(self.n_cells());
        let mut reach: f64 = 0.0;
        for c in 0..self.n_cells() {
            let cc = self.cell_centres[c];
            let size = self.cell_volumes[c].abs().cbrt();
            let tol = 1e-9 * size;
            let mut cell_planes = vec![];
            let mut plane_faces = true;
            let mut rc: f64 = 0.0;
            for &f in self.cell_faces(c) {
                let fp = self.face(f);
                let fc = (np + f) as u32;
                let out = self.owner[f] == c;
                let n = self.outward_area_vector(f, c);
                let n = n / n.norm();
                let start = loops.len() as u32;
                let m = fp.len();
                // the face's vertices in the cell's outward order, the first repeated at the end
                for k in 0..=m {
                    let v = if out { fp[k % m] } else { fp[(m - k % m) % m] };
                    loops.push(v as u32);
                    rc = rc.max((self.points[v] - cc).norm());
                }
                let mut negative = 0u64;
                for k in 0..m.min(64) {
                    let (a, b) = (
                        loops[start as usize + k] as usize,
                        loops[start as usize + k + 1] as usize,
                    );
                    if orient(&cc, &self.face_centres[f], &self.points[a], &self.points[b]) < 0.0 {
                        negative |= 1 << k;
                    }
                }
                fans.push(Fan {
                    centre: fc,
                    start,
                    end: loops.len() as u32,
                    negative,
                });
                let x = self.face_centres[f];
                plane_faces &= fp.iter().all(|&v| (self.points[v] - x).dot(&n).abs() <= tol);
                cell_planes.push((x, n));
            }
            let convex = plane_faces
                && cell_planes.iter().all(|(x, n)| {
                    self.cell_faces(c)
                        .iter()
                        .flat_map(|&f| self.face(f).iter())
                        .all(|&v| (self.points[v] - x).dot(n) <= tol)
                });
            if convex {
                planes.extend(cell_planes);
            }
            fan_start.push(fans.len() as u32);
            plane_start.push(planes.len() as u32);
            reach = reach.max(rc);
            radius.push(rc);
            slack.push(1e-12 * size);
        }
        Polyhedra {
            points,
            centres: self.cell_centres.clone(),
            radius,
            fan_start,
            fans,
            loops,
            plane_start,
            planes,
            slack,
            reach,
        }
    }
    fn particle_volume(r: f64) -> f64 {
        4.0 / 3.0 * PI * r * r * r
    }
    fn bulk_volume(&self, c: usize) -> f64 {
        self.cell_volumes[c]
    }
    fn faces_of(&self, c: usize) -> &[usize] {
        self.cell_faces(c)
    }
    fn mean_cell_size(&self) -> f64 {
        let n = self.n_cells().max(1) as f64;
        (self.total_volume() / n).cbrt()
    }
    /// CFDEM's `dividedVoidFraction` generalised to n shells: `points` = 1 + 14n (1, 15, 29, 43, …); the
    /// centre sphere and the shells hold equal volumes, each shell's 14 points (8 on the diagonals, θ and ζ at
    /// odd multiples of π/4, and 6 on the axes) sit at the shell's centroid radius ¾(b⁴ − a⁴)/(b³ − a³). n = 2
    /// gives CFDEM's 29 points with its radii ∛(1/29) and ∛(15/29).
    fn divided_points(points: usize) -> Result<Vec<(Vec3, f64)>, String> {
        if points == 0 || !(points - 1).is_multiple_of(14) || points > 1 + 14 * 64 {
            return Err(format!(
                "divided takes 1 + 14n points in 3D (1, 15, 29, 43, …: n shells of 14 about the centre; CFDEM's 29 \
                 is n = 2), not {points}"
            ));
        }
        let shells = (points - 1) / 14;
        let total = points as f64;
        let mut out = vec![(Vec3::zeros(), 0.0)];
        for k in 1..=shells {
            let a = ((1 + 14 * (k - 1)) as f64 / total).cbrt();
            let b = ((1 + 14 * k) as f64 / total).cbrt();
            let f = 0.75 * (b.powi(4) - a.powi(4)) / (b.powi(3) - a.powi(3));
            for zeta in [1.0, 3.0, 5.0, 7.0] {
                for theta in [1.0, 3.0] {
                    let (z, t) = (zeta * 0.25 * PI, theta * 0.25 * PI);
                    out.push((Vec3::new(t.sin() * z.cos(), t.sin() * z.sin(), t.cos()), f));
                }
            }
            for j in [-1.0, 1.0] {
                out.push((Vec3::new(j, 0.0, 0.0), f));
                out.push((Vec3::new(0.0, j, 0.0), f));
                out.push((Vec3::new(0.0, 0.0, j), f));
            }
        }
        Ok(out)
    }
}

/// Component `i` of `v`, 0 beyond its dimension (the bins are numbered as if in 3D).
pub(super) fn component<V: FvVector>(v: &V, i: usize) -> f64 {
    if i < V::DIM {
        v.get(i)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plane's 19 points are the ones `divided` always had (the centre, 6 at √(4/19) from k·π/3, 12 at
    /// √(13/19) from (k + ½)·π/6), to the bit: the plane study's numbers stay.
    #[test]
    fn the_plane_s_19_points_are_the_old_ones_to_the_bit() {
        let mut old = vec![(Vec2::zeros(), 0.0)];
        let (r1, r2) = ((4.0f64 / 19.0).sqrt(), (13.0f64 / 19.0).sqrt());
        for k in 0..6 {
            let a = k as f64 * PI / 3.0;
            old.push((Vec2::new(a.cos(), a.sin()), r1));
        }
        for k in 0..12 {
            let a = (k as f64 + 0.5) * PI / 6.0;
            old.push((Vec2::new(a.cos(), a.sin()), r2));
        }
        assert_eq!(Mesh::divided_points(19).unwrap(), old);
        assert_eq!(Mesh::divided_points(7).unwrap().len(), 7);
        assert_eq!(Mesh::divided_points(37).unwrap().len(), 37);
        for bad in [0, 2, 29] {
            let e = Mesh::divided_points(bad).unwrap_err();
            assert!(e.contains("1 + 3n(n + 1)") && e.contains(&bad.to_string()), "{e}");
        }
    }

    /// Equal parts: the points' mean squared distance against the disc's ⟨r²⟩ = ½ (median radii of equal-area
    /// rings: exact for the rings, 1/(2N) short for the centre).
    #[test]
    fn the_plane_s_rings_hold_equal_areas() {
        for n in [7, 19, 37] {
            let pts = Mesh::divided_points(n).unwrap();
            let m2: f64 = pts.iter().map(|(_, f)| f * f).sum::<f64>() / n as f64;
            assert!((m2 - (0.5 - 0.5 / (n as f64 * n as f64))).abs() < 1e-12, "{n}: {m2}");
        }
    }
}
