//! 3D meshes ([`Mesh3`]): the Gmsh volume reader on hand-written files of every element type in
//! formats 2.2 and 4.1 and on real Gmsh 4.8.4 output, the polyMesh reader on real OpenFOAM v1912
//! output, both against OpenFOAM's own `writeCellCentres` / `writeCellVolumes` (stored output, and
//! live when OpenFOAM is installed), hostile inputs (errors that name the file and the problem, never
//! a panic, proptest-fuzzed).

use coupling::mesh::file::read_mesh_file_3d;
use coupling::mesh::gmsh::parse_msh;
use coupling::mesh::gmsh::{parse_msh_3d, read_msh, read_msh_3d};
use coupling::mesh::mesh3::Mesh3;
use coupling::mesh::openfoam_format::{
    read_polymesh_3d, Format, Location, PatchField, PolyMesh, PolyMeshFiles, VolScalarField, VolVectorField,
};
use coupling::mesh::Vec3;
mod common;
use common::{data, foam_app_available, foam_command, fuzz_config, mutate, op, run_foam};
use proptest::prelude::*;
use std::path::Path;

fn patch_sizes(m: &Mesh3) -> Vec<(&str, usize)> {
    m.patches.iter().map(|p| (p.name.as_str(), p.size)).collect()
}

// ------------------------------------------------------------------------------------------------
// hand-written Gmsh files
// ------------------------------------------------------------------------------------------------

/// One element of a hand-written file: Gmsh type, physical tag, elementary entity, node tags.
struct Elem {
    ty: i64,
    phys: i64,
    entity: i64,
    nodes: Vec<u64>,
}

fn el(ty: i64, phys: i64, entity: i64, nodes: &[u64]) -> Elem {
    Elem {
        ty,
        phys,
        entity,
        nodes: nodes.to_vec(),
    }
}

fn dim_of(ty: i64) -> i64 {
    match ty {
        15 => 0,
        1 => 1,
        2 | 3 => 2,
        _ => 3,
    }
}

fn names_section(names: &[(i64, i64, &str)]) -> String {
    let mut s = format!("$PhysicalNames\n{}\n", names.len());
    for (d, t, n) in names {
        s += &format!("{d} {t} \"{n}\"\n");
    }
    s + "$EndPhysicalNames\n"
}

/// The file in msh 2.2 ASCII.
fn msh22(nodes: &[(u64, [f64; 3])], names: &[(i64, i64, &str)], elems: &[Elem]) -> String {
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n") + &names_section(names);
    s += &format!("$Nodes\n{}\n", nodes.len());
    for (t, [x, y, z]) in nodes {
        s += &format!("{t} {x} {y} {z}\n");
    }
    s += &format!("$EndNodes\n$Elements\n{}\n", elems.len());
    for (i, e) in elems.iter().enumerate() {
        let n: Vec<String> = e.nodes.iter().map(|v| v.to_string()).collect();
        s += &format!("{} {} 2 {} {} {}\n", i + 1, e.ty, e.phys, e.entity, n.join(" "));
    }
    s + "$EndElements\n"
}

/// The same file in msh 4.1 ASCII: one entity per (dimension, entity tag) carrying the physical
/// tag of its elements, one node block, one element block per run of (entity, type).
fn msh41(nodes: &[(u64, [f64; 3])], names: &[(i64, i64, &str)], elems: &[Elem]) -> String {
    let mut entities: Vec<(i64, i64, i64)> = Vec::new();
    for e in elems {
        let k = (dim_of(e.ty), e.entity, e.phys);
        if !entities.iter().any(|x| (x.0, x.1) == (k.0, k.1)) {
            entities.push(k);
        }
    }
    let count = |d: i64| entities.iter().filter(|x| x.0 == d).count();
    let mut s = String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n") + &names_section(names);
    s += &format!("$Entities\n{} {} {} {}\n", count(0), count(1), count(2), count(3));
    for d in 0..4 {
        for (_, t, p) in entities.iter().filter(|x| x.0 == d) {
            let bbox = if d == 0 { "0 0 0" } else { "0 0 0 0 0 0" };
            let bound = if d == 0 { "" } else { " 0" };
            s += &format!("{t} {bbox} 1 {p}{bound}\n");
        }
    }
    let max = nodes.iter().map(|n| n.0).max().unwrap_or(0);
    s += &format!(
        "$EndEntities\n$Nodes\n1 {} 1 {max}\n3 1 0 {}\n",
        nodes.len(),
        nodes.len()
    );
    for (t, _) in nodes {
        s += &format!("{t}\n");
    }
    for (_, [x, y, z]) in nodes {
        s += &format!("{x} {y} {z}\n");
    }
    let mut blocks: Vec<(i64, i64, Vec<usize>)> = Vec::new();
    for (i, e) in elems.iter().enumerate() {
        match blocks.last_mut() {
            Some(b) if (b.0, b.1) == (e.entity, e.ty) => b.2.push(i),
            _ => blocks.push((e.entity, e.ty, vec![i])),
        }
    }
    s += &format!(
        "$EndNodes\n$Elements\n{} {} 1 {}\n",
        blocks.len(),
        elems.len(),
        elems.len()
    );
    for (entity, ty, list) in &blocks {
        s += &format!("{} {entity} {ty} {}\n", dim_of(*ty), list.len());
        for &i in list {
            let n: Vec<String> = elems[i].nodes.iter().map(|v| v.to_string()).collect();
            s += &format!("{} {}\n", i + 1, n.join(" "));
        }
    }
    s + "$EndElements\n"
}

