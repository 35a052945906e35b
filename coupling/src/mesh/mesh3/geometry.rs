//! The geometry of a polyhedral mesh exactly as OpenFOAM's `primitiveMesh` computes it (v1912,
//! `primitiveMeshFaceCentresAndAreas.C` and `primitiveMeshCellCentresAndVols.C`), operation for
//! operation, so that the centres and volumes agree with OpenFOAM's `writeCellCentres` /
//! `writeCellVolumes` to round-off on any polyhedra, planar faces or not, convex cells or not.

use super::Vec3;

/// OpenFOAM's `ROOTVSMALL` and `VSMALL` for double precision.
const ROOTVSMALL: f64 = 1e-150;
const VSMALL: f64 = 1e-300;

/// Centre and area vector of the face `f` (point labels, in the order that gives the normal by the
/// right-hand rule).
///
/// * A triangle: its centroid and half the cross product of two edges.
/// * Any other polygon: a fan of triangles about the average of its points; the area vector is the
///   sum of the triangles' area vectors, the centre the average of the triangles' centroids
///   weighted by the *magnitudes* of their area vectors (so on a non-planar face, or a non-convex
///   one whose fan has inverted triangles, it is OpenFOAM's centre, not the centroid of some
///   surface). A face whose triangles all have zero area gets the average point and a zero vector.
pub fn face_centre_and_area(points: &[Vec3], f: &[usize]) -> (Vec3, Vec3) {
    let n = f.len();
    if n == 3 {
        let (a, b, c) = (points[f[0]], points[f[1]], points[f[2]]);
        return ((a + b + c) * (1.0 / 3.0), (b - a).cross(&(c - a)) * 0.5);
    }
    let mut centre = points[f[0]];
    for &p in &f[1..] {
        centre += points[p];
    }
    centre /= n as f64;
    let mut sum_n = Vec3::zeros();
    let mut sum_a = 0.0;
    let mut sum_ac = Vec3::zeros();
    for i in 0..n {
        let p = points[f[i]];
        let next = points[f[(i + 1) % n]];
        let c = p + next + centre;
        let tri = (next - p).cross(&(centre - p));
        let a = tri.norm();
        sum_n += tri;
        sum_a += a;
        sum_ac += c * a;
    }
    if sum_a < ROOTVSMALL {
        (centre, Vec3::zeros())
    } else {
        (sum_ac * (1.0 / 3.0) / sum_a, sum_n * 0.5)
    }
}

/// Cell centres and volumes by the pyramid decomposition: each face is the base of a pyramid whose
/// apex is the cell's estimated centre (the average of its face centres); the volume is the sum of
/// the pyramids' signed volumes, the centre the volume-weighted average of the pyramids' centroids
/// (3/4 of the way from the apex to the face centre). The sums run as OpenFOAM's do: every face
/// for its owner in face order, then every internal face for its neighbour.
pub fn cell_centres_and_volumes(
    face_centres: &[Vec3],
    face_areas: &[Vec3],
    owner: &[usize],
    neighbour: &[usize],
    n_cells: usize,
) -> (Vec<Vec3>, Vec<f64>) {
    let mut estimate = vec![Vec3::zeros(); n_cells];
    let mut n_faces = vec![0usize; n_cells];
    for (f, &o) in owner.iter().enumerate() {
        estimate[o] += face_centres[f];
        n_faces[o] += 1;
    }
    for (f, &nb) in neighbour.iter().enumerate() {
        estimate[nb] += face_centres[f];
        n_faces[nb] += 1;
    }
    for (e, &k) in estimate.iter_mut().zip(&n_faces) {
        *e /= k as f64;
    }
    let mut centres = vec![Vec3::zeros(); n_cells];
    let mut volumes = vec![0.0; n_cells];
    for (f, &o) in owner.iter().enumerate() {
        let pyr3 = face_areas[f].dot(&(face_centres[f] - estimate[o]));
        let pc = face_centres[f] * (3.0 / 4.0) + estimate[o] * (1.0 / 4.0);
        centres[o] += pc * pyr3;
        volumes[o] += pyr3;
    }
    for (f, &nb) in neighbour.iter().enumerate() {
        let pyr3 = face_areas[f].dot(&(estimate[nb] - face_centres[f]));
        let pc = face_centres[f] * (3.0 / 4.0) + estimate[nb] * (1.0 / 4.0);
        centres[nb] += pc * pyr3;
        volumes[nb] += pyr3;
    }
    for c in 0..n_cells {
        if volumes[c].abs() > VSMALL {
            centres[c] /= volumes[c];
        } else {
            centres[c] = estimate[c];
        }
        volumes[c] *= 1.0 / 3.0;
    }
    (centres, volumes)
}
