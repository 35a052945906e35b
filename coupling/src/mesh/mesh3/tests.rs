//! Closed-form checks of [`Mesh3`] and its builders, and the link to the 2D [`Mesh`].

use super::*;
use crate::mesh::{annulus, rectangle, square_with_tunnel, Mesh, RingPlacement, Vec2};

/// Relative difference, against a scale.
fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale
}

/// The 2D mesh extruded by one layer of its own thickness (at z0 = -0.3) has the 2D mesh's volumes,
/// centroids, face areas, normals and face centres, face for face and cell for cell (1e-12 relative).
fn check_one_layer(m: &Mesh) {
    let z0 = -0.3;
    let e = extrude(m, z0, m.thickness, 1, "back", "front").unwrap();
    assert_eq!(e.n_cells(), m.n_cells());
    assert_eq!(e.n_internal_faces(), m.n_internal_faces);
    assert_eq!(e.n_faces(), m.n_faces() + 2 * m.n_cells());
    let size = m.total_volume().sqrt();
    for c in 0..m.n_cells() {
        assert!(
            rel(e.cell_volumes[c], m.cell_volumes[c], m.cell_volumes[c]) < 1e-12,
            "cell {c}"
        );
        let d = e.cell_centres[c] - Vec3::new(m.cell_centres[c].x, m.cell_centres[c].y, z0 + 0.5 * m.thickness);
        assert!(d.norm() < 1e-12 * size, "cell {c}: {d:?}");
    }
    for (f, face) in m.faces.iter().enumerate() {
        assert_eq!(e.owner[f], face.owner);
        assert_eq!(e.neighbour_of(f), face.neighbour);
        assert!(rel(e.face_area(f), face.area, face.area) < 1e-12, "face {f}");
        let n = e.face_area_vectors[f] / e.face_area(f);
        assert!(
            (n - Vec3::new(face.normal.x, face.normal.y, 0.0)).norm() < 1e-12,
            "face {f}"
        );
        let fc = Vec3::new(face.centre.x, face.centre.y, z0 + 0.5 * m.thickness);
        assert!((e.face_centres[f] - fc).norm() < 1e-12 * size, "face {f}");
    }
    for (p, q) in m.patches.iter().zip(&e.patches) {
        assert_eq!((&p.name, p.start, p.size), (&q.name, q.start, q.size));
    }
    assert!(rel(e.total_volume(), m.total_volume(), m.total_volume()) < 1e-12);
    assert!(e.max_closure_error() < 1e-13);
}

#[test]
fn one_layer_extrusion_agrees_with_the_2d_mesh() {
    for placement in [RingPlacement::VerticesOnCircle, RingPlacement::FaceCentresOnCircle] {
        check_one_layer(&annulus(1.0, 10.0, 12, 32, placement).unwrap());
        check_one_layer(&square_with_tunnel(10.0, 1.0, 8, 32, placement).unwrap());
    }
    check_one_layer(&rectangle(2.0, 0.5, 8, 3).unwrap());
    // triangles, a quad and a pentagon, given clockwise and counter-clockwise, thickness 0.25
    let points = [
        (0.0, 0.0),
        (2.0, 0.0),
        (3.0, 1.0),
        (2.0, 2.0),
        (0.0, 2.0),
        (1.0, 1.0),
        (4.0, 0.0),
    ];
    let points: Vec<Vec2> = points.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
    let cells = vec![vec![0, 1, 5], vec![1, 2, 3, 5], vec![0, 5, 3, 4], vec![1, 6, 2]];
    let m = Mesh::from_polygons(points, cells, &["wall"], 0.25, |_, _| Some(0)).unwrap();
    check_one_layer(&m);
}

/// The faces of a hexahedron numbered as OpenFOAM's and Gmsh's (0–3 at the bottom counter-clockwise
/// seen from above, 4–7 above them), outward.
fn hex_faces(p: [usize; 8]) -> Vec<Vec<usize>> {
    [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ]
    .iter()
    .map(|f| f.iter().map(|&i| p[i]).collect())
    .collect()
}

fn unit_cube_points() -> Vec<Vec3> {
    [
        (0., 0., 0.),
        (1., 0., 0.),
        (1., 1., 0.),
        (0., 1., 0.),
        (0., 0., 1.),
        (1., 0., 1.),
        (1., 1., 1.),
        (0., 1., 1.),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z))
    .collect()
}