/// A hexahedron (the unit cube), a pyramid on its x = 1 face (apex (1.5, 0.5, 0.5)), a tetrahedron
/// on one of the pyramid's triangles (numbered in mirror image), a prism on the cube's y = 1 face,
/// the hexahedron listed twice (a second physical volume), an unused node, a line and a point
/// element; the cube's x = 0 face in the physical surface `inlet`, two of the tetrahedron's faces in
/// `apex`. `distort` moves two corners of the cube: (1, 1, 1) out to (1.1, 1.15, 1.3) and (0, 0, 1)
/// in to (0.45, 0.4, 0.6), which makes faces non-planar and the hexahedron non-convex.
/// A hand-written file: nodes (tag, coordinates), physical names (dimension, tag, name), elements.
type HandMesh = (Vec<(u64, [f64; 3])>, Vec<(i64, i64, &'static str)>, Vec<Elem>);

fn mixed(distort: bool) -> HandMesh {
    let mut nodes = vec![
        (1, [0.0, 0.0, 0.0]),
        (2, [1.0, 0.0, 0.0]),
        (3, [1.0, 1.0, 0.0]),
        (4, [0.0, 1.0, 0.0]),
        (5, [0.0, 0.0, 1.0]),
        (6, [1.0, 0.0, 1.0]),
        (7, [1.0, 1.0, 1.0]),
        (8, [0.0, 1.0, 1.0]),
        (9, [1.5, 0.5, 0.5]),
        (10, [1.5, 0.5, -0.5]),
        (11, [0.0, 2.0, 0.0]),
        (12, [0.0, 2.0, 1.0]),
        (13, [5.0, 5.0, 5.0]),
    ];
    if distort {
        nodes[6].1 = [1.1, 1.15, 1.3];
        nodes[4].1 = [0.45, 0.4, 0.6];
    }
    let names = vec![(2, 1, "inlet"), (2, 2, "apex"), (3, 10, "rock"), (3, 11, "rock2")];
    let elems = vec![
        el(15, 3, 1, &[1]),
        el(1, 3, 1, &[1, 2]),
        el(3, 1, 1, &[1, 4, 8, 5]),
        el(2, 2, 2, &[2, 10, 9]),
        el(2, 2, 2, &[3, 9, 10]),
        el(5, 10, 1, &[1, 2, 3, 4, 5, 6, 7, 8]),
        el(7, 10, 1, &[2, 3, 7, 6, 9]),
        el(4, 10, 1, &[3, 2, 9, 10]),
        el(6, 10, 1, &[4, 3, 11, 8, 7, 12]),
        el(5, 11, 2, &[1, 2, 3, 4, 5, 6, 7, 8]),
    ];
    (nodes, names, elems)
}

fn mixed_files(distort: bool) -> [String; 2] {
    let (n, p, e) = mixed(distort);
    [msh22(&n, &p, &e), msh41(&n, &p, &e)]
}

#[test]
fn gmsh_3d_mixed_mesh_pairs_internal_faces() {
    let [a, b] = mixed_files(false);
    let m = parse_msh_3d(a.as_bytes(), "mixed_22.msh").unwrap();
    assert!(m == parse_msh_3d(b.as_bytes(), "mixed_41.msh").unwrap());
    assert_eq!(m.n_cells(), 4, "the repeated hexahedron is merged");
    assert_eq!(m.points.len(), 12, "the unused node is dropped");
    // hexahedron–pyramid, hexahedron–prism, pyramid–tetrahedron
    assert_eq!(m.n_internal_faces(), 3);
    let pairs: Vec<(usize, usize)> = (0..3).map(|f| (m.owner[f], m.neighbour[f])).collect();
    assert_eq!(pairs, [(0, 1), (0, 3), (1, 2)]);
    assert_eq!(patch_sizes(&m), [("inlet", 1), ("apex", 2), ("defaultFaces", 11)]);
    let want = [
        (1.0, [0.5, 0.5, 0.5]),
        (1.0 / 6.0, [1.125, 0.5, 0.5]),
        (1.0 / 12.0, [1.25, 0.5, 0.0]),
        (0.5, [1.0 / 3.0, 4.0 / 3.0, 0.5]),
    ];
    for (c, (v, x)) in want.iter().enumerate() {
        assert!((m.cell_volumes[c] - v).abs() < 1e-15, "cell {c}: {}", m.cell_volumes[c]);
        assert!((m.cell_centres[c] - Vec3::from(*x)).norm() < 1e-15, "cell {c}");
    }
    assert!((m.total_volume() - 1.75).abs() < 1e-15);
    assert!(m.max_closure_error() < 1e-15);
    // the inlet face points out of the cube (−x), whatever the surface element's node order
    let f = m.patches[0].start;
    assert!((m.face_area_vectors[f] - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-15);
}

/// Two tetrahedra on either side of the triangle (1, 2, 3), which is also an element of a physical
/// surface: it stays one internal face and makes no patch; the outer faces go to `defaultFaces`.
#[test]
fn gmsh_3d_physical_surface_on_an_internal_face_makes_no_patch() {
    let nodes = [
        (1, [0.0, 0.0, 0.0]),
        (2, [1.0, 0.0, 0.0]),
        (3, [0.0, 1.0, 0.0]),
        (4, [0.0, 0.0, 1.0]),
        (5, [0.0, 0.0, -1.0]),
    ];
    let e = [
        el(2, 7, 1, &[1, 2, 3]),
        el(4, 1, 1, &[1, 2, 3, 4]),
        el(4, 1, 1, &[1, 3, 2, 5]),
    ];
    for text in [
        msh22(&nodes, &[(2, 7, "inside")], &e),
        msh41(&nodes, &[(2, 7, "inside")], &e),
    ] {
        let m = parse_msh_3d(text.as_bytes(), "inside.msh").unwrap();
        assert_eq!((m.n_internal_faces(), m.owner[0], m.neighbour[0]), (1, 0, 1));
        assert_eq!(patch_sizes(&m), [("defaultFaces", 6)]);
        assert!((m.total_volume() - 1.0 / 3.0).abs() < 1e-15);
    }
}

/// The affine map x ↦ A x + b that shears and stretches the reference elements.
fn affine(p: [f64; 3]) -> [f64; 3] {
    let a = [[1.2, 0.3, 0.1], [0.1, 0.9, -0.2], [0.05, 0.2, 1.1]];
    let b = [0.5, -0.3, 2.0];
    let mut q = b;
    for i in 0..3 {
        for j in 0..3 {
            q[i] += a[i][j] * p[j];
        }
    }
    q
}

const AFFINE_DET: f64 = 1.2 * (0.9 * 1.1 + 0.2 * 0.2) - 0.3 * (0.1 * 1.1 + 0.2 * 0.05) + 0.1 * (0.1 * 0.2 - 0.9 * 0.05);

/// Each element type alone, as the affine image of its reference element, in both node orders
/// (Gmsh's and its mirror image) and both formats: the volume is det(A) times the reference volume,
/// the centre the image of the reference centroid (faces stay planar under an affine map).
#[test]
fn gmsh_3d_each_element_type_both_formats() {
    type Ref = (i64, Vec<[f64; 3]>, Vec<u64>, f64, [f64; 3]);
    let cube = vec![
        [0., 0., 0.],
        [1., 0., 0.],
        [1., 1., 0.],
        [0., 1., 0.],
        [0., 0., 1.],
        [1., 0., 1.],
        [1., 1., 1.],
        [0., 1., 1.],
    ];
    let refs: Vec<Ref> = vec![
        (
            4,
            vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
            vec![2, 1, 3, 4],
            1.0 / 6.0,
            [0.25; 3],
        ),
        (5, cube, vec![4, 3, 2, 1, 8, 7, 6, 5], 1.0, [0.5; 3]),
        (
            6,
            vec![
                [0., 0., 0.],
                [1., 0., 0.],
                [0., 1., 0.],
                [0., 0., 1.],
                [1., 0., 1.],
                [0., 1., 1.],
            ],
            vec![2, 1, 3, 5, 4, 6],
            0.5,
            [1.0 / 3.0, 1.0 / 3.0, 0.5],
        ),
        (
            7,
            vec![[-1., -1., 0.], [1., -1., 0.], [1., 1., 0.], [-1., 1., 0.], [0., 0., 1.]],
            vec![4, 3, 2, 1, 5],
            4.0 / 3.0,
            [0.0, 0.0, 0.25],
        ),
    ];
    for (ty, pts, mirror, v, c) in refs {
        let nodes: Vec<(u64, [f64; 3])> = pts
            .iter()
            .enumerate()
            .map(|(i, p)| (i as u64 + 1, affine(*p)))
            .collect();
        let gmsh_order: Vec<u64> = (1..=pts.len() as u64).collect();
        for order in [gmsh_order, mirror] {
            let e = [el(ty, 1, 1, &order)];
            for text in [msh22(&nodes, &[], &e), msh41(&nodes, &[], &e)] {
                let m = parse_msh_3d(text.as_bytes(), "one.msh").unwrap();
                assert_eq!(m.n_cells(), 1);
                assert_eq!(m.n_internal_faces(), 0);
                assert_eq!(patch_sizes(&m), [("defaultFaces", m.n_faces())]);
                let want_v = AFFINE_DET * v;
                assert!(
                    (m.cell_volumes[0] - want_v).abs() < 1e-14 * want_v,
                    "type {ty}: {}",
                    m.cell_volumes[0]
                );
                assert!((m.cell_centres[0] - Vec3::from(affine(c))).norm() < 1e-14, "type {ty}");
                assert!(m.max_closure_error() < 1e-15);
            }
        }
    }
}

// ------------------------------------------------------------------------------------------------
// real Gmsh files
// ------------------------------------------------------------------------------------------------

/// Gmsh 4.8.4's tetrahedral block with a cylindrical tunnel (`gmsh_4.8.4_3d/block.geo`) in 2.2,
/// 4.1 and 4.1 binary: the same mesh; the volume of the block less the faceted tunnel; the patches.
#[test]
fn gmsh_3d_real_block_with_tunnel() {
    let a = read_msh_3d(&data("gmsh_4.8.4_3d/block_22.msh")).unwrap();
    assert!(read_msh_3d(&data("gmsh_4.8.4_3d/block_41.msh")).unwrap() == a);
    // the ASCII files carry 16 digits, the binary one the exact coordinates
    let b = read_msh_3d(&data("gmsh_4.8.4_3d/block_41_bin.msh")).unwrap();
    assert_eq!(
        (b.n_cells(), b.n_faces(), b.n_internal_faces()),
        (a.n_cells(), a.n_faces(), a.n_internal_faces())
    );
    assert!(a.owner == b.owner && a.neighbour == b.neighbour && a.face_point_list == b.face_point_list);
    assert!(a.patches == b.patches);
    for c in 0..a.n_cells() {
        assert!((a.cell_volumes[c] - b.cell_volumes[c]).abs() < 1e-13 * a.cell_volumes[c]);
        assert!((a.cell_centres[c] - b.cell_centres[c]).norm() < 1e-14);
    }
    assert_eq!(a.n_cells(), 1092);
    let names: Vec<&str> = a.patches.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["tunnel", "left", "right", "bottom", "top", "back", "front"]);
    // the block less a cylinder of radius 0.35 m (its coarse facets cut the circle: within 10 %)
    let tunnel = std::f64::consts::PI * 0.35 * 0.35;
    let v = a.total_volume();
    assert!(v > 4.0 - tunnel && v < 4.0 - 0.9 * tunnel, "{v}");
    // the sides are flat: each patch's area vectors sum to its area along its normal (front and back
    // less the tunnel's facets)
    for (name, n) in [
        ("left", Vec3::new(-1., 0., 0.)),
        ("top", Vec3::new(0., 1., 0.)),
        ("front", Vec3::new(0., 0., 1.)),
    ] {
        let p = a.patch(name).unwrap();
        let s: Vec3 = p.faces().map(|f| a.face_area_vectors[f]).sum();
        assert!((s - n * s.norm()).norm() < 1e-12, "{name}");
        let area = s.norm();
        match name {
            "front" => assert!(area > 4.0 - tunnel && area < 4.0 - 0.9 * tunnel, "{name}: {area}"),
            _ => assert!((area - 2.0).abs() < 1e-12, "{name}: {area}"),
        }
    }
    // the tunnel's outward area vectors (pointing into the tunnel) sum to zero
    let t: Vec3 = a.patch("tunnel").unwrap().faces().map(|f| a.face_area_vectors[f]).sum();
    assert!(t.norm() < 1e-12);
    assert!(a.max_closure_error() < 1e-14);
    assert!(read_mesh_file_3d(&data("gmsh_4.8.4_3d/block_41.msh")).unwrap() == a);
}

/// The one-layer extrusions the 2D reader reads as plane meshes, read in 3D: the same cells in the
/// same order, volumes and (x, y) centres; and the extrusions the 2D reader refuses (two layers,
/// tetrahedra, slanted) read in 3D with the volume of the 1 × 1 × 0.1 block.
#[test]
fn gmsh_3d_reads_the_extruded_files() {
    let dir = "gmsh_4.8.4_extruded";
    for f in [
        "tunnel_prism_22.msh",
        "tunnel_hex_22.msh",
        "tunnel_hex_41_bin.msh",
        "tunnel_prism_41.msh",
    ] {
        let m2 = read_msh(&data(&format!("{dir}/{f}")), 1.0).unwrap();
        let m3 = read_msh_3d(&data(&format!("{dir}/{f}"))).unwrap();
        assert_eq!(m3.n_cells(), m2.n_cells(), "{f}");
        for c in 0..m2.n_cells() {
            assert!(
                (m3.cell_volumes[c] - m2.cell_volumes[c]).abs() < 1e-12 * m2.cell_volumes[c],
                "{f} {c}"
            );
            let d = (m3.cell_centres[c].xy() - m2.cell_centres[c]).norm();
            assert!(d < 1e-12, "{f} {c}: {d}");
        }
        assert_eq!(m3.n_internal_faces(), m2.n_internal_faces, "{f}");
    }
    for (f, cells) in [
        ("two_layers_22.msh", 8),
        ("two_layers_41.msh", 8),
        ("tets_22.msh", 0),
        ("tilted_22.msh", 4),
    ] {
        let m = read_msh_3d(&data(&format!("{dir}/{f}"))).unwrap();
        assert!(cells == 0 || m.n_cells() == cells, "{f}: {}", m.n_cells());
        assert!((m.total_volume() - 0.1).abs() < 1e-14, "{f}: {}", m.total_volume());
        assert!(m.max_closure_error() < 1e-14, "{f}");
    }
}

// ------------------------------------------------------------------------------------------------
// against OpenFOAM
// ------------------------------------------------------------------------------------------------

/// The largest differences between our geometry and OpenFOAM's `C` and `V` in `case/0`: cell
/// centres over the cell size V^(1/3), volumes relative, boundary face centres (the patch values of
/// `C`) over the size of the face's cell.
#[derive(Debug, Default, Clone, Copy)]
struct Diff {
    centre: f64,
    volume: f64,
    face_centre: f64,
}

fn against_foam_fields(m: &Mesh3, case: &Path) -> Diff {
    let sizes: Vec<(&str, usize)> = patch_sizes(m);
    let c = VolVectorField::read_checked(&case.join("0/C"), m.n_cells(), &sizes).unwrap();
    let v = VolScalarField::read_checked(&case.join("0/V"), m.n_cells(), &sizes).unwrap();
    let (cc, vv) = (c.internal.expand(m.n_cells()), v.internal.expand(m.n_cells()));
    let mut d = Diff::default();
    for i in 0..m.n_cells() {
        let h = vv[i].cbrt();
        d.centre = d.centre.max((m.cell_centres[i] - Vec3::from(cc[i])).norm() / h);
        d.volume = d.volume.max((m.cell_volumes[i] - vv[i]).abs() / vv[i]);
    }
    for p in &m.patches {
        match c.patch(&p.name) {
            Some(PatchField::Empty) => continue,
            Some(f) => {
                let vals = f.value().unwrap().expand(p.size);
                for (k, face) in p.faces().enumerate() {
                    let h = vv[m.owner[face]].cbrt();
                    d.face_centre = d
                        .face_centre
                        .max((m.face_centres[face] - Vec3::from(vals[k])).norm() / h);
                }
            }
            None => panic!("no patch {} in {}", p.name, case.display()),
        }
    }
    d
}

fn assert_round_off(d: Diff, what: &str) {
    println!(
        "{what}: max |ΔC|/h = {:.2e}, max |ΔV|/V = {:.2e}, max |ΔCf|/h = {:.2e}",
        d.centre, d.volume, d.face_centre
    );
    assert!(
        d.centre < 1e-13 && d.volume < 1e-13 && d.face_centre < 1e-13,
        "{what}: {d:?}"
    );
}

/// The largest distance of a face's points from the plane through its centre normal to its area
/// vector, over the square root of its area: zero when every face is planar.
fn max_warp(m: &Mesh3) -> f64 {
    (0..m.n_faces())
        .map(|f| {
            let n = m.face_area_vectors[f] / m.face_area(f);
            let w = m
                .face(f)
                .iter()
                .map(|&p| (m.points[p] - m.face_centres[f]).dot(&n).abs())
                .fold(0.0, f64::max);
            w / m.face_area(f).sqrt()
        })
        .fold(0.0, f64::max)
}

/// A skewed, graded 5 × 4 × 3 block whose corners are not coplanar and with an arc edge (every cell
/// face warped), as `blockMesh` makes it; the same text as `tests/data/blockmesh3d_v1912_*`.
const BLOCK_MESH_DICT: &str = "scale 1;
vertices ( (0 0 0) (3 0.2 0.1) (2.6 2.1 -0.2) (0.3 1.7 0)
           (0.2 -0.1 1.5) (3.3 0.4 1.2) (2.4 2.5 1.9) (-0.1 1.8 1.4) );
blocks ( hex (0 1 2 3 4 5 6 7) (5 4 3) simpleGrading (3 0.5 2) );
edges ( arc 4 5 (1.7 -0.6 1.5) );
boundary (
  left { type patch; faces ((0 4 7 3)); }
  right { type patch; faces ((1 2 6 5)); }
  bottom { type wall; faces ((0 1 5 4)); }
  top { type patch; faces ((3 7 6 2)); }
  back { type patch; faces ((0 3 2 1)); }
  front { type patch; faces ((4 5 6 7)); }
);
";

fn check_block_case(case: &Path, what: &str) -> Mesh3 {
    let m = read_polymesh_3d(case).unwrap();
    assert_eq!(m.n_cells(), 60);
    assert_eq!(
        patch_sizes(&m),
        [
            ("left", 12),
            ("right", 12),
            ("bottom", 15),
            ("top", 15),
            ("back", 20),
            ("front", 20)
        ]
    );
    assert_eq!(m.patch("bottom").unwrap().kind, "wall");
    let warp = max_warp(&m);
    assert!(warp > 1e-3, "{what}: the faces should be warped ({warp})");
    let no = m.non_orthogonality_deg().into_iter().fold(0.0, f64::max);
    // checkMesh on this case: max non-orthogonality 24.52°
    assert!((no - 24.522_441_321_102_61).abs() < 1e-9, "{what}: {no}");
    assert_round_off(against_foam_fields(&m, case), what);
    m
}

/// Real v1912 output stored in tests/data: blockMesh, then `writeCellCentres` and
/// `writeCellVolumes` (writePrecision 17), ASCII and binary; runs without OpenFOAM.
#[test]
fn blockmesh_3d_against_stored_v1912_output() {
    let a = check_block_case(&data("blockmesh3d_v1912_ascii"), "stored ascii");
    let b = check_block_case(&data("blockmesh3d_v1912_binary"), "stored binary");
    assert!(a == b, "the ASCII and the binary case give the same mesh");
    let dict = std::fs::read_to_string(data("blockmesh3d_v1912_ascii/system/blockMeshDict")).unwrap();
    assert!(
        dict.contains(BLOCK_MESH_DICT),
        "the stored case was made from BLOCK_MESH_DICT"
    );
}

/// Gmsh 4.8.4's tetrahedral block converted by v1912's `gmshToFoam`, with `writeCellCentres` and
/// `writeCellVolumes`, stored in tests/data: our Gmsh reader and our polyMesh reader of gmshToFoam's
/// mesh both agree with OpenFOAM's geometry; gmshToFoam keeps the cells in file order.
#[test]
fn gmsh_3d_against_stored_gmsh_to_foam_output() {
    let case = data("gmsh_4.8.4_3d/foam_v1912");
    let theirs = read_polymesh_3d(&case).unwrap();
    assert_round_off(against_foam_fields(&theirs, &case), "gmshToFoam's mesh");
    let ours = read_msh_3d(&data("gmsh_4.8.4_3d/block_22.msh")).unwrap();
    compare_with_gmsh_to_foam(&ours, &theirs, &case, "block_22.msh");
}

/// Ours against gmshToFoam's mesh of the same file: the same cells (centres, volumes against `C`
/// and `V`), the same number of internal faces, the same patches.
fn compare_with_gmsh_to_foam(ours: &Mesh3, theirs: &Mesh3, case: &Path, what: &str) {
    assert_eq!(ours.n_cells(), theirs.n_cells(), "{what}");
    assert_eq!(ours.n_internal_faces(), theirs.n_internal_faces(), "{what}");
    let mut a = patch_sizes(ours);
    let mut b = patch_sizes(theirs);
    a.sort();
    b.sort();
    assert_eq!(a, b, "{what}");
    let c = VolVectorField::read(&case.join("0/C"))
        .unwrap()
        .internal
        .expand(ours.n_cells());
    let v = VolScalarField::read(&case.join("0/V"))
        .unwrap()
        .internal
        .expand(ours.n_cells());
    let mut d = Diff::default();
    for i in 0..ours.n_cells() {
        d.centre = d
            .centre
            .max((ours.cell_centres[i] - Vec3::from(c[i])).norm() / v[i].cbrt());
        d.volume = d.volume.max((ours.cell_volumes[i] - v[i]).abs() / v[i]);
    }
    assert_round_off(d, &format!("{what} (our Gmsh reader)"));
}

fn require_openfoam() -> bool {
    std::env::var("SEEPDEM_REQUIRE_OPENFOAM").is_ok_and(|v| v == "1")
}

/// Skip (printing why) when OpenFOAM's `apps` are missing, or fail when
/// `SEEPDEM_REQUIRE_OPENFOAM=1` says they must be there.
fn skip_without(test: &str, apps: &[&str]) -> bool {
    for app in apps {
        if let Err(why) = foam_app_available(app) {
            if require_openfoam() {
                panic!("{test}: OpenFOAM is required (SEEPDEM_REQUIRE_OPENFOAM=1): {why}");
            }
            println!("SKIPPED {test}: {why}");
            return true;
        }
    }
    false
}

/// A case directory with controlDict (`format`, writePrecision 17), fvSchemes and fvSolution.
fn foam_case(case: &Path, format: &str) {
    let head = |obj: &str| format!("FoamFile {{ version 2.0; format ascii; class dictionary; object {obj}; }}\n");
    std::fs::create_dir_all(case.join("system")).unwrap();
    std::fs::create_dir_all(case.join("0")).unwrap();
    let files = [
        (
            "controlDict",
            format!(
                "application laplacianFoam; startFrom startTime; startTime 0; stopAt endTime; endTime 1;\n\
                 deltaT 1; writeControl timeStep; writeInterval 1; writeFormat {format};\n\
                 writePrecision 17; writeCompression off; timeFormat general; timePrecision 6;\n"
            ),
        ),
        (
            "fvSchemes",
            "ddtSchemes { default Euler; } gradSchemes { default Gauss linear; } divSchemes { default none; } \
             laplacianSchemes { default Gauss linear corrected; } interpolationSchemes { default linear; } \
             snGradSchemes { default corrected; }\n"
                .to_string(),
        ),
        ("fvSolution", "solvers { }\n".to_string()),
    ];
    for (name, body) in files {
        std::fs::write(case.join("system").join(name), head(name) + &body).unwrap();
    }
}

fn write_centres_and_volumes(case: &Path) {
    run_foam(case, "postProcess", &["-func", "writeCellCentres", "-time", "0"]);
    run_foam(case, "postProcess", &["-func", "writeCellVolumes", "-time", "0"]);
}

/// The warped, graded blockMesh block made by OpenFOAM now, in ASCII and in binary: our polyMesh
/// reader's geometry against `writeCellCentres` / `writeCellVolumes`. Skipped (with the reason)
/// without OpenFOAM unless `SEEPDEM_REQUIRE_OPENFOAM=1`.
#[test]
fn blockmesh_3d_against_openfoam() {
    if skip_without("blockmesh_3d_against_openfoam", &["blockMesh", "postProcess"]) {
        return;
    }
    for format in ["ascii", "binary"] {
        let dir = tempfile::tempdir().unwrap();
        let case = dir.path();
        foam_case(case, format);
        let head = "FoamFile { version 2.0; format ascii; class dictionary; object blockMeshDict; }\n";
        std::fs::write(case.join("system/blockMeshDict"), format!("{head}{BLOCK_MESH_DICT}")).unwrap();
        run_foam(case, "blockMesh", &[]);
        write_centres_and_volumes(case);
        let m = check_block_case(case, &format!("blockMesh now, {format}"));
        assert!(m == read_polymesh_3d(&data(&format!("blockmesh3d_v1912_{format}"))).unwrap());
    }
}

/// Gmsh files converted by OpenFOAM's `gmshToFoam` now (it reads msh 2.2): Gmsh 4.8.4's tetrahedral
/// block, and the hand-written mixed mesh (hexahedron, pyramid, tetrahedron, prism) with two corners
/// moved so that faces are non-planar and the hexahedron non-convex. Our Gmsh reader and our polyMesh
/// reader of gmshToFoam's output against `writeCellCentres` / `writeCellVolumes`. Skipped (with the
/// reason) without OpenFOAM unless `SEEPDEM_REQUIRE_OPENFOAM=1`.
#[test]
fn gmsh_3d_against_gmsh_to_foam() {
    if skip_without("gmsh_3d_against_gmsh_to_foam", &["gmshToFoam", "postProcess"]) {
        return;
    }
    // gmshToFoam neither merges an element listed twice (the hexahedron in a second physical
    // volume) nor turns a tetrahedron numbered in mirror image: its mesh has a cell whose faces do
    // not close consistently, which our polyMesh reader refuses (our Gmsh reader merges the one and
    // turns the other); the comparison drops the repeated hexahedron and numbers the tetrahedron in
    // Gmsh's order
    let (n, p, mut e) = mixed(true);
    e.pop();
    let mirrored = msh22(&n, &p, &e);
    e[7].nodes = vec![2, 3, 9, 10];
    let files = [
        (
            "block_22.msh",
            std::fs::read(data("gmsh_4.8.4_3d/block_22.msh")).unwrap(),
        ),
        ("mixed_distorted_22.msh", msh22(&n, &p, &e).into_bytes()),
        ("mixed_mirrored_tet_22.msh", mirrored.into_bytes()),
    ];
    for (name, bytes) in files {
        let dir = tempfile::tempdir().unwrap();
        let case = dir.path().join("case");
        foam_case(&case, "ascii");
        let msh = dir.path().join(name);
        std::fs::write(&msh, &bytes).unwrap();
        let out = foam_command("gmshToFoam")
            .arg("-case")
            .arg(&case)
            .arg(&msh)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "gmshToFoam failed:\n{}",
            String::from_utf8_lossy(&out.stdout)
        );
        if name == "mixed_mirrored_tet_22.msh" {
            let e = read_polymesh_3d(&case).unwrap_err();
            assert!(e.message.contains("cell 2: two of its faces run along edge"), "{e}");
            assert!(e.file.ends_with("constant/polyMesh"), "{e}");
            assert!(read_msh_3d(&msh).is_ok());
            continue;
        }
        write_centres_and_volumes(&case);
        let theirs = read_polymesh_3d(&case).unwrap();
        assert_round_off(
            against_foam_fields(&theirs, &case),
            &format!("{name}: gmshToFoam's mesh"),
        );
        let ours = read_msh_3d(&msh).unwrap();
        if name.starts_with("mixed") {
            assert!(max_warp(&ours) > 0.05, "the distorted mesh should have warped faces");
        }
        compare_with_gmsh_to_foam(&ours, &theirs, &case, name);
    }
}

// ------------------------------------------------------------------------------------------------
// hostile inputs
// ------------------------------------------------------------------------------------------------

fn block_polymesh() -> PolyMesh {
    PolyMesh::read_case(&data("blockmesh3d_v1912_ascii")).unwrap()
}

/// What `to_mesh_3d` says about a polyMesh edited in code: the file of the part that is wrong (the
/// polyMesh directory for a cell as a whole) and the entry.
#[test]
fn polymesh_3d_errors_name_the_file_and_the_entry() {
    type Edit = fn(&mut PolyMesh);
    let cases: [(Edit, &str, &str); 7] = [
        (
            |p| p.faces[10][2] = 999,
            "faces",
            "face 10 refers to point 999, which does not exist (0..120)",
        ),
        (|p| p.points[7][1] = f64::NAN, "points", "point 7 is not finite"),
        (|p| p.owner[200] = 60, "owner", "face 200: owner 60 out of range 0..60"),
        (
            |p| p.neighbour[3] = p.owner[3],
            "neighbour",
            "internal face 3 is not ordered",
        ),
        (
            |p| p.patches[1].start_face += 1,
            "boundary",
            "patch `right` starts at face",
        ),
        (|p| p.faces[5].truncate(3), "", "is not closed"),
        (|p| p.faces[5].reverse(), "", "in the same direction"),
    ];
    for (edit, file, text) in cases {
        let mut pm = block_polymesh();
        edit(&mut pm);
        let e = pm.to_mesh_3d().unwrap_err();
        let want = if file.is_empty() {
            pm.source.clone()
        } else {
            format!("{}/{file}", pm.source)
        };
        assert_eq!(e.file, want, "{e}");
        assert!(e.message.contains(text), "`{e}` lacks `{text}`");
    }
    // a cell without faces: too few
    let mut pm = block_polymesh();
    pm.n_cells += 1;
    let e = pm.to_mesh_3d().unwrap_err();
    assert!(
        e.message
            .contains("cell 60 has 0 faces (a polyhedron needs at least 4)"),
        "{e}"
    );
    // a pyramid with its apex in its base: closed, faces of non-zero area, zero volume
    let pm = PolyMesh {
        points: vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.], [0.5, 0.5, 0.]],
        faces: vec![
            vec![0, 3, 2, 1],
            vec![0, 1, 4],
            vec![1, 2, 4],
            vec![2, 3, 4],
            vec![3, 0, 4],
        ],
        owner: vec![0; 5],
        neighbour: vec![],
        patches: vec![coupling::mesh::openfoam_format::PolyPatch {
            name: "walls".into(),
            kind: "wall".into(),
            n_faces: 5,
            start_face: 0,
            in_groups: vec![],
        }],
        n_cells: 1,
        source: "flat".into(),
    };
    let e = pm.to_mesh_3d().unwrap_err();
    assert_eq!(e.file, "flat");
    assert!(e.message.contains("cell 0 has zero or negative volume"), "{e}");
}

/// The same from files: a written case whose first internal face has owner and neighbour swapped,
/// and a points file with a NaN.
#[test]
fn polymesh_3d_file_errors_name_the_file() {
    let mut pm = block_polymesh();
    let (o, n) = (pm.owner[0], pm.neighbour[0]);
    (pm.owner[0], pm.neighbour[0]) = (n, o);
    let dir = tempfile::tempdir().unwrap();
    let poly = dir.path().join("constant/polyMesh");
    pm.write(&poly, Format::Binary).unwrap();
    let e = read_polymesh_3d(dir.path()).unwrap_err();
    assert_eq!(e.file, format!("{}/neighbour", poly.display()));
    assert!(
        e.message
            .contains("internal face 0 is not ordered: its owner 1 is not below its neighbour 0"),
        "{e}"
    );
    let e = read_mesh_file_3d(dir.path()).unwrap_err();
    assert!(e.message.contains("is not ordered"), "{e}");
    let case = data("blockmesh3d_v1912_ascii/constant/polyMesh");
    let r = |n: &str| std::fs::read(case.join(n)).unwrap();
    let mut files = PolyMeshFiles {
        points: r("points"),
        faces: r("faces"),
        owner: r("owner"),
        neighbour: r("neighbour"),
        boundary: r("boundary"),
    };
    let text = String::from_utf8(files.points.clone()).unwrap();
    let line = text.lines().position(|l| l == "(0 0 0)").unwrap() + 1;
    files.points = text.replacen("(0 0 0)", "(0 nan 0)", 1).into_bytes();
    let e = PolyMesh::parse("case", &files).unwrap_err();
    assert_eq!(
        (e.file.as_str(), e.location),
        ("case/points", Location::Line(line)),
        "{e}"
    );
    assert!(e.message.contains("not finite"), "{e}");
}