fn one_cell(points: Vec<Vec3>, faces: Vec<Vec<usize>>) -> Result<Mesh3, Mesh3Error> {
    let n = faces.len();
    Mesh3::new(points, &faces, vec![0; n], vec![], vec![Patch3::new("walls", 0, n)], 1)
}

#[test]
fn unit_cube() {
    let m = one_cell(unit_cube_points(), hex_faces([0, 1, 2, 3, 4, 5, 6, 7])).unwrap();
    assert!((m.cell_volumes[0] - 1.0).abs() < 1e-15);
    assert!((m.cell_centres[0] - Vec3::new(0.5, 0.5, 0.5)).norm() < 1e-15);
    for f in 0..6 {
        assert!((m.face_area(f) - 1.0).abs() < 1e-15);
        // outward: from the centre to the face centre
        assert!(m.face_area_vectors[f].dot(&(m.face_centres[f] - m.cell_centres[0])) > 0.49);
    }
    assert_eq!(m.max_closure_error(), 0.0);
}

#[test]
fn tetrahedron_centroid_and_volume() {
    let p = vec![
        Vec3::new(0.3, -0.2, 0.1),
        Vec3::new(2.1, 0.4, -0.3),
        Vec3::new(0.5, 1.7, 0.2),
        Vec3::new(0.9, 0.6, 1.9),
    ];
    let faces = vec![vec![0, 2, 1], vec![0, 1, 3], vec![0, 3, 2], vec![1, 2, 3]];
    let m = one_cell(p.clone(), faces).unwrap();
    let exact_v = (p[1] - p[0]).cross(&(p[2] - p[0])).dot(&(p[3] - p[0])) / 6.0;
    let centroid = (p[0] + p[1] + p[2] + p[3]) / 4.0;
    assert!(
        rel(m.cell_volumes[0], exact_v, exact_v) < 1e-14,
        "{} vs {exact_v}",
        m.cell_volumes[0]
    );
    assert!((m.cell_centres[0] - centroid).norm() < 1e-14);
    assert!(m.max_closure_error() < 1e-15);
}

#[test]
fn box_volume_patches_and_order() {
    let (lx, ly, lz) = (2.0, 0.5, 3.0);
    let (nx, ny, nz) = (4, 3, 5);
    let m = box_mesh(lx, ly, lz, nx, ny, nz).unwrap();
    assert_eq!(m.n_cells(), nx * ny * nz);
    assert!(rel(m.total_volume(), lx * ly * lz, lx * ly * lz) < 1e-14);
    let internal = (nx - 1) * ny * nz + nx * (ny - 1) * nz + nx * ny * (nz - 1);
    assert_eq!(m.n_internal_faces(), internal);
    let names: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["left", "right", "bottom", "top", "back", "front"]);
    // each patch: its size, its area, its outward normal
    let want = [
        (ny * nz, ly * lz, Vec3::new(-1., 0., 0.)),
        (ny * nz, ly * lz, Vec3::new(1., 0., 0.)),
        (nx * nz, lx * lz, Vec3::new(0., -1., 0.)),
        (nx * nz, lx * lz, Vec3::new(0., 1., 0.)),
        (nx * ny, lx * ly, Vec3::new(0., 0., -1.)),
        (nx * ny, lx * ly, Vec3::new(0., 0., 1.)),
    ];
    for (p, (size, area, n)) in m.patches.iter().zip(want) {
        assert_eq!(p.size, size, "{}", p.name);
        let s: Vec3 = p.faces().map(|f| m.face_area_vectors[f]).sum();
        assert!((s - n * area).norm() < 1e-13, "{}: {s:?}", p.name);
    }
    // upper-triangular order, orthogonal cells, closed cells, every cell (h³ each)
    let key: Vec<(usize, usize)> = (0..internal).map(|f| (m.owner[f], m.neighbour[f])).collect();
    assert!(key.windows(2).all(|w| w[0] < w[1]));
    assert!(m.non_orthogonality_deg().into_iter().fold(0.0, f64::max) < 1e-5);
    assert!(m.max_closure_error() < 1e-15);
    let h3 = lx * ly * lz / (nx * ny * nz) as f64;
    assert!(m.cell_volumes.iter().all(|v| rel(*v, h3, h3) < 1e-13));
    // cell k·(nx·ny) + j·nx + i sits at the centre of its block
    let c = 2 * nx * ny + nx + 3;
    let want = Vec3::new(3.5 * lx / nx as f64, 1.5 * ly / ny as f64, 2.5 * lz / nz as f64);
    assert!((m.cell_centres[c] - want).norm() < 1e-14);
}