/// The first 1-based line of `text` that starts with `prefix`.
fn line_starting(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

fn tets(nodes: &[(u64, [f64; 3])], elems: &[&[u64]]) -> String {
    let e: Vec<Elem> = elems.iter().map(|n| el(4, 1, 1, n)).collect();
    msh22(nodes, &[], &e)
}

#[test]
fn gmsh_3d_errors_name_file_and_line() {
    let nodes = [
        (1, [0.0, 0.0, 0.0]),
        (2, [1.0, 0.0, 0.0]),
        (3, [0.0, 1.0, 0.0]),
        (4, [0.0, 0.0, 1.0]),
        (5, [0.2, 0.2, 1.0]),
        (6, [0.3, 0.1, 2.0]),
        (7, [0.5, 0.5, 0.0]),
        (8, [0.2, 0.2, -1.0]),
    ];
    // the same face (1, 2, 3) seen the same way out of two tetrahedra on the same side
    let overlap = tets(&nodes, &[&[1, 2, 3, 4], &[1, 2, 3, 5]]);
    let three = tets(&nodes, &[&[1, 2, 3, 4], &[1, 3, 2, 8], &[1, 3, 2, 6]]);
    let flat = tets(&nodes, &[&[1, 2, 3, 4], &[1, 2, 7, 3]]);
    let repeated = tets(&nodes, &[&[1, 2, 3, 3]]);
    let unknown_node = tets(&nodes, &[&[1, 2, 3, 42]]);
    let nan = tets(&nodes, &[&[1, 2, 3, 4]]).replacen("4 0 0 1", "4 0 NaN 1", 1);
    let pyramid_type = msh22(&nodes, &[], &[el(19, 1, 1, &[1; 13])]);
    let unknown_type = tets(&nodes, &[&[1, 2, 3, 4]]).replacen("1 4 2 1 1", "1 99 2 1 1", 1);
    let cases = [
        (
            overlap.clone(),
            line_starting(&overlap, "2 4 "),
            "overlap: their shared face",
        ),
        (
            three.clone(),
            line_starting(&three, "3 4 "),
            "also a face of two other elements",
        ),
        (flat.clone(), line_starting(&flat, "2 4 "), "zero or non-finite volume"),
        (
            repeated.clone(),
            line_starting(&repeated, "1 4 "),
            "element repeats a node",
        ),
        (
            unknown_node.clone(),
            line_starting(&unknown_node, "1 4 "),
            "unknown node 42",
        ),
        (nan.clone(), line_starting(&nan, "4 0 NaN"), "non-finite coordinate"),
        (
            pyramid_type.clone(),
            line_starting(&pyramid_type, "1 19 "),
            "element type 19: second-order",
        ),
        (
            unknown_type.clone(),
            line_starting(&unknown_type, "1 99 "),
            "unknown element type 99",
        ),
    ];
    for (text, line, want) in cases {
        let e = parse_msh_3d(text.as_bytes(), "bad.msh").unwrap_err();
        assert_eq!((e.file.as_str(), e.location), ("bad.msh", Location::Line(line)), "{e}");
        assert!(e.message.contains(want), "`{e}` lacks `{want}`");
    }
    assert!(parse_msh_3d(overlap.as_bytes(), "o")
        .unwrap_err()
        .message
        .contains("the one at line"));
}

/// A plane mesh and second-order elements from Gmsh itself are refused by name; the 2D reader
/// still refuses tetrahedra as before.
#[test]
fn gmsh_3d_refuses_plane_and_second_order_files() {
    let e = read_msh_3d(&data("two_triangles_22.msh")).unwrap_err();
    assert!(
        e.message.contains("no tetrahedra, hexahedra, prisms or pyramids"),
        "{e}"
    );
    let e = read_msh_3d(&data("gmsh_4.8.4_extruded/hex_order2_22.msh")).unwrap_err();
    assert!(
        e.message
            .contains("element type 10: second-order elements are not supported"),
        "{e}"
    );
    assert!(
        e.file.ends_with("hex_order2_22.msh") && matches!(e.location, Location::Line(_)),
        "{e}"
    );
    let nodes = [
        (1, [0.0, 0.0, 0.0]),
        (2, [1.0, 0.0, 0.0]),
        (3, [0.0, 1.0, 0.0]),
        (4, [0.0, 0.0, 1.0]),
    ];
    let e = parse_msh(tets(&nodes, &[&[1, 2, 3, 4]]).as_bytes(), "t.msh", 1.0).unwrap_err();
    assert!(e.message.contains("element type 4 (a tetrahedron)"), "{e}");
}

// fuzzing: mutated and truncated files, swapped words, edited labels; an `Err` that names the file,
// never a panic

const TOKENS: &[&str] = &[
    "(",
    ")",
    "{",
    "}",
    ";",
    "-1",
    "0",
    "3",
    "99999",
    "1e308",
    "nan",
    "-0",
    "4(0 1 2 3)",
    "$EndElements",
    "$Nodes",
    "\n",
    " ",
    "4294967296",
    "binary",
    "faceCompactList",
    "empty",
];

fn polymesh_files(dir: &Path) -> PolyMeshFiles {
    let r = |n: &str| std::fs::read(dir.join("constant/polyMesh").join(n)).unwrap();
    PolyMeshFiles {
        points: r("points"),
        faces: r("faces"),
        owner: r("owner"),
        neighbour: r("neighbour"),
        boundary: r("boundary"),
    }
}

/// The stored blockMesh cases (ASCII, binary), gmshToFoam's tetrahedral mesh, and the mixed Gmsh
/// mesh written by us as a polyMesh (ASCII).
fn polymesh_sources() -> Vec<PolyMeshFiles> {
    let [mixed22, _] = mixed_files(true);
    let mixed = parse_msh_3d(mixed22.as_bytes(), "mixed").unwrap().to_polymesh();
    vec![
        polymesh_files(&data("blockmesh3d_v1912_ascii")),
        polymesh_files(&data("blockmesh3d_v1912_binary")),
        polymesh_files(&data("gmsh_4.8.4_3d/foam_v1912")),
        mixed.to_files(Format::Ascii),
    ]
}

fn msh_sources() -> Vec<Vec<u8>> {
    let mut v: Vec<Vec<u8>> = ["block_22.msh", "block_41.msh", "block_41_bin.msh"]
        .iter()
        .map(|f| std::fs::read(data(&format!("gmsh_4.8.4_3d/{f}"))).unwrap())
        .collect();
    v.extend(mixed_files(true).map(String::into_bytes));
    v
}

proptest! {
    #![proptest_config(fuzz_config())]

    #[test]
    fn fuzz_polymesh_3d(src in 0usize..4, file in 0usize..5, ops in prop::collection::vec(op(TOKENS.len()), 1..6)) {
        let mut f = polymesh_sources().swap_remove(src);
        let target = match file {
            0 => &mut f.points,
            1 => &mut f.faces,
            2 => &mut f.owner,
            3 => &mut f.neighbour,
            _ => &mut f.boundary,
        };
        *target = mutate(target, &ops, TOKENS);
        let r = PolyMesh::parse("fuzz", &f).and_then(|pm| pm.to_mesh_3d());
        if let Err(e) = r {
            prop_assert!(e.file.starts_with("fuzz") && !e.message.is_empty(), "{}", e);
        }
    }

    /// Labels and coordinates of a valid polyMesh set to other values (in and out of range, NaN):
    /// well-formed files that reach the topology and geometry checks.
    #[test]
    fn fuzz_polymesh_3d_labels(
        src in 0usize..4,
        edits in prop::collection::vec((0usize..5, any::<usize>(), any::<usize>(), -2i64..200), 1..4),
    ) {
        let files = polymesh_sources().swap_remove(src);
        let mut pm = PolyMesh::parse("fuzz", &files).unwrap();
        let (nf, np, nc) = (pm.faces.len(), pm.points.len(), pm.n_cells);
        for (what, i, j, v) in edits {
            let v = v.unsigned_abs() as usize;
            match what {
                0 => pm.owner[i % nf] = v % (nc + 2),
                1 => { let k = i % pm.neighbour.len(); pm.neighbour[k] = v % (nc + 2); }
                2 => { let f = &mut pm.faces[i % nf]; let k = j % f.len(); f[k] = v % (np + 2); }
                3 => pm.points[i % np][j % 3] = if v.is_multiple_of(7) { f64::NAN } else { v as f64 * 0.01 },
                _ => { let f = &mut pm.faces[i % nf]; if v.is_multiple_of(2) { f.reverse() } else if f.len() > 3 { f.pop(); } }
            }
        }
        if let Err(e) = pm.to_mesh_3d() {
            prop_assert!(e.file.starts_with("fuzz") && !e.message.is_empty(), "{}", e);
        }
    }

    #[test]
    fn fuzz_gmsh_3d(src in 0usize..5, ops in prop::collection::vec(op(TOKENS.len()), 1..6)) {
        let b = mutate(&msh_sources()[src], &ops, TOKENS);
        if let Err(e) = parse_msh_3d(&b, "fuzz") {
            prop_assert!(e.file == "fuzz" && !e.message.is_empty(), "{}", e);
        }
    }

    /// Words of the mixed mesh swapped for other words of the same file (node tags, element
    /// types, coordinates): well-formed files that reach the pairing and geometry checks.
    #[test]
    fn fuzz_gmsh_3d_words(
        src in 0usize..2,
        edits in prop::collection::vec((any::<usize>(), any::<usize>(), any::<usize>()), 1..6),
    ) {
        let [a, b] = mixed_files(true);
        let text = if src == 0 { a } else { b };
        let mut lines: Vec<Vec<&str>> = text.lines().map(|l| l.split_whitespace().collect()).collect();
        let words: Vec<&str> = text.split_whitespace().collect();
        let n = lines.len();
        for (l, k, w) in edits {
            let line = &mut lines[l % n];
            if !line.is_empty() {
                let k = k % line.len();
                line[k] = words[w % words.len()];
            }
        }
        let b: Vec<String> = lines.iter().map(|l| l.join(" ")).collect();
        if let Err(e) = parse_msh_3d(b.join("\n").as_bytes(), "fuzz") {
            prop_assert!(e.file == "fuzz" && !e.message.is_empty(), "{}", e);
        }
    }
}