#[test]
fn square_with_tunnel_in_layers() {
    let (a, r0, depth, nz) = (10.0, 1.0, 4.0, 3);
    let m2 = square_with_tunnel(a, r0, 6, 32, RingPlacement::VerticesOnCircle).unwrap();
    let m = square_with_tunnel_3d(a, r0, 6, 32, RingPlacement::VerticesOnCircle, depth, nz).unwrap();
    assert_eq!(m.n_cells(), nz * m2.n_cells());
    let names: Vec<&str> = m.patches.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["tunnel", "left", "right", "top", "bottom", "back", "front"]);
    assert!(rel(m.total_volume(), m2.total_volume() * depth, m2.total_volume() * depth) < 1e-13);
    for (p2, p3) in m2.patches.iter().zip(&m.patches) {
        assert_eq!(p3.size, nz * p2.size);
        let a2: f64 = p2.faces().map(|f| m2.faces[f].area).sum();
        let a3: f64 = p3.faces().map(|f| m.face_area(f)).sum();
        assert!(rel(a3, a2 * depth, a2 * depth) < 1e-13, "{}", p3.name);
    }
    // the layers repeat the 2D non-orthogonality; the faces between layers are orthogonal
    let no2 = m2.non_orthogonality_deg().into_iter().fold(0.0, f64::max);
    let no3 = m.non_orthogonality_deg().into_iter().fold(0.0, f64::max);
    assert!((no2 - no3).abs() < 1e-9, "{no2} vs {no3}");
    assert!(m.max_closure_error() < 1e-13);
}

/// The unit cube with its corner (1, 1, 1) raised to (1, 1, 1 + h): the top face is a non-planar
/// quadrilateral. By hand (see the derivation in the comments):
///
/// * the top face's area vector is ½ (p6 − p4) × (p7 − p5) = (−h/2, −h/2, 1);
/// * its fan about the average point m = (½, ½, 1 + h/4) has triangles of areas a, b, b, a with
///   a = √(h²/16 + 1/4), b = √(5h²/16 + 1/4) and centroids (½, 1/6, 1 + h/12), (5/6, ½, 1 + 5h/12),
///   (½, 5/6, 1 + 5h/12), (1/6, ½, 1 + h/12), so its centre is
///   x = y = (a + 2b)/(3(a + b)), z = 1 + h(a + 5b)/(12(a + b));
/// * the two raised side faces are planar trapezoids of area 1 + h/2 with centroid
///   (½ + h/3, ½ + h/2 + h²/6) / (1 + h/2) in their plane;
/// * the volume (1/3) Σ S·c (the faces close, so the apex drops out) is 1 + h/4, which is also the
///   exact volume under the bilinear surface z = 1 + h x y;
/// * the centre is the pyramid decomposition about the mean of these six face centres.
#[test]
fn distorted_hex_with_a_non_planar_face() {
    let h = 0.37;
    let mut p = unit_cube_points();
    p[6].z += h;
    let m = one_cell(p, hex_faces([0, 1, 2, 3, 4, 5, 6, 7])).unwrap();
    let a = (h * h / 16.0 + 0.25f64).sqrt();
    let b = (5.0 * h * h / 16.0 + 0.25f64).sqrt();
    let x = (a + 2.0 * b) / (3.0 * (a + b));
    let top_c = Vec3::new(x, x, 1.0 + h * (a + 5.0 * b) / (12.0 * (a + b)));
    let top_s = Vec3::new(-h / 2.0, -h / 2.0, 1.0);
    let t = 1.0 + h / 2.0;
    let (u, w) = ((0.5 + h / 3.0) / t, (0.5 + h / 2.0 + h * h / 6.0) / t);
    // bottom, top, y = 0, x = 1, y = 1, x = 0 (hex_faces' order)
    let faces = [
        (Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.0, 0.0, -1.0)),
        (top_c, top_s),
        (Vec3::new(0.5, 0.0, 0.5), Vec3::new(0.0, -1.0, 0.0)),
        (Vec3::new(1.0, u, w), Vec3::new(t, 0.0, 0.0)),
        (Vec3::new(u, 1.0, w), Vec3::new(0.0, t, 0.0)),
        (Vec3::new(0.0, 0.5, 0.5), Vec3::new(-1.0, 0.0, 0.0)),
    ];
    for (f, (c, s)) in faces.iter().enumerate() {
        assert!(
            (m.face_centres[f] - c).norm() < 1e-15,
            "face {f}: {:?} vs {c:?}",
            m.face_centres[f]
        );
        assert!((m.face_area_vectors[f] - s).norm() < 1e-15, "face {f}");
    }
    assert!((m.cell_volumes[0] - (1.0 + h / 4.0)).abs() < 1e-15);
    let e: Vec3 = faces.iter().map(|(c, _)| *c).sum::<Vec3>() / 6.0;
    let (mut num, mut den) = (Vec3::zeros(), 0.0);
    for (c, s) in &faces {
        let pyr = s.dot(&(c - e));
        num += (c * 0.75 + e * 0.25) * pyr;
        den += pyr;
    }
    assert!((m.cell_centres[0] - num / den).norm() < 1e-15);
    // near the exact centroid of the bilinear solid, x̄ = (1/2 + h/6)/(1 + h/4), to O(h²)
    let exact_x = (0.5 + h / 6.0) / (1.0 + h / 4.0);
    assert!((m.cell_centres[0].x - exact_x).abs() < 0.1 * h * h);
    assert!(m.max_closure_error() < 1e-15);
}

/// Two unit cubes side by side: the shared face internal, owner 0 → neighbour 1.
fn two_cubes() -> (Vec<Vec3>, Vec<Vec<usize>>, Vec<usize>, Vec<usize>) {
    let mut p = unit_cube_points();
    p.extend(
        [(2., 0., 0.), (2., 1., 0.), (2., 0., 1.), (2., 1., 1.)]
            .iter()
            .map(|&(x, y, z)| Vec3::new(x, y, z)),
    );
    let a = hex_faces([0, 1, 2, 3, 4, 5, 6, 7]);
    let b = hex_faces([1, 8, 9, 2, 5, 10, 11, 6]);
    // a's face x = 1 (index 3) is b's face x = 1 (index 5, reversed)
    let mut faces = vec![a[3].clone()];
    let mut owner = vec![0];
    for (_, f) in a.iter().enumerate().filter(|(i, _)| *i != 3) {
        faces.push(f.clone());
        owner.push(0);
    }
    for f in b.iter().take(5) {
        faces.push(f.clone());
        owner.push(1);
    }
    (p, faces, owner, vec![1])
}

fn try_two(edit: impl FnOnce(&mut Vec<Vec3>, &mut Vec<Vec<usize>>, &mut Vec<usize>, &mut Vec<usize>)) -> Mesh3Error {
    let (mut p, mut f, mut o, mut n) = two_cubes();
    edit(&mut p, &mut f, &mut o, &mut n);
    let nf = f.len();
    let ni = n.len();
    Mesh3::new(p, &f, o, n, vec![Patch3::new("walls", ni, nf - ni)], 2).unwrap_err()
}

#[test]
fn two_cubes_are_a_mesh() {
    let (p, f, o, n) = two_cubes();
    let m = Mesh3::new(p, &f, o, n, vec![Patch3::new("walls", 1, 10)], 2).unwrap();
    assert!((m.total_volume() - 2.0).abs() < 1e-15);
    assert_eq!(m.cell_faces(0).len(), 6);
    assert_eq!(m.cell_faces(1).len(), 6);
    assert_eq!(m.non_orthogonality_deg(), vec![0.0]);
    assert!((m.cell_centres[1] - Vec3::new(1.5, 0.5, 0.5)).norm() < 1e-15);
    // and through the polyMesh files
    let back = m.to_polymesh().to_mesh_3d().unwrap();
    assert_eq!(back, m);
}

#[test]
fn bad_meshes_are_errors_that_say_what_is_wrong() {
    let cases: Vec<(Mesh3Error, Part, &str)> = vec![
        (
            try_two(|_, f, _, _| f[4][1] = 99),
            Part::Faces,
            "refers to point 99, which does not exist",
        ),
        (
            try_two(|p, _, _, _| p[3].y = f64::NAN),
            Part::Points,
            "point 3 is not finite",
        ),
        (try_two(|_, _, o, _| o[7] = 2), Part::Owner, "owner 2 out of range 0..2"),
        (
            try_two(|_, _, _, n| n[0] = 5),
            Part::Neighbour,
            "neighbour 5 out of range",
        ),
        (
            try_two(|_, _, o, n| (o[0], n[0]) = (1, 0)),
            Part::Neighbour,
            "internal face 0 is not ordered",
        ),
        (
            try_two(|_, f, _, _| f[2] = vec![0, 1]),
            Part::Faces,
            "face 2 has 2 points",
        ),
        (
            try_two(|_, f, _, _| f[2] = vec![0, 1, 1, 5]),
            Part::Faces,
            "face 2 repeats point 1",
        ),
        (
            try_two(|_, f, _, _| f[2].reverse()),
            Part::Cells,
            "in the same direction",
        ),
        (
            try_two(|_, f, _, _| f[2] = vec![0, 1, 2]),
            Part::Cells,
            "cell 0 is not closed",
        ),
        (try_two(|_, _, o, _| o[5] = 1), Part::Cells, "cell 0 is not closed"),
    ];
    for (e, part, text) in cases {
        assert_eq!(e.part, part, "{e}");
        assert!(e.message.contains(text), "`{e}` lacks `{text}`");
    }
}

#[test]
fn too_few_faces_uncovered_faces_and_bad_volumes_are_errors() {
    // fewer than 4 faces: a cell with a lone face
    let (p, mut f, mut o, n) = two_cubes();
    f.push(vec![8, 9, 11]);
    o.push(2);
    let e = Mesh3::new(p, &f, o, n, vec![Patch3::new("walls", 1, 11)], 3).unwrap_err();
    assert!(
        e.message.contains("cell 2 has 1 faces (a polyhedron needs at least 4)"),
        "{e}"
    );
    // patches that do not cover the boundary
    let (p, f, o, n) = two_cubes();
    let e = Mesh3::new(p, &f, o, n, vec![Patch3::new("walls", 1, 9)], 2).unwrap_err();
    assert_eq!(e.part, Part::Patches);
    assert!(e.message.contains("not all boundary faces"), "{e}");
    // every face of a cell turned inward: closed, but a negative volume
    let mut faces = hex_faces([0, 1, 2, 3, 4, 5, 6, 7]);
    faces.iter_mut().for_each(|f| f.reverse());
    let e = one_cell(unit_cube_points(), faces).unwrap_err();
    assert!(
        e.message.contains("negative volume") && e.message.contains("inward"),
        "{e}"
    );
    // a flat cell: zero volume
    let mut p = unit_cube_points();
    p.iter_mut().for_each(|q| q.z = 0.0);
    let e = one_cell(p, hex_faces([0, 1, 2, 3, 4, 5, 6, 7])).unwrap_err();
    assert!(
        e.message.contains("zero area") || e.message.contains("zero or negative volume"),
        "{e}"
    );
    // a tetrahedron with three collinear corners: its face through them has zero area
    let p = vec![
        Vec3::zeros(),
        Vec3::new(1., 0., 0.),
        Vec3::new(2., 0., 0.),
        Vec3::new(0., 0., 1.),
    ];
    let e = one_cell(p, vec![vec![0, 2, 1], vec![0, 1, 3], vec![0, 3, 2], vec![1, 2, 3]]).unwrap_err();
    assert!(e.message.contains("face 0 has zero area"), "{e}");
}

#[test]
fn extrude_refuses_bad_arguments() {
    let m = rectangle(1.0, 1.0, 2, 2).unwrap();
    assert!(extrude(&m, 0.0, 0.0, 1, "back", "front").is_err());
    assert!(extrude(&m, 0.0, 1.0, 0, "back", "front").is_err());
    assert!(extrude(&m, f64::NAN, 1.0, 1, "back", "front").is_err());
    assert!(extrude(&m, 0.0, 1.0, 1, "left", "front").is_err());
    assert!(extrude(&m, 0.0, 1.0, 1, "side", "side").is_err());
    assert!(box_mesh(1.0, 1.0, -1.0, 1, 1, 1).is_err());
}
